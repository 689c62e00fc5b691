"""The compiled potential field against its numpy reference: on many random situations
(hypothesis and seeded sweeps: rings, crossings, obstacles near, pop-ups, moving threats,
exact ties) and in closed loop, every command equals the reference's (same candidate: turn
rate and speed within 1e-9 relative, the same preview) and so do the cost terms."""

from __future__ import annotations

import dataclasses
import math
from collections import Counter
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon

from uavfleet.avoidance import _pf_kernel as kern
from uavfleet.avoidance.base import Crowd, Neighbour, ObstacleView, Situation
from uavfleet.avoidance.harness import (
    Agent,
    TimedObstacle,
    box,
    crossing,
    fixed_wing,
    head_on,
    multirotor,
    ring,
    run,
)
from uavfleet.avoidance.potential_field import PotentialFieldAvoider
from uavfleet.avoidance.potential_field_reference import (
    TIE_TOL,
    ReferencePotentialFieldAvoider,
    first_min,
)
from uavfleet.vehicles.guidance import heading_command
from uavfleet.world import AvoidanceConfig, Command, UAVSpec, UAVState, VehicleKind

FAST = PotentialFieldAvoider()
FAST_FULL = PotentialFieldAvoider(shortcut=False)
REF = ReferencePotentialFieldAvoider()
REF_FULL = ReferencePotentialFieldAvoider(shortcut=False)


def _close(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)


def assert_same(sit: Situation, full: bool = False) -> Command:
    """The compiled and the reference avoider decide ``sit`` alike; returns the command."""
    fast, ref = (FAST_FULL, REF_FULL) if full else (FAST, REF)
    a = fast.command(sit)
    b = ref.command(sit)
    assert _close(a.turn_rate_rad_s, b.turn_rate_rad_s), (a.turn_rate_rad_s, b.turn_rate_rad_s)
    assert _close(a.speed_mps, b.speed_mps), (a.speed_mps, b.speed_mps)
    assert len(a.preview) == len(b.preview)
    np.testing.assert_allclose(np.array(a.preview), np.array(b.preview), rtol=1e-9, atol=1e-9)
    sa, sb = fast.last_scores, ref.last_scores
    assert (sa is None) == (sb is None)
    if sa is not None and sb is not None:
        for name in ("attraction", "progress", "obstacle", "uav", "hard", "bias"):
            np.testing.assert_allclose(
                getattr(sa, name), getattr(sb, name), rtol=1e-9, atol=1e-9, err_msg=name
            )
    return a


def kind_of(sit: Situation, cmd: Command) -> str:
    """How the reference decided (for coverage counts): quiet, nominal after scoring, or an
    avoiding candidate."""
    if REF.last_scores is None:
        return "quiet"
    nominal = REF._nominal(sit)
    if cmd.turn_rate_rad_s == nominal.turn_rate_rad_s and cmd.speed_mps == nominal.speed_mps:
        return "nominal"
    return "avoid"


# -- situations ------------------------------------------------------------------------------


def spec_of(kind: VehicleKind, speed: float, turn_deg: float = 40.0) -> UAVSpec:
    if kind is VehicleKind.FIXED_WING:
        return UAVSpec("me", (0.0, 0.0), 0.0, speed, kind, math.radians(turn_deg))
    return UAVSpec("me", (0.0, 0.0), 0.0, speed, kind, math.radians(turn_deg), 2.0)


def polygon(rng: np.random.Generator, cx: float, cy: float, size: float) -> Polygon:
    """A random box, star (concave) or box with a hole around (cx, cy)."""
    shape = rng.integers(3)
    if shape == 0:
        w, h = rng.uniform(0.3, 1.0, 2) * size
        return box(cx, cy, w, h)
    if shape == 1:
        n = int(rng.integers(5, 9))
        ang = np.sort(rng.uniform(0.0, 2.0 * math.pi, n))
        rad = rng.uniform(0.3, 1.0, n) * size / 2.0
        pts = [(cx + r * math.cos(a), cy + r * math.sin(a)) for a, r in zip(ang, rad, strict=True)]
        p = Polygon(pts)
        return p if p.is_valid and p.area > 1e-3 else box(cx, cy, size / 2.0, size / 2.0)
    outer = box(cx, cy, size, size)
    return Polygon(outer.exterior.coords, [box(cx, cy, size / 3.0, size / 3.0).exterior.coords])


