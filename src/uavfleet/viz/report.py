"""One self-contained HTML page per run: ``write_report(run_dir)`` → ``run_dir/report.html``.

The page embeds every picture as a base64 data URI (no file next to it is needed, nothing
is fetched from the network) and holds these sections, each an element with a fixed id:
``scenario`` (name, description, counts, algorithms), ``summary`` (the figures of
summary.json), ``mission-map`` (the map at the end), ``snapshots`` (the map at four times,
like Fig. 5), ``timing`` (Fig. 6), ``assignments`` (Table 2), ``events`` (the event log; a
long log collapsed in ``<details>``) and, when the run directory holds ``animation.gif``,
``animation``. A tiny inline script records how many images the browser decoded in
``body[data-images-decoded]`` (the headless-browser test reads it).
"""

from __future__ import annotations

import base64
import html
import io
import os
from collections import Counter
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from uavfleet import __version__
from uavfleet.errors import InputError
from uavfleet.sim import events as ev
from uavfleet.sim.trace import Trace, TraceEvent, read_run
from uavfleet.viz._common import require_matplotlib
from uavfleet.viz.assignment_table import assignment_table
from uavfleet.viz.mission_map import mission_figure, snapshot_times, snapshots_figure
from uavfleet.viz.timing import timing_figure

if TYPE_CHECKING:
    from matplotlib.figure import Figure

Progress = Callable[[str, int, int], None]

REPORT_PARTS = 6
"""Parts :func:`render_report` reports progress on: ``progress(label, done, REPORT_PARTS)``."""
SECTIONS = (
    "scenario",
    "summary",
    "safety",
    "mission-map",
    "snapshots",
    "timing",
    "assignments",
    "events",
)
COLLAPSE_EVENTS_OVER = 100
MAX_EMBED_GIF_BYTES = 20_000_000

