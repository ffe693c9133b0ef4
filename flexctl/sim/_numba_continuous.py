"""Compiled kernels (numba) of the continuous batch engine: ``simulate_batch(..., engine="numba")``.

The one allowed second implementation of the loop's math (``tests/test_numba_engine.py``
checks it against the numpy engine, :mod:`flexctl.sim.engine_continuous`): the same wiring
(augmented PD with M_r(δ) and the hub Coriolis term, the PI sliding mode of
:func:`~flexctl.controllers.hybrid.pi_smc_torque` / :func:`~flexctl.controllers.hybrid.pi_smc_rate`,
:func:`~flexctl.plant.model.link_state_derivative` with the Sherman–Morrison inverse) and the
same integrators (classical RK4; the switching-aware RK4 of :mod:`flexctl.sim.switching`, with
the same branch, crossing, Hermite and refinement rules), each operation in the numpy engine's
order (no ``fastmath``: no reassociation, no fused multiply-add), so that the two agree to
rounding (the tests state 1e-12 of each signal's scale; bit-identical where measured).

Layout: SIMD lanes over the batch. The runs are taken in tiles of :data:`_LANES`; every per-run
quantity of a tile (state, stages, branches, gains, the plant's and the controllers' matrices)
is a row of ``_LANES`` values, and every loop of the right-hand side, of each RK4 stage and of
the recording runs over the tile's lanes innermost (LLVM vectorizes it), the tile advancing
through time together. The plants are tables of the distinct models (one row each) and a
plant index per run: a one-plant batch reads one matrix, a 400-plant batch 400, gathered into
the tile's rows once per tile.

The switching-aware step is taken for the whole tile with each lane's branches frozen; then
each lane's switching functions at the step end are checked, and only a lane whose branch
changed redoes that step with the split logic of :mod:`flexctl.sim.switching` (the same
functions on a one-lane range; rare: a few crossings per run and trajectory).

Needs ``numba`` (``pip install flexctl[fast]``); compiled once per machine (``cache=True``).
"""

from __future__ import annotations

import math

import numpy as np

try:
    from numba import njit
except ImportError:      # importable without numba (docs, doctests); simulate_batch refuses the engine
    def njit(*args, **kwargs):
        return lambda f: f

from .switching import HYSTERESIS, REFINE

_MAX_SPLITS = 8
#: Runs advanced together through time (the SIMD lanes of a tile).
_LANES = 64
#: Runs per kernel call (the record buffer holds this many runs): a metrics-only batch's chunk.
#: Measured on one thread (B = 10 000, zero-offset, 10 s): 0.212 ms per trajectory at 128 runs,
#: 0.251 at 256 (θ of 128 runs, 2 MB, about the core's L2 cache, 2 MB here, during the metrics' passes),
#: 0.247 at 64.
_BLOCK = 128
#: Rows of the per-run parameter table: reference, kp, kd, lam, phi, ks, ki, leak, eps, sat,
#: the run's row of the reference path, two time rows (scratch: a step's start, an evaluation's
#: time), then the n coupling signs.
_PRM = 13
#: Scratch rows of the right-hand side per coordinate (wk: _WK (n + 1) rows >= 4 n + 7).
_WK = 6
_REF, _KP, _KD, _LAM, _PHI, _KS, _KI, _LEAK, _EPS, _SAT, _RROW, _TL, _TQ = range(_PRM)


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def _ref_at(R, t0, dto, row, t):
    """θ_d at t from the path row ``row`` of R on the grid t0 + k dto: the arithmetic of
    :func:`flexctl.sim.engines.reference_at`."""
    s = (t - t0) / dto
    kf = math.floor(s)
    if kf < 0.0:
        kf = 0.0
    if kf > R.shape[1] - 2:
        kf = float(R.shape[1] - 2)
    k = int(kf)
    a = R[row, k]
    return a + (s - kf) * (R[row, k + 1] - a)


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def _times(Q, c, hl, lo, hi):
    """The evaluation times Q[_TQ] = Q[_TL] + c·hl (c = 0: the step start)."""
    for l in range(lo, hi):
        Q[_TQ, l] = Q[_TL, l] + c * hl[l] if c != 0.0 else Q[_TL, l]


@njit(cache=True, error_model="numpy", _nrt=False)
def _offsets(n, ny):
    """Rows of a tile's parameter block Q: (m00c, Gc, Al, u, u00, M0invT, G, C, total)."""
    nq = n + 1
    N = 2 * nq
    o_m00c = _PRM + n
    o_gc = o_m00c + 1
    o_al = o_gc + n * n
    o_u = o_al + nq * N
    o_u00 = o_u + nq
    o_mi = o_u00 + 1
    o_g = o_mi + nq * nq
    o_c = o_g + n * n
    return o_m00c, o_gc, o_al, o_u, o_u00, o_mi, o_g, o_c, o_c + ny * N


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def _mac(dst, a, b, lo, hi, first):
    """dst = a·b (first term of a sum) or dst += a·b, over lanes lo ≤ l < hi (inlined: one lane loop)."""
    if first:
        for l in range(lo, hi):
            dst[l] = a[l] * b[l]
    else:
        for l in range(lo, hi):
            dst[l] += a[l] * b[l]


