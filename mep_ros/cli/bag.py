"""``mep bag info|learn|report|replay|recover``: offline tools on mep bags (stub filled below)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    from ..bag import cli as bag_cli

    bag_cli.register(sub)
