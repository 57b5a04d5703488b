"""Trace mining and arm bookkeeping: arms cut from trace windows, added, evicted, updated and
retired.

:class:`ArmBook` takes what it reads and writes by name (config, generator, memory, conditions,
selector, skills, the skill factory, known effects, the event sink), never the agent.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable, Sequence

from .config import MepConfig
from .memory import StateMemory
from .preconditions import Preconditions
from .selection import Selector
from .skills import (
    Arm,
    ArmStats,
    Effect,
    Skill,
    Step,
    element_effect,
    holds,
    skill_element,
)


def bits(x: int) -> list[int]:
    """The indices of the set bits of ``x``, lowest first."""
    out = []
    while x:
        low = x & -x
        out.append(low.bit_length() - 1)
        x ^= low
    return out


#: ``emit(event, skill, arm, **extra)``: one learning event to the learner's listeners
Emit = Callable[..., None]


class ArmBook:
    """Creates arms from trace windows and keeps each skill's arms: adds, evicts, records, retires.

    Args:
        config: the learner settings.
        rng: the learner's random generator (dataset reservoirs).
        memory: the learner's state memory (known effects, noisy features).
        conditions: the learned preconditions (whether a repaired arm's condition still stands).
        selector: scores arms (eviction) and their marginal success (retirement).
        skills: the learner's skills by effect (their arms are changed here).
        skill: the skill of an effect, created without arms if it does not exist yet.
        effects: per action, its known unit effects.
        emit: the event sink (arm_created, arm_retired).
    """

    def __init__(
        self,
        config: MepConfig,
        rng: random.Random,
        memory: StateMemory,
        conditions: Preconditions,
        selector: Selector,
        skills: dict[Effect, Skill],
        skill: Callable[[Effect], Skill],
        effects: Sequence[Sequence[tuple[int, int]]],
        emit: Emit,
    ) -> None:
        self.config = config
        self.rng = rng
        self.memory = memory
        self.conditions = conditions
        self.selector = selector
        self.skills = skills
        self.skill = skill
        self.effects = effects
        self.emit = emit

    def add_arm(self, sk: Skill, arm: Arm, state: int, success: bool | None, initial: bool) -> bool:
        """Add a new arm (evicting the lowest-UCB arm when full); record ``success`` if given."""
        cfg = self.config
        if len(sk.arms) >= cfg.max_arms:
            order, _, score = self.selector.scores(sk, state, cfg.gamma)
            worst, worst_s = None, math.inf
            for st, s in zip(order, score):
                if cfg.keep_initial_arms and st.initial:
                    continue
                if s < worst_s:
                    worst, worst_s = st, s
            if worst is None:
                return False
            del sk.arms[worst.arm]
            sk.retire(worst.arm, cfg.max_retired)
            self.emit("arm_retired", sk, worst.arm, reason="evicted")
        sk.retired.pop(arm, None)  # a re-admitted (condition-built) arm
        st = ArmStats(arm, initial=initial)
        if success is not None:
            st.record(state, success, cfg.dataset_cap, self.rng)
        sk.arms[arm] = st
        sk.version += 1
        return True

    def update(self, sk: Skill, arm: Arm, state: int, success: bool, steps: int = 0) -> None:
        """Record an execution of ``arm`` for ``sk``; retire the arm if it is hopeless.

        An arm built from a learned condition is not retired while that condition still stands
        (``protect_repairs``): its failures are then the prerequisites' failures, not the arm's.
        """
        st = sk.arms.get(arm)
        sk.attempts += 1
        sk.successes += int(success)
        if st is None:
            return
        cfg = self.config
        st.record(state, success, cfg.dataset_cap, self.rng)
        st.n_exec += 1
        st.cost += steps
        if success or st.n_t < cfg.min_tries or (cfg.keep_initial_arms and st.initial):
            return
        if (
            cfg.protect_repairs
            and st.built is not None
            and self.conditions.key(st.built[0]) == st.built
        ):
            return
        if self.selector.marginal(sk, st) < cfg.delta:
            del sk.arms[arm]
            sk.retire(arm, cfg.max_retired)
            sk.version += 1
            self.emit("arm_retired", sk, arm, reason="delta")

    def element_ok(self, step: Step) -> bool:
        """Whether a trace element did what it is for (primitive: a known effect happened; skill:
        its effect)."""
        el = step.element
        if el >= 0:
            return bool(self.memory.explained(el, step.before, step.after))
        eff = element_effect(el)
        return holds(step.after, eff) and not holds(step.before, eff)

    def extend(
        self, trace: list[Step], step: Step, exclude: tuple[Effect, Arm] | None, cap: bool
    ) -> None:
        """Append ``step`` to ``trace`` and create arms from the windows ending at it."""
        cfg = self.config
        if cfg.clean_traces and not self.element_ok(step):
            trace.clear()
            return
        trace.append(step)
        if cap and len(trace) > cfg.max_arm_length:
            del trace[0]
        self.learn_last(trace, exclude)

    def learn_last(self, trace: list[Step], exclude: tuple[Effect, Arm] | None) -> None:
        """Create arms from every window of ``trace`` that ends at its last entry.

        For window ``[i, j]`` (``j`` the last entry, at most ``max_arm_length`` elements), each unit
        effect that holds after ``j`` and held before none of the elements ``i..j`` (so it first
        appeared with ``j``) makes the window a candidate arm of that effect's skill; with
        ``trim_tail`` off, any effect observed over the window that did not hold before ``i`` does.
        Candidates referring to their own skill are dropped; duplicates add the observation to the
        existing arm; ``exclude`` (the executed arm itself) is not re-counted.
        """
        cfg = self.config
        last = trace[-1]
        after = last.after
        live: list[Effect] = []
        if cfg.trim_tail:
            changed = last.before ^ after
            if cfg.clean_traces:
                changed &= ~self.memory.noisy
            if cfg.intended_only:
                changed &= self.memory.known_mask(last.element) if last.element >= 0 else 0
            if not changed:
                return
            live = [(f, (after >> f) & 1) for f in bits(changed)]
        n = len(trace)
        lo = max(0, n - cfg.max_arm_length)
        elems: list[int] = []
        for i in range(n - 1, lo - 1, -1):
            stp = trace[i]
            elems.insert(0, stp.element)
            before = stp.before
            if cfg.trim_tail:
                live = [e for e in live if (before >> e[0]) & 1 != e[1]]
                if not live:
                    return
                effs = live
            else:
                effs = [(f, (after >> f) & 1) for f in bits(before ^ after)]
            arm = tuple(elems)
            for eff in effs:
                if skill_element(eff) in arm:
                    continue
                if exclude is not None and exclude[0] == eff and exclude[1] == arm:
                    continue
                self.observe_arm(eff, arm, before)

    def observe_arm(self, eff: Effect, arm: Arm, state: int) -> None:
        """A window showed ``arm`` reaching ``eff`` from ``state``: count it, or add the arm."""
        sk = self.skills.get(eff)
        if sk is None:
            if not self.config.observed_skills:
                return
            sk = self.skill(eff)
        st = sk.arms.get(arm)
        count = self.config.count_windows
        if st is not None:
            if count:
                st.record(state, True, self.config.dataset_cap, self.rng)
            return
        if arm in sk.retired:
            return
        if self.add_arm(sk, arm, state, True if count else None, initial=False):
            self.emit("arm_created", sk, arm, state=state)

    def learn_primitive(self, a: int, before: int, after: int, own: Effect | None) -> None:
        """Record primitive ``a`` run from ``before`` as a try of arm ``(a,)`` of each skill of its
        known effects.

        ``own`` is the skill whose selected arm is exactly ``(a,)``: its execution is recorded by
        :func:`update`, so it is skipped here.
        """
        cfg = self.config
        for f, v in self.effects[a]:
            eff = (f, v)
            if eff == own or holds(before, eff):
                continue
            sk = self.skills.get(eff)
            st = sk.arms.get((a,)) if sk is not None else None
            if st is not None:
                st.record(before, holds(after, eff), cfg.dataset_cap, self.rng)
