"""Fixtures shared by several test modules (real peers, started and stopped here)."""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from typing import Any

import pytest


@pytest.fixture
def mavsdk_mission_raw() -> Any:
    """MAVSDK as a ground station, connected to our simulated vehicle (any System will do:
    the importer needs one to exist)."""
    mavsdk = pytest.importorskip("mavsdk")
    pytest.importorskip("pymavlink")
    from mavsdk.plugins.mission_raw import MissionRaw

    from uavfleet.link._mav import free_udp_port
    from uavfleet.link.sim_vehicle import SimVehicle, SimVehicleConfig

    port = free_udp_port()
    gcs = mavsdk.Mavsdk(
        mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION)
    )
    sim = None
    try:
        assert int(gcs.add_any_connection(f"udpin://127.0.0.1:{port}")) == 0
        sim = SimVehicle(SimVehicleConfig(), f"udpout:127.0.0.1:{port}").start()
        system = gcs.first_autopilot(10.0)
        assert system is not None, "MAVSDK did not discover the simulated vehicle"
        yield MissionRaw(system)
    finally:
        if sim is not None:
            sim.close()
        gcs.destroy()


BROWSER_GUARD_S = 600.0
"""How long a browser step may take before it counts as hung: a guard only, never a
speed limit (on a loaded 2-core machine chromium's renderer can be starved of the CPU for
minutes; every test waits on the page's own readiness)."""


@pytest.fixture()
def browser() -> Iterator[Any]:
    """Debian's headless chromium driven through its WebDriver (selenium), for pages as a
    person sees them; skips when chromium or chromedriver is not installed.

    Navigation returns once the document is parsed and its scripts have run (the *eager*
    page-load strategy), not at the load event: a page that streams (the live map's
    Server-Sent Events) or a starved renderer must not hold ``get`` up, and each test then
    waits for what it needs (a page's images: ``document.readyState == "complete"``).
    """
    chromium, driver = shutil.which("chromium"), shutil.which("chromedriver")
    if not (chromium and driver):
        pytest.skip("chromium and chromedriver absent: apt-get install chromium chromium-driver")
    webdriver = pytest.importorskip("selenium.webdriver")
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = chromium
    for flag in (
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-dev-shm-usage",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        "--window-size=1400,900",
        # a headless page is never a background tab: no timer throttling, no lowered
        # renderer priority while the machine is busy
        "--disable-renderer-backgrounding",
        "--disable-background-timer-throttling",
        "--disable-backgrounding-occluded-windows",
        "--disable-extensions",
        "--mute-audio",
    ):
        opts.add_argument(flag)
    opts.page_load_strategy = "eager"
    drv = webdriver.Chrome(service=Service(executable_path=driver), options=opts)
    drv.set_page_load_timeout(BROWSER_GUARD_S)
    drv.set_script_timeout(BROWSER_GUARD_S)
    try:
        yield drv
    finally:
        drv.quit()
