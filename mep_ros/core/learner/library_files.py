"""Skill-library files on disk: atomic save, bounded load, and clean-up of temp files a killed save
left.

:func:`load_library` refuses truncated, oversized, too deeply nested, non-UTF-8 and non-JSON files
with :class:`~mep_ros.core.errors.LibraryError` and then checks the content
(:meth:`MepAgent.from_dict`); :func:`save_library` replaces only a library (or an empty file),
through a temp file in the same opened folder.
"""

from __future__ import annotations

import json
import os
import re
import stat
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..errors import CancelledError, LibraryError, PathError
from ..port import WorldInterface
from ..safe_files import Place, lstat_at, place_of, read_regular, write_atomic
from ..safe_files import kind as file_kind
from . import library_check as chk
from .agent import MepAgent
from .library import FORMAT

#: Largest library file :func:`read_library_json` reads.
MAX_LIBRARY_BYTES = 64 * 1024 * 1024
#: Age after which a temp file of the old naming (no pid in its name) counts as abandoned.
OLD_TEMP_AGE = 600.0
_TEMP_NEW = re.compile(r"([0-9]{1,10})\.[0-9a-f]{12}")
_TEMP_OLD = re.compile(r"[a-z0-9_]{8}")


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, OSError):
        return True  # exists (another user's) or cannot tell: keep its file
    return True


def _place(path: str | os.PathLike[str] | Place, create: bool = False) -> tuple[Place, bool]:
    """(the place, whether it was opened here and is to be closed)."""
    if isinstance(path, Place):
        return path, False
    return place_of(path, create=create), True


def clean_temp_files(path: str | os.PathLike[str] | Place) -> list[str]:
    """Remove temp files of library ``path`` left by a killed save; returns the names removed.

    Removed: ``.{name}.{pid}.{random}.tmp`` whose pid is not alive (never this process's own), and
    old-style ``.{name}.{random}.tmp`` (no pid) older than :data:`OLD_TEMP_AGE` seconds. Only
    regular files in the library's (opened) folder, never followed through symlinks; errors are
    ignored.
    """
    try:
        place, own = _place(path)
    except PathError:
        return []
    try:
        return _clean(place)
    finally:
        if own:
            place.close()


def _clean(place: Place) -> list[str]:
    prefix, removed = "." + place.name + ".", []
    try:
        entries = [
            n for n in os.listdir(place.dir_fd) if n.startswith(prefix) and n.endswith(".tmp")
        ]
    except OSError:
        return removed
    now = time.time()
    for name in entries:
        middle = name[len(prefix) : -len(".tmp")]
        try:
            st = os.stat(name, dir_fd=place.dir_fd, follow_symlinks=False)
            if not stat.S_ISREG(st.st_mode):
                continue
            m = _TEMP_NEW.fullmatch(middle)
            if m:
                pid = int(m.group(1))
                if pid <= 0 or pid == os.getpid() or _pid_alive(pid):
                    continue
            elif not (_TEMP_OLD.fullmatch(middle) and now - st.st_mtime > OLD_TEMP_AGE):
                continue
            os.unlink(name, dir_fd=place.dir_fd)
            removed.append(name)
        except OSError:
            continue
    return removed


#: how an existing file that a save may replace starts: a library (its "format" field first)
_LIBRARY_HEAD = re.compile(rb'\s*\{\s*"format"\s*:\s*"' + re.escape(FORMAT.encode()) + rb'"')


def _check_replaceable(place: Place) -> None:
    """Refuse (:class:`PathError`) to replace anything but a library file, an empty file, or
    nothing."""
    st = lstat_at(place.dir_fd, place.name, place.shown)
    if st is None:
        return
    if not stat.S_ISREG(st.st_mode):
        raise PathError(
            f"{place.shown}: is {file_kind(st.st_mode)}; a save replaces only a library file"
        )
    if st.st_size == 0:
        return
    head = read_regular(place.dir_fd, place.name, MAX_LIBRARY_BYTES, place.shown, prefix=256)
    if not _LIBRARY_HEAD.match(head):
        raise PathError(
            f"{place.shown}: exists and is not a mep_ros skill library (its first bytes are not "
            f'{{"format": "{FORMAT}"...); a save never overwrites another kind of file'
        )


