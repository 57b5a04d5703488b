"""Evaluation: pursue a goal by executing its unmet features' skills until it holds or the budget is spent.

The loop is :func:`mep_ros.core.goal_loop.pursue_goal` (shared with the goal executor node); this
module gives it the learner's skill execution, its frontier detour and its limit ``max_idle``.
"""

from __future__ import annotations

import random
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from ..errors import ConfigError, UnknownNameError
from ..goal_loop import Attempt, GoalRun, pursue_goal
from ..port import WorldInterface, WorldPort
from . import exploration
from .arms import ArmBook
from .config import MepConfig
from .context import Act, Cancel, Ctx, RunSkill
from .preconditions import Preconditions
from .skills import Effect, Skill, Step, holds, skill_element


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


#: the result's message for each reason the goal loop ended
_MESSAGES = {"reached": "goal reached", "budget": "step budget spent", "cancelled": "cancelled",
             "idle": "no arm makes progress"}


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


def _frontier_step(ctx: Ctx, eff: Effect, rng: random.Random, skills: dict[Effect, Skill],
                   conditions: Preconditions, producers: Mapping[Effect, Sequence[int]],
                   known: Sequence[tuple[int, int]], act: Act, run_skill: RunSkill) -> bool:
    """When no action that sets ``eff`` ever worked: one step towards testing one (see exploration.frontier)."""
    acts = producers.get(eff, ())
    if not acts or any(conditions.condition(a).form != "unknown" for a in acts):
        return False
    a, sub = exploration.frontier(rng, ctx.state, known, conditions, producers, acts)
    if a is not None:
        act(ctx, a)
        return True
    if sub is not None and skills.get(sub) is not None and skills[sub].arms:
        n0 = ctx.steps
        run_skill(sub, ctx, 0, [])
        return ctx.steps > n0
    return False


def pursue(goal: Mapping[str, int], port: WorldPort, max_steps: int, cancel: Cancel, greedy: bool | None, *,
           config: MepConfig, interface: WorldInterface, rng: random.Random, skills: dict[Effect, Skill],
           skill: Callable[[Effect], Skill], conditions: Preconditions, producers: Mapping[Effect, Sequence[int]],
           known: Sequence[tuple[int, int]], arms: ArmBook, act: Act, run_skill: RunSkill) -> dict[str, Any]:
    """See :meth:`MepAgent.pursue`.

    Args (after the call's own): the learner's settings, world interface, random generator, skills,
    the skill factory (a goal literal's skill is created if missing), learned conditions, producers,
    known effects as bit masks, arm book (the top-level trace's windows), and how to take a
    primitive (``act``) and execute a skill (``run_skill``).
    """
    effs = goal_effects(interface, goal)
    greedy = config.greedy_eval if greedy is None else greedy
    rec = _Recorder(port, interface.actions)
    ctx = Ctx(rec, port.observe(), max_steps, cancel, greedy)
    called: list[str] = []
    top: list[Step] = []
    stuck = 0

    def stopped(run: GoalRun) -> str | None:
        return ("cancelled" if ctx.cancelled else "budget") if ctx.stopped() else None

    def detour(eff: Effect, run: GoalRun) -> Attempt | None:
        n0 = ctx.steps
        if stuck and config.eval_frontier and config.conditions and _frontier_step(
                ctx, eff, rng, skills, conditions, producers, known, act, run_skill):
            return Attempt(ctx.state, ctx.steps - n0)
        return None

    def attempt(eff: Effect, run: GoalRun) -> Attempt:
        nonlocal stuck
        called.append(skill(eff).name)
        before, n0 = ctx.state, ctx.steps
        ok, inner = run_skill(eff, ctx, 0, [])
        stuck = 0 if ok else stuck + 1
        if ctx.steps > n0 and (ctx.state != before or not config.skip_noops):
            arms.extend(top, Step(skill_element(eff), before, ctx.state, inner), None, True)
        return Attempt(ctx.state, ctx.steps - n0, ok)

    run = pursue_goal(effs, ctx.state, attempt, stopped=stopped, max_idle=config.max_idle, detour=detour)
    success = all(holds(ctx.state, e) for e in effs)
    return {"success": success, "steps": ctx.steps, "skills": called, "actions": rec.actions,
            "cancelled": ctx.cancelled, "message": _MESSAGES[run.stop], "end_state": ctx.state}
