"""The simulator's only output: an immutable record of a mission.

A :class:`Trace` holds the sampled vehicle states (one row per UAV per tick), the events
in order, and the scenario and seed that produced them. Plots, metrics, reports and
exports read a trace (or a run directory written from one); nothing reaches back into
the simulator.

Determinism: two runs of the same scenario and seed give equal traces except for the
measured wall-clock fields, whose keys end in ``_ms`` (compute times of assignments
and plans). :meth:`Trace.fingerprint` leaves those out.
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import os
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from uavfleet.io.files import atomic_write_text
from uavfleet.sim.events import upgrade_event, upgrade_summary
from uavfleet.world import Scenario, natural_key

TRAJECTORY_HEADER = ("t_s", "uav", "x_m", "y_m", "heading_deg", "speed_mps")
BELIEVED_HEADER = ("t_s", "uav", "x_m", "y_m", "heading_deg")
"""``believed.csv``: what each UAV believed of itself (written only with navigation noise;
``trajectory.csv`` keeps the truth and its header, so readers of old runs are unaffected)."""


@dataclass(frozen=True)
class TraceEvent:
    """A fact that happened at ``t_s`` (s). ``type`` is a past-tense name such as
    ``TaskCompleted``; ``data`` holds the ids and values involved (JSON-serialisable)."""

    t_s: float
    type: str
    data: Mapping[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return {"t_s": round(self.t_s, 6), "type": self.type, **self.data}

    @staticmethod
    def from_json(obj: Mapping[str, Any]) -> TraceEvent:
        """The event of a ``to_json`` mapping; older names are mapped to today's
        (:func:`uavfleet.sim.events.upgrade_event`)."""
        data = {k: v for k, v in obj.items() if k not in ("t_s", "type")}
        type_, data = upgrade_event(str(obj["type"]), data)
        return TraceEvent(float(obj["t_s"]), type_, data)


@dataclass(frozen=True)
class Trace:
    """A whole mission.

    ``times``: (n,) tick times (s). ``uav_ids``: vehicle ids (sorted). ``states``:
    (n, m, 4) array of x (m), y (m), heading (rad, CCW from east), speed (m/s);
    ``alive``: (n, m) booleans (a lost UAV's rows after its loss are NaN and False).
    ``states`` is the truth. In wind, heading is the course over the ground and speed the
    ground speed. ``believed``: (n, m, 3) x (m), y (m), heading (rad) as each UAV believed
    them (its navigation solution), present only when navigation noise was on (None: the
    belief was the truth).
    """

    scenario: Scenario | None
    seed: int
    times: npt.NDArray[np.float64]
    uav_ids: tuple[str, ...]
    states: npt.NDArray[np.float64]
    alive: npt.NDArray[np.bool_]
    events: tuple[TraceEvent, ...]
    summary: Mapping[str, Any] = field(default_factory=dict)
    believed: npt.NDArray[np.float64] | None = None

    def events_of(self, *types: str) -> Iterator[TraceEvent]:
        return (e for e in self.events if e.type in types)

    def track(self, uav: str) -> npt.NDArray[np.float64]:
        """(n, 2) positions (m) of one UAV over time (NaN after it was lost)."""
        return self.states[:, self.uav_ids.index(uav), :2]

    def believed_track(self, uav: str) -> npt.NDArray[np.float64]:
        """(n, 2) positions (m) ``uav`` believed it was at (its true track without
        navigation noise)."""
        if self.believed is None:
            return self.track(uav)
        return self.believed[:, self.uav_ids.index(uav), :2]

    def at(self, t_s: float) -> int:
        """Index of the last tick at or before ``t_s``."""
        return max(0, int(np.searchsorted(self.times, t_s, side="right")) - 1)

    def fingerprint(self) -> str:
        """A hash of everything deterministic: states, events (minus ``*_ms`` fields)."""
        h = hashlib.sha256()
        h.update(np.ascontiguousarray(np.round(self.times, 9)).tobytes())
        h.update(np.ascontiguousarray(np.nan_to_num(np.round(self.states, 9), nan=1e300)).tobytes())
        h.update(",".join(self.uav_ids).encode())
        if self.believed is not None:  # absent in a perfect world: fingerprints of before
            b = np.nan_to_num(np.round(self.believed, 9), nan=1e300)
            h.update(np.ascontiguousarray(b).tobytes())
        for e in self.events:
            d = {k: v for k, v in e.to_json().items() if not k.endswith("_ms")}
            h.update(json.dumps(d, sort_keys=True, default=str).encode())
        return h.hexdigest()


# -- run directories ------------------------------------------------------------------------


def trajectory_rows(trace: Trace) -> Iterator[tuple[str, ...]]:
    for k, t in enumerate(trace.times):
        for j, uid in enumerate(trace.uav_ids):
            if not trace.alive[k, j]:
                continue
            x, y, h, v = trace.states[k, j]
            hd = math.degrees(h) % 360.0
            yield (f"{t:.3f}", uid, f"{x:.4f}", f"{y:.4f}", f"{hd:.3f}", f"{v:.4f}")


def believed_rows(trace: Trace) -> Iterator[tuple[str, ...]]:
    """``believed.csv`` rows (live UAVs only), like :func:`trajectory_rows`."""
    if trace.believed is None:
        return
    for k, t in enumerate(trace.times):
        for j, uid in enumerate(trace.uav_ids):
            if not trace.alive[k, j]:
                continue
            x, y, h = trace.believed[k, j]
            yield (f"{t:.3f}", uid, f"{x:.4f}", f"{y:.4f}", f"{math.degrees(h) % 360.0:.3f}")


def write_run(trace: Trace, out_dir: str | os.PathLike[str]) -> Path:
    """Write ``trajectory.csv``, ``events.jsonl``, ``summary.json`` and ``scenario.yaml``
    (and ``believed.csv`` when the trace has believed states) into ``out_dir`` (created). Each file is written to a temporary name and renamed."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    import io

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(TRAJECTORY_HEADER)
    w.writerows(trajectory_rows(trace))
    atomic_write_text(out / "trajectory.csv", buf.getvalue())
    if trace.believed is not None:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(BELIEVED_HEADER)
        w.writerows(believed_rows(trace))
        atomic_write_text(out / "believed.csv", buf.getvalue())
    elif (out / "believed.csv").exists():
        (out / "believed.csv").unlink()  # a previous run's, not this one's
    lines = [json.dumps(e.to_json(), sort_keys=False, default=_json_default) for e in trace.events]
    atomic_write_text(out / "events.jsonl", "\n".join(lines) + ("\n" if lines else ""))
    atomic_write_text(
        out / "summary.json", json.dumps(trace.summary, indent=2, default=_json_default) + "\n"
    )
    if trace.scenario is not None:
        import yaml

        from uavfleet.scenario import scenario_to_dict

        atomic_write_text(
            out / "scenario.yaml", yaml.safe_dump(scenario_to_dict(trace.scenario), sort_keys=False)
        )
    return out


def _json_default(o: object) -> object:
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, set | frozenset | tuple):
        return sorted(o) if isinstance(o, set | frozenset) else list(o)
    raise TypeError(f"not serialisable: {type(o).__name__}")


