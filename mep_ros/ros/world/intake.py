"""Transitions others caused enter here: announced on ``world/transitions``, learned as the world
itself recorded them.

A topic message is only a hint ("seq N happened in session S"): what the learner learns is fetched
from the world's own record, ``world/history`` (:class:`~mep_ros.ros.world.topics.WorldTopics`), in
batches of up to 1,000 by seq. So a message forged on the topic (any session, any seq, any content)
is never learned and cannot pre-empt the real step of that seq; a message DDS dropped (a flood, a
cut link) is recovered from the history, and a gap is seen even when no message comes (the world's
seq in every act reply, a poll every :data:`POLL` s). What is gone from the history before it was
fetched is counted (:attr:`TransitionIntake.unrecovered`), never silent. Steps this server caused
itself (the port's :class:`~mep_ros.ros.world.port.OwnSteps`) are skipped without a fetch.

The rules (the size a transition of the world can have, its validity, what two copies of a seq must
agree on) have one home, :mod:`mep_ros.ros.world.admission`, which ``mep bag learn`` applies to a
recording too. Size comes first: the subscriptions take the serialized (CDR) bytes, and a message
longer than the largest valid transition of the world
(:func:`~mep_ros.ros.world.admission.max_transition_bytes`) is counted
(:attr:`TransitionIntake.oversized`, also in ``rejected``) and dropped before it is decoded; nothing
waits in a queue (the first hint a spin reads takes the others waiting with it).

Who may teach: the own world and the peers the operator lists (parameter ``peers``); rclpy's message
info carries no publisher identity, so the topic itself is trusted for nothing. Without SROS2 a node
that serves ``world/history`` in the world's place could still lie (docs/reliability.md).
"""

from __future__ import annotations

import collections
import time
from typing import Any, Callable, Sequence

from rclpy.serialization import deserialize_message

from mep_msgs_py.errors import MessageError
from mep_ros.core.errors import CommunicationError, MepError
from mep_ros.core.port import WorldInterface

from .admission import MAX_FEATURES, content, max_transition_bytes, read_step
from .port import OwnSteps

#: topic copies remembered per world until compared with the record (the rest are only hints)
MAX_PENDING = 20_000
#: seconds between two history polls of a world that announced nothing (a lost last message is
# found)
POLL = 2.0
#: seconds before a world whose history did not answer is asked again
RETRY = 5.0
#: transitions per world/history call (the service's MAX_COUNT)
BATCH = 1000

#: ``fetch(from_seq, max_count)`` -> a ``History`` response (raises CommunicationError)
Fetch = Callable[[int, int], Any]


class WorldFeed:
    """One world this server learns from: the hints its topic gives, and how far its record has been
    read."""

    def __init__(self, name: str, fetch: Fetch) -> None:
        self.name = name  # '' = the server's own world, else the peer's namespace
        self.fetch = fetch
        self.session = ""  # the world's real session (from its history, or the port's)
        self.next_seq = (
            0  # every seq below is accounted for (own, learned or unrecovered); 0 = from the oldest
        )
        self.hint = 0  # the highest seq announced on the topic for ``session``
        # seq -> ((action, before, after), arrival number) of topic copies not yet compared with the
        # record
        self.pending: dict[int, tuple[tuple[int, int, int], int]] = {}
        self.arrivals = 0  # topic copies of ``session`` read so far (orders them against a fetch)
        # messages of other sessions
        self.strangers: collections.Counter[str] = collections.Counter()
        self.retry_at = 0.0
        self.retry_key: tuple[
            int, ...
        ] = ()  # the own world's port key when its history last failed
        self.polled_at = 0.0
        self.unrecovered = 0

    @property
    def prefix(self) -> str:
        """How its topics' names begin in messages ('' for the own world, else '<namespace>/')."""
        return f"{self.name}/" if self.name else ""


