"""README and docs/ros.md give the colcon workspace lines that test_colcon_workspace.py runs."""

from ..kit.paths import REPO
from .test_colcon_workspace import BUILD_LINES, CLONE_LINE, ROSDEP_LINE, SOURCE_LINE


def test_the_readme_gives_these_lines():
    for doc in ("README.md", "docs/ros.md"):
        text = (REPO / doc).read_text()
        for line in [CLONE_LINE, ROSDEP_LINE, *BUILD_LINES, SOURCE_LINE]:
            assert line in text, f"{doc} does not say {line!r}"
