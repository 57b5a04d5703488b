#!/usr/bin/env python3
"""ROS round-trip costs in one run: a bare typed service, one primitive step, one skill step
(ratios).

1. bare: a ``mep_msgs/srv/Act`` server process that answers at once (the world's own request
   and response types, so the ratio isolates the world's work); a client (persistent executor +
   spin_once, the fast pattern) in this process.
2. primitive: ``world/act`` of a world_sim process (one step, two typed publishes).
3. skill step: ``skill_server/execute`` (service) and ``skill_server/execute_skill`` (action, at the
   default ``feedback_period`` of 50 ms and at 0 = a feedback after every step) through the full
   stack (this process -> skill_server -> world_sim), divided by the primitive steps taken; the
   three interleaved on the same skill.
Also the textbook ``spin_until_future_complete`` loop for contrast (grows with the call count).

Usage: scripts/bench_ros.py [--calls 1000] [--domain-id 48]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from benchkit import node_command, pct, stop

BARE_SERVER = """
import rclpy
from rclpy.executors import SingleThreadedExecutor, ExternalShutdownException
from mep_msgs.srv import Act
rclpy.init()
n = rclpy.create_node('bench_bare', namespace='/bench')
def cb(req, res):
    return res
n.create_service(Act, 'bare', cb)
ex = SingleThreadedExecutor(); ex.add_node(n)
try:
    while rclpy.ok():
        ex.spin_once(timeout_sec=0.5)
except (KeyboardInterrupt, ExternalShutdownException):
    pass
finally:
    rclpy.try_shutdown()
