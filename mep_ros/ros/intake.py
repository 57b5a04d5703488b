"""Transitions from others enter here: taken from the subscriptions, validated, de-duplicated, learned.

The one validation point for ``world/transitions`` (of this world and of peers): every message is
checked against the world's signature (:func:`~mep_ros.ros.convert.read_transition`: action index
and name, world name, state lengths, text lengths) before it reaches the learner; rejected
messages are counted (:attr:`TransitionIntake.rejected`, shown by ``skill_server/list``) and
logged at a bounded rate. Duplicates are told apart by ``(session, seq)`` in a bounded window of
recently seen seqs per session, with a bounded number of sessions: a stranger's message cannot
grow memory without bound, nor push a high-water mark forward and so silence later real
transitions.

Size comes first: the subscriptions take the serialized (CDR) bytes, and a message longer than
the largest valid transition of the world (:func:`max_transition_bytes`) is counted
(:attr:`TransitionIntake.oversized`, also in ``rejected``) and dropped before it is decoded or
queued; the queue is bounded in bytes (:data:`MAX_QUEUE_BYTES`) as well as in count, and what
does not fit is counted in :attr:`TransitionIntake.dropped`.
"""

from __future__ import annotations

import collections
from typing import Any, Sequence

from rclpy.serialization import deserialize_message

from mep_msgs_py.errors import MessageError
from mep_msgs_py.values import MAX_TEXT
from mep_ros.core.errors import MepError
from mep_ros.core.port import WorldInterface

from .convert import read_transition

#: seqs remembered per session for duplicate detection
WINDOW = 20_000
#: sessions remembered (least recently seen forgotten first)
MAX_SESSIONS = 32
#: own (session, seq) keys remembered whose topic copy has not come yet
MAX_OWN = 100_000
#: most messages waiting to be learned
MAX_QUEUE = 200_000
#: most bytes (serialized) waiting to be learned
MAX_QUEUE_BYTES = 32 * 2 ** 20
#: features assumed before the world is known (the most a library may have)
MAX_FEATURES = 1 << 16


def max_transition_bytes(n_features: int) -> int:
    """The longest serialized ``Transition`` that can be valid for a world of ``n_features`` features.

    CDR: header, stamp, seq, three strings of at most MAX_TEXT characters (4 bytes each in UTF-8), the
    uint32s and two bool arrays of ``n_features``; rounded up generously (1 KiB slack).
    """
    return 1024 + 64 + 3 * (8 + 4 * MAX_TEXT) + 2 * (8 + int(n_features))


class _Window:
    """The recently seen seqs of one session (bounded)."""

    def __init__(self) -> None:
        self.order: collections.deque[int] = collections.deque()
        self.seen: set[int] = set()

    def add(self, seq: int) -> bool:
        """Whether ``seq`` is new (then it is remembered)."""
        if seq in self.seen:
            return False
        self.seen.add(seq)
        self.order.append(seq)
        if len(self.order) > WINDOW:
            self.seen.discard(self.order.popleft())
        return True


class TransitionIntake:
    """Subscriptions to ``world/transitions`` topics whose messages feed the learner after validation."""

    def __init__(self, node: Any, msg_type: Any, log: Any, topics: Sequence[tuple[str, Any]]) -> None:
        """Subscribe to every ``(topic, qos)`` of ``topics`` (a topic listed twice is subscribed once)."""
        self.msg_type = msg_type
        self.log = log
        first: dict[str, Any] = {}
        for topic, qos in topics:
            first.setdefault(topic, qos)
        self.subs = [node.create_subscription(msg_type, t, self._queue, qos, raw=True) for t, qos in first.items()]
        self.queue: collections.deque[bytes] = collections.deque()
        self.queued_bytes = 0
        self.max_bytes = max_transition_bytes(MAX_FEATURES)
        self.oversized = 0
        self.dropped = 0
        self.sessions: collections.OrderedDict[str, _Window] = collections.OrderedDict()
        self.interface: WorldInterface | None = None
        self.port: Any = None
        self.learned = 0
        self.rejected = 0
        self.duplicates = 0

    def attach(self, interface: WorldInterface, port: Any) -> None:
        """Validate against ``interface``; skip what ``port`` caused itself (its ``own`` keys)."""
        self.interface, self.port = interface, port
        self.max_bytes = max_transition_bytes(interface.n_features)

    def _queue(self, data: bytes) -> None:
        """Keep one serialized message, unless it is oversized or the queue is full (counted, logged)."""
        n = len(data)
        if n > self.max_bytes:
            self.oversized += 1
            self.rejected += 1
            self.log.warn(f"rejected a message on world/transitions: {n} bytes, more than the {self.max_bytes} a "
                          f"transition of this world can have ({self.oversized} oversized so far)")
            return
        if len(self.queue) >= MAX_QUEUE or self.queued_bytes + n > MAX_QUEUE_BYTES:
            self.dropped += 1
            self.log.warn(f"dropped a transition: the intake queue is full ({len(self.queue)} messages, "
                          f"{self.queued_bytes} bytes; {self.dropped} dropped so far)")
            return
        self.queue.append(data)
        self.queued_bytes += n

    def take(self, limit: int) -> int:
        """Move up to ``limit`` waiting messages from the subscriptions into the queue (no executor needed)."""
        n = 0
        for sub in self.subs:
            with sub.handle:
                while n < limit:
                    taken = sub.handle.take_message(self.msg_type, True)
                    if taken is None:
                        break
                    self._queue(taken[0])
                    n += 1
        return n

    def _new(self, session: str, seq: int) -> bool:
        w = self.sessions.get(session)
        if w is None:
            w = self.sessions[session] = _Window()
            while len(self.sessions) > MAX_SESSIONS:
                self.sessions.popitem(last=False)
        else:
            self.sessions.move_to_end(session)
        return w.add(seq)

    def learn(self, agent: Any, limit: int) -> int:
        """Take, validate and learn up to ``limit`` messages; how many were learned."""
        if self.interface is None:
            return 0
        self.take(limit)
        own = self.port.own if self.port is not None else set()
        n0 = self.learned
        q = self.queue
        for _ in range(min(limit, len(q))):
            data = q.popleft()
            self.queued_bytes -= len(data)
            try:
                t = read_transition(deserialize_message(data, self.msg_type), self.interface)
            except (MessageError, ValueError, TypeError, RuntimeError) as e:  # RuntimeError: not CDR of the type
                self.rejected += 1
                self.log.warn(f"rejected a message on world/transitions: {e}")
                continue
            key = (t.session, t.seq)
            if key in own:
                own.discard(key)
                self._new(t.session, t.seq)
                continue
            if not self._new(t.session, t.seq):
                self.duplicates += 1
                continue
            try:
                agent.observe(t.before, t.action, t.after)
            except MepError as e:
                self.rejected += 1
                self.log.warn(f"rejected transition seq {t.seq}: {e}")
                continue
            self.learned += 1
        if len(own) > MAX_OWN:  # replies whose topic copy never came: forget the oldest
            for key in sorted(own, key=lambda k: k[1])[: MAX_OWN // 2]:
                own.discard(key)
        return self.learned - n0
