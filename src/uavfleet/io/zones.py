"""No-fly zones from GeoJSON or KML files, turned into scenario obstacles in local metres.

GeoJSON is read with :mod:`json` and :func:`shapely.geometry.shape`; KML with fastkml
(the ``geo`` extra). Coordinates in both formats are (longitude, latitude[, altitude]) in
degrees, WGS-84. Every zone is checked before anything is converted and every problem is
reported at once in a :class:`~uavfleet.errors.ScenarioError` with a field path such as
``features[3].geometry: self-intersecting polygon``.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import shapely
import yaml
from shapely.geometry import MultiPolygon, Polygon, shape

from uavfleet.errors import Problem, ScenarioError, require
from uavfleet.io.geo import GeoOrigin
from uavfleet.world import Obstacle

LonLat = tuple[float, float]


@dataclass(frozen=True)
class GeoZone:
    """A no-fly zone as drawn in the file: rings of (lon_deg, lat_deg), closing point dropped."""

    id: str
    exterior: tuple[LonLat, ...]
    holes: tuple[tuple[LonLat, ...], ...] = ()
    source_path: str = ""

    def shape(self) -> Polygon:
        """The zone as a shapely polygon in (lon, lat) degrees."""
        return Polygon(self.exterior, self.holes)


def _check_ring(raw: Any, path: str, problems: list[Problem]) -> tuple[LonLat, ...] | None:
    """Validate one ring of positions; return it without the closing point, or ``None``."""
    if not isinstance(raw, list | tuple):
        problems.append(Problem(path, "a ring must be a list of [lon, lat] positions"))
        return None
    pts: list[LonLat] = []
    ok = True
    for k, pos in enumerate(raw):
        p = f"{path}[{k}]"
        if not isinstance(pos, list | tuple) or len(pos) < 2:
            problems.append(Problem(p, "a position must be [lon, lat] or [lon, lat, alt]"))
            ok = False
            continue
        try:
            lon, lat = float(pos[0]), float(pos[1])
        except (TypeError, ValueError):
            problems.append(Problem(p, f"not a number: {list(pos)!r}"))
            ok = False
            continue
        if not (math.isfinite(lon) and math.isfinite(lat)):
            problems.append(Problem(p, f"non-finite coordinate {list(pos)!r}"))
            ok = False
        elif not -90.0 <= lat <= 90.0:
            problems.append(Problem(p, f"latitude {lat} is outside [-90, 90]"))
            ok = False
        elif not -180.0 <= lon <= 180.0:
            problems.append(Problem(p, f"longitude {lon} is outside [-180, 180]"))
            ok = False
        else:
            pts.append((lon, lat))
    if not ok:
        return None
    if len(pts) >= 2 and pts[0] == pts[-1]:
        pts.pop()
    if len(set(pts)) < 3:
        problems.append(
            Problem(path, f"a polygon needs at least 3 distinct points, got {len(set(pts))}")
        )
        return None
    return tuple(pts)


def _check_polygon_coords(
    coords: Any, zone_id: str, path: str, problems: list[Problem]
) -> GeoZone | None:
    """Validate GeoJSON-style polygon coordinates ``[exterior, hole, ...]`` as one zone."""
    if not isinstance(coords, list | tuple) or not coords:
        problems.append(Problem(path, "a polygon needs a list of rings"))
        return None
    before = len(problems)
    rings = [_check_ring(r, f"{path}.coordinates[{i}]", problems) for i, r in enumerate(coords)]
    if len(problems) > before:
        return None
    exterior, *holes = [r for r in rings if r is not None]
    zone = GeoZone(zone_id, exterior, tuple(holes), path)
    poly = shape({"type": "Polygon", "coordinates": [list(exterior), *map(list, holes)]})
    if not poly.is_valid:
        reason = shapely.is_valid_reason(poly)
        what = (
            "self-intersecting polygon" if "intersection" in reason.lower() else "invalid polygon"
        )
        problems.append(Problem(path, f"{what} ({reason})"))
        return None
    if poly.area <= 0.0:
        problems.append(Problem(path, "polygon has zero area"))
        return None
    return zone


def _zones_from_geometry(
    geom: Any, zone_id: str, path: str, problems: list[Problem]
) -> list[GeoZone]:
    if not isinstance(geom, dict):
        problems.append(Problem(path, "missing geometry"))
        return []
    kind = geom.get("type")
    if kind == "Polygon":
        z = _check_polygon_coords(geom.get("coordinates"), zone_id, path, problems)
        return [z] if z else []
    if kind == "MultiPolygon":
        parts = geom.get("coordinates")
        if not isinstance(parts, list) or not parts:
            problems.append(Problem(path, "a MultiPolygon needs a list of polygons"))
            return []
        out = []
        for j, coords in enumerate(parts):
            sub_id = zone_id if len(parts) == 1 else f"{zone_id}-{j + 1}"
            z = _check_polygon_coords(coords, sub_id, f"{path}.coordinates[{j}]", problems)
            if z:
                out.append(z)
        return out
    problems.append(Problem(path, f"not a polygon (got {kind!r}); no-fly zones must be polygons"))
    return []


def _feature_id(feature: dict[str, Any], index: int) -> str:
    props = feature.get("properties") or {}
    for key in ("id", "name"):
        if isinstance(props, dict) and props.get(key) not in (None, ""):
            return str(props[key])
    if feature.get("id") not in (None, ""):
        return str(feature["id"])
    return f"zone{index + 1}"


def _unique_ids(zones: list[GeoZone]) -> list[GeoZone]:
    seen: dict[str, int] = {}
    out = []
    for z in zones:
        n = seen.get(z.id, 0) + 1
        seen[z.id] = n
        out.append(z if n == 1 else GeoZone(f"{z.id}-{n}", z.exterior, z.holes, z.source_path))
    return out


def parse_geojson(text: str, source: str | None = None) -> list[GeoZone]:
    """Zones from GeoJSON text (a FeatureCollection, a Feature or a bare geometry)."""
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ScenarioError(
            [Problem("", f"not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}")],
            source,
        ) from None
    problems: list[Problem] = []
    zones: list[GeoZone] = []
    kind = doc.get("type") if isinstance(doc, dict) else None
    if kind == "FeatureCollection":
        feats = doc.get("features")
        if not isinstance(feats, list):
            raise ScenarioError([Problem("features", "must be a list of features")], source)
        for i, f in enumerate(feats):
            path = f"features[{i}]"
            if not isinstance(f, dict) or f.get("type") != "Feature":
                problems.append(Problem(path, "not a GeoJSON Feature"))
                continue
            zones += _zones_from_geometry(
                f.get("geometry"), _feature_id(f, i), f"{path}.geometry", problems
            )
    elif kind == "Feature":
        zones += _zones_from_geometry(
            doc.get("geometry"), _feature_id(doc, 0), "geometry", problems
        )
    elif kind in ("Polygon", "MultiPolygon"):
        zones += _zones_from_geometry(doc, "zone1", "", problems)
    else:
        problems.append(
            Problem("type", f"expected a FeatureCollection, Feature or Polygon, got {kind!r}")
        )
    if problems:
        raise ScenarioError(problems, source)
    if not zones:
        raise ScenarioError([Problem("features", "no polygon zones in the file")], source)
    return _unique_ids(zones)


def _kml_polygon(poly: Any, zone_id: str, path: str, problems: list[Problem]) -> GeoZone | None:
    rings = [list(poly.exterior.coords)] + [list(r.coords) for r in poly.interiors]
    return _check_polygon_coords(rings, zone_id, path, problems)


def parse_kml(text: str | bytes, source: str | None = None) -> list[GeoZone]:
    """Zones from KML text: every Placemark's Polygon (or the Polygons of a MultiGeometry)."""
    fastkml: Any = require("fastkml", "geo")
    from fastkml import kml as fkml

    data = text.encode("utf-8") if isinstance(text, str) else text
    try:
        import io

        doc = fkml.KML.parse(io.BytesIO(data))
    except Exception as exc:  # fastkml/lxml raise several unrelated types on bad input
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ScenarioError([Problem("", f"not a readable KML document: {msg}")], source) from None
    problems: list[Problem] = []
    zones: list[GeoZone] = []
    placemarks = list(fastkml.find_all(doc, of_type=fastkml.Placemark))
    for i, pm in enumerate(placemarks):
        path = f"placemarks[{i}].geometry"
        zone_id = str(pm.name) if pm.name else f"zone{i + 1}"
        geom = pm.geometry
        kind = type(geom).__name__ if geom is not None else None
        if kind == "Polygon":
            z = _kml_polygon(geom, zone_id, path, problems)
            zones += [z] if z else []
        elif kind == "MultiPolygon":
            parts = list(geom.geoms)
            for j, part in enumerate(parts):
                sub_id = zone_id if len(parts) == 1 else f"{zone_id}-{j + 1}"
                z = _kml_polygon(part, sub_id, f"{path}.geometries[{j}]", problems)
                zones += [z] if z else []
        else:
            problems.append(
                Problem(
                    path,
                    f"placemark {zone_id!r} is not a polygon (got {kind}); no-fly zones must be polygons",
                )
            )
    if problems:
        raise ScenarioError(problems, source)
    if not zones:
        raise ScenarioError([Problem("placemarks", "no polygon zones in the file")], source)
    return _unique_ids(zones)


