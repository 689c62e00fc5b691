"""Conversions between geodetic coordinates (WGS-84) and the core's local east-north frame.

The core works in metres in a local tangent plane (east, north, up) about a
:class:`GeoOrigin`; latitude/longitude exist only at the edges (zone files, MAVLink,
QGroundControl plans). The conversions are pymap3d's ``geodetic2enu`` / ``enu2geodetic``
(exact ellipsoidal transforms, not a flat-earth approximation) and accept scalars or
numpy arrays of any matching shape.

Needs the ``geo`` extra (pymap3d).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uavfleet.errors import InputError, require
from uavfleet.world import Origin

FloatArray = NDArray[np.float64]

MAX_RANGE_M = 1_000_000.0
"""How far (m, straight line) a geodetic point may lie from the origin of a local frame.
The frame is the tangent plane at the origin: at 1000 km its horizontal distances are
0.4 % short and a point sits 78 km below the plane; a point on the far side of the earth
would be projected onto a near one. Callers reject points beyond this range."""


def _pymap3d() -> Any:
    return require("pymap3d", "geo")


@dataclass(frozen=True)
class GeoOrigin(Origin):
    """The geodetic point at which the local frame's (0, 0, 0) sits: the scenario's
    :class:`~uavfleet.world.Origin` (one origin type), checked and with the conversions.

    ``lat_deg`` / ``lon_deg``: WGS-84 latitude and longitude (degrees, north and east
    positive); ``alt_m``: ellipsoidal height (m). Local x is east, y is north, z is up.
    """

    @classmethod
    def of(cls, origin: Origin) -> GeoOrigin:
        """The checked geodetic view of a scenario's ``origin``."""
        return (
            origin if isinstance(origin, cls) else cls(origin.lat_deg, origin.lon_deg, origin.alt_m)
        )

    def __post_init__(self) -> None:
        problems = []
        for name in ("lat_deg", "lon_deg", "alt_m"):
            v = getattr(self, name)
            if not isinstance(v, int | float) or not math.isfinite(v):
                problems.append(f"origin.{name}: must be a finite number, got {v!r}")
        if not problems:
            if not -90.0 <= self.lat_deg <= 90.0:
                problems.append(f"origin.lat_deg: {self.lat_deg} is outside [-90, 90]")
            if not -180.0 <= self.lon_deg <= 360.0:
                problems.append(f"origin.lon_deg: {self.lon_deg} is outside [-180, 360]")
        if problems:
            raise InputError("; ".join(problems))

    @classmethod
    def parse(cls, text: str) -> GeoOrigin:
        """Parse ``"LAT,LON"`` or ``"LAT,LON,ALT"`` (degrees, degrees, metres)."""
        parts = [p.strip() for p in text.split(",")]
        if len(parts) not in (2, 3):
            raise InputError(f"origin: expected LAT,LON or LAT,LON,ALT, got {text!r}")
        try:
            values = [float(p) for p in parts]
        except ValueError:
            raise InputError(f"origin: not a number in {text!r}") from None
        return cls(*values)

    def to_dict(self) -> dict[str, float]:
        return {"lat_deg": self.lat_deg, "lon_deg": self.lon_deg, "alt_m": self.alt_m}

    def to_local(
        self, lat_deg: ArrayLike, lon_deg: ArrayLike, alt_m: ArrayLike | None = None
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Geodetic (deg, deg, m ellipsoidal) → local (east, north, up) in metres."""
        lat = np.asarray(lat_deg, dtype=float)
        lon = np.asarray(lon_deg, dtype=float)
        alt = np.full_like(lat, self.alt_m) if alt_m is None else np.asarray(alt_m, dtype=float)
        e, n, u = _pymap3d().geodetic2enu(lat, lon, alt, self.lat_deg, self.lon_deg, self.alt_m)
        return np.asarray(e, float), np.asarray(n, float), np.asarray(u, float)

    def to_geodetic(
        self, east_m: ArrayLike, north_m: ArrayLike, up_m: ArrayLike | None = None
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Local (east, north, up) in metres → geodetic (lat deg, lon deg, alt m ellipsoidal).

        Longitudes come back in [-180, 180).
        """
        e = np.asarray(east_m, dtype=float)
        n = np.asarray(north_m, dtype=float)
        u = np.zeros_like(e) if up_m is None else np.asarray(up_m, dtype=float)
        lat, lon, alt = _pymap3d().enu2geodetic(e, n, u, self.lat_deg, self.lon_deg, self.alt_m)
        lon = (np.asarray(lon, float) + 180.0) % 360.0 - 180.0
        return np.asarray(lat, float), lon, np.asarray(alt, float)

    def range_m(self, lat_deg: ArrayLike, lon_deg: ArrayLike) -> FloatArray:
        """Straight-line distance (m) from the origin to each geodetic point (deg) at the
        origin's height: the norm of its (east, north, up) vector, so a point on the far
        side of the earth is about 12 700 km away even though its east/north are small."""
        e, n, u = self.to_local(lat_deg, lon_deg)
        return np.asarray(np.sqrt(e * e + n * n + u * u), float)

    def point_to_local(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        """One geodetic point (deg) → local (east, north) in metres, at the origin's height."""
        e, n, _ = self.to_local(lat_deg, lon_deg)
        return float(e), float(n)

    def point_to_geodetic(self, east_m: float, north_m: float) -> tuple[float, float]:
        """One local point (m) → (lat_deg, lon_deg), at the origin's height."""
        lat, lon, _ = self.to_geodetic(east_m, north_m)
        return float(lat), float(lon)
