"""What a recording missed of a world's transitions: which seqs to fetch from the world's own
record, ``world/history``.

The recorder writes ``world/transitions`` as it comes; DDS can still drop messages (a flood deeper
than the reader, a link cut longer than the writer's history). :class:`RecordGaps` follows one
world's ``(session, seq)`` numbering as the bag holds it and says what to ask ``world/history`` for:
the seqs the topic skipped, and, every :data:`POLL` s, whether steps were made that never came at
all (a lost last message). A seq fetched from the history is written once: its topic copy, if it
comes later, is not written again. What the history no longer holds is counted
(:attr:`RecordGaps.unrecovered`), never silent. The recording starts where the topic starts, or,
``from_oldest`` (a restarted recorder), at the oldest step the world's history holds: the latched
replay a late reader gets is only as deep as that reader, so it cannot say where the last bag
ended. Pure bookkeeping: the recorder node does the calls.
"""

from __future__ import annotations

import collections
import time
from typing import Callable, Iterable

#: seconds between two looks at the world's newest seq when the topic gave no sign of a loss
POLL = 2.0
#: seconds a missing seq is given to come on the topic before it is fetched (copies in flight are
#: not fetched)
GRACE = 0.5
#: seconds before a history that did not answer is asked again
RETRY = 5.0
#: transitions per ``world/history`` call (the service's MAX_COUNT)
BATCH = 1000
#: seqs held above the first missing one before that gap is given up as unrecovered (bounds the
#: memory)
MAX_HELD = 200_000
#: sessions other than the world's remembered (forged ones beyond are just recorded)
MAX_SESSIONS = 32
#: seqs remembered per such session, and of those written from the history (their copies may still
#: come)
MAX_EARLY = 10_000


class RecordGaps:
    """One world's transitions in the bag: the seqs held, the gaps, what to fetch and what is
    lost."""

    def __init__(
        self, clock: Callable[[], float] = time.monotonic, from_oldest: bool = False
    ) -> None:
        self.clock = clock
        self.from_oldest = from_oldest  # the first session's recording starts at its oldest step
        self.session = ""  # the world's session, from its history ('' until it answered once)
        self.next_seq = 0  # every seq below is in the bag or counted lost (0: nothing yet)
        self.held: set[int] = set()  # seqs >= next_seq of the session that are in the bag
        self.early: dict[
            str, set[int]
        ] = {}  # seqs of sessions other than the known one, in case one becomes it
        # written from the history
        self.fetched: collections.OrderedDict[int, None] = collections.OrderedDict()
        self.known = 0  # the newest seq the world made, as far as known (its history is the truth)
        self.owed = 0  # seqs up to this one may be fetched once ``owed_at`` has passed
        self.owed_at = float("inf")
        self.recovered = 0  # seqs written from the history
        self.unrecovered = 0  # seqs neither on the topic nor in the history when asked
        self.asking = False  # a call is under way
        self.polled_at = float("-inf")
        self.retry_at = float("-inf")

    # ------------------------------------------------------------------ the topic
    def seen(self, session: str, seq: int) -> bool:
        """A message of the topic: True to write it, False when the bag has that step already (from
        the history).

        A topic copy is trusted for nothing but "this seq may be held": only a step written from the
        history keeps its copy out, so a forged copy never keeps the world's real step out of the
        bag.
        """
        if session != self.session or not self.session:
            held = self.early.get(session)
            if held is None and len(self.early) < MAX_SESSIONS:
                held = self.early[session] = set()
            if held is not None and len(held) < MAX_EARLY:
                held.add(seq)
            return True
        if seq in self.fetched:
            del self.fetched[seq]
            return False
        if seq < self.next_seq:
            return True  # accounted for already: a late or forged copy, recorded as it came
        # the topic skipped seqs: fetched after the grace (unless they come)
        if seq > self.known + 1:
            self._owe(seq - 1)
        self.known = max(self.known, seq)
        self.held.add(seq)
        self._compact()
        return True

    # ------------------------------------------------------------------ the history
    def request(self) -> tuple[int, int] | None:
        """``(from_seq, max_count)`` to ask ``world/history`` now, or None (nothing to ask, or a
        call is under way)."""
        now = self.clock()
        if self.asking or now < self.retry_at:
            return None
        if self.session and now >= self.owed_at and self.next_seq <= self.owed:
            count = 1
            while (
                count < BATCH
                and self.next_seq + count <= self.owed
                and self.next_seq + count not in self.held
            ):
                count += 1
            return (self.next_seq, count)
        if now - self.polled_at >= POLL:
            # one transition: the answer says the newest seq
            return (
                self.known + 1 if self.session else 0,
                1,
            )
        return None

    def sent(self) -> None:
        """The call of :meth:`request` went out."""
        self.asking = True

    def failed(self) -> None:
        """The call did not answer: ask again in :data:`RETRY` s."""
        self.asking, self.retry_at = False, self.clock() + RETRY

    def answered(
        self, session: str, first_seq: int, last_seq: int, seqs: Iterable[int]
    ) -> list[int]:
        """The history's answer (its session, oldest and newest seq, the seqs it sent): which of
        those to write."""
        self.asking, self.polled_at = False, self.clock()
        if session != self.session:
            self._adopt(session, first_seq, last_seq)
        if first_seq > self.next_seq:  # gone from the history before it was asked for
            self._give_up(first_seq)
        write = [s for s in seqs if self.next_seq <= s <= last_seq and s not in self.held]
        for s in write:
            self.held.add(s)
            self.fetched[s] = None
        while len(self.fetched) > MAX_EARLY:
            self.fetched.popitem(last=False)
        self.recovered += len(write)
        # made, never seen: fetched after the grace unless the copies come
        if last_seq > self.known:
            self._owe(last_seq)
        self.known = (
            last_seq  # the world's own word (a topic copy beyond it was forged or is in flight)
        )
        self.owed = min(self.owed, last_seq)
        self._compact()
        if len(self.held) > MAX_HELD:
            self._give_up(min(self.held))
        return write

    # ------------------------------------------------------------------ inside
    def _owe(self, upto: int) -> None:
        if upto > self.owed:
            self.owed = upto
            self.owed_at = min(self.owed_at, self.clock() + GRACE)

    def _adopt(self, session: str, first_seq: int, last_seq: int) -> None:
        """The world's (new) session: the bag's record of it so far; what an old session still
        missed is lost."""
        first = not self.session
        if self.session:
            self.unrecovered += sum(
                1 for s in range(self.next_seq, self.owed + 1) if s not in self.held
            )
        self.session = session
        # every copy of it in the bag, also one newer than this answer (published while the answer
        # was under way)
        self.held = self.early.pop(session, set())
        self.early.clear()
        self.fetched.clear()
        self.owed, self.owed_at = 0, float("inf")
        # the recording of this session started with its first copy on the topic (what it
        if self.held:
            # missed since and the history no longer holds is counted by the caller)
            self.next_seq, self.known = min(self.held), max(self.held)
            self._owe(self.known)
        # nothing of it on the topic yet: the recording starts after what the world has made so far
        else:
            self.next_seq, self.known = last_seq + 1, last_seq
        if first and self.from_oldest and first_seq:
            # a restarted recorder: from the oldest step held, whatever the topic replayed
            self.next_seq = min(self.next_seq, first_seq)
            self.known = max(self.known, last_seq)
            self._owe(self.known)
        self._compact()

    def _give_up(self, upto: int) -> None:
        """Count the seqs below ``upto`` not in the bag as unrecovered and move on."""
        self.unrecovered += sum(1 for s in range(self.next_seq, upto) if s not in self.held)
        self.held = {s for s in self.held if s >= upto}
        self.next_seq = upto
        self._compact()

    def _compact(self) -> None:
        while self.next_seq in self.held:
            self.held.discard(self.next_seq)
            self.next_seq += 1
        if self.next_seq > self.owed:  # nothing owed any more
            self.owed_at = float("inf")


