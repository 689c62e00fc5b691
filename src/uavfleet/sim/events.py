"""The event vocabulary of a trace: past-tense facts and the fields each carries.

Positions are [x_m, y_m] lists in the local east-north frame; polygons are lists of
such points. Keys ending in ``_ms`` are measured wall-clock times (not deterministic).

``AssignmentHeld`` (and ``TaskAssigned.assignment``, the summary's ``assignments`` and
``assignment_ms``) records one run of the assignment layer, whichever assigner it is
(negotiation, hungarian, sequence). Runs written before these names were made
assigner-neutral say ``NegotiationHeld``, ``TaskAssigned.negotiation``, ``negotiations`` and
``negotiation_ms``; :func:`upgrade_event` and :func:`upgrade_summary` map them on read.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

MISSION_STARTED = "MissionStarted"  # uavs: [id], tasks: [id]
ASSIGNMENT_HELD = "AssignmentHeld"  # k, trigger, rounds, messages, compute_ms, assignment {uav: task|None}, routes {uav: [task]}
TASK_ASSIGNED = "TaskAssigned"  # uav, task, cost_m, assignment (k)
PATH_PLANNED = "PathPlanned"  # uav, task, status, path [[x, y]], length_m, compute_ms, reason; a flyable plan: status found, planner flyable, lower_bound_m, path its arcs as chords; a fixed-wing falling back to a polyline: flyable (why)
TASK_COMPLETED = "TaskCompleted"  # uav, task
TASK_ADDED = "TaskAdded"  # task, position, task_type
TASK_UNREACHABLE = "TaskUnreachable"  # task, uav (or null: for every UAV), reason
OBSTACLE_APPEARED = "ObstacleAppeared"  # obstacle, polygon, velocity_mps
OBSTACLE_DETECTED = "ObstacleDetected"  # obstacle, uav, polygon (at detection), moving
UAV_LOST = "UAVLost"  # uav, task (the task it held, or null)
OBSTACLE_INTRUSION = "ObstacleIntrusion"  # uav, obstacle, position
SEPARATION_LOST = "SeparationLost"  # uavs [a, b], distance_m
MISSION_FINISHED = "MissionFinished"  # outcome (completed | incomplete), tasks_completed, tasks_unreachable [id], orders {uav: loiter | hover}
MISSION_COMPLETED = (
    "MissionCompleted"  # makespan_s (after MissionFinished, when every task was done)
)
MARGIN_BREACHED = "MarginBreached"  # uav, obstacle, clearance_m, margin_m, position (flown closer than the margin)
MISSION_TIMED_OUT = "MissionTimedOut"  # t_max_s, tasks_open [id]
UAV_REJOINED = "UAVRejoined"  # uav (a lost UAV heard again; it is renegotiated)
MISSION_STOPPED = "MissionStopped"  # reason (ended from outside, e.g. Ctrl-C)

# Names of runs written before the names were assigner-neutral: old -> new.
LEGACY_TYPES: Mapping[str, str] = {"NegotiationHeld": ASSIGNMENT_HELD}
LEGACY_FIELDS: Mapping[str, Mapping[str, str]] = {TASK_ASSIGNED: {"negotiation": "assignment"}}
LEGACY_SUMMARY_KEYS: Mapping[str, str] = {
    "negotiations": "assignments",
    "negotiation_ms": "assignment_ms",
}


def upgrade_event(type_: str, data: Mapping[str, Any]) -> tuple[str, dict[str, Any]]:
    """``(type, data)`` of an event as read from a file, in today's names (fields keep
    their order; a field already under its new name wins over its old one)."""
    t = LEGACY_TYPES.get(type_, type_)
    renames = LEGACY_FIELDS.get(t, {})
    out: dict[str, Any] = {}
    for k, v in data.items():
        new = renames.get(k, k)
        if new != k and new in data:
            continue
        out[new] = v
    return t, out


def upgrade_summary(summary: Mapping[str, Any]) -> dict[str, Any]:
    """A ``summary.json`` mapping in today's key names, key order kept."""
    return {
        LEGACY_SUMMARY_KEYS.get(k, k): v
        for k, v in summary.items()
        if not (k in LEGACY_SUMMARY_KEYS and LEGACY_SUMMARY_KEYS[k] in summary)
    }