class TransitionIntake:
    """Subscriptions to ``world/transitions`` (hints) and the worlds' histories (what is
    learned)."""

    def __init__(
        self,
        node: Any,
        msg_type: Any,
        log: Any,
        feeds: Sequence[tuple[str, str, Any, Fetch]],
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        """``feeds``: ``(name, topic, qos, fetch)`` per world, the own world first (name '')."""
        self.msg_type = msg_type
        self.log = log
        self.clock = clock
        self.feeds = [WorldFeed(name, fetch) for name, _t, _q, fetch in feeds]
        # the callback runs when the node's executor spins (during the port's act calls) and drains
        # what else waits; take() drains otherwise
        self.subs = [
            node.create_subscription(
                msg_type, topic, lambda data, feed=feed: self._arrived(feed, data), qos, raw=True
            )
            for feed, (_n, topic, qos, _f) in zip(self.feeds, feeds)
        ]
        self.interface: WorldInterface | None = None
        self.port: Any = None
        self.learned = 0
        self.rejected = 0
        self.oversized = 0
        self.max_bytes = max_transition_bytes(MAX_FEATURES)

    @property
    def unrecovered(self) -> int:
        """Steps of the worlds neither caused nor learned by this server: gone from their history
        before fetched."""
        return sum(f.unrecovered for f in self.feeds)

    def attach(self, interface: WorldInterface, port: Any) -> None:
        """Validate against ``interface``; the own world is ``port``'s from its current seq on (its
        own steps skipped)."""
        self.interface, self.port = interface, port
        self.max_bytes = max_transition_bytes(interface.n_features)
        own = self.feeds[0]
        own.session, own.next_seq = port.session, int(port.key[1]) + 1

    # ------------------------------------------------------------------ hints
    def take(self, limit: int) -> int:
        """Read up to ``limit`` waiting topic messages as hints (no executor needed); how many were
        read."""
        n = 0
        for feed, sub in zip(self.feeds, self.subs):
            with sub.handle:
                while n < limit:
                    # raw: the size is checked first
                    taken = sub.handle.take_message(self.msg_type, True)
                    if taken is None:
                        break
                    self._hint(feed, taken[0])
                    n += 1
        return n

    def _arrived(self, feed: WorldFeed, data: bytes) -> None:
        """A subscription callback: this message, then every other one waiting (up to
        :data:`BATCH`).

        An executor spin runs one callback; a worker's spin (one per act call) would otherwise read
        one hint per step, and a flood faster than the steps would wait in the DDS reader (1 MiB
        messages: +447 MiB kept).
        """
        self._hint(feed, data)
        self.take(BATCH)

    def _hint(self, feed: WorldFeed, data: bytes) -> None:
        if self.interface is None:
            return  # not attached yet: the world's record is read from the attach point on anyway
        where = f"{feed.prefix}world/transitions"
        if len(data) > self.max_bytes:
            self.oversized += 1
            self.rejected += 1
            self.log.warn(
                f"rejected a message on {where}: {len(data)} bytes, more than the {self.max_bytes} "
                f"a transition of this world can have ({self.oversized} oversized so far)"
            )
            return
        try:
            t = read_step(deserialize_message(data, self.msg_type), self.interface)
        except (MessageError, RuntimeError) as e:  # RuntimeError: not CDR of the type
            self.rejected += 1
            self.log.warn(f"rejected a message on {where}: {e}")
            return
        if t.session != feed.session:
            if len(feed.strangers) < 32 or t.session in feed.strangers:
                feed.strangers[t.session] += 1
            else:
                self.rejected += 1
            return
        if t.seq < feed.next_seq:
            return  # accounted for already (own, or fetched before its copy came)
        if feed is self.feeds[0] and (t.session, t.seq) in self.port.own:
            return  # a step of ours (its reply came first): never fetched, nothing to compare
        feed.hint = max(feed.hint, t.seq)
        feed.arrivals += 1
        if len(feed.pending) < MAX_PENDING:
            feed.pending[t.seq] = (content(t), feed.arrivals)

    # ------------------------------------------------------------------ the record
    def learn(self, agent: Any, limit: int) -> int:
        """Read the hints, then learn up to ``limit`` transitions from the worlds' records; how many
        were learned."""
        if self.interface is None:
            return 0
        self.take(limit)
        n0 = self.learned
        for i, feed in enumerate(self.feeds):
            self._sync(feed, agent, limit - (self.learned - n0), own=i == 0)
        self.port.own.trim()  # replies whose seq the intake never reached: the oldest forgotten
        return self.learned - n0

    def _sync(self, feed: WorldFeed, agent: Any, limit: int, own: bool) -> None:
        now = self.clock()
        if limit <= 0:
            return
        if now < feed.retry_at and not (own and tuple(self.port.key) != feed.retry_key):
            # its history did not answer lately (the own world: unless its acts were answered since)
            return
        keys = self.port.own if own else OwnSteps()  # a peer's steps are never ours
        # the port adopted a restarted world: read it from its start
        if own and self.port.session != feed.session:
            self._restart(feed, self.port.session, 1)
        latest = max(feed.hint, int(self.port.key[1]) if own else 0)
        ask = bool(feed.strangers) or not feed.session or now - feed.polled_at >= POLL
        while limit > 0:
            self._skip_own(feed, latest, keys)
            if not ask and not 0 < feed.next_seq <= latest:
                return
            count = self._batch(feed, latest, keys)
            # copies read up to here were published before the world answers this
            asked = feed.arrivals
            try:
                r = feed.fetch(feed.next_seq, min(count, limit))
            except CommunicationError as e:
                feed.retry_at = now + RETRY
                feed.retry_key = tuple(self.port.key) if own else ()
                self.log.warn(
                    f"{feed.name or 'own world'}: world/history did not answer ({e}); transitions "
                    f"of others wait (asked again in {RETRY:.0f} s)"
                )
                return
            feed.polled_at, ask = now, False
            if r.session != feed.session:
                # the world restarted and the port has not seen it yet: wait for the port to adopt
                # it
                if own:
                    return
                self._restart(feed, r.session, int(r.first_seq))
            self._settle_strangers(feed)
            self._gone(feed, int(r.first_seq), keys)
            for msg in r.transitions:
                limit -= self._learn_one(feed, agent, msg, keys)
            self._forged(feed, int(r.last_seq), asked)
            latest = int(r.last_seq)
            if not r.transitions:
                return

    @staticmethod
    def _skip_own(feed: WorldFeed, latest: int, keys: OwnSteps) -> None:
        """Pass the steps of our own from ``next_seq`` on (they need no fetch)."""
        while 0 < feed.next_seq <= latest and keys.claim((feed.session, feed.next_seq)):
            feed.pending.pop(feed.next_seq, None)
            feed.next_seq += 1

    @staticmethod
    def _batch(feed: WorldFeed, latest: int, keys: OwnSteps) -> int:
        """How many seqs to fetch from ``next_seq``: up to the next step of our own."""
        if not 0 < feed.next_seq <= latest:
            return BATCH
        span = min(BATCH, latest - feed.next_seq + 1)
        return next((k for k in range(span) if (feed.session, feed.next_seq + k) in keys), span)

    @staticmethod
    def _gone(feed: WorldFeed, first_seq: int, keys: OwnSteps) -> None:
        """Seqs dropped by DDS and gone from the history (it starts at ``first_seq``): counted, not
        silent."""
        if first_seq <= feed.next_seq:
            return
        for s in range(feed.next_seq, first_seq):
            if not keys.claim((feed.session, s)):
                feed.unrecovered += 1
            feed.pending.pop(s, None)
        feed.next_seq = first_seq

    def _forged(self, feed: WorldFeed, last_seq: int, asked: int) -> None:
        """Copies announced before the fetch of a seq past the world's ``last_seq``: never made by
        the world, forged (a copy read while the fetch was under way may be of a step made after
        the world answered: ``asked``, the arrivals before it)."""
        if feed.hint <= last_seq:
            return
        ahead = [s for s, (_, n) in feed.pending.items() if s > last_seq and n <= asked]
        self.rejected += len(ahead)
        for s in ahead:
            del feed.pending[s]
        feed.hint = max((s for s in feed.pending if s > last_seq), default=last_seq)

    def _learn_one(self, feed: WorldFeed, agent: Any, msg: Any, keys: OwnSteps) -> int:
        """Learn one transition of the record (unless ours); 1 if learned."""
        assert self.interface is not None
        try:
            t = read_step(msg, self.interface)
        except MessageError as e:
            self.rejected += 1
            self.log.warn(f"rejected a transition of {feed.prefix}world/history: {e}")
            feed.next_seq = max(feed.next_seq, int(msg.seq) + 1)
            return 0
        if t.seq < feed.next_seq:
            return 0
        feed.next_seq = t.seq + 1
        copy = feed.pending.pop(t.seq, None)
        if keys.claim((t.session, t.seq)):
            return 0
        if copy is not None and copy[0] != content(t):
            self.rejected += 1  # a topic message claimed this seq with other content: forged
        try:
            agent.observe(t.before, t.action, t.after)
        except MepError as e:
            self.rejected += 1
            self.log.warn(f"rejected transition seq {t.seq}: {e}")
            return 0
        self.learned += 1
        return 1

    def _restart(self, feed: WorldFeed, session: str, first: int) -> None:
        """A world's (new) session: read its record from ``first`` (0 = its oldest)."""
        feed.session, feed.next_seq, feed.hint = session, first, 0
        feed.pending.clear()

    def _settle_strangers(self, feed: WorldFeed) -> None:
        """Messages naming a session other than the world's real one are forged (or of a world that
        is gone)."""
        for session, n in feed.strangers.items():
            if session != feed.session:
                self.rejected += n
        feed.strangers.clear()
