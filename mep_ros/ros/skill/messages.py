"""Skill server messages of core values: results, feedback, proposals, snapshots, train reports,
events.

The world's messages (description, state, transition) are :mod:`mep_ros.ros.world.messages`.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

from mep_msgs.action import ExecuteSkill
from mep_msgs.msg import (
    ArmScore,
    ArmStats,
    Condition,
    Feedback,
    GoalResult,
    LibrarySnapshot,
    Proposal,
    SkillEvent,
    SkillResult,
    SkillStats,
    TrainReport,
)
from mep_msgs.srv import Train
from mep_msgs_py.errors import MessageError
from mep_msgs_py.values import (
    MAX_TEXT,
    bits_to_values,
    feature_values,
    key_values,
    reply,
    stamp,
    true_names,
)
from mep_ros.core.learner import results
from mep_ros.core.model_plan import PLAN_SUPPORT, planned_condition
from mep_ros.core.port import WorldInterface


def skill_result_msg(
    r: Any, iface: WorldInterface, budget: int, seconds: float, code: int | None = None
) -> SkillResult:
    """A ``SkillResult`` of the learner's execution result (``code``: of the error that stopped
    it)."""
    n = iface.n_features
    if code is None:
        code = 0 if r.success else 9 if r.cancelled else 10  # Reply.OK, CANCELLED, FAILED
    return SkillResult(
        reply=reply(code, str(r.message)),
        skill=str(r.skill),
        success=bool(r.success),
        steps=int(r.steps),
        budget=int(budget),
        arm=[str(x) for x in r.arm],
        cancelled=bool(r.cancelled),
        seconds=float(seconds),
        start_state=bits_to_values(int(r.start_state), n),
        end_state=bits_to_values(int(r.end_state), n),
    )


def step_feedback_msg(f: Any, n_features: int) -> ExecuteSkill.Feedback:
    """An ``execute_skill`` feedback of a :class:`~mep_ros.ros.skill.values.StepFeedback`."""
    return ExecuteSkill.Feedback(
        steps_done=int(f.steps_done),
        budget=int(f.budget),
        action=f.action,
        element=f.element,
        arm=list(f.arm),
        state=bits_to_values(f.state, n_features),
    )


def feedback_msg(source: str, kind: str, done: int, total: int, message: str = "") -> Feedback:
    """A ``Feedback`` of a node's progress (the message clipped to 1,000 characters)."""
    return Feedback(
        stamp=stamp(),
        source=source,
        kind=kind,
        done=int(done),
        total=int(total),
        message=message[:1000],
    )


def refused_skill(skill: str, code: int, message: str, budget: int = 0) -> SkillResult:
    """A ``SkillResult`` of a refused request (nothing ran)."""
    return SkillResult(
        reply=reply(code, message), skill=_clip(skill), success=False, budget=int(budget)
    )


def refused_goal(
    code: int, message: str, goal: Any = (), budget: int = 0, run: int = 0
) -> GoalResult:
    """A ``GoalResult`` of a refused request (nothing ran)."""
    return GoalResult(
        reply=reply(code, message), goal=list(goal), success=False, budget=int(budget), run=int(run)
    )


def _clip(text: Any) -> str:
    s = str(text)
    return s if len(s) <= MAX_TEXT else s[:MAX_TEXT] + "..."


def proposal_msg(skill: str, iface: WorldInterface, state: int, p: results.Proposal) -> Proposal:
    """A ``Proposal`` of the learner's :class:`~mep_ros.core.learner.results.Proposal`."""
    return Proposal(
        skill=skill,
        state=bits_to_values(state, iface.n_features),
        arm=[str(x) for x in p.arm],
        reason=str(p.reason),
        probability=_num(p.probability),
        scores=[
            ArmScore(
                elements=[str(x) for x in s.get("arm", ())],
                probability=_num(s.get("p", 0.0)),
                ucb=_num(s.get("ucb", 0.0)),
                n_s=int(s.get("n_s", 0)),
                n_t=int(s.get("n_t", 0)),
            )
            for s in p.scores
        ],
    )


def _num(x: Any) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return 0.0
    return v if v == v and abs(v) != float("inf") else 0.0


_FORMS = {
    "unknown": Condition.UNKNOWN,
    "all": Condition.ALL,
    "any": Condition.ANY,
    "none": Condition.NONE,
}


