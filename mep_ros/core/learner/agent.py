"""The MEP agent: the public facade over skills, arms, learned preconditions and execution.

:class:`MepAgent` executes skills hierarchically against a :class:`~mep_ros.core.port.WorldPort`
(in process or behind ROS services). The mechanisms live in their own modules and take what they
use by name, never the agent: remembered states in :mod:`.memory`, trace mining and arm
bookkeeping in :mod:`.arms`, the arm decision in :mod:`.selection` (one decision for execute and
propose), execution in :mod:`.execution`, learned preconditions in :mod:`.preconditions`, repair
in :mod:`.repair`, the training loop in :mod:`.training`, goal pursuit in :mod:`.evaluation`, the
library format in :mod:`.library`. The agent builds them over one shared state (its skills,
generator, memory and conditions) and wires them together. See ``docs/learner.md``.
"""

from __future__ import annotations

import random
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from ..errors import ConfigError, UnknownNameError
from ..model_plan import ActionModel
from ..naming import skill_name
from ..port import WorldInterface, WorldPort
from . import evaluation as _evaluation
from . import library as _library
from . import library_read as _library_read
from . import summary as _summary
from . import training as _training
from .arms import ArmBook
from .callbacks import Callbacks
from .config import MepConfig
from .context import Cancel, LearnerParts, StepCallback
from .execution import SkillRunner
from .memory import StateMemory
from .preconditions import Preconditions
from .repair import Repairer
from .results import ExecutionResult, Proposal, PursuitResult, TrainReport
from .selection import Selector
from .skills import Arm, ArmStats, Effect, Skill, Step, element_effect, holds, is_skill

Listener = Callable[[dict], None]


