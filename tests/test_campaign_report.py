"""The campaign report: success rates against scipy's Wilson interval, the success rule on
each of its conditions, worst runs first, and the page in a real headless browser."""

from __future__ import annotations

import csv
import os
import shutil
import subprocess
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavfleet.campaign import CSV_HEADER
from uavfleet.cli import run
from uavfleet.viz.campaign_report import (
    _worst_key,
    group_stats,
    read_rows,
    render_campaign_report,
    run_succeeded,
    wilson_interval,
    write_campaign_report,
)

pytest.importorskip("matplotlib")


def _row(i: int, **kw: Any) -> dict[str, Any]:
    r = {k: "" for k in CSV_HEADER}
    r.update(
        id=f"run{i}",
        scenario="paper",
        seed=i,
        algorithm="negotiation",
        status="ok",
        tasks_completed=3,
        tasks_total=3,
        makespan_s=60.0 + i,
        min_separation_m=5.0,
        separation_m=2.0,
        min_clearance_m=2.5,
        intrusions=0,
        margin_breaches=0,
        success="",
        error="",
    )
    r.update(kw)
    return r


@settings(deadline=None)
@given(st.integers(1, 400).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n))))
def test_wilson_interval_equals_scipy(kn: tuple[int, int]) -> None:
    from scipy.stats import binomtest

    k, n = kn
    want = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    lo, hi = wilson_interval(k, n)
    assert lo == pytest.approx(want.low, abs=1e-9)
    assert hi == pytest.approx(want.high, abs=1e-9)


@pytest.mark.parametrize(
    ("change", "ok"),
    [
        ({}, True),
        ({"tasks_completed": 2}, False),
        ({"intrusions": 1}, False),
        ({"min_separation_m": 1.9}, False),
        ({"min_separation_m": 2.0}, True),
        ({"status": "failed", "tasks_completed": ""}, False),
        ({"margin_breaches": 4}, True),  # reported, but not part of the success rule
        ({"success": "False"}, False),  # the CSV's own verdict wins
    ],
)
def test_success_rule(change: dict[str, Any], ok: bool) -> None:
    assert run_succeeded(_row(1, **change)) is ok


def test_group_stats_and_worst_runs_first() -> None:
    rows = [_row(i) for i in range(8)]
    rows[3] = _row(3, min_clearance_m=0.4)
    rows[5] = _row(5, status="failed", error="boom", tasks_completed="")
    rows[6] = _row(6, intrusions=1, min_clearance_m=-0.5)
    g = group_stats(rows)
    assert (g["runs"], g["failed"], g["succeeded"]) == (8, 1, 6)
    assert g["success_rate"] == 6 / 8
    assert g["min_clearance_m"] == -0.5 and g["intrusions"] == 1
    order = [r["id"] for r in sorted(rows, key=_worst_key)]
    assert order[:3] == ["run5", "run6", "run3"]


def _write_campaign(out: Path, rows: list[dict[str, Any]]) -> None:
    out.mkdir(parents=True, exist_ok=True)
    with (out / "campaign.csv").open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(CSV_HEADER)
        for r in rows:
            w.writerow([r[k] for k in CSV_HEADER])


def test_cli_writes_the_report_and_refuses_a_non_campaign_dir(tmp_path: Path) -> None:
    rows = [_row(i) for i in range(5)] + [_row(9, algorithm="sequence", makespan_s=40.0)]
    _write_campaign(tmp_path / "c", rows)
    for i in (0, 1, 2, 9):  # run3 and run4 left no directory
        (tmp_path / "c" / f"run{i}").mkdir()
    (tmp_path / "c" / "run9" / "report.html").write_text("<html></html>")
    assert run(["campaign-report", str(tmp_path / "c")]) == 0
    page = (tmp_path / "c" / "report.html").read_text()
    for key in ("groups", "distributions", "worst", "cdf-makespan_s", "cdf-min_clearance_m"):
        assert f"id='{key}'" in page
    assert "href='run9/report.html'" in page and "href='run0/'" in page
    assert "href='run3/'" not in page and "run3 <small>(no run directory)</small>" in page
    run0 = os.path.join(str(tmp_path / "c"), "run0")
    for cmd in ("report", "animate", "watch"):
        assert f"<code>uavfleet {cmd} {run0}</code>" in page
    assert "http://" not in page and "https://" not in page
    assert len(read_rows(tmp_path / "c")) == 6
    assert run(["campaign-report", str(tmp_path / "nothing")]) == 2


