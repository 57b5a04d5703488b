"""Tests of the exploration mechanisms (mep_ros.core.learner.exploration) and of the AND
version-space test."""

from __future__ import annotations

import random

from mep_ros.core.learner import MepAgent, MepConfig
from mep_ros.core.learner.condition_fit import fit_condition
from mep_ros.core.learner.exploration import choose_primitive, frontier, informative
from mep_ros.core.learner.preconditions import Preconditions
from mep_ros.core.port import LocalPort, WorldInterface
from mep_ros.core.world_file import load_world

from ..kit.worlds import CHAIN4_EFFECTS, CHAIN4_KNOWN, CHAIN4_PRODUCERS
from ..kit.worlds import chain4_preconditions as conditions


def test_informative_leaves_out_actions_whose_effects_hold():
    assert informative(0b0101, CHAIN4_KNOWN) == [1, 3]
    assert informative(0b1111, CHAIN4_KNOWN) == []


def test_choose_primitive_never_a_noop_nor_one_known_to_fail():
    # action 1 needs feature 0 (learned: it worked with 0 on, failed with it off, 6 times each)
    p = conditions(
        [(1, 0b0001, True)] * 6
        + [(1, 0b0000, False)] * 6
        + [(0, 0, True)] * 3
        + [(2, 0b0011, True)] * 3
        + [(3, 0, True)] * 3
    )
    assert p.condition(1).form == "all" and p.condition(1).literals == ((0, 1),)
    rng = random.Random(0)
    # at state 0b1100 (2 and 3 hold): 0 works; 1 is known to fail (feature 0 off); 2, 3 are no-ops
    picks = {choose_primitive(rng, 0b1100, CHAIN4_KNOWN, p) for _ in range(50)}
    assert picks == {0}
    # without learned conditions only the no-op filter applies
    picks = {choose_primitive(rng, 0b1100, CHAIN4_KNOWN, None) for _ in range(50)}
    assert picks == {0, 1}
    assert choose_primitive(rng, 0b1111, CHAIN4_KNOWN, p) is None


def test_choose_primitive_prefers_an_open_question():
    # action 2 never tried: its outcome is open everywhere; 0 and 3 are known to work anywhere
    p = conditions(
        [(0, 0, True)] * 3 + [(3, 0, True)] * 3 + [(1, 0b0001, True)] * 6 + [(1, 0, False)] * 6
    )
    rng = random.Random(1)
    assert {choose_primitive(rng, 0b0000, CHAIN4_KNOWN, p) for _ in range(50)} == {2}


def test_choose_primitive_prefer_working_moves_the_state_on_first():
    # 0 and 3 known to work anywhere, 2 never tried (open): prefer_working 1 takes a working one
    # always, 0.5 both kinds; where nothing known works, the open one all the same
    p = conditions(
        [(0, 0, True)] * 3 + [(3, 0, True)] * 3 + [(1, 0b0001, True)] * 6 + [(1, 0, False)] * 6
    )
    rng = random.Random(2)
    assert {choose_primitive(rng, 0b0000, CHAIN4_KNOWN, p, 1.0) for _ in range(50)} == {0, 3}
    picks = [choose_primitive(rng, 0b0000, CHAIN4_KNOWN, p, 0.5) for _ in range(400)]
    assert set(picks) == {0, 2, 3} and 120 < picks.count(2) < 280
    assert {choose_primitive(rng, 0b1011, CHAIN4_KNOWN, p, 1.0) for _ in range(50)} == {2}


def test_open_at_sees_past_a_redundant_literal():
    """Failures explained by feature 0 alone: a state with 0 on and 1 off is still open (the AND may
    need only 0)."""
    p = conditions([(2, 0b0011, True)] * 5 + [(2, 0b0000, False)] * 5 + [(2, 0b0010, False)] * 3)
    assert p.condition(2).holds(0b0011) is True
    assert not p.open_at(2, 0b0011)  # every consistent AND holds: it works
    assert p.open_at(2, 0b0001)  # {0} alone explains every failure: open
    assert not p.open_at(2, 0b0010)  # {1} alone does not (failed at 0b0010): it fails


