#!/usr/bin/env python3
"""Benchmark: what the live view costs training. ``mep run`` with and without ``--view``
(alternating, same seed, a fixed training budget), the view's page loaded as often as a browser on
it reloads it; prints the training seconds of each run (results.json's ``train.seconds``), the CPU
seconds of the whole run (its nodes included: a figure the machine's load does not change much) and
the ratios of the medians.

    .venv/bin/python scripts/bench_view.py --pairs 3 --steps 5000
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import threading
import urllib.request
from pathlib import Path

from mep_ros.report.live import REFRESH

REPO = Path(__file__).resolve().parents[1]
MEP = [sys.executable, "-c", "import sys; from mep_ros.cli import main; sys.exit(main())"]


def own_cpu(pid: int) -> float:
    """CPU seconds of process ``pid`` and of the children it has waited for (/proc/PID/stat utime,
    stime, cutime, cstime): at the end of training, the orchestrator itself and the Graphviz runs of
    its view (the nodes still run)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return sum(int(x) for x in fields[11:15]) / os.sysconf("SC_CLK_TCK")


def one_run(out: Path, steps: int, view: bool, domain: int) -> dict:
    cmd = [
        *MEP,
        "run",
        "--world",
        "mining",
        "--train-steps",
        str(steps),
        "--episodes",
        "3",
        "--seed",
        "0",
        "--out",
        str(out),
        "--no-plot",
        "--no-report",
        "--domain-id",
        str(domain),
    ] + (["--view"] if view else [])
    proc = subprocess.Popen(
        cmd,
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env={**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"},
    )
    loads = [0]
    lines: list[str] = []
    done = threading.Event()

    def poll(url: str) -> None:
        while not done.is_set():
            try:
                with urllib.request.urlopen(url, timeout=5) as r:
                    r.read()
                loads[0] += 1
            except OSError:
                pass
            done.wait(REFRESH)

    orchestrator_cpu = None
    for line in proc.stdout:
        lines.append(line)
        if orchestrator_cpu is None and line.startswith("  trained "):
            orchestrator_cpu = own_cpu(proc.pid)
        m = re.search(r"live view: (\S+)", line)
        if m:
            threading.Thread(target=poll, args=(m.group(1),), daemon=True).start()
    done.set()  # the output ended: the run is over
    _pid, status, usage = os.wait4(proc.pid, 0)  # the run's CPU, its nodes included (it reaps them)
    proc.returncode = code = os.waitstatus_to_exitcode(status)
    if code != 0:
        raise SystemExit(f"run failed ({code}):\n{''.join(lines)[-2000:]}")
    train = json.loads((out / "results.json").read_text())["train"]
    return {
        "view": view,
        "seconds": train["seconds"],
        "learner_seconds": train["learner_seconds"],
        "steps": train["steps"],
        "page_loads": loads[0],
        "cpu": usage.ru_utime + usage.ru_stime,
        "orchestrator_cpu": orchestrator_cpu or 0.0,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--pairs", type=int, default=3, help="runs with and without the view (default 3 each)"
    )
    ap.add_argument("--steps", type=int, default=5000, help="training steps per run (default 5000)")
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.pairs):
            for view in (False, True) if k % 2 == 0 else (True, False):
                r = one_run(Path(tmp) / f"run{len(rows)}", args.steps, view, 120 + len(rows) % 20)
                rows.append(r)
                print(
                    f"view={'yes' if view else 'no ':<3}  training {r['seconds']:6.2f} s  (learner "
                    f"{r['learner_seconds']:.2f} s, {r['steps']} steps, {r['page_loads']} page "
                    f"loads); the run's CPU "
                    f"{r['cpu']:.1f} s, the orchestrator's until trained "
                    f"{r['orchestrator_cpu']:.2f} s",
                    flush=True,
                )
    without = statistics.median(r["seconds"] for r in rows if not r["view"])
    with_view = statistics.median(r["seconds"] for r in rows if r["view"])
    cpu0 = statistics.median(r["cpu"] for r in rows if not r["view"])
    cpu1 = statistics.median(r["cpu"] for r in rows if r["view"])
    print(
        f"median training seconds: without the view {without:.2f}, with it {with_view:.2f}: "
        f"ratio {with_view / without:.3f}"
    )
    print(
        f"median CPU seconds of the whole run (all its processes): without the view {cpu0:.1f}, "
        f"with it "
        f"{cpu1:.1f}: ratio {cpu1 / cpu0:.3f}"
    )
    own0 = statistics.median(r["orchestrator_cpu"] for r in rows if not r["view"])
    own1 = statistics.median(r["orchestrator_cpu"] for r in rows if r["view"])
    print(
        f"median CPU seconds of the orchestrator (and its Graphviz runs) until trained: without "
        f"the view "
        f"{own0:.2f}, with it {own1:.2f}: the view's own cost {own1 - own0:.2f} s, "
        f"{(own1 - own0) / cpu0:.1%} of the run's CPU without it"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