@pytest.mark.skipif(shutil.which("chromium") is None, reason="chromium absent")
def test_report_renders_in_headless_chromium(tmp_path: Path) -> None:
    rows = [_row(i, min_clearance_m=2.0 + 0.1 * i) for i in range(30)]
    rows += [_row(40 + i, algorithm="sequence", makespan_s=45.0 + i) for i in range(30)]
    _write_campaign(tmp_path / "c", rows)
    path = write_campaign_report(tmp_path / "c")
    res = subprocess.run(
        [
            "chromium",
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--no-first-run",
            f"--user-data-dir={tmp_path / 'profile'}",
            "--virtual-time-budget=5000",
            "--dump-dom",
            path.resolve().as_uri(),
        ],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    dom = res.stdout
    assert dom.count("<img") == 3
    assert "100.0%" in dom  # both groups succeeded every run
    assert "paper" in dom and "sequence" in dom


def test_disturbance_label_reads_the_columns() -> None:
    from uavfleet.viz.campaign_report import disturbance_label

    calm = [_row(i, wind_mps=0, gust_mps=0, position_sigma_m=0, comms_loss=0) for i in range(2)]
    assert disturbance_label(calm) == "no disturbance"
    assert disturbance_label([_row(0)]) == "no disturbance"  # a file written before the columns
    rough = [
        _row(0, wind_mps=5, gust_mps=1.5, position_sigma_m=1, comms_loss=0.1),
        _row(1, wind_mps=5, gust_mps=1.5, position_sigma_m=1, comms_loss=0.2),
    ]
    assert disturbance_label(rough) == (
        "wind 5 m/s + gusts 1.5 m/s, navigation noise 1 m, message loss 10–20 %"
    )


def test_robustness_picture_has_a_bar_per_group_with_its_interval(tmp_path: Path) -> None:
    from PIL import Image

    from uavfleet.viz.campaign_report import robustness_figure

    rows = [_row(i, success=str(i % 4 != 0)) for i in range(20)]
    rows += [_row(100 + i, algorithm="hungarian", min_clearance_m=1.0 + i / 10) for i in range(5)]
    page = render_campaign_report([{**r, "comms_loss": 0.1} for r in rows])
    assert "<span id='disturbances'>message loss 10 %</span>" in page
    fig = robustness_figure(rows)
    bars = fig.axes[0].patches
    assert [round(b.get_width(), 6) for b in bars] == [1.0, 0.75]  # hungarian, negotiation
    lines = fig.axes[1].get_lines()
    assert len([ln for ln in lines if len(ln.get_xdata()) > 2]) == 2  # one CDF per group
    out = tmp_path / "c"
    _write_campaign(out, rows)
    png = tmp_path / "robust.png"
    assert run(["campaign-report", str(out), "--png", str(png)]) == 0
    with Image.open(png) as im:
        assert im.size == (1100, 420)
    assert run(["campaign-report", str(out), "--png", str(tmp_path / "no" / "x.png")]) == 2


def test_wilson_interval_contains_the_observed_rate_at_every_count() -> None:
    """At 0 % and 100 % the bounds are the rate itself (rounding put the upper bound
    below 1 at 25 of 25, and the robustness picture's error bar then went negative)."""
    from uavfleet.viz.campaign_report import wilson_interval

    for n in range(1, 301):
        for s in range(n + 1):
            lo, hi = wilson_interval(s, n)
            assert 0.0 <= lo <= s / n <= hi <= 1.0, (s, n, lo, hi)


def test_robustness_picture_of_a_campaign_where_every_run_succeeded() -> None:
    from uavfleet.viz.campaign_report import robustness_figure

    rows = [
        {"scenario": "a", "algorithm": alg, "success": True, "min_clearance_m": 2.0 + k / 10}
        for alg in ("negotiation", "hungarian")
        for k in range(25)
    ]
    robustness_figure(rows)


# -- in a real browser, on a real campaign's output ---------------------------------------


def test_report_in_a_browser_links_the_worst_runs_to_their_run_directories(
    browser: Any, tmp_path: Path
) -> None:
    """A small real campaign's directory (runs flown here, one that failed before writing
    anything, one run with its own report.html): in chromium (selenium), the success
    table shows each group's rate and Wilson interval, the three CDFs are decoded images,
    and every worst-run link opens that run's directory (or its report); the failed run is
    named, not linked."""
    from selenium.webdriver.common.by import By

    from uavfleet.campaign import RunSpec, execute_run

    out = tmp_path / "c"
    gen = {"uavs": 2, "tasks": 2, "obstacles": 1, "popups": 0, "seed": 2}
    runs = [
        RunSpec(f"gen-s{k}", k, generate=gen, overrides={"sim.t_max_s": 60}, label="gen")
        for k in range(4)
    ]
    runs.append(RunSpec("gone-s0", 0, scenario=str(tmp_path / "gone.yaml"), label="gone"))
    rows = [execute_run(r, str(out)) for r in runs]
    assert [r["status"] for r in rows] == ["ok"] * 4 + ["failed"]
    _write_campaign(out, rows)
    assert run(["report", str(out / "gen-s1"), "--no-animation", "--quiet"]) == 0
    path = write_campaign_report(out)

    browser.get(path.resolve().as_uri())
    _wait_loaded(browser)
    table = browser.find_element(By.ID, "groups")
    cells = [
        [td.text for td in tr.find_elements(By.TAG_NAME, "td")]
        for tr in table.find_elements(By.CSS_SELECTOR, "tbody tr")
    ]
    expect = {}
    for label in ("gen", "gone"):
        rs = [r for r in rows if r["scenario"] == label]
        k = sum(run_succeeded(r) for r in rs)
        lo, hi = wilson_interval(k, len(rs))
        expect[label] = (str(len(rs)), f"{k / len(rs):.1%}", f"{lo:.1%} – {hi:.1%}")
    assert {c[0]: (c[2], c[4], c[5]) for c in cells} == expect
    for key in ("makespan_s", "min_separation_m", "min_clearance_m"):
        img = browser.find_element(By.ID, f"cdf-{key}")
        assert browser.execute_script(
            "return arguments[0].complete && arguments[0].naturalWidth > 100", img
        ), key
    worst = browser.find_element(By.ID, "worst")
    links = {a.text: a.get_attribute("href") for a in worst.find_elements(By.CSS_SELECTOR, "td a")}
    assert set(links) == {f"gen-s{k}" for k in range(4)}  # all 4 are among the worst 5
    assert "gone-s0 (no run directory)" in worst.text
    assert links["gen-s1"].endswith("/gen-s1/report.html")
    for rid, href in links.items():
        browser.get(href)
        _wait_loaded(browser)
        if rid == "gen-s1":  # the run's own report: its mission map is a decoded image
            assert browser.current_url.endswith("/gen-s1/report.html")
            imgs = browser.find_elements(By.TAG_NAME, "img")
            assert imgs and browser.execute_script(
                "return arguments[0].naturalWidth > 100", imgs[0]
            )
        else:  # chromium's listing of the run directory
            assert "trajectory.csv" in browser.page_source and "summary.json" in (
                browser.page_source
            ), rid


def _wait_loaded(drv: Any) -> None:
    """Wait until the page and its images have loaded (the browser fixture's navigation
    returns once the document is parsed); the 10 min are a guard against a hang only."""
    from selenium.webdriver.support.ui import WebDriverWait

    WebDriverWait(drv, 600, poll_frequency=0.05).until(
        lambda d: d.execute_script("return document.readyState") == "complete", "page load"
    )