@dataclass(frozen=True)
class Knobs:
    kind: VehicleKind
    scene: str
    dt_s: float
    margin_m: float
    separation_m: float
    config: AvoidanceConfig


def random_situation(rng: np.random.Generator, knobs: Knobs) -> Situation:
    kind = knobs.kind
    speed = float(rng.choice([5.0, 10.0, 15.0] if kind is VehicleKind.FIXED_WING else [3.0, 5.0]))
    spec = spec_of(kind, speed, float(rng.choice([40.0, 90.0, 180.0])))
    pos = (float(rng.uniform(-50, 50)), float(rng.uniform(-50, 50)))
    heading = float(rng.uniform(-math.pi, math.pi))
    v0 = (
        speed
        if kind is VehicleKind.FIXED_WING
        else float(rng.choice([0.0, speed, rng.uniform(0, speed)]))
    )
    state = UAVState("me", 0.0, pos, heading, v0)
    ahead = (math.cos(heading), math.sin(heading))
    dist = float(rng.uniform(0.0, 80.0))
    waypoint: tuple[float, float] | None = (pos[0] + dist * ahead[0], pos[1] + dist * ahead[1])
    if rng.random() < 0.3:
        a = rng.uniform(-math.pi, math.pi)
        waypoint = (pos[0] + dist * math.cos(a), pos[1] + dist * math.sin(a))
    if rng.random() < 0.1:
        waypoint = None
    elif rng.random() < 0.05:
        waypoint = pos
    nbs: list[Neighbour] = []
    obstacles: list[ObstacleView] = []
    scene = knobs.scene
    if scene == "ring":  # neighbours on a circle around the same centre, flying inward
        n = int(rng.integers(2, 25))
        r = float(rng.uniform(4.0, 40.0))
        centre = (pos[0] + r * ahead[0], pos[1] + r * ahead[1])
        phase = math.atan2(pos[1] - centre[1], pos[0] - centre[0])
        for i in range(1, n):
            a = phase + 2.0 * math.pi * i / n
            p = (centre[0] + r * math.cos(a), centre[1] + r * math.sin(a))
            nbs.append(Neighbour(f"n{i}", p, (-speed * math.cos(a), -speed * math.sin(a))))
    elif scene == "crossing":
        for i in range(int(rng.integers(1, 16))):
            p = (pos[0] + rng.uniform(-35, 35), pos[1] + rng.uniform(-35, 35))
            a = rng.uniform(-math.pi, math.pi)
            s = rng.choice([0.0, speed, rng.uniform(0, speed)])
            nbs.append(Neighbour(f"n{i}", p, (s * math.cos(a), s * math.sin(a))))
    elif scene in ("obstacles", "popup"):
        for i in range(int(rng.integers(1, 5))):
            d = rng.uniform(0.0, 30.0)
            a = heading + rng.normal(0.0, 0.6)
            c = (pos[0] + d * math.cos(a), pos[1] + d * math.sin(a))
            poly = polygon(rng, c[0], c[1], float(rng.uniform(2.0, 20.0)))
            known = scene == "obstacles" and rng.random() < 0.6
            vel = (0.0, 0.0)
            if rng.random() < 0.3:
                va = rng.uniform(-math.pi, math.pi)
                vs = rng.uniform(0.0, 6.0)
                vel = (vs * math.cos(va), vs * math.sin(va))
            obstacles.append(ObstacleView(f"o{i}", poly, vel, known))
        for i in range(int(rng.integers(0, 4))):
            p = (pos[0] + rng.uniform(-25, 25), pos[1] + rng.uniform(-25, 25))
            nbs.append(Neighbour(f"n{i}", p, (rng.uniform(-3, 3), rng.uniform(-3, 3))))
    nominal: Command | None = None
    if rng.random() < 0.5 and waypoint is not None:
        nominal = heading_command(spec, state, waypoint, stop_at_target=bool(rng.random() < 0.5))
    return Situation(
        state=state,
        spec=spec,
        waypoint=waypoint,
        obstacles=tuple(obstacles),
        neighbours=tuple(nbs),
        dt_s=knobs.dt_s,
        margin_m=knobs.margin_m,
        separation_m=knobs.separation_m,
        config=knobs.config,
        nominal=nominal,
    )