_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:0;color:#222;
background:#fafafa}
header{background:#24323f;color:#fff;padding:14px 24px}
header h1{margin:0;font-size:22px}
header p{margin:4px 0 0;color:#c9d3dc;font-size:13px}
nav{padding:8px 24px;background:#e9eef2;font-size:14px;position:sticky;top:0}
nav a{margin-right:14px;color:#24323f}
main{padding:8px 24px 40px;max-width:1400px}
section{background:#fff;border:1px solid #ddd;border-radius:6px;padding:10px 18px;margin:16px 0}
h2{font-size:18px;margin:6px 0 10px}
img{max-width:100%;height:auto;border:1px solid #eee}
table{border-collapse:collapse;font-size:13px;margin:6px 0}
th,td{border:1px solid #ccc;padding:3px 8px;text-align:left;vertical-align:top}
thead th{background:#eef2f5;position:sticky;top:0;z-index:1}
section{scroll-margin-top:44px}
td.num{text-align:right;font-variant-numeric:tabular-nums}
td.finish{color:#2c7a2c}td.unassigned{color:#999}td.lost{color:#b00;font-weight:bold}
.scroll{overflow:auto;max-height:75vh}
code{font-size:12px}
details summary{cursor:pointer;font-weight:600;margin:6px 0}
"""

_SCRIPT = """
window.addEventListener('load', function () {
  var imgs = document.images, ok = 0;
  for (var i = 0; i < imgs.length; i++) {
    if (imgs[i].complete && imgs[i].naturalWidth > 0) { ok++; }
  }
  document.body.setAttribute('data-images-decoded', String(ok));
  document.body.setAttribute('data-images-total', String(imgs.length));
});
"""


def _png_data_uri(fig: Figure, dpi: int = 100) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _img(uri: str, alt: str, img_id: str) -> str:
    return f'<img id="{img_id}" alt="{html.escape(alt)}" src="{uri}">'


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        if v != v:  # NaN
            return "—"
        return f"{v:.6g}"
    if isinstance(v, list | tuple):
        return ", ".join(_fmt(x) for x in v) if v else "none"
    if v is None:
        return "—"
    return str(v)


def _flatten(d: Mapping[str, Any], prefix: str = "") -> Iterable[tuple[str, Any]]:
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            if v:
                yield from _flatten(v, key + ".")
            else:
                yield key, "none"
        else:
            yield key, v


def _kv_table(rows: Iterable[tuple[str, Any]], table_id: str) -> str:
    out = [f'<table id="{table_id}"><tbody>']
    for k, v in rows:
        num = isinstance(v, int | float) and not isinstance(v, bool)
        cls = ' class="num"' if num else ""
        out.append(f"<tr><th>{html.escape(str(k))}</th><td{cls}>{html.escape(_fmt(v))}</td></tr>")
    out.append("</tbody></table>")
    return "".join(out)


def _event_details(e: TraceEvent) -> str:
    parts = []
    for k, v in e.data.items():
        if k in ("path", "polygon") and isinstance(v, list):
            parts.append(f"{k}: {len(v)} points")
        elif k == "routes" and isinstance(v, Mapping):
            parts.append(f"routes: {sum(len(r or []) for r in v.values())} tasks")
        elif isinstance(v, Mapping):
            inner = ", ".join(f"{a}→{_fmt(b)}" for a, b in v.items())
            parts.append(f"{k}: {{{inner}}}")
        else:
            parts.append(f"{k}: {_fmt(v)}")
    return "; ".join(parts)


def _events_section(trace: Trace) -> str:
    evs = trace.events
    counts = Counter(e.type for e in evs)
    out = ["<p>Events by type:</p>", '<table id="event-counts"><tbody>']
    for t, n in sorted(counts.items(), key=lambda kv: (-kv[1], kv[0])):
        out.append(f'<tr><th>{html.escape(t)}</th><td class="num">{n}</td></tr>')
    out.append("</tbody></table>")
    rows = [
        '<div class="scroll"><table id="event-log"><thead><tr><th>t (s)</th><th>event</th>'
        "<th>details</th></tr></thead><tbody>"
    ]
    for e in evs:
        rows.append(
            f'<tr><td class="num">{e.t_s:.2f}</td><td>{html.escape(e.type)}</td>'
            f"<td><code>{html.escape(_event_details(e))}</code></td></tr>"
        )
    rows.append("</tbody></table></div>")
    log = "".join(rows)
    if len(evs) > COLLAPSE_EVENTS_OVER:
        out.append(
            f'<details id="event-log-details"><summary>All {len(evs)} events '
            f"(click to expand)</summary>{log}</details>"
        )
    else:
        out.append(log)
    return "".join(out)


def _safety_section(trace: Trace) -> str:
    """Intrusions into obstacles and margin breaches (flown closer than ``margin_m``), one
    row each, in mission order."""
    evs = list(trace.events_of(ev.OBSTACLE_INTRUSION, ev.MARGIN_BREACHED))
    s = trace.summary or {}
    margin = s.get("margin_m", trace.scenario.margin_m if trace.scenario is not None else None)
    head = (
        f"<p>{s.get('obstacle_intrusions', 0)} intrusions into obstacles, "
        f"{s.get('margin_breaches', 0)} margin breaches (flown clearance below the "
        f"{'' if margin is None else f'{margin:g} m '}margin); minimum clearance "
        f"{s.get('min_obstacle_clearance_m')} m.</p>"
    )
    if not evs:
        return head
    rows = [
        '<table id="safety-log"><thead><tr><th>t (s)</th><th>event</th><th>UAV</th>'
        "<th>obstacle</th><th>clearance (m)</th></tr></thead><tbody>"
    ]
    for e in evs:
        clear = e.data.get("clearance_m", 0.0 if e.type == ev.OBSTACLE_INTRUSION else None)
        rows.append(
            f'<tr><td class="num">{e.t_s:.2f}</td><td>{html.escape(e.type)}</td>'
            f"<td>{html.escape(str(e.data.get('uav')))}</td>"
            f"<td>{html.escape(str(e.data.get('obstacle')))}</td>"
            f'<td class="num">{"" if clear is None else f"{clear:.3f}"}</td></tr>'
        )
    rows.append("</tbody></table>")
    return head + '<div class="scroll">' + "".join(rows) + "</div>"


def _scenario_rows(trace: Trace) -> list[tuple[str, Any]]:
    sc = trace.scenario
    rows: list[tuple[str, Any]] = [("seed", trace.seed)]
    rows += [("UAVs", len(trace.uav_ids)), ("simulated ticks", len(trace.times))]
    if len(trace.times):
        rows.append(("mission time span (s)", float(trace.times[-1] - trace.times[0])))
    if sc is None:
        rows.append(("scenario", "not recorded in this run"))
        return rows
    rows = [("name", sc.name), ("description", sc.description or "—"), *rows]
    rows += [
        ("tasks", len(sc.tasks)),
        ("obstacles", len(sc.obstacles)),
        ("pop-ups", len(sc.popups)),
        ("pop-ups moving", sum(1 for p in sc.popups if p.moving)),
        ("scheduled events", len(sc.events)),
        ("margin (m)", sc.margin_m),
        ("area (m)", list(sc.area_m) if sc.area_m else "auto"),
        ("assignment", sc.assignment.algorithm),
        ("planning", sc.planning.algorithm),
        ("avoidance", sc.avoidance.algorithm),
        ("tick dt (s)", sc.sim.dt_s),
    ]
    return rows


def render_report(
    trace: Trace,
    *,
    animation_gif: bytes | None = None,
    progress: Progress | None = None,
) -> str:
    """The report page of ``trace`` as an HTML string (see the module doc for its sections)."""
    require_matplotlib()
    total = REPORT_PARTS
    step = 0

    def tick(label: str) -> None:
        nonlocal step
        step += 1
        if progress is not None:
            progress(label, step, total)

    name = trace.scenario.name if trace.scenario is not None else "mission"
    esc = html.escape
    parts: list[str] = []
    sections: list[tuple[str, str, str]] = []  # (id, title, body)

    sections.append(("scenario", "Scenario", _kv_table(_scenario_rows(trace), "scenario-table")))
    summary = dict(trace.summary) if trace.summary else {}
    summary_body = (
        _kv_table(_flatten(summary), "summary-table")
        if summary
        else "<p>No summary.json in this run.</p>"
    )
    sections.append(("summary", "Summary", summary_body))
    sections.append(("safety", "Safety (intrusions and margin breaches)", _safety_section(trace)))
    tick("summary")

    t_end = float(trace.times[-1]) if len(trace.times) else 0.0
    uri = _png_data_uri(mission_figure(trace))
    sections.append(
        (
            "mission-map",
            f"Mission map (t = {t_end:.1f} s)",
            _img(uri, f"mission map of {name} at the end", "img-mission-map"),
        )
    )
    tick("mission map")

    times = snapshot_times(trace)
    uri = _png_data_uri(snapshots_figure(trace, times))
    label = ", ".join(f"{round(t, 1):g}" for t in times)
    sections.append(
        (
            "snapshots",
            f"Snapshots (t = {label} s)",
            _img(uri, f"mission map of {name} at t = {label} s", "img-snapshots"),
        )
    )
    tick("snapshots")

    uri = _png_data_uri(timing_figure(trace))
    sections.append(
        (
            "timing",
            "Compute time (assignments and plans)",
            _img(uri, "assignment and planning compute time against mission time", "img-timing"),
        )
    )
    tick("timing")

    table = assignment_table(trace)
    tbody = (
        f'<div class="scroll">{table.to_html()}</div>'
        if table.rows
        else "<p>No assignment was held.</p>"
    )
    sections.append(
        (
            "assignments",
            f"Task assignment per assignment step ({len(table.rows)} steps)",
            "<p>Each step is one run of the assigner; <em>Finish</em>: no task left for that UAV, "
            "<em>—</em>: unassigned while tasks stay open, <em>lost</em>: UAV lost.</p>" + tbody,
        )
    )
    if animation_gif is not None:
        uri = "data:image/gif;base64," + base64.b64encode(animation_gif).decode("ascii")
        sections.append(
            ("animation", "Animation", _img(uri, f"animation of {name}", "img-animation"))
        )
    sections.append(("events", f"Event log ({len(trace.events)} events)", _events_section(trace)))
    tick("tables")

    nav = " ".join(
        f'<a href="#{sid}">{esc(title.split(" (")[0])}</a>' for sid, title, _ in sections
    )
    parts.append("<!DOCTYPE html>")
    parts.append('<html lang="en"><head><meta charset="utf-8">')
    parts.append('<meta name="viewport" content="width=device-width, initial-scale=1">')
    parts.append(f"<title>uavfleet report: {esc(name)}</title>")
    parts.append(f"<style>{_CSS}</style></head><body>")
    parts.append(
        f"<header><h1>uavfleet report: {esc(name)}</h1>"
        f"<p>seed {trace.seed} · {len(trace.uav_ids)} UAVs · {len(trace.events)} events · "
        f"uavfleet {esc(__version__)}</p></header>"
    )
    parts.append(f'<nav id="nav">{nav}</nav><main>')
    for sid, title, body in sections:
        parts.append(f'<section id="{sid}"><h2>{esc(title)}</h2>{body}</section>')
    parts.append(f"</main><script>{_SCRIPT}</script></body></html>\n")
    tick("page")
    return "".join(parts)


def write_report(
    run_dir: str | os.PathLike[str],
    *,
    trace: Trace | None = None,
    out: str | os.PathLike[str] | None = None,
    progress: Progress | None = None,
    embed_animation: bool = True,
) -> Path:
    """Write ``run_dir/report.html`` (or ``out``) for the run in ``run_dir`` and return its path.

    ``trace`` skips reading the run directory (when the caller already holds the trace).
    ``run_dir/animation.gif``, when present, is embedded too unless ``embed_animation``
    is false."""
    d = Path(run_dir)
    if not d.is_dir():
        raise InputError(f"{d}: no such run directory")
    if trace is None:
        trace = read_run(d)
    gif_path = d / "animation.gif"
    gif = None
    if embed_animation and gif_path.is_file() and gif_path.stat().st_size <= MAX_EMBED_GIF_BYTES:
        gif = gif_path.read_bytes()
    page = render_report(trace, animation_gif=gif, progress=progress)
    target = Path(out) if out is not None else d / "report.html"
    tmp = target.with_name(f".{target.name}.partial")
    try:
        tmp.write_text(page, encoding="utf-8")
        os.replace(tmp, target)
    finally:
        tmp.unlink(missing_ok=True)
    return target


def report_sections(page: str) -> list[str]:
    """The ids of the ``<section>`` elements of a report page, in order."""
    from html.parser import HTMLParser

    found: list[str] = []

    class _P(HTMLParser):
        def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
            if tag == "section":
                sid = dict(attrs).get("id")
                if sid:
                    found.append(sid)

    _P().feed(page)
    return found
