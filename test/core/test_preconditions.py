"""Tests of learned preconditions, precondition repair, and propose == execute, through the public
API."""

from __future__ import annotations

import random

import pytest

from mep_ros.core.errors import ConfigError
from mep_ros.core.generator import deep_world_dict
from mep_ros.core.learner import VARIANTS, MepAgent, MepConfig
from mep_ros.core.learner.condition_fit import fit_condition
from mep_ros.core.learner.preconditions import Preconditions
from mep_ros.core.port import LocalPort
from mep_ros.core.world_file import load_world, world_from_dict


def _samples(cond, n_features=10, n=300, flip=0.0, seed=0):
    rng = random.Random(seed)
    counts: dict[int, list[int]] = {}
    for _ in range(n):
        s = rng.getrandbits(n_features)
        ok = cond(s) != (rng.random() < flip)
        counts.setdefault(s, [0, 0])[0 if ok else 1] += 1
    states = list(counts)
    return states, [counts[s][0] for s in states], [counts[s][1] for s in states], n_features


def test_condition_learning_and():
    c, _ = fit_condition(*_samples(lambda s: s & 0b101 == 0b101))
    assert c.form == "all" and set(c.literals) == {(0, 1), (2, 1)} and c.errors == 0


def test_condition_learning_or():
    c, _ = fit_condition(*_samples(lambda s: bool(s & 0b110)))
    assert c.form == "any" and set(c.literals) == {(1, 1), (2, 1)} and c.errors == 0


def test_condition_learning_tolerates_noise():
    """4 % of the outcomes flipped: the same literals, the misfits counted."""
    c, _ = fit_condition(*_samples(lambda s: s & 0b101 == 0b101, flip=0.04, seed=1))
    assert c.form == "all" and set(c.literals) == {(0, 1), (2, 1)} and c.errors > 0
    c, _ = fit_condition(*_samples(lambda s: bool(s & 0b110), flip=0.04, seed=2))
    assert c.form == "any" and set(c.literals) == {(1, 1), (2, 1)}


def test_condition_with_no_parents_and_unknown():
    c, _ = fit_condition(*_samples(lambda s: True))
    assert c.form == "none" and c.literals == () and c.holds(0)
    c, _ = fit_condition(*_samples(lambda s: False))
    assert c.form == "unknown" and c.holds(0) is None


def test_condition_with_a_negative_literal():
    c, _ = fit_condition(*_samples(lambda s: bool(s & 1) and not s & 0b1000))
    assert c.form == "all" and set(c.literals) == {(0, 1), (3, 0)}
    assert c.holds(0b0001) and not c.holds(0b1001)


# --------------------------------------------------------------------------- through the agent
def _world(actions, features, goal, noise=0.0):
    return world_from_dict(
        {
            "version": 1,
            "name": "t",
            "features": features,
            "actions": actions,
            "noise": {"model": "single_flip" if noise else "none", "p": noise},
            "episode_length": 30,
            "goal": goal,
        }
    )


def _trained(world, steps=600, seed=0, config=None):
    world.reset(seed=seed)
    port = LocalPort(world)
    ag = MepAgent(port.interface, config or MepConfig(), seed)
    ag.train(port, steps)
    return ag, port


def _conds(ag):
    return {
        c["action"]: (c["form"], sorted(map(tuple, c["literals"])))
        for c in ag.snapshot()["conditions"]
    }


def test_agent_learns_conditions_from_observed_transitions():
    w = _world(
        [
            {"name": "get_a", "effects": {"a": 1}},
            {"name": "get_b", "effects": {"b": 1}},
            {"name": "make_c", "effects": {"c": 1}, "condition": "a == 1 and b == 1"},
            {"name": "make_d", "effects": {"d": 1}, "condition": "a == 1 or b == 1"},
            {"name": "make_e", "effects": {"e": 1}, "condition": "c == 1 and d == 0"},
        ],
        ["a", "b", "c", "d", "e"],
        {"e": 1},
    )
    ag = MepAgent(LocalPort(w).interface, MepConfig(), 0)
    rng = random.Random(0)
    for _ in range(400):  # transitions someone else caused, from random states
        s = rng.getrandbits(5)
        a = rng.randrange(5)
        w.reset(state=s)
        after, _ = w.step(a)
        ag.observe(s, a, after)
    conds = _conds(ag)
    assert conds["get_a"] == ("none", [])
    assert conds["make_c"] == ("all", [("a", 1), ("b", 1)])
    assert conds["make_d"] == ("any", [("a", 1), ("b", 1)])
    assert conds["make_e"] == ("all", [("c", 1), ("d", 0)])
    snap = ag.snapshot()["conditions"][2]
    assert snap["successes"] > 0 and snap["failures"] > 0 and snap["errors"] >= 0


