"""``mep bag info|learn|report|replay|recover``: offline tools on the typed bags the recorder
writes.

``info``, ``learn`` and ``report`` read with rosbags and import no rclpy (only ``replay`` does,
when it runs). Bags of the old JSON-in-String format are refused, naming the format.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Any

from mep_msgs_py import names
from mep_msgs_py.errors import MessageError
from mep_msgs_py.values import key_value_dict
from mep_ros.core.errors import BagError, ConfigError

from .types import WORLD_RECORD, suffix_of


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


def _open(path: str) -> Any:
    from .reader import Bag

    return Bag(path)


# ------------------------------------------------------------------------------------ info
def bag_info(path: str) -> dict[str, Any]:
    """What ``mep bag info`` prints, as data."""
    with _open(path) as b:
        topics = b.topics()
        return {
            "bag": str(path),
            "messages": b.message_count(),
            "duration_s": round(b.duration_ns() / 1e9, 3),
            "topics": {
                t: {"type": d["type"], "count": d["count"], "durability": sorted(d["durability"])}
                for t, d in sorted(topics.items())
            },
        }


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


# ------------------------------------------------------------------------------------ learn
def world_of(b: Any) -> tuple[Any, Any]:
    """``(WorldInterface, message)`` of the recorded ``world/description`` (the last one;
    validated)."""
    from mep_ros.ros.world.messages import interface_of

    last = None
    for _t, msg in b.mep(names.WORLD_DESCRIPTION):
        last = msg
    if last is None:
        raise BagError(
            f"{b.path}: no world/description message recorded; cannot tell which world it is"
        )
    try:
        return interface_of(last), last
    except MessageError as e:
        raise BagError(f"{b.path}: the recorded world/description is not valid: {e}") from e


def has_record(b: Any) -> bool:
    """Whether bag ``b`` holds a world's record (``world/record`` with at least one message)."""
    return any(suffix_of(c.topic) == WORLD_RECORD and c.msgcount for c in b.connections)


def transitions_of(b: Any, iface: Any, unconfirmed: bool = False) -> tuple[list[Any], Any]:
    """What a learner takes of the recorded transitions of world ``iface``, by the live intake's
    rules (:mod:`mep_ros.ros.world.admission`): the world's record (``world/record``, its history as
    the recorder copied it), each (session, seq) once, in seq order; the topic copies
    (``world/transitions``) only judged against it. Returns the steps and the
    :class:`~mep_ros.ros.world.admission.OfflineIntake` (its counts).

    A bag without a world record (recorded before the recorder copied it, with
    ``world_record:=false``, or of a world whose history never answered) is refused unless
    ``unconfirmed``: then its topic copies stand for the record, the copies of a (session, seq) that
    disagree refused."""
    from mep_ros.ros.world.admission import OfflineIntake

    intake = OfflineIntake(iface)
    if has_record(b):
        for _t, (msg, data) in b.mep(WORLD_RECORD, raw=True):
            intake.record(msg, len(data))
        for _t, (msg, data) in b.mep(names.WORLD_TRANSITIONS, raw=True):
            intake.copy(msg, len(data))
    elif unconfirmed:
        for _t, (msg, data) in b.mep(names.WORLD_TRANSITIONS, raw=True):
            intake.record(msg, len(data))
    else:
        raise BagError(
            f"{b.path}: no {WORLD_RECORD} in the bag (the world's own record, which the recorder copies "
            f"from its world/history): its {names.WORLD_TRANSITIONS} copies are hints nobody confirmed; "
            "pass --unconfirmed to learn them anyway (copies of one seq that disagree are refused)"
        )
    return intake.steps(), intake


