"""Batch campaigns (many scenarios x seeds x assigners) on a dask.distributed cluster.

A campaign file (YAML or JSON, validated with pydantic; problems are reported as a
:class:`~uavfleet.errors.ScenarioError` with field paths such as ``runs[2].seeds``)::

    name: example
    pictures: false            # write mission.png into each run directory
    runs:
      - scenario: paper_simulation.yaml      # relative to the campaign file
        seeds: [1, 2]
        algorithms: [negotiation, hungarian]  # assignment.algorithm overrides
        overrides: {sim.t_max_s: 200}         # dotted scenario keys
      - generate: {uavs: 3, tasks: 6, obstacles: 4, popups: 1, seed: 7}
        seeds: {count: 500}                  # seeds 0..499; {start: 100, count: 500}: 100..599

Each entry expands into one run per (seed, algorithm), at most :data:`MAX_RUNS` in all; a
run's id is ``<entry id or scenario name>-s<seed>[-<algorithm>]``. :func:`run_campaign`
submits the runs in batches (one dask task per batch, runs of one scenario source
together); a worker builds each scenario once, then simulates each run and writes
``out_dir/<run id>/`` (see :func:`uavfleet.api.write_outputs`) and returns its row. A run
that raises is recorded as ``failed`` with its error; the campaign carries on. Results are
deterministic per run (same spec, same rows, whatever the batching and the workers) except
``assignment_ms_max`` and ``wall_s``. ``success``: every task done, no intrusion into a
known obstacle, no separation breach (``min_separation_m >= separation_m``);
``report.html`` (see :mod:`uavfleet.viz.campaign_report`) shows success rates and
distributions per group. Each row carries the disturbances in effect (the scenario's
``environment:``): ``wind_mps``, ``gust_mps``, ``position_sigma_m``, ``comms_loss``, and the
assignment messages the run sent and lost (``messages``, ``messages_lost``).

Before anything runs, :func:`check_campaign` (called by :func:`load_campaign` and
:func:`run_campaign`) builds and validates every distinct scenario x overrides x assigner,
and names a problem by the campaign file's field (``runs[1].overrides.environment.wind.
speed_mps: ...``): a bad campaign starts no cluster and writes nothing.

Why one module (about 850 lines): the campaign file's schema, its check, its expansion
into runs, the batches, one run's execution on a worker and the result table are one
pipeline over the same :class:`RunSpec` rows and row layout (:data:`CSV_HEADER`); the check
builds scenarios exactly as the workers do (:func:`build_scenario`), and the drawing of
the report is already apart (viz). A split at the spec / execution seam is the next step
if it grows.
"""

from __future__ import annotations

import csv
import dataclasses
import importlib
import io
import json
import logging
import math
import os
import re
import statistics
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    Strict,
    Tag,
    ValidationError,
    field_validator,
    model_validator,
)

from uavfleet.errors import InputError, Problem, ScenarioError
from uavfleet.geometry import DEFAULT_MARGIN_M
from uavfleet.scenario.schema import Bool, Int, Num
from uavfleet.scenario.validate import (
    COORD_MAX_M,
    LENGTH_MAX_M,
    MAX_TASKS,
    MAX_UAVS,
    MAX_ZONES,
    SPEED_MAX_MPS,
)

__all__ = [
    "CSV_HEADER",
    "CampaignResult",
    "CampaignSpec",
    "RunSpec",
    "check_campaign",
    "execute_run",
    "load_campaign",
    "parse_campaign",
    "run_campaign",
    "summary_table",
]

CSV_HEADER = (
    "id",
    "scenario",
    "seed",
    "algorithm",
    "status",
    "tasks_completed",
    "tasks_total",
    "makespan_s",
    "min_separation_m",
    "separation_m",
    "min_clearance_m",
    "intrusions",
    "margin_breaches",
    "success",
    "assignment_ms_max",
    "wind_mps",
    "gust_mps",
    "position_sigma_m",
    "comms_loss",
    "messages_lost",
    "messages",
    "wall_s",
    "error",
)

MAX_RUNS = 100_000
"""Most runs a campaign expands to (entries x seeds x algorithms)."""
MAX_OVERRIDES = 1000
"""Most override keys of one entry."""