@njit(cache=True, error_model="numpy", _nrt=False)
def _rhs(X, br, lo, LN, P, Q, ny, flags, dX, sig, ext, wk, nz):
    """Ẋ of lanes lo ≤ l < hi at X (frozen branches br when flags[4] is on).

    ext rows (u_r, u_f, tau); sig rows σ_i; the modal forces are left in wk[:n]; wk is scratch
    (_WK nq rows). Each statement is one loop over the lanes (few arrays per loop: LLVM vectorizes
    it), in the numpy engine's order of operations.
    """
    hi = lo + len(LN)               # LN: a tuple of lanes (its length is a constant)
    n = len(P)                  # P: a tuple of n zeros, flags: 1 (on) or None (off) per switch,
    nq = n + 1                  # so that n and the structure are compile-time constants
    N = 2 * nq
    nonlinear, modal, has_smc = flags[0] is not None, flags[1] is not None, flags[2] is not None
    has_int, frozen, clipped = flags[3] is not None, flags[4] is not None, flags[5] is not None
    o_m00c, o_gc, o_al, o_u, o_u00, o_mi, o_g, _o_c, _ = _offsets(n, ny)
    th = X[0]
    thd = X[nq]
    force = wk[0:n]
    v = wk[n]                   # scratch: rows n .. 4 n + 6 (wk has _WK nq >= 4 n + 7 rows)
    t1 = wk[n + 1]
    t2 = wk[n + 2]
    t3 = wk[n + 3]
    t4 = wk[n + 4]
    u_r, u_f, tau = ext[0], ext[1], ext[2]
    ref, kp, kd, m00c = Q[_REF], Q[_KP], Q[_KD], Q[o_m00c]
    # augmented PD (flags[7] on: the reference path flags[6] = (R, t0, dto) read at the times Q[_TQ])
    if flags[7] is not None:
        R, r_t0, r_dto = flags[6]
        tq, rrow = Q[_TQ], Q[_RROW]
        for l in range(lo, hi):
            rl = _ref_at(R, r_t0, r_dto, int(rrow[l]), tq[l])
            v[l] = kd[l] * -thd[l] + kp[l] * (rl - th[l])
    else:
        for l in range(lo, hi):
            v[l] = kd[l] * -thd[l] + kp[l] * (ref[l] - th[l])
    # (each sum starts from its first term, as the numpy engine's dot / mv: no zero-fill pass)
    if nonlinear:
        for i in range(n):                  # t1: inertia delta' Gc delta, t2: delta' Gc delta_dot
            for j in range(n):
                gc = Q[o_gc + i * n + j]
                d, dd = X[1 + j], X[nq + 1 + j]
                _mac(t3, gc, d, lo, hi, j == 0)
                _mac(t4, gc, dd, lo, hi, j == 0)
            di = X[1 + i]
            _mac(t1, di, t3, lo, hi, i == 0)
            _mac(t2, di, t4, lo, hi, i == 0)
        for l in range(lo, hi):
            u_r[l] = (m00c[l] + t1[l]) * v[l] + 2.0 * thd[l] * t2[l]
    else:
        for l in range(lo, hi):
            u_r[l] = m00c[l] * v[l]
    if not has_smc:
        for l in range(lo, hi):
            u_f[l] = 0.0
        for i in range(n):
            fi = force[i]
            for l in range(lo, hi):
                fi[l] = 0.0
    else:
        lam, phi, ks = Q[_LAM], Q[_PHI], Q[_KS]
        ki, leak, eps, sat = Q[_KI], Q[_LEAK], Q[_EPS], Q[_SAT]
        for i in range(n):
            s, d, dd = sig[i], X[1 + i], X[nq + 1 + i]
            for l in range(lo, hi):
                s[l] = (lam[l] * d[l] + dd[l]) / phi[l]
            rho = t1
            if has_int:
                integ = X[N + i]
                bi = br[i]
                if frozen:
                    for l in range(lo, hi):
                        inner = s[l] + ki[l] * integ[l]
                        if clipped:
                            bn = br[n + i, l]
                            inner = inner if bn == 0.0 else bn
                        rho[l] = inner if bi[l] == 0.0 else bi[l]
                else:
                    for l in range(lo, hi):
                        sl = s[l]
                        r_ = (1.0 if sl > 0.0 else -1.0) if abs(sl) > 1.0 else sl + ki[l] * integ[l]
                        rho[l] = min(max(r_, -1.0), 1.0) if sat[l] != 0.0 else r_
                rate = dX[N + i]
                for l in range(lo, hi):
                    inside = (bi[l] == 0.0) if frozen else (abs(s[l]) < 1.0)
                    rate[l] = (s[l] - leak[l] * integ[l]) if inside else (-integ[l] / eps[l])
            else:                                       # the sign law
                for l in range(lo, hi):
                    sl = s[l]
                    rho[l] = 1.0 if sl > 0.0 else (-1.0 if sl < 0.0 else 0.0)
            sg, fi = Q[_PRM + i], force[i]
            if i == 0:
                for l in range(lo, hi):
                    term = (-ks[l] * sg[l]) * rho[l]
                    fi[l] = term
                    u_f[l] = term
            else:
                for l in range(lo, hi):
                    term = (-ks[l] * sg[l]) * rho[l]
                    fi[l] = term
                    u_f[l] = u_f[l] + term
    if modal:
        for l in range(lo, hi):
            tau[l] = u_r[l]
    else:
        for l in range(lo, hi):
            tau[l] = u_r[l] + u_f[l]
    # link_state_derivative: the accelerations go straight into dX's lower rows
    for r in range(nq):
        acc = dX[nq + r]
        first = True
        for c in range(N):
            if nz[r * N + c] == 0:                       # zero on every lane of the tile
                continue
            _mac(acc, Q[o_al + r * N + c], X[c], lo, hi, first)
            first = False
        u = Q[o_u + r]
        if first:
            for l in range(lo, hi):
                acc[l] = u[l] * tau[l]
        else:
            for l in range(lo, hi):
                acc[l] = acc[l] + u[l] * tau[l]
    if modal:
        for r in range(nq):
            acc = dX[nq + r]
            for i in range(n):
                _mac(t2, Q[o_mi + r * nq + 1 + i], force[i], lo, hi, i == 0)
            for l in range(lo, hi):
                acc[l] += t2[l]
    if nonlinear:
        g, gdd = t1, t2
        o_gd = n + 5                                       # rows of G delta, then c, then a0
        for i in range(n):
            gd = wk[o_gd + i]
            for j in range(n):
                _mac(gd, Q[o_g + i * n + j], X[1 + j], lo, hi, j == 0)
            _mac(g, gd, X[1 + i], lo, hi, i == 0)
            _mac(gdd, gd, X[nq + 1 + i], lo, hi, i == 0)
        o_cc = o_gd + n                                    # c = (-2 thd gdd, thd^2 G delta)
        c0 = wk[o_cc]
        for l in range(lo, hi):
            c0[l] = -2.0 * thd[l] * gdd[l]
        for i in range(n):
            ci, gd = wk[o_cc + 1 + i], wk[o_gd + i]
            for l in range(lo, hi):
                ci[l] = (thd[l] * thd[l]) * gd[l]
        o_a0 = o_cc + nq
        for r in range(nq):
            a0 = wk[o_a0 + r]
            for j in range(nq):
                _mac(a0, Q[o_mi + r * nq + j], wk[o_cc + j], lo, hi, j == 0)
            acc = dX[nq + r]
            for l in range(lo, hi):
                a0[l] = acc[l] + a0[l]
        coef = t3
        a00, u00 = wk[o_a0], Q[o_u00]
        for l in range(lo, hi):
            coef[l] = g[l] * a00[l] / (1.0 + g[l] * u00[l])
        for r in range(nq):
            acc, a0, u = dX[nq + r], wk[o_a0 + r], Q[o_u + r]
            for l in range(lo, hi):
                acc[l] = a0[l] - coef[l] * u[l]
    for r in range(nq):
        src, dst = X[nq + r], dX[r]
        for l in range(lo, hi):
            dst[l] = src[l]


