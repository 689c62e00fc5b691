"""The JSBSim aircraft a scenario may name (``dynamics: jsbsim``, ``aircraft: NAME``) and
what follows from them, without importing JSBSim (validation runs without the extra).

A jsbsim UAV's turn radius comes from its aircraft, not from the file: our autopilot's turn
loop banks at most :data:`MAX_BANK_DEG`, so a level coordinated turn at airspeed ``V``
(m/s) has radius ``R = V² / (g tan φ_max)`` (m) and rate ``g tan φ_max / V`` (rad/s).

The speeds (m/s, true airspeed) are the ones the autopilot is tuned and tested for, inside
the range where JSBSim 1.3.3 trims the model in steady level flight at 1000 m (c172x trims
at 25–65 m/s, c172p at 30–65, J3Cub at 20–45).
"""

from __future__ import annotations

import importlib.util
import math
import os
from dataclasses import dataclass
from functools import cache

G = 9.80665  # m/s^2
MAX_BANK_DEG = 30.0
"""Bank limit (deg) of the autopilot's turn loop: it sets every jsbsim UAV's turn radius."""
CRUISE_ALTITUDE_M = 1000.0
"""Altitude (m above sea level) a scenario's jsbsim UAVs hold (the planner is 2-D)."""


@dataclass(frozen=True)
class AircraftType:
    """A shipped JSBSim model our autopilot flies: its name and airspeed range (m/s)."""

    name: str
    min_speed_mps: float
    max_speed_mps: float
    description: str


AIRCRAFT: dict[str, AircraftType] = {
    a.name: a
    for a in (
        AircraftType("c172x", 30.0, 60.0, "Cessna 172 (JSBSim's reference model)"),
        AircraftType("c172p", 35.0, 60.0, "Cessna 172P"),
        AircraftType("J3Cub", 22.0, 40.0, "Piper J-3 Cub"),
    )
}
"""The aircraft a scenario may name, by JSBSim model name (case as JSBSim spells it)."""


def turn_rate_rad_s(speed_mps: float, max_bank_deg: float = MAX_BANK_DEG) -> float:
    """Rate (rad/s) of a level coordinated turn at ``speed_mps`` (m/s) banking
    ``max_bank_deg`` (deg)."""
    return G * math.tan(math.radians(max_bank_deg)) / speed_mps


def turn_radius_m(speed_mps: float, max_bank_deg: float = MAX_BANK_DEG) -> float:
    """Radius (m) of that turn: ``V² / (g tan φ)``."""
    return speed_mps**2 / (G * math.tan(math.radians(max_bank_deg)))


@cache
def shipped() -> frozenset[str] | None:
    """Names of the aircraft the installed ``jsbsim`` package ships (a directory
    ``aircraft/NAME`` holding ``NAME.xml``), or ``None`` when it is not installed. Found
    on disk: JSBSim itself is not loaded."""
    spec = importlib.util.find_spec("jsbsim")
    if spec is None or not spec.submodule_search_locations:
        return None
    for root in spec.submodule_search_locations:
        d = os.path.join(root, "aircraft")
        if os.path.isdir(d):
            return frozenset(
                n for n in os.listdir(d) if os.path.isfile(os.path.join(d, n, f"{n}.xml"))
            )
    return frozenset()


def problem(name: str | None) -> str | None:
    """Why ``name`` cannot be a scenario's aircraft (``None``: it can)."""
    known = ", ".join(AIRCRAFT)
    if name is None:
        return f"required for dynamics: jsbsim (one of {known})"
    if name not in AIRCRAFT:
        have = shipped()
        if have is not None and name in have:
            return f"{name!r} ships with JSBSim but our autopilot is not tuned for it (use {known})"
        close = [a for a in AIRCRAFT if a.lower() == name.lower()]
        hint = f"; did you mean {close[0]!r}?" if close else ""
        return f"unknown aircraft {name!r} (known: {known}){hint}"
    have = shipped()
    if have is not None and name not in have:
        return f"the installed jsbsim package does not ship {name!r}"
    return None
