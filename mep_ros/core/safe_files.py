"""Files opened relative to an opened directory, no symlink followed at any component: the race-free
file layer.

A path is never checked and then opened by name: :func:`open_dir` walks it one component at a
time from an opened directory (``O_DIRECTORY | O_NOFOLLOW`` at every step, ``mkdir`` relative to
the parent's descriptor), so a folder swapped for a symlink between two calls is refused at the
step where it is met, never followed. Every atomic write of the package is :func:`atomic_write_at`
(one guarantee: a temp file in the same folder, fsync it, rename, fsync the folder; path and
file-object forms :func:`atomic_write`, :func:`atomic_file`, :func:`atomic_write_all`), its temp
file created and renamed inside one opened directory; :func:`read_regular` opens with ``O_NONBLOCK``
and ``fstat`` s before reading, so a FIFO, a device or a directory is refused without blocking, and
reads a bounded number of bytes in chunks, polling ``cancelled``. Every failure of the
descriptor-based functions is a :class:`PathError` naming the path and the reason (never a bare
``OSError``); the path forms of the atomic write raise ``OSError`` as ``open`` does.
"""

from __future__ import annotations

import contextlib
import errno
import os
import secrets
import stat
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from .errors import CancelledError, PathError

_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_CLOEXEC = getattr(os, "O_CLOEXEC", 0)
_DIR_FLAGS = os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) | _NOFOLLOW | _CLOEXEC
#: bytes read at a time by :func:`read_regular` (``cancelled`` is polled between chunks)
CHUNK = 1 << 20


def reason(e: OSError) -> str:
    """The OS reason of ``e`` in words (``'Permission denied'``)."""
    return e.strerror or type(e).__name__


def open_dir(root_fd: int, parts: Sequence[str], shown: str, create: bool = False) -> int:
    """A new descriptor of directory ``root_fd/parts...``, walked without following any symlink.

    Args:
        root_fd: an opened directory (not closed here).
        parts: the components below it (no ``''``, ``'.'`` or ``'..'``).
        shown: the path as named in errors.
        create: make missing directories (mode 0o755, relative to their parent's descriptor).
    """
    fd, i = os.dup(root_fd), 0
    try:
        for i, part in enumerate(parts):
            if part in ("", ".", "..") or "/" in part:
                raise PathError(f"{shown}: component {part!r} is not allowed")
            try:
                nxt = os.open(part, _DIR_FLAGS, dir_fd=fd)
            except FileNotFoundError:
                if not create:
                    raise PathError(
                        f"{shown}: folder {'/'.join(parts[: i + 1])!r} does not exist"
                    ) from None
                try:
                    os.mkdir(part, 0o755, dir_fd=fd)
                except FileExistsError:
                    pass  # made meanwhile by someone else: opened (and checked) below
                nxt = os.open(part, _DIR_FLAGS, dir_fd=fd)
            os.close(fd)
            fd = nxt
        return fd
    except OSError as e:
        where = "/".join(parts[: i + 1]) if parts else "."
        try:
            if e.errno in (
                errno.ELOOP,
                errno.ENOTDIR,
            ):  # Linux: ENOTDIR for O_DIRECTORY | O_NOFOLLOW on a symlink
                try:
                    st = lstat_at(fd, parts[i]) if parts else None
                except PathError:
                    st = None
                what = (
                    "a symbolic link (not followed)"
                    if st is not None and stat.S_ISLNK(st.st_mode)
                    else "not a folder"
                )
                raise PathError(f"{shown}: {where!r} is {what}") from None
            raise PathError(f"{shown}: cannot open folder {where!r}: {reason(e)}") from None
        finally:
            os.close(fd)
    except BaseException:
        os.close(fd)
        raise


def open_root(path: str) -> int:
    """A descriptor of the absolute, symlink-free directory ``path``, walked from ``/`` with no
    symlink followed."""
    parts = [p for p in path.split("/") if p]
    root = os.open("/", _DIR_FLAGS)
    try:
        return open_dir(root, parts, path)
    finally:
        os.close(root)


def lstat_at(dir_fd: int, name: str, shown: str = "") -> os.stat_result | None:
    """``lstat`` of ``name`` in ``dir_fd`` (``None`` if there is nothing of that name;
    :class:`PathError` on an OS error)."""
    try:
        return os.stat(name, dir_fd=dir_fd, follow_symlinks=False)
    except FileNotFoundError:
        return None
    except OSError as e:
        raise PathError(f"{shown or name}: cannot stat: {reason(e)}") from None