ProgressFn = Callable[[int, int, Mapping[str, Any]], None]
"""Called as ``progress(done, total, row)`` after each run completes (in any order)."""


# -- the file schema (pydantic, at the edge) --------------------------------------------


_Seed = Annotated[int, Strict(), Field(ge=0, le=2**63 - 1)]
_Kind = Literal["fixed_wing", "multirotor"]  # = VehicleKind's values (tested)


class _GenerateModel(BaseModel):
    """``generate:`` arguments of :func:`uavfleet.scenario.generate.generate_scenario`,
    with its bounds (so that a bad entry fails the whole spec up front, not its runs)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    uavs: Int = Field(3, ge=1, le=MAX_UAVS)
    tasks: Int = Field(10, ge=0, le=MAX_TASKS)
    obstacles: Int = Field(10, ge=0, le=MAX_ZONES)
    popups: Int = Field(0, ge=0, le=MAX_ZONES)
    seed: _Seed = 0
    area: tuple[Num, Num, Num, Num] | None = None
    margin: Num = Field(DEFAULT_MARGIN_M, gt=0, le=LENGTH_MAX_M)
    kind: _Kind = "fixed_wing"
    speed_mps: Num = Field(5.0, gt=0, le=SPEED_MAX_MPS)
    moving_fraction: Num = Field(0.25, ge=0, le=1)
    fair: Bool = True
    name: str | None = None

    @model_validator(mode="after")
    def _area(self) -> _GenerateModel:
        a = self.area
        if a is not None:
            if not all(abs(v) <= COORD_MAX_M for v in a):
                raise ValueError(f"area: must lie within ±{COORD_MAX_M:g} m")
            if not (a[0] < a[2] and a[1] < a[3]):
                raise ValueError("area: expected [xmin, ymin, xmax, ymax] with min < max")
        if self.obstacles + self.popups > MAX_ZONES:
            raise ValueError(f"obstacles + popups: at most {MAX_ZONES}")
        return self


class _SeedRangeModel(BaseModel):
    """``seeds: {count: N}`` or ``{start: S, count: N}``: the seeds S, S+1, ..., S+N-1."""

    model_config = ConfigDict(extra="forbid")
    count: Int = Field(ge=1, le=MAX_RUNS)
    start: _Seed = 0

    @model_validator(mode="after")
    def _fits(self) -> _SeedRangeModel:
        if self.start + self.count - 1 > 2**63 - 1:
            raise ValueError("start + count - 1: the last seed must be at most 2**63 - 1")
        return self

    def seeds(self) -> list[int]:
        return list(range(self.start, self.start + self.count))


def _seeds_kind(v: Any) -> str:
    return "range" if isinstance(v, Mapping | _SeedRangeModel) else "list"


_Seeds = Annotated[
    Annotated[list[_Seed], Field(min_length=1, max_length=MAX_RUNS), Tag("list")]
    | Annotated[_SeedRangeModel, Tag("range")],
    Discriminator(_seeds_kind),
]
_SEEDS_TAGS = ("list", "range")


_OVERRIDE_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*){0,15}")


class _EntryModel(BaseModel):
    model_config = ConfigDict(extra="forbid")
    id: str | None = Field(None, min_length=1, pattern=r"^[A-Za-z0-9_.-]+$")
    scenario: str | None = Field(None, min_length=1)
    generate: _GenerateModel | None = None
    seeds: _Seeds = Field(default_factory=lambda: [0])
    algorithms: list[str] | None = Field(None, min_length=1)
    overrides: dict[str, Any] = Field(default_factory=dict, max_length=MAX_OVERRIDES)

    @model_validator(mode="after")
    def _one_source(self) -> _EntryModel:
        if (self.scenario is None) == (self.generate is None):
            raise ValueError("give exactly one of 'scenario' (a file) or 'generate'")
        return self

    @field_validator("overrides")
    @classmethod
    def _override_keys(cls, v: dict[str, Any]) -> dict[str, Any]:
        for key in v:
            if not _OVERRIDE_KEY.fullmatch(key):
                raise ValueError(
                    f"key {key!r}: expected dotted field names (sim.t_max_s, environment.wind)"
                )
        for key in v:  # 'environment' and 'environment.wind': which one wins?
            parts = key.split(".")
            for k in range(1, len(parts)):
                outer = ".".join(parts[:k])
                if outer in v:
                    raise ValueError(f"key {key!r} lies inside key {outer!r}: give one of them")
        return v

    def seed_list(self) -> list[int]:
        return self.seeds.seeds() if isinstance(self.seeds, _SeedRangeModel) else self.seeds


class _CampaignModel(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str = "campaign"
    pictures: bool = False
    runs: list[_EntryModel] = Field(min_length=1, max_length=MAX_RUNS)


# -- validated values -------------------------------------------------------------------


@dataclass(frozen=True)
class RunSpec:
    """One run: a scenario source (``scenario`` file path, absolute or relative to the
    working directory, or ``generate`` arguments), a simulation seed and dotted
    scenario ``overrides`` (``assignment.algorithm`` among them)."""

    id: str
    seed: int
    scenario: str | None = None
    generate: Mapping[str, Any] | None = None
    overrides: Mapping[str, Any] = field(default_factory=dict)
    label: str = ""
    entry: int = 0
    """Index of the campaign file's ``runs`` entry the run comes from (for messages)."""
    algorithm_index: int | None = None
    """Index of the run's assigner in its entry's ``algorithms`` (None: not from there)."""

    @property
    def algorithm(self) -> str | None:
        a = self.overrides.get("assignment.algorithm")
        return None if a is None else str(a)


