"""The skill-library file format: an agent as versioned, checked JSON data (never pickle), and back.

A library holds the world signature (name, features, actions, known effects), the learner
config, the agent's seed and generator state, and per skill its arms with N_t, N_s, datasets and
fitted success models, so that a loaded library selects the same arms as the saved agent would.
:func:`library_to_dict` writes the learner's parts (named inputs, not the agent);
:func:`read_library` refuses hand-broken, other-version and other-world data with
:class:`~mep_ros.core.errors.LibraryError`: every field is checked against the world and the config
(:mod:`.library_check`) before anything is built, and the error names the field.
:meth:`MepAgent.to_dict` and :meth:`MepAgent.from_dict` use them.

Reading and writing the files: :mod:`.library_files`; trees and pictures of a library:
:mod:`.library_views`.
"""

from __future__ import annotations

import random
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ..errors import ConfigError, LibraryError, MepError
from ..naming import skill_name
from ..port import WorldInterface
from . import library_check as chk
from .config import MepConfig
from .models import model_from_dict
from .preconditions import FORMS, Preconditions
from .skills import Arm, ArmStats, Effect, Skill, skill_element

FORMAT = "mep_ros.skill_library"
#: Version of the library file format; files of any other version are refused.
VERSION = 1


def world_signature(interface: WorldInterface) -> dict[str, Any]:
    """What a library must agree on with the world it is loaded for."""
    return {
        "name": interface.name,
        "features": list(interface.features),
        "actions": list(interface.actions),
        "effects": [[list(e) for e in effs] for effs in interface.effects],
    }


def library_to_dict(
    *,
    interface: WorldInterface,
    config: MepConfig,
    seed: int,
    rng: random.Random,
    recent: Sequence[int],
    recent_pos: int,
    total_steps: int,
    skills: Mapping[Effect, Skill],
    conditions: Preconditions,
    noisy: int,
    arm_names: Callable[[Arm], list[str]],
) -> dict[str, Any]:
    """A JSON-able dict of a whole learner (see module docstring): its world, settings, seed and
    generator state, remembered states, step count, skills, learned conditions and noisy
    features."""
    out = []
    for sk in skills.values():
        arms = []
        for st in sk.arms.values():
            arms.append(
                {
                    "elements": arm_names(st.arm),
                    "initial": st.initial,
                    "n_t": st.n_t,
                    "n_s": st.n_s,
                    "states": [str(s) for s in st.states],
                    "labels": list(st.labels),
                    "seen": st.seen,
                    "fit_seen": st.fit_seen,
                    "model": st.model.to_dict() if st.model is not None else None,
                    "n_exec": st.n_exec,
                    "cost": st.cost,
                    "built": None
                    if st.built is None
                    else [st.built[0], st.built[1], [list(x) for x in st.built[2]]],
                }
            )
        out.append(
            {
                "skill": sk.name,
                "feature": interface.features[sk.effect[0]],
                "value": sk.effect[1],
                "attempts": sk.attempts,
                "successes": sk.successes,
                "retired": [arm_names(a) for a in sk.retired],
                "arms": arms,
            }
        )
    conditions.refresh()  # the loaded agent fits on the same samples: make this one's fits current
    version, internal, gauss = rng.getstate()
    return {
        "format": FORMAT,
        "version": VERSION,
        "world": world_signature(interface),
        "config": config.to_dict(),
        "seed": seed,
        "rng_state": {"version": version, "internal": list(internal), "gauss": gauss},
        "recent_states": [str(s) for s in recent],
        "recent_pos": recent_pos,
        "total_steps": total_steps,
        "skills": out,
        "conditions": conditions.to_list(),
        "noisy": str(noisy),
    }


@dataclass(frozen=True)
class Library:
    """A checked library's content, ready to be taken by a new learner (see
    :meth:`MepAgent.from_dict`)."""

    config: MepConfig
    seed: int
    rng_state: tuple
    recent: list[int]
    recent_pos: int
    total_steps: int
    noisy: int
    skills: list[Skill]
    #: per action, its evidence rows ``[state as str, successes, failures]``; ``None``: the file has
    #: none
    conditions: list[list[list]] | None


