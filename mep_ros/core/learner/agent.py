"""The MEP agent: skills as bandits over arms learned from traces (paper Section 3).

:class:`MepAgent` executes skills hierarchically against a :class:`~mep_ros.core.port.WorldPort`
(in process or behind ROS services), creates arms from the traces of every level of execution,
selects arms by UCB (eq. 5) with a per-arm success model, refines arms by random pruning,
retires and evicts arms, trains by exploration and pursues goals. See ``docs/learner.md``.
"""

from __future__ import annotations

import math
import random
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np

from mep_ros.core.naming import skill_name
from ..errors import ConfigError, UnknownNameError
from ..port import WorldInterface, WorldPort
from .config import MepConfig
from .models import BatchPredictor, make_model
from .skills import Arm, ArmStats, Effect, Skill, Step, element_effect, holds, is_skill, skill_element
from .ucb import ucb_scores

Listener = Callable[[dict], None]
Cancel = Callable[[], bool] | None


@dataclass
class ExecutionResult:
    """The outcome of one top-level skill execution."""

    skill: str
    success: bool
    steps: int
    start_state: int
    end_state: int
    arm: list[str] = field(default_factory=list)
    message: str = ""
    cancelled: bool = False

    def to_dict(self) -> dict[str, Any]:
        return {"skill": self.skill, "success": self.success, "steps": self.steps,
                "start_state": self.start_state, "end_state": self.end_state, "arm": list(self.arm),
                "message": self.message, "cancelled": self.cancelled}


class _Ctx:
    """One execution's running state: the port, the current state, the step budget, cancel."""

    __slots__ = ("port", "state", "steps", "limit", "cancel", "cancelled", "greedy")

    def __init__(self, port: WorldPort, state: int, limit: int, cancel: Cancel, greedy: bool) -> None:
        self.port = port
        self.state = state
        self.steps = 0
        self.limit = limit
        self.cancel = cancel
        self.cancelled = False
        self.greedy = greedy

    def stopped(self) -> bool:
        if self.steps >= self.limit:
            return True
        if self.cancel is not None and not self.cancelled and self.cancel():
            self.cancelled = True
        return self.cancelled


