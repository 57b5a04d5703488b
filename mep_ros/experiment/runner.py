"""The experiment harness: every (world, method, run) as one task, in parallel over processes.

- Seeds: run *r* of world *w* gets ``derive_seed(seed, w, r)``, the same for every method
  (common random numbers: every method meets the same environment noise seed), so a table
  repeats exactly whatever the number of jobs or the order tasks finish in.
- Every finished run is appended to ``DIR/runs.jsonl`` (one JSON object a line, flushed and
  fsynced) as it completes; ``resume=True`` skips the runs already there, so an interrupted
  experiment loses nothing (:mod:`.records`).
- Tasks run in a ``ProcessPoolExecutor`` with the ``spawn`` context (``jobs > 1``), the most
  expensive first so the pool drains evenly; ``jobs == 1`` runs in this process.
- At the end the aggregate is written as ``results.{json,csv,md,png}`` (see :mod:`.report`).
"""

from __future__ import annotations

import concurrent.futures as cf
import json
import multiprocessing
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..core.errors import ConfigError, UnknownNameError
from ..core.methods import (
    budgeted_names,
    is_method,
    method_names,
    split_budget,
    until_learned_names,
)
from ..core.params import check_all, integer
from ..core.seeds import derive_seed
from ..core.world import World
from .paper import PAPER_METHODS, PAPER_WORLDS
from .records import META_FILE, RUNS_FILE, RunsWriter, done_runs, previous_runs, run_meta
from .report import write_all
from .worker import DEEP_PREFIX, PDDL_PREFIX, Task, execute_task, init_worker, load_ref

#: The default methods: the paper's seven, our default learner mep_plus, and the two references.
DEFAULT_METHODS: list[str] = (
    PAPER_METHODS[:1] + ["mep_plus"] + PAPER_METHODS[1:] + ["oracle", "random"]
)
DEFAULT_WORLDS: list[str] = list(PAPER_WORLDS)
DEFAULT_RUNS = 10
#: The numbers of an :class:`ExperimentSpec` (checked on construction).
SPEC_COUNTS = {
    "runs": integer(DEFAULT_RUNS, "runs per (world, method) cell", min=1),
    "seed": integer(0, "base seed; run k of a cell derives its seed from it"),
    "jobs": integer(1, "worker processes", min=1),
}
#: ``--quick``: every world, the cheap methods, two runs.
QUICK_METHODS: list[str] = ["mep", "qlearning", "mcts100", "rrt1000", "oracle", "random"]
QUICK_RUNS = 2

#: Rough seconds per run (scripts/bench_planners.py on this machine), to start the longest tasks
#: first.
_COST = {
    ("mcts5000", "mining_v2"): 8.4,
    ("mcts5000", "baking"): 6.9,
    ("mcts5000", "mining"): 3.5,
    ("mcts5000", "random"): 1.5,
    ("qlearning", "mining_v2"): 2.5,
    ("mcts1000", "mining_v2"): 1.5,
    ("mcts1000", "baking"): 1.3,
}
_METHOD_COST = {
    "mcts5000": 5.0,
    "mep": 2.5,
    "mep_plus": 1.0,
    "qlearning": 1.4,
    "mcts1000": 0.8,
    "mcts100": 0.15,
    "rrt10000": 0.1,
    "rrt1000": 0.05,
    "oracle": 0.01,
    "random": 0.001,
}


def _cost(method: str, world: str) -> float:
    base, steps, _ = split_budget(method) if is_method(method) else (method, None, False)
    c = _COST.get((base, world), _METHOD_COST.get(base, 2.0))
    return c if steps is None else c * steps / 5000


def with_budgets(methods: Sequence[str], budgets: Sequence[str | int]) -> list[str]:
    """Every method that takes a training budget once per budget (``mep_plus@500``,
    ``mep_plus@auto``, ...); the others once. A budget is ``N``, ``auto`` or ``auto:CAP``
    (:func:`~mep_ros.core.learner.stopping.parse_budget`); the until-learned ones go only to the
    methods that train until learned (the MEP variants)."""
    takes, until = set(budgeted_names()), set(until_learned_names())
    out: list[str] = []
    for m in methods:
        if m in takes:
            out.extend(f"{m}@{b}" for b in budgets if m in until or not str(b).startswith("auto"))
        else:
            out.append(m)
    return out


