#!/usr/bin/env python3
"""Thin wrapper: the same as ``mep run`` (mep_ros/cli/run.py)."""
import sys

from mep_ros.cli import main

if __name__ == "__main__":
    sys.exit(main(["run", *sys.argv[1:]]))
