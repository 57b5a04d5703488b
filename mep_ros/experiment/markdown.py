"""The results table as Markdown: ``results.md`` (ours beside the paper's Table 2, then details
per world) and ``learning_curve.md``."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from .paper import PAPER_LABELS
from .table import curve_rows


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:.0f}%"


def _steps(mean: float | None, std: float | None) -> str:
    if mean is None:
        return "--"
    return f"{mean:.1f}" if std is None else f"{mean:.1f} ± {std:.1f}"


def _secs(x: float | None) -> str:
    if x is None:
        return "-"
    return f"{x:.3f}" if x < 1 else f"{x:.2f}" if x < 100 else f"{x:.0f}"


def _train_steps(r: dict[str, Any]) -> str:
    """The median training steps of a row, and its runs' stop reasons when one stopped before its
    budget."""
    if not r.get("train_steps_median"):
        return "-"
    stops = r.get("train_stops") or {}
    why = ", ".join(f"{k} {v}" for k, v in stops.items()) if set(stops) - {"budget"} else ""
    return f"{r['train_steps_median']:,.0f}" + (f" ({why})" if why else "")


def _label(method: str) -> str:
    return PAPER_LABELS.get(method, method)


def render_markdown(
    rows: list[dict[str, Any]],
    worlds: Sequence[str],
    methods: Sequence[str],
    meta: dict[str, Any] | None = None,
) -> str:
    """``results.md``: our table in the paper's layout, the paper's Table 2 beside it, then
    details."""
    meta = meta or {}
    by = {(r["world"], r["method"]): r for r in rows}
    out: list[str] = ["# Experiment results", ""]
    if meta.get("command"):
        out += ["Command:", "", "```", str(meta["command"]), "```", ""]
    facts = []
    for key, label in (
        ("runs", "runs per cell"),
        ("seed", "seed"),
        ("jobs", "jobs"),
        ("elapsed_seconds", "wall time (s)"),
        ("started", "started"),
        ("host", "host"),
        ("git_commit", "code"),
    ):
        if meta.get(key) is not None:
            v = meta[key]
            facts.append(f"{label}: {v:.0f}" if isinstance(v, float) else f"{label}: {v}")
    if facts:
        out += ["; ".join(facts) + ".", ""]
    if meta.get("git_modified"):
        out += [
            "Uncommitted changes in the working tree during the run: "
            + ", ".join(meta["git_modified"])
            + ".",
            "",
        ]
    out += [
        (
            "Success = goal reached within the world's episode length (95% Wilson interval in "
            "brackets); steps = "
            "primitive actions of the successful runs, mean ± population std (as the paper "
            "reports them)."
        ),
        "",
        "## Ours vs the paper's Table 2",
        "",
        "Each cell: **ours** success [95% CI], steps — *paper* success, steps.",
        "",
    ]
    out.append("| method | " + " | ".join(worlds) + " |")
    out.append("|---|" + "---|" * len(worlds))
    for m in methods:
        cells = []
        for w in worlds:
            r = by.get((w, m))
            if r is None or not r["runs"]:
                cells.append("-")
                continue
            lo, hi = r["success_ci95"]
            steps = _steps(r["steps_mean"], r["steps_std"])
            ours = f"**{_pct(r['success_rate'])}** [{100 * lo:.0f}-{100 * hi:.0f}], {steps}"
            if r["paper_success_rate"] is not None:
                paper_steps = _steps(r["paper_steps_mean"], r["paper_steps_std"])
                ours += f" — *{_pct(r['paper_success_rate'])}, {paper_steps}*"
            cells.append(ours)
        out.append(f"| {_label(m)} | " + " | ".join(cells) + " |")
    out.append("")
    oracle = [by.get((w, "oracle")) for w in worlds]
    if any(o and o["steps_mean"] is not None for o in oracle):
        out.append(
            "Oracle steps (shortest plans re-planned under noise; the floor on steps): "
            + ", ".join(
                f"{w} {_steps(o['steps_mean'], o['steps_std'])}"
                for w, o in zip(worlds, oracle)
                if o and o["runs"]
            )
            + "."
        )
        out.append("")
    out += ["## Details per world", ""]
    for w in worlds:
        out += [
            f"### {w}",
            "",
            (
                "| method | runs | success [95% CI] | paper | steps | paper steps | steps / oracle "
                "| train steps (median) | conditions exact | train s/run | plan s/run | errors |"
            ),
            "|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for m in methods:
            r = by.get((w, m))
            if r is None:
                continue
            lo, hi = r["success_ci95"]
            ratio = "-" if r["steps_vs_oracle"] is None else f"{r['steps_vs_oracle']:.2f}"
            paper_steps = (
                _steps(r["paper_steps_mean"], r["paper_steps_std"])
                if r["paper_success_rate"] is not None
                else "-"
            )
            out.append(
                f"| {_label(m)} | {r['runs']} | {_pct(r['success_rate'])} "
                f"[{100 * lo:.0f}-{100 * hi:.0f}] | "
                f"{_pct(r['paper_success_rate'])} | {_steps(r['steps_mean'], r['steps_std'])} | "
                f"{paper_steps} | {ratio} | {_train_steps(r)} | {_pct(r.get('exact_share'))} | "
                f"{_secs(r['train_seconds'])} | {_secs(r['plan_seconds'])} | {r['errors']} |"
            )
        out.append("")
    return "\n".join(out) + "\n"


def render_curve_markdown(rows: list[dict[str, Any]], worlds: Sequence[str]) -> str:
    """The learning curve as a table: one row per (method, budget), per world success [Wilson 95 %]
    and steps/oracle."""
    cr = curve_rows(rows)
    by = {(r["world"], r["method"]): r for r in rows}
    methods = list(dict.fromkeys((r["method_base"], r["train_budget"]) for r in cr))
    methods.sort(key=lambda m: (m[0], m[1]))
    head = "| method | training steps | " + " | ".join(worlds) + " |"
    lines = [head, "|---|---|" + "---|" * len(worlds)]
    for base, n in methods:
        cells = []
        for w in worlds:
            r = by.get((w, f"{base}@{n}"))
            if r is None or not r["runs"]:
                cells.append("-")
                continue
            lo, hi = r["success_ci95"]
            ratio = "" if r["steps_vs_oracle"] is None else f", {r['steps_vs_oracle']:.2f}x"
            cells.append(f"{r['successes']}/{r['runs']} [{100 * lo:.0f}-{100 * hi:.0f}]{ratio}")
        lines.append(f"| {base} | {n:,} | " + " | ".join(cells) + " |")
    for ref in ("random",):
        cells = []
        for w in worlds:
            r = by.get((w, ref))
            cells.append("-" if r is None or not r["runs"] else f"{r['successes']}/{r['runs']}")
        if any(c != "-" for c in cells):
            lines.append(f"| {ref} | - | " + " | ".join(cells) + " |")
    return (
        "\n".join(lines)
        + "\n\nCells: successes/runs [Wilson 95 % interval, %], mean steps of the successful runs "
        "/ "
        "the oracle's.\n"
    )
