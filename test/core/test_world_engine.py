"""World engine: benchmark worlds, Table 1 figures, plans, determinism, noise rates."""

from __future__ import annotations

import math
import random

import pytest

from mep_ros.core.errors import ConfigError, UnknownNameError
from mep_ros.core.generator import random_world
from mep_ros.core.oracle import OraclePolicy, relevant_actions, shortest_plan
from mep_ros.core.stats import structure_stats
from mep_ros.core.world import Noise
from mep_ros.core.world_file import builtin_worlds, load_world, world_from_dict, world_to_dict

BENCHMARK_WORLDS = ["mining", "mining_v2", "baking", "random"]


def test_builtin_worlds_present():
    assert set(BENCHMARK_WORLDS) <= set(builtin_worlds())


@pytest.mark.parametrize(
    "name,nodes,mean,std,space,ep",
    [
        ("mining", 22, 2.27, 1.05, 2**22, 40),
        ("mining_v2", 22, 3.18, 1.77, 2**22, 80),
        ("baking", 30, 2.00, 0.37, 2**30, 60),
        ("random", 100, 1.32, 0.71, 2**100, 100),
    ],
)
def test_table1_figures(name, nodes, mean, std, space, ep):
    w = load_world(name)
    s = structure_stats(w)
    assert (s.nodes, s.actions, s.state_space, w.episode_length) == (nodes, nodes, space, ep)
    assert round(s.edges_per_node_mean, 2) == mean
    assert round(s.edges_per_node_std, 2) == std


def test_table1_edge_counts():
    assert structure_stats(load_world("mining")).required_edges == 28
    v2 = structure_stats(load_world("mining_v2"))
    assert (v2.required_edges, v2.consumption_edges) == (28, 20)
    from mep_ros.core.conditions import features_of

    rnd = load_world("random")
    assert sum(len(features_of(a.condition)) for a in rnd.actions) == 192  # parent entries
    assert sum(not features_of(a.condition) for a in rnd.actions) == 15  # roots


@pytest.mark.parametrize(
    "name,length", [("mining", 13), ("mining_v2", 15), ("baking", 24), ("random", 3)]
)
def test_shortest_plans(name, length):
    w = load_world(name)
    plan = shortest_plan(w)
    assert len(plan) == length
    s = w.initial_state
    for a in plan:  # the plan really works without noise, every step applicable
        assert w.applicable(s, a)
        s = w.apply(s, a)
    assert w.satisfies(s)


def test_random_plan_uses_or_semantics():
    w = load_world("random")
    assert [w.actions[a].name for a in shortest_plan(w)] == ["a47", "a91", "a99"]


def test_mining_v2_consumes():
    w = load_world("mining_v2")
    s = w.apply(w.initial_state, w.action_id("get_wood"))
    s2 = w.apply(s, w.action_id("make_stick"))
    assert w.to_array(s2)[w.feature_id("stick")] == 1 and w.to_array(s2)[w.feature_id("wood")] == 0
    # make_bow now fails (wood was consumed): a failed action is a no-op
    s3 = w.apply(w.apply(s2, w.action_id("get_string")), w.action_id("make_bow"))
    assert w.to_array(s3)[w.feature_id("bow")] == 0


def test_failed_action_is_noop_and_condition_hidden_in_info():
    w = load_world("mining").with_noise(Noise("none"))
    w.reset(seed=1)
    s, info = w.step("make_necklace")
    assert s == w.initial_state and info.condition_held is False and info.flipped == 0
    s, info = w.step("get_wood")
    assert info.condition_held and w.to_array(s)[0] == 1


@pytest.mark.parametrize("name", BENCHMARK_WORLDS)
def test_determinism_rollout(name):
    """Two copies, one seed, the same random action sequence: identical states at every step."""
    w1, w2 = load_world(name), load_world(name)
    w1.reset(seed=123), w2.reset(seed=123)
    pick = random.Random(7)
    for _ in range(2000):
        a = pick.randrange(w1.n_actions)
        s1, i1 = w1.step(a)
        s2, i2 = w2.step(a)
        assert s1 == s2 and i1 == i2
    # another seed diverges (noise differs)
    w3 = load_world(name)
    w3.reset(seed=124)
    pick = random.Random(7)
    w1.reset(seed=123)
    diverged = False
    for _ in range(2000):
        a = pick.randrange(w1.n_actions)
        if w1.step(a)[0] != w3.step(a)[0]:
            diverged = True
            break
    assert diverged


def _flip_counts(world, steps, seed):
    world.reset(seed=seed)
    pick = random.Random(seed + 1)
    flips = 0
    per_step_multi = 0
    primary_flipped = 0
    for _ in range(steps):
        a = pick.randrange(world.n_actions)
        _, info = world.step(a)
        n = bin(info.flipped).count("1")
        flips += n
        per_step_multi += n > 1
        if info.flipped >> world.actions[a].primary & 1:
            primary_flipped += 1
        world.reset()
    return flips, per_step_multi, primary_flipped


