"""Compiled driver of the negotiation's exchanges (:func:`uavfleet.assignment.negotiation.
negotiate_counts`): the same bids, claims and counts as the agents of
:class:`~uavfleet.assignment.negotiation.NegotiationAgent`, over flat arrays.

Layout: ``mat[i, j]`` agent ``i``'s cost for task ``j`` (ranks, inf: infeasible);
``order[i, :cnt[i]]`` its finite tasks cheapest first (a stable sort, so equal costs in task
order). The standing claims everyone knows are ``ccost[j], cuav[j]`` (``cuav[j] = -1``: no
claim); a claim ``(c, i)`` beats ``(ccost, cuav)`` when ``c < ccost``, or ``c == ccost`` and
``i < cuav`` (the pair order of the module docstring of the negotiation).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from numba import njit

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


@njit(cache=True)
def _beats(c: float, i: int, hc: float, hu: int) -> bool:
    return hu < 0 or c < hc or (c == hc and i < hu)


@njit(cache=True)
def exchanges(mat: FloatArray, order: IntArray, cnt: IntArray) -> tuple[IntArray, int, int, int]:
    """Run the exchanges until nobody bids. Returns ``(task, rounds, exchanges,
    messages)``: ``task[i]`` the task agent ``i`` holds (-1: none), ``rounds`` the
    exchanges with a conflict (two parties for one task, the standing claim included),
    ``messages`` the bids broadcast."""
    n, m = mat.shape
    ptr = np.zeros(n, dtype=np.int64)
    task = np.full(n, -1, dtype=np.int64)
    ccost = np.full(m, np.inf)
    cuav = np.full(m, -1, dtype=np.int64)
    free = np.arange(n)
    nfree = n
    bu = np.empty(n, dtype=np.int64)
    bt = np.empty(n, dtype=np.int64)
    bc = np.empty(n)
    parties = np.zeros(m, dtype=np.int64)
    outbid = np.empty(n, dtype=np.int64)
    rounds = 0
    n_exchanges = 0
    messages = 0
    while True:
        nb = 0
        for f in range(nfree):
            i = free[f]
            k = ptr[i]
            while k < cnt[i]:
                j = order[i, k]
                c = mat[i, j]
                if _beats(c, i, ccost[j], cuav[j]):
                    bu[nb] = i
                    bt[nb] = j
                    bc[nb] = c
                    nb += 1
                    break
                k += 1  # claims only get cheaper: this task is lost for good
            ptr[i] = k
        if nb == 0:
            break
        n_exchanges += 1
        messages += nb
        conflict = False
        for b in range(nb):
            j = bt[b]
            if parties[j] == 0 and cuav[j] >= 0:
                parties[j] = 1
            parties[j] += 1
            if parties[j] > 1:
                conflict = True
        for b in range(nb):
            parties[bt[b]] = 0
        rounds += conflict
        no = 0
        for b in range(nb):
            i, j, c = bu[b], bt[b], bc[b]
            hu = cuav[j]
            if _beats(c, i, ccost[j], hu):
                if hu >= 0 and task[hu] == j:
                    outbid[no] = hu
                    no += 1
                ccost[j] = c
                cuav[j] = i
        for b in range(nb):
            i, j = bu[b], bt[b]
            if cuav[j] == i:
                task[i] = j
            else:
                ptr[i] += 1
        for q in range(no):  # a standing holder that was outbid drops its task for good
            u = outbid[q]
            if task[u] >= 0 and cuav[task[u]] != u:
                task[u] = -1
                ptr[u] += 1
        nfree = 0
        for i in range(n):
            if task[i] < 0:
                free[nfree] = i
                nfree += 1
    return task, rounds, n_exchanges, messages


@njit(cache=True)
def lazy_exchanges(
    mat: FloatArray,
    known: npt.NDArray[np.bool_],
    lb: FloatArray,
    lost: npt.NDArray[np.bool_],
    task: IntArray,
    ccost: FloatArray,
    cuav: IntArray,
    counts: IntArray,
    want: npt.NDArray[np.bool_],
    chunk: int,
) -> bool:
    """:func:`exchanges` over a matrix known only in part: ``mat[i, j]`` is exact where
    ``known[i, j]``, elsewhere only ``lb[i, j] <= mat[i, j]`` is known. The state between
    calls is in the arrays (``lost[i, j]``: agent ``i`` dropped task ``j`` for good;
    ``task``, the claims ``ccost, cuav`` and ``counts = [rounds, exchanges, messages]``,
    start: all False / -1 / inf / -1 / 0).

    Each exchange, every agent without a task bids on the least ``(cost, task)`` among the
    tasks it has not dropped and whose claim it beats: the first such task in its cost
    order, which is the task :func:`exchanges` bids on (the tasks its pointer passed are
    either dropped or beaten by a claim, and a claim only gets cheaper). Before the bids
    are applied, an agent with a task not known that could come first (its bound is at
    most the best known bid, and the claim on it does not beat the bound) asks for it:
    then nothing of the exchange is applied, ``want`` gets the asked pairs (at most
    ``chunk`` per agent, least bound first) and the call returns False; the caller fills
    them in (``mat``, ``known``) and calls again. True: the exchanges are over (same
    bids, claims, counts and outcome as :func:`exchanges` on the whole matrix)."""
    n, m = mat.shape
    bu = np.empty(n, dtype=np.int64)
    bt = np.empty(n, dtype=np.int64)
    bc = np.empty(n)
    parties = np.zeros(m, dtype=np.int64)
    outbid = np.empty(n, dtype=np.int64)
    ask = np.empty(m, dtype=np.int64)
    ask_lb = np.empty(m)
    while True:
        nb = 0
        need = False
        for i in range(n):
            if task[i] >= 0:
                continue
            best = -1
            bcost = np.inf
            for j in range(m):
                if lost[i, j] or not known[i, j]:
                    continue
                c = mat[i, j]
                if c < bcost and _beats(c, i, ccost[j], cuav[j]):
                    bcost = c
                    best = j
            na = 0
            for j in range(m):
                if lost[i, j] or known[i, j]:
                    continue
                lo = lb[i, j]
                if lo > bcost or lo == np.inf:
                    continue
                if cuav[j] >= 0 and lo > ccost[j]:
                    continue  # even the bound does not beat the claim: never this task
                ask[na] = j
                ask_lb[na] = lo
                na += 1
            if na:
                need = True
                if na > chunk:
                    keep = np.argsort(ask_lb[:na], kind="mergesort")[:chunk]
                    for q in keep:
                        want[i, ask[q]] = True
                else:
                    for q in range(na):
                        want[i, ask[q]] = True
            elif best >= 0:
                bu[nb] = i
                bt[nb] = best
                bc[nb] = bcost
                nb += 1
        if need:
            return False
        if nb == 0:
            return True
        counts[1] += 1
        counts[2] += nb
        conflict = False
        for b in range(nb):
            j = bt[b]
            if parties[j] == 0 and cuav[j] >= 0:
                parties[j] = 1
            parties[j] += 1
            if parties[j] > 1:
                conflict = True
        for b in range(nb):
            parties[bt[b]] = 0
        counts[0] += conflict
        no = 0
        for b in range(nb):
            i, j, c = bu[b], bt[b], bc[b]
            hu = cuav[j]
            if _beats(c, i, ccost[j], hu):
                if hu >= 0 and task[hu] == j:
                    outbid[no] = hu
                    no += 1
                ccost[j] = c
                cuav[j] = i
        for b in range(nb):
            i, j = bu[b], bt[b]
            if cuav[j] == i:
                task[i] = j
            else:
                lost[i, j] = True
        for q in range(no):  # a standing holder that was outbid drops its task for good
            u = outbid[q]
            if task[u] >= 0 and cuav[task[u]] != u:
                lost[u, task[u]] = True
                task[u] = -1
