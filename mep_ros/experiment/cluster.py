"""Run the experiment's tasks on an existing Dask distributed cluster (``mep experiment --scheduler
ADDRESS``).

The driver (this process) stays the only writer of ``runs.jsonl``, exactly as with local processes:
the cluster only computes records. So resume works unchanged, and a task whose worker dies is
re-run by the scheduler on another worker (Dask's own rescheduling of a lost worker's tasks) while
the driver keeps at most one record per run key: a run is never counted twice.

Each task carries the text of its world (read here, once per world), so world files need not exist
on the workers' machines; the workers need only the same mep_ros installed (checked at connect).
Start workers with one thread each (``dask worker ADDRESS --nthreads 1``): the planners are
pure Python and hold the GIL, so one process per core is what parallelises.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from ..core.errors import ConfigError, MepError
from ..core.world_file import resolve_world_path
from . import worker
from .worker import DEEP_PREFIX, Task

#: Seconds to wait for the scheduler to answer and for at least one worker to join.
CONNECT_TIMEOUT = 30.0


def _import_distributed():
    try:
        import distributed
    except ImportError:
        raise ConfigError(
            "--scheduler needs the 'distributed' package: pip install 'mep_ros[cluster]'"
        ) from None
    return distributed


def _package_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("mep_ros")
    except PackageNotFoundError:  # pragma: no cover - running from a source tree
        return "unknown"


def worker_info() -> dict[str, Any]:
    """What a worker reports at connect: its mep_ros version, host and PID (run on every worker)."""
    import platform

    return {"mep_ros": _package_version(), "host": platform.node(), "pid": os.getpid()}


def run_task(task: Task, world_text: str | None) -> dict[str, Any]:
    """Worker side: the record of ``task``, its world built from ``world_text`` (cached per
    content).

    ``None``: a generated world (``deep:<seed>``), which the worker generates itself from its seed.
    """
    worker.init_worker()
    if world_text is None:
        return worker.execute_task(task)
    return worker.execute_task(
        dataclasses.replace(task, world_ref=worker.cache_world_text(world_text, task.world_ref))
    )


def task_key(task: Task) -> str:
    """The Dask key of a task: its run key and seed, so a resubmission is recognisably the same
    run."""
    return f"mep-run-{task.world}-{task.method}-{task.run}-{task.seed}"


def iterate(
    tasks: Sequence[Task], address: str, log: Callable[[str], None] | None = None
) -> Iterator[dict[str, Any]]:
    """Yield the record of every task as the cluster at ``address`` finishes it (at most one per run
    key).

    Raises:
        ConfigError: no ``distributed`` package, the scheduler does not answer, no worker joins,
            or the workers run another mep_ros version.
        MepError: a task lost its worker more often than the scheduler allows
            (``distributed.scheduler.allowed-failures``, 3 by default).
    """
    if not tasks:
        return
    distributed = _import_distributed()
    log = log or (lambda msg: None)
    texts: dict[str, str | None] = {}
    for t in tasks:
        if t.world_ref not in texts:
            generated = t.world_ref.startswith(DEEP_PREFIX)
            texts[t.world_ref] = (
                None if generated else resolve_world_path(t.world_ref).read_text(encoding="utf-8")
            )
    try:
        client = distributed.Client(address, timeout=CONNECT_TIMEOUT, set_as_default=False)
    except (OSError, TimeoutError) as e:
        raise ConfigError(f"--scheduler {address}: cannot connect: {e}") from None
    try:
        try:
            client.wait_for_workers(1, timeout=CONNECT_TIMEOUT)
        except TimeoutError:
            raise ConfigError(
                f"--scheduler {address}: no worker joined in {CONNECT_TIMEOUT:.0f} s"
            ) from None
        mine = _package_version()
        infos = client.run(worker_info)
        other = sorted({i["mep_ros"] for i in infos.values()} - {mine})
        if other:
            raise ConfigError(
                f"--scheduler {address}: workers run mep_ros {', '.join(other)}, this is {mine}"
            )
        log(
            f"cluster {address}: {len(infos)} worker(s) on "
            f"{len({i['host'] for i in infos.values()})} host(s)"
        )
        futures = [
            client.submit(
                run_task,
                t,
                texts[t.world_ref],
                key=task_key(t),
                pure=False,
                priority=len(tasks) - i,
            )
            for i, t in enumerate(tasks)
        ]
        seen: set[tuple[str, str, int]] = set()
        for fut in distributed.as_completed(futures, loop=client.loop):
            try:
                rec = fut.result()
            except distributed.KilledWorker as e:
                raise MepError(
                    f"a run lost its worker too often (scheduler's allowed-failures): {e}"
                ) from None
            key = (rec["world"], rec["method"], int(rec["run"]))
            if (
                key in seen
            ):  # pragma: no cover - Dask delivers one result per future; kept as a guard
                continue
            seen.add(key)
            yield rec
    finally:
        client.close()