@njit(cache=True, error_model="numpy", _nrt=False)
def _rk4(X, br, hl, k1, lo, LN, P, Q, ny, flags, out, sig, ext, wk, wr, nz):
    """One RK4 step of hl[l] for lanes lo ≤ l < hi into out (k1 given); wr: 4 M rows of scratch."""
    hi = lo + len(LN)               # LN: a tuple of lanes (its length is a constant)
    m = X.shape[0]
    k2 = wr[0:m]
    k3 = wr[m:2 * m]
    k4 = wr[2 * m:3 * m]
    xs = wr[3 * m:4 * m]
    for j in range(m):
        for l in range(lo, hi):
            xs[j, l] = X[j, l] + 0.5 * hl[l] * k1[j, l]
    if flags[7] is not None:
        _times(Q, 0.5, hl, lo, hi)
    _rhs(xs, br, lo, LN, P, Q, ny, flags, k2, sig, ext, wk, nz)
    for j in range(m):
        for l in range(lo, hi):
            xs[j, l] = X[j, l] + 0.5 * hl[l] * k2[j, l]
    _rhs(xs, br, lo, LN, P, Q, ny, flags, k3, sig, ext, wk, nz)
    for j in range(m):
        for l in range(lo, hi):
            xs[j, l] = X[j, l] + hl[l] * k3[j, l]
    if flags[7] is not None:
        _times(Q, 1.0, hl, lo, hi)
    _rhs(xs, br, lo, LN, P, Q, ny, flags, k4, sig, ext, wk, nz)
    for j in range(m):
        for l in range(lo, hi):
            out[j, l] = X[j, l] + (hl[l] / 6.0) * (k1[j, l] + 2.0 * k2[j, l] + 2.0 * k3[j, l]
                                                   + k4[j, l])


