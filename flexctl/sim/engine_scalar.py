r"""The plain-float engine of :func:`flexctl.simulate_batch`: one run at a time, no numpy per step.

A small batch (what :func:`flexctl.compare` runs: one to a few loops per structure) pays
numpy's per-operation overhead (~1 µs on a 0-d or (1,) array) on every signal of every
right-hand side; in Python floats the same run costs a fraction of it. This module is a
second implementation of the *loop* math beside the numpy engines
(:func:`flexctl.sim.engine_continuous.run_continuous`,
:func:`flexctl.sim.engine_fuzzy.run_fuzzy`) and the numba kernels
(:mod:`flexctl.sim._numba_continuous`, :mod:`flexctl.sim._numba_fuzzy`), with the same
inputs (:class:`~flexctl.sim.engines.EngineInput` of one run) and outputs (a recorder and the
diverged flag). What it mirrors, and what it shares:

==========================  ===================================================================
piece                       here
==========================  ===================================================================
the laws                    the law functions themselves, on floats (their plain-float path):
                            :func:`~flexctl.controllers.hybrid.augmented_pd_torque`,
                            :func:`~flexctl.controllers.hybrid.smc_surface`,
                            :func:`~flexctl.controllers.hybrid.pi_smc_torque`,
                            :func:`~flexctl.controllers.hybrid.pi_smc_rate`,
                            :func:`~flexctl.controllers.hybrid.smc_branch`,
                            :func:`~flexctl.controllers.hybrid.reset_decay`,
                            :func:`~flexctl.controllers.fuzzy_pid.fuzzy_pid_step`
link dynamics               :class:`_Link` writes out
                            :func:`flexctl.plant.model.link_state_derivative` (and
                            :func:`~flexctl.plant.model.rigid_inertia`,
                            :func:`~flexctl.plant.model.hub_coriolis`,
                            :func:`~flexctl.plant.model.link_output`) on lists
wiring                      that of :func:`flexctl.sim.engine_continuous.run_continuous`
                            (:func:`flexctl.hybrid_loop`) and
                            :func:`flexctl.sim.engine_fuzzy.run_fuzzy` (:func:`flexctl.fuzzy_loop`)
integrators                 classical RK4 (:func:`flexctl.sampling.rk4_step` itself, on lists), the
                            switching-aware RK4 of :mod:`flexctl.sim.switching` for one run
                            (:func:`_switching_step` mirrors
                            :func:`~flexctl.sim.switching.switching_rk4_step`, with its Hermite
                            cubic), exact ZOH (:func:`flexctl.sampling.zoh_step`)
==========================  ===================================================================

Equal to the numpy engine to rounding (``tests/test_engine_scalar.py``: θ, τ, w_tip to 1e-9
of each signal's peak, every law, both plants, nonlinear and linear, modal actuation, the
fuzzy loop; the metrics equal). :func:`flexctl.simulate_batch` runs it for batches of at most
:data:`flexctl.sim.batch.SCALAR_AUTO_MAX_RUNS` runs under ``engine="auto"``
(``engine="scalar"`` asks for it), one run per chunk.
"""

from __future__ import annotations

import math
from operator import mul

import numpy as np

from ..controllers.fuzzy_pid import FUZZY_PID_STATES, fuzzy_pid_step
from ..controllers.hybrid import (
    augmented_pd_torque,
    pi_smc_rate,
    pi_smc_torque,
    reset_decay,
    smc_branch,
    smc_surface,
)
from ..sampling import rk4_step
from .engines import (
    EngineInput,
    check_continuous_input,
    check_unit_rows,
    link_output_labels,
    loop_signals,
    reference_at,
)
from .switching import HYSTERESIS, hermite_crossing

__all__ = ["run_continuous_scalar", "run_fuzzy_scalar"]


