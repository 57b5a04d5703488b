"""The learned model as the graph needs it, plain data: each primitive action's learned condition
(:class:`Learned`) and true one (:class:`Truth`), how many conditions deep each feature is, which
features to draw, and how well the learned conditions match the true ones."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any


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


def producers(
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
    prod = producers(actions, effects)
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


def shown_features(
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
    prod = producers(actions, effects)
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


def scores(
    actions: Sequence[str], learned: Mapping[str, Learned], truth: Mapping[str, Truth]
) -> tuple[int, int, int]:
    """Over every action (drawn or not), the (action, literal) pairs learned and true, learned, and
    true: ``(both, learned, true)``."""
    both = learned_n = true_n = 0
    for name in actions:
        lset = set(learned.get(name, Learned("unknown")).literals)
        tset = set(truth[name].literals) if name in truth else set()
        both += len(lset & tset)
        learned_n += len(lset)
        true_n += len(tset)
    return both, learned_n, true_n