@dataclass
class ExperimentSpec:
    """What to run: worlds (names or files), method ids, runs per cell, base seed, jobs, output
    folder."""

    worlds: list[str] = field(default_factory=lambda: list(DEFAULT_WORLDS))
    methods: list[str] = field(default_factory=lambda: list(DEFAULT_METHODS))
    runs: int = SPEC_COUNTS["runs"].default
    seed: int = SPEC_COUNTS["seed"].default
    jobs: int = SPEC_COUNTS["jobs"].default
    out: Path = Path("runs/experiment")
    resume: bool = False
    overwrite: bool = False
    progress: bool = True
    command: str = ""
    scheduler: str | None = (
        None  # a Dask scheduler address: run the tasks on that cluster (see .cluster)
    )

    def __post_init__(self) -> None:
        self.out = Path(self.out)
        self.worlds = expand_worlds(self.worlds)
        check_all(
            "ExperimentSpec", SPEC_COUNTS, {"runs": self.runs, "seed": self.seed, "jobs": self.jobs}
        )
        if not self.worlds:
            raise ConfigError("worlds: the list is empty")
        if not self.methods:
            raise ConfigError("methods: the list is empty")
        for kind, names in (("world", self.worlds), ("method", self.methods)):
            dup = sorted({n for n in names if names.count(n) > 1})
            if dup:
                raise ConfigError(f"{kind}s: listed more than once: {', '.join(dup)}")


#: ``--worlds gen:N`` (or ``gen:N@S``): N deep generated worlds, seeds 0..N-1 (or S..S+N-1), as
#: ``deep:<seed>`` refs.
GEN_PREFIX = "gen:"


def expand_worlds(refs: Sequence[str]) -> list[str]:
    """World refs with every ``gen:N[@S]`` suite replaced by its ``deep:<seed>`` worlds."""
    out: list[str] = []
    for ref in refs:
        if ref.startswith(PDDL_PREFIX):
            out.extend(_pddl_refs(ref))
            continue
        if not ref.startswith(GEN_PREFIX):
            out.append(ref)
            continue
        body = ref[len(GEN_PREFIX) :]
        count, _, start = body.partition("@")
        try:
            n, s0 = int(count), int(start or 0)
        except ValueError:
            raise ConfigError(
                f"worlds: {ref!r}: expected gen:N or gen:N@SEED (N worlds, seeds from SEED)"
            ) from None
        if not 1 <= n <= 1000 or s0 < 0:
            raise ConfigError(f"worlds: {ref!r}: N must be 1-1000 and SEED >= 0")
        out.extend(f"{DEEP_PREFIX}{s}" for s in range(s0, s0 + n))
    return out


def _pddl_refs(ref: str) -> list[str]:
    """``pddl:DOMAIN:FOLDER`` -> one ``pddl:DOMAIN:PROBLEM`` per problem file of FOLDER; a problem
    ref as it is."""
    from ..core.pddl_worlds import pddl_problems

    domain, _, problem = ref[len(PDDL_PREFIX) :].partition(":")
    if problem and os.path.isdir(problem):
        return [f"{PDDL_PREFIX}{domain}:{p}" for p in pddl_problems(problem)]
    return [ref]


def run_seed(base_seed: int, world: str, run: int) -> int:
    """The seed of run ``run`` on ``world`` (the same for every method)."""
    return derive_seed(base_seed, "run", world, run)


def resolve_worlds(refs: Sequence[str]) -> dict[str, World]:
    """Load every world (built-in name or file) once, to fail early with a clear message."""
    worlds: dict[str, World] = {}
    for ref in refs:
        try:
            worlds[ref] = load_ref(ref)
        except UnknownNameError as e:
            raise UnknownNameError(f"unknown world {ref!r}: {e}") from e
    labels = [w.name for w in worlds.values()]
    dup = sorted({n for n in labels if labels.count(n) > 1})
    if dup:
        raise ConfigError(f"worlds: several of the given worlds are named {', '.join(dup)}")
    return worlds


def check_methods(methods: Sequence[str]) -> None:
    """Raise :class:`UnknownNameError` naming every unknown method id and listing the known ones."""
    known = set(method_names())
    bad = [m for m in methods if not is_method(m)]
    if bad:
        raise UnknownNameError(
            f"unknown method{'s' if len(bad) > 1 else ''} {', '.join(map(repr, bad))}; "
            f"methods: {', '.join(sorted(known))} ({_budget_forms()})"
        )


