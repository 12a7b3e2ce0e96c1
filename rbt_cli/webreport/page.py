"""The report page: one self-contained HTML file (no network, no server) built from a trace.

What is computed here, once: the tree drawings (:mod:`rbt_cli.webreport.layout`), per tick compact
arrays (root status, loaded subtask, which drawing, an index into a table of distinct per-node status
strings, priorities, events), the priority chart and the event timeline as inline SVG, the summary
tables. ``page.js`` (inlined with ``page.css`` into ``page.html``) draws each tree once and recolours
it per tick; nothing is emitted per tick but those arrays.
"""

from __future__ import annotations

import html
import json
import math
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from importlib.resources import files
from pathlib import Path
from typing import Any

from rbt_cli.errors import Problem
from rbt_cli.events import describe
from rbt_cli.files import write_atomic
from rbt_cli.runtime.records import goals_by_object
from rbt_cli.webreport.frames import Frames
from rbt_cli.webreport.layout import KINDS, Drawing, variants
from rbt_cli.webreport.tracefile import ReportError, Trace

#: One character per node in a tick's status string.
STATUS_CHAR = {"SUCCESS": "S", "FAILURE": "F", "RUNNING": "R", "INVALID": "."}
NOT_VISITED = "."
EVENT_COLOURS = {
    "loaded": "#2ca02c",
    "preempted": "#ff7f0e",
    "postcondition": "#1f77b4",
    "disturbance": "#c41ec4",
    "retry": "#b8a000",
    "failed": "#d62728",
    "goal": "#0b6e0b",
    "deadlock": "#7a0000",
}
# subtask colours: no red or green first (the shipped boxes are red, green, blue: a colour must not
# suggest a box it is not)
PALETTE = ("#1f77b4", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22", "#7f7f7f", "#2ca02c")
# the priority chart and the event timeline share their x scale: tick i at X0 + (X1 - X0) * i / (n - 1)
CHART_W, X0, X1 = 1000.0, 50.0, 985.0
CHART_PLOT_TOP, CHART_PLOT_H = 10.0, 150.0
BAND_Y, BAND_H = 170.0, 9.0
CHART_H = 204.0
LANE_H = 13.0


def subtask_colour(i: int) -> str:
    if i < len(PALETTE):
        return PALETTE[i]
    return f"hsl({(i * 137.508) % 360:.0f}, 62%, 42%)"


def _x(i: int, n: int) -> float:
    return X0 if n <= 1 else X0 + (X1 - X0) * i / (n - 1)


def _f(v: float) -> str:
    return f"{v:.1f}".rstrip("0").rstrip(".")


@dataclass
class Page:
    """What :func:`build` made: the HTML and a few facts for the command's line."""

    html: str
    ticks: int
    events: int
    statuses: bool
    interrupted: bool
    frames: int
    notes: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)  # what the trace named that was left out


# -- per tick data ----------------------------------------------------------------------------------------


def _drawing_json(d: Drawing) -> dict[str, Any]:
    return {
        "w": round(d.width, 1),
        "h": round(d.height, 1),
        "nodes": [
            [
                round(b.x, 1),
                round(b.y, 1),
                round(b.w, 1),
                round(b.h, 1),
                KINDS.index(b.kind) if b.kind in KINDS else 5,
                b.lines,
                b.parent,
                b.path,
                1 if b.dynamic else 0,
                1 if b.ltm else 0,
            ]
            for b in d.boxes
        ],
        "dyn": [round(v, 1) for v in d.dynamic] if d.dynamic else None,
        "dynLabel": d.dynamic_label,
    }


def _skill_text(world: Any) -> str:
    if not isinstance(world, dict):
        return ""
    parts = []
    skill = world.get("skill")
    if isinstance(skill, dict):
        params = skill.get("params") or {}
        args = " ".join(str(v) for v in params.values()) if isinstance(params, dict) else ""
        parts.append(f"skill {skill.get('verb', '?')} {args}".rstrip() + f" [{skill.get('phase', '?')}]")
    holding = world.get("holding")
    parts.append(f"holding {holding}" if holding else "holding nothing")
    return " · ".join(parts)