def _consuming_world():
    """make_b uses up a; make_g needs a and b: from nothing, b must be made before a."""
    return _world(
        [
            {"name": "get_a", "effects": {"a": 1}},
            {"name": "make_b", "effects": {"b": 1, "a": 0}, "condition": "a == 1"},
            {"name": "make_g", "effects": {"g": 1}, "condition": "a == 1 and b == 1"},
        ],
        ["a", "b", "g"],
        {"g": 1},
    )


def test_repair_orders_prerequisites_under_consumption():
    ag, _ = _trained(_consuming_world())
    assert _conds(ag)["make_g"] == ("all", [("a", 1), ("b", 1)])
    d = ag.propose("g_to_1", 0b000, greedy=True)
    assert d.reason == "repair"
    assert d.arm == ["skill:b_to_1", "skill:a_to_1", "make_g"]
    # a already holds, only b is missing, but making b uses a up: a is made again after b
    d = ag.propose("g_to_1", 0b001, greedy=True)
    assert d.arm == ["skill:b_to_1", "skill:a_to_1", "make_g"]
    # both hold: the action runs directly
    assert ag.propose("g_to_1", 0b011, greedy=True).reason == "direct"
    ew = _consuming_world()
    r = ag.execute("g_to_1", LocalPort(ew), 20, greedy=True)
    assert r.success and r.steps == 4


def test_a_repair_that_undoes_a_needed_feature_is_not_built():
    """get_a clears b and get_b clears a: no order gives both, so no repaired arm is built."""
    w = _world(
        [
            {"name": "get_a", "effects": {"a": 1, "b": 0}},
            {"name": "get_b", "effects": {"b": 1, "a": 0}},
            {"name": "make_g", "effects": {"g": 1}, "condition": "a == 1 and b == 1"},
        ],
        ["a", "b", "g"],
        {"g": 1},
    )
    ag, _ = _trained(w, steps=300)
    d = ag.propose("g_to_1", 0b000, greedy=True)
    assert d.reason != "repair"


def test_propose_is_what_execute_runs():
    """For many states, both greedy and exploring: propose's arm is the arm execute then runs."""
    world = load_world("mining_v2")
    ag, _ = _trained(world.copy(), steps=1500, seed=3)
    rng = random.Random(5)
    reasons = set()
    for k in range(60):
        state = rng.getrandbits(world.n_features)
        skill = ag.skill_names()[rng.randrange(len(ag.skill_names()))]
        greedy = k % 2 == 0
        d = ag.propose(skill, state, greedy=greedy)
        w = world.copy()
        w.reset(seed=k, state=state)
        r = ag.execute(skill, LocalPort(w), 30, greedy=greedy)
        assert r.arm == d.arm, (skill, state, greedy, d.reason)
        assert 0.0 <= d.probability <= 1.0
        reasons.add(d.reason)
    assert {"direct", "repair"} <= reasons


class _Calls(list):
    def append_args(self, *args):
        self.append(args)


def test_on_step_and_budget():
    world = load_world("mining")
    ag, _ = _trained(world.copy(), steps=1000, seed=1)
    for budget in (0, 1, 3, 7, 40):
        w = world.copy()
        w.reset(seed=2)
        calls = _Calls()
        r = ag.execute("necklace_to_1", LocalPort(w), budget, on_step=calls.append_args)
        assert r.steps <= budget and len(calls) == r.steps
        assert [c[0] for c in calls] == list(range(1, r.steps + 1))
        for steps_done, action, arm, element, state in calls:
            assert tuple(arm) == tuple(r.arm) and element in arm
            assert 0 <= action < ag.n_actions and isinstance(state, int)