def test_single_flip_rate():
    """p = 0.05: 100k steps flip 5,000 ± 4 sigma (sigma ~ 69), never more than one, never the acting
    feature."""
    w = load_world("mining")
    n = 100_000
    flips, multi, prim = _flip_counts(w, n, seed=5)
    sigma = math.sqrt(n * 0.05 * 0.95)
    assert abs(flips - n * 0.05) < 4 * sigma
    assert multi == 0 and prim == 0


def test_independent_flip_rate():
    w = load_world("mining").with_noise(Noise("independent_flip", 0.05))
    n = 20_000
    flips, multi, _ = _flip_counts(w, n, seed=9)
    expected = n * 22 * 0.05
    sigma = math.sqrt(n * 22 * 0.05 * 0.95)
    assert abs(flips - expected) < 4 * sigma
    assert multi > 0


def test_no_noise_is_deterministic():
    w = load_world("baking").with_noise(Noise("none"))
    assert _flip_counts(w, 5000, seed=1)[0] == 0


def test_noise_validation():
    with pytest.raises(ConfigError, match="unknown noise model"):
        Noise("gaussian")
    with pytest.raises(ConfigError, match="probability"):
        Noise("single_flip", 1.5)


def test_simulate_uses_callers_rng_only():
    w = load_world("mining")
    w.reset(seed=3)
    before = w.state
    r1, r2 = random.Random(11), random.Random(11)
    seq1 = [w.simulate(0, 0, r1) for _ in range(500)]
    seq2 = [w.simulate(0, 0, r2) for _ in range(500)]
    assert seq1 == seq2 and w.state == before


def test_oracle_policy_reaches_goal_under_noise():
    w = load_world("mining")
    successes = 0
    for seed in range(20):
        env = w.copy()
        env.reset(seed=seed)
        pol = OraclePolicy(env)
        for _ in range(env.episode_length):
            if env.satisfies(env.state):
                break
            a = pol.act(env.state)
            if a is None:
                break
            env.step(a)
        successes += env.satisfies(env.state)
    assert successes >= 19


def test_relevant_actions_prune():
    w = load_world("mining")
    names = {w.actions[a].name for a in relevant_actions(w, ["necklace"])}
    assert "make_bow" not in names and "make_necklace" in names and len(names) == 13


def test_round_trip_world_dict():
    for name in BENCHMARK_WORLDS:
        w = load_world(name)
        w2 = world_from_dict(world_to_dict(w), "rt")
        assert w2.features == w.features and w2.goal == w.goal and w2.curriculum == w.curriculum
        for a, b in zip(w.actions, w2.actions):
            assert (a.name, a.dnf, a.effect.set_mask, a.effect.clear_mask, a.primary) == (
                b.name,
                b.dnf,
                b.effect.set_mask,
                b.effect.clear_mask,
                b.primary,
            )


def test_generator_seeded_and_acyclic():
    a, b, c = random_world(50, seed=4), random_world(50, seed=4), random_world(50, seed=5)
    assert [x.dnf for x in a.actions] == [x.dnf for x in b.actions]
    assert [x.dnf for x in a.actions] != [x.dnf for x in c.actions]
    assert a.dag  # generated worlds are validated acyclic
    assert shortest_plan(
        a
    )  # the last node is reachable (node 0 has no condition; OR keeps it reachable)


def test_unknown_names():
    w = load_world("mining")
    with pytest.raises(UnknownNameError, match="no action 'fly'"):
        w.action_id("fly")
    with pytest.raises(UnknownNameError, match="unknown world"):
        load_world("atlantis")


def test_state_arrays():
    w = load_world("mining")
    s = w.from_array([1, 0, 1] + [0] * 19)
    assert s == 0b101 and list(w.to_array(s)[:3]) == [1, 0, 1]
    with pytest.raises(ConfigError):
        w.from_array([0, 1])


@pytest.mark.parametrize("name", BENCHMARK_WORLDS)
def test_fast_condition_paths_agree_with_dnf(name):
    """The compiled fast paths (conjunction, OR of bits) agree with the reference DNF evaluation."""
    from mep_ros.core.conditions import dnf_holds

    w = load_world(name)
    rng = random.Random(0)
    for _ in range(3000):
        s = rng.getrandbits(w.n_features) & rng.getrandbits(w.n_features)
        a = rng.randrange(w.n_actions)
        assert w.applicable(s, a) == dnf_holds(w.actions[a].dnf, s)
        expect = w.actions[a].effect.apply(s) if dnf_holds(w.actions[a].dnf, s) else s
        assert w.apply(s, a) == expect
