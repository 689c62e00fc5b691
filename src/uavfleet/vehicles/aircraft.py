"""The JSBSim aircraft a scenario may name (``dynamics: jsbsim``, ``aircraft: NAME``) and
what follows from them, without importing JSBSim (validation runs without the extra).

A jsbsim UAV's turn radius comes from its aircraft, not from the file: our autopilot's turn
loop banks at most :data:`MAX_BANK_DEG`, so a level coordinated turn at airspeed ``V``
(m/s) has radius ``R = V² / (g tan φ_max)`` (m) and rate ``g tan φ_max / V`` (rad/s).

The speeds (m/s, true airspeed) are the ones the autopilot is tuned and tested for, inside
the range where JSBSim 1.3.3 trims the model in steady level flight at 1000 m (c172x trims
at 25–65 m/s, c172p at 30–65, J3Cub at 20–45).

Tracking (the margin budget of a jsbsim UAV on flyable plans): plans use the radius of
:data:`MAX_BANK_DEG`, but the autopilot may bank up to :data:`BANK_AUTHORITY_DEG` to close
the cross-track error (a plan flown at the bank limit leaves no authority to catch up after
the roll-in); the arc tracker anticipates each change of curvature by
:data:`TRACKER_LEAD_S` (the roll-in) and closes the error over
:data:`TRACKER_LOOKAHEAD_R` turn radii. So flown, each aircraft keeps within
``AircraftType.tracking_r`` turn radii of its plan (the largest cross-track error measured
on arcs and on lines, rounded up: see ``benchmarks/flyable.py --tracking``), and its plans
keep that much beyond ``margin_m`` (:func:`planning_reserve_m`): the flown track then keeps
the margin itself.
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
BANK_AUTHORITY_DEG = 40.0
"""Bank limit (deg) of the autopilot's bank loop: 10° beyond the plans' to correct with."""
TRACKER_LEAD_S = 1.0
"""How early (s) the arc tracker's feed-forward anticipates a change of curvature."""
TRACKER_LOOKAHEAD_R = 0.5
"""The arc tracker's lookahead (turn radii) for a jsbsim UAV."""
CRUISE_ALTITUDE_M = 1000.0
"""Altitude (m above sea level) a scenario's jsbsim UAVs hold (the planner is 2-D)."""


@dataclass(frozen=True)
class AircraftType:
    """A shipped JSBSim model our autopilot flies: its name, airspeed range (m/s) and
    tracking bound ``tracking_r`` (turn radii: the cross-track error it keeps to on a
    flyable plan, its planning reserve)."""

    name: str
    min_speed_mps: float
    max_speed_mps: float
    description: str
    tracking_r: float


AIRCRAFT: dict[str, AircraftType] = {
    a.name: a
    for a in (
        AircraftType("c172x", 30.0, 60.0, "Cessna 172 (JSBSim's reference model)", 0.06),
        AircraftType("c172p", 35.0, 60.0, "Cessna 172P", 0.06),
        AircraftType("J3Cub", 22.0, 40.0, "Piper J-3 Cub", 0.08),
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


def planning_reserve_m(aircraft: str | None, turn_radius_m: float) -> float:
    """How far (m) beyond ``margin_m`` the flyable plans of a jsbsim UAV flying
    ``aircraft`` with turn radius ``turn_radius_m`` (m) keep from obstacles: its tracking
    bound, ``tracking_r * turn_radius_m``; 0 for no (or an unknown) aircraft."""
    t = AIRCRAFT.get(aircraft) if aircraft is not None else None
    return 0.0 if t is None else t.tracking_r * turn_radius_m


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
