"""``mep experiment``: reproduce the seed paper's Table 2 (and more runs, worlds or methods)."""

from __future__ import annotations

import argparse
import shlex
import sys
import time

from ..core.errors import ConfigError
from ..core.learner.stopping import parse_budget
from ..core.methods import method_names
from ..experiment.runner import (
    DEFAULT_METHODS,
    DEFAULT_RUNS,
    DEFAULT_WORLDS,
    QUICK_METHODS,
    QUICK_RUNS,
    ExperimentSpec,
    run_experiment,
    with_budgets,
)
from ..experiment.table import suite_summary


def _names(text: str, what: str) -> list[str]:
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise ConfigError(f"--{what}: expected a comma-separated list, got {text!r}")
    return names


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``mep experiment``."""
    p = sub.add_parser(
        "experiment",
        help="run the benchmark table (worlds x methods x runs) in parallel",
        description="Run every (world, method, run) of the table in parallel processes, append "
        "each finished run "
        "to DIR/runs.jsonl, and write DIR/results.{json,csv,md,png}. The defaults reproduce the "
        "seed paper's protocol: 4 worlds, its 7 methods plus oracle and random, 10 runs.",
    )
    p.add_argument(
        "--worlds",
        default=",".join(DEFAULT_WORLDS),
        help=f"comma-separated built-in world names, world files, or gen:N[@SEED] (N generated "
        f"deep worlds, "
        f"seeds SEED..SEED+N-1, default SEED 0) (default {','.join(DEFAULT_WORLDS)})",
    )
    p.add_argument(
        "--methods",
        default=None,
        help=f"comma-separated method ids (default {','.join(DEFAULT_METHODS)}; "
        "'mep experiment --list-methods' prints them all)",
    )
    p.add_argument(
        "--train-steps",
        default=None,
        metavar="N[,N...]",
        help="training budgets in primitive steps, e.g. 100,250,500,1000,2000,5000: every method "
        "that "
        "takes one (mep, mep_plus, qlearning) runs once per budget as <id>@<N> (the learning "
        "curve, "
        "learning_curve.{md,png}); the others once. 'auto' / 'auto:CAP' = until learned "
        "(MepConfig.until_learned; the MEP variants only, as <id>@auto), at most CAP steps "
        "(default the variant's train_steps)",
    )
    p.add_argument("--runs", type=int, default=None, help=f"runs per cell (default {DEFAULT_RUNS})")
    p.add_argument(
        "--seed", type=int, default=0, help="base seed; run seeds derive from it (default 0)"
    )
    p.add_argument("--jobs", type=int, default=1, help="parallel worker processes (default 1)")
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run the tasks on this Dask distributed scheduler (tcp://HOST:PORT) instead of --jobs "
        "local processes; needs mep_ros[cluster]",
    )
    p.add_argument(
        "--out", default="runs/experiment", help="output folder (default runs/experiment)"
    )
    p.add_argument(
        "--resume", action="store_true", help="continue DIR/runs.jsonl, skipping finished runs"
    )
    p.add_argument("--overwrite", action="store_true", help="discard an existing DIR/runs.jsonl")
    p.add_argument(
        "--quick",
        action="store_true",
        help=f"smoke run: methods {','.join(QUICK_METHODS)}, {QUICK_RUNS} runs (a minute or two)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--list-methods", action="store_true", help="print the registered method ids and exit"
    )
    p.set_defaults(func=cmd_experiment)


def cmd_experiment(args: argparse.Namespace) -> int:
    if args.list_methods:
        for m in method_names():
            print(m)
        return 0
    worlds = _names(args.worlds, "worlds")
    if args.methods is not None:
        methods = _names(args.methods, "methods")
    elif args.quick:
        known = set(method_names())
        methods = [m for m in QUICK_METHODS if m in known]
        skipped = [m for m in QUICK_METHODS if m not in known]
        if skipped:
            print(
                f"mep experiment: --quick skips unavailable method(s) {', '.join(skipped)}",
                file=sys.stderr,
            )
    else:
        methods = list(DEFAULT_METHODS)
    if args.train_steps is not None:
        budgets = []
        for part in args.train_steps.split(","):
            steps, until = parse_budget(part.strip(), "--train-steps")
            if not until and steps < 1:
                raise ConfigError(
                    f"--train-steps: {part.strip()!r} is not an integer >= 1, 'auto' or 'auto:CAP' "
                    "(a list like 100,500,auto,auto:500)"
                )
            budgets.append(part.strip() if until else steps)
        if len(set(budgets)) != len(budgets):
            raise ConfigError(
                f"--train-steps: a budget is listed more than once: {args.train_steps}"
            )
        methods = with_budgets(methods, budgets)
    runs = args.runs if args.runs is not None else (QUICK_RUNS if args.quick else DEFAULT_RUNS)
    command = (
        "mep " + " ".join(shlex.quote(a) for a in sys.argv[1:])
        if sys.argv[1:2] == ["experiment"]
        else ""
    )
    spec = ExperimentSpec(
        worlds=worlds,
        methods=methods,
        runs=runs,
        seed=args.seed,
        jobs=args.jobs,
        out=args.out,
        resume=args.resume,
        overwrite=args.overwrite,
        progress=not args.no_progress,
        command=command,
        scheduler=args.scheduler,
    )
    t0 = time.perf_counter()
    rows = run_experiment(spec)
    elapsed = time.perf_counter() - t0
    width = max(len(r["method"]) for r in rows)
    for r in rows:
        lo, hi = r["success_ci95"]
        steps = "--" if r["steps_mean"] is None else f"{r['steps_mean']:.1f} ± {r['steps_std']:.1f}"
        trained = (
            ""
            if not r["train_steps_median"]
            else f"train {r['train_steps_median']:.0f} steps (median)"
            + (f", {r['train_learned']} learned" if r["train_learned"] else "")
            + ", "
        )
        print(
            f"{r['world']:<10} {r['method']:<{width}}  success {r['successes']:>3}/{r['runs']:<3} "
            f"[{100 * lo:3.0f}-{100 * hi:3.0f}%]  steps {steps:<14} "
            f"{trained}train {r['train_seconds']:.2f}s plan {r['plan_seconds']:.2f}s"
        )
    for sm in suite_summary(rows, spec.methods):
        lo, hi = sm["success_ci95"]
        ratio = (
            "--"
            if sm["steps_ratio"] is None
            else f"{sm['steps_ratio']:.2f}x (pooled {sm['pooled_ratio']:.2f}x)"
        )
        print(
            f"generated suite ({sm['worlds']} worlds) {sm['method']:<{width}}  success "
            f"{sm['successes']}/{sm['runs']} "
            f"[{100 * lo:.1f}-{100 * hi:.1f}%]  steps vs oracle {ratio}"
        )
    print(f"wrote {spec.out}/results.json, results.csv, results.md, results.png ({elapsed:.1f} s)")
    try:  # the table as one self-contained page; it never fails the experiment
        from ..report.page import experiment_page

        print(f"wrote {experiment_page(spec.out)}")
    except Exception as e:
        print(
            f"mep experiment: no report.html: {type(e).__name__}: {str(e)[:200]}", file=sys.stderr
        )
    return 0
