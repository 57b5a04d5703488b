"""Arm selection: the one function that decides which arm a skill runs, used by both execute and
propose.

:func:`select` decides, in this order: ``direct`` (a primitive arm whose learned condition holds,
or, in training, one whose condition hypotheses disagree on the state: a probe), ``repair`` (the
arm built from the learned condition's missing literals, see :mod:`.repair`), else eq. (5):
``ucb`` (untried arms first, shortest first, ties at random, then refinement with probability
epsilon) or ``greedy`` (gamma = 0, no refinement, tried arms with a positive score first). It
returns a :class:`Choice` and has no side effect but drawing from the learner's random generator
and fitting due success models, so a caller that restores the generator gets the same choice
again (that is how ``propose`` reports what ``execute`` will run). :class:`Selector` takes what it
reads by name (config, generator, memory, conditions, repairer, skills), never the agent.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import exploration
from .batch_predict import BatchPredictor
from .config import MepConfig
from .memory import StateMemory
from .models import make_model
from .preconditions import Preconditions
from .repair import Repairer
from .skills import Arm, ArmStats, Effect, Skill, skill_element
from .ucb import ucb_scores

REASONS = ("ucb", "greedy", "direct", "repair", "holds", "frontier")


@dataclass(frozen=True)
class Choice:
    """What a skill runs at a state: the arm, why, and whether it must join the skill first."""

    arm: Arm | None
    reason: str
    #: the arm is not among the skill's arms yet (a refinement or a repair): add it before running
    new: bool = False
    #: for a refinement: the arm it was pruned from
    parent: Arm | None = None
    #: for a repair: (action, form, literals) of the condition it was built from
    built: tuple | None = None


class Selector:
    """Success estimates, eq. (5) scores and the arm decision over one learner's skills (see module
    docstring).

    Args:
        config: the learner settings.
        rng: the learner's random generator (ties, probes, refinement).
        memory: the learner's state memory (state rows, recent states for marginals).
        conditions: the learned preconditions.
        repairer: builds repaired arms from the learned conditions.
        skills: the learner's skills by effect (read, never changed).
        arm_names: an arm's element names (for :meth:`score_table`).
    """

    def __init__(
        self,
        config: MepConfig,
        rng: random.Random,
        memory: StateMemory,
        conditions: Preconditions,
        repairer: Repairer,
        skills: dict[Effect, Skill],
        arm_names: Callable[[Arm], list[str]],
    ) -> None:
        self.config = config
        self.rng = rng
        self.memory = memory
        self.conditions = conditions
        self.repairer = repairer
        self.skills = skills
        self.arm_names = arm_names

    # ------------------------------------------------------------------------------- success models
    def entry(self, sk: Skill, st: ArmStats) -> Any:
        """The arm's fitted model (refit when due) or its count fallback probability."""
        cfg = self.config
        n = len(st.labels)
        if n < cfg.min_fit_samples:
            return st.count_p
        k = sum(st.labels)
        if k == 0 or k == n:
            st.model = None
            return st.count_p
        if st.model is None or st.seen >= st.fit_seen * cfg.refit_growth:
            x = np.stack([self.memory.state_row(s) for s in st.states])
            st.model = make_model(
                cfg.success_model,
                C=cfg.svm_c if cfg.success_model == "svm" else cfg.logistic_c,
                random_state=0,
            ).fit(x, np.array(st.labels))
            st.fit_seen = st.seen
            sk.version += 1
        return st.model

    def probabilities(self, sk: Skill, state: int) -> tuple[list[ArmStats], np.ndarray]:
        """Every arm of ``sk`` and its P(success | state), in one batched evaluation."""
        order = list(sk.arms.values())
        entries = [self.entry(sk, st) for st in order]
        cache = sk.cache
        if cache is None or cache[0] != sk.version:
            pos = [i for i, e in enumerate(entries) if not isinstance(e, float)]
            pred = (
                BatchPredictor([entries[i] for i in pos], self.memory.n_features) if pos else None
            )
            sk.cache = cache = (sk.version, pos, pred)
        _, pos, pred = cache
        p = np.array([e if isinstance(e, float) else 0.0 for e in entries])
        if pred is not None:
            p[pos] = pred.predict(self.memory.state_row(state))
        return order, p

    def scores(
        self, sk: Skill, state: int, gamma: float
    ) -> tuple[list[ArmStats], np.ndarray, np.ndarray]:
        """Every arm, its P(success | state) and its eq. (5) score."""
        order, p = self.probabilities(sk, state)
        n_s = np.array([st.n_s for st in order], dtype=float)
        n_t = np.array([st.n_t for st in order], dtype=float)
        by_steps = self.config.length_by_steps
        length = np.array([st.length(by_steps) for st in order], dtype=float)
        return order, p, ucb_scores(p, n_s, n_t, length, gamma)

    def marginal(self, sk: Skill, st: ArmStats) -> float:
        """Mean predicted success of an arm over the reservoir of recently seen states."""
        e = self.entry(sk, st)
        if isinstance(e, float) or not self.memory.recent:
            return float(e) if isinstance(e, float) else 0.5
        x = np.stack([self.memory.state_row(s) for s in self.memory.recent])
        return float(np.mean(e.predict_proba(x)[:, 1]))

    # --------------------------------------------------------------------------------- the decision
    def select(
        self, sk: Skill, state: int, greedy: bool, stack: list[Effect], prefer: int | None = None
    ) -> Choice:
        """The arm skill ``sk`` runs at ``state`` (see module docstring); ``stack`` = skills being
        executed; ``prefer``: the primitive a goal plan chose, run when it is a direct candidate."""
        cfg = self.config
        if not sk.arms:
            return Choice(None, "greedy" if greedy else "ucb")
        if cfg.conditions:
            prims = [st.arm for st in sk.arms.values() if st.initial and len(st.arm) == 1]
            if prims:
                conds = self.conditions
                direct = [a for a in prims if conds.condition(a[0]).holds(state) is True]
                if prefer is not None and (prefer,) in direct:
                    return Choice((prefer,), "direct")
                if direct:
                    arm = max(direct, key=lambda a: conds.condition(a[0]).successes)
                    return Choice(arm, "direct")
                if not greedy and cfg.probe > 0:
                    unsure = [a for a in prims if conds.uncertain(a[0], state)]
                    if unsure and self.rng.random() < cfg.probe:
                        return Choice(unsure[self.rng.randrange(len(unsure))], "direct")
                if cfg.repair:
                    available = {e for e, s in self.skills.items() if s.arms and e not in stack}
                    plan = self.repairer.plan(
                        sk.effect, state, [a[0] for a in prims], available, cfg.repair_max
                    )
                    if plan is not None and (cfg.protect_repairs or plan.arm not in sk.retired):
                        rerun = (
                            not greedy
                            and cfg.avoid_failed
                            and failed_from(sk.arms.get(plan.arm), state)
                        )
                        if not rerun:
                            return Choice(
                                plan.arm, "repair", new=plan.arm not in sk.arms, built=plan.key
                            )
        choice = self._by_ucb(sk, state, greedy)
        if cfg.conditions and (cfg.eval_frontier if greedy else cfg.skip_covered):
            return self._frontier(sk, state, stack, choice, greedy)
        return choice

    def _frontier(
        self, sk: Skill, state: int, stack: list[Effect], choice: Choice, greedy: bool
    ) -> Choice:
        """Instead of a primitive that cannot teach or work here, one step of
        :func:`exploration.frontier` (the action where no failure rules it out, or the skill of a
        feature to reach first); the choice itself when that does not apply. The primitive is
        replaced when it never worked and every feature on here was on at one of its failures
        (``skip_covered``) or fewer than ``frontier_batch`` were not, and in evaluation when it
        failed from exactly this state."""
        arm = choice.arm
        if arm is None or len(arm) != 1 or arm[0] < 0:
            return choice
        ev = self.conditions.evidence[arm[0]]
        stale = ev.stale(state)
        batch = self.config.frontier_batch
        few = (
            batch > 0
            and ev.monotone
            and not ev.worked
            and bool(ev.counts)
            and ev.new_features(state) < batch
        )
        if not stale and not few and not (greedy and failed_from(sk.arms.get(arm), state)):
            return choice
        prims = [
            st.arm[0]
            for st in sk.arms.values()
            if st.initial and len(st.arm) == 1 and st.arm[0] >= 0
        ]
        a, sub = exploration.frontier(
            self.rng,
            state,
            self.memory.known,
            self.conditions,
            self.repairer.producers,
            prims,
            avoid={*stack, sk.effect},
            worked=not stale,
            batch=batch,
        )
        if a is not None:
            return Choice((a,), "frontier")
        if (
            sub is not None and self.skills.get(sub) is not None and self.skills[sub].arms
        ):  # never one in avoid
            return Choice((skill_element(sub),), "frontier")
        return choice

    def _by_ucb(self, sk: Skill, state: int, greedy: bool) -> Choice:
        cfg = self.config
        reason = "greedy" if greedy else "ucb"
        order, _, score = self.scores(sk, state, 0.0 if greedy else cfg.gamma)
        if greedy:
            tried = np.isfinite(score) & (score > 0)
            if tried.any():
                score = np.where(tried, score, -1.0)
        if not greedy and cfg.avoid_failed and len(order) > 1:
            failed = np.array([failed_from(st, state) for st in order])
            if failed.any() and not failed.all():
                score = np.where(failed, -np.inf, score)
        inf = np.isposinf(score)
        if inf.any():
            lengths = [len(order[i].arm) if inf[i] else 10**9 for i in range(len(order))]
            best = min(lengths)
            cand = [i for i, ln in enumerate(lengths) if ln == best]
        else:
            top = float(score.max())
            cand = [i for i in range(len(order)) if score[i] >= top - 1e-12]
        i = cand[0] if len(cand) == 1 else cand[self.rng.randrange(len(cand))]
        arm = order[i].arm
        if not greedy and len(arm) >= 2 and cfg.epsilon > 0 and self.rng.random() < cfg.epsilon:
            n = len(arm)
            drop = self.rng.randrange(1, (1 << n) - 1)  # a non-empty proper subset of positions
            new = tuple(e for j, e in enumerate(arm) if not (drop >> j) & 1)
            return Choice(new, reason, new=new not in sk.arms and new not in sk.retired, parent=arm)
        return Choice(arm, reason)

    def score_table(self, sk: Skill, state: int, greedy: bool) -> list[dict[str, Any]]:
        """Every arm of ``sk`` with its P(success | state), eq. (5) score and counts (for propose
        and views)."""
        order, p, score = self.scores(sk, state, 0.0 if greedy else self.config.gamma)
        return [
            {
                "arm": self.arm_names(st.arm),
                "p": float(pi),
                "ucb": _finite(si),
                "n_s": st.n_s,
                "n_t": st.n_t,
                "length": len(st.arm),
            }
            for st, pi, si in zip(order, p, score)
        ]


def failed_from(st: ArmStats | None, state: int) -> bool:
    """Whether the arm failed from exactly ``state`` and never succeeded from it (in its
    dataset)."""
    if st is None or state not in st.states:
        return False
    return not any(ok for s, ok in zip(st.states, st.labels) if s == state)


def _finite(x: float) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None