_TOP = (
    "format",
    "version",
    "world",
    "config",
    "seed",
    "rng_state",
    "recent_states",
    "recent_pos",
    "total_steps",
    "skills",
)
_SKILL = ("skill", "feature", "value", "attempts", "successes", "retired", "arms")
_ARM = ("elements", "initial", "n_t", "n_s", "states", "labels", "seen", "fit_seen")
_MODEL = {
    "svm": ("kind", "C", "d", "constant", "gamma", "sv", "coef", "intercept", "a", "b"),
    "logistic": ("kind", "C", "d", "constant", "coef", "intercept"),
    "beta": ("kind", "d", "p"),
}
#: Size limits of a loaded library's config (the config itself allows more; a library file may not).
CONFIG_CAPS = {
    "dataset_cap": 1 << 16,
    "state_memory": 1 << 16,
    "max_arms": 1 << 12,
    "max_retired": 1 << 16,
    "max_arm_length": 256,
    "repair_max": 256,
    "max_depth": 256,
}
#: Largest int any other config field may have in a library file.
CONFIG_INT_MAX = 10**9


def _config(v: Any) -> MepConfig:
    fields = [f["name"] for f in MepConfig.describe()]
    d = chk.obj(v, "config", (), fields)
    for k, x in d.items():
        w = f"config.{k}"
        if isinstance(x, str):
            chk.text(x, w, 40)
        elif isinstance(x, int) and not isinstance(x, bool):
            chk.integer(x, w, -CONFIG_INT_MAX, CONFIG_CAPS.get(k, CONFIG_INT_MAX))
        elif isinstance(x, float):
            chk.number(x, w, -1e300, 1e300)
        elif not isinstance(x, bool):
            raise chk.fail(w, f"expected a number, a string or true/false, got {chk.type_name(x)}")
    try:
        return MepConfig.from_dict(d)
    except ConfigError as e:
        raise LibraryError(f"library: config: {e}") from e


def _rng_state(v: Any) -> tuple:
    rs = chk.obj(v, "rng_state", ("version", "internal", "gauss"))
    ver = chk.integer(rs["version"], "rng_state.version", 3, 3)
    internal = chk.ints(rs["internal"], "rng_state.internal", 0, (1 << 32) - 1, 625, 625)
    chk.integer(internal[624], "rng_state.internal[624]", 0, 624)
    gauss = rs["gauss"]
    if gauss is not None:
        gauss = chk.number(gauss, "rng_state.gauss")
    state = (ver, tuple(internal), gauss)
    try:
        random.Random().setstate(state)
    except (TypeError, ValueError, OverflowError) as e:
        raise chk.fail("rng_state", "not a valid generator state") from e
    return state


def _model(v: Any, where: str, n: int, cap: int) -> Any:
    if not isinstance(v, Mapping) or v.get("kind") not in _MODEL:
        raise chk.fail(where, "expected a model object with kind svm, logistic or beta")
    kind = v["kind"]
    md = chk.obj(v, where, _MODEL[kind])
    chk.integer(md["d"], where + ".d", n, n)  # the model's dimension is the world's feature count
    if kind == "beta":
        chk.number(md["p"], where + ".p", 0.0, 1.0)
        return model_from_dict(dict(md))
    chk.number(md["C"], where + ".C", 0.0, 1e300)
    if md["constant"] is not None:
        chk.number(md["constant"], where + ".constant", 0.0, 1.0)
    chk.number(md["intercept"], where + ".intercept")
    if kind == "svm":
        chk.number(md["gamma"], where + ".gamma", 0.0)
        sv = chk.states(md["sv"], where + ".sv", n, cap)
        coef = chk.seq(md["coef"], where + ".coef", len(sv), len(sv))
        chk.number(md["a"], where + ".a")
        chk.number(md["b"], where + ".b")
        out = dict(md, sv=[str(s) for s in sv])
    else:
        coef = chk.seq(md["coef"], where + ".coef", n, n)
        out = dict(md)
    for i, c in enumerate(coef):
        chk.number(c, f"{where}.coef[{i}]")
    return model_from_dict(out)


def _built(v: Any, where: str, n_features: int, n_actions: int) -> tuple:
    b = chk.seq(v, where, 3, 3)
    action = chk.integer(b[0], where + "[0]", 0, n_actions - 1)
    form = chk.text(b[1], where + "[1]", 16)
    if form not in FORMS:
        raise chk.fail(where + "[1]", f"{chk.clip(form)} is not one of {', '.join(FORMS)}")
    lits = []
    for i, lit in enumerate(chk.seq(b[2], where + "[2]", 2 * n_features)):
        w = f"{where}[2][{i}]"
        pair = chk.seq(lit, w, 2, 2)
        lits.append(
            (
                chk.integer(pair[0], w + "[0]", 0, n_features - 1),
                chk.integer(pair[1], w + "[1]", 0, 1),
            )
        )
    return (action, form, tuple(lits))