class _Link:
    """One model for plain floats: its right-hand sides unrolled, and its output rows as lists.

    ``rhs(x, tau, f)`` is :func:`flexctl.plant.model.link_state_derivative` for this model
    (nonlinear or linear; ``f``: the modal forces, or None) and ``rigid(x)`` the augmented PD's
    (M_θθ(δ), 2θ̇ δᵀGδ̇) (:func:`~flexctl.plant.model.rigid_inertia`,
    :func:`~flexctl.plant.model.hub_coriolis`), written out term by term for the n modes
    (:func:`_link_source`) with the model's entries as constants: x is read from its first
    2(n+1) components (a longer list, e.g. with the integral states, is fine).
    """

    def __init__(self, a, nonlinear: bool):
        if np.ndim(a.u) != 1:
            raise ValueError("the scalar engine takes one model (no batch axes).")
        n = self.n = a.n_modes
        self.nq = n + 1
        self.N = 2 * self.nq
        self.C = np.asarray(a.C, dtype=float).tolist()
        ns = {"u00": float(a.u00), "m00": float(a.m00)}
        for name, arr in (("Al", a.Al), ("Mt", a.M0invT), ("Mf", np.asarray(a.M0invT)[:, 1:]),
                          ("G", a.G)):
            for (i, j), v in np.ndenumerate(np.asarray(arr, dtype=float)):
                ns[f"{name}_{i}_{j}"] = float(v)
        for i, v in enumerate(np.asarray(a.u, dtype=float)):
            ns[f"u_{i}"] = float(v)
        exec(compile(_link_source(n, nonlinear), f"<flexctl.sim.engine_scalar: link, {n} modes>",
                     "exec"), ns)
        self.rhs, self.rigid = ns["rhs"], ns["rigid"]


def _link_source(n: int, nonlinear: bool) -> str:
    """Source of ``rhs(x, tau, f=None)`` and ``rigid(x)`` for n modes (see :class:`_Link`).

    The terms and their order are those of :func:`flexctl.plant.model.link_state_derivative`:
    a = Al x + u τ (+ M₀⁻ᵀ[:, 1:] f); nonlinear: Gd = Gδ, g = Gd·δ, c = (−2θ̇ Gd·δ̇, θ̇² Gd),
    a ← a + M₀⁻ᵀ c, a ← a − g a₀/(1 + g u₀₀) u.
    """
    nq = n + 1
    N = 2 * nq

    def total(terms):
        return "(" + " + ".join(terms) + ")"

    d = [f"x{1 + j}" for j in range(n)]
    dd = [f"x{nq + 1 + j}" for j in range(n)]
    lines = ["def rhs(x, tau, f=None):",
             "    " + ", ".join(f"x{j}" for j in range(N)) + f" = x[:{N}]"]
    for i in range(nq):
        lines.append(f"    a{i} = {total(f'Al_{i}_{j} * x{j}' for j in range(N))} + u_{i} * tau")
    lines.append("    if f is not None:")
    for i in range(nq):
        lines.append(f"        a{i} = a{i} + {total(f'Mf_{i}_{j} * f[{j}]' for j in range(n))}")
    if nonlinear:
        for i in range(n):
            lines.append(f"    Gd{i} = {total(f'G_{i}_{j} * {d[j]}' for j in range(n))}")
        lines.append(f"    g = {total(f'Gd{i} * {d[i]}' for i in range(n))}")
        lines.append(f"    c0 = -2.0 * x{nq} * {total(f'Gd{i} * {dd[i]}' for i in range(n))}")
        for i in range(n):
            lines.append(f"    c{i + 1} = (x{nq} * x{nq}) * Gd{i}")
        for i in range(nq):
            lines.append(f"    a{i} = a{i} + {total(f'Mt_{i}_{j} * c{j}' for j in range(nq))}")
        lines.append("    coef = g * a0 / (1.0 + g * u00)")
        for i in range(nq):
            lines.append(f"    a{i} = a{i} - coef * u_{i}")
    lines.append("    return [" + ", ".join([f"x{nq + j}" for j in range(nq)] + [f"a{i}" for i in range(nq)])
                 + "]")
    lines += ["", "", "def rigid(x):",
              "    " + ", ".join(f"x{j}" for j in range(N)) + f" = x[:{N}]"]
    for i in range(n):
        lines.append(f"    Gd{i} = {total(f'G_{i}_{j} * {d[j]}' for j in range(n))}")
        lines.append(f"    Gdd{i} = {total(f'G_{i}_{j} * {dd[j]}' for j in range(n))}")
    lines.append(f"    return (m00 + {total(f'{d[i]} * Gd{i}' for i in range(n))}, "
                 f"2.0 * x{nq} * {total(f'{d[i]} * Gdd{i}' for i in range(n))})")
    return "\n".join(lines) + "\n"


def _mv(M, v):
    return [sum(map(mul, row, v)) for row in M]


def _dot(a, b):
    return sum(map(mul, a, b))


def _bad(x, max_state):
    """Diverged: a component non-finite or beyond ``max_state`` (:func:`~flexctl.sim.engines.diverged`)."""
    return not all(abs(v) <= max_state for v in x)