def _tick_data(trace: Trace) -> tuple[dict[str, Any], list[str], list[str]]:
    """The per tick arrays of the page, the subtask names (columns of ``priorities``) and notes."""
    header, ticks = trace.header, trace.ticks
    subtasks: list[str] = list(header.get("subtasks") or [])
    for r in ticks:  # names the header left out (a hand-edited trace): after the header's
        for name in r["priorities"]:
            if name not in subtasks:
                subtasks.append(name)
    column = {name: i for i, name in enumerate(subtasks)}
    loaded = [r["loaded"] for r in ticks]
    try:
        which, drawings, notes = variants(header, loaded)
    except ValueError as e:
        raise ReportError(
            Problem(str(trace.path), path="line 1", message=f"the header's tree: {e}")
        ) from None
    paths = [{b.path: i for i, b in enumerate(d.boxes)} for d in drawings]
    table: dict[str, int] = {}
    skills: dict[str, int] = {}
    status_of: list[int] = []
    skill_of: list[int] = []
    prios: list[list[float | None]] = [[] for _ in subtasks]
    events: dict[str, list[list[str]]] = {}
    unknown = 0
    recorded = 0
    for i, r in enumerate(ticks):
        d = which.get(r["loaded"], 0)
        statuses = r.get("statuses")
        if isinstance(statuses, dict):
            recorded += 1
            chars = [NOT_VISITED] * len(drawings[d].boxes)
            where = paths[d]
            for path, status in statuses.items():
                j = where.get(path)
                if j is None:
                    unknown += 1
                else:
                    chars[j] = STATUS_CHAR.get(status, NOT_VISITED)
            text = "".join(chars)
            status_of.append(table.setdefault(text, len(table)))
        else:
            status_of.append(-1)
        skill_of.append(skills.setdefault(_skill_text(r.get("world")), len(skills)))
        for name, k in column.items():
            v = r["priorities"].get(name)
            prios[k].append(None if v is None or not math.isfinite(v) else round(float(v), 4))
        if r["events"]:
            events[str(i)] = [[str(e["kind"]), describe(e)] for e in r["events"]]
    if unknown:
        notes.append(f"{unknown} node statuses name paths that are not in the trees of the header: not shown")
    if 0 < recorded < len(ticks):
        notes.append(f"only {recorded} of {len(ticks)} ticks record node statuses")
    data = {
        "tick": [r["tick"] for r in ticks],
        "time": [round(float(r["time"]), 4) for r in ticks],
        "status": "".join(STATUS_CHAR.get(r["status"], ".") for r in ticks),
        "loaded": [column.get(r["loaded"], -1) if r["loaded"] is not None else -1 for r in ticks],
        "drawing": [which.get(r["loaded"], 0) for r in ticks],
        "nodes": [r.get("nodes") for r in ticks],
        "statuses": status_of,
        "statusTable": list(table),
        "skill": skill_of,
        "skills": list(skills),
        "priorities": prios,
        "events": events,
        "drawings": [_drawing_json(d) for d in drawings],
        "hasStatuses": recorded > 0,
    }
    return data, subtasks, notes


# -- the chart and the timeline (inline SVG, drawn here) ---------------------------------------------------


def _nice_ticks(n: int, ticks: Sequence[int], count: int = 8) -> list[int]:
    """Indices of about ``count`` round tick numbers along the x axis."""
    if n <= 1:
        return [0]
    first, last = ticks[0], ticks[-1]
    span = max(1, last - first)
    raw = span / count
    mag = 10 ** math.floor(math.log10(raw)) if raw >= 1 else 1
    step = next(m * mag for m in (1, 2, 5, 10) if m * mag >= raw)
    wanted = set(range(int(math.ceil(first / step) * step), last + 1, int(step)))
    return [i for i, t in enumerate(ticks) if t in wanted] or [0, n - 1]


