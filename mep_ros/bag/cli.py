"""``mep bag info|learn|report|replay|recover``: the command line of the offline tools on the typed
bags the recorder writes, and what each prints.

The tools themselves: :mod:`.summary` (info, report), :mod:`.learn`, :mod:`.replay`,
:mod:`.recover`. ``info``, ``learn`` and ``report`` read with rosbags and import no rclpy (only
``replay`` does, when it runs). Bags of the old JSON-in-String format are refused, naming the
format.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from mep_ros.core.errors import ConfigError

from .learn import learn_from_bag
from .replay import replay
from .summary import bag_info, bag_report


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``mep bag`` and its sub-commands."""
    p = sub.add_parser(
        "bag",
        help="inspect, learn from, report on, replay and recover recorded bags",
        description="Offline tools on mep bags (rosbag2 directories with MCAP files).",
    )
    bs = p.add_subparsers(dest="bag_command", metavar="<action>")
    bs.required = True

    q = bs.add_parser("info", help="topics, types, counts, QoS durability, duration")
    q.add_argument("bag", help="bag directory (with metadata.yaml) or .mcap file")
    q.add_argument("--json", action="store_true", help="print one JSON object")
    q.set_defaults(func=cmd_info)

    q = bs.add_parser("learn", help="rebuild a skill library offline from the recorded transitions")
    q.add_argument("bag")
    q.add_argument("--out", required=True, help="library file to write")
    q.add_argument("--seed", type=int, default=0, help="learner seed (default 0)")
    q.add_argument("--config", help="JSON object of MepConfig fields, e.g. '{\"gamma\": 0.3}'")
    q.add_argument(
        "--unconfirmed",
        action="store_true",
        help="a bag without the world's record (world/record): learn its world/transitions copies",
    )
    q.set_defaults(func=cmd_learn)

    q = bs.add_parser("report", help="success, steps and a learning-curve PNG")
    q.add_argument("bag")
    q.add_argument("--png", help="write the learning curve here (default <bag>/report.png)")
    q.add_argument("--json", action="store_true", help="print one JSON object")
    q.set_defaults(func=cmd_report)

    q = bs.add_parser("replay", help="republish the recorded topics with their timing and QoS")
    q.add_argument("bag")
    q.add_argument(
        "--rate", type=float, default=1.0, help="speed factor (default 1; 0 = as fast as possible)"
    )
    q.add_argument("--namespace", help="replace the recorded namespace prefix with this one")
    q.add_argument(
        "--topics", nargs="*", help="only these topics (full names; default: every mep topic)"
    )
    q.add_argument(
        "--service-events", action="store_true", help="also republish <service>/_service_event"
    )
    q.add_argument(
        "--wait",
        type=float,
        default=1.0,
        help="wait up to this many seconds for a subscriber on every topic (default 1)",
    )
    q.set_defaults(func=cmd_replay)

    q = bs.add_parser("recover", help="salvage the messages of a bag whose writer crashed")
    q.add_argument("bag", help="bag directory or .mcap/.mcap.active file")
    q.add_argument("--out", help="new bag directory (default <bag>_recovered)")
    q.set_defaults(func=cmd_recover)


def cmd_info(args: argparse.Namespace) -> int:
    info = bag_info(args.bag)
    if args.json:
        print(json.dumps(info))  # the output of a CLI command, not a ROS message
        return 0
    print(
        f"bag {info['bag']}: {info['messages']} messages over {info['duration_s']:.1f} s, "
        f"{len(info['topics'])} topics"
    )
    width = max((len(t) for t in info["topics"]), default=10)
    tw = max((len(d["type"]) for d in info["topics"].values()), default=10)
    for t, d in info["topics"].items():
        print(f"  {t:<{width}}  {d['count']:>7}  {d['type']:<{tw}}  {','.join(d['durability'])}")
    return 0


def skipped_lines(skips: dict[str, Any]) -> list[str]:
    """What did not decode, for a command's output (one line per listed message)."""
    if not skips["undecodable"]:
        return []
    lines = [
        f"  skipped {skips['undecodable']} undecodable message(s): "
        + ", ".join(f"{t} {n}" for t, n in skips["per_topic"].items())
    ]
    lines += [
        f"    {s['topic']} message {s['index']} ({s['bytes']} bytes): {s['error']}"
        for s in skips["first"]
    ]
    return lines