@dataclass(frozen=True)
class CampaignSpec:
    name: str
    runs: tuple[RunSpec, ...]
    pictures: bool = False
    checked: bool = False
    """True once :func:`check_campaign` built and validated every scenario of the runs."""


def _loc(loc: Sequence[int | str]) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _known_assigners() -> list[str]:
    import uavfleet.assignment  # noqa: F401  (registers the built-in assigners)
    from uavfleet.assignment.base import ASSIGNERS

    return ASSIGNERS.names()


def parse_campaign(
    data: Any, *, base_dir: str | os.PathLike[str] = ".", source: str | None = None
) -> CampaignSpec:
    """Validate a campaign mapping; scenario paths are resolved against ``base_dir``.

    Scenario files are not opened here: :func:`check_campaign` builds the runs'
    scenarios (:func:`load_campaign` and :func:`run_campaign` call it)."""
    if not isinstance(data, Mapping):
        got = type(data).__name__
        raise ScenarioError([Problem("", f"expected a mapping of keys, got a {got}")], source)
    try:
        model = _CampaignModel.model_validate(dict(data))
    except ValidationError as exc:
        bad: list[Problem] = []
        for err in exc.errors():
            msg = err["msg"].removeprefix("Value error, ")
            if err["type"] == "extra_forbidden":
                msg = "unknown field"
            elif "input" in err and err["type"] not in ("missing", "value_error"):
                got = repr(err["input"])
                msg += f", got {got if len(got) <= 40 else got[:37] + '...'}"
            loc = tuple(err["loc"])
            if len(loc) > 3 and loc[2] == "seeds" and loc[3] in _SEEDS_TAGS:
                loc = loc[:3] + loc[4:]  # the union's branch is no field of the file
            bad.append(Problem(_loc(loc), msg))
        raise ScenarioError(bad, source) from None
    known = _known_assigners()
    problems: list[Problem] = []
    total = sum(
        (e.seeds.count if isinstance(e.seeds, _SeedRangeModel) else len(e.seeds))
        * len(e.algorithms or [None])
        for e in model.runs
    )
    if total > MAX_RUNS:  # before expanding them
        raise ScenarioError(
            [Problem("runs", f"too many: {total} runs, at most {MAX_RUNS}")], source
        )
    runs: list[RunSpec] = []
    base = Path(base_dir)
    for i, e in enumerate(model.runs):
        for j, a in enumerate(e.algorithms or []):
            if a not in known:
                problems.append(
                    Problem(
                        f"runs[{i}].algorithms[{j}]",
                        f"unknown assigner {a!r} (known: {', '.join(known)})",
                    )
                )
        if "assignment.algorithm" in e.overrides and e.algorithms:
            problems.append(
                Problem(
                    f"runs[{i}].overrides",
                    "give assignment.algorithm here or 'algorithms', not both",
                )
            )
        if e.scenario is not None:
            path = Path(e.scenario)
            scen: str | None = str(path if path.is_absolute() else base / path)
            stem = e.id or path.stem
            gen: dict[str, Any] | None = None
        else:
            assert e.generate is not None
            scen = None
            gen = e.generate.model_dump()
            g = e.generate
            stem = e.id or f"gen-u{g.uavs}-t{g.tasks}-o{g.obstacles}-p{g.popups}-g{g.seed}"
        for seed in e.seed_list():
            algs: list[str | None] = list(e.algorithms) if e.algorithms else [None]
            for j, alg in enumerate(algs):
                ov = dict(e.overrides)
                if alg is not None:
                    ov["assignment.algorithm"] = alg
                rid = f"{stem}-s{seed}" + (f"-{alg}" if alg is not None else "")
                label = e.scenario or stem
                aj = None if alg is None else j
                runs.append(RunSpec(rid, seed, scen, gen, ov, label, entry=i, algorithm_index=aj))
    if len(runs) > MAX_RUNS:
        problems.append(Problem("runs", f"too many: {len(runs)} runs, at most {MAX_RUNS}"))
    seen: dict[str, int] = {}
    for r in runs:
        seen[r.id] = seen.get(r.id, 0) + 1
    for rid, n in seen.items():
        if n > 1:
            problems.append(Problem("runs", f"run id {rid!r} occurs {n} times (give 'id')"))
    if problems:
        raise ScenarioError(problems, source)
    return CampaignSpec(model.name, tuple(runs), model.pictures)