def _polylines(values: Sequence[float | None], top: float) -> str:
    """The SVG path of one priority series: gaps where it is null, flat runs collapsed."""
    n = len(values)
    scale = CHART_PLOT_H / top if top > 0 else 1.0
    parts: list[str] = []
    pen = False
    for i, v in enumerate(values):
        if v is None:
            pen = False
            continue
        prev = values[i - 1] if i > 0 else None
        nxt = values[i + 1] if i + 1 < n else None
        if pen and prev == v and nxt == v:
            continue  # the middle of a flat run
        y = CHART_PLOT_TOP + CHART_PLOT_H - v * scale
        parts.append(f"{'L' if pen else 'M'}{_f(_x(i, n))} {_f(y)}")
        pen = True
    return "".join(parts)


def chart_svg(data: Mapping[str, Any], subtasks: Sequence[str]) -> str:
    """The priorities of every subtask over the ticks, the loaded subtask as a band under them."""
    n = len(data["tick"])
    prios: list[list[float | None]] = data["priorities"]
    top = max([1.0, *(v for series in prios for v in series if v is not None)])
    out = [
        f'<svg id="chart" class="chart" viewBox="0 0 {_f(CHART_W)} {_f(CHART_H)}" '
        'preserveAspectRatio="xMidYMid meet" role="img" aria-label="priorities per tick">'
    ]
    for k in range(5):  # horizontal grid and y labels
        v = top * k / 4
        y = CHART_PLOT_TOP + CHART_PLOT_H - CHART_PLOT_H * k / 4
        out.append(f'<line class="grid" x1="{_f(X0)}" x2="{_f(X1)}" y1="{_f(y)}" y2="{_f(y)}"/>')
        out.append(f'<text class="ylabel" x="{_f(X0 - 6)}" y="{_f(y + 4)}">{v:.2g}</text>')
    for i in _nice_ticks(n, data["tick"]):
        x = _x(i, n)
        out.append(
            f'<line class="grid" x1="{_f(x)}" x2="{_f(x)}" y1="{_f(CHART_PLOT_TOP)}" '
            f'y2="{_f(CHART_PLOT_TOP + CHART_PLOT_H)}"/>'
        )
        out.append(
            f'<text class="xlabel" x="{_f(x)}" y="{_f(BAND_Y + BAND_H + 14)}">{data["tick"][i]}</text>'
        )
    out.append(f'<text class="axis-title" x="{_f(X1)}" y="{_f(CHART_H - 2)}">tick</text>')
    out.append(f'<text class="band-title" x="{_f(X0 - 6)}" y="{_f(BAND_Y + BAND_H - 1)}">loaded</text>')
    # the loaded subtask, run by run
    loaded: list[int] = data["loaded"]
    half = (X1 - X0) / max(1, n - 1) / 2
    start = 0
    for i in range(1, n + 1):
        if i == n or loaded[i] != loaded[start]:
            k = loaded[start]
            if k >= 0:
                x0 = max(X0, _x(start, n) - half)
                x1 = min(X1, _x(i - 1, n) + half) if n > 1 else X1
                out.append(
                    f'<rect class="band" x="{_f(x0)}" y="{_f(BAND_Y)}" width="{_f(max(1.0, x1 - x0))}" '
                    f'height="{_f(BAND_H)}" fill="{subtask_colour(k)}"><title>'
                    f"{html.escape(subtasks[k])}: ticks {data['tick'][start]}–{data['tick'][i - 1]}"
                    "</title></rect>"
                )
            start = i
    for k, name in enumerate(subtasks):
        d = _polylines(prios[k], top)
        if d:
            out.append(
                f'<path class="series" data-subtask="{k}" d="{d}" stroke="{subtask_colour(k)}">'
                f"<title>{html.escape(name)}</title></path>"
            )
    out.append(
        f'<line id="chart-cursor" class="cursor" x1="{_f(X0)}" x2="{_f(X0)}" y1="{_f(CHART_PLOT_TOP - 4)}" '
        f'y2="{_f(BAND_Y + BAND_H + 2)}"/>'
    )
    out.append(
        f'<rect class="hit" x="{_f(X0 - half)}" y="0" width="{_f(X1 - X0 + 2 * half)}" '
        f'height="{_f(CHART_H)}"/>'
    )
    out.append("</svg>")
    return "".join(out)


