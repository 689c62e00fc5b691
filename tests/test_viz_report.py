"""The HTML report: every section present, images embedded and decodable, and a real
headless browser (Debian's chromium) loading it without errors."""

from __future__ import annotations

import base64
import io
import re
import subprocess
from dataclasses import replace
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from uavfleet.errors import InputError
from uavfleet.sim.trace import write_run
from uavfleet.viz.report import SECTIONS, render_report, report_sections, write_report
from uavfleet.viz.synthetic import synthetic_trace

CHROMIUM = Path("/usr/bin/chromium")


class Page(HTMLParser):
    """Collects section ids, image sources, links and table cells of a page."""

    def __init__(self) -> None:
        super().__init__()
        self.sections: list[str] = []
        self.images: list[dict[str, str | None]] = []
        self.urls: list[str] = []
        self.details: list[str] = []
        self.cells: list[str] = []
        self._cell = False

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "section":
            self.sections.append(a.get("id") or "")
        if tag == "img":
            self.images.append(a)
        for key in ("src", "href"):
            if a.get(key):
                self.urls.append(a[key])
        if tag == "details":
            self.details.append(a.get("id") or "")
        if tag in ("td", "th"):
            self._cell = True
            self.cells.append("")

    def handle_endtag(self, tag):
        if tag in ("td", "th"):
            self._cell = False

    def handle_data(self, data):
        if self._cell:
            self.cells[-1] += data


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("run")
    write_run(synthetic_trace(), d)
    return d


@pytest.fixture(scope="module")
def report(run_dir):
    return write_report(run_dir)


def parse(path_or_text) -> Page:
    text = (
        path_or_text.read_text(encoding="utf-8") if isinstance(path_or_text, Path) else path_or_text
    )
    p = Page()
    p.feed(text)
    return p


def test_every_section_and_embedded_images(report, run_dir):
    assert report == run_dir / "report.html"
    page = parse(report)
    assert page.sections == list(SECTIONS)
    assert report_sections(report.read_text(encoding="utf-8")) == list(SECTIONS)
    assert len(page.images) == 3
    sizes = []
    for img in page.images:
        src = img["src"] or ""
        assert src.startswith("data:image/png;base64,")
        raw = base64.b64decode(src.split(",", 1)[1])
        with Image.open(io.BytesIO(raw)) as im:
            sizes.append(im.size)
            px = np.asarray(im.convert("RGB")).astype(int)
        assert (px.min(axis=-1) < 235).mean() > 0.01  # not blank
        assert img["alt"]
    assert sizes[0] == (1200, 900) and sizes[2] == (1200, 800)
    # self-contained: only data URIs and in-page anchors
    assert all(u.startswith(("data:", "#")) for u in page.urls), page.urls


def test_summary_table_and_assignment_table_content(report):
    page = parse(report)
    cells = page.cells
    i = cells.index("tasks_completed")
    assert cells[i + 1] == "7"
    assert "assignment_ms.max" in cells and "distance_m.uav2" in cells
    assert cells[cells.index("name") + 1] == "synthetic"
    text = report.read_text(encoding="utf-8")
    assert '<table id="assignment-table"' in text
    assert text.count('class="lost"') == 4
    assert "Step 9" in cells
    assert "ObstacleAppeared" in cells and "UAVLost" in cells


def test_long_event_log_is_collapsed(tmp_path):
    tr = synthetic_trace()
    short = parse(render_report(tr))
    assert short.details == []
    long = replace(tr, events=tr.events * 4)  # 148 events
    page = parse(render_report(long))
    assert page.details == ["event-log-details"]


def test_gif_in_run_dir_is_embedded(tmp_path):
    write_run(synthetic_trace(), tmp_path)
    from uavfleet.viz.animate import animate_mission

    animate_mission(synthetic_trace(), tmp_path / "animation.gif", max_frames=2, size_px=(320, 240))
    page = parse(write_report(tmp_path))
    assert "animation" in page.sections
    assert any((i["src"] or "").startswith("data:image/gif;base64,") for i in page.images)


def test_progress_and_bad_dir(tmp_path, run_dir):
    seen = []
    write_report(run_dir, out=tmp_path / "r.html", progress=lambda lbl, i, n: seen.append((i, n)))
    assert seen == [(i, 6) for i in range(1, 7)]
    assert (tmp_path / "r.html").is_file()
    with pytest.raises(InputError, match="no such run directory"):
        write_report(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="not a run directory"):
        write_report(tmp_path / "empty")


def test_report_without_scenario_or_summary(tmp_path):
    tr = replace(synthetic_trace(), scenario=None, summary={})
    page = parse(render_report(tr))
    assert page.sections == list(SECTIONS)
    assert "not recorded in this run" in page.cells


def _chromium(args: list[str], profile: Path) -> subprocess.CompletedProcess[str]:
    cmd = [
        str(CHROMIUM),
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        f"--user-data-dir={profile}",
        "--enable-logging=stderr",
        "--v=0",
        "--virtual-time-budget=5000",
        *args,
    ]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)


@pytest.mark.skipif(
    not CHROMIUM.exists(),
    reason="/usr/bin/chromium absent: install Debian's chromium (apt-get install -y chromium)",
)
def test_headless_chromium_loads_the_report(report, tmp_path):
    url = report.resolve().as_uri()
    res = _chromium(["--dump-dom", url], tmp_path / "profile1")
    assert res.returncode == 0, res.stderr[-2000:]
    console = [ln for ln in res.stderr.splitlines() if ":CONSOLE" in ln or "Uncaught" in ln]
    assert console == [], console
    dom = parse(res.stdout)
    assert dom.sections == list(SECTIONS)
    m = re.search(r'data-images-decoded="(\d+)"', res.stdout)
    t = re.search(r'data-images-total="(\d+)"', res.stdout)
    assert m and t, "the page's load script did not run"
    assert int(m.group(1)) == int(t.group(1)) == 3  # the browser decoded every image

    shot = tmp_path / "shot.png"
    res = _chromium(
        ["--hide-scrollbars", "--window-size=1280,2400", f"--screenshot={shot}", url],
        tmp_path / "profile2",
    )
    assert res.returncode == 0, res.stderr[-2000:]
    with Image.open(shot) as im:
        assert im.size == (1280, 2400)
        px = np.asarray(im.convert("RGB")).astype(int)
    # header bar dark, the page has drawn content (maps, tables), not a blank screen
    assert px[10, 10].max() < 80
    assert (px.min(axis=-1) < 200).mean() > 0.03
    assert len(np.unique(px.reshape(-1, 3)[::50], axis=0)) > 50
