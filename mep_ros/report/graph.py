"""The learned model as a graph a person reads: one node per feature, an edge from each literal of a
primitive action's learned condition to the feature that action produces, laid out by depth from
left to right (Graphviz ``dot``).

Each feature node is a small table: the feature's name, then one row per primitive action that
produces it, with the form of that action's learned condition (``ALL`` of its literals, ``ANY`` of
them, ``none``, or ``?`` while it is unknown). The edges of one action end at its row, so an AND or
an OR group arrives together. A literal ``f = 0`` (the feature must be off) is a dashed edge. With
the world's true conditions (:func:`true_conditions`) each edge is drawn in one of three styles:
learned and true (green), learned but not true (red, thick), true but not learned (blue, hollow
arrow); the caption gives precision and recall over the (action, literal) pairs. :func:`model_graph`
takes plain data (names, effects, the learned conditions as :meth:`MepAgent.conditions` and the
``skill_server/library`` topic give them), so the same drawing serves ``mep library export``, the
run report and the live view.
"""

from __future__ import annotations

import html
import shutil
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from mep_ros.core.errors import ConfigError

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


@dataclass(frozen=True)
class Learned:
    """One primitive action's learned condition: form (all, any, none, unknown, presumed) and
    literals."""

    form: str
    literals: tuple[tuple[str, int], ...] = ()
    successes: int = 0
    failures: int = 0


@dataclass(frozen=True)
class Truth:
    """One action's true condition: the literals it mentions and its text (``stone == 1 and stick ==
    1``)."""

    literals: frozenset[tuple[str, int]]
    text: str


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


def learned_conditions(rows: Iterable[Mapping[str, Any]]) -> dict[str, Learned]:
    """Per action name, its :class:`Learned` condition, from rows shaped as
    :meth:`MepAgent.conditions` gives them (``action``, ``form``, ``literals`` as ``[feature,
    value]``, ``successes``, ``failures``). An ALL that never worked is the presumed condition (the
    features the action consumes), marked ``presumed``."""
    out = {}
    for r in rows:
        form = str(r["form"])
        if form == "all" and not r.get("successes"):
            form = "presumed"
        out[str(r["action"])] = Learned(
            form,
            tuple((str(f), int(v)) for f, v in r.get("literals", ())),
            int(r.get("successes", 0)),
            int(r.get("failures", 0)),
        )
    return out


def _units(c: Any) -> set[tuple[str, int]]:
    from mep_ros.core.conditions import Unit

    if isinstance(c, Unit):
        ok0, ok1 = c.holds_for(0), c.holds_for(1)
        return set() if ok0 == ok1 else {(c.feature, 1 if ok1 else 0)}
    out: set[tuple[str, int]] = set()
    for ch in c.children:
        out |= _units(ch)
    return out


def true_conditions(world: Any) -> dict[str, Truth]:
    """Per action of a :class:`~mep_ros.core.world.World`, the literals its hidden condition
    mentions."""
    return {a.name: Truth(frozenset(_units(a.condition)), str(a.condition)) for a in world.actions}


def _producers(
    actions: Sequence[str], effects: Sequence[Sequence[tuple[int, int]]]
) -> dict[int, list[int]]:
    """Feature index -> the actions whose first known effect sets it (the feature an action
    produces)."""
    out: dict[int, list[int]] = {}
    for a, eff in enumerate(effects):
        if eff:
            out.setdefault(eff[0][0], []).append(a)
    return out


def depths(
    features: Sequence[str],
    actions: Sequence[str],
    effects: Sequence[Sequence[tuple[int, int]]],
    learned: Mapping[str, Learned],
) -> dict[str, int | None]:
    """Per feature, how many learned conditions deep it is: 0 when an action makes it with no
    positive literal needed, else 1 + the depth of the deepest feature its cheapest producer's
    condition names (for ANY: of those reached), so every positive literal's edge points right; None
    when no chain of known conditions reaches it."""
    index = {f: i for i, f in enumerate(features)}
    prod = _producers(actions, effects)
    d: dict[int, int | None] = {i: None for i in range(len(features))}
    for _ in range(len(features) + 1):
        changed = False
        for f, acts in prod.items():
            best = d[f]
            for a in acts:
                c = learned.get(actions[a])
                if c is None or c.form == "unknown":
                    continue
                pos = [index[g] for g, v in c.literals if v == 1 and g in index and index[g] != f]
                if not pos:
                    cand: int | None = 0
                else:
                    ds = [d[g] for g in pos]
                    known = [x for x in ds if x is not None]
                    if c.form == "any":  # drawn right of every alternative it names that is reached
                        cand = 1 + max(known) if known else None
                    else:
                        cand = 1 + max(known) if len(known) == len(ds) else None
                if cand is not None and (best is None or cand < best):
                    best = cand
            if best != d[f]:
                d[f], changed = best, True
        if not changed:
            break
    return {features[i]: v for i, v in d.items()}


