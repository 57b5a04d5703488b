"""The run report as one self-contained HTML page: inline CSS and SVG, no script, no font, no
request to anywhere.

:func:`render_page` draws what :func:`mep_ros.report.run_data.run_data` (a finished run) or
:meth:`mep_ros.report.live.LiveState.data` (a running one) gathered: the parameters, training over
time, the evaluation table (results.json's rows, as they are), each episode as a strip of its steps,
the learned model graph and links to the run's files. :func:`write_page` writes it atomically.
"""

from __future__ import annotations

import html
import os
import re
from pathlib import Path
from typing import Any, Callable

from ..core.safe_files import atomic_write
from .graph import COLOURS, KINDS

#: step outcome -> colour of its square in an episode strip
STEP_COLOURS = {"ok": "#1a9850", "failed": "#d73027", "noop": "#bdbdbd"}
STEP_TEXT = {
    "ok": "its known effect happened",
    "failed": "its effect did not happen (its condition did not hold)",
    "noop": "its effect held already",
}

CSS = (
    "\n"
    "body{font:14px/1.4 system-ui,-apple-system,'Segoe UI',Helvetica,Arial,sans-serif;"
    "margin:1.2em 2em;color:#222}\n"
    "h1{font-size:1.4em;margin:.2em 0} h2{font-size:1.15em;margin:1.4em 0 .4em;"
    "border-bottom:1px solid #ddd}\n"
    "table{border-collapse:collapse} td,th{padding:2px 8px;border-bottom:1px solid #eee;"
    "text-align:left}\n"
    "th{background:#f5f5f5} td.num{text-align:right;font-variant-numeric:tabular-nums}\n"
    ".yes{color:#1a7a40;font-weight:600} .no{color:#c0392b;font-weight:600}\n"
    ".charts{display:flex;flex-wrap:wrap;gap:18px} .chart{border:1px solid #eee}\n"
    ".strip{display:flex;align-items:flex-end;gap:0;margin:2px 0 6px} .ep{width:6.5em;flex:none}\n"
    ".seg{display:inline-flex;flex-direction:column;margin-right:3px}\n"
    ".seg .sk{font-size:10px;color:#555;white-space:nowrap;overflow:hidden;max-width:none;"
    "border-top:2px solid #999}\n"
    ".steps{display:flex;gap:1px} .st{width:11px;height:14px;display:inline-block}\n"
    ".legend span{display:inline-block;margin-right:1.2em} .sw{width:12px;height:12px;"
    "display:inline-block;\n"
    "vertical-align:middle;margin-right:4px} .graph{overflow:auto;border:1px solid #eee;"
    "max-width:100%}\n"
    ".note{color:#666} .live{background:#fff7d6;padding:4px 8px;display:inline-block}\n"
)


def _e(x: Any) -> str:
    return html.escape(str(x), quote=True)


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.3g}" if abs(v) < 1000 else f"{v:.0f}"
    return str(v)


def _table(
    table_id: str,
    cols: list[tuple[str, str]],
    rows: list[dict[str, Any]],
    cell: Callable[[str, Any], str],
) -> str:
    """An HTML table: a heading per column of ``cols`` (key, heading), then a row per row of
    ``rows``, each cell ``cell(key, value)`` (one ``<td>``)."""
    out = [f'<table id="{table_id}"><tr>' + "".join(f"<th>{t}</th>" for _, t in cols) + "</tr>"]
    out += ["<tr>" + "".join(cell(k, r.get(k)) for k, _t in cols) + "</tr>" for r in rows]
    return "".join(out) + "</table>"


