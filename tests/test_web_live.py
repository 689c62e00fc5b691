"""The live map: the feed's deltas against full snapshots, the real ASGI server over HTTP
and SSE, and the page in a real headless browser (Debian's chromium through its WebDriver):
it loads, a UAV's marker moves as telemetry arrives, a lost link shows."""

from __future__ import annotations

import json
import math
import urllib.request
from collections.abc import Iterator
from pathlib import Path

import pytest

from uavfleet import api
from uavfleet.sim import events as ev
from uavfleet.sim.trace import TraceEvent
from uavfleet.web.feed import LOG_LINES, LiveFeed
from uavfleet.web.replay import replay

pytest.importorskip("starlette")
pytest.importorskip("uvicorn")

ROOT = Path(__file__).resolve().parent.parent
SCEN = ROOT / "scenarios"


@pytest.fixture(scope="module")
def scenario():  # type: ignore[no-untyped-def]
    return api.load_scenario(SCEN / "paper_simulation.yaml")


# -- the feed -------------------------------------------------------------------------------


def _client_view(feed: LiveFeed, steps: list[tuple[float, dict, list]]) -> dict:  # type: ignore[type-arg]
    """Apply full + deltas as the page does; return the tracks and log it ends with."""
    msg, cursor = feed.full()
    tracks = {k: list(v) for k, v in msg["tracks"].items()}
    log = list(msg["log"])
    for t, states, events in steps:
        feed.update(t, states, events)
        delta, cursor = feed.delta(cursor)
        assert delta is not None
        if delta["kind"] == "full":
            tracks = {k: list(v) for k, v in delta["tracks"].items()}
            log = list(delta["log"])
        else:
            for k, v in delta["track_add"].items():
                tracks[k] += v
            log += delta["log_add"]
    return {"tracks": tracks, "log": log}


def test_deltas_add_up_to_the_full_snapshot(scenario) -> None:  # type: ignore[no-untyped-def]
    feed = LiveFeed(scenario)
    ids = [u.id for u in scenario.uavs]
    steps = []
    for k in range(1, 200):
        states = {
            u: (5.0 + k * 0.7 * (i + 1), 5.0 + k * 0.3, 0.3 * i, 2.0) for i, u in enumerate(ids)
        }
        events = [TraceEvent(k * 0.1, ev.TASK_ASSIGNED, {"uav": ids[k % 3], "task": f"t{k}"})]
        steps.append((k * 0.1, states, events))
    view = _client_view(feed, steps)
    full, _ = feed.full()
    assert view["tracks"] == full["tracks"]
    assert view["log"] == full["log"]
    assert all(len(v) > 10 for v in full["tracks"].values())


def test_no_news_is_no_message_and_a_far_behind_client_gets_a_full_snapshot(scenario) -> None:  # type: ignore[no-untyped-def]
    feed = LiveFeed(scenario)
    _, cursor = feed.full()
    assert feed.delta(cursor) == (None, cursor)
    events = [
        TraceEvent(i, ev.TASK_ASSIGNED, {"uav": "uav1", "task": "A"}) for i in range(LOG_LINES + 5)
    ]
    feed.update(1.0, {}, events)
    delta, _ = feed.delta(cursor)
    assert delta is not None and delta["kind"] == "full"  # its first log lines were dropped
    assert len(delta["log"]) == LOG_LINES


def test_links_and_tasks_follow_the_events(scenario) -> None:  # type: ignore[no-untyped-def]
    feed = LiveFeed(scenario)
    task = scenario.tasks[0].id
    feed.update(1.0, {}, [TraceEvent(1.0, ev.UAV_LOST, {"uav": "uav2", "task": None})])
    feed.update(2.0, {}, [TraceEvent(2.0, ev.TASK_COMPLETED, {"uav": "uav1", "task": task})])
    msg, _ = feed.full()
    assert msg["uavs"]["uav2"]["link"] == "lost"
    assert msg["tasks_done"] == {task: "uav1"}
    feed.update(3.0, {}, [TraceEvent(3.0, ev.UAV_REJOINED, {"uav": "uav2"})])
    feed.update(3.1, {}, [], links={"uav3": "lost"})  # a ground station's own link view
    msg, _ = feed.full()
    assert msg["uavs"]["uav2"]["link"] == "rejoined" and msg["uavs"]["uav3"]["link"] == "lost"


def test_replay_keeps_mission_time_and_merges_ticks_when_behind(scenario) -> None:  # type: ignore[no-untyped-def]
    trace = api.simulate(scenario, seed=1)
    fast = LiveFeed(scenario)
    assert replay(trace, fast, speed=math.inf) == len(trace.times)
    # a clock that runs 3 ticks per tick fed: the replay merges ticks, never stretches time
    now = [0.0]
    dt = float(trace.times[1] - trace.times[0])

    def clock() -> float:
        now[0] += dt * 1.5  # each look at the clock costs 1.5 ticks of mission time
        return now[0]

    slow = LiveFeed(scenario)
    n = replay(trace, slow, speed=1.0, clock=clock, sleep=lambda s: None)
    assert n < len(trace.times) / 2
    a, _ = fast.full()
    b, _ = slow.full()
    assert a["t_s"] == b["t_s"] == pytest.approx(float(trace.times[-1]))
    assert a["tasks_done"] == b["tasks_done"]  # no event lost by merging
    assert [x["type"] for x in a["log"]] == [x["type"] for x in b["log"]]


def test_geodetic_scenario_is_drawn_in_lon_lat() -> None:
    pytest.importorskip("pymap3d")
    s = api.load_scenario(SCEN / "paper_flight_nofly_geo.yaml")
    feed = LiveFeed(s)
    st = feed.static()
    assert st["frame"] == "lonlat"
    lon, lat = st["tasks"][0]["p"]
    assert 8.5 < lon < 8.6 and 47.3 < lat < 47.5
    local = LiveFeed(s, geodetic=False).static()
    assert local["frame"] == "local"


