"""The batch engine of the sampled fuzzy (PI+D)² loop: the wiring of :func:`flexctl.fuzzy_loop`."""

from __future__ import annotations

import numpy as np

from .._ops import dot
from ..controllers.fuzzy_pid import FUZZY_PID_STATES, fuzzy_pid_step
from ..plant.model import link_output, link_state_derivative
from ..sampling import rk4_step, zoh_step
from .engines import EngineInput, SeriesRecorder, check_unit_rows, freeze_diverged, link_output_labels


def run_fuzzy(ctx: EngineInput, dt: float, out: SeriesRecorder):
    """The sampled fuzzy (PI+D)^2 loop (the wiring of :func:`flexctl.fuzzy_loop`).

    Controllers at nT (:func:`~flexctl.controllers.fuzzy_pid.fuzzy_pid_step`), τ held over the
    period, the link by ``ctx.n_sub`` RK4 substeps (:func:`~flexctl.sim.sampling.rk4_step` of
    :func:`~flexctl.plant.model.link_state_derivative`, into preallocated buffers) or the exact ZOH map
    (``ctx.n_sub`` None). ``out`` receives the signals ``out.names`` at every sample.
    Returns ``(out.result(), diverged)``. The compiled twin is
    :func:`flexctl.sim._numba_fuzzy.run_fuzzy_numba`.
    """
    n, pa, p = ctx.n, ctx.plant, ctx.p
    nb, T, nonlinear = ctx.nb, ctx.T, ctx.nonlinear
    nq = n + 1
    N = 2 * nq
    out_labels = link_output_labels(n)
    check_unit_rows(pa.C, {"theta": (0, 0)})
    C_w = pa.C[out_labels.index("w_tip")]          # w_tip = φ(L)·δ: a row of C
    ref = p["reference"]
    path = ctx.ref_path            # θ_d at the samples (None: the constant step)
    s_vib = ctx.vsign
    g = {b: tuple(p[f"{b}_{f}"] for f in ("kp", "ki", "kd", "kupi", "kud", "L", "L_d"))
         for b in ("hub", "vib")}
    umax = {b: p[f"{b}_u_max"] for b in ("hub", "vib")}
    zero = np.zeros(nb) if nb > 1 else 0.0
    st_h = (zero,) * (len(FUZZY_PID_STATES) - 1) + (0.0,)
    st_v = st_h
    record = out.names
    nT = T.size
    # the link outputs: theta and w_tip are the controllers' inputs already; C x only for the others
    y_rec = [(s, out_labels.index(s)) for s in record if s in out_labels and s not in ("theta", "w_tip")]
    x = np.zeros((N,) + ((nb,) if nb > 1 else ()))
    bad = np.zeros(nb, dtype=bool)
    n_sub = ctx.n_sub
    if n_sub is not None:
        h = dt / n_sub
        work = tuple(np.empty_like(x) for _ in range(5))     # the RK4 stages, reused every step
    else:
        Ad, Bd = ctx.zoh
    with np.errstate(all="ignore"):
        for k in range(nT):
            th = x[0].copy()           # not a view: x is advanced in place, th is kept as y_prev
            if path is not None:
                ref = path[..., k]
            w = dot(C_w, x)
            st_h, u_r = fuzzy_pid_step(st_h, ref, th, *g["hub"], dt, umax["hub"])
            st_v, u_v = fuzzy_pid_step(st_v, 0.0, w, *g["vib"], dt, umax["vib"])
            u_f = s_vib * u_v
            tau = u_r + u_f
            signals = {"theta": th, "w_tip": w, "tau": tau, "u_r": u_r, "u_f": u_f}
            if y_rec:
                y = link_output(x, pa)
                for s, i in y_rec:
                    signals[s] = y[i]
            for s in record:
                out.write(k, s, signals[s] if s != "theta_error" else ref - th)
            if k == nT - 1:
                break
            t = T[k]
            if n_sub is None:
                x = zoh_step(Ad, Bd, x, np.asarray(tau)[None])
            else:
                def f(ti, xi, out, tau=tau):
                    return link_state_derivative(xi, tau, pa, nonlinear, out=out)

                for i in range(n_sub):
                    rk4_step(f, t + i * h, x, h, work=work)      # x advanced in place
            # one reduction per sample while every run is inside the bounds (NaN fails it)
            if not np.abs(x).max() <= ctx.max_state and freeze_diverged(x, bad, ctx.max_state, nb):
                st_h = tuple(np.where(bad, 0.0, v) if isinstance(v, np.ndarray) else v for v in st_h)
                st_v = tuple(np.where(bad, 0.0, v) if isinstance(v, np.ndarray) else v for v in st_v)
    return out.result(), bad
