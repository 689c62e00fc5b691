"""One self-contained HTML page for a campaign: ``write_campaign_report(out_dir)`` →
``out_dir/report.html``, read from ``out_dir/campaign.csv``.

Per scenario × assigner (a *group*): runs, failed runs, the success rate with a 95 %
Wilson score interval, and medians; the distributions of makespan, minimum separation and
minimum obstacle clearance as empirical CDFs (one curve per group); and each group's worst
runs (failures first, then the smallest clearance, then the smallest separation) linked to
their run directories (their ``report.html`` when one was written), with the commands that
replay them (``uavfleet report``, ``animate``, ``watch``); a run that left no directory (it
failed before writing one) is named, not linked.

A run *succeeds* when it ran, every task was completed, no UAV entered a known obstacle,
and no two UAVs came closer than the scenario's required separation (``success`` column
of the CSV; computed here too for files written before it existed). Pictures are base64
data URIs; nothing is fetched from the network. Element ids are fixed (``groups``,
``distributions``, ``worst``) for tests and links.
"""

from __future__ import annotations

import base64
import csv
import html
import io
import math
import os
import statistics
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from uavfleet import __version__
from uavfleet.errors import InputError
from uavfleet.viz._common import new_figure

WORST_PER_GROUP = 5
METRICS = (
    ("makespan_s", "makespan (s)"),
    ("min_separation_m", "minimum separation between UAVs (m)"),
    ("min_clearance_m", "minimum clearance to known obstacles (m)"),
)