def load_campaign(path: str | os.PathLike[str], *, check: bool = True) -> CampaignSpec:
    """Read and validate a campaign file (YAML or JSON); with ``check``, every scenario
    its runs fly too (:func:`check_campaign`), so that a bad override fails here, before
    any run, rather than in each of its runs."""
    from uavfleet.scenario.read import read_data

    data, _text, _json = read_data(path)
    spec = parse_campaign(data, base_dir=Path(path).resolve().parent, source=str(path))
    return check_campaign(spec, str(path)) if check else spec


# -- one run (executed on a worker) -----------------------------------------------------


def _apply_overrides(data: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """A copy of ``data`` with the dotted ``overrides`` set (the mappings on each key's
    path are copied, never changed in place: ``data`` may be a cached file's)."""
    out = dict(data)
    for key, value in overrides.items():
        parts = key.split(".")
        node = out
        for p in parts[:-1]:
            nxt = node.get(p)
            nxt = dict(nxt) if isinstance(nxt, Mapping) else {}
            node[p] = nxt
            node = nxt
        node[parts[-1]] = value
    return out


def build_scenario(run: RunSpec, *, data: Any = None, fair: bool = True) -> Any:
    """The run's :class:`~uavfleet.world.Scenario` (file or generator, then overrides),
    validated with its algorithm names. ``data``: the scenario file's contents when already
    read; ``fair=False`` leaves a generated scenario's pop-up times as drawn (settling them
    by :func:`~uavfleet.sim.fairness.fair_popups` simulates the mission, and changes no
    field that validation looks at)."""
    from uavfleet.api import parse_scenario
    from uavfleet.scenario import scenario_to_dict
    from uavfleet.scenario.read import read_data

    if run.scenario is not None:
        if data is None:
            data, _text, _json = read_data(run.scenario)
        if not isinstance(data, Mapping) or not run.overrides:
            return parse_scenario(data, source=run.scenario)
        return parse_scenario(_apply_overrides(data, run.overrides), source=run.scenario)
    from uavfleet.scenario.generate import generate_scenario

    g = dict(run.generate or {})
    fair = bool(g.pop("fair", True)) and fair
    s = generate_scenario(
        g.pop("uavs"), g.pop("tasks"), g.pop("obstacles"), g.pop("popups"), g.pop("seed"), **g
    )
    if fair and s.popups:
        from uavfleet.sim.fairness import fair_popups

        s = fair_popups(s, seed=int((run.generate or {}).get("seed", 0)))
    if not run.overrides:
        return s
    return parse_scenario(_apply_overrides(scenario_to_dict(s), run.overrides), source=run.id)


def _override_key_of(path: str, overrides: Mapping[str, Any]) -> str | None:
    """The override key that set the field at ``path`` (or a mapping above it), if any."""
    for key in overrides:
        if path == key or path.startswith((key + ".", key + "[")):
            return key
    return None


def _located(run: RunSpec, exc: ScenarioError) -> list[Problem]:
    """``exc``'s problems as fields of the campaign file: ``runs[i].overrides.<field>``
    for a field an override set, ``runs[i].algorithms[j]`` for the assigner, else the
    entry's scenario (``runs[i].scenario: <file>: <field>: ...``) or ``runs[i].generate``."""
    i = run.entry
    out: list[Problem] = []
    for p in exc.problems or (Problem("", str(exc)),):
        key = _override_key_of(p.path, run.overrides) if p.path else None
        shown = p.where or p.path
        if key == "assignment.algorithm" and run.algorithm_index is not None:
            out.append(Problem(f"runs[{i}].algorithms[{run.algorithm_index}]", p.message))
        elif key is not None:
            out.append(Problem(f"runs[{i}].overrides.{shown}", p.message))
        elif run.scenario is not None:
            out.append(Problem(f"runs[{i}].scenario", f"{run.label}: {p}"))
        else:
            out.append(Problem(f"runs[{i}].generate", str(p)))
    return out


def check_campaign(spec: CampaignSpec, source: str | None = None) -> CampaignSpec:
    """Build and validate every distinct scenario the campaign flies (each entry's source
    with its overrides, for each assigner) before any run starts; a
    :class:`~uavfleet.errors.ScenarioError` lists every problem as a field of the campaign
    file (see :func:`_located`). Each scenario file is read once. Returns ``spec`` marked
    checked (:func:`run_campaign` then does not check it again).

    Cost: one scenario build per entry and assigner (tens of milliseconds for the paper's
    scenarios), far less than a run; a generated scenario's pop-up times are not settled
    here (see :func:`build_scenario`)."""
    from uavfleet.scenario.read import read_data

    files: dict[str, Any] = {}
    seen: set[str] = set()
    problems: list[Problem] = []
    shown: set[str] = set()
    for run in spec.runs:
        key = json.dumps(
            [run.entry, run.scenario, run.generate, run.overrides], sort_keys=True, default=repr
        )
        if key in seen:
            continue
        seen.add(key)
        try:
            data = None
            if run.scenario is not None:
                if run.scenario not in files:
                    try:
                        files[run.scenario] = read_data(run.scenario)[0]
                    except ScenarioError as exc:
                        files[run.scenario] = exc
                data = files[run.scenario]
                if isinstance(data, ScenarioError):
                    raise data
            build_scenario(run, data=data, fair=False)
        except (ScenarioError, InputError, ValueError) as exc:
            err = exc if isinstance(exc, ScenarioError) else ScenarioError([Problem("", str(exc))])
            for p in _located(run, err):
                if str(p) not in shown:
                    shown.add(str(p))
                    problems.append(p)
    if problems:
        raise ScenarioError(problems, source)
    return dataclasses.replace(spec, checked=True)


def disturbances(scenario: Any) -> dict[str, float]:
    """The run's disturbances in effect (its ``environment:``; zeros for a perfect world):
    steady wind (m/s), gust standard deviation (m/s), navigation position sigma (m) and the
    probability that a message is lost."""
    env = getattr(scenario, "environment", None)
    wind, nav, comms = (getattr(env, k, None) for k in ("wind", "navigation", "comms"))
    return {
        "wind_mps": float(getattr(wind, "speed_mps", 0.0)),
        "gust_mps": float(getattr(wind, "gust_mps", 0.0)),
        "position_sigma_m": float(getattr(nav, "position_sigma_m", 0.0)),
        "comms_loss": float(getattr(comms, "loss", 0.0)),
    }


def comms_figures(events: Sequence[Any]) -> dict[str, int]:
    """Assignment messages sent and lost over the run (its ``AssignmentHeld`` events)."""
    sent = lost = 0
    for e in events:
        c = e.data.get("comms") if e.type == "AssignmentHeld" else None
        if c:
            sent += int(c.get("messages", 0))
            lost += int(c.get("lost", 0))
    return {"messages": sent, "messages_lost": lost}


def execute_run(
    run: RunSpec, out_dir: str, pictures: bool = False, scenario: Any = None
) -> dict[str, Any]:
    """Simulate one run, write ``out_dir/<run id>/`` and return its CSV row (never raises
    for a failing run: the row then has ``status: failed`` and ``error``). ``scenario``:
    the run's scenario when already built (:func:`execute_batch`)."""
    t0 = time.perf_counter()
    row: dict[str, Any] = {
        "id": run.id,
        "scenario": run.label,
        "seed": run.seed,
        "algorithm": run.algorithm or "",
    }
    try:
        from uavfleet import api

        scenario = scenario if scenario is not None else build_scenario(run)
        row["algorithm"] = scenario.assignment.algorithm
        row.update(disturbances(scenario))
        trace = api.simulate(scenario, seed=run.seed)
        row.update(comms_figures(trace.events))
        api.write_outputs(trace, Path(out_dir) / run.id, picture=pictures)
        s = trace.summary
        row.update(
            status="ok",
            tasks_completed=s.get("tasks_completed"),
            tasks_total=s.get("tasks_total"),
            makespan_s=s.get("makespan_s"),
            min_separation_m=s.get("min_separation_m"),
            separation_m=s.get("separation_m"),
            min_clearance_m=s.get("min_obstacle_clearance_m"),
            intrusions=s.get("obstacle_intrusions"),
            margin_breaches=s.get("margin_breaches"),
            assignment_ms_max=(s.get("assignment_ms") or {}).get("max"),
            error="",
        )
        sep, need = row["min_separation_m"], row["separation_m"]
        row["success"] = bool(
            row["tasks_completed"] == row["tasks_total"]
            and not row["intrusions"]
            and (sep is None or need is None or sep >= need)
        )
    except Exception as exc:  # a failing run is a result, not a crash of the campaign
        row.update(status="failed", success=False, error=f"{type(exc).__name__}: {exc}")
    row["wall_s"] = round(time.perf_counter() - t0, 4)
    return {k: row.get(k) for k in CSV_HEADER}


def _source_key(run: RunSpec) -> str | None:
    """What the run's scenario is built from (None: not cacheable). A file's key includes
    its size and modification time, so an edited file is read again."""
    src: Any = None
    if run.scenario is not None:
        try:
            st = os.stat(run.scenario)
        except OSError:
            return None
        src = [run.scenario, st.st_size, st.st_mtime_ns]
    try:
        return json.dumps([src, run.generate, run.overrides], sort_keys=True, default=str)
    except (TypeError, ValueError):
        return None


_SCENARIOS: dict[str, Any] = {}
_SCENARIOS_MAX = 32  # scenarios kept per worker process


def _cached_scenario(run: RunSpec) -> Any:
    """The run's scenario, built once per worker process (:func:`build_scenario` is
    deterministic: the same source gives the same frozen Scenario)."""
    key = _source_key(run)
    if key is None:
        return build_scenario(run)
    hit = _SCENARIOS.pop(key, None)
    if hit is None:
        hit = build_scenario(run)
    _SCENARIOS[key] = hit  # most recently used last
    while len(_SCENARIOS) > _SCENARIOS_MAX:
        del _SCENARIOS[next(iter(_SCENARIOS))]
    return hit


def execute_batch(
    runs: Sequence[RunSpec], out_dir: str, pictures: bool = False
) -> list[dict[str, Any]]:
    """:func:`execute_run` for each of ``runs`` (one dask task), each scenario built once."""
    rows = []
    for run in runs:
        try:
            scenario = _cached_scenario(run)
        except Exception:  # its own row says why (execute_run builds it again and fails)
            scenario = None
        rows.append(execute_run(run, out_dir, pictures, scenario=scenario))
    return rows


def batches(runs: Sequence[RunSpec], size: int) -> list[list[RunSpec]]:
    """``runs`` cut into lists of at most ``size``, runs of one scenario source together
    (in the order of their first run), so a worker builds a scenario once per batch."""
    groups: dict[str, list[RunSpec]] = {}
    for r in runs:
        groups.setdefault(_source_key(r) or r.id, []).append(r)
    out: list[list[RunSpec]] = []
    for g in groups.values():
        out += [g[k : k + size] for k in range(0, len(g), size)]
    return out


MAX_BATCH = 50
"""Most runs in one dask task (:func:`run_campaign` sizes batches to give every worker
about four of them)."""


# -- the campaign -----------------------------------------------------------------------


@dataclass(frozen=True)
class CampaignResult:
    """Rows in spec order, and where they were written."""

    rows: tuple[Mapping[str, Any], ...]
    csv_path: Path
    json_path: Path

    @property
    def failed(self) -> list[Mapping[str, Any]]:
        return [r for r in self.rows if r["status"] != "ok"]


WORKER_CONFIG = {"distributed.worker.profile.enabled": False}
"""dask configuration of the local cluster's workers: no statistical profiler (it samples
every thread's stack every 10 ms, which doubled the time of a small run, 0.6 s against
0.27 s in a plain process). Workers of an existing cluster take it from their environment:
``DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False``."""


def _client(scheduler: Any, workers: int) -> tuple[Any, Any]:
    """(client, cluster-or-None). ``scheduler``: None (a new LocalCluster), an address
    string or an existing ``distributed.Client``."""
    from uavfleet.errors import require

    dist: Any = require("distributed", "campaign")  # untyped: used through Any
    Client, LocalCluster = dist.Client, dist.LocalCluster

    if isinstance(scheduler, Client):
        return scheduler, None
    if scheduler is None:
        if workers < 1:
            raise InputError(f"workers: must be at least 1, got {workers}")
        dask: Any = importlib.import_module("dask")
        with warnings.catch_warnings(), dask.config.set(WORKER_CONFIG):
            # the scheduler's small HTTP server (health checks; no dashboard) moves to a free
            # port when another cluster holds the default one: not worth a warning
            warnings.filterwarnings("ignore", message="Port .* is already in use")
            cluster = LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                silence_logs=logging.ERROR,
            )
        return Client(cluster), cluster
    try:
        return Client(str(scheduler), timeout=10), None
    except (OSError, ValueError, TypeError) as exc:
        raise InputError(f"scheduler: cannot connect to {scheduler!r}: {exc}") from None