def line_chart(
    points: list[tuple[float, float]],
    title: str,
    y_label: str,
    y_max: float | None = None,
    width: int = 320,
    height: int = 170,
) -> str:
    """A small SVG line chart of ``points`` (x: training steps)."""
    pad_l, pad_r, pad_t, pad_b = 44, 10, 22, 30
    w, h = width - pad_l - pad_r, height - pad_t - pad_b
    out = [
        f'<svg class="chart" width="{width}" height="{height}" viewBox="0 0 {width} {height}" '
        f'role="img">'
        f'<title>{_e(title)}</title><text x="{pad_l}" y="15" font-size="12" '
        f'font-weight="600">{_e(title)}</text>'
    ]
    if not points:
        out.append(
            f'<text x="{pad_l}" y="{pad_t + h / 2}" font-size="12" fill="#888">no data</text></svg>'
        )
        return "".join(out)
    xs = [p[0] for p in points]
    ys = [p[1] for p in points]
    x0, x1 = min(xs), max(xs)
    y1 = y_max if y_max is not None else max(max(ys), 1)
    sx = (lambda x: pad_l + (x - x0) / (x1 - x0) * w) if x1 > x0 else (lambda x: pad_l + w / 2)

    def sy(y: float) -> float:
        return pad_t + h - (y / y1) * h if y1 else pad_t + h

    out.append(
        f'<line x1="{pad_l}" y1="{pad_t + h}" x2="{pad_l + w}" y2="{pad_t + h}" stroke="#999"/>'
        f'<line x1="{pad_l}" y1="{pad_t}" x2="{pad_l}" y2="{pad_t + h}" stroke="#999"/>'
    )
    for y in (0, y1 / 2, y1):
        label = f"{y:.0%}" if y_max == 1 else f"{y:.0f}"
        out.append(
            f'<text x="{pad_l - 4}" y="{sy(y) + 4:.1f}" font-size="10" '
            f'text-anchor="end">{label}</text>'
        )
    for x in (x0, x1):
        out.append(
            f'<text x="{sx(x):.1f}" y="{pad_t + h + 13}" font-size="10" '
            f'text-anchor="middle">{x:.0f}</text>'
        )
    out.append(
        f'<text x="{pad_l + w / 2}" y="{height - 3}" font-size="10" text-anchor="middle">training '
        f"steps"
        f" ({_e(y_label)})</text>"
    )
    path = " ".join(f"{sx(x):.1f},{sy(y):.1f}" for x, y in points)
    out.append(f'<polyline fill="none" stroke="#2c7fb8" stroke-width="2" points="{path}"/>')
    if len(points) <= 40:
        out.extend(
            f'<circle cx="{sx(x):.1f}" cy="{sy(y):.1f}" r="2.5" fill="#2c7fb8"/>' for x, y in points
        )
    out.append("</svg>")
    return "".join(out)


def _training(points: list[dict[str, Any]]) -> str:
    if not points:
        return '<p class="note">no training recorded</p>'
    arms = [(p["steps"], p["arms"]) for p in points if "arms" in p]
    working = [(p["steps"], p["working"]) for p in points if "working" in p]
    success = [(p["steps"], p["success"]) for p in points if p.get("success") is not None]
    return (
        '<div class="charts">'
        + line_chart(arms, "arms", "arms in the library")
        + line_chart(working, "skills with a working arm", "from library snapshots")
        + line_chart(success, "success estimate", "arm successes / executions", y_max=1)
        + "</div>"
    )


def _evaluation(results: dict[str, Any]) -> str:
    eps = results.get("episodes") or []
    if not eps:
        return '<p class="note">no evaluation episodes</p>'
    cols = [
        ("episode", "ep"),
        ("success", "success"),
        ("steps", "steps"),
        ("skill_calls", "calls"),
        ("seconds", "seconds"),
        ("message", "message"),
    ]
    cols = [c for c in cols if any(c[0] in r for r in eps)]

    def cell(k: str, v: Any) -> str:
        if k == "success":
            return (
                f'<td class="{"yes" if v else "no"}" data-key="success" '
                f'data-value="{int(bool(v))}">'
                f"{'yes' if v else 'no'}</td>"
            )
        if k == "message":
            return f'<td class="message">{_e(v)}</td>'
        return f'<td class="num" data-key="{k}" data-value="{_e(v)}">{_e(_fmt(v))}</td>'

    table = _table("evaluation", cols, eps, cell)
    n = len(eps)
    wins = sum(bool(r.get("success")) for r in eps)
    line = f"success {wins}/{n} = {wins / n:.0%}"
    if results.get("success_ci95"):
        lo, hi = results["success_ci95"]
        line += f" (95 % CI {lo:.0%}-{hi:.0%})"
    if results.get("mean_steps_success") is not None:
        line += f", mean steps when successful {results['mean_steps_success']:.1f}"
    return table + f'<p id="summary">{_e(line)}</p>'


