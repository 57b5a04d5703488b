#!/usr/bin/env python3
"""Thin wrapper: the same as ``mep run`` (see the mep_ros/orchestrator package)."""
import sys

from mep_ros.orchestrator import main

if __name__ == "__main__":
    sys.exit(main())
