"""Geodetic scenario files (``coordinates: geodetic``): which pairs are [lat, lon], what
stops them from being converted, and the conversion to local east-north metres.
"""

from __future__ import annotations

from uavfleet.errors import Problem
from uavfleet.io.geo import MAX_RANGE_M, GeoOrigin
from uavfleet.scenario.schema import ScenarioModel


def xy(p: tuple[float, float]) -> tuple[float, float]:
    """A point as two floats."""
    return (float(p[0]), float(p[1]))


def _geodetic_points(m: ScenarioModel) -> list[tuple[str, tuple[float, float]]]:
    """Every (field path, [lat, lon] pair) a geodetic file gives, in file order."""
    out: list[tuple[str, tuple[float, float]]] = []

    def ring(path: str, pts: list[tuple[float, float]]) -> None:
        out.extend((f"{path}[{k}]", p) for k, p in enumerate(pts))

    for i, o in enumerate(m.obstacles):
        ring(f"obstacles[{i}].polygon", o.polygon)
        for j, h in enumerate(o.holes):
            ring(f"obstacles[{i}].holes[{j}]", h)
    for i, q in enumerate(m.popups):
        ring(f"popups[{i}].polygon", q.polygon)
    out.extend((f"uavs[{i}].position", u.position) for i, u in enumerate(m.uavs))
    out.extend((f"tasks[{i}].position", t.position) for i, t in enumerate(m.tasks))
    out.extend(
        (f"events[{i}].task.position", e.task.position)
        for i, e in enumerate(m.events)
        if e.task is not None
    )
    return out


def geodetic_problems(m: ScenarioModel) -> list[Problem]:
    """What stops a ``coordinates: geodetic`` file from being converted (none for local
    files): a missing origin, pairs that are not a latitude and a longitude, or points
    farther than :data:`~uavfleet.io.geo.MAX_RANGE_M` from the origin (the local frame is
    the tangent plane there: a point on the far side of the earth would be projected
    silently onto a near one)."""
    if m.coordinates != "geodetic":
        return []
    if m.origin is None:
        return [
            Problem(
                "coordinates",
                "geodetic coordinates need an origin: {lat_deg, lon_deg, alt_m} "
                "(the point the local frame is centred on)",
            )
        ]
    problems: list[Problem] = []
    good: list[tuple[str, tuple[float, float]]] = []
    for path, (lat, lon) in _geodetic_points(m):
        if not -90.0 <= lat <= 90.0:
            problems.append(Problem(path, f"latitude {lat:g} is outside [-90, 90] ([lat, lon])"))
        elif not -180.0 <= lon <= 360.0:
            problems.append(Problem(path, f"longitude {lon:g} is outside [-180, 360] ([lat, lon])"))
        else:
            good.append((path, (lat, lon)))
    if good:
        o = m.origin
        origin = GeoOrigin(float(o.lat_deg), float(o.lon_deg), float(o.alt_m))
        ranges = origin.range_m([p[0] for _, p in good], [p[1] for _, p in good])
        limit_km = MAX_RANGE_M / 1000.0
        for (path, _), r in zip(good, ranges.tolist(), strict=True):
            if not r <= MAX_RANGE_M:
                problems.append(
                    Problem(
                        path,
                        f"{r / 1000.0:.0f} km from the origin; geodetic points must lie within "
                        f"{limit_km:.0f} km of it (the local frame is the tangent plane there)",
                    )
                )
    return problems


class ToLocal:
    """Point conversion for :func:`from_model`: identity for local files; for geodetic
    files [lat_deg, lon_deg] → (east, north) m about the origin (pymap3d, WGS-84)."""

    def __init__(self, m: ScenarioModel) -> None:
        self.origin: GeoOrigin | None = None
        if m.coordinates == "geodetic" and m.origin is not None:
            o = m.origin
            self.origin = GeoOrigin(float(o.lat_deg), float(o.lon_deg), float(o.alt_m))

    def point(self, p: tuple[float, float]) -> tuple[float, float]:
        if self.origin is None:
            return xy(p)
        return self.origin.point_to_local(float(p[0]), float(p[1]))

    def ring(self, pts: list[tuple[float, float]]) -> tuple[tuple[float, float], ...]:
        if self.origin is None or not pts:
            return tuple(xy(q) for q in pts)
        e, n, _ = self.origin.to_local([p[0] for p in pts], [p[1] for p in pts])
        return tuple((float(x), float(y)) for x, y in zip(e, n, strict=True))