def run_campaign(
    spec: CampaignSpec,
    out_dir: str | os.PathLike[str],
    *,
    scheduler: Any = None,
    workers: int = 2,
    progress: ProgressFn | None = None,
    batch: int | None = None,
    check: bool = True,
) -> CampaignResult:
    """Run every run of ``spec`` on a dask.distributed cluster and write
    ``out_dir/campaign.csv`` and ``out_dir/campaign.json`` (rows in spec order).

    Runs go to the workers in batches of ``batch`` runs per task (default: about four
    batches per worker thread, at most :data:`MAX_BATCH` runs), grouped by scenario source;
    a worker builds each scenario once and keeps it for its later batches. The rows do not
    depend on the batching or the number of workers.

    ``scheduler``: None for a new LocalCluster of ``workers`` processes (one thread each,
    no dashboard, shut down afterwards), a scheduler address (``tcp://host:port``; the
    workers must see ``out_dir`` and the scenario files at the same paths) or a
    ``distributed.Client``. ``check``: build and validate every scenario of the runs first
    (:func:`check_campaign`; a :class:`~uavfleet.errors.ScenarioError` before any run and
    before ``out_dir`` is made), unless ``spec`` was checked already."""
    if batch is not None and batch < 1:
        raise InputError(f"batch: must be at least 1, got {batch}")
    if check and not spec.checked:
        spec = check_campaign(spec)
    out = Path(out_dir).resolve()
    client, cluster = _client(scheduler, workers)
    as_completed: Any = importlib.import_module("distributed").as_completed

    rows: dict[str, Mapping[str, Any]] = {}
    try:
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(f"out: cannot create {out_dir}: {exc.strerror}") from None
        if batch is None:
            threads = max(1, sum(client.nthreads().values()))
            batch = max(1, min(MAX_BATCH, math.ceil(len(spec.runs) / (4 * threads))))
        futures = {
            client.submit(
                execute_batch, b, str(out), spec.pictures, key=f"runs-{b[0].id}", pure=False
            ): b
            for b in batches(spec.runs, batch)
        }
        total = len(spec.runs)
        for fut in as_completed(list(futures)):
            if fut.status == "finished":
                done = fut.result()
            else:  # the task itself died (a worker lost, a pickling error...)
                died = fut.exception()
                done = [_died(run, died) for run in futures[fut]]
            for row in done:
                rows[str(row["id"])] = row
                if progress is not None:
                    progress(len(rows), total, row)
    finally:
        if client is not scheduler:  # ours: close it (and the LocalCluster, if any)
            client.close()
        if cluster is not None:
            cluster.close()
    ordered = tuple(rows[r.id] for r in spec.runs)
    csv_path, json_path = _write(spec, ordered, out)
    return CampaignResult(ordered, csv_path, json_path)


