"""Local east-north ↔ geodetic conversions about an origin (pymap3d)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavfleet.errors import InputError, UAVFleetError
from uavfleet.io.geo import GeoOrigin

pytest.importorskip("pymap3d")

WGS84_A = 6378137.0
WGS84_F = 1 / 298.257223563
WGS84_E2 = WGS84_F * (2 - WGS84_F)


def small_offset_oracle(lat0_deg: float, dlat_deg: float, dlon_deg: float) -> tuple[float, float]:
    """East/north of a nearby point from the ellipsoid's radii of curvature (first order)."""
    phi = math.radians(lat0_deg)
    w = math.sqrt(1 - WGS84_E2 * math.sin(phi) ** 2)
    meridian = WGS84_A * (1 - WGS84_E2) / w**3
    prime_vertical = WGS84_A / w
    return (
        prime_vertical * math.cos(phi) * math.radians(dlon_deg),
        meridian * math.radians(dlat_deg),
    )


@pytest.mark.parametrize("lat0", [0.0, 47.3968, -33.9, 70.0])
def test_known_values_match_the_radii_of_curvature(lat0: float) -> None:
    origin = GeoOrigin(lat0, 8.5, 400.0)
    east, north = origin.point_to_local(lat0 + 0.001, 8.5 + 0.001)
    want_e, want_n = small_offset_oracle(lat0, 0.001, 0.001)
    # second-order terms over ~100 m are below a few mm
    assert east == pytest.approx(want_e, abs=0.01)
    assert north == pytest.approx(want_n, abs=0.01)


def test_one_thousandth_degree_of_latitude_at_the_equator() -> None:
    # 0.001 deg along the meridian at the equator: a(1-e²)·π/180e3 = 110.574 m
    east, north = GeoOrigin(0.0, 0.0).point_to_local(0.001, 0.0)
    assert north == pytest.approx(110.574, abs=0.001)
    assert east == pytest.approx(0.0, abs=1e-9)


def test_origin_maps_to_zero_and_vectorised_shapes_are_kept() -> None:
    origin = GeoOrigin(47.0, 8.0, 500.0)
    e, n, u = origin.to_local(np.array([[47.0, 47.01]]), np.array([[8.0, 8.01]]))
    assert e.shape == (1, 2) and n.shape == (1, 2) and u.shape == (1, 2)
    assert e[0, 0] == pytest.approx(0.0, abs=1e-9) and n[0, 0] == pytest.approx(0.0, abs=1e-9)
    assert e[0, 1] > 700 and n[0, 1] > 1100


@settings(max_examples=100, deadline=None)
@given(
    lat0=st.floats(-80, 80),
    lon0=st.floats(-179.9, 179.9),
    east=st.floats(-20_000, 20_000),
    north=st.floats(-20_000, 20_000),
)
def test_round_trip_local_geodetic_local(
    lat0: float, lon0: float, east: float, north: float
) -> None:
    origin = GeoOrigin(lat0, lon0, 100.0)
    lat, lon, alt = origin.to_geodetic(east, north)
    assert -90 <= float(lat) <= 90 and -180 <= float(lon) < 180
    e2, n2, u2 = origin.to_local(lat, lon, alt)
    assert float(e2) == pytest.approx(east, abs=1e-6)
    assert float(n2) == pytest.approx(north, abs=1e-6)
    assert float(u2) == pytest.approx(0.0, abs=1e-6)


@settings(max_examples=50, deadline=None)
@given(east=st.lists(st.floats(-5000, 5000), min_size=1, max_size=20))
def test_vectorised_equals_pointwise(east: list[float]) -> None:
    origin = GeoOrigin(-12.5, 130.8)
    north = [x * 0.5 - 100 for x in east]
    lat, lon, _ = origin.to_geodetic(east, north)
    for i, (x, y) in enumerate(zip(east, north, strict=True)):
        la, lo = origin.point_to_geodetic(x, y)
        assert la == lat[i] and lo == lon[i]


@pytest.mark.parametrize(
    ("args", "field"),
    [((91.0, 0.0), "lat_deg"), ((0.0, math.nan), "lon_deg"), ((0.0, 0.0, math.inf), "alt_m")],
)
def test_bad_origin_names_the_field(args: tuple[float, ...], field: str) -> None:
    with pytest.raises(InputError, match=f"origin.{field}"):
        GeoOrigin(*args)


def test_parse_origin() -> None:
    assert GeoOrigin.parse("47.1, 8.2") == GeoOrigin(47.1, 8.2, 0.0)
    assert GeoOrigin.parse("47.1,8.2,430") == GeoOrigin(47.1, 8.2, 430.0)
    for bad in ("47.1", "a,b", "1,2,3,4"):
        with pytest.raises(UAVFleetError, match="origin"):
            GeoOrigin.parse(bad)


def test_one_origin_type_the_geodetic_view_is_a_scenario_origin():
    from uavfleet.world import Origin

    o = Origin(47.4, 8.5, 410.0)
    g = GeoOrigin.of(o)
    assert isinstance(g, Origin) and (g.lat_deg, g.lon_deg, g.alt_m) == (47.4, 8.5, 410.0)
    assert GeoOrigin.of(g) is g
    with pytest.raises(InputError, match=r"origin\.lat_deg"):
        GeoOrigin.of(Origin(91.0, 0.0))  # the scenario's origin gets the geodetic checks
