"""A load client process for ``test_load.py``: seq or burst calls of ``skill_server/execute``,
records as JSON.

    python test/nodes/load_client.py --ns /r1 --mode seq --calls 25 --skills wood_to_1,stone_to_1 \
        --start-at <time.time()> --out out.json
    python test/nodes/load_client.py --ns /r1 --mode burst --calls 1000 --skills wood_to_1 --out
    out.json

``seq``: N blocking Execute calls in a row (skills in turn). ``burst``: N calls started at once with
``call_async`` (all in flight), then spun until every one is answered or the deadline passes. One
record per request (``kind`` served / busy / other / lost, ``ms``, ``answers`` = how often its
done-callback ran) and the client's gid (to match the server's service-introspection events).
``ROS_DOMAIN_ID`` comes from the environment.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any


def classify(res: Any, rec: dict[str, Any] | None = None) -> str:
    """served (the skill ran: OK or FAILED; steps and message go into ``rec``), busy (BUSY), or
    other:<code> <text>."""
    from mep_msgs.msg import Reply
    from mep_msgs_py.values import code_name

    r = res.result
    if r.reply.code in (Reply.OK, Reply.FAILED):
        if rec is not None:
            rec.update(steps=int(r.steps), message=r.reply.message)
        return "served"
    if r.reply.code == Reply.BUSY and "busy" in r.reply.message:
        return "busy"
    return f"other:{code_name(r.reply.code)} {r.reply.message[:200]}"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--ns", required=True)
    p.add_argument("--mode", choices=("seq", "burst"), default="seq")
    p.add_argument("--calls", type=int, default=25)
    p.add_argument("--skills", default="wood_to_1")
    p.add_argument("--timeout", type=float, default=60.0, help="per call (seq) / whole burst")
    p.add_argument("--start-at", type=float, default=0.0, help="time.time() to start calling at")
    p.add_argument("--out", required=True)
    a = p.parse_args(argv)

    import rclpy

    from mep_msgs.srv import Execute
    from mep_msgs_py import names
    from mep_ros.client import ServiceCaller
    from mep_ros.core.errors import CommunicationError

    skills = [s for s in a.skills.split(",") if s]
    rclpy.init(args=[])
    c = ServiceCaller(namespace=a.ns, name="load_client")
    recs: list[dict[str, Any]] = []
    try:
        svc = names.SKILL_SERVER_EXECUTE
        if not c.wait_for(Execute, svc, 20.0):
            raise SystemExit(f"load_client: {svc} not available")
        handle = c.client(Execute, svc).handle
        gid = list(handle.get_gid()) if hasattr(handle, "get_gid") else []
        while time.time() < a.start_at:
            c.spin(min(0.05, max(0.0, a.start_at - time.time())))
        t_start = time.perf_counter()
        if a.mode == "seq":
            for k in range(a.calls):
                skill = skills[k % len(skills)]
                t0 = time.perf_counter()
                rec: dict[str, Any] = {"i": k, "skill": skill}
                try:
                    rec["kind"] = classify(
                        c.call(Execute, svc, Execute.Request(skill=skill), timeout=a.timeout), rec
                    )
                    rec["answers"] = 1
                except CommunicationError as e:
                    rec["kind"], rec["answers"] = f"lost:{e}", 0
                rec["ms"] = (time.perf_counter() - t0) * 1000
                recs.append(rec)
        else:
            futs = []
            for k in range(a.calls):
                skill = skills[k % len(skills)]
                rec = {
                    "i": k,
                    "skill": skill,
                    "kind": "lost",
                    "answers": 0,
                    "t0": time.perf_counter(),
                }
                recs.append(rec)
                f = c.call_async(Execute, svc, Execute.Request(skill=skill))

                def done(fut: Any, rec: dict[str, Any] = rec) -> None:
                    rec["answers"] += 1
                    rec["ms"] = (time.perf_counter() - rec.pop("t0", t_start)) * 1000
                    rec["kind"] = classify(fut.result(), rec)

                f.add_done_callback(done)
                futs.append(f)
            end = time.monotonic() + a.timeout
            pending = list(futs)
            while pending and time.monotonic() < end:
                c.poll(
                    pending[0], 0.05
                )  # poll() spins only while the future it is given is pending
                pending = [f for f in pending if not f.done()]
            c.spin(0.3)  # a duplicate answer would arrive here (and be counted by the callback)
            for r in recs:
                r.pop("t0", None)
        wall = time.perf_counter() - t_start
    finally:
        c.close()
        rclpy.try_shutdown()
    with open(a.out, "w") as f:
        json.dump({"mode": a.mode, "records": recs, "seconds": wall, "gid": gid}, f)
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[2]))
    raise SystemExit(main())
