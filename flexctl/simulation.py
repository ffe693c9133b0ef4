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
discrete (dt>0)   python-control's difference-equation iteration on
                  ``arange(0, tf + dt/2, dt)``
================  =====================================================

The continuous choice is read from the loop's ``flexctl_solver`` attribute
(:data:`flexctl.hybrid.SOLVER_ATTR`, set by :func:`flexctl.hybrid.hybrid_loop`);
a loop without it is integrated adaptively.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np

from ._validate import check_choice, check_finite_array, check_positive, check_real
from .guards import StepBudget, check_loop_params, default_max_steps, warn_reference
from .hybrid import SOLVER_ATTR, STEP_ATTR
from .sampling import rk4_step

__all__ = [
    "simulate",
    "SimulationError",
    "SOLVERS",
    "OUTPUT_STEP",
    "FIXED_STEP",
    "RTOL",
    "ATOL",
    "MAX_STATE",
]

#: Integration choices for continuous loops.
SOLVERS = ("adaptive", "fixed-step")
#: Default output sample step of continuous simulations, s.
OUTPUT_STEP = 5e-3
#: Default RK4 step of fixed-step simulations, s (lowered to the loop's
#: ``flexctl_max_step`` when it has one).
FIXED_STEP = 5e-3
#: Default solve_ivp tolerances.
RTOL, ATOL = 1e-6, 1e-8
#: States beyond this magnitude count as divergence.
MAX_STATE = 1e6


class SimulationError(RuntimeError):
    """The integration failed or the closed loop diverged."""


def _grid(tf, dt):
    n = max(1, int(round(tf / dt)))
    return np.linspace(0.0, tf, n + 1)


def _check_solution(x, t, max_state, sysname):
    x = np.asarray(x, dtype=float)
    if x.size == 0:
        return
    bad = ~np.isfinite(x) | (np.abs(np.nan_to_num(x, nan=np.inf)) > max_state)
    if bad.any():
        k = int(np.argmax(bad.any(axis=0)))
        raise SimulationError(
            f"The simulation of {sysname!r} diverged: a state is non-finite or exceeds "
            f"{max_state:g} in magnitude at t = {t[k]:.6g} s. The closed loop is unstable "
            "for these gains, or the solver is unsuited to the law.")


def _check_budget(budget, sysname, tf):
    """Raise SimulationError when the StepBudget event stopped the run."""
    if budget.reason == "state":
        raise SimulationError(
            f"The simulation of {sysname!r} diverged: a state exceeded {budget.max_state:g} in "
            f"magnitude at t = {budget.t_hit:.6g} s (of {tf:g} s). The closed loop is unstable "
            "for these gains or this reference.")
    if budget.reason == "steps":
        raise SimulationError(
            f"The simulation of {sysname!r} stopped at t = {budget.t_hit:.6g} s of {tf:g} s: the "
            f"adaptive solver took {budget.max_steps} steps (max_steps) and its step size "
            "collapsed. The law chatters or is too stiff at these gains: use "
            "solver='fixed-step', smaller gains, or raise max_steps.")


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
        X[:, k] = x
        Y[:, k] = out(T[k], x, U[:, k])
        if not (np.all(np.isfinite(x)) and np.all(np.abs(x) <= max_state)):
            _check_solution(X[:, :k + 1], T[:k + 1], max_state, loop.name)
        if k == nt - 1:
            break
        t = T[k]
        for j in range(m):
            x = rk4_step(f, t + j * h, x, h)
    return X, Y, h


