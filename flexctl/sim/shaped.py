"""A closed loop's response to a shaped step: :func:`shaped_response` (the shapers are
:mod:`flexctl.controllers.shaping`)."""

from __future__ import annotations

import control as ct
import numpy as np

from .._validate import (
    check_positive,
    check_real,
    show,
)
from ..controllers.shaping import Shaper, shaped_step

__all__ = ["shaped_response"]


def shaped_response(loop, shaper: Shaper, tf: float = 10.0, reference: float = 1.0, *, dt=None,
                    params=None, input_name=None) -> ct.TimeResponseData:
    """Response of a closed loop to a shaped step — :func:`flexctl.simulate` with a shaper.

    Parameters
    ----------
    loop : control.StateSpace or control.NonlinearIOSystem
        A loop with input ``theta_ref`` (e.g. ``hybrid_loop``, ``lqr_loop``,
        ``fuzzy_loop``), continuous or discrete.
    shaper : Shaper
        Shaper applied to the step.
    tf : float, optional
        Final time, s.
    reference : float, optional
        Step height, rad.
    dt : float, optional
        Output step of a continuous loop, s (default
        ``flexctl.sim.simulation.OUTPUT_STEP``, 5 ms); a discrete loop uses its own
        period.
    params : dict, optional
        python-control parameters of the run (e.g. ``{"link_payload_mass": 0.2}``).
    input_name : str, optional
        Input receiving the shaped step (default ``theta_ref``); other inputs
        are held at zero.

    Returns
    -------
    control.TimeResponseData
        With the loop's named outputs and the attribute ``solver`` (dict).

    Raises
    ------
    ValueError
        For a loop that needs fixed-step integration (the ideal ``"sign"``
        sliding-mode law): use :func:`flexctl.simulate` for that one.

    Notes
    -----
    The same integration as :func:`flexctl.simulate` with its default
    settings: exact (``control.forced_response``) for a ``StateSpace``;
    ``solve_ivp`` RK45 with the tolerances ``flexctl.sim.simulation.RTOL``,
    ``ATOL`` for a continuous nonlinear loop; python-control's
    difference-equation iteration for a discrete loop (with ``hold="zoh"``).
    """
    from .._guards import MAX_STEPS
    from ..loops import spec_of
    from ..sim.simulation import (
        ATOL,
        MAX_STATE,
        OUTPUT_STEP,
        RTOL,
        SimulationError,
        _grid,
        _iterate_discrete,
        _solve_ivp_guarded,
        check_params_arg,
    )

    if not isinstance(loop, ct.NonlinearIOSystem):
        raise TypeError(f"loop must be a control IO system, got {type(loop).__name__}.")
    if not isinstance(shaper, Shaper):
        raise TypeError(f"shaper must be a Shaper, got {type(shaper).__name__}.")
    tf = check_positive("tf", tf)
    reference = check_real("reference", reference)
    if not abs(reference) < MAX_STATE:
        raise ValueError(f"reference must satisfy |reference| < {MAX_STATE:g} rad (states beyond "
                         f"count as divergence), got {show(reference)}.")
    params = check_params_arg(params)
    if input_name is not None and not isinstance(input_name, str):
        raise TypeError(f"input_name must be a string, one of the loop's inputs {loop.input_labels}; "
                        f"got {show(input_name)}.")
    if input_name is None:
        input_name = "theta_ref" if "theta_ref" in loop.input_labels else None
        if input_name is None:
            raise ValueError(f"The loop has no input 'theta_ref'; pass input_name (inputs: "
                             f"{loop.input_labels}).")
    elif input_name not in loop.input_labels:
        raise ValueError(f"input_name {input_name!r} is not an input of the loop; its inputs are "
                         f"{loop.input_labels}.")
    discrete = loop.dt not in (0, None)
    if discrete:
        if loop.dt is True:
            raise ValueError("The loop is discrete with an unspecified period (dt=True).")
        if tf < loop.dt:
            raise ValueError(f"tf must be at least the loop's sampling time dt = {loop.dt:g} s, got "
                             f"{tf:g}.")
        _grid(tf, float(loop.dt), "dt (the loop's sampling time)")
        T = np.arange(0.0, tf + loop.dt / 2, loop.dt)
        hold = "zoh"
    else:
        step = OUTPUT_STEP if dt is None else check_positive("dt", dt)
        if step > tf:
            raise ValueError(f"dt must not exceed tf = {tf:g} s, got {dt!r}.")
        T = _grid(tf, step)
        hold = "linear"
        spec = spec_of(loop)
        if spec is not None and spec.solver == "fixed-step" and not isinstance(loop, ct.StateSpace):
            raise ValueError("This loop needs fixed-step integration (the 'sign' law); "
                             "shaped_response integrates adaptively only: use flexctl.simulate.")
    U = np.zeros((loop.ninputs, T.size))
    U[loop.input_labels.index(input_name)] = shaped_step(shaper, T, reference, hold=hold)
    x0 = np.zeros(loop.nstates)
    if discrete:
        resp = _iterate_discrete(loop, T, U, x0, params, MAX_STATE)
        info = {"solver": "discrete", "dt": float(loop.dt)}
    elif isinstance(loop, ct.StateSpace):
        resp = ct.forced_response(loop, T, U, x0, return_states=True)
        info = {"solver": "lti-exact", "method": "control.forced_response"}
    else:
        resp = _solve_ivp_guarded(loop, T, U, x0, params, "RK45", RTOL, ATOL, MAX_STATE, MAX_STEPS)
        info = {"solver": "adaptive", "method": "RK45", "rtol": RTOL, "atol": ATOL}
    if not np.all(np.isfinite(np.asarray(resp.y))):
        raise SimulationError(f"The simulation of {loop.name!r} produced non-finite outputs.")
    resp.solver = info
    return resp
