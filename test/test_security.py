"""Static checks: no code execution from data, no unsafe deserialisation anywhere in the tree."""

from __future__ import annotations

import re
from pathlib import Path

from .kit.paths import REPO

FORBIDDEN = [
    (re.compile(r"(?<![\w.])eval\s*\("), "eval("),
    (re.compile(r"(?<![\w.])exec\s*\("), "exec("),
    (
        re.compile(r"^\s*(import|from)\s+(pickle|cPickle|marshal|dill|shelve)\b", re.M),
        "pickle/marshal import",
    ),
    (re.compile(r"yaml\.load\s*\("), "yaml.load("),
    (re.compile(r"yaml\.(unsafe_load|full_load)\s*\("), "unsafe yaml loader"),
    (re.compile(r"Loader\s*=\s*yaml\.(Unsafe)?Loader"), "yaml Loader="),
]


def _sources():
    for p in REPO.rglob("*.py"):
        rel = p.relative_to(REPO)
        if rel.parts[0] in (".venv", "build", "install", "log") or rel == Path(
            "test/test_security.py"
        ):
            continue
        yield rel, p.read_text(encoding="utf-8", errors="replace")


def test_no_eval_exec_pickle_or_unsafe_yaml():
    hits = []
    for rel, text in _sources():
        for pat, what in FORBIDDEN:
            for m in pat.finditer(text):
                line = text.count("\n", 0, m.start()) + 1
                hits.append(f"{rel}:{line}: {what}")
    assert not hits, "forbidden constructs:\n" + "\n".join(hits)


def test_scan_finds_something():
    """The scan really reads the package (guards against a broken glob making the test vacuous)."""
    names = {str(rel) for rel, _ in _sources()}
    assert "mep_ros/core/world_file.py" in names and len(names) > 10


def test_core_imports_no_ros():
    bad = []
    for rel, text in _sources():
        if rel.parts[:2] == ("mep_ros", "core"):
            if re.search(r"^\s*(import|from)\s+(rclpy|std_msgs|std_srvs|rosidl)", text, re.M):
                bad.append(str(rel))
    assert not bad, f"mep_ros/core must not import ROS: {bad}"