@njit(cache=True, error_model="numpy", _nrt=False)
def _decay(Xn, Xo, br, fac, lo, LN, n, N):
    """The exact reset decay I·fac (fac = exp(−dt/ε) per lane) of the modes outside (br ≠ 0)."""
    hi = lo + len(LN)               # LN: a tuple of lanes (its length is a constant)
    for i in range(n):
        for l in range(lo, hi):
            if br[i, l] != 0.0:
                Xn[N + i, l] = Xo[N + i, l] * fac[l]


@njit(cache=True, error_model="numpy", _nrt=False)
def _switch_fns(X, dX, br, lo, LN, n, Q, g, dg):
    """The switching functions g (σ_i, and σ_i + K_I I_i for a clipped law) and their rates."""
    hi = lo + len(LN)               # LN: a tuple of lanes (its length is a constant)
    nq = n + 1
    N = 2 * nq
    for i in range(n):
        for l in range(lo, hi):
            g[i, l] = (Q[_LAM, l] * X[1 + i, l] + X[nq + 1 + i, l]) / Q[_PHI, l]
            dg[i, l] = (Q[_LAM, l] * dX[1 + i, l] + dX[nq + 1 + i, l]) / Q[_PHI, l]
    if g.shape[0] > n:
        for i in range(n):
            for l in range(lo, hi):
                if br[i, l] == 0.0 and Q[_SAT, l] != 0.0:
                    g[n + i, l] = g[i, l] + Q[_KI, l] * X[N + i, l]
                    dg[n + i, l] = dg[i, l] + Q[_KI, l] * dX[N + i, l]
                else:
                    g[n + i, l] = 0.0
                    dg[n + i, l] = 0.0


@njit(cache=True, error_model="numpy", _nrt=False)
def _branch(s):
    return (1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)) if abs(s) > 1.0 else 0.0


@njit(cache=True, error_model="numpy", _nrt=False)
def _carried(s, b_old, hyst):
    if abs(abs(s) - 1.0) <= hyst:
        return b_old
    return _branch(s)


@njit(cache=True, error_model="numpy", _nrt=False)
def _herm(t, y0, y1, d0, d1, h):
    t2 = t * t
    t3 = t2 * t
    return ((2 * t3 - 3 * t2 + 1) * y0 + (t3 - 2 * t2 + t) * (h * d0)
            + (3 * t2 - 2 * t3) * y1 + (t3 - t2) * (h * d1))


@njit(cache=True, error_model="numpy", _nrt=False)
def _herm_slope(t, y0, y1, d0, d1, h):
    t2 = t * t
    return ((6 * t2 - 6 * t) * y0 + (3 * t2 - 4 * t + 1) * (h * d0)
            + (6 * t - 6 * t2) * y1 + (3 * t2 - 2 * t) * (h * d1))


@njit(cache=True, error_model="numpy", _nrt=False)
def _crossing(y0, y1, d0, d1, h, level):
    g0 = y0 - level
    g1 = y1 - level
    if not g0 * g1 < 0.0:
        return 0.0
    lo = 0.0
    hi = 1.0
    up = g1 > 0.0
    for _ in range(12):
        mid = 0.5 * (lo + hi)
        gm = _herm(mid, y0, y1, d0, d1, h) - level
        if (gm > 0.0) == up:
            hi = mid
        else:
            lo = mid
    th = 0.5 * (lo + hi)
    for _ in range(3):
        gg = _herm(th, y0, y1, d0, d1, h) - level
        s = _herm_slope(th, y0, y1, d0, d1, h)
        new = th - gg / s
        if math.isfinite(new) and lo <= new <= hi:
            th = new
    return th


