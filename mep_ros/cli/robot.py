"""``mep robot check FILE``: validate a robot file, list what it uses and whether that is up, read
the state once."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence

from ..core.errors import MepError
from ..core.robot_file import load_robot
from ..core.robot_spec import RobotSpec


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``mep robot``."""
    p = sub.add_parser(
        "robot",
        help="robot files: check one against the running robot",
        description="Robot files (docs/robot.md): an existing robot's topics, services and actions "
        "as an MEP world.",
    )
    rsub = p.add_subparsers(dest="robot_command", metavar="<robot command>")
    rsub.required = True
    c = rsub.add_parser(
        "check",
        help="validate a robot file, list what it uses and whether it is up, read the state",
        description="Validate FILE (types imported by name, field paths, constants), list the "
        "topics, services and actions the bridge will use and whether they are up now, "
        "and read the robot's state once. Exit 0 when the file is valid and everything "
        "is up, 1 otherwise.",
    )
    c.add_argument("file", help="the robot file (YAML)")
    c.add_argument(
        "--namespace",
        default="",
        help="namespace the robot's relative names resolve in (default: /)",
    )
    c.add_argument(
        "--wait", type=float, default=3.0, help="seconds to wait for the robot (default 3)"
    )
    c.add_argument("--offline", action="store_true", help="only validate the file (no ROS)")
    c.set_defaults(func=cmd_check)


def _summary(spec: RobotSpec) -> list[str]:
    out = [
        (
            f"robot {spec.name!r} ({spec.source}): {len(spec.features)} features, "
            f"{len(spec.actions)} actions, "
            f"episode_length {spec.episode_length}, goal {dict(spec.goal)}"
        )
    ]
    t = spec.training
    out.append(
        f"  training: {t.steps} steps"
        + (" at most (until learned)" if t.until_learned else "")
        + (f" or {t.minutes:g} min" if t.minutes else "")
        + f", {t.episodes} evaluation episodes"
        + f", learner {t.variant or 'the skill server default (mep_plus)'}"
    )
    if spec.reset.none:
        out.append("  reset: none (training runs without resets)")
    elif spec.reset.call is not None:
        out.append(
            f"  reset: {spec.reset.call.kind} {spec.reset.call.name} ({spec.reset.call.type})"
        )
    else:
        out.append(
            f"  reset: actions {', '.join(spec.actions[i].name for i in spec.reset.actions)}"
        )
    for a in spec.actions:
        eff = ", ".join(f"{spec.features[f].name}={v}" for f, v in a.effects)
        guard = f"  allowed: {a.allowed_text}" if a.allowed_text else ""
        out.append(
            f"  action {a.name}: {a.call.kind} {a.call.name} ({a.call.type}) -> {eff}{guard}"
        )
    return out


def cmd_check(args: argparse.Namespace) -> int:
    spec = load_robot(args.file)
    # through ros.robot: it needs rclpy, so a missing ROS 2 install is told here (or tolerated by
    # --offline)
    try:
        from ..ros.robot.resolve import resolve
    except ImportError as e:
        if not args.offline:
            raise MepError(
                f"the ROS 2 wheels are not importable ({e}); use --offline to only validate"
            ) from None
        resolve = None
    if resolve is not None:
        resolve(spec)  # type imports, field paths, constants
    print("\n".join(_summary(spec)))
    print("file OK")
    if args.offline:
        return 0
    return _check_live(spec, args.namespace, float(args.wait))


def _check_live(spec: RobotSpec, namespace: str, wait: float) -> int:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from ..ros.robot.link import RobotLink
    from ..ros.robot.resolve import resolve

    ctx = rclpy.Context()
    rclpy.init(args=[], context=ctx)
    node = Node("mep_robot_check", namespace=namespace or "/", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    try:
        link = RobotLink(node, resolve(spec))
        calls = spec.calls()
        end = time.monotonic() + wait
        while time.monotonic() < end and (link.stale() or not all(link.ready(c) for c in calls)):
            ex.spin_once(timeout_sec=0.05)
        problems = 0
        print("topics:")
        for topic, typ in spec.topics():
            full = node.resolve_topic_name(topic)
            pubs = node.count_publishers(full)
            feats = [f for f in spec.features if f.topic == topic]
            got = all(link.board.stamps[spec.features.index(f)] is not None for f in feats)
            status = "up" if got else ("no message yet" if pubs else "no publisher")
            problems += status != "up"
            print(f"  {full:32s} {typ:30s} {pubs} publisher(s)  {status}")
        print("services and actions:")
        for c in calls:
            up = link.ready(c)
            problems += not up
            full = (
                node.resolve_service_name(c.name)
                if c.kind == "service"
                else node.resolve_topic_name(c.name)
            )
            print(f"  {c.kind:7s} {full:24s} {c.type:30s} {'up' if up else 'DOWN'}")
        print("state:")
        stale = {s.split("'")[1]: s for s in link.stale()}
        bits = link.state()
        for i, f in enumerate(spec.features):
            shown = (
                f"unknown ({stale[f.name].split(': ', 1)[1]})"
                if f.name in stale
                else str((bits >> i) & 1)
            )
            print(f"  {f.name:20s} {shown:8s} from {f.topic} {f.field_text} {f.predicate}")
        if problems or stale:
            print(f"not ready: {problems} topic(s)/call(s) not up, {len(stale)} feature(s) unknown")
            return 1
        print("robot ready")
        return 0
    finally:
        ex.shutdown(timeout_sec=1)
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m mep_ros.cli.robot check FILE`` (the same as ``mep robot check FILE``)."""
    parser = argparse.ArgumentParser(prog="mep")
    register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["robot", *(sys.argv[1:] if argv is None else argv)])
    try:
        return int(args.func(args) or 0)
    except MepError as e:
        print(f"mep robot: error: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
