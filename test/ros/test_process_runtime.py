"""The nodes' process runtime (mep_ros/ros/process/runtime.py): a teardown that hangs still ends the
process with the node's exit code."""

from __future__ import annotations

import subprocess
import sys

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.timeout(400)]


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
