"""Precondition repair: the arm ``[skills of the missing literals..., action]`` built from a learned
condition.

For a skill whose primitive action's learned condition does not hold, the repaired arm runs the
skills of exactly the unmet literals (for an OR condition, the one parent that is cheapest to
reach), then the action. Prerequisites are ordered with the known effects so that one does not
undo what another needs: each prerequisite's *writes* (the known effects of the actions that
reaching it would run, following the learned conditions down) must not set a feature that an
earlier prerequisite or an already met literal needs; when no order satisfies that (or a met
literal would be undone and cannot be restored), the repair is not built.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from .condition_fit import Condition, Literal
from .preconditions import Preconditions
from .skills import Arm, Effect, holds, skill_element

#: Estimated steps charged for a literal whose producing action's condition is not known yet.
UNKNOWN_COST = 4.0


@dataclass(frozen=True)
class RepairPlan:
    """A repaired arm, the action it ends with, the condition it was built from, and its estimated
    steps."""

    arm: Arm
    action: int
    condition: Condition
    cost: float

    @property
    def key(self) -> tuple:
        return (self.action, self.condition.form, self.condition.literals)


class Repairer:
    """Builds repaired arms from the learned conditions of one world's actions (see module
    docstring).

    Args:
        conditions: the learned preconditions.
        producers: per unit effect, the actions whose known effect sets it.
        effects: per action, its known unit effects.
        max_depth: how deep cost and write estimates follow conditions down.
    """

    def __init__(
        self,
        conditions: Preconditions,
        producers: dict[Effect, list[int]],
        effects: Sequence[Sequence[tuple[int, int]]],
        max_depth: int,
    ) -> None:
        self.conditions = conditions
        self.producers = producers
        self.effects = effects
        self.max_depth = max_depth

    # ------------------------------------------------------------------ estimates at one state
    def _best(
        self, lit: Literal, state: int, memo: dict, depth: int
    ) -> tuple[float, int | None, list[Literal]]:
        """(estimated steps, action, the literals it needs first) to reach ``lit`` from
        ``state``."""
        if holds(state, lit):
            return 0.0, None, []
        if lit in memo:
            return memo[lit]
        memo[lit] = (math.inf, None, [])  # cycle guard
        best: tuple[float, int | None, list[Literal]] = (math.inf, None, [])
        if depth <= self.max_depth:
            for a in self.producers.get(lit, ()):
                cond = self.conditions.condition(a)
                if cond.form == "unknown":
                    cand = (1.0 + UNKNOWN_COST, a, [])
                elif cond.holds(state):
                    cand = (1.0, a, [])
                elif cond.form == "all":
                    need = cond.unmet(state)
                    cand = (
                        1.0 + sum(self._best(x, state, memo, depth + 1)[0] for x in need),
                        a,
                        need,
                    )
                else:
                    costs = [(self._best(x, state, memo, depth + 1)[0], x) for x in cond.literals]
                    c, x = min(costs)
                    cand = (1.0 + c, a, [x])
                if cand[0] < best[0]:
                    best = cand
        memo[lit] = best
        return best

    def _writes(
        self, lit: Literal, state: int, memo: dict, wmemo: dict, depth: int
    ) -> dict[int, int]:
        """Feature -> value left behind by reaching ``lit`` (its actions' known effects, following
        conditions down)."""
        if lit in wmemo:
            return wmemo[lit]
        wmemo[lit] = {}
        _, a, need = self._best(lit, state, memo, depth)
        out: dict[int, int] = {}
        if a is not None:
            if depth < self.max_depth:
                for x in need:
                    out.update(self._writes(x, state, memo, wmemo, depth + 1))
            out.update((int(f), int(v)) for f, v in self.effects[a])
        wmemo[lit] = out
        return out

    # ------------------------------------------------------------------ the plan
    def plan(
        self, goal: Effect, state: int, actions: Sequence[int], available: set[Effect], max_pre: int
    ) -> RepairPlan | None:
        """The cheapest repaired arm for ``goal`` over the primitive ``actions``, or ``None``.

        Args:
            goal: the skill's effect.
            state: the current state.
            actions: the skill's primitive actions (its initial arms).
            available: literals whose skills may be called (they exist and are not on the call
            stack). max_pre: most prerequisites.
        """
        memo: dict = {}
        best: RepairPlan | None = None
        for a in actions:
            cond = self.conditions.condition(a)
            if cond.form in ("unknown", "none") or cond.holds(state):
                continue
            if cond.form == "all":
                need = cond.unmet(state)
                if any(x not in available or x == goal for x in need):
                    continue
                required = list(cond.literals)
            else:
                # one parent: the never-refuted literal with the least expected cost (steps /
                # credit)
                edge = self.conditions.edge(a)
                credit = dict(zip(edge.literals, edge.credit))
                opts = [
                    (self._best(x, state, memo, 1)[0] / max(credit.get(x, 0.0), 0.05), x)
                    for x in cond.literals
                    if x in available and x != goal
                ]
                if not opts:
                    continue
                _, x = min(opts)
                need, required = [x], [x]
            order = self._order(need, required, state, available, memo, max_pre)
            if order is None:
                continue
            cost = 1.0 + sum(self._best(x, state, memo, 1)[0] for x in order)
            if best is None or cost < best.cost:
                best = RepairPlan(tuple(skill_element(x) for x in order) + (a,), a, cond, cost)
        return best

    def _order(
        self,
        need: list[Literal],
        required: list[Literal],
        state: int,
        available: set[Effect],
        memo: dict,
        max_pre: int,
    ) -> list[Literal] | None:
        """An order of the prerequisites in which none undoes another or a required literal;
        ``None`` if none is."""
        need = list(need)
        wmemo: dict = {}
        for _ in range(
            2
        ):  # a second pass may add a met literal that an earlier prerequisite undoes
            if len(need) > max_pre:
                return None
            writes = {x: self._writes(x, state, memo, wmemo, 1) for x in need}

            def undoes(p: Literal, q: Literal, writes: dict = writes) -> bool:
                return writes[p].get(q[0], q[1]) != q[1]

            order: list[Literal] = []
            left = list(need)
            while left:
                # ready: no other remaining prerequisite must come before it (p before q when q
                # would undo p)
                ready = [p for p in left if not any(undoes(q, p) for q in left if q != p)]
                if not ready:
                    return None  # they undo each other
                p = max(ready, key=lambda x: (self._best(x, state, memo, 1)[0], -x[0]))
                order.append(p)
                left.remove(p)
            # the order must leave every required literal true before the action
            s = state
            for p in order:
                for f, v in writes[p].items():
                    s = (s | (1 << f)) if v else (s & ~(1 << f))
                s = (s | (1 << p[0])) if p[1] else (s & ~(1 << p[0]))
            broken = [x for x in required if not holds(s, x)]
            if not broken:
                return order
            if any(x in need or x not in available for x in broken):
                return None
            need = need + broken
        return None
