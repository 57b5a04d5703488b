"""Evaluation: pursue a goal by executing its unmet features' skills until it holds or the budget is spent."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from ..errors import ConfigError, UnknownNameError
from ..port import WorldPort
from . import exploration
from .arms import extend
from .context import Cancel, Ctx
from .skills import Effect, Step, holds, skill_element

if TYPE_CHECKING:
    from .agent import MepAgent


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


def goal_effects(agent: MepAgent, goal: Mapping[str, int]) -> list[Effect]:
    """The unit effects of a goal mapping feature -> 0/1 (clear errors for bad names and values)."""
    if not isinstance(goal, Mapping) or not goal:
        raise ConfigError(f"pursue: goal must be a non-empty mapping feature -> 0/1, got {goal!r}")
    effs: list[Effect] = []
    for f, v in goal.items():
        if f not in agent.interface.features:
            raise UnknownNameError(f"pursue: world {agent.interface.name!r} has no feature {f!r}")
        if v not in (0, 1):
            raise ConfigError(f"pursue: goal {f}={v!r}: features are binary")
        effs.append((agent.interface.features.index(f), int(v)))
    return effs


def _frontier_step(agent: MepAgent, ctx: Any, eff: Effect) -> bool:
    """When no action that sets ``eff`` ever worked: one step towards testing one (see exploration.frontier)."""
    conds = agent.preconditions
    acts = agent.producers.get(eff, ())
    if not agent.config.conditions or not acts or any(conds.condition(a).form != "unknown" for a in acts):
        return False
    a, sub = exploration.frontier(agent.rng, ctx.state, agent.known, conds, agent.producers, acts)
    if a is not None:
        agent.act(ctx, a)
        return True
    if sub is not None and agent.skills.get(sub) is not None and agent.skills[sub].arms:
        n0 = ctx.steps
        agent.run_skill(sub, ctx, 0, [])
        return ctx.steps > n0
    return False


def pursue(agent: MepAgent, goal: Mapping[str, int], port: WorldPort, max_steps: int, cancel: Cancel = None,
           greedy: bool | None = None) -> dict[str, Any]:
    """See :meth:`MepAgent.pursue`."""
    effs = goal_effects(agent, goal)
    greedy = agent.config.greedy_eval if greedy is None else greedy
    rec = _Recorder(port, agent.interface.actions)
    ctx = Ctx(rec, port.observe(), max_steps, cancel, greedy)
    called: list[str] = []
    top: list[Step] = []
    idle = 0
    stuck = 0
    msg = "step budget spent"
    while True:
        unmet = [e for e in effs if not holds(ctx.state, e)]
        if not unmet:
            msg = "goal reached"
            break
        if ctx.stopped():
            msg = "cancelled" if ctx.cancelled else msg
            break
        eff = unmet[0]
        if stuck and agent.config.eval_frontier and _frontier_step(agent, ctx, eff):
            continue
        agent.skill(eff)
        called.append(agent.skills[eff].name)
        before, n0 = ctx.state, ctx.steps
        ok, inner = agent.run_skill(eff, ctx, 0, [])
        stuck = 0 if ok else stuck + 1
        if ctx.steps == n0:
            idle += 1
            if idle >= agent.config.max_idle:
                msg = "no arm makes progress"
                break
            continue
        idle = 0
        if ctx.state == before and agent.config.skip_noops:
            continue
        extend(agent, top, Step(skill_element(eff), before, ctx.state, inner), None, True)
    success = all(holds(ctx.state, e) for e in effs)
    return {"success": success, "steps": ctx.steps, "skills": called, "actions": rec.actions,
            "cancelled": ctx.cancelled, "message": msg, "end_state": ctx.state}