CONFIGS = [
    AvoidanceConfig(),
    AvoidanceConfig(horizon_s=1.0, candidates=7, influence_m=10.0),
    AvoidanceConfig(horizon_s=3.0, candidates=15, c_obstacle=0.3, w_uav=2.0, influence_m=25.0),
    AvoidanceConfig(candidates=4, w_waypoint=2.0, w_obstacle=0.5),
]


@pytest.mark.parametrize("scene", ["ring", "crossing", "obstacles", "popup"])
@pytest.mark.parametrize("kind", [VehicleKind.MULTIROTOR, VehicleKind.FIXED_WING])
def test_seeded_sweep_same_decisions(scene: str, kind: VehicleKind) -> None:
    scenes = ["ring", "crossing", "obstacles", "popup"]
    rng = np.random.default_rng(2 * scenes.index(scene) + (kind is VehicleKind.FIXED_WING))
    seen: Counter[str] = Counter()
    for i in range(150):
        knobs = Knobs(
            kind,
            scene,
            float(rng.choice([0.05, 0.1, 0.2])),
            float(rng.choice([0.0, 1.0, 2.0])),
            float(rng.choice([2.0, 4.0])),
            CONFIGS[i % len(CONFIGS)],
        )
        sit = random_situation(rng, knobs)
        cmd = assert_same(sit)
        seen[kind_of(sit, cmd)] += 1
        if i % 5 == 0:
            assert_same(sit, full=True)
    # the comparison is not vacuous: the sweep makes real avoidance decisions
    assert seen["avoid"] >= 20, seen


situation_knobs = st.builds(
    Knobs,
    kind=st.sampled_from([VehicleKind.MULTIROTOR, VehicleKind.FIXED_WING]),
    scene=st.sampled_from(["ring", "crossing", "obstacles", "popup"]),
    dt_s=st.sampled_from([0.05, 0.1, 0.25]),
    margin_m=st.sampled_from([0.0, 0.5, 2.0]),
    separation_m=st.sampled_from([1.0, 2.0, 5.0]),
    config=st.sampled_from(CONFIGS),
)


@settings(max_examples=150, deadline=None)
@given(knobs=situation_knobs, seed=st.integers(0, 2**32 - 1), full=st.booleans())
def test_hypothesis_same_decisions(knobs: Knobs, seed: int, full: bool) -> None:
    assert_same(random_situation(np.random.default_rng(seed), knobs), full=full)


@settings(max_examples=150, deadline=None)
@given(
    kind=st.sampled_from([VehicleKind.MULTIROTOR, VehicleKind.FIXED_WING]),
    x=st.integers(-20, 20),
    y=st.integers(-20, 20),
    heading_deg=st.sampled_from([0, 45, 90, 180, -90, 30]),
    speed=st.sampled_from([0.0, 2.5, 5.0]),
    others=st.lists(
        st.tuples(
            st.integers(-15, 15), st.integers(-15, 15), st.integers(-5, 5), st.integers(-5, 5)
        ),
        max_size=8,
    ),
    boxes=st.lists(
        st.tuples(st.integers(-15, 15), st.integers(-15, 15), st.integers(1, 8), st.booleans()),
        max_size=3,
    ),
    goal=st.tuples(st.integers(-60, 60), st.integers(-60, 60)),
)
def test_integer_grids_same_decisions(kind, x, y, heading_deg, speed, others, boxes, goal) -> None:
    """Round numbers make exact ties and boundary cases (samples exactly on an edge, a
    neighbour exactly at the influence distance, a goal on a sample): still the same
    decisions."""
    spec = spec_of(kind, 5.0, 90.0)
    v0 = 5.0 if kind is VehicleKind.FIXED_WING else speed
    state = UAVState("me", 0.0, (float(x), float(y)), math.radians(heading_deg), v0)
    sit = Situation(
        state=state,
        spec=spec,
        waypoint=(float(goal[0]), float(goal[1])),
        obstacles=tuple(
            ObstacleView(f"b{i}", box(bx, by, s, s), known=k)
            for i, (bx, by, s, k) in enumerate(boxes)
        ),
        neighbours=tuple(
            Neighbour(f"n{i}", (float(a), float(b)), (float(u), float(v)))
            for i, (a, b, u, v) in enumerate(others)
            if (a, b) != (x, y)
        ),
        margin_m=1.0,
    )
    assert_same(sit)


# -- explicit ties ---------------------------------------------------------------------------


