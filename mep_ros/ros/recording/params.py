"""The recorder's parameters, declared once: each with its default, range and description."""

from __future__ import annotations

from mep_ros.core.params import flag, integer, number, text
from mep_ros.ros.process.params import Param
from mep_ros.ros.process.paths import ALLOWED_DIRS_DOC

PARAMS = (
    Param("bag_path", text("", "bag directory to create ('' = bags/mep_<timestamp>)")),
    Param(
        "prefix", text("", "record every topic under this namespace ('' = the node's namespace)")
    ),
    Param(
        "extra_topics",
        text(
            "",
            "more topics to record, comma- or space-separated (relative names resolve in "
            "the node's namespace), e.g. '/robot1/battery, /robot1/odom'",
        ),
    ),
    Param(
        "topic_regex",
        text("", "also record every topic whose full name matches this Python regex ('' = none)"),
    ),
    Param(
        "chunk_size",
        integer(
            32 * 1024,
            "MCAP chunk size in bytes (a crash loses at most one chunk)",
            min=1024,
            max=2**30,
        ),
    ),
    Param("max_file_mb", number(64.0, "rotate to a new file after this many MiB", min=0.001)),
    Param(
        "max_file_seconds", number(300.0, "rotate to a new file after this many seconds", min=0.001)
    ),
    Param(
        "max_total_mb",
        number(
            4096.0,
            "stop the bag when its files together would pass this many MiB (0 = no "
            "cap); later messages are counted as dropped",
            min=0.0,
            max=2.0**30,
        ),
    ),
    Param(
        "max_files",
        integer(
            0, "stop the bag after this many files (max splits; 0 = no limit)", min=0, max=10**6
        ),
    ),
    Param(
        "max_message_kb",
        number(
            1024.0,
            "refuse (and count) a message longer than this many KiB (0 = no limit)",
            min=0.0,
            max=2.0**22,
        ),
    ),
    Param(
        "flush_period",
        number(0.25, "flush the open chunk to the OS at least this often (s)", min=0.001),
    ),
    Param("discovery_period", number(0.5, "look for new topics this often (s)", min=0.01)),
    Param("service_events", flag(True, "record <service>/_service_event topics")),
    Param(
        "action_topics", flag(True, "record <action>/_action/feedback and <action>/_action/status")
    ),
    Param(
        "fill_gaps",
        flag(
            True,
            "fetch the world/transitions that DDS dropped from the world's world/history and "
            "write them once (the rest counted as unrecovered)",
        ),
    ),
    Param(
        "fill_from_oldest",
        flag(
            False,
            "with fill_gaps: start each world's world/transitions at the oldest step its "
            "world/history holds, not at the topic's first copy (a restarted recorder: the "
            "orchestrator sets it)",
        ),
    ),
    Param(
        "world_record",
        flag(
            True,
            "copy each world's world/history (its own record of its steps, each once) to "
            "<world>/world/record: what 'mep bag learn' learns",
        ),
    ),
    Param("allowed_dirs", text("", ALLOWED_DIRS_DOC)),
)