def _budget_forms() -> str:
    """Which methods take ``@<steps>``, ``@auto`` and ``@auto:CAP``, in a few words."""
    until = until_learned_names()
    steps_only = sorted(set(budgeted_names()) - set(until))
    bases = [m for m in until if "-" not in m]
    out = (
        f"<id>@<steps>, <id>@auto and <id>@auto:CAP for {', '.join(bases)} and their variants "
        f"({', '.join(f'{b}-*' for b in bases)})"
    )
    return out + (f"; <id>@<steps> for {', '.join(steps_only)}" if steps_only else "")


def make_tasks(spec: ExperimentSpec, worlds: dict[str, World]) -> list[Task]:
    """Every (world, method, run) of the spec, the most expensive first."""
    tasks = [
        Task(ref, worlds[ref].name, m, r, run_seed(spec.seed, worlds[ref].name, r))
        for ref in spec.worlds
        for m in spec.methods
        for r in range(spec.runs)
    ]
    tasks.sort(key=lambda t: -_cost(t.method, t.world))
    return tasks


# ------------------------------------------------------------------------------ driver
def run_experiment(
    spec: ExperimentSpec, log: Callable[[str], None] | None = None
) -> list[dict[str, Any]]:
    """Run (or resume) an experiment and write its results; returns the result rows.

    Raises:
        UnknownNameError: an unknown world or method.
        ConfigError: bad settings, or an existing ``runs.jsonl`` without ``resume``/``overwrite``,
            or a resume with another seed.
    """
    log = log or (lambda msg: print(msg, file=sys.stderr))
    worlds = resolve_worlds(spec.worlds)
    check_methods(spec.methods)
    out = spec.out
    out.mkdir(parents=True, exist_ok=True)
    runs_path = out / RUNS_FILE
    previous, prior_elapsed = previous_runs(out, spec.seed, spec.resume, spec.overwrite)
    tasks = make_tasks(spec, worlds)
    done = done_runs(previous, {t.key: t for t in tasks}, runs_path)
    todo = [t for t in tasks if t.key not in done]
    if previous:
        log(f"resuming {out}: {len(done)} of {len(tasks)} runs already done")
    meta = run_meta(spec)
    t0 = time.perf_counter()
    writer = RunsWriter(runs_path)
    bar = _progress(len(tasks), len(done), spec.progress)
    try:
        if spec.scheduler:
            from . import cluster
        for rec in (
            cluster.iterate(todo, spec.scheduler, log)
            if spec.scheduler
            else _iterate(todo, spec.jobs)
        ):
            writer.write(rec)
            done[(rec["world"], rec["method"], rec["run"])] = rec
            if bar is not None:
                bar.set_postfix_str(
                    f"{rec['world']}/{rec['method']}#{rec['run']} {rec['status']}", refresh=False
                )
                bar.update(1)
    finally:
        writer.close()
        if bar is not None:
            bar.close()
        meta["elapsed_seconds"] = prior_elapsed + (time.perf_counter() - t0)
        meta["this_session_seconds"] = time.perf_counter() - t0
        meta["finished_runs"] = len(done)
        meta["total_runs"] = len(tasks)
        (out / META_FILE).write_text(json.dumps(meta, indent=1) + "\n", encoding="utf-8")
    records = [done[t.key] for t in sorted(tasks, key=lambda t: (t.world, t.method, t.run))]
    labels = [worlds[ref].name for ref in spec.worlds]
    errors = [r for r in records if r["status"] == "error"]
    if errors:
        log(
            f"{len(errors)} run(s) raised; first: "
            f"{errors[0]['world']}/{errors[0]['method']}#{errors[0]['run']}: "
            f"{errors[0]['message']}"
        )
    return write_all(records, labels, spec.methods, out, meta)


def _progress(total: int, initial: int, enabled: bool):
    if not enabled:
        return None
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        return None
    return tqdm(
        total=total, initial=initial, desc="runs", unit="run", dynamic_ncols=True, file=sys.stderr
    )


def _iterate(tasks: list[Task], jobs: int):
    """Yield the record of every task as it finishes."""
    if not tasks:
        return
    if jobs == 1:
        init_worker()
        for t in tasks:
            yield execute_task(t)
        return
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")  # inherited by the workers: one core per job
    ctx = multiprocessing.get_context("spawn")
    pool = cf.ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=init_worker)
    try:
        futures = [pool.submit(execute_task, t) for t in tasks]
        for fut in cf.as_completed(futures):
            yield fut.result()
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    else:
        pool.shutdown(wait=True)
