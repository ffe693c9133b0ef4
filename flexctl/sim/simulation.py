"""Step-response simulation of flexctl closed loops, with the right solver for each law.

:func:`simulate` builds the step input on the simulation grid (python-control
interpolates inputs linearly between time points, so a step must live on
the grid), picks the integrator from the loop's metadata and checks the
result:

================  =====================================================
loop              integration
================  =====================================================
``StateSpace``    exact (``control.forced_response``)
continuous,       ``scipy.integrate.solve_ivp`` (``"RK45"``) through
``"adaptive"``    ``control.input_output_response``, rtol = 1e-6,
                  atol = 1e-8, outputs every 5 ms
continuous,       classical fixed-step RK4 at h = 5 ms, or 0.5/ω_max of
``"fixed-step"``  the link's modes if smaller (the ideal ``"sign"`` law:
                  with solve_ivp the step size collapses at every
                  switching of sgn(S) and the run stalls)
continuous,       hybrid loops with a PI law only: the switching-aware
``"switching"``   RK4 of :mod:`flexctl.sim.switching` (the batch engine,
                  :func:`flexctl.simulate_batch` with one run)
discrete (dt>0)   the difference equations x⁺ = f(t, x, u) of the loop,
                  stepped as python-control's ``input_output_response``
                  does (same calls, same numbers) on
                  ``arange(0, tf + dt/2, dt)``, with a bound check at
                  every sample
================  =====================================================

The continuous choice is read from the loop's spec (``loop.spec.solver``, a
:class:`flexctl.loops.LoopSpec` set by the loop factories); a loop without one is
integrated adaptively.

Bounded work (:mod:`flexctl._guards`): at most ``MAX_SAMPLES`` output samples,
and at most ``max_steps`` (default ``MAX_STEPS`` = 50 000) integration steps;
an explicit solve_ivp method is refused up front when the loop's fastest
eigenvalue at rest needs more steps than that (a stiff loop), and stopped as
soon as its step count is on course to exceed it (a collapsing step: a
discontinuous or chattering law). Every accepted step is checked against
``max_state``: a ``SimulationError`` names the signal, the time and the value.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from .._guards import MAX_SAMPLES, MAX_STEPS, grid_points, spectral_radius
from .._lazy import control as ct
from .._validate import check_choice, check_finite_array, check_int, check_positive, check_real, show
from ..guards import check_loop_params, warn_reference
from ..loops import spec_of
from ..sampling import central_jacobian, rk4_step
from ..vocabulary import IVP_METHODS, SOLVERS

__all__ = [
    "simulate",
    "SimulationError",
    "SOLVERS",
    "OUTPUT_STEP",
    "FIXED_STEP",
    "RTOL",
    "ATOL",
    "MAX_STATE",
    "MAX_SAMPLES",
    "MAX_STEPS",
    "IVP_METHODS",
]

#: Default output sample step of continuous simulations, s.
OUTPUT_STEP = 5e-3
#: Default RK4 step of fixed-step simulations, s (lowered to the loop's
#: ``spec.max_step`` when it has one).
FIXED_STEP = 5e-3
#: Default solve_ivp tolerances.
RTOL, ATOL = 1e-6, 1e-8
#: States beyond this magnitude count as divergence.
MAX_STATE = 1e6
#: The reach of the explicit ``solve_ivp`` methods' stability region on the negative real axis
#: (|λ|h at most this for a stable step).
_EXPLICIT_REACH = {"RK45": 3.3, "RK23": 2.5, "DOP853": 6.0}
#: solve_ivp steps after which a run on course to exceed max_steps is stopped.
_PROJECT_AFTER = 2000


class SimulationError(RuntimeError):
    """The integration failed or the closed loop diverged."""


def _grid(tf, dt, step_name="dt"):
    n = grid_points(tf, dt, step_name=step_name)
    return np.linspace(0.0, tf, n + 1)


class _Abort(Exception):
    """Raised from inside solve_ivp (by the step guard) to stop a run."""

    def __init__(self, kind, t, y, steps=0):
        super().__init__(kind)
        self.kind, self.t, self.y, self.steps = kind, t, np.array(y, dtype=float), steps


def _worst(labels, x):
    """(name, value) of the entry of x with the largest magnitude (NaN counts as largest)."""
    x = np.asarray(x, dtype=float).reshape(-1)
    if x.size == 0:
        return "?", math.nan
    k = int(np.argmax(np.abs(np.nan_to_num(x, nan=np.inf))))
    name = labels[k] if labels is not None and k < len(labels) else f"state {k}"
    return name, float(x[k])


def _diverged(sysname, signal, t, value, max_state):
    what = "is not finite" if not math.isfinite(value) else f"exceeds max_state = {max_state:g}"
    return SimulationError(
        f"The simulation of {sysname!r} diverged at t = {t:.6g} s: {signal} = {value:.6g} {what}. "
        "The closed loop is unstable for these gains, or the solver is unsuited to the law.")


def _check_bounds(loop, x, t, max_state, labels=None):
    """Raise SimulationError (signal, time, value) unless every |x| <= max_state."""
    x = np.asarray(x, dtype=float)
    if x.size and not np.max(np.abs(x)) <= max_state:     # NaN fails the test too
        name, v = _worst(loop.state_labels if labels is None else labels, x)
        raise _diverged(loop.name, name, t, v, max_state)


def _fastest_rate(loop, x0, u, params):
    """Largest |eigenvalue| (1/s) of the loop's Jacobian at (x0, u), or None if it cannot be formed."""
    n = loop.nstates
    if n == 0:
        return 0.0
    try:
        loop._update_params(params)
        J = central_jacobian(lambda x: loop._rhs(0.0, x, u), x0)
    except Exception:  # noqa: BLE001 - a loop we cannot linearize is simply not pre-checked
        return None
    rho = spectral_radius(J)
    return rho if math.isfinite(rho) else None