def _keep(
    features: Sequence[str],
    actions: Sequence[str],
    effects: Sequence[Sequence[tuple[int, int]]],
    learned: Mapping[str, Learned],
    goal: Iterable[str] | None,
    depth: int | None,
    dep: Mapping[str, int | None],
) -> list[str]:
    """The features to draw: every one, or (``goal``) the goal's and what their producers' learned
    conditions need, ``depth`` levels back; without a goal, ``depth`` keeps the features at most
    that deep."""
    if not goal:
        if depth is None:
            return list(features)
        return [f for f in features if dep[f] is not None and dep[f] <= depth]
    prod = _producers(actions, effects)
    index = {f: i for i, f in enumerate(features)}
    keep = {f: 0 for f in goal}
    frontier = list(keep)
    level = 0
    while frontier and (depth is None or level < depth):
        level += 1
        nxt = []
        for f in frontier:
            for a in prod.get(index[f], []):
                lits = learned[actions[a]].literals if actions[a] in learned else ()
                for g, _v in lits:
                    if g in index and g not in keep:
                        keep[g] = level
                        nxt.append(g)
        frontier = nxt
    return [f for f in features if f in keep]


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
        index, value)). learned: per action name its learned condition (:func:`learned_conditions`).
        truth: per action name its true condition (:func:`true_conditions`), or None for no overlay.
        goal: draw only these features and what their producers' learned conditions need (true
        literals are drawn
            between the features shown; precision and recall count every action).
        depth: with ``goal``, how many conditions back from it; without, the deepest feature drawn.
        title: the first line of the caption.
    """
    import graphviz

    if goal:
        unknown = [g for g in goal if g not in features]
        if unknown:
            raise ConfigError(f"--goal: no feature {unknown[0][:60]!r} in this world")
    if depth is not None and depth < 0:
        raise ConfigError(f"--depth: expected an integer >= 0, got {depth}")
    dep = depths(features, actions, effects, learned)
    shown = _keep(features, actions, effects, learned, goal, depth, dep)
    shown_set = set(shown)
    prod = _producers(actions, effects)
    index = {f: i for i, f in enumerate(features)}
    g = graphviz.Digraph(
        "mep_model",
        graph_attr={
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
        },
        node_attr={"shape": "plain", "fontname": "Helvetica"},
    )
    # the columns: the learned depth; a feature no learned chain reaches goes where the true
    # conditions put it (with a world), else into one last column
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
    rank_of = {f: (layout[f] if layout[f] is not None else top + 1) for f in shown}
    for r in sorted(set(rank_of.values())):
        with g.subgraph() as s:
            s.attr(rank="same")
            for f in shown:
                if rank_of[f] != r:
                    continue
                rows = []
                for a in prod.get(index[f], []):
                    name = actions[a]
                    c = learned.get(name, Learned("unknown"))
                    value = effects[a][0][1]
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
                    rows.append(
                        f'<TR><TD PORT="a{a}" ALIGN="LEFT" BGCOLOR="{colour}" TITLE="{_q(tip)}">'
                        f'<FONT POINT-SIZE="{ROW_FONT}">{style}</FONT></TD></TR>'
                    )
                head = "#d9ead3" if dep[f] is not None else "#f4cccc"
                label = (
                    f'<<TABLE BORDER="0" CELLBORDER="1" CELLSPACING="0" CELLPADDING="2">'
                    f'<TR><TD BGCOLOR="{head}"><FONT POINT-SIZE="{FEATURE_FONT}"><B>{_q(f)}</B></FONT></TD></TR>'
                    + "".join(rows)
                    + "</TABLE>>"
                )
                s.node(
                    f,
                    label,
                    tooltip=f"{f}: depth {dep[f] if dep[f] is not None else 'not reached'}",
                )
    edges: list[dict[str, Any]] = []
    for f in shown:
        for a in prod.get(index[f], []):
            name = actions[a]
            c = learned.get(name, Learned("unknown"))
            lits = {lit: "learned" for lit in c.literals}
            if truth is not None and name in truth:
                t = truth[name].literals
                lits = {
                    lit: ("learned_and_true" if lit in t else "learned_not_true")
                    for lit in c.literals
                }
                for lit in sorted(t - set(c.literals)):
                    lits[lit] = "true_not_learned"
            for (src, v), kind in lits.items():
                if src not in shown_set:
                    continue
                edges.append(
                    {"action": name, "feature": src, "value": v, "produces": f, "kind": kind}
                )
                back = rank_of[src] >= rank_of[f]
                g.edge(
                    f"{src}:e" if src != f else src,
                    f"{f}:a{a}:w",
                    color=COLOURS[kind],
                    style="dashed" if v == 0 else "solid",
                    penwidth={"learned_not_true": "2.4", "true_not_learned": "1.2"}.get(
                        kind, "1.4"
                    ),
                    arrowhead="onormal" if kind == "true_not_learned" else "normal",
                    constraint="false" if back else "true",
                    tooltip=f"{name} needs {src}={v}: {KINDS[kind]}",
                    **{"class": kind},
                )
    precision = recall = None
    lines = [title] if title else []
    n_unknown = sum(1 for a in actions if learned.get(a, Learned("unknown")).form == "unknown")
    lines.append(
        f"{len(shown)} of {len(features)} features, {len(actions)} actions"
        + (f" ({n_unknown} condition(s) unknown)" if n_unknown else "")
        + ("; solid: needs =1, dashed: needs =0" if edges else "")
    )
    if truth is not None:
        # over every action of the world (not only those drawn): (action, literal) pairs
        both = learned_n = true_n = 0
        for name in actions:
            lset = set(learned.get(name, Learned("unknown")).literals)
            tset = set(truth[name].literals) if name in truth else set()
            both += len(lset & tset)
            learned_n += len(lset)
            true_n += len(tset)
        precision = both / learned_n if learned_n else None
        recall = both / true_n if true_n else None
        p = f"{precision:.0%} ({both}/{learned_n})" if precision is not None else "-"
        r = f"{recall:.0%} ({both}/{true_n})" if recall is not None else "-"
        lines.append(f"against the world's true conditions: precision {p}, recall {r}")
        lines.append(
            "green: learned and true, red: learned but not true, blue hollow: true but not learned"
        )
    caption = "\n".join(lines)
    g.attr(label="".join(_q(x) + "\\l" for x in lines))
    return Graph(g.source, shown, edges, precision, recall, caption)


def have_dot() -> bool:
    """Whether Graphviz's ``dot`` program is installed (PNG and SVG need it; DOT text does not)."""
    return shutil.which("dot") is not None


def render(source: str, fmt: str) -> bytes:
    """DOT source drawn by Graphviz's ``dot`` as ``png`` or ``svg`` bytes.

    Raises:
        ConfigError: ``dot`` is not installed, or it failed (its first line of error).
    """
    import graphviz

    if not have_dot():
        raise ConfigError(
            f"drawing {fmt.upper()} needs Graphviz's dot program, which is not installed "
            "(Debian: apt-get install graphviz); write .dot instead"
        )
    try:
        return graphviz.Source(source).pipe(format=fmt, engine="dot")
    except (graphviz.ExecutableNotFound, graphviz.CalledProcessError, OSError) as e:
        first = (str(e).strip().splitlines() or ["?"])[0]
        raise ConfigError(f"graphviz dot failed: {first[:200]}") from e


def svg_inline(source: str) -> str:
    """The graph as an ``<svg>`` element to put in an HTML page (no XML prolog, no DOCTYPE)."""
    text = render(source, "svg").decode("utf-8")
    start = text.find("<svg")
    return text[start:] if start >= 0 else text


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
            f"--out {str(out)[:120]}: unsupported file type {path.suffix[:20]!r}; use .dot, .png or .svg"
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