def read_zones(path: str | os.PathLike[str]) -> list[GeoZone]:
    """Read a ``.geojson`` / ``.json`` or ``.kml`` file of no-fly zones (format by suffix)."""
    p = Path(path)
    source = p.name
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise ScenarioError([Problem("", f"cannot read file: {exc.strerror}")], source) from None
    suffix = p.suffix.lower()
    if suffix in (".geojson", ".json"):
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError:
            raise ScenarioError([Problem("", "not UTF-8 text")], source) from None
        return parse_geojson(text, source)
    if suffix == ".kml":
        return parse_kml(raw, source)
    raise ScenarioError(
        [Problem("", f"unknown zone file type {suffix!r}: expected .geojson, .json or .kml")],
        source,
    )


def default_origin(zones: Sequence[GeoZone]) -> GeoOrigin:
    """The centroid of all zones (lon/lat), rounded to 1e-7 degrees (about 1 cm)."""
    c = MultiPolygon([z.shape() for z in zones]).centroid
    return GeoOrigin(round(c.y, 7), round(c.x, 7), 0.0)


def _ring_to_local(ring: Sequence[LonLat], origin: GeoOrigin) -> tuple[tuple[float, float], ...]:
    lon = [p[0] for p in ring]
    lat = [p[1] for p in ring]
    e, n, _ = origin.to_local(lat, lon)
    return tuple((round(float(x), 3), round(float(y), 3)) for x, y in zip(e, n, strict=True))


def zones_to_obstacles(zones: Sequence[GeoZone], origin: GeoOrigin) -> tuple[Obstacle, ...]:
    """The zones as obstacles in local east-north metres about ``origin`` (rounded to mm)."""
    return tuple(
        Obstacle(
            z.id,
            _ring_to_local(z.exterior, origin),
            tuple(_ring_to_local(h, origin) for h in z.holes),
        )
        for z in zones
    )


def obstacles_yaml(obstacles: Sequence[Obstacle], origin: GeoOrigin, source: str = "") -> str:
    """A scenario fragment (``origin:`` and ``obstacles:``) as YAML text."""
    items: list[dict[str, Any]] = []
    for o in obstacles:
        item: dict[str, Any] = {"id": o.id, "polygon": [list(p) for p in o.polygon]}
        if o.holes:
            item["holes"] = [[list(p) for p in h] for h in o.holes]
        items.append(item)
    head = "# no-fly zones"
    if source:
        head += f" imported from {source}"
    head += " by `uavfleet import-zones`\n# local east-north metres about the origin below\n"
    body = yaml.safe_dump(
        {"origin": origin.to_dict(), "obstacles": items},
        sort_keys=False,
        default_flow_style=None,
        width=100,
    )
    return head + body