def _probe(loop, T, U, x0, params):
    """One evaluation of the loop at the start: bad ``params`` raise here, as themselves."""
    loop._update_params(params)
    try:
        if loop.nstates:
            loop._rhs(float(T[0]), x0, U[:, 0])
        loop._out(float(T[0]), x0, U[:, 0])
    except RuntimeError as exc:      # python-control: "algebraic loop detected" on NaN signals
        raise SimulationError(f"The loop {loop.name!r} gives non-finite signals at t = {T[0]:g} s "
                              f"({exc}): check its gains.") from exc


def _failed(loop, exc):
    """A ValueError raised by a block during the integration: the run failed (signals overflowed)."""
    return SimulationError(f"The simulation of {loop.name!r} failed during the integration: {exc} "
                           "The closed loop diverged, or the solver is unsuited to the law.")


def _solve_ivp_guarded(loop, T, U, x0, params, method, rtol, atol, max_state, max_steps):
    """``control.input_output_response`` with a bound and step guard; SimulationError on failure."""
    _probe(loop, T, U, x0, params)
    t0, tf = float(T[0]), float(T[-1])
    reach = _EXPLICIT_REACH.get(method)
    if reach is not None:
        rho = _fastest_rate(loop, x0, U[:, -1], params)
        if rho is not None and rho * (tf - t0) / reach > max_steps:
            raise SimulationError(
                f"The loop {loop.name!r} is too stiff for the explicit method {method!r}: its fastest "
                f"eigenvalue at rest is |lambda| = {rho:.3g} 1/s, so {method} needs at least "
                f"{rho * (tf - t0) / reach:.3g} steps over tf = {tf:g} s, more than max_steps = "
                f"{max_steps:,}. Use method='LSODA' (or 'Radau', 'BDF'), check the gains and the link "
                "parameters, shorten tf or raise max_steps.")
    count = [0]
    span = tf - t0

    def guard(t, y):
        count[0] += 1
        if y.size and not np.max(np.abs(y)) <= max_state:
            raise _Abort("bound", t, y)
        k = count[0]
        if k > max_steps or (k >= _PROJECT_AFTER and k % 250 == 0
                             and k * span > max_steps * max(t - t0, 1e-300)):
            raise _Abort("steps", t, y, k)
        return 1.0

    try:
        resp = ct.input_output_response(
            loop, T, U, x0, params=params, solve_ivp_method=method,
            solve_ivp_kwargs={"rtol": rtol, "atol": atol, "events": [guard]})
        resp.solver_steps = count[0]          # accepted solve_ivp steps (event evaluations)
        return resp
    except _Abort as a:
        if a.kind == "bound":
            name, v = _worst(loop.state_labels, a.y)
            raise _diverged(loop.name, name, a.t, v, max_state) from None
        raise SimulationError(
            f"The simulation of {loop.name!r} took {a.steps:,} solver steps to reach t = {a.t:.6g} s of "
            f"tf = {tf:g} s and is on course to exceed max_steps = {max_steps:,}: the step size "
            "collapsed (a discontinuous or chattering law: use solver='fixed-step'; or a stiff loop: "
            "use method='LSODA'); check the gains, or raise max_steps.") from None
    except RuntimeError as exc:  # "solve_ivp failed: ..."
        raise SimulationError(
            f"The simulation of {loop.name!r} failed ({exc}): the loop may be "
            "unstable (finite-time blow-up), or its law discontinuous (then use "
            "solver='fixed-step').") from exc
    except ValueError as exc:
        raise _failed(loop, exc) from exc


