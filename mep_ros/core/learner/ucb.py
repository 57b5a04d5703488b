"""The UCB arm score of the paper's eq. (5), as a pure function and in vectorised form."""

from __future__ import annotations

import math

import numpy as np


def ucb_score(p: float, n_s: int, n_t: int, length: int, total_n_t: int, gamma: float) -> float:
    """Eq. (5): ``p * n_s / (length * n_t) + gamma * sqrt(ln(total_n_t) / n_t)``.

    Args:
        p: the arm's predicted success probability at the current state.
        n_s: the arm's past successes.
        n_t: the arm's past tries; an untried arm (``n_t == 0``) scores ``inf``.
        length: the number of elements of the arm (``||arm||``).
        total_n_t: the sum of ``n_t`` over the skill's arms.
        gamma: the exploration weight.

    Returns:
        The score; ``inf`` for an untried arm. ``ln(total_n_t)`` is taken as 0 when
        ``total_n_t <= 1`` (no evidence yet to spread).
    """
    if n_t <= 0:
        return math.inf
    bonus = gamma * math.sqrt(math.log(total_n_t) / n_t) if total_n_t > 1 else 0.0
    return p * n_s / (length * n_t) + bonus


def ucb_scores(
    p: np.ndarray, n_s: np.ndarray, n_t: np.ndarray, length: np.ndarray, gamma: float
) -> np.ndarray:
    """:func:`ucb_score` for every arm of one skill (``total_n_t`` is the sum of ``n_t``)."""
    n_t = np.asarray(n_t, dtype=float)
    total = float(n_t.sum())
    log_total = math.log(total) if total > 1 else 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        s = p * n_s / (length * n_t) + gamma * np.sqrt(log_total / n_t)
    s[n_t <= 0] = np.inf
    return s
