"""No-fly zones from GeoJSON or KML files, turned into scenario obstacles in local metres.

GeoJSON is read with :mod:`json` and :func:`shapely.geometry.shape`; KML with fastkml
(the ``geo`` extra). Coordinates in both formats are (longitude, latitude[, altitude]) in
degrees, WGS-84. Every zone is checked before anything is converted and every problem is
reported at once in a :class:`~uavfleet.errors.ScenarioError` with a field path such as
``features[3].geometry: self-intersecting polygon``.

Altitude limits are kept as the obstacles' ``floor_m`` / ``ceiling_m`` (m above home): from a
GeoJSON feature's properties (:data:`FLOOR_KEYS`, :data:`CEILING_KEYS`, numbers in metres),
from a KML placemark's ``ExtendedData`` (``floor_m``, ``ceiling_m``), or from the altitudes
of a KML polygon drawn ``relativeToGround`` (or ``absolute``, taken relative to the origin's
altitude) as its ceiling. The planner stays 2-D: a zone blocks at every altitude.

Coordinates that look wrong are refused before anything is converted: a zone more than
``max_km`` from the origin (the local east-north frame is only meaningful near it), with a
hint when swapping latitude and longitude would bring it close (GeoJSON and KML write
``[lon, lat]``; many tools write ``lat, lon``).

Why one module (about 500 lines): both readers feed the same checks, the same id rules
and the same conversion to local obstacles, so a zone's problems are reported together
whatever the file format; split by format, the checks would be shared back anyway.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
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
    floor_m: float | None = None
    ceiling_m: float | None = None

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


FLOOR_KEYS = ("floor_m", "lower_m", "min_altitude_m", "floor", "lower", "minAltitude")
CEILING_KEYS = ("ceiling_m", "upper_m", "max_altitude_m", "ceiling", "upper", "maxAltitude")


def _limit(raw: Any, path: str, problems: list[Problem]) -> float | None:
    """An altitude limit in metres: a finite number (bools and text are refused)."""
    if isinstance(raw, bool) or not isinstance(raw, int | float | str):
        problems.append(Problem(path, f"must be a number of metres, got {raw!r}"))
        return None
    try:
        v = float(raw)
    except ValueError:
        problems.append(Problem(path, f"must be a number of metres, got {raw!r}"))
        return None
    if not math.isfinite(v) or abs(v) > 1e5:
        problems.append(Problem(path, f"must be a finite altitude within 100 km, got {raw!r}"))
        return None
    return v


def _limits(props: Any, path: str, problems: list[Problem]) -> tuple[float | None, float | None]:
    """``(floor_m, ceiling_m)`` from a mapping of properties (first known key wins)."""
    if not isinstance(props, dict):
        return None, None
    out: list[float | None] = []
    for keys in (FLOOR_KEYS, CEILING_KEYS):
        key = next((k for k in keys if props.get(k) not in (None, "")), None)
        out.append(None if key is None else _limit(props[key], f"{path}.{key}", problems))
    floor, ceiling = out
    if floor is not None and ceiling is not None and not floor < ceiling:
        problems.append(
            Problem(path, f"the ceiling ({ceiling:g} m) must be above the floor ({floor:g} m)")
        )
    return floor, ceiling


def _with_limits(zones: list[GeoZone], floor: float | None, ceiling: float | None) -> list[GeoZone]:
    return [dataclasses.replace(z, floor_m=floor, ceiling_m=ceiling) for z in zones]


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
        out.append(z if n == 1 else dataclasses.replace(z, id=f"{z.id}-{n}"))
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
            limits = _limits(f.get("properties"), f"{path}.properties", problems)
            zones += _with_limits(
                _zones_from_geometry(
                    f.get("geometry"), _feature_id(f, i), f"{path}.geometry", problems
                ),
                *limits,
            )
    elif kind == "Feature":
        limits = _limits(doc.get("properties"), "properties", problems)
        zones += _with_limits(
            _zones_from_geometry(doc.get("geometry"), _feature_id(doc, 0), "geometry", problems),
            *limits,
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


def _kml_limits(pm: Any, path: str, problems: list[Problem]) -> tuple[float | None, float | None]:
    """A placemark's altitude limits: ``ExtendedData`` first, else the ceiling its polygon
    is drawn at (``relativeToGround`` or ``absolute``; ``clampToGround``, KML's default,
    ignores altitudes)."""
    props: dict[str, Any] = {}
    ext = getattr(pm, "extended_data", None)
    for el in getattr(ext, "elements", None) or ():
        name, value = getattr(el, "name", None), getattr(el, "value", None)
        if name in ("floor_m", "ceiling_m") and value not in (None, ""):
            props[name] = value
    if "ceiling_m" not in props:
        kg = getattr(pm, "kml_geometry", None)
        mode = str(getattr(kg, "altitude_mode", "") or "").lower()
        if "relative" in mode or "absolute" in mode:
            geoms = getattr(pm.geometry, "geoms", None) or [pm.geometry]
            zs = [c[2] for g in geoms for c in g.exterior.coords if len(c) > 2]
            if zs and max(zs) > 0:
                props["ceiling_m"] = max(zs)
    return _limits(props, f"{path}.altitude", problems)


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
        found: list[GeoZone] = []
        if kind == "Polygon":
            z = _kml_polygon(geom, zone_id, path, problems)
            found += [z] if z else []
        elif kind == "MultiPolygon":
            parts = list(geom.geoms)
            for j, part in enumerate(parts):
                sub_id = zone_id if len(parts) == 1 else f"{zone_id}-{j + 1}"
                z = _kml_polygon(part, sub_id, f"{path}.geometries[{j}]", problems)
                found += [z] if z else []
        if found:
            zones += _with_limits(found, *_kml_limits(pm, f"placemarks[{i}]", problems))
        if kind not in ("Polygon", "MultiPolygon"):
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


EARTH_RADIUS_M = 6_371_008.8
MAX_KM = 500.0
"""Default for how far (km) a zone may lie from the origin of the local frame."""


def _km(lat1: Any, lon1: Any, lat2: float, lon2: float) -> Any:
    """Great-circle distances (km, haversine on the mean sphere) from points to one point."""
    p1, p2 = np.radians(lat1), math.radians(lat2)
    dlat, dlon = p2 - p1, math.radians(lon2) - np.radians(lon1)
    a = np.sin(dlat / 2) ** 2 + np.cos(p1) * math.cos(p2) * np.sin(dlon / 2) ** 2
    return 2 * EARTH_RADIUS_M / 1000.0 * np.arcsin(np.sqrt(np.clip(a, 0.0, 1.0)))


def check_near_origin(
    zones: Sequence[GeoZone], origin: GeoOrigin, max_km: float = MAX_KM, source: str | None = None
) -> None:
    """Refuse zones farther than ``max_km`` from ``origin`` (a :class:`ScenarioError` naming
    each, with a hint where swapped latitude/longitude would bring it near)."""
    problems: list[Problem] = []
    for z in zones:
        lon = np.array([p[0] for p in z.exterior])
        lat = np.array([p[1] for p in z.exterior])
        d = float(np.min(_km(lat, lon, origin.lat_deg, origin.lon_deg)))
        if d <= max_km:
            continue
        where = z.source_path or z.id
        msg = (
            f"zone {z.id!r} is {d:,.0f} km from the origin "
            f"({origin.lat_deg:.5f}, {origin.lon_deg:.5f}), beyond {max_km:g} km"
        )
        swapped_ok = bool(np.all(np.abs(lon) <= 90.0))
        if swapped_ok and float(np.min(_km(lon, lat, origin.lat_deg, origin.lon_deg))) <= max_km:
            msg += (
                "; its coordinates look swapped: GeoJSON and KML positions are "
                "[longitude, latitude]"
            )
        else:
            msg += "; wrong origin or wrong coordinates? (--origin LAT,LON sets the origin)"
        problems.append(Problem(where, msg))
    if problems:
        raise ScenarioError(problems, source)


def zones_to_obstacles(zones: Sequence[GeoZone], origin: GeoOrigin) -> tuple[Obstacle, ...]:
    """The zones as obstacles in local east-north metres about ``origin`` (rounded to mm)."""
    return tuple(
        Obstacle(
            z.id,
            _ring_to_local(z.exterior, origin),
            tuple(_ring_to_local(h, origin) for h in z.holes),
            floor_m=z.floor_m,
            ceiling_m=z.ceiling_m,
        )
        for z in zones
    )


def _obstacle_item(o: Obstacle, origin: GeoOrigin | None) -> dict[str, Any]:
    """One obstacle in file form: metres, or ``[lat, lon]`` pairs when ``origin`` is given
    (a ``coordinates: geodetic`` file), rounded to 1e-8 degrees (about 1 mm)."""

    def ring(r: Sequence[tuple[float, float]]) -> list[list[float]]:
        if origin is None:
            return [list(p) for p in r]
        lat, lon, _ = origin.to_geodetic([p[0] for p in r], [p[1] for p in r])
        return [[round(float(a), 8), round(float(b), 8)] for a, b in zip(lat, lon, strict=True)]

    item: dict[str, Any] = {"id": o.id, "polygon": ring(o.polygon)}
    if o.holes:
        item["holes"] = [ring(h) for h in o.holes]
    for key in ("floor_m", "ceiling_m"):
        if getattr(o, key) is not None:
            item[key] = getattr(o, key)
    return item


def merge_into_scenario(
    zones: Sequence[GeoZone],
    scenario_path: str | os.PathLike[str],
    origin: GeoOrigin | None = None,
    max_km: float = MAX_KM,
) -> tuple[str, GeoOrigin]:
    """A complete scenario: the file at ``scenario_path`` with the zones added to its
    obstacles, in that file's own convention (metres, or ``[lat, lon]`` for a geodetic
    file), validated as a whole before it is returned (YAML text, and the origin used).

    The scenario's ``origin:`` places the zones; ``origin`` is needed only when the file
    has none (it is then written into it). Zone ids must not clash with the file's ids.
    """
    from uavfleet.scenario import load_scenario, parse_scenario
    from uavfleet.scenario.load import read_data

    path = Path(scenario_path)
    base = load_scenario(path)  # every check of a scenario file, before anything else
    raw, _, _ = read_data(path)
    source = path.name
    if base.origin is not None:
        here = GeoOrigin.of(base.origin)
        if origin is not None and (origin.lat_deg, origin.lon_deg) != (
            here.lat_deg,
            here.lon_deg,
        ):
            raise ScenarioError(
                [Problem("origin", "the scenario has its own origin: leave --origin out")],
                source,
            )
        origin = here
    elif origin is None:
        raise ScenarioError(
            [Problem("origin", "the scenario has no origin: give --origin LAT,LON to place it")],
            source,
        )
    else:
        raw["origin"] = origin.to_dict()
    check_near_origin(zones, origin, max_km, source)
    taken = {o.id for o in base.obstacles} | {q.id for q in base.popups}
    clashes = [
        Problem(z.source_path or z.id, f"zone id {z.id!r} is already used in {source}")
        for z in zones
        if z.id in taken
    ]
    if clashes:
        raise ScenarioError(clashes, source)
    geodetic = raw.get("coordinates") == "geodetic"
    obstacles = zones_to_obstacles(zones, origin)
    raw["obstacles"] = list(raw.get("obstacles") or []) + [
        _obstacle_item(o, origin if geodetic else None) for o in obstacles
    ]
    parse_scenario(raw, source)  # the merged scenario must be valid as a whole
    head = f"# {source} with {len(obstacles)} no-fly zone(s) added by `uavfleet import-zones`\n"
    body = yaml.safe_dump(raw, sort_keys=False, default_flow_style=None, width=100)
    return head + body, origin


def obstacles_yaml(obstacles: Sequence[Obstacle], origin: GeoOrigin, source: str = "") -> str:
    """A scenario fragment (``origin:`` and ``obstacles:``) as YAML text."""
    items = [_obstacle_item(o, None) for o in obstacles]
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
