"""The system run across simulated hosts that test_system_multihost.py repeats: the run's options,
its comparable part, the nodes started on hosts A/B/C with the driver on C (drive.py), and the
checks of the bag's transitions and step gaps."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any, Callable

import pytest

from ...conftest import domain_id
from .conftest import ros_env

DOMAIN = domain_id()
WORLD, TRAIN, EPISODES, SEED = "mining", 1500, 3, 3
PLACEMENT = {"world_sim": "A", "skill_server": "B", "goal_executor": "C", "recorder": "C"}


def run_options(out: Path, **kw) -> dict:
    return {
        "world": WORLD,
        "train_steps": TRAIN,
        "episodes": EPISODES,
        "seed": SEED,
        "namespace": "/mep",
        "out": str(out),
        "plot": False,
        **kw,
    }


def comparable(res: dict) -> dict:
    """What a run across hosts must share with the run on one host: the training's steps and
    skills and every evaluation episode. The arm count is left out: since the optimistic goal plans
    (issue 29) it differed under a loaded CI (472 against 519, episodes identical; docs/notes.md
    2026-12-25), an open question."""
    return {
        "train_steps": res["train"]["steps"],
        "skills": res["train"]["skills"],
        "episodes": [
            (e["success"], e["steps"], e["skill_calls"], e["skills"]) for e in res["episodes"]
        ],
    }


def run_on_hosts(
    net,
    tmp_path: Path,
    discovery: str,
    peers: dict[str, str] | None = None,
    during: Callable[[Path], None] | None = None,
    extra_env: dict[str, str] | None = None,
    driver_args: tuple[str, ...] = (),
    tolerate_slow_exit: bool = False,
    **opts: Any,
) -> tuple[dict, Path]:
    """Nodes placed as :data:`PLACEMENT`, the driver on C; ``during(drive_log)`` runs while it
    drives.

    ``tolerate_slow_exit``: a node still exiting 30 s after SIGINT is killed and reported, not a
    failure (under 5 % loss with default DDS a skill server that had saved its library once took
    longer to finish exiting; what the test checks was done by then).
    """
    from mep_ros.orchestrator import Options, node_commands

    nodes_dir = (
        tmp_path / "nodes"
    )  # the nodes' library, bag and logs, and the driver's results.json
    (nodes_dir / "logs").mkdir(parents=True)
    cmds = node_commands(Options(**run_options(nodes_dir, **opts)))
    assert set(cmds) == set(PLACEMENT), cmds
    for name, host in PLACEMENT.items():
        env = ros_env(DOMAIN, discovery, peers.get(host) if peers else None, **(extra_env or {}))
        net.spawn(host, cmds[name], env=env, log=nodes_dir / "logs" / f"{name}.log")
    env = ros_env(DOMAIN, discovery, peers.get("C") if peers else None, **(extra_env or {}))
    driver = net.spawn(
        "C",
        [
            sys.executable,
            str(Path(__file__).with_name("drive.py")),
            *driver_args,
            json.dumps(run_options(nodes_dir, **opts)),
        ],
        env=env,
        log=tmp_path / "drive.log",
    )
    if during is not None:
        during(tmp_path / "drive.log")
    try:
        rc = driver.wait(timeout=700)
    except subprocess.TimeoutExpired:
        pytest.fail("driver did not finish:\n" + (tmp_path / "drive.log").read_text()[-3000:])
    log = (tmp_path / "drive.log").read_text(errors="replace")
    assert rc == 0, log[-3000:] + node_logs(nodes_dir)
    crashed = [p.args[-1] for p in net.procs if p is not driver and p.poll() is not None]
    assert not crashed, f"nodes ended during the run: {crashed}" + node_logs(nodes_dir)
    for p in net.procs:  # stop the nodes (SIGINT, as mep run does: the recorder finishes its bag)
        if p is not driver and p.poll() is None:
            p.send_signal(2)
    stuck = []
    for p in net.procs:  # then SIGKILL after 30 s, as mep run escalates (its timeouts are shorter)
        try:
            p.wait(timeout=30)
        except subprocess.TimeoutExpired:
            stuck.append(
                next(
                    (n for n, c in cmds.items() if list(p.args[-len(c) :]) == list(c)),
                    str(p.args[-1]),
                )
            )
            p.kill()
            p.wait(timeout=10)
    if stuck and not tolerate_slow_exit:
        pytest.fail(f"nodes did not exit within 30 s of SIGINT: {stuck}" + node_logs(nodes_dir))
    if stuck:
        print(f"\n(killed after 30 s: {stuck} did not finish exiting; lossy link, default DDS)")
    res = json.loads((nodes_dir / "results.json").read_text())
    assert res["bag"] == str(nodes_dir / "bag") and res["library"] == str(
        nodes_dir / "library.json"
    ), res
    return res, nodes_dir / "bag"


def node_logs(d: Path) -> str:
    return "".join(
        f"\n--- {p.name}\n{p.read_text(errors='replace')[-1500:]}"
        for p in sorted((d / "logs").glob("*"))
    )


def check_transitions(bag: Path, res: dict, learned: bool = True, tail: int = 0) -> None:
    """The bag holds every transition once (seqs 1..N); the server learned each once (own steps +
    from the topic).

    ``tail``: up to that many of the last transitions may still have been in flight when the nodes
    were stopped (default DDS under loss resends after 3 s; delivery is in order, so only the tail
    can miss).
    """
    from mep_ros.bag.reader import Bag

    with Bag(bag) as b:
        seqs = [int(m.seq) for _, m in b.mep("world/transitions")]
    n = res["world_seq"]
    assert sorted(seqs) == list(range(1, len(seqs) + 1)) and n - tail <= len(seqs) <= n, (
        len(seqs),
        n,
    )
    if not learned:
        return
    own = (
        res["train"]["steps"]
        + sum(e["steps"] for e in res["episodes"])
        + sum(x["steps"] for x in res.get("executions", ()))
    )  # drive.py --slow-execution's own executions
    assert own + res["observations"] == res["world_seq"], (
        own,
        res["observations"],
        res["world_seq"],
    )


def step_gaps(bag: Path, first: int, last: int) -> list[float]:
    """Seconds between consecutive transitions ``first..last`` (world stamps): one primitive step
    each."""
    from mep_ros.bag.reader import Bag

    with Bag(bag) as b:
        t = {
            int(m.seq): m.stamp.sec + m.stamp.nanosec * 1e-9 for _, m in b.mep("world/transitions")
        }
    return [t[s + 1] - t[s] for s in range(first, last) if s in t and s + 1 in t]