@settings(max_examples=300, deadline=None)
@given(
    base=st.floats(-1e3, 1e3, allow_nan=False),
    offsets=st.lists(
        st.sampled_from([0.0, 0.0, 1e-16, -1e-16, 1e-13, 5e-13, 2e-12, 1.0, -1.0, 1e-3]),
        min_size=1,
        max_size=30,
    ),
)
def test_kernel_tie_rule_is_the_reference_rule(base: float, offsets: list[float]) -> None:
    """The first index within ``TIE_TOL * max(1, |min|)`` of the minimum, in both."""
    v = base + np.asarray(offsets) * max(1.0, abs(base))
    assert kern._first_min_row(v, len(v), TIE_TOL) == int(first_min(v, axis=0))


def test_tie_rule_picks_the_first_of_near_equal_values() -> None:
    t = TIE_TOL
    v = np.array([1.0 + 0.5 * t, 2.0, 1.0, 1.0 - 0.3 * t, 0.5 + 1.0])
    assert int(first_min(v, axis=0)) == 0  # all three within the tolerance of the minimum
    assert int(first_min(np.array([3.0, 1.0 + 2.0 * t, 1.0]), axis=0)) == 2
    assert kern._first_min_row(v, len(v), TIE_TOL) == 0


def test_exactly_symmetric_hover_ties_resolve_alike() -> None:
    """A multirotor hovering (speed 0) in front of a known obstacle inside its margin: every
    hover candidate has the same path and cost (an exact tie between different turn
    commands); both implementations pick the same one."""
    spec = spec_of(VehicleKind.MULTIROTOR, 5.0, 180.0)
    state = UAVState("me", 0.0, (0.0, 0.0), 0.0, 0.0)
    for goal in ((30.0, 0.0), (0.0, 0.0), (-30.0, 0.0)):
        sit = Situation(
            state=state,
            spec=spec,
            waypoint=goal,
            obstacles=(ObstacleView("wall", box(1.6, 0.0, 1.0, 40.0), known=True),),
            margin_m=2.0,
        )
        assert_same(sit)
        assert_same(sit, full=True)


@pytest.mark.parametrize("make", [fixed_wing, multirotor], ids=["fixed_wing", "multirotor"])
def test_symmetric_head_on_and_ring_situations(make) -> None:
    for agents in (head_on(30.0, make), ring(8, 10.0, make), ring(24, 20.0, make)):
        specs = [a.spec for a in agents]
        states = [UAVState(s.id, 0.0, s.position, s.heading_rad, s.speed_mps * 0.5) for s in specs]
        for i, (a, s) in enumerate(zip(agents, states, strict=True)):
            nbs = tuple(
                Neighbour(o.id, o.position, (o.speed_mps * math.cos(o.heading_rad),
                                             o.speed_mps * math.sin(o.heading_rad)))
                for j, o in enumerate(states)
                if j != i
            )  # fmt: skip
            sit = Situation(s, a.spec, a.path[-1], neighbours=nbs, margin_m=1.0)
            assert_same(sit)


# -- closed loop -----------------------------------------------------------------------------


class Checked:
    """Flies the compiled avoider and checks every one of its decisions against the
    reference's."""

    def __init__(self) -> None:
        self.calls = 0

    def command(self, situation: Situation) -> Command:
        self.calls += 1
        return assert_same(situation)


@pytest.mark.parametrize("make", [fixed_wing, multirotor], ids=["fixed_wing", "multirotor"])
def test_closed_loop_every_decision_equal(make) -> None:
    checked = Checked()
    r = run(ring(6, 40.0, make), checked, t_max_s=12.0, separation_m=2.0, margin_m=1.0)
    assert checked.calls == r.tracks.shape[0] * (r.tracks.shape[1] - 1)
    run(crossing(80.0, make), checked, t_max_s=8.0, separation_m=2.0)
    spec = make("p0", (-40.0, 0.0), 0.0)
    pop = [
        TimedObstacle("pop", box(0.0, 0.0, 10.0, 10.0), appears_s=2.0),
        TimedObstacle("threat", box(20.0, 25.0, 4.0, 4.0), appears_s=0.0, velocity=(0.0, -4.0)),
    ]
    run([Agent(spec, ((-40.0, 0.0), (40.0, 0.0)))], checked, obstacles=pop, t_max_s=10.0)


