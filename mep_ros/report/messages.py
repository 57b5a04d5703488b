"""The mep messages a report reads, as plain data: a step's outcome, a library snapshot's figures
and conditions."""

from __future__ import annotations

from typing import Any


def step_outcome(effects: Any, before: list[bool], after: list[bool]) -> str:
    """``ok`` when a known effect of the step's action happened, ``noop`` when all of them held
    already, else ``failed`` (the learner's own reading of a step: its condition did not hold)."""
    if not effects:
        return "noop"
    changed = any(bool(after[f]) == bool(v) and bool(before[f]) != bool(v) for f, v in effects)
    if changed:
        return "ok"
    return "noop" if all(bool(before[f]) == bool(v) for f, v in effects) else "failed"


def snapshot_point(msg: Any) -> dict[str, Any]:
    """From a ``skill_server/library`` snapshot: arms, skills with a working arm (an arm that
    succeeded once) and the success estimate (successful arm executions over all of them)."""
    n_s = sum(int(a.n_s) for s in msg.skills for a in s.arms)
    n_t = sum(int(a.n_t) for s in msg.skills for a in s.arms)
    working = sum(1 for s in msg.skills if any(int(a.n_s) > 0 for a in s.arms))
    return {
        "arms": int(msg.n_arms),
        "working": working,
        "skills": int(msg.n_skills),
        "success": round(n_s / n_t, 4) if n_t else None,
    }


FORMS = {0: "unknown", 1: "all", 2: "any", 3: "none"}


def snapshot_conditions(msg: Any) -> list[dict[str, Any]]:
    """The learned conditions of a snapshot as rows
    :func:`mep_ros.report.conditions.learned_conditions` reads."""
    return [
        {
            "action": str(c.action),
            "form": FORMS.get(int(c.form), "unknown"),
            "literals": [[str(lit.feature), int(bool(lit.value))] for lit in c.literals],
            "successes": int(c.successes),
            "failures": int(c.failures),
        }
        for c in msg.conditions
    ]
