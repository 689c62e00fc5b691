"""The tick's fast constructors (``sim/_values.py``) build exactly what the frozen
dataclasses' constructors build: the same class, the same fields with the same values,
equal and with the same hash, on random values."""

from __future__ import annotations

import dataclasses

from hypothesis import given, settings
from hypothesis import strategies as st

from uavfleet.avoidance.base import Neighbour, ObstacleView, Situation
from uavfleet.sim import _values
from uavfleet.world import AvoidanceConfig, Command, UAVSpec, UAVState

num = st.floats(allow_nan=False, allow_infinity=True, width=64)
pt = st.tuples(num, num)


def _same(got: object, want: object) -> None:
    assert type(got) is type(want)
    assert got.__dict__ == want.__dict__
    assert list(got.__dict__) == [f.name for f in dataclasses.fields(want)]  # type: ignore[arg-type]
    assert got == want and hash(got) == hash(want)


@settings(max_examples=200, deadline=None)
@given(w=num, v=num)
def test_command(w: float, v: float) -> None:
    _same(_values.command(w, v), Command(w, v))


@settings(max_examples=200, deadline=None)
@given(uid=st.text(max_size=5), p=pt, v=pt)
def test_neighbour(uid: str, p: tuple[float, float], v: tuple[float, float]) -> None:
    _same(_values.neighbour(uid, p, v), Neighbour(uid, p, v))


@settings(max_examples=100, deadline=None)
@given(
    p=pt,
    wp=st.none() | pt,
    dt=num,
    margin=num,
    sep=num,
    nominal=st.none() | st.builds(Command, num, num),
    k=st.integers(0, 3),
)
def test_situation(
    p: tuple[float, float],
    wp: tuple[float, float] | None,
    dt: float,
    margin: float,
    sep: float,
    nominal: Command | None,
    k: int,
) -> None:
    from shapely.geometry import box

    state = UAVState("a", 1.0, p, 0.5, 20.0)
    spec = UAVSpec("a", (0.0, 0.0), 0.0, 20.0)
    obstacles = tuple(ObstacleView(f"o{i}", box(i, 0, i + 1, 1)) for i in range(k))
    neighbours = tuple(Neighbour(f"n{i}", p, (1.0, float(i))) for i in range(k))
    cfg = AvoidanceConfig()
    want = Situation(
        state=state,
        spec=spec,
        waypoint=wp,
        obstacles=obstacles,
        neighbours=neighbours,
        dt_s=dt,
        margin_m=margin,
        separation_m=sep,
        config=cfg,
        nominal=nominal,
    )
    got = _values.situation(state, spec, wp, obstacles, neighbours, dt, margin, sep, cfg, nominal)
    assert type(got) is Situation
    assert got.__dict__ == want.__dict__
    assert list(got.__dict__) == [f.name for f in dataclasses.fields(Situation)]


def test_the_classes_have_no_post_init() -> None:
    """The fast constructors skip ``__init__``: they are only right while no class checks
    or derives anything at construction."""
    for cls in (Command, Neighbour, Situation):
        assert not hasattr(cls, "__post_init__")


@settings(max_examples=100, deadline=None)
@given(
    rows=st.lists(
        st.tuples(st.text(max_size=3), pt, st.floats(-10.0, 10.0), st.floats(0.0, 50.0)),
        max_size=8,
    )
)
def test_fleet_neighbours(rows: list[tuple[str, tuple[float, float], float, float]]) -> None:
    """The fleet as the others see it: one Neighbour per UAV state, velocity from the
    heading and speed; and the crowd table of them is the obvious numpy array."""
    import math

    import numpy as np

    from uavfleet.sim.flight import _crowd_table

    states = [UAVState(u, 0.0, p, h, v) for u, p, h, v in rows]
    got = _values.fleet_neighbours([r[0] for r in rows], states)
    want = [
        Neighbour(
            s.id,
            s.position,
            (s.speed_mps * math.cos(s.heading_rad), s.speed_mps * math.sin(s.heading_rad)),
        )
        for s in states
    ]
    assert len(got) == len(want)
    for g, w in zip(got, want, strict=True):
        _same(g, w)
    if got:
        table = _crowd_table(got)
        ref = np.array([[*n.position, *n.velocity] for n in want], dtype=np.float64)
        assert table.shape == ref.shape
        assert table.tobytes() == ref.tobytes()
