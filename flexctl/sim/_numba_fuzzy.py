"""The compiled (numba) engine of the sampled fuzzy (PI+D)² loop: :func:`run_fuzzy_numba`.

The same algorithm as :func:`flexctl.sim.engine_fuzzy.run_fuzzy` — the controllers
(:func:`~flexctl.controllers.fuzzy_pid.fuzzy_pid_step` with the closed-form block
:func:`~flexctl.controllers.fuzzy.fuzzy_block`) at every sample nT, τ held over the period,
the link by ``n_sub`` RK4 substeps of :func:`~flexctl.plant.model.link_state_derivative`
(or the exact ZOH map for the linear plant) — written once more, as loops for numba
(``@njit(cache=True, error_model="numpy")``): every array has the runs on its last axis,
and each step (the controllers, each RHS sum, each RK4 stage) is a loop over a tile of
:data:`TILE` runs, advanced together through a block of :data:`BLOCK` samples; the
recorded signals leave block by block (``out.write_block``). This is the one allowed second
implementation of that math; ``tests/test_fuzzy_engine.py`` checks it against the numpy
engine.

It differs from the numpy engine by rounding only: the sums of the matrix products run in
state order here and in BLAS there (a single nonlinear run is bit-identical). Stated
agreement: 1e-12 for θ and the link outputs, 1e-10 for the torques (relative to
max(1, max|signal|)); measured 2e-14 and 9e-13.

Without numba (``pip install flexctl[fast]``) the module imports but defines no
``run_fuzzy_numba`` (``from flexctl.sim._numba_fuzzy import run_fuzzy_numba`` raises
``ImportError``; :data:`HAVE_NUMBA` is False): the numpy engine is then the only one.
"""

from __future__ import annotations

import numpy as np

from .engines import EngineInput, check_unit_rows, link_output_labels

try:
    from numba import njit
    HAVE_NUMBA = True
except ImportError:                      # the kernels stay plain functions, run_fuzzy_numba undefined
    HAVE_NUMBA = False

    def njit(*args, **kwargs):
        return lambda f: f

__all__ = ["run_fuzzy_numba", "HAVE_NUMBA"] if HAVE_NUMBA else ["HAVE_NUMBA"]

#: Samples computed per kernel call (the recorder is fed block by block; the buffer holds
#: 8·BLOCK bytes per recorded signal and run).
BLOCK = 64
#: Runs advanced together through a block of samples (their scratch stays in cache).
TILE = 1024

# codes of the recorded signals
_LINK, _TAU, _UR, _UF, _ERR = 0, 1, 2, 3, 4


@njit(cache=True, inline="always", error_model="numpy")
def _clip(v, lo, hi):
    return lo if v < lo else (hi if v > hi else v)


@njit(cache=True, inline="always", error_model="numpy")
def _block(x, z, L):
    """fuzzy_block(x, z, L) on floats."""
    xb = _clip(x, -L, L)
    zb = _clip(z, -L, L)
    m = abs(xb) if abs(xb) > abs(zb) else abs(zb)
    return L * (xb + zb) / (2.0 * (2.0 * L - m))


@njit(cache=True, inline="always", error_model="numpy")
def _pid(e_prev, u_pi, y_prev, v_prev, u_d, started, ref, y, kp, ki, kd, kupi, kud, L, L_d, dt, u_max):
    """fuzzy_pid_step on floats: (new state (e, u_pi, y, v, u_d, 1.0), output)."""
    e = ref - y
    u_pi = u_pi + kupi * _block(ki * e, kp * (e - e_prev) / dt, L)
    first = started < 0.5                 # first sample: at rest, y(-T) = y(-2T) = y(0)
    y_prev = y if first else y_prev
    v_prev = 0.0 if first else v_prev
    u_d = 0.0 if first else u_d
    v = (y - y_prev) / dt
    u_d = -u_d + kud * _block(kd * v, kd * v_prev, L_d)
    u_pi = _clip(u_pi, -u_max, u_max)
    out = _clip(u_pi - u_d, -u_max, u_max)
    return e, u_pi, y, v, u_d, 1.0, out


