"""Travel-cost oracles and the task cost of paper Eq. 1.

Owns: :class:`EuclideanCosts` (straight-line distance), :class:`PlannerCosts` (path length
around the known obstacles, from any planner with a batch ``lengths`` query, cached per
obstacle-map version) and :func:`cost_matrix`, which turns a problem and an oracle into the
UAV x task matrix ``J = w_d * J_dist + w_c * J_character`` (Eq. 1).

All distances are metres in the local east-north frame; costs are metre-equivalents.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Callable, Sequence
from typing import Protocol

import numpy as np
import numpy.typing as npt

from uavfleet.assignment.base import Agent, AssignmentProblem, CostOracle
from uavfleet.planning._reuse import LastPoints
from uavfleet.world import AssignmentConfig, Point, Task

FloatMatrix = npt.NDArray[np.float64]


def _as_array(points: Sequence[Point]) -> FloatMatrix:
    return np.asarray(points, dtype=np.float64).reshape(-1, 2)


class EuclideanCosts:
    """Straight-line distances (m) between points; never inf.

    >>> EuclideanCosts().costs([(0.0, 0.0)], [(3.0, 4.0), (0.0, 1.0)]).tolist()
    [[5.0, 1.0]]
    """

    def costs(self, origins: Sequence[Point], destinations: Sequence[Point]) -> FloatMatrix:
        a = _as_array(origins)
        b = _as_array(destinations)
        diff = a[:, None, :] - b[None, :, :]
        return np.asarray(np.hypot(diff[..., 0], diff[..., 1]), dtype=np.float64)

    def costs_masked(
        self, origins: Sequence[Point], destinations: Sequence[Point], mask: npt.ArrayLike
    ) -> FloatMatrix:
        """:meth:`costs` (every pair: they cost next to nothing); ``mask`` is ignored."""
        return self.costs(origins, destinations)

    def pair_costs(
        self, origins: Sequence[Point], destinations: Sequence[Point]
    ) -> Callable[[npt.ArrayLike], FloatMatrix]:
        """:meth:`costs_masked` as a function of the mask (the whole matrix, once)."""
        whole = self.costs(origins, destinations)
        return lambda mask: whole

    def path(self, origin: Point, destination: Point) -> tuple[Point, ...]:
        """The straight segment from ``origin`` to ``destination``."""
        return (origin, destination)


class _VersionedMap(Protocol):
    @property
    def version(self) -> int: ...


class BatchPlanner(Protocol):
    """What :class:`PlannerCosts` needs from a planner (``uavfleet.planning.Planner`` fits)."""

    @property
    def obstacle_map(self) -> _VersionedMap: ...

    def lengths(self, origins: Sequence[Point], destinations: Sequence[Point]) -> FloatMatrix: ...


class PlannerCosts:
    """Path lengths (m) around the known obstacles, from ``planner.lengths`` (batch query).

    Results are cached per (origin, destination) pair and the cache is dropped whenever
    ``planner.obstacle_map.version`` changes (an obstacle added or removed), so within one
    event and between events on an unchanged map each pair is planned once. Only the
    missing pairs are sent to the planner, as one batch over the origins and destinations
    that have any missing pair. ``inf`` where the planner finds no path.

    The cache holds one row per origin (a numpy array over every destination seen, NaN
    where unknown), so a lookup is one gather per origin rather than one per pair. UAVs
    are somewhere new at every event, so origins are kept least-recently-used first and at
    most ``max_origins`` of them (task positions, asked again and again, stay).

    ``path(a, b)`` uses ``planner.plan`` when the planner has it (the mission evaluator
    interpolates positions along it), else the straight segment.
    """

    def __init__(self, planner: BatchPlanner, max_origins: int = 4096) -> None:
        self.planner = planner
        self.max_origins = max(1, int(max_origins))
        self._version: int | None = None
        self._cols: dict[Point, int] = {}
        self._rows: OrderedDict[Point, FloatMatrix] = OrderedDict()
        self.queries = 0
        """Number of batch calls made to the planner (for benchmarks)."""
        self._trees_only = True  # every length kept since the map changed came from trees
        self._dests = LastPoints()
        """The last :meth:`pair_costs`' destinations as asked, as floats with their
        columns, for the map version they were found in (an assignment event asks for the
        open tasks of the one before, less those done since)."""
        self._unsaved: list[Callable[[set[Point]], None]] = []
        """The asks of :meth:`pair_costs` keep what they add in their own array; the rows
        of the origins the next :meth:`costs` or :meth:`pair_costs` asks from get it then
        (UAVs are somewhere new at every event: the other rows would not be read again;
        one pass per row, not one per ask)."""

    def _check_version(self, asking: Sequence[Point] = ()) -> None:
        v = self.planner.obstacle_map.version
        if self._unsaved:  # what the asks of pair_costs added, if the map is the same
            unsaved, self._unsaved = self._unsaved, []
            if v == self._version and asking:
                again = set(asking)
                for save in unsaved:
                    save(again)
        if v != self._version:
            self._cols.clear()
            self._rows.clear()
            self._version = v
            self._trees_only = True

    def _searched(self) -> int:
        return int(getattr(self.planner, "searched_pairs", 0))

    def _col(self, d: Point) -> int:
        c = self._cols.get(d)
        if c is None:
            c = self._cols[d] = len(self._cols)
        return c

    def _dest_cols(self, destinations: Sequence[Point]) -> tuple[list[Point], npt.NDArray[np.intp]]:
        """``destinations`` as float pairs and their columns (new ones get one), as
        :meth:`costs` finds them; selected from the last query's when every destination is
        one of its points and the map is the same (the columns only grow until then)."""
        memo = self._dests
        idx = memo.find(destinations, self._version)
        if idx is not None:
            last, last_cols = memo.value
            dest = [last[k] for k in idx.tolist()]
            cols = last_cols[idx]
        else:
            dest = [(float(x), float(y)) for x, y in destinations]
            cols = np.fromiter((self._col(d) for d in dest), dtype=np.intp, count=len(dest))
            memo.keep(destinations, self._version, (dest, cols))
        return dest, cols

    def _rows_of(self, origins: list[Point]) -> list[FloatMatrix]:
        """:meth:`_row` of each of ``origins`` (distinct) in turn (the same rows, used in
        the same order), the new ones (UAVs are somewhere new at every event) views of one
        block rather than one array each."""
        width = len(self._cols)
        new = [o not in self._rows for o in origins]
        k = sum(new)
        fresh = iter(np.full((k, max(16, width)), math.nan)) if k else iter(())
        out = []
        for o, is_new in zip(origins, new, strict=True):
            if is_new:
                row = self._rows[o] = next(fresh)
            else:
                row = self._row(o)
            out.append(row)
        return out

    def _row(self, o: Point) -> FloatMatrix:
        """Origin ``o``'s row, as wide as the destinations seen (NaN: not asked yet)."""
        width = len(self._cols)
        row = self._rows.get(o)
        if row is None:
            row = np.full(max(16, width), math.nan)
            self._rows[o] = row
        else:
            self._rows.move_to_end(o)
            if len(row) < width:
                row = np.concatenate([row, np.full(max(width, 2 * len(row)) - len(row), math.nan)])
                self._rows[o] = row
        return row

    def costs(self, origins: Sequence[Point], destinations: Sequence[Point]) -> FloatMatrix:
        orig = [(float(x), float(y)) for x, y in origins]
        self._check_version(orig)
        dest = [(float(x), float(y)) for x, y in destinations]
        cols = np.fromiter((self._col(d) for d in dest), dtype=np.intp, count=len(dest))
        out = np.empty((len(orig), len(dest)), dtype=np.float64)
        for i, o in enumerate(orig):
            out[i] = self._row(o)[cols]
        unknown = np.isnan(out)
        if unknown.any():
            mo = list(dict.fromkeys(orig[i] for i in np.flatnonzero(unknown.any(axis=1))))
            md_idx = list(dict.fromkeys(int(j) for j in np.flatnonzero(unknown.any(axis=0))))
            md = [dest[j] for j in md_idx]
            self.queries += 1
            before = self._searched()
            got = np.asarray(self.planner.lengths(mo, md), dtype=np.float64)
            if self._searched() != before:
                self._trees_only = False
            md_cols = cols[md_idx]
            for a, o in enumerate(mo):
                self._row(o)[md_cols] = got[a]
            for r in np.flatnonzero(unknown.any(axis=1)):
                out[r] = self._rows[orig[r]][cols]
        while len(self._rows) > self.max_origins:
            self._rows.popitem(last=False)
        return out

    def costs_masked(
        self, origins: Sequence[Point], destinations: Sequence[Point], mask: npt.ArrayLike
    ) -> FloatMatrix:
        """:meth:`costs` for the pairs where ``mask[i, j]`` (see :meth:`pair_costs`)."""
        return self.pair_costs(origins, destinations)(mask)

    def pair_costs(
        self, origins: Sequence[Point], destinations: Sequence[Point]
    ) -> Callable[[npt.ArrayLike], FloatMatrix]:
        """:meth:`costs` of ``origins`` x ``destinations`` for the pairs of a mask, as a
        function of the mask (an assignment event asks several in a row): entry
        ``[i, j]`` where ``mask[i, j]`` is :meth:`costs`' number, the others are whatever
        the cache held when they were last gathered (NaN where it held nothing). Only the
        missing asked pairs go to the planner (``planner.pair_lengths``), so an assignment
        that needs a few pairs per UAV pays for those. The answer is one array kept by
        the function and filled in by each ask (read it, do not change it).

        It answers as :meth:`costs` (every pair) when the planner cannot answer pairs, or
        some length kept since the map last changed came from a per-pair search rather
        than the trees (the whole matrix's query would give those pairs the trees'
        numbers, which may differ from the search's in the last bits). After a map
        change the function starts again (it answers as a new one would)."""
        orig = [(float(x), float(y)) for x, y in origins]
        self._check_version(orig)
        version = self._version
        open_pairs = getattr(self.planner, "pair_lengths", None)
        if open_pairs is None or not self._trees_only:
            return lambda mask: self.costs(origins, destinations)
        dest, cols = self._dest_cols(destinations)
        start = getattr(self.planner, "start_trees", None)
        if not self._rows and start is not None:
            # nothing kept since the map changed: the whole matrix's query would be every
            # origin to every destination, so its choice of trees can be made now
            start(list(dict.fromkeys(orig)), dest)
        # every distinct origin and every destination goes to the planner (only the
        # unknown asked pairs are computed): it builds a missing destination tree when
        # any origin's line to it is blocked, as the whole matrix's query would
        first: dict[Point, int] = {}
        for o in orig:
            first.setdefault(o, len(first))
        mo = list(first)
        at = np.fromiter((first[o] for o in orig), dtype=np.intp, count=len(orig))
        planner_ask = open_pairs(mo, dest)
        if planner_ask is None:  # not in use yet: the whole matrix decides it
            return lambda mask: self.costs(origins, destinations)
        rows = self._rows_of(mo)  # as wide as ``cols`` needs, kept in the cache
        while len(self._rows) > self.max_origins:
            self._rows.popitem(last=False)

        n, width = len(orig), len(dest)
        # the distinct origins' rows at ``cols`` as known so far (gathered at the first
        # ask), what the asks added to them since they were last saved to the cache, and
        # the answer (one row per origin of ``orig``)
        kept: FloatMatrix | None = None
        added = np.zeros((len(mo), width), dtype=bool)
        block: FloatMatrix | None = None
        waiting = False

        def save(again: set[Point]) -> None:
            # the asks' new lengths into the cache's rows of the origins asked again
            # (where they are still kept)
            nonlocal waiting
            waiting = False
            assert kept is not None
            for a in np.flatnonzero(added.any(axis=1)).tolist():
                row = self._rows.get(mo[a]) if mo[a] in again else None
                if row is not None:
                    hit = added[a]
                    row[cols[hit]] = kept[a, hit]
            added[:] = False

        def ask(mask: npt.ArrayLike) -> FloatMatrix:
            nonlocal kept, block, waiting
            if self.planner.obstacle_map.version != version:
                self._check_version()
                return self.pair_costs(origins, destinations)(mask)
            want = np.asarray(mask, dtype=bool).reshape(n, width)
            if kept is None:
                if mo and width:  # rows may differ in length (grown at different times)
                    wide = int(cols.max()) + 1
                    kept = np.stack([r[:wide] for r in rows])[:, cols]
                else:
                    kept = np.full((len(mo), width), math.nan)
                block = kept if len(mo) == n else kept[at]
            assert block is not None
            unknown = want & np.isnan(block)
            if not unknown.any():
                return block
            if len(mo) == n:  # no two origins at one point: rows as they are
                sub = unknown
            else:
                sub = np.zeros((len(mo), width), dtype=bool)
                np.logical_or.at(sub, at, unknown)
            self.queries += 1
            got = np.asarray(planner_ask(sub), dtype=np.float64)
            ii, jj = np.nonzero(sub)
            kept[ii, jj] = got[ii, jj]
            added[ii, jj] = True
            if not waiting:
                waiting = True
                self._unsaved.append(save)
            if block is not kept:
                redo = np.flatnonzero(unknown.any(axis=1))
                block[redo] = kept[at[redo]]
            return block

        return ask

    def prepare(self, destinations: Sequence[Point], origins: int) -> None:
        """Let the planner build ahead what queries from about ``origins`` points to
        ``destinations`` need (``planner.prepare`` when it has one; the answers do not
        change), e.g. before a mission starts, so the first assignment event does not
        pay for it."""
        prep = getattr(self.planner, "prepare", None)
        if prep is not None:
            prep([(float(x), float(y)) for x, y in destinations], int(origins))

    def refresh(self) -> None:
        """After a map change: let the planner catch up now (``planner.refresh`` when it
        has one: for the intersection planner, its graph and kept trees), so that the
        next event's query does not pay for it; the answers do not change."""
        ref = getattr(self.planner, "refresh", None)
        if ref is not None:
            ref()

    def path(self, origin: Point, destination: Point) -> tuple[Point, ...]:
        plan = getattr(self.planner, "plan", None)
        if plan is None:
            return (origin, destination)
        res = plan(origin, destination)
        path = tuple(getattr(res, "path", ()) or ())
        return path if len(path) >= 2 else (origin, destination)