def _iterate_discrete(loop, T, U, x0, params, max_state):
    """Step a discrete loop as python-control does, checking the bounds at every sample."""
    _probe(loop, T, U, x0, params)
    try:
        return _iterate(loop, T, U, x0, params, max_state)
    except ValueError as exc:
        raise _failed(loop, exc) from exc


def _iterate(loop, T, U, x0, params, max_state):
    nT = T.size
    X = np.empty((loop.nstates, nT))
    Y = np.empty((loop.noutputs, nT))
    x = np.array(x0, dtype=float)
    rhs, out = loop._rhs, loop._out
    for k in range(nT):
        t = T[k]
        u = U[:, k]
        _check_bounds(loop, x, t, max_state)
        X[:, k] = x
        try:
            Y[:, k] = out(t, x, u)
        except RuntimeError as exc:   # python-control: "algebraic loop detected" on NaN signals
            raise SimulationError(f"The simulation of {loop.name!r} diverged at t = {t:.6g} s: the "
                                  f"loop's signals are not finite ({exc}).") from exc
        if not np.all(np.isfinite(Y[:, k])):
            name, v = _worst(loop.output_labels, Y[:, k])
            raise _diverged(loop.name, name, t, v, max_state)
        if k < nT - 1:
            x = np.asarray(rhs(t, x, u), dtype=float).reshape(-1)
    return ct.TimeResponseData(
        T, Y, X, U, params=params, issiso=loop.issiso(), output_labels=loop.output_labels,
        input_labels=loop.input_labels, state_labels=loop.state_labels, sysname=loop.name,
        title="Input/output response for " + loop.name, success=True, message=None)


def check_params_arg(params):
    """``params`` of a simulation: None or a mapping with string keys (``TypeError`` otherwise)."""
    if params is None:
        return None
    if not isinstance(params, Mapping) or not all(isinstance(k, str) for k in params):
        raise TypeError(f"params must be None or a dict of parameter name (str) to value, got "
                        f"{show(params)}.")
    return dict(params)


def _check_solution(x, t, max_state, sysname, labels=None):
    x = np.asarray(x, dtype=float)
    if x.size == 0:
        return
    bad = ~np.isfinite(x) | (np.abs(np.nan_to_num(x, nan=np.inf)) > max_state)
    if bad.any():
        k = int(np.argmax(bad.any(axis=0)))
        name, v = _worst(labels, x[:, k])
        raise _diverged(sysname, name, float(t[k]), v, max_state)