def _strips(strips: list[dict[str, Any]]) -> str:
    if not strips:
        return '<p class="note">no episode steps recorded</p>'
    out = [
        '<p class="legend">'
        + "".join(
            f'<span><i class="sw" style="background:{c}"></i>{_e(k)}: {_e(STEP_TEXT[k])}</span>'
            for k, c in STEP_COLOURS.items()
        )
        + "<span>above each run of steps: the skill the goal executor called</span></p>"
    ]
    for s in strips:
        segs: list[tuple[str, list[tuple[int, dict[str, Any]]]]] = []
        for i, st in enumerate(s["steps"]):
            if not segs or segs[-1][0] != st["skill"]:
                segs.append((st["skill"], []))
            segs[-1][1].append((i, st))
        parts = []
        for skill, steps in segs:
            where = f" in {_e(skill)}" if skill else ""
            boxes = "".join(
                f'<i class="st" style="background:{STEP_COLOURS.get(st["outcome"], "#000")}" '
                f'title="step {i + 1}: {_e(st["action"])} ({_e(st["outcome"])}){where}"></i>'
                for i, st in steps
            )
            label = _e(skill or "-")
            parts.append(
                f'<span class="seg"><span class="sk" title="{label}">{label}</span>'
                f'<span class="steps">{boxes}</span></span>'
            )
        mark = '<span class="yes">yes</span>' if s["success"] else '<span class="no">no</span>'
        shown = "".join(parts) or "<span class=note>no steps</span>"
        out.append(
            f'<div class="strip" data-episode="{s["episode"]}"><span class="ep">ep {s["episode"]} '
            f"{mark} <small>{len(s['steps'])}</small></span>{shown}</div>"
        )
    return "".join(out)


def _graph(g: dict[str, Any] | None) -> str:
    if not g:
        return '<p class="note">not drawn</p>'
    if "error" in g:
        return f'<p class="note">the model graph is not drawn: {_e(g["error"])}</p>'
    legend = (
        '<p class="legend"><span>node: a feature; its rows: the actions that produce it and the '
        "form of each "
        "one's learned condition (ALL, ANY, none, ? unknown, ALL? presumed)</span><br>"
        "<span>edge: a literal of that condition (solid: the feature must be 1, dashed: must be "
        "0)</span><br>"
        + "".join(
            f'<span><i class="sw" style="background:{COLOURS[k]}"></i>{_e(v)}</span>'
            for k, v in KINDS.items()
        )
        + "</p>"
    )
    return legend + f'<div class="graph">{_clean_svg(g["svg"])}</div>'


def _clean_svg(svg: str) -> str:
    """Graphviz's SVG for an HTML page: the namespace declarations (URIs that name, never fetched)
    and comments go, so the page holds no address at all."""
    svg = re.sub(r'\s+xmlns(:\w+)?="[^"]*"', "", svg)
    svg = re.sub(r"<!--.*?-->", "", svg, flags=re.S)
    return svg.replace(
        "<svg ", '<svg style="max-width:100%;height:auto" ', 1
    )  # fits the page; zoom for detail


