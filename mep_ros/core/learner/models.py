"""Success models P(success | state) of one (skill, arm), behind one scikit-learn-style interface.

Every model follows the estimator contract: ``__init__`` stores hyperparameters only, ``fit(X, y)``
returns ``self``, learned attributes end in ``_``, ``predict_proba(X)`` returns an ``(n, 2)``
array (columns: failure, success), and ``random_state`` is accepted. States are 0/1 rows.

- :class:`SvmPlattModel` (``"svm"``, the paper's): an RBF-kernel :class:`sklearn.svm.SVC` and our
  own Platt sigmoid fitted on its decision values by maximum likelihood (Newton's method with
  backtracking, Platt's smoothed targets, Lin, Lin & Weng 2007), with the slope constrained so
  that a higher SVM score never means a lower success probability. ``SVC(probability=True)`` is
  deliberately not used (deprecated in scikit-learn 1.9, and inverted on tiny sets).
- :class:`LogisticModel` (``"logistic"``): L2-regularised logistic regression.
- :class:`BetaModel` (``"beta"``): the Beta(1, 1) posterior mean of the dataset, state-free.

All three fall back to the smoothed rate ``(n1 + 1) / (n + 2)`` when fitted on one class.
Many arms' models at one state at once: :mod:`.batch_predict`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import ConfigError, LibraryError


def _smoothed(y: np.ndarray) -> float:
    n1 = float(np.sum(y))
    return (n1 + 1.0) / (len(y) + 2.0)


def fit_platt(f: np.ndarray, y: np.ndarray, max_iter: int = 100) -> tuple[float, float]:
    """Platt's sigmoid ``P = 1 / (1 + exp(A f + B))`` by maximum likelihood, with ``A <= 0``.

    Uses Platt's smoothed targets and the Newton method with backtracking of Lin, Lin & Weng
    (2007). If the unconstrained optimum has ``A > 0`` (a higher score would mean a lower
    probability, which happens on tiny sets), the constrained optimum ``A = 0`` is returned,
    with ``B`` giving the mean target, i.e. a constant probability.

    Args:
        f: decision values, shape ``(n,)``.
        y: labels in {0, 1}, shape ``(n,)``.

    Returns:
        ``(A, B)``.
    """
    f = np.asarray(f, dtype=float)
    y = np.asarray(y)
    n1 = float(np.sum(y == 1))
    n0 = float(len(y) - n1)
    hi = (n1 + 1.0) / (n1 + 2.0)
    lo = 1.0 / (n0 + 2.0)
    t = np.where(y == 1, hi, lo)
    tbar = float(np.mean(t)) if len(t) else 0.5

    def const() -> tuple[float, float]:
        return 0.0, math.log((1.0 - tbar) / tbar)

    if n1 == 0 or n0 == 0:
        return const()

    def objective(a: float, b: float) -> float:
        z = f * a + b
        return float(
            np.sum(
                np.where(
                    z >= 0,
                    t * z + np.log1p(np.exp(-np.abs(z))),
                    (t - 1.0) * z + np.log1p(np.exp(-np.abs(z))),
                )
            )
        )

    a, b = 0.0, math.log((n0 + 1.0) / (n1 + 1.0))
    fval = objective(a, b)
    sigma = 1e-12
    for _ in range(max_iter):
        z = f * a + b
        p = np.where(
            z >= 0,
            np.exp(-np.abs(z)) / (1.0 + np.exp(-np.abs(z))),
            1.0 / (1.0 + np.exp(-np.abs(z))),
        )
        q = 1.0 - p
        d2 = p * q
        h11 = sigma + float(np.sum(f * f * d2))
        h22 = sigma + float(np.sum(d2))
        h21 = float(np.sum(f * d2))
        d1 = t - p
        g1 = float(np.sum(f * d1))
        g2 = float(np.sum(d1))
        if abs(g1) < 1e-5 and abs(g2) < 1e-5:
            break
        det = h11 * h22 - h21 * h21
        da = -(h22 * g1 - h21 * g2) / det
        db = -(-h21 * g1 + h11 * g2) / det
        gd = g1 * da + g2 * db
        step = 1.0
        while step >= 1e-10:
            na, nb = a + step * da, b + step * db
            nf = objective(na, nb)
            if nf < fval + 1e-4 * step * gd:
                a, b, fval = na, nb, nf
                break
            step /= 2.0
        else:
            break
    if not (math.isfinite(a) and math.isfinite(b)) or a > 0.0:
        return const()
    return float(a), float(b)


def rbf_gamma_scale(X: np.ndarray) -> float:
    """scikit-learn's ``gamma='scale'``: ``1 / (n_features * X.var())`` (1.0 when the variance is
    0)."""
    var = float(np.asarray(X, dtype=float).var())
    return 1.0 / (X.shape[1] * var) if var > 0 else 1.0


class SvmPlattModel:
    """RBF-kernel SVM + constrained Platt scaling (the paper's model).

    Learned attributes: ``support_vectors_`` (0/1 rows), ``dual_coef_`` (per support vector),
    ``intercept_``, ``gamma_``, ``platt_a_`` (<= 0), ``platt_b_``; ``constant_`` is set instead
    (and the others are empty) when the data has one class.
    """

    kind = "svm"

    def __init__(self, C: float = 1.0, random_state: int | None = None) -> None:
        self.C = C
        self.random_state = random_state

    def fit(self, X: np.ndarray, y: np.ndarray) -> SvmPlattModel:
        """Fit the SVM and the sigmoid on ``X`` (``(n, d)`` 0/1) and ``y`` (``(n,)`` 0/1)."""
        from sklearn.svm import SVC

        X = np.asarray(X, dtype=np.uint8)
        y = np.asarray(y, dtype=np.int64)
        self.n_features_in_ = X.shape[1]
        self.constant_: float | None = None
        if len(np.unique(y)) < 2:
            self._set_constant(_smoothed(y), X.shape[1])
            return self
        self.gamma_ = rbf_gamma_scale(X)
        svc = SVC(C=self.C, kernel="rbf", gamma=self.gamma_, random_state=self.random_state)
        svc.fit(X.astype(float), y)
        # decision_function is positive for classes_[1] == 1 (success)
        self.support_vectors_ = X[svc.support_].copy()
        self.dual_coef_ = svc.dual_coef_[0].astype(float).copy()
        self.intercept_ = float(svc.intercept_[0])
        f = self.decision_function(X)
        self.platt_a_, self.platt_b_ = fit_platt(f, y)
        return self

    def _set_constant(self, p: float, d: int) -> None:
        self.constant_ = float(p)
        self.gamma_ = 1.0
        self.support_vectors_ = np.zeros((0, d), dtype=np.uint8)
        self.dual_coef_ = np.zeros(0)
        self.intercept_ = 0.0
        self.platt_a_ = 0.0
        self.platt_b_ = math.log((1.0 - p) / p)

    def decision_function(self, X: np.ndarray) -> np.ndarray:
        """SVM scores ``f(x) = sum_i alpha_i y_i k(x_i, x) + b`` (Hamming-distance RBF on 0/1
        rows)."""
        X = np.asarray(X, dtype=np.uint8)
        if self.support_vectors_.shape[0] == 0:
            return np.zeros(X.shape[0])
        ham = (X[:, None, :] != self.support_vectors_[None, :, :]).sum(axis=2)
        return np.exp(-self.gamma_ * ham) @ self.dual_coef_ + self.intercept_

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        """``(n, 2)`` probabilities of failure and success."""
        p = 1.0 / (1.0 + np.exp(self.platt_a_ * self.decision_function(X) + self.platt_b_))
        return np.column_stack([1.0 - p, p])

    def to_dict(self) -> dict[str, Any]:
        """Learned parameters as JSON-able values (support vectors as bitset ints)."""
        return {
            "kind": self.kind,
            "C": self.C,
            "d": int(self.n_features_in_),
            "constant": self.constant_,
            "gamma": self.gamma_,
            "sv": [str(_row_to_int(r)) for r in self.support_vectors_],
            "coef": [float(c) for c in self.dual_coef_],
            "intercept": self.intercept_,
            "a": self.platt_a_,
            "b": self.platt_b_,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> SvmPlattModel:
        m = cls(C=float(d["C"]))
        n = int(d["d"])
        m.n_features_in_ = n
        m.constant_ = None if d["constant"] is None else float(d["constant"])
        m.gamma_ = float(d["gamma"])
        m.support_vectors_ = np.array(
            [_int_to_row(int(s), n) for s in d["sv"]], dtype=np.uint8
        ).reshape(-1, n)
        m.dual_coef_ = np.array([float(c) for c in d["coef"]], dtype=float)
        if len(m.dual_coef_) != m.support_vectors_.shape[0]:
            raise LibraryError("svm model: support vectors and coefficients differ in number")
        m.intercept_ = float(d["intercept"])
        m.platt_a_, m.platt_b_ = float(d["a"]), float(d["b"])
        return m


class LogisticModel:
    """L2-regularised logistic regression. Learned: ``coef_`` ``(d,)``, ``intercept_``,
    ``constant_``."""

    kind = "logistic"

    def __init__(self, C: float = 1.0, random_state: int | None = None) -> None:
        self.C = C
        self.random_state = random_state

    def fit(self, X: np.ndarray, y: np.ndarray) -> LogisticModel:
        """Fit on 0/1 rows ``X`` and labels ``y``."""
        from sklearn.linear_model import LogisticRegression

        X = np.asarray(X, dtype=float)
        y = np.asarray(y, dtype=np.int64)
        self.n_features_in_ = X.shape[1]
        self.constant_: float | None = None
        if len(np.unique(y)) < 2:
            p = _smoothed(y)
            self.constant_ = p
            self.coef_ = np.zeros(X.shape[1])
            self.intercept_ = math.log(p / (1.0 - p))
            return self
        lr = LogisticRegression(C=self.C, random_state=self.random_state)
        lr.fit(X, y)
        self.coef_ = lr.coef_[0].astype(float).copy()
        self.intercept_ = float(lr.intercept_[0])
        return self

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        z = np.asarray(X, dtype=float) @ self.coef_ + self.intercept_
        p = 1.0 / (1.0 + np.exp(-z))
        return np.column_stack([1.0 - p, p])

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "C": self.C,
            "d": int(self.n_features_in_),
            "constant": self.constant_,
            "coef": [float(c) for c in self.coef_],
            "intercept": self.intercept_,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> LogisticModel:
        m = cls(C=float(d["C"]))
        m.n_features_in_ = int(d["d"])
        m.constant_ = None if d["constant"] is None else float(d["constant"])
        m.coef_ = np.array([float(c) for c in d["coef"]], dtype=float)
        if len(m.coef_) != m.n_features_in_:
            raise LibraryError("logistic model: coefficient count differs from the feature count")
        m.intercept_ = float(d["intercept"])
        return m


class BetaModel:
    """State-free Beta(1, 1) posterior mean of the dataset's success rate. Learned: ``p_``."""

    kind = "beta"

    def __init__(self, random_state: int | None = None) -> None:
        self.random_state = random_state

    def fit(self, X: np.ndarray, y: np.ndarray) -> BetaModel:
        y = np.asarray(y)
        self.n_features_in_ = np.asarray(X).shape[1]
        self.p_ = _smoothed(y)
        return self

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        n = np.asarray(X).shape[0]
        p = np.full(n, self.p_)
        return np.column_stack([1.0 - p, p])

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "d": int(self.n_features_in_), "p": self.p_}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> BetaModel:
        m = cls()
        m.n_features_in_ = int(d["d"])
        m.p_ = float(d["p"])
        return m


