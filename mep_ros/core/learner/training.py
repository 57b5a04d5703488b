"""The training loop: exploration by random primitives and by skills of unmet effects, inside MEP's
skill-and-arm loop.

A training decision is a random primitive (``p_random``; which one: :mod:`.exploration`) or the
skill of an unmet effect, drawn uniformly, except that after ``goal_after`` of the budget a share
``goal_share`` of these targets is the world's goal (when it names one): the last part of the
budget rehearses the task the learner will be asked to do. Before every decision, an action the
goal may need is tried where the state can teach about it (``goal_tests``,
:func:`.goal_tests.goal_test`; after ``untried_after`` of the budget, the candidate parents of a
goal action that never worked count too). A share ``goal_probes`` of the episodes first follow
optimistic plans to the goal (:mod:`.optimism`) until it holds or nothing on the way needs a test.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence

from ..errors import ConfigError
from ..model_plan import ActionModel, follows, plan, planned_condition
from ..port import WorldInterface, WorldPort
from . import exploration, goal_tests
from .callbacks import EVERY, Callbacks, TrainCallback, as_callback
from .context import Cancel, Ctx, LearnerParts
from .optimism import probe_plan
from .preconditions import Preconditions
from .results import TrainReport
from .skills import Effect, Skill, Step, skill_element
from .stopping import LearnedWatch, TimeBudget

#: most optimistic plans one episode makes (each failed test re-plans)
MAX_PLANS = 20


def targets(skills: Mapping[Effect, Skill], state: int) -> list[Effect]:
    """The effects that do not hold at ``state`` and whose skills have arms (training targets)."""
    return [e for e, sk in skills.items() if sk.arms and (state >> e[0]) & 1 != e[1]]  # e unmet


def goal_covered(
    conditions: Preconditions, producers: Mapping[Effect, Sequence[int]], goal: list[Effect]
) -> bool:
    """Whether every goal effect has a producing action that worked (its learned condition is known,
    not presumed)."""
    return all(
        any(conditions.condition(a).successes > 0 for a in producers.get(e, ())) for e in goal
    )


def goal_route(
    conditions: Preconditions,
    interface: WorldInterface,
    state: int,
    goal: list[Effect],
    support: int,
    last: Sequence[int] | None = None,
) -> list[int] | None:
    """A plan of the whole of ``goal`` from ``state`` (every part of it: not :func:`next_step`'s
    partial plan) under the learned model (conditions of actions that worked, known effects), or
    ``None``: ``last`` when the model still follows it there (no search: training asks at every
    episode's start, and a model that grew rarely breaks the plan it had), else a search."""
    model = learned_model(conditions, interface, support)
    if last is not None and follows(model, state, goal, last):
        return list(last)
    return plan(model, state, goal)


def learned_model(
    conditions: Preconditions, interface: WorldInterface, support: int
) -> ActionModel:
    """The model a goal is planned over: known effects, and the learned condition of every action
    that worked ``support`` times (the others unknown to the plan;
    :func:`mep_ros.core.model_plan.planned_condition`)."""
    conds = [conditions.condition(a) for a in range(interface.n_actions)]
    return ActionModel.of(
        interface.effects,
        [planned_condition(c.form, c.literals, c.successes, support) for c in conds],
    )


def train(
    port: WorldPort,
    parts: LearnerParts,
    steps: int | None = None,
    *,
    until_learned: bool | None = None,
    max_seconds: float | None = None,
    cancel: Cancel = None,
    callback: Callbacks = None,
) -> TrainReport:
    """Explore for ``steps`` primitive steps (default ``config.train_steps``); see
    :meth:`MepAgent.train`."""
    cfg = parts.config
    steps = cfg.train_steps if steps is None else steps
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 0:
        raise ConfigError(f"train: steps must be a non-negative integer, got {steps!r}")
    until = cfg.until_learned if until_learned is None else bool(until_learned)
    cb = as_callback(callback)
    t0 = time.perf_counter()
    run = _Run(port, parts, steps, until, TimeBudget(max_seconds), cancel)
    cb.on_start(steps)
    stop = run.loop(cb)
    cb.on_step(run.ctx.steps, steps)
    report = TrainReport(
        steps=run.ctx.steps,
        seconds=time.perf_counter() - t0,
        arms=sum(len(s.arms) for s in parts.skills.values()),
        skills=len(parts.skills),
        cancelled=run.ctx.cancelled,
        episodes=run.episodes,
        stop="cancelled" if run.ctx.cancelled else stop,
        budget=steps,
        until_learned=until,
    )
    cb.on_end(report)
    return report


class _Run:
    """One training run's state and its decisions (see the module docstring)."""

    def __init__(
        self,
        port: WorldPort,
        parts: LearnerParts,
        steps: int,
        until_learned: bool,
        clock: TimeBudget,
        cancel: Cancel,
    ) -> None:
        cfg = self.cfg = parts.config
        self.p = parts
        self.port = port
        self.steps = steps
        self.time = clock
        self.ep_len = cfg.train_episode_length or parts.interface.episode_length or steps
        feats = parts.interface.features
        self.goal = [
            (feats.index(f), int(v)) for f, v in parts.interface.goal if f in feats and v in (0, 1)
        ]
        self.watch = LearnedWatch(cfg.stable_steps) if until_learned and cfg.conditions else None
        self.conds = parts.conditions if cfg.conditions else None
        self.ctx = Ctx(port, port.observe(), 0, cancel, False)
        self.start = (
            self.ctx.state
        )  # where an episode starts: the goal must be planned from here to count as learned
        self.top: list[Step] = []
        self.ep_start = 0
        self.episodes = 1
        self.idle = 0
        #: the optimistic plan being followed (:meth:`probe`) and the state its next action expects
        self.plan: list[int] = []
        self.expect = -1
        self.plans = 0
        self.probing = False
        #: the plan of the goal last found from an episode's start (:meth:`goal_planned`)
        self.routes: dict[int, list[int]] = {}
        #: the episode before which the probes' last "no plan" holds, and the next wait
        #: (:meth:`gate`)
        self.gate_next, self.gate_wait = 0, 1
        self.start_probes()

    def loop(self, cb: TrainCallback) -> str:
        """Decide and take steps until the budget, a stop rule or a cancel ends the run; why it
        ended."""
        ctx, steps = self.ctx, self.steps
        last_report = 0
        while ctx.steps < steps and not ctx.cancelled:
            if self.learned():
                return "learned"
            if self.time.spent():
                return "time"
            self.next_episode()
            ctx.limit = min(steps, self.ep_start + self.ep_len)
            taken = self.decide_and_take()
            if taken is None:
                break
            if taken and ctx.steps - last_report >= EVERY:
                last_report = ctx.steps
                cb.on_step(ctx.steps, steps)
        return "budget"

    def learned(self) -> bool:
        """The until-learned rule, at the steps it looks (:mod:`.stopping`)."""
        watch, p, ctx = self.watch, self.p, self.ctx
        if watch is None or not watch.due(ctx.steps):
            return False
        keys = [p.conditions.key(a) for a in range(p.interface.n_actions)]
        return watch.learned(
            ctx.steps, keys, goal_covered(p.conditions, p.producers, self.goal)
        ) and (not self.cfg.plan_goals or self.goal_planned(p.conditions, self.start))

    def start_probes(self) -> None:
        """Whether this episode follows optimistic plans to the goal (:meth:`probe`): a share
        ``goal_probes`` of the episodes from whose start the learned model has no plan of the
        goal."""
        cfg = self.cfg
        self.plan = []
        self.plans = 0
        self.probing = bool(
            cfg.goal_probes > 0
            and self.conds is not None
            and self.goal
            and self.p.rng.random() < cfg.goal_probes
            and not self.gate(self.conds, self.ctx.state)
        )

    def gate(self, conditions: Preconditions, state: int) -> bool:
        """:meth:`goal_planned` for the probes, with a search that found no plan trusted for 1, 2,
        4 ... episodes: a failing search is the longest (baking: 0.2 s, the 20,000 states), and a
        stale "no plan" costs only an optimistic plan, which is ``None`` when it needs no test."""
        if state not in self.routes and self.episodes < self.gate_next:
            return False
        planned = self.goal_planned(conditions, state)
        if planned:
            self.gate_wait = 1
        else:
            self.gate_next, self.gate_wait = self.episodes + self.gate_wait, 2 * self.gate_wait
        return planned

    def goal_planned(self, conditions: Preconditions, state: int) -> bool:
        """Whether the learned model plans the whole goal from ``state`` (:func:`goal_route`; the
        plan last found from there is checked first)."""
        route = goal_route(
            conditions,
            self.p.interface,
            state,
            self.goal,
            self.cfg.plan_support,
            self.routes.get(state),
        )
        if route is None:
            self.routes.pop(state, None)
        else:
            self.routes = {state: route}  # episodes start from few states: the last one kept
        return route is not None

    def next_episode(self) -> None:
        """Reset the world once the episode's steps are spent."""
        if self.ctx.steps - self.ep_start >= self.ep_len:
            self.ctx.state = self.start = self.port.reset()
            self.top.clear()
            self.ep_start = self.ctx.steps
            self.episodes += 1
            self.start_probes()

    def decide_and_take(self) -> bool | None:
        """One decision, taken: ``True`` when it extended the top-level trace, ``False`` when it
        left no trace (a no-op or an idle skill), ``None`` when the run must stop."""
        ctx = self.ctx
        before = ctx.state
        a = self.probe()
        if a is None:
            a = self.goal_test()
        a, target = self.choose(a)
        if target is None:
            if ctx.stopped():
                return None
            return self.take_primitive(a, before)
        return self.take_skill(target, before)

    def probe(self) -> int | None:
        """The next action of an optimistic plan to the goal (:mod:`.optimism`), or ``None``.

        A share ``goal_probes`` of the episodes follow such plans from their start, re-planned when
        an outcome differs from the plan's, until the goal holds or no plan needs a test (then the
        episode goes on as the others)."""
        cfg, conds, ctx, p = self.cfg, self.conds, self.ctx, self.p
        if not self.probing or conds is None:
            return None
        if not (self.plan and ctx.state == self.expect):
            self.plans += 1
            plan = None
            if self.plans <= MAX_PLANS:
                plan = probe_plan(
                    conds, p.interface.effects, ctx.state, self.goal, cfg.plan_support
                )
            if not plan:
                self.probing = False
                self.plan = []
                return None
            self.plan = plan
        a = self.plan.pop(0)
        mask, want = p.known[a]
        self.expect = (ctx.state & ~mask) | want
        return a

    def goal_test(self) -> int | None:
        """An action the goal may need, tried where the state can teach about it (or ``None``)."""
        cfg, conds, ctx = self.cfg, self.conds, self.ctx
        if not (cfg.goal_tests and conds is not None and self.goal):
            return None
        untried = ctx.steps >= self.steps * cfg.untried_after
        return goal_tests.goal_step(
            self.p.rng,
            ctx.state,
            self.goal,
            self.p.producers,
            conds,
            cfg.goal_test_depth,
            untried,
            cfg.frontier_batch,
        )

    def choose(self, a: int | None) -> tuple[int | None, Effect | None]:
        """The decision: a skill's effect to reach (``target``) or a primitive (``a``, ``None``:
        drawn later)."""
        cfg, p, rng, state = self.cfg, self.p, self.p.rng, self.ctx.state
        if a is not None or self.idle >= 8:
            return a, None
        if rng.random() >= cfg.p_random:
            cands = targets(p.skills, state)
            if (
                cands
                and self.goal
                and cfg.goal_share > 0
                and self.ctx.steps >= self.steps * cfg.goal_after
                and rng.random() < cfg.goal_share
            ):
                cands = [e for e in self.goal if e in cands] or cands
            return None, (cands[rng.randrange(len(cands))] if cands else None)
        if cfg.frontier > 0 and self.conds is not None and rng.random() < cfg.frontier:
            a, target = exploration.frontier(rng, state, p.known, self.conds, p.producers)
            sk = p.skills.get(target) if target is not None else None
            return a, (target if sk is not None and sk.arms else None)
        return None, None

    def take_primitive(self, a: int | None, before: int) -> bool:
        p, ctx = self.p, self.ctx
        if a is None and self.cfg.explore_primitives:
            a = exploration.choose_primitive(
                p.rng, ctx.state, p.known, self.conds, self.cfg.prefer_working
            )
        if a is None:
            a = p.rng.randrange(p.interface.n_actions)
        p.act(ctx, a)
        self.idle = 0
        if ctx.state == before and self.cfg.skip_noops:
            return False
        p.arms.extend(self.top, Step(a, before, ctx.state, None), None, True)
        return True

    def take_skill(self, target: Effect, before: int) -> bool:
        ctx = self.ctx
        n0 = ctx.steps
        _, inner = self.p.run_skill(target, ctx, 0, [])
        if ctx.steps == n0:
            self.idle += 1
            return False
        self.idle = 0
        if ctx.state == before and self.cfg.skip_noops:
            return False
        self.p.arms.extend(
            self.top, Step(skill_element(target), before, ctx.state, inner), None, True
        )
        return True
