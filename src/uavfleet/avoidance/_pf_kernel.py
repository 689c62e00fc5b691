# mypy: allow-untyped-defs
"""Compiled decision of the potential-field avoider: one call per UAV per tick.

Owns the numba kernel :mod:`uavfleet.avoidance.potential_field` calls. One module on
purpose: it is one decision (screening, candidates, every cost term, the choice) sharing one
buffer layout, compiled and cached together. The algorithm is the
one :mod:`uavfleet.avoidance.potential_field_reference` documents (and is tested equal to
it); here it is written as plain loops over flat arrays, candidates x samples x neighbours
and x obstacle edges, without temporaries (one decision costs a few microseconds instead of
a few hundred in numpy). The arithmetic follows the reference expression by expression, so
the terms agree to rounding; ties are broken as the reference breaks them (first index
within ``TIE_TOL * max(1, |min|)`` of the minimum).

Array layouts (float64, C order, m, s, rad, m/s):

* ``X`` (per call): ``X_*`` indices below, then 4 values per neighbour ``(x, y, vx, vy)``.
* ``W`` (per vehicle, horizon and configuration; built once, cached): parameters ``W_*``,
  then the output area from ``W_OUT``: the preview (K+1 points, ``x, y`` interleaved), the
  chosen turn rate and speed, then the six cost terms (attraction, progress, obstacle,
  uav, hard, bias) x C candidates, then scratch space for the candidates' samples (x, y,
  cos, sin, speed: 5 x C x (K+1)).
* ``T`` ``(5, n, max(K+1, 3))``: fixed-wing: body-frame arcs of the spread turn rates (x, y, cos,
  sin) and in row 4 column 0 the turn rates; multirotor: the heading offset reached at each
  sample (rad), its cos and sin, in row 3 column 0 the turn-rate command of each offset and
  in row 4 columns 0-2 the three speed levels.
* ``E`` ``(edges, 6)``: the edge tables (:mod:`uavfleet.geometry.clearance`) of all
  obstacles of the situation, obstacle after obstacle; clearances and nearest boundary
  points are that module's compiled primitives.
* ``OB`` ``(obstacles, 9)``: first and end edge row, bounding box ``x0, y0, x1, y1``,
  velocity ``vx, vy``, known (1.0) or not (0.0).
* The candidates' sample arrays in ``W`` (x, y, cos, sin, speed; C x (K+1) each): x and y
  one row per candidate; a fixed-wing candidate's headings in its own row of cos and sin,
  its speeds the nominal row's; a multirotor's headings once per offset (rows ``1 + i``)
  and speeds once per level (rows ``1..3``), read through each candidate's row indices.
* Scratch (:func:`scratch_sizes`): every other working array of a decision, one float and
  one integer array (a batched call allocates them once for all its situations, sized for
  the largest; nothing is read from them before it is written in the same decision).

Return value: -1 the quiet short cut (nominal command, no scores), -2 full scoring that
left the nominal command (nothing active), -3 the same outcome as -2 proved before any
candidate is built (no obstacle in range and no neighbour able to come within reach of any
candidate, :func:`_all_far`; with the short cut only; the scores are not written),
otherwise the chosen candidate.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from uavfleet.geometry.clearance import nearest_vector, signed_clearance

# X: per call
X_PX, X_PY, X_H0, X_V0, X_WX, X_WY, X_HAS_WP, X_NOM_TURN, X_NOM_SPEED, X_NB = range(10)
X_HEAD = 10
# W: per profile
(
    W_KIND,  # 0 fixed-wing, 1 multirotor
    W_SIT_DT,  # the tick (s)
    W_DT,  # sample spacing (s)
    W_K,  # samples
    W_MARGIN,
    W_SEP,
    W_SEP_BUF,  # separation_m * (1 + SEPARATION_BUFFER)
    W_R_INF,
    W_LAM,  # decay length
    W_FLOOR,  # exp(-R / lambda)
    W_W_WP,
    W_W_OBS,
    W_W_UAV,
    W_C_OBS,
    W_SPEED,  # top speed (m/s)
    W_WMAX,
    W_ACCEL,
    W_SHORTCUT,
    W_N,  # spread turn rates (fixed-wing) or heading offsets (multirotor)
    W_C,  # candidates
    W_HORIZON,  # dt * k
    W_REACH,  # speed * horizon
    W_REACH_SIDE,  # max(speed * dt * k, 1e-9): the multirotor lean's scale
    W_HARD,
    W_BIAS,
    W_PROGRESS,
    W_TIE,
    W_DT2,  # dt**2, dt**3, dt**4 (as Python's pow gives them, like the reference's series)
    W_DT3,
    W_DT4,
    W_PARTIAL,  # output: 1.0 when the last full decision left some candidates unscored
) = range(31)
W_OUT = 32

_SMALL_TURN = 1e-3


@njit(cache=True)
def _first_min_row(v, n, tie):
    """First index of ``v[:n]`` within ``tie * max(1, |min|)`` of the minimum."""
    m = v[0]
    for i in range(1, n):
        if v[i] < m:
            m = v[i]
    thr = m + tie * max(1.0, abs(m))
    for i in range(n):
        if v[i] <= thr:
            return i
    return 0


@njit(cache=True)
def _first_at_most(v, n, thr):
    """First index of ``v[:n]`` not above ``thr``."""
    for i in range(n):
        if v[i] <= thr:
            return i
    return 0


@njit(cache=True)
def _cos(nx, ny, vx, vy):
    num = nx * vx + ny * vy
    den = math.sqrt((nx * nx + ny * ny) * (vx * vx + vy * vy))
    if den > 1e-12:
        return num / max(den, 1e-12)
    return 0.0


@njit(cache=True)
def _decay(d, r, lam, floor):
    if d < r:
        g = (math.exp(-d / lam) - floor) / (1.0 - floor)
        return max(g, 0.0)
    return 0.0


@njit(cache=True)
def _speed_level(target, v0, speed, tk, accel):
    """Multirotor speed (m/s) at time ``tk`` toward ``target`` (the reference's profile)."""
    tgt = min(max(target, 0.0), speed)
    dv = tgt - v0
    ar = tk * accel
    v = v0 + min(max(dv, -ar), ar)
    return max(v, 0.0)


@njit(cache=True)
def _integrate(x, y, ch, sh, h, v, c, W, px, py):
    """Positions of candidate row ``c`` from its boundary headings ``h`` (with their cos and
    sin in ``ch``, ``sh``) and speeds ``v`` (the kinematics' closed form per tick)."""
    k = int(W[W_K])
    dt = W[W_DT]
    s = dt
    s2 = W[W_DT2]
    s3 = W[W_DT3]
    s4 = W[W_DT4]
    accx = 0.0
    accy = 0.0
    x[c, 0] = px
    y[c, 0] = py
    for j in range(k):
        c0 = ch[c, j]
        s0 = sh[c, j]
        c1 = ch[c, j + 1]
        s1 = sh[c, j + 1]
        v0 = v[c, j]
        v1 = v[c, j + 1]
        wdt = h[j + 1] - h[j]
        a = (v1 - v0) / dt
        w = wdt / dt
        if abs(wdt) < _SMALL_TURN:
            re = v0 * s + 0.5 * a * s2 - 0.5 * (w * w) * (v0 * s3 / 3.0 + 0.25 * a * s4)
            im = w * (0.5 * v0 * s2 + a * s3 / 3.0)
            dx = c0 * re - s0 * im
            dy = s0 * re + c0 * im
        else:
            iw = 1.0 / w
            aw2 = a * iw * iw
            dx = (v1 * s1 - v0 * s0) * iw + aw2 * (c1 - c0)
            dy = (v0 * c0 - v1 * c1) * iw + aw2 * (s1 - s0)
        accx += dx
        accy += dy
        x[c, j + 1] = accx + px
        y[c, j + 1] = accy + py


@njit(cache=True)
def _nominal_path(X, W, x, y, ch, sh, spd, h):
    """Row 0 of the candidate arrays: the nominal command flown over the horizon."""
    k = int(W[W_K])
    dt = W[W_DT]
    px = X[X_PX]
    py = X[X_PY]
    h0 = X[X_H0]
    wmax = W[W_WMAX]
    speed = W[W_SPEED]
    if W[W_KIND] == 0.0:
        w0 = min(max(X[X_NOM_TURN], -wmax), wmax)
        c0 = math.cos(h0)
        s0 = math.sin(h0)
        small = abs(w0) * (k * dt) < _SMALL_TURN
        r = speed / w0 if not small else 0.0
        for i in range(k + 1):
            tk = i * dt
            wt = w0 * tk
            hh = h0 + wt
            ch[0, i] = math.cos(hh)
            sh[0, i] = math.sin(hh)
            spd[0, i] = speed
            if small:
                vt = speed * tk
                x[0, i] = px + vt * (c0 - s0 * 0.5 * wt - c0 * wt * wt / 6.0)
                y[0, i] = py + vt * (s0 + c0 * 0.5 * wt - s0 * wt * wt / 6.0)
            else:
                x[0, i] = px + r * (sh[0, i] - s0)
                y[0, i] = py + r * (c0 - ch[0, i])
        return
    w = min(max(X[X_NOM_TURN], -wmax), wmax)
    for i in range(k + 1):
        tk = i * dt
        h[i] = h0 + w * tk
        ch[0, i] = math.cos(h[i])
        sh[0, i] = math.sin(h[i])
        spd[0, i] = _speed_level(X[X_NOM_SPEED], X[X_V0], speed, tk, W[W_ACCEL])
    _integrate(x, y, ch, sh, h, spd, 0, W, px, py)


@njit(cache=True)
def _write_preview(W, x, y, c, k):
    o = W_OUT
    for i in range(k + 1):
        W[o + 2 * i] = x[c, i]
        W[o + 2 * i + 1] = y[c, i]


@njit(cache=True)
def _all_far(X, W, nb_idx, J):
    """True when none of the neighbours ``nb_idx[:J]`` passes the neighbour screening of
    :func:`decide` (the ring test before the pair loop) for any candidate: there the ring
    at sample ``i`` is ``far`` plus the largest distance a candidate's sample lies from the
    UAV's position; here that distance is bounded without building the candidates, by the
    top speed (a multirotor's current speed when above it) times the sample's time. The
    bound is an upper bound of the exact distance (the closed forms never leave the arc's
    length; slack far above rounding), so "all far" here implies "none close" there."""
    k = int(W[W_K])
    dt = W[W_DT]
    sep = W[W_SEP]
    sepb = W[W_SEP_BUF]
    r_inf = W[W_R_INF]
    vmax = W[W_SPEED]
    if W[W_KIND] != 0.0:
        vmax = max(vmax, X[X_V0])
    far = max(sep + r_inf, sepb) * (1.0 + 1e-6) + 1e-6
    px = X[X_PX]
    py = X[X_PY]
    for jj in range(J):
        b = X_HEAD + 4 * nb_idx[jj]
        for i in range(k):
            tk = (i + 1) * dt
            reach = vmax * tk * (1.0 + 1e-6) + 1e-6
            rr = far + reach * (1.0 + 1e-9) + 1e-9
            ax = X[b] + tk * X[b + 2]
            ay = X[b + 1] + tk * X[b + 3]
            ddx = ax - px
            ddy = ay - py
            if ddx * ddx + ddy * ddy < rr * rr * (1.0 + 1e-9):
                return False
    return True


@njit(cache=True)
def scratch_sizes(k, C, nobs, n_all):
    """Float and integer scratch lengths :func:`_decide` needs for ``k`` samples, ``C``
    candidates, ``nobs`` obstacles and ``n_all`` neighbours."""
    nf = 6 * C + 24 * k + 1 + 2 * n_all * k + 4 * n_all
    ni = nobs + 2 * n_all + 4 * C + k
    return nf, ni


@njit(cache=True)
def decide(X, W, T, E, OB):
    """The avoider's decision for one situation (module doc): writes the preview, command
    and cost terms into ``W``'s output area and returns the candidate code."""
    nf, ni = scratch_sizes(int(W[W_K]), int(W[W_C]), OB.shape[0], int(X[X_NB]))
    return _decide(X, W, T, E, OB, np.empty(nf), np.empty(ni, np.int64))


@njit(cache=True)
def _decide(X, W, T, E, OB, F, NI):
    """:func:`decide` with its scratch: ``F`` float and ``NI`` integer arrays of at least
    :func:`scratch_sizes` (their contents on entry are never read)."""
    k = int(W[W_K])
    dt = W[W_DT]
    n = int(W[W_N])
    C = int(W[W_C])
    tie = W[W_TIE]
    margin = W[W_MARGIN]
    r_inf = W[W_R_INF]
    lam = W[W_LAM]
    floor = W[W_FLOOR]
    horizon = W[W_HORIZON]
    reach = W[W_REACH]
    px = X[X_PX]
    py = X[X_PY]
    h0 = X[X_H0]
    has_wp = X[X_HAS_WP] != 0.0
    wx = X[X_WX]
    wy = X[X_WY]
    fixed = W[W_KIND] == 0.0
    o_turn = W_OUT + 2 * (k + 1)
    o_terms = o_turn + 2

    # -- what can matter at all (the reference's exact screening) ---------------------------
    nobs = OB.shape[0]
    n_all = int(X[X_NB])
    # scratch: integer arrays, then float arrays (what were per-call allocations)
    kind = NI[0:nobs]  # 0 dropped, 1 known, 2 unknown
    nb_idx = NI[nobs : nobs + n_all]
    near = NI[nobs + n_all : nobs + 2 * n_all]
    oi = nobs + 2 * n_all
    order = NI[oi : oi + C]
    done = NI[oi + C : oi + 2 * C]
    hrow = NI[oi + 2 * C : oi + 3 * C]  # each candidate's row of ``ch``, ``sh``
    vrow = NI[oi + 3 * C : oi + 4 * C]  # and of ``spd``
    small = NI[oi + 4 * C : oi + 4 * C + k]
    turn = F[0:C]
    cspeed = F[C : 2 * C]
    lean = F[2 * C : 3 * C]
    ba = F[3 * C : 4 * C]
    lbc = F[4 * C : 5 * C]
    tot = F[5 * C : 6 * C]
    of = 6 * C
    al = F[of : of + 3 * k].reshape((3, k))
    p1 = F[of + 3 * k : of + 6 * k].reshape((3, k))
    p2 = F[of + 6 * k : of + 9 * k].reshape((3, k))
    p3 = F[of + 9 * k : of + 12 * k].reshape((3, k))
    of += 12 * k
    ww = F[of : of + k]
    hw2 = F[of + k : of + 2 * k]
    iw = F[of + 2 * k : of + 3 * k]
    dcs = F[of + 3 * k : of + 4 * k]
    dss = F[of + 4 * k : of + 5 * k]
    of += 5 * k
    viol_o = F[of : of + k]
    sdu = F[of + k : of + 2 * k]
    ring2 = F[of + 2 * k : of + 3 * k]
    dmin = F[of + 3 * k : of + 4 * k]
    d2 = F[of + 4 * k : of + 5 * k]
    viol_u = F[of + 5 * k : of + 6 * k]
    of += 6 * k
    hnom = F[of : of + k + 1]
    of += k + 1
    qx = F[of : of + n_all * k].reshape((n_all, k))
    qy = F[of + n_all * k : of + 2 * n_all * k].reshape((n_all, k))
    of += 2 * n_all * k
    nbox = F[of : of + 4 * n_all].reshape((n_all, 4))
    for o in range(nobs):
        kind[o] = 0
    n_unknown = 0
    n_known = 0
    for o in range(nobs):
        slack = reach + math.hypot(OB[o, 6], OB[o, 7]) * horizon + margin
        ddx = max(OB[o, 2] - px, 0.0, px - OB[o, 4])
        ddy = max(OB[o, 3] - py, 0.0, py - OB[o, 5])
        lb = math.hypot(ddx, ddy)
        if OB[o, 8] == 0.0 and lb <= slack + r_inf:
            kind[o] = 2
            n_unknown += 1
        elif OB[o, 8] != 0.0 and lb <= slack:
            kind[o] = 1
            n_known += 1
    sep = W[W_SEP]
    J = 0
    for j in range(n_all):
        b = X_HEAD + 4 * j
        ddx = X[b] - px
        ddy = X[b + 1] - py
        # |v| <= |vx| + |vy|: a neighbour beyond this looser reach is out for certain (its
        # squared distance compared with a relative slack far above rounding); the exact
        # test runs only for the others
        loose = reach + (abs(X[b + 2]) + abs(X[b + 3])) * horizon + r_inf + sep
        if ddx * ddx + ddy * ddy > loose * loose * (1.0 + 1e-9):
            continue
        d = math.hypot(ddx, ddy)
        if d <= reach + math.hypot(X[b + 2], X[b + 3]) * horizon + r_inf + sep:
            nb_idx[J] = j
            J += 1

    cells = C * (k + 1)
    o_scr = o_terms + 6 * C
    x = W[o_scr : o_scr + cells].reshape((C, k + 1))
    y = W[o_scr + cells : o_scr + 2 * cells].reshape((C, k + 1))
    ch = W[o_scr + 2 * cells : o_scr + 3 * cells].reshape((C, k + 1))
    sh = W[o_scr + 3 * cells : o_scr + 4 * cells].reshape((C, k + 1))
    spd = W[o_scr + 4 * cells : o_scr + 5 * cells].reshape((C, k + 1))
    _nominal_path(X, W, x, y, ch, sh, spd, hnom)

    if W[W_SHORTCUT] != 0.0 and J == 0 and n_unknown == 0:
        free = True
        if n_known > 0:
            for o in range(nobs):
                if kind[o] == 0 or not free:
                    continue
                e0 = int(OB[o, 0])
                e1 = int(OB[o, 1])
                for i in range(1, k + 1):
                    tk = i * dt
                    sd = signed_clearance(E, e0, e1, x[0, i], y[0, i], tk * OB[o, 6], tk * OB[o, 7])
                    if sd < margin:
                        free = False
                        break
        if free:
            _write_preview(W, x, y, 0, k)
            W[o_turn] = X[X_NOM_TURN]
            W[o_turn + 1] = X[X_NOM_SPEED]
            return -1

    if W[W_SHORTCUT] != 0.0 and n_known + n_unknown == 0 and _all_far(X, W, nb_idx, J):
        # no candidate can come near any neighbour: full scoring would leave the nominal
        # command (-2) with every term but the attraction 0; its scores are left unwritten
        _write_preview(W, x, y, 0, k)
        W[o_turn] = X[X_NOM_TURN]
        W[o_turn + 1] = X[X_NOM_SPEED]
        return -3

    # -- candidates ----------------------------------------------------------------------
    if has_wp:
        d_wp = math.hypot(wx - px, wy - py)
        if d_wp > 1e-9:
            refx = (wx - px) / d_wp
            refy = (wy - py) / d_wp
        else:
            refx = math.cos(h0)
            refy = math.sin(h0)
    else:
        d_wp = 0.0
        refx = math.cos(h0)
        refy = math.sin(h0)
    wmax = W[W_WMAX]
    speed = W[W_SPEED]
    c0 = math.cos(h0)
    s0 = math.sin(h0)
    if fixed:
        w0 = min(max(X[X_NOM_TURN], -wmax), wmax)
        turn[0] = w0
        for i in range(n):
            c = 1 + i
            turn[c] = T[4, i, 0]
            for kk in range(k + 1):
                bx = T[0, i, kk]
                by = T[1, i, kk]
                bc = T[2, i, kk]
                bs = T[3, i, kk]
                x[c, kk] = px + c0 * bx - s0 * by
                y[c, kk] = py + s0 * bx + c0 * by
                ch[c, kk] = c0 * bc - s0 * bs
                sh[c, kk] = s0 * bc + c0 * bs
        # every candidate flies the top speed: the nominal row's speeds (all ``speed``)
        for c in range(C):
            hrow[c] = c
            vrow[c] = 0
            cspeed[c] = speed
            lean[c] = turn[c] / wmax
    else:
        turn[0] = X[X_NOM_TURN]
        cspeed[0] = X[X_NOM_SPEED]
        v0 = X[X_V0]
        accel = W[W_ACCEL]
        # the speed profile depends on the level only, the heading profile on the offset
        # only: each is computed once (speed level ``lv`` in row ``1 + lv`` of ``spd``,
        # offset ``i`` in row ``1 + i`` of ``ch`` and ``sh``; candidate ``c`` reads rows
        # ``vrow[c]`` and ``hrow[c]``) and the tick's closed form combines them
        vl = spd[1:4]
        hrow[0] = 0
        vrow[0] = 0
        for lv in range(3):
            for kk in range(k + 1):
                vl[lv, kk] = _speed_level(T[4, 0, lv], v0, speed, kk * dt, accel)
            for j in range(k):
                al[lv, j] = (vl[lv, j + 1] - vl[lv, j]) / dt
        s1 = dt
        s2 = W[W_DT2]
        s3 = W[W_DT3]
        s4 = W[W_DT4]
        # the closed form's factors that depend on the speed level and the tick only (the
        # same operations in the same order as written out per candidate: same values)
        for lv in range(3):
            for j in range(k):
                va = vl[lv, j]
                a = al[lv, j]
                p1[lv, j] = va * s1 + 0.5 * a * s2
                p2[lv, j] = va * s3 / 3.0 + 0.25 * a * s4
                p3[lv, j] = 0.5 * va * s2 + a * s3 / 3.0
        for i in range(n):
            hc = ch[1 + i]
            hs = sh[1 + i]
            for kk in range(k + 1):
                ca = T[1, i, kk]
                sa = T[2, i, kk]
                hc[kk] = c0 * ca - s0 * sa
                hs[kk] = s0 * ca + c0 * sa
            for j in range(k):
                wdt = (h0 + T[0, i, j + 1]) - (h0 + T[0, i, j])
                w = wdt / dt
                ww[j] = w
                hw2[j] = 0.5 * (w * w)
                small[j] = 1 if abs(wdt) < _SMALL_TURN else 0
                iw[j] = 1.0 / w if small[j] == 0 else 0.0
                dcs[j] = hc[j + 1] - hc[j]
                dss[j] = hs[j + 1] - hs[j]
            # the three speed levels of this offset side by side (three independent sums:
            # each candidate's operations and their order are those of one at a time)
            ca_ = 1 + 3 * i
            for lv in range(3):
                c = ca_ + lv
                hrow[c] = 1 + i
                vrow[c] = 1 + lv
                turn[c] = T[3, i, 0]
                cspeed[c] = T[4, 0, lv]
                x[c, 0] = px
                y[c, 0] = py
            ax0 = ay0 = ax1 = ay1 = ax2 = ay2 = 0.0
            for j in range(k):
                cc0 = hc[j]
                ss0 = hs[j]
                if small[j] != 0:
                    hw = hw2[j]
                    wj = ww[j]
                    re = p1[0, j] - hw * p2[0, j]
                    im = wj * p3[0, j]
                    dx0 = cc0 * re - ss0 * im
                    dy0 = ss0 * re + cc0 * im
                    re = p1[1, j] - hw * p2[1, j]
                    im = wj * p3[1, j]
                    dx1 = cc0 * re - ss0 * im
                    dy1 = ss0 * re + cc0 * im
                    re = p1[2, j] - hw * p2[2, j]
                    im = wj * p3[2, j]
                    dx2 = cc0 * re - ss0 * im
                    dy2 = ss0 * re + cc0 * im
                else:
                    inv = iw[j]
                    hs1 = hs[j + 1]
                    hc1 = hc[j + 1]
                    dc = dcs[j]
                    ds = dss[j]
                    va = vl[0, j]
                    vb = vl[0, j + 1]
                    aw2 = al[0, j] * inv * inv
                    dx0 = (vb * hs1 - va * ss0) * inv + aw2 * dc
                    dy0 = (va * cc0 - vb * hc1) * inv + aw2 * ds
                    va = vl[1, j]
                    vb = vl[1, j + 1]
                    aw2 = al[1, j] * inv * inv
                    dx1 = (vb * hs1 - va * ss0) * inv + aw2 * dc
                    dy1 = (va * cc0 - vb * hc1) * inv + aw2 * ds
                    va = vl[2, j]
                    vb = vl[2, j + 1]
                    aw2 = al[2, j] * inv * inv
                    dx2 = (vb * hs1 - va * ss0) * inv + aw2 * dc
                    dy2 = (va * cc0 - vb * hc1) * inv + aw2 * ds
                ax0 += dx0
                ay0 += dy0
                ax1 += dx1
                ay1 += dy1
                ax2 += dx2
                ay2 += dy2
                x[ca_, j + 1] = ax0 + px
                y[ca_, j + 1] = ay0 + py
                x[ca_ + 1, j + 1] = ax1 + px
                y[ca_ + 1, j + 1] = ay1 + py
                x[ca_ + 2, j + 1] = ax2 + px
                y[ca_ + 2, j + 1] = ay2 + py
        rs = W[W_REACH_SIDE]
        for c in range(C):
            side = refx * (y[c, k] - py) - refy * (x[c, k] - px)
            lean[c] = min(max(side / rs, -1.0), 1.0)

    attraction = W[o_terms : o_terms + C]
    progress = W[o_terms + C : o_terms + 2 * C]
    obstacle = W[o_terms + 2 * C : o_terms + 3 * C]
    uav = W[o_terms + 3 * C : o_terms + 4 * C]
    hard = W[o_terms + 4 * C : o_terms + 5 * C]
    bias = W[o_terms + 5 * C : o_terms + 6 * C]

    # -- Eq. 6 (corrected) and the progress term -----------------------------------------
    w_wp = W[W_W_WP]
    if has_wp:
        d0 = max(d_wp, 1e-6)
        den = max(min(reach, d0), 1e-6)
        for c in range(C):
            m = math.inf
            for i in range(1, k + 1):
                ddx = x[c, i] - wx
                ddy = y[c, i] - wy
                q = ddx * ddx + ddy * ddy
                if q < m:
                    m = q
            dc = math.sqrt(m)
            attraction[c] = w_wp * (1.0 - math.exp(-dc / d0))
            gain = (d0 - dc) / den
            progress[c] = W[W_PROGRESS] * min(max(1.0 - gain, 0.0), 2.0)
    else:
        tx = x[0, k]
        ty = y[0, k]
        d0 = max(reach, 1e-6)
        for c in range(C):
            dc = math.hypot(x[c, k] - tx, y[c, k] - ty)
            attraction[c] = w_wp * (1.0 - math.exp(-dc / d0))
            progress[c] = 0.0
    for c in range(C):
        obstacle[c] = 0.0
        uav[c] = 0.0
        hard[c] = 0.0

    hp = W[W_HARD]
    has_obs = n_known + n_unknown > 0
    scale_o = max(margin, 1.0)
    w_obs = W[W_W_OBS]
    c_obs = W[W_C_OBS]

    # -- other UAVs, predicted at constant velocity: what all candidates share -----------
    sepb = W[W_SEP_BUF]
    scale_u = max(sepb, 1.0)
    w_uav = W[W_W_UAV]
    # Exact pruning (the terms are unchanged): a pair whose samples all stay at least
    # ``far`` apart has g = 0 and no separation violation. A neighbour whose predicted
    # positions are farther than ``far + max_c |x_c(t_i) - p0|`` from the UAV's position
    # at every sample is such a pair for every candidate and is skipped altogether.
    far = max(sep + r_inf, sepb) * (1.0 + 1e-6) + 1e-6
    far2 = far * far
    sepb2 = sepb * sepb * (1.0 + 1e-9)
    JN = 0
    if J > 0:
        for i in range(k):
            m = 0.0
            for c in range(C):
                ddx = x[c, i + 1] - px
                ddy = y[c, i + 1] - py
                q = ddx * ddx + ddy * ddy
                if q > m:
                    m = q
            rr = far + math.sqrt(m) * (1.0 + 1e-9) + 1e-9
            ring2[i] = rr * rr
        for jj in range(J):
            b = X_HEAD + 4 * nb_idx[jj]
            close = False
            for i in range(k):
                tk = (i + 1) * dt
                ax = X[b] + tk * X[b + 2]
                ay = X[b + 1] + tk * X[b + 3]
                qx[JN, i] = ax
                qy[JN, i] = ay
                ddx = ax - px
                ddy = ay - py
                if ddx * ddx + ddy * ddy < ring2[i]:
                    close = True
            if close:
                near[JN] = b
                JN += 1
    # bounding boxes of the neighbours' predicted samples: a pair whose boxes lie ``far``
    # apart has every squared distance at least ``far2`` (rounding is monotone), so it is
    # skipped exactly as the test ``m >= far2`` would skip it (its distances, all above
    # ``sepb``, cannot make a violation either)
    for jj in range(JN):
        x0 = x1 = qx[jj, 0]
        y0 = y1 = qy[jj, 0]
        for i in range(1, k):
            x0 = min(x0, qx[jj, i])
            x1 = max(x1, qx[jj, i])
            y0 = min(y0, qy[jj, i])
            y1 = max(y1, qy[jj, i])
        nbox[jj, 0] = x0
        nbox[jj, 1] = x1
        nbox[jj, 2] = y0
        nbox[jj, 3] = y1

    # -- the candidates in the order of a lower bound of their totals ---------------------
    # Every term but the attraction, the progress and the bias is >= 0, and rounding is
    # monotone, so with the bias of an active situation ``lbc[c] = (attraction + progress)
    # + bias`` never exceeds the total the choice compares. Once a candidate showed the
    # situation active, a candidate whose bound lies above the tie threshold of the best
    # total so far can neither be the minimum nor within its tie tolerance: it and the
    # rest (sorted) are not scored (with the short cut only; ``W[W_PARTIAL]`` then says
    # that the scores of those candidates were left 0).
    prune = W[W_SHORTCUT] != 0.0
    for c in range(C):
        ba[c] = W[W_BIAS] * lean[c]
        lbc[c] = attraction[c] + progress[c] + ba[c]
    _argsort(lbc, C, order)
    for c in range(C):
        done[c] = 0
    conflict = False
    threat = False
    best_t = math.inf
    n_done = 0
    for idx in range(C):
        c = order[idx]
        if prune and (conflict or threat):
            thr = best_t + tie * max(1.0, abs(best_t))
            if lbc[c] > thr + 1e-9 * (1.0 + abs(thr)):
                break
        # obstacles and threats
        if has_obs:
            for i in range(k):
                viol_o[i] = 0.0
            for o in range(nobs):
                if kind[o] == 0:
                    continue
                e0 = int(OB[o, 0])
                e1 = int(OB[o, 1])
                ovx = OB[o, 6]
                ovy = OB[o, 7]
                for i in range(k):
                    tk = (i + 1) * dt
                    sd = signed_clearance(E, e0, e1, x[c, i + 1], y[c, i + 1], tk * ovx, tk * ovy)
                    sdu[i] = sd
                    vi = max(margin - sd, 0.0)
                    if vi > viol_o[i]:
                        viol_o[i] = vi
                if kind[o] == 2:
                    ks = _first_min_row(sdu, k, tie)
                    d_at = sdu[ks]
                    tk = (ks + 1) * dt
                    nx, ny = nearest_vector(
                        E, e0, e1, x[c, ks + 1] - ovx * tk, y[c, ks + 1] - ovy * tk, tie
                    )
                    vs = spd[vrow[c], ks + 1]
                    rvx = vs * ch[hrow[c], ks + 1] - ovx
                    rvy = vs * sh[hrow[c], ks + 1] - ovy
                    cs = _cos(nx, ny, rvx, rvy)
                    g = _decay(max(d_at - margin, 0.0), r_inf, lam, floor)
                    obstacle[c] += w_obs * (0.5 * cs + 0.5 + c_obs) * g
            hard[c] += _hard_row(viol_o, k, scale_o, hp)
            if obstacle[c] > 0.0:
                threat = True
        # other UAVs
        if J > 0:
            for i in range(k):
                dmin[i] = math.inf
            cx0 = cx1 = x[c, 1]
            cy0 = cy1 = y[c, 1]
            for i in range(2, k + 1):
                cx0 = min(cx0, x[c, i])
                cx1 = max(cx1, x[c, i])
                cy0 = min(cy0, y[c, i])
                cy1 = max(cy1, y[c, i])
            total = 0.0
            for jj in range(JN):
                gx = max(nbox[jj, 0] - cx1, cx0 - nbox[jj, 1], 0.0)
                gy = max(nbox[jj, 2] - cy1, cy0 - nbox[jj, 3], 0.0)
                if gx * gx + gy * gy >= far2:
                    continue
                m = math.inf
                for i in range(k):
                    rx = qx[jj, i] - x[c, i + 1]
                    ry = qy[jj, i] - y[c, i + 1]
                    q = rx * rx + ry * ry
                    d2[i] = q
                    m = min(m, q)
                    dmin[i] = min(dmin[i], q)
                if m >= far2:
                    continue
                ks = _first_at_most(d2, k, m + tie * max(1.0, m))
                d_at = math.sqrt(d2[ks])
                b = near[jj]
                vs = spd[vrow[c], ks + 1]
                rvx = vs * ch[hrow[c], ks + 1] - X[b + 2]
                rvy = vs * sh[hrow[c], ks + 1] - X[b + 3]
                cs = _cos(qx[jj, ks] - x[c, ks + 1], qy[jj, ks] - y[c, ks + 1], rvx, rvy)
                g = _decay(max(d_at - sep, 0.0), r_inf, lam, floor)
                if g > 0.0:
                    conflict = True
                total += (0.5 * cs + 0.5 + c_obs) * g
            uav[c] = w_uav * total
            for i in range(k):
                if dmin[i] > sepb2:  # sqrt(dmin) > sepb for certain: no violation
                    viol_u[i] = 0.0
                    continue
                vi = max(sepb - math.sqrt(dmin[i]), 0.0)
                viol_u[i] = vi
                if vi > 0.0:
                    conflict = True
            hard[c] += _hard_row(viol_u, k, scale_u, hp)
        tot[c] = attraction[c] + progress[c] + obstacle[c] + uav[c] + hard[c] + ba[c]
        best_t = min(best_t, tot[c])
        done[c] = 1
        n_done += 1

    W[W_PARTIAL] = 0.0 if n_done == C else 1.0
    if n_done < C:  # active for certain (above): the bias applies; the first minimum
        for c in range(C):
            bias[c] = ba[c]
        m = math.inf
        for c in range(C):
            if done[c] != 0 and tot[c] < m:
                m = tot[c]
        thr = m + tie * max(1.0, abs(m))
        best = 0
        for c in range(C):
            if done[c] != 0 and tot[c] <= thr:
                best = c
                break
        _write_preview(W, x, y, best, k)
        W[o_turn] = turn[best]
        W[o_turn + 1] = cspeed[best]
        return best

    active = conflict or threat
    for c in range(C):
        if active:
            bias[c] = ba[c]
        else:
            bias[c] = 0.0
            progress[c] = 0.0
    if not active and hard[0] == 0.0:
        _write_preview(W, x, y, 0, k)
        W[o_turn] = X[X_NOM_TURN]
        W[o_turn + 1] = X[X_NOM_SPEED]
        return -2
    for c in range(C):
        tot[c] = attraction[c] + progress[c] + obstacle[c] + uav[c] + hard[c] + bias[c]
    best = _first_min_row(tot, C, tie)
    _write_preview(W, x, y, best, k)
    W[o_turn] = turn[best]
    W[o_turn + 1] = cspeed[best]
    return best


@njit(cache=True)
def _argsort(v, n, out):
    """``out[:n]``: the indices of ``v[:n]`` in ascending order of their values (stable:
    equal values keep their index order; insertion sort, ``n`` is a few dozen)."""
    for i in range(n):
        vi = v[i]
        j = i
        while j > 0 and v[out[j - 1]] > vi:
            out[j] = out[j - 1]
            j -= 1
        out[j] = i


@njit(cache=True)
def _hard_row(v, k, scale, hp):
    """The reference's hard penalty of one candidate from its violation depths ``v[:k]``."""
    first = k
    total = 0.0
    for i in range(k):
        if v[i] > 0.0 and first == k:
            first = i
        total += v[i]
    hit = 1.0 if first < k else 0.0
    return hp * (hit * (1.0 + (k - first) / k) + (total / k) / scale)


@njit(cache=True)
def decide_many(S, NB, NBOFF, OWN, crowd, WP, TALL, PIDX, E, EOFF, OB, OBOFF, OIDX, CODES, TS, XY):
    """:func:`decide` for every situation of a tick in one call (same inputs, same decision).

    Per situation ``a``: ``S[a]`` the head of its ``X``; its neighbours are the rows
    ``NBOFF[a]:NBOFF[a + 1]`` of ``NB`` ``(rows, 4)``, or with ``crowd`` every row of ``NB``
    but ``OWN[a]`` (in order; ``-1``: none left out); its profile is number ``PIDX[a]``:
    ``W`` ``WP[PIDX[a]]`` (one buffer per profile, padded, reused like a single call reuses
    it) and candidate tables ``TALL[PIDX[a]]`` (padded to the largest profile's); its
    obstacles are table number ``t = OIDX[a]`` (``-1``: none): edges ``E[EOFF[t]:EOFF[t +
    1]]`` and obstacle rows ``OB[OBOFF[t]:OBOFF[t + 1]]`` (edge indices relative to the
    table's own edges), so situations sharing a table share its rows. Writes the candidate
    codes into ``CODES``, the chosen turn rate and speed into ``TS[a]`` and the preview
    (K+1 points) into ``XY[a, :K+1]`` (``x, y`` in the last axis); the cost terms of the
    last situation of each profile stay in its ``W``."""
    N = S.shape[0]
    if crowd:
        width = NB.shape[0]
    else:
        width = 0
        for a in range(N):
            width = max(width, NBOFF[a + 1] - NBOFF[a])
    X = np.empty(X_HEAD + 4 * width)
    # one scratch for all the situations: sized for the largest profile and table
    k_max = 0
    c_max = 0
    for p in range(WP.shape[0]):
        k_max = max(k_max, int(WP[p, W_K]))
        c_max = max(c_max, int(WP[p, W_C]))
    o_max = 0
    for t in range(OBOFF.shape[0] - 1):
        o_max = max(o_max, OBOFF[t + 1] - OBOFF[t])
    nf, ni = scratch_sizes(k_max, c_max, o_max, width)
    F = np.empty(nf)
    NI = np.empty(ni, np.int64)
    e_none = E[0:0]
    ob_none = OB[0:0]
    for a in range(N):
        for q in range(X_HEAD):
            X[q] = S[a, q]
        cnt = 0
        if crowd:
            for j in range(NB.shape[0]):
                if j == OWN[a]:
                    continue
                b = X_HEAD + 4 * cnt
                X[b] = NB[j, 0]
                X[b + 1] = NB[j, 1]
                X[b + 2] = NB[j, 2]
                X[b + 3] = NB[j, 3]
                cnt += 1
        else:
            for j in range(NBOFF[a], NBOFF[a + 1]):
                b = X_HEAD + 4 * cnt
                X[b] = NB[j, 0]
                X[b + 1] = NB[j, 1]
                X[b + 2] = NB[j, 2]
                X[b + 3] = NB[j, 3]
                cnt += 1
        X[X_NB] = cnt
        W = WP[PIDX[a]]
        t = OIDX[a]
        if t < 0:
            CODES[a] = _decide(X, W, TALL[PIDX[a]], e_none, ob_none, F, NI)
        else:
            CODES[a] = _decide(
                X,
                W,
                TALL[PIDX[a]],
                E[EOFF[t] : EOFF[t + 1]],
                OB[OBOFF[t] : OBOFF[t + 1]],
                F,
                NI,
            )
        k = int(W[W_K])
        for i in range(k + 1):
            XY[a, i, 0] = W[W_OUT + 2 * i]
            XY[a, i, 1] = W[W_OUT + 2 * i + 1]
        TS[a, 0] = W[W_OUT + 2 * (k + 1)]
        TS[a, 1] = W[W_OUT + 2 * (k + 1) + 1]