Model = SvmPlattModel | LogisticModel | BetaModel
_KINDS = {"svm": SvmPlattModel, "logistic": LogisticModel, "beta": BetaModel}


def make_model(kind: str, C: float = 1.0, random_state: int | None = None) -> Model:
    """A new unfitted model of ``kind`` ("svm", "logistic", "beta")."""
    if kind == "svm":
        return SvmPlattModel(C=C, random_state=random_state)
    if kind == "logistic":
        return LogisticModel(C=C, random_state=random_state)
    if kind == "beta":
        return BetaModel(random_state=random_state)
    raise ConfigError(f"success model: unknown kind {kind!r}; expected one of {', '.join(_KINDS)}")


def model_from_dict(d: Any) -> Model:
    """Rebuild a fitted model from :meth:`to_dict` output (raises :class:`LibraryError`)."""
    if not isinstance(d, dict) or d.get("kind") not in _KINDS:
        raise LibraryError(f"success model: unknown or missing kind in {str(d)[:80]!r}")
    try:
        return _KINDS[d["kind"]].from_dict(d)
    except (KeyError, TypeError, ValueError) as e:
        raise LibraryError(f"success model ({d.get('kind')}): bad field: {e}") from e


def _row_to_int(row: Sequence[int]) -> int:
    s = 0
    for i, v in enumerate(row):
        if v:
            s |= 1 << i
    return s


def _int_to_row(s: int, d: int) -> list[int]:
    return [(s >> i) & 1 for i in range(d)]
