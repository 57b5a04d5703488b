"""The learned model as a graph a person reads: one node per feature, an edge from each literal of a
primitive action's learned condition to the feature that action produces, laid out by depth from
left to right (Graphviz ``dot``).

Each feature node is a small table: the feature's name, then one row per primitive action that
produces it, with the form of that action's learned condition (``ALL`` of its literals, ``ANY`` of
them, ``none``, or ``?`` while it is unknown). The edges of one action end at its row, so an AND or
an OR group arrives together. A literal ``f = 0`` (the feature must be off) is a dashed edge. With
the world's true conditions (:func:`~.conditions.true_conditions`) each edge is drawn in one of
three styles: learned and true (green), learned but not true (red, thick), true but not learned
(blue, hollow arrow); the caption gives precision and recall over the (action, literal) pairs.
:func:`model_graph` takes plain data (names, effects, the learned conditions as
:meth:`MepAgent.conditions` and the ``skill_server/library`` topic give them), so the same drawing
serves ``mep library export``, the run report and the live view.
"""

from __future__ import annotations

import html
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from mep_ros.core.errors import ConfigError

from .conditions import (
    Learned,
    Truth,
    depths,
    learned_conditions,
    producers,
    scores,
    shown_features,
    true_conditions,
)
from .dot import render

#: edge colours: without the world's conditions, and the overlay's three kinds
COLOURS = {
    "learned": "#444444",
    "learned_and_true": "#1a9850",
    "learned_not_true": "#d73027",
    "true_not_learned": "#4575b4",
}


#: what each kind means (the report's legend and docs/report.md say the same)
KINDS = {
    "learned": "learned (no world to compare with)",
    "learned_and_true": "learned and true",
    "learned_not_true": "learned but not true",
    "true_not_learned": "true but not learned",
}


FORM_TEXT = {"all": "ALL", "any": "ANY", "none": "none", "unknown": "?", "presumed": "ALL?"}


#: font sizes (points; at Graphviz's 72 dpi one point is one pixel of the PNG)
FEATURE_FONT = 13


ROW_FONT = 11
#: the drawing's Graphviz attributes
GRAPH_ATTR = {
    "rankdir": "LR",
    "ranksep": "0.22",
    "nodesep": "0.12",
    "fontname": "Helvetica",
    "fontsize": str(ROW_FONT),
    "labelloc": "b",
    "labeljust": "l",
    "newrank": "true",
    "bgcolor": "white",
    "pad": "0.1",
}


