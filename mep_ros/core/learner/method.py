"""MEP as methods of the experiment table: one per named variant in ``VARIANTS`` (``mep``,
``mep_plus``).

Each run: a fresh agent with its own seed trains on ``world.copy()`` (reset with a seed derived
from the run seed) for ``train_steps`` primitive steps (with ``until_learned``: until learned,
capped there), then pursues the world's test goal in one evaluation episode from the initial
state within ``world.episode_length`` steps on another copy of the world (also seeded from the
run seed).
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from ..errors import MepError, PlanningError, SearchBudgetError
from ..methods import RunResult, Status, register, register_budgeted
from ..oracle import shortest_plan
from ..port import LocalPort
from ..seeds import mep_seed
from ..world import World
from .agent import MepAgent
from .config import ABLATIONS, PAPER_READINGS, VARIANTS, MepConfig
from .results import TrainReport

#: The paper's mechanisms and settings (our readings where it is silent; see docs/learner.md).
PAPER_CONFIG = VARIANTS["mep"]
#: Ours, the default learner (``MepConfig()``).
PLUS_CONFIG = VARIANTS["mep_plus"]


def trained_for_run(world: World, config: MepConfig, seed: int) -> tuple[MepAgent, TrainReport]:
    """Run ``seed``'s learner and its training report: trained on a copy of ``world`` reset with the
    run's training seed (every MEP method of the table trains so, which pairs their rows)."""
    train_world = world.copy()
    train_world.reset(seed=mep_seed(seed, "train"))
    port = LocalPort(train_world)
    agent = MepAgent(port.interface, config, mep_seed(seed, "agent"))
    return agent, agent.train(port, config.train_steps)


def eval_port(world: World, seed: int) -> LocalPort:
    """Run ``seed``'s evaluation episode: a copy of ``world`` reset with the run's evaluation
    seed."""
    eval_world = world.copy()
    eval_world.reset(seed=mep_seed(seed, "eval"))
    return LocalPort(eval_world)


@dataclass
class MepMethod:
    """``run(world, seed) -> RunResult`` for one MEP configuration."""

    name: str = "mep"
    config: MepConfig = field(default_factory=MepConfig)

    def run(self, world: World, seed: int) -> RunResult:
        t0 = time.perf_counter()
        try:
            agent, report = trained_for_run(world, self.config, seed)
            t1 = time.perf_counter()
            res = agent.pursue(dict(world.goal), eval_port(world, seed), world.episode_length)
            t2 = time.perf_counter()
        except MepError as e:
            return RunResult(
                self.name,
                world.name,
                seed,
                Status.ERROR,
                0,
                message=f"{type(e).__name__}: {e}",
                train_seconds=time.perf_counter() - t0,
            )
        except Exception as e:
            return RunResult(
                self.name,
                world.name,
                seed,
                Status.ERROR,
                0,
                message=f"{type(e).__name__}: {e}\n{traceback.format_exc(limit=5)}",
                train_seconds=time.perf_counter() - t0,
            )
        status = (
            Status.SUCCESS
            if res.success
            else (Status.FAILURE if res.steps >= world.episode_length else Status.GAVE_UP)
        )
        extra: dict[str, Any] = {
            "arms": report.arms,
            "skills": report.skills,
            "skills_called": res.skills,
            "train_stop": report.stop,
            "config": self.config.to_dict(),
        }
        if not res.success:
            extra["goal_reachable_at_end"] = goal_reachable(world, res.end_state)
        if self.config.conditions:
            from ..model_compare import compare

            extra["exact_share"] = compare(agent.conditions(), world).to_dict()["share_exact"]
        return RunResult(
            self.name,
            world.name,
            seed,
            status,
            res.steps,
            trajectory=res.actions,
            train_steps=report.steps,
            train_seconds=t1 - t0,
            plan_seconds=t2 - t1,
            message=res.message,
            extra=extra,
        )


#: States a failed run's reachability check may expand (then "not known": ``None``).
REACH_CHECK_STATES = 200_000


def goal_reachable(world: World, state: int) -> bool | None:
    """Whether the true world, noise-free, still reaches its goal from ``state``: a failed run whose
    end state cannot (noise cleared a feature no action restores) failed where no agent could
    succeed. ``None`` when the search ran out of states."""
    try:
        shortest_plan(world, state, max_expansions=REACH_CHECK_STATES)
    except SearchBudgetError:
        return None
    except PlanningError:
        return False
    return True


def _factory(name: str, config: MepConfig) -> Callable[[], MepMethod]:
    return lambda: MepMethod(name, config)


for _name, _config in VARIANTS.items():
    register(_name)(_factory(_name, _config))
for _name, _config in ABLATIONS.items():
    register(f"mep_plus-{_name}")(_factory(f"mep_plus-{_name}", _config))
for _name, _config in PAPER_READINGS.items():
    register(f"mep-{_name}")(_factory(f"mep-{_name}", _config))


def _budget_factory(name: str, config: MepConfig) -> Callable[..., MepMethod]:
    """``name@N`` (N steps), ``name@auto`` (until learned, capped at the variant's ``train_steps``),
    ``name@auto:CAP``."""

    def make(steps: int | None, until_learned: bool = False) -> MepMethod:
        if not until_learned:
            return MepMethod(f"{name}@{steps}", config.replace(train_steps=steps))
        label = "auto" if steps is None else f"auto:{steps}"
        return MepMethod(
            f"{name}@{label}",
            config.replace(train_steps=steps or config.train_steps, until_learned=True),
        )

    return make


for _name, _config in VARIANTS.items():
    register_budgeted(_name, until_learned=True)(_budget_factory(_name, _config))
for _name, _config in ABLATIONS.items():
    register_budgeted(f"mep_plus-{_name}", until_learned=True)(
        _budget_factory(f"mep_plus-{_name}", _config)
    )
for _name, _config in PAPER_READINGS.items():
    register_budgeted(f"mep-{_name}", until_learned=True)(_budget_factory(f"mep-{_name}", _config))
