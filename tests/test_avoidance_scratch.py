"""The compiled potential field's scratch: a batched call decides every situation with one
float and one integer scratch sized for its largest profile, table and neighbour count, so
a situation must never read what an earlier one left there. Batches mixing vehicle kinds,
horizons (sample counts), candidate counts, obstacle tables and neighbour counts, in both
orders (largest first and last), must give the commands of one fresh call each, bit for bit;
and the candidates' sort is a stable argsort (the oracle: numpy's stable sort)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from test_avoidance_dense import dense_scene
from uavfleet.avoidance import _pf_kernel as kern
from uavfleet.avoidance.base import Situation
from uavfleet.avoidance.potential_field import PotentialFieldAvoider
from uavfleet.world import VehicleKind


def _mixed(seed: int) -> list[Situation]:
    """Situations of several dense scenes (each its own kind, configuration, crowd and
    obstacles), some stripped of their neighbours or obstacles, in a seeded order."""
    rng = np.random.default_rng(seed)
    sits: list[Situation] = []
    for j in range(4):
        kind = VehicleKind.MULTIROTOR if rng.random() < 0.5 else VehicleKind.FIXED_WING
        scene = dense_scene(int(rng.integers(2**31)), kind, int(rng.integers(1, 12)), j % 4)
        for s in scene[: int(rng.integers(1, len(scene) + 1))]:
            u = rng.random()
            if u < 0.2:
                s = replace(s, neighbours=())
            elif u < 0.4:
                s = replace(s, obstacles=())
            elif u < 0.5:
                s = replace(s, neighbours=s.neighbours[:1])
            sits.append(s)
    order = rng.permutation(len(sits))
    return [sits[i] for i in order]


def _same(a: object, b: object) -> bool:
    return a == b and repr(a) == repr(b)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_mixed_batches_decide_as_one_fresh_call_each(seed: int) -> None:
    sits = _mixed(seed)
    one = [PotentialFieldAvoider().command(s) for s in sits]
    batch = PotentialFieldAvoider()
    by_size = sorted(
        range(len(sits)), key=lambda i: (len(sits[i].neighbours), len(sits[i].obstacles))
    )
    for idx in (list(range(len(sits))), by_size, by_size[::-1]):
        got = batch.command_many([sits[i] for i in idx])
        assert all(_same(g, one[i]) for g, i in zip(got, idx, strict=True))
    # the same batch again on the same avoider (its buffers now hold the last call's)
    again = batch.command_many(sits)
    assert all(_same(g, o) for g, o in zip(again, one, strict=True))


def test_mixed_batches_really_mix() -> None:
    """The batches above hold both kinds, several sample counts and situations with and
    without neighbours and obstacles (else the test would not reach the scratch's reuse)."""
    kinds, ks, nb0, ob0, nbs, obs = set(), set(), 0, 0, set(), set()
    av = PotentialFieldAvoider()
    for seed in range(8):
        for s in _mixed(seed):
            kinds.add(s.spec.kind)
            ks.add(av._profile(s).k)
            nb0 += not s.neighbours
            ob0 += not s.obstacles
            nbs.add(len(s.neighbours))
            obs.add(len(s.obstacles))
    assert len(kinds) == 2 and len(ks) >= 3 and nb0 > 0 and ob0 > 0
    assert len(nbs) >= 4 and len(obs) >= 3


@settings(max_examples=200, deadline=None)
@given(st.lists(st.sampled_from([-1.5, 0.0, 0.25, 1.0, 2.0, math.inf, -0.0]), max_size=40))
def test_candidate_sort_is_numpys_stable_argsort(values: list[float]) -> None:
    v = np.array([*values, 0.0])  # never empty
    out = np.full(len(v) + 3, -7, dtype=np.int64)  # longer than needed: the rest untouched
    kern._argsort(v, len(v), out)
    np.testing.assert_array_equal(out[: len(v)], np.argsort(v, kind="stable"))
    assert (out[len(v) :] == -7).all()
