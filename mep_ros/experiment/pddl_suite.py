"""The PDDL benchmark suite: PDDLGym's problem files fetched into a cache, the smallest solvable
ones grounded to worlds.

The files come from the ``pddlgym`` 0.0.7 wheel on the package index (MIT): ``pip download`` into
``~/.cache/mep_ros/pddlgym-0.0.7`` (``MEP_CACHE`` moves it), and only its ``pddlgym/pddl/`` folder
is read; its gym code is never imported or installed, and nothing is copied into the repository. For
each domain of :data:`DOMAINS`, the problems are grounded (cheap), ordered by size (features, then
actions), and the first :data:`PER_DOMAIN` within the limits (<= 100 features, <= 300 ground
actions, a shortest plan of <= 20 steps) become world files in ``<cache>/worlds/``. docs/pddl.md.
"""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from dataclasses import dataclass
from pathlib import Path

import yaml

from ..core.errors import MepError, PlanningError
from ..core.pddl_worlds import PddlError, import_world, pddl_problems

WHEEL = "pddlgym==0.0.7"
DOMAINS = (
    "blocks",
    "gripper",
    "easygripper",
    "onearmedgripper",
    "hanoi",
    "manyferry",
    "elevator",
    "travel",
    "rearrangement",
    "depot",
    "manylogistics",
    "minecraft",
    "baking",
    "spannerlearning",
    "newspapers",
    "visit_all",
    "manymiconic",
    "hiking",
)
PER_DOMAIN = 2
MAX_FEATURES, MAX_ACTIONS, MAX_PLAN = 100, 300, 20


@dataclass(frozen=True)
class SuiteWorld:
    """One problem of the suite: its world file and sizes."""

    domain: str
    problem: str
    path: Path
    features: int
    actions: int
    plan: int


def cache_dir() -> Path:
    """Where the wheel, its PDDL files and the suite's worlds are kept."""
    return Path(os.environ.get("MEP_CACHE") or Path.home() / ".cache" / "mep_ros") / WHEEL.replace(
        "==", "-"
    )


def pddl_dir(progress=print) -> Path:
    """PDDLGym's ``pddl/`` folder, fetched once (``pip download --no-deps``) and extracted from the
    wheel."""
    root = cache_dir()
    out = root / "pddlgym" / "pddl"
    if out.is_dir():
        return out
    root.mkdir(parents=True, exist_ok=True)
    wheels = sorted(root.glob("pddlgym-*.whl"))
    if not wheels:
        progress(f"fetching {WHEEL} (PDDL files only are used) into {root} ...")
        r = subprocess.run(
            [
                sys.executable,
                "-m",
                "pip",
                "download",
                "-q",
                "--no-deps",
                "--disable-pip-version-check",
                WHEEL,
                "-d",
                str(root),
            ],
            capture_output=True,
            text=True,
        )
        wheels = sorted(root.glob("pddlgym-*.whl"))
        if r.returncode != 0 or not wheels:
            raise MepError(
                f"pddl suite: pip download {WHEEL} failed: {(r.stderr or r.stdout).strip()[-300:]}"
            )
    with zipfile.ZipFile(wheels[0]) as z:
        for name in z.namelist():
            if name.startswith("pddlgym/pddl/") and name.endswith(".pddl"):
                z.extract(name, root)
    return out


def build_suite(
    domains: tuple[str, ...] = DOMAINS, per_domain: int = PER_DOMAIN, progress=print
) -> list[SuiteWorld]:
    """The suite's worlds (written once into ``<cache>/worlds/``, reused after)."""
    src = pddl_dir(progress)
    wdir = cache_dir() / "worlds"
    wdir.mkdir(parents=True, exist_ok=True)
    index = cache_dir() / "suite_index.yaml"
    known = yaml.safe_load(index.read_text()) if index.is_file() else {}
    out: list[SuiteWorld] = []
    for d in domains:
        key = f"{d}@{per_domain}"
        if key not in known:
            known[key] = _choose(src, d, per_domain, wdir, progress)
            index.write_text(yaml.safe_dump(known))
        out.extend(
            SuiteWorld(d, e["problem"], wdir / e["file"], e["features"], e["actions"], e["plan"])
            for e in known[key]
        )
    return out


def _choose(src: Path, domain: str, per_domain: int, wdir: Path, progress) -> list[dict]:
    dom = src / f"{domain}.pddl"
    sized = []
    for p in pddl_problems(src / domain):
        try:
            data = import_world(dom, p, max_expansions=0)
        except PddlError:
            continue
        n_f, n_a = len(data["features"]), len(data["actions"])
        if n_f <= MAX_FEATURES and n_a <= MAX_ACTIONS:
            sized.append((n_f, n_a, p))
    chosen = []
    for n_f, n_a, p in sorted(sized, key=lambda t: (t[0], t[1])):
        try:
            data = import_world(dom, p, max_expansions=100_000)
        except (PddlError, PlanningError):
            continue
        from ..core.oracle import shortest_plan
        from ..core.world_file import world_from_dict

        plan = len(shortest_plan(world_from_dict(data, str(p))))
        if plan > MAX_PLAN:
            continue
        f = f"{data['name']}.yaml"
        (wdir / f).write_text(yaml.safe_dump(data, sort_keys=False, width=100))
        chosen.append({"problem": p.name, "file": f, "features": n_f, "actions": n_a, "plan": plan})
        progress(f"  {domain}/{p.name}: {n_f} features, {n_a} actions, plan {plan}")
        if len(chosen) == per_domain:
            break
    return chosen
