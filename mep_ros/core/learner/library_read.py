"""Reading a skill-library file's data: every field checked against the world and the config first.

:func:`read_library` refuses hand-broken, other-version and other-world data with
:class:`~mep_ros.core.errors.LibraryError` naming the field (the checks: :mod:`.library_check`)
before anything is built; :func:`interface_from_library` rebuilds a world interface from a
library's signature alone (for viewing without the world). The format: :mod:`.library`.
"""

from __future__ import annotations

import random
from collections.abc import Mapping
from typing import Any

from ..errors import ConfigError, LibraryError
from ..naming import skill_name
from ..port import WorldInterface
from . import library_check as chk
from .condition_fit import FORMS
from .config import MepConfig
from .library import FORMAT, VERSION, Library, world_signature
from .models import model_from_dict
from .preconditions import Preconditions
from .skills import Arm, ArmStats, Effect, Skill, skill_element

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
    """The content of :func:`~.library.library_to_dict` output, checked for ``interface``.

    Every field is checked against ``interface`` and the library's config before anything is built
    (ranges, finite numbers, states within ``0 .. 2**n_features - 1``, model dimensions, dataset and
    list sizes within the config's caps); a refusal is a :class:`LibraryError` naming the field
    path.
    """
    _check_header(d, interface)
    config = _config(d["config"])
    n = interface.n_features
    seed = chk.integer(d["seed"], "seed", -(1 << 63), (1 << 64) - 1)
    rng_state = _rng_state(d["rng_state"])
    recent = chk.states(d["recent_states"], "recent_states", n, config.state_memory)
    recent_pos = chk.integer(d["recent_pos"], "recent_pos", 0, max(len(recent), 1) - 1)
    total_steps = chk.count(d["total_steps"], "total_steps")
    noisy = chk.state(d["noisy"], "noisy", n) if "noisy" in d else 0
    reader = _SkillReader(interface, config)
    skills: list[Skill] = []
    seen_effects: set[Effect] = set()
    for k, sv in enumerate(chk.seq(d["skills"], "skills", 2 * n)):
        sk = reader.skill(sv, f"skills[{k}]")
        if sk.effect in seen_effects:
            raise chk.fail(f"skills[{k}]", f"skill {sk.name} appears twice")
        seen_effects.add(sk.effect)
        skills.append(sk)
    conditions = _conditions(d["conditions"], interface) if "conditions" in d else None
    rows = None if conditions is None else [[[str(s), k, m] for s, k, m in r] for r in conditions]
    return Library(config, seed, rng_state, recent, recent_pos, total_steps, noisy, skills, rows)


def _check_header(d: Any, interface: WorldInterface) -> None:
    """The format, version, top-level fields and world signature."""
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


class _SkillReader:
    """Checks and builds the skills of a library for one world and config."""

    def __init__(self, interface: WorldInterface, config: MepConfig) -> None:
        self.interface, self.config = interface, config
        self.names: dict[str, int] = {a: i for i, a in enumerate(interface.actions)}
        for f, fname in enumerate(interface.features):
            for v in (0, 1):
                self.names.setdefault("skill:" + skill_name(fname, v), skill_element((f, v)))
        self.max_len = max(config.max_arm_length, config.repair_max + 1)
        self.initial_arms: dict[Effect, int] = {}
        for effs in interface.effects:
            for eff in effs:
                self.initial_arms[tuple(eff)] = self.initial_arms.get(tuple(eff), 0) + 1

    def arm_of(self, elems: Any, where: str) -> Arm:
        arm = []
        for i, e in enumerate(chk.seq(elems, where, self.max_len, 1)):
            if not isinstance(e, str) or e not in self.names:
                raise chk.fail(
                    f"{where}[{i}]",
                    f"unknown element {chk.clip(e)} (not an action or skill of the world)",
                )
            arm.append(self.names[e])
        return tuple(arm)

    def skill(self, sv: Any, where: str) -> Skill:
        config, features = self.config, self.interface.features
        sd = chk.obj(sv, where, _SKILL)
        fname = chk.text(sd["feature"], where + ".feature")
        if fname not in features:
            raise chk.fail(where + ".feature", f"no feature {chk.clip(fname)} in the world")
        eff = (features.index(fname), chk.integer(sd["value"], where + ".value", 0, 1))
        sk = Skill(eff, skill_name(fname, eff[1]))
        if chk.text(sd["skill"], where + ".skill") != sk.name:
            raise chk.fail(
                where + ".skill",
                f"name {chk.clip(sd['skill'])} does not match its effect ({sk.name!r})",
            )
        sk.attempts = chk.count(sd["attempts"], where + ".attempts")
        sk.successes = chk.count(sd["successes"], where + ".successes", sk.attempts)
        for j, a in enumerate(chk.seq(sd["retired"], where + ".retired", config.max_retired)):
            sk.retired[self.arm_of(a, f"{where}.retired[{j}]")] = None
        most = config.max_arms + self.initial_arms.get(eff, 0)
        for j, av in enumerate(chk.seq(sd["arms"], where + ".arms", most)):
            st = self.arm(av, f"{where}.arms[{j}]")
            if st.arm in sk.arms:
                raise chk.fail(f"{where}.arms[{j}].elements", "duplicate arm")
            sk.arms[st.arm] = st
        sk.version += 1
        return sk

    def arm(self, av: Any, w2: str) -> ArmStats:
        n, cap = self.interface.n_features, self.config.dataset_cap
        ad = chk.obj(av, w2, _ARM, ("model", "n_exec", "cost", "built"))
        arm = self.arm_of(ad["elements"], w2 + ".elements")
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
            st.built = _built(ad["built"], w2 + ".built", n, self.interface.n_actions)
        if ad.get("model") is not None:
            st.model = _model(ad["model"], w2 + ".model", n, cap)
        return st


def _conditions(v: Any, interface: WorldInterface) -> list[list[tuple[int, int, int]]]:
    """Per action, its evidence rows (state, successes, failures), checked."""
    n, n_act = interface.n_features, interface.n_actions
    ev_cap = Preconditions(interface.effects, n).evidence[0].cap if n_act else 0
    conditions = []
    for a, rows in enumerate(chk.seq(v, "conditions", n_act, n_act)):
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
    return conditions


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