class MepAgent:
    """A Markov Encapsulation Process learner over one world interface.

    Args:
        interface: names and known effects of the world (never its conditions or noise).
        config: learner settings (defaults: :class:`MepConfig`).
        seed: seed of the agent's own random generator (selection ties, refinement,
            exploration, reservoirs). Equal seeds and equal observations give equal choices.

    Not thread-safe; callers serialise access.
    """

    def __init__(self, interface: WorldInterface, config: MepConfig | None = None, seed: int = 0) -> None:
        if not isinstance(interface, WorldInterface):
            raise ConfigError(f"MepAgent: interface must be a WorldInterface, got {type(interface).__name__}")
        self.interface = interface
        self.config = config if config is not None else MepConfig()
        if not isinstance(self.config, MepConfig):
            raise ConfigError(f"MepAgent: config must be a MepConfig, got {type(self.config).__name__}")
        self.seed = int(seed)
        self.rng = random.Random(self.seed)
        self.n_features = interface.n_features
        self.n_actions = interface.n_actions
        self._nbytes = max(1, (self.n_features + 7) // 8)
        self.skills: dict[Effect, Skill] = {}
        self._by_name: dict[str, Effect] = {}
        for f, fname in enumerate(interface.features):
            for v in (0, 1):
                self._by_name.setdefault(skill_name(fname, v), (f, v))
        self.recent: list[int] = []  # ring buffer of recently seen states
        self._recent_pos = 0
        self._listeners: list[Listener] = []
        self._obs_trace: list[Step] = []  # windows over transitions reported through observe()
        self.total_steps = 0
        self._last_p: float | None = None
        self._last_probs: tuple[list[ArmStats], np.ndarray] = ([], np.zeros(0))
        # per action: (mask of its known-effect features, their known values)
        self._known = [(sum(1 << f for f, _ in effs), sum(v << f for f, v in effs)) for effs in interface.effects]
        self._noisy = 0  # features whose latest change no known effect explains
        for a, effs in enumerate(interface.effects):
            for eff in effs:
                sk = self._skill(tuple(eff))
                if (a,) not in sk.arms:
                    sk.arms[(a,)] = ArmStats((a,), initial=True)
                    sk.version += 1

    # ------------------------------------------------------------------ names
    def skill_names(self) -> list[str]:
        """Names of the current skills (e.g. ``necklace_to_1``), in creation order."""
        return [sk.name for sk in self.skills.values()]

    def skill_for(self, feature: str, value: int) -> str:
        """The name of the skill of ``feature := value`` (whether or not it exists yet)."""
        if feature not in self.interface.features:
            raise UnknownNameError(f"world {self.interface.name!r} has no feature {feature!r}")
        if value not in (0, 1):
            raise ConfigError(f"skill_for({feature!r}, {value!r}): features are binary, expected 0 or 1")
        return skill_name(feature, int(value))

    def effect_of(self, skill: str) -> Effect:
        """The unit effect of skill ``skill`` (``UnknownNameError`` if no such skill exists)."""
        eff = self._by_name.get(skill)
        if eff is None or eff not in self.skills:
            raise UnknownNameError(
                f"unknown skill {skill!r}; skills: {', '.join(self.skill_names()) or '(none)'}")
        return eff

    def element_name(self, element: int) -> str:
        """An element's name: the action name, or ``skill:<name>``."""
        if is_skill(element):
            f, v = element_effect(element)
            return "skill:" + skill_name(self.interface.features[f], v)
        return self.interface.actions[element]

    def arm_names(self, arm: Arm) -> list[str]:
        """The element names of an arm."""
        return [self.element_name(e) for e in arm]

    def _skill(self, eff: Effect) -> Skill:
        sk = self.skills.get(eff)
        if sk is None:
            sk = Skill(eff, skill_name(self.interface.features[eff[0]], eff[1]))
            self.skills[eff] = sk
        return sk

    # ------------------------------------------------------------------ events
    def add_listener(self, cb: Listener) -> None:
        """Call ``cb(event_dict)`` on arm_created/refined/retired/selected and skill_executed."""
        self._listeners.append(cb)

    def _emit(self, event: str, sk: Skill, arm: Arm, **extra: Any) -> None:
        d = {"event": event, "skill": sk.name, "arm": self.arm_names(arm), **extra}
        for cb in self._listeners:
            cb(d)

    def reseed(self, seed: int) -> None:
        """Restart the agent's random generator from ``seed``."""
        self.seed = int(seed)
        self.rng = random.Random(self.seed)

    # ------------------------------------------------------------------ states
    def state_row(self, state: int) -> np.ndarray:
        """A bitset state as a 0/1 ``uint8`` row of length ``n_features``."""
        b = np.frombuffer(int(state).to_bytes(self._nbytes, "little"), dtype=np.uint8)
        return np.unpackbits(b, bitorder="little")[: self.n_features]

    def _remember(self, state: int) -> None:
        cap = self.config.state_memory
        if len(self.recent) < cap:
            self.recent.append(state)
        else:
            self.recent[self._recent_pos] = state
            self._recent_pos = (self._recent_pos + 1) % cap

    # ------------------------------------------------------------------ success model
    def _entry(self, sk: Skill, st: ArmStats) -> Any:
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
            X = np.stack([self.state_row(s) for s in st.states])
            st.model = make_model(cfg.success_model, C=cfg.svm_c if cfg.success_model == "svm" else cfg.logistic_c,
                                  random_state=0).fit(X, np.array(st.labels))
            st.fit_seen = st.seen
            sk.version += 1
        return st.model

    def probabilities(self, sk: Skill, state: int) -> tuple[list[ArmStats], np.ndarray]:
        """Every arm of ``sk`` and its P(success | state), in one batched evaluation."""
        order = list(sk.arms.values())
        entries = [self._entry(sk, st) for st in order]
        cache = sk.cache
        if cache is None or cache[0] != sk.version:
            pos = [i for i, e in enumerate(entries) if not isinstance(e, float)]
            pred = BatchPredictor([entries[i] for i in pos], self.n_features) if pos else None
            sk.cache = cache = (sk.version, pos, pred)
        _, pos, pred = cache
        p = np.array([e if isinstance(e, float) else 0.0 for e in entries])
        if pred is not None:
            p[pos] = pred.predict(self.state_row(state))
        return order, p

    def _scores(self, sk: Skill, state: int, gamma: float) -> tuple[list[ArmStats], np.ndarray, np.ndarray]:
        order, p = self.probabilities(sk, state)
        n_s = np.array([st.n_s for st in order], dtype=float)
        n_t = np.array([st.n_t for st in order], dtype=float)
        by_steps = self.config.length_by_steps
        length = np.array([st.length(by_steps) for st in order], dtype=float)
        return order, p, ucb_scores(p, n_s, n_t, length, gamma)

    def marginal(self, sk: Skill, st: ArmStats) -> float:
        """Mean predicted success of an arm over the reservoir of recently seen states."""
        e = self._entry(sk, st)
        if isinstance(e, float) or not self.recent:
            return float(e) if isinstance(e, float) else 0.5
        X = np.stack([self.state_row(s) for s in self.recent])
        return float(np.mean(e.predict_proba(X)[:, 1]))

    # ------------------------------------------------------------------ selection
    def _select(self, sk: Skill, state: int, greedy: bool) -> tuple[Arm | None, bool]:
        """Pick an arm by eq. (5) (untried first, shortest first, ties at random); maybe refine it."""
        if not sk.arms:
            return None, False
        cfg = self.config
        gamma = 0.0 if greedy else cfg.gamma
        order, p, score = self._scores(sk, state, gamma)
        self._last_probs = (order, p)  # reused by repair_first in _exec: same skill, same state
        if greedy:
            tried = np.isfinite(score) & (score > 0)
            if tried.any():
                score = np.where(tried, score, -1.0)
        inf = np.isinf(score)
        if inf.any():
            lengths = [len(order[i].arm) if inf[i] else 10 ** 9 for i in range(len(order))]
            best = min(lengths)
            cand = [i for i, ln in enumerate(lengths) if ln == best]
        else:
            top = float(score.max())
            cand = [i for i in range(len(order)) if score[i] >= top - 1e-12]
        i = cand[0] if len(cand) == 1 else cand[self.rng.randrange(len(cand))]
        arm = order[i].arm
        self._last_p = float(p[i]) if order[i].n_t > 0 else None
        if self._listeners:
            self._emit("arm_selected", sk, arm, p=float(p[i]), ucb=_finite(score[i]), state=state)
        if not greedy and len(arm) >= 2 and cfg.epsilon > 0 and self.rng.random() < cfg.epsilon:
            n = len(arm)
            drop = self.rng.randrange(1, (1 << n) - 1)  # a non-empty proper subset of positions
            new = tuple(e for j, e in enumerate(arm) if not (drop >> j) & 1)
            if new not in sk.arms and new not in sk.retired:
                if self._add_arm(sk, new, state, None, initial=False):
                    if self._listeners:
                        self._emit("arm_refined", sk, new, parent=self.arm_names(arm))
            return new, True
        return arm, False

    # ------------------------------------------------------------------ arm creation
    def _add_arm(self, sk: Skill, arm: Arm, state: int, success: bool | None, initial: bool) -> bool:
        """Add a new arm (evicting the lowest-UCB arm when full); record ``success`` if given."""
        cfg = self.config
        if len(sk.arms) >= cfg.max_arms:
            order, _, score = self._scores(sk, state, cfg.gamma)
            worst, worst_s = None, math.inf
            for st, s in zip(order, score):
                if cfg.keep_initial_arms and st.initial:
                    continue
                if s < worst_s:
                    worst, worst_s = st, s
            if worst is None:
                return False
            del sk.arms[worst.arm]
            sk.retire(worst.arm, cfg.max_retired)
            if self._listeners:
                self._emit("arm_retired", sk, worst.arm, reason="evicted")
        st = ArmStats(arm, initial=initial)
        if success is not None:
            st.record(state, success, cfg.dataset_cap, self.rng)
        sk.arms[arm] = st
        sk.version += 1
        return True

    def _learn_last(self, trace: list[Step], exclude: tuple[Effect, Arm] | None) -> None:
        """Create arms from every window of ``trace`` that ends at its last entry.

        For window ``[i, j]`` (``j`` the last entry, at most ``max_arm_length`` elements), each
        unit effect that holds after ``j`` and held before none of the elements ``i..j``
        (so it first appeared with ``j``) makes the window a candidate arm of that effect's
        skill; with ``trim_tail`` off, any effect observed over the window that did not hold
        before ``i`` does. Candidates referring to their own skill are dropped; duplicates add
        the observation to the existing arm.
        """
        cfg = self.config
        last = trace[-1]
        after = last.after
        if cfg.trim_tail:
            changed = last.before ^ after
            if not changed:
                return
            if cfg.clean_traces:
                changed &= ~self._noisy
            if cfg.intended_only:
                changed &= self._known[last.element][0] if last.element >= 0 else 0
            if not changed:
                return
            live = [(f, (after >> f) & 1) for f in _bits(changed)]
        else:
            live = None
        n = len(trace)
        lo = max(0, n - cfg.max_arm_length)
        elems: list[int] = []
        for i in range(n - 1, lo - 1, -1):
            stp = trace[i]
            elems.insert(0, stp.element)
            before = stp.before
            if cfg.trim_tail:
                live = [e for e in live if (before >> e[0]) & 1 != e[1]]
                if not live:
                    return
                effs = live
            else:
                changed = before ^ after
                effs = [(f, (after >> f) & 1) for f in _bits(changed)]
            for eff in effs:
                arm = tuple(elems)
                sref = skill_element(eff)
                if sref in arm:
                    if not cfg.inline_self or arm[-1] != sref or last.inner is None or sref in arm[:-1]:
                        continue
                    arm = arm[:-1] + last.inner
                    if sref in arm or len(arm) > cfg.max_arm_length:
                        continue
                if exclude is not None and exclude[0] == eff and exclude[1] == arm:
                    continue
                self._observe_arm(eff, arm, before)

    def _observe_arm(self, eff: Effect, arm: Arm, state: int) -> None:
        sk = self.skills.get(eff)
        if sk is None:
            if not self.config.observed_skills:
                return
            sk = self._skill(eff)
        st = sk.arms.get(arm)
        count = self.config.count_windows
        if st is not None:
            if count:
                st.record(state, True, self.config.dataset_cap, self.rng)
            return
        if arm in sk.retired:
            return
        if self._add_arm(sk, arm, state, True if count else None, initial=False) and self._listeners:
            self._emit("arm_created", sk, arm, state=state)

    def _update(self, sk: Skill, arm: Arm, state: int, success: bool, steps: int = 0) -> None:
        """Record an execution of ``arm`` for ``sk``; retire the arm if it is hopeless."""
        st = sk.arms.get(arm)
        sk.attempts += 1
        sk.successes += int(success)
        if st is None:
            return
        cfg = self.config
        st.record(state, success, cfg.dataset_cap, self.rng)
        st.n_exec += 1
        st.cost += steps
        if (not success and st.n_t >= cfg.min_tries and not (cfg.keep_initial_arms and st.initial)
                and self.marginal(sk, st) < cfg.delta):
            del sk.arms[arm]
            sk.retire(arm, cfg.max_retired)
            sk.version += 1
            if self._listeners:
                self._emit("arm_retired", sk, arm, reason="delta")

    # ------------------------------------------------------------------ execution
    def _act(self, ctx: _Ctx, a: int, own: Effect | None = None) -> None:
        before = ctx.state
        ctx.state = ctx.port.act(a)
        ctx.steps += 1
        self.total_steps += 1
        self._remember(ctx.state)
        self._track_noise(a, before, ctx.state)
        if self.config.learn_primitives:
            self._learn_primitive(a, before, ctx.state, own)

    def _explained(self, a: int, before: int, after: int) -> int:
        """The features that changed from ``before`` to ``after`` as action ``a``'s known effect says."""
        mask, want = self._known[a]
        return (before ^ after) & mask & ~(after ^ want)

    def _track_noise(self, a: int, before: int, after: int) -> None:
        changed = before ^ after
        self._noisy = (self._noisy & ~changed) | (changed & ~self._explained(a, before, after))

    def _element_ok(self, step: Step) -> bool:
        """Whether a trace element did what it is for (primitive: a known effect happened; skill: its effect)."""
        el = step.element
        if el >= 0:
            return bool(self._explained(el, step.before, step.after))
        eff = element_effect(el)
        return holds(step.after, eff) and not holds(step.before, eff)

    def _extend(self, trace: list[Step], step: Step, exclude: tuple[Effect, Arm] | None, cap: bool) -> None:
        """Append ``step`` to ``trace`` and create arms from the windows ending at it."""
        if self.config.clean_traces and not self._element_ok(step):
            trace.clear()
            return
        trace.append(step)
        if cap and len(trace) > self.config.max_arm_length:
            del trace[0]
        self._learn_last(trace, exclude)

    def _learn_primitive(self, a: int, before: int, after: int, own: Effect | None) -> None:
        """Record primitive ``a`` run from ``before`` as a try of arm ``(a,)`` of each skill of its known effects.

        ``own`` is the skill whose selected arm is exactly ``(a,)``: its execution is recorded by
        :meth:`_update`, so it is skipped here.
        """
        cfg = self.config
        for f, v in self.interface.effects[a]:
            eff = (f, v)
            if eff == own or holds(before, eff):
                continue
            sk = self.skills.get(eff)
            st = sk.arms.get((a,)) if sk is not None else None
            if st is not None:
                st.record(before, holds(after, eff), cfg.dataset_cap, self.rng)

    def _common_met(self, st: ArmStats, state: int) -> bool:
        """Whether every feature that was 1 in (nearly) all of the arm's successful starts is 1 in ``state``.

        A check on the success model where it extrapolates: a state unlike any in the dataset
        can get a confident P from a model that never saw such a state fail.
        """
        wins = [s for s, lab in zip(st.states, st.labels) if lab]
        if len(wins) < 2:
            return True
        if len(wins) >= 8:
            # features on in all successes but a (1 - repair_support) share, at least one (noise)
            need = 0
            limit = len(wins) - max(1, int(len(wins) * (1 - self.config.repair_support)))
            for f in range(self.n_features):
                if sum((s >> f) & 1 for s in wins) >= limit:
                    need |= 1 << f
        else:
            need = (1 << self.n_features) - 1  # few successes: features on in every one
            for s in wins:
                need &= s
        return state & need == need

    def _repair(self, sk: Skill, state: int, stack: list[Effect]) -> Arm | None:
        """A precondition-repaired arm for ``sk`` at ``state`` (see ``MepConfig.repair``), or None.

        The base is the skill's most successful arm (primitive arms first). With a fitted success
        model, prerequisites are found by probing it: repeatedly add the unmet feature whose effect
        raises P(success) most (among several that reach ``repair_below``, the one whose skill
        succeeded most often), until P reaches ``repair_below`` or nothing helps. Without a fitted
        model, the features that were 1 in at least ``repair_support`` of the base arm's successful
        start states are used. Prerequisites run rarest skill first.
        """
        cfg = self.config
        base = None  # the most successful arm, primitive (initial) arms first: theirs is the best evidence
        for st in sk.arms.values():
            if st.n_s >= 2 and (base is None or (st.initial, st.n_s, -len(st.arm)) > (base.initial, base.n_s, -len(base.arm))):
                base = st
        if base is None:
            return None
        room = min(cfg.repair_max, max(0, cfg.max_arm_length - len(base.arm)))
        if not room:
            return None
        offs = [(f, 1) for f in range(self.n_features)
                if f != sk.effect[0] and not (state >> f) & 1 and (f, 1) in self.skills and (f, 1) not in stack]
        if not offs:
            return None
        model = self._entry(sk, base)
        wins = [s for s, lab in zip(base.states, base.labels) if lab]
        common = [e for e in offs if sum((s >> e[0]) & 1 for s in wins) >= cfg.repair_support * len(wins)]
        need: list[Effect] = []
        if isinstance(model, float):
            if len(wins) < 2:
                return None
            need = common
        else:
            # probe among the features common to the successes first, then among all unmet ones
            probe = state
            p_now = float(model.predict_proba(self.state_row(probe)[None, :])[0, 1])
            for left in (list(common), [e for e in offs if e not in common]):
                while left and len(need) < room and p_now < cfg.repair_target:
                    rows = np.stack([self.state_row(probe | (1 << e[0])) for e in left])
                    pr = model.predict_proba(rows)[:, 1]
                    enough = [i for i in range(len(left)) if pr[i] >= cfg.repair_target]
                    if enough:
                        k = max(enough, key=lambda i: (self.skills[left[i]].successes, pr[i]))
                    else:
                        k = int(np.argmax(pr))
                        if pr[k] < p_now + 0.02:
                            break  # nothing the model believes in
                    need.append(left.pop(k))
                    probe |= 1 << need[-1][0]
                    p_now = float(pr[k])
        if not need:
            return None
        need.sort(key=lambda e: self.skills[e].successes)
        pre = tuple(skill_element(e) for e in need[:room])
        self._repair_pre = len(pre)
        return pre + base.arm

    def _exec(self, eff: Effect, ctx: _Ctx, depth: int, stack: list[Effect]) -> tuple[bool, Arm | None]:
        """Execute the skill of ``eff`` from ``ctx.state``; returns (success, arm run)."""
        s0 = ctx.state
        if holds(s0, eff):
            return True, None
        sk = self.skills.get(eff)
        if sk is None:
            return False, None
        cfg = self.config
        arm, refined = self._select(sk, s0, ctx.greedy)
        if arm is None:
            return False, None
        if cfg.repair_first and not refined:
            # the primitive arm if it is likely to work here, else the repaired arm
            order, p = self._last_probs
            if any(st.initial for st in order):
                best = max((pi, st.arm) for st, pi in zip(order, p) if st.initial)
                if best[0] >= cfg.repair_below and self._common_met(sk.arms[best[1]], s0):
                    arm = best[1]
                    self._last_p = best[0]
                else:
                    self._last_p = 0.0
        if cfg.repair and not refined and (self._last_p is None or self._last_p < cfg.repair_below):
            fixed = self._repair(sk, s0, stack)
            if fixed is not None and not ctx.greedy and cfg.repair_prune > 0 and self.rng.random() < cfg.repair_prune:
                # an intervention: leave out a random non-empty subset of the prerequisites, so the
                # data can show which of them the base arm really needs
                k = self._repair_pre
                drop = self.rng.randrange(1, 1 << k)
                fixed = tuple(e for j, e in enumerate(fixed[:k]) if not (drop >> j) & 1) + fixed[k:]
            if fixed is not None and fixed != arm and fixed not in sk.retired:
                if fixed not in sk.arms:
                    self._add_arm(sk, fixed, s0, None, initial=False)
                    if self._listeners:
                        self._emit("arm_refined", sk, fixed, parent=self.arm_names(arm), reason="repair")
                    arm = fixed
                elif (cfg.repair_first or sk.arms[fixed].n_t < cfg.min_tries
                      or sk.arms[fixed].n_s * 2 >= sk.arms[fixed].n_t):
                    arm = fixed
        n0 = ctx.steps
        stack.append(eff)
        trace: list[Step] = []
        exclude = (eff, arm)
        for el in arm:
            if ctx.stopped():
                break
            before = ctx.state
            inner = None
            if el >= 0:
                self._act(ctx, el, eff if len(arm) == 1 else None)
            else:
                sub = element_effect(el)
                if sub in stack or depth + 1 >= cfg.max_depth or sub not in self.skills:
                    continue  # guard: a skipped element counts as failed and leaves no trace
                _, inner = self._exec(sub, ctx, depth + 1, stack)
            if ctx.state != before or not cfg.skip_noops:
                self._extend(trace, Step(el, before, ctx.state, inner), exclude, False)
            if cfg.early_stop and holds(ctx.state, eff):
                break
        stack.pop()
        success = holds(ctx.state, eff)
        self._update(sk, arm, s0, success, ctx.steps - n0)
        if self._listeners:
            self._emit("skill_executed", sk, arm, success=success, depth=depth, start_state=s0, end_state=ctx.state)
        return success, arm

    def execute(self, skill: str, port: WorldPort, budget: int, cancel: Cancel = None,
                greedy: bool = False) -> ExecutionResult:
        """Execute skill ``skill`` from the port's current state within ``budget`` primitive steps.

        Success means the skill's effect holds at the end and did not at the start (or already
        held: then nothing runs and the result is a success with zero steps). ``cancel()`` is
        polled between primitive steps. Raises :class:`UnknownNameError` for an unknown skill.
        """
        eff = self.effect_of(skill)
        if isinstance(budget, bool) or not isinstance(budget, int) or budget < 0:
            raise ConfigError(f"execute: budget must be a non-negative integer, got {budget!r}")
        s0 = port.observe()
        ctx = _Ctx(port, s0, budget, cancel, greedy)
        if holds(s0, eff):
            return ExecutionResult(skill, True, 0, s0, s0, [], "effect already holds")
        ok, arm = self._exec(eff, ctx, 0, [])
        names = self.arm_names(arm) if arm else []
        if ctx.cancelled:
            return ExecutionResult(skill, False, ctx.steps, s0, ctx.state, names, "cancelled", True)
        if arm is None:
            msg = "no arm to run"
        elif ok:
            msg = "effect reached"
        elif ctx.steps >= budget:
            msg = "step budget spent"
        else:
            msg = "effect not reached"
        return ExecutionResult(skill, ok, ctx.steps, s0, ctx.state, names, msg)

    def propose(self, skill: str, state: int) -> dict[str, Any]:
        """The arm the skill would select at ``state`` (greedy ties: first) and every arm's score, without acting."""
        eff = self.effect_of(skill)
        sk = self.skills[eff]
        order, p, score = self._scores(sk, int(state), self.config.gamma)
        arms = [{"arm": self.arm_names(st.arm), "p": float(pi), "n_s": st.n_s, "n_t": st.n_t,
                 "length": len(st.arm), "ucb": _finite(si)} for st, pi, si in zip(order, p, score)]
        chosen = None
        if arms:
            inf = np.isinf(score)
            if inf.any():
                i = min((i for i in range(len(order)) if inf[i]), key=lambda i: len(order[i].arm))
            else:
                i = int(np.argmax(score))
            chosen = arms[i]["arm"]
        return {"skill": skill, "state": int(state), "holds": holds(int(state), eff), "chosen": chosen, "arms": arms}

    def observe(self, s: int, a: int, s2: int) -> None:
        """Learn from a primitive transition someone else caused (windows of that stream)."""
        if not isinstance(a, int) or not 0 <= a < self.n_actions:
            raise UnknownNameError(f"observe: no action index {a!r} in world {self.interface.name!r}")
        tr = self._obs_trace
        if tr and tr[-1].after != s:
            tr.clear()
        self._remember(int(s2))
        self._track_noise(a, int(s), int(s2))
        self._extend(tr, Step(a, int(s), int(s2), None), None, True)

    # ------------------------------------------------------------------ training
    def _targets(self, state: int) -> list[Effect]:
        return [e for e, sk in self.skills.items() if sk.arms and not holds(state, e)]

    def _pick_target(self, state: int, curriculum: list[list[Effect]]) -> Effect | None:
        cfg = self.config
        if cfg.target_mode == "curriculum" and curriculum:
            for stage in curriculum:
                unmet = [e for e in stage if not holds(state, e) and e in self.skills]
                if unmet:
                    # the first unmet stage, or (with prob 1/2) any unmet effect, so nothing starves
                    if self.rng.random() < 0.5:
                        return unmet[self.rng.randrange(len(unmet))]
                    break
        if cfg.target_mode == "goal" and self.interface.goal and self.rng.random() < 0.5:
            unmet = [(self.interface.features.index(f), int(v)) for f, v in self.interface.goal]
            unmet = [e for e in unmet if not holds(state, e) and e in self.skills]
            if unmet:
                return unmet[0]
        cands = self._targets(state)
        if not cands:
            return None
        if cfg.target_mode == "novelty":
            w = [1.0 / math.sqrt(1.0 + self.skills[e].successes) for e in cands]
            r = self.rng.random() * sum(w)
            for e, wi in zip(cands, w):
                r -= wi
                if r <= 0:
                    return e
            return cands[-1]
        return cands[self.rng.randrange(len(cands))]

    def train(self, port: WorldPort, steps: int | None = None, progress: Callable[[int, int], None] | None = None,
              cancel: Cancel = None) -> dict[str, Any]:
        """Explore for ``steps`` primitive steps (default ``config.train_steps``), learning arms.

        At each top-level decision: with probability ``p_random`` a uniformly random primitive
        action, else the skill of a target effect that does not hold (``target_mode``). The
        top-level sequence of decisions is a trace too. If the port has a ``reset() -> int``
        method (or is a :class:`~mep_ros.core.port.LocalPort`), the world is reset to its
        initial state every ``train_episode_length`` steps (default: the episode length).
        """
        cfg = self.config
        steps = cfg.train_steps if steps is None else steps
        if isinstance(steps, bool) or not isinstance(steps, int) or steps < 0:
            raise ConfigError(f"train: steps must be a non-negative integer, got {steps!r}")
        ep_len = cfg.train_episode_length or self.interface.episode_length or steps
        reset = _reset_fn(port)
        curriculum = [[(self.interface.features.index(f), int(v)) for f, v in stage]
                      for stage in self.interface.curriculum]
        t0 = time.perf_counter()
        ctx = _Ctx(port, port.observe(), 0, cancel, False)
        top: list[Step] = []
        ep_start = 0
        idle = 0
        last_report = 0
        while ctx.steps < steps and not ctx.cancelled:
            if reset is not None and ctx.steps - ep_start >= ep_len:
                ctx.state = reset()
                top.clear()
                ep_start = ctx.steps
            ctx.limit = min(steps, ep_start + ep_len) if reset is not None else steps
            before = ctx.state
            target = None
            if idle < 8 and self.rng.random() >= cfg.p_random:
                target = self._pick_target(ctx.state, curriculum)
            if target is None:
                if ctx.stopped():
                    break
                a = self.rng.randrange(self.n_actions)
                self._act(ctx, a)
                idle = 0
                if ctx.state == before and cfg.skip_noops:
                    continue
                self._extend(top, Step(a, before, ctx.state, None), None, True)
            else:
                n0 = ctx.steps
                _, inner = self._exec(target, ctx, 0, [])
                if ctx.steps == n0:
                    idle += 1
                    continue
                idle = 0
                if ctx.state == before and cfg.skip_noops:
                    continue
                self._extend(top, Step(skill_element(target), before, ctx.state, inner), None, True)
            if progress is not None and ctx.steps - last_report >= 100:
                last_report = ctx.steps
                progress(ctx.steps, steps)
            if ctx.stopped() and ctx.cancelled:
                break
        if progress is not None:
            progress(ctx.steps, steps)
        return {"steps": ctx.steps, "arms": sum(len(s.arms) for s in self.skills.values()),
                "skills": len(self.skills), "seconds": time.perf_counter() - t0, "cancelled": ctx.cancelled}

    # ------------------------------------------------------------------ evaluation
    def pursue(self, goal: Mapping[str, int], port: WorldPort, max_steps: int, cancel: Cancel = None,
               greedy: bool | None = None) -> dict[str, Any]:
        """Reach ``goal`` (feature -> 0/1) by executing its features' skills until it holds or the budget is spent.

        Returns a dict with ``success``, ``steps``, ``skills`` (names called, in order),
        ``actions`` (primitive action names taken), ``cancelled`` and ``message``.
        """
        if not isinstance(goal, Mapping) or not goal:
            raise ConfigError(f"pursue: goal must be a non-empty mapping feature -> 0/1, got {goal!r}")
        effs: list[Effect] = []
        for f, v in goal.items():
            if f not in self.interface.features:
                raise UnknownNameError(f"pursue: world {self.interface.name!r} has no feature {f!r}")
            if v not in (0, 1):
                raise ConfigError(f"pursue: goal {f}={v!r}: features are binary")
            effs.append((self.interface.features.index(f), int(v)))
        greedy = self.config.greedy_eval if greedy is None else greedy
        actions: list[str] = []

        class _Rec:
            def __init__(self, inner: WorldPort) -> None:
                self.inner = inner
                self.interface = inner.interface

            def observe(self) -> int:
                return self.inner.observe()

            def act(self, a: int) -> int:
                actions.append(self_names[a])
                return self.inner.act(a)

        self_names = self.interface.actions
        ctx = _Ctx(_Rec(port), port.observe(), max_steps, cancel, greedy)
        called: list[str] = []
        top: list[Step] = []
        idle = 0
        msg = "step budget spent"
        while True:
            unmet = [e for e in effs if not holds(ctx.state, e)]
            if not unmet:
                msg = "goal reached"
                break
            if ctx.stopped():
                msg = "cancelled" if ctx.cancelled else msg
                break
            eff = unmet[0]
            self._skill(eff)
            called.append(self.skills[eff].name)
            before, n0 = ctx.state, ctx.steps
            _, inner = self._exec(eff, ctx, 0, [])
            if ctx.steps == n0:
                idle += 1
                if idle >= self.config.max_idle:
                    msg = "no arm makes progress"
                    break
                continue
            idle = 0
            if ctx.state == before and self.config.skip_noops:
                continue
            self._extend(top, Step(skill_element(eff), before, ctx.state, inner), None, True)
        success = all(holds(ctx.state, e) for e in effs)
        return {"success": success, "steps": ctx.steps, "skills": called, "actions": actions,
                "cancelled": ctx.cancelled, "message": msg, "end_state": ctx.state}

    # ------------------------------------------------------------------ summaries
    def snapshot(self) -> dict[str, Any]:
        """A JSON-able summary: skills, their arms with n_s/n_t/length, totals."""
        skills = []
        for sk in self.skills.values():
            skills.append({
                "skill": sk.name, "feature": self.interface.features[sk.effect[0]], "value": sk.effect[1],
                "attempts": sk.attempts, "successes": sk.successes, "retired": len(sk.retired),
                "arms": [{"arm": self.arm_names(st.arm), "n_s": st.n_s, "n_t": st.n_t, "length": len(st.arm),
                          "initial": st.initial, "model": type(st.model).__name__ if st.model is not None else "counts"}
                         for st in sk.arms.values()],
            })
        return {"world": self.interface.name, "skills": skills,
                "totals": {"skills": len(self.skills), "arms": sum(len(s.arms) for s in self.skills.values()),
                           "retired": sum(len(s.retired) for s in self.skills.values()),
                           "steps": self.total_steps}}

    def to_dict(self) -> dict[str, Any]:
        """The whole learned library as JSON-able data (see :mod:`mep_ros.core.learner.library`)."""
        from .library import agent_to_dict

        return agent_to_dict(self)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], interface: WorldInterface) -> "MepAgent":
        """Rebuild an agent from :meth:`to_dict` output (raises :class:`LibraryError`)."""
        from .library import agent_from_dict

        return agent_from_dict(d, interface)


def _bits(x: int) -> list[int]:
    out = []
    while x:
        low = x & -x
        out.append(low.bit_length() - 1)
        x ^= low
    return out


def _finite(x: float) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def _reset_fn(port: WorldPort) -> Callable[[], int] | None:
    fn = getattr(port, "reset", None)
    if callable(fn):
        return fn
    world = getattr(port, "world", None)
    if world is not None and hasattr(world, "reset"):
        return lambda: world.reset()
    return None
