"""The MAVLink simulated vehicle in a steady wind (``sim-vehicle --wind SPEED@FROM``): the
air mass carries it, its guidance holds the ground track by crabbing, and its telemetry
reports the ground velocity. Driven by a hand-stepped clock, so nothing here waits on
wall time."""

from __future__ import annotations

import math

import pytest

pytest.importorskip("pymavlink")
pytest.importorskip("pymap3d")

from uavfleet.cli import run
from uavfleet.cli.link_commands import parse_wind
from uavfleet.errors import InputError
from uavfleet.link._mav import free_udp_port
from uavfleet.link.sim_vehicle import PLANE_MODE_GUIDED, SimVehicle, SimVehicleConfig


class Clock:
    def __init__(self) -> None:
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


def fly(wind: tuple[float, float], target: tuple[float, float], seconds: float) -> SimVehicle:
    """A vehicle heading east at 15 m/s, sent GUIDED to ``target`` (m), flown ``seconds``
    of simulated time at its 20 Hz physics rate; returns it (closed)."""
    clock = Clock()
    cfg = SimVehicleConfig(heading_deg=90.0, speed_mps=15.0, wind_mps=wind)
    v = SimVehicle(cfg, f"udpout:127.0.0.1:{free_udp_port()}", clock=clock)
    try:
        v.mode, v.target = PLANE_MODE_GUIDED, target
        for _ in range(int(seconds * 20)):
            clock.t += 0.05
            v.run_once()
    finally:
        v.close()
    return v


@pytest.mark.parametrize(
    ("text", "east", "north"),
    [("5@270", 5.0, 0.0), ("5@90", -5.0, 0.0), ("3@0", 0.0, -3.0), ("2.5@180", 0.0, 2.5)],
)
def test_wind_argument_is_speed_at_the_direction_it_blows_from(
    text: str, east: float, north: float
) -> None:
    assert parse_wind(text, 15.0) == pytest.approx((east, north), abs=1e-12)
    assert parse_wind(None, 15.0) == (0.0, 0.0)


@pytest.mark.parametrize("text", ["5", "5@", "@270", "a@b", "nan@270", "-1@270", "15@270", "5@400"])
def test_bad_wind_argument_is_an_input_error(text: str) -> None:
    with pytest.raises(InputError, match="--wind"):
        parse_wind(text, 15.0)


def test_cli_bad_wind_exits_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert run(["sim-vehicle", "--lat", "47.4", "--lon", "8.5", "--wind", "20@270"]) == 2
    err = capsys.readouterr().err
    assert "--wind" in err and "Traceback" not in err
    assert run(["sim-vehicle", "--help"]) == 0
    help_text = " ".join(capsys.readouterr().out.split())
    assert "SPEED in m/s @ the compass direction it blows FROM" in help_text
    assert "clockwise from north" in help_text


def test_a_tailwind_adds_to_the_ground_speed() -> None:
    calm = fly((0.0, 0.0), (5000.0, 0.0), 10.0)
    tail = fly((5.0, 0.0), (5000.0, 0.0), 10.0)  # 5@270: blowing east, behind it
    # the same physics steps in both (the flown time is that of the steps taken)
    assert calm.state.position[0] == pytest.approx(150.0, abs=1.0)
    assert tail.state.position[0] / calm.state.position[0] == pytest.approx(20.0 / 15.0)
    assert calm.state.position[1] == tail.state.position[1] == pytest.approx(0.0, abs=1e-9)
    assert tail.ground_velocity() == pytest.approx((20.0, 0.0), abs=1e-6)


@pytest.mark.parametrize("from_deg", [0.0, 180.0, 45.0, 315.0])
def test_a_crosswind_is_crabbed_into_and_the_track_held(from_deg: float) -> None:
    """5 m/s across a 15 m/s aircraft flying east: it drifts at first, then points its nose
    into the wind by asin(w_cross / v) and holds the line to its target."""
    to = math.radians(from_deg + 180.0)
    wind = (5.0 * math.sin(to), 5.0 * math.cos(to))
    v = fly(wind, (3000.0, 0.0), 60.0)
    x, y = v.state.position
    assert 500.0 < x < 3000.0
    assert abs(y) < 15.0  # the initial drift, corrected
    ve, vn = v.ground_velocity()
    assert abs(math.atan2(vn, ve)) < math.radians(3.0)  # the course is along the track
    crab = math.asin(wind[1] / 15.0)
    assert v.state.heading_rad == pytest.approx(-crab, abs=math.radians(3.0))
