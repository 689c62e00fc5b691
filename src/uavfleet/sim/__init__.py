"""Mission simulation: one event queue, vehicles, and the trace it produces."""

from uavfleet.sim.clock import Clock, SimClock, WallClock
from uavfleet.sim.engine import Simulator, simulate
from uavfleet.sim.trace import Trace, TraceEvent, read_run, write_run

__all__ = [
    "Clock",
    "SimClock",
    "Simulator",
    "Trace",
    "TraceEvent",
    "WallClock",
    "read_run",
    "simulate",
    "write_run",
]