def test_variants_and_validation_messages():
    assert VARIANTS["mep_plus"] == MepConfig() and VARIANTS["mep"] == MepConfig.paper()
    assert MepConfig().conditions and not MepConfig.paper().conditions
    with pytest.raises(
        ConfigError, match=r"MepConfig\.probe: got 1\.5; allowed: a number in \[0\.0, 1\.0\]"
    ):
        MepConfig(probe=1.5)
    with pytest.raises(
        ConfigError, match=r"repair_max: got 0; allowed: an integer >= 1 \(default 6\)"
    ):
        MepConfig(repair_max=0)
    with pytest.raises(
        ConfigError, match="success_model: got 'forest'; allowed: one of 'svm', 'logistic', 'beta'"
    ):
        MepConfig(success_model="forest")
    names = {d["name"] for d in MepConfig.describe()}
    assert {"conditions", "repair", "probe", "protect_repairs"} <= names


def test_deep_worlds_have_8_to_20_step_plans():
    for seed in range(4):
        d, n = deep_world_dict(seed)
        assert 8 <= n <= 20 and f"oracle plan {n} steps" in d["description"]
        assert (
            any(len(a.get("effects", {})) > 1 for a in d["actions"]) or seed
        )  # consuming effects occur
    d, n = deep_world_dict(0, depth=3, min_plan=1, max_plan=100, consume=0.0, irrelevant=0)
    assert all(len(a["effects"]) == 1 for a in d["actions"])
    with pytest.raises(
        ConfigError,
        match=r"^DeepOptions\.depth: got 0; allowed: an integer in \[1, 64\] \(default 6\)$",
    ):
        deep_world_dict(0, depth=0)
    with pytest.raises(
        ConfigError, match=r"^DeepOptions\.max_plan: got 4; allowed: an integer >= min_plan \(5\)$"
    ):
        deep_world_dict(0, min_plan=5, max_plan=4)


def test_library_keeps_conditions_and_show_prints_them(tmp_path, capsys):
    from mep_ros.cli import main
    from mep_ros.core.learner import load_library, save_library

    w = _consuming_world()
    ag, _ = _trained(w)
    path = save_library(ag, tmp_path / "lib.json")
    ag2 = load_library(path, LocalPort(_consuming_world()).interface)
    assert ag2.snapshot()["conditions"] == ag.snapshot()["conditions"]
    assert ag2.propose("g_to_1", 0, greedy=True).arm == ag.propose("g_to_1", 0, greedy=True).arm
    assert main(["library", "show", str(path)]) == 0
    out = capsys.readouterr().out
    assert "make_g" in out and "needs ALL of a=1, b=1" in out and "needs nothing" in out


def test_consumed_features_are_the_presumed_condition_until_the_data_speak():
    """An action that uses up features 0 and 1 (effects f0 := 0, f1 := 0, f2 := 1) is presumed to
    need them."""

    effects = [[(0, 1)], [(1, 1)], [(2, 1), (0, 0), (1, 0)], [(3, 1)]]
    p = Preconditions(effects, 4, consumed_prior=True)
    c = p.condition(2)
    assert c.form == "all" and c.literals == ((0, 1), (1, 1)) and c.successes == 0
    assert p.open_at(2, 0b0000)  # a presumption, not evidence: its outcome is still open everywhere
    assert Preconditions(effects, 4).condition(2).form == "unknown"  # off: nothing is presumed
    assert p.condition(3).form == "unknown"  # consumes nothing: nothing presumed
    p.observe(
        2, 0b0001, 0b0001
    )  # a failure where the presumption does not hold: consistent with it
    assert p.condition(2).literals == ((0, 1), (1, 1))
    p.observe(2, 0b1011, 0b1011)  # failures where it holds refute it (beyond the noise share)
    p.observe(2, 0b0011, 0b0011)
    assert p.condition(2).form == "unknown"
    q = Preconditions(effects, 4, consumed_prior=True)
    for _ in range(
        3
    ):  # successes: the data's fit replaces the presumption (here: only feature 3 matters)
        q.observe(2, 0b1000, 0b1100)
        q.observe(2, 0b0000, 0b0000)
    c = q.condition(2)
    assert c.form == "all" and c.literals == ((3, 1),) and c.successes == 3


