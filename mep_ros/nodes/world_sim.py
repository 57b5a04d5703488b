"""world_sim: a mep world behind ROS 2 services (one service per primitive action).

Topics: ``world/state`` (State, latched), ``world/transitions`` (Transition, KEEP_ALL),
``world/description`` (WorldDescription, latched). Services (std_srvs/Trigger, JSON replies):
``world/act/<action>`` -> Transition, ``world/reset`` -> State, ``world/observe`` -> State, ``world/describe`` -> WorldDescription.
Describe never reveals the hidden conditions or the noise.
"""

from __future__ import annotations

import os
import time
import uuid
from typing import Any, Sequence

from rclpy.node import Node
from std_msgs.msg import String
from std_srvs.srv import Trigger

from mep_msgs_py import names
from mep_msgs_py.messages import State, Transition, WorldDescription, encode
from mep_msgs_py.qos import LATCHED, LOSSLESS
from mep_ros.client import SERVICE_QOS
from mep_ros.core.errors import ConfigError
from mep_ros.core.port import WorldInterface
from mep_ros.core.world import Noise, World
from mep_ros.core.world_file import load_world

from ._common import RateLimitedLog, declare, fail, introspect, reply, run

NODE_NAME = "world_sim"


def describe(world: World, state: int = 0, session: str = "") -> WorldDescription:
    """The public description of ``world`` (names and known effects only)."""
    iface = WorldInterface.of(world)
    return WorldDescription(
        name=world.name, features=tuple(world.features), actions=tuple(iface.actions),
        effects=[[list(e) for e in effs] for effs in iface.effects], episode_length=world.episode_length,
        goal={f: int(v) for f, v in world.goal}, curriculum=[{f: int(v) for f, v in g} for g in world.curriculum],
        state=state, session=session)


def interface_from_description(d: WorldDescription) -> WorldInterface:
    """The learner's :class:`WorldInterface` from a received description."""
    effects = tuple(tuple((int(f), int(v)) for f, v in effs) for effs in d.effects)
    return WorldInterface(d.name, tuple(d.features), tuple(d.actions), effects, int(d.episode_length),
                          tuple((f, int(v)) for f, v in d.goal.items()),
                          tuple(tuple((f, int(v)) for f, v in g.items()) for g in d.curriculum))


class WorldSim(Node):
    """The world simulator node."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        wname = declare(self, "world", "mining", "built-in world name or path to a world file (YAML)")
        noise_model = declare(self, "noise_model", "", "noise model override: single_flip, independent_flip, "
                                                        "none ('' = the world file's)")
        noise = declare(self, "noise", -1.0, "noise probability override in [0,1] (-1 = the world file's)")
        self.seed = int(declare(self, "seed", 0, "seed of the noise generator; episode k resets with seed*100003+k"))
        ep_len = int(declare(self, "episode_length", 0, "episode length override (0 = the world file's)"))
        self.introspection = bool(declare(self, "introspection", True,
                                          "publish service events (<service>/_service_event) for the recorder"))
        world = load_world(str(wname))
        if noise_model or float(noise) >= 0:
            world = world.with_noise(Noise(noise_model or world.noise.model,
                                           float(noise) if float(noise) >= 0 else world.noise.p))
        if ep_len < 0:
            raise ConfigError(f"episode_length: expected >= 0, got {ep_len}")
        if ep_len:
            world.episode_length = ep_len
        self.world = world
        self.world.reset(seed=self.seed * 100003)
        self.session = uuid.uuid4().hex[:12]
        self.log = RateLimitedLog(self)
        self.seq = 0
        self.episode = 0
        self.step_in_episode = 0

        self.pub_state = self.create_publisher(String, names.WORLD_STATE, LATCHED)
        self.pub_trans = self.create_publisher(String, names.WORLD_TRANSITIONS, LOSSLESS)
        self.pub_desc = self.create_publisher(String, names.WORLD_DESCRIPTION, LATCHED)
        self.mep_services = []
        seen: dict[str, str] = {}
        for a in world.actions:
            srv_name = names.world_act(a.name)
            if srv_name in seen:
                raise ConfigError(f"world {world.name!r}: actions {seen[srv_name]!r} and {a.name!r} map to the "
                                  f"same service name {srv_name!r}")
            seen[srv_name] = a.name
            self.mep_services.append(self._service(srv_name, self._make_act(a.index)))
        self.mep_services.append(self._service(names.WORLD_RESET, self._on_reset))
        self.mep_services.append(self._service(names.WORLD_DESCRIBE, self._on_describe))
        self.mep_services.append(self._service(names.WORLD_OBSERVE, self._on_observe))
        self._publish_description()
        self._publish_state()
        self.get_logger().info(f"world {world.name!r}: {world.n_features} features, {world.n_actions} actions, "
                               f"session {self.session} (pid {os.getpid()})")

    def _service(self, name: str, cb: Any) -> Any:
        srv = self.create_service(Trigger, name, cb, qos_profile=SERVICE_QOS)
        introspect(self, srv, self.introspection)
        return srv

    # ---------------------------------------------------------------- publishing
    def state_msg(self) -> State:
        w = self.world
        return State(world=w.name, state=w.state, true_features=tuple(f for i, f in enumerate(w.features)
                                                                       if (w.state >> i) & 1),
                     episode=self.episode, step=self.step_in_episode, seq=self.seq, session=self.session)

    def _publish_state(self) -> None:
        self.pub_state.publish(String(data=encode(self.state_msg())))

    def _publish_description(self) -> None:
        self.pub_desc.publish(String(data=encode(describe(self.world, self.world.state, self.session))))

    # ---------------------------------------------------------------- services
    def _make_act(self, action: int) -> Any:
        def on_act(request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
            return self.act(action, response)
        return on_act

    def act(self, action: int, response: Trigger.Response) -> Trigger.Response:
        """One primitive step: publish the transition and the new state, reply with the transition."""
        before = self.world.state
        after, _info = self.world.step(action)
        self.seq += 1
        self.step_in_episode += 1
        t = Transition(seq=self.seq, world=self.world.name, action=self.world.actions[action].name,
                       action_index=action, before=before, after=after, episode=self.episode,
                       step=self.step_in_episode, session=self.session, stamp=time.time())
        text = encode(t)
        try:
            self.pub_trans.publish(String(data=text))
            self._publish_state()
        except Exception as e:  # noqa: BLE001 - a stuck subscriber must not take the world down
            self.log.warn(f"publish failed (a subscriber went away?): {e}")
        response.success = True
        response.message = text
        return response

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.episode += 1
        self.step_in_episode = 0
        self.world.reset(seed=self.seed * 100003 + self.episode)
        self._publish_state()
        return reply(response, self.state_msg(), True)

    def _on_observe(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        return reply(response, self.state_msg(), True)

    def _on_describe(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        try:
            return reply(response, describe(self.world, self.world.state, self.session), True)
        except Exception as e:  # noqa: BLE001 - never a trace to the caller
            return fail(response, f"describe failed: {e}")


def main(args: Sequence[str] | None = None) -> int:
    """Entry point (``ros2 run mep_ros world_sim``, ``python -m mep_ros.nodes.world_sim``)."""
    return run(NODE_NAME, WorldSim, args)


if __name__ == "__main__":
    raise SystemExit(main())
