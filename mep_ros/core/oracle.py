"""The oracle: shortest plans under the true (hidden) conditions, without noise.

Breadth-first search over bitset states, restricted to the actions relevant to the goal
(actions that can set a feature the goal, or a relevant action's condition, constrains),
which keeps the benchmark worlds' searches to a few thousand states. Breadth-first search
is exact: every action costs one step.
"""

from __future__ import annotations

from collections import deque
from typing import Iterable, Mapping

from .conditions import features_of
from .errors import PlanningError, SearchBudgetError
from .world import World

#: Default cap on expanded states before a search gives up.
MAX_EXPANSIONS = 2_000_000


def relevant_actions(world: World, goal_features: Iterable[str]) -> list[int]:
    """Actions that can affect a feature that matters for reaching the goal (backward closure)."""
    relevant = set(goal_features)
    chosen: set[int] = set()
    changed = True
    while changed:
        changed = False
        for a in world.actions:
            if a.index in chosen:
                continue
            touched = {f for f, _ in a.effect.assignments}
            if touched & relevant:
                chosen.add(a.index)
                new = features_of(a.condition) - relevant
                if new:
                    relevant |= new
                changed = True
    return sorted(chosen)


def shortest_plan(
    world: World,
    state: int | None = None,
    goal: Mapping[str, int] | Iterable[tuple[str, int]] | None = None,
    max_expansions: int = MAX_EXPANSIONS,
) -> list[int]:
    """The shortest action sequence from ``state`` that meets ``goal`` without noise.

    Args:
        world: the world (its true conditions are used).
        state: start state (the world's initial state by default).
        goal: partial assignment (the world's test goal by default).
        max_expansions: search budget.

    Returns:
        Action indices; empty when the goal already holds.

    Raises:
        PlanningError: the goal is unreachable or the budget ran out.
    """
    s0 = world.initial_state if state is None else state
    gitems = list(
        world.goal if goal is None else (goal.items() if isinstance(goal, Mapping) else goal)
    )
    mask, want = world.goal_masks(gitems)
    if s0 & mask == want:
        return []
    acts = relevant_actions(world, [f for f, _ in gitems])
    apply = world.apply
    parent: dict[int, tuple[int, int]] = {s0: (-1, -1)}
    frontier = deque([s0])
    expanded = 0
    while frontier:
        s = frontier.popleft()
        expanded += 1
        if expanded > max_expansions:
            raise SearchBudgetError(
                f"oracle: search budget of {max_expansions} states exhausted on world "
                f"{world.name!r}"
            )
        for a in acts:
            t = apply(s, a)
            if t in parent:
                continue
            parent[t] = (s, a)
            if t & mask == want:
                plan = []
                while t != s0:
                    t, a2 = parent[t]
                    plan.append(a2)
                return plan[::-1]
            frontier.append(t)
    goal_txt = ", ".join(f"{f}={v}" for f, v in gitems)
    raise PlanningError(
        f"oracle: goal {goal_txt} is unreachable from the given state in world {world.name!r}"
    )


class OraclePolicy:
    """Re-planning oracle policy: follows the shortest plan, re-plans when noise moved the state."""

    def __init__(self, world: World, goal: Mapping[str, int] | None = None) -> None:
        self.world = world
        self.goal = goal
        self._plan: list[int] = []
        self._expected: int | None = None

    def act(self, state: int) -> int | None:
        """The next action from ``state``, or ``None`` when the goal holds or is unreachable."""
        if state != self._expected or not self._plan:
            try:
                self._plan = shortest_plan(self.world, state, self.goal)
            except PlanningError:
                return None
        if not self._plan:
            return None
        a = self._plan.pop(0)
        self._expected = self.world.apply(state, a)
        return a