def learn_from_bag(
    path: str,
    out: str,
    seed: int = 0,
    config: dict[str, Any] | None = None,
    unconfirmed: bool = False,
) -> dict[str, Any]:
    """Rebuild a library from a bag's transitions (learning from someone else's log); save it to
    ``out``."""
    from mep_ros.core.learner import MepAgent, MepConfig, save_library

    with _open(path) as b:
        iface, _desc = world_of(b)
        steps, intake = transitions_of(b, iface, unconfirmed)
        skips = b.skips()
        confirmed = has_record(b)
    agent = MepAgent(iface, MepConfig.from_dict(config or {}), seed=seed)
    t0 = time.perf_counter()
    for st in steps:
        agent.observe(st.before, st.action, st.after)
    save_library(agent, out)
    snap = agent.snapshot()
    return {
        "world": iface.name,
        "transitions": len(steps),
        "refused": sum(intake.refused.values()),
        "refused_by_reason": dict(intake.refused),
        "confirmed_copies": intake.confirmed,
        "from_record": confirmed,
        "undecodable": skips,
        "skills": len(agent.skill_names()),
        "arms": snap.get("totals", {}).get("arms"),
        "seconds": round(time.perf_counter() - t0, 3),
        "out": out,
    }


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
        f"learned from {r['transitions']} transitions{refused} of world {r['world']!r}: {r['skills']} skills, "
        f"{r['arms']} arms -> {r['out']}"
    )
    if not r["from_record"]:
        print(
            "  (unconfirmed: the bag has no world record; its world/transitions copies were learned)"
        )
    for line in skipped_lines(r["undecodable"]):
        print(line)
    return 0


# ------------------------------------------------------------------------------------ report
def _goal_run(r: Any) -> dict[str, Any]:
    return {
        "success": bool(r.success),
        "steps": int(r.steps),
        "budget": int(r.budget),
        "attempts": int(r.attempts),
        "skills": [str(s) for s in r.skills],
        "cancelled": bool(r.cancelled),
        "code": int(r.reply.code),
        "message": str(r.reply.message),
        "seconds": round(float(r.seconds), 4),
        "run": int(r.run),
    }


def _library(snap: Any) -> dict[str, Any]:
    skills = []
    for s in snap.skills:
        arms = [
            {
                "arm": [str(x) for x in a.elements],
                "n_s": int(a.n_s),
                "n_t": int(a.n_t),
                "length": int(a.length),
                "initial": bool(a.initial),
                "model": str(a.model),
            }
            for a in s.arms
        ]
        skills.append(
            {
                "skill": str(s.name),
                "attempts": int(s.attempts),
                "successes": int(s.successes),
                "retired": int(s.retired),
                "arms": arms,
                "best_arm_rate": max((a["n_s"] / a["n_t"] for a in arms if a["n_t"]), default=None),
            }
        )
    n_t = sum(a["n_t"] for s in skills for a in s["arms"])
    n_s = sum(a["n_s"] for s in skills for a in s["arms"])
    return {
        "world": str(snap.world),
        "skills": int(snap.n_skills),
        "arms": int(snap.n_arms),
        "retired": int(snap.n_retired),
        "steps": int(snap.steps),
        "observations": int(snap.observations),
        "arm_executions": n_t,
        "arm_successes": n_s,
        "arm_success_rate": (n_s / n_t) if n_t else None,
        "conditions": len(snap.conditions),
        "per_skill": skills,
    }


