"""The learned conditions as arrays (condition_table, state_view, goal_chain's arrays) decide as the
plain loops do: the same goal chains, goal tests, random primitives and refits, step by step."""

from __future__ import annotations

import random

from mep_ros.core.generator import wide_world_dict
from mep_ros.core.learner.exploration import choose_primitive
from mep_ros.core.learner.goal_chain import goal_chain
from mep_ros.core.learner.goal_tests import goal_step
from mep_ros.core.learner.preconditions import Preconditions
from mep_ros.core.port import LocalPort
from mep_ros.core.world_file import world_from_dict


def _learners(effects, n_features):
    """The same learned conditions twice: with the table (arrays) and without (loops)."""
    kw = {"consumed_prior": True, "monotone": True, "reachable_ties": True}
    return (
        Preconditions(effects, n_features, arrays=True, **kw),
        Preconditions(effects, n_features, arrays=False, **kw),
    )


def test_arrays_and_loops_choose_alike_through_a_training_like_walk():
    world = world_from_dict(wide_world_dict(24, 200, 3))
    world.reset(seed=1)
    port = LocalPort(world)
    iface = port.interface
    effects = [list(e) for e in iface.effects]
    producers: dict = {}
    for a, effs in enumerate(effects):
        for e in effs:
            producers.setdefault(tuple(e), []).append(a)
    known = [(sum(1 << f for f, _ in e), sum(v << f for f, v in e)) for e in effects]
    goal = [(iface.features.index(f), int(v)) for f, v in iface.goal]
    arrays, loops = _learners(effects, iface.n_features)
    assert arrays.table is not None and loops.table is None
    pick = random.Random(7)
    state = port.observe()
    for step in range(700):
        if step % 50 == 0:
            state = port.reset()
        untried = step >= 250
        seed = pick.getrandbits(32)
        got = [
            goal_step(random.Random(seed), state, goal, producers, p, 2, untried, 4)
            for p in (arrays, loops)
        ]
        assert got[0] == got[1], step
        a = got[0]
        if a is None:
            got = [
                choose_primitive(random.Random(seed), state, known, p, 0.85)
                for p in (arrays, loops)
            ]
            assert got[0] == got[1], step
            a = got[0] if got[0] is not None else pick.randrange(iface.n_actions)
        if step % 25 == 0:  # the chain itself, through the public call
            chains = [goal_chain(state, goal, producers, p, 2, untried) for p in (arrays, loops)]
            assert chains[0] == chains[1], step
        after = port.act(a)
        for p in (arrays, loops):
            p.observe(a, state, after)
        state = after
    assert [ev.due for ev in arrays.evidence] == [ev.due for ev in loops.evidence]
    assert [arrays.condition(a) for a in range(iface.n_actions)] == [
        loops.condition(a) for a in range(iface.n_actions)
    ]
    assert sum(ev.worked > 0 for ev in arrays.evidence) > 10  # the walk learned something