@njit(cache=True, error_model="numpy", _nrt=False)
def _split_step(l, b, splits, h, P, Q, ny, flags, m_rows, X, k1, br, X1, kend, g1, dg1, X2, hl,
                fac, bc, g0, dg0, th, lev, sig, ext, wk, wr, nz):
    """The rest of one switching-aware step of lane l, whose full step (X1, kend, g1, dg1 from X
    over h) crossed: the split logic of :func:`flexctl.sim.switching.switching_rk4_step` on the
    one lane (run b). X, k1, br are updated in place, splits[b] counts the splits; returns the
    right-hand sides it took."""
    n = len(P)
    nq = n + 1
    N = 2 * nq
    M = X.shape[0]
    hyst = HYSTERESIS_
    eps = Q[_EPS, l]
    lo = l
    ONE = (0,)                      # one lane
    count = 0
    rem = h
    tstep = Q[_TL, l]               # the step's start time (the times matter with a reference path)
    for it in range(_MAX_SPLITS + 1):
        if it > 0:
            hl[l] = rem
            Q[_TL, l] = tstep + (h - rem)
            _rk4(X, br, hl, k1, lo, ONE, P, Q, ny, flags, X1, sig, ext, wk, wr, nz)
            fac[l] = np.exp(-rem / eps)
            _decay(X1, X, br, fac, lo, ONE, n, N)
            Q[_TQ, l] = tstep + h
            _rhs(X1, br, lo, ONE, P, Q, ny, flags, kend, sig, ext, wk, nz)
            count += 4
            _switch_fns(X1, kend, br, lo, ONE, n, Q, g1, dg1)
            cross = False
            for r in range(m_rows):
                if _carried(g1[r, l], br[r, l], hyst) != br[r, l]:
                    cross = True
            if cross and it == _MAX_SPLITS:
                cross = False
            if not cross:
                for j in range(M):
                    X[j, l] = X1[j, l]
                    k1[j, l] = kend[j, l]
                break
        _switch_fns(X, k1, br, lo, ONE, n, Q, g0, dg0)
        first = np.inf
        for r in range(m_rows):
            if _carried(g1[r, l], br[r, l], hyst) != br[r, l]:
                lev[r, l] = (1.0 if g1[r, l] > 0.0 else (-1.0 if g1[r, l] < 0.0 else 0.0)) \
                    if br[r, l] == 0.0 else br[r, l]
                th[r, l] = _crossing(g0[r, l], g1[r, l], dg0[r, l], dg1[r, l], rem, lev[r, l])
            else:
                th[r, l] = np.inf
            if th[r, l] < first:
                first = th[r, l]
        row = 0
        for r in range(m_rows):
            if th[r, l] == first:
                row = r
                break
        dt1 = first * rem
        hl[l] = dt1
        tc = tstep + (h - rem)
        Q[_TL, l] = tc
        _rk4(X, br, hl, k1, lo, ONE, P, Q, ny, flags, X2, sig, ext, wk, wr, nz)
        fac[l] = np.exp(-dt1 / eps)
        _decay(X2, X, br, fac, lo, ONE, n, N)
        for _ in range(REFINE_):
            Q[_TQ, l] = tc + dt1
            _rhs(X2, br, lo, ONE, P, Q, ny, flags, kend, sig, ext, wk, nz)
            _switch_fns(X2, kend, br, lo, ONE, n, Q, g0, dg0)
            corr = (g0[row, l] - lev[row, l]) / dg0[row, l]
            if not math.isfinite(corr):
                corr = 0.0
            dt1 = min(max(dt1 - corr, 0.0), rem)
            hl[l] = dt1
            _rk4(X, br, hl, k1, lo, ONE, P, Q, ny, flags, X2, sig, ext, wk, wr, nz)
            fac[l] = np.exp(-dt1 / eps)
            _decay(X2, X, br, fac, lo, ONE, n, N)
            count += 4
        for r in range(m_rows):
            bc[r, l] = br[r, l]
            if th[r, l] == first:
                bc[r, l] = lev[r, l] if br[r, l] == 0.0 else 0.0
        for r in range(m_rows):
            br[r, l] = bc[r, l]
        for j in range(M):
            X[j, l] = X2[j, l]
        Q[_TQ, l] = tc + dt1
        _rhs(X, br, lo, ONE, P, Q, ny, flags, k1, sig, ext, wk, nz)
        count += 4
        splits[b] += 1
        rem = rem - dt1
    hl[l] = h
    fac[l] = np.exp(-h / eps)
    Q[_TL, l] = tstep
    return count