def test_comparison_detects_a_changed_term() -> None:
    """The oracle comparison can fail: a compiled avoider whose right-of-way bias is 0.06
    instead of 0.05 is caught on the ring sweep."""
    mutant = PotentialFieldAvoider()
    rng = np.random.default_rng(0)
    knobs = Knobs(VehicleKind.MULTIROTOR, "ring", 0.1, 1.0, 2.0, AvoidanceConfig())
    differ = 0
    for _ in range(60):
        sit = random_situation(rng, knobs)
        mutant._profile(sit).W[kern.W_BIAS] = 0.06
        a, b = mutant.command(sit), REF.command(sit)
        differ += not (
            _close(a.turn_rate_rad_s, b.turn_rate_rad_s) and _close(a.speed_mps, b.speed_mps)
        )
    assert differ > 0


def test_edge_rows_equal_the_reference_edges() -> None:
    """The compiled edge extraction gives the reference's edge arrays bit for bit (random
    polygons at several scales, horizontal edges, holes through the reference's path)."""
    from uavfleet.avoidance.potential_field_reference import _Edges

    av = PotentialFieldAvoider()
    rng = np.random.default_rng(5)
    checked = 0
    for i in range(300):
        pts = rng.uniform(-10, 10, (int(rng.integers(3, 9)), 2)) * 10.0 ** rng.integers(-2, 4)
        if i % 3 == 0:
            pts[1, 1] = pts[0, 1]
        poly = Polygon(pts) if i % 2 else Polygon(pts).convex_hull
        if i % 7 == 0:
            poly = polygon(rng, *pts[0], 10.0)
        if not isinstance(poly, Polygon) or not poly.is_valid:
            continue
        rows, bounds = av._edges_of(poly)
        e = _Edges.of(poly)
        assert np.array_equal(rows, np.column_stack([e.ax, e.ay, e.dx, e.dy, e.inv_ll, e.slope]))
        assert bounds == e.bounds
        checked += 1
    assert checked > 100


# -- the batched call ------------------------------------------------------------------------


def _identical(a: Command, b: Command) -> None:
    assert a.turn_rate_rad_s == b.turn_rate_rad_s and a.speed_mps == b.speed_mps
    assert a.preview == b.preview


@pytest.mark.parametrize("seed", range(6))
def test_batched_call_decides_like_one_call_each_and_like_the_reference(seed: int) -> None:
    """``command_many`` over a mixed batch (both kinds, every scene, several horizons and
    configurations, so several profiles in one call) gives, bit for bit, the commands of one
    ``command`` call each, and those are the reference's."""
    rng = np.random.default_rng(100 + seed)
    sits = []
    for i in range(40):
        knobs = Knobs(
            VehicleKind.FIXED_WING if rng.random() < 0.5 else VehicleKind.MULTIROTOR,
            str(rng.choice(["ring", "crossing", "obstacles", "popup"])),
            float(rng.choice([0.05, 0.1, 0.2])),
            float(rng.choice([0.0, 1.0, 2.0])),
            float(rng.choice([2.0, 4.0])),
            CONFIGS[i % len(CONFIGS)],
        )
        sits.append(random_situation(rng, knobs))
    many = PotentialFieldAvoider().command_many(sits)
    one = PotentialFieldAvoider()
    kinds: Counter[str] = Counter()
    for sit, got in zip(sits, many, strict=True):
        _identical(got, one.command(sit))
        kinds[kind_of(sit, assert_same(sit))] += 1
    assert kinds["avoid"] >= 3, kinds


def crowd_scene(
    rng: np.random.Generator, n: int, kind: VehicleKind
) -> tuple[list[Situation], Crowd]:
    """``n`` vehicles of one tick, each seeing all the others (in index order), some
    obstacles near, as the simulator builds them; and the crowd table of them."""
    speed = 5.0 if kind is VehicleKind.MULTIROTOR else 10.0
    spread = float(rng.uniform(10.0, 60.0))
    states = []
    for i in range(n):
        p = (float(rng.uniform(-spread, spread)), float(rng.uniform(-spread, spread)))
        states.append(UAVState(f"u{i}", 0.0, p, float(rng.uniform(-math.pi, math.pi)), speed))
    seen = [
        Neighbour(
            s.id,
            s.position,
            (s.speed_mps * math.cos(s.heading_rad), s.speed_mps * math.sin(s.heading_rad)),
        )
        for s in states
    ]
    views = tuple(
        ObstacleView(f"o{j}", polygon(rng, *rng.uniform(-spread, spread, 2), 8.0), known=j % 2 == 0)
        for j in range(int(rng.integers(0, 4)))
    )
    sits = []
    for i, s in enumerate(states):
        goal = (float(rng.uniform(-100, 100)), float(rng.uniform(-100, 100)))
        spec = dataclasses.replace(spec_of(kind, speed), id=s.id)
        sits.append(
            Situation(
                state=s,
                spec=spec,
                waypoint=goal,
                obstacles=views[: i % (len(views) + 1)],
                neighbours=(*seen[:i], *seen[i + 1 :]),
                margin_m=1.0,
            )
        )
    table = np.array([[*nb.position, *nb.velocity] for nb in seen])
    return sits, Crowd(table, np.arange(n, dtype=np.int64))


