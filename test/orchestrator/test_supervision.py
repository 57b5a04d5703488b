"""The orchestrator's children under faults (real processes): a killed child ends the run non-zero
naming it, each run on its own DDS domain; a restarted skill server and recorder carry on."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import threading
import time
from pathlib import Path

import pytest

from ..conftest import domain_id, wait_until
from ..kit.procs import MEP

pytestmark = [pytest.mark.ros, pytest.mark.timeout(400)]


def start_run(out: Path, *extra: str) -> tuple[subprocess.Popen, int]:
    dom = domain_id()
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    env.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)  # the orchestrator must set it itself
    p = subprocess.Popen(
        [
            *MEP,
            "run",
            "--world",
            "mining",
            "--seed",
            "2",
            "--out",
            str(out),
            "--domain-id",
            str(dom),
            "--namespace",
            f"/orch{dom}",
            "--no-plot",
            *extra,
        ],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    return p, dom


def child_pid(out: Path, name: str, after: int = 0, timeout: float = 60) -> int:
    """The pid a node logged at start (``pid N``), different from ``after``."""

    def find() -> int:
        try:
            text = (out / "logs" / f"{name}.log").read_text(errors="replace")
            pids = [int(x) for x in re.findall(r"pid (\d+)", text)]
        except OSError:
            return 0
        return next((p for p in reversed(pids) if p != after), 0)

    return wait_until(find, timeout, f"{name} pid in its log", step=0.1)


def wait_training(tee: Tee, timeout: float = 60) -> None:
    """The run has passed readiness and is training."""
    wait_until(
        lambda: "all nodes ready" in tee.text or tee.p.poll() is not None,
        timeout,
        "training started",
        step=0.1,
    )
    assert "all nodes ready" in tee.text, tee.text


class Tee(threading.Thread):
    def __init__(self, p: subprocess.Popen, path: Path) -> None:
        super().__init__(daemon=True)
        self.p, self.path, self.text = p, path, ""

    def run(self) -> None:
        with open(self.path, "w") as f:
            for line in self.p.stdout:
                f.write(line)
                f.flush()
                self.text += line


def environ(pid: int) -> dict[str, str]:
    raw = Path(f"/proc/{pid}/environ").read_bytes()
    return dict(x.split("=", 1) for x in raw.decode(errors="replace").split("\0") if "=" in x)


def test_orchestrator_stops_nonzero_naming_a_killed_child_and_isolates_dds(tmp_path):
    out = tmp_path / "run"
    p, dom = start_run(
        out, "--train-steps", "100000", "--episodes", "1", "--no-record", "--ready-timeout", "40"
    )
    tee = Tee(p, tmp_path / "orch.out")
    tee.start()
    try:
        pid = child_pid(out, "skill_server")
        env = environ(pid)  # the DDS isolation of the children
        assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST" and env["ROS_DOMAIN_ID"] == str(
            dom
        )
        wait_training(tee)
        os.kill(pid, signal.SIGKILL)
        rc = p.wait(60)
    finally:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
            p.wait(30)
    tee.join(5)
    assert rc == 3, tee.text
    assert f"skill_server (pid {pid}) died: killed by signal SIGKILL" in tee.text
    res = json.loads((out / "results.json").read_text())
    assert res["status"] == "failed" and "skill_server" in res["failures"][0]
    for n in ("world_sim", "goal_executor"):  # the others were stopped cleanly
        assert f"{n}: stopped by SIGINT" in tee.text, tee.text


@pytest.mark.slow
def test_orchestrator_restart_of_skill_server_and_recorder(tmp_path):
    out = tmp_path / "run"
    p, dom = start_run(
        out,
        "--train-steps",
        "1500",
        "--episodes",
        "2",
        "--restart",
        "--ready-timeout",
        "40",
        "-p",
        "skill_server:autosave_observations:=300",
    )
    tee = Tee(p, tmp_path / "orch.out")
    tee.start()
    try:
        pid = child_pid(out, "skill_server")
        wait_training(tee)
        time.sleep(1.5)
        os.kill(pid, signal.SIGKILL)
        pid2 = child_pid(out, "skill_server", after=pid)  # restarted
        rpid = child_pid(out, "recorder")
        wait_until(lambda: "training again" in tee.text, 60, "training again", step=0.1)
        time.sleep(1.0)
        os.kill(rpid, signal.SIGKILL)
        rc = p.wait(240)
    finally:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
            p.wait(30)
    tee.join(5)
    assert rc == 0, tee.text
    assert f"skill_server (pid {pid}) died: killed by signal SIGKILL" in tee.text
    assert "restarting skill_server" in tee.text
    assert pid2 != pid
    res = json.loads((out / "results.json").read_text())
    assert res["status"] == "ok" and res["train"]["steps"] == 1500 and len(res["episodes"]) == 2
    assert len(res["failures"]) >= 1
    assert "restarting recorder" in tee.text
    # the recorder died during training: a new bag, the old one recovered, every step in one of them
    assert (out / "bag_1" / "metadata.yaml").exists() and (
        out / "bag_recovered" / "metadata.yaml"
    ).exists()
    assert res["bags"] == [str(out / "bag_recovered"), str(out / "bag_1")]
    from mep_ros.bag.reader import Bag

    seqs: dict[str, set] = {}
    last: set = set()
    for b in res["bags"]:
        with Bag(b) as bag:
            last = {m.seq for _, m in bag.mep("world/transitions")}
            for _, m in bag.mep("world/transitions"):
                seqs.setdefault(m.session, set()).add(m.seq)
    assert len(seqs) == 1  # one world_sim session
    (got,) = seqs.values()
    assert got == set(range(1, max(got) + 1)), sorted(set(range(1, max(got) + 1)) - got)[
        :20
    ]  # no gap
    # the restarted recorder's bag alone starts at the world's oldest step (its history holds all
    # 1,500), however little of the latched replay its reader kept
    assert last == set(range(1, max(last) + 1)), sorted(set(range(1, max(last) + 1)) - last)[:20]
