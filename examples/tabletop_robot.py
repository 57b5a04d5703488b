#!/usr/bin/env python3
"""A demo robot cell with its own ROS 2 API of standard types only: a gripper, a sliding arm, a cup
and a shelf.

This process stands for a robot that is not ours to change: it knows nothing of mep. Its API:

- ``gripper/grip`` (std_srvs/srv/SetBool): close on what is under the gripper (true; success false
  if it closed on nothing) or open (false);
- ``arm/move`` (test_msgs/action/Fibonacci): move the arm to pose ``order`` (0 home, 1 cup,
  2 shelf); a long motion with feedback;
- ``cell/reset`` (std_srvs/srv/Trigger): arm parked over the shelf, gripper open, cup back on the
  table;
- ``joint_states`` (sensor_msgs/msg/JointState): ``arm_slide`` position (m, noisy), ``finger``
  opening (m); all topics at ``rate`` Hz;
- ``cup/in_gripper`` (std_msgs/msg/Bool): the cup detector in the gripper (flickers);
- ``shelf/weight`` (std_msgs/msg/Float64): the shelf's scale in kg (noisy);
- ``safety/area_clear`` (std_msgs/msg/Bool): false while a person is in the cell.

Hidden physics decides success: closing the gripper grasps the cup only if the arm is at the cup
and the cup is on the table (and then 90 % of the time); opening it drops a held cup, onto the
shelf if the arm is there, else back onto the table; a motion fails 5 % of the time (aborted).
Every call takes tens of ms. The ``sim/*`` services are the test bench's panel, not part of
the robot: ``sim/intrusion`` (SetBool: a person enters the cell), ``sim/gripper_offline``
(SetBool: the gripper's service disappears), ``sim/mute_weight`` (SetBool: the scale stops
publishing) and ``sim/counts`` (Trigger: JSON of the calls each robot service and action received).

Run: ``python examples/tabletop_robot.py [--ros-args -r __ns:=/mep -p seed:=0 -p latency:=0.02 -p
motion_time:=0.06 -p rate:=100.0 -p grasp_p:=0.9 -p move_p:=0.95 -p flicker:=0.01]`` (``flicker``:
how often the cup detector reads wrong).
"""

from __future__ import annotations

import json
import random
import sys
import threading
import time
from typing import Any

import rclpy
from rclpy.action import ActionServer
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64
from std_srvs.srv import SetBool, Trigger
from test_msgs.action import Fibonacci

HOME, CUP, SHELF = 0, 1, 2
POSES = {HOME: 0.0, CUP: 1.0, SHELF: 2.0}
TABLE, GRIPPER, ON_SHELF = "table", "gripper", "shelf"


class Cell:
    """The cell's physics (no ROS): what the robot's calls do, with hidden success rules and
    noise."""

    def __init__(
        self, seed: int = 0, grasp_p: float = 0.9, move_p: float = 0.95, flicker: float = 0.01
    ) -> None:
        self.rng = random.Random(seed)
        self.grasp_p, self.move_p, self.flicker = grasp_p, move_p, flicker
        self.lock = threading.Lock()
        self.intrusion = False
        self.reset()

    def reset(self) -> None:
        with self.lock:
            # parked over the shelf
            self.pose, self.x, self.closed, self.cup = (
                SHELF,
                POSES[SHELF],
                False,
                TABLE,
            )

    def grip(self, close: bool) -> tuple[bool, str]:
        """Close the gripper on whatever is under it (True) or open it (False): (success,
        message)."""
        with self.lock:
            if not close:
                self.closed = False
                if self.cup == GRIPPER:
                    self.cup = ON_SHELF if self.pose == SHELF else TABLE
                    return True, f"released; the cup is now on the {self.cup}"
                return True, "opened"
            self.closed = True
            if self.cup == GRIPPER:
                return True, "already holding the cup"
            if self.pose == CUP and self.cup == TABLE and self.rng.random() < self.grasp_p:
                self.cup = GRIPPER
                return True, "grasped the cup"
            return False, "closed on nothing"

    def start_move(self, target: int) -> float | None:
        """The start position of a motion to ``target``, or None if it fails (hidden); then
        :meth:`move_step`."""
        with self.lock:
            if target not in POSES or self.intrusion or self.rng.random() >= self.move_p:
                return None
            self.pose = -1  # moving
            return self.x

    def move_step(self, target: int, start: float, fraction: float) -> None:
        with self.lock:
            self.x = start + (POSES[target] - start) * fraction
            if fraction >= 1.0:
                self.pose = target

    def readings(self) -> dict[str, Any]:
        """What the sensors publish now (with noise)."""
        with self.lock:
            r = self.rng
            held = self.cup == GRIPPER
            return {
                "x": self.x + r.gauss(0.0, 0.01),
                "finger": 0.05 if held else (0.0 if self.closed else 0.08),
                "in_gripper": (not held) if r.random() < self.flicker else held,
                "weight": (0.25 if self.cup == ON_SHELF else 0.0) + r.gauss(0.0, 0.01),
                "area_clear": not self.intrusion,
            }


