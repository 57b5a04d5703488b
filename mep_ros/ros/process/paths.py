"""Paths taken from parameters and requests: confined to allowed directories, opened without a race.

A path is placed lexically (``~`` and ``..`` folded, relative to the working directory) in one of
the allowed directories, then opened component by component from that directory's descriptor
with no symlink followed (:mod:`mep_ros.core.safe_files`): a folder swapped for a symlink at any
moment is refused where it is met, so no write, temp file included, can land outside. Files
under a recording (a folder holding a rosbag2 ``metadata.yaml`` or ``.mcap`` files) are never
written by a library save.
"""

from __future__ import annotations

import os
from pathlib import Path

from mep_ros.core.errors import ConfigError, PathError
from mep_ros.core.safe_files import Place, open_dir, open_root, reason

ALLOWED_DIRS_DOC = (
    "directories that library/bag paths may be in, ':'-separated ('' = the current directory); "
    "a path outside them, or through a symlink, is refused"
)
#: names that mark a folder as a recording (rosbag2 metadata, MCAP parts, a file being written)
RECORDING_SUFFIXES = (".mcap", ".mcap.active", ".db3")


def allowed_dirs(text: str) -> list[Path]:
    """The directories of parameter ``allowed_dirs`` (``''`` = the working directory)."""
    parts = [p for p in str(text).split(":") if p.strip()] or [os.getcwd()]
    return [Path(p).expanduser().resolve() for p in parts]


def _placed(path: str, allowed: list[Path], what: str) -> tuple[Path, list[str]]:
    """(the allowed folder, the components below it) of ``path``: placed as written, else as
    resolved now.

    The second try lets a path through a symlink *above* the allowed folder (``/home/me/link/runs``
    for the allowed ``/data/runs``) be used; the file is still reached by a walk with no symlink
    followed below the allowed folder.
    """
    p = os.path.normpath(os.path.join(os.getcwd(), os.path.expanduser(str(path))))
    for resolve in (False, True):
        if resolve:
            try:
                p = os.path.realpath(p)
            # a component changed while it was resolved (readlink of a swapped link)
            except OSError as e:
                raise PathError(
                    f"{what} {str(path)[:200]!r}: changed while it was resolved: {reason(e)}"
                ) from None
        for d in allowed:
            ds = str(d)
            if p == ds or p.startswith(ds.rstrip("/") + "/"):
                return d, [c for c in p[len(ds) :].split("/") if c]
    raise ConfigError(
        f"{what} {str(path)[:200]!r} is outside the allowed directories "
        f"({', '.join(map(str, allowed))}); set parameter allowed_dirs to widen them"
    )


def confine(path: str, allowed: list[Path], what: str) -> Path:
    """``path`` made absolute (``~`` and ``..`` folded); :class:`ConfigError` if it is outside
    ``allowed``.

    A first check (at start, for a parameter); the file itself is reached with :func:`open_place`.
    """
    root, parts = _placed(path, allowed, what)
    return root.joinpath(*parts)


def is_recording(dir_fd: int) -> bool:
    """Whether the opened folder holds a recording (``metadata.yaml`` or bag files)."""
    try:
        names = os.listdir(dir_fd)
    except OSError:
        return False
    return any(n == "metadata.yaml" or n.endswith(RECORDING_SUFFIXES) for n in names)


def open_place(
    path: str, allowed: list[Path], what: str, create: bool = False, not_in_recording: bool = False
) -> Place:
    """The :class:`~mep_ros.core.safe_files.Place` of file ``path``: its folder opened from an
    allowed one.

    Args:
        path: the path as given (absolute, or relative to the working directory).
        allowed: the allowed directories (:func:`allowed_dirs`).
        what: what the path is, for messages (``"library path"``).
        create: make missing folders below the allowed directory.
        not_in_recording: refuse (:class:`PathError`) a file in or under a recording's folder.
    Raises:
        ConfigError: outside ``allowed``. PathError: a symlink met, a file where a folder is, an OS
        error.
    """
    root, parts = _placed(path, allowed, what)
    shown = f"{what} {str(path)[:200]!r}"
    if not parts:
        raise PathError(f"{shown}: names an allowed folder itself, not a file in it")
    fd = open_root(str(root))
    try:
        for i, part in enumerate(parts[:-1]):
            if not_in_recording and is_recording(fd):
                raise PathError(
                    f"{shown}: {str(root.joinpath(*parts[:i])) or '/'} holds a recording "
                    "(metadata.yaml or .mcap files): a library is never written there"
                )
            nxt = open_dir(fd, [part], shown, create=create)
            os.close(fd)
            fd = nxt
        name = parts[-1]
        if not_in_recording and (
            is_recording(fd) or name == "metadata.yaml" or name.endswith(RECORDING_SUFFIXES)
        ):
            raise PathError(
                f"{shown}: {root.joinpath(*parts[:-1])} holds a recording (metadata.yaml or .mcap "
                "files): a library is never written there"
            )
        return Place(fd, name, shown, str(root.joinpath(*parts)))
    except BaseException:
        os.close(fd)
        raise


def open_folder(path: str, allowed: list[Path], what: str, create: bool = False) -> int:
    """A descriptor of folder ``path`` (made when ``create``), opened from an allowed folder with no
    symlink followed."""
    root, parts = _placed(path, allowed, what)
    fd = open_root(str(root))
    try:
        return open_dir(fd, parts, f"{what} {str(path)[:200]!r}", create=create)
    finally:
        os.close(fd)
