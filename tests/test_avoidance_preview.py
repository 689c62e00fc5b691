"""A decision's lazy preview (:class:`uavfleet.avoidance.preview.Preview`) stands for the
tuple of ``(x, y)`` tuples it replaced: same length, items, slices, iteration, equality
both ways, hash, pickle round trip, numpy conversion, and so do the commands holding it.
The avoider's previews are those tuples exactly (against the output it was built from),
stay what they were when later calls reuse the output buffers, cannot be written, and a
batched decision leaves few tracked objects behind (what set off the collector)."""

from __future__ import annotations

import gc
import math
import pickle

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from test_avoidance_dense import _table, dense_scene
from uavfleet.avoidance.potential_field import PotentialFieldAvoider
from uavfleet.avoidance.preview import Preview
from uavfleet.world import Command, VehicleKind

coord = st.floats(allow_nan=False, width=64)
points = st.lists(st.tuples(coord, coord), max_size=30).map(tuple)


def _in_batch(pts: tuple[tuple[float, float], ...], pad: int, rows: int) -> Preview:
    """``pts`` as row ``rows - 1`` of a wider batch array (as the batched call builds it)."""
    xy = np.full((rows, len(pts) + pad, 2), 7.0)
    if pts:
        xy[rows - 1, : len(pts)] = pts
    xy.flags.writeable = False
    return Preview(xy, rows - 1, len(pts))


@settings(max_examples=300, deadline=None)
@given(pts=points, pad=st.integers(0, 3), rows=st.integers(1, 3), other=points)
def test_preview_is_the_tuple(
    pts: tuple[tuple[float, float], ...],
    pad: int,
    rows: int,
    other: tuple[tuple[float, float], ...],
) -> None:
    for p in (_in_batch(pts, pad, rows), Preview.of(pts)):
        assert len(p) == len(pts)
        assert bool(p) == bool(pts)
        assert list(p) == list(pts)
        assert tuple(p) == pts and p.points() == pts
        assert list(reversed(p)) == list(reversed(pts))
        for i in range(-len(pts) - 2, len(pts) + 2):
            if -len(pts) <= i < len(pts):
                item = p[i]
                assert item == pts[i] and type(item) is tuple
                assert all(type(v) is float for v in item)
                # bit for bit, zeros' signs included
                assert [math.copysign(1.0, v) for v in item] == [
                    math.copysign(1.0, v) for v in pts[i]
                ]
            else:
                with pytest.raises(IndexError):
                    p[i]
        for s in (slice(None), slice(1, None), slice(None, -1), slice(None, None, -2)):
            assert p[s] == pts[s]
        assert p == pts and pts == p
        assert (p != pts) is False and (pts != p) is False
        assert hash(p) == hash(pts)
        assert (p == other) == (pts == other) and (other == p) == (other == pts)
        assert (p == Preview.of(other)) == (pts == other)
        assert p != list(pts) or not pts  # a tuple is not equal to a list either
        if pts:
            assert pts[0] in p and p.index(pts[-1]) == pts.index(pts[-1])
            assert p.count(pts[0]) == pts.count(pts[0])
        back = pickle.loads(pickle.dumps(p))
        assert type(back) is Preview and back == p and hash(back) == hash(pts)
        arr = np.array(p)
        assert arr.shape == (len(pts), 2) or not pts
        np.testing.assert_array_equal(arr.reshape(-1, 2), np.array(pts, dtype=float).reshape(-1, 2))
        a, b = Command(0.5, 2.0, p), Command(0.5, 2.0, pts)
        assert a == b and b == a and hash(a) == hash(b)
        assert pickle.loads(pickle.dumps(a)) == b
        assert repr(p) == f"Preview({pts!r})"


def test_preview_cannot_be_written() -> None:
    p = Preview.of([(1.0, 2.0), (3.0, 4.0)])
    with pytest.raises(ValueError):
        np.asarray(p._xy)[0, 0, 0] = 5.0
    arr = np.array(p)  # a copy: writing it leaves the preview alone
    arr[0, 0] = 9.0
    assert p == ((1.0, 2.0), (3.0, 4.0))


@pytest.mark.parametrize("kind", [VehicleKind.MULTIROTOR, VehicleKind.FIXED_WING])
def test_avoider_previews_are_the_output_tuples(kind: VehicleKind) -> None:
    """Each decision's preview is the tuple the output held when it was made (one call and
    batched), and later calls, which reuse the output buffers, do not change it."""
    av = PotentialFieldAvoider()
    kept: list[tuple[Command, tuple[tuple[float, float], ...]]] = []
    for seed in range(12):
        sits = dense_scene(seed, kind, crowd=12, obstacles=seed % 3)
        batched = av.command_many(sits, _table(sits))
        for sit, b in zip(sits, batched, strict=True):
            a = av.command(sit)
            assert isinstance(a.preview, Preview) and isinstance(b.preview, Preview)
            now = tuple(tuple(map(float, q)) for q in np.array(a.preview))
            assert a.preview == now and b.preview == now and a == b
            kept += [(a, now), (b, now)]
    for cmd, now in kept:  # after every later call
        assert cmd.preview == now and hash(cmd.preview) == hash(now)


def test_batched_decisions_leave_few_tracked_objects() -> None:
    """What a batched call leaves behind for the collector: per decision its command and
    its preview (the tuples it replaced were 23 tracked objects per decision), and what
    the collector's young-generation counter (allocations less deallocations of tracked
    objects, a pass at 700) gains per decision (26 with the tuples)."""
    av = PotentialFieldAvoider()
    sits = dense_scene(5, VehicleKind.MULTIROTOR, crowd=24, obstacles=2)
    crowd = _table(sits)
    av.command_many(sits, crowd)  # caches filled
    gc.collect()
    gc.disable()
    try:
        old = {id(o) for o in gc.get_objects()}
        before = gc.get_count()[0]
        out = av.command_many(sits, crowd)
        counted = gc.get_count()[0] - before
        new = [o for o in gc.get_objects() if id(o) not in old]
    finally:
        gc.enable()
    assert len(out) == len(sits)
    assert len(new) <= 2 * len(sits) + 4, len(new)
    assert counted <= 6 * len(sits), counted
