"""Many arms' success models evaluated at one state with a few numpy operations.

:class:`BatchPredictor` stacks the support vectors of every SVM, uses a Hamming-distance RBF kernel
on binary states and a vectorised Platt sigmoid, and evaluates logistic models as one matrix
product; the models themselves are :mod:`.models`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .models import BetaModel, LogisticModel, Model, SvmPlattModel


class BatchPredictor:
    """P(success | x) of many arms at once, from their fitted models (or a constant each).

    Built once per set of models (the agent caches one per skill and rebuilds it when an arm's
    model changes); :meth:`predict` costs a handful of numpy calls however many arms there are.
    Entries are a fitted model or a float (the count fallback).
    """

    def __init__(self, entries: Sequence[Model | float], n_features: int) -> None:
        k = len(entries)
        self.k = k
        self.const = np.full(k, np.nan)
        sv_rows: list[np.ndarray] = []
        sv_coef: list[np.ndarray] = []
        sv_gamma: list[np.ndarray] = []
        sv_seg: list[np.ndarray] = []
        self.svm_idx: list[int] = []
        svm_int, svm_a, svm_b = [], [], []
        lr_idx, lr_w, lr_b = [], [], []
        for i, e in enumerate(entries):
            if isinstance(e, (int, float)):
                self.const[i] = float(e)
            elif isinstance(e, SvmPlattModel):
                if e.constant_ is not None:
                    self.const[i] = e.constant_
                    continue
                self.svm_idx.append(i)
                j = len(self.svm_idx) - 1
                sv_rows.append(e.support_vectors_)
                sv_coef.append(e.dual_coef_)
                sv_gamma.append(np.full(len(e.dual_coef_), e.gamma_))
                sv_seg.append(np.full(len(e.dual_coef_), j, dtype=np.int64))
                svm_int.append(e.intercept_)
                svm_a.append(e.platt_a_)
                svm_b.append(e.platt_b_)
            elif isinstance(e, LogisticModel):
                lr_idx.append(i)
                lr_w.append(e.coef_)
                lr_b.append(e.intercept_)
            elif isinstance(e, BetaModel):
                self.const[i] = e.p_
            else:  # pragma: no cover - programming error
                raise TypeError(f"BatchPredictor: unsupported entry {e!r}")
        self.sv = np.concatenate(sv_rows) if sv_rows else np.zeros((0, n_features), dtype=np.uint8)
        self.sv_coef = np.concatenate(sv_coef) if sv_coef else np.zeros(0)
        self.sv_gamma = np.concatenate(sv_gamma) if sv_gamma else np.zeros(0)
        self.sv_seg = np.concatenate(sv_seg) if sv_seg else np.zeros(0, dtype=np.int64)
        self.svm_idx_arr = np.array(self.svm_idx, dtype=np.int64)
        self.svm_int = np.array(svm_int)
        self.svm_a = np.array(svm_a)
        self.svm_b = np.array(svm_b)
        self.lr_idx = np.array(lr_idx, dtype=np.int64)
        self.lr_w = np.array(lr_w).reshape(len(lr_idx), n_features)
        self.lr_b = np.array(lr_b)

    def predict(self, x: np.ndarray) -> np.ndarray:
        """Success probabilities ``(k,)`` of every entry at one 0/1 state row ``x``."""
        p = self.const.copy()
        if len(self.svm_idx):
            ham = (self.sv != x).sum(axis=1)
            contrib = np.exp(-self.sv_gamma * ham) * self.sv_coef
            f = (
                np.bincount(self.sv_seg, weights=contrib, minlength=len(self.svm_idx))
                + self.svm_int
            )
            p[self.svm_idx_arr] = 1.0 / (1.0 + np.exp(self.svm_a * f + self.svm_b))
        if len(self.lr_idx):
            z = self.lr_w @ x.astype(float) + self.lr_b
            p[self.lr_idx] = 1.0 / (1.0 + np.exp(-z))
        return p
