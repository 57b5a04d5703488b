"""robot_bridge: an existing robot's topics, services and actions served as an MEP world (the
world_sim interface).

``ros2 run mep_ros robot_bridge --ros-args -p config:=robot.yaml``. Serves ``world/act``,
``world/reset``, ``world/observe``, ``world/describe``; publishes ``world/transitions``
(lossless), ``world/state`` and ``world/description`` (latched). Wiring only: the robot file is
read by :mod:`mep_ros.core.robot_file`, the robot side (features, guards, calls, readback) is
:class:`mep_ros.ros.robot.link.RobotLink`, the messages are built by
:mod:`mep_ros.ros.world.messages`.
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Sequence
from typing import Any

from rclpy.node import Node

from mep_msgs.msg import Reply
from mep_msgs.srv import Act, Describe, Observe, Reset
from mep_msgs_py import names
from mep_msgs_py.values import MAX_TEXT, reply
from mep_ros.client import SERVICE_QOS
from mep_ros.core.errors import ConfigError
from mep_ros.core.params import flag, text
from mep_ros.core.robot_file import load_robot
from mep_ros.ros.process.params import Param, declare
from mep_ros.ros.process.runtime import RateLimitedLog, introspect, run
from mep_ros.ros.robot.link import RobotLink, resolve
from mep_ros.ros.world.messages import description_msg, state_msg, transition_msg
from mep_ros.ros.world.topics import HISTORY_DEPTH, WorldTopics

NODE_NAME = "robot_bridge"

PARAMS = (
    Param("config", text("", "path to the robot file (YAML, see docs/robot.md)")),
    Param(
        "introspection",
        flag(True, "publish service events (<service>/_service_event) for the recorder"),
    ),
    HISTORY_DEPTH,
)


class RobotBridge(Node):
    """The bridge node."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        p = declare(self, PARAMS)
        path = p["config"]
        if not path:
            raise ConfigError(
                "parameter 'config' is not set: give the robot file, -p config:=robot.yaml"
            )
        self.robot = resolve(load_robot(str(path)))
        self.iface = self.robot.spec.interface()
        self.index = {a: i for i, a in enumerate(self.iface.actions)}
        self.session = uuid.uuid4().hex[:12]
        self.seq = self.episode = self.step = 0
        self.busy = False
        self.log = RateLimitedLog(self)
        self.link = RobotLink(self, self.robot)
        g = self.link.group
        self.topics = WorldTopics(
            self, self.log, self.session, p["history_depth"], callback_group=g
        )
        for srv_type, name, cb in (
            (Act, names.WORLD_ACT, self._on_act),
            (Reset, names.WORLD_RESET, self._on_reset),
            (Observe, names.WORLD_OBSERVE, self._on_observe),
            (Describe, names.WORLD_DESCRIBE, self._on_describe),
        ):
            srv = self.create_service(srv_type, name, cb, qos_profile=SERVICE_QOS, callback_group=g)
            introspect(self, srv, p["introspection"])
        self.topics.description.publish(description_msg(self.iface, 0, self.session))
        self._first = self.create_timer(0.05, self._publish_first_state, callback_group=g)
        self.get_logger().info(
            f"robot {self.iface.name!r} from {path}: {self.iface.n_features} features, "
            f"{self.iface.n_actions} actions, reset: "
            f"{'none' if self.robot.spec.reset.none else 'yes'}, session {self.session} (pid "
            f"{os.getpid()})"
        )

    def _state(self) -> Any:
        return state_msg(
            self.iface, self.link.state(), self.session, self.episode, self.step, self.seq
        )

    def _publish_first_state(self) -> None:
        """Publish the state and description once every feature has been read."""
        if not self.link.stale():
            self._first.cancel()
            self.topics.description.publish(
                description_msg(self.iface, self.link.state(), self.session)
            )
            self.topics.state.publish(self._state())

    # ---------------------------------------------------------------- services
    async def _on_act(self, request: Act.Request, response: Act.Response) -> Act.Response:
        i = self.index.get(request.action)
        if i is None:
            response.reply = reply(
                Reply.UNKNOWN_ACTION,
                f"robot {self.iface.name!r} has no action "
                f"{request.action[:MAX_TEXT]!r}; actions: {', '.join(self.iface.actions)}",
            )
            return response
        if self.busy:
            response.reply = reply(Reply.BUSY, "another act or reset is running on the robot")
            return response
        self.busy = True
        try:
            out = await self.link.act(i)
        except Exception as e:  # a bug: say so, keep serving
            response.reply = reply(Reply.INTERNAL, f"act {request.action}: {type(e).__name__}: {e}")
            return response
        finally:
            self.busy = False
        response.reply = reply(out.code, out.message)
        if out.executed:
            self.seq += 1
            self.step += 1
            t = transition_msg(
                self.iface,
                self.session,
                self.seq,
                i,
                out.before,
                out.after,
                self.episode,
                self.step,
            )
            self.topics.step(t, self._state())
            response.transition = t
        return response

    async def _on_reset(self, request: Reset.Request, response: Reset.Response) -> Reset.Response:
        if self.busy:
            response.reply = reply(Reply.BUSY, "another act or reset is running on the robot")
            response.state = self._state()
            return response
        self.busy = True
        try:
            out = await self.link.reset()
        except Exception as e:
            out = None
            response.reply = reply(Reply.INTERNAL, f"reset: {type(e).__name__}: {e}")
        finally:
            self.busy = False
        if out is not None:
            response.reply = reply(out.code, out.message)
            if out.code in (Reply.OK, Reply.CONFIG):
                self.episode += 1
                self.step = 0
        response.state = self._state()
        self.topics.state.publish(response.state)
        return response

    def _on_observe(self, request: Observe.Request, response: Observe.Response) -> Observe.Response:
        stale = self.link.stale()
        response.reply = reply(
            Reply.REFUSED if stale else Reply.OK,
            f"the state is unknown: {'; '.join(stale)}" if stale else "",
        )
        response.state = self._state()
        return response

    def _on_describe(
        self, request: Describe.Request, response: Describe.Response
    ) -> Describe.Response:
        response.reply = reply()
        response.description = description_msg(self.iface, self.link.state(), self.session)
        return response

    def on_shutdown(self) -> None:
        self.link.destroy()


def main(args: Sequence[str] | None = None) -> int:
    """Entry point (``ros2 run mep_ros robot_bridge``, ``python -m mep_ros.nodes.robot_bridge``)."""
    return run(NODE_NAME, RobotBridge, args)


if __name__ == "__main__":
    raise SystemExit(main())