"""


def set_feedback_period(c, value: float) -> None:
    """Set the skill server's dynamic ``feedback_period`` (rcl_interfaces/SetParameters)."""
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    req = SetParameters.Request(
        parameters=[Parameter("feedback_period", value=value).to_parameter_msg()]
    )
    if (
        not c.call(SetParameters, "skill_server/set_parameters", req, timeout=10)
        .results[0]
        .successful
    ):
        raise SystemExit("bench_ros: could not set skill_server feedback_period")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--calls", type=int, default=1000)
    ap.add_argument(
        "--domain-id", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "48") or 48)
    )
    ap.add_argument("--skill-calls", type=int, default=30)
    a = ap.parse_args()
    env = dict(
        os.environ, ROS_DOMAIN_ID=str(a.domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST"
    )
    os.environ.update(ROS_DOMAIN_ID=str(a.domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    devnull = subprocess.DEVNULL
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", BARE_SERVER], env=env, stdout=devnull, stderr=devnull
        ),
        subprocess.Popen(
            node_command("world_sim", "/bench", ["introspection:=false"]),
            env=env,
            stdout=devnull,
            stderr=devnull,
        ),
        subprocess.Popen(
            node_command("skill_server", "/bench", ["introspection:=false", "train_steps:=1000"]),
            env=env,
            stdout=devnull,
            stderr=devnull,
        ),
    ]
    try:
        import rclpy

        from mep_msgs.srv import Act, Describe, Execute, ListSkills, Reset, Train
        from mep_ros.client import SERVICE_QOS, ServiceCaller, SkillClient

        rclpy.init()
        c = ServiceCaller(namespace="/bench", name="bench_client")
        for srv, svc in (
            (Act, "bare"),
            (Describe, "world/describe"),
            (ListSkills, "skill_server/list"),
        ):
            if not c.wait_for(srv, svc, 30):
                print(f"bench_ros: {svc} did not come up", file=sys.stderr)
                return 1
        while not c.call(ListSkills, "skill_server/list", timeout=10).list.world:
            c.spin(0.2)
        req = Act.Request(action="get_wood")

        def timed(service: str, n: int) -> list[float]:
            for _ in range(20):
                c.call(Act, service, req)
            out = []
            for _ in range(n):
                t0 = time.perf_counter()
                c.call(Act, service, req)
                out.append(time.perf_counter() - t0)
            return out

        bare = timed("bare", a.calls)
        prim = timed("world/act", a.calls)
        # the textbook loop, for contrast (fresh node + client, as the tutorials write it)
        node = rclpy.create_node("bench_textbook", namespace="/bench")
        cli = node.create_client(Act, "bare", qos_profile=SERVICE_QOS)
        cli.wait_for_service(10)
        text = []
        for _ in range(min(a.calls, 500)):
            t0 = time.perf_counter()
            fut = cli.call_async(req)
            rclpy.spin_until_future_complete(node, fut, timeout_sec=5)
            text.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        c.call(Train, "skill_server/train", Train.Request(steps=3000), timeout=300)
        train_s = time.perf_counter() - t0
        skills = SkillClient(node)
        via: dict[str, list[float]] = {"service": [], "action": [], "action0": []}
        feedbacks = {"action": 0, "action0": 0}
        for k in range(3 * a.skill_calls):  # interleaved: the three ways see the same machine load
            kind = ("service", "action", "action0")[k % 3]
            if kind != "service":  # the default feedback period, then a feedback after every step
                set_feedback_period(c, 0.05 if kind == "action" else 0.0)
            c.call(Reset, "world/reset")
            t0 = time.perf_counter()
            if kind == "service":
                r = skills.execute("necklace_to_1", mode=Execute.Request.GREEDY, timeout=60)
            else:
                fb = []
                r = skills.execute(
                    "necklace_to_1", mode=Execute.Request.GREEDY, timeout=60, feedback_cb=fb.append
                )
                feedbacks[kind] += len(fb)
            dt = time.perf_counter() - t0
            if r.steps:
                via[kind].append(dt / r.steps)
        skills.close()
        node.destroy_node()
        mb, mp = statistics.median(bare), statistics.median(prim)
        print(
            f"bench_ros ({a.calls} calls each; medians, p99 in brackets; "
            f"ROS_DOMAIN_ID={a.domain_id})"
        )
        print(
            f"  bare typed service round trip (mep_msgs/Act): {mb * 1e3:7.3f} ms "
            f"[{pct(bare, 0.99) * 1e3:.3f}]"
        )
        print(
            f"  primitive step world/act:                     {mp * 1e3:7.3f} ms "
            f"[{pct(prim, 0.99) * 1e3:.3f}]"
            f"   ratio to bare {mp / mb:.2f}x (target <= 2x)"
        )
        if via["service"] and via["action"]:
            ms, ma = statistics.median(via["service"]), statistics.median(via["action"])
            print(
                f"  skill step via skill_server/execute:          {ms * 1e3:7.3f} ms per "
                f"primitive step"
                f"   ratio to primitive {ms / mp:.2f}x ({len(via['service'])} executions)"
            )
            m0 = statistics.median(via["action0"])
            print(
                f"  skill step via action execute_skill:          {ma * 1e3:7.3f} ms per "
                f"primitive step"
                f"   ratio to the service {ma / ms:.2f}x (target <= 1.2x; feedback_period 50 ms: "
                f"{feedbacks['action']} feedbacks)"
            )
            print(
                f"  the same, a feedback after every step:        {m0 * 1e3:7.3f} ms per "
                f"primitive step"
                f"   ratio to the service {m0 / ms:.2f}x (feedback_period 0: "
                f"{feedbacks['action0']} feedbacks)"
            )
        print(
            f"  textbook spin_until_future_complete loop:     first 100 "
            f"{statistics.median(text[:100]) * 1e3:.3f} ms,"
            f" last 100 {statistics.median(text[-100:]) * 1e3:.3f} ms (ratio to bare "
            f"{statistics.median(text) / mb:.1f}x)"
        )
        print(
            f"  skill_server/train of 3000 steps:             {train_s:.2f} s = {train_s / 3:.2f} "
            f"ms per step incl. learning"
        )
        c.close()
        rclpy.try_shutdown()
        return 0
    finally:
        stop(procs, 10)


if __name__ == "__main__":
    sys.exit(main())