@pytest.mark.parametrize("kind", [VehicleKind.MULTIROTOR, VehicleKind.FIXED_WING])
def test_batched_crowd_table_decides_like_the_neighbour_tuples(kind: VehicleKind) -> None:
    """Read from a crowd table (every vehicle but one's own), the batched call decides as one
    call per situation with its neighbour tuple does, and as the reference does."""
    rng = np.random.default_rng(7 + (kind is VehicleKind.FIXED_WING))
    kinds: Counter[str] = Counter()
    for _ in range(8):
        sits, crowd = crowd_scene(rng, int(rng.integers(2, 30)), kind)
        many = PotentialFieldAvoider().command_many(sits, crowd)
        for sit, got in zip(sits, many, strict=True):
            _identical(got, FAST.command(sit))
            kinds[kind_of(sit, assert_same(sit))] += 1
    assert kinds["avoid"] >= 10, kinds


def test_batched_crowd_must_match_the_situations() -> None:
    sits, crowd = crowd_scene(np.random.default_rng(1), 5, VehicleKind.MULTIROTOR)
    with pytest.raises(ValueError, match=r"crowd\.own"):
        PotentialFieldAvoider().command_many(sits, Crowd(crowd.table, crowd.own[:3]))
    assert PotentialFieldAvoider().command_many([]) == []


@pytest.mark.parametrize("make", [fixed_wing, multirotor], ids=["fixed_wing", "multirotor"])
def test_closed_loop_batched_flies_the_same_tracks(make) -> None:
    """Flown in closed loop (a ring that needs avoiding, a pop-up and a moving threat), one
    batched call per tick flies exactly the tracks of one call per agent."""
    agents = ring(10, 40.0, make)
    pop = [
        TimedObstacle("pop", box(0.0, 0.0, 6.0, 6.0), appears_s=1.0),
        TimedObstacle("threat", box(20.0, 25.0, 4.0, 4.0), appears_s=0.0, velocity=(0.0, -4.0)),
    ]
    kw = dict(obstacles=pop, t_max_s=12.0, separation_m=2.0, margin_m=1.0)
    one = run(agents, PotentialFieldAvoider(), **kw)
    many = run(agents, PotentialFieldAvoider(), batch=True, **kw)
    np.testing.assert_array_equal(one.tracks, many.tracks)
    assert one.commands == many.commands
    assert len(many.step_compute_s) == len(one.step_compute_s)


# -- boundaries and coincidences -----------------------------------------------------------


def _boundary_distances(spec: UAVSpec, cfg: AvoidanceConfig, sit_margin: float, sep: float):
    """The distances (m) at which the avoider's tests switch: the screening limits of a
    neighbour and of an obstacle, the influence distance beyond the separation, the
    separation and its buffer, the margin, and 0."""
    from uavfleet.avoidance.potential_field import horizon
    from uavfleet.avoidance.potential_field_reference import SEPARATION_BUFFER

    dt, k = horizon(spec, cfg, 0.1, sit_margin)
    reach = spec.speed_mps * dt * k
    r = cfg.influence_m
    return [
        reach + r + sep,
        reach + r + sit_margin,
        reach + sit_margin,
        r + sep,
        sep * (1.0 + SEPARATION_BUFFER),
        sep,
        sit_margin,
        0.0,
    ]