# -- the server -----------------------------------------------------------------------------


@pytest.fixture()
def served(scenario) -> Iterator[tuple[LiveFeed, str]]:  # type: ignore[no-untyped-def]
    from uavfleet.web.app import LiveServer

    feed = LiveFeed(scenario)
    server = LiveServer(feed, "127.0.0.1", 0).start()
    try:
        yield feed, server.url
    finally:
        server.stop()


def _get(url: str) -> bytes:
    with urllib.request.urlopen(url, timeout=30) as r:
        return bytes(r.read())


def test_http_routes_serve_the_page_state_and_events(served) -> None:  # type: ignore[no-untyped-def]
    feed, url = served
    assert _get(url + "healthz") == b"ok"
    page = _get(url).decode()
    assert "<svg" in page and "EventSource" in page
    assert "http://" not in page.replace("http://www.w3.org/2000/svg", "")  # nothing fetched
    state = json.loads(_get(url + "state"))
    assert state["kind"] == "full" and state["static"]["uav_ids"] == ["uav1", "uav2", "uav3"]
    with urllib.request.urlopen(url + "events", timeout=30) as r:
        assert r.headers["Content-Type"].startswith("text/event-stream")
        first = json.loads(r.readline().decode().removeprefix("data: "))
        assert first["kind"] == "full"
        r.readline()
        feed.update(0.5, {"uav1": (50.0, 60.0, 0.0, 3.0)})
        second = json.loads(r.readline().decode().removeprefix("data: "))
        assert second["kind"] == "delta" and second["uavs"]["uav1"]["p"] == [50.0, 60.0]


def test_bad_web_address_is_a_clear_error() -> None:
    from uavfleet.errors import InputError
    from uavfleet.web.app import parse_bind

    assert parse_bind("127.0.0.1:0") == ("127.0.0.1", 0)
    assert parse_bind("8081") == ("127.0.0.1", 8081)
    for bad in ("host:port", "127.0.0.1:70000"):
        with pytest.raises(InputError):
            parse_bind(bad)


# -- a real browser -------------------------------------------------------------------------


def _wait(drv, cond, what: str):  # type: ignore[no-untyped-def]
    from selenium.webdriver.support.ui import WebDriverWait

    # a guard against a hang only (10 min): the page is ready when the condition holds
    return WebDriverWait(drv, 600, poll_frequency=0.05).until(cond, message=what)


def test_browser_page_loads_marker_moves_and_lost_link_shows(served, browser, tmp_path) -> None:  # type: ignore[no-untyped-def]
    feed, url = served
    drv = browser
    drv.get(url)
    _wait(drv, lambda d: d.find_element("id", "conn").text == "live", "page connected")
    marker = drv.find_element("id", "uav-uav1")
    _wait(drv, lambda d: marker.get_attribute("data-x") is not None, "first position drawn")
    x0 = float(marker.get_attribute("data-x"))
    t0 = marker.get_attribute("transform")
    feed.update(1.0, {"uav1": (x0 + 40.0, 30.0, math.radians(45.0), 3.0)})
    _wait(
        drv,
        lambda d: float(marker.get_attribute("data-x")) == pytest.approx(x0 + 40.0),
        "marker moved",
    )
    assert marker.get_attribute("transform") != t0
    assert drv.find_element("id", "row-uav1").find_elements("tag name", "td")[4].text == "45°"
    feed.update(2.0, {}, [TraceEvent(2.0, ev.UAV_LOST, {"uav": "uav2", "task": None})])
    lost = drv.find_element("id", "uav-uav2")
    _wait(drv, lambda d: "link-lost" in lost.get_attribute("class"), "lost link drawn")
    assert drv.find_element("id", "row-uav2").find_elements("tag name", "td")[1].text == "lost"
    _wait(drv, lambda d: "UAVLost" in d.find_element("id", "log").text, "event logged")
    errors = [e for e in drv.get_log("browser") if e["level"] == "SEVERE"]
    assert errors == []
    drv.save_screenshot(str(tmp_path / "live.png"))


def _free_tcp_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_run_web_shows_the_mission_while_it_flies(tmp_path: Path) -> None:
    import signal
    import subprocess
    import sys
    import time

    port = _free_tcp_port()
    out = tmp_path / "run"
    cmd = [
        sys.executable,
        "-c",
        "from uavfleet.cli import main; main()",
        "run",
        str(SCEN / "paper_simulation.yaml"),
        "--out",
        str(out),
        "--quiet",
        "--web",
        f"127.0.0.1:{port}",
        "--speed",
        "20",
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        seen: list[float] = []
        deadline = time.monotonic() + 300  # a guard against a hang, not a speed limit
        while time.monotonic() < deadline and proc.poll() is None:
            try:
                state = json.loads(_get(f"http://127.0.0.1:{port}/state"))
            except OSError:
                time.sleep(0.1)
                continue
            seen.append(state["t_s"])
            if state["finished"]:
                break
            time.sleep(0.2)
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
        assert state["finished"] == "MissionCompleted"
        # the page followed the mission as it flew: many distinct mission times, in order
        assert len(set(seen)) >= 5 and seen == sorted(seen)
        # stays up after the mission; Ctrl-C ends it cleanly with the run directory written
        assert proc.stderr is not None
        line = ""
        while "mission over" not in line:
            line = proc.stderr.readline()
            assert line, "run ended without saying the mission was over"
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=120) == 0
        assert (out / "summary.json").is_file()
    finally:
        if proc.poll() is None:
            proc.kill()
