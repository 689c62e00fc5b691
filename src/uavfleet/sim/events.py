"""The event vocabulary of a trace: past-tense facts and the fields each carries.

Positions are [x_m, y_m] lists in the local east-north frame; polygons are lists of
such points. Keys ending in ``_ms`` are measured wall-clock times (not deterministic).

``NegotiationHeld`` (and ``TaskAssigned.negotiation``, the summary's ``negotiations`` and
``negotiation_ms``) records one run of the assignment layer, whichever assigner it is
(negotiation, hungarian, sequence): the paper's word, kept so that traces, summaries and
the golden runs stay readable across versions.
"""

from __future__ import annotations

MISSION_STARTED = "MissionStarted"  # uavs: [id], tasks: [id]
NEGOTIATION_HELD = "NegotiationHeld"  # k, trigger, rounds, messages, compute_ms, assignment {uav: task|None}, routes {uav: [task]}
TASK_ASSIGNED = "TaskAssigned"  # uav, task, cost_m, negotiation (k)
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
