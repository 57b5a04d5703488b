"""Skill libraries: versioned JSON files (never pickle), written atomically, and their pictures.

A library holds the world signature (name, features, actions, known effects), the learner
config, the agent's seed and generator state, and per skill its arms with N_t, N_s, datasets and
fitted success models, so that a loaded library selects the same arms as the saved agent would.
:func:`load_library` refuses truncated, hand-broken, other-version and other-world files with
:class:`~mep_ros.core.errors.LibraryError`.

Introspection: :func:`format_tree` (skill -> arms -> nested skills, with N_s/N_t and P at a
state), :func:`to_dot` (Graphviz DOT text) and :func:`render` (DOT, PNG or SVG; PNG/SVG drawn with
matplotlib unless a ``dot`` binary is installed).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..errors import ConfigError, LibraryError, MepError
from ..port import WorldInterface
from .config import MepConfig
from .models import model_from_dict
from .skills import Arm, ArmStats, Skill, element_effect, is_skill, skill_element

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


def _need(d: Mapping[str, Any], key: str, typ: type | tuple[type, ...], where: str) -> Any:
    if not isinstance(d, Mapping) or key not in d:
        raise LibraryError(f"library: {where}: missing field {key!r}")
    v = d[key]
    if not isinstance(v, typ) or (isinstance(v, bool) and typ in (int, (int,))):
        raise LibraryError(f"library: {where}.{key}: expected {getattr(typ, '__name__', typ)}, got {type(v).__name__}")
    return v


def agent_from_dict(d: Any, interface: WorldInterface) -> Any:
    """Rebuild a :class:`~mep_ros.core.learner.agent.MepAgent` from :func:`agent_to_dict` output."""
    from .agent import MepAgent

    if not isinstance(d, Mapping):
        raise LibraryError(f"library: expected a JSON object at the top, got {type(d).__name__}")
    if d.get("format") != FORMAT:
        raise LibraryError(f"library: not a skill library (format {d.get('format')!r}, expected {FORMAT!r})")
    ver = d.get("version")
    if ver != VERSION:
        raise LibraryError(f"library: file version {ver!r} is not supported (this build reads version {VERSION})")
    sig = _need(d, "world", dict, "top")
    want = world_signature(interface)
    for key in ("name", "features", "actions", "effects"):
        if sig.get(key) != want[key]:
            raise LibraryError(
                f"library: made for another world: world.{key} differs (library world {sig.get('name')!r}, "
                f"loading for {interface.name!r})")
    try:
        config = MepConfig.from_dict(_need(d, "config", dict, "top"))
    except ConfigError as e:
        raise LibraryError(f"library: config: {e}") from e
    seed = _need(d, "seed", int, "top")
    agent = MepAgent(interface, config, seed)
    try:
        rs = _need(d, "rng_state", dict, "top")
        agent.rng.setstate((int(rs["version"]), tuple(int(x) for x in rs["internal"]), rs["gauss"]))
    except (KeyError, TypeError, ValueError, OverflowError) as e:
        raise LibraryError(f"library: rng_state is invalid: {e}") from e
    names = {}
    for i, a in enumerate(interface.actions):
        names[a] = i
    for name, eff in agent._by_name.items():
        names["skill:" + name] = skill_element(eff)

    def arm_of(elems: Any, where: str) -> Arm:
        if not isinstance(elems, list) or not elems:
            raise LibraryError(f"library: {where}: an arm must be a non-empty list of element names")
        try:
            return tuple(names[e] for e in elems)
        except (KeyError, TypeError):
            bad = [e for e in elems if not isinstance(e, str) or e not in names]
            raise LibraryError(f"library: {where}: unknown element(s) {bad!r}") from None

    try:
        agent.recent = [int(s) for s in _need(d, "recent_states", list, "top")]
        agent._recent_pos = _need(d, "recent_pos", int, "top")
        agent.total_steps = _need(d, "total_steps", int, "top")
        agent.skills.clear()
        for k, sd in enumerate(_need(d, "skills", list, "top")):
            where = f"skills[{k}]"
            fname = _need(sd, "feature", str, where)
            value = _need(sd, "value", int, where)
            if fname not in interface.features or value not in (0, 1):
                raise LibraryError(f"library: {where}: no feature {fname!r} with value {value!r} in the world")
            eff = (interface.features.index(fname), value)
            if eff in agent.skills:
                raise LibraryError(f"library: {where}: skill {fname}={value} appears twice")
            sk = agent._skill(eff)
            if _need(sd, "skill", str, where) != sk.name:
                raise LibraryError(f"library: {where}: skill name {sd['skill']!r} does not match its effect ({sk.name!r})")
            sk.attempts = _need(sd, "attempts", int, where)
            sk.successes = _need(sd, "successes", int, where)
            sk.retired = dict.fromkeys(arm_of(a, where + ".retired") for a in _need(sd, "retired", list, where))
            for j, ad in enumerate(_need(sd, "arms", list, where)):
                w2 = f"{where}.arms[{j}]"
                arm = arm_of(_need(ad, "elements", list, w2), w2)
                if arm in sk.arms:
                    raise LibraryError(f"library: {w2}: duplicate arm {ad['elements']!r}")
                st = ArmStats(arm, initial=bool(_need(ad, "initial", bool, w2)))
                st.n_t = _need(ad, "n_t", int, w2)
                st.n_s = _need(ad, "n_s", int, w2)
                st.states = [int(s) for s in _need(ad, "states", list, w2)]
                st.labels = [int(x) for x in _need(ad, "labels", list, w2)]
                st.seen = _need(ad, "seen", int, w2)
                st.fit_seen = _need(ad, "fit_seen", int, w2)
                st.n_exec = _need(ad, "n_exec", int, w2) if "n_exec" in ad else 0
                st.cost = _need(ad, "cost", int, w2) if "cost" in ad else 0
                if st.n_exec < 0 or st.cost < 0:
                    raise LibraryError(f"library: {w2}: n_exec and cost must not be negative")
                if not 0 <= st.n_s <= st.n_t or len(st.states) != len(st.labels) or any(x not in (0, 1) for x in st.labels):
                    raise LibraryError(f"library: {w2}: inconsistent statistics (n_s, n_t, dataset)")
                b = ad.get("built")
                if b is not None:
                    st.built = (int(b[0]), str(b[1]), tuple((int(f), int(v)) for f, v in b[2]))
                md = ad.get("model")
                st.model = None if md is None else model_from_dict(md)
                sk.arms[arm] = st
            sk.version += 1
        if "conditions" in d:
            agent.preconditions.load(_need(d, "conditions", list, "top"))
        agent.noisy = int(d.get("noisy", 0))
    except LibraryError:
        raise
    except (TypeError, ValueError, KeyError, AttributeError, OverflowError) as e:
        raise LibraryError(f"library: invalid content: {e}") from e
    return agent


def save_library(agent: Any, path: str | os.PathLike[str]) -> Path:
    """Write the agent's library to ``path`` atomically (temp file in the same folder, fsync, rename)."""
    path = Path(path)
    data = json.dumps(agent_to_dict(agent), separators=(",", ":"))
    folder = path.parent if str(path.parent) else Path(".")
    folder.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix="." + path.name + ".", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    try:  # make the rename durable too
        dfd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)
    except OSError:
        pass
    return path


