"""The goal loop: run the skill of the next goal literal, take the state it left, until the goal
holds or a limit.

One home for "pursue a goal with skills", used by the learner's :meth:`MepAgent.pursue` (skills
executed in process) and by the goal executor node (skills called on the skill server). The loop
takes what it uses by name: the goal's literals, the start state, how to attempt one literal's
skill, when to stop, which literal comes next, and its limits; the callers keep their own defaults
(``max_idle`` for the learner, ``max_attempts`` for the node) and turn :class:`GoalRun` into their
own results. Which literal comes next: ``choose(unmet, run)``, by both callers a plan over the
learned model (:func:`mep_ros.core.model_plan.next_step`: the literal the first planned action
serves, and that action in ``run.planned``), else the first unmet goal literal in goal order.

Each round: the goal holds -> ``reached``; ``stopped(run)`` names a reason -> that reason;
``max_attempts`` skill calls made -> ``attempts``; else ``attempt(literal, run)`` (counted in
``run.attempts`` and ``run.called`` before it runs, uncounted again when it reports ``made=False``),
its steps added, its stop reason ends the loop; ``max_idle`` calls in a row that took no step ->
``idle``. ``run.steps`` counts every step the attempts reported.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

#: a goal literal: (feature index, value)
Literal = tuple[int, int]


@dataclass(frozen=True)
class Attempt:
    """What one skill call did."""

    #: the state after it
    state: int
    #: primitive steps it took
    steps: int
    #: whether the skill reached its effect
    success: bool = False
    #: a reason to end the loop now (cancelled, an error, ...), else ``None``
    stop: str | None = None
    #: ``False``: no call was made after all (e.g. the server stayed busy): not counted as an
    #: attempt
    made: bool = True


@dataclass
class GoalRun:
    """The loop's running record, also its result: state, steps, skill calls, and why it ended."""

    state: int
    steps: int = 0
    attempts: int = 0
    #: the literals whose skills were called, in order
    called: list[Literal] = field(default_factory=list)
    #: ``reached``, ``attempts``, ``idle``, or a reason from ``stopped`` or an :class:`Attempt`
    stop: str = ""
    #: the action a plan meant the current attempt's skill to take (``None``: no plan)
    planned: int | None = None

    def unmet(self, goal: Sequence[Literal]) -> list[Literal]:
        """The goal literals that do not hold at the current state, in goal order."""
        return [(f, v) for f, v in goal if (self.state >> f) & 1 != v]


#: ``choose(unmet, run)``: the literal to pursue next and the action planned for it, or ``None``
#: (first unmet)
Chooser = Callable[[list[Literal], "GoalRun"], "tuple[Literal, int | None] | None"]


def pursue_goal(
    goal: Sequence[Literal],
    state: int,
    attempt: Callable[[Literal, GoalRun], Attempt],
    *,
    stopped: Callable[[GoalRun], str | None],
    max_attempts: int | None = None,
    max_idle: int | None = None,
    choose: Chooser | None = None,
) -> GoalRun:
    """Pursue ``goal`` from ``state`` by skill calls (see module docstring).

    Args:
        goal: the literals to make hold.
        state: the start state.
        attempt: run the skill of one literal (the run so far given, its ``attempts`` counting this
        call). stopped: a reason to stop before the next call (budget spent, cancelled), else
        ``None``. max_attempts: most skill calls (``None``: no limit). max_idle: most skill calls in
        a row that take no step (``None``: no limit). choose: the next literal and its planned
        action (``None`` or a ``None`` answer: the first unmet literal).
    """
    run = GoalRun(state)
    idle = 0
    while True:
        unmet = run.unmet(goal)
        if not unmet:
            run.stop = "reached"
            return run
        reason = stopped(run)
        if reason is not None:
            run.stop = reason
            return run
        if max_attempts is not None and run.attempts >= max_attempts:
            run.stop = "attempts"
            return run
        picked = choose(unmet, run) if choose is not None else None
        lit, run.planned = picked if picked is not None else (unmet[0], None)
        run.attempts += 1
        run.called.append(lit)
        out = attempt(lit, run)
        if not out.made:
            run.attempts -= 1
            run.called.pop()
        run.steps += out.steps
        run.state = out.state
        if out.stop is not None:
            run.stop = out.stop
            return run
        if out.steps == 0 and out.made:
            idle += 1
            if max_idle is not None and idle >= max_idle:
                run.stop = "idle"
                return run
        elif out.made:
            idle = 0