@njit(cache=True, error_model="numpy", _nrt=False, nogil=True)
def kernel(P, LN, flags, prm, ptab, pidx, ctab, cidx, ny, T, m_sub, max_state, keep, rec, bad,
           rhs_count, splits, W, nz, b0, b1):
    """Runs b0 ≤ b < b1, in tiles of W.shape[1] lanes: rec[j, k, b - b0] = signal keep[j] at T[k]
    (ids: the link outputs C x, then tau, u_r, u_f, theta_error, sigma_i, f_i).

    prm: the per-run parameters (rows _REF.., then the signs), (rows, nb); ptab: one row per
    distinct plant (Al, u, u00, M0invT, G, C flattened), pidx the plant of each run; ctab: one
    row per controllers' model (m00, G), cidx each run's; W: the tile's rows (scratch).
    """
    n = len(P)
    switching = flags[4] is not None
    path = flags[7] is not None
    m_rows = 2 * n if flags[5] is not None else n
    nq = n + 1
    N = 2 * nq
    ns = n if flags[3] is not None else 0
    M = N + ns
    nT = T.shape[0]
    L = len(LN)                     # lanes per tile (W has L columns)
    h = (T[1] - T[0]) / m_sub
    hyst = HYSTERESIS_
    o_m00c, _o_gc, o_al, _o_u, _o_u00, _o_mi, _o_g, o_c, nQ = _offsets(n, ny)
    npl = ptab.shape[1]
    nct = ctab.shape[1]
    o = 0
    Q = W[o:o + nQ]
    o += nQ
    X = W[o:o + M]
    o += M
    k1 = W[o:o + M]
    o += M
    kend = W[o:o + M]
    o += M
    X1 = W[o:o + M]
    o += M
    X2 = W[o:o + M]
    o += M
    wr = W[o:o + 4 * M]
    o += 4 * M
    br = W[o:o + m_rows]
    o += m_rows
    bc = W[o:o + m_rows]
    o += m_rows
    g0 = W[o:o + m_rows]
    o += m_rows
    dg0 = W[o:o + m_rows]
    o += m_rows
    g1 = W[o:o + m_rows]
    o += m_rows
    dg1 = W[o:o + m_rows]
    o += m_rows
    th = W[o:o + m_rows]
    o += m_rows
    lev = W[o:o + m_rows]
    o += m_rows
    sig = W[o:o + n]
    o += n
    ext = W[o:o + 3]
    o += 3
    wk = W[o:o + _WK * nq]
    o += _WK * nq
    hl = W[o]
    fac = W[o + 1]
    crossed = W[o + 2]
    for t0 in range(b0, b1, L):
        nl = min(b1, t0 + L) - t0
        # the tile's rows: per-run parameters, the controllers' and the plants' matrices
        # (a last tile of nl < L runs is padded with copies of its last run, not recorded)
        for l in range(L):
            b = t0 + min(l, nl - 1)
            for r in range(_PRM + n):
                Q[r, l] = prm[r, b]
            pc = cidx[b]
            for r in range(nct):
                Q[o_m00c + r, l] = ctab[pc, r]
            pp = pidx[b]
            for r in range(npl):
                Q[o_al + r, l] = ptab[pp, r]
        for e in range(nq * N):                  # the tile's non-zero entries of A_l
            nz[e] = 0
            for l in range(L):
                if Q[o_al + e, l] != 0.0:
                    nz[e] = 1
        for l in range(L):
            hl[l] = h
            fac[l] = np.exp(-h / Q[_EPS, l])
        for j in range(M):
            for l in range(L):
                X[j, l] = 0.0
        for r in range(m_rows):
            for l in range(L):
                br[r, l] = 0.0
        if switching:
            _switch_fns(X, X, br, 0, LN, n, Q, g0, dg0)
            for r in range(m_rows):
                for l in range(L):
                    br[r, l] = _branch(g0[r, l])
        full = 0
        fresh = False               # k1, ext, sig and the forces are those of X (all lanes)
        for k in range(nT):
            if not fresh:
                if path:
                    for l in range(L):
                        Q[_TQ, l] = T[k]
                _rhs(X, br, 0, LN, P, Q, ny, flags, k1, sig, ext, wk, nz)
            fresh = switching       # a switching step ends with the right-hand side at its end
            for j in range(keep.shape[0]):
                r = keep[j]
                dst = rec[j, k]
                if r < ny:                                 # a link output, C x
                    for l in range(nl):
                        a = 0.0
                        for c in range(N):
                            a += Q[o_c + r * N + c, l] * X[c, l]
                        dst[t0 - b0 + l] = a
                elif r == ny:
                    for l in range(nl):
                        dst[t0 - b0 + l] = ext[2, l]
                elif r == ny + 1:
                    for l in range(nl):
                        dst[t0 - b0 + l] = ext[0, l]
                elif r == ny + 2:
                    for l in range(nl):
                        dst[t0 - b0 + l] = ext[1, l]
                elif r == ny + 3:
                    for l in range(nl):
                        if path:
                            R, r_t0, r_dto = flags[6]
                            dst[t0 - b0 + l] = _ref_at(R, r_t0, r_dto, int(Q[_RROW, l]), T[k]) - X[0, l]
                        else:
                            dst[t0 - b0 + l] = Q[_REF, l] - X[0, l]
                elif r < ny + 4 + n:
                    for l in range(nl):
                        dst[t0 - b0 + l] = sig[r - ny - 4, l]
                else:
                    for l in range(nl):
                        dst[t0 - b0 + l] = wk[r - ny - 4 - n, l]
            if k == nT - 1:
                break
            for _j in range(m_sub):
                if path:
                    for l in range(L):
                        Q[_TL, l] = T[k] + _j * h
                        Q[_TQ, l] = Q[_TL, l]
                if not switching:
                    if _j > 0:
                        _rhs(X, br, 0, LN, P, Q, ny, flags, k1, sig, ext, wk, nz)
                    _rk4(X, br, hl, k1, 0, LN, P, Q, ny, flags, X1, sig, ext, wk, wr, nz)
                    full += 1
                    for j in range(M):
                        for l in range(L):
                            X[j, l] = X1[j, l]
                    continue
                # the whole tile, branches frozen (k1 carried from the last sub-step)
                _rk4(X, br, hl, k1, 0, LN, P, Q, ny, flags, X1, sig, ext, wk, wr, nz)
                _decay(X1, X, br, fac, 0, LN, n, N)
                if path:
                    _times(Q, 1.0, hl, 0, L)
                _rhs(X1, br, 0, LN, P, Q, ny, flags, kend, sig, ext, wk, nz)
                full += 1
                _switch_fns(X1, kend, br, 0, LN, n, Q, g1, dg1)
                any_cross = False
                for l in range(L):
                    c = 0.0
                    if l >= nl:                            # a padding lane: not split
                        crossed[l] = c
                        continue
                    for r in range(m_rows):
                        if _carried(g1[r, l], br[r, l], hyst) != br[r, l]:
                            c = 1.0
                    crossed[l] = c
                    if c != 0.0:
                        any_cross = True
                for j in range(M):
                    for l in range(L):
                        if crossed[l] == 0.0:
                            X[j, l] = X1[j, l]
                            k1[j, l] = kend[j, l]
                if any_cross:                              # the lanes that crossed: split
                    for l in range(nl):
                        if crossed[l] != 0.0:
                            rhs_count[t0 + l] += _split_step(
                                l, t0 + l, splits, h, P, Q, ny, flags, m_rows, X, k1, br, X1,
                                kend, g1, dg1, X2, hl, fac, bc, g0, dg0, th, lev, sig, ext, wk, wr,
                                nz)
            for l in range(L):
                ok = True
                for j in range(M):
                    if not abs(X[j, l]) <= max_state:
                        ok = False
                if not ok:
                    fresh = False
                    if l < nl:
                        bad[t0 + l] = True
                    for j in range(M):
                        X[j, l] = 0.0
                    for r in range(m_rows):
                        br[r, l] = 0.0
        for l in range(nl):
            rhs_count[t0 + l] += 4 * full


