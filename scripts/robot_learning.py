#!/usr/bin/env python3
"""Experiment: how well each learner variant learns the demo robot cells, in process, on the robots'
own physics.

The robot processes' physics (``Cell`` of ``examples/tabletop_robot.py`` and
``examples/parcel_robot.py``: hidden success rules, failed calls, sensor noise) are driven without
ROS through a port that does what the bridge does: the features are the robot file's predicates over
the sensors' readings, a guard that does not hold refuses the step (no call), a failed call is still
a step. A run = a fresh cell and learner with the run's seed, training for the budget (or until
learned, the budget the cap), then the robot file's evaluation episodes (10), each from a reset, at
most ``episode_length`` steps, as ``mep run --robot`` does. An oracle (the hand-written shortest
policy, re-planned after every step) plays the same number of episodes on a cell of the same seed:
the floor on steps.

    python scripts/robot_learning.py [--cells tabletop,parcel] [--variants mep,mep_plus] [--budgets
    400,800,auto:800]
                                     [--place [--place-allowed EXPR]] [--runs 50] [--seed 1000]
                                     [--jobs 2] [--out /tmp/robot_learning.json]
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any, Callable

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from mep_ros.core.baselines._sim import derive_seed  # noqa: E402
from mep_ros.core.errors import UnknownNameError  # noqa: E402
from mep_ros.core.learner import MepAgent  # noqa: E402
from mep_ros.core.methods import get_method  # noqa: E402
from mep_ros.core.robot_file import load_robot  # noqa: E402
from mep_ros.core.robot_spec import RobotSpec  # noqa: E402
from mep_ros.experiment.table import wilson_interval  # noqa: E402


def _module(name: str) -> Any:
    spec = importlib.util.spec_from_file_location(name, REPO / "examples" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)  # type: ignore[union-attr]
    return mod


def _move(cell: Any, target: int) -> bool:
    start = cell.start_move(target)
    if start is None:
        return False
    cell.move_step(target, start, 1.0)
    return True


def tabletop() -> tuple[
    Callable[[int], Any], dict[str, str], dict[str, Callable[[Any], Any]], Callable
]:
    m = _module("tabletop_robot")
    readings = {
        "arm_at_cup": "x",
        "holding": "in_gripper",
        "cup_on_shelf": "weight",
        "area_clear": "area_clear",
    }
    calls = {
        "grasp": lambda c: c.grip(True),
        "release": lambda c: c.grip(False),
        "move_to_cup": lambda c: _move(c, m.CUP),
        "move_to_shelf": lambda c: _move(c, m.SHELF),
        "place": lambda c: c.grip(False),
    }

    def oracle(s: dict[str, int]) -> str:
        if s["holding"]:
            return "move_to_shelf" if s["arm_at_cup"] else "release"
        return "grasp" if s["arm_at_cup"] else "move_to_cup"

    return m.Cell, readings, calls, oracle


def parcel() -> tuple[
    Callable[[int], Any], dict[str, str], dict[str, Callable[[Any], Any]], Callable
]:
    m = _module("parcel_robot")
    readings = {
        "door_closed": "door_closed",
        "parcel_on_belt": "belt_load",
        "parcel_at_scanner": "beam",
        "label_read": "code",
        "diverter_to_cart": "diverter",
        "cart_docked": "cart_x",
        "parcel_in_cart": "cart_weight",
    }
    calls = {
        "close_door": lambda c: c.door(True),
        "open_door": lambda c: c.door(False),
        "release_parcel": lambda c: c.release(),
        "advance_belt": lambda c: c.advance(),
        "read_label": lambda c: c.read(),
        "divert_to_cart": lambda c: c.divert(True),
        "divert_to_reject": lambda c: c.divert(False),
        "dock_cart": lambda c: _move(c, m.DOCKED),
        "park_cart": lambda c: _move(c, m.PARKED),
        "push_parcel": lambda c: c.push(),
    }
    order = [
        ("door_closed", "close_door"),
        ("parcel_on_belt", "release_parcel"),
        ("parcel_at_scanner", "advance_belt"),
        ("label_read", "read_label"),
        ("diverter_to_cart", "divert_to_cart"),
        ("cart_docked", "dock_cart"),
    ]

    def oracle(s: dict[str, int]) -> str:
        return next((a for f, a in order if not s[f]), "push_parcel")

    return m.Cell, readings, calls, oracle


CELLS = {"tabletop": tabletop, "parcel": parcel}


class CellPort:
    """A WorldPort over a robot cell's physics that does what the bridge does (predicates, guards,
    readback)."""

    def __init__(
        self, spec: RobotSpec, cell: Any, readings: dict[str, str], calls: dict[str, Callable]
    ) -> None:
        self.spec, self.cell, self.readings = spec, cell, readings
        self.interface = spec.interface()
        self.calls = [calls[a.name] for a in spec.actions]

    def observe(self) -> int:
        r = self.cell.readings()
        return sum(
            int(f.predicate(r[self.readings[f.name]])) << i
            for i, f in enumerate(self.spec.features)
        )

    def reset(self) -> int:
        self.cell.reset()
        return self.observe()

    def act(self, a: int) -> int:
        if self.spec.actions[a].guard_holds(self.observe()):
            self.calls[a](self.cell)
        return self.observe()

    def named(self) -> dict[str, int]:
        s = self.observe()
        return {f: (s >> i) & 1 for i, f in enumerate(self.spec.feature_names)}


def _spec(cell: str, place: bool | str) -> RobotSpec:
    """The cell's robot file; for the tabletop with ``place``, plus a 'place' action (a string: its
    ``allowed`` guard)."""
    spec = load_robot(REPO / "config" / "robots" / f"{cell}.yaml")
    if (
        cell == "tabletop" and place
    ):  # the docs' alternative for mep_plus: the goal as a known effect of 'place'
        import yaml

        data = yaml.safe_load(Path(spec.source).read_text())
        release = next(a for a in data["actions"] if a["name"] == "release")
        data["actions"].append({**release, "name": "place", "effects": {"cup_on_shelf": 1}})
        if isinstance(place, str):
            data["actions"][-1]["allowed"] = place
        from mep_ros.core.robot_file import robot_from_dict

        spec = robot_from_dict(data, spec.source)
    return spec


def _config(variant: str):
    """The learner settings of an MEP method id of the experiment (``mep``,
    ``mep_plus-no_goal_share``, ...)."""
    try:
        config = getattr(get_method(variant), "config", None)
    except UnknownNameError as e:
        raise SystemExit(f"--variants: {e}") from None
    if config is None:
        raise SystemExit(f"--variants: {variant!r} is not an MEP learner")
    return config


def one_run(task: tuple[str, str, str, int, bool | str]) -> dict[str, Any]:
    cell_name, variant, budget, seed, place = task
    make, readings, calls, oracle = CELLS[cell_name]()
    spec = _spec(cell_name, place)
    until = budget.startswith("auto")
    steps = int(budget.split(":")[1]) if until else int(budget)
    port = CellPort(spec, make(derive_seed(seed, "cell", cell_name)), readings, calls)
    agent = MepAgent(spec.interface(), _config(variant), seed=derive_seed(seed, "agent", cell_name))
    port.reset()
    rep = agent.train(port, steps, until_learned=until)
    goal, ep_len = dict(spec.goal), spec.episode_length
    wins, used = [], []
    for _ in range(spec.training.episodes):
        port.reset()
        r = agent.pursue(goal, port, ep_len)
        wins.append(bool(r.success))
        if r.success:
            used.append(r.steps)
    oport = CellPort(spec, make(derive_seed(seed, "oracle", cell_name)), readings, calls)
    names = spec.interface().actions
    ostp = []
    for _ in range(spec.training.episodes):
        oport.reset()
        for k in range(1, ep_len + 1):
            oport.act(names.index(oracle(oport.named())))
            if all(oport.named()[f] == v for f, v in goal.items()):
                ostp.append(k)
                break
    return {
        "cell": cell_name,
        "variant": variant,
        "budget": budget,
        "seed": seed,
        "place": place,
        "train_steps": rep.steps,
        "stop": rep.stop,
        "wins": sum(wins),
        "episodes": len(wins),
        "steps": used,
        "oracle_steps": ostp,
    }


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    n = len(rows)
    good = sum(r["wins"] >= 9 for r in rows)
    eps = sum(r["episodes"] for r in rows)
    wins = sum(r["wins"] for r in rows)
    steps = [s for r in rows for s in r["steps"]]
    ostp = [s for r in rows for s in r["oracle_steps"]]
    lo, hi = wilson_interval(good, n)
    elo, ehi = wilson_interval(wins, eps)
    return {
        "runs": n,
        "runs_9of10": good,
        "runs_9of10_ci95": [lo, hi],
        "episode_success": wins / eps,
        "episode_ci95": [elo, ehi],
        "steps_mean": statistics.fmean(steps) if steps else None,
        "oracle_steps_mean": statistics.fmean(ostp) if ostp else None,
        "steps_vs_oracle": (statistics.fmean(steps) / statistics.fmean(ostp))
        if steps and ostp
        else None,
        "train_steps_median": statistics.median(r["train_steps"] for r in rows),
        "stopped_learned": sum(r["stop"] == "learned" for r in rows),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cells", default="tabletop,parcel", help="demo robot cells, comma-separated")
    ap.add_argument(
        "--variants", default="mep,mep_plus", help="learner variants, comma-separated"
    )
    ap.add_argument(
        "--budgets", default="400,800,auto:800", help="steps, or auto:CAP = until learned"
    )
    ap.add_argument(
        "--place",
        action="store_true",
        help="tabletop: add a 'place' action whose known effect is the goal",
    )
    ap.add_argument(
        "--place-allowed", default="", help="with --place: its safety guard, e.g. 'arm_at_cup == 0'"
    )
    ap.add_argument("--runs", type=int, default=50, help="runs per cell, variant and budget")
    ap.add_argument("--seed", type=int, default=1000, help="runs use seeds SEED..SEED+RUNS-1")
    ap.add_argument("--jobs", type=int, default=2, help="runs in parallel (default 2)")
    ap.add_argument("--out", default="", help="also write the table and the runs to this JSON file")
    a = ap.parse_args(argv)
    place = (a.place_allowed or True) if a.place else False
    for v in a.variants.split(","):
        _config(v)  # an unknown name stops here, before any run
    tasks = [
        (c, v, b, a.seed + i, place)
        for c in a.cells.split(",")
        for v in a.variants.split(",")
        for b in a.budgets.split(",")
        for i in range(a.runs)
    ]
    with ProcessPoolExecutor(a.jobs) as pool:
        rows = list(pool.map(one_run, tasks, chunksize=4))
    table = []
    print(
        "| cell | variant | budget | runs >= 9/10 (95 % CI) | episodes | steps (oracle) | vs "
        "oracle | train steps |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for c in a.cells.split(","):
        for v in a.variants.split(","):
            for b in a.budgets.split(","):
                s = summarise(
                    [r for r in rows if (r["cell"], r["variant"], r["budget"]) == (c, v, b)]
                )
                table.append({"cell": c, "variant": v, "budget": b, "place": place, **s})
                lo, hi = s["runs_9of10_ci95"]
                st = (
                    f"{s['steps_mean']:.2f} ({s['oracle_steps_mean']:.2f})"
                    if s["steps_mean"]
                    else "-"
                )
                ratio = f"{s['steps_vs_oracle']:.2f}x" if s["steps_vs_oracle"] else "-"
                print(
                    f"| {c} | {v} | {b} | {s['runs_9of10']}/{s['runs']} ({lo:.0%}-{hi:.0%}) | "
                    f"{s['episode_success']:.1%} | {st} | {ratio} | {s['train_steps_median']:.0f} "
                    f"|",
                    flush=True,
                )
    if a.out:
        Path(a.out).write_text(
            json.dumps({"args": vars(a), "table": table, "runs": rows}, indent=1)
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
