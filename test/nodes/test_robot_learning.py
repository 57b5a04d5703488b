"""Learning over the bridge (real robot and bridge processes, the MEP learner in this process).

The demo goal is learned, and a robot service that vanishes mid-training fails steps with a reason
while training goes on."""

from __future__ import annotations

import threading
import time
from typing import Any

import pytest

from mep_msgs.msg import Reply
from mep_msgs_py.values import values_to_bits
from mep_ros.core.learner import VARIANTS, MepAgent
from mep_ros.core.robot_file import load_robot
from mep_ros.ros.world.messages import interface_of

pytestmark = [pytest.mark.ros, pytest.mark.slow]


class BridgePort:
    """A WorldPort over the bridge's world/act, world/reset and world/observe (as the skill server's
    port is)."""

    def __init__(self, cell: Any) -> None:
        from mep_msgs.srv import Describe

        self.cell = cell
        self.interface = interface_of(cell.call(Describe, "world/describe").description)
        self.n = self.interface.n_features
        self.errors: list[str] = []
        self.lock = threading.Lock()

    def observe(self) -> int:
        with self.lock:
            return values_to_bits(self.cell.observe().state.values, self.n)

    def reset(self) -> int:
        with self.lock:
            r = self.cell.reset()
        assert r.reply.code == Reply.OK, r.reply.message
        return values_to_bits(r.state.values, self.n)

    def act(self, a: int) -> int:
        with self.lock:
            r = self.cell.act(self.interface.actions[a])
        if r.reply.code == Reply.OK:
            return values_to_bits(r.transition.after, self.n)
        self.errors.append(r.reply.message)  # a failed step: the learner sees no change
        if r.transition.seq:
            return values_to_bits(r.transition.after, self.n)
        return self.observe()


def _evaluate(agent: MepAgent, port: BridgePort, episodes: int) -> int:
    goal = dict(port.interface.goal)
    ok = 0
    for _ in range(episodes):
        port.reset()
        ok += bool(agent.pursue(goal, port, port.interface.episode_length).success)
    return ok


@pytest.mark.long
def test_learns_the_demo_goal_through_the_bridge_despite_a_vanishing_service(running: Any) -> None:
    c = running
    spec = load_robot(c.tabletop)
    port = BridgePort(c)
    agent = MepAgent(
        port.interface, VARIANTS[spec.training.variant or "mep_plus"], seed=spec.training.seed
    )
    outage: dict[str, float] = {}

    def back() -> None:
        with port.lock:
            c.sim("gripper_offline", False)
        outage["end"] = time.monotonic()

    def progress(done: int, total: int) -> None:
        # a third into training the gripper's service vanishes for 3 s
        if done >= total // 3 and "start" not in outage:
            outage["start"] = time.monotonic()
            with port.lock:
                c.sim("gripper_offline", True)
            threading.Timer(3.0, back).start()

    port.reset()
    t0 = time.monotonic()
    report = agent.train(port, spec.training.steps, callback=progress)
    train_s = time.monotonic() - t0
    assert "end" in outage, "the outage did not happen during training"
    assert report.steps == spec.training.steps
    assert port.errors and all("gripper/grip" in e for e in port.errors), port.errors[:3]
    assert train_s < 120, f"training took {train_s:.0f} s"
    ok = _evaluate(agent, port, spec.training.episodes)
    print(
        f"trained {report.steps} steps in {train_s:.1f} s ({len(port.errors)} failed steps "
        "during the outage); "
        f"success {ok}/{spec.training.episodes}"
    )
    # the skills at work, not a quality figure (that is docs/robot.md's experiment): 8/10 once in CI
    # after the outage
    assert ok >= 8, f"success {ok}/{spec.training.episodes}"
    # the library loads again in a fresh learner and still reaches the goal
    fresh = MepAgent.from_dict(agent.to_dict(), port.interface)
    assert _evaluate(fresh, port, 5) >= 4
