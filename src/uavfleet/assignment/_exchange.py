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