class _Continuous:
    """The hybrid / PD-only loop of one run (the wiring of ``engine_continuous._evaluate``)."""

    def __init__(self, ctx: EngineInput):
        p = ctx.p
        self.n = ctx.n
        self.pl = _Link(ctx.plant, ctx.nonlinear)
        self.cl = self.pl if ctx.ctrl is ctx.plant else _Link(ctx.ctrl, ctx.nonlinear)
        self.nonlinear = ctx.nonlinear
        self.modal = ctx.modal
        self.has_smc = ctx.law != "none"
        self.has_int = ctx.law == "pi"
        self.ref, self.kp, self.kd = float(p["reference"]), float(p["kp"]), float(p["kd"])
        # a time-varying reference: its samples as a list, read by reference_at (floats)
        self.path = None if ctx.ref_path is None else np.asarray(ctx.ref_path, dtype=float).tolist()
        self.t0, self.dto = float(ctx.T[0]), float(ctx.T[1] - ctx.T[0])
        self.m00 = float(ctx.ctrl.m00)
        if self.has_smc:
            self.lam, self.phi, self.ks = float(p["lam"]), float(p["phi"]), float(p["ks"])
            self.signs = [1.0] * self.n if ctx.modal else [float(s) for s in ctx.signs]
        self.ki, self.leak, self.eps, self.sat, self.law = 0.0, 0.0, None, False, "sign"
        if self.has_int:            # the PI structure; ki, sat and leak carry the law
            self.ki, self.leak = float(ctx.ki), float(ctx.leak)
            self.eps, self.sat, self.law = float(p["reset_time"]), bool(ctx.sat), "paper"

    def reference(self, t):
        """θ_d at time t (s): the constant step, or the path (:func:`reference_at`)."""
        return self.ref if self.path is None else reference_at(self.path, self.t0, self.dto, t)

    def evaluate(self, X, br=None, t=0.0):
        """Ẋ and the signals (u_r, u_f, τ, σ's, forces) at (t, X); ``br``: frozen branches (list)."""
        n, nq = self.n, self.pl.nq
        N = nq + nq
        th, thd = X[0], X[nq]
        ref = self.ref if self.path is None else reference_at(self.path, self.t0, self.dto, t)
        if self.nonlinear:
            inertia, coriolis = self.cl.rigid(X)
            u_r = augmented_pd_torque(ref, th, thd, self.kp, self.kd, inertia, coriolis)
        else:
            u_r = augmented_pd_torque(ref, th, thd, self.kp, self.kd, self.m00)
        if not self.has_smc:
            return self.pl.rhs(X, u_r), (u_r, 0.0, u_r, (), ())
        lam, phi, ki, ks, law, sat = self.lam, self.phi, self.ki, self.ks, self.law, self.sat
        has_int = self.has_int
        sig, rates, forces = [], [], []
        u_f = 0.0
        for i in range(n):
            s = smc_surface(X[1 + i], X[nq + 1 + i], lam, phi)
            sig.append(s)
            b = None if br is None else br[i]
            c = None if br is None or len(br) == n else br[n + i]
            term = pi_smc_torque(s, X[N + i] if has_int else 0.0, ki, ks, self.signs[i], law,
                                 saturate=sat, branch=b, clip_branch=c)
            forces.append(term)
            u_f = u_f + term
            if has_int:
                rates.append(pi_smc_rate(s, X[N + i], self.leak, self.eps, branch=b))
        if self.modal:
            tau = u_r + 0.0 * u_f
            dX = self.pl.rhs(X, tau, forces)
        else:
            tau = u_r + u_f
            dX = self.pl.rhs(X, tau)
        if rates:
            dX += rates
        return dX, (u_r, u_f, tau, sig, forces)

    # the switching functions and the exact decay of engine_continuous.run_continuous
    def sigma(self, X, dX, br):
        n, nq = self.n, self.pl.nq
        N = 2 * nq
        s = [smc_surface(X[1 + i], X[nq + 1 + i], self.lam, self.phi) for i in range(n)]
        ds = [smc_surface(dX[1 + i], dX[nq + 1 + i], self.lam, self.phi) for i in range(n)]
        if self.sat:
            for i in range(n):
                on = br[i] == 0.0
                s.append(s[i] + self.ki * X[N + i] if on else 0.0)
                ds.append(ds[i] + self.ki * dX[N + i] if on else 0.0)
        return s, ds

    def decay(self, X_new, X_old, br, dt):
        N = self.pl.N
        for i in range(self.n):
            if br[i] != 0.0:
                X_new[N + i] = float(reset_decay(X_old[N + i], dt, self.eps))


