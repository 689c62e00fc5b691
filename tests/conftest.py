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


@pytest.fixture()
def browser() -> Iterator[Any]:
    """Debian's headless chromium driven through its WebDriver (selenium), for pages as a
    person sees them; skips when chromium or chromedriver is not installed."""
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
    ):
        opts.add_argument(flag)
    drv = webdriver.Chrome(service=Service(executable_path=driver), options=opts)
    drv.set_page_load_timeout(120)
    try:
        yield drv
    finally:
        drv.quit()
