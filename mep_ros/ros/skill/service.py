"""The skill server's behaviour without ROS: execute, propose, train through outages, save and load.

:class:`SkillService` holds the learner and what it needs, each handed once and fully built: a world
port (any :class:`~mep_ros.core.port.LivePort`: :class:`~mep_ros.ros.world.port.RosWorldPort` in the
node, an in-process port over a :mod:`mep_ros.core` world in the tests), a request slot
(:class:`~mep_ros.ros.requests.slot.RequestSlot`, shared with the node's runner), a save policy
(:class:`~mep_ros.ros.skill.autosave.AutosavePolicy`) and the collaborators of
:mod:`mep_ros.ros.skill.collaborators` (outputs, log, dynamic parameters, intake). It takes and
returns plain values (states as bitsets, dicts, :mod:`~mep_ros.ros.skill.values`); the node
(:mod:`mep_ros.nodes.skill_server`) converts messages (:mod:`mep_ros.ros.skill.messages`) and wires
endpoints to it. Every method that reads the world runs on the caller's thread and polls ``cancel``
at step boundaries.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any, Callable

from mep_ros.core.errors import BusyError, CommunicationError, MepError, UnknownNameError
from mep_ros.core.learner import (
    CallbackList,
    ExecutionResult,
    MepAgent,
    MepConfig,
    ProgressCallback,
    Proposal,
    TrainReport,
)
from mep_ros.core.port import LivePort, WorldInterface
from mep_ros.core.stacks.export import pddl_texts
from mep_ros.core.stacks.pddl import learned_model
from mep_ros.ros.requests.slot import RequestSlot

from .autosave import AutosavePolicy
from .collaborators import DynamicParams, FixedParams, Intake, Log, NoOutputs, Outputs, QuietLog
from .feedback import ExecutionSteps, FeedbackThrottle
from .library import LibraryFile
from .training import Outage, TrainingSaves, train_through_outages
from .values import (
    DEFAULT,
    EXPLORE,
    GREEDY,
    NAME_SHOWN,
    NAMES_LISTED,
    Cancel,
    Execution,
    StaticParams,
    StepFeedback,
)


class SkillService:
    """The skill server's learner and requests; see the module docstring for its inputs."""

    def __init__(
        self,
        config: MepConfig,
        static: StaticParams | None = None,
        *,
        slot: RequestSlot | None = None,
        autosave: AutosavePolicy | None = None,
        intake: Intake | None = None,
        outputs: Outputs | None = None,
        log: Log | None = None,
        params: DynamicParams | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        """Defaults: a slot of its own, never autosaved, no intake, outputs and log that go nowhere,
        ``train_steps`` the config's and a feedback after every step."""
        self.config = config
        self.static = static if static is not None else StaticParams()
        self.slot = slot if slot is not None else RequestSlot()
        self.autosave = autosave if autosave is not None else AutosavePolicy(0.0, 0, clock)
        self.intake = intake
        self.outputs = outputs if outputs is not None else NoOutputs()
        self.log = log if log is not None else QuietLog()
        self.params = params if params is not None else FixedParams(config.train_steps)
        self.clock = clock
        self.library_file = LibraryFile(
            self.static.library_path, self.static.allowed, self.autosave, self.log
        )
        self.outage = Outage(self.static.outage_timeout, clock, self.log, self.outputs)
        self.agent: MepAgent | None = None
        self.port: LivePort | None = None
        self.interface: WorldInterface | None = None
        self.event_filter = self.static.events
        self.last_library = -float("inf")
        self.library_due = False

    # -------------------------------------------------------------------- the world and the learner
    def connect(self, port: LivePort) -> bool:
        """Serve the world behind ``port``: the library at ``library_path`` when present, else a new
        learner; the intake learns others' steps of that world from now on.

        True when a library was loaded (a bad file raises
        :class:`~mep_ros.core.errors.LibraryError`).
        """
        iface = port.interface
        agent = self.library_file.at_start(iface)
        loaded = agent is not None
        if agent is None:
            agent = MepAgent(iface, self.config, seed=self.static.seed)
        if self.intake is not None:
            self.intake.attach(iface, port)
        self.port, self.interface = port, iface
        self.install(agent)
        return loaded

    def install(self, agent: MepAgent) -> None:
        """Serve ``agent`` from now on (its events published) and publish its snapshot."""
        agent.add_listener(self._on_event)
        self.agent = agent
        self.publish_library(force=True)

    def _ready(self) -> tuple[MepAgent, LivePort]:
        if self.agent is None or self.port is None:
            raise CommunicationError("no world yet: waiting for world/describe")
        return self.agent, self.port

    # ----------------------------------------------------------------------- requests, in process
    def call(self, what: str, work: Callable[[], Any]) -> Any:
        """Run ``work()`` as the request ``what``, as the node runs one (others' steps learned
        before and after).

        :class:`~mep_ros.core.errors.BusyError` naming what runs when another request runs.
        """
        busy = self.slot.enter(what)
        if busy:
            raise BusyError(busy)
        try:
            return self.slot.hold(
                work, self.before, self.after, lambda e: self.log.warning(f"after {what}: {e}")
            )
        finally:
            self.slot.leave()

    def cancel(self) -> str:
        """Ask the running request to stop at its next step boundary; what was running ('' =
        nothing)."""
        return self.slot.cancel()

    def cancelled(self) -> bool:
        """Whether the running request was asked to stop."""
        return self.slot.cancel_event.is_set()

    def before(self) -> None:
        """Before a request: learn the steps others caused meanwhile."""
        self.learn_queued(20000)

    def after(self) -> None:
        """After a request: learn others' steps, publish the snapshot, save when due."""
        self.learn_queued(20000)
        self.publish_library()
        self.maybe_autosave()

    def tick(self) -> None:
        """When idle (no request runs): learn others' steps, publish the snapshot when due,
        autosave."""
        if self.agent is None or not self.slot.lock.acquire(blocking=False):
            return
        try:
            if self.learn_queued(2000):
                self.library_due = True
            if self.library_due:
                self.publish_library()
            self.maybe_autosave()
        finally:
            self.slot.lock.release()

    def learn_queued(self, limit: int) -> int:
        """Learn up to ``limit`` steps others caused (the caller holds the slot); how many."""
        if self.agent is None or self.intake is None:
            return 0
        n = self.intake.learn(self.agent, limit)
        if n:
            self.autosave.changed(n)
        return n

    # ------------------------------------------------------------------ events, snapshots, feedback
    def _on_event(self, ev: dict[str, Any]) -> None:
        kind = str(ev.get("event", ""))
        if kind == "arm_created":
            self.autosave.changed(0)
        if self.event_filter is None or kind in self.event_filter:
            try:
                self.outputs.event(ev, self.interface.features if self.interface else ())
            except Exception as e:  # an event must never break learning
                self.log.warn(f"event not published: {e}")

    def publish_library(self, force: bool = False) -> None:
        """Publish the learner's snapshot; at most once per ``library_period`` unless forced."""
        if self.agent is None:
            return
        now = self.clock()
        if not force and now - self.last_library < self.static.library_period:
            self.library_due = True
            return
        self.library_due = False
        self.last_library = now
        self.outputs.library(self.agent.snapshot(), self.intake.learned if self.intake else 0)

    # ----------------------------------------------------------------------- skills
    def budget(self, asked: int) -> int:
        """The step budget of an execution asking for ``asked`` (0: ``execute_budget``, else the
        episode length)."""
        length = self.interface.episode_length if self.interface is not None else 0
        return int(asked) or self.static.execute_budget or length or 100

    def greedy(self, mode: int) -> bool:
        """Whether ``mode`` executes greedily (DEFAULT: the learner setting ``greedy_eval``)."""
        return mode == GREEDY or (mode == DEFAULT and self.config.greedy_eval)

    def check(self, skill: str, mode: int) -> None:
        """A bad mode: MepError; an unknown skill: UnknownNameError naming it and the skills there
        are."""
        if mode not in (DEFAULT, GREEDY, EXPLORE):
            raise MepError(f"mode: got {mode}, expected 0 (DEFAULT), 1 (GREEDY) or 2 (EXPLORE)")
        agent, _port = self._ready()
        names = agent.skill_names()
        if skill not in names:
            shown = ", ".join(names[:NAMES_LISTED]) + (", ..." if len(names) > NAMES_LISTED else "")
            raise UnknownNameError(
                f"no skill {skill[:NAME_SHOWN]!r} (skill_server/list has the {len(names)} "
                f"skills: {shown or 'none yet'})"
            )

    def execute(
        self,
        skill: str,
        budget: int = 0,
        mode: int = DEFAULT,
        on_step: Callable[[StepFeedback], None] | None = None,
        cancel: Cancel | None = None,
        action: str = "",
    ) -> Execution:
        """Execute ``skill`` from the world's current state within ``budget`` steps (0:
        :meth:`budget`); ``action``: the primitive a goal plan chose for it ('' = the skill
        chooses).

        ``on_step`` gets a :class:`StepFeedback` at most every ``feedback_period`` s, the last
        step's always. A step the world does not answer ends the execution at once with the error
        and the steps that did run (each learned once); it is not resumed as a training is: the
        caller asked for a behaviour from the state it saw, and decides what to do next (try again,
        re-plan). The failed step may still have run: its transition then comes back from the
        world's record.
        """
        agent, port = self._ready()
        self.check(skill, mode)
        prefer = self._action_index(skill, action)
        cancel = cancel or self.cancelled
        t0 = self.clock()
        start_state = port.refresh()
        budget = self.budget(budget)
        self.outputs.feedback("execute", 0, budget, skill)
        throttle = FeedbackThrottle(self.params.feedback_period(), on_step, self.clock)
        steps = ExecutionSteps(budget, port.interface.actions, throttle)
        error = None
        try:
            r = agent.execute(
                skill,
                port,
                budget,
                cancel=cancel,
                greedy=self.greedy(mode),
                on_step=steps,
                prefer=prefer,
            )
        except CommunicationError as e:
            error = e
            n = steps.done
            message = f"{skill}: step {n + 1} failed, execution stopped after {n} steps: {e}"
            self.log.warning(f"execution failed: {message}")
            r = ExecutionResult(skill, False, n, start_state, port.observe(), steps.arm, message)
        finally:
            throttle.flush()  # the last step's feedback always goes out, before the result
        self.autosave.changed(int(r.steps))
        self.outputs.feedback("execute", r.steps, budget, f"{skill}: {r.message}")
        return Execution(r, budget, self.clock() - t0, error)

    def _action_index(self, skill: str, action: str) -> int | None:
        """The index of the primitive ``action`` a goal plan chose ('' = None: the skill picks)."""
        if not action:
            return None
        iface = self.interface
        if action not in iface.actions:
            raise UnknownNameError(
                f"execute {skill[:NAME_SHOWN]!r}: world {iface.name!r} has no "
                f"action {action[:NAME_SHOWN]!r}"
            )
        return iface.actions.index(action)

    def propose(self, skill: str, mode: int = DEFAULT) -> tuple[int, Proposal]:
        """The world's current state and what ``execute(skill, mode=mode)`` would run first there
        (nothing runs)."""
        agent, port = self._ready()
        self.check(skill, mode)
        state = port.refresh()
        return state, agent.propose(skill, state, greedy=self.greedy(mode))

    def export_pddl(self, goal: str = "", durative: bool = False) -> Any:
        """The learned model as PDDL texts at the world's current state (docs/stacks.md)."""
        agent, port = self._ready()
        model = learned_model(port.interface, agent.preconditions)
        try:
            return pddl_texts(model, port.refresh(), goal[:2048], port.interface.goal, durative)
        # a goal feature, not a skill: a bad request, not an unknown skill
        except UnknownNameError as e:
            raise MepError(str(e)) from None

    # ----------------------------------------------------------------------- training
    def train(
        self,
        steps: int = 0,
        on_progress: Callable[[int, int], None] | None = None,
        cancel: Cancel | None = None,
        until_learned: bool | None = None,
    ) -> TrainReport:
        """Train ``steps`` primitive steps (0: ``train_steps``), through outages; the learner's
        :class:`TrainReport` (``stop``: why it ended) with the request's ``budget``.

        ``until_learned``: stop once learned, ``steps`` being the cap (``None``: the learner's
        config decides); ``train_seconds`` (if set) stops it with ``stop`` 'time'. The training
        loop calls the progress feedback, ``on_progress``, the snapshot and the autosave as it goes.
        """
        agent, port = self._ready()
        steps = int(steps) or int(self.params.train_steps())
        until = agent.config.until_learned if until_learned is None else bool(until_learned)
        if steps > self.static.max_train_steps:
            raise MepError(f"steps: got {steps}, expected at most {self.static.max_train_steps}")
        saves = TrainingSaves(self.autosave, self.publish_library, self.maybe_autosave)
        progress = [self._train_feedback] + ([on_progress] if on_progress is not None else [])
        callbacks = CallbackList([*map(ProgressCallback, progress), saves])
        cancel, seconds = cancel or self.cancelled, self.params.train_seconds()
        port.refresh()
        # a training selects and executes ~4 times per step
        self.event_filter = self.static.train_events
        try:
            r = train_through_outages(
                agent, port, steps, callbacks, cancel, until, self.outage, seconds
            )
        finally:
            self.event_filter = self.static.events
        saves.done(r.steps)
        return r

    def _train_feedback(self, done: int, total: int) -> None:
        self.outputs.feedback("train", done, total, "")

    # ----------------------------------------------------------------------- the library file
    def save(self, path: str = "") -> Path | None:
        """Save the library to ``path`` (or ``library_path``); the file written, None without a path
        or learner."""
        return None if self.agent is None else self.library_file.save(self.agent, path)

    def load(self, path: str = "", cancel: Cancel | None = None) -> tuple[str, int] | None:
        """Serve the library at ``path`` (or ``library_path``): the file and its skill count; None
        without a path.

        Nothing changes on an error (:class:`~mep_ros.core.errors.LibraryError`, ``PathError``).
        """
        self._ready()
        loaded = self.library_file.load(path, self.interface, cancel or self.cancelled)
        if loaded is None:
            return None
        agent, where = loaded
        self.install(agent)
        return where, len(agent.skill_names())

    def maybe_autosave(self) -> None:
        """Save to ``library_path`` when the save policy says it is due (a failure is warned, not
        retried at once)."""
        if self.agent is not None:
            self.library_file.save_if_due(self.agent)

    def final_save(self) -> Path | None:
        """On shutdown (no request runs): learn what others left queued, then save to
        ``library_path``.

        A stop can take the ROS context down first (SIGTERM during a request): learning the queue
        may then fail ("context is invalid"); what was learned is saved all the same.
        """
        try:
            self.learn_queued(10**6)
        except Exception as e:  # the library must not be lost to a shutdown race
            print(
                f"skill_server: queued transitions not learned at shutdown ({e}); saving the rest",
                file=sys.stderr,
                flush=True,
            )
        return self.save()