def read_library(d: Any, interface: WorldInterface) -> Library:
    """The content of :func:`library_to_dict` output, checked for ``interface``.

    Every field is checked against ``interface`` and the library's config before anything is built
    (ranges, finite numbers, states within ``0 .. 2**n_features - 1``, model dimensions, dataset and
    list sizes within the config's caps); a refusal is a :class:`LibraryError` naming the field
    path.
    """
    if not isinstance(d, Mapping):
        raise LibraryError(f"library: expected a JSON object at the top, got {chk.type_name(d)}")
    if d.get("format") != FORMAT:
        raise LibraryError(
            f"library: not a mep_ros skill library (its format field is not {FORMAT!r})"
        )
    if type(d.get("version")) is not int or d["version"] != VERSION:  # not true, not 1.0
        raise LibraryError(
            f"library: file version {chk.clip(d.get('version'), 20)} is not supported "
            f"(this build reads version {VERSION})"
        )
    chk.obj(d, "top", _TOP, ("conditions", "noisy"))
    want = world_signature(interface)
    sig = chk.obj(d["world"], "world", tuple(want))
    for key in ("name", "features", "actions", "effects"):
        if sig[key] != want[key]:
            raise LibraryError(
                f"library: made for another world: world.{key} differs (library world "
                f"{chk.clip(sig['name'])}, "
                f"loading for {interface.name!r})"
            )
    config = _config(d["config"])
    n, n_act = interface.n_features, interface.n_actions
    seed = chk.integer(d["seed"], "seed", -(1 << 63), (1 << 64) - 1)
    rng_state = _rng_state(d["rng_state"])
    recent = chk.states(d["recent_states"], "recent_states", n, config.state_memory)
    recent_pos = chk.integer(d["recent_pos"], "recent_pos", 0, max(len(recent), 1) - 1)
    total_steps = chk.count(d["total_steps"], "total_steps")
    noisy = chk.state(d["noisy"], "noisy", n) if "noisy" in d else 0

    names: dict[str, int] = {a: i for i, a in enumerate(interface.actions)}
    for f, fname in enumerate(interface.features):
        for v in (0, 1):
            names.setdefault("skill:" + skill_name(fname, v), skill_element((f, v)))
    max_len = max(config.max_arm_length, config.repair_max + 1)

    def arm_of(elems: Any, where: str) -> Arm:
        items = chk.seq(elems, where, max_len, 1)
        arm = []
        for i, e in enumerate(items):
            if not isinstance(e, str) or e not in names:
                raise chk.fail(
                    f"{where}[{i}]",
                    f"unknown element {chk.clip(e)} (not an action or skill of the world)",
                )
            arm.append(names[e])
        return tuple(arm)

    cap = config.dataset_cap
    initial_arms: dict[Effect, int] = {}
    for effs in interface.effects:
        for eff in effs:
            initial_arms[tuple(eff)] = initial_arms.get(tuple(eff), 0) + 1
    skills: list[Skill] = []
    seen_effects: set[Effect] = set()
    for k, sv in enumerate(chk.seq(d["skills"], "skills", 2 * n)):
        where = f"skills[{k}]"
        sd = chk.obj(sv, where, _SKILL)
        fname = chk.text(sd["feature"], where + ".feature")
        if fname not in interface.features:
            raise chk.fail(where + ".feature", f"no feature {chk.clip(fname)} in the world")
        eff = (interface.features.index(fname), chk.integer(sd["value"], where + ".value", 0, 1))
        if eff in seen_effects:
            raise chk.fail(where, f"skill {fname}={eff[1]} appears twice")
        seen_effects.add(eff)
        sk = Skill(eff, skill_name(fname, eff[1]))
        if chk.text(sd["skill"], where + ".skill") != sk.name:
            raise chk.fail(
                where + ".skill",
                f"name {chk.clip(sd['skill'])} does not match its effect ({sk.name!r})",
            )
        sk.attempts = chk.count(sd["attempts"], where + ".attempts")
        sk.successes = chk.count(sd["successes"], where + ".successes", sk.attempts)
        for j, a in enumerate(chk.seq(sd["retired"], where + ".retired", config.max_retired)):
            sk.retired[arm_of(a, f"{where}.retired[{j}]")] = None
        for j, av in enumerate(
            chk.seq(sd["arms"], where + ".arms", config.max_arms + initial_arms.get(eff, 0))
        ):
            w2 = f"{where}.arms[{j}]"
            ad = chk.obj(av, w2, _ARM, ("model", "n_exec", "cost", "built"))
            arm = arm_of(ad["elements"], w2 + ".elements")
            if arm in sk.arms:
                raise chk.fail(w2 + ".elements", "duplicate arm")
            st = ArmStats(arm, initial=chk.flag(ad["initial"], w2 + ".initial"))
            st.n_t = chk.count(ad["n_t"], w2 + ".n_t")
            st.n_s = chk.count(ad["n_s"], w2 + ".n_s")
            if st.n_s > st.n_t:
                raise chk.fail(
                    w2 + ".n_s",
                    f"{st.n_s} is outside 0..{st.n_t} (inconsistent statistics: n_s > n_t)",
                )
            st.states = chk.states(ad["states"], w2 + ".states", n, cap)
            st.labels = chk.ints(ad["labels"], w2 + ".labels", 0, 1, len(st.states), len(st.states))
            st.seen = chk.integer(ad["seen"], w2 + ".seen", len(st.states), chk.MAX_COUNT)
            st.fit_seen = chk.count(ad["fit_seen"], w2 + ".fit_seen")
            st.n_exec = chk.count(ad.get("n_exec", 0), w2 + ".n_exec")
            st.cost = chk.count(ad.get("cost", 0), w2 + ".cost")
            if ad.get("built") is not None:
                st.built = _built(ad["built"], w2 + ".built", n, n_act)
            if ad.get("model") is not None:
                st.model = _model(ad["model"], w2 + ".model", n, cap)
            sk.arms[arm] = st
        sk.version += 1
        skills.append(sk)
    conditions = None
    if "conditions" in d:
        ev_cap = Preconditions(interface.effects, n).evidence[0].cap if n_act else 0
        conditions = []
        for a, rows in enumerate(chk.seq(d["conditions"], "conditions", n_act, n_act)):
            w = f"conditions[{a}]"
            rows = chk.seq(rows, w, ev_cap)
            for i, row in enumerate(rows):
                if not isinstance(row, list) or len(row) != 3:
                    chk.seq(row, f"{w}[{i}]", 3, 3)
            try:
                cols = [list(c) for c in zip(*rows)] if rows else [[], [], []]
                sts = chk.states(cols[0], w + "[*][0]", n, ev_cap)
                ks = chk.ints(cols[1], w + "[*][1]", 0, chk.MAX_COUNT)
                ms = chk.ints(cols[2], w + "[*][2]", 0, chk.MAX_COUNT)
            except LibraryError:  # name the row
                for i, r in enumerate(rows):
                    chk.state(r[0], f"{w}[{i}][0]", n)
                    chk.count(r[1], f"{w}[{i}][1]")
                    chk.count(r[2], f"{w}[{i}][2]")
                raise
            conditions.append(list(zip(sts, ks, ms)))

    rows = None if conditions is None else [[[str(s), k, m] for s, k, m in r] for r in conditions]
    return Library(config, seed, rng_state, recent, recent_pos, total_steps, noisy, skills, rows)


