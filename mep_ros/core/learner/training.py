"""The training loop: exploration by random primitives and by skills of unmet effects, inside MEP's skill-and-arm loop.

A training decision is a random primitive (``p_random``; which one: :mod:`.exploration`) or the
skill of an unmet effect, drawn uniformly, except that after ``goal_after`` of the budget a share
``goal_share`` of these targets is the world's goal (when it names one): the last part of the
budget rehearses the task the learner will be asked to do. Before every decision, an action the
goal may need is tried where the state can teach about it (``goal_tests``, :func:`.exploration.goal_test`;
after ``untried_after`` of the budget, the candidate parents of a goal action that never worked count too).
"""

from __future__ import annotations

import random
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from ..errors import ConfigError
from ..model_plan import ActionModel, next_step, planned_condition
from ..port import WorldInterface, WorldPort
from . import exploration
from .arms import ArmBook
from .config import MepConfig
from .context import Act, Cancel, Ctx, RunSkill
from .preconditions import Preconditions
from .skills import Effect, Skill, Step, holds, skill_element
from .stopping import LearnedWatch


def targets(skills: Mapping[Effect, Skill], state: int) -> list[Effect]:
    """The effects that do not hold at ``state`` and whose skills have arms (training targets)."""
    return [e for e, sk in skills.items() if sk.arms and not holds(state, e)]


def reset_fn(port: WorldPort) -> Callable[[], int] | None:
    """The port's ``reset() -> state``, or its in-process world's, or ``None``."""
    fn = getattr(port, "reset", None)
    if callable(fn):
        return fn
    world = getattr(port, "world", None)
    if world is not None and hasattr(world, "reset"):
        return lambda: world.reset()
    return None


def goal_covered(conditions: Preconditions, producers: Mapping[Effect, Sequence[int]], goal: list[Effect]) -> bool:
    """Whether every goal effect has a producing action that worked (its learned condition is known, not presumed)."""
    return all(any(conditions.condition(a).successes > 0 for a in producers.get(e, ())) for e in goal)


def goal_planned(conditions: Preconditions, interface: WorldInterface, state: int, goal: list[Effect],
                 support: int) -> bool:
    """Whether the learned model (conditions of actions that worked, known effects) plans ``goal`` from ``state``."""
    if all((state >> f) & 1 == v for f, v in goal):
        return True
    return next_step(learned_model(conditions, interface, support), state, goal) is not None


def learned_model(conditions: Preconditions, interface: WorldInterface, support: int) -> ActionModel:
    """The model a goal is planned over: known effects, and the learned condition of every action that worked
    ``support`` times (the others unknown to the plan; :func:`mep_ros.core.model_plan.planned_condition`)."""
    conds = [conditions.condition(a) for a in range(interface.n_actions)]
    return ActionModel.of(interface.effects, [planned_condition(c.form, c.literals, c.successes, support)
                                              for c in conds])