def read_run(run_dir: str | os.PathLike[str]) -> Trace:
    """Read a run directory written by :func:`write_run` back into a :class:`Trace`
    (one written before today's event and summary names reads in today's names)."""
    from uavfleet.errors import InputError

    d = Path(run_dir)
    traj = d / "trajectory.csv"
    if not traj.is_file():
        raise InputError(f"{d}: not a run directory (no trajectory.csv)")
    rows: list[Sequence[str]] = []
    with traj.open(encoding="utf-8", newline="") as f:
        reader = csv.reader(f)
        header = tuple(next(reader, ()))
        if header != TRAJECTORY_HEADER:
            raise InputError(f"{traj}: unexpected header {header}")
        rows = list(reader)
    times_sorted = sorted({float(r[0]) for r in rows})
    ids = sorted({r[1] for r in rows}, key=natural_key)  # uav2 before uav10, as simulated
    tindex = {t: k for k, t in enumerate(times_sorted)}
    states = np.full((len(times_sorted), len(ids), 4), np.nan)
    alive = np.zeros((len(times_sorted), len(ids)), dtype=bool)
    for r in rows:
        k, j = tindex[float(r[0])], ids.index(r[1])
        states[k, j] = (float(r[2]), float(r[3]), math.radians(float(r[4])), float(r[5]))
        alive[k, j] = True
    believed = None
    bel = d / "believed.csv"
    if bel.is_file():
        believed = np.full((len(times_sorted), len(ids), 3), np.nan)
        with bel.open(encoding="utf-8", newline="") as f:
            reader = csv.reader(f)
            header = tuple(next(reader, ()))
            if header != BELIEVED_HEADER:
                raise InputError(f"{bel}: unexpected header {header}")
            for r in reader:
                kk = tindex.get(float(r[0]))
                if kk is None or r[1] not in ids:
                    raise InputError(f"{bel}: row {r[:2]} has no row in trajectory.csv")
                believed[kk, ids.index(r[1])] = (
                    float(r[2]),
                    float(r[3]),
                    math.radians(float(r[4])),
                )
    events: list[TraceEvent] = []
    ev = d / "events.jsonl"
    if ev.is_file():
        for line in ev.read_text(encoding="utf-8").splitlines():
            if line.strip():
                events.append(TraceEvent.from_json(json.loads(line)))
    summary: dict[str, Any] = {}
    sm = d / "summary.json"
    if sm.is_file():
        summary = upgrade_summary(json.loads(sm.read_text(encoding="utf-8")))
    scenario = None
    sc = d / "scenario.yaml"
    if sc.is_file():
        from uavfleet.scenario import load_scenario

        scenario = load_scenario(sc)
    return Trace(
        scenario=scenario,
        seed=int(summary.get("seed", 0)),
        times=np.array(times_sorted),
        uav_ids=tuple(ids),
        states=states,
        alive=alive,
        events=tuple(events),
        summary=summary,
        believed=believed,
    )
