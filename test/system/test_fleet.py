"""``mep run --robots N`` on one machine: robots under /robot<k> that learn from each other, and one
that dies."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import threading
import time

import pytest

from ..conftest import domain_id
from ..kit.procs import MEP

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(600)]


def _env(domain: int) -> dict[str, str]:
    env = dict(
        os.environ,
        ROS_DOMAIN_ID=str(domain),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        PYTHONUNBUFFERED="1",
    )
    env.pop("ROS_STATIC_PEERS", None)
    return env


def test_two_robots_train_in_parallel_and_learn_from_each_other(tmp_path):
    out = tmp_path / "fleet"
    p = subprocess.run(
        [
            *MEP,
            "run",
            "--robots",
            "2",
            "--world",
            "mining",
            "--train-steps",
            "1000",
            "--episodes",
            "2",
            "--seed",
            "4",
            "--out",
            str(out),
            "--no-plot",
        ],
        env=_env(domain_id()),
        capture_output=True,
        text=True,
        timeout=500,
    )
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    res = json.loads((out / "results.json").read_text())
    assert res["status"] == "ok" and res["robots"] == 2 and res["train_wall_seconds"] > 0
    for k, r in enumerate(res["per_robot"], 1):
        assert (
            r["namespace"] == f"/robot{k}" and r["seed"] == 4 + k - 1 and r["train"]["steps"] == 500
        )
        assert (
            r["peer_observations"] >= 500
        )  # every training step of the other robot, learned from its topic
        assert (out / f"robot{k}" / "results.json").exists()
    assert (out / "robot1" / "bag").exists() and not (
        out / "robot2" / "bag"
    ).exists()  # one recorder
    assert res["pooled"] is not None


# CI keeps the fleet's parallel training above and the kill -9 and restart tests of single nodes
@pytest.mark.long
def test_a_robot_that_dies_mid_training_does_not_stop_the_others(tmp_path):
    out = tmp_path / "fleet"
    p = subprocess.Popen(
        [
            *MEP,
            "run",
            "--robots",
            "2",
            "--world",
            "mining",
            "--train-steps",
            "6000",
            "--episodes",
            "1",
            "--seed",
            "5",
            "--out",
            str(out),
            "--no-plot",
            "--no-record",
            "-p",
            "skill_server:act_timeout:=2.0",
            "-p",
            "skill_server:outage_timeout:=3.0",
        ],
        env=_env(domain_id()),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(iter(p.stdout.readline, "")), daemon=True)
    reader.start()
    try:
        end = time.monotonic() + 300
        while (
            not any("training:" in ln for ln in lines)
            and p.poll() is None
            and time.monotonic() < end
        ):
            time.sleep(0.1)
        m = re.search(
            r"\(pid (\d+)\)",
            (out / "robot2" / "logs" / "world_sim.log").read_text(errors="replace"),
        )
        assert m, "".join(lines)[-3000:]
        os.kill(
            int(m.group(1)), signal.SIGKILL
        )  # robot2's world: a process this test started (via mep run)
        p.wait(timeout=500)
        reader.join(timeout=10)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    text = "".join(lines)
    res = json.loads((out / "results.json").read_text())
    r1, r2 = res["per_robot"]
    assert r1["status"] == "ok" and r1["train"]["steps"] == 3000 and r1["successes"] is not None, (
        text[-3000:]
    )
    assert r2["status"] != "ok" and "robot2" in text
    assert res["status"] == "degraded" and p.returncode == 0
