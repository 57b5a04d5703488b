"""Aggregate run records into the results table and write it as JSON, CSV, Markdown and PNG."""

from __future__ import annotations

import csv
import json
import math
import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from .paper import PAPER_LABELS, paper_cell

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


def wilson_interval(successes: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """The Wilson score interval for a binomial proportion (95 % by default).

    ``(0.0, 1.0)`` when ``n == 0``.
    """
    if n <= 0:
        return 0.0, 1.0
    if not 0 <= successes <= n:
        raise ValueError(f"successes={successes} outside 0..{n}")
    p = successes / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / denom
    low, high = max(0.0, centre - half), min(1.0, centre + half)
    if successes == 0:
        low = 0.0
    if successes == n:
        high = 1.0
    return low, high


def _mean(xs: Sequence[float]) -> float | None:
    return sum(xs) / len(xs) if xs else None


def _median(xs: Sequence[float]) -> float | None:
    if not xs:
        return None
    ys, k = sorted(xs), len(xs) // 2
    return ys[k] if len(ys) % 2 else (ys[k - 1] + ys[k]) / 2


def _std(xs: Sequence[float]) -> float | None:
    """Population standard deviation (the paper prints 0.0 for a single run)."""
    if not xs:
        return None
    m = sum(xs) / len(xs)
    return math.sqrt(sum((x - m) ** 2 for x in xs) / len(xs))


def aggregate(
    records: Iterable[dict[str, Any]], worlds: Sequence[str], methods: Sequence[str]
) -> list[dict[str, Any]]:
    """One row per (world, method), in the given order, from run records (``runs.jsonl`` lines).

    Steps statistics are over the successful runs only (as the paper reports them); times are
    means per run over all runs.
    """
    cells: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in records:
        cells.setdefault((r["world"], r["method"]), []).append(r)
    rows: list[dict[str, Any]] = []
    for world in worlds:
        oracle_steps = [
            r["steps"] for r in cells.get((world, "oracle"), []) if r["status"] == "success"
        ]
        oracle_mean = _mean(oracle_steps)
        for method in methods:
            rs = sorted(cells.get((world, method), []), key=lambda r: r["run"])
            n = len(rs)
            ok = [r for r in rs if r["status"] == "success"]
            steps = [float(r["steps"]) for r in ok]
            low, high = wilson_interval(len(ok), n)
            paper = paper_cell(method, world)
            mean = _mean(steps)
            base, _, budget = method.partition("@")
            rows.append(
                {
                    "world": world,
                    "method": method,
                    "method_base": base,
                    "train_budget": int(budget) if budget.isdigit() else None,
                    "runs": n,
                    "successes": len(ok),
                    "success_rate": len(ok) / n if n else None,
                    "success_ci95": [low, high],
                    "steps_mean": mean,
                    "steps_std": _std(steps),
                    "steps_min": min(steps) if steps else None,
                    "steps_max": max(steps) if steps else None,
                    "oracle_steps_mean": oracle_mean,
                    "steps_vs_oracle": (mean / oracle_mean)
                    if mean is not None and oracle_mean
                    else None,
                    "train_steps": _mean([float(r.get("train_steps", 0)) for r in rs]),
                    "train_steps_median": _median([float(r.get("train_steps", 0)) for r in rs]),
                    # why each run's training ended (the MEP methods: budget, learned, cancelled)
                    "train_stops": _counts(r.get("extra", {}).get("train_stop") for r in rs),
                    "train_learned": sum(
                        1 for r in rs if r.get("extra", {}).get("train_stop") == "learned"
                    ),
                    # the mean share of actions whose learned condition is exactly the true one
                    # (model_compare)
                    "exact_share": _mean(
                        [
                            float(r["extra"]["exact_share"])
                            for r in rs
                            if r.get("extra", {}).get("exact_share") is not None
                        ]
                    ),
                    "train_seconds": _mean([float(r.get("train_seconds", 0.0)) for r in rs]),
                    "plan_seconds": _mean([float(r.get("plan_seconds", 0.0)) for r in rs]),
                    "run_seconds": _mean([float(r.get("wall_seconds", 0.0)) for r in rs]),
                    "errors": sum(1 for r in rs if r["status"] == "error"),
                    "gave_up": sum(1 for r in rs if r["status"] == "gave_up"),
                    "paper_success_rate": paper[0] if paper else None,
                    "paper_steps_mean": paper[1] if paper else None,
                    "paper_steps_std": paper[2] if paper else None,
                }
            )
    return rows


def _counts(values: Iterable[Any]) -> dict[str, int]:
    out: dict[str, int] = {}
    for v in values:
        if v:
            out[str(v)] = out.get(str(v), 0) + 1
    return dict(sorted(out.items()))


# ------------------------------------------------------------------------------ writers
def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def write_json(rows: list[dict[str, Any]], path: Path) -> None:
    """``results.json``: the list of rows."""
    _atomic_write(path, json.dumps(rows, indent=1) + "\n")


def write_csv(rows: list[dict[str, Any]], path: Path) -> None:
    """``results.csv``: one line per row, :data:`CSV_COLUMNS`."""
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", encoding="utf-8", newline="") as f:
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
    os.replace(tmp, path)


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
            "Success = goal reached within the world's episode length (95% Wilson interval in brackets); steps = "
            "primitive actions of the successful runs, mean ± population std (as the paper reports them)."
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
            ours = f"**{_pct(r['success_rate'])}** [{100 * lo:.0f}-{100 * hi:.0f}], {_steps(r['steps_mean'], r['steps_std'])}"
            if r["paper_success_rate"] is not None:
                ours += f" — *{_pct(r['paper_success_rate'])}, {_steps(r['paper_steps_mean'], r['paper_steps_std'])}*"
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
                "| method | runs | success [95% CI] | paper | steps | paper steps | steps / oracle | train steps "
                "(median) | conditions exact | train s/run | plan s/run | errors |"
            ),
            "|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for m in methods:
            r = by.get((w, m))
            if r is None:
                continue
            lo, hi = r["success_ci95"]
            ratio = "-" if r["steps_vs_oracle"] is None else f"{r['steps_vs_oracle']:.2f}"
            out.append(
                f"| {_label(m)} | {r['runs']} | {_pct(r['success_rate'])} [{100 * lo:.0f}-{100 * hi:.0f}] | "
                f"{_pct(r['paper_success_rate'])} | {_steps(r['steps_mean'], r['steps_std'])} | "
                f"{_steps(r['paper_steps_mean'], r['paper_steps_std']) if r['paper_success_rate'] is not None else '-'} | "
                f"{ratio} | {_train_steps(r)} | {_pct(r.get('exact_share'))} | {_secs(r['train_seconds'])} | "
                f"{_secs(r['plan_seconds'])} | {r['errors']} |"
            )
        out.append("")
    return "\n".join(out) + "\n"