def test_fit_prunes_a_literal_made_redundant_by_a_later_one():
    # true condition: feature 0; feature 1 is on in most states where 0 is, so greedy cover may take
    # it first
    rng = random.Random(3)
    counts: dict[int, list[int]] = {}
    for _ in range(400):
        s = rng.getrandbits(6)
        if s & 1 and rng.random() < 0.9:
            s |= 2
        counts.setdefault(s, [0, 0])[0 if s & 1 else 1] += 1
    states = list(counts)
    c, _ = fit_condition(states, [counts[s][0] for s in states], [counts[s][1] for s in states], 6)
    assert c.form == "all" and c.literals == ((0, 1),)


def test_frontier_tests_where_no_failure_rules_it_out_else_reaches_first():
    # action 3 never worked; it failed at 0b0011; actions 0-2 are learned (no condition)
    p = conditions(
        [(3, 0b0011, False)] * 4 + [(0, 0, True)] * 3 + [(1, 0, True)] * 3 + [(2, 0, True)] * 3
    )
    rng = random.Random(0)
    # at 0b0001 the failure at 0b0011 covers the state: reach feature 2 first (off in the covering
    # failure)
    assert frontier(rng, 0b0001, CHAIN4_KNOWN, p, CHAIN4_PRODUCERS) == (None, (2, 1))
    # a skill being executed (on the stack) is never the feature to reach first: nothing left to
    # propose here
    assert frontier(rng, 0b0001, CHAIN4_KNOWN, p, CHAIN4_PRODUCERS, avoid={(2, 1)}) == (None, None)
    # at 0b0100 no failure covers the state: test action 3 now
    assert frontier(rng, 0b0100, CHAIN4_KNOWN, p, CHAIN4_PRODUCERS) == (3, None)
    # nothing on the frontier once 3 worked
    p.observe(3, 0b0111, 0b1111)
    assert frontier(rng, 0b0001, CHAIN4_KNOWN, p, CHAIN4_PRODUCERS) == (None, None)


def test_paper_variant_keeps_the_uniform_exploration():
    cfg = MepConfig.paper()
    assert not cfg.explore_primitives and cfg.frontier == 0.0 and not cfg.eval_frontier
    plus = MepConfig()
    assert plus.explore_primitives and plus.eval_frontier


def test_train_until_learned_stops_early_and_says_why():
    world = load_world("mining")
    w = world.copy()
    w.reset(seed=5)
    port = LocalPort(w)
    agent = MepAgent(port.interface, MepConfig(until_learned=True, stable_steps=200), seed=5)
    rep = agent.train(port, 5000)
    assert rep.stop == "learned" and rep.steps < 5000
    # learned: the goal's action has a known condition
    assert {c["action"]: c["form"] for c in agent.conditions()}["make_necklace"] != "unknown"
    # the fixed budget: all of it, and the report says so
    w2 = world.copy()
    w2.reset(seed=5)
    port2 = LocalPort(w2)
    rep2 = MepAgent(port2.interface, MepConfig(), seed=5).train(port2, 300)
    assert rep2.stop == "budget" and rep2.steps == 300


def test_learned_watch_needs_stable_conditions_and_the_goal():
    from mep_ros.core.learner.stopping import CHECK_EVERY, LearnedWatch

    watch = LearnedWatch(stable_steps=100)
    assert not watch.learned(0, ["a"], True)
    assert not watch.learned(50, ["a"], True)  # stable for 50 < 100
    assert not watch.learned(120, ["b"], True)  # changed: the clock restarts
    assert not watch.learned(230, ["b"], False)  # stable but the goal is not covered
    assert watch.learned(230, ["b"], True)
    assert not watch.due(230 + CHECK_EVERY - 1) and watch.due(230 + CHECK_EVERY)


def _chain_world():
    from mep_ros.core.world_file import world_from_dict

    return world_from_dict(
        {
            "version": 1,
            "name": "chain3",
            "features": ["a", "b", "g"],
            "actions": [
                {"name": "get_a", "effects": {"a": 1}},
                {"name": "get_b", "effects": {"b": 1}, "condition": "a == 1"},
                {"name": "get_g", "effects": {"g": 1}, "condition": "b == 1"},
            ],
            "episode_length": 12,
            "goal": {"g": 1},
            "noise": {"model": "none", "p": 0.0},
        }
    )


