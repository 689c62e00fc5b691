"""Geographic scenario files: ``coordinates: geodetic`` pairs are [lat_deg, lon_deg]."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavfleet.errors import ScenarioError
from uavfleet.scenario import load_scenario, parse_scenario, scenario_to_dict, scenario_to_yaml
from uavfleet.world import Scenario

pytest.importorskip("pymap3d")

from uavfleet.io.geo import GeoOrigin

ROOT = Path(__file__).parent.parent
ORIGIN = GeoOrigin(47.397742, 8.545594, 488.0)


def _points(s: Scenario) -> list[tuple[str, tuple[float, float]]]:
    out = [(f"uav {u.id}", u.position) for u in s.uavs]
    out += [(f"task {t.id}", t.position) for t in s.tasks]
    for o in s.obstacles:
        out += [(f"obstacle {o.id}[{k}]", p) for k, p in enumerate(o.polygon)]
        for j, h in enumerate(o.holes):
            out += [(f"obstacle {o.id} hole {j}[{k}]", p) for k, p in enumerate(h)]
    for q in s.popups:
        out += [(f"popup {q.id}[{k}]", p) for k, p in enumerate(q.polygon)]
    return out


def test_shipped_geodetic_twin_matches_the_local_file_within_mm() -> None:
    local = load_scenario(ROOT / "scenarios" / "paper_flight_nofly.yaml")
    geo = load_scenario(ROOT / "scenarios" / "paper_flight_nofly_geo.yaml")
    assert local.origin is not None and geo.origin == local.origin
    a, b = _points(local), _points(geo)
    assert [n for n, _ in a] == [n for n, _ in b]
    worst = max(math.dist(p, q) for (_, p), (_, q) in zip(a, b, strict=True))
    assert worst < 0.005  # 1e-8 deg in the file is about 1 mm
    # everything that is not a position is the same mission
    assert geo.uavs[0].heading_rad == local.uavs[0].heading_rad
    assert (geo.sim, geo.avoidance, geo.margin_m, geo.area_m) == (
        local.sim,
        local.avoidance,
        local.margin_m,
        local.area_m,
    )


def geodetic_doc(local: dict[str, Any], origin: GeoOrigin) -> dict[str, Any]:
    """A local scenario mapping rewritten as a geodetic one (the oracle: GeoOrigin directly)."""

    def ll(p: list[float]) -> list[float]:
        lat, lon = origin.point_to_geodetic(p[0], p[1])
        return [lat, lon]

    d = dict(local)
    d["coordinates"] = "geodetic"
    d["origin"] = origin.to_dict()
    d["uavs"] = [{**u, "position": ll(u["position"])} for u in local["uavs"]]
    d["tasks"] = [{**t, "position": ll(t["position"])} for t in local.get("tasks", [])]
    d["obstacles"] = [
        {
            **o,
            "polygon": [ll(p) for p in o["polygon"]],
            "holes": [[ll(p) for p in h] for h in o.get("holes", [])],
        }
        for o in local.get("obstacles", [])
    ]
    d["popups"] = [{**q, "polygon": [ll(p) for p in q["polygon"]]} for q in local.get("popups", [])]
    return d


coord = st.floats(-3000, 3000, allow_nan=False)


@settings(max_examples=40, deadline=None)
@given(
    lat0=st.floats(-70, 70),
    lon0=st.floats(-179, 179),
    uav=st.tuples(coord, coord),
    task=st.tuples(coord, coord),
    box=st.tuples(coord, coord, st.floats(20, 500)),
)
def test_geodetic_points_convert_to_the_same_local_metres(
    lat0: float,
    lon0: float,
    uav: tuple[float, float],
    task: tuple[float, float],
    box: tuple[float, float, float],
) -> None:
    x, y, w = box
    square = [[x, y], [x + w, y], [x + w, y + w], [x, y + w]]
    if x - 1 <= uav[0] <= x + w + 1 and y - 1 <= uav[1] <= y + w + 1:
        uav = (x - 50.0, y - 50.0)
    if x - 1 <= task[0] <= x + w + 1 and y - 1 <= task[1] <= y + w + 1:
        task = (x + w + 50.0, y + w + 50.0)
    local = {
        "schema_version": 1,
        "name": "g",
        "margin_m": 0.0,
        "uavs": [{"id": "u1", "position": list(uav), "speed_mps": 10}],
        "tasks": [{"id": "t1", "position": list(task)}],
        "obstacles": [{"id": "box", "polygon": square}],
    }
    origin = GeoOrigin(lat0, lon0, 100.0)
    # lat/lon are taken at the origin's height while the tangent plane rises above the
    # ellipsoid (d^2 / 2R): the round trip is off by about d^3 / R^2 (2 mm at 4.3 km).
    s = parse_scenario(geodetic_doc(local, origin))

    def tol(p: Sequence[float]) -> float:
        return 1e-3 + math.hypot(*p) ** 3 / 6.371e6**2

    assert math.dist(s.uavs[0].position, uav) < tol(uav)
    assert math.dist(s.tasks[0].position, task) < tol(task)
    for p, q in zip(s.obstacles[0].polygon, square, strict=True):
        assert math.dist(p, q) < tol(q)


def test_geodetic_file_writes_back_as_local_and_round_trips() -> None:
    geo = load_scenario(ROOT / "scenarios" / "paper_flight_nofly_geo.yaml")
    d = scenario_to_dict(geo)
    assert "coordinates" not in d  # written in the core's frame, origin kept
    assert d["origin"] == ORIGIN.to_dict()
    assert parse_scenario(d) == geo


def test_local_file_round_trip_is_exact_and_unchanged() -> None:
    path = ROOT / "scenarios" / "paper_flight_nofly.yaml"
    s = load_scenario(path)
    assert s.uavs[0].position == (690.0, 110.0)
    assert parse_scenario(scenario_to_dict(s)) == s
    assert "coordinates" not in scenario_to_yaml(s)


def _problems(data: dict[str, Any]) -> list[str]:
    with pytest.raises(ScenarioError) as ei:
        parse_scenario(data)
    return [f"{p.path}: {p.message}" for p in ei.value.problems]


BASE: dict[str, Any] = {
    "schema_version": 1,
    "name": "g",
    "coordinates": "geodetic",
    "origin": {"lat_deg": 47.0, "lon_deg": 8.0},
    "uavs": [{"id": "u1", "position": [47.001, 8.001], "speed_mps": 10}],
    "tasks": [{"id": "t1", "position": [47.002, 8.002]}],
}


def test_geodetic_without_origin_names_the_switch() -> None:
    d = {k: v for k, v in BASE.items() if k != "origin"}
    (msg,) = _problems(d)
    assert msg.startswith("coordinates: geodetic coordinates need an origin")


def test_out_of_range_pairs_name_their_fields() -> None:
    d = dict(BASE)
    d["uavs"] = [{"id": "u1", "position": [95.0, 8.0], "speed_mps": 10}]
    d["obstacles"] = [{"id": "o", "polygon": [[47.0, 8.0], [47.0, 400.0], [47.01, 8.0]]}]
    msgs = _problems(d)
    assert "uavs[0].position: latitude 95 is outside [-90, 90] ([lat, lon])" in msgs
    assert "obstacles[0].polygon[1]: longitude 400 is outside [-180, 360] ([lat, lon])" in msgs


def test_structure_and_meaning_errors_keep_their_paths() -> None:
    d = dict(BASE)
    d["coordinates"] = "utm"
    msgs = _problems(d)
    assert any(m.startswith("coordinates: must be one of") for m in msgs)
    d = dict(BASE)
    d["tasks"] = [{"id": "t1", "position": [47.0]}]
    assert any(m.startswith("tasks[0].position:") for m in _problems(d))
    # a meaning error found after conversion: the task inside the obstacle
    d = dict(BASE)
    d["obstacles"] = [
        {"id": "o", "polygon": [[47.0015, 8.0015], [47.0015, 8.0025], [47.0025, 8.002]]}
    ]
    assert any(m.startswith("tasks[0].position:") and "'o'" in m for m in _problems(d))


def test_validate_cli_accepts_the_geodetic_file() -> None:
    from uavfleet.cli.app import run

    assert run(["validate", str(ROOT / "scenarios" / "paper_flight_nofly_geo.yaml")]) == 0