def bag_report(path: str, png: str | None = None) -> dict[str, Any]:
    """Skill events, goal results and arm statistics (last library snapshot) of a bag, and a PNG."""
    invalid: Counter[str] = Counter()

    def event(t: int, m: Any) -> Any:
        try:
            return (t, str(m.event), str(m.skill), key_value_dict(m.data))
        except (
            MessageError
        ):  # decodes, but its values do not fit (a forged event): counted, not fatal
            invalid[names.SKILL_SERVER_EVENTS] += 1
            return None

    with _open(path) as b:
        results = [(t, m) for t, m in b.mep(names.GOAL_EXECUTOR_RESULT)]
        events = [
            e for e in (event(t, m) for t, m in b.mep(names.SKILL_SERVER_EVENTS)) if e is not None
        ]
        snaps = [m for _t, m in b.mep(names.SKILL_SERVER_LIBRARY)]
        n_trans = sum(1 for _ in b.mep(names.WORLD_TRANSITIONS))
        learnable = None
        try:
            iface, _desc = world_of(b)
            learned, intake = transitions_of(b, iface, unconfirmed=True)
            learnable = {
                "from_record": has_record(b),
                "transitions": len(learned),
                "refused": sum(intake.refused.values()),
                "refused_by_reason": dict(intake.refused),
                "confirmed_copies": intake.confirmed,
            }
        except BagError:  # no (valid) world description: nothing to judge the transitions by
            pass
        skips = b.skips()
        first = min([t for t, *_ in events] + [t for t, _ in results], default=0)
    runs = [_goal_run(m) for _t, m in results]
    wins = sum(1 for r in runs if r["success"])
    steps = [r["steps"] for r in runs if r["success"]]
    by_kind = Counter(e for _t, e, _s, _d in events)
    executed = [(s, d) for _t, e, s, d in events if e == "skill_executed"]
    per_skill: dict[str, dict[str, int]] = {}
    for s, d in executed:
        row = per_skill.setdefault(s, {"executions": 0, "successes": 0})
        row["executions"] += 1
        row["successes"] += d.get("success", "").lower() in ("true", "1")
    created = [t for t, e, _s, _d in events if e == "arm_created"]
    rep = {
        "bag": str(path),
        "episodes": len(runs),
        "successes": wins,
        "success_rate": (wins / len(runs)) if runs else None,
        "mean_steps_success": (sum(steps) / len(steps)) if steps else None,
        "transitions": n_trans,
        "arms_created": len(created),
        "events": dict(sorted(by_kind.items())),
        "skill_executions": per_skill,
        "runs": runs,
        "library": _library(snaps[-1]) if snaps else None,
        "library_snapshots": len(snaps),
        "learnable": learnable,
        "undecodable": skips,
        "invalid": dict(invalid),
    }
    out = (
        Path(png)
        if png
        else (Path(path) / "report.png" if Path(path).is_dir() else Path(str(path) + ".png"))
    )
    try:
        _plot(out, [(t - first) / 1e9 for t in created], runs)
        rep["png"] = str(out)
    except Exception as e:  # the numbers still count
        rep["png_error"] = str(e)
    return rep


def _plot(out: Path, created_s: list[float], runs: list[dict[str, Any]]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.5))
    if created_s:
        a1.plot(created_s, range(1, len(created_s) + 1), label="arms created")
    a1.set_xlabel("time since the first event (s)")
    a1.set_ylabel("arms created (cumulative)")
    a1.set_title("learning: arms created")
    if runs:
        rate, k = [], 0
        for i, r in enumerate(runs):
            k += bool(r["success"])
            rate.append(k / (i + 1))
        a2.bar(
            range(len(runs)),
            [r["steps"] for r in runs],
            color=["tab:green" if r["success"] else "tab:red" for r in runs],
        )
        a3 = a2.twinx()
        a3.plot(range(len(runs)), rate, "k-o")
        a3.set_ylim(0, 1.05)
        a3.set_ylabel("success rate so far")
    a2.set_xlabel("goal run")
    a2.set_ylabel("steps")
    a2.set_title("evaluation")
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)


def cmd_report(args: argparse.Namespace) -> int:
    r = bag_report(args.bag, args.png)
    if args.json:
        print(json.dumps(r))  # the report of a CLI command, not a ROS message
        return 0
    rate = f"{r['success_rate']:.0%}" if r["success_rate"] is not None else "-"
    ms = f"{r['mean_steps_success']:.1f}" if r["mean_steps_success"] is not None else "-"
    print(
        f"{r['bag']}: {r['episodes']} goal runs, success {r['successes']}/{r['episodes']} ({rate}), "
        f"mean steps when successful {ms}; {r['transitions']} transitions, {r['arms_created']} arms created"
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
            f"  library ({r['library_snapshots']} snapshots, last): {lib['skills']} skills, {lib['arms']} arms, "
            f"{lib['retired']} retired, {lib['steps']} learner steps; arms ran {lib['arm_executions']} times, "
            f"{ar} succeeded"
        )
        for s in lib["per_skill"]:
            best = f"{s['best_arm_rate']:.0%}" if s["best_arm_rate"] is not None else "-"
            print(
                f"    {s['skill']:<28} {len(s['arms']):>3} arms  {s['successes']}/{s['attempts']} ok  "
                f"best arm {best}"
            )
    if "png" in r:
        print(f"  learning curve: {r['png']}")
    return 0