HYSTERESIS_ = HYSTERESIS
REFINE_ = REFINE


def _rows(a, nb, ndim):
    """A LinkArrays field as a table, one row per distinct model: (1, k) when shared, else (nb, k)."""
    a = np.asarray(a, dtype=float)
    if a.ndim == ndim - 1 or a.shape[-1] == 1:          # shared by the chunk (no or a singleton axis)
        return a.reshape(1, -1) if a.ndim == ndim - 1 else a.reshape(-1, 1).T
    return a.reshape(-1, nb).T


def _table(fields, nb):
    """Distinct models' rows (P, k) of the fields [(array, ndim), ...], and each run's row index."""
    parts = [_rows(a, nb, ndim) for a, ndim in fields]
    P = max(p.shape[0] for p in parts)
    tab = np.ascontiguousarray(np.concatenate([np.broadcast_to(p, (P, p.shape[1])) for p in parts],
                                              axis=1))
    idx = np.zeros(nb, dtype=np.int64) if P == 1 else np.arange(nb, dtype=np.int64)
    return tab, idx


def run_continuous_numba(ctx, m_sub, out, solver="fixed-step", stats=None):
    """The numba twin of :func:`flexctl.sim.engine_continuous.run_continuous` (same arguments)."""
    from .engine_continuous import _loop_of
    from .engines import check_continuous_input, link_output_labels

    q = _loop_of(ctx)
    n, nb = ctx.n, ctx.nb
    switching = check_continuous_input(ctx.plant.C, n, solver, q.has_int, ctx.law)
    clipped = switching and bool(np.any(np.asarray(q.sat, dtype=bool)))
    m_rows = 2 * n if clipped else n
    pa, ca = q.pa, q.ca
    # per-run parameters: one row each (shared values broadcast along the row)
    prm = np.empty((_PRM + n, nb))
    smc, pi = q.has_smc, q.has_int
    for r, v in ((_REF, q.ref), (_KP, q.kp), (_KD, q.kd), (_LAM, q.lam if smc else 0.0),
                 (_PHI, q.phi if smc else 1.0), (_KS, q.ks if smc else 0.0),
                 (_KI, q.ki if pi else 0.0), (_LEAK, q.leak if pi else 0.0),
                 (_EPS, q.eps if pi else 1.0), (_SAT, q.sat if pi else False)):
        prm[r] = v
    prm[_TL] = 0.0
    prm[_TQ] = 0.0
    path = (np.zeros((1, 2)), 0.0, 1.0)  # typed alike with or without a path (flags[7] says)
    prm[_RROW] = 0.0
    if q.path is not None:               # the reference path: one row shared, or one per run
        R = np.ascontiguousarray(np.atleast_2d(np.asarray(q.path, dtype=float)))
        if R.shape[0] > 1:
            prm[_RROW] = np.arange(nb, dtype=float)
        path = (R, float(q.t0), float(q.dto))
    for i in range(n):
        prm[_PRM + i] = q.signs[i] if smc else 0.0
    ny = np.shape(pa.C)[0]
    ptab, pidx = _table([(pa.Al, 3), (pa.u, 2), (pa.u00, 1), (pa.M0invT, 3), (pa.G, 3), (pa.C, 3)], nb)
    ctab, cidx = _table([(ca.m00, 1), (ca.G, 3)], nb)
    flags = tuple(1 if on else None for on in (q.nonlinear, q.modal, q.has_smc, q.has_int, switching,
                                                 clipped)) + (path, 1 if q.path is not None else None)
    T = np.asarray(ctx.T, dtype=float)
    labels = link_output_labels(n) + ["tau", "u_r", "u_f", "theta_error"]
    if q.has_smc:
        labels += [f"sigma_{i + 1}" for i in range(n)] + [f"f_delta_{i + 1}" for i in range(n)]
    names = list(out.names)
    keep = np.array([labels.index(s) for s in names], dtype=np.int64)
    bad = np.zeros(nb, dtype=np.bool_)
    rhs = np.zeros(nb, dtype=np.int64)
    splits = np.zeros(nb, dtype=np.int64)
    P = (0,) * n
    M = 2 * (n + 1) + (n if q.has_int else 0)
    nq = n + 1
    rows = (_PRM + n + 1 + n * n + ptab.shape[1]) + 9 * M + 8 * m_rows + n + 3 + _WK * nq + 3
    lanes = _LANES                    # one compiled tile width (a small batch pads its one tile)
    W = np.zeros((rows, lanes))                               # the kernel allocates nothing
    nz = np.ones(nq * 2 * nq, dtype=np.int64)
    data = getattr(out, "data", None)
    direct = isinstance(data, dict) and all(s in data for s in names)   # a SeriesRecorder (nT, nb)
    blk = min(nb, _BLOCK)
    # time-major (signal, nT, runs): whole samples of a block, as the recorders take them
    rec = np.empty((keep.size, T.size, blk))
    # Another recorder (e.g. MetricsRecorder) takes whole samples in time order: the chunk's
    # series are gathered here (bounded by the chunk size) and handed over once.
    full = None if direct or nb <= _BLOCK else {s: np.empty((T.size, nb)) for s in names}
    for b0 in range(0, nb, _BLOCK):
        b1 = min(nb, b0 + _BLOCK)
        kernel(P, (0,) * lanes, flags, prm, ptab, pidx, ctab, cidx, ny, T, int(m_sub),
               float(ctx.max_state), keep, rec, bad, rhs, splits, W, nz, b0, b1)
        for j, s in enumerate(names):
            block = rec[j, :, :b1 - b0]                                # (nT, runs)
            if direct:
                data[s][:, b0:b1] = block
            elif full is not None:
                full[s][:, b0:b1] = block
            else:                                                      # the whole chunk: hand over
                out.write_block(0, s, block)
    if full is not None:
        for s in names:
            if hasattr(out, "write_block"):
                out.write_block(0, s, full[s])
            else:
                for k in range(T.size):
                    out.write(k, s, full[s][k] if nb > 1 else full[s][k, 0])
    if stats is not None:
        stats["rhs"] = stats.get("rhs", 0) + int(rhs.sum())
        stats["rhs_per_run"] = float(rhs.mean())
        if switching:
            stats["splits"] = stats.get("splits", 0) + int(splits.sum())
    return out.result(), bad
