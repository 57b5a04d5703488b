#!/usr/bin/env python3
"""Thin wrapper: the same as ``mep run`` (see mep_ros/orchestrator.py)."""
import sys

from mep_ros.orchestrator import main

if __name__ == "__main__":
    sys.exit(main())