class MepAgent:
    """A Markov Encapsulation Process learner over one world interface.

    Args:
        interface: names and known effects of the world (never its conditions or noise).
        config: learner settings (default :class:`MepConfig`, i.e. ``mep_plus``).
        seed: seed of the agent's own random generator (selection ties, refinement,
            exploration, reservoirs). Equal seeds and equal observations give equal choices.

    Not thread-safe; callers serialise access.
    """

    def __init__(
        self, interface: WorldInterface, config: MepConfig | None = None, seed: int = 0
    ) -> None:
        if not isinstance(interface, WorldInterface):
            raise ConfigError(
                f"MepAgent: interface must be a WorldInterface, got {type(interface).__name__}"
            )
        self.interface = interface
        self.config = config if config is not None else MepConfig()
        if not isinstance(self.config, MepConfig):
            raise ConfigError(
                f"MepAgent: config must be a MepConfig, got {type(self.config).__name__}"
            )
        self.seed = int(seed)
        # one generator, shared by every mechanism: reseeded in place
        self._rng = random.Random(self.seed)
        self.n_features = interface.n_features
        self.n_actions = interface.n_actions
        self.skills: dict[Effect, Skill] = {}
        self._by_name: dict[str, Effect] = {}
        for f, fname in enumerate(interface.features):
            for v in (0, 1):
                self._by_name.setdefault(skill_name(fname, v), (f, v))
        #: recent states, noisy features and known effects as bits
        self.memory = StateMemory(interface.effects, self.n_features, self.config.state_memory)
        self._listeners: list[Listener] = []
        self._obs_trace: list[Step] = []  # windows over transitions reported through observe()
        producers: dict[Effect, list[int]] = {}
        for a, effs in enumerate(interface.effects):
            for eff in effs:
                producers.setdefault(tuple(eff), []).append(a)
                sk = self.skill(tuple(eff))
                if (a,) not in sk.arms:
                    sk.arms[(a,)] = ArmStats((a,), initial=True)
                    sk.version += 1
        self.preconditions = Preconditions(
            interface.effects,
            self.n_features,
            self.config.condition_noise,
            consumed_prior=self.config.consumed_prior,
            monotone=self.config.skip_covered,
            reachable_ties=self.config.reachable_ties,
        )
        #: per unit effect, the actions whose known effect sets it
        self.producers = producers
        self.repairer = Repairer(
            self.preconditions, producers, interface.effects, self.config.max_depth
        )
        #: the arm decision (execute and propose)
        self.selector = Selector(
            self.config,
            self._rng,
            self.memory,
            self.preconditions,
            self.repairer,
            self.skills,
            self.arm_names,
        )
        #: trace mining and each skill's arms
        self.arms = ArmBook(
            self.config,
            self._rng,
            self.memory,
            self.preconditions,
            self.selector,
            self.skills,
            self.skill,
            interface.effects,
            self.emit,
        )
        #: hierarchical execution, every primitive step learned from
        self.runner = SkillRunner(
            self.config,
            interface,
            self.memory,
            self.preconditions,
            self.selector,
            self.arms,
            self.skills,
            (self.element_name, self.arm_names),
            self.emit,
            self._listeners,
        )
        #: what training and goal pursuit use, by name
        self.parts = LearnerParts(
            self.config,
            interface,
            self._rng,
            self.skills,
            self.skill,
            self.preconditions,
            producers,
            self.memory.known,
            self.arms,
            self.runner.act,
            self.runner.run_skill,
            self.action_model,
        )

    # ------------------------------------------------------------------ names
    def skill_names(self) -> list[str]:
        """Names of the current skills (e.g. ``necklace_to_1``), in creation order."""
        return [sk.name for sk in self.skills.values()]

    def skill_for(self, feature: str, value: int) -> str:
        """The name of the skill of ``feature := value`` (whether or not it exists yet)."""
        if feature not in self.interface.features:
            raise UnknownNameError(f"world {self.interface.name!r} has no feature {feature!r}")
        if value not in (0, 1):
            raise ConfigError(
                f"skill_for({feature!r}, {value!r}): features are binary, expected 0 or 1"
            )
        return skill_name(feature, int(value))

    def effect_of(self, skill: str) -> Effect:
        """The unit effect of skill ``skill`` (``UnknownNameError`` if no such skill exists)."""
        eff = self._by_name.get(skill)
        if eff is None or eff not in self.skills:
            raise UnknownNameError(
                f"unknown skill {skill!r}; skills: {', '.join(self.skill_names()) or '(none)'}"
            )
        return eff

    def element_name(self, element: int) -> str:
        """An element's name: the action name, or ``skill:<name>``."""
        if is_skill(element):
            f, v = element_effect(element)
            return "skill:" + skill_name(self.interface.features[f], v)
        return self.interface.actions[element]

    def arm_names(self, arm: Arm) -> list[str]:
        """The element names of an arm."""
        return [self.element_name(e) for e in arm]

    def skill(self, eff: Effect) -> Skill:
        """The skill of ``eff``, created (without arms) if it does not exist yet."""
        sk = self.skills.get(eff)
        if sk is None:
            sk = Skill(eff, skill_name(self.interface.features[eff[0]], eff[1]))
            self.skills[eff] = sk
        return sk

    # ------------------------------------------------------------------ events
    def add_listener(self, cb: Listener) -> None:
        """Call ``cb(event_dict)`` on arm_created/refined/retired/selected and skill_executed."""
        self._listeners.append(cb)

    def emit(self, event: str, sk: Skill, arm: Arm, **extra: Any) -> None:
        """Send one event to the listeners (nothing to do without listeners)."""
        if not self._listeners:
            return
        d = {"event": event, "skill": sk.name, "arm": self.arm_names(arm), **extra}
        for cb in self._listeners:
            cb(d)

    def reseed(self, seed: int) -> None:
        """Restart the agent's random generator from ``seed``."""
        self.seed = int(seed)
        self._rng.seed(self.seed)

    # ------------------------------------------------------------------ execution
    def execute(
        self,
        skill: str,
        port: WorldPort,
        budget: int,
        cancel: Cancel = None,
        greedy: bool = False,
        on_step: StepCallback = None,
        prefer: int | None = None,
    ) -> ExecutionResult:
        """Execute skill ``skill`` from the port's current state within ``budget`` primitive steps.

        Success means the skill's effect holds at the end and did not at the start (or already
        held: then nothing runs and the result is a success with zero steps). ``cancel()`` is
        polled between primitive steps; ``on_step(steps_done, action, arm, element, state)`` is
        called after each primitive step (``arm``: the top-level arm's element names, ``element``:
        its element now running). Never more than ``budget`` steps are taken. ``prefer``: the
        primitive a goal plan chose (:mod:`mep_ros.core.model_plan`), run when its learned condition
        holds. Raises :class:`UnknownNameError` for an unknown skill.
        """
        return self.runner.execute(
            self.effect_of(skill), skill, port, budget, cancel, greedy, on_step, prefer
        )

    def propose(self, skill: str, state: int, greedy: bool = False) -> Proposal:
        """The arm ``execute(skill, ..., greedy=greedy)`` would run first at ``state``, why, and
        every arm's score.

        The decision is :meth:`~mep_ros.core.learner.selection.Selector.select`, the same one
        execute uses, run with the agent's random generator restored afterwards, so nothing
        changes and the next execute from ``state`` runs the arm reported here.

        Returns:
            a :class:`~.results.Proposal`: the arm's element names, the reason (ucb, greedy,
            direct, repair or holds), P(success | state) of that arm and every arm's score.
        """
        eff = self.effect_of(skill)
        sk = self.skills[eff]
        state = int(state)
        table = self.selector.score_table(sk, state, greedy)
        here = holds(state, eff)
        if here:
            return Proposal(skill, state, here, table, [], "holds", 1.0)
        saved = self._rng.getstate()
        try:
            choice = self.selector.select(sk, state, greedy, [])
        finally:
            self._rng.setstate(saved)
        if choice.arm is None:
            return Proposal(skill, state, here, table, [], choice.reason, 0.0)
        names = self.arm_names(choice.arm)
        p = next((row["p"] for row in table if row["arm"] == names), None)
        if p is None:
            p = ArmStats(choice.arm).count_p
        return Proposal(skill, state, here, table, names, choice.reason, float(p))

    def observe(self, s: int, a: int, s2: int) -> None:
        """Learn from a primitive transition someone else caused (windows of that stream,
        conditions)."""
        if not isinstance(a, int) or not 0 <= a < self.n_actions:
            raise UnknownNameError(
                f"observe: no action index {a!r} in world {self.interface.name!r}"
            )
        tr = self._obs_trace
        if tr and tr[-1].after != s:
            tr.clear()
        self.runner.saw(a, int(s), int(s2))
        self.arms.extend(tr, Step(a, int(s), int(s2), None), None, True)

    def probabilities(self, sk: Skill, state: int) -> tuple[list[ArmStats], np.ndarray]:
        """Every arm of ``sk`` and its P(success | state), in one batched evaluation."""
        return self.selector.probabilities(sk, state)

    # ------------------------------------------------------------------ training and evaluation
    def train(
        self,
        port: WorldPort,
        steps: int | None = None,
        *,
        until_learned: bool | None = None,
        max_seconds: float | None = None,
        cancel: Cancel = None,
        callback: Callbacks = None,
    ) -> TrainReport:
        """Explore for ``steps`` primitive steps (default ``config.train_steps``), learning arms and
        conditions.

        At each top-level decision: with probability ``p_random`` a uniformly random primitive
        action, else the skill of a uniformly chosen effect that does not hold. The top-level
        sequence of decisions is a trace too. The world is reset (``port.reset()``) every
        ``train_episode_length`` steps. With ``until_learned`` (default ``config.until_learned``)
        training stops early once the learned model stopped changing (:mod:`.stopping`); ``steps``
        is then the hard cap; ``max_seconds`` is a wall-time budget. ``callback``: one
        :class:`~.callbacks.TrainCallback`, a list of them or a plain ``fn(done, budget)``, called
        as training goes (progress, autosave). ``cancel()`` is polled between steps. Returns a
        :class:`~.results.TrainReport` (``stop``: why it ended: ``budget``, ``learned``, ``time``
        or ``cancelled``)."""
        return _training.train(
            port,
            self.parts,
            steps,
            until_learned=until_learned,
            max_seconds=max_seconds,
            cancel=cancel,
            callback=callback,
        )

    def pursue(
        self,
        goal: Mapping[str, int],
        port: WorldPort,
        max_steps: int,
        cancel: Cancel = None,
        greedy: bool | None = None,
    ) -> PursuitResult:
        """Reach ``goal`` (feature -> 0/1) by executing its features' skills until it holds or the
        budget is spent (a :class:`~.results.PursuitResult`: success, steps, skills called, actions
        taken, why it ended)."""
        return _evaluation.pursue(goal, port, max_steps, self.parts, cancel=cancel, greedy=greedy)

    def action_model(self, support: int | None = None) -> ActionModel | None:
        """The learned model a goal is planned over (known effects, the learned conditions of the
        actions that worked ``support`` times, default ``plan_support``); ``None`` without learned
        conditions or with ``plan_goals`` off."""
        if not (self.config.conditions and self.config.plan_goals):
            return None
        support = self.config.plan_support if support is None else support
        return _training.learned_model(self.preconditions, self.interface, support)

    # ------------------------------------------------------------------ summaries
    def conditions(self) -> list[dict[str, Any]]:
        """Per primitive action: its learned condition (form, literals as [feature, value]) and its
        support."""
        return _summary.conditions_summary(self.interface, self.preconditions)

    def snapshot(self) -> dict[str, Any]:
        """A JSON-able summary: skills, their arms with n_s/n_t/length, learned conditions,
        totals."""
        return _summary.snapshot(
            self.interface, self.skills, self.arm_names, self.conditions(), self.total_steps
        )

    @property
    def total_steps(self) -> int:
        """Primitive steps the agent took in all (a loaded library's count included)."""
        return self.runner.steps

    @total_steps.setter
    def total_steps(self, n: int) -> None:
        self.runner.steps = n

    def to_dict(self) -> dict[str, Any]:
        """The whole learned library as JSON-able data (see :mod:`mep_ros.core.learner.library`)."""
        m = self.memory
        return _library.library_to_dict(
            interface=self.interface,
            config=self.config,
            seed=self.seed,
            rng=self._rng,
            recent=m.recent,
            recent_pos=m.pos,
            total_steps=self.total_steps,
            skills=self.skills,
            conditions=self.preconditions,
            noisy=m.noisy,
            arm_names=self.arm_names,
        )

    @classmethod
    def from_dict(cls, d: Any, interface: WorldInterface) -> MepAgent:
        """Rebuild an agent from :meth:`to_dict` output, every field checked first (raises
        :class:`LibraryError` naming the field; see
        :func:`~mep_ros.core.learner.library_read.read_library`)."""
        lib = _library_read.read_library(d, interface)
        agent = cls(interface, lib.config, lib.seed)
        agent._rng.setstate(lib.rng_state)
        agent.memory.restore(lib.recent, lib.recent_pos, lib.noisy)
        agent.total_steps = lib.total_steps
        agent.skills.clear()
        for sk in lib.skills:
            agent.skills[sk.effect] = sk
        if lib.conditions is not None:
            agent.preconditions.load(lib.conditions)
        return agent
