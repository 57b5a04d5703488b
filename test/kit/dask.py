"""A real Dask cluster of one test (``DaskCluster``): ``dask scheduler`` and ``dask worker`` as
separate processes on loopback; the ``dask_cluster`` fixture (test/conftest.py) gives a test a
started two-worker one."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

from ..conftest import wait_until
from .paths import REPO


class DaskCluster:
    """A scheduler and ``n`` workers (one thread each, no nanny: killing a worker's PID ends that
    worker)."""

    def __init__(
        self, tmp: Path, workers: int, prefix: tuple[str, ...] = (), host: str = "127.0.0.1"
    ) -> None:
        self.tmp = tmp
        self.prefix = list(prefix)
        self.host = host
        self.n = workers
        self.procs: list[subprocess.Popen] = []
        self.workers: list[subprocess.Popen] = []
        self.env = dict(
            os.environ,
            PYTHONPATH=str(REPO),
            OMP_NUM_THREADS="1",
            OPENBLAS_NUM_THREADS="1",
            DASK_DISTRIBUTED__WORKER__DAEMON="False",
        )
        self.address = ""

    def _spawn(self, args: list[str], log: str) -> subprocess.Popen:
        out = open(self.tmp / log, "wb")
        p = subprocess.Popen(
            self.prefix + args,
            env=self.env,
            stdout=out,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
        )
        p._mep_log = out  # type: ignore[attr-defined]
        self.procs.append(p)
        return p

    def start(self) -> DaskCluster:
        sched_file = self.tmp / "scheduler.json"
        sched = self._spawn(
            [
                sys.executable,
                "-m",
                "distributed.cli.dask_scheduler",
                "--host",
                self.host,
                "--port",
                "0",
                "--no-dashboard",
                "--scheduler-file",
                str(sched_file),
            ],
            "scheduler.log",
        )
        wait_until(
            lambda: sched_file.exists() and sched_file.stat().st_size,
            60,
            "scheduler file",
            procs=[sched],
        )
        self.address = wait_until(
            lambda: _read_address(sched_file), 10, "scheduler address", procs=[sched]
        )
        for i in range(self.n):
            self.workers.append(
                self._spawn(
                    [
                        sys.executable,
                        "-m",
                        "distributed.cli.dask_worker",
                        self.address,
                        "--nthreads",
                        "1",
                        "--no-nanny",
                        "--no-dashboard",
                        "--host",
                        self.host,
                        "--name",
                        f"w{i}",
                        "--death-timeout",
                        "60",
                    ],
                    f"worker{i}.log",
                )
            )
        return self

    def logs(self) -> str:
        return "\n".join(
            f"--- {p.name}\n{p.read_text(errors='replace')[-3000:]}"
            for p in sorted(self.tmp.glob("*.log"))
        )

    def stop(self) -> None:
        for p in reversed(self.procs):
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        for p in reversed(self.procs):
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=15)
            p._mep_log.close()  # type: ignore[attr-defined]


def _read_address(path: Path) -> str | None:
    try:
        return json.loads(path.read_text())["address"]
    except (ValueError, KeyError, OSError):
        return None
