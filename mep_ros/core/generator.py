"""Seeded random worlds: the original authors' procedure, and deeper layered worlds with a chosen
plan length.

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
from .params import check_all, checked_dataclass, describe, integer, number
from .world import World
from .world_file import world_from_dict

#: The options of :func:`random_world_dict` (``nodes`` has no default: it is always given).
RANDOM_OPTIONS = {
    "nodes": integer(None, "features of the world, one action each", min=1, max=4096),
    "lam": number(2.0, "Poisson rate of a node's number of parents", min=0.0, min_open=True),
}


def random_world_dict(
    nodes: int,
    seed: int,
    lam: float = RANDOM_OPTIONS["lam"].default,
    name: str | None = None,
    episode_length: int | None = None,
) -> dict:
    """A world-file mapping for a random world of ``nodes`` features (:data:`RANDOM_OPTIONS`)."""
    check_all("random_world_dict", RANDOM_OPTIONS, {"nodes": nodes, "lam": lam})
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


def random_world(nodes: int, seed: int, lam: float = RANDOM_OPTIONS["lam"].default) -> World:
    """A compiled random world (see :func:`random_world_dict`)."""
    return world_from_dict(
        random_world_dict(nodes, seed, lam), f"<random nodes={nodes} seed={seed}>"
    )


def wide_world_dict(features: int, actions: int, seed: int, name: str | None = None) -> dict:
    """A seeded world with many actions per feature, the shape of a grounded planning problem (for
    cost benchmarks).

    Action ``j`` sets feature ``j % features``, so each feature has about ``actions / features``
    producers, each with its own condition: the first producer of each of the first ``max(2,
    features // 20)`` features needs nothing; every other producer needs all of 1-3 features of
    lower index, and uses one of them up (sets it to
    0) with probability 0.3. The goal is the last feature; noise single_flip 0.05.
    """
    check_all(
        "wide_world_dict",
        {
            "features": RANDOM_OPTIONS["nodes"],
            "actions": integer(None, "actions", min=1, max=65536),
        },
        {"features": features, "actions": actions},
    )
    rng = np.random.default_rng(seed)
    width = max(2, len(str(features - 1)))
    fname = [f"f{i:0{width}d}" for i in range(features)]
    roots = max(2, features // 20)
    out = []
    for j in range(actions):
        t = j % features
        a: dict = {"name": f"a{j:0{len(str(actions - 1))}d}_{fname[t]}", "effects": {fname[t]: 1}}
        if t > 0 and not (t < roots and j < features):
            k = int(rng.integers(1, 4))
            parents = [int(p) for p in rng.choice(t, size=min(t, k), replace=False)]
            a["condition"] = " and ".join(f"{fname[p]} == 1" for p in parents)
            if rng.random() < 0.3:
                a["effects"][fname[int(rng.choice(parents))]] = 0
        out.append(a)
    return {
        "version": 1,
        "name": name or f"wide_{features}x{actions}_s{seed}",
        "description": f"Wide generated world: {features} features, {actions} actions, seed "
        f"{seed}.",
        "dag": True,
        "features": fname,
        "actions": out,
        "noise": {"model": "single_flip", "p": 0.05},
        "episode_length": 100,
        "goal": {fname[-1]: 1},
    }


@checked_dataclass
class DeepOptions:
    """The options of :func:`deep_world_dict` (also the ``mep worlds generate --deep`` options)."""

    depth: int = integer(
        6,
        "layers above the raw features (the longest required chain is depth + 1 actions)",
        min=1,
        max=64,
    )
    width: int = integer(3, "nodes per layer below the top one", min=1, max=64)
    and_share: float = number(
        0.6,
        "probability that an action needs all its parents (AND) rather than one (OR)",
        min=0.0,
        max=1.0,
    )
    max_parents: int = integer(
        3,
        "most parents of a node (one from the layer below, the rest from any lower one)",
        min=1,
        max=8,
    )
    consume: float = number(
        0.25, "probability that an AND action uses up one of its ingredients", min=0.0, max=1.0
    )
    irrelevant: int = integer(
        6, "extra features whose actions the goal never needs", min=0, max=256
    )
    noise: float = number(0.05, "single-flip noise probability (0 = none)", min=0.0, max=1.0)
    min_plan: int = integer(8, "shortest allowed oracle plan to the goal", min=1, max=10_000)
    max_plan: int = integer(
        20, "longest allowed oracle plan to the goal (>= min_plan)", min=1, max=10_000
    )

    def __post_init__(self) -> None:
        if self.min_plan > self.max_plan:
            raise ConfigError(
                f"DeepOptions.max_plan: got {self.max_plan!r}; allowed: an integer >= min_plan "
                f"({self.min_plan})"
            )


#: Defaults of :func:`deep_world_dict` (the ``mep worlds generate --deep`` option defaults).
DEEP_DEFAULTS = {row["name"]: row["default"] for row in describe(DeepOptions)}


def _deep_candidate(
    rng: np.random.Generator,
    depth: int,
    width: int,
    and_share: float,
    max_parents: int,
    consume: float,
    irrelevant: int,
) -> tuple[list[str], list[dict], str]:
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
                parents = [first] + (
                    [int(x) for x in rng.choice(extra, size=n_extra, replace=False)]
                    if n_extra
                    else []
                )
                is_and = len(parents) == 1 or rng.random() < and_share
                a["condition"] = (" and " if is_and else " or ").join(
                    f"{names[p]} == 1" for p in parents
                )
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
            parents = [
                int(x)
                for x in rng.choice(
                    relevant, size=min(len(relevant), int(rng.integers(1, 3))), replace=False
                )
            ]
            a["condition"] = " and ".join(f"{names[p]} == 1" for p in parents)
        actions.append(a)
    return names, actions, names[layers[-1][0]]


def deep_world_dict(
    seed: int, name: str | None = None, tries: int = 200, **options: int | float
) -> tuple[dict, int]:
    """A seeded layered world whose goal's shortest plan has ``min_plan``-``max_plan`` steps
    (``options``: :class:`DeepOptions`).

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

    o = DeepOptions(**options)  # type: ignore[arg-type]
    rng = np.random.default_rng(seed)
    for _ in range(tries):
        names, actions, goal = _deep_candidate(
            rng, o.depth, o.width, o.and_share, o.max_parents, o.consume, o.irrelevant
        )
        d = {
            "version": 1,
            "name": name or f"deep_s{seed}",
            "dag": True,
            "features": names,
            "actions": actions,
            "noise": {"model": "single_flip" if o.noise > 0 else "none", "p": float(o.noise)},
            "episode_length": 40,
            "goal": {goal: 1},
        }
        world = world_from_dict(d, "<deep candidate>")
        try:
            n = len(shortest_plan(world, world.initial_state, {goal: 1}))
        except MepError:
            continue
        if o.min_plan <= n <= o.max_plan:
            d["episode_length"] = max(40, 4 * n)
            d["description"] = (
                f"Deep generated world: seed {seed}, depth {o.depth}, width {o.width}, AND share "
                f"{o.and_share}, consume {o.consume}, {o.irrelevant} irrelevant features; oracle "
                f"plan {n} steps."
            )
            return d, n
    raise ConfigError(
        f"deep world seed {seed}: no candidate with a {o.min_plan}-{o.max_plan}-step plan in "
        f"{tries} draws "
        "(change depth, width or the plan range)"
    )


def deep_world(seed: int, **options: object) -> World:
    """A compiled deep world (see :func:`deep_world_dict`)."""
    d, _ = deep_world_dict(seed, **options)  # type: ignore[arg-type]
    return world_from_dict(d, f"<deep seed={seed}>")
