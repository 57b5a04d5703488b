"""The experiment harness: Wilson intervals, aggregation, the four output files, resume, errors, the
CLI."""

from __future__ import annotations

import csv
import json

import pytest

from mep_ros.cli import main
from mep_ros.core.errors import ConfigError, UnknownNameError
from mep_ros.core.learner.method import goal_reachable
from mep_ros.core.methods import get_method
from mep_ros.core.world_file import world_from_dict
from mep_ros.experiment import (
    ExperimentSpec,
    aggregate,
    read_runs,
    run_experiment,
    run_seed,
    wilson_interval,
)
from mep_ros.experiment.worker import Task, execute_task


@pytest.mark.parametrize(
    "k,n,low,high",
    [
        (5, 10, 0.236593, 0.763407),
        (0, 10, 0.0, 0.277533),
        (10, 10, 0.722467, 1.0),
        (8, 10, 0.490160, 0.943318),
        (1, 1, 0.206549, 1.0),
        (45, 100, 0.356143, 0.547553),
    ],
)
def test_wilson_against_hand_computed_values(k, n, low, high):
    lo, hi = wilson_interval(k, n)
    assert lo == pytest.approx(low, abs=1e-5)
    assert hi == pytest.approx(high, abs=1e-5)


def test_wilson_edge_cases():
    assert wilson_interval(0, 0) == (0.0, 1.0)
    with pytest.raises(ValueError):
        wilson_interval(3, 2)


def _rec(world, method, run, status, steps, train=0.0):
    return {
        "world": world,
        "method": method,
        "run": run,
        "seed": run,
        "status": status,
        "steps": steps,
        "train_steps": 10,
        "train_seconds": train,
        "plan_seconds": 0.5,
        "wall_seconds": 1.0,
    }


def test_aggregate_statistics_over_successful_runs():
    recs = [
        _rec("mining", "mcts100", 0, "success", 10),
        _rec("mining", "mcts100", 1, "success", 20),
        _rec("mining", "mcts100", 2, "failure", 40),
        _rec("mining", "mcts100", 3, "error", 0),
        _rec("mining", "oracle", 0, "success", 13),
        _rec("mining", "oracle", 1, "success", 15),
    ]
    rows = aggregate(recs, ["mining"], ["mcts100", "oracle"])
    r = rows[0]
    assert (r["runs"], r["successes"], r["errors"]) == (4, 2, 1)
    assert r["success_rate"] == 0.5
    assert (
        r["steps_mean"] == 15.0 and r["steps_std"] == 5.0
    )  # population std over the successful runs
    assert r["oracle_steps_mean"] == 14.0 and r["steps_vs_oracle"] == pytest.approx(15 / 14)
    assert r["success_ci95"] == pytest.approx(list(wilson_interval(2, 4)))
    assert (r["paper_success_rate"], r["paper_steps_mean"]) == (0.10, 63.8)
    assert rows[1]["paper_success_rate"] is None  # the oracle is ours


