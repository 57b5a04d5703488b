"""The arms' success models (mep_ros/core/learner/models.py): the RBF-SVM with Platt scaling learns
a condition, the one-class fallback, Platt's sign, the batch predictor, the count fallback."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mep_ros.core.learner import (
    MepAgent,
    MepConfig,
)
from mep_ros.core.learner.batch_predict import BatchPredictor
from mep_ros.core.learner.models import (
    BetaModel,
    LogisticModel,
    SvmPlattModel,
    fit_platt,
)
from mep_ros.core.port import WorldInterface

from ..kit.worlds import chain_world


def iface(n: int = 3) -> WorldInterface:
    return WorldInterface.of(chain_world(n=n))


def _conj_data(n: int, d: int, seed: int):
    rng = np.random.default_rng(seed)
    X = rng.integers(0, 2, size=(n, d)).astype(np.uint8)
    y = (X[:, 0] & X[:, 1]).astype(int)
    return X, y


def test_svm_platt_learns_a_condition():
    X, y = _conj_data(120, 6, 0)
    m = SvmPlattModel(random_state=0).fit(X, y)
    assert m.platt_a_ <= 0
    p = m.predict_proba(np.array([[1, 1, 0, 0, 0, 0], [0, 0, 1, 1, 1, 1]], dtype=np.uint8))[:, 1]
    assert p[0] > 0.7 and p[1] < 0.3


def test_one_class_fallback():
    X = np.zeros((10, 4), dtype=np.uint8)
    for M in (SvmPlattModel, LogisticModel, BetaModel):
        m = M().fit(X, np.ones(10, dtype=int))
        assert m.predict_proba(X[:1])[0, 1] == pytest.approx(11 / 12)


def test_platt_sign_constraint():
    # scores anti-correlated with labels: unconstrained Platt would invert; constrained gives A = 0
    f = np.array([2.0, 1.5, 1.0, -1.0, -1.5, -2.0])
    y = np.array([0, 0, 0, 1, 1, 1])
    a, b = fit_platt(f, y)
    assert a == 0.0
    assert 1 / (1 + math.exp(b)) == pytest.approx(0.5)
    a2, _ = fit_platt(-f, y)
    assert a2 < 0  # correlated scores: a proper increasing sigmoid


def test_batch_predictor_matches_models():
    X, y = _conj_data(80, 6, 1)
    svm = SvmPlattModel().fit(X, y)
    lr = LogisticModel().fit(X, y)
    bp = BatchPredictor([svm, 0.25, lr, BetaModel().fit(X, y)], 6)
    for x in X[:10]:
        p = bp.predict(x)
        assert p[0] == pytest.approx(svm.predict_proba(x[None])[0, 1], abs=1e-12)
        assert p[1] == 0.25
        assert p[2] == pytest.approx(lr.predict_proba(x[None])[0, 1], abs=1e-12)


def test_count_fallback_while_small():
    ag = MepAgent(iface(), MepConfig.paper().replace(min_fit_samples=8), 0)
    sk = ag.skills[(2, 1)]
    for k in range(5):
        ag.arms.update(sk, (2,), 0b011, True)
        ag.arms.update(sk, (2,), 0b000, False)
    st = sk.arms[(2,)]
    assert st.model is None  # fitted lazily, at the next decision
    _, p = ag.probabilities(sk, 0b011)
    assert st.model is not None  # 10 samples, both classes: fitted
    _, q = ag.probabilities(sk, 0b000)
    assert p[0] > q[0]
    ag2 = MepAgent(iface(), MepConfig.paper().replace(min_fit_samples=8), 0)
    sk2 = ag2.skills[(2, 1)]
    ag2.arms.update(sk2, (2,), 0, True)
    _, p2 = ag2.probabilities(sk2, 0)
    assert p2[0] == pytest.approx(2 / 3)
