"""World.step (written out flat for speed) makes the same transitions as World.simulate on the
world's generator."""

from __future__ import annotations

import random

import pytest

from mep_ros.core.world import Noise
from mep_ros.core.world_file import builtin_worlds, load_world


@pytest.mark.parametrize(
    "noise", [None, Noise("independent_flip", 0.05), Noise("none"), Noise("single_flip", 0.5)]
)
@pytest.mark.parametrize("name", sorted(builtin_worlds()))
def test_step_matches_simulate(name, noise):
    w = load_world(name) if noise is None else load_world(name).with_noise(noise)
    w.reset(seed=11)
    twin = random.Random(11)
    pick = random.Random(5)
    s = w.state
    for i in range(600):
        a = pick.randrange(w.n_actions)
        held = w.applicable(s, a)
        want = w.simulate(s, a, twin)
        got, info = w.step(a if i % 2 else w.actions[a].name)
        assert got == want == w.state
        assert (info.action, info.condition_held, info.flipped) == (a, held, want ^ w.apply(s, a))
        s = got
        if i % 50 == 49:
            s = w.reset()
