"""What a bag holds, summarised: ``mep bag info`` (topics, types, counts, durability) and
``mep bag report`` (goal runs, skill events, arm statistics, a learning-curve PNG).

Reads with rosbags; imports no rclpy.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Any

from mep_msgs_py import names
from mep_msgs_py.errors import MessageError
from mep_msgs_py.values import key_value_dict
from mep_ros.core.errors import BagError

from .learn import has_record, transitions_of, world_of


def bag_info(path: str) -> dict[str, Any]:
    """What ``mep bag info`` prints, as data."""
    from .reader import Bag

    with Bag(path) as b:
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
        # decodes, but its values do not fit (a forged event): counted, not fatal
        except MessageError:
            invalid[names.SKILL_SERVER_EVENTS] += 1
            return None

    from .reader import Bag

    with Bag(path) as b:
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
