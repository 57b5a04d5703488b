"""Fixtures of the core tests: ``mining_doc``, a real Mining library as a JSON document (built once
per test process; tests deep-copy it before they change it)."""

from __future__ import annotations

import json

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
def mining_doc(tmp_path_factory):
    """A real mep_plus library of Mining (600 steps), with one fitted model of each kind put on arms
    with data."""
    agent = MepAgent(IFACE, MepConfig(), seed=0)
    env = WORLD.copy()
    env.reset(seed=0)
    agent.train(LocalPort(env), 600)
    path = save_library(agent, tmp_path_factory.mktemp("lib") / "lib.json")
    d = json.loads(path.read_text())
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