def _agent_that_never_saw_get_g_work(config: MepConfig) -> MepAgent:
    agent = MepAgent(WorldInterface.of(_chain_world()), config, seed=0)
    for _ in range(3):  # get_a and get_b work (get_b needs a); get_g failed at 0 and at {a}
        agent.observe(0b000, 0, 0b001)
        agent.observe(0b001, 1, 0b011)
        agent.observe(0b000, 1, 0b000)
        agent.observe(0b000, 2, 0b000)
        agent.observe(0b001, 2, 0b001)
    return agent


def test_eval_frontier_reaches_a_state_no_failure_rules_out_before_trying_again():
    world = _chain_world()
    cfg = MepConfig(skip_covered=False)
    res = _agent_that_never_saw_get_g_work(cfg).pursue({"g": 1}, LocalPort(world.copy()), 12)
    assert res.success, res
    # get_g once where it failed before, then the way to b (a, b), then get_g again
    assert res.actions == ["get_g", "get_a", "get_b", "get_g"]
    # without it, the same failing primitive again and again
    res = _agent_that_never_saw_get_g_work(cfg.replace(eval_frontier=False)).pursue(
        {"g": 1}, LocalPort(world.copy()), 12
    )
    assert not res.success and set(res.actions) == {"get_g"}


def test_skip_covered_never_tries_an_action_where_its_failures_cover_every_feature_on():
    """get_g failed at {} and {a}: every feature on at {} and at {a} was on at a failure, so it
    cannot work there (none of them is its parent); b is new to it. Evaluation goes straight to b,
    training skips the probe."""
    world = _chain_world()
    agent = _agent_that_never_saw_get_g_work(MepConfig())
    ev = agent.preconditions.evidence[2]
    assert ev.stale(0b000) and ev.stale(0b001) and not ev.stale(0b010) and not ev.stale(0b011)
    assert not agent.preconditions.evidence[1].stale(
        0b000
    )  # get_b worked: its learned condition decides
    assert not agent.preconditions.uncertain(2, 0b001) and agent.preconditions.uncertain(2, 0b011)
    res = agent.pursue({"g": 1}, LocalPort(world.copy()), 12)
    assert res.success and res.actions == ["get_a", "get_b", "get_g"], res
    # a random training step at {a}: get_b (its outcome is open or known to work), never get_g
    picks = {
        choose_primitive(random.Random(i), 0b001, agent.memory.known, agent.preconditions)
        for i in range(40)
    }
    assert 2 not in picks
    off = _agent_that_never_saw_get_g_work(MepConfig(skip_covered=False))
    assert not off.preconditions.evidence[2].stale(0b001)
    assert 2 in {
        choose_primitive(random.Random(i), 0b001, off.memory.known, off.preconditions)
        for i in range(40)
    }


def test_eval_frontier_does_not_rerun_a_known_action_from_a_state_it_failed_from():
    """get_g worked once at {a, b} (its one-success condition names a, not b) and then failed at
    {a}: evaluation at {a} does not run it again there but reaches b first (a feature off at every
    failure, that get_b sets)."""
    world = _chain_world()
    agent = MepAgent(WorldInterface.of(world), MepConfig(), seed=0)
    for _ in range(3):
        agent.observe(0b000, 0, 0b001)
        agent.observe(0b001, 1, 0b011)
        agent.observe(0b000, 1, 0b000)
    agent.observe(0b011, 2, 0b111)
    agent.observe(0b001, 2, 0b001)
    w = world.copy()
    w.reset(state=0b001)
    res = agent.pursue({"g": 1}, LocalPort(w), 12)
    assert res.success and res.actions == ["get_b", "get_g"], res


