"""The compiled (numba) engine of the sampled fuzzy (PI+D)² loop: :func:`run_fuzzy_numba`.

The same algorithm as :func:`flexctl.sim.engine_fuzzy.run_fuzzy` — the controllers
(:func:`~flexctl.controllers.fuzzy_pid.fuzzy_pid_step` with the closed-form block
:func:`~flexctl.controllers.fuzzy.fuzzy_block`) at every sample nT, τ held over the period,
the link by ``n_sub`` RK4 substeps of :func:`~flexctl.plant.model.link_state_derivative`
(or the exact ZOH map for the linear plant) — written once more, as loops for numba
(``@njit(cache=True, error_model="numpy")``): the runs go in lane groups of :data:`LANES`, each
group's data (state, controller states, gains, model, scratch) in one contiguous block of rows
(:func:`_layout`), and every step (the controllers, each RK4 stage with its right-hand side, the
ZOH map, the bound check) is a loop over the lanes of a group, innermost and branch-free, so
that LLVM vectorizes it across runs (the number of modes is a compile-time constant — the kernel
is compiled once per n — so every row offset is a constant and no aliasing is left to check). A
group is advanced through a block of :data:`BLOCK` samples at a time; the recorded signals leave
block by block (``out.write_block``). The step rule is the numpy engine's: τ held over the 1 ms
period, the link by ``n_sub`` RK4 substeps (one for the default link: 4 RHS per sample; a
larger step is not available, τ changes every sample). This is the one allowed second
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

#: Runs per lane group: the loops over a group's lanes are the innermost ones and vectorize
#: (SIMD across runs); a group's data (:func:`_layout`) stays in L1 through a block of samples.
LANES = 16
#: Samples computed per kernel call (the recorder is fed block by block; the buffer holds
#: 8·BLOCK bytes per recorded signal and run).
BLOCK = 64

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


@njit(cache=True, inline="always", error_model="numpy")
def _layout(n):
    """Row offsets of a lane group's data (rows of LANES values), for n modes.

    Returns (X, SH, SV, GH, GV, REF, VS, TAU, UR, UF, XS, K, GD, AL, U, U00, M0, G, CW, AD, BD,
    FLAG, CR): state, controller states and gains, per-sample signals, RK4 scratch (K: four
    stages), the model, the flag of a diverged lane; the recorded rows of C last, from CR on
    (2(n+1) rows each). In the kernel ``n`` is a compile-time constant, so are these offsets: every access
    of a group is at a constant distance from every other (no aliasing to check, the lane
    loops vectorize).
    """
    nq = n + 1
    N = 2 * nq
    nm = max(n, 1)
    X = 0
    SH = X + N
    SV = SH + 6
    GH = SV + 6
    GV = GH + 8
    REF = GV + 8
    VS = REF + 1
    TAU = VS + 1
    UR = TAU + 1
    UF = UR + 1
    XS = UF + 1
    K = XS + N
    GD = K + 4 * N
    AL = GD + nm
    U = AL + nq * N
    U00 = U + nq
    M0 = U00 + 1
    G = M0 + nq * nq
    CW = G + nm * nm
    AD = CW + N
    BD = AD + N * N
    FLAG = BD + N
    CR = FLAG + 1
    return (X, SH, SV, GH, GV, REF, VS, TAU, UR, UF, XS, K, GD, AL, U, U00, M0, G, CW, AD, BD, FLAG,
            CR)


@njit(cache=True, error_model="numpy", nogil=True)
def _kernel(k0, m, nT, P, bad, ntag, dt, zoh, n_sub, max_state, kind, row, buf, path, R):
    """Samples k0 .. k0+m-1 of every run: lane group by lane group (P (groups, rows·LANES)).

    ``path``: θ_d read from R (groups or 1, nT, LANES or 1) at each sample (a time-varying
    reference), else the constant row REF.

    ``ntag``: a tuple of n zeros (n, the number of modes, becomes a compile-time constant: one
    compiled kernel per n). Recorded signals into buf (nrec, m, groups·LANES) (time-major).
    """
    W = LANES
    n = len(ntag)
    nq = n + 1
    N = 2 * nq
    (X, SH, SV, GH, GV, REF, VS, TAU, UR, UF, XS, K, GD, AL, U, U00, M0, G, CW, AD, BD, FLAG,
     CR) = _layout(n)
    nrec = kind.shape[0]
    h = dt / n_sub
    hh = 0.5 * h
    h6 = h / 6.0
    for grp in range(P.shape[0]):
        Q = P[grp]
        c0 = grp * W
        rg = min(grp, R.shape[0] - 1)
        for kk in range(m):
            k = k0 + kk
            if path:
                for l in range(W):
                    Q[REF * W + l] = R[rg, k, min(l, R.shape[2] - 1)]
            for l in range(W):                  # the controllers at nT (lanes vectorize)
                w = 0.0                         # w_tip = C_w x, summed in state order
                for i in range(N):
                    w += Q[(CW + i) * W + l] * Q[(X + i) * W + l]
                x0 = Q[X * W + l]
                h0, h1, h2, h3, h4, h5, u_r = _pid(
                    Q[SH * W + l], Q[(SH + 1) * W + l], Q[(SH + 2) * W + l], Q[(SH + 3) * W + l],
                    Q[(SH + 4) * W + l], Q[(SH + 5) * W + l], Q[REF * W + l], x0,
                    Q[GH * W + l], Q[(GH + 1) * W + l], Q[(GH + 2) * W + l], Q[(GH + 3) * W + l],
                    Q[(GH + 4) * W + l], Q[(GH + 5) * W + l], Q[(GH + 6) * W + l], dt,
                    Q[(GH + 7) * W + l])
                Q[SH * W + l] = h0
                Q[(SH + 1) * W + l] = h1
                Q[(SH + 2) * W + l] = h2
                Q[(SH + 3) * W + l] = h3
                Q[(SH + 4) * W + l] = h4
                Q[(SH + 5) * W + l] = h5
                v0, v1, v2, v3, v4, v5, u_v = _pid(
                    Q[SV * W + l], Q[(SV + 1) * W + l], Q[(SV + 2) * W + l], Q[(SV + 3) * W + l],
                    Q[(SV + 4) * W + l], Q[(SV + 5) * W + l], 0.0, w,
                    Q[GV * W + l], Q[(GV + 1) * W + l], Q[(GV + 2) * W + l], Q[(GV + 3) * W + l],
                    Q[(GV + 4) * W + l], Q[(GV + 5) * W + l], Q[(GV + 6) * W + l], dt,
                    Q[(GV + 7) * W + l])
                Q[SV * W + l] = v0
                Q[(SV + 1) * W + l] = v1
                Q[(SV + 2) * W + l] = v2
                Q[(SV + 3) * W + l] = v3
                Q[(SV + 4) * W + l] = v4
                Q[(SV + 5) * W + l] = v5
                u_f = Q[VS * W + l] * u_v
                Q[UR * W + l] = u_r
                Q[UF * W + l] = u_f
                Q[TAU * W + l] = u_r + u_f
            for j in range(nrec):               # the recorded signals at nT
                q = kind[j]
                if q == _LINK:
                    r = row[j]
                    if r < 0:                   # theta: the state component
                        for l in range(W):
                            buf[j, kk, c0 + l] = Q[X * W + l]
                    else:
                        for l in range(W):
                            s = 0.0
                            for i in range(N):
                                s += Q[(CR + r * N + i) * W + l] * Q[(X + i) * W + l]
                            buf[j, kk, c0 + l] = s
                elif q == _ERR:
                    for l in range(W):
                        buf[j, kk, c0 + l] = Q[REF * W + l] - Q[X * W + l]
                else:
                    src = TAU if q == _TAU else (UR if q == _UR else UF)
                    for l in range(W):
                        buf[j, kk, c0 + l] = Q[src * W + l]
            if k == nT - 1:
                break
            if zoh:
                for l in range(W):
                    tau = Q[TAU * W + l]
                    for i in range(N):
                        s = 0.0
                        for j in range(N):
                            s += Q[(AD + i * N + j) * W + l] * Q[(X + j) * W + l]
                        Q[(XS + i) * W + l] = s
                    for i in range(N):
                        Q[(X + i) * W + l] = Q[(XS + i) * W + l] + Q[(BD + i) * W + l] * tau
            else:
                for _ in range(n_sub):          # one RK4 substep, τ held
                    for st in range(4):         # stage st: K_st = f(x_st) (x_0 = x, else XS)
                        xin = X if st == 0 else XS
                        ko = K + st * N
                        for l in range(W):
                            # link_state_derivative, sums in state order as on one run; the
                            # nonlinear terms always run (the linear model has G = 0: exact zeros)
                            for i in range(nq):
                                Q[(ko + i) * W + l] = Q[(xin + nq + i) * W + l]
                                a = 0.0
                                for j in range(N):
                                    a += Q[(AL + i * N + j) * W + l] * Q[(xin + j) * W + l]
                                Q[(ko + nq + i) * W + l] = a + Q[(U + i) * W + l] * Q[TAU * W + l]
                            g = 0.0             # δᵀGδ
                            gdd = 0.0           # Gδ·δ̇
                            for i in range(n):
                                gi = 0.0
                                for j in range(n):
                                    gi += Q[(G + i * n + j) * W + l] * Q[(xin + 1 + j) * W + l]
                                Q[(GD + i) * W + l] = gi
                                g += gi * Q[(xin + 1 + i) * W + l]
                                gdd += gi * Q[(xin + nq + 1 + i) * W + l]
                            t = Q[(xin + nq) * W + l]
                            for i in range(nq):     # a0 = acc + M0invT c, c = (−2θ̇ Gδ·δ̇, θ̇² Gδ)
                                s = Q[(M0 + i * nq) * W + l] * (-2.0 * t * gdd)
                                for j in range(n):
                                    s += Q[(M0 + i * nq + 1 + j) * W + l] * ((t * t) * Q[(GD + j) * W + l])
                                Q[(ko + nq + i) * W + l] = Q[(ko + nq + i) * W + l] + s
                            coef = g * Q[(ko + nq) * W + l] / (1.0 + g * Q[U00 * W + l])
                            for i in range(nq):
                                r = (ko + nq + i) * W + l
                                Q[r] = Q[r] - coef * Q[(U + i) * W + l]
                        if st < 3:              # the next stage's state
                            c = h if st == 2 else hh
                            for l in range(W):
                                for i in range(N):
                                    Q[(XS + i) * W + l] = Q[(X + i) * W + l] + c * Q[(ko + i) * W + l]
                    for l in range(W):
                        for i in range(N):
                            Q[(X + i) * W + l] = Q[(X + i) * W + l] + h6 * (
                                Q[(K + i) * W + l] + 2.0 * Q[(K + N + i) * W + l]
                                + 2.0 * Q[(K + 2 * N + i) * W + l] + Q[(K + 3 * N + i) * W + l])
            for l in range(W):                  # |x| <= max_state (NaN fails it), branch-free
                out = 0.0
                for i in range(N):
                    out = out if abs(Q[(X + i) * W + l]) <= max_state else 1.0
                Q[FLAG * W + l] = out
            for l in range(W):
                if Q[FLAG * W + l] != 0.0:      # freeze_diverged: the state and the controllers to zero
                    bad[c0 + l] = True
                    for i in range(N):
                        Q[(X + i) * W + l] = 0.0
                    for i in range(5):
                        Q[(SH + i) * W + l] = 0.0
                        Q[(SV + i) * W + l] = 0.0


def _groups(a, nd, nb, G):
    """A model array (shared: ``nd`` axes; stacked: one more, trailing) or a per-run value as rows
    (G, r, LANES): the runs padded to G·LANES by repeating the last one, lane-group major."""
    a = np.asarray(a, dtype=float)
    if a.ndim == nd:
        a = a[..., None]
    a = np.broadcast_to(a, a.shape[:-1] + (nb,)).reshape(-1, nb)
    if G * LANES > nb:
        a = np.concatenate([a, np.repeat(a[:, -1:], G * LANES - nb, axis=1)], axis=1)
    return a.reshape(-1, G, LANES).transpose(1, 0, 2)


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
    names = out.names
    kind = np.array([_LINK if s in labels else {"tau": _TAU, "u_r": _UR, "u_f": _UF,
                                                  "theta_error": _ERR}[s] for s in names], dtype=np.int64)
    link_rows = [labels.index(s) for s in names if s in labels and s != "theta"]
    row = np.array([-1 if s == "theta" else (link_rows.index(labels.index(s)) if s in labels else 0)
                    for s in names], dtype=np.int64)
    zoh = ctx.n_sub is None
    nm = max(n, 1)
    C = np.asarray(pa.C, dtype=float)
    G = -(-nb // LANES)
    lay = _layout.py_func(n)
    P = np.zeros((G, lay[-1] + len(link_rows) * N, LANES))

    def put(r0, a, nd):
        g = _groups(a, nd, nb, G)
        P[:, r0:r0 + g.shape[1]] = g

    (X, SH, SV, GH, GV, REF, VS, TAU, UR, UF, XS, K, GD, AL, U, U00, M0, Gr, CW, AD, BD, FLAG,
     CR) = lay
    put(GH, [np.broadcast_to(np.asarray(p[f"hub_{f}"], dtype=float), (nb,)) for f in _GAINS], 1)
    put(GV, [np.broadcast_to(np.asarray(p[f"vib_{f}"], dtype=float), (nb,)) for f in _GAINS], 1)
    put(REF, p["reference"], 0)
    put(VS, ctx.vsign, 0)
    put(CW, C[labels.index("w_tip")], 1)
    if link_rows:
        put(CR, C[link_rows].reshape((-1,) + C.shape[2:]), 1)
    if zoh:
        put(AD, np.asarray(ctx.zoh[0]).reshape((N * N,) + np.shape(ctx.zoh[0])[2:]), 1)
        put(BD, np.asarray(ctx.zoh[1])[:, 0], 1)
        n_sub = 1
    else:
        put(AL, np.asarray(pa.Al).reshape((nq * N,) + np.shape(pa.Al)[2:]), 1)
        put(U, np.asarray(pa.u).reshape(nq, -1), 1)
        put(U00, pa.u00, 0)
        put(M0, np.asarray(pa.M0invT).reshape((nq * nq,) + np.shape(pa.M0invT)[2:]), 1)
        if ctx.nonlinear:       # the linear model: G = 0 (the nonlinear terms add exact zeros)
            put(Gr, np.asarray(pa.G).reshape((nm * nm,) + np.shape(pa.G)[2:]), 1)
        n_sub = int(ctx.n_sub)
    P = P.reshape(G, -1)
    nT = T.size
    bad = np.zeros(G * LANES, dtype=bool)
    Kb = min(BLOCK, nT)
    buf = np.empty((len(names), Kb, G * LANES))         # time-major, as the recorders store
    block = getattr(out, "write_block", None)
    ntag = (0,) * n
    path = ctx.ref_path is not None
    if not path:
        R = np.zeros((1, 1, 1))
    elif np.ndim(ctx.ref_path) == 1:              # shared: one row for every lane
        R = np.ascontiguousarray(np.asarray(ctx.ref_path, dtype=float).reshape(1, -1, 1))
    else:                                          # per run: (groups, nT, LANES), padded as _groups
        R = np.ascontiguousarray(_groups(np.asarray(ctx.ref_path, dtype=float).T, 1, nb, G))
    for k0 in range(0, nT, Kb):
        m = min(Kb, nT - k0)
        _kernel(k0, m, nT, P, bad, ntag, float(dt), zoh, n_sub, float(ctx.max_state), kind, row, buf,
                path, R)
        for j, s in enumerate(names):
            if block is not None:
                block(k0, s, buf[j, :m, :nb])
            else:
                for kk in range(m):
                    out.write(k0 + kk, s, buf[j, kk, :nb])
    return out.result(), bad[:nb]


_GAINS = ("kp", "ki", "kd", "kupi", "kud", "L", "L_d", "u_max")


if not HAVE_NUMBA:
    del run_fuzzy_numba