def test_the_consumed_prior_carries_mining_v2_at_300_steps():
    """MiningV2's deep actions rarely work within 300 steps; presuming their consumed ingredients
    reaches the goal."""
    from mep_ros.core.learner.method import MepMethod

    world = load_world("mining_v2")
    wins = {
        on: sum(
            MepMethod("x", MepConfig(train_steps=300, consumed_prior=on))
            .run(world.copy(), seed)
            .status.value
            == "success"
            for seed in range(10)
        )
        for on in (True, False)
    }
    assert wins[True] >= 9 and wins[True] > wins[False], wins


def test_library_show_marks_a_presumed_condition():
    from mep_ros.core.learner.library_views import format_conditions

    world = load_world("mining_v2")
    out = format_conditions(
        MepAgent(LocalPort(world.copy()).interface, MepConfig(), 0), ["make_necklace"]
    )
    assert "presumed ALL of diamond=1, gold=1 (what it consumes)" in out and "0 successes" in out, (
        out
    )


def test_reachable_ties_name_a_feature_the_learner_has_seen_set():
    """Action 3 worked once, at {f0, f2}, and failed at {}: f0 and f2 explain that alike. Plain ties
    take the lowest index (f0); with reachable_ties, f2, which action 2 was seen to set (f0 only
    ever came on by noise). A refresh refits a condition whose preference moved since its fit, so a
    saved library decides alike."""
    effects = [[(i, 1)] for i in range(4)]

    def learner(reachable_ties):
        p = Preconditions(effects, 4, reachable_ties=reachable_ties)
        p.observe(3, 0b0101, 0b1101)
        p.observe(3, 0b0000, 0b0000)
        return p

    assert learner(False).condition(3).literals == ((0, 1),)
    p = learner(True)
    assert p.reachable() == 0b1000 and p.condition(3).literals == (
        (0, 1),
    )  # only f3 seen set: the plain tie
    p.observe(2, 0b0000, 0b0100)
    assert p.reachable() == 0b1100
    p.refresh()
    assert p.condition(3).literals == ((2, 1),)
    q = Preconditions(effects, 4, reachable_ties=True)
    q.load(p.to_list())
    assert q.condition(3).literals == p.condition(3).literals


def test_a_failure_that_noise_half_completes_is_not_a_success():
    """An action's success is its whole known effect: a failed try in which noise set one of the
    effect's features is a failure, so one such sample cannot cost a rarely working action the
    literal every real success had."""
    effects = [[(0, 1), (1, 0)]]  # sets f0, clears f1; truly needs f2
    p = Preconditions(effects, 4)
    assert p.observe(0, 0b0110, 0b0101) is True  # the whole effect: a success
    assert p.observe(0, 0b0010, 0b0000) is False  # f1 flipped off by noise, f0 not set: failure
    assert p.observe(0, 0b0010, 0b0010) is False
    for _ in range(3):
        assert p.observe(0, 0b0110, 0b0101) is True
        p.observe(0, 0b1010, 0b1000)  # more noise-half-completed failures without f2
    c = p.condition(0)
    assert c.form == "all" and (2, 1) in c.literals and c.errors == 0


def test_consumed_literals_outbid_a_coincidental_or():
    """Successes where f0, f1 (both consumed) and f4 held, and f2 or f3 happened to be on;
    failures where one of f0, f1, f4 was off, and f2 and f3 too. The OR (f2, f3) explains the
    samples with two literals; the consumed literals are presumed, so the AND wins."""
    won = [0b10111, 0b11011, 0b11111]
    lost = [0b10010, 0b10001, 0b00011]
    states = won + lost
    succ = [3] * 3 + [0] * 3
    fail = [0] * 3 + [3] * 3
    before, _ = fit_condition(states, succ, fail, 5)
    assert before.form == "any" and set(before.literals) == {(2, 1), (3, 1)}
    c, _ = fit_condition(states, succ, fail, 5, consumed=0b00011)
    assert c.form == "all" and set(c.literals) == {(0, 1), (1, 1), (4, 1)}
