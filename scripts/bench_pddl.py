#!/usr/bin/env python3
"""The PDDL benchmark suite: PDDLGym's smallest solvable problems as worlds, the learner against the
oracle.

Fetches the PDDL files of the ``pddlgym`` 0.0.7 wheel into a cache (mep_ros.experiment.pddl_suite;
nothing of its gym code is imported), grounds the two smallest solvable problems of each of 18
domains (<= 100 features, <= 300 ground actions, plans <= 20 steps), runs ``mep experiment`` on them
and prints one markdown table: features, actions, plan length, then per training budget the success
(of the runs) and the mean steps over the oracle's on the successful runs, the share of exactly
learned conditions, and how many failed runs ended with the goal cut off (the true world no longer
reaches it from where the run ended: noise cleared a feature no action restores). Where the oracle
failed somewhere (noise), its column is printed too.

Usage: scripts/bench_pddl.py [--runs 5] [--steps 500,1000,5000] [--noise none|0.05] [--jobs 2]
                             [--methods mep_plus] [--domains blocks,hanoi] [--out runs/pddl] [--seed
                             7000]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from mep_ros.experiment.pddl_suite import DOMAINS, build_suite  # noqa: E402
from mep_ros.experiment.table import wilson_interval  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--runs", type=int, default=5, help="runs per problem and method (default 5)")
    ap.add_argument(
        "--steps", default="500,1000,5000", help="training budgets (auto = until learned)"
    )
    ap.add_argument("--noise", default="none", help="none, or single-flip probability (e.g. 0.05)")
    ap.add_argument("--jobs", type=int, default=2, help="runs in parallel (default 2)")
    ap.add_argument(
        "--methods",
        default="mep_plus",
        help="learners, comma-separated (mep experiment's names); the oracle always runs",
    )
    ap.add_argument(
        "--domains", default=",".join(DOMAINS), help="PDDLGym domains, comma-separated (all 18)"
    )
    ap.add_argument(
        "--out", default="runs/pddl", help="folder of the runs and the table (default runs/pddl)"
    )
    ap.add_argument(
        "--seed", type=int, default=7000, help="base seed of the runs (choose one not tuned on)"
    )
    ap.add_argument(
        "--table-only", action="store_true", help="print the table of the runs already in --out"
    )
    a = ap.parse_args()
    suite = build_suite(tuple(a.domains.split(",")))
    if a.table_only:
        return _table(Path(a.out), suite, a.methods)
    worlds = [str(w.path) for w in suite]
    if a.noise != "none":
        import yaml

        noisy = Path(a.out) / "worlds"
        noisy.mkdir(parents=True, exist_ok=True)
        out = []
        for w in suite:
            d = yaml.safe_load(w.path.read_text())
            d["noise"] = {"model": "single_flip", "p": float(a.noise)}
            p = noisy / w.path.name
            p.write_text(yaml.safe_dump(d, sort_keys=False, width=100))
            out.append(str(p))
        worlds = out
    out_dir = Path(a.out)
    cmd = [
        sys.executable,
        "-c",
        "import sys; from mep_ros.cli import main; sys.exit(main(sys.argv[1:]))",
        "experiment",
        "--worlds",
        ",".join(worlds),
        "--methods",
        f"{a.methods},oracle",
        "--runs",
        str(a.runs),
        "--jobs",
        str(a.jobs),
        "--train-steps",
        a.steps,
        "--seed",
        str(a.seed),
        "--out",
        str(out_dir),
    ]
    r = subprocess.run(cmd)
    if r.returncode != 0:
        return r.returncode
    return _table(out_dir, suite, a.methods)


def _table(out_dir: Path, suite, methods: str) -> int:
    path = out_dir / "results.json"
    if not path.is_file():
        print(f"bench_pddl: no {path} (run the suite first)", file=sys.stderr)
        return 1
    rows = json.loads(path.read_text())
    print_table(suite, rows if isinstance(rows, list) else rows["rows"], methods.split(","))
    return 0


def print_table(suite, rows, methods) -> None:
    oracle = {r["world"]: r for r in rows if r["method"] == "oracle"}
    cols = sorted({r["method"] for r in rows if r["method"] != "oracle"})
    if any(r["successes"] < r["runs"] for r in oracle.values()):
        cols.append("oracle")  # noise made even shortest plans fail somewhere: show how often
    print("| problem | features | actions | plan | " + " | ".join(cols) + " |")
    print("|---|---|---|---|" + "---|" * len(cols))
    ratios: dict[str, list[float]] = {c: [] for c in cols}
    for w in suite:
        name = w.path.stem
        cells = []
        for c in cols:
            row = next((r for r in rows if r["world"] == name and r["method"] == c), None)
            if row is None:
                cells.append("-")
                continue
            o = oracle.get(name, {}).get("steps_mean")
            ratio = row["steps_mean"] / o if row.get("steps_mean") is not None and o else None
            if ratio is not None:
                ratios[c].append(ratio)
            exact, cut = row.get("exact_share"), row.get("cut_off", 0)
            cells.append(
                f"{row['successes']}/{row['runs']}"
                + (f", {ratio:.2f}x" if ratio is not None and c != "oracle" else "")
                + (f", exact {exact:.0%}" if exact is not None else "")
                + (f", {cut} cut off" if cut else "")
            )
        print(
            f"| {w.domain}/{Path(w.problem).stem} | {w.features} | {w.actions} | {w.plan} | "
            + " | ".join(cells)
            + " |"
        )
    names = {w.path.stem for w in suite}
    for c in cols:
        mine = [r for r in rows if r["method"] == c and r["world"] in names]
        won, n = sum(r["successes"] for r in mine), sum(r["runs"] for r in mine)
        lo, hi = wilson_interval(won, n)
        full = sum(r["successes"] == r["runs"] for r in mine)
        line = f"{c}: {won}/{n} runs [{lo:.0%}-{hi:.0%}], {full}/{len(mine)} problems in every run"
        cut = sum(r.get("cut_off", 0) for r in mine)
        if cut:
            line += f"; {cut} of the {n - won} failures ended with the goal cut off"
        if ratios[c] and c != "oracle":
            line += (
                f"; steps/oracle median {statistics.median(ratios[c]):.2f}x, max "
                f"{max(ratios[c]):.2f}x"
            )
        print(line)


if __name__ == "__main__":
    sys.exit(main())
