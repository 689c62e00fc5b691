# mypy: allow-untyped-defs, allow-untyped-calls
# mypy: disable-error-code="call-arg"
"""The fleet's vehicle step (:func:`uavfleet.vehicles.fleet_step.step_many`) in one
compiled call: numpy's operations of :func:`~uavfleet.vehicles.kinematics.displacement`
and ``step_many``'s tail, element by element, written out in real arithmetic, so the same
floats bit for bit (tested against the numpy on random fleets in
``tests/test_step_kernel.py``).

What keeps it exact, operation by operation (each checked on this host by the tests):

* numpy's complex multiply (its SIMD loop, with fused multiply-adds on a CPU that has
  them) is ``re = fma(ar, br, -(ai * bi))``, ``im = fma(ar, bi, ai * br)``: :func:`_cmul`
  with ``llvm.fma`` (numba emits no fused operation by itself without ``fastmath``);
* a float meeting a complex is first cast to ``(x, 0.0)``; the products and sums of those
  zeros are kept, so even the signs of zero results are numpy's;
* numpy's complex divide is Smith's algorithm without fused operations (:func:`_cdiv`);
* ``exp(1j * x)`` is ``(cos x, sin x)`` of the C library (the real part of ``1j * x`` is a
  signed zero, ``exp(±0) = 1``; its imaginary part ``0 * 0 + x``, so ``-0.0`` turns into
  ``0.0``): :func:`_exp_i`; numba calls the same ``cos`` and ``sin``;
* ``np.clip`` is ``min(max(x, lo), hi)`` with numpy's ``a > b ? a : b`` (:func:`_clip`);
* the powers ``s**3`` and ``s**4`` of the series are numpy's, passed in (the same ``dt``
  for every vehicle);
* float ``%`` in numba is Python's (``fmod`` and the sign fix), as numpy's remainder.

Frame and units: local east-north plane, metres, seconds, m/s, radians (CCW from east).
"""

from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

SMALL_TURN = 1e-3  # as kinematics._SMALL_TURN
_TWO_PI = 2.0 * math.pi


@intrinsic
def _fma(typingctx, a, b, c):
    """``a * b + c`` rounded once (IEEE fused multiply-add)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        d = ir.DoubleType()
        fn = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(d, [d, d, d]), "llvm.fma.f64"
        )
        return builder.call(fn, args)

    return sig, codegen


@njit(cache=True, inline="always", error_model="numpy")
def _cmul(ar, ai, br, bi):
    return _fma(ar, br, -(ai * bi)), _fma(ar, bi, ai * br)


@njit(cache=True, inline="always", error_model="numpy")
def _cdiv(ar, ai, br, bi):
    abr = abs(br)
    abi = abs(bi)
    if abr >= abi:
        if abr == 0.0 and abi == 0.0:
            return ar / abr, ai / abr
        rat = bi / br
        scl = 1.0 / (br + bi * rat)
        return (ar + ai * rat) * scl, (ai - ar * rat) * scl
    rat = br / bi
    scl = 1.0 / (bi + br * rat)
    return (ar * rat + ai) * scl, (ai * rat - ar) * scl


@njit(cache=True, inline="always", error_model="numpy")
def _clip(x, lo, hi):
    t = x if (x != x or x > lo) else lo
    return t if (t != t or t < hi) else hi


@njit(cache=True, inline="always", error_model="numpy")
def _i_times(x):
    """``1j * x`` for a float ``x``: ``(0 + 1i) * (x + 0i)``."""
    return _cmul(0.0, 1.0, x, 0.0)


@njit(cache=True, inline="always", error_model="numpy")
def _exp_i(x):
    """``np.exp(1j * x)`` for a float ``x``: ``1j * x`` is ``(±0, 0 * 0 + x)`` (so -0.0
    turns into 0.0), and the exponential of ``±0 + i y`` is ``(cos y, sin y)``."""
    _, y = _i_times(x)
    return math.cos(y), math.sin(y)


@njit(cache=True, error_model="numpy")
def step_many(fixed, top, lim, acc, state, cmd, dt, s2, s3, s4, out):
    """One tick of every vehicle: ``state`` rows x, y, heading, speed (``(4, n)``), ``cmd``
    rows commanded turn rate and speed (``(2, n)``); ``fixed``, ``top``, ``lim``, ``acc``
    the specs' columns; ``s2, s3, s4`` numpy's ``dt**2``, ``dt**3``, ``dt**4``. Writes x, y,
    heading (wrapped) and speed after the tick into ``out`` (``(4, n)``, not ``state``)."""
    n = state.shape[1]
    s = dt
    for i in range(n):
        v0 = top[i] if fixed[i] else state[3, i]
        h0 = state[2, i]
        w = _clip(cmd[0, i], -lim[i], lim[i])
        if fixed[i]:
            a = 0.0
        else:
            target = _clip(cmd[1, i], 0.0, top[i])
            a = _clip((target - v0) / dt, -acc[i], acc[i])
        ws = w * s
        if abs(ws) < SMALL_TURN:
            # v0 * s + 0.5 * a * s**2 + 1j * w * (0.5 * v0 * s**2 + a * s**3 / 3.0)
            #   - 0.5 * w**2 * (v0 * s**3 / 3.0 + 0.25 * a * s**4)
            f = v0 * s + 0.5 * a * s2
            q = 0.5 * v0 * s2 + a * s3 / 3.0
            jr, ji = _i_times(w)
            tr, ti = _cmul(jr, ji, q, 0.0)
            pr, pi = f + tr, 0.0 + ti
            g = 0.5 * (w * w) * (v0 * s3 / 3.0 + 0.25 * a * s4)
            pr, pi = pr - g, pi - 0.0
        else:
            # ((v0 + a * s) * e - v0) / (1j * w) + a * (e - 1.0) / (w * w), e = exp(1j * ws)
            er, ei = _exp_i(ws)
            nr, ni = _cmul(v0 + a * s, 0.0, er, ei)
            nr, ni = nr - v0, ni - 0.0
            dr, di = _i_times(w)
            ar_, ai_ = _cdiv(nr, ni, dr, di)
            br_, bi_ = _cmul(a, 0.0, er - 1.0, ei - 0.0)
            br_, bi_ = _cdiv(br_, bi_, w * w, 0.0)
            pr, pi = ar_ + br_, ai_ + bi_
        hr, hi = _exp_i(h0)
        dx, dy = _cmul(hr, hi, pr, pi)
        v1 = v0 + a * dt
        out[0, i] = state[0, i] + dx
        out[1, i] = state[1, i] + dy
        out[2, i] = ((h0 + w * dt) + math.pi) % _TWO_PI - math.pi
        out[3, i] = v1 if v1 > 0.0 else 0.0


def powers(dt: float) -> tuple[float, float, float]:
    """numpy's ``s**2``, ``s**3``, ``s**4`` of an array of ``dt`` (what the reference's
    series multiplies by)."""
    s = np.full(1, dt)
    return float((s**2)[0]), float((s**3)[0]), float((s**4)[0])


@njit(cache=True, error_model="numpy")
def cos_sin(x):
    """``np.exp(1j * x)`` of each element as the kernel computes it (for the tests)."""
    c = np.empty_like(x)
    s = np.empty_like(x)
    for i in range(x.size):
        c[i], s[i] = _exp_i(x[i])
    return c, s


@njit(cache=True, error_model="numpy")
def wrap(h):
    """The kernel's heading wrap of each element (for the tests)."""
    out = np.empty_like(h)
    for i in range(h.size):
        out[i] = (h[i] + math.pi) % _TWO_PI - math.pi
    return out
