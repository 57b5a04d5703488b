"""Paths taken from parameters and requests: confined to allowed directories, checked at every use."""

from __future__ import annotations

import os
from pathlib import Path

from mep_ros.core.errors import ConfigError

ALLOWED_DIRS_DOC = ("directories that library/bag paths may be in, ':'-separated ('' = the current directory); "
                    "a path that resolves outside them is refused")


def allowed_dirs(text: str) -> list[Path]:
    """The directories of parameter ``allowed_dirs`` (``''`` = the working directory)."""
    parts = [p for p in str(text).split(":") if p.strip()] or [os.getcwd()]
    return [Path(p).expanduser().resolve() for p in parts]


def confine(path: str, allowed: list[Path], what: str) -> Path:
    """``path`` resolved now (symlinks and ``..`` included); :class:`ConfigError` if it leaves ``allowed``.

    Call it at the moment of use: a folder replaced by a symlink after start is caught then.
    """
    p = Path(str(path)).expanduser()
    resolved = (p if p.is_absolute() else Path(os.getcwd()) / p).resolve()
    if not any(resolved == d or d in resolved.parents for d in allowed):
        raise ConfigError(f"{what} {str(path)[:200]!r} resolves outside the allowed directories "
                          f"({', '.join(map(str, allowed))}); set parameter allowed_dirs to widen them")
    return resolved
