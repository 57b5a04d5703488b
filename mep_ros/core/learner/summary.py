"""JSON-able summaries of a learner: its learned conditions and its skills with their arms."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from ..port import WorldInterface
from .preconditions import Preconditions
from .skills import Arm, Effect, Skill


def conditions_summary(
    interface: WorldInterface, conditions: Preconditions
) -> list[dict[str, Any]]:
    """Per primitive action: its learned condition (form, literals as [feature, value]) and its
    support."""
    feats = interface.features
    out = []
    for a, name in enumerate(interface.actions):
        c = conditions.condition(a)
        out.append(
            {
                "action": name,
                "form": c.form,
                "literals": [[feats[f], v] for f, v in c.literals],
                "successes": c.successes,
                "failures": c.failures,
                "errors": c.errors,
            }
        )
    return out


def snapshot(
    interface: WorldInterface,
    skills: Mapping[Effect, Skill],
    arm_names: Callable[[Arm], list[str]],
    conditions: list[dict[str, Any]],
    total_steps: int,
) -> dict[str, Any]:
    """Skills, their arms with n_s/n_t/length, the learned ``conditions`` and the totals."""
    rows = []
    for sk in skills.values():
        rows.append(
            {
                "skill": sk.name,
                "feature": interface.features[sk.effect[0]],
                "value": sk.effect[1],
                "attempts": sk.attempts,
                "successes": sk.successes,
                "retired": len(sk.retired),
                "arms": [
                    {
                        "arm": arm_names(st.arm),
                        "n_s": st.n_s,
                        "n_t": st.n_t,
                        "length": len(st.arm),
                        "initial": st.initial,
                        "model": type(st.model).__name__ if st.model is not None else "counts",
                    }
                    for st in sk.arms.values()
                ],
            }
        )
    return {
        "world": interface.name,
        "skills": rows,
        "conditions": conditions,
        "totals": {
            "skills": len(skills),
            "arms": sum(len(s.arms) for s in skills.values()),
            "retired": sum(len(s.retired) for s in skills.values()),
            "steps": total_steps,
        },
    }