def timeline_svg(data: Mapping[str, Any]) -> tuple[str, int]:
    """The events on the chart's x scale (one marker each, stacked at a tick), and how many."""
    n = len(data["tick"])
    events: dict[str, list[list[str]]] = data["events"]
    depth = max((len(v) for v in events.values()), default=1)
    height = 12 + LANE_H * max(1, min(depth, 6)) + 4
    out = [
        f'<svg id="timeline" class="timeline" viewBox="0 0 {_f(CHART_W)} {_f(height)}" '
        'preserveAspectRatio="xMidYMid meet" role="img" aria-label="events per tick">',
        f'<line class="axis" x1="{_f(X0)}" x2="{_f(X1)}" y1="{_f(height - 4)}" y2="{_f(height - 4)}"/>',
        f'<text class="band-title" x="{_f(X0 - 6)}" y="{_f(height - 6)}">events</text>',
        f'<line id="timeline-cursor" class="cursor" x1="{_f(X0)}" x2="{_f(X0)}" y1="0" y2="{_f(height)}"/>',
    ]
    count = 0
    for key, evs in events.items():
        i = int(key)
        x = _x(i, n)
        for level, (kind, text) in enumerate(evs):
            count += 1
            y = height - 4 - 8 - LANE_H * min(level, 5)
            colour = EVENT_COLOURS.get(kind, "#666666")
            title = html.escape(f"tick {data['tick'][i]} · t = {data['time'][i]:.2f} s · {text}")
            out.append(
                f'<g class="mark ev-{html.escape(kind)}" data-index="{i}"><circle cx="{_f(x)}" cy="{_f(y)}" '
                f'r="5" fill="{colour}"/><title>{title}</title></g>'
            )
    out.append("</svg>")
    return "".join(out), count


def events_list(data: Mapping[str, Any]) -> str:
    events: dict[str, list[list[str]]] = data["events"]
    if not events:
        return '<p class="muted">No events.</p>'
    rows = []
    for key, evs in events.items():
        i = int(key)
        for kind, text in evs:
            colour = EVENT_COLOURS.get(kind, "#666666")
            rows.append(
                f'<li class="event" data-index="{i}" tabindex="0"><span class="ev-tick">'
                f'tick {data["tick"][i]}</span><span class="ev-time">{data["time"][i]:.2f} s</span>'
                f'<span class="ev-kind" '
                f'style="background:{colour}">{html.escape(kind)}</span><span class="ev-text">'
                f"{html.escape(text)}</span></li>"
            )
    return '<ol id="event-list" class="event-list">' + "".join(rows) + "</ol>"


# -- the summary ---------------------------------------------------------------------------------------------


def _table(head: Sequence[str], rows: Sequence[Sequence[Any]], cls: str = "") -> str:
    th = "".join(f"<th>{html.escape(h)}</th>" for h in head)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(_cell(v))}</td>" for v in row) + "</tr>" for row in rows
    )
    return f'<table class="{cls}"><thead><tr>{th}</tr></thead><tbody>{body}</tbody></table>'


def _cell(v: Any) -> str:
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.3f}".rstrip("0").rstrip(".") if abs(v) < 1e6 else f"{v:.4g}"
    if isinstance(v, (list, tuple)):
        numbers = v and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
        if numbers and any(isinstance(x, float) for x in v):
            return "[" + ", ".join(f"{x:.3f}" for x in v) + "]"
        return ", ".join(_cell(x) for x in v)
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}: {_cell(x)}" for k, x in v.items()) + "}"
    return str(v)