@njit(cache=True, error_model="numpy")
def _rhs(x, tau, Al, u, u00, M0, G, nonlinear, b0, b1, xd, Gd, c):
    """link_state_derivative(x, tau) of the runs b0..b1-1 into xd; every array (…, nb), runs last.

    The loops over the runs are innermost (independent, vectorizable); the sums over the
    states run in index order, as in :func:`flexctl.plant.model.link_state_derivative`.
    """
    N = x.shape[0]
    nq = N // 2
    n = nq - 1
    for i in range(nq):
        xv, qd = xd[i], x[nq + i]
        for b in range(b0, b1):
            xv[b] = qd[b]
        a = xd[nq + i]
        for b in range(b0, b1):
            a[b] = 0.0
        for j in range(N):
            al, xj = Al[i, j], x[j]
            for b in range(b0, b1):
                a[b] += al[b] * xj[b]
        ui = u[i]
        for b in range(b0, b1):
            a[b] = a[b] + ui[b] * tau[b]
    if nonlinear:
        g, gdd = c[0], c[1]                     # g = δᵀGδ, Gδ·δ̇
        for b in range(b0, b1):
            g[b] = 0.0
            gdd[b] = 0.0
        for i in range(n):
            gi = Gd[i]
            for b in range(b0, b1):
                gi[b] = 0.0
            for j in range(n):
                gij, dj = G[i, j], x[1 + j]
                for b in range(b0, b1):
                    gi[b] += gij[b] * dj[b]
            di, ddi = x[1 + i], x[nq + 1 + i]
            for b in range(b0, b1):
                g[b] += gi[b] * di[b]
                gdd[b] += gi[b] * ddi[b]
        thd = x[nq]
        for i in range(nq):                     # a0 = acc + M0invT c, c = (−2θ̇ Gδ·δ̇, θ̇² Gδ)
            a, m0 = xd[nq + i], M0[i, 0]
            for b in range(b0, b1):
                t = thd[b]
                s = m0[b] * (-2.0 * t * gdd[b])
                for j in range(n):
                    s += M0[i, 1 + j, b] * ((t * t) * Gd[j, b])
                a[b] = a[b] + s
        a0 = xd[nq]
        for b in range(b0, b1):
            gdd[b] = g[b] * a0[b] / (1.0 + g[b] * u00[b])       # coef (gdd no longer needed)
        for i in range(nq):
            a, ui = xd[nq + i], u[i]
            for b in range(b0, b1):
                a[b] = a[b] - gdd[b] * ui[b]


@njit(cache=True, error_model="numpy")
def _axpy(out, x, a, k, b0, b1):
    """out = x + a k on the runs b0..b1-1 (rows of (N, nb) arrays)."""
    for i in range(x.shape[0]):
        o, xi, ki = out[i], x[i], k[i]
        for b in range(b0, b1):
            o[b] = xi[b] + a * ki[b]


