"""Zones and geography: swapped or far coordinates refused, altitude limits kept, zones merged
into a complete scenario in its own convention, and runs exported to GeoJSON/KML in lat/lon
(checked against the run's local track and re-read by a real KML parser)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from shapely.geometry import Polygon

from uavfleet import api
from uavfleet.cli import run
from uavfleet.errors import ScenarioError
from uavfleet.io.geo import GeoOrigin
from uavfleet.io.zones import (
    check_near_origin,
    merge_into_scenario,
    parse_geojson,
    parse_kml,
    zones_to_obstacles,
)

pytest.importorskip("fastkml")
pytest.importorskip("pymap3d")

ROOT = Path(__file__).resolve().parent.parent
SCEN = ROOT / "scenarios"
ZURICH = GeoOrigin(47.397742, 8.545594, 488.0)


def _feature(ring: list[list[float]], **props: object) -> dict[str, object]:
    return {
        "type": "Feature",
        "properties": props,
        "geometry": {"type": "Polygon", "coordinates": [ring]},
    }


def _square_lonlat(lon0: float, lat0: float, d: float = 0.0005) -> list[list[float]]:
    return [[lon0, lat0], [lon0 + d, lat0], [lon0 + d, lat0 + d], [lon0, lat0 + d], [lon0, lat0]]


def _collection(*features: dict[str, object]) -> str:
    return json.dumps({"type": "FeatureCollection", "features": list(features)})


# -- far and swapped coordinates ------------------------------------------------------------


def test_swapped_coordinates_are_refused_with_a_hint() -> None:
    # Zurich written [lat, lon] instead of [lon, lat]: valid ranges, but in the Horn of Africa
    ring = [[lat, lon] for lon, lat in _square_lonlat(8.5456, 47.3980)]
    zones = parse_geojson(_collection(_feature(ring, name="nfz")))
    with pytest.raises(ScenarioError) as exc:
        check_near_origin(zones, ZURICH)
    msg = str(exc.value)
    assert "nfz" in msg and "km from the origin" in msg and "swapped" in msg
    assert exc.value.problems[0].path == "features[0].geometry"


def test_far_zone_without_a_swap_says_wrong_origin() -> None:
    zones = parse_geojson(_collection(_feature(_square_lonlat(-122.4, 37.7), name="sf")))
    with pytest.raises(ScenarioError) as exc:
        check_near_origin(zones, ZURICH)
    assert "wrong origin" in str(exc.value) and "swapped" not in str(exc.value)


def test_distance_limit_is_a_boundary_not_a_guess() -> None:
    # a zone about 111 km north of the origin: refused at 100 km, accepted at 120 km
    zones = parse_geojson(_collection(_feature(_square_lonlat(8.5456, 48.3977), name="n")))
    with pytest.raises(ScenarioError):
        check_near_origin(zones, ZURICH, max_km=100.0)
    check_near_origin(zones, ZURICH, max_km=120.0)


def test_cli_refuses_swapped_zones_exit_2_nothing_written(tmp_path: Path) -> None:
    ring = [[lat, lon] for lon, lat in _square_lonlat(8.5456, 47.3980)]
    src = tmp_path / "z.geojson"
    src.write_text(_collection(_feature(ring, name="nfz")))
    out = tmp_path / "out.yaml"
    assert run(["import-zones", str(src), "--origin", "47.397742,8.545594", "--out", str(out)]) == 2
    assert not out.exists()


def test_zones_spread_over_a_continent_are_refused_even_without_origin(tmp_path: Path) -> None:
    src = tmp_path / "z.geojson"
    src.write_text(
        _collection(
            _feature(_square_lonlat(8.5, 47.4), name="zurich"),
            _feature(_square_lonlat(-3.7, 40.4), name="madrid"),
        )
    )
    assert run(["import-zones", str(src)]) == 2


# -- altitude limits ------------------------------------------------------------------------


def test_geojson_altitude_properties_become_floor_and_ceiling() -> None:
    zones = parse_geojson(
        _collection(
            _feature(_square_lonlat(8.545, 47.398), name="a", floor_m=30, ceiling_m=120),
            _feature(_square_lonlat(8.547, 47.398), name="b", upper=400),
            _feature(_square_lonlat(8.549, 47.398), name="c"),
        )
    )
    obs = {o.id: o for o in zones_to_obstacles(zones, ZURICH)}
    assert (obs["a"].floor_m, obs["a"].ceiling_m) == (30.0, 120.0)
    assert (obs["b"].floor_m, obs["b"].ceiling_m) == (None, 400.0)
    assert (obs["c"].floor_m, obs["c"].ceiling_m) == (None, None)


@pytest.mark.parametrize(
    ("props", "field"),
    [
        ({"floor_m": 100, "ceiling_m": 50}, "features[0].properties"),
        ({"ceiling_m": "FL100"}, "features[0].properties.ceiling_m"),
        ({"floor_m": True}, "features[0].properties.floor_m"),
        ({"ceiling_m": 1e308}, "features[0].properties.ceiling_m"),
    ],
)
def test_bad_altitude_limits_name_the_field(props: dict[str, object], field: str) -> None:
    with pytest.raises(ScenarioError) as exc:
        parse_geojson(_collection(_feature(_square_lonlat(8.545, 47.398), name="a", **props)))
    assert exc.value.problems[0].path == field


def _kml(extended: str, mode: str, alt: float) -> str:
    pts = " ".join(f"{lon},{lat},{alt}" for lon, lat in _square_lonlat(8.545, 47.398))
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<kml xmlns="http://www.opengis.net/kml/2.2"><Document><Placemark><name>tall</name>{extended}
<Polygon><extrude>1</extrude>{mode}<outerBoundaryIs><LinearRing><coordinates>{pts}
</coordinates></LinearRing></outerBoundaryIs></Polygon></Placemark></Document></kml>"""


