"""Skill libraries: versioned JSON files (never pickle), written atomically, and their pictures.

A library holds the world signature (name, features, actions, known effects), the learner
config, the agent's seed and generator state, and per skill its arms with N_t, N_s, datasets and
fitted success models, so that a loaded library selects the same arms as the saved agent would.
:func:`load_library` refuses truncated, oversized, too deeply nested, hand-broken, other-version and
other-world files with :class:`~mep_ros.core.errors.LibraryError`: every field is checked against the
world and the config (:mod:`.library_check`) before the agent is built, and the error names the field.

Introspection: :func:`format_tree` (skill -> arms -> nested skills, with N_s/N_t and P at a
state), :func:`to_dot` (Graphviz DOT text) and :func:`render` (DOT, PNG or SVG; PNG/SVG drawn with
matplotlib unless a ``dot`` binary is installed).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import stat
import subprocess
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from ..errors import CancelledError, ConfigError, LibraryError, MepError, PathError
from ..naming import skill_name
from ..port import WorldInterface
from ..safe_files import Place, lstat_at, place_of, read_regular, write_atomic
from ..safe_files import kind as file_kind
from . import library_check as chk
from .config import MepConfig
from .models import model_from_dict
from .preconditions import FORMS, Preconditions
from .skills import Arm, ArmStats, Effect, Skill, element_effect, is_skill, skill_element

FORMAT = "mep_ros.skill_library"
#: Version of the library file format; files of any other version are refused.
VERSION = 1


def world_signature(interface: WorldInterface) -> dict[str, Any]:
    """What a library must agree on with the world it is loaded for."""
    return {"name": interface.name, "features": list(interface.features), "actions": list(interface.actions),
            "effects": [[list(e) for e in effs] for effs in interface.effects]}


def agent_to_dict(agent: Any) -> dict[str, Any]:
    """A JSON-able dict of the whole agent (see module docstring)."""
    skills = []
    for sk in agent.skills.values():
        arms = []
        for st in sk.arms.values():
            arms.append({
                "elements": agent.arm_names(st.arm), "initial": st.initial, "n_t": st.n_t, "n_s": st.n_s,
                "states": [str(s) for s in st.states], "labels": list(st.labels), "seen": st.seen,
                "fit_seen": st.fit_seen, "model": st.model.to_dict() if st.model is not None else None,
                "n_exec": st.n_exec, "cost": st.cost,
                "built": None if st.built is None else [st.built[0], st.built[1], [list(x) for x in st.built[2]]],
            })
        skills.append({
            "skill": sk.name, "feature": agent.interface.features[sk.effect[0]], "value": sk.effect[1],
            "attempts": sk.attempts, "successes": sk.successes,
            "retired": [agent.arm_names(a) for a in sk.retired], "arms": arms,
        })
    agent.preconditions.refresh()  # the loaded agent fits on the same samples: make this one's fits current
    version, internal, gauss = agent.rng.getstate()
    return {
        "format": FORMAT, "version": VERSION, "world": world_signature(agent.interface),
        "config": agent.config.to_dict(), "seed": agent.seed,
        "rng_state": {"version": version, "internal": list(internal), "gauss": gauss},
        "recent_states": [str(s) for s in agent.recent], "recent_pos": agent._recent_pos,
        "total_steps": agent.total_steps, "skills": skills,
        "conditions": agent.preconditions.to_list(),
        "noisy": str(agent.noisy),
    }


_TOP = ("format", "version", "world", "config", "seed", "rng_state", "recent_states", "recent_pos", "total_steps",
        "skills")
_SKILL = ("skill", "feature", "value", "attempts", "successes", "retired", "arms")
_ARM = ("elements", "initial", "n_t", "n_s", "states", "labels", "seen", "fit_seen")
_MODEL = {"svm": ("kind", "C", "d", "constant", "gamma", "sv", "coef", "intercept", "a", "b"),
          "logistic": ("kind", "C", "d", "constant", "coef", "intercept"), "beta": ("kind", "d", "p")}
#: Size limits of a loaded library's config (the config itself allows more; a library file may not).
CONFIG_CAPS = {"dataset_cap": 1 << 16, "state_memory": 1 << 16, "max_arms": 1 << 12, "max_retired": 1 << 16,
               "max_arm_length": 256, "repair_max": 256, "max_depth": 256}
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
    return (ver, tuple(internal), gauss)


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
        lits.append((chk.integer(pair[0], w + "[0]", 0, n_features - 1), chk.integer(pair[1], w + "[1]", 0, 1)))
    return (action, form, tuple(lits))


def agent_from_dict(d: Any, interface: WorldInterface) -> Any:
    """Rebuild a :class:`~mep_ros.core.learner.agent.MepAgent` from :func:`agent_to_dict` output.

    Every field is checked against ``interface`` and the library's config before the agent is built
    (ranges, finite numbers, states within ``0 .. 2**n_features - 1``, model dimensions, dataset and
    list sizes within the config's caps); a refusal is a :class:`LibraryError` naming the field path.
    """
    from .agent import MepAgent

    if not isinstance(d, Mapping):
        raise LibraryError(f"library: expected a JSON object at the top, got {chk.type_name(d)}")
    if d.get("format") != FORMAT:
        raise LibraryError(f"library: not a mep_ros skill library (its format field is not {FORMAT!r})")
    if type(d.get("version")) is not int or d["version"] != VERSION:  # not true, not 1.0
        raise LibraryError(f"library: file version {chk.clip(d.get('version'), 20)} is not supported "
                           f"(this build reads version {VERSION})")
    chk.obj(d, "top", _TOP, ("conditions", "noisy"))
    want = world_signature(interface)
    sig = chk.obj(d["world"], "world", tuple(want))
    for key in ("name", "features", "actions", "effects"):
        if sig[key] != want[key]:
            raise LibraryError(
                f"library: made for another world: world.{key} differs (library world {chk.clip(sig['name'])}, "
                f"loading for {interface.name!r})")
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
                raise chk.fail(f"{where}[{i}]", f"unknown element {chk.clip(e)} (not an action or skill of the world)")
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
            raise chk.fail(where + ".skill", f"name {chk.clip(sd['skill'])} does not match its effect ({sk.name!r})")
        sk.attempts = chk.count(sd["attempts"], where + ".attempts")
        sk.successes = chk.count(sd["successes"], where + ".successes", sk.attempts)
        for j, a in enumerate(chk.seq(sd["retired"], where + ".retired", config.max_retired)):
            sk.retired[arm_of(a, f"{where}.retired[{j}]")] = None
        for j, av in enumerate(chk.seq(sd["arms"], where + ".arms", config.max_arms + initial_arms.get(eff, 0))):
            w2 = f"{where}.arms[{j}]"
            ad = chk.obj(av, w2, _ARM, ("model", "n_exec", "cost", "built"))
            arm = arm_of(ad["elements"], w2 + ".elements")
            if arm in sk.arms:
                raise chk.fail(w2 + ".elements", "duplicate arm")
            st = ArmStats(arm, initial=chk.flag(ad["initial"], w2 + ".initial"))
            st.n_t = chk.count(ad["n_t"], w2 + ".n_t")
            st.n_s = chk.count(ad["n_s"], w2 + ".n_s")
            if st.n_s > st.n_t:
                raise chk.fail(w2 + ".n_s", f"{st.n_s} is outside 0..{st.n_t} (inconsistent statistics: n_s > n_t)")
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

    agent = MepAgent(interface, config, seed)
    try:
        agent.rng.setstate(rng_state)
    except (TypeError, ValueError, OverflowError) as e:
        raise chk.fail("rng_state", "not a valid generator state") from e
    agent.recent = recent
    agent._recent_pos = recent_pos
    agent.total_steps = total_steps
    agent.noisy = noisy
    agent.skills.clear()
    for sk in skills:
        agent.skills[sk.effect] = sk
    if conditions is not None:
        agent.preconditions.load([[[str(s), k, m] for s, k, m in rows] for rows in conditions])
    return agent


#: Largest library file :func:`read_library_json` reads.
MAX_LIBRARY_BYTES = 64 * 1024 * 1024
#: Age after which a temp file of the old naming (no pid in its name) counts as abandoned.
OLD_TEMP_AGE = 600.0
_TEMP_NEW = re.compile(r"([0-9]{1,10})\.[0-9a-f]{12}")
_TEMP_OLD = re.compile(r"[a-z0-9_]{8}")


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, OSError):
        return True  # exists (another user's) or cannot tell: keep its file
    return True


def _place(path: str | os.PathLike[str] | Place, create: bool = False) -> tuple[Place, bool]:
    """(the place, whether it was opened here and is to be closed)."""
    if isinstance(path, Place):
        return path, False
    return place_of(path, create=create), True


def clean_temp_files(path: str | os.PathLike[str] | Place) -> list[str]:
    """Remove temp files of library ``path`` left by a killed save; returns the names removed.

    Removed: ``.{name}.{pid}.{random}.tmp`` whose pid is not alive (never this process's own), and
    old-style ``.{name}.{random}.tmp`` (no pid) older than :data:`OLD_TEMP_AGE` seconds. Only regular
    files in the library's (opened) folder, never followed through symlinks; errors are ignored.
    """
    try:
        place, own = _place(path)
    except PathError:
        return []
    try:
        return _clean(place)
    finally:
        if own:
            place.close()


def _clean(place: Place) -> list[str]:
    prefix, removed = "." + place.name + ".", []
    try:
        entries = [n for n in os.listdir(place.dir_fd) if n.startswith(prefix) and n.endswith(".tmp")]
    except OSError:
        return removed
    now = time.time()
    for name in entries:
        middle = name[len(prefix):-len(".tmp")]
        try:
            st = os.stat(name, dir_fd=place.dir_fd, follow_symlinks=False)
            if not stat.S_ISREG(st.st_mode):
                continue
            m = _TEMP_NEW.fullmatch(middle)
            if m:
                pid = int(m.group(1))
                if pid <= 0 or pid == os.getpid() or _pid_alive(pid):
                    continue
            elif not (_TEMP_OLD.fullmatch(middle) and now - st.st_mtime > OLD_TEMP_AGE):
                continue
            os.unlink(name, dir_fd=place.dir_fd)
            removed.append(name)
        except OSError:
            continue
    return removed


#: how an existing file that a save may replace starts: a library (its "format" field first)
_LIBRARY_HEAD = re.compile(rb'\s*\{\s*"format"\s*:\s*"' + re.escape(FORMAT.encode()) + rb'"')


def _check_replaceable(place: Place) -> None:
    """Refuse (:class:`PathError`) to replace anything but a library file, an empty file, or nothing."""
    st = lstat_at(place.dir_fd, place.name, place.shown)
    if st is None:
        return
    if not stat.S_ISREG(st.st_mode):
        raise PathError(f"{place.shown}: is {file_kind(st.st_mode)}; a save replaces only a library file")
    if st.st_size == 0:
        return
    head = read_regular(place.dir_fd, place.name, MAX_LIBRARY_BYTES, place.shown, prefix=256)
    if not _LIBRARY_HEAD.match(head):
        raise PathError(f"{place.shown}: exists and is not a mep_ros skill library (its first bytes are not "
                        f'{{"format": "{FORMAT}"...); a save never overwrites another kind of file')


def save_library(agent: Any, path: str | os.PathLike[str] | Place) -> Path:
    """Write the agent's library to ``path`` atomically (temp file in the same opened folder, fsync, rename).

    ``path`` is a file name (its folder made if missing) or a :class:`Place` (an opened folder and a
    name, e.g. from :func:`mep_ros.ros.paths.open_place`). An existing file is replaced only if it
    is a library (or empty): :class:`PathError` otherwise, and for any file-system failure. The temp
    file is ``.{name}.{pid}.{random}.tmp``; temp files of dead savers are removed first.
    """
    data = json.dumps(agent_to_dict(agent), separators=(",", ":")).encode("utf-8")
    place, own = _place(path, create=True)
    try:
        _check_replaceable(place)
        _clean(place)
        write_atomic(place.dir_fd, place.name, data, place.shown)
    finally:
        if own:
            place.close()
    return Path(place.path or place.name)


def read_library_json(path: str | os.PathLike[str] | Place,
                      cancelled: Callable[[], bool] | None = None) -> dict[str, Any]:
    """The raw JSON of a library file (raises :class:`LibraryError` on unreadable, oversized or non-JSON files).

    Only a regular file is read (a FIFO, device or folder is refused at once, without blocking);
    ``cancelled()`` is polled between chunks (:class:`CancelledError`).
    """
    try:
        place, own = _place(path)
    except PathError as e:
        raise LibraryError(f"library {os.fspath(path)!r}: {e}") from None
    name = place.shown if isinstance(path, Place) else repr(os.fspath(path))
    try:
        raw = read_regular(place.dir_fd, place.name, MAX_LIBRARY_BYTES, name, cancelled=cancelled)
    except PathError as e:
        raise LibraryError(f"library {e}") from None
    finally:
        if own:
            place.close()
    if cancelled is not None and cancelled():
        raise CancelledError(f"library {name}: load cancelled")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise LibraryError(f"library {name}: not UTF-8 text") from e
    try:
        d = json.loads(text)
    except json.JSONDecodeError as e:
        raise LibraryError(f"library {name}: not valid JSON (truncated or edited?): {e.msg} at line {e.lineno} "
                           f"column {e.colno}") from e
    except RecursionError as e:
        raise LibraryError(f"library {name}: JSON nested too deeply (a library is a few levels deep)") from e
    except ValueError as e:  # e.g. an integer literal of more than 4,300 digits
        raise LibraryError(f"library {name}: not a valid library: {chk.clip(str(e), 120)}") from e
    if not isinstance(d, dict):
        raise LibraryError(f"library {name}: expected a JSON object")
    return d


def load_library(path: str | os.PathLike[str] | Place, interface: WorldInterface,
                 cancelled: Callable[[], bool] | None = None) -> Any:
    """Load a library saved by :func:`save_library` for the world ``interface`` (``cancelled``: see :func:`read_library_json`)."""
    clean_temp_files(path)
    d = read_library_json(path, cancelled)
    if cancelled is not None and cancelled():
        raise CancelledError(f"library {path.shown if isinstance(path, Place) else os.fspath(path)}: load cancelled")
    try:
        return agent_from_dict(d, interface)
    except LibraryError as e:
        raise LibraryError(f"{path.shown if isinstance(path, Place) else os.fspath(path)}: {e}") from e


def interface_from_library(d: Mapping[str, Any]) -> WorldInterface:
    """A :class:`WorldInterface` rebuilt from a library's world signature (for viewing without the world)."""
    if not isinstance(d, Mapping):
        raise LibraryError(f"library: expected a JSON object at the top, got {chk.type_name(d)}")
    sig = chk.obj(d.get("world"), "world", ("name", "features", "actions", "effects"))
    name = chk.text(sig["name"], "world.name")
    feats = [chk.text(f, f"world.features[{i}]") for i, f in enumerate(chk.seq(sig["features"], "world.features",
                                                                             1 << 16, 1))]
    acts = [chk.text(a, f"world.actions[{i}]") for i, a in enumerate(chk.seq(sig["actions"], "world.actions",
                                                                           1 << 16))]
    if len(set(feats)) != len(feats) or len(set(acts)) != len(acts):
        raise chk.fail("world", "duplicate feature or action names")
    effects = []
    for a, effs in enumerate(chk.seq(sig["effects"], "world.effects", len(acts), len(acts))):
        row = []
        for i, e in enumerate(chk.seq(effs, f"world.effects[{a}]", len(feats))):
            w = f"world.effects[{a}][{i}]"
            pair = chk.seq(e, w, 2, 2)
            row.append((chk.integer(pair[0], w + "[0]", 0, len(feats) - 1), chk.integer(pair[1], w + "[1]", 0, 1)))
        effects.append(tuple(row))
    return WorldInterface(name, tuple(feats), tuple(acts), tuple(effects), 0)


# ---------------------------------------------------------------------------------------------- views
def _best_arms(agent: Any, sk: Skill, state: int | None, top: int) -> list[tuple[ArmStats, float]]:
    if state is None:
        order = list(sk.arms.values())
        ps = [st.count_p for st in order]
    else:
        order, p = agent.probabilities(sk, state)
        ps = [float(x) for x in p]
    ranked = sorted(zip(order, ps), key=lambda t: (-(t[0].n_s / t[0].n_t if t[0].n_t else 0.0) * t[1] / len(t[0].arm),
                                                    len(t[0].arm)))
    return ranked[:top] if top > 0 else ranked


def format_tree(agent: Any, skill: str | None = None, state: int | None = None, depth: int = 3, top: int = 3) -> str:
    """A readable tree: skill -> its best arms (N_s/N_t, P at ``state``) -> nested skills' arms.

    Args:
        agent: the agent.
        skill: the root skill (all skills with arms when ``None``).
        state: the state for P (the count estimate when ``None``).
        depth: how deep nested skills are expanded.
        top: how many arms per skill (ranked by exploitation score at ``state``); 0 = all.
    """
    lines: list[str] = []

    def walk(sk: Skill, indent: str, d: int, seen: tuple) -> None:
        total_t = sum(st.n_t for st in sk.arms.values())
        lines.append(f"{indent}{sk.name}  ({len(sk.arms)} arms, {total_t} tries, {len(sk.retired)} retired)")
        for st, p in _best_arms(agent, sk, state, top):
            names = " ".join(agent.arm_names(st.arm))
            lines.append(f"{indent}  - [{names}]  N_s/N_t={st.n_s}/{st.n_t}  P={p:.2f}  len={len(st.arm)}"
                         + ("  (initial)" if st.initial else ""))
            if d < depth:
                for el in st.arm:
                    if is_skill(el):
                        sub = agent.skills.get(element_effect(el))
                        if sub is not None and sub.effect not in seen:
                            walk(sub, indent + "      ", d + 1, seen + (sub.effect,))

    if skill is not None:
        sk = agent.skills[agent.effect_of(skill)]
        walk(sk, "", 1, (sk.effect,))
    else:
        for sk in agent.skills.values():
            if sk.arms:
                walk(sk, "", 1, (sk.effect,))
    return "\n".join(lines)


def format_conditions(agent: Any, actions: Any = None) -> str:
    """One line per primitive action (or only those named in ``actions``): its learned precondition and support.

    E.g. ``make_necklace  needs ALL of diamond=1, gold=1   (31 successes, 240 failures, 0 misfit)``.
    """
    rows = [r for r in agent.conditions() if actions is None or r["action"] in actions]
    width = max((len(r["action"]) for r in rows), default=0)
    lines = ["learned preconditions (per primitive action):"]
    for r in rows:
        lits = ", ".join(f"{f}={v}" for f, v in r["literals"])
        what = {"all": f"needs ALL of {lits}", "any": f"needs ANY of {lits}", "none": "needs nothing",
                "unknown": "unknown (never succeeded)"}[r["form"]]
        lines.append(f"  {r['action']:<{width}}  {what:<48} ({r['successes']} successes, {r['failures']} failures, "
                     f"{r['errors']} misfit)")
    return "\n".join(lines)


def to_dot(agent: Any, skill: str | None = None, state: int | None = None, depth: int = 3, top: int = 3) -> str:
    """Graphviz DOT text of the library (or the part reachable from ``skill``)."""
    import graphviz

    g = graphviz.Digraph("mep_library", graph_attr={"rankdir": "LR", "fontsize": "10"},
                         node_attr={"fontsize": "10", "fontname": "Helvetica"})
    done: set = set()

    def visit(sk: Skill, d: int) -> None:
        if sk.effect in done:
            return
        done.add(sk.effect)
        g.node(sk.name, sk.name, shape="box", style="rounded,filled", fillcolor="#dde8f7")
        for k, (st, p) in enumerate(_best_arms(agent, sk, state, top)):
            aid = f"{sk.name}__arm{k}"
            label = "\\n".join(agent.arm_names(st.arm)) + f"\\nN_s/N_t={st.n_s}/{st.n_t} P={p:.2f}"
            g.node(aid, label, shape="note")
            g.edge(sk.name, aid)
            for el in st.arm:
                if is_skill(el):
                    sub = agent.skills.get(element_effect(el))
                    if sub is not None:
                        g.edge(aid, sub.name, style="dashed")
                        if d < depth:
                            visit(sub, d + 1)
                        elif sub.effect not in done:
                            g.node(sub.name, sub.name, shape="box", style="rounded")

    roots = ([agent.skills[agent.effect_of(skill)]] if skill is not None
             else [s for s in agent.skills.values() if s.arms])
    for sk in roots:
        visit(sk, 1)
    return g.source


def render(agent: Any, out: str | os.PathLike[str], skill: str | None = None, state: int | None = None,
           depth: int = 3, top: int = 3) -> Path:
    """Write the library picture to ``out``: ``.dot`` (DOT text), ``.png`` or ``.svg``.

    PNG/SVG use the ``dot`` binary when it is installed, else a layered drawing with matplotlib.
    """
    out = Path(out)
    ext = out.suffix.lower()
    if ext not in (".dot", ".gv", ".png", ".svg"):
        raise ConfigError(f"export: unsupported file type {out.suffix!r}; use .dot, .png or .svg")
    src = to_dot(agent, skill, state, depth, top)
    if ext in (".dot", ".gv"):
        out.write_text(src, encoding="utf-8")
        return out
    dot = shutil.which("dot")
    if dot:
        try:
            subprocess.run([dot, f"-T{ext[1:]}", "-o", str(out)], input=src.encode(), check=True, timeout=60)
            return out
        except (OSError, subprocess.SubprocessError):
            pass
    _render_matplotlib(agent, out, skill, state, depth, top)
    return out


def _render_matplotlib(agent: Any, out: Path, skill: str | None, state: int | None, depth: int, top: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    # layered layout: column = nesting level, skills and their arms alternate
    nodes: dict[str, tuple[int, str, str]] = {}  # id -> (level, label, kind)
    edges: list[tuple[str, str, bool]] = []
    done: set = set()

    def visit(sk: Skill, level: int) -> None:
        if sk.effect in done:
            return
        done.add(sk.effect)
        nodes[sk.name] = (level, sk.name, "skill")
        for k, (st, p) in enumerate(_best_arms(agent, sk, state, top)):
            aid = f"{sk.name}__arm{k}"
            nodes[aid] = (level + 1, "\n".join(agent.arm_names(st.arm)) + f"\n{st.n_s}/{st.n_t} P={p:.2f}", "arm")
            edges.append((sk.name, aid, False))
            for el in st.arm:
                if is_skill(el):
                    sub = agent.skills.get(element_effect(el))
                    if sub is not None:
                        if (level + 2) // 2 < depth:
                            visit(sub, level + 2)
                        if sub.name in nodes:
                            edges.append((aid, sub.name, True))

    roots = ([agent.skills[agent.effect_of(skill)]] if skill is not None
             else [s for s in agent.skills.values() if s.arms])
    for sk in roots:
        visit(sk, 0)
    cols: dict[int, list[str]] = {}
    for nid, (lvl, _, _) in nodes.items():
        cols.setdefault(lvl, []).append(nid)
    pos = {}
    height = max((len(v) for v in cols.values()), default=1)
    for lvl, ids in cols.items():
        for r, nid in enumerate(ids):
            pos[nid] = (lvl * 3.0, -(r + 0.5) * height / max(len(ids), 1) * 1.6)
    fig_w = max(6.0, 2.2 * (max(cols, default=0) + 1))
    fig_h = max(4.0, 0.9 * height)
    fig, ax = plt.subplots(figsize=(min(fig_w, 60), min(fig_h, 200)))
    for a, b, dashed in edges:
        (x1, y1), (x2, y2) = pos[a], pos[b]
        ax.annotate("", xy=(x2, y2), xytext=(x1, y1),
                    arrowprops={"arrowstyle": "->", "lw": 0.7, "ls": "--" if dashed else "-", "color": "#555"})
    for nid, (lvl, label, kind) in nodes.items():
        x, y = pos[nid]
        ax.text(x, y, label, ha="center", va="center", fontsize=6,
                bbox={"boxstyle": "round", "fc": "#dde8f7" if kind == "skill" else "#fff8dc", "ec": "#333", "lw": 0.5})
    ax.set_axis_off()
    xs = [p[0] for p in pos.values()] or [0]
    ys = [p[1] for p in pos.values()] or [0]
    ax.set_xlim(min(xs) - 2, max(xs) + 2)
    ax.set_ylim(min(ys) - 1, max(ys) + 1)
    fig.tight_layout()
    fig.savefig(out, format=out.suffix[1:], dpi=120)
    plt.close(fig)


__all__ = [
    "FORMAT",
    "VERSION",
    "MepError",
    "agent_from_dict",
    "agent_to_dict",
    "clean_temp_files",
    "format_tree",
    "interface_from_library",
    "load_library",
    "read_library_json",
    "render",
    "save_library",
    "to_dot",
    "world_signature",
]