def read_regular(
    dir_fd: int,
    name: str,
    max_bytes: int,
    shown: str,
    *,
    prefix: int = 0,
    cancelled: Callable[[], bool] | None = None,
) -> bytes:
    """The bytes of regular file ``name`` in ``dir_fd`` (at most ``max_bytes``; ``prefix`` > 0: only
    that many).

    Refused with :class:`PathError`: a symlink, a FIFO, a device, a socket or a directory (opened
    ``O_NONBLOCK`` and ``fstat`` ed first, so nothing blocks), a file over ``max_bytes``.
    :class:`CancelledError` when ``cancelled()`` turns true between chunks.
    """
    try:
        fd = os.open(name, os.O_RDONLY | os.O_NONBLOCK | _NOFOLLOW | _CLOEXEC, dir_fd=dir_fd)
    except OSError as e:
        if e.errno == errno.ELOOP:
            raise PathError(f"{shown}: is a symbolic link (not followed)") from None
        raise PathError(f"{shown}: cannot open: {reason(e)}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise PathError(f"{shown}: not a regular file ({kind(st.st_mode)})")
        if st.st_size > max_bytes and not prefix:
            raise PathError(
                f"{shown}: file is {st.st_size} bytes, more than the {max_bytes} allowed"
            )
        want = min(prefix, max_bytes) if prefix else max_bytes + 1
        chunks, got = [], 0
        while got < want:
            if cancelled is not None and cancelled():
                raise CancelledError(f"{shown}: reading cancelled")
            b = os.read(fd, min(CHUNK, want - got))
            if not b:
                break
            chunks.append(b)
            got += len(b)
        if got > max_bytes:
            raise PathError(
                f"{shown}: more than the {max_bytes} bytes allowed (the file grew while read)"
            )
        return b"".join(chunks)
    except OSError as e:
        raise PathError(f"{shown}: cannot read: {reason(e)}") from None
    finally:
        os.close(fd)


def kind(mode: int) -> str:
    """What a file of ``mode`` is, in words."""
    for test, word in (
        (stat.S_ISDIR, "a folder"),
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
        (stat.S_ISLNK, "a symbolic link"),
        (stat.S_ISREG, "a regular file"),
    ):
        if test(mode):
            return word
    return "of an unknown kind"


def temp_name(name: str) -> str:
    """The temp file name of an atomic write of ``name``: ``.{name}.{pid}.{random}.tmp``."""
    return f".{name}.{os.getpid()}.{secrets.token_hex(6)}.tmp"


class _Staged:
    """A temp file beside ``name`` in the opened folder ``dir_fd`` that becomes ``name`` on
    :meth:`commit`.

    The temp file is created ``O_EXCL | O_NOFOLLOW`` relative to ``dir_fd`` and renamed within it,
    so neither can land elsewhere whatever is swapped meanwhile; a symlink named ``name`` is
    replaced, never followed.
    """

    def __init__(self, dir_fd: int, name: str, mode: int) -> None:
        self.dir_fd, self.name, self.tmp = dir_fd, name, temp_name(name)
        self.fd = os.open(
            self.tmp,
            os.O_WRONLY | os.O_CREAT | os.O_EXCL | _NOFOLLOW | _CLOEXEC,
            mode,
            dir_fd=dir_fd,
        )

    def synced(self) -> None:
        """The data is on disk: fsync the temp file and close it."""
        try:
            os.fsync(self.fd)
        finally:
            self.close()

    def close(self) -> None:
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1

    def rename(self) -> None:
        os.replace(self.tmp, self.name, src_dir_fd=self.dir_fd, dst_dir_fd=self.dir_fd)

    def discard(self) -> None:
        """Close and remove the temp file (after a failure)."""
        try:
            self.close()
            os.unlink(self.tmp, dir_fd=self.dir_fd)
        except OSError:
            pass


def sync_dir(dir_fd: int) -> None:
    """Make renames in the opened folder durable (fsync it; a file system that cannot is let be)."""
    try:
        os.fsync(dir_fd)
    except OSError:
        pass


def atomic_write_at(
    dir_fd: int, name: str, data: bytes, mode: int = 0o600, shown: str | None = None
) -> None:
    """The one atomic write: ``data`` to a temp file in the same opened folder, fsync it, rename it
    to ``name``, fsync the folder. A reader sees the old file or the whole new one; on failure the
    temp file is removed.

    Raises the ``OSError``; with ``shown``, a :class:`PathError` naming ``shown`` instead.
    """
    try:
        staged = _Staged(dir_fd, name, mode)
    except OSError as e:
        if shown is None:
            raise
        raise PathError(f"{shown}: cannot create a temp file beside it: {reason(e)}") from None
    try:
        view = memoryview(data)
        while view:
            view = view[os.write(staged.fd, view) :]
        staged.synced()
        staged.rename()
    except BaseException as e:
        staged.discard()
        if shown is None or not isinstance(e, OSError):
            raise
        raise PathError(f"{shown}: cannot write: {reason(e)}") from None
    sync_dir(dir_fd)


def write_atomic(dir_fd: int, name: str, data: bytes, shown: str, mode: int = 0o600) -> None:
    """:func:`atomic_write_at`, every failure a :class:`PathError` naming ``shown``."""
    atomic_write_at(dir_fd, name, data, mode, shown)


def _open_folder(folder: str) -> int:
    return os.open(folder or ".", os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) | _CLOEXEC)


