"""Seeded random worlds: the original authors' procedure, and deeper layered worlds with a chosen plan length.

:func:`random_world_dict` is the published procedure: node *i* draws ``min(i, Poisson(lam))``
distinct parents uniformly from nodes ``0..i-1`` (so the graph is acyclic); action *i* sets
feature *i* to 1 when any one of its parents is 1 (OR semantics, as in the published Random
world). The test goal is the last feature; its goals are 1-5 steps from the start.

:func:`deep_world_dict` builds layered worlds whose goal needs a long chain (see its docstring):
depth, AND/OR mix, consuming effects and irrelevant features are options, and the defaults give
goals whose shortest plan (the oracle's) is 8-20 steps.
"""

from __future__ import annotations

import numpy as np

from .errors import ConfigError, MepError
from .world import World
from .world_file import world_from_dict


def random_world_dict(nodes: int, seed: int, lam: float = 2.0, name: str | None = None,
                      episode_length: int | None = None) -> dict:
    """A world-file mapping for a random world of ``nodes`` features."""
    if isinstance(nodes, bool) or not isinstance(nodes, int) or not 1 <= nodes <= 4096:
        raise ConfigError(f"nodes: expected an integer from 1 to 4096, got {nodes!r}")
    if not lam > 0:
        raise ConfigError(f"lam: expected a positive Poisson rate, got {lam!r}")
    rng = np.random.default_rng(seed)
    width = max(2, len(str(nodes - 1)))
    fname = [f"f{i:0{width}d}" for i in range(nodes)]
    actions = []
    for i in range(nodes):
        k = min(i, int(rng.poisson(lam)))
        parents = [int(p) for p in rng.choice(i, size=k, replace=False)] if k else []
        a: dict = {"name": f"a{i:0{width}d}", "effects": {fname[i]: 1}}
        if parents:
            a["condition"] = " or ".join(f"{fname[p]} == 1" for p in parents)
        actions.append(a)
    return {
        "version": 1,
        "name": name or f"random_{nodes}_s{seed}",
        "description": f"Random world: {nodes} nodes, Poisson({lam}) OR-parents, seed {seed}.",
        "dag": True,
        "features": fname,
        "actions": actions,
        "noise": {"model": "single_flip", "p": 0.05},
        "episode_length": episode_length or max(10, nodes),
        "goal": {fname[-1]: 1},
    }


def random_world(nodes: int, seed: int, lam: float = 2.0) -> World:
    """A compiled random world (see :func:`random_world_dict`)."""
    return world_from_dict(random_world_dict(nodes, seed, lam), f"<random nodes={nodes} seed={seed}>")


#: Defaults of :func:`deep_world_dict` (also the ``mep worlds generate --deep`` options).
DEEP_DEFAULTS = {"depth": 6, "width": 3, "and_share": 0.6, "max_parents": 3, "consume": 0.25, "irrelevant": 6,
                 "noise": 0.05, "min_plan": 8, "max_plan": 20}


def _deep_candidate(rng: np.random.Generator, depth: int, width: int, and_share: float, max_parents: int,
                    consume: float, irrelevant: int) -> tuple[list[str], list[dict], str]:
    layers: list[list[int]] = []
    names: list[str] = []
    actions: list[dict] = []
    for k in range(depth + 1):
        layer = []
        for j in range(width if k < depth else 1):
            i = len(names)
            names.append(f"l{k}_{j}")
            layer.append(i)
            a: dict = {"name": f"make_l{k}_{j}", "effects": {names[i]: 1}}
            if k > 0:
                below = [x for lay in layers for x in lay]
                first = int(rng.choice(layers[-1]))
                extra = [x for x in below if x != first]
                n_extra = min(len(extra), int(rng.integers(0, max_parents)))
                parents = [first] + ([int(x) for x in rng.choice(extra, size=n_extra, replace=False)] if n_extra else [])
                is_and = len(parents) == 1 or rng.random() < and_share
                a["condition"] = (" and " if is_and else " or ").join(f"{names[p]} == 1" for p in parents)
                if is_and and rng.random() < consume:
                    a["effects"][names[int(rng.choice(parents))]] = 0  # uses up one ingredient
            actions.append(a)
        layers.append(layer)
    relevant = [x for lay in layers for x in lay]
    for j in range(irrelevant):
        i = len(names)
        names.append(f"x{j}")
        a = {"name": f"make_x{j}", "effects": {names[i]: 1}}
        if rng.random() < 0.7:
            parents = [int(x) for x in rng.choice(relevant, size=min(len(relevant), int(rng.integers(1, 3))),
                                                  replace=False)]
            a["condition"] = " and ".join(f"{names[p]} == 1" for p in parents)
        actions.append(a)
    return names, actions, names[layers[-1][0]]


