"""``mep report RUN_DIR``: write (again) the HTML report of a run from its folder (results.json,
bag, library)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``mep report``."""
    p = sub.add_parser(
        "report",
        help="write the HTML report of a run folder (runs/<ts>/report.html)",
        description="Write RUN_DIR/report.html (or --out): the run's parameters, training over "
        "time, "
        "the evaluation table, each episode as a strip of steps, the learned model graph "
        "and links to the bag and the library; one self-contained file. See docs/report.md.",
    )
    p.add_argument(
        "run_dir",
        metavar="RUN_DIR",
        help="a folder written by mep run / mep serve (results.json, bag/), or a bag folder on "
        "its own",
    )
    p.add_argument("--out", help="the HTML file to write (default RUN_DIR/report.html)")
    p.set_defaults(func=cmd_report)


def cmd_report(args: argparse.Namespace) -> int:
    from ..report.page import write_page
    from ..report.run_data import run_data

    data = run_data(args.run_dir)
    out = write_page(data, Path(args.out) if args.out else Path(args.run_dir) / "report.html")
    n = len((data.get("results") or {}).get("episodes") or [])
    g = data.get("graph") or {}
    print(
        f"wrote {out}: {n} episode(s), {len(data['strips'])} strip(s), {len(data['training'])} "
        f"training point(s)" + (f"; model graph not drawn: {g['error']}" if "error" in g else ""),
        file=sys.stderr,
    )
    return 0
