"""Compiled kernels (numba) of the continuous batch engine: ``simulate_batch(..., engine="numba")``.

The one allowed second implementation of the loop's math (``tests/test_numba_engine.py``
checks it against the numpy engine, :mod:`flexctl.sim.engine_continuous`): the same wiring
(augmented PD with M_r(δ) and the hub Coriolis term, the PI sliding mode of
:func:`~flexctl.controllers.hybrid.pi_smc_torque` / :func:`~flexctl.controllers.hybrid.pi_smc_rate`,
:func:`~flexctl.plant.model.link_state_derivative` with the Sherman–Morrison inverse) and the
same integrators (classical RK4; the switching-aware RK4 of :mod:`flexctl.sim.switching`, with
the same branch, crossing, Hermite and refinement rules). Rounding differs (summation order,
no BLAS): the agreement is stated in the tests, not bit-identity.

Layout: every per-run array has the run as its last axis (broadcast from shared values by
:func:`run_continuous_numba`); the kernel loops over the runs, each run integrated on its own
(the switching step splits runs independently), in scalar code. Needs ``numba``
(``pip install flexctl[fast]``); compiled once per machine (``cache=True``).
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
#: Runs per kernel call (the run-major record buffer is this many runs).
_BLOCK = 256


@njit(cache=True, error_model="numpy", _nrt=False)
def _rhs(X, br, b, P, ref, kp, kd, lam, phi, ks, ki, leak, eps, sat, signs,
         Al, u, u00, M0invT, G, m00c, Gc, flags, dX, sig, extra, wk):
    """Ẋ of run b at X (frozen branches br when flags[4] is on); extra = (u_r, u_f, tau); sig = σ_i.

    ``wk`` (5 nq) is scratch; the modal forces are left in wk[:n].
    """
    n = len(P)                  # P: a tuple of n zeros, flags: 1 (on) or None (off) per switch,
    nq = n + 1                  # so that n and the structure are compile-time constants
    N = 2 * nq
    nonlinear, modal, has_smc = flags[0] is not None, flags[1] is not None, flags[2] is not None
    has_int, frozen, clipped = flags[3] is not None, flags[4] is not None, flags[5] is not None
    th = X[0]
    thd = X[nq]
    # augmented PD
    v = kd[b] * -thd + kp[b] * (ref[b] - th)
    if nonlinear:
        inert = 0.0
        cor = 0.0
        for i in range(n):
            gd = 0.0
            gdd = 0.0
            for j in range(n):
                gd += Gc[i, j, b] * X[1 + j]
                gdd += Gc[i, j, b] * X[nq + 1 + j]
            inert += X[1 + i] * gd
            cor += X[1 + i] * gdd
        u_r = (m00c[b] + inert) * v + 2.0 * thd * cor
    else:
        u_r = m00c[b] * v
    u_f = 0.0
    force = wk[0:n]
    for i in range(n):
        force[i] = 0.0
    if has_smc:
        for i in range(n):
            s = (lam[b] * X[1 + i] + X[nq + 1 + i]) / phi[b]
            sig[i] = s
            if has_int:
                integ = X[N + i]
                if frozen:
                    inner = s + ki[b] * integ
                    if clipped and br[n + i] != 0.0:
                        inner = br[n + i]
                    rho = inner if br[i] == 0.0 else br[i]
                else:
                    if abs(s) > 1.0:
                        rho = 1.0 if s > 0.0 else -1.0
                    else:
                        rho = s + ki[b] * integ
                    if sat[b]:
                        rho = min(max(rho, -1.0), 1.0)
                inside = (br[i] == 0.0) if frozen else (abs(s) < 1.0)
                dX[N + i] = (s - leak[b] * integ) if inside else (-integ / eps[b])
            else:                                       # the sign law
                rho = 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)
            term = (-ks[b] * signs[i, b]) * rho
            force[i] = term
            u_f = u_f + term
    tau = u_r if modal else u_r + u_f
    # link_state_derivative
    acc = wk[n:n + nq]
    for r in range(nq):
        a = 0.0
        for c in range(N):
            a += Al[r, c, b] * X[c]
        acc[r] = a + u[r, b] * tau
    if modal:
        for r in range(nq):
            a = 0.0
            for i in range(n):
                a += M0invT[r, 1 + i, b] * force[i]
            acc[r] += a
    if nonlinear:
        g = 0.0
        gdd = 0.0
        Gd = wk[n + nq:2 * n + nq]
        for i in range(n):
            s_ = 0.0
            for j in range(n):
                s_ += G[i, j, b] * X[1 + j]
            Gd[i] = s_
            g += s_ * X[1 + i]
            gdd += s_ * X[nq + 1 + i]
        c = wk[2 * n + nq:2 * n + 2 * nq]
        c[0] = -2.0 * thd * gdd
        for i in range(n):
            c[1 + i] = (thd * thd) * Gd[i]
        a0 = wk[2 * n + 2 * nq:2 * n + 3 * nq]
        for r in range(nq):
            a = 0.0
            for j in range(nq):
                a += M0invT[r, j, b] * c[j]
            a0[r] = acc[r] + a
        coef = g * a0[0] / (1.0 + g * u00[b])
        for r in range(nq):
            acc[r] = a0[r] - coef * u[r, b]
    for r in range(nq):
        dX[r] = X[nq + r]
        dX[nq + r] = acc[r]
    extra[0] = u_r
    extra[1] = u_f
    extra[2] = tau


@njit(cache=True, error_model="numpy", _nrt=False)
def _rk4(X, br, h, k1, b, P, pr, arrs, flags, out, sig, extra, wk, wr):
    ref, kp, kd, lam, phi, ks, ki, leak, eps, sat, signs = pr
    Al, u, u00, M0invT, G, m00c, Gc = arrs
    m = X.shape[0]
    k2 = wr[0:m]
    k3 = wr[m:2 * m]
    k4 = wr[2 * m:3 * m]
    xs = wr[3 * m:4 * m]
    for j in range(m):
        xs[j] = X[j] + 0.5 * h * k1[j]
    _rhs(xs, br, b, P, ref, kp, kd, lam, phi, ks, ki, leak, eps, sat, signs, Al, u, u00, M0invT, G,
         m00c, Gc, flags, k2, sig, extra, wk)
    for j in range(m):
        xs[j] = X[j] + 0.5 * h * k2[j]
    _rhs(xs, br, b, P, ref, kp, kd, lam, phi, ks, ki, leak, eps, sat, signs, Al, u, u00, M0invT, G,
         m00c, Gc, flags, k3, sig, extra, wk)
    for j in range(m):
        xs[j] = X[j] + h * k3[j]
    _rhs(xs, br, b, P, ref, kp, kd, lam, phi, ks, ki, leak, eps, sat, signs, Al, u, u00, M0invT, G,
         m00c, Gc, flags, k4, sig, extra, wk)
    for j in range(m):
        out[j] = X[j] + (h / 6.0) * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])


@njit(cache=True, error_model="numpy", _nrt=False)
def _f(X, br, b, P, pr, arrs, flags, dX, sig, extra, wk):
    ref, kp, kd, lam, phi, ks, ki, leak, eps, sat, signs = pr
    Al, u, u00, M0invT, G, m00c, Gc = arrs
    _rhs(X, br, b, P, ref, kp, kd, lam, phi, ks, ki, leak, eps, sat, signs, Al, u, u00, M0invT,
         G, m00c, Gc, flags, dX, sig, extra, wk)


@njit(cache=True, error_model="numpy", _nrt=False)
def _decay(Xn, Xo, br, dt, n, N, eps):
    for i in range(n):
        if br[i] != 0.0:
            Xn[N + i] = Xo[N + i] * np.exp(-dt / eps)


@njit(cache=True, error_model="numpy", _nrt=False)
def _switch_fns(X, dX, br, b, n, nq, N, lam, phi, ki, sat, g, dg):
    for i in range(n):
        g[i] = (lam[b] * X[1 + i] + X[nq + 1 + i]) / phi[b]
        dg[i] = (lam[b] * dX[1 + i] + dX[nq + 1 + i]) / phi[b]
    if g.shape[0] > n:
        for i in range(n):
            if br[i] == 0.0 and sat[b]:
                g[n + i] = g[i] + ki[b] * X[N + i]
                dg[n + i] = dg[i] + ki[b] * dX[N + i]
            else:
                g[n + i] = 0.0
                dg[n + i] = 0.0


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
def kernel(P, pr, arrs, C, flags, T, m_sub, max_state, keep, rec, bad, rhs_count, work, b0, b1):
    """Runs b0 ≤ b < b1: rec[b - b0, j, k] = signal keep[j] at T[k] (ids: the link outputs C x,
    then tau, u_r, u_f, theta_error, sigma_i, f_i)."""
    n = len(P)
    switching = flags[4] is not None
    m_rows = 2 * n if flags[5] is not None else n
    nq = n + 1
    N = 2 * nq
    ns = n if flags[3] is not None else 0
    M = N + ns
    ny = C.shape[0]
    nT = T.shape[0]
    ref = pr[0]
    lam, phi, ki, eps, sat = pr[3], pr[4], pr[6], pr[8], pr[9]
    h = (T[1] - T[0]) / m_sub
    fl = flags
    hyst = HYSTERESIS_
    for b in range(b0, b1):
        o = 0
        X = work[o:o + M]
        o += M
        k1 = work[o:o + M]
        o += M
        kend = work[o:o + M]
        o += M
        X1 = work[o:o + M]
        o += M
        X2 = work[o:o + M]
        o += M
        wr = work[o:o + 4 * M]
        o += 4 * M
        br = work[o:o + m_rows]
        o += m_rows
        bc = work[o:o + m_rows]
        o += m_rows
        g0 = work[o:o + m_rows]
        o += m_rows
        dg0 = work[o:o + m_rows]
        o += m_rows
        g1 = work[o:o + m_rows]
        o += m_rows
        dg1 = work[o:o + m_rows]
        o += m_rows
        th = work[o:o + m_rows]
        o += m_rows
        lev = work[o:o + m_rows]
        o += m_rows
        sig = work[o:o + n]
        o += n
        extra = work[o:o + 3]
        o += 3
        wk = work[o:o + 5 * nq]
        for j in range(M):
            X[j] = 0.0
        for r in range(m_rows):
            br[r] = 0.0
        if switching:
            _switch_fns(X, X, br, b, n, nq, N, lam, phi, ki, sat, g0, dg0)
            for r in range(m_rows):
                br[r] = _branch(g0[r])
        for k in range(nT):
            _f(X, br, b, P, pr, arrs, fl, k1, sig, extra, wk)
            for j in range(keep.shape[0]):
                r = keep[j]
                if r < ny:                                 # a link output, C x
                    a = 0.0
                    for c in range(N):
                        a += C[r, c, b] * X[c]
                elif r == ny:
                    a = extra[2]
                elif r == ny + 1:
                    a = extra[0]
                elif r == ny + 2:
                    a = extra[1]
                elif r == ny + 3:
                    a = ref[b] - X[0]
                elif r < ny + 4 + n:
                    a = sig[r - ny - 4]
                else:
                    a = wk[r - ny - 4 - n]
                rec[b - b0, j, k] = a
            if k == nT - 1:
                break
            for _j in range(m_sub):
                if not switching:
                    if _j > 0:
                        _f(X, br, b, P, pr, arrs, fl, k1, sig, extra, wk)
                    _rk4(X, br, h, k1, b, P, pr, arrs, fl, X1, sig, extra, wk, wr)
                    rhs_count[b] += 4
                    for j in range(M):
                        X[j] = X1[j]
                    continue
                if _j > 0:
                    pass                                   # k1 carried from the last sub-step
                rem = h
                for it in range(_MAX_SPLITS + 1):
                    _rk4(X, br, rem, k1, b, P, pr, arrs, fl, X1, sig, extra, wk, wr)
                    _decay(X1, X, br, rem, n, N, eps[b])
                    _f(X1, br, b, P, pr, arrs, fl, kend, sig, extra, wk)
                    rhs_count[b] += 4
                    _switch_fns(X1, kend, br, b, n, nq, N, lam, phi, ki, sat, g1, dg1)
                    cross = False
                    for r in range(m_rows):
                        if _carried(g1[r], br[r], hyst) != br[r]:
                            cross = True
                    if cross and it == _MAX_SPLITS:
                        cross = False
                    if not cross:
                        for j in range(M):
                            X[j] = X1[j]
                            k1[j] = kend[j]
                        break
                    _switch_fns(X, k1, br, b, n, nq, N, lam, phi, ki, sat, g0, dg0)
                    first = np.inf
                    for r in range(m_rows):
                        if _carried(g1[r], br[r], hyst) != br[r]:
                            lev[r] = (1.0 if g1[r] > 0.0 else (-1.0 if g1[r] < 0.0 else 0.0)) \
                                if br[r] == 0.0 else br[r]
                            th[r] = _crossing(g0[r], g1[r], dg0[r], dg1[r], rem, lev[r])
                        else:
                            th[r] = np.inf
                        if th[r] < first:
                            first = th[r]
                    row = 0
                    for r in range(m_rows):
                        if th[r] == first:
                            row = r
                            break
                    dt1 = first * rem
                    _rk4(X, br, dt1, k1, b, P, pr, arrs, fl, X2, sig, extra, wk, wr)
                    _decay(X2, X, br, dt1, n, N, eps[b])
                    for _ in range(REFINE_):
                        _f(X2, br, b, P, pr, arrs, fl, kend, sig, extra, wk)
                        _switch_fns(X2, kend, br, b, n, nq, N, lam, phi, ki, sat, g0, dg0)
                        corr = (g0[row] - lev[row]) / dg0[row]
                        if not math.isfinite(corr):
                            corr = 0.0
                        dt1 = min(max(dt1 - corr, 0.0), rem)
                        _rk4(X, br, dt1, k1, b, P, pr, arrs, fl, X2, sig, extra, wk, wr)
                        _decay(X2, X, br, dt1, n, N, eps[b])
                        rhs_count[b] += 4
                    for r in range(m_rows):
                        bc[r] = br[r]
                        if th[r] == first:
                            bc[r] = lev[r] if br[r] == 0.0 else 0.0
                    for r in range(m_rows):
                        br[r] = bc[r]
                    for j in range(M):
                        X[j] = X2[j]
                    _f(X, br, b, P, pr, arrs, fl, k1, sig, extra, wk)
                    rhs_count[b] += 4
                    rem = rem - dt1
            ok = True
            for j in range(M):
                if not abs(X[j]) <= max_state:
                    ok = False
            if not ok:
                bad[b] = True
                for j in range(M):
                    X[j] = 0.0
                for r in range(m_rows):
                    br[r] = 0.0


HYSTERESIS_ = HYSTERESIS
REFINE_ = REFINE


def _per_run(v, nb, dtype=float):
    return np.ascontiguousarray(np.broadcast_to(np.asarray(v, dtype=dtype), (nb,)))


def _stack(a, nb, ndim):
    """A LinkArrays field as (..., nb): shared arrays get the run axis."""
    a = np.asarray(a, dtype=float)
    if a.ndim == ndim - 1:
        a = a[..., None]
    return np.ascontiguousarray(np.broadcast_to(a, a.shape[:-1] + (nb,)))


def run_continuous_numba(ctx, m_sub, out, solver="fixed-step", stats=None):
    """The numba twin of :func:`flexctl.sim.engine_continuous.run_continuous` (same arguments)."""
    from .engine_continuous import _loop_of
    from .engines import link_output_labels

    q = _loop_of(ctx)
    n, nb = ctx.n, ctx.nb
    switching = solver == "switching"
    if switching and not q.has_int:
        raise ValueError("solver='switching' is for the PI laws (an integral state per mode), got "
                         f"law {ctx.law!r}.")
    clipped = switching and bool(np.any(np.asarray(q.sat, dtype=bool)))
    m_rows = 2 * n if clipped else n
    pa, ca = q.pa, q.ca

    def scal(v):
        return _per_run(v, nb)

    Al = _stack(pa.Al, nb, 3)
    u = _stack(pa.u, nb, 2)
    M0invT = _stack(pa.M0invT, nb, 3)
    G = _stack(pa.G, nb, 3)
    Gc = _stack(ca.G, nb, 3)
    C = _stack(pa.C, nb, 3)
    arrs = (Al, u, scal(pa.u00), M0invT, G, scal(ca.m00), Gc)
    signs = np.ascontiguousarray(np.array([_per_run(s, nb) for s in q.signs]).reshape(n, nb)) \
        if q.has_smc else np.zeros((n, nb))
    zero = np.zeros(nb)
    pr = (scal(q.ref), scal(q.kp), scal(q.kd), scal(q.lam) if q.has_smc else zero,
          scal(q.phi) if q.has_smc else np.ones(nb), scal(q.ks) if q.has_smc else zero,
          scal(q.ki) if q.has_int else zero, scal(q.leak) if q.has_int else zero,
          scal(q.eps) if q.has_int else np.ones(nb), _per_run(q.sat, nb, bool), signs)
    flags = tuple(1 if on else None for on in (q.nonlinear, q.modal, q.has_smc, q.has_int, switching,
                                                 clipped))
    T = np.asarray(ctx.T, dtype=float)
    labels = link_output_labels(n) + ["tau", "u_r", "u_f", "theta_error"]
    if q.has_smc:
        labels += [f"sigma_{i + 1}" for i in range(n)] + [f"f_delta_{i + 1}" for i in range(n)]
    names = list(out.names)
    keep = np.array([labels.index(s) for s in names], dtype=np.int64)
    bad = np.zeros(nb, dtype=np.bool_)
    rhs = np.zeros(nb, dtype=np.int64)
    P = (0,) * n
    M = 2 * (n + 1) + (n if q.has_int else 0)
    work = np.zeros(9 * M + 8 * m_rows + n + 3 + 5 * (n + 1))     # the kernel allocates nothing
    data = getattr(out, "data", None)
    direct = isinstance(data, dict) and all(s in data for s in names)   # a SeriesRecorder (nT, nb)
    rec = np.zeros((min(nb, _BLOCK), keep.size, T.size))          # run-major: the kernel's order
    # Another recorder (e.g. MetricsRecorder) takes whole samples in time order: the chunk's
    # series are gathered time-major here (bounded by the chunk size) and handed over once.
    full = None if direct or nb <= _BLOCK else {s: np.empty((T.size, nb)) for s in names}
    for b0 in range(0, nb, _BLOCK):
        b1 = min(nb, b0 + _BLOCK)
        kernel(P, pr, arrs, C, flags, T, int(m_sub), float(ctx.max_state), keep, rec, bad, rhs, work,
               b0, b1)
        for j, s in enumerate(names):
            block = rec[:b1 - b0, j, :]                                # (runs, nT)
            if direct:
                data[s][:, b0:b1] = block.T
            elif full is not None:
                full[s][:, b0:b1] = block.T
            else:                                                      # the whole chunk: hand over
                out.write_block(0, s, block.T)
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
    return out.result(), bad
