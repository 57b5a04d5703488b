"""The learner's port to a world over ROS: act, observe and reset through the world interface's
services.

Any node serving the world interface (``world_sim``, ``robot_bridge``) is a world: ``world/act``
takes the action's name in the request, so one client serves every action.
"""

from __future__ import annotations

from typing import Any, Callable

from mep_msgs.msg import Reply
from mep_msgs.srv import Act, Describe, History, Observe, Reset
from mep_msgs_py import names
from mep_msgs_py.errors import MessageError
from mep_ros.client import ServiceCaller
from mep_ros.core.errors import CommunicationError
from mep_ros.core.learner.library import world_signature
from mep_ros.core.port import WorldInterface

from .messages import interface_of, read_state, read_transition


def describe(
    caller: ServiceCaller, timeout: float, discovery_timeout: float | None = None
) -> tuple[WorldInterface, Any]:
    """Call ``world/describe``: the world's interface and the description message (validated)."""
    res = caller.call(
        Describe, names.WORLD_DESCRIBE, timeout=timeout, discovery_timeout=discovery_timeout
    )
    if res.reply.code != Reply.OK:
        raise CommunicationError(f"world/describe: {res.reply.message}")
    try:
        return interface_of(res.description), res.description
    except MessageError as e:
        raise CommunicationError(f"world/describe sent a description that does not fit: {e}") from e


def history_fetch(caller: ServiceCaller, service: str, timeout: float) -> Callable[[int, int], Any]:
    """``fetch(from_seq, count)`` of a world's ``world/history`` (CommunicationError if it does not
    answer)."""

    def fetch(from_seq: int, count: int) -> Any:
        res = caller.call(
            History,
            service,
            History.Request(from_seq=from_seq, max_count=count),
            timeout=timeout,
            discovery_timeout=min(timeout, 0.5),
        )
        if res.reply.code != Reply.OK:
            raise CommunicationError(f"{service}: {res.reply.message}")
        return res

    return fetch


#: own steps remembered whose seq the intake has not passed yet (then the oldest half is forgotten)
MAX_OWN = 100_000


