"""A tiny rclpy program for network tests: talk/listen on a mep_msgs/State topic, serve/call a
mep_msgs/Act service.

Roles (one JSON line with the measurements on stdout at the end):
- ``talk``: publish ``net/state`` at 50 Hz until ended.
- ``listen COUNT``: wait for ``COUNT`` messages; report the time to the first one (discovery) and
  the gaps.
- ``serve``: answer ``net/act`` (the reply's transition echoes the requested action) until ended.
- ``call N TIMEOUT``: wait for ``net/act``, then make ``N`` calls one after another, each with
  ``TIMEOUT`` seconds; report discovery time, every round-trip time and the failures.
Every waiting loop is bounded (``MEP_PEER_DEADLINE`` seconds, 60 by default).
"""

from __future__ import annotations

import json
import os
import sys
import time


def main(argv: list[str]) -> int:
    t_start = time.monotonic()
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from mep_msgs.msg import State
    from mep_msgs.srv import Act

    deadline = t_start + float(os.environ.get("MEP_PEER_DEADLINE", "60"))
    role = argv[0]
    rclpy.init(args=[])
    node = rclpy.create_node(f"peer_{role}_{os.getpid()}")
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    t_init = time.monotonic()
    out: dict = {"role": role, "host": os.uname().nodename, "init_s": t_init - t_start}
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    try:
        if role == "talk":
            pub = node.create_publisher(State, "net/state", qos)
            seq = [0]

            def tick() -> None:
                seq[0] += 1
                pub.publish(State(world="net", seq=seq[0], values=[True, False]))

            node.create_timer(0.02, tick)
            while rclpy.ok() and time.monotonic() < deadline:
                ex.spin_once(timeout_sec=0.1)
        elif role == "listen":
            want = int(argv[1])
            got: list[tuple[float, int]] = []
            node.create_subscription(
                State, "net/state", lambda m: got.append((time.monotonic(), m.seq)), qos
            )
            while len(got) < want and time.monotonic() < deadline:
                ex.spin_once(timeout_sec=0.1)
            out.update(
                received=len(got),
                discovery_s=(got[0][0] - t_init) if got else None,
                seqs_in_order=[s for _, s in got] == sorted(s for _, s in got),
            )
        elif role == "serve":

            def act(req: Act.Request, resp: Act.Response) -> Act.Response:
                resp.transition.action = req.action
                return resp

            node.create_service(Act, "net/act", act)
            while rclpy.ok() and time.monotonic() < deadline:
                ex.spin_once(timeout_sec=0.1)
        elif role == "call":
            n, timeout = int(argv[1]), float(argv[2])
            cli = node.create_client(Act, "net/act")
            while not cli.service_is_ready() and time.monotonic() < deadline:
                ex.spin_once(timeout_sec=0.02)
            out["discovery_s"] = time.monotonic() - t_init if cli.service_is_ready() else None
            rtts: list[float] = []
            failures = 0
            for i in range(n if out["discovery_s"] is not None else 0):
                t0 = time.monotonic()
                fut = cli.call_async(Act.Request(action=f"a{i}"))
                ex.spin_until_future_complete(fut, timeout_sec=timeout)
                if (
                    fut.done()
                    and fut.result() is not None
                    and fut.result().transition.action == f"a{i}"
                ):
                    rtts.append(time.monotonic() - t0)
                else:
                    cli.remove_pending_request(fut)
                    failures += 1
                if time.monotonic() > deadline:
                    break
            out.update(rtts=rtts, failures=failures)
        else:
            raise SystemExit(f"unknown role {role!r}")
    finally:
        print(json.dumps(out), flush=True)
        ex.shutdown(timeout_sec=1)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
