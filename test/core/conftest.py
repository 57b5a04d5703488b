"""Fixtures of the core tests, built once per test process: ``mining_600``, a real Mining library
file, and ``mining_doc``, the same as a JSON document with fitted models on arms (tests deep-copy
it before they change it)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mep_ros.core.learner import MepAgent, MepConfig, save_library
from mep_ros.core.learner.models import BetaModel, LogisticModel, SvmPlattModel
from mep_ros.core.port import LocalPort, WorldInterface
from mep_ros.core.world_file import load_world

WORLD = load_world("mining")
IFACE = WorldInterface.of(WORLD)
N = IFACE.n_features


def _models() -> list[dict]:
    rng = np.random.default_rng(0)
    x = rng.integers(0, 2, size=(40, N), dtype=np.uint8)
    y = (x[:, 0] | x[:, 1]).astype(int)
    return [
        SvmPlattModel().fit(x, y).to_dict(),
        LogisticModel().fit(x, y).to_dict(),
        BetaModel().fit(x, y).to_dict(),
    ]


@pytest.fixture(scope="session")
def mining_600(tmp_path_factory) -> Path:
    """A real mep_plus library file of Mining (600 steps, seed 0), as saved; tests do not change
    it."""
    agent = MepAgent(IFACE, MepConfig(), seed=0)
    env = WORLD.copy()
    env.reset(seed=0)
    agent.train(LocalPort(env), 600)
    return save_library(agent, tmp_path_factory.mktemp("lib") / "lib.json")


@pytest.fixture(scope="session")
def mining_doc(mining_600: Path) -> dict:
    """:func:`mining_600` as a document, with one fitted model of each kind put on arms with
    data."""
    d = json.loads(mining_600.read_text())
    mixed = [
        a
        for s in d["skills"]
        for a in s["arms"]
        if len(a["labels"]) >= 8 and 0 < sum(a["labels"]) < len(a["labels"])
    ]
    for a, m in zip(mixed, _models()):
        a["model"] = m
        a["fit_seen"] = a["seen"]  # current: the loaded agent predicts with it instead of refitting
    MepAgent.from_dict(d, IFACE)  # the models are accepted
    return d
