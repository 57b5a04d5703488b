#!/usr/bin/env python3
"""ROS round-trip costs in one run: a bare Trigger, one primitive step, one skill step (ratios).

1. bare: a std_srvs/Trigger server process that answers at once; a client (persistent
   executor + spin_once, the fast pattern) in this process.
2. primitive: ``world/act/<action>`` of a world_sim process (one step + two publishes).
3. skill step: ``skills/<skill>/execute`` through the full stack (this process -> skill_server
   -> world_sim), divided by the primitive steps it took.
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

BARE_SERVER = """
import rclpy
from rclpy.executors import SingleThreadedExecutor, ExternalShutdownException
from std_srvs.srv import Trigger
rclpy.init()
n = rclpy.create_node('bench_bare', namespace='/bench')
def cb(req, res):
    res.success = True; res.message = 'ok'; return res
n.create_service(Trigger, 'bare', cb)
ex = SingleThreadedExecutor(); ex.add_node(n)
try:
    while rclpy.ok():
        ex.spin_once(timeout_sec=0.5)
except (KeyboardInterrupt, ExternalShutdownException):
    pass
finally:
    rclpy.try_shutdown()
"""


def pct(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(q * len(xs)))]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--calls", type=int, default=1000)
    ap.add_argument("--domain-id", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "48") or 48))
    ap.add_argument("--skill-calls", type=int, default=30)
    a = ap.parse_args()
    env = dict(os.environ, ROS_DOMAIN_ID=str(a.domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    os.environ.update(ROS_DOMAIN_ID=str(a.domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    devnull = subprocess.DEVNULL
    procs = [
        subprocess.Popen([sys.executable, "-c", BARE_SERVER], env=env, stdout=devnull, stderr=devnull),
        subprocess.Popen([sys.executable, "-m", "mep_ros.nodes.world_sim", "--ros-args", "-r", "__ns:=/bench",
                          "-p", "introspection:=false"], env=env, stdout=devnull, stderr=devnull),
        subprocess.Popen([sys.executable, "-m", "mep_ros.nodes.skill_server", "--ros-args", "-r", "__ns:=/bench",
                          "-p", "introspection:=false", "-p", "train_steps:=1000"], env=env, stdout=devnull,
                         stderr=devnull),
    ]
    try:
        import rclpy
        from std_srvs.srv import Trigger

        from mep_msgs_py.messages import SkillList, SkillResult
        from mep_ros.client import ServiceCaller

        rclpy.init()
        c = ServiceCaller(namespace="/bench", name="bench_client")
        for svc in ("bare", "world/describe", "skill_server/list"):
            if not c.wait_for(svc, 30):
                print(f"bench_ros: {svc} did not come up", file=sys.stderr)
                return 1
        while True:
            ok, m = c.call_json("skill_server/list", SkillList, timeout=10)
            if isinstance(m, SkillList) and m.world:
                break
            time.sleep(0.2)

        def timed(service: str, n: int) -> list[float]:
            for _ in range(20):
                c.call(service)
            out = []
            for _ in range(n):
                t0 = time.perf_counter()
                c.call(service)
                out.append(time.perf_counter() - t0)
            return out

        bare = timed("bare", a.calls)
        prim = timed("world/act/get_wood", a.calls)
        # the textbook loop, for contrast (fresh node + client, as the tutorials write it)
        node = rclpy.create_node("bench_textbook", namespace="/bench")
        cli = node.create_client(Trigger, "bare")
        cli.wait_for_service(10)
        text = []
        for _ in range(min(a.calls, 500)):
            t0 = time.perf_counter()
            fut = cli.call_async(Trigger.Request())
            rclpy.spin_until_future_complete(node, fut, timeout_sec=5)
            text.append(time.perf_counter() - t0)
        node.destroy_node()
        t0 = time.perf_counter()
        ok, _ = c.call_json("skill_server/train", timeout=300)
        train_s = time.perf_counter() - t0
        per_step, skill_calls = [], 0
        for _ in range(a.skill_calls):
            c.call("world/reset")
            t0 = time.perf_counter()
            ok, r = c.call_json("skills/stone_pickaxe_to_1/execute", SkillResult, timeout=60)
            dt = time.perf_counter() - t0
            if isinstance(r, SkillResult) and r.steps:
                per_step.append(dt / r.steps)
                skill_calls += 1
        mb, mp = statistics.median(bare), statistics.median(prim)
        print(f"bench_ros ({a.calls} calls each; medians, p99 in brackets; ROS_DOMAIN_ID={a.domain_id})")
        print(f"  bare Trigger round trip (spin_once client):   {mb * 1e3:7.3f} ms [{pct(bare, .99) * 1e3:.3f}]")
        print(f"  primitive step world/act/<action>:            {mp * 1e3:7.3f} ms [{pct(prim, .99) * 1e3:.3f}]"
              f"   ratio to bare {mp / mb:.2f}x (target <= 2x)")
        if per_step:
            ms = statistics.median(per_step)
            print(f"  skill step through the full stack (per prim): {ms * 1e3:7.3f} ms"
                  f"   ratio to bare {ms / mb:.2f}x, to primitive {ms / mp:.2f}x ({skill_calls} executions)")
        print(f"  textbook spin_until_future_complete loop:     first 100 {statistics.median(text[:100]) * 1e3:.3f} ms,"
              f" last 100 {statistics.median(text[-100:]) * 1e3:.3f} ms (ratio to bare {statistics.median(text) / mb:.1f}x)")
        print(f"  skill_server/train of 1000 steps:             {train_s:.2f} s = {train_s:.2f} ms per step incl. learning")
        c.close()
        rclpy.try_shutdown()
        return 0
    finally:
        for p in procs:
            p.send_signal(2)
        for p in procs:
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()


if __name__ == "__main__":
    sys.exit(main())
