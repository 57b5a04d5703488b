"""The ``mep`` command line: one sub-command module per topic.

Each module in :data:`COMMANDS` has ``register(subparsers)``, which adds its sub-command
and sets ``func`` on the parser to a callable ``(args) -> int``. ``MepError`` becomes a
one-line message on stderr and exit code 1 (2 for usage errors, from argparse); a reader that
closes the pipe early (``mep worlds show mining | head``) ends the command quietly with 141, as a
shell's own tools do on SIGPIPE.

Files, one sub-command each: :mod:`.worlds` (``mep worlds``), :mod:`.experiment`, :mod:`.library`
(``mep library`` and ``mep train``), :mod:`.run` (``mep run`` and ``mep serve``), :mod:`.attach`,
:mod:`.bag` (its tools live in :mod:`mep_ros.bag.cli`), :mod:`.robot`, :mod:`.report`;
:mod:`.options` holds the options ``run``, ``serve`` and ``attach`` share.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from typing import Sequence

from ..core.errors import MepError

#: Sub-command modules, in the order ``mep --help`` lists them.
COMMANDS = ["worlds", "experiment", "library", "run", "attach", "bag", "robot", "report"]


def build_parser() -> argparse.ArgumentParser:
    """The ``mep`` argument parser with every sub-command registered."""
    parser = argparse.ArgumentParser(
        prog="mep",
        description="Markov Encapsulation Process: worlds, learning, experiments and the ROS 2 "
        "system.",
        epilog="Run 'mep <command> --help' for the options of a command.",
    )
    sub = parser.add_subparsers(dest="command", metavar="<command>")
    sub.required = True
    for name in COMMANDS:
        importlib.import_module(f"{__name__}.{name}").register(sub)
    return parser


#: the longest error a command prints
MAX_ERROR = 2000


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``mep`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except MepError as e:
        text = str(e)  # clipped: an error may quote what it was given (a path, a field, a value)
        print(
            f"mep {args.command}: error: "
            f"{text if len(text) <= MAX_ERROR else text[: MAX_ERROR - 3] + '...'}",
            file=sys.stderr,
        )
        return 1
    except KeyboardInterrupt:
        print(f"mep {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader is gone: what is still buffered for stdout would fail again at exit (Python's
        # "Exception ignored ... BrokenPipeError"), so stdout goes to /dev/null first (Python docs,
        # SIGPIPE)
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
