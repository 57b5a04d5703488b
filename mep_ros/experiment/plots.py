"""The results table as pictures: ``results.png`` (success and steps per method and world) and
``learning_curve.png`` (against training steps); matplotlib, imported when drawing."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..core.safe_files import atomic_file
from .table import curve_rows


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
    _save(fig, path)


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
    _save(fig, path)


def _save(fig: Any, path: Path) -> None:
    """Save ``fig`` as ``path`` through a temporary file beside it, then close it."""
    import matplotlib.pyplot as plt

    try:
        with atomic_file(path, "wb") as f:
            fig.savefig(f, format=path.suffix.lstrip(".") or "png", dpi=110)
    finally:
        plt.close(fig)