class OwnSteps:
    """The steps this server caused in its world, by ``(session, seq)``: the one record of them.

    The port adds each step the world answered (:meth:`add`); the intake claims one when its seq
    comes by (:meth:`claim`) (a step of ours, never fetched or learned twice). Holds at most
    :data:`MAX_OWN`: replies whose seq the intake never reached are forgotten, the oldest first.
    """

    def __init__(self) -> None:
        self._keys: set[tuple[str, int]] = set()

    def __contains__(self, key: tuple[str, int]) -> bool:
        return key in self._keys

    def __len__(self) -> int:
        return len(self._keys)

    def add(self, session: str, seq: int) -> None:
        self._keys.add((session, seq))

    def claim(self, key: tuple[str, int]) -> bool:
        """Whether ``key`` is a step of ours (then it is forgotten: its seq has come by)."""
        if key in self._keys:
            self._keys.discard(key)
            return True
        return False

    def clear(self) -> None:
        """Forget every step (the world restarted: a new session)."""
        self._keys.clear()

    def trim(self) -> None:
        """Forget the oldest half when more than :data:`MAX_OWN` are held."""
        if len(self._keys) > MAX_OWN:
            for key in sorted(self._keys, key=lambda k: k[1])[: MAX_OWN // 2]:
                self._keys.discard(key)


class RosWorldPort:
    """A :class:`~mep_ros.core.port.WorldPort` over the world interface's services.

    ``act`` calls ``world/act`` and returns the state after the step; ``observe`` returns the
    state of the last reply (:meth:`refresh` re-reads it with ``world/observe``: others may have
    moved the world); ``reset`` calls ``world/reset``. ``own`` (:class:`OwnSteps`) holds the
    ``(session, seq)`` of every transition this port caused, so the learner does not learn them
    twice. A step the world refuses (``REFUSED``: a safety guard, a stale feature) changed nothing
    and counts as a failed step; so does a step whose robot call failed (``WORLD_ERROR`` from
    ``robot_bridge``: the robot's service was down or did not answer; with a transition when the
    robot got the command, whose state is then taken); any other refusal raises
    :class:`~mep_ros.core.errors.CommunicationError`. A world that declares no reset
    (``world/reset`` replies ``CONFIG``) is trained without resets: :meth:`reset` returns the
    current state and ``no_reset`` says why.
    """

    def __init__(
        self,
        caller: ServiceCaller,
        interface: WorldInterface,
        state: int,
        session: str,
        act_timeout: float = 5.0,
    ) -> None:
        self.caller = caller
        self.interface = interface
        self.session = session
        self.act_timeout = act_timeout
        self.state = int(state)
        self.key = (0, 0)
        self.own = OwnSteps()
        self.steps = 0
        self.refused = 0
        self.last_refusal = ""
        self.no_reset = ""
        self._requests = [Act.Request(action=a) for a in interface.actions]

    @classmethod
    def connect(cls, caller: ServiceCaller, act_timeout: float) -> RosWorldPort:
        """A port to the world that answers ``world/describe`` now, its state read
        (CommunicationError if none)."""
        iface, desc = describe(caller, timeout=5.0, discovery_timeout=0.2)
        port = cls(caller, iface, 0, desc.session, act_timeout)
        port.refresh()
        return port

    def refresh(self) -> int:
        """Fetch the world's current state (``world/observe``)."""
        res = self.caller.call(
            Observe,
            names.WORLD_OBSERVE,
            timeout=self.act_timeout,
            discovery_timeout=self.act_timeout,
        )
        if res.reply.code != Reply.OK:
            raise CommunicationError(f"world/observe: {res.reply.message}")
        if res.state.session != self.session:
            self._adopt(res.state.session)
        self.state, self.key = self._read(res.state), (res.state.episode, res.state.seq)
        return self.state

    def _read(self, state_msg: Any) -> int:
        try:
            return read_state(state_msg, self.interface)
        except MessageError as e:
            raise CommunicationError(f"the world sent a state that does not fit: {e}") from e

    def _adopt(self, session: str) -> None:
        """The world restarted (a new session): continue with it if it is the same world, else
        refuse."""
        iface, _ = describe(self.caller, self.act_timeout, self.act_timeout)
        if world_signature(iface) != world_signature(self.interface):
            raise CommunicationError(
                f"the world restarted as a different world ({iface.name!r}, session {session}; "
                f"this library is for {self.interface.name!r}): restart the skill server"
            )
        self.session = session
        self.own.clear()
        self.key = (0, 0)

    def observe(self) -> int:
        return self.state

    def act(self, action: int) -> int:
        res = self.caller.call(
            Act,
            names.WORLD_ACT,
            self._requests[action],
            timeout=self.act_timeout,
            discovery_timeout=self.act_timeout,
        )
        executed = res.transition.seq > 0
        if res.reply.code == Reply.REFUSED or (
            res.reply.code == Reply.WORLD_ERROR and not executed
        ):
            # a safety guard, a stale feature, a robot service that is down: nothing happened, a
            # failed step
            self.refused += 1
            self.last_refusal = res.reply.message[:200]
            return self.state
        # the robot got the command but did not answer in time
        if res.reply.code == Reply.WORLD_ERROR:
            self.refused += 1
            self.last_refusal = res.reply.message[:200]
        elif res.reply.code != Reply.OK:
            raise CommunicationError(
                f"world/act {self.interface.actions[action]}: {res.reply.message[:200]}"
            )
        try:
            t = read_transition(res.transition, self.interface)
        except MessageError as e:
            raise CommunicationError(
                f"the world answered with a transition that does not fit: {e}"
            ) from e
        self.own.add(t.session, t.seq)
        self.steps += 1
        key = (t.episode, t.seq)
        if key >= self.key:
            self.state, self.key = t.after, key
        return t.after

    def reset(self) -> int:
        res = self.caller.call(Reset, names.WORLD_RESET, timeout=self.act_timeout)
        if res.reply.code == Reply.CONFIG:  # a world without a reset: go on from where it is
            self.no_reset = res.reply.message[:200]
        elif res.reply.code != Reply.OK:
            raise CommunicationError(f"world/reset: {res.reply.message}")
        self.state, self.key = self._read(res.state), (res.state.episode, res.state.seq)
        return self.state