def _rk4(loop, T, U, x0, step, max_state):
    """Fixed-step classical RK4 on the loop's right-hand side; outputs on T."""
    dt_out = T[1] - T[0]
    m = max(1, int(math.ceil(dt_out / step - 1e-9)))
    h = dt_out / m
    rhs, out = loop._rhs, loop._out  # python-control's own fast entry points

    def ufun(t):
        idx = min(max(int(np.searchsorted(T, t, side="left")), 1), len(T) - 1)
        a = (t - T[idx - 1]) / (T[idx] - T[idx - 1])
        return U[:, idx - 1] * (1.0 - a) + U[:, idx] * a

    def f(t, x):
        return rhs(t, x, ufun(t))

    nt = len(T)
    X = np.empty((loop.nstates, nt))
    Y = np.empty((loop.noutputs, nt))
    x = np.array(x0, dtype=float)
    for k in range(nt):
        _check_bounds(loop, x, T[k], max_state)
        X[:, k] = x
        Y[:, k] = out(T[k], x, U[:, k])
        if k == nt - 1:
            break
        t = T[k]
        for j in range(m):
            x = rk4_step(f, t + j * h, x, h)
    return X, Y, h


def _switching(loop, tf, reference, T, U, step, step_time, initial_state, params, max_state,
               max_steps):
    """``simulate(..., solver="switching")``: the loop's blocks read back, one batch run."""
    from ..vocabulary import PI_LAWS
    from .batch import simulate_batch

    spec = spec_of(loop)
    law = None if spec is None else spec.law
    if law not in PI_LAWS or spec.kind != "hybrid" or spec.pd is None or spec.pd.link is None:
        raise ValueError(f"solver='switching' simulates a hybrid_loop(link, pd=augmented_pd(...), "
                         f"smc=pi_smc(..., law=...)) with a PI law {PI_LAWS}; loop {loop.name!r} has "
                         f"law {law!r}. Use solver='adaptive' (the reference) or 'fixed-step'.")
    pd, smc = spec.pd, spec.smc
    if loop.input_labels != ["theta_ref"]:
        raise ValueError("solver='switching' needs a pd without reference derivatives (input "
                         f"theta_ref only); the loop's inputs are {loop.input_labels}.")
    link = pd.link
    if pd.nonlinear != (spec.plant == "nonlinear"):
        raise ValueError("solver='switching' needs the pd's nonlinear terms to match the plant "
                         f"(pd nonlinear={pd.nonlinear}, plant={spec.plant!r}), as hybrid_loop's default.")
    from ..controllers.hybrid import coupling_signs

    want = np.ones(link.n_modes) if spec.actuation == "modal" else coupling_signs(link)
    if not np.array_equal(np.asarray(smc.coupling_sign), want):
        raise ValueError("solver='switching' needs the smc's coupling signs derived from the link "
                         f"(got coupling_sign={list(smc.coupling_sign)}).")
    if step_time != 0.0:
        raise ValueError(f"solver='switching' applies the step at t = 0; got step_time={step_time!r}.")
    if initial_state is not None and np.any(np.asarray(initial_state, dtype=float) != 0.0):
        raise ValueError("solver='switching' starts at rest; initial_state must be None or zeros.")
    plant = dict(loop.params)
    plant.update(params or {})
    bad = [k for k in plant if not k.startswith("link_")]
    if bad:
        raise ValueError(f"solver='switching' takes the link's parameters (link_*) in params, got {bad}.")
    lp = getattr(link, "params", None)
    changed = {k: float(v) for k, v in plant.items()
               if lp is None or not hasattr(lp, k[5:]) or float(getattr(lp, k[5:])) != float(v)}
    gains = {"kp": pd.kp, "kd": pd.kd, "lam": smc.lam, "phi": smc.phi, "ki": smc.ki, "ks": smc.ks,
             "washout": smc.washout, "reset_time": smc.reset_time}
    res = simulate_batch("hybrid", {"reference": reference, **gains, **changed}, law=law, link=link,
                         plant=spec.plant, tf=tf, step=step, output_step=T[1] - T[0], outputs="all",
                         max_state=max_state, actuation=spec.actuation, solver="switching")
    n_steps = (T.size - 1) * res.info["substeps_per_output"]
    if n_steps > max_steps:
        raise ValueError(f"step = {res.info['step']:.3g} s over tf = {tf:g} s needs {n_steps:,} steps, "
                         f"more than max_steps = {max_steps:,}; lengthen step, shorten tf or raise "
                         "max_steps.")
    if res.diverged[0]:
        raise SimulationError(f"The simulation of {loop.name!r} diverged (a state beyond max_state = "
                              f"{max_state:g} or non-finite) under solver='switching'.")
    missing = [s for s in loop.output_labels if s not in res.outputs]
    if missing:
        raise ValueError(f"solver='switching' does not compute the outputs {missing} of {loop.name!r}.")
    Y = np.array([res.outputs[s][0] for s in loop.output_labels])
    resp = ct.TimeResponseData(T, Y, None, U, issiso=loop.issiso(), output_labels=loop.output_labels,
                               input_labels=loop.input_labels,
                               title="Input/output response for " + loop.name, sysname=loop.name,
                               params=params)
    info = {"solver": "switching", "method": res.info["method"], "step": res.info["step"]}
    return info, resp