def snapshot_msg(snap: Mapping[str, Any], observations: int) -> LibrarySnapshot:
    """A ``LibrarySnapshot`` of the learner's ``snapshot()`` dict."""
    totals = snap.get("totals", {})
    skills = [
        SkillStats(
            name=str(s["skill"]),
            effect=feature_values([(s["feature"], s["value"])])[0],
            attempts=int(s.get("attempts", 0)),
            successes=int(s.get("successes", 0)),
            retired=int(s.get("retired", 0)),
            arms=[
                ArmStats(
                    elements=[str(x) for x in a["arm"]],
                    n_s=int(a.get("n_s", 0)),
                    n_t=int(a.get("n_t", 0)),
                    length=int(a.get("length", len(a["arm"]))),
                    initial=bool(a.get("initial", False)),
                    model=str(a.get("model", "")),
                )
                for a in s.get("arms", ())
            ],
        )
        for s in snap.get("skills", ())
    ]
    conditions = [
        Condition(
            action=str(c["action"]),
            form=_FORMS.get(str(c.get("form", "unknown")), 0),
            literals=feature_values(c.get("literals", ())),
            successes=int(c.get("successes", 0)),
            failures=int(c.get("failures", 0)),
            errors=int(c.get("errors", 0)),
        )
        for c in snap.get("conditions", ())
    ]
    return LibrarySnapshot(
        stamp=stamp(),
        world=str(snap.get("world", "")),
        observations=int(observations),
        steps=int(totals.get("steps", 0)),
        n_skills=int(totals.get("skills", len(skills))),
        n_arms=int(totals.get("arms", 0)),
        n_retired=int(totals.get("retired", 0)),
        skills=skills,
        conditions=conditions,
    )


def model_conditions(
    snap: LibrarySnapshot,
    actions: Sequence[str],
    features: Sequence[str],
    support: int = PLAN_SUPPORT,
) -> list[tuple[str, list[tuple[int, int]]]] | None:
    """Per action (in ``actions`` order) its learned ``(form, literals)`` from a library snapshot,
    for :class:`mep_ros.core.model_plan.ActionModel` (``unknown`` until it worked ``support``
    times); ``None`` when the snapshot is of another world or has none."""
    forms = {v: k for k, v in _FORMS.items()}
    index = {f: i for i, f in enumerate(features)}
    by_action = {c.action: c for c in snap.conditions}
    if not by_action or set(by_action) != set(actions):
        return None
    out = []
    for a in actions:
        c = by_action[a]
        lits = [(index[lit.feature], int(lit.value)) for lit in c.literals if lit.feature in index]
        form = forms.get(int(c.form), "unknown")
        out.append(planned_condition(form, lits, int(c.successes), support))
    return out


def train_report_msg(
    r: results.TrainReport, skills: Sequence[str], total_steps: int
) -> TrainReport:
    """A ``TrainReport`` of the skill service's train report (the learner's, with the request's
    budget and stop rule)."""
    return TrainReport(
        steps=int(r.steps),
        total_steps=int(total_steps),
        seconds=float(r.seconds),
        skills=list(skills),
        arms=int(r.arms),
        episodes=int(r.episodes),
        cancelled=bool(r.cancelled),
        budget=int(r.budget),
        until_learned=bool(r.until_learned),
        stopped_because=str(r.stop),
    )


#: ``Train`` request ``stop`` (srv and action goal alike) -> ``until_learned`` of the request (None:
#: the learner's config decides)
TRAIN_STOPS = {
    Train.Request.DEFAULT: None,
    Train.Request.FIXED: False,
    Train.Request.UNTIL_LEARNED: True,
}


def read_train_stop(msg: Any) -> bool | None:
    """The ``until_learned`` a ``Train`` request (or action goal) asks for by its ``stop`` field."""
    try:
        return TRAIN_STOPS[int(msg.stop)]
    except KeyError:
        raise MessageError(
            f"stop: got {msg.stop}, expected {Train.Request.DEFAULT} (DEFAULT), "
            f"{Train.Request.FIXED} (FIXED) or {Train.Request.UNTIL_LEARNED} (UNTIL_LEARNED)"
        ) from None


def event_msg(ev: Mapping[str, Any], features: Sequence[str]) -> SkillEvent:
    """A ``SkillEvent`` of a learner event dict (states in ``data`` shown as the names of true
    features)."""
    data = {}
    for k, v in ev.items():
        if k in ("event", "skill", "arm"):
            continue
        if k.endswith("state") and isinstance(v, int):
            v = true_names(v, features)
        data[k] = v
    return SkillEvent(
        stamp=stamp(),
        event=str(ev.get("event", "")),
        skill=str(ev.get("skill", "")),
        arm=[str(x) for x in ev.get("arm", ())],
        data=key_values(data),
    )