def read_library_json(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The raw JSON of a library file (raises :class:`LibraryError` on unreadable or non-JSON files)."""
    try:
        with open(path, "r", encoding="utf-8") as f:
            text = f.read()
    except OSError as e:
        raise LibraryError(f"library {os.fspath(path)!r}: cannot read: {e.strerror or e}") from e
    except UnicodeDecodeError as e:
        raise LibraryError(f"library {os.fspath(path)!r}: not UTF-8 text") from e
    try:
        d = json.loads(text)
    except json.JSONDecodeError as e:
        raise LibraryError(f"library {os.fspath(path)!r}: not valid JSON (truncated or edited?): {e}") from e
    if not isinstance(d, dict):
        raise LibraryError(f"library {os.fspath(path)!r}: expected a JSON object")
    return d


def load_library(path: str | os.PathLike[str], interface: WorldInterface) -> Any:
    """Load a library saved by :func:`save_library` for the world ``interface``."""
    d = read_library_json(path)
    try:
        return agent_from_dict(d, interface)
    except LibraryError as e:
        raise LibraryError(f"{os.fspath(path)}: {e}") from e


def interface_from_library(d: Mapping[str, Any]) -> WorldInterface:
    """A :class:`WorldInterface` rebuilt from a library's world signature (for viewing without the world)."""
    try:
        sig = d["world"]
        effects = tuple(tuple((int(f), int(v)) for f, v in effs) for effs in sig["effects"])
        return WorldInterface(str(sig["name"]), tuple(sig["features"]), tuple(sig["actions"]), effects, 0)
    except (KeyError, TypeError, ValueError, OverflowError) as e:
        raise LibraryError(f"library: world signature is invalid: {e}") from e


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

    roots = [agent.skills[agent.effect_of(skill)]] if skill is not None else [s for s in agent.skills.values() if s.arms]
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

    roots = [agent.skills[agent.effect_of(skill)]] if skill is not None else [s for s in agent.skills.values() if s.arms]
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
    "format_tree",
    "interface_from_library",
    "load_library",
    "read_library_json",
    "render",
    "save_library",
    "to_dot",
    "world_signature",
]
