"""Small worlds for tests: the chain (``a_i`` makes ``f_i`` once ``f_{i-1}`` holds) as a mapping, a
World and YAML text, and the tiny world of the baselines (a -> b -> c -> goal, a distractor, a
consuming action)."""

from __future__ import annotations

from typing import Any


def chain_dict(n: int = 3, noise: float = 0.0) -> dict[str, Any]:
    """The ``n``-feature chain: ``a0`` makes ``f0``, ``a_i`` makes ``f_i`` and needs ``f_{i-1}``;
    the goal ``f_{n-1} = 1`` (a chain of ``n`` actions), ``4 n`` steps an episode, single-flip noise
    ``noise`` (or none)."""
    feats = [f"f{i}" for i in range(n)]
    actions: list[dict[str, Any]] = [{"name": "a0", "effects": {"f0": 1}}]
    actions += [
        {"name": f"a{i}", "effects": {f"f{i}": 1}, "condition": f"f{i - 1} == 1"}
        for i in range(1, n)
    ]
    return {
        "version": 1,
        "name": f"chain{n}",
        "features": feats,
        "actions": actions,
        "noise": {"model": "single_flip" if noise else "none", "p": noise},
        "episode_length": 4 * n,
        "goal": {feats[-1]: 1},
    }


def chain_world(n: int = 3, noise: float = 0.0) -> Any:
    """:func:`chain_dict` as a ``World``."""
    from mep_ros.core.world_file import world_from_dict

    return world_from_dict(chain_dict(n, noise))


def chain_text(n: int, dag: bool = True, back_edge: bool = False) -> str:
    """The chain as a world file's YAML (``name: chain``, 10 steps an episode); ``back_edge``:
    ``a0`` needs ``f_{n-1}``, which closes a cycle."""
    lines = ["name: chain", f"dag: {str(dag).lower()}", "features:"] + [
        f"  - f{i}" for i in range(n)
    ]
    lines += [
        "actions:",
        "  - {name: a0, effects: {f0: 1}" + (f", condition: f{n - 1} == 1}}" if back_edge else "}"),
    ]
    lines += [
        f"  - {{name: a{i}, effects: {{f{i}: 1}}, condition: f{i - 1} == 1}}" for i in range(1, n)
    ]
    lines += ["episode_length: 10", f"goal: {{f{n - 1}: 1}}", ""]
    return "\n".join(lines)


def tiny_dict(noise: str = "none", consume: bool = True) -> dict[str, Any]:
    """A chain a -> b -> c -> goal (4 steps), plus a distractor; ``consume``: make_c uses up b."""
    actions = [
        {"name": "get_a", "effects": {"a": 1}},
        {"name": "make_b", "effects": {"b": 1}, "condition": "a == 1"},
        {
            "name": "make_c",
            "effects": ({"c": 1, "b": 0} if consume else {"c": 1}),
            "condition": "a == 1 and b == 1",
        },
        {"name": "make_goal", "effects": {"goal": 1}, "condition": "c == 1"},
        {"name": "get_junk", "effects": {"junk": 1}},
    ]
    return {
        "version": 1,
        "name": "tiny",
        "features": ["a", "b", "c", "goal", "junk"],
        "actions": actions,
        "episode_length": 12,
        "goal": {"goal": 1},
        "noise": {"model": noise, "p": 0.05},
    }


#: A 4-feature chain world's interface, as the learner's mechanisms see it: action ``i`` sets
#: feature ``i`` (``CHAIN4_EFFECTS``), each action's known effect mask (``CHAIN4_KNOWN``) and the
#: producer of each literal (``CHAIN4_PRODUCERS``).
CHAIN4_EFFECTS = [[(i, 1)] for i in range(4)]
CHAIN4_KNOWN = [(1 << i, 1 << i) for i in range(4)]
CHAIN4_PRODUCERS = {(i, 1): [i] for i in range(4)}


def chain4_preconditions(samples: list[tuple[int, int, bool]]) -> Any:
    """``Preconditions`` of the 4-feature chain fed with ``(action, before, success)`` samples."""
    from mep_ros.core.learner.preconditions import Preconditions

    p = Preconditions(CHAIN4_EFFECTS, 4)
    for a, before, ok in samples:
        p.observe(a, before, before | (1 << a) if ok else before)
    return p