def simulate(loop, tf=10.0, reference=1.0, *, dt=None, solver=None, method="RK45", rtol=RTOL,
             atol=ATOL, step=None, step_time=0.0, initial_state=None, params=None,
             input_name=None, max_state=MAX_STATE, max_steps=None) -> ct.TimeResponseData:
    """Simulate the step response of a closed loop.

    Parameters
    ----------
    loop : control.NonlinearIOSystem or control.StateSpace
        Closed loop, e.g. from :func:`flexctl.hybrid_loop`, or a
        discrete-time loop (``loop.dt > 0``).
    tf : float, optional
        Final time, s (finite, > 0; at most :data:`MAX_SAMPLES` output samples).
    reference : float, optional
        Step height, rad, with |reference| < ``max_state``, applied to the
        reference input from ``step_time`` on. Beyond one turn (|reference| > 2π) a
        :class:`flexctl.guards.UnitsWarning` asks whether degrees were meant.
    dt : float, optional
        Output sample step of a continuous loop, s (default
        :data:`OUTPUT_STEP` = 5 ms; the grid is ``linspace(0, tf, round(tf/dt)+1)``).
        For a discrete loop it must be None or ``loop.dt``.
    solver : {"adaptive", "fixed-step", "switching"}, optional
        Integration of a continuous nonlinear loop. Default: the loop's
        ``spec.solver`` (:class:`flexctl.loops.LoopSpec`), else ``"adaptive"`` (the reference).
        ``"switching"``: the switching-aware RK4 (:mod:`flexctl.sim.switching`)
        for a :func:`~flexctl.hybrid_loop` with :func:`~flexctl.augmented_pd`
        and a PI-law :func:`~flexctl.pi_smc` (zero initial state, step at
        t = 0, ``params`` limited to ``link_*``); run by
        :func:`flexctl.simulate_batch` with one run, so the response has the
        loop's outputs but no states. ``step`` defaults to the batch rule,
        min(2.5 ms, 0.25/max|λ|).
    method : {"RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA"}, optional
        ``scipy.integrate.solve_ivp`` method for ``"adaptive"``.
    rtol, atol : float, optional
        solve_ivp tolerances for ``"adaptive"`` (defaults 1e-6, 1e-8; rtol < 1).
    step : float, optional
        RK4 step for ``"fixed-step"``, s. Default: :data:`FIXED_STEP` = 5 ms,
        or the loop's ``spec.max_step`` if smaller (set by
        :func:`~flexctl.hybrid_loop` to 0.5/max|λ| of the closed loop).
        Reduced so that an integer number of steps fits each output step.
    step_time : float, optional
        Time of the step, s, in [0, tf).
    initial_state : array_like, optional
        Initial state (default zeros).
    params : dict, optional
        python-control parameters for the run (e.g. ``{"link_EI": 20.0}``);
        a key the loop does not have raises ``ValueError`` naming the
        accepted ones (python-control would ignore it).
    input_name : str, optional
        Input receiving the step. Default ``"theta_ref"`` if the loop has it,
        else its only input. Other inputs are held at zero.
    max_state : float, optional
        Divergence threshold on |x| (default 1e6), checked at every accepted
        step (solve_ivp), output sample (RK4) or sample (discrete).
    max_steps : int, optional
        Largest number of integration steps (RK4 steps of ``"fixed-step"``,
        accepted solve_ivp steps of ``"adaptive"``); default
        :data:`MAX_STEPS` (50 000). See the module notes.

    Returns
    -------
    control.TimeResponseData
        With ``response.outputs``, ``response.states``, ``response.inputs``
        named as the loop's signals, and extra attributes
        ``response.solver`` (dict: what integrated it and with which
        settings) and ``response.solver_steps`` (accepted solve_ivp steps of
        an adaptive run, else None).

    Raises
    ------
    ValueError
        For tf not finite and positive, a reference that is not finite, a
        bad ``dt``, ``solver``, ``step_time`` or ``input_name``, a grid of
        more than :data:`MAX_SAMPLES` samples or a fixed step needing more
        than ``max_steps`` steps (the message names the parameter and the
        limit).
    TypeError
        For arguments of the wrong type (a loop that is not an IO system,
        params that are not a dict, a method that is not a string, ...).
    SimulationError
        When the solver fails or the solution diverges (a non-finite state
        or one beyond ``max_state``: the message names the signal, the time
        and the value), or an adaptive run needs more than ``max_steps``.

    Notes
    -----
    The step input is built on the simulation grid, u(t) = r for
    t ≥ ``step_time`` (the sample at ``step_time`` included). Between grid
    points python-control interpolates linearly, so a later step rises over
    one output interval.

    Examples
    --------
    >>> from flexctl import TABLE1, FlexibleLink
    >>> from flexctl import hybrid_loop
    >>> from flexctl import simulate
    >>> resp = simulate(hybrid_loop(FlexibleLink(TABLE1, 1)), tf=1.0)
    >>> resp.solver["solver"]
    'adaptive'
    """
    if not isinstance(loop, ct.NonlinearIOSystem):
        raise TypeError(f"loop must be a control IO system (NonlinearIOSystem or StateSpace), "
                        f"got {type(loop).__name__}.")
    tf = check_positive("tf", tf)
    max_state = check_positive("max_state", max_state)
    reference = check_real("reference", reference)
    if not abs(reference) < max_state:
        raise ValueError(f"reference must satisfy |reference| < max_state = {max_state:g} rad (the "
                         f"hub angle follows it, and states beyond max_state count as divergence), "
                         f"got {show(reference)}.")
    warn_reference(reference)
    params = check_loop_params(loop, params)
    step_time = check_real("step_time", step_time)
    if not 0.0 <= step_time < tf:
        raise ValueError(f"step_time must be in [0, tf) = [0, {tf:g}), got {step_time!r}.")
    max_steps = MAX_STEPS if max_steps is None else check_int("max_steps", max_steps, lo=1)
    params = check_params_arg(params)
    if input_name is None:
        if "theta_ref" in loop.input_labels:
            input_name = "theta_ref"
        elif loop.ninputs == 1:
            input_name = loop.input_labels[0]
        else:
            raise ValueError(f"The loop has no input 'theta_ref' and several inputs "
                             f"{loop.input_labels}; pass input_name.")
    else:
        if not isinstance(input_name, str):
            raise TypeError(f"input_name must be a string, one of the loop's inputs "
                            f"{loop.input_labels}; got {show(input_name)}.")
        if input_name not in loop.input_labels:
            raise ValueError(f"input_name {input_name!r} is not an input of the loop; its inputs "
                             f"are {loop.input_labels}.")
    if initial_state is None:
        x0 = np.zeros(loop.nstates)
    else:
        x0 = check_finite_array("initial_state", initial_state).reshape(-1)
        if x0.size != loop.nstates:
            raise ValueError(f"initial_state must have {loop.nstates} entries (the loop's "
                             f"states), got {x0.size}.")
        if x0.size and not np.max(np.abs(x0)) < max_state:
            raise ValueError(f"initial_state must have every |entry| < max_state = {max_state:g}, "
                             f"got {float(np.max(np.abs(x0))):.3g}.")

    discrete = loop.dt not in (0, None)
    if discrete:
        if loop.dt is True:
            raise ValueError("The loop is discrete with an unspecified sampling time "
                             "(dt=True); give it a numeric dt.")
        if dt is not None:
            dt_ = check_positive("dt", dt)
            if not math.isclose(dt_, loop.dt, rel_tol=1e-9):
                raise ValueError(f"dt must be None or the loop's sampling time {loop.dt!r} for a "
                                 f"discrete loop, got {dt!r}.")
        if tf < loop.dt:
            raise ValueError(f"tf must be at least the loop's sampling time dt = {loop.dt:g} s, got "
                             f"{tf:g}.")
        grid_points(tf, float(loop.dt), step_name="dt (the loop's sampling time)")
        T = np.arange(0.0, tf + loop.dt / 2, loop.dt)
    else:
        dt = OUTPUT_STEP if dt is None else check_positive("dt", dt)
        if dt > tf:
            raise ValueError(f"dt must not exceed tf = {tf:g} s, got {dt!r}.")
        T = _grid(tf, dt)
    U = np.zeros((loop.ninputs, len(T)))
    U[loop.input_labels.index(input_name), T >= step_time - 1e-12] = reference

    if discrete:
        info = {"solver": "discrete", "dt": float(loop.dt)}
        resp = _iterate_discrete(loop, T, U, x0, params, max_state)
    elif isinstance(loop, ct.StateSpace):
        info = {"solver": "lti-exact", "method": "control.forced_response"}
        resp = ct.forced_response(loop, T, U, x0, return_states=True)
    else:
        if solver is None:
            spec = spec_of(loop)
            solver = "adaptive" if spec is None else spec.solver
        solver = check_choice("solver", solver, SOLVERS)
        if solver == "switching":
            info, resp = _switching(loop, tf, reference, T, U, step, step_time, initial_state, params,
                                    max_state, max_steps)
        elif solver == "adaptive":
            method = check_choice("method", method, IVP_METHODS)
            rtol = check_positive("rtol", rtol, hi=0.1)
            atol = check_positive("atol", atol)
            info = {"solver": "adaptive", "method": method, "rtol": rtol, "atol": atol}
            resp = _solve_ivp_guarded(loop, T, U, x0, params, method, rtol, atol, max_state, max_steps)
        else:
            given = step is not None
            if step is None:
                spec = spec_of(loop)
                step = min(FIXED_STEP, FIXED_STEP if spec is None else spec.max_step)
            step = check_positive("step", step)
            dt_out = T[1] - T[0]
            m = math.ceil(dt_out / step - 1e-9) if dt_out / step < 1e15 else math.inf
            if not (len(T) - 1) * m <= max_steps:
                what = "step" if given else "step (the loop's spec.max_step)"
                raise ValueError(f"{what} = {step:.3g} s over tf = {tf:g} s needs {(len(T) - 1) * m:.3g} "
                                 f"RK4 steps, more than max_steps = {max_steps:,}; lengthen step, "
                                 "shorten tf or raise max_steps.")
            _probe(loop, T, U, x0, params)
            try:
                X, Y, h = _rk4(loop, T, U, x0, step, max_state)
            except ValueError as exc:
                raise _failed(loop, exc) from exc
            info = {"solver": "fixed-step", "method": "RK4", "step": float(h)}
            resp = ct.TimeResponseData(
                T, Y, X, U, issiso=loop.issiso(), output_labels=loop.output_labels,
                state_labels=loop.state_labels, input_labels=loop.input_labels,
                title="Input/output response for " + loop.name, sysname=loop.name,
                params=params)
    if resp.x is not None and np.size(resp.x):
        _check_solution(np.asarray(resp.x).reshape(loop.nstates, -1), resp.time, max_state,
                        loop.name, loop.state_labels)
    y = np.asarray(resp.y).reshape(loop.noutputs, -1)
    if not np.all(np.isfinite(y)):
        raise SimulationError(f"The simulation of {loop.name!r} produced non-finite outputs.")
    resp.solver = info
    resp.solver_steps = getattr(resp, "solver_steps", None) if info["solver"] == "adaptive" else None
    return resp
