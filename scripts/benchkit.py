"""What the benchmarks in scripts/ share: node processes started and stopped, RSS, percentiles.

A benchmark imports it as ``benchkit`` (scripts/ is on ``sys.path`` when a script runs; a script
loaded by path, as test/nodes/test_flood_memory.py does, puts it there first).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Iterable, Sequence


def node_command(name: str, namespace: str, params: Iterable[str] = ()) -> list[str]:
    """The command line of node ``name`` (``mep_ros.nodes.<name>``) under ``namespace``, with
    ``-p`` for each ``param:=value`` of ``params``."""
    cmd = [sys.executable, "-m", f"mep_ros.nodes.{name}", "--ros-args", "-r", f"__ns:={namespace}"]
    for p in params:
        cmd += ["-p", p]
    return cmd


def stop(procs: Iterable[subprocess.Popen], timeout: float = 20.0) -> None:
    """SIGINT to every process still running, then wait up to ``timeout`` s for each (killed
    after)."""
    procs = list(procs)
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    for p in procs:
        try:
            p.wait(timeout)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(5)


def rss_mb(pid: int) -> float:
    """The resident set size of process ``pid`` in MB (``VmRSS`` of ``/proc/<pid>/status``), NaN if
    it cannot be read."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float("nan")


def pct(xs: Sequence[float], q: float) -> float:
    """The ``q`` quantile (0..1) of ``xs``, nearest rank below."""
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(q * len(xs)))]


def wait_for_skill_server(caller: Any, seconds: float) -> None:
    """Until the skill server behind ``caller`` (a ServiceCaller) names its world; SystemExit after
    ``seconds``."""
    from mep_msgs.srv import ListSkills
    from mep_msgs_py import names

    end = time.monotonic() + seconds
    while True:
        try:
            if caller.call(
                ListSkills, names.SKILL_SERVER_LIST, timeout=2, discovery_timeout=2
            ).list.world:
                return
        except Exception:  # not up yet
            pass
        if time.monotonic() > end:
            raise SystemExit(f"skill_server did not come up within {seconds:g} s")
        caller.spin(0.2)


def tree_at(repo: str, rev: str, into: Path, what: str) -> str:
    """``mep_ros`` and ``worlds`` of git revision ``rev`` of ``repo``, unpacked into a new folder of
    ``into`` (a benchmark's baseline); exits with a line naming ``what`` (the script and option)
    when git cannot read ``rev``."""
    root = into / f"rev_{len(os.listdir(into))}"
    root.mkdir()
    archive = subprocess.run(
        ["git", "-C", repo, "archive", rev, "mep_ros", "worlds"], capture_output=True, check=False
    )
    if archive.returncode:
        sys.exit(
            f"{what} {rev[:40]!r}: git archive failed: "
            f"{archive.stderr.decode(errors='replace').strip()[:200]}"
        )
    subprocess.run(["tar", "-x", "-C", str(root)], input=archive.stdout, check=True)
    return str(root)