@dataclass
class Graph:
    """The DOT source and what it shows: the features drawn, edges by kind, precision and recall (or
    None)."""

    source: str
    features: list[str]
    edges: list[dict[str, Any]] = field(default_factory=list)
    precision: float | None = None
    recall: float | None = None
    caption: str = ""

    def counts(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for e in self.edges:
            out[e["kind"]] = out.get(e["kind"], 0) + 1
        return out


def _q(s: str) -> str:
    return html.escape(s, quote=True)


def model_graph(
    features: Sequence[str],
    actions: Sequence[str],
    effects: Sequence[Sequence[tuple[int, int]]],
    learned: Mapping[str, Learned],
    truth: Mapping[str, Truth] | None = None,
    goal: Iterable[str] | None = None,
    depth: int | None = None,
    title: str = "",
) -> Graph:
    """The learned model as a :class:`Graph` (DOT source and what it shows); see the module doc.

    Args:
        features, actions, effects: the world's public interface (effects per action as (feature
            index, value)).
        learned: per action name its learned condition (:func:`learned_conditions`).
        truth: per action name its true condition (:func:`true_conditions`), or None for no overlay.
        goal: draw only these features and what their producers' learned conditions need (true
            literals are drawn between the features shown; precision and recall count every
            action).
        depth: with ``goal``, how many conditions back from it; without, the deepest feature drawn.
        title: the first line of the caption.
    """
    import graphviz

    _check_filters(features, goal, depth)
    dep = depths(features, actions, effects, learned)
    shown = shown_features(features, actions, effects, learned, goal, depth, dep)
    prod = producers(actions, effects)
    index = {f: i for i, f in enumerate(features)}
    made_by = {f: prod.get(index[f], []) for f in shown}
    g = graphviz.Digraph(
        "mep_model",
        graph_attr=dict(GRAPH_ATTR),
        node_attr={"shape": "plain", "fontname": "Helvetica"},
    )
    rank_of = _ranks(features, actions, effects, learned, truth, dep, shown)
    for r in sorted(set(rank_of.values())):
        with g.subgraph() as s:
            s.attr(rank="same")
            for f in (f for f in shown if rank_of[f] == r):
                rows = [
                    _action_row(a, actions[a], effects[a][0][1], learned, truth) for a in made_by[f]
                ]
                where = dep[f] if dep[f] is not None else "not reached"
                s.node(
                    f, _feature_label(f, dep[f] is not None, rows), tooltip=f"{f}: depth {where}"
                )
    edges: list[dict[str, Any]] = []
    for f in shown:
        for a in made_by[f]:
            for (src, v), kind in _literal_kinds(actions[a], learned, truth).items():
                if src in rank_of:
                    edges.append(
                        {
                            "action": actions[a],
                            "feature": src,
                            "value": v,
                            "produces": f,
                            "kind": kind,
                        }
                    )
                    _draw_edge(g, edges[-1], a, rank_of[src] >= rank_of[f])
    lines, precision, recall = _caption(title, shown, features, actions, learned, truth, edges)
    g.attr(label="".join(_q(x) + "\\l" for x in lines))
    return Graph(g.source, shown, edges, precision, recall, "\n".join(lines))


def _check_filters(features: Sequence[str], goal: Iterable[str] | None, depth: int | None) -> None:
    if goal:
        unknown = [g for g in goal if g not in features]
        if unknown:
            raise ConfigError(f"--goal: no feature {unknown[0][:60]!r} in this world")
    if depth is not None and depth < 0:
        raise ConfigError(f"--depth: expected an integer >= 0, got {depth}")


def _ranks(
    features: Sequence[str],
    actions: Sequence[str],
    effects: Sequence[Sequence[tuple[int, int]]],
    learned: Mapping[str, Learned],
    truth: Mapping[str, Truth] | None,
    dep: Mapping[str, int | None],
    shown: Sequence[str],
) -> dict[str, int]:
    """The column of each feature shown: its learned depth; a feature no learned chain reaches goes
    where the true conditions put it (with a world), else into one last column."""
    layout = dep
    if truth is not None:
        stand_in = {
            a: (
                c
                if c.form != "unknown" or a not in truth
                else Learned("all", tuple(sorted(truth[a].literals)))
            )
            for a, c in learned.items()
        }
        stand_in.update(
            {
                a: Learned("all", tuple(sorted(t.literals)))
                for a, t in truth.items()
                if a not in learned
            }
        )
        layout = depths(features, actions, effects, stand_in)
    top = max((v for v in layout.values() if v is not None), default=0)
    return {f: (layout[f] if layout[f] is not None else top + 1) for f in shown}


def _action_row(
    a: int,
    name: str,
    value: int,
    learned: Mapping[str, Learned],
    truth: Mapping[str, Truth] | None,
) -> str:
    """The row of action ``a`` (``name``, setting its feature to ``value``) in the node of the
    feature it produces: its name and the form of its learned condition."""
    c = learned.get(name, Learned("unknown"))
    form = FORM_TEXT.get(c.form, c.form)
    n = (
        f" of {len(c.literals)}"
        if c.form in ("all", "any", "presumed") and len(c.literals) > 1
        else ""
    )
    text = f"{_q(name)}{'' if value == 1 else ' (:= 0)'}  {form}{n}"
    tip = f"{name}: learned {c.form}"
    if c.literals:
        tip += " of " + ", ".join(f"{x}={v}" for x, v in c.literals)
    if truth is not None and name in truth:
        tip += f"; true: {truth[name].text}"
    colour = "#eeeeee" if c.form in ("unknown", "presumed") else "white"
    style = "<I>" + text + "</I>" if c.form in ("unknown", "presumed") else text
    return (
        f'<TR><TD PORT="a{a}" ALIGN="LEFT" BGCOLOR="{colour}" TITLE="{_q(tip)}">'
        f'<FONT POINT-SIZE="{ROW_FONT}">{style}</FONT></TD></TR>'
    )


def _feature_label(feature: str, reached: bool, rows: list[str]) -> str:
    """A feature's node: its name (green when a learned chain reaches it, else red), then
    ``rows``."""
    head = "#d9ead3" if reached else "#f4cccc"
    return (
        f'<<TABLE BORDER="0" CELLBORDER="1" CELLSPACING="0" CELLPADDING="2">'
        f'<TR><TD BGCOLOR="{head}"><FONT POINT-SIZE="{FEATURE_FONT}"><B>{_q(feature)}</B>'
        "</FONT></TD></TR>" + "".join(rows) + "</TABLE>>"
    )


def _literal_kinds(
    name: str, learned: Mapping[str, Learned], truth: Mapping[str, Truth] | None
) -> dict[tuple[str, int], str]:
    """Each literal of action ``name``'s learned condition (and, with ``truth``, of its true one)
    with its kind (:data:`KINDS`)."""
    c = learned.get(name, Learned("unknown"))
    if truth is None or name not in truth:
        return {lit: "learned" for lit in c.literals}
    t = truth[name].literals
    kinds = {lit: ("learned_and_true" if lit in t else "learned_not_true") for lit in c.literals}
    for lit in sorted(t - set(c.literals)):
        kinds[lit] = "true_not_learned"
    return kinds


def _draw_edge(g: Any, e: dict[str, Any], a: int, back: bool) -> None:
    """Edge ``e`` (a literal of action ``a``'s condition) into its row; ``back``: it points left."""
    src, f, kind, v = e["feature"], e["produces"], e["kind"], e["value"]
    g.edge(
        f"{src}:e" if src != f else src,
        f"{f}:a{a}:w",
        color=COLOURS[kind],
        style="dashed" if v == 0 else "solid",
        penwidth={"learned_not_true": "2.4", "true_not_learned": "1.2"}.get(kind, "1.4"),
        arrowhead="onormal" if kind == "true_not_learned" else "normal",
        constraint="false" if back else "true",
        tooltip=f"{e['action']} needs {src}={v}: {KINDS[kind]}",
        **{"class": kind},
    )


def _caption(
    title: str,
    shown: Sequence[str],
    features: Sequence[str],
    actions: Sequence[str],
    learned: Mapping[str, Learned],
    truth: Mapping[str, Truth] | None,
    edges: list[dict[str, Any]],
) -> tuple[list[str], float | None, float | None]:
    """The caption's lines, and precision and recall against ``truth`` (None without it)."""
    lines = [title] if title else []
    n_unknown = sum(1 for a in actions if learned.get(a, Learned("unknown")).form == "unknown")
    lines.append(
        f"{len(shown)} of {len(features)} features, {len(actions)} actions"
        + (f" ({n_unknown} condition(s) unknown)" if n_unknown else "")
        + ("; solid: needs =1, dashed: needs =0" if edges else "")
    )
    if truth is None:
        return lines, None, None
    both, learned_n, true_n = scores(actions, learned, truth)
    precision = both / learned_n if learned_n else None
    recall = both / true_n if true_n else None
    p = f"{precision:.0%} ({both}/{learned_n})" if precision is not None else "-"
    r = f"{recall:.0%} ({both}/{true_n})" if recall is not None else "-"
    lines.append(f"against the world's true conditions: precision {p}, recall {r}")
    lines.append(
        "green: learned and true, red: learned but not true, blue hollow: true but not learned"
    )
    return lines, precision, recall


def agent_graph(
    agent: Any, world: Any = None, goal: Iterable[str] | None = None, depth: int | None = None
) -> Graph:
    """:func:`model_graph` of a :class:`~mep_ros.core.learner.MepAgent`'s library (and ``world``'s
    truth, if given)."""
    iface = agent.interface
    title = f"learned model of world {iface.name} ({agent.total_steps} training steps)"
    return model_graph(
        iface.features,
        iface.actions,
        iface.effects,
        learned_conditions(agent.conditions()),
        true_conditions(world) if world is not None else None,
        goal,
        depth,
        title,
    )


def write_graph(
    agent: Any,
    out: str | Any,
    world: Any = None,
    goal: Iterable[str] | None = None,
    depth: int | None = None,
) -> str:
    """Write :func:`agent_graph` to ``out`` (``.dot``/``.gv`` text, ``.png`` or ``.svg``); the line
    to print.

    Raises:
        ConfigError: another file type, ``dot`` missing for PNG/SVG, or the file cannot be written.
    """
    from pathlib import Path

    path = Path(out)
    ext = path.suffix.lower()
    if ext not in (".dot", ".gv", ".png", ".svg"):
        raise ConfigError(
            f"--out {str(out)[:120]}: unsupported file type {path.suffix[:20]!r}; "
            "use .dot, .png or .svg"
        )
    g = agent_graph(agent, world, goal, depth)
    data = g.source.encode("utf-8") if ext in (".dot", ".gv") else render(g.source, ext[1:])
    try:
        path.write_bytes(data)
    except OSError as e:
        raise ConfigError(f"--out {str(out)[:120]}: cannot write it: {e.strerror}") from e
    pr = ""
    if g.precision is not None or g.recall is not None:
        pr = "; against the world: " + ", ".join(
            f"{k} {v:.0%}"
            for k, v in (("precision", g.precision), ("recall", g.recall))
            if v is not None
        )
    kinds = ", ".join(f"{n} {KINDS[k]}" for k, n in sorted(g.counts().items()))
    return f"wrote {path}: {len(g.features)} features, {len(g.edges)} edges ({kinds or 'none'}){pr}"
