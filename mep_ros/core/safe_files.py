"""Files opened relative to an opened directory, no symlink followed at any component: the race-free file layer.

A path is never checked and then opened by name: :func:`open_dir` walks it one component at a
time from an opened directory (``O_DIRECTORY | O_NOFOLLOW`` at every step, ``mkdir`` relative to
the parent's descriptor), so a folder swapped for a symlink between two calls is refused at the
step where it is met, never followed. :func:`write_atomic` creates its temp file and renames it
inside that one opened directory; :func:`read_regular` opens with ``O_NONBLOCK`` and ``fstat`` s
before reading, so a FIFO, a device or a directory is refused without blocking, and reads a bounded
number of bytes in chunks, polling ``cancelled``. Every failure is a :class:`PathError` naming the
path and the reason (never a bare ``OSError``).
"""

from __future__ import annotations

import errno
import os
import secrets
import stat
from collections.abc import Callable, Sequence
from dataclasses import dataclass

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
                    raise PathError(f"{shown}: folder {'/'.join(parts[:i + 1])!r} does not exist") from None
                try:
                    os.mkdir(part, 0o755, dir_fd=fd)
                except FileExistsError:
                    pass  # made meanwhile by someone else: opened (and checked) below
                nxt = os.open(part, _DIR_FLAGS, dir_fd=fd)
            os.close(fd)
            fd = nxt
        return fd
    except OSError as e:
        where = "/".join(parts[:i + 1]) if parts else "."
        try:
            if e.errno in (errno.ELOOP, errno.ENOTDIR):  # Linux: ENOTDIR for O_DIRECTORY | O_NOFOLLOW on a symlink
                try:
                    st = lstat_at(fd, parts[i]) if parts else None
                except PathError:
                    st = None
                what = "a symbolic link (not followed)" if st is not None and stat.S_ISLNK(st.st_mode) else "not a folder"
                raise PathError(f"{shown}: {where!r} is {what}") from None
            raise PathError(f"{shown}: cannot open folder {where!r}: {reason(e)}") from None
        finally:
            os.close(fd)
    except BaseException:
        os.close(fd)
        raise


def open_root(path: str) -> int:
    """A descriptor of the absolute, symlink-free directory ``path``, walked from ``/`` with no symlink followed."""
    parts = [p for p in path.split("/") if p]
    root = os.open("/", _DIR_FLAGS)
    try:
        return open_dir(root, parts, path)
    finally:
        os.close(root)


def lstat_at(dir_fd: int, name: str, shown: str = "") -> os.stat_result | None:
    """``lstat`` of ``name`` in ``dir_fd`` (``None`` if there is nothing of that name; :class:`PathError` on an OS error)."""
    try:
        return os.stat(name, dir_fd=dir_fd, follow_symlinks=False)
    except FileNotFoundError:
        return None
    except OSError as e:
        raise PathError(f"{shown or name}: cannot stat: {reason(e)}") from None


def read_regular(dir_fd: int, name: str, max_bytes: int, shown: str, *, prefix: int = 0,
                 cancelled: Callable[[], bool] | None = None) -> bytes:
    """The bytes of regular file ``name`` in ``dir_fd`` (at most ``max_bytes``; ``prefix`` > 0: only that many).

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
            raise PathError(f"{shown}: file is {st.st_size} bytes, more than the {max_bytes} allowed")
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
            raise PathError(f"{shown}: more than the {max_bytes} bytes allowed (the file grew while read)")
        return b"".join(chunks)
    except OSError as e:
        raise PathError(f"{shown}: cannot read: {reason(e)}") from None
    finally:
        os.close(fd)


def kind(mode: int) -> str:
    """What a file of ``mode`` is, in words."""
    for test, word in ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"), (stat.S_ISLNK, "a symbolic link"),
                       (stat.S_ISREG, "a regular file")):
        if test(mode):
            return word
    return "of an unknown kind"


def temp_name(name: str) -> str:
    """The temp file name of an atomic write of ``name``: ``.{name}.{pid}.{random}.tmp``."""
    return f".{name}.{os.getpid()}.{secrets.token_hex(6)}.tmp"


def write_atomic(dir_fd: int, name: str, data: bytes, shown: str) -> None:
    """Write ``data`` to ``name`` in ``dir_fd`` atomically: a temp file in the same opened folder, fsync, rename.

    The temp file is created ``O_EXCL | O_NOFOLLOW`` relative to ``dir_fd`` and renamed within it,
    so neither can land elsewhere whatever is swapped meanwhile; a symlink named ``name`` is
    replaced, never followed. Nothing is left half-written: on failure the temp file is removed.
    """
    tmp = temp_name(name)
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | _NOFOLLOW | _CLOEXEC, 0o600, dir_fd=dir_fd)
    except OSError as e:
        raise PathError(f"{shown}: cannot create a temp file beside it: {reason(e)}") from None
    try:
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view):]
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, name, src_dir_fd=dir_fd, dst_dir_fd=dir_fd)
    except BaseException as e:
        try:
            os.unlink(tmp, dir_fd=dir_fd)
        except OSError:
            pass
        if isinstance(e, OSError):
            raise PathError(f"{shown}: cannot write: {reason(e)}") from None
        raise
    try:  # make the rename durable too
        os.fsync(dir_fd)
    except OSError:
        pass


@dataclass
class Place:
    """A file's place: an opened directory and a name in it (``shown``: the path as named in messages; ``path``: absolute)."""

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
    """The place of a path given by the user on the command line (its folder opened by name, symlinks followed)."""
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
