"""A node process's SIGINT/SIGTERM before rclpy's handlers take over: exit 0 while importing, a stop
request while starting."""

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


def node_process(modules: tuple[str, ...]) -> str:
    """Which of ``modules`` this process was started as (``python -m <module>`` or its console
    script): its last part, the node's name ('' = none)."""
    argv = list(getattr(sys, "orig_argv", sys.argv))
    names = {m.rsplit(".", 1)[-1]: m for m in modules}
    if "-m" in argv:
        i = argv.index("-m")
        started = argv[i + 1] if i + 1 < len(argv) else ""
        return started.rsplit(".", 1)[-1] if started in modules else ""
    script = os.path.basename(argv[1]) if len(argv) > 1 else ""
    return script if script in names else ""


def while_importing() -> None:
    """From here until :func:`while_starting`: a signal ends the process at once with exit 0."""
    _install(_exit_now)


def while_starting() -> None:
    """From here until rclpy's handlers are installed: a signal is recorded in :data:`requested`.

    rclpy's handlers call the handler they replaced, so after ``rclpy.init`` a signal both shuts the
    context down (rclpy) and sets :data:`requested` (this one).
    """
    _install(_request_stop)
