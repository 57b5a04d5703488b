"""Evaluation: pursue a goal by executing its unmet features' skills until it holds or the budget is
spent.

The loop is :func:`mep_ros.core.goal_loop.pursue_goal` (shared with the goal executor node); this
module gives it the learner's skill execution and its limit ``max_idle``; the frontier test of a
never-working action happens inside skill selection (:meth:`.selection.Selector.select`).
"""

from __future__ import annotations

from collections.abc import Mapping

from ..errors import ConfigError, UnknownNameError
from ..goal_loop import Attempt, GoalRun, pursue_goal
from ..model_plan import next_step
from ..port import WorldInterface, WorldPort
from .context import Cancel, Ctx, LearnerParts
from .results import PursuitResult
from .skills import Effect, Step, holds, skill_element


class _Recorder:
    """A port that records the names of the actions taken through it."""

    def __init__(self, inner: WorldPort, names: tuple[str, ...]) -> None:
        self.inner = inner
        self.interface = inner.interface
        self.names = names
        self.actions: list[str] = []

    def observe(self) -> int:
        return self.inner.observe()

    def act(self, a: int) -> int:
        self.actions.append(self.names[a])
        return self.inner.act(a)

    def reset(self) -> int:
        return self.inner.reset()


#: the result's message for each reason the goal loop ended
_MESSAGES = {
    "reached": "goal reached",
    "budget": "step budget spent",
    "cancelled": "cancelled",
    "idle": "no arm makes progress",
}


def goal_effects(interface: WorldInterface, goal: Mapping[str, int]) -> list[Effect]:
    """The unit effects of a goal mapping feature -> 0/1 (clear errors for bad names and values)."""
    if not isinstance(goal, Mapping) or not goal:
        raise ConfigError(f"pursue: goal must be a non-empty mapping feature -> 0/1, got {goal!r}")
    effs: list[Effect] = []
    for f, v in goal.items():
        if f not in interface.features:
            raise UnknownNameError(f"pursue: world {interface.name!r} has no feature {f!r}")
        if v not in (0, 1):
            raise ConfigError(f"pursue: goal {f}={v!r}: features are binary")
        effs.append((interface.features.index(f), int(v)))
    return effs


def pursue(
    goal: Mapping[str, int],
    port: WorldPort,
    max_steps: int,
    parts: LearnerParts,
    *,
    cancel: Cancel = None,
    greedy: bool | None = None,
) -> PursuitResult:
    """See :meth:`MepAgent.pursue`. ``parts``: the learner's settings, world interface, skill
    factory (a goal literal's skill is created if missing), arm book (the top-level trace's
    windows), how to execute a skill, and the learned model to plan the next literal over
    (``model()``, asked before every call: it learns as it goes; ``None``: goal order)."""
    config, interface, skill, arms, run_skill, model = (
        parts.config,
        parts.interface,
        parts.skill,
        parts.arms,
        parts.run_skill,
        parts.model,
    )
    effs = goal_effects(interface, goal)
    greedy = config.greedy_eval if greedy is None else greedy
    rec = _Recorder(port, interface.actions)
    ctx = Ctx(rec, port.observe(), max_steps, cancel, greedy)
    called: list[str] = []
    top: list[Step] = []

    def stopped(run: GoalRun) -> str | None:
        return ("cancelled" if ctx.cancelled else "budget") if ctx.stopped() else None

    failed: list[
        tuple[int, int]
    ] = []  # (planned action, state) of calls that took no step toward it

    def choose(unmet: list[Effect], run: GoalRun) -> tuple[Effect, int] | None:
        m = model()
        if m is None:
            return None
        return next_step(m, run.state, effs, avoid=failed, fallback=lambda: model(1))

    def attempt(eff: Effect, run: GoalRun) -> Attempt:
        called.append(skill(eff).name)
        before, n0 = ctx.state, ctx.steps
        ctx.prefer = run.planned
        ok, inner = run_skill(eff, ctx, 0, [])
        ctx.prefer = None
        if run.planned is not None and not ok:
            failed.append((run.planned, before))
        if ctx.steps > n0 and (ctx.state != before or not config.skip_noops):
            arms.extend(top, Step(skill_element(eff), before, ctx.state, inner), None, True)
        return Attempt(ctx.state, ctx.steps - n0, ok)

    run = pursue_goal(
        effs, ctx.state, attempt, stopped=stopped, max_idle=config.max_idle, choose=choose
    )
    success = all(holds(ctx.state, e) for e in effs)
    return PursuitResult(
        success=success,
        steps=ctx.steps,
        skills=called,
        actions=rec.actions,
        cancelled=ctx.cancelled,
        message=_MESSAGES[run.stop],
        end_state=ctx.state,
    )