def train(port: WorldPort, steps: int | None, progress: Callable[[int, int], None] | None, cancel: Cancel,
          until_learned: bool | None, *, config: MepConfig, interface: WorldInterface, rng: random.Random,
          skills: dict[Effect, Skill], conditions: Preconditions, producers: Mapping[Effect, Sequence[int]],
          known: Sequence[tuple[int, int]], arms: ArmBook, act: Act, run_skill: RunSkill) -> dict[str, Any]:
    """Explore for ``steps`` primitive steps (default ``config.train_steps``); see :meth:`MepAgent.train`.

    Args (after the call's own): the learner's settings, world interface, random generator, skills,
    learned conditions, producers (effect -> actions setting it), known effects as bit masks
    (:attr:`StateMemory.known`), arm book (the top-level trace's windows), and how to take a
    primitive (``act``) and execute a skill (``run_skill``).
    """
    cfg = config
    steps = cfg.train_steps if steps is None else steps
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 0:
        raise ConfigError(f"train: steps must be a non-negative integer, got {steps!r}")
    ep_len = cfg.train_episode_length or interface.episode_length or steps
    reset = reset_fn(port)
    feats = interface.features
    goal = [(feats.index(f), int(v)) for f, v in interface.goal if f in feats and v in (0, 1)]
    until_learned = cfg.until_learned if until_learned is None else bool(until_learned)
    watch = LearnedWatch(cfg.stable_steps) if until_learned and cfg.conditions else None
    stop = "budget"
    t0 = time.perf_counter()
    ctx = Ctx(port, port.observe(), 0, cancel, False)
    start = ctx.state  # where an episode starts: the goal must be planned from here to count as learned
    top: list[Step] = []
    ep_start = 0
    episodes = 1
    idle = 0
    last_report = 0
    chain_memo: tuple | None = None  # (key, goal chain): reused while the state and the conditions stand
    while ctx.steps < steps and not ctx.cancelled:
        if watch is not None and watch.due(ctx.steps):
            keys = [conditions.key(a) for a in range(interface.n_actions)]
            if watch.learned(ctx.steps, keys, goal_covered(conditions, producers, goal)) and \
                    (not cfg.plan_goals or goal_planned(conditions, interface, start, goal, cfg.plan_support)):
                stop = "learned"
                break
        if reset is not None and ctx.steps - ep_start >= ep_len:
            ctx.state = start = reset()
            top.clear()
            ep_start = ctx.steps
            episodes += 1
        ctx.limit = min(steps, ep_start + ep_len) if reset is not None else steps
        before = ctx.state
        target = None
        conds = conditions if cfg.conditions else None
        a = None
        if cfg.goal_tests and conds is not None and goal:  # taken below as a random primitive step
            untried = ctx.steps >= steps * cfg.untried_after
            key = (ctx.state, untried, conds.epoch)  # the chain reads the state and fresh conditions only
            if chain_memo is None or chain_memo[0] != key:
                chain_memo = (key, exploration.goal_chain(ctx.state, goal, producers, conds, cfg.goal_test_depth,
                                                          untried_parents=untried))
            chain = chain_memo[1]
            a = exploration.goal_test(rng, ctx.state, chain, conds, cfg.frontier_batch)
        if a is None and idle < 8 and rng.random() >= cfg.p_random:
            cands = targets(skills, ctx.state)
            if cands and goal and cfg.goal_share > 0 and ctx.steps >= steps * cfg.goal_after and rng.random() < cfg.goal_share:
                cands = [e for e in goal if e in cands] or cands
            if cands:
                target = cands[rng.randrange(len(cands))]
        elif a is None and idle < 8 and cfg.frontier > 0 and conds is not None and rng.random() < cfg.frontier:
            a, target = exploration.frontier(rng, ctx.state, known, conds, producers)
            sk = skills.get(target) if target is not None else None
            if sk is None or not sk.arms:
                target = None
        if target is None:
            if ctx.stopped():
                break
            if a is None and cfg.explore_primitives:
                a = exploration.choose_primitive(rng, ctx.state, known, conds, cfg.prefer_working)
            if a is None:
                a = rng.randrange(interface.n_actions)
            act(ctx, a)
            idle = 0
            if ctx.state == before and cfg.skip_noops:
                continue
            arms.extend(top, Step(a, before, ctx.state, None), None, True)
        else:
            n0 = ctx.steps
            _, inner = run_skill(target, ctx, 0, [])
            if ctx.steps == n0:
                idle += 1
                continue
            idle = 0
            if ctx.state == before and cfg.skip_noops:
                continue
            arms.extend(top, Step(skill_element(target), before, ctx.state, inner), None, True)
        if progress is not None and ctx.steps - last_report >= 100:
            last_report = ctx.steps
            progress(ctx.steps, steps)
    if progress is not None:
        progress(ctx.steps, steps)
    return {"steps": ctx.steps, "arms": sum(len(s.arms) for s in skills.values()),
            "skills": len(skills), "seconds": time.perf_counter() - t0, "cancelled": ctx.cancelled,
            "episodes": episodes, "stop": "cancelled" if ctx.cancelled else stop}