class TabletopRobot(Node):
    """The robot's ROS face."""

    def __init__(self) -> None:
        super().__init__("tabletop_robot")
        self.declare_parameter("seed", 0)
        self.declare_parameter("latency", 0.02)
        self.declare_parameter("motion_time", 0.06)
        self.declare_parameter("rate", 100.0)
        self.declare_parameter("grasp_p", 0.9)
        self.declare_parameter("move_p", 0.95)
        self.declare_parameter("flicker", 0.01)
        self.cell = Cell(
            int(self._value("seed")),
            float(self._value("grasp_p")),
            float(self._value("move_p")),
            float(self._value("flicker")),
        )
        self.latency = float(self.get_parameter("latency").value)
        self.motion_time = float(self.get_parameter("motion_time").value)
        self.counts = {"gripper/grip": 0, "arm/move": 0, "cell/reset": 0}
        self.mute_weight = False
        self.group = ReentrantCallbackGroup()
        # the gripper's service and the panel that takes it away share one exclusive group:
        # rclpy sends a response after the callback returns, and a service destroyed in between
        # makes the executor raise InvalidHandle out of spin (the robot died when the panel came
        # during a grip)
        self.gripper_group = MutuallyExclusiveCallbackGroup()
        self.pub_joints = self.create_publisher(JointState, "joint_states", 10)
        self.pub_cup = self.create_publisher(Bool, "cup/in_gripper", 10)
        self.pub_weight = self.create_publisher(Float64, "shelf/weight", 10)
        self.pub_clear = self.create_publisher(Bool, "safety/area_clear", 10)
        self.gripper_srv = self._gripper_service()
        self.create_service(Trigger, "cell/reset", self.on_reset, callback_group=self.group)
        self.arm = ActionServer(
            self, Fibonacci, "arm/move", self.on_move, callback_group=self.group
        )
        self.create_service(SetBool, "sim/intrusion", self.on_intrusion, callback_group=self.group)
        self.create_service(
            SetBool, "sim/gripper_offline", self.on_offline, callback_group=self.gripper_group
        )
        self.create_service(SetBool, "sim/mute_weight", self.on_mute, callback_group=self.group)
        self.create_service(Trigger, "sim/counts", self.on_counts, callback_group=self.group)
        self.create_timer(
            1.0 / float(self.get_parameter("rate").value),
            self.publish,
            callback_group=self.group,
        )

    def _gripper_service(self) -> Any:
        return self.create_service(
            SetBool, "gripper/grip", self.on_gripper, callback_group=self.gripper_group
        )

    def _value(self, name: str) -> Any:
        return self.get_parameter(name).value

    def _wait(self) -> None:
        time.sleep(self.latency * (0.5 + self.cell.rng.random()))

    def publish(self) -> None:
        r = self.cell.readings()
        js = JointState(name=["arm_slide", "finger"], position=[r["x"], r["finger"]])
        js.header.stamp = self.get_clock().now().to_msg()
        self.pub_joints.publish(js)
        self.pub_cup.publish(Bool(data=r["in_gripper"]))
        if not self.mute_weight:
            self.pub_weight.publish(Float64(data=r["weight"]))
        self.pub_clear.publish(Bool(data=r["area_clear"]))

    def on_gripper(self, req: SetBool.Request, res: SetBool.Response) -> SetBool.Response:
        self.counts["gripper/grip"] += 1
        self._wait()
        res.success, res.message = self.cell.grip(bool(req.data))
        return res

    def on_reset(self, req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        self.counts["cell/reset"] += 1
        self._wait()
        self.cell.reset()
        res.success, res.message = True, "cell reset"
        return res

    def on_move(self, goal_handle: Any) -> Any:
        self.counts["arm/move"] += 1
        target = int(goal_handle.request.order)
        self._wait()
        result = Fibonacci.Result()
        start = self.cell.start_move(target)
        if start is None:
            goal_handle.abort()
            return result
        steps = 4
        for k in range(1, steps + 1):
            time.sleep(self.motion_time / steps)
            self.cell.move_step(target, start, k / steps)
            goal_handle.publish_feedback(Fibonacci.Feedback(sequence=list(range(k))))
        goal_handle.succeed()
        result.sequence = [target]
        return result

    def on_intrusion(self, req: SetBool.Request, res: SetBool.Response) -> SetBool.Response:
        self.cell.intrusion = bool(req.data)
        res.success = True
        return res

    def on_offline(self, req: SetBool.Request, res: SetBool.Response) -> SetBool.Response:
        if req.data and self.gripper_srv is not None:
            self.destroy_service(self.gripper_srv)
            self.gripper_srv = None
        elif not req.data and self.gripper_srv is None:
            self.gripper_srv = self._gripper_service()
        res.success = True
        return res

    def on_mute(self, req: SetBool.Request, res: SetBool.Response) -> SetBool.Response:
        self.mute_weight = bool(req.data)
        res.success = True
        return res

    def on_counts(self, req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        res.success, res.message = True, json.dumps(self.counts)
        return res


def main(argv: list[str] | None = None) -> int:
    """Run the demo robot until Ctrl-C / SIGTERM."""
    rclpy.init(args=argv)
    node = TabletopRobot()
    executor = MultiThreadedExecutor(num_threads=4)
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
