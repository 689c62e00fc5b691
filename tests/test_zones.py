"""import-zones: no-fly zones from GeoJSON and KML to scenario obstacles in local metres."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
import yaml
from shapely.geometry import Polygon

from uavfleet.cli import run
from uavfleet.errors import ScenarioError
from uavfleet.io.geo import GeoOrigin
from uavfleet.io.zones import parse_geojson, read_zones, zones_to_obstacles

pytest.importorskip("fastkml")

DATA = Path(__file__).parent / "data" / "zones"


def _square(lon0: float, lat0: float, d: float) -> list[list[float]]:
    return [[lon0, lat0], [lon0 + d, lat0], [lon0 + d, lat0 + d], [lon0, lat0 + d], [lon0, lat0]]


def test_geojson_and_kml_give_the_same_obstacles() -> None:
    origin = GeoOrigin(47.3968, 8.5430, 0.0)
    gj = {o.id: o for o in zones_to_obstacles(read_zones(DATA / "good.geojson"), origin)}
    km = {o.id: o for o in zones_to_obstacles(read_zones(DATA / "good.kml"), origin)}
    assert set(gj) == {"west-nfz", "ring", "zone3-1", "zone3-2"}
    assert set(km) == {"west-nfz", "ring"}
    for key in km:
        assert km[key].polygon == gj[key].polygon
        assert km[key].holes == gj[key].holes
    assert len(gj["ring"].holes) == 1


def test_converted_polygon_matches_pointwise_conversion() -> None:
    origin = GeoOrigin(47.3968, 8.5430, 0.0)
    (ob,) = [
        o
        for o in zones_to_obstacles(read_zones(DATA / "good.geojson"), origin)
        if o.id == "west-nfz"
    ]
    ring = _square(8.5400, 47.3960, 0.0)  # only for the first vertex
    e, n = origin.point_to_local(ring[0][1], ring[0][0])
    assert ob.polygon[0] == pytest.approx((e, n), abs=0.001)
    assert len(ob.polygon) == 4  # closing point dropped
    # 0.001 deg of longitude at 47.4 deg is about 75.5 m; 0.0015 deg of latitude about 166.8 m
    poly = Polygon(ob.polygon)
    minx, miny, maxx, maxy = poly.bounds
    assert maxx - minx == pytest.approx(75.49, abs=0.05)
    assert maxy - miny == pytest.approx(166.77, abs=0.05)
    assert poly.is_valid


def test_cli_prints_yaml_and_origin(capsys: pytest.CaptureFixture[str]) -> None:
    assert run(["import-zones", str(DATA / "good.geojson"), "--origin", "47.3968,8.5430"]) == 0
    out, err = capsys.readouterr()
    doc = yaml.safe_load(out)
    assert doc["origin"] == {"lat_deg": 47.3968, "lon_deg": 8.543, "alt_m": 0.0}
    assert [o["id"] for o in doc["obstacles"]] == ["west-nfz", "ring", "zone3-1", "zone3-2"]
    assert "origin: lat 47.3968000" in err and "given" in err


def test_cli_default_origin_is_the_centroid(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = tmp_path / "one.geojson"
    src.write_text(json.dumps({"type": "Polygon", "coordinates": [_square(10.0, 50.0, 0.002)]}))
    out = tmp_path / "obstacles.yaml"
    assert run(["import-zones", str(src), "--out", str(out)]) == 0
    stdout = capsys.readouterr().out
    assert "lat 50.0010000" in stdout and "lon 10.0010000" in stdout and "centroid" in stdout
    doc = yaml.safe_load(out.read_text())
    poly = Polygon(doc["obstacles"][0]["polygon"])
    # the origin is the centroid: the local polygon is centred on (0, 0) within a few cm
    assert poly.centroid.x == pytest.approx(0.0, abs=0.05)
    assert poly.centroid.y == pytest.approx(0.0, abs=0.05)


EXPECTED_BAD_GEOJSON = [
    "features[1].geometry: not a polygon",
    "features[2].geometry.coordinates[0]: a polygon needs at least 3 distinct points",
    "features[3].geometry: self-intersecting polygon",
    "features[4].geometry.coordinates[0][0]: latitude 95.0 is outside",
    "features[5].geometry.coordinates[0][0]: non-finite coordinate",
]


def test_bad_geojson_reports_every_problem_with_its_field_path() -> None:
    with pytest.raises(ScenarioError) as info:
        read_zones(DATA / "bad.geojson")
    messages = [str(p) for p in info.value.problems]
    for want in EXPECTED_BAD_GEOJSON:
        assert any(m.startswith(want) for m in messages), (want, messages)
    assert not any(m.startswith("features[0]") for m in messages)


@pytest.mark.parametrize(
    ("name", "expected"),
    [
        ("bad.geojson", EXPECTED_BAD_GEOJSON),
        (
            "bad.kml",
            [
                "placemarks[1].geometry: self-intersecting polygon",
                "placemarks[2].geometry: placemark 'a-point' is not a polygon",
            ],
        ),
        ("broken.kml", ["placemarks[0].geometry"]),
    ],
)
def test_cli_bad_file_exits_2_and_writes_nothing(
    name: str, expected: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "obstacles.yaml"
    out.write_text("previous content\n")
    assert run(["import-zones", str(DATA / name), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    for want in expected:
        assert want in err
    assert out.read_text() == "previous content\n"
    assert os.listdir(tmp_path) == ["obstacles.yaml"]


@pytest.mark.parametrize(
    ("text", "problem"),
    [
        ("{not json", "not valid JSON"),
        ('{"type": "Topology"}', "type: expected a FeatureCollection"),
        ('{"type": "FeatureCollection", "features": []}', "no polygon zones"),
        ('{"type": "Feature", "geometry": null}', "geometry: missing geometry"),
    ],
)
def test_bad_geojson_documents(text: str, problem: str) -> None:
    with pytest.raises(ScenarioError, match=problem.replace("[", r"\[")):
        parse_geojson(text, "x.geojson")


def test_kml_that_is_not_xml(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "garbage.kml"
    bad.write_text("this is not xml at all")
    assert run(["import-zones", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "garbage.kml" in err and "Traceback" not in err


def test_unknown_suffix_and_missing_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    other = tmp_path / "zones.shp"
    other.write_text("x")
    assert run(["import-zones", str(other)]) == 2
    assert "unknown zone file type" in capsys.readouterr().err
    assert run(["import-zones", str(tmp_path / "missing.geojson")]) == 2
    assert "cannot read file" in capsys.readouterr().err


def test_bad_origin_option(capsys: pytest.CaptureFixture[str]) -> None:
    assert run(["import-zones", str(DATA / "good.kml"), "--origin", "95,8"]) == 2
    assert "origin.lat_deg" in capsys.readouterr().err