def test_kml_altitudes_drawn_relative_to_ground_are_the_ceiling() -> None:
    rel = "<altitudeMode>relativeToGround</altitudeMode>"
    (z,) = parse_kml(_kml("", rel, 120.0))
    assert (z.floor_m, z.ceiling_m) == (None, 120.0)
    (z,) = parse_kml(_kml("", "", 120.0))  # clampToGround (KML's default) ignores altitudes
    assert (z.floor_m, z.ceiling_m) == (None, None)
    ext = '<ExtendedData><Data name="floor_m"><value>30</value></Data></ExtendedData>'
    (z,) = parse_kml(_kml(ext, rel, 150.0))
    assert (z.floor_m, z.ceiling_m) == (30.0, 150.0)


def test_altitude_limits_survive_the_scenario_file_round_trip(tmp_path: Path) -> None:
    base = api.load_scenario(SCEN / "paper_flight_nofly.yaml")
    zones = parse_geojson(
        _collection(_feature(_square_lonlat(8.5420, 47.4040, 0.0003), name="tower", ceiling_m=90))
    )
    text, _ = merge_into_scenario(zones, SCEN / "paper_flight_nofly.yaml")
    out = tmp_path / "s.yaml"
    out.write_text(text)
    s = api.load_scenario(out)
    tower = next(o for o in s.obstacles if o.id == "tower")
    assert (tower.floor_m, tower.ceiling_m) == (None, 90.0)
    assert len(s.obstacles) == len(base.obstacles) + 1


# -- a complete scenario, in the scenario's own convention ------------------------------------


@pytest.mark.parametrize("name", ["paper_flight_nofly.yaml", "paper_flight_nofly_geo.yaml"])
def test_merged_scenario_runs_and_keeps_its_convention(name: str, tmp_path: Path) -> None:
    src = tmp_path / "z.geojson"
    ring = _square_lonlat(8.5420, 47.4040, 0.0003)
    src.write_text(_collection(_feature(ring, name="tower")))
    out = tmp_path / "merged.yaml"
    assert run(["import-zones", str(src), "--scenario", str(SCEN / name), "--out", str(out)]) == 0
    raw = yaml.safe_load(out.read_text())
    tower = next(o for o in raw["obstacles"] if o["id"] == "tower")
    merged = api.load_scenario(out)
    base = api.load_scenario(SCEN / name)
    assert [u.position for u in merged.uavs] == [u.position for u in base.uavs]
    if raw.get("coordinates") == "geodetic":
        # [lat, lon] pairs, as the rest of that file
        assert tower["polygon"][0] == pytest.approx([47.4040, 8.5420], abs=1e-7)
    else:
        assert abs(tower["polygon"][0][0]) < 1000  # metres about the scenario's origin
    # both conventions describe the same place (within a centimetre)
    local = next(o for o in merged.obstacles if o.id == "tower").shape()
    expect = Polygon(zones_to_obstacles(parse_geojson(src.read_text()), ZURICH)[0].polygon)
    assert local.symmetric_difference(expect).area < 0.05 * 2


def test_merge_refuses_a_zone_over_a_uav_and_writes_nothing(tmp_path: Path) -> None:
    base = api.load_scenario(SCEN / "paper_flight_nofly.yaml")
    lat, lon = ZURICH.point_to_geodetic(*base.uavs[0].position)
    src = tmp_path / "z.geojson"
    src.write_text(_collection(_feature(_square_lonlat(lon - 0.0002, lat - 0.0002, 0.0004))))
    out = tmp_path / "merged.yaml"
    code = run(
        [
            "import-zones",
            str(src),
            "--scenario",
            str(SCEN / "paper_flight_nofly.yaml"),
            "--out",
            str(out),
        ]
    )
    assert code == 2 and not out.exists()


