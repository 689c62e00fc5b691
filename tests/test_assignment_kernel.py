"""The sequence planner's compiled kernel against slow, obviously correct Python oracles."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavfleet.assignment import _kernel

INF = math.inf


def make(seed: int, n: int, m: int, blocked: float = 0.0):
    """Random Euclidean instance with some (UAV, task) pairs forbidden (inf in S)."""
    rng = np.random.default_rng(seed)
    starts = rng.uniform(0, 100, (n, 2))
    pts = rng.uniform(0, 100, (m, 2))
    S = np.linalg.norm(starts[:, None] - pts[None], axis=2)
    S[rng.random((n, m)) < blocked] = INF
    D = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    inv = 1.0 / rng.uniform(5, 20, n)
    return S, D, inv, rng


def random_plan(rng, S, n: int, m: int, placed: int):
    """Routes holding ``placed`` random tasks, each with a UAV allowed to take it (the
    lengths are left to ``lengths``)."""
    R = np.zeros((n, m), dtype=np.int64)
    cnt = np.zeros(n, dtype=np.int64)
    owner = np.full(m, -1, dtype=np.int64)
    for j in rng.permutation(m)[:placed]:
        ok = np.flatnonzero(np.isfinite(S[:, j]))
        if len(ok) == 0:
            continue
        k = int(rng.choice(ok))
        R[k, cnt[k]] = j
        cnt[k] += 1
        owner[j] = k
    return R, cnt, np.zeros(n), owner


def py_length(S, D, route, k) -> float:
    if len(route) == 0:
        return 0.0
    total = S[k, route[0]]
    for a, b in itertools.pairwise(route):
        total += D[a, b]
    return float(total)


def lengths(S, D, R, cnt):
    return np.array([py_length(S, D, list(R[k, : cnt[k]]), k) for k in range(len(cnt))])


def brute_best_insertion(S, D, R, cnt, length, inv, w, j):
    """Every (route, position): rebuild the route with j inserted and measure it."""
    n = len(cnt)
    mk = max(length[k] * inv[k] for k in range(n))
    best = (INF, -1, -1)
    for k in range(n):
        if not math.isfinite(S[k, j]):
            continue
        base = list(R[k, : cnt[k]])
        for p in range(len(base) + 1):
            new = [*base[:p], j, *base[p:]]
            d = py_length(S, D, new, k) - py_length(S, D, base, k)
            cost = max(length[k] * inv[k] + d * inv[k], mk) + w * d * inv[k]
            if cost < best[0] - 1e-9:
                best = (cost, k, p)
    return best


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 10**6),
    n=st.integers(1, 5),
    m=st.integers(2, 14),
    blocked=st.sampled_from([0.0, 0.3]),
)
def test_best_insertion_without_blinks_is_the_brute_force_optimum(seed, n, m, blocked):
    S, D, inv, rng = make(seed, n, m, blocked)
    R, cnt, _, owner = random_plan(rng, S, n, m, m - 1)
    length = lengths(S, D, R, cnt)
    j = int(np.flatnonzero(owner < 0)[0])
    w = 0.01 / n
    k, p, d = _kernel.best_insertion(S, D, R, cnt, length, inv, w, j, 0.0)
    cost, bk, _ = brute_best_insertion(S, D, R, cnt, length, inv, w, j)
    if bk < 0:
        assert k < 0
        return
    assert k >= 0
    mk = max(length * inv)
    got = max(length[k] * inv[k] + d * inv[k], mk) + w * d * inv[k]
    assert math.isclose(got, cost, rel_tol=1e-9, abs_tol=1e-9)
    # the reported increase is the true one at the reported position
    base = list(R[k, : cnt[k]])
    new = [*base[:p], j, *base[p:]]
    assert math.isclose(
        d, py_length(S, D, new, k) - py_length(S, D, base, k), rel_tol=1e-9, abs_tol=1e-9
    )


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 10**6),
    n=st.integers(1, 5),
    m=st.integers(2, 16),
    blocked=st.sampled_from([0.0, 0.3]),
)
def test_granular_insertion_with_every_neighbour_is_the_full_search(seed, n, m, blocked):
    """With all other tasks as neighbours the granular positions cover every position."""
    S, D, inv, rng = make(seed, n, m, blocked)
    R, cnt, _, owner = random_plan(rng, S, n, m, m - 1)
    length = lengths(S, D, R, cnt)
    pos = np.zeros(m, dtype=np.int64)
    for k in range(n):
        _kernel.reindex(R, cnt, pos, k)
    j = int(np.flatnonzero(owner < 0)[0])
    near = np.argsort(D[j] + np.where(np.arange(m) == j, INF, 0.0), kind="stable")[: m - 1]
    near_all = np.zeros((m, m - 1), dtype=np.int64)
    near_all[j] = near
    w = 0.01 / n
    full = _kernel.best_insertion(S, D, R, cnt, length, inv, w, j, 0.0)
    gran = _kernel.best_insertion_near(
        S, D, R, cnt, owner, pos, length, inv, w, j, 0.0, near_all, m - 1
    )
    assert (full[0] < 0) == (gran[0] < 0)
    if full[0] >= 0:
        mk = max(length * inv)

        def cost(k, d):
            return max(length[k] * inv[k] + d * inv[k], mk) + w * d * inv[k]

        assert math.isclose(cost(full[0], full[2]), cost(gran[0], gran[2]), abs_tol=1e-9)


def py_regret(S, D, routes, inv, w, pending):
    """Regret-2 insertion written the slow way (same rule, same tie-breaks)."""
    n = len(routes)
    routes = [list(r) for r in routes]
    alive = list(pending)
    while alive:
        length = [py_length(S, D, r, k) for k, r in enumerate(routes)]
        mk = max(length[k] * inv[k] for k in range(n))
        pick = None  # (regret, order index, k, position)
        for c, j in enumerate(pending):
            if j not in alive:
                continue
            options = []
            for k in range(n):
                if not math.isfinite(S[k, j]):
                    continue
                best_d, best_p = INF, 0
                for p in range(len(routes[k]) + 1):
                    new = [*routes[k][:p], j, *routes[k][p:]]
                    d = py_length(S, D, new, k) - length[k]
                    if d < best_d - 1e-12:
                        best_d, best_p = d, p
                cost = max(length[k] * inv[k] + best_d * inv[k], mk) + w * best_d * inv[k]
                options.append((cost, k, best_p))
            if not options:
                continue
            b1 = min(options, key=lambda o: (o[0], o[1]))
            rest = [o[0] for o in options if o is not b1]
            regret = (min(rest) - b1[0]) if rest else 1e18
            if pick is None or regret > pick[0] + 1e-9:
                pick = (regret, c, b1[1], b1[2])
        if pick is None:
            break
        _, c, k, p = pick
        routes[k].insert(p, pending[c])
        alive.remove(pending[c])
    return routes, alive


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 10**6),
    n=st.integers(1, 4),
    m=st.integers(1, 10),
    blocked=st.sampled_from([0.0, 0.4]),
)
def test_regret_insertion_equals_the_slow_oracle(seed, n, m, blocked):
    S, D, inv, rng = make(seed, n, m, blocked)
    R, cnt, _, owner = random_plan(rng, S, n, m, m // 3)
    length = lengths(S, D, R, cnt)
    pending = np.flatnonzero(owner < 0).astype(np.int64)
    start_routes = [list(R[k, : cnt[k]]) for k in range(n)]
    dropped = _kernel.regret_insert(S, D, R, cnt, length, owner, inv, 0.01 / n, pending)
    want, left = py_regret(S, D, start_routes, inv, 0.01 / n, list(pending))
    assert [list(R[k, : cnt[k]]) for k in range(n)] == want
    assert sorted(int(j) for j in pending[dropped]) == sorted(left)
    for k in range(n):
        assert all(owner[j] == k for j in R[k, : cnt[k]])


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10**6), m=st.integers(1, 9))
def test_two_opt_leaves_no_improving_reversal(seed, m):
    S, D, _, rng = make(seed, 1, m)
    R = np.zeros((1, m), dtype=np.int64)
    R[0] = rng.permutation(m)
    cnt = np.array([m], dtype=np.int64)
    length = lengths(S, D, R, cnt)
    before = length[0]
    _kernel.two_opt(S, D, R, cnt, length, 0)
    route = list(R[0])
    assert sorted(route) == list(range(m))
    assert math.isclose(length[0], py_length(S, D, route, 0), rel_tol=1e-12)
    assert length[0] <= before + 1e-9
    for i in range(m):
        for j in range(i + 1, m):
            rev = route[:i] + route[i : j + 1][::-1] + route[j + 1 :]
            assert py_length(S, D, rev, 0) >= length[0] - 1e-7


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 10**6),
    n=st.integers(1, 5),
    m=st.integers(2, 30),
    blocked=st.sampled_from([0.0, 0.3]),
    granular=st.sampled_from([0.0, 3.0]),
)
def test_anneal_keeps_a_valid_plan_and_never_worsens_the_best(seed, n, m, blocked, granular):
    S, D, inv, rng = make(seed, n, m, blocked)
    R, cnt, _, owner = random_plan(rng, S, n, m, m)
    length = lengths(S, D, R, cnt)
    routed = sorted(int(j) for j in np.flatnonzero(owner >= 0))
    w = 0.01 / n
    f0 = float(_kernel.objective(length, inv, w))
    mk = min(m - 1, 40)
    near = np.argsort(D + np.diag(np.full(m, INF)), axis=1, kind="stable")[:, :mk].astype(np.int64)
    home = S.min(axis=0)
    params = np.array([10.0, 10.0, 0.01, 0.5, 0.002, 0.0001, 1.0, granular])
    state = np.array([f0, f0, f0])
    cur = (R, cnt, length, owner)
    scratch = tuple(a.copy() for a in cur)
    best = tuple(a.copy() for a in cur)
    _kernel.seed_stream(seed)
    for it0 in range(0, 300, 100):  # in chunks, as the planner calls it
        _kernel.anneal(
            S, D, inv, w, w, near, home, params, *cur, *scratch, *best, state, it0, it0 + 100, 300
        )
    for plan in (cur, best):
        Rp, cp, lp, op = plan
        got = sorted(int(j) for k in range(n) for j in Rp[k, : cp[k]])
        assert got == routed  # every routed task exactly once
        for k in range(n):
            assert all(np.isfinite(S[k, j]) and op[j] == k for j in Rp[k, : cp[k]])
        np.testing.assert_allclose(lp, lengths(S, D, Rp, cp), rtol=1e-9, atol=1e-9)
    fb = float(_kernel.objective(best[2], inv, w))
    assert fb <= f0 + 1e-9
    assert math.isclose(fb, state[1], rel_tol=1e-12)
    # the best plan is at least as good as the current one
    assert fb <= float(_kernel.objective(cur[2], inv, w)) + 1e-9


@pytest.mark.parametrize("granular", [0.0, 5.0])
def test_anneal_is_deterministic_for_a_seed(granular):
    S, D, inv, _ = make(7, 4, 40)
    out = []
    for _ in range(2):
        R, cnt, length, owner = random_plan(np.random.default_rng(1), S, 4, 40, 40)
        length = lengths(S, D, R, cnt)
        w = 0.0025
        f0 = float(_kernel.objective(length, inv, w))
        near = np.argsort(D + np.diag(np.full(40, INF)), axis=1)[:, :39].astype(np.int64)
        cur = (R, cnt, length, owner)
        scratch = tuple(a.copy() for a in cur)
        best = tuple(a.copy() for a in cur)
        _kernel.seed_stream(123)
        state = np.array([f0, f0, f0])
        params = np.array([10.0, 10.0, 0.01, 0.5, 0.002, 0.0001, 1.0, granular])
        _kernel.anneal(
            S, D, inv, w, w, near, S.min(axis=0), params, *cur, *scratch, *best, state, 0, 500, 500
        )
        out.append([list(best[0][k, : best[1][k]]) for k in range(4)])
    assert out[0] == out[1]