def capable(agent: Agent, task: Task) -> bool:
    """A task with a type needs a UAV with that capability; an untyped task suits any UAV.
    A task the agent reported unreachable (``agent.excluded_tasks``) is never suitable."""
    if task.id in agent.excluded_tasks:
        return False
    return task.type is None or task.type in agent.capabilities


def character_costs(
    agents: Sequence[Agent], tasks: Sequence[Task], config: AssignmentConfig
) -> FloatMatrix:
    """``J_character`` (m-equivalent) per UAV x task: ``config.character_costs[task.type]``
    (0 for an untyped task or an unlisted type), ``inf`` where the UAV lacks the task's type."""
    extra = [
        float(config.character_costs.get(t.type, 0.0)) if t.type is not None else 0.0 for t in tasks
    ]
    out = np.tile(np.asarray(extra, dtype=np.float64).reshape(1, -1), (len(agents), 1))
    # whole blocks at a time (the rule of :func:`capable`): a typed task's column is inf
    # for the UAVs lacking its type, and a UAV's row for the tasks it excluded
    by_type: dict[str, list[int]] = {}
    for j, t in enumerate(tasks):
        if t.type is not None:
            by_type.setdefault(t.type, []).append(j)
    for ty, cols in by_type.items():
        lacking = [i for i, a in enumerate(agents) if ty not in a.capabilities]
        if lacking:
            out[np.ix_(lacking, cols)] = math.inf
    if any(a.excluded_tasks for a in agents):  # the columns by id only when some are
        cols_of: dict[str, list[int]] = {}
        for j, t in enumerate(tasks):
            cols_of.setdefault(t.id, []).append(j)
        for i, a in enumerate(agents):
            for tid in a.excluded_tasks:
                out[i, cols_of.get(tid, [])] = math.inf
    return out