def summary_html(trace: Trace) -> str:
    s = trace.summary
    last = trace.ticks[-1]
    if s is None:
        rows = [
            ("outcome", "interrupted (the trace stops: no summary line)"),
            ("ticks recorded", len(trace.ticks)),
            ("last tick", last["tick"]),
            ("sim time (s)", float(last["time"])),
        ]
        return "<h3>Run</h3>" + _table(("measure", "value"), rows, "kv")
    rows = [
        ("outcome", s.get("outcome")),
        ("reason", s.get("reason")),
        ("message", s.get("message")),
        ("ticks", s.get("ticks")),
    ]
    if "sim_time_s" in s:
        rows.append(("sim time (s)", s.get("sim_time_s")))
    else:
        rows.append(("sim time (s, last tick)", float(last["time"])))
    if "wall_time_s" in s:
        rows.append(("wall time (s, no rendering)", s.get("wall_time_s")))
    if s.get("realtime_factor") is not None:
        rows.append(("real-time factor", s.get("realtime_factor")))
    rows += [
        ("order", s.get("order") or "–"),
        ("preemptions", s.get("preemptions")),
        ("total tick compute (ms)", s.get("tick_time_ms")),
    ]
    tick_ms = s.get("tick_ms")
    if isinstance(tick_ms, dict):
        rows.append(
            ("median / p99 tick (ms)", f"{_cell(tick_ms.get('median'))} / {_cell(tick_ms.get('p99'))}")
        )
    nodes = s.get("nodes")
    if isinstance(nodes, dict):
        rows.append(("nodes min / max", f"{nodes.get('min')} / {nodes.get('max')}"))
    out = ["<h3>Run</h3>", _table(("measure", "value"), rows, "kv")]
    subtasks = s.get("subtasks")
    if isinstance(subtasks, list) and subtasks:
        out.append("<h3>Subtasks</h3>")
        out.append(
            _table(
                ("subtask", "object", "loads", "start (s)", "end (s)", "preemptions"),
                [
                    [st.get(k) for k in ("name", "object", "loads", "start", "end", "preemptions")]
                    for st in subtasks
                    if isinstance(st, dict)
                ],
            )
        )
    objects = s.get("objects")
    if isinstance(objects, dict) and objects:  # as the CLI's Objects table: the goals of each object
        held = goals_by_object(
            (st.get("object"), st.get("goal")) for st in subtasks or [] if isinstance(st, dict)
        )
        out.append("<h3>Objects at the end</h3>")
        out.append(
            _table(
                ("object", "position (m)", "goal at the end"),
                [
                    [
                        name,
                        o.get("position") if o.get("present", True) else "absent",
                        ", ".join(f"{'✓' if ok else '✗'} {label}" for label, ok in held.get(name, [])),
                    ]
                    for name, o in objects.items()
                    if isinstance(o, dict)
                ],
            )
        )
    return "".join(out)


# -- the page ------------------------------------------------------------------------------------------------


def _asset(name: str) -> str:
    return files("rbt_cli.webreport").joinpath(name).read_text(encoding="utf-8")


