#!/usr/bin/env python3
"""Goals never trained (mep_ros.experiment.goals): planning over the learned model vs composing
skills vs the oracle.

Prints one row per world and method (success with its Wilson 95 % interval, mean steps of the
successes, steps vs the oracle over the runs both solved) and writes every record to OUT/goals.jsonl
(``--first N`` appends runs N.. to it, so a sweep continues where it stopped).

    .venv/bin/python scripts/bench_stacks_goals.py --worlds baking,mining,mining_v2,random --runs
    100 --jobs 2
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from mep_ros.experiment.goals import run_all, summary
from mep_ros.experiment.runner import expand_worlds


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--worlds",
        default="baking,mining,mining_v2,random",
        help="world refs (gen:N for a deep suite)",
    )
    ap.add_argument("--runs", type=int, default=100, help="runs (goals) per world (default 100)")
    ap.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    ap.add_argument(
        "--first",
        type=int,
        default=0,
        help="index of the first run (default 0; runs continue a sweep)",
    )
    ap.add_argument("--seed", type=int, default=0, help="base seed (default 0)")
    ap.add_argument(
        "--out", default="runs/stacks_goals", help="output folder (default runs/stacks_goals)"
    )
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "goals.jsonl"
    old = (
        [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines() if line.strip()]
        if a.first and path.exists()
        else []
    )
    with open(path, "a" if old else "w", encoding="utf-8") as f:

        def keep(rec: dict) -> None:
            f.write(json.dumps(rec) + "\n")
            f.flush()

        records = old + run_all(
            expand_worlds(a.worlds.split(",")), a.runs, a.jobs, a.seed, keep, a.first
        )
    rows = summary(records)
    (out / "summary.json").write_text(json.dumps(rows, indent=1) + "\n", encoding="utf-8")
    print("| world | method | success | 95 % CI | steps (successes) | steps / oracle |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        lo, hi = r["success_ci95"]
        steps = f"{r['steps_mean']:.1f}" if r["steps_mean"] is not None else "-"
        ratio = f"{r['steps_vs_oracle']:.3f}" if r["steps_vs_oracle"] is not None else "-"
        print(
            f"| {r['world']} | {r['method']} | {r['successes']}/{r['runs']} | {lo:.3f}-{hi:.3f} | "
            f"{steps} | {ratio} |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
