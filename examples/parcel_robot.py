#!/usr/bin/env python3
"""A second demo robot cell, its own ROS 2 API of standard types only: a parcel line with a door, a
belt, a scanner and a cart.

This process stands for a robot that is not ours to change: it knows nothing of mep. Its API:

- ``door/set`` (std_srvs/srv/SetBool): close (true) or open (false) the cell's door;
- ``infeed/release`` (std_srvs/srv/Trigger): drop the waiting parcel onto the belt (success false
  when no parcel is waiting);
- ``belt/advance`` (test_msgs/action/Fibonacci): run the belt until the parcel is at the scanner
  (aborted while the door is open);
- ``scanner/read`` (std_srvs/srv/Trigger): read the parcel's label (success false: no read);
- ``diverter/set`` (std_srvs/srv/SetBool): swing the diverter to the cart chute (true) or the
  reject chute (false);
- ``cart/move`` (test_msgs/action/Fibonacci): drive the cart to pose ``order`` (0 parked,
  1 docked under the chute); a long motion;
- ``pusher/push`` (std_srvs/srv/Trigger): push the parcel at the scanner off the belt;
- ``cell/reset`` (std_srvs/srv/Trigger): door open, a new parcel waiting, diverter to reject, cart
  parked, label cleared;
- ``door/closed`` (std_msgs/msg/Bool): the door switch;
- ``belt/load`` (std_msgs/msg/Float64): the belt's load cell in kg (noisy);
- ``scanner/beam`` (std_msgs/msg/Bool): the light barrier at the scanner (flickers);
- ``scanner/code`` (std_msgs/msg/Int32): the last label read (0: none);
- ``joint_states`` (sensor_msgs/msg/JointState): ``diverter`` angle (rad) and ``cart_rail``
  position (m), noisy; all topics at ``rate`` Hz;
- ``cart/weight`` (std_msgs/msg/Float64): the cart's scale in kg (noisy).

Hidden physics decides success (the robot's controllers refuse what they cannot do): the infeed
releases its one parcel; the belt runs only with the door closed and a parcel on it; the scanner
reads a label only with a parcel in front of it (85 % of the time); the diverter's controller swings
to the cart chute only once it knows the parcel's label; the pusher pushes only when the diverter
points at the cart chute and the cart is docked under it (the parcel then lands in the cart);
a belt or cart motion fails 5 % of the time (aborted). The shortest plan from a reset has 7 steps:
close the door, release, advance, read, divert, dock, push (:data:`PLAN`). The ``sim/counts``
service (Trigger: JSON of the calls each robot service and action received) is the test bench's
panel, not part of the robot.

Run: ``python examples/parcel_robot.py [--ros-args -r __ns:=/mep -p seed:=0 -p latency:=0.01 -p
motion_time:=0.06 -p rate:=100.0 -p read_p:=0.85 -p move_p:=0.95 -p flicker:=0.01]``.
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
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64, Int32
from std_srvs.srv import SetBool, Trigger
from test_msgs.action import Fibonacci

PARKED, DOCKED = 0, 1
CART_POSES = {PARKED: 0.0, DOCKED: 2.0}
DIVERTER = {False: 0.0, True: 0.8}  # rad: reject chute, cart chute
INFEED, BELT, SCANNER, CART = "infeed", "belt", "scanner", "cart"
#: The shortest plan from a reset (one name per robot call, as the robot file names them).
PLAN = (
    "close_door",
    "release_parcel",
    "advance_belt",
    "read_label",
    "divert_to_cart",
    "dock_cart",
    "push_parcel",
)


class Cell:
    """The cell's physics (no ROS): what the robot's calls do, with hidden success rules and
    noise."""

    def __init__(
        self, seed: int = 0, read_p: float = 0.85, move_p: float = 0.95, flicker: float = 0.01
    ) -> None:
        self.rng = random.Random(seed)
        self.read_p, self.move_p, self.flicker = read_p, move_p, flicker
        self.lock = threading.Lock()
        self.reset()

    def reset(self) -> None:
        with self.lock:
            self.door_closed, self.parcel, self.code, self.to_cart = False, INFEED, 0, False
            self.cart_pose, self.cart_x = PARKED, CART_POSES[PARKED]

    def door(self, close: bool) -> tuple[bool, str]:
        with self.lock:
            self.door_closed = close
            return True, "door closed" if close else "door open"

    def release(self) -> tuple[bool, str]:
        with self.lock:
            if self.parcel != INFEED:
                return False, "no parcel waiting"
            self.parcel = BELT
            return True, "parcel on the belt"

    def advance(self) -> bool:
        """Run the belt to the scanner: False if it aborted (door open, nothing to carry, or a
        fault)."""
        with self.lock:
            if (
                not self.door_closed
                or self.parcel not in (BELT, SCANNER)
                or self.rng.random() >= self.move_p
            ):
                return False
            self.parcel = SCANNER
            return True

    def read(self) -> tuple[bool, str]:
        with self.lock:
            if self.parcel != SCANNER or self.rng.random() >= self.read_p:
                return False, "no label read"
            self.code = 4711
            return True, "label 4711"

    def divert(self, to_cart: bool) -> tuple[bool, str]:
        with self.lock:
            if to_cart and not self.code:
                return False, "no destination: the label is unknown"
            self.to_cart = to_cart
            return True, "to the cart chute" if to_cart else "to the reject chute"

    def push(self) -> tuple[bool, str]:
        with self.lock:
            if self.parcel != SCANNER:
                return False, "nothing to push"
            if not self.to_cart or self.cart_pose != DOCKED:
                return False, "interlock: the chute is not routed to a docked cart"
            self.parcel = CART
            return True, "parcel in the cart"

    def start_move(self, target: int) -> float | None:
        """The start position of a cart motion to ``target``, or None if it fails (hidden); then
        :meth:`move_step`."""
        with self.lock:
            if target not in CART_POSES or self.rng.random() >= self.move_p:
                return None
            self.cart_pose = -1  # moving
            return self.cart_x

    def move_step(self, target: int, start: float, fraction: float) -> None:
        with self.lock:
            self.cart_x = start + (CART_POSES[target] - start) * fraction
            if fraction >= 1.0:
                self.cart_pose = target

    def readings(self) -> dict[str, Any]:
        """What the sensors publish now (with noise)."""
        with self.lock:
            r = self.rng
            at_scanner = self.parcel == SCANNER
            return {
                "door_closed": self.door_closed,
                "belt_load": (1.2 if self.parcel in (BELT, SCANNER) else 0.0) + r.gauss(0.0, 0.05),
                "beam": (not at_scanner) if r.random() < self.flicker else at_scanner,
                "code": self.code,
                "diverter": DIVERTER[self.to_cart] + r.gauss(0.0, 0.01),
                "cart_x": self.cart_x + r.gauss(0.0, 0.01),
                "cart_weight": (1.2 if self.parcel == CART else 0.0) + r.gauss(0.0, 0.05),
            }


class ParcelRobot(Node):
    """The robot's ROS face."""

    def __init__(self) -> None:
        super().__init__("parcel_robot")
        for name, default in (
            ("seed", 0),
            ("latency", 0.01),
            ("motion_time", 0.06),
            ("rate", 100.0),
            ("read_p", 0.85),
            ("move_p", 0.95),
            ("flicker", 0.01),
        ):
            self.declare_parameter(name, default)
        self.cell = Cell(
            int(self._value("seed")),
            float(self._value("read_p")),
            float(self._value("move_p")),
            float(self._value("flicker")),
        )
        self.latency, self.motion_time = (
            float(self._value("latency")),
            float(self._value("motion_time")),
        )
        self.counts = {
            name: 0
            for name in (
                "door/set",
                "infeed/release",
                "belt/advance",
                "scanner/read",
                "diverter/set",
                "cart/move",
                "pusher/push",
                "cell/reset",
            )
        }
        g = self.group = ReentrantCallbackGroup()
        self.pubs = {
            "door_closed": self.create_publisher(Bool, "door/closed", 10),
            "belt_load": self.create_publisher(Float64, "belt/load", 10),
            "beam": self.create_publisher(Bool, "scanner/beam", 10),
            "code": self.create_publisher(Int32, "scanner/code", 10),
            "cart_weight": self.create_publisher(Float64, "cart/weight", 10),
        }
        self.pub_joints = self.create_publisher(JointState, "joint_states", 10)
        self.create_service(
            SetBool, "door/set", self._set("door/set", self.cell.door), callback_group=g
        )
        self.create_service(
            SetBool,
            "diverter/set",
            self._set("diverter/set", self.cell.divert),
            callback_group=g,
        )
        for name, fn in (
            ("infeed/release", self.cell.release),
            ("scanner/read", self.cell.read),
            ("pusher/push", self.cell.push),
            ("cell/reset", self._reset),
        ):
            self.create_service(Trigger, name, self._trigger(name, fn), callback_group=g)
        self.belt = ActionServer(self, Fibonacci, "belt/advance", self.on_advance, callback_group=g)
        self.cart = ActionServer(self, Fibonacci, "cart/move", self.on_cart, callback_group=g)
        self.create_service(Trigger, "sim/counts", self.on_counts, callback_group=g)
        self.create_timer(1.0 / float(self._value("rate")), self.publish, callback_group=g)

    def _value(self, name: str) -> Any:
        return self.get_parameter(name).value

    def _wait(self) -> None:
        time.sleep(self.latency * (0.5 + self.cell.rng.random()))

    def _reset(self) -> tuple[bool, str]:
        self.cell.reset()
        return True, "cell reset"

    def _set(self, name: str, fn: Any) -> Any:
        def on_call(req: SetBool.Request, res: SetBool.Response) -> SetBool.Response:
            self.counts[name] += 1
            self._wait()
            res.success, res.message = fn(bool(req.data))
            return res

        return on_call

    def _trigger(self, name: str, fn: Any) -> Any:
        def on_call(req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
            self.counts[name] += 1
            self._wait()
            res.success, res.message = fn()
            return res

        return on_call

    def publish(self) -> None:
        r = self.cell.readings()
        for key, pub in self.pubs.items():
            pub.publish(pub.msg_type(data=r[key]))
        js = JointState(name=["diverter", "cart_rail"], position=[r["diverter"], r["cart_x"]])
        js.header.stamp = self.get_clock().now().to_msg()
        self.pub_joints.publish(js)

    def on_advance(self, goal_handle: Any) -> Any:
        self.counts["belt/advance"] += 1
        self._wait()
        time.sleep(self.motion_time)
        if not self.cell.advance():
            goal_handle.abort()
            return Fibonacci.Result()
        goal_handle.succeed()
        return Fibonacci.Result(sequence=[1])

    def on_cart(self, goal_handle: Any) -> Any:
        self.counts["cart/move"] += 1
        target = int(goal_handle.request.order)
        self._wait()
        start = self.cell.start_move(target)
        if start is None:
            goal_handle.abort()
            return Fibonacci.Result()
        steps = 4
        for k in range(1, steps + 1):
            time.sleep(self.motion_time / steps)
            self.cell.move_step(target, start, k / steps)
            goal_handle.publish_feedback(Fibonacci.Feedback(sequence=list(range(k))))
        goal_handle.succeed()
        return Fibonacci.Result(sequence=[target])

    def on_counts(self, req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        res.success, res.message = True, json.dumps(self.counts)
        return res


def main(argv: list[str] | None = None) -> int:
    """Run the demo robot until Ctrl-C / SIGTERM."""
    rclpy.init(args=argv)
    node = ParcelRobot()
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