def render_page(data: dict[str, Any], refresh: float | None = None) -> str:
    """The report page (``refresh``: seconds after which the browser loads it again: the live
    view)."""
    title = data.get("title", "mep run")
    head = [
        f'<meta charset="utf-8"><title>{_e(title)}</title>',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<style>{CSS}</style>",
    ]
    if refresh:
        head.append(f'<meta http-equiv="refresh" content="{refresh:g}">')
    body = [f"<h1>{_e(title)}</h1>"]
    live = data.get("live")
    if live:
        total = f"/{live['train_total']}" if live.get("train_total") else ""
        body.append(
            f'<p class="live" id="live">live: {_e(live["phase"])}, <b '
            f'id="steps">{live["steps"]}</b> steps '
            f'(training <b id="train-done">{live["train_done"]}</b>{total}, then '
            f'<b id="steps-seen">{live["steps_seen"]}</b>), <b '
            f'id="episodes-done">{live["episodes"]}</b> '
            f"episodes, {live['seconds']:.0f} s (this page reloads every {refresh or 0:g} s)</p>"
        )
    for n in data.get("notes", []):
        body.append(f'<p class="note">{_e(n)}</p>')
    body.append(
        '<h2>Parameters</h2><table id="parameters">'
        + "".join(f"<tr><th>{_e(k)}</th><td>{_e(v)}</td></tr>" for k, v in data.get("params", []))
        + "</table>"
    )
    body.append("<h2>Training over time</h2>" + _training(data.get("training", [])))
    body.append("<h2>Evaluation</h2>" + _evaluation(data.get("results") or {}))
    body.append("<h2>Episodes, step by step</h2>" + _strips(data.get("strips", [])))
    body.append("<h2>Learned model</h2>" + _graph(data.get("graph")))
    links = data.get("links", [])
    if links:
        body.append(
            "<h2>Files</h2><ul>"
            + "".join(
                f'<li><a href="{_e(href)}">{_e(name)}</a>: {_e(href)}</li>' for name, href in links
            )
            + "</ul>"
        )
    return (
        '<!DOCTYPE html>\n<html lang="en"><head>'
        + "".join(head)
        + "</head><body>"
        + "".join(body)
        + "</body></html>\n"
    )


def write_page(data: dict[str, Any], path: str | os.PathLike[str]) -> Path:
    """Write :func:`render_page` of ``data`` to ``path`` atomically."""
    return _write(Path(path), render_page(data))


def _write(out: Path, page: str) -> Path:
    """Write ``page`` to ``out`` through a temporary file beside it (a reader never sees half a
    page)."""
    atomic_write(out, page)
    return out


#: the columns of an experiment's table in its report: (results.json key, heading)
EXPERIMENT_COLUMNS = (
    ("world", "world"),
    ("method", "method"),
    ("runs", "runs"),
    ("successes", "successes"),
    ("success_rate", "success"),
    ("success_ci95", "95 % CI"),
    ("steps_mean", "steps (mean)"),
    ("steps_std", "steps (std)"),
    ("train_steps_median", "training steps (median)"),
    ("train_seconds", "train s"),
    ("plan_seconds", "plan s"),
)


def _image(path: Path, alt: str) -> str:
    import base64

    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return f'<p><img alt="{_e(alt)}" style="max-width:100%" src="data:image/png;base64,{data}"></p>'


def experiment_page(directory: str | os.PathLike[str]) -> Path:
    """Write ``directory/report.html`` for an experiment folder: its table (``results.json``'s rows)
    and its pictures (``results.png``, ``learning_curve.png``) inline, one self-contained file.

    Raises:
        ConfigError: no readable ``results.json`` list there.
    """
    import json

    from mep_ros.core.errors import ConfigError

    d = Path(directory)
    try:
        rows = json.loads((d / "results.json").read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:
        raise ConfigError(f"{d / 'results.json'}: cannot read it: {str(e)[:120]}") from e
    if not isinstance(rows, list):
        raise ConfigError(f"{d / 'results.json'}: expected a list of rows")
    cols = [c for c in EXPERIMENT_COLUMNS if any(c[0] in r for r in rows)]

    def cell(k: str, v: Any) -> str:
        if k == "success_rate" and v is not None:
            text = f"{v:.0%}"
        elif k == "success_ci95" and v:
            text = f"{v[0]:.0%}-{v[1]:.0%}"
        else:
            text = _fmt(v)
        return f'<td class="{k}" data-value="{_e(v)}">{_e(text)}</td>'

    body = [
        "<h1>mep experiment</h1>",
        f'<p class="note">{len(rows)} cell(s); the same rows as results.json, '
        "results.csv and results.md</p>",
        "<h2>Results</h2>",
        _table("experiment", cols, rows, cell),
    ]
    for name, title in (("results.png", "Results"), ("learning_curve.png", "Learning curve")):
        if (d / name).is_file():
            body.append(f"<h2>{title}</h2>" + _image(d / name, name))
    page = (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>mep experiment</title>'
        f"<style>{CSS}</style></head><body>" + "".join(body) + "</body></html>\n"
    )
    return _write(d / "report.html", page)
