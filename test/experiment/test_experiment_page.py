"""``mep experiment`` writes report.html for its table: the rows of results.json, its pictures
inline, no address."""

from __future__ import annotations

import json
import re

from mep_ros.cli import main as mep


def test_experiment_writes_a_self_contained_page_of_its_table(tmp_path, capsys):
    out = tmp_path / "exp"
    assert (
        mep(
            [
                "experiment",
                "--worlds",
                "mining",
                "--methods",
                "oracle,random",
                "--runs",
                "2",
                "--out",
                str(out),
                "--no-progress",
            ]
        )
        == 0
    )
    assert f"wrote {out / 'report.html'}" in capsys.readouterr().out
    page = (out / "report.html").read_text()
    rows = json.loads((out / "results.json").read_text())
    cells = re.findall(r'<td class="(successes|method)" data-value="([^"]*)"', page)
    assert [v for k, v in cells if k == "method"] == [r["method"] for r in rows]
    assert [int(v) for k, v in cells if k == "successes"] == [r["successes"] for r in rows]
    assert 'src="data:image/png;base64,' in page  # results.png inline
    text = re.sub(r"data:image/png;base64,[A-Za-z0-9+/=]+", "", page)  # base64 may hold a '//'
    assert not re.search(r"(?:https?:)?//|<script|<link", text)
