"""Compiled inner loop of the sequence planner: SISR ruin and recreate under annealing.

Owns the numba kernels :mod:`uavfleet.assignment.sequence` calls; the algorithm is the one
its docstring describes, written as plain loops over flat arrays so that numba compiles
it (one iteration costs a few microseconds instead of a few hundred in numpy).

Plan layout (shared by every kernel): ``R[k, :cnt[k]]`` is UAV ``k``'s route (task
indices), ``length[k]`` its length in m, ``owner[j]`` the UAV whose route holds task ``j``
(-1: none). ``S[k, j]``: distance from UAV ``k``'s position to task ``j`` (inf where ``k``
may not take ``j``); ``D[i, j]``: task to task; ``inv[k] = 1 / speed``. Routes are open:
nothing is added for the end of a route.

Objective: ``max_k t_k + w * sum_k t_k`` with ``t_k = length[k] * inv[k]``.

The random stream is numba's own (``seed_stream``): the same seed and inputs give the same
result; ``anneal`` may be called in chunks of iterations (the stream and the temperature
schedule continue across chunks).

Why one module (about 500 lines): the kernels call one another and share the plan layout
above; numba compiles and caches them per module, and a kernel split into another module
would be a second compilation unit with its own cache for the same arrays.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

INF = math.inf


@njit(cache=True)
def seed_stream(seed):
    np.random.seed(seed)


@njit(cache=True)
def route_length(S, D, R, cnt, k):
    c = cnt[k]
    if c == 0:
        return 0.0
    total = S[k, R[k, 0]]
    for i in range(1, c):
        total += D[R[k, i - 1], R[k, i]]
    return total


@njit(cache=True)
def insertion_delta(S, D, R, cnt, k, p, j):
    """Length increase of inserting task ``j`` at position ``p`` of route ``k``."""
    c = cnt[k]
    if p == 0:
        if c == 0:
            return S[k, j]
        b = R[k, 0]
        return S[k, j] + D[j, b] - S[k, b]
    a = R[k, p - 1]
    if p == c:
        return D[a, j]
    b = R[k, p]
    return D[a, j] + D[j, b] - D[a, b]


@njit(cache=True)
def best_insertion(S, D, R, cnt, length, inv, w, j, blink):
    """Cheapest position for ``j`` on the min-max cost ``max(t_k + dt, makespan) + w dt``;
    a position is skipped with probability ``blink`` (unless every one was).
    Returns (route, position, length increase), route -1 if ``j`` fits nowhere."""
    n = cnt.shape[0]
    mk = 0.0
    for k in range(n):
        tk = length[k] * inv[k]
        if tk > mk:
            mk = tk
    best, bk, bp, bd = INF, -1, -1, 0.0
    any_c, ak, ap, ad = INF, -1, -1, 0.0
    # positions to the next skipped one: i.i.d. skips drawn as geometric gaps
    gap = np.random.geometric(blink) if blink > 0.0 else -1
    for k in range(n):
        if not S[k, j] < INF:
            continue
        tk = length[k] * inv[k]
        ik = inv[k]
        for p in range(cnt[k] + 1):
            d = insertion_delta(S, D, R, cnt, k, p, j)
            nd = d * ik
            cost = max(tk + nd, mk) + w * nd
            gap -= 1
            if gap == 0:
                gap = np.random.geometric(blink)
                if cost < any_c:
                    any_c, ak, ap, ad = cost, k, p, d
                continue
            if cost < best:
                best, bk, bp, bd = cost, k, p, d
    if bk < 0 or (not best < INF):
        return ak, ap, ad
    return bk, bp, bd


@njit(cache=True)
def insert_at(R, cnt, owner, k, p, j):
    c = cnt[k]
    for i in range(c, p, -1):
        R[k, i] = R[k, i - 1]
    R[k, p] = j
    cnt[k] = c + 1
    owner[j] = k


@njit(cache=True)
def recreate(S, D, R, cnt, length, owner, inv, w, pending, npend, blink, touched):
    """Insert ``pending[:npend]`` in order at their cheapest positions; False if one fits
    nowhere (the plan is then partial)."""
    for i in range(npend):
        j = pending[i]
        k, p, d = best_insertion(S, D, R, cnt, length, inv, w, j, blink)
        if k < 0:
            return False
        insert_at(R, cnt, owner, k, p, j)
        length[k] += d
        touched[k] = True
    return True


@njit(cache=True)
def reindex(R, cnt, pos, k):
    """``pos[j]``: the position of each task of route ``k`` in it."""
    for i in range(cnt[k]):
        pos[R[k, i]] = i


@njit(cache=True)
def best_insertion_near(S, D, R, cnt, owner, pos, length, inv, w, j, blink, near, G):
    """:func:`best_insertion` over the positions worth looking at (granular): every
    route's first and last position, and the positions just before and after each of
    ``j``'s ``G`` nearest tasks (``pos``: each routed task's position in its route)."""
    n = cnt.shape[0]
    mk = 0.0
    for k in range(n):
        tk = length[k] * inv[k]
        if tk > mk:
            mk = tk
    best, bk, bp, bd = INF, -1, -1, 0.0
    any_c, ak, ap, ad = INF, -1, -1, 0.0
    gap = np.random.geometric(blink) if blink > 0.0 else -1
    for q in range(-n, min(G, near.shape[1])):
        if q < 0:  # route -q - 1: its first and last positions
            k = -q - 1
            if not S[k, j] < INF:
                continue
            p0, p1 = 0, cnt[k]
        else:
            t = near[j, q]
            k = owner[t]
            if k < 0 or not S[k, j] < INF:
                continue
            p0, p1 = pos[t], pos[t] + 1  # before and after t
            if p0 == 0:
                p0 = p1  # the first position is a route end, done above
            if p1 == cnt[k]:
                p1 = p0
        tk = length[k] * inv[k]
        ik = inv[k]
        for p in (p0, p1):
            d = insertion_delta(S, D, R, cnt, k, p, j)
            nd = d * ik
            cost = max(tk + nd, mk) + w * nd
            gap -= 1
            if gap == 0:
                gap = np.random.geometric(blink)
                if cost < any_c:
                    any_c, ak, ap, ad = cost, k, p, d
                continue
            if cost < best:
                best, bk, bp, bd = cost, k, p, d
    if bk < 0 or (not best < INF):
        return ak, ap, ad
    return bk, bp, bd


@njit(cache=True)
def recreate_near(
    S, D, R, cnt, length, owner, pos, inv, w, pending, npend, blink, touched, near, G
):
    """:func:`recreate` with the granular :func:`best_insertion_near` (``pos`` kept)."""
    for i in range(npend):
        j = pending[i]
        k, p, d = best_insertion_near(S, D, R, cnt, owner, pos, length, inv, w, j, blink, near, G)
        if k < 0:
            return False
        insert_at(R, cnt, owner, k, p, j)
        reindex(R, cnt, pos, k)
        length[k] += d
        touched[k] = True
    return True


@njit(cache=True)
def two_opt(S, D, R, cnt, length, k):
    """Best-improvement 2-opt on open route ``k`` (its start fixed, its end free)."""
    c = cnt[k]
    improved = False
    while c >= 2:
        best, bi, bj = -1e-9 * max(1.0, length[k]), -1, -1
        for i in range(c):
            # reverse R[k, i..jj]: links (prev -> R[i]) and (R[jj] -> next) change
            for jj in range(i + 1, c):
                if i == 0:
                    before = S[k, R[k, 0]]
                    after = S[k, R[k, jj]]
                else:
                    before = D[R[k, i - 1], R[k, i]]
                    after = D[R[k, i - 1], R[k, jj]]
                if jj + 1 < c:
                    before += D[R[k, jj], R[k, jj + 1]]
                    after += D[R[k, i], R[k, jj + 1]]
                delta = after - before
                if delta < best:
                    best, bi, bj = delta, i, jj
        if bi < 0:
            break
        lo, hi = bi, bj
        while lo < hi:
            R[k, lo], R[k, hi] = R[k, hi], R[k, lo]
            lo += 1
            hi -= 1
        length[k] = route_length(S, D, R, cnt, k)
        improved = True
    return improved


@njit(cache=True)
def objective(length, inv, w):
    mx, total = 0.0, 0.0
    for k in range(length.shape[0]):
        t = length[k] * inv[k]
        total += t
        if t > mx:
            mx = t
    return mx + w * total


@njit(cache=True)
def ruin(
    S, D, R, cnt, length, owner, inv, near, avg_removed, max_string, critical_seed, removed, touched
):
    """SISR string removal around a seed task (half the time one of the critical route);
    returns how many tasks went to ``removed``."""
    n = cnt.shape[0]
    routed, card, c, tmax = 0, 0, 0, -1.0
    for k in range(n):
        routed += cnt[k]
        if cnt[k] > 0:
            card += 1
        t = length[k] * inv[k]
        if t > tmax:
            tmax, c = t, k
    if routed == 0:
        return 0
    if cnt[c] > 0 and np.random.random() < critical_seed:
        seed = R[c, np.random.randint(cnt[c])]
    else:
        r = np.random.randint(routed)
        seed = -1
        for k in range(n):
            if r < cnt[k]:
                seed = R[k, r]
                break
            r -= cnt[k]
    ls_max = min(float(max_string), routed / max(1, card))
    ks_max = 4.0 * avg_removed / (1.0 + ls_max) - 1.0
    ks = int(np.random.uniform(1.0, ks_max + 1.0))
    nrem, nruined = 0, 0
    for q in range(-1, near.shape[1]):
        if nruined >= ks:
            break
        j = seed if q < 0 else near[seed, q]
        o = owner[j]
        if o < 0 or touched[o]:
            continue
        co = cnt[o]
        ell = int(np.random.uniform(1.0, min(float(co), ls_max) + 1.0))
        i = 0
        while R[o, i] != j:
            i += 1
        lo_min = max(0, i - ell + 1)
        lo_max = min(i, co - ell)
        lo = lo_min + np.random.randint(lo_max - lo_min + 1)
        for x in range(lo, lo + ell):
            t = R[o, x]
            removed[nrem] = t
            nrem += 1
            owner[t] = -1
        for x in range(lo + ell, co):
            R[o, x - ell] = R[o, x]
        cnt[o] = co - ell
        length[o] = route_length(S, D, R, cnt, o)
        touched[o] = True
        nruined += 1
    return nrem


@njit(cache=True)
def order(removed, nrem, home):
    """SISR's insertion orders, in place: random (1/2), far from the fleet first (0.35),
    close first (0.15)."""
    u = np.random.random()
    if u < 0.5:
        for i in range(nrem - 1, 0, -1):
            x = np.random.randint(i + 1)
            removed[i], removed[x] = removed[x], removed[i]
        return
    keys = np.empty(nrem)
    for i in range(nrem):
        keys[i] = -home[removed[i]] if u < 0.85 else home[removed[i]]
    idx = np.argsort(keys, kind="mergesort")
    tmp = removed[:nrem].copy()
    for i in range(nrem):
        removed[i] = tmp[idx[i]]


@njit(cache=True)
def _copy_routes(Ra, ca, la, Rb, cb, lb, ob, which):
    """Routes flagged in ``which`` from plan a to plan b (owners follow)."""
    for k in range(ca.shape[0]):
        if not which[k]:
            continue
        for x in range(cb[k]):
            t = Rb[k, x]
            if ob[t] == k:
                ob[t] = -1
        for x in range(ca[k]):
            Rb[k, x] = Ra[k, x]
            ob[Ra[k, x]] = k
        cb[k] = ca[k]
        lb[k] = la[k]


@njit(cache=True)
def anneal(
    S,
    D,
    inv,
    w,
    sa_w,
    near,
    home,
    params,
    R,
    cnt,
    length,
    owner,  # current plan (in/out)
    TR,
    tcnt,
    tlength,
    towner,  # scratch (a copy of the current plan on entry)
    BR,
    bcnt,
    blength,
    bowner,  # best plan (in/out)
    state,
    it0,
    it1,
    total,
):
    """Iterations ``it0..it1`` of ``total`` of ruin and recreate under annealing.

    ``params``: avg removed, max string, blink, critical seed, T0, Tf (relative to the
    starting objective), two-opt flag, granularity ``G`` (0: every position; else
    :func:`best_insertion_near` with ``G`` neighbours). ``state``: [f_cur (acceptance value), f_best,
    reference objective] carried across chunks."""
    n, m = cnt.shape[0], owner.shape[0]
    avg_removed, max_string, blink, critical_seed = params[0], params[1], params[2], params[3]
    t0, tf, use_two_opt = params[4] * state[2], params[5] * state[2], params[6] > 0.0
    G = int(params[7])
    removed = np.empty(m, dtype=np.int64)
    touched = np.zeros(n, dtype=np.bool_)
    allr = np.ones(n, dtype=np.bool_)
    tpos = np.zeros(m, dtype=np.int64)
    for k in range(n):
        reindex(TR, tcnt, tpos, k)
    for it in range(it0, it1):
        temp = t0 * (tf / t0) ** (it / total) if t0 > 0.0 else 0.0
        touched[:] = False
        nrem = ruin(
            S,
            D,
            TR,
            tcnt,
            tlength,
            towner,
            inv,
            near,
            avg_removed,
            max_string,
            critical_seed,
            removed,
            touched,
        )
        if nrem == 0:
            continue
        order(removed, nrem, home)
        if G > 0:
            for k in range(n):
                if touched[k]:
                    reindex(TR, tcnt, tpos, k)
            ok = recreate_near(
                S, D, TR, tcnt, tlength, towner, tpos, inv, w, removed, nrem, blink, touched,
                near, G,
            )  # fmt: skip
        else:
            ok = recreate(S, D, TR, tcnt, tlength, towner, inv, w, removed, nrem, blink, touched)
        if ok:
            for k in range(n):
                if touched[k]:
                    if use_two_opt:
                        two_opt(S, D, TR, tcnt, tlength, k)
                    tlength[k] = route_length(S, D, TR, tcnt, k)
            f = objective(tlength, inv, sa_w)
            accept = f < state[0] - temp * math.log(1.0 - np.random.random())
        else:
            accept = False
        if accept:
            _copy_routes(TR, tcnt, tlength, R, cnt, length, owner, touched)
            state[0] = f
            fb = objective(length, inv, w)
            if fb < state[1] - 1e-9:
                state[1] = fb
                _copy_routes(R, cnt, length, BR, bcnt, blength, bowner, allr)
        else:
            _copy_routes(R, cnt, length, TR, tcnt, tlength, towner, touched)
        if G > 0:
            for k in range(n):
                if touched[k]:
                    reindex(TR, tcnt, tpos, k)
    return state


@njit(cache=True)
def _best_positions(S, D, R, cnt, k, pending, alive, delta, pos):
    """Row ``k`` of the regret tables: the cheapest insertion of every alive pending task
    into route ``k`` (length increase and position; inf where ``k`` may not take it)."""
    for c in range(pending.shape[0]):
        if not alive[c]:
            continue
        j = pending[c]
        bd, bp = INF, 0
        if S[k, j] < INF:
            for p in range(cnt[k] + 1):
                d = insertion_delta(S, D, R, cnt, k, p, j)
                if d < bd:
                    bd, bp = d, p
        delta[k, c] = bd
        pos[k, c] = bp


@njit(cache=True)
def regret_insert(S, D, R, cnt, length, owner, inv, w, pending):
    """Regret-2 insertion of ``pending``: repeatedly place the task whose best and second
    best route differ most (cost ``max(t_k + dt, makespan) + w dt``; a task only one
    route can take goes first), at its cheapest position in its best route. Ties go to
    the lowest index. Returns a flag per pending task: True if no UAV can take it."""
    n, nj = cnt.shape[0], pending.shape[0]
    alive = np.ones(nj, dtype=np.bool_)
    delta = np.empty((n, nj))
    pos = np.zeros((n, nj), dtype=np.int64)
    for k in range(n):
        _best_positions(S, D, R, cnt, k, pending, alive, delta, pos)
    dropped = np.zeros(nj, dtype=np.bool_)
    for _ in range(nj):
        mk = 0.0
        for k in range(n):
            if length[k] * inv[k] > mk:
                mk = length[k] * inv[k]
        best_r, best_c, best_k = -INF, -1, -1
        for c in range(nj):
            if not alive[c]:
                continue
            b1, b2, k1 = INF, INF, -1
            for k in range(n):
                d = delta[k, c]
                if not d < INF:
                    continue
                nd = d * inv[k]
                cost = max(length[k] * inv[k] + nd, mk) + w * nd
                if cost < b1:
                    b2 = b1
                    b1, k1 = cost, k
                elif cost < b2:
                    b2 = cost
            if k1 < 0:
                continue
            r = b2 - b1 if b2 < INF else 1e18
            if r > best_r:
                best_r, best_c, best_k = r, c, k1
        if best_c < 0:
            break
        k, c = best_k, best_c
        insert_at(R, cnt, owner, k, pos[k, c], pending[c])
        length[k] += delta[k, c]
        alive[c] = False
        _best_positions(S, D, R, cnt, k, pending, alive, delta, pos)
    for c in range(nj):
        if alive[c]:
            dropped[c] = True
    return dropped
