"""TransitionIntake: others' steps are learned as the world recorded them (world/history), never as
the topic says.

The world's record and the topic are plain objects here (the record is the real ``History`` response
type); what is checked is what reaches the learner: forged messages never, dropped ones always
(while the history holds them), the server's own steps never twice, and what the history lost is
counted.
"""

from __future__ import annotations

import pytest

pytest.importorskip("mep_msgs")

from rclpy.serialization import serialize_message

from mep_msgs.msg import Reply, Transition
from mep_msgs.srv import History
from mep_ros.core.errors import CommunicationError
from mep_ros.core.port import WorldInterface
from mep_ros.core.world_file import load_world
from mep_ros.ros.world.intake import POLL, TransitionIntake
from mep_ros.ros.world.messages import transition_msg
from mep_ros.ros.world.port import OwnSteps

WORLD = load_world("mining")
IFACE = WorldInterface.of(WORLD)


class Topic:
    """A subscription's handle: ``take_message`` hands out what was published to it."""

    def __init__(self) -> None:
        self.queue: list = []
        self.handle = self

    def __enter__(self):
        return self

    def __exit__(self, *a):
        return False

    def take_message(self, _type, raw):
        assert raw  # the intake takes the bytes: their size is checked before they are decoded
        return (serialize_message(self.queue.pop(0)), None) if self.queue else None


class Node:
    def __init__(self) -> None:
        self.topics: list[Topic] = []

    def create_subscription(self, *_a, **_kw):
        self.topics.append(Topic())
        return self.topics[-1]


class World:
    """A world's record (world/history, depth-bounded) and its step counter."""

    def __init__(self, session: str = "real", depth: int = 10_000) -> None:
        self.session, self.depth, self.seq, self.record, self.calls = session, depth, 0, [], 0
        self.down = False
        self.during_fetch = (
            None  # called after the world answered a fetch, before the reply arrives
        )
        WORLD.reset(seed=1)

    def step(self, action: int) -> object:
        before = WORLD.state
        after, _ = WORLD.step(action)
        self.seq += 1
        t = transition_msg(IFACE, self.session, self.seq, action, before, after, 0, self.seq)
        self.record = (self.record + [t])[-self.depth :]
        return t

    def fetch(self, from_seq: int, count: int) -> object:
        self.calls += 1
        if self.down:
            raise CommunicationError("world/history did not answer within 1.0 s")
        r = History.Response(reply=Reply(code=Reply.OK), session=self.session)
        r.first_seq = self.record[0].seq if self.record else 0
        r.last_seq = self.seq
        r.transitions = [t for t in self.record if t.seq >= from_seq][: min(count, 1000)]
        if self.during_fetch is not None:
            self.during_fetch()
        return r


class Port:
    def __init__(self, world: World) -> None:
        self.session, self.key, self.own = world.session, (0, world.seq), OwnSteps()


class Agent:
    def __init__(self) -> None:
        self.seen: list[tuple[int, int, int]] = []

    def observe(self, before: int, action: int, after: int) -> None:
        self.seen.append((before, action, after))


class Clock:
    t = 0.0

    def __call__(self) -> float:
        return self.t


class Log:
    def warn(self, _text: str) -> None:
        pass


def _setup(peers: int = 0, depth: int = 10_000):
    worlds = [World("real", depth)] + [World(f"peer{i}") for i in range(peers)]
    node, clock = Node(), Clock()
    intake = TransitionIntake(
        node,
        Transition,
        Log(),
        [("", "world/transitions", None, worlds[0].fetch)]
        + [(f"/r{i}", f"/r{i}/world/transitions", None, w.fetch) for i, w in enumerate(worlds[1:])],
        clock=clock,
    )
    port = Port(worlds[0])
    intake.attach(IFACE, port)
    return worlds, node.topics, port, intake, clock


def _content(t) -> tuple[int, int, int]:
    from mep_ros.ros.world.messages import read_transition

    s = read_transition(t, IFACE)
    return s.before, s.action, s.after


def test_forged_future_seqs_are_never_learned_and_do_not_preempt_the_real_steps():
    (world,), (topic,), _port, intake, _clock = _setup()
    agent = Agent()
    for k in range(1, 501):  # the world's real session and its next 500 seqs, from someone else
        topic.queue.append(transition_msg(IFACE, "real", world.seq + k, 0, 0, 0b1, 0, k))
    assert intake.learn(agent, 10_000) == 0 and intake.rejected == 500
    real = [world.step(k % IFACE.n_actions) for k in range(500)]  # a third party's 500 real steps
    topic.queue.extend(real)
    assert intake.learn(agent, 10_000) == 500
    assert agent.seen == [_content(t) for t in real]


def test_forged_content_for_a_real_seq_is_counted_and_the_record_learned():
    (world,), (topic,), _port, intake, _clock = _setup()
    agent = Agent()
    t = world.step(0)
    topic.queue.append(
        transition_msg(IFACE, "real", t.seq, 3, 0, 0, 0, 1)
    )  # the right seq, other content
    assert intake.learn(agent, 100) == 1 and agent.seen == [_content(t)] and intake.rejected == 1


