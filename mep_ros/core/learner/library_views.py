"""Views of a skill library for people: a text tree, the learned preconditions, Graphviz DOT and
pictures.

:func:`format_tree` (skill -> arms -> nested skills, with N_s/N_t and P at a state),
:func:`format_conditions` (one line per primitive action), :func:`to_dot` (Graphviz DOT text) and
:func:`render` (DOT, PNG or SVG; PNG/SVG drawn with matplotlib unless a ``dot`` binary is
installed).
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path
from typing import Any

from ..errors import ConfigError
from .agent import MepAgent
from .skills import ArmStats, Skill, element_effect, is_skill


def _best_arms(
    agent: MepAgent, sk: Skill, state: int | None, top: int
) -> list[tuple[ArmStats, float]]:
    if state is None:
        order = list(sk.arms.values())
        ps = [st.count_p for st in order]
    else:
        order, p = agent.probabilities(sk, state)
        ps = [float(x) for x in p]
    ranked = sorted(
        zip(order, ps),
        key=lambda t: (
            -(t[0].n_s / t[0].n_t if t[0].n_t else 0.0) * t[1] / len(t[0].arm),
            len(t[0].arm),
        ),
    )
    return ranked[:top] if top > 0 else ranked


def format_tree(
    agent: MepAgent,
    skill: str | None = None,
    state: int | None = None,
    depth: int = 3,
    top: int = 3,
) -> str:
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
        lines.append(
            f"{indent}{sk.name}  ({len(sk.arms)} arms, {total_t} tries, {len(sk.retired)} retired)"
        )
        for st, p in _best_arms(agent, sk, state, top):
            names = " ".join(agent.arm_names(st.arm))
            lines.append(
                f"{indent}  - [{names}]  N_s/N_t={st.n_s}/{st.n_t}  P={p:.2f}  len={len(st.arm)}"
                + ("  (initial)" if st.initial else "")
            )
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


def format_conditions(agent: MepAgent, actions: Any = None) -> str:
    """One line per primitive action (or only those named in ``actions``): its learned precondition
    and support.

    E.g. ``make_necklace  needs ALL of diamond=1, gold=1   (31 successes, 240 failures, 0 misfit)``.
    """
    rows = [r for r in agent.conditions() if actions is None or r["action"] in actions]
    width = max((len(r["action"]) for r in rows), default=0)
    lines = ["learned preconditions (per primitive action):"]
    for r in rows:
        lits = ", ".join(f"{f}={v}" for f, v in r["literals"])
        what = {
            "all": f"needs ALL of {lits}",
            "any": f"needs ANY of {lits}",
            "none": "needs nothing",
            "unknown": "unknown (never succeeded)",
        }[r["form"]]
        if r["form"] == "all" and not r["successes"]:
            what = f"presumed ALL of {lits} (what it consumes)"  # consumed_prior: never worked yet
        lines.append(
            f"  {r['action']:<{width}}  {what:<48} ({r['successes']} successes, {r['failures']} "
            "failures, "
            f"{r['errors']} misfit)"
        )
    return "\n".join(lines)


def to_dot(
    agent: MepAgent,
    skill: str | None = None,
    state: int | None = None,
    depth: int = 3,
    top: int = 3,
) -> str:
    """Graphviz DOT text of the library (or the part reachable from ``skill``)."""
    import graphviz

    g = graphviz.Digraph(
        "mep_library",
        graph_attr={"rankdir": "LR", "fontsize": "10"},
        node_attr={"fontsize": "10", "fontname": "Helvetica"},
    )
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

    roots = (
        [agent.skills[agent.effect_of(skill)]]
        if skill is not None
        else [s for s in agent.skills.values() if s.arms]
    )
    for sk in roots:
        visit(sk, 1)
    return g.source


def render(
    agent: MepAgent,
    out: str | os.PathLike[str],
    skill: str | None = None,
    state: int | None = None,
    depth: int = 3,
    top: int = 3,
) -> Path:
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
            subprocess.run(
                [dot, f"-T{ext[1:]}", "-o", str(out)], input=src.encode(), check=True, timeout=60
            )
            return out
        except (OSError, subprocess.SubprocessError):
            pass
    _render_matplotlib(agent, out, skill, state, depth, top)
    return out


def _render_matplotlib(
    agent: MepAgent, out: Path, skill: str | None, state: int | None, depth: int, top: int
) -> None:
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
            nodes[aid] = (
                level + 1,
                "\n".join(agent.arm_names(st.arm)) + f"\n{st.n_s}/{st.n_t} P={p:.2f}",
                "arm",
            )
            edges.append((sk.name, aid, False))
            for el in st.arm:
                if is_skill(el):
                    sub = agent.skills.get(element_effect(el))
                    if sub is not None:
                        if (level + 2) // 2 < depth:
                            visit(sub, level + 2)
                        if sub.name in nodes:
                            edges.append((aid, sub.name, True))

    roots = (
        [agent.skills[agent.effect_of(skill)]]
        if skill is not None
        else [s for s in agent.skills.values() if s.arms]
    )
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
        ax.annotate(
            "",
            xy=(x2, y2),
            xytext=(x1, y1),
            arrowprops={
                "arrowstyle": "->",
                "lw": 0.7,
                "ls": "--" if dashed else "-",
                "color": "#555",
            },
        )
    for nid, (lvl, label, kind) in nodes.items():
        x, y = pos[nid]
        ax.text(
            x,
            y,
            label,
            ha="center",
            va="center",
            fontsize=6,
            bbox={
                "boxstyle": "round",
                "fc": "#dde8f7" if kind == "skill" else "#fff8dc",
                "ec": "#333",
                "lw": 0.5,
            },
        )
    ax.set_axis_off()
    xs = [p[0] for p in pos.values()] or [0]
    ys = [p[1] for p in pos.values()] or [0]
    ax.set_xlim(min(xs) - 2, max(xs) + 2)
    ax.set_ylim(min(ys) - 1, max(ys) + 1)
    fig.tight_layout()
    fig.savefig(out, format=out.suffix[1:], dpi=120)
    plt.close(fig)


__all__ = [
    "format_conditions",
    "format_tree",
    "render",
    "to_dot",
]
