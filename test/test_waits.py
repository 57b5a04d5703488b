"""A static audit of the tree: no call that may wait forever (a wait-like method with neither a
timeout nor blocking=False) in mep_ros, mep_msgs_py or scripts, except futures known to be done."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from .kit.paths import REPO

pytestmark = pytest.mark.timeout(120)

WAITS = {
    "wait",
    "join",
    "acquire",
    "wait_for_service",
    "get",
    "spin",
    "result",
    "wait_for_future",
    "spin_until_future_complete",
    "communicate",
}


#: ``.result()`` of futures already known to be done (no wait at all), with the reason.
DONE_FUTURES = {
    "mep_ros/ros/process/runtime.py: pf.result()": "inside the future's done-callback",
    "mep_ros/experiment/runner.py: fut.result()": "yielded by concurrent.futures.as_completed",
    "mep_ros/client/caller.py: fut.result()": "after the spin loop saw fut.done()",
    "mep_ros/client/goal.py: f.result()": (
        "only of the goal futures f.done() says are done (Goal.poll)"
    ),
    "mep_ros/client/skills.py: self._result_future.result()": "after self._result_future.done()",
    "mep_ros/experiment/cluster.py: fut.result()": "yielded by distributed.as_completed",
    "mep_ros/orchestrator/phases.py: fut.result()": "after the poll loop saw it done",
    "mep_ros/ros/robot/link.py: fut.result()": "after _within() saw it done",
    "mep_ros/ros/robot/link.py: gfut.result()": "after _within() saw it done",
    "mep_ros/ros/robot/link.py: rfut.result()": "after _within() saw it done",
    "scripts/bench_robot.py: fut.result()": "after the spin loop saw fut.done()",
    "scripts/bench_load.py: f.result()": "after f.done()",
    "mep_ros/experiment/goals.py: fut.result()": "yielded by concurrent.futures.as_completed",
    "mep_ros/nodes/recorder.py: fut.result()": "after fut.done() (Recorder.fill)",
}


def unbounded_waits(root: Path) -> list[str]:
    """Calls that may block forever: a wait-like method with neither a timeout nor
    blocking=False."""
    bad = []
    for path in sorted(root.rglob("*.py")):
        tree = ast.parse(path.read_text(), str(path))
        for node in ast.walk(tree):
            if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)):
                continue
            name = node.func.attr
            if name not in WAITS:
                continue
            kws = {k.arg for k in node.keywords}
            if kws & {"timeout", "timeout_sec", "blocking"}:
                continue
            if name == "spin_until_future_complete" and len(node.args) >= 3:
                continue
            if (
                name
                in ("wait", "join", "acquire", "wait_for_service", "communicate", "spin", "result")
                and node.args
            ):
                continue  # positional timeout (or blocking flag)
            if name == "get" and node.args:
                continue  # dict.get(key); queue.get() with no timeout is flagged
            where = (
                f"{path.relative_to(root.parent)}: {ast.get_source_segment(path.read_text(), node)}"
            )
            if where in DONE_FUTURES:
                continue
            src = ast.get_source_segment(path.read_text(), node)
            bad.append(f"{path.relative_to(root.parent)}:{node.lineno}: {src}")
    return bad


def test_no_wait_without_timeout():
    bad = []
    for d in ("mep_ros", "mep_msgs_py", "scripts"):
        if (REPO / d).is_dir():
            bad += unbounded_waits(REPO / d)
    assert not bad, "waits without a timeout:\n" + "\n".join(bad)


def test_audit_catches_an_unbounded_wait(tmp_path):
    (tmp_path / "m").mkdir()
    (tmp_path / "m" / "x.py").write_text(
        "def f(t, e, l, ex):\n    t.join()\n    e.wait()\n    l.acquire()\n"
        "    ex.spin()\n    t.join(5)\n    l.acquire(blocking=False)\n"
    )
    bad = unbounded_waits(tmp_path / "m")
    assert len(bad) == 4, bad