def write_markdown(
    rows: list[dict[str, Any]],
    worlds: Sequence[str],
    methods: Sequence[str],
    path: Path,
    meta: dict[str, Any] | None = None,
) -> None:
    """Write :func:`render_markdown` to ``path``."""
    _atomic_write(path, render_markdown(rows, worlds, methods, meta))


def write_png(
    rows: list[dict[str, Any]], worlds: Sequence[str], methods: Sequence[str], path: Path
) -> None:
    """``results.png``: success (with Wilson intervals) and steps per method, one column per world.

    The paper's values are drawn as black diamonds, the oracle's mean steps as a dashed line.
    """
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    by = {(r["world"], r["method"]): r for r in rows}
    ncol = max(1, len(worlds))
    fig, axes = plt.subplots(2, ncol, figsize=(3.2 * ncol + 1, 6.4), squeeze=False)
    xs = list(range(len(methods)))
    colours = plt.get_cmap("tab10")
    for j, w in enumerate(worlds):
        ax_s, ax_t = axes[0][j], axes[1][j]
        for i, m in enumerate(methods):
            r = by.get((w, m))
            if r is None or not r["runs"]:
                continue
            rate = r["success_rate"] or 0.0
            lo, hi = r["success_ci95"]
            ax_s.bar(
                i,
                100 * rate,
                color=colours(i % 10),
                yerr=[[100 * (rate - lo)], [100 * (hi - rate)]],
                capsize=3,
            )
            if r["paper_success_rate"] is not None:
                ax_s.plot(i, 100 * r["paper_success_rate"], "kD", markersize=4)
            if r["steps_mean"] is not None:
                ax_t.bar(
                    i, r["steps_mean"], color=colours(i % 10), yerr=r["steps_std"] or 0.0, capsize=3
                )
            if r["paper_steps_mean"] is not None:
                ax_t.plot(i, r["paper_steps_mean"], "kD", markersize=4)
        o = by.get((w, "oracle"))
        if o and o["steps_mean"] is not None:
            ax_t.axhline(o["steps_mean"], color="grey", linestyle="--", linewidth=1)
        ax_s.set_title(w)
        ax_s.set_ylim(0, 105)
        for ax in (ax_s, ax_t):
            ax.set_xticks(xs)
            ax.set_xticklabels(methods, rotation=60, ha="right", fontsize=7)
        if j == 0:
            ax_s.set_ylabel("success % (95% Wilson CI)")
            ax_t.set_ylabel("steps of successful runs")
    fig.suptitle(
        "mep experiment (bars: ours; black diamonds: seed paper Table 2; dashed: oracle steps)",
        fontsize=9,
    )
    fig.tight_layout()
    tmp = path.with_name(path.stem + ".tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)


def curve_rows(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows of methods given a training budget (``<id>@<steps>``), for the learning curve."""
    return [r for r in rows if r.get("train_budget")]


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
        + "\n\nCells: successes/runs [Wilson 95 % interval, %], mean steps of the successful runs / "
        "the oracle's.\n"
    )


def write_curve_png(rows: list[dict[str, Any]], worlds: Sequence[str], path: Path) -> None:
    """``learning_curve.png``: success and steps/oracle against training steps (log x), one line per
    method."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    cr = curve_rows(rows)
    bases = list(dict.fromkeys(r["method_base"] for r in cr))
    by = {(r["world"], r["method"]): r for r in rows}
    ncol = max(1, len(worlds))
    fig, axes = plt.subplots(2, ncol, figsize=(3.2 * ncol + 1, 6.0), squeeze=False)
    for j, w in enumerate(worlds):
        ax_s, ax_r = axes[0][j], axes[1][j]
        for k, base in enumerate(bases):
            pts = sorted(
                (r["train_budget"], r) for r in cr if r["world"] == w and r["method_base"] == base
            )
            if not pts:
                continue
            xs = [n for n, _ in pts]
            ax_s.plot(
                xs,
                [100 * (r["success_rate"] or 0.0) for _, r in pts],
                "o-",
                label=base,
                color=f"C{k}",
            )
            ax_s.fill_between(
                xs,
                [100 * r["success_ci95"][0] for _, r in pts],
                [100 * r["success_ci95"][1] for _, r in pts],
                alpha=0.15,
                color=f"C{k}",
            )
            rp = [(n, r["steps_vs_oracle"]) for n, r in pts if r["steps_vs_oracle"] is not None]
            if rp:
                ax_r.plot([n for n, _ in rp], [v for _, v in rp], "o-", label=base, color=f"C{k}")
        rnd = by.get((w, "random"))
        if rnd and rnd["runs"]:
            ax_s.axhline(
                100 * (rnd["success_rate"] or 0.0), color="grey", linestyle=":", label="random"
            )
        ax_r.axhline(1.0, color="grey", linestyle="--", linewidth=1)
        budgets = sorted({r["train_budget"] for r in cr})
        for ax in (ax_s, ax_r):
            ax.set_xscale("log")
            ax.minorticks_off()
            ax.set_xticks(budgets)
            ax.set_xticklabels([f"{n:,}" for n in budgets], rotation=45, fontsize=7)
            ax.set_xlabel("training steps")
        ax_s.set_title(w)
        ax_s.set_ylim(0, 105)
        if j == 0:
            ax_s.set_ylabel("success % (95% Wilson band)")
            ax_r.set_ylabel("steps / oracle (successful runs)")
            ax_s.legend(fontsize=7)
    fig.suptitle("learning curve: the same primitive-step budget for every method", fontsize=9)
    fig.tight_layout()
    tmp = path.with_name(path.stem + ".tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)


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
        _atomic_write(out / "learning_curve.md", render_curve_markdown(rows, worlds))
        write_curve_png(rows, worlds, out / "learning_curve.png")
    return rows
