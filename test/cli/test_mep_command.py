"""The ``mep`` command line's own behaviour at its edges (what every sub-command shares)."""

from __future__ import annotations

import subprocess

from ..kit.paths import REPO
from ..kit.procs import MEP


def test_a_reader_that_closes_the_pipe_ends_the_command_quietly():
    """``mep worlds show mining | head -0``: no traceback, no "Exception ignored", exit 141 (as on
    SIGPIPE)."""
    p = subprocess.Popen(
        [*MEP, "worlds", "show", "mining"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=REPO
    )
    p.stdout.close()  # the reader is gone before the first line
    err = p.stderr.read().decode()
    assert p.wait(timeout=120) == 141, err
    assert "Traceback" not in err and "Exception ignored" not in err, err


def test_usage_and_errors():
    """A bad option is argparse's usage error (2); an unknown world is one line naming it (1)."""
    r = subprocess.run(
        [*MEP, "worlds", "show", "no_such_world"], capture_output=True, text=True, timeout=120
    )
    assert r.returncode == 1 and r.stderr.count("\n") == 1 and "no_such_world" in r.stderr, r.stderr
    r = subprocess.run(
        [*MEP, "worlds", "--no-such-option"], capture_output=True, text=True, timeout=120
    )
    assert r.returncode == 2 and "usage: mep worlds" in r.stderr, r.stderr
