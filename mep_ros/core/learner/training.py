"""The training loop: exploration by random primitives and by skills of unmet effects, inside MEP's skill-and-arm loop."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from ..errors import ConfigError
from ..port import WorldPort
from . import exploration
from .arms import extend
from .context import Cancel, Ctx
from .skills import Effect, Step, holds, skill_element
from .stopping import LearnedWatch

if TYPE_CHECKING:
    from .agent import MepAgent


def targets(agent: MepAgent, state: int) -> list[Effect]:
    """The effects that do not hold at ``state`` and whose skills have arms (training targets)."""
    return [e for e, sk in agent.skills.items() if sk.arms and not holds(state, e)]


def reset_fn(port: WorldPort) -> Callable[[], int] | None:
    """The port's ``reset() -> state``, or its in-process world's, or ``None``."""
    fn = getattr(port, "reset", None)
    if callable(fn):
        return fn
    world = getattr(port, "world", None)
    if world is not None and hasattr(world, "reset"):
        return lambda: world.reset()
    return None


def goal_covered(agent: MepAgent, goal: list[Effect]) -> bool:
    """Whether every goal effect has a producing action whose learned condition is known."""
    conds = agent.preconditions
    return all(any(conds.condition(a).form != "unknown" for a in agent.producers.get(e, ())) for e in goal)


def train(agent: MepAgent, port: WorldPort, steps: int | None = None,
          progress: Callable[[int, int], None] | None = None, cancel: Cancel = None,
          until_learned: bool | None = None) -> dict[str, Any]:
    """Explore for ``steps`` primitive steps (default ``config.train_steps``); see :meth:`MepAgent.train`."""
    cfg = agent.config
    steps = cfg.train_steps if steps is None else steps
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 0:
        raise ConfigError(f"train: steps must be a non-negative integer, got {steps!r}")
    ep_len = cfg.train_episode_length or agent.interface.episode_length or steps
    reset = reset_fn(port)
    feats = agent.interface.features
    goal = [(feats.index(f), int(v)) for f, v in agent.interface.goal if f in feats and v in (0, 1)]
    until_learned = cfg.until_learned if until_learned is None else bool(until_learned)
    watch = LearnedWatch(cfg.stable_steps) if until_learned and cfg.conditions else None
    stop = "budget"
    t0 = time.perf_counter()
    ctx = Ctx(port, port.observe(), 0, cancel, False)
    top: list[Step] = []
    ep_start = 0
    episodes = 1
    idle = 0
    last_report = 0
    while ctx.steps < steps and not ctx.cancelled:
        if watch is not None and watch.due(ctx.steps):
            keys = [agent.condition_key(a) for a in range(agent.n_actions)]
            if watch.learned(ctx.steps, keys, goal_covered(agent, goal)):
                stop = "learned"
                break
        if reset is not None and ctx.steps - ep_start >= ep_len:
            ctx.state = reset()
            top.clear()
            ep_start = ctx.steps
            episodes += 1
        ctx.limit = min(steps, ep_start + ep_len) if reset is not None else steps
        before = ctx.state
        target = None
        conds = agent.preconditions if cfg.conditions else None
        a = None
        if idle < 8 and agent.rng.random() >= cfg.p_random:
            cands = targets(agent, ctx.state)
            if cands:
                target = cands[agent.rng.randrange(len(cands))]
        elif idle < 8 and cfg.frontier > 0 and conds is not None and agent.rng.random() < cfg.frontier:
            a, target = exploration.frontier(agent.rng, ctx.state, agent.known, conds, agent.producers)
            sk = agent.skills.get(target) if target is not None else None
            if sk is None or not sk.arms:
                target = None
        if target is None:
            if ctx.stopped():
                break
            if a is None and cfg.explore_primitives:
                a = exploration.choose_primitive(agent.rng, ctx.state, agent.known, conds)
            if a is None:
                a = agent.rng.randrange(agent.n_actions)
            agent.act(ctx, a)
            idle = 0
            if ctx.state == before and cfg.skip_noops:
                continue
            extend(agent, top, Step(a, before, ctx.state, None), None, True)
        else:
            n0 = ctx.steps
            _, inner = agent.run_skill(target, ctx, 0, [])
            if ctx.steps == n0:
                idle += 1
                continue
            idle = 0
            if ctx.state == before and cfg.skip_noops:
                continue
            extend(agent, top, Step(skill_element(target), before, ctx.state, inner), None, True)
        if progress is not None and ctx.steps - last_report >= 100:
            last_report = ctx.steps
            progress(ctx.steps, steps)
    if progress is not None:
        progress(ctx.steps, steps)
    return {"steps": ctx.steps, "arms": sum(len(s.arms) for s in agent.skills.values()),
            "skills": len(agent.skills), "seconds": time.perf_counter() - t0, "cancelled": ctx.cancelled,
            "episodes": episodes, "stop": "cancelled" if ctx.cancelled else stop}
