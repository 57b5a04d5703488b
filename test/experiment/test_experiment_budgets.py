"""Training budgets in the experiment harness: a learning curve of fixed budgets (each run trains
exactly its budget) and an until-learned budget (each run's steps and stop, and their median)."""

from __future__ import annotations

import json

import pytest

from mep_ros.cli import main
from mep_ros.core.errors import UnknownNameError
from mep_ros.experiment import (
    read_runs,
)


def test_training_budgets_make_a_learning_curve(tmp_path, tiny_file, capsys):
    """--train-steps: every method that takes a budget once per budget (an ablation too), its runs
    train exactly that many steps."""
    out = tmp_path / "curve"
    rc = main(
        [
            "experiment",
            "--worlds",
            tiny_file,
            "--methods",
            "mep_plus,mep_plus-no_goal_probes,qlearning,oracle,random",
            "--runs",
            "2",
            "--train-steps",
            "30,60",
            "--out",
            str(out),
            "--no-progress",
        ]
    )
    assert rc == 0
    rows = json.loads((out / "results.json").read_text())
    methods = {r["method"] for r in rows}
    assert methods == {
        "mep_plus@30",
        "mep_plus@60",
        "mep_plus-no_goal_probes@30",
        "mep_plus-no_goal_probes@60",
        "qlearning@30",
        "qlearning@60",
        "oracle",
        "random",
    }
    runs = read_runs(out / "runs.jsonl")
    for r in runs:
        if "@" in r["method"]:
            assert r["train_steps"] <= int(r["method"].split("@")[1])
    assert any(r["method"] == "qlearning@60" and r["train_steps"] == 60 for r in runs)
    ablation = {r["train_steps"] for r in runs if r["method"] == "mep_plus-no_goal_probes@60"}
    assert ablation == {60}
    assert {r["train_budget"] for r in rows if r["method_base"] == "mep_plus"} == {30, 60}
    table = (out / "learning_curve.md").read_text()
    assert "| mep_plus | 30 |" in table and "| qlearning | 60 |" in table
    assert (out / "learning_curve.png").stat().st_size > 0
    capsys.readouterr()
    assert (
        main(
            [
                "experiment",
                "--worlds",
                tiny_file,
                "--methods",
                "mep",
                "--train-steps",
                "10,x",
                "--out",
                str(tmp_path / "bad"),
                "--no-progress",
            ]
        )
        == 1
    )
    assert "--train-steps" in capsys.readouterr().err
    with pytest.raises(UnknownNameError, match="takes no training budget"):
        from mep_ros.core.methods import get_method

        get_method("oracle@100")


def test_an_until_learned_budget_records_each_runs_steps_and_stop_and_the_median(tmp_path, capsys):
    """--train-steps auto / auto:CAP: the MEP variants train until learned (as <id>@auto), others
    skip it; every run records its steps used and why training stopped, the table the median steps
    used."""
    out = tmp_path / "auto"
    rc = main(
        [
            "experiment",
            "--worlds",
            "mining",
            "--methods",
            "mep_plus,qlearning,oracle",
            "--runs",
            "3",
            "--train-steps",
            "auto,auto:200,100",
            "--out",
            str(out),
            "--no-progress",
        ]
    )
    assert rc == 0
    printed = capsys.readouterr().out
    rows = {r["method"]: r for r in json.loads((out / "results.json").read_text())}
    assert set(rows) == {
        "mep_plus@auto",
        "mep_plus@auto:200",
        "mep_plus@100",
        "qlearning@100",
        "oracle",
    }
    runs = [r for r in read_runs(out / "runs.jsonl") if r["method"] == "mep_plus@auto"]
    assert all(r["extra"]["train_stop"] == "learned" and 0 < r["train_steps"] < 5000 for r in runs)
    auto = rows["mep_plus@auto"]
    assert auto["train_learned"] == 3 and auto["train_stops"] == {"learned": 3}
    assert auto["train_steps_median"] == sorted(r["train_steps"] for r in runs)[1]
    assert auto["train_budget"] is None  # not a point of the learning curve
    capped = rows["mep_plus@auto:200"]
    assert capped["train_steps_median"] <= 200 and set(capped["train_stops"]) <= {
        "learned",
        "budget",
    }
    assert rows["mep_plus@100"]["train_stops"] == {"budget": 3}
    assert f"train {auto['train_steps_median']:.0f} steps (median), 3 learned" in printed
    assert f"| {auto['train_steps_median']:,.0f} (learned 3) |" in (out / "results.md").read_text()
    from mep_ros.core.methods import get_method, split_budget

    assert split_budget("mep@auto") == ("mep", None, True) and split_budget("mep@auto:9") == (
        "mep",
        9,
        True,
    )
    assert get_method("mep_plus@auto:300").config.until_learned
    for bad in ("mep@auto:0", "mep@0", "mep@autox"):
        with pytest.raises(UnknownNameError, match="'auto' or 'auto:CAP'"):
            split_budget(bad)
    with pytest.raises(UnknownNameError, match="does not train until learned"):
        get_method("qlearning@auto")