def cost_matrix(problem: AssignmentProblem, oracle: CostOracle) -> tuple[FloatMatrix, FloatMatrix]:
    """Eq. 1 for every UAV x task of ``problem``: ``(J, dist)``.

    ``dist[i, j]`` is the oracle's travel distance (m) from agent i's position to task j;
    ``J[i, j] = w_d * dist[i, j] + w_c * J_character[i, j]`` with ``J_character`` from
    :func:`character_costs`. ``J`` is ``inf`` where the task is infeasible for the UAV
    (missing capability, or no path). Rows follow ``problem.agents``, columns
    ``problem.tasks``.
    """
    agents, tasks, cfg = problem.agents, problem.tasks, problem.config
    if not agents or not tasks:
        empty = np.zeros((len(agents), len(tasks)), dtype=np.float64)
        return empty, empty.copy()
    dist = np.asarray(
        oracle.costs([a.position for a in agents], [t.position for t in tasks]), dtype=np.float64
    )
    char = character_costs(agents, tasks, cfg)
    with np.errstate(invalid="ignore"):
        j = cfg.w_d * dist + np.where(np.isinf(char), 0.0, cfg.w_c * char)
    j = np.where(np.isinf(char) | ~np.isfinite(dist), math.inf, j)
    return np.asarray(j, dtype=np.float64), dist