def test_what_the_topic_dropped_is_fetched_from_the_history():
    (world,), (topic,), _port, intake, _clock = _setup(depth=20_000)
    agent = Agent()
    steps = [
        world.step(k % 5) for k in range(20_000)
    ]  # a flood; the topic delivers one in a hundred
    topic.queue.extend(steps[::100])
    assert intake.learn(agent, 100_000) == 20_000  # every step, in order, in 20 calls of 1,000
    assert (
        world.calls == 20 and agent.seen == [_content(t) for t in steps] and intake.unrecovered == 0
    )


def test_a_lost_last_message_is_found_by_the_poll():
    (world,), (_topic,), _port, intake, clock = _setup()
    agent = Agent()
    t = world.step(0)  # its topic copy never came
    intake.learn(agent, 100)
    clock.t += POLL
    intake.learn(agent, 100)
    assert agent.seen == [_content(t)]


def test_own_steps_are_skipped_without_a_fetch():
    (world,), (topic,), port, intake, _clock = _setup()
    agent = Agent()
    intake.learn(agent, 100)  # the first poll
    calls = world.calls
    for k in range(100):
        t = world.step(k % 5)
        port.own.add("real", t.seq)
        port.key = (0, t.seq)
        topic.queue.append(t)
    assert intake.learn(agent, 1000) == 0 and world.calls == calls and not port.own
    foreign = world.step(1)  # a third party's step between two of ours
    mine = world.step(2)
    port.own.add("real", mine.seq)
    port.key = (0, mine.seq)
    assert (
        intake.learn(agent, 1000) == 1
        and agent.seen == [_content(foreign)]
        and world.calls == calls + 1
    )


def test_what_the_history_no_longer_holds_is_counted():
    (world,), (topic,), _port, intake, _clock = _setup(depth=50)
    agent = Agent()
    steps = [world.step(k % 5) for k in range(200)]
    topic.queue.append(steps[-1])
    assert intake.learn(agent, 10_000) == 50 and intake.unrecovered == 150


def test_a_peer_is_read_from_its_oldest_step_and_a_silent_history_is_asked_again_later():
    (_own, peer), (_t0, peer_topic), _port, intake, clock = _setup(peers=1)
    agent = Agent()
    before = [peer.step(k % 5) for k in range(30)]  # before this server existed
    peer.down = True
    assert intake.learn(agent, 1000) == 0  # no answer: no exception, asked again after RETRY
    peer.down = False
    assert intake.learn(agent, 1000) == 0  # not yet
    clock.t += 10
    assert intake.learn(agent, 1000) == 30 and agent.seen == [_content(t) for t in before]
    peer_topic.queue.append(
        transition_msg(IFACE, "someone", 99, 0, 0, 0, 0, 1)
    )  # a stranger's session
    intake.learn(agent, 1000)
    clock.t += POLL
    intake.learn(agent, 1000)
    assert intake.rejected == 1 and len(agent.seen) == 30


def test_an_oversized_message_is_refused_before_it_is_decoded():
    (world,), (topic,), _port, intake, _clock = _setup()
    agent = Agent()
    t = world.step(0)
    big = transition_msg(IFACE, "real", t.seq, 0, 0, 0, 0, 1)
    big.world = "x" * (1 << 20)  # a 1 MiB field
    topic.queue.extend([big, t])
    intake.learn(agent, 100)
    assert intake.oversized == 1 and intake.rejected == 1 and agent.seen == [_content(t)]


def test_the_own_world_is_asked_again_as_soon_as_its_acts_are_answered():
    """A cut link: world/history fails once; the next act reply shows the world back: no waiting for
    RETRY."""
    (world,), (_topic,), port, intake, _clock = _setup()
    agent = Agent()
    lost = world.step(0)  # its reply was lost in the cut (not ours), its topic copy too
    world.down = True
    port.key = (0, lost.seq)  # (a hint of it: the next reply's seq tells)
    intake.learn(agent, 100)
    assert agent.seen == []
    world.down = False
    mine = world.step(1)
    port.own.add("real", mine.seq)
    port.key = (0, mine.seq)
    intake.learn(agent, 100)
    assert agent.seen == [_content(lost)]


def test_a_real_step_announced_while_a_fetch_is_under_way_is_not_counted_as_forged():
    """The executor spins while the fetch waits, so a step made after the world answered can be read
    as a hint before the reply arrives: ahead of the reply's last seq, but real (learned at the next
    look)."""
    (world,), (topic,), _port, intake, clock = _setup()
    agent = Agent()
    first = world.step(0)
    topic.queue.append(first)
    made = []

    def step_meanwhile() -> None:
        world.during_fetch = None
        made.append(world.step(1))
        topic.queue.append(made[-1])
        intake.take(10)  # what the executor's spin does during the call

    world.during_fetch = step_meanwhile
    intake.learn(agent, 100)
    assert intake.rejected == 0 and agent.seen == [_content(first)]
    intake.learn(agent, 100)
    assert intake.rejected == 0 and agent.seen == [_content(first), _content(made[0])]
