"""Hierarchical skill execution: every primitive step learned from, an arm run element by element.

:class:`SkillRunner` takes what it uses by name (settings, memory, learned conditions, the arm
decision, the arm book, the skills, names and events) and is what the agent's ``execute``, the
training loop and goal pursuit call to act. It counts every primitive step it takes
(:attr:`SkillRunner.steps`, the agent's ``total_steps``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ..errors import ConfigError
from ..port import WorldInterface, WorldPort
from .arms import ArmBook
from .config import MepConfig
from .context import Cancel, Ctx, StepCallback
from .memory import StateMemory
from .preconditions import Preconditions
from .results import ExecutionResult
from .selection import Choice, Selector
from .skills import Arm, Effect, Skill, Step, element_effect, holds

#: how one element of an arm went (:meth:`SkillRunner._element`)
_OK, _SKIP, _STOP, _FAILED = range(4)


class SkillRunner:
    """Executes skills hierarchically and learns from every primitive step (see the module
    docstring). ``emit(event, skill, arm, **data)`` sends an event; ``listeners`` is the list of
    event listeners (events are built only when it is not empty)."""

    def __init__(
        self,
        config: MepConfig,
        interface: WorldInterface,
        memory: StateMemory,
        conditions: Preconditions,
        selector: Selector,
        arms: ArmBook,
        skills: dict[Effect, Skill],
        names: tuple[Callable[[int], str], Callable[[Arm], list[str]]],
        emit: Callable[..., None],
        listeners: list[Any],
    ) -> None:
        self.config, self.interface, self.memory, self.conditions = (
            config,
            interface,
            memory,
            conditions,
        )
        self.selector, self.arms, self.skills = selector, arms, skills
        self.element_name, self.arm_names = names
        self.emit, self.listeners = emit, listeners
        #: primitive steps taken in all
        self.steps = 0

    def saw(self, a: int, before: int, after: int) -> None:
        """Book-keeping of every primitive transition: recent states, noise, preconditions."""
        self.memory.saw(a, before, after)
        if self.config.conditions:
            self.conditions.observe(a, before, after)

    def act(self, ctx: Ctx, a: int, own: Effect | None = None) -> None:
        """Take primitive ``a`` through the context's port and learn from the transition."""
        before = ctx.state
        ctx.state = ctx.port.act(a)
        ctx.steps += 1
        self.steps += 1
        self.saw(a, before, ctx.state)
        if self.config.learn_primitives:
            self.arms.learn_primitive(a, before, ctx.state, own)
        if ctx.on_step is not None:
            element = ctx.top_element or self.interface.actions[a]
            ctx.on_step(ctx.steps, a, ctx.top_arm, element, ctx.state)

    def run_skill(
        self, eff: Effect, ctx: Ctx, depth: int, stack: list[Effect]
    ) -> tuple[bool, Arm | None]:
        """Execute the skill of ``eff`` from ``ctx.state``; returns (success, arm run)."""
        s0 = ctx.state
        if holds(s0, eff):
            return True, None
        sk = self.skills.get(eff)
        if sk is None:
            return False, None
        choice = self.selector.select(
            sk, s0, ctx.greedy, stack, prefer=ctx.prefer if depth == 0 else None
        )
        arm = choice.arm
        if arm is None:
            return False, None
        self._chosen(sk, choice, s0)
        if depth == 0:
            ctx.top_arm = tuple(self.arm_names(arm))
        n0 = ctx.steps
        stack.append(eff)
        self._run_arm(eff, arm, choice.reason == "repair", ctx, depth, stack)
        stack.pop()
        success = holds(ctx.state, eff)
        self.arms.update(sk, arm, s0, success, ctx.steps - n0)
        if self.listeners:
            self.emit(
                "skill_executed",
                sk,
                arm,
                success=success,
                depth=depth,
                start_state=s0,
                end_state=ctx.state,
            )
        return success, arm

    def _chosen(self, sk: Skill, choice: Choice, s0: int) -> None:
        """Book-keeping of the arm chosen at ``s0``: a new arm is added, events go out."""
        arm = choice.arm
        if choice.new and self.arms.add_arm(sk, arm, s0, None, initial=False):
            if choice.parent is not None:
                self.emit("arm_refined", sk, arm, parent=self.arm_names(choice.parent))
            else:
                self.emit("arm_refined", sk, arm, parent=self.arm_names(arm[-1:]), reason="repair")
        if choice.built is not None and arm in sk.arms:
            sk.arms[arm].built = choice.built
        if self.listeners:
            self.emit("arm_selected", sk, arm, reason=choice.reason, state=s0)

    def _run_arm(
        self, eff: Effect, arm: Arm, repaired: bool, ctx: Ctx, depth: int, stack: list[Effect]
    ) -> None:
        """Run ``arm``'s elements in order; its windows go to the arm book."""
        cfg = self.config
        trace: list[Step] = []
        exclude = (eff, arm)
        for el in arm:
            if ctx.stopped():
                break
            before = ctx.state
            if depth == 0:
                ctx.top_element = self.element_name(el)
            outcome, inner = self._element(el, eff, arm, repaired, ctx, depth, stack)
            if outcome == _SKIP:
                continue  # guard: a skipped element counts as failed and leaves no trace
            if outcome == _STOP:
                break  # a prerequisite cannot be reached: the action would fail
            if ctx.state != before or not cfg.skip_noops:
                self.arms.extend(trace, Step(el, before, ctx.state, inner), exclude, False)
            if outcome == _FAILED:
                break  # a prerequisite failed: running the action now would waste a step
            if cfg.early_stop and holds(ctx.state, eff):
                break

    def _element(
        self,
        el: int,
        eff: Effect,
        arm: Arm,
        repaired: bool,
        ctx: Ctx,
        depth: int,
        stack: list[Effect],
    ) -> tuple[int, Arm | None]:
        """Run one element: a primitive, or a sub-skill (skipped when it would recurse or is too
        deep); how it went and the sub-skill's arm."""
        if el >= 0:
            self.act(ctx, el, eff if len(arm) == 1 else None)
            return _OK, None
        sub = element_effect(el)
        if sub in stack or depth + 1 >= self.config.max_depth or sub not in self.skills:
            return (_STOP if repaired else _SKIP), None
        ok, inner = self.run_skill(sub, ctx, depth + 1, stack)
        return (_FAILED if repaired and not ok else _OK), inner

    def execute(
        self,
        eff: Effect,
        skill: str,
        port: WorldPort,
        budget: int,
        cancel: Cancel,
        greedy: bool,
        on_step: StepCallback,
        prefer: int | None,
    ) -> ExecutionResult:
        """See :meth:`MepAgent.execute`."""
        if isinstance(budget, bool) or not isinstance(budget, int) or budget < 0:
            raise ConfigError(f"execute: budget must be a non-negative integer, got {budget!r}")
        s0 = port.observe()
        ctx = Ctx(port, s0, budget, cancel, greedy, on_step)
        ctx.prefer = prefer
        if holds(s0, eff):
            return ExecutionResult(skill, True, 0, s0, s0, [], "effect already holds")
        ok, arm = self.run_skill(eff, ctx, 0, [])
        names = self.arm_names(arm) if arm else []
        if ctx.cancelled:
            return ExecutionResult(skill, False, ctx.steps, s0, ctx.state, names, "cancelled", True)
        if arm is None:
            msg = "no arm to run"
        elif ok:
            msg = "effect reached"
        elif ctx.steps >= budget:
            msg = "step budget spent"
        else:
            msg = "effect not reached"
        return ExecutionResult(skill, ok, ctx.steps, s0, ctx.state, names, msg)
