"""The experiment harness behind ``mep experiment``: runs, seeds, resume, and the results table.

Files:

- :mod:`.runner`: :class:`ExperimentSpec`, the tasks of a spec and :func:`run_experiment` (in
  parallel over local processes, resumable from ``runs.jsonl``);
- :mod:`.records`: the folder's ``runs.jsonl`` (read back to resume) and ``meta.json``;
- :mod:`.worker`: one task (world, method, run) run into its record, in whichever process;
- :mod:`.cluster`: the same tasks on a Dask cluster (``--scheduler``);
- :mod:`.table`: run records aggregated into the results table (one row per world and method);
- :mod:`.report`: the results files (JSON, CSV), with :mod:`.markdown` and :mod:`.plots`;
- :mod:`.paper`: the seed paper's Table 2, to compare with;
- :mod:`.goals`: goals never trained, planned over the learned model vs composed of skills;
- :mod:`.pddl_suite`: PDDLGym problems fetched and grounded into worlds.
"""

from __future__ import annotations

from .markdown import render_markdown
from .paper import PAPER_LABELS, PAPER_METHODS, PAPER_TABLE2, PAPER_WORLDS, paper_cell
from .records import read_runs
from .report import write_all
from .runner import (
    DEFAULT_METHODS,
    DEFAULT_RUNS,
    DEFAULT_WORLDS,
    QUICK_METHODS,
    ExperimentSpec,
    make_tasks,
    run_experiment,
    run_seed,
)
from .table import aggregate, wilson_interval
from .worker import Task, execute_task

__all__ = [
    "DEFAULT_METHODS",
    "DEFAULT_RUNS",
    "DEFAULT_WORLDS",
    "PAPER_LABELS",
    "PAPER_METHODS",
    "PAPER_TABLE2",
    "PAPER_WORLDS",
    "QUICK_METHODS",
    "ExperimentSpec",
    "Task",
    "aggregate",
    "execute_task",
    "make_tasks",
    "paper_cell",
    "read_runs",
    "render_markdown",
    "run_experiment",
    "run_seed",
    "wilson_interval",
    "write_all",
]
