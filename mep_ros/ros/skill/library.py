"""The skill server's library file: read at start when present, saved on request, when due and at
shutdown.

A path is confined to the allowed directories and opened without a race
(:func:`~mep_ros.ros.process.paths.open_place`); every error names it "library path '...'" once.
Imports no rclpy.
"""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence

from mep_ros.core.errors import ConfigError, MepError, PathError
from mep_ros.core.learner import MepAgent, load_library, save_library
from mep_ros.core.port import WorldInterface
from mep_ros.core.safe_files import lstat_at
from mep_ros.ros.process.paths import open_place

from .autosave import AutosavePolicy
from .collaborators import Log


class LibraryFile:
    """The library at ``path`` ('' = none) within ``allowed``, saved when ``autosave`` says it is
    due."""

    def __init__(
        self, path: str, allowed: Sequence[Path], autosave: AutosavePolicy, log: Log
    ) -> None:
        self.path, self.allowed, self.autosave, self.log = path, allowed, autosave, log

    def at_start(self, interface: WorldInterface) -> MepAgent | None:
        """The learner saved at ``path`` when the file is there (a bad file raises LibraryError),
        else None."""
        if not self.path:
            return None
        with open_place(self.path, self.allowed, "parameter library_path", create=True) as place:
            if lstat_at(place.dir_fd, place.name) is None:
                return None
            return load_library(place, interface)

    def save(self, agent: MepAgent, path: str = "") -> Path | None:
        """Save ``agent`` to ``path`` (or the library path); the file written, None without a
        path."""
        target = path or self.path
        if not target:
            return None
        with self._place(target, create=True, not_in_recording=True) as place:
            written = save_library(agent, place)
        if not path or path == self.path:
            self.autosave.saved()
        return written

    def load(
        self, path: str, interface: WorldInterface, cancel: Callable[[], bool]
    ) -> tuple[MepAgent, str] | None:
        """The learner saved at ``path`` (or the library path) and the file read; None without a
        path."""
        target = path or self.path
        if not target:
            return None
        with self._place(target) as place:
            return load_library(place, interface, cancel), place.path

    def save_if_due(self, agent: MepAgent) -> None:
        """Save to the library path when due (a failure is warned, not retried at once)."""
        if self.path and self.autosave.due():
            try:
                self.save(agent)
            except (OSError, MepError) as e:
                # do not retry at every tick; the next change makes it due again
                self.autosave.saved()
                self.log.warn(f"autosave to {self.path} failed: {e}")

    @contextlib.contextmanager
    def _place(self, target: str, **kw: Any) -> Iterator[Any]:
        """The opened place of library file ``target``, closed after the block; every error names it
        "library path '...'" once (the library's reader and writer prefix "library" to some of
        theirs already)."""
        try:
            with open_place(target, self.allowed, "path", **kw) as place:
                yield place
        except (PathError, ConfigError) as e:
            text = str(e)
            raise type(e)(text if text.startswith("library ") else f"library {text}") from None