def test_merge_refuses_clashing_ids_and_a_second_origin(tmp_path: Path) -> None:
    base = SCEN / "paper_flight_nofly.yaml"
    zones = parse_geojson(
        _collection(_feature(_square_lonlat(8.5420, 47.4040, 3e-4), id="nofly_west"))
    )
    with pytest.raises(ScenarioError, match="already used"):
        merge_into_scenario(zones, base)
    with pytest.raises(ScenarioError, match="own origin"):
        merge_into_scenario(zones, base, GeoOrigin(1.0, 2.0))
    with pytest.raises(ScenarioError, match="no origin"):
        merge_into_scenario(zones, SCEN / "paper_simulation.yaml")


# -- runs exported in lat/lon ---------------------------------------------------------------


@pytest.fixture(scope="module")
def geo_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    s = api.load_scenario(SCEN / "paper_flight_nofly_geo.yaml")
    out = tmp_path_factory.mktemp("run")
    api.write_outputs(api.simulate(s, seed=1), out, picture=False)
    return out


def test_geojson_export_matches_the_local_run(geo_run: Path, tmp_path: Path) -> None:
    dest = tmp_path / "run.geojson"
    assert run(["export-geo", str(geo_run), "--geojson", str(dest)]) == 0
    doc = json.loads(dest.read_text())
    trace = api.read_run(geo_run)
    assert trace.scenario is not None and trace.scenario.origin is not None
    o = trace.scenario.origin
    origin = GeoOrigin(o.lat_deg, o.lon_deg, o.alt_m)
    kinds = [f["properties"]["kind"] for f in doc["features"]]
    assert kinds.count("obstacle") == len(trace.scenario.obstacles)
    assert kinds.count("task") == len(trace.scenario.tasks)
    assert kinds.count("track") == len(trace.uav_ids)
    assert kinds.count("plan") >= len(trace.uav_ids)
    for f in doc["features"]:
        p = f["properties"]
        if p["kind"] != "track":
            continue
        lonlat = np.array(f["geometry"]["coordinates"])
        assert lonlat.shape[1] == 3  # [lon, lat, height]
        e, n, _ = origin.to_local(lonlat[:, 1], lonlat[:, 0])
        local = np.column_stack([e, n])
        want = trace.track(p["uav"])
        want = want[np.all(np.isfinite(want), axis=1)]
        assert local.shape == want.shape
        assert float(np.max(np.abs(local - want))) < 0.02  # 1e-7 deg rounding, ~1 cm
        assert len(p["times_s"]) == len(want)
    done = {
        f["properties"]["id"]: f["properties"]["completed_by"]
        for f in doc["features"]
        if f["properties"]["kind"] == "task"
    }
    want_done: dict[str, str | None] = {t.id: None for t in trace.scenario.tasks}
    want_done |= {e.data["task"]: e.data["uav"] for e in trace.events_of("TaskCompleted")}
    assert done == want_done


def test_kml_export_reads_back_in_a_real_kml_parser(geo_run: Path, tmp_path: Path) -> None:
    import fastkml
    from fastkml import kml as fkml

    dest = tmp_path / "run.kml"
    assert run(["export-geo", str(geo_run), "--kml", str(dest)]) == 0
    doc = fkml.KML.parse(dest)
    marks = list(fastkml.find_all(doc, of_type=fastkml.Placemark))
    trace = api.read_run(geo_run)
    assert trace.scenario is not None
    names = [str(m.name) for m in marks]
    for uid in trace.uav_ids:
        assert uid in names
    # the exported obstacle polygons, read by fastkml, convert back to the run's polygons
    o = trace.scenario.origin
    assert o is not None
    origin = GeoOrigin(o.lat_deg, o.lon_deg, o.alt_m)
    polys = {str(m.name): m.geometry for m in marks if type(m.geometry).__name__ == "Polygon"}
    for ob in trace.scenario.obstacles:
        ring = np.array(list(polys[ob.id].exterior.coords))
        e, n, _ = origin.to_local(ring[:, 1], ring[:, 0])
        got = Polygon(np.column_stack([e, n]))
        assert got.symmetric_difference(ob.shape()).area < 0.05 * ob.shape().length


def test_export_geo_needs_an_origin_and_something_to_do(tmp_path: Path) -> None:
    s = api.load_scenario(SCEN / "paper_simulation.yaml")
    out = tmp_path / "run"
    api.write_outputs(api.simulate(s, seed=1), out, picture=False)
    assert run(["export-geo", str(out), "--geojson", str(tmp_path / "a.geojson")]) == 2
    assert run(["export-geo", str(out)]) == 2
    assert (
        run(
            [
                "export-geo",
                str(out),
                "--origin",
                "47.4,8.5",
                "--geojson",
                str(tmp_path / "a.geojson"),
            ]
        )
        == 0
    )
    assert (tmp_path / "a.geojson").is_file()
