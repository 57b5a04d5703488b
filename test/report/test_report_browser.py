"""The run report and the live view in a real browser: one short real ``mep run --view`` (shared by
the module), headless Chromium loads the live view twice while it trains (the step count grows) and
the finished report.html (its evaluation table equals results.json's), takes screenshots, and no
request goes anywhere but 127.0.0.1.

Chromium is Debian's ``chromium`` (``.ci/run`` installs it when root); without it the browser tests
skip, unless ``MEP_REQUIRE_ROOT_TESTS=1`` (CI as root), where they fail.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import socket
import subprocess
import threading
import urllib.request
from html.parser import HTMLParser
from pathlib import Path

import pytest

from ..conftest import domain_id, wait_until
from ..kit.paths import REPO
from ..kit.procs import MEP

pytestmark = pytest.mark.ros

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
REQUIRED = os.environ.get("MEP_REQUIRE_ROOT_TESTS") == "1"
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None and not REQUIRED,
    reason="headless Chromium is not installed (Debian: apt-get install chromium)",
)

#: Chromium without its own background traffic; whatever it still tries goes to a refused proxy on
#: the loopback
CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-default-apps",
    "--no-first-run",
    "--disable-extensions",
    "--no-pings",
    "--disable-features=DnsOverHttps,NetworkTimeServiceQuerying",
    "--proxy-server=http://127.0.0.1:9",
]


def chromium(tmp: Path, url: str, *args: str, netlog: Path | None = None) -> str:
    """Run headless Chromium on ``url`` with ``args`` (its own profile in ``tmp``); its stdout."""
    assert CHROMIUM is not None, (
        "chromium is required here (MEP_REQUIRE_ROOT_TESTS=1) but not installed"
    )
    cmd = [CHROMIUM, *CHROMIUM_FLAGS, f"--user-data-dir={tmp / 'profile'}", *args]
    if netlog is not None:
        cmd.append(f"--log-net-log={netlog}")
    res = subprocess.run([*cmd, url], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr[-2000:]
    return res.stdout


def page_requests(netlog: Path) -> tuple[list[str], list[str], list[str]]:
    """From a Chromium net log: the URLs the page asked for (a file:// page's own load is not a
    network request), the URLs Chromium asked for on its own (request type ``other``: updates,
    accounts), and the address of every TCP connection it opened."""
    d = json.loads(netlog.read_text())
    types = {v: k for k, v in d["constants"]["logEventTypes"].items()}
    page, own, addresses = [], [], []
    for e in d["events"]:
        kind = types.get(e["type"], "")
        p = e.get("params") or {}
        if kind == "URL_REQUEST_START_JOB" and "url" in p:
            (own if p.get("request_type") == "other" else page).append(p["url"])
        if kind in ("TCP_CONNECT", "TCP_CONNECT_ATTEMPT") and "address" in p:
            addresses.append(p["address"])
    return page, own, addresses


class Cells(HTMLParser):
    """The ``data-value`` of every cell of the table with ``id="evaluation"``, row by row, by
    ``data-key``; and every URL in an attribute."""

    def __init__(self) -> None:
        super().__init__()
        self.rows: list[dict[str, str]] = []
        self.inside = False
        self.urls: list[str] = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        for k in ("src", "href", "action", "poster", "data"):
            if a.get(k):
                self.urls.append(a[k])
        if tag == "table":
            self.inside = a.get("id") == "evaluation"
        elif self.inside and tag == "tr":
            self.rows.append({})
        elif self.inside and tag == "td" and "data-key" in a:
            self.rows[-1][a["data-key"]] = a["data-value"]

    def handle_endtag(self, tag):
        if tag == "table":
            self.inside = False


def table_of(page: str) -> tuple[list[dict[str, str]], list[str]]:
    p = Cells()
    p.feed(page)
    return [r for r in p.rows if r], p.urls


def external_urls(page: str) -> list[str]:
    """Every absolute URL in a page's attributes or CSS that is not 127.0.0.1 (a data: image is not
    a request)."""
    _rows, urls = table_of(page)
    found = re.findall(r"(?:https?:)?//[^\s\"'<>)]+", page) + [
        u for u in urls if re.match(r"^[a-z]+:", u)
    ]
    return [
        u
        for u in found
        if not re.match(r"^(https?:)?//127\.0\.0\.1[:/]", u) and not u.startswith("data:")
    ]


@pytest.fixture(scope="module")
def live_run(tmp_path_factory):
    """One short real run with the live view: its folder, the live view's two loads (text) and their
    screenshots."""
    tmp = tmp_path_factory.mktemp("report")
    out = tmp / "run"
    env = {
        **os.environ,
        "ROS_DOMAIN_ID": str(domain_id()),
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        "PYTHONUNBUFFERED": "1",
    }
    cmd = [
        *MEP,
        "run",
        "--world",
        "mining",
        "--train-steps",
        "3000",
        "--episodes",
        "5",
        "--seed",
        "3",
        "--out",
        str(out),
        "--view",
        "--no-plot",
    ]
    proc = subprocess.Popen(
        cmd, cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    lines: list[str] = []
    reader = threading.Thread(
        target=lambda: lines.extend(iter(proc.stdout.readline, "")), daemon=True
    )
    reader.start()
    loads: list[dict] = []
    try:
        url = wait_until(
            lambda: next(
                (m.group(1) for m in map(re.compile(r"live view: (\S+)").search, lines) if m), None
            ),
            90,
            "the live view's URL",
            procs=[proc],
        )
        assert url.startswith("http://127.0.0.1:")

        def state() -> dict:
            with urllib.request.urlopen(url + "state.json", timeout=10) as r:
                return json.loads(r.read())

        wait_until(
            lambda: state()["live"]["steps"] > 0,
            90,
            "the first steps in the live view",
            procs=[proc],
        )
        if CHROMIUM is not None:
            for k in range(2):
                if k:  # the second load once more steps were seen than at the first
                    wait_until(
                        lambda: state()["live"]["steps"] > loads[0]["steps"],
                        60,
                        "more steps",
                        procs=[proc],
                    )
                net = tmp / f"live{k}.netlog.json"
                dom = chromium(tmp, url, "--dump-dom", netlog=net)
                shot = (
                    tmp / f"live{k}.png" if k == 0 else None
                )  # one screenshot: the run may be over soon
                if shot is not None:
                    chromium(tmp, url, f"--screenshot={shot}", "--window-size=1400,1800")
                steps = int(re.search(r'id="steps">(\d+)<', dom).group(1))
                loads.append({"dom": dom, "steps": steps, "netlog": net, "screenshot": shot})
        code = proc.wait(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    reader.join(timeout=10)
    assert code == 0, "".join(lines)[-3000:]
    return {"out": out, "loads": loads, "output": "".join(lines), "tmp": tmp}


def test_the_run_writes_a_self_contained_report_whose_table_is_results_json(live_run):
    out = live_run["out"]
    assert "report: " + str(out / "report.html") in live_run["output"]
    page = (out / "report.html").read_text()
    rows, _urls = table_of(page)
    episodes = json.loads((out / "results.json").read_text())["episodes"]
    assert len(rows) == len(episodes) == 5
    for row, ep in zip(rows, episodes):
        assert int(row["episode"]) == ep["episode"] and int(row["success"]) == int(ep["success"])
        assert int(row["steps"]) == ep["steps"] and int(row["skill_calls"]) == ep["skill_calls"]
        assert float(row["seconds"]) == ep["seconds"]
    assert external_urls(page) == []
    assert "<script" not in page and "<svg" in page and 'class="strip"' in page
    # each evaluation episode as a strip with as many steps as results.json counts
    strips = re.findall(r'<div class="strip" data-episode="(\d+)">.*?<small>(\d+)</small>', page)
    assert [int(n) for _e, n in strips] == [ep["steps"] for ep in episodes]


@needs_chromium
def test_chromium_shows_the_report_and_it_asks_for_nothing(live_run):
    out, tmp = live_run["out"], live_run["tmp"]
    net = tmp / "report.netlog.json"
    dom = chromium(tmp, (out / "report.html").as_uri(), "--dump-dom", netlog=net)
    shot = tmp / "report.png"
    chromium(tmp, (out / "report.html").as_uri(), f"--screenshot={shot}", "--window-size=1400,2400")
    assert shot.read_bytes()[:4] == b"\x89PNG"
    rows, _ = table_of(dom)
    episodes = json.loads((out / "results.json").read_text())["episodes"]
    assert [(int(r["steps"]), int(r["success"])) for r in rows] == [
        (e["steps"], int(e["success"])) for e in episodes
    ]
    page, _own, addresses = page_requests(net)
    assert (
        page == []
    )  # the file asks for nothing: no script, style sheet, font or image from anywhere
    assert all(a.startswith("127.0.0.1:") for a in addresses), (
        addresses
    )  # Chromium's own tries: the refused proxy
    if os.environ.get("MEP_REPORT_SCREENSHOTS"):  # docs/report.md's pictures
        dest = Path(os.environ["MEP_REPORT_SCREENSHOTS"])
        shutil.copy(shot, dest / "report_page.png")
        shutil.copy(live_run["loads"][0]["screenshot"], dest / "live_view_0.png")


@needs_chromium
def test_the_live_view_grows_between_two_loads_and_stays_on_the_loopback(live_run):
    loads = live_run["loads"]
    assert len(loads) == 2
    assert loads[1]["steps"] > loads[0]["steps"] > 0
    assert loads[0]["screenshot"].read_bytes()[:4] == b"\x89PNG"
    for load in loads:
        assert external_urls(load["dom"]) == []
        page, _own, addresses = page_requests(load["netlog"])
        assert page and all(re.match(r"^http://127\.0\.0\.1:\d+/", u) for u in page), page
        assert all(a.startswith("127.0.0.1:") for a in addresses), addresses


def test_report_bad_input_is_one_line(tmp_path, live_run):
    def mep(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([*MEP, *args], cwd=REPO, capture_output=True, text=True, timeout=120)

    empty = tmp_path / "empty"
    empty.mkdir()
    for folder, message in (
        (empty, "no results.json and no bag"),
        (tmp_path / "missing", "no such folder"),
    ):
        r = mep("report", str(folder))
        assert r.returncode == 1 and message in r.stderr and r.stderr.count("\n") == 1, r.stderr
    corrupt = tmp_path / "corrupt"
    (corrupt / "bag").mkdir(parents=True)
    shutil.copy(live_run["out"] / "results.json", corrupt / "results.json")
    (corrupt / "bag" / "metadata.yaml").write_text("rosbag2_bagfile_information: [not, a, bag\n")
    (corrupt / "bag" / "bag_0.mcap").write_bytes(b"\x89MCAP0\r\n" + os.urandom(200))
    r = mep("report", str(corrupt))
    assert r.returncode == 1 and "bag" in r.stderr and r.stderr.count("\n") == 1, r.stderr
    # inside a run the same problem is one line of its output, never an exception that would fail
    # the run
    from mep_ros.orchestrator.report import write_report

    line = write_report(corrupt)
    assert line.startswith("  (no report.html: BagError:") and "\n" not in line, line
    # the run's own folder regenerates the same table
    again = tmp_path / "again.html"
    r = mep("report", str(live_run["out"]), "--out", str(again))
    assert r.returncode == 0, r.stderr
    assert (
        table_of(again.read_text())[0] == table_of((live_run["out"] / "report.html").read_text())[0]
    )
    # a port in use: one line naming it, before any node starts
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        r = mep("run", "--view", "--view-port", str(port), "--out", str(tmp_path / "busy"))
    assert r.returncode == 1 and f"--view-port {port}" in r.stderr and r.stderr.count("\n") == 1, (
        r.stdout + r.stderr
    )
