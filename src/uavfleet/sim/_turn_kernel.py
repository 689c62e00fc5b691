"""Compiled arithmetic of the fixed-wings' turn costs per asked pair
(:func:`uavfleet.sim.flyable_costs.dubins_pairs_of`), around numpy's ``arctan2``.

The same operations as the numpy expression of :func:`uavfleet.sim.flyable_costs.dubins_pairs`
on the same numbers, element by element, so the same floats: subtractions, products and
square roots are IEEE operations either way; ``np.maximum``, ``np.minimum`` and ``np.mod``
are written out as numpy defines them (NaN propagated, ``fmod`` then the divisor's sign);
the angles stay numpy's (``arctan2`` is called on the whole arrays between the two
kernels), and the tolerances ``(r (1 + 1e-12))^2`` and ``r^2`` come in computed by numpy.
Lengths in metres, angles in radians.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

F = npt.NDArray[np.float64]
Ix = npt.NDArray[np.int64]
B = npt.NDArray[np.bool_]

TWO_PI = 2.0 * math.pi


@njit(cache=True)
def turn_legs(
    gx: F, gy: F, poses: Ix, cxl: F, cyl: F, cxr: F, cyr: F, r: F, r2: F, rr: F
) -> tuple[F, F, F, B, F]:
    """Per pair ``k`` (goal ``gx[k], gy[k]``, pose ``poses[k]``) and turn direction (left
    ``0``, right ``1``: the circles' centres ``cx*, cy*`` per pose): the goal's offset
    from the centre ``dx, dy``, whether it lies outside the circle (``d^2 >= rr``) and the
    tangent length ``t = sqrt(max(0, d^2 - r^2))``; and the pair's radius."""
    n = len(gx)
    dx = np.empty((2, n))
    dy = np.empty((2, n))
    t = np.empty((2, n))
    ok = np.empty((2, n), dtype=np.bool_)
    rp = np.empty(n)
    for k in range(n):
        p = poses[k]
        rp[k] = r[p]
        for s in range(2):
            cx = cxl[p] if s == 0 else cxr[p]
            cy = cyl[p] if s == 0 else cyr[p]
            ex = gx[k] - cx
            ey = gy[k] - cy
            d2 = ex * ex + ey * ey
            dx[s, k] = ex
            dy[s, k] = ey
            ok[s, k] = d2 >= rr[p]
            v = d2 - r2[p]
            t[s, k] = math.sqrt(0.0 if v <= 0.0 else v)  # np.maximum(0.0, v)
    return dx, dy, t, ok, rp


@njit(cache=True)
def turn_costs(a: F, b: F, t: F, ok: B, poses: Ix, phil: F, phir: F, rp: F) -> F:
    """The shorter turn-then-line length per pair from :func:`turn_legs`' terms and
    numpy's angles ``a = arctan2(dy, dx)``, ``b = arctan2(t, r)`` (0 where the goal is
    inside a turning circle or the length is not finite)."""
    n = len(rp)
    out = np.empty(n)
    lim = TWO_PI - 1e-9
    for k in range(n):
        best = math.inf
        inside = False
        for s in range(2):
            direction = 1.0 if s == 0 else -1.0
            phi0 = phil[poses[k]] if s == 0 else phir[poses[k]]
            if not ok[s, k]:
                inside = True
            phi = a[s, k] - direction * b[s, k]
            x = direction * (phi - phi0)
            m = np.fmod(x, TWO_PI)  # np.mod: C fmod, then the divisor's sign
            if m != 0.0:
                if (m < 0.0) != (TWO_PI < 0.0):
                    m += TWO_PI
            else:
                m = 0.0
            sweep = 0.0 if m > lim else m
            if ok[s, k]:
                v = rp[k] * sweep + t[s, k]
                best = best if (best <= v or math.isnan(best)) else v  # np.minimum
        out[k] = 0.0 if (inside or not math.isfinite(best)) else best
    return out


def warm_up() -> None:
    """Load (or compile, once per machine) the two kernels."""
    z = np.zeros(1)
    i = np.zeros(1, dtype=np.int64)
    dx, dy, t, ok, rp = turn_legs(z, z, i, z, z, z, z, np.ones(1), np.ones(1), np.ones(1))
    turn_costs(dx, dy, t, ok, i, z, z, rp)