class WorldRecord:
    """One world's own record, ``world/history``, copied into the bag seq by seq
    (``<world>/world/record``).

    The topic is a hint only ("seq N happened"), as for the live intake
    (:mod:`mep_ros.ros.world.intake`): what is copied is what the world's history answers, each seq
    of its session once, in order, from the oldest step it held when first asked. Offline learning
    learns this record and nothing else (:mod:`mep_ros.ros.world.admission`), so a forged copy on
    the topic, recorded on ``world/transitions`` as it came, is never learned. What the history no
    longer held when asked is counted (:attr:`missed`). Pure bookkeeping: the recorder does the
    calls.
    """

    def __init__(self, clock: Callable[[], float] = time.monotonic) -> None:
        self.clock = clock
        self.session = ""  # the world's session, from its history ('' until it answered once)
        self.next_seq = 0  # the next seq to copy (0: from the oldest the history holds)
        self.hinted = 0  # the highest seq of ``session`` announced on the topic
        self.copied = 0
        self.missed = 0
        self.asking = False
        self.polled_at = float("-inf")
        self.retry_at = float("-inf")
        self.stranger_at = float("-inf")

    def hint(self, session: str, seq: int) -> None:
        """A topic copy announced ``seq`` of ``session`` (trusted for nothing but "ask the
        history")."""
        if session == self.session:
            self.hinted = max(self.hinted, seq)
        # another session (a restart, or a forger): ask soon
        elif self.clock() - self.stranger_at >= GRACE:
            self.stranger_at, self.polled_at = self.clock(), float("-inf")

    def request(self) -> tuple[int, int] | None:
        """``(from_seq, max_count)`` to ask ``world/history`` now, or None."""
        now = self.clock()
        if self.asking or now < self.retry_at:
            return None
        if self.session and 0 < self.next_seq <= self.hinted:
            return (self.next_seq, BATCH)
        if now - self.polled_at >= POLL:
            return (self.next_seq if self.session else 0, BATCH)
        return None

    def sent(self) -> None:
        self.asking = True

    def failed(self) -> None:
        self.asking, self.retry_at = False, self.clock() + RETRY

    def answered(
        self, session: str, first_seq: int, last_seq: int, seqs: Iterable[int]
    ) -> list[int]:
        """The history's answer; the seqs to copy into the record, in order."""
        self.asking, self.polled_at = False, self.clock()
        # the world (re)started: its record from the oldest step it holds
        if session != self.session:
            if self.session:
                self.missed += max(0, self.hinted - self.next_seq + 1)
            self.session, self.next_seq, self.hinted = session, first_seq or last_seq + 1, 0
        seqs = sorted(set(seqs))
        # a hole in the answer (a history is consecutive)
        if seqs and first_seq <= self.next_seq < seqs[0]:
            first_seq = seqs[0]
        if first_seq > self.next_seq:  # gone from the history before it was asked for
            self.missed += first_seq - self.next_seq
            self.next_seq = first_seq
        out = []
        for s in seqs:
            if s == self.next_seq and s <= last_seq:
                out.append(s)
                self.next_seq = s + 1
        self.copied += len(out)
        if self.next_seq <= last_seq:  # more to copy than one answer held
            self.hinted = max(self.hinted, last_seq)
        return out