# ------------------------------------------------------------------------------------ replay
def _qos_profile(q: Any) -> Any:
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL
        if q.history.name.lower() == "keep_all"
        else HistoryPolicy.KEEP_LAST,
        depth=max(int(q.depth), 1)
        if q.durability.name.lower() == "transient_local"
        else max(int(q.depth), 1000),
        reliability=(
            ReliabilityPolicy.BEST_EFFORT
            if q.reliability.name.lower() == "best_effort"
            else ReliabilityPolicy.RELIABLE
        ),
        durability=(
            DurabilityPolicy.TRANSIENT_LOCAL
            if q.durability.name.lower() == "transient_local"
            else DurabilityPolicy.VOLATILE
        ),
    )


def replay(
    path: str,
    rate: float = 1.0,
    namespace: str | None = None,
    topics: list[str] | None = None,
    service_events: bool = False,
    wait: float = 1.0,
    context: Any = None,
) -> dict[str, Any]:
    """Republish a bag's topics (raw CDR) with the recorded QoS and timing; returns counts per
    topic."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from mep_ros.bag.types import message_class as get_message

    own = context is None
    if own:
        context = rclpy.Context()
        rclpy.init(context=context, args=[])
    node = rclpy.create_node("mep_bag_replay", context=context, use_global_arguments=False)
    ex = SingleThreadedExecutor(context=context)
    ex.add_node(node)
    counts: dict[str, int] = {}
    try:
        with _open(path) as b:
            conns = [
                c
                for c in b.connections
                if (topics is None or c.topic in topics)
                and (service_events or not c.topic.endswith("/_service_event"))
                and (topics is not None or "/_action/" not in c.topic)
                and not c.topic.endswith("/recorder/status")
                and (topics is not None or suffix_of(c.topic) != WORLD_RECORD)
            ]
            if not conns:
                raise BagError(f"{path}: nothing to replay")
            prefix = _common_prefix([c.topic for c in conns])
            pubs: dict[str, Any] = {}
            for c in conns:
                out = c.topic
                if namespace is not None and prefix and out.startswith(prefix + "/"):
                    out = namespace.rstrip("/") + out[len(prefix) :]
                qos = (
                    c.ext.offered_qos_profiles[0]
                    if getattr(c.ext, "offered_qos_profiles", None)
                    else None
                )
                prof = _qos_profile(qos) if qos is not None else 10
                pubs[c.topic] = (node.create_publisher(get_message(c.msgtype), out, prof), out)
                counts[out] = 0
            end = time.monotonic() + wait  # until every topic has a subscriber, or wait seconds
            while time.monotonic() < end and not all(
                p.get_subscription_count() for p, _o in pubs.values()
            ):
                ex.spin_once(timeout_sec=0.05)
            start_wall = time.monotonic()
            first = None
            for topic, _type, t, raw in b.messages([c.topic for c in conns]):
                if first is None:
                    first = t
                if rate > 0:
                    due = start_wall + (t - first) / 1e9 / rate
                    while (left := due - time.monotonic()) > 0:
                        ex.spin_once(timeout_sec=min(left, 0.05))
                pub, out = pubs[topic]
                pub.publish(raw)
                counts[out] += 1
            end = time.monotonic() + 0.5
            while time.monotonic() < end:
                ex.spin_once(timeout_sec=0.05)
    finally:
        ex.shutdown(timeout_sec=1.0)
        node.destroy_node()
        if own:
            rclpy.try_shutdown(context=context)
    return counts


def _common_prefix(topics: list[str]) -> str:
    parts = [t.split("/")[1:2] for t in topics]
    first = {p[0] for p in parts if p}
    return "/" + first.pop() if len(first) == 1 else ""


def cmd_replay(args: argparse.Namespace) -> int:
    counts = replay(
        args.bag, args.rate, args.namespace, args.topics, args.service_events, args.wait
    )
    total = sum(counts.values())
    print(f"replayed {total} messages on {len(counts)} topics")
    for t, n in sorted(counts.items()):
        print(f"  {t}: {n}")
    return 0


# ------------------------------------------------------------------------------------ recover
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