def atomic_write(path: str | os.PathLike[str], data: str | bytes, mode: int = 0o666) -> None:
    """:func:`atomic_write_at` for a path (its folder opened by name; text as UTF-8; ``mode`` minus
    the umask, as ``open`` does). Raises ``OSError``."""
    folder, name = os.path.split(os.fspath(path))
    fd = _open_folder(folder)
    try:
        atomic_write_at(fd, name, data.encode("utf-8") if isinstance(data, str) else data, mode)
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_file(
    path: str | os.PathLike[str],
    mode: str = "w",
    *,
    encoding: str | None = "utf-8",
    newline: str | None = None,
) -> Iterator[IO[Any]]:
    """A file object to write ``path`` through, with :func:`atomic_write_at`'s guarantee: the temp
    file becomes ``path`` when the block ends (flushed, fsynced, renamed, folder fsynced), or is
    removed if the block raises. ``mode``: ``"w"`` or ``"wb"``."""
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_file: mode must be 'w' or 'wb', got {mode!r}")
    folder, name = os.path.split(os.fspath(path))
    dir_fd = _open_folder(folder)
    try:
        staged = _Staged(dir_fd, name, 0o666)
        try:
            text = {"encoding": encoding, "newline": newline} if mode == "w" else {}
            with os.fdopen(os.dup(staged.fd), mode, **text) as f:
                yield f
                f.flush()
            staged.synced()
            staged.rename()
        except BaseException:
            staged.discard()
            raise
        sync_dir(dir_fd)
    finally:
        os.close(dir_fd)


def atomic_write_all(files: Mapping[str | os.PathLike[str], str]) -> list[Path]:
    """Write every ``path -> text`` all-or-nothing: each to its temp file, fsynced, and only then
    every rename (then each folder fsynced). A failure before the renames leaves every target as it
    was. Folders are created as needed."""
    staged: list[_Staged] = []
    folders: dict[str, int] = {}
    try:
        for path, text in files.items():
            folder, name = os.path.split(os.fspath(path))
            if folder not in folders:
                if folder:
                    os.makedirs(folder, exist_ok=True)
                folders[folder] = _open_folder(folder)
            st = _Staged(folders[folder], name, 0o666)
            staged.append(st)
            view = memoryview(text.encode("utf-8"))
            while view:
                view = view[os.write(st.fd, view) :]
            st.synced()
        for st in staged:
            st.rename()
        for fd in folders.values():
            sync_dir(fd)
    except BaseException:
        for st in staged:
            st.discard()
        raise
    finally:
        for fd in folders.values():
            os.close(fd)
    return [Path(p) for p in files]


@dataclass
class Place:
    """A file's place: an opened directory and a name in it (``shown``: the path as named in
    messages; ``path``: absolute)."""

    dir_fd: int
    name: str
    shown: str
    path: str = ""

    def close(self) -> None:
        if self.dir_fd >= 0:
            os.close(self.dir_fd)
            self.dir_fd = -1

    def __enter__(self) -> Place:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def place_of(path: str | os.PathLike[str], create: bool = False) -> Place:
    """The place of a path given by the user on the command line (its folder opened by name,
    symlinks followed)."""
    p = os.fspath(path)
    folder, name = os.path.split(p)
    if not name:
        raise PathError(f"{p}: names a folder, not a file")
    if create and folder:
        try:
            os.makedirs(folder, exist_ok=True)
        except OSError as e:
            raise PathError(f"{p}: cannot create folder {folder!r}: {reason(e)}") from None
    try:
        fd = os.open(folder or ".", os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) | _CLOEXEC)
    except OSError as e:
        raise PathError(f"{p}: cannot open folder {folder or '.'!r}: {reason(e)}") from None
    return Place(fd, name, p, os.path.abspath(p))