def simulate(loop, tf=10.0, reference=1.0, *, dt=None, solver=None, method="RK45", rtol=RTOL,
             atol=ATOL, step=None, step_time=0.0, initial_state=None, params=None,
             input_name=None, max_state=MAX_STATE, max_steps=None) -> ct.TimeResponseData:
    """Simulate the step response of a closed loop.

    Parameters
    ----------
    loop : control.NonlinearIOSystem or control.StateSpace
        Closed loop, e.g. from :func:`flexctl.hybrid.hybrid_loop`, or a
        discrete-time loop (``loop.dt > 0``).
    tf : float, optional
        Final time, s (finite, > 0).
    reference : float, optional
        Step height, rad (finite), applied to the reference input from
        ``step_time`` on. Beyond one turn (|reference| > 2π) a
        :class:`flexctl.guards.UnitsWarning` asks whether degrees were meant.
    dt : float, optional
        Output sample step of a continuous loop, s (default
        :data:`OUTPUT_STEP` = 5 ms; the grid is ``linspace(0, tf, round(tf/dt)+1)``).
        For a discrete loop it must be None or ``loop.dt``.
    solver : {"adaptive", "fixed-step"}, optional
        Integration of a continuous nonlinear loop. Default: the loop's
        ``flexctl_solver`` attribute, else ``"adaptive"``.
    method : str, optional
        ``scipy.integrate.solve_ivp`` method for ``"adaptive"``.
    rtol, atol : float, optional
        solve_ivp tolerances for ``"adaptive"`` (defaults 1e-6, 1e-8).
    step : float, optional
        RK4 step for ``"fixed-step"``, s. Default: :data:`FIXED_STEP` = 5 ms,
        or the loop's ``flexctl_max_step`` if smaller (set by
        :func:`~flexctl.hybrid.hybrid_loop` to 0.5/ω_max of the link's
        modes). Reduced so that an integer number of steps fits each
        output step.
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
        Divergence threshold on |x| (default 1e6); an adaptive run stops
        at the step where it is passed.
    max_steps : int, optional
        Most accepted solve_ivp steps of an adaptive run (default
        :func:`flexctl.guards.default_max_steps`: ⌈t_f (200 + 20 ω_max)⌉
        + 5000, ~20x what a well-posed loop needs); a run whose step size
        collapses stops there with a ``SimulationError``.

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
        bad ``dt``, ``solver``, ``step_time`` or ``input_name``.
    SimulationError
        When the solver fails, the solution diverges (a non-finite state
        or one beyond ``max_state``) or an adaptive run exhausts
        ``max_steps``.

    Notes
    -----
    The step input is built on the simulation grid, u(t) = r for
    t ≥ ``step_time`` (the sample at ``step_time`` included). Between grid
    points python-control interpolates linearly, so a later step rises over
    one output interval.

    Examples
    --------
    >>> from flexctl import TABLE1, FlexibleLink
    >>> from flexctl.hybrid import hybrid_loop
    >>> from flexctl.simulation import simulate
    >>> resp = simulate(hybrid_loop(FlexibleLink(TABLE1, 1)), tf=1.0)
    >>> resp.solver["solver"]
    'adaptive'
    """
    if not isinstance(loop, ct.NonlinearIOSystem):
        raise TypeError(f"loop must be a control IO system (NonlinearIOSystem or StateSpace), "
                        f"got {type(loop).__name__}.")
    tf = check_positive("tf", tf)
    reference = check_real("reference", reference)
    warn_reference(reference)
    params = check_loop_params(loop, params)
    step_time = check_real("step_time", step_time)
    if not 0.0 <= step_time < tf:
        raise ValueError(f"step_time must be in [0, tf) = [0, {tf:g}), got {step_time!r}.")
    max_state = check_positive("max_state", max_state)
    if input_name is None:
        if "theta_ref" in loop.input_labels:
            input_name = "theta_ref"
        elif loop.ninputs == 1:
            input_name = loop.input_labels[0]
        else:
            raise ValueError(f"The loop has no input 'theta_ref' and several inputs "
                             f"{loop.input_labels}; pass input_name.")
    elif input_name not in loop.input_labels:
        raise ValueError(f"input_name {input_name!r} is not an input of the loop; its inputs "
                         f"are {loop.input_labels}.")
    if initial_state is None:
        x0 = np.zeros(loop.nstates)
    else:
        x0 = check_finite_array("initial_state", initial_state).reshape(-1)
        if x0.size != loop.nstates:
            raise ValueError(f"initial_state must have {loop.nstates} entries (the loop's "
                             f"states), got {x0.size}.")

    discrete = loop.dt not in (0, None)
    if discrete:
        if loop.dt is True:
            raise ValueError("The loop is discrete with an unspecified sampling time "
                             "(dt=True); give it a numeric dt.")
        if dt is not None and not math.isclose(dt, loop.dt, rel_tol=1e-9):
            raise ValueError(f"dt must be None or the loop's sampling time {loop.dt!r} for a "
                             f"discrete loop, got {dt!r}.")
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
        resp = ct.input_output_response(loop, T, U, x0, params=params)
    elif isinstance(loop, ct.StateSpace):
        info = {"solver": "lti-exact", "method": "control.forced_response"}
        resp = ct.forced_response(loop, T, U, x0, return_states=True)
    else:
        if solver is None:
            solver = getattr(loop, SOLVER_ATTR, "adaptive")
        solver = check_choice("solver", solver, SOLVERS)
        if solver == "adaptive":
            rtol = check_positive("rtol", rtol)
            atol = check_positive("atol", atol)
            info = {"solver": "adaptive", "method": method, "rtol": rtol, "atol": atol}
            budget = StepBudget(default_max_steps(loop, tf) if max_steps is None
                                else check_positive("max_steps", max_steps), max_state)
            try:
                resp = ct.input_output_response(
                    loop, T, U, x0, params=params, solve_ivp_method=method,
                    solve_ivp_kwargs={"rtol": rtol, "atol": atol, "events": [budget]})
            except RuntimeError as exc:  # "solve_ivp failed: ..."
                raise SimulationError(
                    f"The simulation of {loop.name!r} failed ({exc}): the loop may be "
                    "unstable (finite-time blow-up), or its law discontinuous (then use "
                    "solver='fixed-step').") from exc
            _check_budget(budget, loop.name, tf)
        else:
            if step is None:
                step = min(FIXED_STEP, getattr(loop, STEP_ATTR, FIXED_STEP))
            step = check_positive("step", step)
            loop._update_params(params)
            X, Y, h = _rk4(loop, T, U, x0, step, max_state)
            info = {"solver": "fixed-step", "method": "RK4", "step": float(h)}
            resp = ct.TimeResponseData(
                T, Y, X, U, issiso=loop.issiso(), output_labels=loop.output_labels,
                state_labels=loop.state_labels, input_labels=loop.input_labels,
                title="Input/output response for " + loop.name, sysname=loop.name,
                params=params)
    if resp.x is not None and np.size(resp.x):
        _check_solution(np.asarray(resp.x).reshape(loop.nstates, -1), resp.time, max_state,
                        loop.name)
    y = np.asarray(resp.y).reshape(loop.noutputs, -1)
    if not np.all(np.isfinite(y)):
        raise SimulationError(f"The simulation of {loop.name!r} produced non-finite outputs.")
    resp.solver = info
    resp.solver_steps = budget.steps if info["solver"] == "adaptive" else None
    return resp