def _died(run: RunSpec, exc: BaseException) -> dict[str, Any]:
    row: dict[str, Any] = {k: "" for k in CSV_HEADER}
    row.update(
        id=run.id,
        scenario=run.label,
        seed=run.seed,
        algorithm=run.algorithm or "",
        status="failed",
        success=False,
        error=f"{type(exc).__name__}: {exc}",
    )
    return row


def _write(spec: CampaignSpec, rows: Sequence[Mapping[str, Any]], out: Path) -> tuple[Path, Path]:
    from uavfleet.io.files import atomic_write_text

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_HEADER)
    for r in rows:
        w.writerow(["" if r.get(k) is None else r.get(k) for k in CSV_HEADER])
    csv_path, json_path = out / "campaign.csv", out / "campaign.json"
    atomic_write_text(csv_path, buf.getvalue())
    doc = {
        "name": spec.name,
        "runs": len(rows),
        "failed": sum(r["status"] != "ok" for r in rows),
        "by_algorithm": _groups(rows),
        "rows": list(rows),
    }
    atomic_write_text(json_path, json.dumps(doc, indent=2) + "\n")
    return csv_path, json_path


def _groups(rows: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
    groups: dict[str, list[Mapping[str, Any]]] = {}
    for r in rows:
        groups.setdefault(str(r.get("algorithm") or "?"), []).append(r)
    out: dict[str, dict[str, Any]] = {}
    for alg in sorted(groups):
        rs = groups[alg]
        ok = [r for r in rs if r["status"] == "ok"]
        mk = [float(r["makespan_s"]) for r in ok if r.get("makespan_s") is not None]
        sep = [float(r["min_separation_m"]) for r in ok if r.get("min_separation_m") is not None]
        out[alg] = {
            "runs": len(rs),
            "failed": len(rs) - len(ok),
            "median_makespan_s": statistics.median(mk) if mk else None,
            "completion": (
                sum(int(r["tasks_completed"]) for r in ok)
                / max(1, sum(int(r["tasks_total"]) for r in ok))
                if ok
                else None
            ),
            "min_separation_m": min(sep) if sep else None,
            "intrusions": sum(int(r.get("intrusions") or 0) for r in ok),
            "median_wall_s": statistics.median(float(r["wall_s"]) for r in rs),
        }
    return out


def summary_table(rows: Sequence[Mapping[str, Any]]) -> str:
    """A plain-text table of the rows grouped by algorithm."""

    def f(v: Any, fmt: str) -> str:
        return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, fmt)

    head = (
        f"{'algorithm':<12} {'runs':>5} {'failed':>6} {'median makespan s':>18} "
        f"{'tasks done':>10} {'min sep m':>10} {'intrusions':>10} {'median wall s':>14}"
    )
    lines = [head, "-" * len(head)]
    for alg, g in _groups(rows).items():
        lines.append(
            f"{alg:<12} {g['runs']:>5} {g['failed']:>6} {f(g['median_makespan_s'], '.1f'):>18} "
            f"{f(g['completion'], '.0%'):>10} {f(g['min_separation_m'], '.2f'):>10} "
            f"{g['intrusions']:>10} {f(g['median_wall_s'], '.2f'):>14}"
        )
    return "\n".join(lines)