@njit(cache=True, error_model="numpy")
def _kernel(k0, m, nT, X, S_h, S_v, bad, ref, vsign, gh, gv, dt, Al, u, u00, M0, G, Cw, Cr, Ad, Bd,
            zoh, n_sub, nonlinear, max_state, kind, row, buf, tau, ur, uf, wv, XS, K1, K2, K3, K4, Gd, c,
            tile):
    """Samples k0 .. k0+m-1 of every run, in tiles of ``tile`` runs.

    State X (N, nb), controller states S_h, S_v (6, nb), gains (8, nb), model arrays with the
    runs on the last axis; recorded signals into buf (nrec, m, nb) (time-major). Scratch:
    tau, ur, uf, wv (nb,), XS, K1..K4 (N, nb), Gd (n, nb), c (2, nb).
    """
    N, nb = X.shape
    nrec = kind.shape[0]
    h = dt / n_sub
    hh = 0.5 * h
    h6 = h / 6.0
    x0 = X[0]
    sh0, sh1, sh2, sh3, sh4, sh5 = S_h[0], S_h[1], S_h[2], S_h[3], S_h[4], S_h[5]
    sv0, sv1, sv2, sv3, sv4, sv5 = S_v[0], S_v[1], S_v[2], S_v[3], S_v[4], S_v[5]
    hkp, hki, hkd, hkupi, hkud, hL, hLd, humax = gh[0], gh[1], gh[2], gh[3], gh[4], gh[5], gh[6], gh[7]
    vkp, vki, vkd, vkupi, vkud, vL, vLd, vumax = gv[0], gv[1], gv[2], gv[3], gv[4], gv[5], gv[6], gv[7]
    for b0 in range(0, nb, tile):
        b1 = min(nb, b0 + tile)
        for kk in range(m):
            k = k0 + kk
            for b in range(b0, b1):                 # w_tip = C_w x, summed in state order
                wv[b] = 0.0
            for i in range(N):
                ci, xi = Cw[i], X[i]
                for b in range(b0, b1):
                    wv[b] += ci[b] * xi[b]
            for b in range(b0, b1):
                h0, h1, h2, h3, h4, h5, u_r = _pid(sh0[b], sh1[b], sh2[b], sh3[b], sh4[b], sh5[b], ref[b],
                                                   x0[b], hkp[b], hki[b], hkd[b], hkupi[b], hkud[b], hL[b],
                                                   hLd[b], dt, humax[b])
                sh0[b], sh1[b], sh2[b], sh3[b], sh4[b], sh5[b] = h0, h1, h2, h3, h4, h5
                v0, v1, v2, v3, v4, v5, u_v = _pid(sv0[b], sv1[b], sv2[b], sv3[b], sv4[b], sv5[b], 0.0,
                                                   wv[b], vkp[b], vki[b], vkd[b], vkupi[b], vkud[b], vL[b],
                                                   vLd[b], dt, vumax[b])
                sv0[b], sv1[b], sv2[b], sv3[b], sv4[b], sv5[b] = v0, v1, v2, v3, v4, v5
                u_f = vsign[b] * u_v
                ur[b] = u_r
                uf[b] = u_f
                tau[b] = u_r + u_f
            for j in range(nrec):
                q = kind[j]
                o = buf[j, kk]
                if q == _LINK:
                    r = row[j]
                    if r < 0:                       # theta: the state component
                        for b in range(b0, b1):
                            o[b] = x0[b]
                    else:
                        for b in range(b0, b1):
                            o[b] = 0.0
                        for i in range(N):
                            ci, xi = Cr[r, i], X[i]
                            for b in range(b0, b1):
                                o[b] += ci[b] * xi[b]
                else:
                    src = tau if q == _TAU else (ur if q == _UR else uf)
                    if q == _ERR:
                        for b in range(b0, b1):
                            o[b] = ref[b] - x0[b]
                    else:
                        for b in range(b0, b1):
                            o[b] = src[b]
            if k == nT - 1:
                break
            if zoh:
                for i in range(N):
                    for b in range(b0, b1):
                        XS[i, b] = 0.0
                    for j in range(N):
                        for b in range(b0, b1):
                            XS[i, b] += Ad[i, j, b] * X[j, b]
                for i in range(N):
                    for b in range(b0, b1):
                        X[i, b] = XS[i, b] + Bd[i, b] * tau[b]
            else:
                for _ in range(n_sub):
                    _rhs(X, tau, Al, u, u00, M0, G, nonlinear, b0, b1, K1, Gd, c)
                    _axpy(XS, X, hh, K1, b0, b1)
                    _rhs(XS, tau, Al, u, u00, M0, G, nonlinear, b0, b1, K2, Gd, c)
                    _axpy(XS, X, hh, K2, b0, b1)
                    _rhs(XS, tau, Al, u, u00, M0, G, nonlinear, b0, b1, K3, Gd, c)
                    _axpy(XS, X, h, K3, b0, b1)
                    _rhs(XS, tau, Al, u, u00, M0, G, nonlinear, b0, b1, K4, Gd, c)
                    for i in range(N):
                        xi, a1, a2, a3, a4 = X[i], K1[i], K2[i], K3[i], K4[i]
                        for b in range(b0, b1):
                            xi[b] = xi[b] + h6 * (a1[b] + 2.0 * a2[b] + 2.0 * a3[b] + a4[b])
            for b in range(b0, b1):
                ok = True
                for i in range(N):
                    if not abs(X[i, b]) <= max_state:     # NaN too
                        ok = False
                if not ok:                   # freeze_diverged: the state and the controllers to zero
                    bad[b] = True
                    for i in range(N):
                        X[i, b] = 0.0
                    for i in range(5):
                        S_h[i, b] = 0.0
                        S_v[i, b] = 0.0


def _per_run(a, nd, nb):
    """A model array (shared: ``nd`` axes; stacked: one more, trailing) as a contiguous (..., nb) copy."""
    a = np.asarray(a, dtype=float)
    if a.ndim == nd:
        a = a[..., None]
    return np.array(np.broadcast_to(a, a.shape[:-1] + (nb,)), order="C")