def _switching_step(q: _Continuous, X, h, br, k1, max_splits=8, stats=None, refine=1, t=0.0):
    """:func:`flexctl.sim.switching.switching_rk4_step` for one run (lists; see its notes),
    from time t (s)."""
    st = stats if stats is not None else {}
    rem = h
    for it in range(max_splits + 1):
        def f(tt, x, ba=br):
            return q.evaluate(x, ba, tt)[0]

        ta = t + (h - rem)
        X1 = rk4_step(f, ta, X, rem, k1)
        q.decay(X1, X, br, rem)
        kend = f(t + h, X1)
        st["rhs"] = st.get("rhs", 0) + 4
        s1, ds1 = q.sigma(X1, kend, br)
        changed = [(b if abs(abs(s) - 1.0) <= HYSTERESIS else float(smc_branch(s))) != b
                   for s, b in zip(s1, br, strict=True)]
        cross = any(changed)
        if it == max_splits and cross:
            st["capped"] = st.get("capped", 0) + 1
            cross = False
        if not cross:
            return X1, br, kend
        s0, ds0 = q.sigma(X, k1, br)
        level = [(1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)) if b == 0.0 else b
                 for s, b in zip(s1, br, strict=True)]
        # the crossing on the step's Hermite cubic: the numpy function on floats (rare: the
        # steps that cross)
        theta = [hermite_crossing(s0[r], s1[r], ds0[r], ds1[r], rem, level[r]) if changed[r] else math.inf
                 for r in range(len(br))]
        first = min(theta)
        which = [t == first for t in theta]
        row = which.index(True)
        dt1 = first * rem
        X2 = rk4_step(f, ta, X, dt1, k1)
        q.decay(X2, X, br, dt1)
        for _ in range(refine):
            k2 = f(ta + dt1, X2)
            g2, dg2 = q.sigma(X2, k2, br)
            corr = (g2[row] - level[row]) / dg2[row] if dg2[row] != 0.0 else math.nan
            dt1 = min(max(dt1 - (corr if math.isfinite(corr) else 0.0), 0.0), rem)
            X2 = rk4_step(f, ta, X, dt1, k1)
            q.decay(X2, X, br, dt1)
            st["rhs"] = st.get("rhs", 0) + 4
        br = [(level[r] if b == 0.0 else 0.0) if which[r] else b for r, b in enumerate(br)]
        X = X2
        k1 = q.evaluate(X, br, ta + dt1)[0]
        st["rhs"] = st.get("rhs", 0) + 4
        st["splits"] = st.get("splits", 0) + 1
        rem = rem - dt1
    return X, br, k1


def _link_outputs(states, C, rows, names):
    """The link outputs ``names`` (rows of C) at the recorded states (as
    :func:`~flexctl.plant.model.link_output`)."""
    if not names:
        return {}
    Y = np.asarray(states, dtype=float) @ np.asarray(C, dtype=float)[rows].T      # (nT, len(names))
    return {s: Y[:, j] for j, s in enumerate(names)}


def _record(out, series):
    """Hand the recorded lists to the recorder (one block per signal) and return its result."""
    for s, v in series.items():
        out.write_block(0, s, np.asarray(v, dtype=float).reshape(-1, 1))
    return out.result()


def run_continuous_scalar(ctx: EngineInput, m_sub: int, out, solver: str = "fixed-step",
                          stats: dict | None = None):
    """One run of the continuous hybrid / PD-only loop in Python floats.

    Same arguments and result as :func:`flexctl.sim.engine_continuous.run_continuous`
    (``ctx.nb`` must be 1): ``(out.result(), diverged)``.
    """
    if ctx.nb != 1:
        raise ValueError(f"the scalar engine runs one run per chunk, got {ctx.nb}.")
    n, T = ctx.n, ctx.T
    q = _Continuous(ctx)
    N = q.pl.N
    out_labels = link_output_labels(n)
    switching = check_continuous_input(ctx.plant.C, n, solver, q.has_int, ctx.law)
    ns = n if q.has_int else 0
    record = out.names
    nT = T.size
    link_rec = [s for s in record if s in out_labels]
    series = {s: [] for s in record if s not in link_rec}
    states = []                              # X[:N] at the output times: the link outputs at the end
    X = [0.0] * (N + ns)
    bad = False
    h = float(T[1] - T[0]) / m_sub
    st = {} if stats is None else stats
    br = None
    if switching:
        s0, _ = q.sigma(X, X, [0.0] * (2 * n if q.sat else n))
        br = [float(smc_branch(s)) for s in s0]
    for k in range(nT):
        tk = float(T[k])
        dX, (u_r, u_f, tau, sig, forces) = q.evaluate(X, br, tk)
        if link_rec:
            states.append(X[:N])
        extra = loop_signals(q.reference(tk) - X[0], u_r, u_f, tau, sig, forces, q.modal)
        for s in record:
            if s in extra:
                series[s].append(extra[s])
        if k == nT - 1:
            break
        if switching:
            kk = dX
            for j in range(m_sub):
                X, br, kk = _switching_step(q, X, h, br, kk, stats=st, t=tk + j * h)
        else:
            def f(t, x):
                return q.evaluate(x, None, t)[0]

            for j in range(m_sub):
                X = rk4_step(f, tk + j * h, X, h, dX if j == 0 else None)
            st["rhs"] = st.get("rhs", 0) + 4 * m_sub
        if _bad(X, ctx.max_state):          # freeze_diverged: the run is marked, its state zeroed
            bad = True
            X = [0.0] * len(X)
            if switching:
                br = [0.0] * len(br)
    if "rhs" in st:
        st["rhs_per_run"] = st["rhs"]
    series.update(_link_outputs(states, q.pl.C, [out_labels.index(s) for s in link_rec], link_rec))
    return _record(out, series), np.array([bad])