@settings(max_examples=200, deadline=None)
@given(
    kind=st.sampled_from([VehicleKind.MULTIROTOR, VehicleKind.FIXED_WING]),
    which=st.integers(0, 7),
    nudge=st.sampled_from([0.0, 0.0, 1e-12, -1e-12, 1e-9, -1e-9]),
    bearing_deg=st.sampled_from([0, 90, 180, -90, 45]),
    heading_deg=st.sampled_from([0, 90, 180, 30]),
    moving=st.booleans(),
    obstacle=st.booleans(),
    known=st.booleans(),
    cfg=st.sampled_from(CONFIGS),
)
def test_objects_exactly_at_the_switching_distances(
    kind, which, nudge, bearing_deg, heading_deg, moving, obstacle, known, cfg
) -> None:
    """A neighbour (still or flying at us) or an obstacle's near side exactly at, or a hair
    either side of, each distance where a test of the avoider switches (screening,
    influence, separation and its buffer, margin): the same decisions and terms."""
    spec = spec_of(kind, 5.0, 90.0)
    margin, sep = 1.0, 2.0
    d = _boundary_distances(spec, cfg, margin, sep)[which] + nudge
    b = math.radians(bearing_deg)
    h = math.radians(heading_deg)
    ux, uy = math.cos(b), math.sin(b)
    state = UAVState("me", 0.0, (0.0, 0.0), h, 5.0 if kind is VehicleKind.FIXED_WING else 2.5)
    goal = (60.0 * math.cos(h), 60.0 * math.sin(h))
    nbs: tuple[Neighbour, ...] = ()
    obs: tuple[ObstacleView, ...] = ()
    if obstacle:
        # a square whose near side is at distance d along the bearing
        c = (ux * (d + 5.0), uy * (d + 5.0))
        obs = (ObstacleView("o", box(c[0], c[1], 10.0, 10.0), known=known),)
    else:
        vel = (-3.0 * ux, -3.0 * uy) if moving else (0.0, 0.0)
        nbs = (Neighbour("n", (d * ux, d * uy), vel),)
    sit = Situation(
        state=state,
        spec=spec,
        waypoint=goal,
        obstacles=obs,
        neighbours=nbs,
        margin_m=margin,
        separation_m=sep,
        config=cfg,
    )
    assert_same(sit)
    assert_same(sit, full=True)
    (got,) = PotentialFieldAvoider().command_many([sit])
    _identical(got, FAST.command(sit))


@settings(max_examples=100, deadline=None)
@given(
    kind=st.sampled_from([VehicleKind.MULTIROTOR, VehicleKind.FIXED_WING]),
    copies=st.integers(1, 4),
    same_velocity=st.booleans(),
    speed=st.sampled_from([0.0, 2.5, 5.0]),
    heading_deg=st.sampled_from([0, 90, 180, -45]),
    extra=st.lists(st.tuples(st.integers(-6, 6), st.integers(-6, 6)), max_size=3),
)
def test_coincident_agents(kind, copies, same_velocity, speed, heading_deg, extra) -> None:
    """Neighbours exactly on the UAV (one or several copies, with its own velocity or
    still) and neighbours on top of each other: same decisions, in one call each, in a
    batch, and read from a crowd table."""
    spec = spec_of(kind, 5.0, 90.0)
    h = math.radians(heading_deg)
    v0 = 5.0 if kind is VehicleKind.FIXED_WING else speed
    state = UAVState("me", 0.0, (3.0, -2.0), h, v0)
    own_v = (v0 * math.cos(h), v0 * math.sin(h))
    vel = own_v if same_velocity else (0.0, 0.0)
    nbs = [Neighbour(f"c{i}", state.position, vel) for i in range(copies)]
    for i, (x, y) in enumerate(extra):  # pairs on top of each other
        p = (3.0 + float(x), -2.0 + float(y))
        nbs += [Neighbour(f"p{i}a", p, (1.0, 0.0)), Neighbour(f"p{i}b", p, (1.0, 0.0))]
    sit = Situation(state, spec, (40.0, 10.0), neighbours=tuple(nbs), margin_m=1.0)
    cmd = assert_same(sit)
    assert_same(sit, full=True)
    assert all(math.isfinite(v) for v in (cmd.turn_rate_rad_s, cmd.speed_mps))
    # the crowd: this UAV at row 0, the neighbours after it, in order
    table = np.array([[*state.position, *own_v]] + [[*n.position, *n.velocity] for n in nbs])
    (got,) = PotentialFieldAvoider().command_many([sit], Crowd(table, np.array([0])))
    _identical(got, cmd)
