#!/usr/bin/env python3
"""Benchmark: the robot bridge's own cost per step, against a direct call of the robot's service.

Starts the demo robot (examples/tabletop_robot.py) and the bridge on their own DDS domain, then
times, alternating in rounds: (a) ``gripper/grip`` called directly (std_srvs/SetBool), (b) the
same call through the bridge (``world/act`` of ``release``: staleness and guard checks, the robot
call, the readback until every feature has a message newer than the call, the transition
published). The difference is the bridge's overhead; its floor is the wait for the next sensor
message (the robot publishes at ``--rate`` Hz). Runs with the robot's latency as given (default
its demo value 20 ms, jittered) and with 0. Every process started here is stopped by its PID.

    python scripts/bench_robot.py [--calls 200] [--rate 100] [--domain 165]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
import uuid
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "scripts"))

from benchkit import node_command, stop  # noqa: E402


def _call(node, executor, cli, req, timeout: float = 10.0):
    fut = cli.call_async(req)
    end = time.monotonic() + timeout
    while not fut.done():
        if time.monotonic() > end:
            raise RuntimeError(f"{cli.srv_name} did not answer in {timeout} s")
        executor.spin_once(timeout_sec=0.01)
    return fut.result()


def run(latency: float, calls: int, rate: float, domain: int) -> dict[str, float]:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from std_srvs.srv import SetBool

    from mep_msgs.srv import Act, Observe

    ns = f"/bench{uuid.uuid4().hex[:6]}"
    env = dict(
        os.environ,
        ROS_DOMAIN_ID=str(domain),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""),
    )
    ros = ["--ros-args", "-r", f"__ns:={ns}"]
    procs = [
        subprocess.Popen(
            [sys.executable, str(REPO / "examples" / "tabletop_robot.py")]
            + ros
            + ["-p", f"latency:={latency}", "-p", f"rate:={rate}"],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        ),
        subprocess.Popen(
            node_command(
                "robot_bridge",
                ns,
                [f"config:={REPO / 'config' / 'robots' / 'tabletop.yaml'}", "introspection:=false"],
            ),
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        ),
    ]
    ctx = rclpy.Context()
    rclpy.init(args=[], context=ctx, domain_id=domain)
    node = Node("bench_robot", namespace=ns, context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    try:
        grip = node.create_client(SetBool, "gripper/grip")
        act = node.create_client(Act, "world/act")
        observe = node.create_client(Observe, "world/observe")
        end = time.monotonic() + 30
        while not (
            grip.service_is_ready() and act.service_is_ready() and observe.service_is_ready()
        ):
            if time.monotonic() > end:
                raise RuntimeError("the robot or the bridge did not come up")
            ex.spin_once(timeout_sec=0.05)
        while _call(node, ex, observe, Observe.Request()).reply.code != 0:
            if time.monotonic() > end:
                raise RuntimeError("the bridge does not read every feature")
            ex.spin_once(timeout_sec=0.05)
        direct, bridged = [], []
        req = SetBool.Request(data=False)
        for _ in range(10):  # warm up both paths
            _call(node, ex, grip, req)
            _call(node, ex, act, Act.Request(action="release"))
        for _ in range(calls):
            t = time.perf_counter()
            _call(node, ex, grip, req)
            direct.append(time.perf_counter() - t)
            t = time.perf_counter()
            r = _call(node, ex, act, Act.Request(action="release"))
            bridged.append(time.perf_counter() - t)
            if r.reply.code != 0:
                raise RuntimeError(f"world/act release: {r.reply.message}")
        d, b = statistics.median(direct), statistics.median(bridged)
        return {
            "latency": latency,
            "direct_ms": d * 1e3,
            "bridge_ms": b * 1e3,
            "overhead_ms": (b - d) * 1e3,
            "direct_mean_ms": statistics.fmean(direct) * 1e3,
            "bridge_mean_ms": statistics.fmean(bridged) * 1e3,
        }
    finally:
        ex.shutdown(timeout_sec=1)
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
        stop(procs, 5)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=200)
    ap.add_argument(
        "--rate", type=float, default=100.0, help="the robot's sensor publishing rate (Hz)"
    )
    ap.add_argument(
        "--latency",
        type=float,
        default=0.02,
        help="the robot's call latency (s, jittered 0.5x-1.5x)",
    )
    ap.add_argument("--domain", type=int, default=165)
    a = ap.parse_args()
    print(
        f"{'robot latency':>14} {'direct (median)':>16} {'bridge (median)':>16} {'overhead':>9}  "
        f"means direct/bridge"
    )
    for lat in (a.latency, 0.0):
        r = run(lat, a.calls, a.rate, a.domain)
        print(
            f"{lat * 1e3:11.0f} ms {r['direct_ms']:13.1f} ms {r['bridge_ms']:13.1f} ms "
            f"{r['overhead_ms']:6.1f} ms  "
            f"{r['direct_mean_ms']:.1f}/{r['bridge_mean_ms']:.1f} ms"
        )
    print(
        f"({a.calls} calls each, sensors at {a.rate:g} Hz: the readback waits for a message newer "
        f"than the call, "
        f"on average half a period = {500 / a.rate:.1f} ms)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
