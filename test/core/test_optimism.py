"""Optimistic goal plans (learner/optimism.py) and the conditions fitted with what an action
consumes."""

from mep_ros.core.learner import MepAgent, MepConfig
from mep_ros.core.learner.optimism import probe_plan
from mep_ros.core.learner.preconditions import Preconditions
from mep_ros.core.port import LocalPort
from mep_ros.core.world_file import load_world

# features: 0 key, 1 door_open, 2 inside, 3 noise_bit
# actions: 0 take_key (key := 1), 1 open (door_open := 1, key := 0), 2 enter (inside := 1),
#          3 flip (noise_bit := 1)
EFFECTS = [[(0, 1)], [(1, 1), (0, 0)], [(2, 1)], [(3, 1)]]
GOAL = [(2, 1)]


def _conds() -> Preconditions:
    return Preconditions(EFFECTS, 4, consumed_prior=True, monotone=True)


def test_untested_actions_are_planned_where_no_failure_rules_them_out():
    c = _conds()
    # enter never tried: optimistically it works at once
    assert probe_plan(c, EFFECTS, 0b0000, GOAL, 3) == [2]
    # it failed from the empty state and from "key held": states below those are ruled out, so the
    # plan first reaches a feature on at neither failure
    c.observe(2, 0b0000, 0b0000)
    c.observe(2, 0b0001, 0b0001)
    plan = probe_plan(c, EFFECTS, 0b0000, GOAL, 3)
    assert plan is not None and plan[-1] == 2 and plan != [2]
    assert 1 in plan or 3 in plan  # via a state with door_open or noise_bit on
    # open consumes the key: it is planned only once the key is held
    if 1 in plan:
        assert plan.index(0) < plan.index(1)


def test_no_test_needed_when_the_goal_is_planned_over_what_is_known():
    c = _conds()
    for _ in range(3):
        c.observe(2, 0b0000, 0b0100)  # enter works from anywhere, three times
    assert probe_plan(c, EFFECTS, 0b0000, GOAL, 3) is None
    assert probe_plan(c, EFFECTS, 0b0000, GOAL, 4) == [2]  # one more success wanted: test it
    assert probe_plan(c, EFFECTS, 0b0100, GOAL, 3) is None  # the goal holds


def test_a_test_costs_by_its_failures():
    """Two ways to the goal: enter directly (failed 30 times, never worked) or take_key + open +
    enter-from-door (tested): the tested way wins although it is longer."""
    effects = [[(0, 1)], [(1, 1), (0, 0)], [(2, 1)], [(2, 1), (1, 0)]]
    c = Preconditions(effects, 4, consumed_prior=True, monotone=True)
    for st in range(16):
        if not st & 0b0100:
            c.observe(2, st, st)  # action 2 fails everywhere it was tried
    for st in (0b0000, 0b1000, 0b0000):
        c.observe(0, st, st | 1)
    for st in (0b0001, 0b1001, 0b0001):
        c.observe(1, st, (st | 0b0010) & ~1)
    for st in (0b0010, 0b1010, 0b0010):
        c.observe(3, st, (st | 0b0100) & ~0b0010)
    assert probe_plan(c, effects, 0b0000, GOAL, 3) is None  # known all the way: nothing to test
    assert probe_plan(c, effects, 0b0000, GOAL, 4) == [0, 1, 3]


def test_a_condition_keeps_what_the_action_consumes():
    """Successes with the consumed feature and a bystander on: ties go to the consumed feature, and
    a consumed literal that held at every success stays in the condition."""
    # action 0 consumes features 0 and 1 (f := 0) and sets 2
    c = Preconditions([[(0, 0), (1, 0), (2, 1)]], 4, consumed_prior=True, monotone=True)
    for st in (0b1011, 0b1011, 0b1111 & ~0b0100):
        c.observe(0, st, (st & ~0b0011) | 0b0100)
    c.observe(0, 0b1001, 0b1001)  # feature 1 off: fails (feature 3, the bystander, was on)
    lits = set(c.condition(0).literals)
    assert (1, 1) in lits and (0, 1) in lits and (3, 1) not in lits


def test_training_follows_optimistic_plans_to_a_deep_goal():
    """Mining with every training episode following optimistic plans: the goal is reached after
    600 steps; the share of such episodes is a declared parameter."""
    world = load_world("mining")
    port = LocalPort(world)
    agent = MepAgent(port.interface, MepConfig(goal_probes=1.0), seed=3)
    report = agent.train(port, 600)
    assert report.steps == 600
    w = world.copy()
    w.reset(seed=3)
    result = agent.pursue(dict(world.goal), LocalPort(w), 200)
    assert result.success, result
    assert "goal_probes" in {d["name"] for d in MepConfig.describe()}


def test_a_failure_explained_by_a_feature_off_does_not_rule_out_the_states_below_it():
    """bake (souffle := 1, consumes the egg) needs the egg in and the flour out; it failed only with
    both in. Read monotonically that rules out {egg} too, but one literal "flour off" explains the
    failure: the plan tests bake at {egg}, after every test no failure covers. A failure at {egg}
    itself rules it out."""
    # features: 0 flour, 1 egg, 2 souffle; actions: 0 put_flour, 1 put_egg, 2 bake
    effects = [[(0, 1)], [(1, 1)], [(2, 1), (1, 0)]]
    goal = [(2, 1)]
    c = Preconditions(effects, 3, consumed_prior=True, monotone=True)
    for _ in range(3):
        c.observe(0, 0b000, 0b001)
        c.observe(1, 0b000, 0b010)
        c.observe(2, 0b011, 0b011)  # bake fails with flour and egg in
    assert probe_plan(c, effects, 0b000, goal, 3) == [1, 2]
    c.observe(2, 0b010, 0b010)
    assert probe_plan(c, effects, 0b000, goal, 3) is None
