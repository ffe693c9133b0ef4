"""The batch engine of the continuous loops (hybrid, PD only): the wiring of
:func:`flexctl.hybrid_loop`, every signal an array over the runs.

Two integrators (``solver`` of :func:`run_continuous`):

* ``"fixed-step"``: classical RK4 at the step h (:func:`flexctl.sampling.rk4_step`),
  the scheme of ``simulate(..., solver="fixed-step")``;
* ``"switching"``: the switching-aware RK4 of the PI laws
  (:mod:`flexctl.sim.switching`: branches frozen per step, exact reset decay,
  crossings of |σ| = 1 located and the step split there).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .._ops import nonzero_columns
from ..controllers.hybrid import (
    augmented_pd_torque,
    pi_smc_rate,
    pi_smc_torque,
    reset_decay,
    smc_branch,
    smc_surface,
)
from ..plant.model import (
    LinkArrays,
    hub_coriolis,
    link_output,
    link_plan,
    link_state_derivative,
    rigid_inertia,
)
from ..sampling import central_jacobian, rk4_step
from ..vocabulary import CONTINUOUS_SOLVERS  # noqa: F401 - re-exported (its __all__)
from .engines import (
    EngineInput,
    SeriesRecorder,
    check_continuous_input,
    freeze_diverged,
    link_output_labels,
    loop_signals,
    reference_at,
)
from .switching import switching_rk4_step

__all__ = ["run_continuous", "rest_jacobian", "CONTINUOUS_SOLVERS"]



@dataclass(frozen=True)
class _Loop:
    """The per-run values of one chunk (floats when shared, else (nb,) arrays)."""

    n: int
    nonlinear: bool
    modal: bool
    has_smc: bool
    has_int: bool
    pa: LinkArrays
    ca: LinkArrays
    ref: object
    kp: object
    kd: object
    lam: object = None
    phi: object = None
    ks: object = None
    ki: object = 0.0
    leak: object = 0.0
    eps: object = None
    sat: object = False
    signs: tuple = ()
    smc_law: str = "sign"
    path: object = None          # a time-varying reference on the grid t0 + k dto (reference_at)
    t0: float = 0.0
    dto: float = 1.0

    def take(self, runs):
        """The same loop for the runs ``runs`` (index array) of the chunk."""
        def t(v):
            return v[runs] if isinstance(v, np.ndarray) and v.ndim == 1 else v

        def arrays(a):
            if not (isinstance(a.m00, np.ndarray) and a.m00.ndim == 1):
                return a                                          # shared by the chunk
            return LinkArrays(a.n_modes, *(np.asarray(getattr(a, f))[..., runs]
                                           for f in LinkArrays._fields[1:]))

        path = self.path
        if isinstance(path, np.ndarray) and path.ndim == 2:
            path = path[runs]
        return replace(self, pa=arrays(self.pa), ca=arrays(self.ca), path=path,
                       **{k: t(getattr(self, k)) for k in ("ref", "kp", "kd", "lam", "phi", "ks", "ki",
                                                         "leak", "eps", "sat")},
                       signs=tuple(t(s) for s in self.signs))


class _Rhs:
    """Ẋ of the loop for one set of runs (a chunk, or the runs of a split step), and its signals.

    One per loop structure and set of runs: what the structure is (nonlinear, modal, sliding
    mode, integral states) and the plans of the stacked matrices (:func:`link_plan`, the
    non-zero columns of per-run matrices) are read once; each call writes the link's rows of
    Ẋ in place (``link_state_derivative(..., out=)``) instead of assembling copies.
    """

    def __init__(self, q: _Loop, plans=None):
        self.q = q
        self.nq = q.n + 1
        self.N = 2 * self.nq
        self.ns = q.n if q.has_int else 0
        if plans is None:                # a subset of runs reuses the chunk's plans (zero stays zero)
            plans = (link_plan(q.pa), nonzero_columns(q.ca.G) if np.ndim(q.ca.G) > 2 else None)
        self.plans = plans
        self.plan, self.cG = plans

    def take(self, runs) -> _Rhs:
        """The same right-hand side for the runs ``runs`` (index array) of its set."""
        return _Rhs(self.q.take(runs), self.plans)

    def reference(self, t):
        """θ_d at time(s) t: the constant step, or the path read by :func:`reference_at`."""
        q = self.q
        return q.ref if q.path is None else reference_at(q.path, q.t0, q.dto, t)

    def __call__(self, X, br=None, t=0.0):
        """Ẋ and (u_r, u_f, τ, σ's, modal forces) at (t, X); ``br``: the frozen branches
        (switching); ``t`` (s, float or one per run) matters only with a reference path."""
        q, nq, N, ns = self.q, self.nq, self.N, self.ns
        n = q.n
        th, thd = X[0], X[nq]
        d, dd = X[1:nq], X[nq + 1:N]
        ca = q.ca
        ref = q.ref if q.path is None else reference_at(q.path, q.t0, q.dto, t)
        # augmented PD (hybrid_loop's default: nonlinear terms with the nonlinear plant)
        if q.nonlinear:
            u_r = augmented_pd_torque(ref, th, thd, q.kp, q.kd, rigid_inertia(ca.m00, ca.G, d, self.cG),
                                      hub_coriolis(ca.G, d, dd, thd, self.cG))
        else:
            u_r = augmented_pd_torque(ref, th, thd, q.kp, q.kd, ca.m00)
        sig, rates, forces = [], [], []
        u_f = 0.0
        if q.has_smc:
            for i in range(n):
                s = smc_surface(d[i], dd[i], q.lam, q.phi)
                sig.append(s)
                b = None if br is None else br[i]
                c = None if br is None or br.shape[0] == n else br[n + i]
                term = pi_smc_torque(s, X[N + i] if q.has_int else 0.0, q.ki, q.ks, q.signs[i], q.smc_law,
                                     saturate=q.sat, branch=b, clip_branch=c)
                forces.append(term)
                u_f = u_f + term
                if q.has_int:
                    rates.append(pi_smc_rate(s, X[N + i], q.leak, q.eps, branch=b))
        dX = np.empty((N + ns,) + X.shape[1:])
        if q.modal:                      # the hub gets u_r alone, the modes the forces
            tau = u_r
            f = np.empty((n,) + X.shape[1:])
            for i in range(n):
                f[i] = forces[i]
        else:
            tau, f = u_r + u_f, None
        link_state_derivative(X[:N], tau, q.pa, q.nonlinear, f, out=dX[:N], plan=self.plan)
        for i in range(ns):
            dX[N + i] = rates[i]
        return dX, (u_r, u_f, tau, sig, forces)


def _loop_of(ctx: EngineInput) -> _Loop:
    n, p, law = ctx.n, ctx.p, ctx.law
    has_smc = law != "none"
    has_int = law == "pi"
    kw = {}
    if has_smc:
        kw.update(lam=p["lam"], phi=p["phi"], ks=p["ks"],
                  signs=tuple([1.0] * n if ctx.modal else ctx.signs))
    if has_int:
        # the PI structure; ki, sat and leak carry the law
        kw.update(ki=ctx.ki, sat=ctx.sat, leak=ctx.leak, eps=p["reset_time"], smc_law="paper")
    if ctx.ref_path is not None:
        T = ctx.T
        kw.update(path=ctx.ref_path, t0=float(T[0]), dto=float(T[1] - T[0]))
    return _Loop(n=n, nonlinear=ctx.nonlinear, modal=ctx.modal, has_smc=has_smc, has_int=has_int,
                 pa=ctx.plant, ca=ctx.ctrl, ref=p["reference"], kp=p["kp"], kd=p["kd"], **kw)


def rest_jacobian(ctx: EngineInput) -> np.ndarray:
    """∂Ẋ/∂X at rest (X = 0, θ_ref = 0) of each run of ``ctx``: shape (nb, N + ns, N + ns).

    The central-difference Jacobian (:func:`flexctl.sampling.central_jacobian`, all runs
    perturbed together) of this engine's own right-hand side (:class:`_Rhs`): the plant
    (its damping), the augmented PD and, for the PI laws, the sliding mode inside its
    boundary layer with its integral states (u_f = −K_s s (σ + K_I I), İ = σ − I/T_w). The
    sign law is not linearizable: its runs are linearized with the PD and the plant alone.
    ``ctx`` must carry a batch axis (``nb`` ≥ 1 with (nb,) parameters or stacked models).
    """
    q = replace(_loop_of(ctx), ref=0.0, path=None)
    if ctx.law == "sign":
        q = replace(q, has_smc=False, modal=False)    # PD and plant: u_f absent
    rhs = _Rhs(q)
    X0 = np.zeros((rhs.N + rhs.ns, ctx.nb))
    return central_jacobian(lambda X: rhs(X)[0], X0)


def run_continuous(ctx: EngineInput, m_sub: int, out: SeriesRecorder, solver: str = "fixed-step",
                   stats: dict | None = None):
    """Simulate a chunk of the continuous hybrid / PD-only loop (wiring of hybrid_loop).

    Parameters
    ----------
    ctx : EngineInput
        The chunk.
    m_sub : int
        Integration steps per output interval (h = output step / m_sub).
    out : SeriesRecorder
        Where the recorded signals go.
    solver : {"fixed-step", "switching"}, optional
        Classical RK4, or the switching-aware RK4 of :mod:`flexctl.sim.switching`
        (PI laws only).
    stats : dict, optional
        Filled with ``"rhs"`` (right-hand sides per run), ``"splits"`` and
        ``"capped"`` (switching: split steps, steps at the split cap).

    Returns
    -------
    dict, ndarray of bool
        ``out.result()`` and the diverged runs.
    """
    n, pa = ctx.n, ctx.plant
    nb, T = ctx.nb, ctx.T
    nq = n + 1
    N = 2 * nq
    out_labels = link_output_labels(n)
    q = _loop_of(ctx)
    switching = check_continuous_input(pa.C, n, solver, q.has_int, ctx.law)
    ns = n if q.has_int else 0
    record = out.names
    nT = T.size
    link_rec = [s for s in record if s in out_labels]
    shape = (nb,) if (nb > 1 or switching) else ()
    if switching and nb == 1:             # the switching step masks over a batch axis
        q = replace(q, pa=q.pa.with_batch_axes(1) if np.ndim(q.pa.u) == 1 else q.pa)
    X = np.zeros((N + ns,) + shape)
    bad = np.zeros(nb, dtype=bool)
    h = (T[1] - T[0]) / m_sub
    st = {} if stats is None else stats

    evaluate = _Rhs(q)
    first_branches, advance = _integrator(evaluate, switching, m_sub, h, ctx.max_state, st)
    every = getattr(out, "checkpoint_every", None)     # a recorder that replays blocks (θ streamed)
    ck = None
    with np.errstate(all="ignore"):
        br = first_branches(X)
        for k in range(nT):
            if every and k % every == 0:
                if ck is None:
                    nblk = -(-nT // every)
                    ck = (np.empty((nblk,) + X.shape), None if br is None else np.empty((nblk,) + br.shape))
                ck[0][k // every] = X
                if br is not None:
                    ck[1][k // every] = br
            dX, (u_r, u_f, tau, sig, forces) = evaluate(X, br, T[k])
            if link_rec:
                y = link_output(X[:N], pa)
                for s in link_rec:
                    out.write(k, s, y[out_labels.index(s)])
            extra = loop_signals(evaluate.reference(T[k]) - X[0], u_r, u_f, tau, sig, forces, q.modal)
            for s in record:
                if s in extra:
                    out.write(k, s, extra[s])
            if k == nT - 1:
                break
            X, br = advance(X, br, dX, T[k], bad)
    if "rhs" in st:
        st["rhs_per_run"] = st["rhs"] / nb
    if not every:
        return out.result(), bad

    def replay(runs, k0, m):
        """θ at output indices k0 .. k0+m of the runs ``runs``, from the checkpoints at k0."""
        j = np.asarray(k0) // every
        Xr = np.ascontiguousarray(ck[0][j, :, runs].T)
        br_r = None if ck[1] is None else np.ascontiguousarray(ck[1][j, :, runs].T)
        sub = evaluate.take(runs)
        _, adv = _integrator(sub, switching, m_sub, h, ctx.max_state, {})
        bad_r = np.zeros(runs.size, dtype=bool)
        th = np.empty((m + 1, runs.size))
        k0 = np.asarray(k0)
        with np.errstate(all="ignore"):
            for i in range(m + 1):
                th[i] = Xr[0]
                if i < m:
                    t = T[k0 + i] if q.path is not None else 0.0     # each run's own time
                    Xr, br_r = adv(Xr, br_r, sub(Xr, br_r, t)[0], t, bad_r)
        return th

    return out.result(replay=replay), bad


def _integrator(evaluate: _Rhs, switching: bool, m_sub: int, h: float, max_state: float, st: dict):
    """The step of one output interval (m_sub steps of h) for the runs of ``evaluate``.

    Returns ``first_branches(X)`` (the branches at the start: None for classical RK4) and
    ``advance(X, br, dX, t, bad)`` → (X, br) one output interval later (``dX``: Ẋ at X;
    ``bad``: the diverged runs, updated in place and their state zeroed).
    """
    q = evaluate.q
    n = q.n
    nq = n + 1
    N = 2 * nq
    if not switching:
        def rhs(t, X):
            return evaluate(X, None, t)[0]

        def advance(X, br, dX, t, bad):
            for j in range(m_sub):
                X = rk4_step(rhs, t + j * h, X, h, k1=dX if j == 0 else None)
            st["rhs"] = st.get("rhs", 0) + 4 * m_sub * bad.size
            freeze_diverged(X, bad, max_state, bad.size)
            return X, br

        return (lambda X: None), advance
    cache = {}

    def rhs_for(runs):
        if runs is None:
            return evaluate
        if cache.get("key") is not runs:
            cache["key"], cache["rhs"] = runs, evaluate.take(runs)
        return cache["rhs"]

    def loop_for(runs):
        return rhs_for(runs).q

    def f(X, br, runs, t):
        return rhs_for(runs)(X, br, t)[0]

    clipped = q.sat is True or (isinstance(q.sat, np.ndarray) and bool(np.any(q.sat)))

    def sigma(X, dX, runs, br):
        # the switching functions: sigma_i (layer) and, for the clipped law, rho_i's
        # argument z_i = sigma_i + K_I I_i inside the layer (0 elsewhere: no switching)
        qq = loop_for(runs)
        s = [smc_surface(X[1 + i], X[nq + 1 + i], qq.lam, qq.phi) for i in range(n)]
        ds = [smc_surface(dX[1 + i], dX[nq + 1 + i], qq.lam, qq.phi) for i in range(n)]
        if clipped:
            for i in range(n):
                on = (br[i] == 0.0) & qq.sat
                s.append(np.where(on, s[i] + qq.ki * X[N + i], 0.0))
                ds.append(np.where(on, ds[i] + qq.ki * dX[N + i], 0.0))
        return np.array(s), np.array(ds)

    def decay(X_new, X_old, br, dt, runs):
        eps = loop_for(runs).eps
        for i in range(n):
            out_i = br[i] != 0.0
            X_new[N + i] = np.where(out_i, reset_decay(X_old[N + i], dt, eps), X_new[N + i])

    def first_branches(X):
        return smc_branch(sigma(X, X, None, np.zeros((2 * n if clipped else n, X.shape[1])))[0])

    def advance(X, br, dX, t, bad):
        kk = dX
        for j in range(m_sub):
            X, br, kk = switching_rk4_step(f, X, h, br, kk, sigma, decay, smc_branch, stats=st, t=t + j * h)
        if freeze_diverged(X, bad, max_state, bad.size):
            br[:, bad] = 0.0
        return X, br

    return first_branches, advance
