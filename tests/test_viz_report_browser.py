"""The report as a person sees it: table headers never hide a row (checked on the laid-out
page in headless chromium), and --no-animation leaves an existing animation out."""

from __future__ import annotations

from pathlib import Path

import pytest

from uavfleet.cli import run
from uavfleet.sim.trace import write_run
from uavfleet.viz.synthetic import synthetic_trace

pytest.importorskip("matplotlib")


def test_no_animation_leaves_an_existing_gif_out(tmp_path: Path) -> None:
    from uavfleet.viz.animate import animate_mission

    write_run(synthetic_trace(), tmp_path)
    animate_mission(synthetic_trace(), tmp_path / "animation.gif", max_frames=2, size_px=(160, 120))
    assert run(["report", str(tmp_path), "--quiet", "--no-animation"]) == 0
    assert 'id="animation"' not in (tmp_path / "report.html").read_text()
    assert run(["report", str(tmp_path), "--quiet"]) == 0  # default: embedded when present
    assert 'id="animation"' in (tmp_path / "report.html").read_text()


def test_table_headers_do_not_cover_the_first_row(tmp_path: Path, browser) -> None:  # type: ignore[no-untyped-def]
    write_run(synthetic_trace(), tmp_path)
    assert run(["report", str(tmp_path), "--quiet"]) == 0
    drv = browser
    url = (tmp_path / "report.html").resolve().as_uri()
    drv.get(url)
    _wait_loaded(drv)  # the images' sizes set where the tables are
    rect = "return arguments[0].getBoundingClientRect()"
    checked = 0
    for sid in ("assignments", "events"):
        drv.find_element("css selector", f'#nav a[href="#{sid}"]').click()  # as a reader does
        section = drv.find_element("id", sid)
        nav = drv.execute_script(rect, drv.find_element("id", "nav"))
        title = drv.execute_script(rect, section.find_element("tag name", "h2"))
        assert nav["bottom"] <= title["top"] + 0.5, (sid, nav, title)
        for tbl in section.find_elements("css selector", "table"):
            if not tbl.find_elements("css selector", "thead"):
                continue
            head = drv.execute_script(rect, tbl.find_element("css selector", "thead"))
            first = drv.execute_script(rect, tbl.find_element("css selector", "tbody tr"))
            assert head["bottom"] <= first["top"] + 0.5, (sid, head, first)
            checked += 1
    assert checked >= 2


def _wait_loaded(drv) -> None:  # type: ignore[no-untyped-def]
    """Wait until the page and its images have loaded (the browser fixture's navigation
    returns once the document is parsed); the 10 min are a guard against a hang only."""
    from selenium.webdriver.support.ui import WebDriverWait

    WebDriverWait(drv, 600, poll_frequency=0.05).until(
        lambda d: d.execute_script("return document.readyState") == "complete", "page load"
    )
