"""The experiment harness behind ``mep experiment``: runs, seeds, resume, and the results table."""

from __future__ import annotations

from .paper import PAPER_LABELS, PAPER_METHODS, PAPER_TABLE2, PAPER_WORLDS, paper_cell
from .report import aggregate, render_markdown, wilson_interval, write_all
from .runner import (
    DEFAULT_METHODS,
    DEFAULT_RUNS,
    DEFAULT_WORLDS,
    QUICK_METHODS,
    ExperimentSpec,
    make_tasks,
    read_runs,
    run_experiment,
    run_seed,
)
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
