"""The results files of an experiment, written from its run records: ``results.json``, ``.csv``,
``.md``, ``.png`` and, for methods given a training budget, the learning curve.

The table itself: :mod:`.table`; its Markdown: :mod:`.markdown`; its pictures: :mod:`.plots`.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..core.safe_files import atomic_file, atomic_write
from .markdown import render_curve_markdown, render_markdown
from .plots import write_curve_png, write_png
from .table import aggregate, curve_rows

#: Columns of ``results.csv`` (and the scalar keys of every ``results.json`` row).
CSV_COLUMNS = [
    "world",
    "method",
    "runs",
    "successes",
    "success_rate",
    "success_ci95_low",
    "success_ci95_high",
    "steps_mean",
    "steps_std",
    "steps_min",
    "steps_max",
    "steps_vs_oracle",
    "oracle_steps_mean",
    "train_steps",
    "train_seconds",
    "plan_seconds",
    "run_seconds",
    "errors",
    "gave_up",
    "paper_success_rate",
    "paper_steps_mean",
    "paper_steps_std",
    "method_base",
    "train_budget",
    "train_steps_median",
    "train_learned",
    "exact_share",
]


def write_json(rows: list[dict[str, Any]], path: Path) -> None:
    """``results.json``: the list of rows."""
    atomic_write(path, json.dumps(rows, indent=1) + "\n")


def write_csv(rows: list[dict[str, Any]], path: Path) -> None:
    """``results.csv``: one line per row, :data:`CSV_COLUMNS`."""
    with atomic_file(path, newline="") as f:
        w = csv.DictWriter(f, fieldnames=CSV_COLUMNS)
        w.writeheader()
        for r in rows:
            flat = {k: r.get(k) for k in CSV_COLUMNS}
            flat["success_ci95_low"], flat["success_ci95_high"] = r["success_ci95"]
            w.writerow(
                {
                    k: ("" if v is None else (f"{v:.6g}" if isinstance(v, float) else v))
                    for k, v in flat.items()
                }
            )


def write_markdown(
    rows: list[dict[str, Any]],
    worlds: Sequence[str],
    methods: Sequence[str],
    path: Path,
    meta: dict[str, Any] | None = None,
) -> None:
    """Write :func:`render_markdown` to ``path``."""
    atomic_write(path, render_markdown(rows, worlds, methods, meta))


def write_all(
    records: list[dict[str, Any]],
    worlds: Sequence[str],
    methods: Sequence[str],
    out: Path,
    meta: dict[str, Any] | None = None,
) -> list[dict[str, Any]]:
    """Aggregate and write ``results.{json,csv,md,png}`` into ``out``; returns the rows."""
    rows = aggregate(records, worlds, methods)
    write_json(rows, out / "results.json")
    write_csv(rows, out / "results.csv")
    write_markdown(rows, worlds, methods, out / "results.md", meta)
    write_png(rows, worlds, methods, out / "results.png")
    if curve_rows(rows):
        atomic_write(out / "learning_curve.md", render_curve_markdown(rows, worlds))
        write_curve_png(rows, worlds, out / "learning_curve.png")
    return rows