_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:0;color:#222;
background:#fafafa}
header{background:#24323f;color:#fff;padding:14px 24px}
header h1{margin:0;font-size:22px}header p{margin:4px 0 0;color:#c9d3dc;font-size:13px}
main{padding:8px 24px 40px;max-width:1400px}
section{background:#fff;border:1px solid #ddd;border-radius:6px;padding:10px 18px;margin:16px 0}
h2{font-size:18px;margin:6px 0 10px}h3{font-size:15px;margin:12px 0 4px}
img{max-width:100%;height:auto;border:1px solid #eee}
table{border-collapse:collapse;font-size:13px;margin:6px 0}
th,td{border:1px solid #ccc;padding:3px 8px;text-align:left;vertical-align:top}
thead th{background:#eef2f5}
td.num{text-align:right;font-variant-numeric:tabular-nums}
td.bad{color:#b00;font-weight:600}td.good{color:#2c7a2c}
code{font-size:12px}
"""


def _float(v: Any) -> float | None:
    if v in (None, ""):
        return None
    try:
        x = float(v)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def run_succeeded(row: Mapping[str, Any]) -> bool:
    """All tasks done, no intrusion into a known obstacle, no separation breach."""
    if str(row.get("success", "")).lower() in ("true", "false"):
        return str(row["success"]).lower() == "true"
    if row.get("status") != "ok":
        return False
    done, total = _float(row.get("tasks_completed")), _float(row.get("tasks_total"))
    if done is None or total is None or done < total:
        return False
    if (_float(row.get("intrusions")) or 0) > 0:
        return False
    sep, need = _float(row.get("min_separation_m")), _float(row.get("separation_m"))
    return not (sep is not None and need is not None and sep < need)


def wilson_interval(successes: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (95 % by default); it always
    contains the observed proportion (at 0 or 1 rounding would otherwise put the bound a
    few ulps on the wrong side of it)."""
    if n <= 0:
        return (0.0, 1.0)
    p = successes / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, min(p, centre - half)), min(1.0, max(p, centre + half)))


def read_rows(out_dir: str | os.PathLike[str]) -> list[dict[str, str]]:
    """The rows of ``out_dir/campaign.csv`` (InputError if it is not a campaign output)."""
    path = Path(out_dir) / "campaign.csv"
    if not path.is_file():
        raise InputError(f"{out_dir}: not a campaign output directory (no campaign.csv)")
    with path.open(encoding="utf-8", newline="") as f:
        return list(csv.DictReader(f))


def group_rows(rows: Sequence[Mapping[str, Any]]) -> dict[tuple[str, str], list[Mapping[str, Any]]]:
    groups: dict[tuple[str, str], list[Mapping[str, Any]]] = {}
    for r in rows:
        key = (str(r.get("scenario") or "?"), str(r.get("algorithm") or "?"))
        groups.setdefault(key, []).append(r)
    return dict(sorted(groups.items()))


def group_stats(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Success rate, its interval and the medians of one group."""
    n = len(rows)
    ok = sum(run_succeeded(r) for r in rows)
    lo, hi = wilson_interval(ok, n)

    def med(key: str) -> float | None:
        xs = [x for r in rows if (x := _float(r.get(key))) is not None]
        return statistics.median(xs) if xs else None

    def low(key: str) -> float | None:
        xs = [x for r in rows if (x := _float(r.get(key))) is not None]
        return min(xs) if xs else None

    return {
        "runs": n,
        "failed": sum(r.get("status") != "ok" for r in rows),
        "succeeded": ok,
        "success_rate": ok / n if n else None,
        "ci95": (lo, hi),
        "median_makespan_s": med("makespan_s"),
        "min_separation_m": low("min_separation_m"),
        "min_clearance_m": low("min_clearance_m"),
        "intrusions": sum(int(_float(r.get("intrusions")) or 0) for r in rows),
    }


def _worst_key(r: Mapping[str, Any]) -> tuple[Any, ...]:
    inf = math.inf
    return (
        run_succeeded(r),
        r.get("status") == "ok",
        _float(r.get("min_clearance_m")) if _float(r.get("min_clearance_m")) is not None else inf,
        _float(r.get("min_separation_m")) if _float(r.get("min_separation_m")) is not None else inf,
        -(_float(r.get("makespan_s")) or 0.0),
        str(r.get("id")),
    )


def _cdf_png(
    groups: Mapping[tuple[str, str], Sequence[Mapping[str, Any]]], key: str, label: str
) -> str | None:
    series = []
    for (sc, alg), rows in groups.items():
        xs = sorted(x for r in rows if (x := _float(r.get(key))) is not None)
        if xs:
            series.append((f"{sc} · {alg}", xs))
    if not series:
        return None
    fig = new_figure((1000, 380))
    ax = fig.add_subplot(1, 1, 1)
    for name, xs in series:
        ys = [(i + 1) / len(xs) for i in range(len(xs))]
        ax.step(xs, ys, where="post", label=f"{name} (n={len(xs)})")
    ax.set_xlabel(label)
    ax.set_ylabel("fraction of runs ≤ x")
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _f(v: Any, fmt: str) -> str:
    return "–" if v is None else format(v, fmt)


def render_campaign_report(
    rows: Sequence[Mapping[str, Any]], *, name: str = "campaign", out_dir: Path | None = None
) -> str:
    """The page as HTML text."""
    groups = group_rows(rows)
    esc = html.escape
    parts = [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
        f"<title>{esc(name)}: campaign report</title><style>{_CSS}</style></head><body>",
        f"<header><h1>{esc(name)}</h1><p>{len(rows)} runs in {len(groups)} groups · "
        f"<span id='disturbances'>{esc(disturbance_label(rows))}</span> · "
        f"uavfleet {esc(__version__)}</p></header><main>",
        "<section id='groups'><h2>Success rate</h2><p>A run succeeds when every task was "
        "completed, no UAV entered a known obstacle and no two UAVs came closer than the "
        "required separation. Interval: 95 % Wilson score.</p>",
        "<table><thead><tr><th>scenario</th><th>assigner</th><th>runs</th><th>failed</th>"
        "<th>success</th><th>95 % interval</th><th>median makespan s</th>"
        "<th>min separation m</th><th>min clearance m</th><th>intrusions</th></tr></thead><tbody>",
    ]
    for (sc, alg), rs in groups.items():
        g = group_stats(rs)
        lo, hi = g["ci95"]
        cls = "good" if g["success_rate"] == 1.0 else "bad"
        parts.append(
            f"<tr><td>{esc(sc)}</td><td>{esc(alg)}</td><td class='num'>{g['runs']}</td>"
            f"<td class='num'>{g['failed']}</td>"
            f"<td class='num {cls}'>{_f(g['success_rate'], '.1%')}</td>"
            f"<td class='num'>{lo:.1%} – {hi:.1%}</td>"
            f"<td class='num'>{_f(g['median_makespan_s'], '.1f')}</td>"
            f"<td class='num'>{_f(g['min_separation_m'], '.2f')}</td>"
            f"<td class='num'>{_f(g['min_clearance_m'], '.2f')}</td>"
            f"<td class='num'>{g['intrusions']}</td></tr>"
        )
    parts.append("</tbody></table></section><section id='distributions'><h2>Distributions</h2>")
    for key, label in METRICS:
        uri = _cdf_png(groups, key, label)
        if uri is not None:
            parts.append(
                f"<h3>{esc(label)}</h3><img id='cdf-{key}' alt='CDF of {esc(label)}' src='{uri}'>"
            )
    parts.append("</section><section id='worst'><h2>Worst runs</h2>")
    for (sc, alg), rs in groups.items():
        worst = sorted(rs, key=_worst_key)[:WORST_PER_GROUP]
        parts.append(
            f"<h3>{esc(sc)} · {esc(alg)}</h3><table><thead><tr><th>run</th><th>result</th>"
            "<th>tasks</th><th>min clearance m</th><th>min separation m</th><th>makespan s</th>"
            "<th>replay</th></tr></thead><tbody>"
        )
        for r in worst:
            rid = str(r.get("id"))
            ok = run_succeeded(r)
            what = (
                "ok"
                if ok
                else (r.get("error") or "failed")
                if r.get("status") != "ok"
                else "not a success"
            )
            report = out_dir is not None and (out_dir / rid / "report.html").is_file()
            has_dir = out_dir is None or (out_dir / rid).is_dir()
            link = (
                f"<a href='{esc(rid)}/{'report.html' if report else ''}'>{esc(rid)}</a>"
                if has_dir
                else f"{esc(rid)} <small>(no run directory)</small>"
            )
            at = esc(os.path.join(os.fspath(out_dir), rid) if out_dir is not None else rid)
            replay = (
                f"<code>uavfleet report {at}</code> · <code>uavfleet animate {at}</code> · "
                f"<code>uavfleet watch {at}</code>"
                if has_dir
                else "–"
            )
            parts.append(
                f"<tr><td>{link}</td><td class='{'good' if ok else 'bad'}'>{esc(str(what))}</td>"
                f"<td class='num'>{esc(str(r.get('tasks_completed') or '–'))}/{esc(str(r.get('tasks_total') or '–'))}</td>"
                f"<td class='num'>{_f(_float(r.get('min_clearance_m')), '.2f')}</td>"
                f"<td class='num'>{_f(_float(r.get('min_separation_m')), '.2f')}</td>"
                f"<td class='num'>{_f(_float(r.get('makespan_s')), '.1f')}</td>"
                f"<td class='replay'>{replay}</td></tr>"
            )
        parts.append("</tbody></table>")
    parts.append("</section></main></body></html>\n")
    return "".join(parts)


def write_campaign_report(out_dir: str | os.PathLike[str], name: str | None = None) -> Path:
    """Write ``out_dir/report.html`` from ``out_dir/campaign.csv``; returns its path."""
    from uavfleet.io.files import atomic_write_text

    out = Path(out_dir)
    rows = read_rows(out)
    if name is None:
        import json

        try:
            name = str(json.loads((out / "campaign.json").read_text(encoding="utf-8"))["name"])
        except (OSError, ValueError, KeyError, TypeError):
            name = out.name
    path = out / "report.html"
    atomic_write_text(path, render_campaign_report(rows, name=name, out_dir=out))
    return path


def disturbance_label(rows: Sequence[Mapping[str, Any]]) -> str:
    """The disturbances in effect over ``rows`` (their ``wind_mps``, ``gust_mps``,
    ``position_sigma_m`` and ``comms_loss`` columns; ranges when runs differ), e.g.
    ``wind 5 m/s + gusts 1.5 m/s, navigation noise 1 m, message loss 10 %``."""

    def span(key: str, fmt: str, scale: float = 1.0) -> str | None:
        xs = sorted({x * scale for r in rows if (x := _float(r.get(key))) is not None})
        if not xs or xs[-1] == 0:
            return None
        return format(xs[0], fmt) if len(xs) == 1 else f"{xs[0]:{fmt}}–{xs[-1]:{fmt}}"

    parts = []
    if (w := span("wind_mps", "g")) is not None:
        g = span("gust_mps", "g")
        parts.append(f"wind {w} m/s" + (f" + gusts {g} m/s" if g else ""))
    elif (g := span("gust_mps", "g")) is not None:
        parts.append(f"gusts {g} m/s")
    if (n := span("position_sigma_m", "g")) is not None:
        parts.append(f"navigation noise {n} m")
    if (loss := span("comms_loss", "g", 100.0)) is not None:
        parts.append(f"message loss {loss} %")
    return ", ".join(parts) or "no disturbance"


def robustness_figure(
    rows: Sequence[Mapping[str, Any]], size_px: tuple[int, int] = (1100, 420)
) -> Any:
    """Two panels per campaign: the success rate of each scenario × assigner with its 95 %
    Wilson interval (left), and the empirical CDF of each run's minimum clearance to known
    obstacles (m; right, 0 = touching an obstacle)."""
    groups = group_rows(rows)
    fig = new_figure(size_px)
    left, right = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    names, rates, errs = [], [], []
    for (sc, alg), rs in groups.items():
        st = group_stats(rs)
        p = st["success_rate"] or 0.0
        lo, hi = st["ci95"]
        names.append(f"{Path(sc).stem}\n{alg}")
        rates.append(p)
        errs.append((p - lo, hi - p))
    ys = list(range(len(names)))
    left.barh(ys, rates, color="#4c78a8", alpha=0.85)
    left.errorbar(
        rates,
        ys,
        xerr=[[e[0] for e in errs], [e[1] for e in errs]],
        fmt="none",
        color="k",
        capsize=4,
    )
    for y, p, rs in zip(ys, rates, groups.values(), strict=True):
        left.text(0.02, y, f"{p:.0%} of {len(rs)}", va="center", color="white", fontsize=8)
    left.set_yticks(ys, names, fontsize=7)
    left.invert_yaxis()
    left.set_xlim(0, 1)
    left.set_xlabel("success rate (all tasks, no intrusion, no separation breach), 95 % CI")
    left.grid(axis="x", alpha=0.3)
    for (sc, alg), rs in groups.items():
        xs = sorted(x for r in rs if (x := _float(r.get("min_clearance_m"))) is not None)
        if xs:
            right.step(
                xs,
                [(i + 1) / len(xs) for i in range(len(xs))],
                where="post",
                label=f"{Path(sc).stem} · {alg}",
            )
    right.axvline(0.0, color="#b00", lw=1)
    right.set_xlabel("minimum clearance to known obstacles per run (m)")
    right.set_ylabel("fraction of runs ≤ x")
    right.set_ylim(0, 1.02)
    right.grid(alpha=0.3)
    right.legend(fontsize=7, loc="lower right")
    fig.suptitle(disturbance_label(rows), fontsize=10)
    fig.tight_layout()
    return fig


def write_robustness_png(out_dir: str | os.PathLike[str], path: str | os.PathLike[str]) -> Path:
    """:func:`robustness_figure` of the campaign in ``out_dir``, saved as a PNG at ``path``."""
    fig = robustness_figure(read_rows(out_dir))
    target = Path(path)
    tmp = target.with_name(f".{target.name}.tmp")
    try:
        fig.savefig(tmp, format="png", dpi=100)
        os.replace(tmp, target)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise InputError(f"cannot write {path}: {exc.strerror or exc}") from None
    return target
