"""``mep experiment --scheduler`` across simulated hosts: scheduler on A, a worker each on B and C,
the driver on A."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ...conftest import wait_until
from .conftest import REPO

pytestmark = [pytest.mark.slow, pytest.mark.timeout(600)]
pytest.importorskip("distributed")

DRIVER = """
import json, sys
from mep_ros.experiment import ExperimentSpec, run_experiment
run_experiment(ExperimentSpec(**json.loads(sys.argv[1])))
"""


def _records(path: Path) -> dict:
    from mep_ros.experiment import read_runs

    recs = read_runs(path)
    keys = [(r["world"], r["method"], r["run"]) for r in recs]
    assert len(keys) == len(set(keys)), "a run was recorded twice"
    return {
        k: {f: v for f, v in r.items() if not f.endswith("seconds")} for k, r in zip(keys, recs)
    }


@pytest.mark.long
def test_sweep_on_a_cluster_of_simulated_hosts_with_a_worker_killed(hosts, tmp_path):
    from mep_ros.experiment import ExperimentSpec, run_experiment

    net = hosts(("A", "B", "C"))
    env = dict(os.environ, PYTHONPATH=str(REPO), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    sched_file = tmp_path / "scheduler.json"
    net.spawn(
        "A",
        [
            sys.executable,
            "-m",
            "distributed.cli.dask_scheduler",
            "--host",
            net.addr("A"),
            "--port",
            "0",
            "--no-dashboard",
            "--scheduler-file",
            str(sched_file),
        ],
        env=env,
        log=tmp_path / "scheduler.log",
    )

    def address():
        try:
            return json.loads(sched_file.read_text())["address"]
        except (OSError, ValueError, KeyError):
            return None

    addr = wait_until(address, 60, "scheduler address")
    workers = {
        h: net.spawn(
            h,
            [
                sys.executable,
                "-m",
                "distributed.cli.dask_worker",
                addr,
                "--nthreads",
                "1",
                "--no-nanny",
                "--no-dashboard",
                "--host",
                net.addr(h),
                "--death-timeout",
                "60",
            ],
            env=env,
            log=tmp_path / f"worker_{h}.log",
        )
        for h in ("B", "C")
    }
    wait_until(
        lambda: all(
            "Registered to" in (tmp_path / f"worker_{h}.log").read_text(errors="replace")
            for h in ("B", "C")
        ),
        60,
        "both workers registered",
    )
    spec = {
        "worlds": ["mining"],
        "methods": ["mcts1000", "oracle"],
        "runs": 4,
        "seed": 11,
        "jobs": 1,
        "progress": False,
    }
    t0 = time.monotonic()
    driver = net.spawn(
        "A",
        [
            sys.executable,
            "-c",
            DRIVER,
            json.dumps({**spec, "out": str(tmp_path / "cluster"), "scheduler": addr}),
        ],
        env=env,
        log=tmp_path / "driver.log",
    )
    runs = tmp_path / "cluster" / "runs.jsonl"
    wait_until(lambda: runs.exists() and runs.read_text().count("\n") >= 1, 120, "a first record")
    victim = workers["C"]
    os.kill(
        victim.pid, signal.SIGKILL
    )  # the worker on host C (exec'd: this PID is the worker itself)
    try:
        rc = driver.wait(timeout=400)
    except subprocess.TimeoutExpired:
        pytest.fail("driver did not finish: " + (tmp_path / "driver.log").read_text()[-3000:])
    wall = time.monotonic() - t0
    assert rc == 0, (tmp_path / "driver.log").read_text()[-3000:]
    assert victim.wait(timeout=10) == -signal.SIGKILL
    t0 = time.monotonic()
    run_experiment(ExperimentSpec(**{**spec, "out": tmp_path / "local"}))
    local_wall = time.monotonic() - t0
    got = _records(runs)
    assert len(got) == 8 and got == _records(tmp_path / "local" / "runs.jsonl")
    print(
        f"\n8 runs: cluster on hosts A/B/C (worker on C killed after the first record) {wall:.1f} "
        "s, "
        f"local jobs=1 {local_wall:.1f} s; records equal"
    )
