"""Planning over a learned action model: the shortest action sequence to a goal under the learned
conditions.

The model is what a learner knows: every primitive action's known effects and its learned
condition (``all`` / ``any`` of literals, ``none``, or ``unknown``: never seen to work, so never
planned). :func:`plan` is breadth-first search over bitset states restricted to the actions
relevant to the goal (as the oracle's, :mod:`mep_ros.core.oracle`), so a plan is as short as the
model allows; :func:`next_step` is what a goal loop asks before each skill call: the first planned
action and the goal literal it serves (its first effect that does not hold yet). Callers re-plan
from the state a call left, so a surprise (noise, a wrong condition) costs one plan, not the goal.
``avoid`` holds (action, state) pairs that just failed, so a failed action is never planned again
from the identical state: not first, nor later in a plan that would come back to that state (a
plan through it would loop: leave the state, return, be barred again). Used by the learner's goal
pursuit and by the goal executor node alike.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from functools import lru_cache

from .relaxed import out_of_reach, reaches

#: a literal: (feature index, value 0/1)
Literal = tuple[int, int]
#: most states a plan may expand before it gives up (``None``: the caller falls back)
MAX_EXPANSIONS = 20_000
#: successes before an action's learned condition is planned over (``MepConfig.plan_support``'s
#: default and the goal executor's): conditions fitted on one or two successes are often stand-ins
#: (docs/pddl.md)
PLAN_SUPPORT = 3


@dataclass(frozen=True)
class ActionModel:
    """A learned model: per action its unit effects and its condition ``(form, literals)``.

    ``form`` is ``all``, ``any``, ``none`` or ``unknown`` (see
    :class:`mep_ros.core.learner.condition_fit.Condition`); literals are ``(feature, value)``.
    """

    effects: tuple[tuple[Literal, ...], ...]
    conditions: tuple[tuple[str, tuple[Literal, ...]], ...]

    @classmethod
    def of(
        cls,
        effects: Sequence[Iterable[Literal]],
        conditions: Sequence[tuple[str, Iterable[Literal]]],
    ) -> ActionModel:
        if len(effects) != len(conditions):
            raise ValueError(
                f"ActionModel: {len(effects)} effects but {len(conditions)} conditions"
            )
        return cls(
            tuple(tuple((int(f), int(v)) for f, v in e) for e in effects),
            tuple(
                (str(form), tuple((int(f), int(v)) for f, v in lits)) for form, lits in conditions
            ),
        )


def planned_condition(
    form: str, literals: Iterable[Literal], successes: int, support: int = PLAN_SUPPORT
) -> tuple[str, tuple[Literal, ...]]:
    """The condition a plan may rely on: an action seen to work fewer than ``support`` times (never:
    its condition only presumed, e.g. from what it consumes) is ``unknown`` to the plan."""
    return ("unknown", ()) if successes < max(1, support) else (form, tuple(literals))


def _compiled(
    model: ActionModel, acts: Sequence[int]
) -> list[tuple[int, list[tuple[int, int]], int, int]]:
    """(action, DNF terms (mask, want), set mask, clear mask) of the plannable actions among
    ``acts``."""
    out = []
    for a in acts:
        form, lits = model.conditions[a]
        if form == "unknown":
            continue
        out.append((a, condition_terms(form, lits), *effect_masks(model.effects[a])))
    return out


def condition_terms(form: str, literals: Sequence[Literal]) -> list[tuple[int, int]]:
    """A known condition as DNF terms ``(mask, want)``: one term for ``all`` (and for ``none``,
    which always holds), one per literal for ``any``."""
    if form == "none" or not literals:
        return [(0, 0)]
    if form == "all":
        return [(sum(1 << f for f, _ in literals), sum(v << f for f, v in literals))]
    return [(1 << f, v << f) for f, v in literals]


def effect_masks(effects: Iterable[Literal]) -> tuple[int, int]:
    """Unit effects as (set mask, clear mask); a feature both set and cleared is set."""
    effects = tuple(effects)
    set_m = sum(1 << f for f, v in effects if v)
    return set_m, sum(1 << f for f, v in effects if not v) & ~set_m


def relevant(model: ActionModel, goal_features: Iterable[int]) -> list[int]:
    """Actions that can change a feature that matters for the goal (backward closure over learned
    conditions)."""
    need = set(goal_features)
    chosen: set[int] = set()
    grew = True
    while grew:
        grew = False
        for a, eff in enumerate(model.effects):
            if a not in chosen and any(f in need for f, _ in eff):
                chosen.add(a)
                need.update(f for f, _ in model.conditions[a][1])
                grew = True
    return sorted(chosen)


def independent_parts(model: ActionModel, goal: Sequence[Literal]) -> list[list[Literal]]:
    """The goal split into parts whose relevant actions read and change disjoint features (in goal
    order): the shortest plan of the whole is then the shortest plans of the parts one after the
    other (three elevators of three buildings are three small searches, not one over their
    product)."""
    touched = []
    for lit in goal:
        feats = 1 << lit[0]
        for a in relevant(model, [lit[0]]):
            for f, _ in (*model.effects[a], *model.conditions[a][1]):
                feats |= 1 << f
        touched.append(feats)
    return join_overlapping(goal, touched)


def join_overlapping(goal: Sequence[Literal], touched: Sequence[int]) -> list[list[Literal]]:
    """The goal literals grouped so that literals whose ``touched`` feature masks overlap (directly
    or through others) share a group; groups and their literals in goal order."""
    parts: list[tuple[list[Literal], int]] = []
    for lit, feats in zip(goal, touched):
        merged = [lit]
        joined = True
        while joined:  # a part joins when it shares a feature with what was merged so far
            keep = [p for p in parts if not p[1] & feats]
            joined = len(keep) < len(parts)
            for other, more in (p for p in parts if p[1] & feats):
                merged += other
                feats |= more
            parts = keep
        parts.append((merged, feats))
    order = {lit: i for i, lit in enumerate(goal)}
    return sorted((sorted(p, key=order.__getitem__) for p, _ in parts), key=lambda p: order[p[0]])


def apply_effect(state: int, effect: Iterable[Literal]) -> int:
    """``state`` after a unit effect ``(feature, value)...`` (the state a plan predicts)."""
    for f, v in effect:
        state = state | (1 << f) if v else state & ~(1 << f)
    return state


def follows(model: ActionModel, state: int, goal: Sequence[Literal], steps: Sequence[int]) -> bool:
    """Whether ``steps`` from ``state`` reach ``goal`` under ``model``: each one's condition holds
    where it is taken (an ``unknown`` one never does), and the goal holds at the end; read as the
    search reads the model (:func:`_compiled`)."""
    known = {a: (terms, s, c) for a, terms, s, c in _compiled(model, sorted(set(steps)))}
    for a in steps:
        if a not in known:
            return False
        terms, set_m, clear_m = known[a]
        if not any(state & m == w for m, w in terms):
            return False
        state = (state | set_m) & ~clear_m
    return all((state >> f) & 1 == v for f, v in goal)


def plan(
    model: ActionModel,
    state: int,
    goal: Sequence[Literal],
    *,
    avoid: Iterable[tuple[int, int]] = (),
    max_expansions: int = MAX_EXPANSIONS,
    partial: bool = False,
) -> list[int] | None:
    """The shortest action sequence from ``state`` to ``goal`` under ``model``; ``[]`` when the goal
    holds, ``None`` when the model reaches it nowhere within ``max_expansions`` states (per
    :func:`independent_parts` part). ``partial``: the parts that have a plan, the others left out
    (``None`` only when no part has one)."""
    parts = independent_parts(model, goal) if len(goal) > 1 else [list(goal)]
    if len(parts) == 1:
        return _search(model, state, goal, avoid, max_expansions)
    out: list[int] = []
    for part in parts:
        steps = _search(model, state, part, avoid, max_expansions)
        if steps is None and partial:
            continue
        if steps is None:
            return None
        for a in steps:
            state = apply_effect(state, model.effects[a])
        out += steps
    return out if out or not partial else None


def _search(
    model: ActionModel,
    state: int,
    goal: Sequence[Literal],
    avoid: Iterable[tuple[int, int]],
    max_expansions: int,
) -> list[int] | None:
    """Breadth-first search of :func:`plan` over the actions relevant to ``goal``; the states from
    which a goal literal is out of reach even relaxed (:mod:`mep_ros.core.relaxed`) are not searched
    (no plan is lost: the plans stay the shortest)."""
    mask = sum(1 << f for f, _ in goal)
    want = sum(v << f for f, v in goal)
    if state & mask == want:
        return []
    acts = _compiled(model, relevant(model, [f for f, _ in goal]))
    reach = reaches(
        [(w, set_m, clear_m, 1.0) for _, terms, set_m, clear_m in acts for _, w in terms], goal
    )
    if out_of_reach(state, goal, reach):
        return None
    banned = {(a, s) for a, s in avoid}
    parent: dict[int, tuple[int, int]] = {state: (-1, -1)}
    frontier = deque([state])
    expanded = 0
    while frontier:
        s = frontier.popleft()
        expanded += 1
        if expanded > max_expansions:
            return None
        for a, terms, set_m, clear_m in acts:
            if banned and (a, s) in banned:
                continue
            for m, w in terms:
                if s & m == w:
                    break
            else:
                continue
            t = (s | set_m) & ~clear_m
            if t in parent:
                continue
            if out_of_reach(t, goal, reach):
                parent[t] = (-1, -1)  # seen: never searched from
                continue
            parent[t] = (s, a)
            if t & mask == want:
                out = []
                while t != state:
                    t, a2 = parent[t]
                    out.append(a2)
                return out[::-1]
            frontier.append(t)
    return None


def next_step(
    model: ActionModel,
    state: int,
    goal: Sequence[Literal],
    *,
    avoid: Iterable[tuple[int, int]] = (),
    max_expansions: int = MAX_EXPANSIONS,
    fallback: Callable[[], ActionModel | None] | None = None,
) -> tuple[Literal, int] | None:
    """The goal literal to pursue next and the action planned for it: the first planned action's
    first effect that does not hold at ``state`` (of the plan of the :func:`independent_parts` that
    have one: the caller takes the others in its own order once these hold); when ``model`` has no
    plan, that of the model ``fallback()`` builds (asked only then: the conditions of actions that
    worked fewer than ``plan_support`` times too; a plan over them beats goal order); ``None`` when
    neither has one (the caller falls back to its own order). Remembered per (model, state, goal,
    avoided pairs): a loop that asks again without anything changed (an idle call, a model without
    a plan) pays for one search."""
    banned = tuple(sorted(set(avoid)))
    step = _next_step(model, state, tuple(goal), banned, max_expansions)
    weak = fallback() if step is None and fallback is not None else None
    if weak is not None and weak != model:
        step = _next_step(weak, state, tuple(goal), banned, max_expansions)
    return step


@lru_cache(maxsize=256)
def _next_step(
    model: ActionModel,
    state: int,
    goal: tuple[Literal, ...],
    banned: tuple[tuple[int, int], ...],
    max_expansions: int,
) -> tuple[Literal, int] | None:
    steps = plan(
        model,
        state,
        goal,
        avoid=banned,
        max_expansions=max_expansions,
        partial=True,
    )
    if not steps:
        return None
    a = steps[0]
    for f, v in model.effects[a]:
        if (state >> f) & 1 != v:
            return (f, v), a
    return None