def cmd_learn(args: argparse.Namespace) -> int:
    cfg = None
    if args.config:
        try:
            cfg = json.loads(args.config)  # a command-line option, not a ROS message
        except ValueError as e:
            raise ConfigError(f"--config: not JSON: {e}") from e
        if not isinstance(cfg, dict):
            raise ConfigError("--config: expected a JSON object of MepConfig fields")
    from mep_ros.ros.world.admission import refusal_text

    r = learn_from_bag(args.bag, args.out, args.seed, cfg, args.unconfirmed)
    refused = (
        f" ({r['refused']} refused: {refusal_text(r['refused_by_reason'])})" if r["refused"] else ""
    )
    print(
        f"learned from {r['transitions']} transitions{refused} of world {r['world']!r}: "
        f"{r['skills']} skills, "
        f"{r['arms']} arms -> {r['out']}"
    )
    if not r["from_record"]:
        print(
            "  (unconfirmed: the bag has no world record; its world/transitions copies were "
            "learned)"
        )
    for line in skipped_lines(r["undecodable"]):
        print(line)
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    r = bag_report(args.bag, args.png)
    if args.json:
        print(json.dumps(r))  # the report of a CLI command, not a ROS message
        return 0
    rate = f"{r['success_rate']:.0%}" if r["success_rate"] is not None else "-"
    ms = f"{r['mean_steps_success']:.1f}" if r["mean_steps_success"] is not None else "-"
    print(
        f"{r['bag']}: {r['episodes']} goal runs, success {r['successes']}/{r['episodes']} "
        f"({rate}), "
        f"mean steps when successful {ms}; {r['transitions']} transitions, {r['arms_created']} "
        f"arms created"
    )
    ln = r["learnable"]
    if ln is not None:
        from mep_ros.ros.world.admission import refusal_text

        where = (
            "the world's record"
            if ln["from_record"]
            else "world/transitions (no world record: unconfirmed)"
        )
        refused = (
            f"; refused {ln['refused']} ({refusal_text(ln['refused_by_reason'])})"
            if ln["refused"]
            else ""
        )
        print(f"  learnable: {ln['transitions']} transitions of {where}{refused}")
    for line in skipped_lines(r["undecodable"]):
        print(line)
    if r["invalid"]:
        print(
            "  invalid (decoded, values out of range): "
            + ", ".join(f"{k} {v}" for k, v in r["invalid"].items())
        )
    if r["events"]:
        print("  skill events: " + ", ".join(f"{k} {v}" for k, v in r["events"].items()))
    lib = r["library"]
    if lib:
        ar = f"{lib['arm_success_rate']:.0%}" if lib["arm_success_rate"] is not None else "-"
        print(
            f"  library ({r['library_snapshots']} snapshots, last): {lib['skills']} skills, "
            f"{lib['arms']} arms, "
            f"{lib['retired']} retired, {lib['steps']} learner steps; arms ran "
            f"{lib['arm_executions']} times, "
            f"{ar} succeeded"
        )
        for s in lib["per_skill"]:
            best = f"{s['best_arm_rate']:.0%}" if s["best_arm_rate"] is not None else "-"
            print(
                f"    {s['skill']:<28} {len(s['arms']):>3} arms  {s['successes']}/{s['attempts']} "
                f"ok  "
                f"best arm {best}"
            )
    if "png" in r:
        print(f"  learning curve: {r['png']}")
    return 0


def cmd_replay(args: argparse.Namespace) -> int:
    counts = replay(
        args.bag, args.rate, args.namespace, args.topics, args.service_events, args.wait
    )
    total = sum(counts.values())
    print(f"replayed {total} messages on {len(counts)} topics")
    for t, n in sorted(counts.items()):
        print(f"  {t}: {n}")
    return 0


def cmd_recover(args: argparse.Namespace) -> int:
    from .recover import recover

    r = recover(args.bag, args.out)
    for f in r.files:
        state = "complete" if f.complete else f"cut short ({f.error})"
        bad = f", {f.undecodable} undecodable left out" if f.undecodable else ""
        print(f"  {f.path}: {f.messages} messages{bad}, {state}")
        for topic, i, why in f.skipped:
            print(f"    left out {topic} message {i}: {why}")
    bad = f" ({r.undecodable} undecodable left out)" if r.undecodable else ""
    print(f"recovered {r.messages} messages{bad} into {r.out}")
    return 0 if r.messages else 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(1)
