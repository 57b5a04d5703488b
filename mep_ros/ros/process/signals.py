"""A node process's SIGINT/SIGTERM before rclpy's handlers take over: exit 0 while importing, a stop request while starting."""

from __future__ import annotations

import os
import signal
import sys
from typing import Any

#: a SIGINT/SIGTERM arrived while the node was starting (before rclpy's handlers took over)
requested = False


def _exit_now(signum: int, frame: Any) -> None:
    os._exit(0)  # still importing: no node, no file, nothing to save or lose


def _request_stop(signum: int, frame: Any) -> None:
    global requested
    requested = True


def _install(handler: Any) -> None:
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, handler)


def node_process(modules: tuple[str, ...]) -> bool:
    """Whether this process was started as one of ``modules`` (``python -m <module>`` or its console script)."""
    argv = list(getattr(sys, "orig_argv", sys.argv))
    if "-m" in argv:
        i = argv.index("-m")
        return i + 1 < len(argv) and argv[i + 1] in modules
    scripts = {m.rsplit(".", 1)[-1] for m in modules}
    return len(argv) > 1 and os.path.basename(argv[1]) in scripts


def while_importing() -> None:
    """From here until :func:`while_starting`: a signal ends the process at once with exit 0."""
    _install(_exit_now)


def while_starting() -> None:
    """From here until rclpy's handlers are installed: a signal is recorded in :data:`requested`.

    rclpy's handlers call the handler they replaced, so after ``rclpy.init`` a signal both shuts the
    context down (rclpy) and sets :data:`requested` (this one).
    """
    _install(_request_stop)
