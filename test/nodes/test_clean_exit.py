"""Every node exits 0, without a traceback, on SIGINT or SIGTERM at a random moment (import,
discovery, training, execution, saving), with two CPU-burning processes beside it; the skill
server's library is saved.

``MEP_SIGNAL_ROUNDS`` sets the rounds per node (CI: 6; the acceptance run of docs/reliability.md:
50).
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import threading
import time

import pytest

from mep_ros.nodes import NODES

from ..conftest import wait_until
from ..kit.calls import skill_list
from ..kit.paths import REPO

pytestmark = pytest.mark.slow

ROUNDS = int(os.environ.get("MEP_SIGNAL_ROUNDS", "4"))
#: CPU-burning processes beside the node (CI: 1, beside the suite's own 3 workers on 2 cores: the
#: burners were a fifth of CI's CPU; the acceptance run: 2)
BURNERS = int(os.environ.get("MEP_SIGNAL_BURNERS", "1"))


#: a CPU-burning process (users run the tests beside other work); a fresh interpreter, not a fork of
#: this one, which holds DDS participants: with forked burners,
#: test_skill_client_facade_with_the_action run after this file got 2 and 8 of 13 per-step feedbacks
#: (2 of 2 runs); with fresh ones 13 of 13 (3 of 3)
BURN = "while True: sum(i * i for i in range(10_000))"


@pytest.fixture
def burners():
    ps = [subprocess.Popen([sys.executable, "-c", BURN]) for _ in range(BURNERS)]
    yield
    for p in ps:
        p.kill()
        p.wait(10)


def _catches_sigterm(pid: int) -> bool:
    """Whether process ``pid`` has a handler for SIGTERM (``SigCgt`` in /proc/<pid>/status)."""
    try:
        for line in open(f"/proc/{pid}/status"):
            if line.startswith("SigCgt:"):
                return bool(int(line.split()[1], 16) >> (signal.SIGTERM - 1) & 1)
    except OSError:
        pass
    return False


def _keep_busy(procs, node: str, stop: threading.Event) -> None:
    """Drive the node under test while it lives: a long training, executions, saves."""
    from mep_msgs.srv import Execute, SaveLibrary, Train
    from mep_msgs_py import names
    from mep_ros.core.errors import CommunicationError

    c = procs.caller()
    while not stop.is_set():
        try:
            if node in ("skill_server", "goal_executor"):
                if not skill_list(c, timeout=1.0, discovery_timeout=0.5).world:
                    continue
                what = random.choice(("train", "execute", "save"))
                if what == "train":
                    c.call(
                        Train,
                        names.SKILL_SERVER_TRAIN,
                        Train.Request(steps=2000),
                        timeout=3.0,
                        cancel=stop.is_set,
                    )
                elif what == "execute":
                    c.call(
                        Execute,
                        names.SKILL_SERVER_EXECUTE,
                        Execute.Request(skill="wood_to_1"),
                        timeout=3.0,
                        cancel=stop.is_set,
                    )
                else:
                    c.call(SaveLibrary, names.SKILL_SERVER_SAVE, timeout=3.0, cancel=stop.is_set)
            else:
                time.sleep(
                    0.05
                )  # world_sim, recorder, robot_bridge: the world's own traffic is enough
        except CommunicationError:
            time.sleep(0.05)


@pytest.mark.parametrize("node", NODES)
def test_random_moment_signal_exits_0(procs, burners, tmp_path, node):
    rng = random.Random(f"signal-{node}")
    extra = {}
    if node == "robot_bridge":
        pytest.importorskip("test_msgs")
        pytest.importorskip("sensor_msgs")
        extra = {"config": str(REPO / "config" / "robots" / "tabletop.yaml")}
        procs.start_cmd("robot", [sys.executable, str(REPO / "examples" / "tabletop_robot.py")])
    elif node != "world_sim":
        procs.start("world_sim", world="mining", seed=1, step_delay=0.002)
    lib = tmp_path / "lib.json"
    failures = []
    for k in range(ROUNDS):
        name = f"{node}{k}"
        params = dict(extra)
        if node == "skill_server":
            params.update(library_path=str(lib), autosave_period=0.3)
        if node == "recorder":
            params.update(bag_path=str(tmp_path / f"bag{k}"))
        if node == "goal_executor":
            procs.start("skill_server", name=f"ss{k}", seed=k, train_steps=2000)
        proc = procs.start(node, name=name, **params)
        stop = threading.Event()
        driver = threading.Thread(target=_keep_busy, args=(procs, node, stop), daemon=True)
        driver.start()
        # From the first moment the process handles SIGTERM (its first line of code: before that
        # only the interpreter's own start-up runs, ~50 ms, where no program can catch a signal)...
        wait_until(
            lambda: proc.poll() is not None or _catches_sigterm(proc.pid),
            60,
            step=0.005,
            what="the node's signal handlers",
        )
        time.sleep(
            rng.uniform(0.0, 6.0)
        )  # ...a random moment (the moment itself, not a wait for a condition)
        sig = signal.SIGINT if k % 2 == 0 else signal.SIGTERM
        proc.send_signal(sig)
        try:
            code = proc.wait(30)
        except Exception:
            proc.kill()
            code = "hung"
        stop.set()
        driver.join(10)
        log = procs.log(name)
        if code != 0 or "Traceback" in log:
            failures.append(f"round {k} ({sig.name}): exit {code}\n{log[-1500:]}")
        if (
            node == "skill_server" and "world 'mining'" in log
        ):  # it had connected: its library was saved
            wait_until(lib.exists, 5, what="library saved")
        if node == "goal_executor":
            procs.stop(f"ss{k}")
    assert not failures, "\n\n".join(failures)
