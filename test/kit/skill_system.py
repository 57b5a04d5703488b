"""A skill system in process for the behaviour-tree tests: ``train_mining_library`` (the library
they run: Mining, 1,000 steps, seed 3) and ``SkillSystem`` (world_sim and skill_server as real
nodes over DDS on that library, a caller, a node for the trees and a lazy SkillClient)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from .calls import wait_server
from .ros import RosHarness


def train_mining_library(path: Path) -> Path:
    """A Mining library trained 1,000 steps with seed 3 (enough for every skill: necklace_to_1 is
    13 steps), saved at ``path``."""
    from mep_ros.core.learner import MepAgent, save_library
    from mep_ros.core.port import LocalPort
    from mep_ros.core.world_file import load_world

    world = load_world("mining")
    world.reset(seed=3)
    port = LocalPort(world)
    agent = MepAgent(port.interface, seed=3)
    agent.train(port, 1000)
    return save_library(agent, path)


class SkillSystem:
    """world_sim (Mining, no noise) and skill_server on ``library`` (a feedback after every step),
    in process; ``c`` a ServiceCaller, ``node`` a plain node, ``client`` a SkillClient on it."""

    def __init__(self, library: Path) -> None:
        import rclpy

        from mep_ros.nodes.skill_server import SkillServer
        from mep_ros.nodes.world_sim import WorldSim

        self.ros = RosHarness()
        self.world = self.ros.start(WorldSim, world="mining", seed=0, noise_model="none")
        self.ros.start(
            SkillServer,
            seed=0,
            library_path=str(library),
            allowed_dirs=str(library.parent),
            autosave_period=0.0,
            autosave_observations=0,
            feedback_period=0.0,
        )
        self.c = self.ros.caller()
        wait_server(self.c, 30)
        self.node = rclpy.create_node(
            f"bt_test_{time.monotonic_ns()}", context=self.ros.context, namespace=self.ros.ns
        )
        self._client: Any = None

    @property
    def client(self) -> Any:
        """A SkillClient on :attr:`node`, ready (made at first use)."""
        if self._client is None:
            from mep_ros.client import SkillClient

            self._client = SkillClient(self.node)
            assert self._client.wait_ready(15.0)
        return self._client

    def fresh(self, step_delay: float) -> None:
        """The world back at its initial state, stepping ``step_delay`` s."""
        from rclpy.parameter import Parameter

        from mep_msgs.msg import Reply
        from mep_msgs.srv import Reset
        from mep_msgs_py import names

        self.world.set_parameters([Parameter("step_delay", value=step_delay)])
        assert self.c.call(Reset, names.WORLD_RESET).reply.code == Reply.OK

    def state(self) -> int:
        """The world's state as bits."""
        from mep_msgs.srv import Observe
        from mep_msgs_py import names
        from mep_msgs_py.values import values_to_bits

        values = self.c.call(Observe, names.WORLD_OBSERVE).state.values
        return values_to_bits(values, len(values))

    def close(self) -> None:
        if self._client is not None:
            self._client.close()
        self.node.destroy_node()
        self.ros.close()
