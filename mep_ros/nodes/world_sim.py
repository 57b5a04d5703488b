"""world_sim: a mep world behind the typed world interface (one ``world/act`` service for every
action).

Topics: ``world/state`` (State, latched), ``world/transitions`` (Transition, lossless),
``world/description`` (WorldDescription, latched). Services: ``world/act`` (Act: the action's
name in the request), ``world/reset`` (Reset), ``world/observe`` (Observe), ``world/describe``
(Describe), ``world/history`` (History: the last ``history_depth`` transitions by seq). The
description never reveals the hidden conditions or the noise.
"""

from __future__ import annotations

import os
import time
import uuid
from typing import Any, Sequence

from rclpy.node import Node

from mep_msgs.msg import Reply, State, WorldDescription
from mep_msgs.srv import Act, Describe, Observe, Reset
from mep_msgs_py import names
from mep_msgs_py.values import MAX_TEXT, reply
from mep_ros.client import SERVICE_QOS
from mep_ros.core.params import choice, flag, integer, number, text
from mep_ros.core.port import WorldInterface
from mep_ros.core.world import Noise
from mep_ros.core.world_file import load_world
from mep_ros.ros.process.params import Param, current, declare
from mep_ros.ros.process.runtime import RateLimitedLog, introspect, run
from mep_ros.ros.world.messages import description_msg, state_msg, transition_msg
from mep_ros.ros.world.topics import HISTORY_DEPTH, WorldTopics

NODE_NAME = "world_sim"

#: a slow robot: seconds every world/act takes before it steps (dynamic: may be set while the node
#: runs)
STEP_DELAY = Param(
    "step_delay",
    number(
        0.0,
        "seconds added to every world/act before the step (simulates a slow "
        "robot; the world serves nothing else meanwhile)",
        min=0.0,
        max=10.0,
    ),
    dynamic=True,
)

PARAMS = (
    Param("world", text("mining", "built-in world name or path to a world file (YAML)")),
    Param(
        "noise_model",
        choice(
            "",
            ("", "single_flip", "independent_flip", "none"),
            "noise model override ('' = the world file's)",
        ),
    ),
    Param(
        "noise",
        number(-1.0, "noise probability override (-1 = the world file's)", min=-1.0, max=1.0),
    ),
    Param(
        "seed",
        integer(
            0,
            "seed of the noise generator; episode k resets with seed*100003+k",
            min=0,
            max=2**31 - 1,
        ),
    ),
    Param(
        "episode_length",
        integer(0, "episode length override (0 = the world file's)", min=0, max=10**6),
    ),
    STEP_DELAY,
    HISTORY_DEPTH,
    Param(
        "introspection",
        flag(True, "publish service events (<service>/_service_event) for the recorder"),
    ),
)


class WorldSim(Node):
    """The world simulator node."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        p = declare(self, PARAMS)
        world = load_world(str(p["world"]))
        if p["noise_model"] or p["noise"] >= 0:
            world = world.with_noise(
                Noise(
                    p["noise_model"] or world.noise.model,
                    p["noise"] if p["noise"] >= 0 else world.noise.p,
                )
            )
        if p["episode_length"]:
            world.episode_length = p["episode_length"]
        self.world = world
        self.seed = p["seed"]
        self.world.reset(seed=self.seed * 100003)
        self.iface = WorldInterface.of(world)
        self.action_index = {a: i for i, a in enumerate(self.iface.actions)}
        self.session = uuid.uuid4().hex[:12]
        self.log = RateLimitedLog(self)
        self.seq = 0
        self.episode = 0
        self.step_in_episode = 0

        self.topics = WorldTopics(self, self.log, self.session, p["history_depth"])
        for srv_type, name, cb in (
            (Act, names.WORLD_ACT, self._on_act),
            (Reset, names.WORLD_RESET, self._on_reset),
            (Describe, names.WORLD_DESCRIBE, self._on_describe),
            (Observe, names.WORLD_OBSERVE, self._on_observe),
        ):
            srv = self.create_service(srv_type, name, cb, qos_profile=SERVICE_QOS)
            introspect(self, srv, p["introspection"])
        self.topics.description.publish(self.description())
        self.topics.state.publish(self.state())
        self.get_logger().info(
            f"world {world.name!r}: {world.n_features} features, {world.n_actions} actions, "
            f"session {self.session} (pid {os.getpid()})"
        )

    def state(self) -> State:
        return state_msg(
            self.iface, self.world.state, self.session, self.episode, self.step_in_episode, self.seq
        )

    def description(self) -> WorldDescription:
        return description_msg(self.iface, self.world.state, self.session)

    def _on_act(self, request: Act.Request, response: Act.Response) -> Act.Response:
        """One primitive step: publish the transition and the new state, reply with the
        transition."""
        action = self.action_index.get(request.action)
        if action is None:
            response.reply = reply(
                Reply.UNKNOWN_ACTION,
                f"world {self.world.name!r} has no action "
                f"{request.action[:MAX_TEXT]!r} (see world/describe)",
            )
            return response
        delay = current(self, STEP_DELAY)
        if delay > 0:
            # a slow robot: the step takes this long (one callback at a time, like its driver)
            time.sleep(delay)
        before = self.world.state
        after, _info = self.world.step(action)
        self.seq += 1
        self.step_in_episode += 1
        t = transition_msg(
            self.iface,
            self.session,
            self.seq,
            action,
            before,
            after,
            self.episode,
            self.step_in_episode,
        )
        self.topics.step(t, self.state())
        response.transition = t
        return response

    def _on_reset(self, request: Reset.Request, response: Reset.Response) -> Reset.Response:
        self.episode += 1
        self.step_in_episode = 0
        seed = request.seed if request.seed >= 0 else self.seed * 100003 + self.episode
        self.world.reset(seed=seed)
        response.state = self.state()
        self.topics.state.publish(response.state)
        return response

    def _on_observe(self, request: Observe.Request, response: Observe.Response) -> Observe.Response:
        response.state = self.state()
        return response

    def _on_describe(
        self, request: Describe.Request, response: Describe.Response
    ) -> Describe.Response:
        response.description = self.description()
        return response


def main(args: Sequence[str] | None = None) -> int:
    """Entry point (``ros2 run mep_ros world_sim``, ``python -m mep_ros.nodes.world_sim``)."""
    return run(NODE_NAME, WorldSim, args)


if __name__ == "__main__":
    raise SystemExit(main())
