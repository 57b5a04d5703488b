"""Process faults with real processes: a dead child under the orchestrator, a world that goes away
mid-execution, cancel between two primitive steps, and an audit for waits without a timeout."""

from __future__ import annotations

import ast
import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from mep_msgs_py import names

from ..conftest import domain_id, wait_until
from ..kit.calls import execute, skill_list, wait_server
from ..kit.paths import REPO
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
    for b in res["bags"]:
        with Bag(b) as bag:
            for _, m in bag.mep("world/transitions"):
                seqs.setdefault(m.session, set()).add(m.seq)
    assert len(seqs) == 1  # one world_sim session
    (got,) = seqs.values()
    assert got == set(range(1, max(got) + 1)), sorted(set(range(1, max(got) + 1)) - got)[
        :20
    ]  # no gap


def test_world_killed_mid_execution_then_back(procs):
    """Skill calls in a loop (and then a training run) while world_sim is killed: the call in flight
    returns success=False naming the world within act_timeout + slack; when a world comes back the
    server serves again."""
    from mep_msgs.msg import Reply
    from mep_msgs.srv import Train

    procs.start("world_sim", world="mining", seed=3)
    procs.start("skill_server", seed=3, act_timeout=1.0, execute_budget=100000, train_steps=100000)
    c, c2 = procs.caller(), procs.caller()
    wait_server(c)
    out: dict = {"calls": []}
    stop = threading.Event()

    def go() -> None:
        skills = ["necklace_to_1", "wood_to_1", "stone_pickaxe_to_1", "iron_to_1"]
        i = 0
        while not stop.is_set():
            r = execute(c, skills[i % 4], timeout=30)
            out["calls"].append((time.monotonic(), r))
            i += 1
            if r.reply.code == Reply.WORLD_ERROR:
                return

    th = threading.Thread(target=go)
    th.start()
    wait_until(lambda: len(out["calls"]) >= 3, 20, what="skill calls served")
    procs.kill9("world_sim")
    t_kill = time.monotonic()
    th.join(20)
    stop.set()
    assert not th.is_alive()
    t, r = out["calls"][-1]
    assert r.reply.code == Reply.WORLD_ERROR and "world" in r.reply.message and not r.success, r
    assert t - t_kill < 6.0  # bounded by act_timeout (1 s) + slack
    assert skill_list(c2).world == "mining"  # still serving
    t0 = time.monotonic()
    m = c2.call(Train, names.SKILL_SERVER_TRAIN, timeout=30)  # no world: a clear refusal, bounded
    assert (
        m.reply.code == Reply.WORLD_ERROR
        and "world" in m.reply.message
        and time.monotonic() - t0 < 6.0
    ), m
    # the world comes back (a new session): the server reconnects and serves again
    procs.start("world_sim", name="world2", world="mining", seed=4)

    def served() -> bool:
        return execute(c2, "wood_to_1", timeout=10).reply.code in (Reply.OK, Reply.FAILED)

    wait_until(served, 30, "skill served by the restarted world", step=0.5)


def test_cancel_stops_between_two_primitive_steps(procs):
    """A running request (training: the long one) is cancelled; it stops on a step boundary."""
    procs.start("world_sim", world="mining", seed=5)
    procs.start("skill_server", seed=5, train_steps=100000)
    c, c2 = procs.caller(), procs.caller()
    wait_server(c)
    from mep_msgs.msg import Reply, Transition
    from mep_msgs.srv import Cancel, Observe, Train
    from mep_msgs_py.qos import LOSSLESS_LIVE

    seen: list = []
    sub = c2.node.create_subscription(
        Transition, names.WORLD_TRANSITIONS, seen.append, LOSSLESS_LIVE
    )
    wait_until(
        lambda: c2.spin(0.05) or sub.get_publisher_count() >= 1,
        20,
        what="world/transitions matched",
    )
    out: dict = {}
    th = threading.Thread(
        target=lambda: out.update(r=c.call(Train, names.SKILL_SERVER_TRAIN, timeout=60))
    )
    th.start()
    wait_until(lambda: c2.spin(0.05) or len(seen) >= 20, 30, what="training under way")
    m = c2.call(Cancel, names.SKILL_SERVER_CANCEL, timeout=5)
    assert (
        m.reply.code == Reply.OK
        and m.cancelled == "train"
        and "cancelling train" in m.reply.message
    ), m
    t0 = time.monotonic()
    th.join(10)
    assert not th.is_alive() and time.monotonic() - t0 < 5
    r = out["r"]
    assert r.reply.code == Reply.CANCELLED and r.report.cancelled and 0 < r.report.steps < 100000, r
    try:
        wait_until(
            lambda: c2.spin(0.05) or len(seen) >= r.report.steps, 30, what="every step's transition"
        )
    except (
        AssertionError
    ) as e:  # say which: a transition lost on the topic, or a step counted that the world never ran
        w = c2.call(Observe, names.WORLD_OBSERVE, timeout=5).state
        raise AssertionError(
            f"{e}: {len(seen)} transitions seen of {r.report.steps} steps reported; the world's "
            "seq "
            f"{w.seq}, the last seen {seen[-1].seq if seen else None}"
        ) from None
    s = c2.call(Observe, names.WORLD_OBSERVE, timeout=5).state
    n = len(seen)
    c2.spin(1.0)  # the absence of further steps: nothing to wait for
    assert len(seen) == n  # nothing runs after the reply
    assert (
        n == r.report.steps and s.seq == seen[-1].seq
    )  # every step completed, none half-done, none after
    # the world is where the last step left it, unless training had just begun an episode (a reset)
    # when cancelled
    assert list(s.values) == list(seen[-1].after) or (
        s.step == 0 and s.episode > seen[-1].episode
    ), (s, seen[-1])


# --------------------------------------------------------------------------- wait audit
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


@pytest.mark.parametrize("code", [0, 3])
def test_a_teardown_that_hangs_still_ends_the_process_with_the_nodes_code(code):
    """After a node's work is done (bag finished, library saved), a hang in what follows (DDS
    teardown, interpreter exit: here a thread that never ends) does not keep the process alive: it
    ends with the node's exit code within TEARDOWN_TIMEOUT and says where each thread was."""
    prog = (
        "import threading, mep_ros.ros.process.runtime as r\n"
        "threading.Thread(target=threading.Event().wait, name='stuck').start()  # never ends: exit "
        "waits\n"
        f"r.exit_after_teardown('probe', {code}, timeout=0.5)\n"
    )
    p = subprocess.run([sys.executable, "-c", prog], capture_output=True, text=True, timeout=120)
    assert p.returncode == code, p.stderr[-2000:]
    assert (
        "probe: the ROS teardown did not finish within 0.5 s after the node's work was done; "
        f"exiting with {code}"
        in p.stderr
        and "Thread" in p.stderr
        and "File" in p.stderr
    ), p.stderr[-2000:]