def interface_from_library(d: Mapping[str, Any]) -> WorldInterface:
    """A :class:`WorldInterface` rebuilt from a library's world signature (for viewing without the
    world)."""
    if not isinstance(d, Mapping):
        raise LibraryError(f"library: expected a JSON object at the top, got {chk.type_name(d)}")
    sig = chk.obj(d.get("world"), "world", ("name", "features", "actions", "effects"))
    name = chk.text(sig["name"], "world.name")
    feats = [
        chk.text(f, f"world.features[{i}]")
        for i, f in enumerate(chk.seq(sig["features"], "world.features", 1 << 16, 1))
    ]
    acts = [
        chk.text(a, f"world.actions[{i}]")
        for i, a in enumerate(chk.seq(sig["actions"], "world.actions", 1 << 16))
    ]
    if len(set(feats)) != len(feats) or len(set(acts)) != len(acts):
        raise chk.fail("world", "duplicate feature or action names")
    effects = []
    for a, effs in enumerate(chk.seq(sig["effects"], "world.effects", len(acts), len(acts))):
        row = []
        for i, e in enumerate(chk.seq(effs, f"world.effects[{a}]", len(feats))):
            w = f"world.effects[{a}][{i}]"
            pair = chk.seq(e, w, 2, 2)
            row.append(
                (
                    chk.integer(pair[0], w + "[0]", 0, len(feats) - 1),
                    chk.integer(pair[1], w + "[1]", 0, 1),
                )
            )
        effects.append(tuple(row))
    return WorldInterface(name, tuple(feats), tuple(acts), tuple(effects), 0)


__all__ = [
    "FORMAT",
    "VERSION",
    "MepError",
    "Library",
    "interface_from_library",
    "library_to_dict",
    "read_library",
    "world_signature",
]
