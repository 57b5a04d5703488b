"""The worker side of an experiment: a task (one run), the process's world cache, and a task run
into its record.

One module owns this state, whoever runs the tasks: this process (``jobs == 1``), a pool of local
processes (:mod:`.runner`), or Dask workers on other hosts (:mod:`.cluster`).
"""

from __future__ import annotations

import hashlib
import os
import time
import traceback
from dataclasses import dataclass
from typing import Any

from ..core.errors import ConfigError
from ..core.methods import get_method
from ..core.world import World
from ..core.world_file import load_world, world_from_text

#: A generated deep world as a world ref: ``deep:<seed>``.
DEEP_PREFIX = "deep:"
#: ``pddl:DOMAIN.pddl:PROBLEM.pddl``: a PDDL problem grounded into a world
#: (mep_ros.core.pddl_worlds)
PDDL_PREFIX = "pddl:"


@dataclass(frozen=True)
class Task:
    """One run: a world (as given), its label in the tables, a method, a run index and its seed."""

    world_ref: str
    world: str
    method: str
    run: int
    seed: int

    @property
    def key(self) -> tuple[str, str, int]:
        return self.world, self.method, self.run


def load_ref(ref: str) -> World:
    """A world from a ref: a built-in name, a world file, or ``deep:<seed>`` (a generated deep
    world)."""
    if ref.startswith(DEEP_PREFIX):
        from ..core.generator import deep_world

        try:
            seed = int(ref[len(DEEP_PREFIX) :])
        except ValueError:
            raise ConfigError(f"worlds: {ref!r}: expected deep:<seed>") from None
        return deep_world(seed)
    if ref.startswith(PDDL_PREFIX):
        from ..core.pddl_worlds import load_pddl_world

        domain, sep, problem = ref[len(PDDL_PREFIX) :].partition(":")
        if not sep or not domain or not problem:
            raise ConfigError(
                f"worlds: {ref!r}: expected pddl:DOMAIN.pddl:PROBLEM.pddl (or "
                f"pddl:DOMAIN.pddl:FOLDER)"
            )
        return load_pddl_world(domain, problem)
    return load_world(ref)


#: This process's worlds by ref (or by ``sha256:`` of a world's text, :func:`cache_world_text`),
#: each built once.
_WORLD_CACHE: dict[str, World] = {}


def init_worker() -> None:
    """Set up a worker process: one core for the numeric libraries (the parallelism is one process
    per core)."""
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")


def cache_world_text(text: str, ref: str) -> str:
    """Build the world of a world file's ``text`` (``ref`` names it in errors) once per content; its
    cache key, a world ref for :func:`execute_task` (a worker on another host need not have the
    file)."""
    key = "sha256:" + hashlib.sha256(text.encode("utf-8")).hexdigest()
    if key not in _WORLD_CACHE:
        _WORLD_CACHE[key] = world_from_text(text, ref)
    return key


def execute_task(task: Task) -> dict[str, Any]:
    """Run one task and return its record (a planner's exception becomes ``status: error``)."""
    t0 = time.perf_counter()
    record: dict[str, Any] = {
        "world": task.world,
        "method": task.method,
        "run": task.run,
        "seed": task.seed,
    }
    try:
        world = _WORLD_CACHE.get(task.world_ref)
        if world is None:
            world = _WORLD_CACHE[task.world_ref] = load_ref(task.world_ref)
        planner = get_method(task.method)
        result = planner.run(world.copy(), task.seed)
        d = result.to_dict()
        d.pop("world", None)
        d.pop("method", None)
        d.pop("seed", None)
        record.update(d)
    except Exception as e:  # a failing run is a result, not a crash of the table
        record.update(
            {
                "status": "error",
                "steps": 0,
                "trajectory": [],
                "train_steps": 0,
                "train_seconds": 0.0,
                "plan_seconds": 0.0,
                "message": f"{type(e).__name__}: {e}",
                "extra": {"traceback": traceback.format_exc(limit=8)},
            }
        )
    record["wall_seconds"] = time.perf_counter() - t0
    return record
