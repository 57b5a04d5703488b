"""The goal's tests (mep_ros/core/learner/goal_tests.py): the chain of the goal's producers and of
their unmet literals, candidate parents, and where a goal test is tried."""

from __future__ import annotations

import random

from mep_ros.core.learner import MepAgent, MepConfig
from mep_ros.core.learner.goal_chain import candidate_parents, goal_chain
from mep_ros.core.learner.goal_tests import goal_test
from mep_ros.core.learner.preconditions import Preconditions
from mep_ros.core.port import LocalPort
from mep_ros.core.world_file import load_world

from ..kit.worlds import CHAIN4_EFFECTS, CHAIN4_PRODUCERS
from ..kit.worlds import chain4_preconditions as conditions


def test_goal_chain_names_the_goals_producers_then_those_of_their_unmet_literals():
    """Action 3 (the goal f3) learned to need f2; action 2 never worked. The chain is [3], then 2
    (f2 is off)."""
    p = conditions([(3, 0b0100, True)] * 3 + [(3, 0b0000, False)] * 3 + [(2, 0b0000, False)])
    assert p.condition(3).literals == ((2, 1),)
    assert goal_chain(0b0000, [(3, 1)], CHAIN4_PRODUCERS, p, 0) == [3]
    assert goal_chain(0b0000, [(3, 1)], CHAIN4_PRODUCERS, p, 1) == [3, 2]
    assert goal_chain(0b0000, [(3, 1)], CHAIN4_PRODUCERS, p, 4) == [
        3,
        2,
    ]  # 2's condition is unknown: nothing below it
    assert goal_chain(0b0100, [(3, 1)], CHAIN4_PRODUCERS, p, 1) == [3]  # f2 holds already
    assert goal_chain(0b1000, [(3, 1)], CHAIN4_PRODUCERS, p, 1) == []  # the goal holds


def test_goal_chain_reaches_for_a_never_working_goal_actions_candidate_parents():
    """Action 3 (the goal f3) failed at {} and {0} and never worked: read monotonically, one of f1,
    f2 must be on for it, so with untried_parents the chain takes their producers (not 0's: f0 was
    on at a failure); by default, and once 3 has worked, it does not."""
    p = Preconditions(CHAIN4_EFFECTS, 4, monotone=True)
    for before in (0b0000, 0b0001):
        p.observe(3, before, before)
    assert candidate_parents(p, 3, 0b0000) == [(1, 1), (2, 1)]  # not 3's own effect either
    assert candidate_parents(p, 3, 0b0100) == [(1, 1)]  # f2 is on already: only f1 is left to reach
    assert goal_chain(0b0000, [(3, 1)], CHAIN4_PRODUCERS, p, 2) == [3]
    assert goal_chain(0b0000, [(3, 1)], CHAIN4_PRODUCERS, p, 2, untried_parents=True) == [3, 1, 2]
    assert goal_chain(0b0000, [(3, 1)], CHAIN4_PRODUCERS, p, 0, untried_parents=True) == [
        3
    ]  # no level below the goal's
    assert (
        candidate_parents(conditions([(3, 0, False)]), 3, 0) == []
    )  # failures not read monotonically
    p.observe(3, 0b0011, 0b1011)
    assert p.evidence[3].worked and candidate_parents(p, 3, 0b0000) == []


def test_goal_test_tries_where_features_new_to_the_action_are_on():
    """Action 3 never worked and failed at {} and {0}: at {0, 1, 2} two features are new to it (1
    and 2), so it is tested when two suffice, not when three are asked. Action 1 worked once, at {0}
    (learned: needs 0): run where that holds but the one success does not settle it, not where it
    surely works, tested where it says no only when new features are on."""
    p = Preconditions(CHAIN4_EFFECTS, 4, monotone=True)
    for before, ok, a in [
        (0b0000, False, 3),
        (0b0001, False, 3),
        (0b0001, True, 1),
        (0b0000, False, 1),
    ]:
        p.observe(a, before, before | (1 << a) if ok else before)
    rng = random.Random(0)
    assert p.evidence[3].new_features(0b0111) == 2
    assert goal_test(rng, 0b0111, [3], p, 2) == 3
    assert goal_test(rng, 0b0111, [3], p, 3) is None
    assert goal_test(rng, 0b0001, [3], p, 1) is None  # nothing new to it there
    assert (
        goal_test(rng, 0b0101, [1], p, 4) == 1
    )  # holds, but {0, 2} is not the success state: open
    assert (
        goal_test(rng, 0b0001, [1], p, 4) is None
    )  # the very success state: it works, nothing to learn
    assert (
        goal_test(rng, 0b1100, [1], p, 2) == 1
    )  # its condition says no, yet 2 and 3 are new to it
    assert (
        goal_test(rng, 0b0000, [1], p, 1) is None
    )  # says no, and nothing new to it (it failed right here)


def test_goal_tests_get_the_goals_action_working_in_more_training_runs():
    """Random world, 300 training steps, 20 seeds: the goal's action (a99, behind two OR levels)
    works during training in more runs with the goal tests than without (the optimistic goal plans
    off: they reach it too, 17 of 20 runs either way)."""
    world = load_world("random")

    def runs_where_it_worked(cfg):
        n = 0
        for seed in range(20):
            agent = MepAgent(LocalPort(world.copy()).interface, cfg, seed)
            w = world.copy()
            w.reset(seed=seed)
            agent.train(LocalPort(w), 300)
            n += agent.preconditions.evidence[99].worked > 0
        return n

    with_tests, without = (
        runs_where_it_worked(MepConfig(goal_probes=0)),
        runs_where_it_worked(MepConfig(goal_tests=False, goal_probes=0)),
    )
    assert with_tests > without, (with_tests, without)
    assert not MepConfig.paper().goal_tests
