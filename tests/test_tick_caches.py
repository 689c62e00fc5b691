"""The tick's caches give what they stand for: a pop-up track's shapes are the pop-up's
own (``PopUp.shape_at``), coordinate for coordinate, at any sequence of times."""

from __future__ import annotations

import numpy as np
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from uavfleet.sim.knowledge import PopUpTrack
from uavfleet.world import PopUp

coord = st.floats(-1e4, 1e4, allow_nan=False) | st.sampled_from([0.0, -0.0])
speed = st.sampled_from([0.0, -0.0, 1.5, -3.0]) | st.floats(-50, 50, allow_nan=False)


@settings(max_examples=150, deadline=None)
@given(
    x=coord,
    y=coord,
    v=st.tuples(speed, speed),
    appears=st.floats(0, 100, allow_nan=False),
    times=st.lists(st.floats(0, 200, allow_nan=False) | st.sampled_from([0.1, 0.2]), max_size=12),
)
def test_track_shapes_are_the_popups(
    x: float, y: float, v: tuple[float, float], appears: float, times: list[float]
) -> None:
    p = PopUp("p", ((x, y), (x + 10.0, y), (x + 10.0, y + 5.0), (x, y + 5.0)), appears, v)
    tr = PopUpTrack(p)
    for t in [*times, *times[::-1]]:
        got, want = tr.shape_at(t), p.shape_at(t)
        a = shapely.get_coordinates(got)
        b = shapely.get_coordinates(want)
        assert a.tobytes() == b.tobytes()  # the same floats, signed zeros too
        assert np.array_equal(np.signbit(a), np.signbit(b))