def _vec(v, nb):
    """A per-run value (float or (nb,)) as a writable contiguous (nb,) array."""
    return np.array(np.broadcast_to(np.asarray(v, dtype=float), (nb,)), order="C")


def run_fuzzy_numba(ctx: EngineInput, dt: float, out):
    """The sampled fuzzy (PI+D)² loop, compiled: same arguments and return as ``run_fuzzy``.

    Parameters
    ----------
    ctx : EngineInput
        The chunk of runs (see :func:`flexctl.sim.engine_fuzzy.run_fuzzy`).
    dt : float
        Sample period, s.
    out : SeriesRecorder or MetricsRecorder
        Where the signals ``out.names`` go (``write_block`` if it has one, else ``write``).

    Returns
    -------
    result : dict
        ``out.result()``.
    bad : ndarray of bool, shape (nb,)
        Diverged runs.
    """
    n, pa, p = ctx.n, ctx.plant, ctx.p
    nb, T = ctx.nb, ctx.T
    nq = n + 1
    N = 2 * nq
    labels = link_output_labels(n)
    check_unit_rows(pa.C, {"theta": (0, 0)})
    gains = {b: np.array([_vec(p[f"{b}_{f}"], nb) for f in
                          ("kp", "ki", "kd", "kupi", "kud", "L", "L_d", "u_max")]) for b in ("hub", "vib")}
    ref = _vec(p["reference"], nb)
    vsign = _vec(ctx.vsign, nb)
    zoh = ctx.n_sub is None
    nm = max(n, 1)
    names = out.names
    kind = np.array([_LINK if s in labels else {"tau": _TAU, "u_r": _UR, "u_f": _UF,
                                                  "theta_error": _ERR}[s] for s in names], dtype=np.int64)
    link_rows = [labels.index(s) for s in names if s in labels and s != "theta"]
    row = np.array([-1 if s == "theta" else (link_rows.index(labels.index(s)) if s in labels else 0)
                    for s in names], dtype=np.int64)
    # the models with the runs on the last axis (nb: one per run, shared ones repeated)
    C = np.asarray(pa.C, dtype=float)
    mats = {"Cw": C[labels.index("w_tip")], "Cr": C[link_rows] if link_rows else np.zeros((1,) + C.shape[1:])}
    if zoh:
        mats.update(Ad=ctx.zoh[0], Bd=np.asarray(ctx.zoh[1])[:, 0], Al=np.zeros((nq, N)), u=np.zeros(nq),
                    u00=np.zeros(()), M0=np.zeros((nq, nq)), G=np.zeros((nm, nm)))
        n_sub = 1
    else:
        mats.update(Ad=np.zeros((N, N)), Bd=np.zeros(N), Al=pa.Al, u=np.asarray(pa.u).reshape(nq, -1),
                    u00=pa.u00, M0=pa.M0invT, G=pa.G)
        n_sub = int(ctx.n_sub)
    nd = {"Cw": 1, "Cr": 2, "Ad": 2, "Bd": 1, "Al": 2, "u": 1, "u00": 0, "M0": 2, "G": 2}
    mats = {k: _per_run(v, nd[k], nb) for k, v in mats.items()}
    nT = T.size
    X = np.zeros((N, nb))
    S_h = np.zeros((6, nb))
    S_v = np.zeros((6, nb))
    bad = np.zeros(nb, dtype=bool)
    K = min(BLOCK, nT)
    buf = np.empty((len(names), K, nb))                  # time-major, as the recorders store
    scratch = ([np.empty(nb) for _ in range(4)] + [np.empty((N, nb)) for _ in range(5)]
               + [np.empty((nm, nb)), np.empty((2, nb))])
    block = getattr(out, "write_block", None)
    for k0 in range(0, nT, K):
        m = min(K, nT - k0)
        _kernel(k0, m, nT, X, S_h, S_v, bad, ref, vsign, gains["hub"], gains["vib"], float(dt),
                mats["Al"], mats["u"], mats["u00"], mats["M0"], mats["G"], mats["Cw"], mats["Cr"], mats["Ad"],
                mats["Bd"], zoh, n_sub, bool(ctx.nonlinear), float(ctx.max_state), kind, row, buf, *scratch,
                TILE)
        for j, s in enumerate(names):
            if block is not None:
                block(k0, s, buf[j, :m])
            else:
                for kk in range(m):
                    out.write(k0 + kk, s, buf[j, kk])
    return out.result(), bad


if not HAVE_NUMBA:
    del run_fuzzy_numba
