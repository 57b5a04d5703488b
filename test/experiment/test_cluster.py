"""``mep experiment --scheduler``: the same records as a local run, resume, and a killed worker's
runs re-run once."""

from __future__ import annotations

import argparse
import json
import os
import signal
import threading
import time

import pytest

from mep_ros.cli import experiment as experiment_cli
from mep_ros.experiment import ExperimentSpec, read_runs, run_experiment

from ..conftest import wait_until

pytest.importorskip("distributed")

#: Fields that measure time, not results.
TIMING = {"wall_seconds", "train_seconds", "plan_seconds"}


def _results(path):
    """The records of a runs.jsonl without the timing fields, keyed by run key (asserting each key
    once)."""
    recs = read_runs(path)
    keys = [(r["world"], r["method"], r["run"]) for r in recs]
    assert len(keys) == len(set(keys)), f"a run was recorded twice: {sorted(keys)}"
    return {k: {f: v for f, v in r.items() if f not in TIMING} for k, r in zip(keys, recs)}


def _cli(argv):
    """``mep ARGV`` with only the experiment sub-command registered (what ``mep experiment``
    parses)."""
    parser = argparse.ArgumentParser(prog="mep")
    experiment_cli.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(argv)
    return args.func(args)


def _spec(out, **kw):
    base = {
        "worlds": ["mining", "random"],
        "methods": ["mcts100", "qlearning", "oracle", "random"],
        "runs": 2,
        "seed": 7,
        "jobs": 1,
        "out": out,
        "progress": False,
    }
    base.update(kw)
    return ExperimentSpec(**base)


@pytest.mark.long
def test_cluster_run_gives_the_same_records_as_a_local_run_and_resumes(tmp_path, dask_cluster):
    t0 = time.perf_counter()
    local_rows = run_experiment(_spec(tmp_path / "local"))
    t_local = time.perf_counter() - t0
    t0 = time.perf_counter()
    rows = run_experiment(_spec(tmp_path / "cluster", scheduler=dask_cluster.address))
    t_cluster = time.perf_counter() - t0
    print(f"\n16 runs: local (jobs=1) {t_local:.2f} s, cluster (2 workers) {t_cluster:.2f} s")
    local = _results(tmp_path / "local" / "runs.jsonl")
    assert len(local) == 16
    assert _results(tmp_path / "cluster" / "runs.jsonl") == local
    strip = [{k: v for k, v in r.items() if "seconds" not in k} for r in rows]
    assert strip == [{k: v for k, v in r.items() if "seconds" not in k} for r in local_rows]
    meta = json.loads((tmp_path / "cluster" / "meta.json").read_text())
    assert meta["scheduler"] == dask_cluster.address and meta["finished_runs"] == 16

    # interrupted after 5 runs (and half a line): --resume through the cluster runs only the other
    # 11
    runs = tmp_path / "cluster" / "runs.jsonl"
    lines = runs.read_text().splitlines()
    runs.write_text("\n".join(lines[:5]) + "\n" + lines[5][:20], encoding="utf-8")
    rc = _cli(
        [
            "experiment",
            "--worlds",
            "mining,random",
            "--methods",
            "mcts100,qlearning,oracle,random",
            "--runs",
            "2",
            "--seed",
            "7",
            "--out",
            str(tmp_path / "cluster"),
            "--resume",
            "--no-progress",
            "--scheduler",
            dask_cluster.address,
        ]
    )
    assert rc == 0
    assert runs.read_text().splitlines()[:5] == lines[:5]
    assert _results(runs) == local


@pytest.mark.long
def test_a_killed_workers_runs_are_rerun_and_counted_once(tmp_path, dask_cluster):
    distributed = pytest.importorskip("distributed")
    spec = _spec(
        tmp_path / "cluster",
        worlds=["mining"],
        methods=["mcts1000"],
        runs=6,
        scheduler=dask_cluster.address,
    )
    box: dict = {}

    def drive():
        try:
            box["rows"] = run_experiment(spec)
        except BaseException as e:
            box["error"] = e

    watcher = distributed.Client(dask_cluster.address, timeout=30, set_as_default=False)
    try:
        watcher.wait_for_workers(2, timeout=60)
        driver = threading.Thread(target=drive, daemon=True)
        driver.start()

        def busy_worker():
            for addr, keys in watcher.processing().items():
                if keys:
                    return addr, list(keys)
            return None

        addr, keys = wait_until(busy_worker, 60, "a worker running a task")
        pid = watcher.run(os.getpid, workers=[addr])[addr]
        victim = next(
            p for p in dask_cluster.workers if p.pid == pid
        )  # one we started: end it by its PID
        os.kill(pid, signal.SIGKILL)
        victim.wait(timeout=10)
        driver.join(timeout=300)
        assert not driver.is_alive(), dask_cluster.logs()
    finally:
        watcher.close()
    assert "error" not in box, f"{box.get('error')!r}\n{dask_cluster.logs()}"
    got = _results(spec.out / "runs.jsonl")
    assert len(got) == 6
    run_experiment(_spec(tmp_path / "local", worlds=["mining"], methods=["mcts1000"], runs=6))
    assert got == _results(tmp_path / "local" / "runs.jsonl")
    print(f"\nkilled worker {addr} (pid {pid}) while it ran {keys}; all 6 runs recorded once")


def test_generated_worlds_run_on_the_cluster(tmp_path, dask_cluster):
    """``gen:N`` worlds have no file: the workers generate them from their seeds, with the same
    records."""
    kw = {"worlds": ["gen:2"], "methods": ["oracle", "random"], "runs": 2}
    run_experiment(_spec(tmp_path / "local", **kw))
    run_experiment(_spec(tmp_path / "cluster", scheduler=dask_cluster.address, **kw))
    local = _results(tmp_path / "local" / "runs.jsonl")
    assert len(local) == 8 and _results(tmp_path / "cluster" / "runs.jsonl") == local
