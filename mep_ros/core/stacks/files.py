"""Writing a set of exported files all-or-nothing: every file to a temp file first, then renamed into place."""

from __future__ import annotations

import os
import secrets
from collections.abc import Mapping
from pathlib import Path


def write_all(files: Mapping[str | os.PathLike[str], str]) -> list[Path]:
    """Write every ``path -> text``; no file is replaced until all texts are on disk (temp files, fsync, rename).

    A failure before the renames leaves every target as it was and removes the temp files.
    """
    tmps: list[tuple[str, Path]] = []
    try:
        for path, text in files.items():
            path = Path(path)
            folder = path.parent if str(path.parent) else Path(".")
            folder.mkdir(parents=True, exist_ok=True)
            tmp = str(folder / f".{path.name}.{os.getpid()}.{secrets.token_hex(6)}.tmp")
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0), 0o644)
            tmps.append((tmp, path))
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                f.write(text)
                f.flush()
                os.fsync(f.fileno())
        for tmp, path in tmps:
            os.replace(tmp, path)
    except BaseException:
        for tmp, _ in tmps:
            try:
                os.unlink(tmp)
            except OSError:
                pass
        raise
    return [p for _, p in tmps]
