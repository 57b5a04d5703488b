"""FeedbackThrottle: at most one feedback per period, the last step always sent, messages built only
when sent."""

from __future__ import annotations

from mep_ros.ros.skill.feedback import FeedbackThrottle


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_period_zero_sends_every_step():
    sent = []
    th = FeedbackThrottle(0.0, sent.append, Clock())
    for i in range(1, 6):
        th.offer(lambda i=i: i)
    th.flush()
    assert sent == [1, 2, 3, 4, 5]


def test_steps_within_a_period_are_held_and_the_last_is_flushed():
    sent, clock, built = [], Clock(), []

    def make(i):
        def build():
            built.append(i)
            return i

        return build

    th = FeedbackThrottle(0.05, sent.append, clock)
    for i in range(1, 11):  # a step every 10 ms
        th.offer(make(i))
        clock.t += 0.01
    th.flush()
    assert (
        sent[0] == 6 and sent[-1] == 10
    )  # the first after a period from the start, the last always
    assert sent == sorted(sent) and len(sent) < 10
    assert all(b - a >= 5 for a, b in zip(sent[:-2], sent[1:-1]))  # 50 ms apart (5 steps)
    assert built == sent  # held-back steps never built a message
    th.flush()
    assert sent[-1] == 10 and sent.count(10) == 1  # nothing pending: flush sends nothing


def test_no_sender_sends_nothing():
    th = FeedbackThrottle(0.05, None, Clock())
    th.offer(lambda: 1 / 0)  # never built
    th.flush()
    assert th.sent == 0


def test_an_execution_shorter_than_the_period_gets_only_its_last_step():
    sent, clock = [], Clock()
    th = FeedbackThrottle(0.05, sent.append, clock)
    for i in range(1, 4):
        th.offer(lambda i=i: i)
        clock.t += 0.001
    th.flush()
    assert sent == [3]


def test_steps_slower_than_the_period_each_get_their_feedback():
    sent, clock = [], Clock()
    th = FeedbackThrottle(0.05, sent.append, clock)
    for i in range(1, 5):  # a step every second, as on a robot
        clock.t += 1.0
        th.offer(lambda i=i: i)
    th.flush()
    assert sent == [1, 2, 3, 4]
