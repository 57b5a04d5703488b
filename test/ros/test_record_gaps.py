"""RecordGaps: which of a world's seqs a recording misses, what to fetch from world/history, what is
lost."""

from __future__ import annotations

from mep_ros.ros.recording import gaps as record_gaps
from mep_ros.ros.recording.gaps import RecordGaps


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


class History:
    """A world's record: seqs first..last of one session."""

    def __init__(self, session: str, first: int, last: int) -> None:
        self.session, self.first, self.last = session, first, last

    def answer(self, gaps: RecordGaps, req: tuple[int, int]) -> list[int]:
        frm, count = req
        seqs = [s for s in range(max(frm, self.first), self.last + 1)][:count] if self.last else []
        gaps.sent()
        return gaps.answered(self.session, self.first, self.last, seqs)


def drain(gaps: RecordGaps, world: History, clock: Clock) -> list[int]:
    """Ask the history until there is nothing more to ask (the grace and the poll passed)."""
    written: list[int] = []
    for _ in range(50):
        clock.t += record_gaps.POLL
        req = gaps.request()
        if req is None:
            break
        written += world.answer(gaps, req)
    return written


def test_the_seqs_the_topic_skipped_are_fetched_once_and_their_late_copies_not_written_again() -> (
    None
):
    clock = Clock()
    g = RecordGaps(clock)
    world = History("s", 1, 10)
    assert (
        world.answer(g, g.request()) == []
    )  # the first look: the session; the recording starts after seq 10
    world.last = 30
    shown = [s for s in range(11, 31) if s % 3]  # the topic lost 12, 15, ... 30
    assert all(g.seen("s", s) for s in shown)
    assert g.request() is None or g.request()[1] == 1  # within the grace only a poll, no gap fetch
    written = drain(g, world, clock)
    assert sorted(written) == [s for s in range(11, 31) if not s % 3]
    assert g.recovered == len(written) and g.unrecovered == 0
    assert g.seen("s", 12) is False  # its copy came after all: the bag has it already
    assert g.seen("s", 13) is True  # a copy of a step that came on the topic: recorded as it came


def test_a_lost_last_message_is_found_by_the_poll() -> None:
    clock = Clock()
    g = RecordGaps(clock)
    world = History("s", 1, 0)
    world.answer(g, g.request())
    world.last = 5
    for s in (1, 2, 3):
        g.seen("s", s)
    assert sorted(drain(g, world, clock)) == [4, 5]


def test_what_the_history_no_longer_holds_is_counted() -> None:
    clock = Clock()
    g = RecordGaps(clock)
    world = History("s", 1, 0)
    world.answer(g, g.request())
    g.seen("s", 1)
    g.seen("s", 2)
    g.seen("s", 50)  # 3..49 lost on the topic
    world.first, world.last = 20, 60  # and 3..19 already gone from the history
    written = drain(g, world, clock)
    assert sorted(written) == [s for s in range(20, 61) if s != 50]
    assert g.unrecovered == 17


def test_a_forged_copy_never_keeps_the_real_step_out() -> None:
    clock = Clock()
    g = RecordGaps(clock)
    world = History("s", 1, 3)
    world.answer(g, g.request())
    assert g.seen("s", 9000)  # forged, far ahead: recorded as it came
    assert g.seen("other", 4)  # another session: recorded as it came
    drain(g, world, clock)  # the history says 3 is the newest: nothing to fetch, no endless asking
    world.last = 9000
    assert g.seen("s", 9000)  # the real step of that seq, when the world makes it, is written too


def test_a_restarted_world_is_followed_and_what_its_old_session_missed_is_counted() -> None:
    clock = Clock()
    g = RecordGaps(clock)
    old = History("a", 1, 0)
    old.answer(g, g.request())
    g.seen("a", 1)
    g.seen("a", 3)  # 2 lost ...
    new = History("b", 1, 4)  # ... and the world restarted before it was fetched
    for s in (1, 2, 4):
        g.seen("b", s)
    written = drain(g, new, clock)
    assert g.session == "b" and written == [3] and g.unrecovered == 1


def test_a_history_that_does_not_answer_is_asked_again_later() -> None:
    clock = Clock()
    g = RecordGaps(clock)
    req = g.request()
    g.sent()
    assert g.request() is None  # one call at a time
    g.failed()
    clock.t += record_gaps.RETRY / 2
    assert g.request() is None
    clock.t += record_gaps.RETRY
    assert g.request() == req


def test_a_copy_that_came_before_the_first_answer_but_is_newer_than_it_is_not_fetched_again() -> (
    None
):
    clock = Clock()
    g = RecordGaps(clock)
    world = History("s", 1, 3)
    req = g.request()
    for s in (
        1,
        2,
        3,
        5,
    ):  # 5 was published while the world's answer (newest: 3) was under way; 4 was lost
        g.seen("s", s)
    assert world.answer(g, req) == []
    world.last = 5
    assert drain(g, world, clock) == [4]


def test_a_restarted_recorder_starts_at_the_oldest_step_the_history_holds() -> None:
    # the latched replay a late reader keeps is only its newest samples (a 250-deep reader of a
    # 10,000-deep writer): without from_oldest the recording starts there and the steps before it,
    # which the dead recorder never flushed, are in no bag
    for from_oldest, first in ((False, 1701), (True, 1)):
        clock = Clock()
        g = RecordGaps(clock, from_oldest=from_oldest)
        world = History("s", 1, 2000)
        for s in range(1701, 1951):
            g.seen("s", s)
        written = drain(g, world, clock)
        held = set(written) | set(range(1701, 1951))
        assert min(held) == first and held == set(range(first, 2001))
        assert g.unrecovered == 0
