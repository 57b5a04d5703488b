"""Loading, validating and finding world files (YAML, schema version 1).

A world file::

    version: 1                      # schema version (optional, default 1)
    name: mining                    # a ROS-name-safe token
    description: Crafting world ... # optional
    dag: true                       # optional: refuse cyclic condition graphs
    features: [wood, stone, ...]    # binary features, unique names
    initial_state: {}               # optional mapping feature: 0|1 (others are 0)
    actions:
      - name: make_stick
        effects: {stick: 1, wood: 0}   # feature: 0 | 1 | toggle  (first one is the acting feature)
        condition: wood == 1           # hidden: an expression, a list (all-of), {all|any: [...]}
        primary: stick                 # optional: the acting feature (default: first effect)
    noise: {model: single_flip, p: 0.05}   # single_flip | independent_flip | none
    episode_length: 40
    goal: {necklace: 1}
    curriculum: [{stick: 1}, {necklace: 1}]  # optional

Only the strict safe loader is used (:mod:`mep_ros.core.strict_yaml`, shared with robot files): it
refuses aliases (``*a`` of an ``&a``: an alias bomb expands exponentially), merge keys (``<<``),
tagged collections and duplicate keys, naming the line. Every problem raises :class:`WorldFileError`
naming the file, the entry (or line) and the field. Loading is linear in the file size.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any, Mapping

import yaml

from .conditions import AllOf, compile_dnf, features_of, parse_condition, required_features
from .errors import (
    ConfigError,
    MepError,
    UnknownNameError,
    WorldFileError,
    clip,
)
from .file_checks import built, check_header, check_name, goals, named_entries, read_text
from .strict_yaml import gc_paused, parse_document
from .world import Action, Effect, Noise, World

SCHEMA_VERSION = 1
_TOP_KEYS = {
    "version",
    "name",
    "description",
    "dag",
    "features",
    "initial_state",
    "actions",
    "noise",
    "episode_length",
    "goal",
    "curriculum",
    "pddl",
}
_ACTION_KEYS = {"name", "effects", "condition", "primary", "description"}
#: Largest world file read, in bytes (a guard against accidental huge inputs).
MAX_FILE_BYTES = 8 * 1024 * 1024


def _err(where: str, msg: str) -> WorldFileError:
    return WorldFileError(f"{where}: {msg}")


def _name(value: Any, where: str) -> str:
    return check_name(value, where, WorldFileError)


def _binary(value: Any, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value not in (0, 1):
        raise _err(where, f"features are binary: expected 0 or 1, got {clip(value)}")
    return value


def world_from_dict(data: Any, source: str = "<memory>") -> World:
    """Build and validate a :class:`World` from the parsed YAML mapping.

    Raises:
        WorldFileError: naming ``source``, the entry and the field that is wrong.
    """
    return built(_world_from_dict, data, source, WorldFileError)


def _world_from_dict(data: Any, src: str) -> World:
    name, description = check_header(
        data,
        src,
        "world",
        WorldFileError,
        _TOP_KEYS,
        ("name", "features", "actions", "episode_length", "goal"),
        SCHEMA_VERSION,
    )
    dag = data.get("dag", False)
    if not isinstance(dag, bool):
        raise _err(f"{src}: dag", f"expected true or false, got {dag!r}")
    features, index = _features(data["features"], src)
    initial = _initial_state(data.get("initial_state") or {}, index, src)
    actions: list[Action] = []
    for aname, where, a in named_entries(
        data["actions"], src, "action", _ACTION_KEYS, "name, effects, condition", WorldFileError
    ):
        actions.append(_action(aname, where, a, len(actions), index))
    noise = _noise(data.get("noise") or {}, src)
    ep = data["episode_length"]
    if isinstance(ep, bool) or not isinstance(ep, int) or ep <= 0:
        raise _err(f"{src}: episode_length", f"expected a positive integer, got {ep!r}")
    goal, curriculum = goals(data, index, src, WorldFileError)

    if dag:
        _check_acyclic(actions, features, src)
    return World(
        name,
        tuple(features),
        tuple(actions),
        initial,
        goal,
        ep,
        noise,
        description,
        curriculum,
        SCHEMA_VERSION,
        src,
        dag,
        _pddl_names(data.get("pddl"), index, actions, src),
    )


def _features(feats: Any, src: str) -> tuple[list[str], dict[str, int]]:
    """The feature names, and name -> index."""
    if not isinstance(feats, list) or not feats:
        raise _err(f"{src}: features", "expected a non-empty list of feature names")
    features: list[str] = []
    index: dict[str, int] = {}  # the membership test is a dict's (a list's made loading quadratic)
    for i, f in enumerate(feats):
        fname = _name(f, f"{src}: features[{i}]")
        if fname in index:
            raise _err(f"{src}: features[{i}]", f"duplicate feature name {fname!r}")
        index[fname] = i
        features.append(fname)
    return features, index


def _initial_state(init: Any, index: Mapping[str, int], src: str) -> int:
    if not isinstance(init, Mapping):
        raise _err(f"{src}: initial_state", "expected a mapping feature: 0|1")
    initial = 0
    for f, v in init.items():
        if f not in index:
            raise _err(f"{src}: initial_state", f"unknown feature {f!r}")
        initial |= _binary(v, f"{src}: initial_state.{f}") << index[f]
    return initial


def _action(
    aname: str, where: str, a: Mapping[str, Any], k: int, index: Mapping[str, int]
) -> Action:
    """Action number ``k`` of the file (its entry ``a``)."""
    if "effects" not in a:
        raise _err(where, "missing required field 'effects'")
    eff = a["effects"]
    if not isinstance(eff, Mapping) or not eff:
        raise _err(
            f"{where}.effects", f"expected a non-empty mapping feature: 0|1|toggle, got {eff!r}"
        )
    set_m = clear_m = toggle_m = 0
    assigns: list[tuple[str, int | str]] = []
    for f, v in eff.items():
        if f not in index:
            raise _err(f"{where}.effects", f"unknown feature {f!r}")
        bit = 1 << index[f]
        if v == "toggle":
            toggle_m |= bit
        elif _binary(v, f"{where}.effects.{f}"):
            set_m |= bit
        else:
            clear_m |= bit
        assigns.append((f, v))
    primary_name = a.get("primary", assigns[0][0])
    if primary_name not in index:
        raise _err(f"{where}.primary", f"unknown feature {primary_name!r}")
    cond = parse_condition(a.get("condition"), f"{where}.condition")
    dnf = compile_dnf(cond, index, f"{where}.condition")
    effect = Effect(tuple(assigns), set_m, clear_m, toggle_m)
    return Action(aname, k, effect, cond, dnf, index[primary_name])


def _noise(node: Any, src: str) -> Noise:
    if not isinstance(node, Mapping):
        raise _err(f"{src}: noise", "expected a mapping {model: ..., p: ...}")
    extra = set(map(str, node)) - {"model", "p"}
    if extra:
        raise _err(f"{src}: noise", f"unknown field(s) {sorted(extra)}; allowed: ['model', 'p']")
    try:
        return Noise(node.get("model", "single_flip"), node.get("p", 0.05))
    except ConfigError as e:
        raise _err(src, str(e)) from None


def _pddl_names(
    node: Any, index: Mapping[str, int], actions: list[Action], src: str
) -> dict[str, Any]:
    """The optional ``pddl`` mapping of an imported world: its domain, problem and original
    names."""
    if node is None:
        return {}
    where = f"{src}: pddl"
    if not isinstance(node, Mapping) or set(node) - {"domain", "problem", "features", "actions"}:
        raise _err(where, "expected a mapping with domain, problem, features, actions")
    known = {"features": index, "actions": {a.name for a in actions}}
    out: dict[str, Any] = {
        "domain": str(node.get("domain", "")),
        "problem": str(node.get("problem", "")),
    }
    for key, names in known.items():
        m = node.get(key) or {}
        if not isinstance(m, Mapping):
            raise _err(f"{where}.{key}", "expected a mapping name: '(pddl text)'")
        for k, v in m.items():
            if k not in names or not isinstance(v, str):
                raise _err(
                    f"{where}.{key}",
                    f"entry {clip(k)}: expected a {key[:-1]} of this world and a text",
                )
        out[key] = dict(m)
    return out


def _check_acyclic(actions: list[Action], features: list[str], src: str) -> None:
    """Refuse a condition graph with a cycle (feature needed by an action that produces it,
    transitively)."""
    edges: dict[str, set[str]] = {f: set() for f in features}
    for a in actions:
        produced = {f for f, v in a.effect.assignments if v != 0}
        for need in features_of(a.condition):
            for p in produced:
                edges[need].add(p)
    # iterative depth-first search (a recursive one hit Python's recursion limit on a ~1,000-feature
    # chain)
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    for root in features:
        if root in state:
            continue
        state[root] = 1
        path = [root]
        todo = [iter(sorted(edges[root]))]
        while todo:
            m = next(todo[-1], None)
            if m is None:
                todo.pop()
                state[path.pop()] = 2
            elif state.get(m) == 1:
                cyc = path[path.index(m) :] + [m]
                raise _err(
                    f"{src}: dag",
                    "the world is marked 'dag: true' but its conditions form a cycle: "
                    f"{' -> '.join(cyc)}",
                )
            elif m not in state:
                state[m] = 1
                path.append(m)
                todo.append(iter(sorted(edges[m])))


def load_world(name_or_path: str | os.PathLike[str]) -> World:
    """Load a built-in world by name (``mining``) or a world file by path.

    Raises:
        UnknownNameError: no built-in world of that name and no such file.
        WorldFileError: the file is malformed.
    """
    path = resolve_world_path(name_or_path)
    return world_from_text(read_text(path, MAX_FILE_BYTES, "world", WorldFileError), str(path))


def world_from_text(text: str, source: str = "<memory>") -> World:
    """Parse world YAML text (the strict safe loader) and build the world."""
    with gc_paused():
        return world_from_dict(parse_document(text, source, "world", WorldFileError), source)


# ------------------------------------------------------------------------------ finding data
def data_dirs(kind: str) -> list[Path]:
    """Directories where packaged data of ``kind`` (``worlds`` or ``config``) may live, in order.

    ``MEP_<KIND>_PATH`` (os.pathsep separated) first, then the source checkout, then
    ``<prefix>/share/mep_ros/<kind>`` of the prefix this module is installed under (pip, colcon),
    then ``sys.prefix``'s, then the ament index when present.
    """
    out: list[Path] = []
    env = os.environ.get(f"MEP_{kind.upper()}_PATH")
    if env:
        out += [Path(p) for p in env.split(os.pathsep) if p]
    here = Path(__file__).resolve()
    out.append(here.parents[2] / kind)  # source checkout / editable install
    # an install prefix above site-packages (pip, setup.py install --prefix, colcon):
    # <prefix>/share/mep_ros/<kind>
    out += [p / "share" / "mep_ros" / kind for p in here.parents[3:7]]
    out.append(Path(sys.prefix) / "share" / "mep_ros" / kind)
    try:  # colcon install: <prefix>/share/mep_ros/<kind>
        from ament_index_python.packages import get_package_share_directory  # type: ignore

        out.append(Path(get_package_share_directory("mep_ros")) / kind)
    except Exception:
        pass
    return out


def builtin_worlds() -> dict[str, Path]:
    """The built-in worlds by name (first found wins)."""
    found: dict[str, Path] = {}
    for d in data_dirs("worlds"):
        if d.is_dir():
            for p in sorted(d.glob("*.yaml")):
                found.setdefault(p.stem, p)
    return found


def resolve_world_path(name_or_path: str | os.PathLike[str]) -> Path:
    """The file of a built-in world name or an explicit path."""
    s = os.fspath(name_or_path)
    p = Path(s)
    if p.suffix in (".yaml", ".yml") or os.sep in s or p.is_file():
        if not p.is_file():
            raise UnknownNameError(f"world file {s!r} does not exist")
        return p
    worlds = builtin_worlds()
    if s in worlds:
        return worlds[s]
    raise UnknownNameError(
        f"unknown world {s!r}; built-in worlds: {', '.join(sorted(worlds)) or '(none found)'}"
    )


def world_to_dict(world: World) -> dict[str, Any]:
    """The world as a world-file mapping (round-trips through :func:`world_from_dict`)."""

    def cond_node(c):
        from .conditions import Unit

        if isinstance(c, Unit):
            return str(c)
        key = "all" if isinstance(c, AllOf) else "any"
        return {key: [cond_node(ch) for ch in c.children]}

    acts = []
    for a in world.actions:
        entry: dict[str, Any] = {"name": a.name, "effects": {f: v for f, v in a.effect.assignments}}
        if not (isinstance(a.condition, AllOf) and not a.condition.children):
            entry["condition"] = cond_node(a.condition)
        if a.primary != world.feature_index[a.effect.assignments[0][0]]:
            entry["primary"] = world.features[a.primary]
        acts.append(entry)
    out: dict[str, Any] = {
        "version": SCHEMA_VERSION,
        "name": world.name,
        "description": world.description,
        "dag": world.dag,
        "features": list(world.features),
        "actions": acts,
        "noise": {"model": world.noise.model, "p": world.noise.p},
        "episode_length": world.episode_length,
        "goal": dict(world.goal),
    }
    init = {f: 1 for i, f in enumerate(world.features) if (world.initial_state >> i) & 1}
    if init:
        out["initial_state"] = init
    if world.curriculum:
        out["curriculum"] = [dict(g) for g in world.curriculum]
    if world.pddl:
        out["pddl"] = dict(world.pddl)
    return out


def dump_world(world: World) -> str:
    """The world as world-file YAML text."""
    return yaml.safe_dump(world_to_dict(world), sort_keys=False, default_flow_style=None, width=100)


__all__ = [
    "SCHEMA_VERSION",
    "builtin_worlds",
    "data_dirs",
    "dump_world",
    "load_world",
    "required_features",
    "resolve_world_path",
    "world_from_dict",
    "world_from_text",
    "world_to_dict",
    "MepError",
    "UnknownNameError",
]
