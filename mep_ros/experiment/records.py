"""An experiment folder's records: ``runs.jsonl``, one finished run a line, appended (flushed and
fsynced) as it completes and read back to resume; ``meta.json``, what ran, where, on which code."""

from __future__ import annotations

import json
import os
import platform
import time
from pathlib import Path
from typing import Any

from ..core.errors import ConfigError, MepError

RUNS_FILE = "runs.jsonl"
META_FILE = "meta.json"


def read_runs(path: Path) -> list[dict[str, Any]]:
    """The records of a ``runs.jsonl`` (a truncated last line, from an interrupted write, is
    ignored)."""
    if not path.exists():
        return []
    records: list[dict[str, Any]] = []
    with open(path, encoding="utf-8") as f:
        lines = f.read().split("\n")
    for i, line in enumerate(lines):
        line = line.strip()
        if not line:
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            if i >= len(lines) - 2:  # the last line: an interrupted append
                break
            raise MepError(f"{path}: line {i + 1} is not valid JSON") from None
        if not isinstance(rec, dict) or not {"world", "method", "run", "status", "seed"} <= set(
            rec
        ):
            raise MepError(f"{path}: line {i + 1} is not a run record")
        records.append(rec)
    return records


class RunsWriter:
    """Appends run records to a ``runs.jsonl``, each flushed and fsynced before the next."""

    def __init__(self, path: Path) -> None:
        self.path = path
        # drop a truncated last line (an interrupted append) so every record starts on its own line
        if path.exists() and path.stat().st_size:
            data = path.read_bytes()
            if not data.endswith(b"\n"):
                with open(path, "r+b") as f:
                    f.truncate(data.rfind(b"\n") + 1)
        self.f = open(path, "a", encoding="utf-8")  # closed by close()

    def write(self, record: dict[str, Any]) -> None:
        self.f.write(json.dumps(record, separators=(",", ":")) + "\n")
        self.f.flush()
        os.fsync(self.f.fileno())

    def close(self) -> None:
        self.f.close()


def previous_runs(
    out: Path, seed: int, resume: bool, overwrite: bool
) -> tuple[list[dict[str, Any]], float]:
    """The records already in ``out`` and the seconds they took, by the rules of ``--resume`` and
    ``--overwrite`` (``([], 0.0)`` for a new folder).

    Raises:
        ConfigError: runs there without ``resume`` or ``overwrite``, or a resume with another seed.
    """
    runs_path, meta_path = out / RUNS_FILE, out / META_FILE
    if not (runs_path.exists() and runs_path.stat().st_size):
        return [], 0.0
    if overwrite:
        runs_path.unlink()
        return [], 0.0
    if not resume:
        raise ConfigError(
            f"{runs_path} already holds runs; pass --resume to continue it, "
            "--overwrite to start again, or choose another --out"
        )
    previous = read_runs(runs_path)
    prior_elapsed = 0.0
    if meta_path.exists():
        try:
            old = json.loads(meta_path.read_text(encoding="utf-8"))
            prior_elapsed = float(old.get("elapsed_seconds") or 0.0)
        except (ValueError, OSError):
            old = {}
        if "seed" in old and old["seed"] != seed:
            raise ConfigError(
                f"--resume with seed {seed}, but {out} was started with seed {old['seed']}"
            )
    return previous, prior_elapsed


def done_runs(
    previous: list[dict[str, Any]], wanted: dict[tuple[str, str, int], Any], runs_path: Path
) -> dict[tuple[str, str, int], dict[str, Any]]:
    """The records of ``previous`` that are runs of ``wanted`` (tasks by key), by key.

    Raises:
        ConfigError: a run recorded with another seed than its task's (another ``--seed``).
    """
    done: dict[tuple[str, str, int], dict[str, Any]] = {}
    for r in previous:
        key = (r["world"], r["method"], int(r["run"]))
        if key in wanted:
            if r["seed"] != wanted[key].seed:
                raise ConfigError(
                    f"{runs_path}: run {key} has seed {r['seed']}, expected {wanted[key].seed} "
                    "(another --seed?)"
                )
            done[key] = r
    return done


def run_meta(spec: Any) -> dict[str, Any]:
    """What ``meta.json`` says of an :class:`~.runner.ExperimentSpec` run from here, now."""
    return {
        "command": spec.command,
        "worlds": spec.worlds,
        "methods": spec.methods,
        "runs": spec.runs,
        "seed": spec.seed,
        "jobs": spec.jobs,
        "started": time.strftime("%Y-%m-%d %H:%M:%S"),
        "scheduler": spec.scheduler,
        "host": f"{platform.node()} ({os.cpu_count()} cpus), Python {platform.python_version()}",
        "git_commit": _git_commit(),
        "git_modified": _git_modified(),
    }


def _git_commit() -> str | None:
    """The commit of the code that ran (``None`` outside a git checkout)."""
    import subprocess

    try:
        root = Path(__file__).resolve().parents[2]
        out = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            check=False,
        )
        return out.stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


def _git_modified() -> list[str] | None:
    """Package files that differ from the commit (uncommitted edits that took part in the run)."""
    import subprocess

    try:
        root = Path(__file__).resolve().parents[2]
        out = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--", "mep_ros", "worlds"],
            capture_output=True,
            text=True,
            timeout=5,
            check=False,
        )
        return (
            [line[3:] for line in out.stdout.splitlines() if line.strip()]
            if out.returncode == 0
            else None
        )
    except (OSError, subprocess.SubprocessError):
        return None