def deep_world_dict(seed: int, depth: int = 6, width: int = 3, and_share: float = 0.6, max_parents: int = 3,
                    consume: float = 0.25, irrelevant: int = 6, noise: float = 0.05, min_plan: int = 8,
                    max_plan: int = 20, name: str | None = None, tries: int = 200) -> tuple[dict, int]:
    """A seeded layered world whose goal's shortest plan has ``min_plan``-``max_plan`` steps.

    Layer 0 holds ``width`` raw features (actions without a condition); each node of layers
    ``1..depth`` needs one node of the layer below (so the longest required chain is ``depth + 1``
    actions) plus up to ``max_parents - 1`` nodes of any lower layer, all of them (AND, with
    probability ``and_share``) or any one (OR). An AND action consumes one of its ingredients
    (sets it to 0) with probability ``consume``. ``irrelevant`` extra features have actions that
    the goal never needs (some conditioned on relevant features). The goal is the single top node.
    Candidates are drawn from the seed until the oracle's plan length is in range.

    Returns:
        The world-file mapping and the oracle's plan length (also in the description).

    Raises:
        ConfigError: a bad option, or no candidate in range after ``tries`` draws.
    """
    from .oracle import shortest_plan

    for key, v, lo, hi in (("depth", depth, 1, 64), ("width", width, 1, 64), ("max_parents", max_parents, 1, 8),
                           ("irrelevant", irrelevant, 0, 256), ("min_plan", min_plan, 1, 10_000),
                           ("max_plan", max_plan, 1, 10_000)):
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            raise ConfigError(f"{key}: expected an integer from {lo} to {hi}, got {v!r}")
    for key, v in (("and_share", and_share), ("consume", consume), ("noise", noise)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0.0 <= float(v) <= 1.0:
            raise ConfigError(f"{key}: expected a number in [0, 1], got {v!r}")
    if min_plan > max_plan:
        raise ConfigError(f"min_plan {min_plan} is above max_plan {max_plan}")
    rng = np.random.default_rng(seed)
    for _ in range(tries):
        names, actions, goal = _deep_candidate(rng, depth, width, and_share, max_parents, consume, irrelevant)
        d = {"version": 1, "name": name or f"deep_s{seed}", "dag": True, "features": names, "actions": actions,
             "noise": {"model": "single_flip" if noise > 0 else "none", "p": float(noise)},
             "episode_length": 40, "goal": {goal: 1}}
        world = world_from_dict(d, "<deep candidate>")
        try:
            n = len(shortest_plan(world, world.initial_state, {goal: 1}))
        except MepError:
            continue
        if min_plan <= n <= max_plan:
            d["episode_length"] = max(40, 4 * n)
            d["description"] = (f"Deep generated world: seed {seed}, depth {depth}, width {width}, AND share "
                                f"{and_share}, consume {consume}, {irrelevant} irrelevant features; oracle plan {n} steps.")
            return d, n
    raise ConfigError(f"deep world seed {seed}: no candidate with a {min_plan}-{max_plan}-step plan in {tries} draws "
                      "(change depth, width or the plan range)")


def deep_world(seed: int, **options: object) -> World:
    """A compiled deep world (see :func:`deep_world_dict`)."""
    d, _ = deep_world_dict(seed, **options)  # type: ignore[arg-type]
    return world_from_dict(d, f"<deep seed={seed}>")