def test_training_does_not_rerun_an_arm_that_failed_from_this_very_state():
    """Arm (0,) has the better record but failed from state 0; training picks (1,) there, evaluation
    still (0,)."""
    from mep_ros.core.learner.memory import StateMemory
    from mep_ros.core.learner.repair import Repairer
    from mep_ros.core.learner.selection import Selector, failed_from
    from mep_ros.core.learner.skills import ArmStats, Skill

    def stats(arm, samples):
        st = ArmStats(arm, initial=True)
        for state, ok in samples:
            st.record(state, ok, 256, random.Random(0))
        return st

    good = stats((0,), [(0b0100, True)] * 6 + [(0, False)])
    fair = stats((1,), [(0b0100, True), (0b0010, False), (0b0001, False)])
    assert failed_from(good, 0) and not failed_from(good, 0b0100) and not failed_from(fair, 0)
    sk = Skill((3, 1), "f3", {(0,): good, (1,): fair})
    conds = Preconditions(CHAIN4_EFFECTS, 4)

    def select(cfg, greedy):
        sel = Selector(
            cfg,
            random.Random(0),
            StateMemory(CHAIN4_EFFECTS, 4, 8),
            conds,
            Repairer(conds, CHAIN4_PRODUCERS, CHAIN4_EFFECTS, 4),
            {(3, 1): sk},
            lambda arm: [str(e) for e in arm],
        )
        return sel.select(sk, 0, greedy, []).arm

    cfg = MepConfig(conditions=False, epsilon=0.0)
    assert select(cfg, greedy=False) == (1,)
    assert select(cfg, greedy=True) == (
        0,
    )  # evaluation keeps the best record (measured better, docs/learner.md)
    assert select(cfg.replace(avoid_failed=False), greedy=False) == (0,)
    assert not MepConfig.paper().avoid_failed and MepConfig().avoid_failed


def test_goal_share_rehearses_the_goal_late_in_the_budget():
    """After goal_after of the budget, goal_share of the skill targets are the world's goal (Mining:
    necklace)."""
    world = load_world("mining")

    def goal_calls(cfg):
        agent = MepAgent(LocalPort(world.copy()).interface, cfg, 3)
        calls = []
        necklace = 1 << world.features.index("necklace")
        w = world.copy()
        w.reset(seed=3)
        port = LocalPort(w)
        # top-level calls in the second half while the goal does not hold (once it holds, the
        # episode goes elsewhere)
        agent.add_listener(
            lambda e: (
                calls.append(e["skill"])
                if e["event"] == "skill_executed"
                and e["depth"] == 0
                and not e["start_state"] & necklace
                and agent.total_steps >= 200
                else None
            )
        )
        agent.train(port, 400)
        return sum(1 for s in calls if "necklace" in s), len(calls)

    # optimistic goal plans off in both: their episodes take primitive steps, not skill calls
    focused, n_focused = goal_calls(MepConfig(goal_share=1.0, goal_after=0.5, goal_probes=0.0))
    plain, n_plain = goal_calls(MepConfig(goal_share=0.0, goal_probes=0.0))
    assert n_focused and n_plain
    assert focused / n_focused > 2 * (plain / n_plain) and focused >= 10, (
        focused,
        n_focused,
        plain,
        n_plain,
    )
    assert MepConfig.paper().goal_share == 0.0


def test_frontier_batch_reaches_several_new_features_before_one_test():
    """get_g (needs c) failed only at {}; a, b and c are each one known-working step away. With the
    batch the evaluation turns on all three before it tries get_g once (a failure would have ruled
    out all three at once); without it get_g is tried after each new feature until c happens to be
    on."""
    from mep_ros.core.world_file import world_from_dict

    world = world_from_dict(
        {
            "version": 1,
            "name": "fan3",
            "features": ["a", "b", "c", "g"],
            "actions": [
                {"name": "get_a", "effects": {"a": 1}},
                {"name": "get_b", "effects": {"b": 1}},
                {"name": "get_c", "effects": {"c": 1}},
                {"name": "get_g", "effects": {"g": 1}, "condition": "c == 1"},
            ],
            "episode_length": 12,
            "goal": {"g": 1},
            "noise": {"model": "none", "p": 0.0},
        }
    )

    def g_tries(cfg, seed):
        agent = MepAgent(WorldInterface.of(world), cfg, seed=seed)
        for _ in range(3):
            for a in range(3):
                agent.observe(0, a, 1 << a)
            agent.observe(0, 3, 0)
        res = agent.pursue({"g": 1}, LocalPort(world.copy()), 12)
        assert res.success, res
        return res.actions.count("get_g")

    assert MepConfig().frontier_batch >= 3 and MepConfig.paper().frontier_batch == 0
    assert all(g_tries(MepConfig(), seed) == 1 for seed in range(8))
    assert max(g_tries(MepConfig(frontier_batch=0), seed) for seed in range(8)) > 1
