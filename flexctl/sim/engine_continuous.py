"""The batch engine of the continuous loops (hybrid, PD only): the wiring of
:func:`flexctl.hybrid_loop`, every signal an array over the runs."""

from __future__ import annotations

import numpy as np

from ..controllers.hybrid import augmented_pd_torque, pi_smc_rate, pi_smc_torque, smc_surface
from ..plant.model import hub_coriolis, link_output, link_state_derivative, rigid_inertia
from ..sampling import rk4_step
from .engines import EngineInput, SeriesRecorder, check_unit_rows, freeze_diverged, link_output_labels


def run_continuous(ctx: EngineInput, m_sub: int, out: SeriesRecorder):
    """Fixed-step RK4 of the continuous hybrid / PD-only loop (wiring of hybrid_loop)."""
    n, pa, ca, p = ctx.n, ctx.plant, ctx.ctrl, ctx.p
    nb, T, nonlinear, law = ctx.nb, ctx.T, ctx.nonlinear, ctx.law
    nq = n + 1
    N = 2 * nq
    labels = [f"delta_{i + 1}" for i in range(n)]
    out_labels = link_output_labels(n)
    # The controllers read the link outputs theta, theta_dot, delta_i, delta_i_dot, which
    # are rows of C equal to unit vectors: they are the state components below.
    check_unit_rows(pa.C, {"theta": (0, 0), "theta_dot": (1, nq),
                            **{s: (7 + i, 1 + i) for i, s in enumerate(labels)},
                            **{f"{s}_dot": (7 + n + i, nq + 1 + i) for i, s in enumerate(labels)}})
    ref, kp, kd = p["reference"], p["kp"], p["kd"]
    has_smc = law != "none"
    has_int = law == "pi"
    modal = ctx.modal
    if has_smc:
        lam, phi, ks = p["lam"], p["phi"], p["ks"]
        signs = [1.0] * n if modal else ctx.signs
    if has_int:
        leak, eps, ki, sat = ctx.leak, p["reset_time"], ctx.ki, ctx.sat
        smc_law = "paper"        # the PI structure; ki, sat and leak carry the law
    else:
        ki, sat, smc_law = 0.0, False, "sign"
    ns = n if has_int else 0

    def evaluate(X):
        x = X[:N]
        th, thd = x[0], x[nq]
        d, dd = x[1:nq], x[nq + 1:]
        # augmented PD (hybrid_loop's default: nonlinear terms with the nonlinear plant)
        if nonlinear:
            u_r = augmented_pd_torque(ref, th, thd, kp, kd, rigid_inertia(ca.m00, ca.G, d),
                                      hub_coriolis(ca.G, d, dd, thd))
        else:
            u_r = augmented_pd_torque(ref, th, thd, kp, kd, ca.m00)
        sig, rates, forces = [], [], []
        u_f = 0.0
        if has_smc:
            for i in range(n):
                s = smc_surface(d[i], dd[i], lam, phi)
                sig.append(s)
                term = pi_smc_torque(s, X[N + i] if has_int else 0.0, ki, ks, signs[i], smc_law,
                                     saturate=sat)
                forces.append(term)
                u_f = u_f + term
                if has_int:
                    rates.append(pi_smc_rate(s, X[N + i], leak, eps))
        if modal:
            tau = u_r + 0.0 * u_f            # the hub gets u_r alone (shape of the batch)
            f = np.empty((n,) + np.shape(tau))
            for i in range(n):
                f[i] = forces[i]
        else:
            tau, f = u_r + u_f, None
        dX = np.empty((N + ns,) + np.shape(tau))
        dX[:N] = link_state_derivative(x, tau, pa, nonlinear, f)
        for i in range(ns):
            dX[N + i] = rates[i]
        return dX, (u_r, u_f, tau, sig, forces)

    def rhs(t, X):
        return evaluate(X)[0]

    record = out.names
    nT = T.size
    link_rec = [s for s in record if s in out_labels]
    X = np.zeros((N + ns,) + ((nb,) if nb > 1 else ()))
    bad = np.zeros(nb, dtype=bool)
    h = (T[1] - T[0]) / m_sub
    with np.errstate(all="ignore"):
        for k in range(nT):
            dX, (u_r, u_f, tau, sig, forces) = evaluate(X)
            if link_rec:
                y = link_output(X[:N], pa)
                for s in link_rec:
                    out.write(k, s, y[out_labels.index(s)])
            extra = {"tau": tau, "u_r": u_r, "u_f": u_f, "theta_error": ref - X[0]}
            for i, s in enumerate(sig):
                extra[f"sigma_{i + 1}"] = s
            if modal:
                for i, fi in enumerate(forces):
                    extra[f"f_delta_{i + 1}"] = fi
            for s in record:
                if s in extra:
                    out.write(k, s, extra[s])
            if k == nT - 1:
                break
            t = T[k]
            for j in range(m_sub):
                X = rk4_step(rhs, t + j * h, X, h, k1=dX if j == 0 else None)
            freeze_diverged(X, bad, ctx.max_state, nb)
    return out.result(), bad


