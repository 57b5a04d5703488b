"""The results table: run records (``runs.jsonl`` lines) aggregated into one row per (world,
method), success with its Wilson interval, steps over the successful runs."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

from .paper import paper_cell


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
                    # failed runs that ended where the true world no longer reaches the goal (noise
                    # or an irreversible step cut it off: no agent could have succeeded from there)
                    "cut_off": sum(
                        1 for r in rs if r.get("extra", {}).get("goal_reachable_at_end") is False
                    ),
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


def curve_rows(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows of methods given a training budget (``<id>@<steps>``), for the learning curve."""
    return [r for r in rows if r.get("train_budget")]


def suite_summary(rows: Sequence[dict[str, Any]], methods: Sequence[str]) -> list[dict[str, Any]]:
    """Per method, over the generated (``deep_s*``) worlds: pooled success with its Wilson interval
    and steps vs the oracle.

    ``steps_ratio`` is the mean over worlds of (method's mean steps / oracle's mean steps), over
    the worlds where both succeeded at least once; ``pooled_ratio`` is total steps over total oracle
    steps there.
    """
    out = []
    deep = [r for r in rows if str(r["world"]).startswith("deep_s")]
    if not deep:
        return out
    for m in methods:
        rs = [r for r in deep if r["method"] == m]
        k = sum(r["successes"] for r in rs)
        n = sum(r["runs"] for r in rs)
        ratios = [
            r["steps_mean"] / r["oracle_steps_mean"]
            for r in rs
            if r["steps_mean"] is not None and r.get("oracle_steps_mean")
        ]
        num = sum(
            r["steps_mean"]
            for r in rs
            if r["steps_mean"] is not None and r.get("oracle_steps_mean")
        )
        den = sum(
            r["oracle_steps_mean"]
            for r in rs
            if r["steps_mean"] is not None and r.get("oracle_steps_mean")
        )
        lo, hi = wilson_interval(k, n)
        out.append(
            {
                "method": m,
                "worlds": len(rs),
                "successes": k,
                "runs": n,
                "success_ci95": [lo, hi],
                "steps_ratio": sum(ratios) / len(ratios) if ratios else None,
                "pooled_ratio": num / den if den else None,
            }
        )
    return out
