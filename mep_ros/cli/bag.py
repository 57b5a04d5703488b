"""``mep bag info|learn|report|replay|recover``: registers the sub-commands of
:mod:`mep_ros.bag.cli`."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    from ..bag import cli as bag_cli

    bag_cli.register(sub)