def save_library(agent: MepAgent, path: str | os.PathLike[str] | Place) -> Path:
    """Write the agent's library to ``path`` atomically (temp file in the same opened folder, fsync,
    rename).

    ``path`` is a file name (its folder made if missing) or a :class:`Place` (an opened folder and a
    name, e.g. from :func:`mep_ros.ros.process.paths.open_place`). An existing file is replaced only
    if it is a library (or empty): :class:`PathError` otherwise, and for any file-system failure.
    The temp file is ``.{name}.{pid}.{random}.tmp``; temp files of dead savers are removed first.
    """
    data = json.dumps(agent.to_dict(), separators=(",", ":")).encode("utf-8")
    place, own = _place(path, create=True)
    try:
        _check_replaceable(place)
        _clean(place)
        write_atomic(place.dir_fd, place.name, data, place.shown)
    finally:
        if own:
            place.close()
    return Path(place.path or place.name)


def read_library_json(
    path: str | os.PathLike[str] | Place, cancelled: Callable[[], bool] | None = None
) -> dict[str, Any]:
    """The raw JSON of a library file (raises :class:`LibraryError` on unreadable, oversized or
    non-JSON files).

    Only a regular file is read (a FIFO, device or folder is refused at once, without blocking);
    ``cancelled()`` is polled between chunks (:class:`CancelledError`).
    """
    try:
        place, own = _place(path)
    except PathError as e:
        raise LibraryError(f"library {os.fspath(path)!r}: {e}") from None
    name = place.shown if isinstance(path, Place) else repr(os.fspath(path))
    try:
        raw = read_regular(place.dir_fd, place.name, MAX_LIBRARY_BYTES, name, cancelled=cancelled)
    except PathError as e:
        raise LibraryError(f"library {e}") from None
    finally:
        if own:
            place.close()
    if cancelled is not None and cancelled():
        raise CancelledError(f"library {name}: load cancelled")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise LibraryError(f"library {name}: not UTF-8 text") from e
    try:
        d = json.loads(text)
    except json.JSONDecodeError as e:
        raise LibraryError(
            f"library {name}: not valid JSON (truncated or edited?): {e.msg} at line {e.lineno} "
            f"column {e.colno}"
        ) from e
    except RecursionError as e:
        raise LibraryError(
            f"library {name}: JSON nested too deeply (a library is a few levels deep)"
        ) from e
    except ValueError as e:  # e.g. an integer literal of more than 4,300 digits
        raise LibraryError(f"library {name}: not a valid library: {chk.clip(str(e), 120)}") from e
    if not isinstance(d, dict):
        raise LibraryError(f"library {name}: expected a JSON object")
    return d


def load_library(
    path: str | os.PathLike[str] | Place,
    interface: WorldInterface,
    cancelled: Callable[[], bool] | None = None,
) -> MepAgent:
    """Load a library saved by :func:`save_library` for the world ``interface`` (``cancelled``: see
    :func:`read_library_json`)."""
    clean_temp_files(path)
    d = read_library_json(path, cancelled)
    if cancelled is not None and cancelled():
        raise CancelledError(
            f"library {path.shown if isinstance(path, Place) else os.fspath(path)}: load cancelled"
        )
    try:
        return MepAgent.from_dict(d, interface)
    except LibraryError as e:
        raise LibraryError(
            f"{path.shown if isinstance(path, Place) else os.fspath(path)}: {e}"
        ) from e


__all__ = [
    "MAX_LIBRARY_BYTES",
    "OLD_TEMP_AGE",
    "clean_temp_files",
    "load_library",
    "read_library_json",
    "save_library",
]