def _script_json(value: Any) -> str:
    """JSON safe inside a <script> element (no ``</script>``, no ``<!--``)."""
    text = json.dumps(value, ensure_ascii=False, separators=(",", ":"), allow_nan=False)
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def build(
    trace: Trace, frames: Sequence[Frames] = (), notes: Sequence[str] = (), warnings: Sequence[str] = ()
) -> Page:
    """The report page of ``trace``, with the scene ``frames``, and ``notes`` and ``warnings`` to show
    (both in the page; the command prints them too)."""
    data, subtasks, tick_notes = _tick_data(trace)
    all_notes = [*trace.notes, *notes, *tick_notes]
    header = trace.header
    last = trace.ticks[-1]
    data["subtasks"] = subtasks
    data["colours"] = [subtask_colour(i) for i in range(len(subtasks))]
    data["frames"] = [f.as_json() for f in frames]
    data["chart"] = {"x0": X0, "x1": X1, "w": CHART_W}
    scenario = str(header.get("scenario", ""))
    name = str(header.get("name") or Path(scenario).stem or "run")  # an older trace: the file name
    title = f"{name} · {header.get('mode', '?')} · seed {header.get('seed', '?')}"
    data["title"] = title
    banners = []
    if trace.summary is None:
        banners.append(
            f'<p class="banner warn" id="interrupted">Interrupted run: the trace has no summary line; '
            f"shown up to its last tick, {last['tick']} (t = {float(last['time']):.2f} s).</p>"
        )
    elif trace.summary.get("outcome") == "interrupted":
        banners.append(
            '<p class="banner warn" id="interrupted">Interrupted run (stopped by the user): the summary '
            "is the run so far.</p>"
        )
    if not data["hasStatuses"]:
        banners.append(
            '<p class="banner info" id="no-statuses">Node statuses were not recorded (the run had no '
            "<code>--trace-statuses</code>): the root is coloured by the tick's status; the loaded "
            "subtask, priorities and events are shown.</p>"
        )
    banners += [f'<p class="banner note">{html.escape(n)}</p>' for n in [*warnings, *all_notes]]
    outcome = trace.summary.get("outcome") if trace.summary else "interrupted"
    facts = [
        ("scenario", scenario),
        ("mode", header.get("mode")),
        ("seed", header.get("seed")),
        ("task", header.get("task")),
        ("ticks", len(trace.ticks)),
        ("outcome", outcome),
        ("rbt", header.get("rbt")),
    ]
    facts_html = "".join(
        f'<span class="fact"><span class="k">{html.escape(k)}</span> {html.escape(_cell(v))}</span>'
        for k, v in facts
    )
    legend = "".join(
        f'<button type="button" class="legend-item" data-subtask="{i}"><span class="swatch" '
        f'style="background:{subtask_colour(i)}"></span>{html.escape(s)}</button>'
        for i, s in enumerate(subtasks)
    )
    kinds = sorted({k for evs in data["events"].values() for k, _ in evs})
    ev_legend = "".join(
        f'<span class="legend-item"><span class="dot" style="background:{EVENT_COLOURS.get(k, "#666")}">'
        f"</span>{html.escape(k)}</span>"
        for k in kinds
    )
    timeline, count = timeline_svg(data)
    parts = {
        "title": html.escape(title),
        "css": _asset("page.css"),
        "js": _asset("page.js"),
        "data": _script_json(data),
        "facts": facts_html,
        "outcome": html.escape(str(outcome)),
        "banners": "".join(banners),
        "chart": chart_svg(data, subtasks),
        "legend": legend,
        "timeline": timeline,
        "eventlegend": ev_legend,
        "events": events_list(data),
        "summary": summary_html(trace),
        "last": str(len(trace.ticks) - 1),
    }
    text = re.sub(r"\{\{(\w+)\}\}", lambda m: parts[m.group(1)], _asset("page.html"))
    return Page(
        text,
        ticks=len(trace.ticks),
        events=count,
        statuses=bool(data["hasStatuses"]),
        interrupted=trace.interrupted,
        frames=sum(len(f.images) for f in frames),
        notes=all_notes,
        warnings=list(warnings),
    )


def write_atomically(text: str, output: Path) -> int:
    """Write ``text`` to ``output`` whole or not at all (:func:`rbt_cli.files.write_atomic`); the number
    of bytes written."""
    data = text.encode("utf-8")
    folder = output.parent if str(output.parent) else Path(".")
    shown = os.fspath(output)
    if not folder.is_dir():
        raise ReportError(
            Problem(shown, message=f"cannot be written: the folder {os.fspath(folder)} does not exist")
        )
    try:
        write_atomic(output, data)
    except OSError as e:
        raise ReportError(Problem(shown, message=f"cannot be written: {e.strerror}")) from None
    return len(data)