def test_harness_end_to_end_writes_all_four_files(tmp_path, tiny_file):
    out = tmp_path / "exp"
    spec = ExperimentSpec(
        worlds=[tiny_file],
        methods=["oracle", "random"],
        runs=2,
        seed=3,
        jobs=1,
        out=out,
        progress=False,
        command="mep experiment (test)",
    )
    rows = run_experiment(spec)
    assert [(r["world"], r["method"]) for r in rows] == [("tiny", "oracle"), ("tiny", "random")]
    runs = read_runs(out / "runs.jsonl")
    assert len(runs) == 4
    assert {(r["method"], r["run"]) for r in runs} == {
        (m, i) for m in ("oracle", "random") for i in range(2)
    }
    for r in runs:
        assert r["seed"] == run_seed(3, "tiny", r["run"])  # the same seed for every method
    oracle = [r for r in runs if r["method"] == "oracle"]
    assert all(r["status"] == "success" and 3 <= r["steps"] <= 5 for r in oracle)

    data = json.loads((out / "results.json").read_text())
    assert data == rows
    for key in (
        "world",
        "method",
        "runs",
        "successes",
        "success_rate",
        "success_ci95",
        "steps_mean",
        "steps_std",
        "train_seconds",
        "plan_seconds",
    ):
        assert key in data[0]
    assert data[0]["runs"] == 2 and data[0]["successes"] == 2 and data[0]["success_rate"] == 1.0
    assert len(data[0]["success_ci95"]) == 2

    with open(out / "results.csv", newline="") as f:
        table = list(csv.DictReader(f))
    assert [t["method"] for t in table] == ["oracle", "random"]
    assert float(table[0]["success_rate"]) == 1.0 and table[0]["success_ci95_high"] == "1"

    md = (out / "results.md").read_text()
    assert "mep experiment (test)" in md and "Oracle (ours)" in md and "Random (ours)" in md
    assert "| method | tiny |" in md and "Oracle steps" in md
    assert (out / "results.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    meta = json.loads((out / "meta.json").read_text())
    assert meta["finished_runs"] == meta["total_runs"] == 4


def test_parallel_run_gives_the_same_records_as_serial(tmp_path, tiny_file):
    specs = {}
    for jobs in (1, 2):
        spec = ExperimentSpec(
            worlds=[tiny_file],
            methods=["mcts100", "random"],
            runs=2,
            seed=1,
            jobs=jobs,
            out=tmp_path / f"j{jobs}",
            progress=False,
        )
        run_experiment(spec)
        specs[jobs] = sorted(
            (r["method"], r["run"], r["status"], r["steps"], tuple(r["trajectory"]))
            for r in read_runs(spec.out / "runs.jsonl")
        )
    assert specs[1] == specs[2]


def test_resume_after_a_partial_runs_file(tmp_path, tiny_file):
    out = tmp_path / "exp"
    spec = ExperimentSpec(
        worlds=[tiny_file],
        methods=["oracle", "random"],
        runs=2,
        seed=0,
        jobs=1,
        out=out,
        progress=False,
    )
    run_experiment(spec)
    lines = (out / "runs.jsonl").read_text().splitlines()
    kept = json.loads(lines[0])
    # interrupted: one finished run and half a line
    (out / "runs.jsonl").write_text(
        lines[0] + "\n" + lines[1][: len(lines[1]) // 2], encoding="utf-8"
    )
    with pytest.raises(ConfigError, match="--resume"):
        run_experiment(spec)
    spec.resume = True
    rows = run_experiment(spec)
    runs = read_runs(out / "runs.jsonl")
    assert len(runs) == 4 and sum(r["runs"] for r in rows) == 4
    assert runs[0] == kept  # the finished run was not redone
    assert len({(r["method"], r["run"]) for r in runs}) == 4
    # resuming a complete experiment runs nothing
    before = (out / "runs.jsonl").read_text()
    run_experiment(spec)
    assert (out / "runs.jsonl").read_text() == before
    # another seed cannot resume this folder
    spec.seed = 5
    with pytest.raises(ConfigError, match="seed"):
        run_experiment(spec)


def test_a_raising_planner_becomes_an_error_record(tiny_file):
    rec = execute_task(Task(tiny_file, "tiny", "no_such_method", 0, 1))
    assert rec["status"] == "error" and "no_such_method" in rec["message"]


def test_unknown_names_are_clear_errors(tmp_path):
    with pytest.raises(UnknownNameError, match="atlantis"):
        run_experiment(
            ExperimentSpec(worlds=["atlantis"], methods=["oracle"], out=tmp_path, progress=False)
        )
    with pytest.raises(UnknownNameError, match=r"'dijkstra'.*methods: .*mcts100"):
        run_experiment(
            ExperimentSpec(
                worlds=["mining"], methods=["oracle", "dijkstra"], out=tmp_path, progress=False
            )
        )
    with pytest.raises(ConfigError, match="runs"):
        ExperimentSpec(runs=0)
    with pytest.raises(ConfigError, match="more than once"):
        ExperimentSpec(methods=["oracle", "oracle"])


def test_cli_experiment(tmp_path, tiny_file, capsys):
    out = tmp_path / "cli"
    rc = main(
        [
            "experiment",
            "--worlds",
            tiny_file,
            "--methods",
            "oracle,random",
            "--runs",
            "2",
            "--out",
            str(out),
            "--no-progress",
        ]
    )
    assert rc == 0
    text = capsys.readouterr().out
    assert "tiny" in text and "oracle" in text and "results.md" in text
    assert (out / "results.md").exists()
    rc = main(
        [
            "experiment",
            "--worlds",
            "mining",
            "--methods",
            "nope",
            "--out",
            str(tmp_path / "x"),
            "--no-progress",
        ]
    )
    assert rc == 1
    err = capsys.readouterr().err
    assert "unknown method 'nope'" in err
    assert main(["experiment", "--list-methods"]) == 0
    assert "mcts5000" in capsys.readouterr().out.split()


@pytest.mark.slow
@pytest.mark.long
def test_every_baseline_on_every_benchmark_world_in_parallel(tmp_path):
    methods = ["qlearning", "mcts100", "mcts1000", "rrt1000", "rrt10000", "oracle", "random"]
    spec = ExperimentSpec(methods=methods, runs=1, jobs=2, out=tmp_path, progress=False)
    rows = run_experiment(spec)
    assert len(rows) == 4 * len(methods)
    assert all(r["errors"] == 0 and r["runs"] == 1 for r in rows)
    oracle = {r["world"]: r for r in rows if r["method"] == "oracle"}
    assert all(o["successes"] == 1 for o in oracle.values())
    assert oracle["mining"]["steps_mean"] <= 15 and oracle["random"]["steps_mean"] == 3


def test_an_interrupted_experiment_keeps_its_finished_runs(tmp_path, tiny_file, monkeypatch):
    from mep_ros.experiment import runner

    real = runner.execute_task
    calls = []

    def flaky(task):
        calls.append(task)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(task)

    monkeypatch.setattr(runner, "execute_task", flaky)
    out = tmp_path / "exp"
    spec = ExperimentSpec(
        worlds=[tiny_file], methods=["oracle", "random"], runs=2, jobs=1, out=out, progress=False
    )
    with pytest.raises(KeyboardInterrupt):
        run_experiment(spec)
    assert len(read_runs(out / "runs.jsonl")) == 2
    meta = json.loads((out / "meta.json").read_text())
    assert meta["finished_runs"] == 2 and meta["total_runs"] == 4
    monkeypatch.setattr(runner, "execute_task", real)
    spec.resume = True
    rows = run_experiment(spec)
    assert sum(r["runs"] for r in rows) == 4


def test_generated_suite_refs_and_summary(tmp_path):
    """--worlds gen:N@S expands to N deep worlds; the suite summary pools them against the
    oracle."""
    from mep_ros.experiment.runner import expand_worlds
    from mep_ros.experiment.table import suite_summary
    from mep_ros.experiment.worker import load_ref

    assert expand_worlds(["mining", "gen:3@5"]) == ["mining", "deep:5", "deep:6", "deep:7"]
    assert expand_worlds(["gen:2"]) == ["deep:0", "deep:1"]
    assert load_ref("deep:5").name == "deep_s5"
    with pytest.raises(ConfigError, match="gen:N"):
        expand_worlds(["gen:x"])
    spec = ExperimentSpec(
        worlds=["gen:2@40"],
        methods=["oracle", "random"],
        runs=2,
        out=tmp_path / "g",
        progress=False,
    )
    rows = run_experiment(spec, log=lambda m: None)
    summ = {s["method"]: s for s in suite_summary(rows, spec.methods)}
    assert summ["oracle"]["worlds"] == 2 and summ["oracle"]["successes"] == 4
    assert summ["oracle"]["steps_ratio"] == pytest.approx(1.0)
    lo, hi = summ["random"]["success_ci95"]
    assert 0.0 <= lo <= hi <= 1.0


def _tool_world(tool: int):
    return world_from_dict(
        {
            "version": 1,
            "name": "tool",
            "features": ["tool", "done", "other"],
            "actions": [
                {"name": "use", "effects": {"done": 1}, "condition": "tool == 1"},
                {"name": "drop", "effects": {"tool": 0}},
                {"name": "poke", "effects": {"other": 1}},
            ],
            "initial_state": {"tool": tool},
            "noise": {"model": "none", "p": 0.0},
            "episode_length": 4,
            "goal": {"done": 1},
        }
    )


def test_a_failed_run_says_whether_the_goal_was_cut_off():
    """A MEP run that fails records whether the true world still reached the goal from where it
    ended; the table counts the runs where it did not (``cut_off``)."""
    reachable, lost = _tool_world(1), _tool_world(0)
    assert goal_reachable(reachable, reachable.initial_state) is True
    assert goal_reachable(lost, lost.initial_state) is False  # nothing gives the tool back
    rec = get_method("mep_plus@50").run(lost.copy(), 3).to_dict()
    assert rec["status"] != "success" and rec["extra"]["goal_reachable_at_end"] is False
    recs = [
        dict(rec, world="tool", method="mep_plus@50", run=0),
        _rec("tool", "mep_plus@50", 1, "success", 1),
    ]
    assert aggregate(recs, ["tool"], ["mep_plus@50"])[0]["cut_off"] == 1