def run_fuzzy_scalar(ctx: EngineInput, dt: float, out):
    """One run of the sampled fuzzy (PI+D)² loop in Python floats.

    Same arguments and result as :func:`flexctl.sim.engine_fuzzy.run_fuzzy` (``ctx.nb`` must
    be 1): controllers at nT (:func:`~flexctl.controllers.fuzzy_pid.fuzzy_pid_step` on floats),
    τ held, the link by ``ctx.n_sub`` RK4 substeps or the exact ZOH map.
    """
    if ctx.nb != 1:
        raise ValueError(f"the scalar engine runs one run per chunk, got {ctx.nb}.")
    n, p, T, nonlinear = ctx.n, ctx.p, ctx.T, ctx.nonlinear
    L = _Link(ctx.plant, nonlinear)
    out_labels = link_output_labels(n)
    check_unit_rows(ctx.plant.C, {"theta": (0, 0)})
    C_w = L.C[out_labels.index("w_tip")]
    ref = float(p["reference"])
    path = None if ctx.ref_path is None else np.asarray(ctx.ref_path, dtype=float).tolist()
    s_vib = float(ctx.vsign)
    g = {b: tuple(float(p[f"{b}_{f}"]) for f in ("kp", "ki", "kd", "kupi", "kud", "L", "L_d"))
         for b in ("hub", "vib")}
    umax = {b: float(p[f"{b}_u_max"]) for b in ("hub", "vib")}
    st_h = (0.0,) * len(FUZZY_PID_STATES)
    st_v = st_h
    record = out.names
    nT = T.size
    own = ("theta", "w_tip", "tau", "u_r", "u_f", "theta_error")     # the loop's own signals
    y_rec = [s for s in record if s in out_labels and s not in own]
    series = {s: [] for s in record if s not in y_rec}
    own_rec = [(series[s].append, own.index(s)) for s in record if s in own]
    states = []                              # x at the samples: the other link outputs at the end
    x = [0.0] * L.N
    bad = False
    n_sub = ctx.n_sub
    if n_sub is not None:
        h = dt / n_sub
    else:
        Ad, Bd = (np.asarray(m, dtype=float).tolist() for m in ctx.zoh)
        Bd = [row[0] for row in Bd]
    for k in range(nT):
        th = x[0]
        if path is not None:
            ref = path[k]
        w = _dot(C_w, x)
        st_h, u_r = fuzzy_pid_step(st_h, ref, th, *g["hub"], dt, umax["hub"])
        st_v, u_v = fuzzy_pid_step(st_v, 0.0, w, *g["vib"], dt, umax["vib"])
        u_f = s_vib * u_v
        tau = u_r + u_f
        values = (th, w, tau, u_r, u_f, ref - th)
        for put, i in own_rec:
            put(values[i])
        if y_rec:
            states.append(x)
        if k == nT - 1:
            break
        if n_sub is None:
            x = [a + b * tau for a, b in zip(_mv(Ad, x), Bd, strict=True)]
        else:
            def f(_t, xi, tau=tau):
                return L.rhs(xi, tau)

            for _ in range(n_sub):
                x = rk4_step(f, 0.0, x, h)
        if _bad(x, ctx.max_state):          # freeze_diverged (one run: the controllers go on)
            bad = True
            x = [0.0] * L.N
    series.update(_link_outputs(states, L.C, [out_labels.index(s) for s in y_rec], y_rec))
    return _record(out, series), np.array([bad])
