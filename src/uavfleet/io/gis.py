"""A run for GIS tools: GeoJSON (RFC 7946) and KML of what was planned and flown, in lat/lon.

What a run exports, each as its own feature with a ``kind`` property:

- ``obstacle``: every known obstacle (exterior and holes; ``margin_m``, and the altitude
  limits ``floor_m`` / ``ceiling_m`` where the scenario has them);
- ``popup``: every pop-up threat where it appeared (``appears_s``; a moving one is drawn
  at that moment, ``velocity_mps`` says how it moved);
- ``task``: each task's point, with who completed it and when;
- ``track``: each UAV's flown track, one vertex per tick (``t_s`` gives the first and last
  time, ``times_s`` every vertex's time in GeoJSON);
- ``plan``: each UAV's last planned path toward each task it flew to (from the run's
  ``PathPlanned`` events).

Positions are converted from the run's local east-north frame about ``origin`` (the
scenario's ``origin:`` or one given) with pymap3d and rounded to 1e-7 degrees (about
1 cm). GeoJSON positions are ``[lon, lat]`` (and a third element, height above home in
metres, for tracks and plans flown at ``alt_m``); KML uses the same order. Nothing here
reaches back into the simulator: it reads a :class:`~uavfleet.sim.trace.Trace`.
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from typing import Any

import numpy as np

from uavfleet.io.geo import GeoOrigin
from uavfleet.sim.trace import Trace
from uavfleet.world import Obstacle

DEG_DIGITS = 7
"""Decimal places of degrees written (1e-7 deg is about 1.1 cm of latitude)."""

KML_NS = "http://www.opengis.net/kml/2.2"


def _lonlat(
    origin: GeoOrigin, pts: Sequence[Sequence[float]], alt_m: float | None = None
) -> list[list[float]]:
    """Local (east, north) metres → ``[lon, lat]`` (or ``[lon, lat, alt]``) degrees."""
    if not pts:
        return []
    arr = np.asarray(pts, dtype=float)
    lat, lon, _ = origin.to_geodetic(arr[:, 0], arr[:, 1])
    out = [
        [round(float(b), DEG_DIGITS), round(float(a), DEG_DIGITS)]
        for a, b in zip(lat, lon, strict=True)
    ]
    if alt_m is not None:
        for p in out:
            p.append(round(alt_m, 3))
    return out


def _closed(ring: list[list[float]]) -> list[list[float]]:
    return [*ring, ring[0]] if ring and ring[0] != ring[-1] else ring


def _polygon(origin: GeoOrigin, o: Obstacle) -> dict[str, Any]:
    rings = [o.polygon, *o.holes]
    return {"type": "Polygon", "coordinates": [_closed(_lonlat(origin, r)) for r in rings]}


def last_plans(trace: Trace) -> dict[tuple[str, str], tuple[float, list[list[float]]]]:
    """``(uav, task) -> (t_s, path)``: the last path each UAV planned toward each task."""
    out: dict[tuple[str, str], tuple[float, list[list[float]]]] = {}
    for e in trace.events_of("PathPlanned"):
        d = e.data
        path = d.get("path")
        if path and d.get("uav") is not None and d.get("task") is not None:
            out[(str(d["uav"]), str(d["task"]))] = (e.t_s, [list(map(float, p)) for p in path])
    return out


def run_features(trace: Trace, origin: GeoOrigin, *, alt_m: float = 100.0) -> list[dict[str, Any]]:
    """Every feature of the run (GeoJSON ``Feature`` dicts), in a stable order:
    obstacles, pop-ups, tasks, tracks, plans (each sorted by id)."""
    feats: list[dict[str, Any]] = []
    sc = trace.scenario

    def add(geom: dict[str, Any], **props: Any) -> None:
        feats.append({"type": "Feature", "geometry": geom, "properties": props})

    if sc is not None:
        for o in sc.obstacles:
            props: dict[str, Any] = {"kind": "obstacle", "id": o.id, "margin_m": sc.margin_m}
            for key in ("floor_m", "ceiling_m"):
                if getattr(o, key, None) is not None:
                    props[key] = getattr(o, key)
            add(_polygon(origin, o), **props)
        for q in sc.popups:
            add(
                _polygon(origin, Obstacle(q.id, q.polygon)),
                kind="popup",
                id=q.id,
                appears_s=q.appears_s,
                velocity_mps=list(q.velocity_mps),
            )
        done = {
            str(e.data.get("task")): (str(e.data.get("uav")), e.t_s)
            for e in trace.events_of("TaskCompleted")
        }
        for t in sc.tasks:
            who = done.get(t.id)
            add(
                {"type": "Point", "coordinates": _lonlat(origin, [t.position])[0]},
                kind="task",
                id=t.id,
                completed_by=who[0] if who else None,
                completed_s=round(who[1], 3) if who else None,
            )
    for j, uid in enumerate(trace.uav_ids):
        ok = trace.alive[:, j] & np.all(np.isfinite(trace.states[:, j, :2]), axis=1)
        if int(ok.sum()) < 2:
            continue
        xy = trace.states[ok, j, :2]
        times = [round(float(t), 3) for t in trace.times[ok]]
        add(
            {"type": "LineString", "coordinates": _lonlat(origin, xy.tolist(), alt_m)},
            kind="track",
            uav=uid,
            t_start_s=times[0],
            t_end_s=times[-1],
            times_s=times,
        )
    for (uid, task), (t_s, path) in sorted(last_plans(trace).items()):
        if len(path) >= 2:
            add(
                {"type": "LineString", "coordinates": _lonlat(origin, path, alt_m)},
                kind="plan",
                uav=uid,
                task=task,
                planned_s=round(t_s, 3),
            )
    return feats


def to_geojson(trace: Trace, origin: GeoOrigin, *, alt_m: float = 100.0) -> str:
    """The run as a GeoJSON FeatureCollection (text)."""
    doc = {
        "type": "FeatureCollection",
        "name": trace.scenario.name if trace.scenario is not None else "uavfleet run",
        "features": run_features(trace, origin, alt_m=alt_m),
    }
    return json.dumps(doc, separators=(",", ":"), allow_nan=False) + "\n"


def _coords(points: Sequence[Sequence[float]]) -> str:
    return " ".join(",".join(repr(v) for v in p) for p in points)


_FOLDERS = {
    "obstacle": "Obstacles",
    "popup": "Pop-up threats",
    "task": "Tasks",
    "track": "Tracks",
    "plan": "Plans",
}
_STYLES = {"obstacle": "ff0000c8", "popup": "ff0080ff", "track": "ffff5500", "plan": "ff00aa00"}


def to_kml(trace: Trace, origin: GeoOrigin, *, alt_m: float = 100.0) -> str:
    """The run as a KML document (text): one folder per kind, styled lines and polygons;
    tracks and plans at ``alt_m`` relative to the ground."""
    ET.register_namespace("", KML_NS)
    q = f"{{{KML_NS}}}"
    root = ET.Element(f"{q}kml")
    doc = ET.SubElement(root, f"{q}Document")
    name = trace.scenario.name if trace.scenario is not None else "uavfleet run"
    ET.SubElement(doc, f"{q}name").text = name
    for kind, colour in _STYLES.items():
        st = ET.SubElement(doc, f"{q}Style", id=kind)
        ls = ET.SubElement(st, f"{q}LineStyle")
        ET.SubElement(ls, f"{q}color").text = colour
        ET.SubElement(ls, f"{q}width").text = "2"
        ps = ET.SubElement(st, f"{q}PolyStyle")
        ET.SubElement(ps, f"{q}color").text = "40" + colour[2:]
    folders: dict[str, ET.Element] = {}
    for f in run_features(trace, origin, alt_m=alt_m):
        props, geom = f["properties"], f["geometry"]
        kind = props["kind"]
        if kind not in folders:
            folders[kind] = ET.SubElement(doc, f"{q}Folder")
            ET.SubElement(folders[kind], f"{q}name").text = _FOLDERS[kind]
        pm = ET.SubElement(folders[kind], f"{q}Placemark")
        label = props.get("id") or (
            f"{props['uav']} → {props['task']}" if kind == "plan" else props.get("uav")
        )
        ET.SubElement(pm, f"{q}name").text = str(label)
        if kind in _STYLES:
            ET.SubElement(pm, f"{q}styleUrl").text = f"#{kind}"
        ext = ET.SubElement(pm, f"{q}ExtendedData")
        for key, value in props.items():
            if key == "times_s" or value is None:
                continue
            data = ET.SubElement(ext, f"{q}Data", name=key)
            ET.SubElement(data, f"{q}value").text = (
                json.dumps(value) if isinstance(value, list) else str(value)
            )
        if geom["type"] == "Point":
            pt = ET.SubElement(pm, f"{q}Point")
            ET.SubElement(pt, f"{q}coordinates").text = _coords([geom["coordinates"]])
        elif geom["type"] == "LineString":
            ls = ET.SubElement(pm, f"{q}LineString")
            ET.SubElement(ls, f"{q}altitudeMode").text = "relativeToGround"
            ET.SubElement(ls, f"{q}coordinates").text = _coords(geom["coordinates"])
        else:
            poly = ET.SubElement(pm, f"{q}Polygon")
            rings = geom["coordinates"]
            for k, ring in enumerate(rings):
                wrap = ET.SubElement(poly, f"{q}{'outer' if k == 0 else 'inner'}BoundaryIs")
                lr = ET.SubElement(wrap, f"{q}LinearRing")
                ET.SubElement(lr, f"{q}coordinates").text = _coords(ring)
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
