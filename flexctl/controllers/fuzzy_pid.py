"""Discrete-time fuzzy PI+D controller (paper eq. 33) as a python-control IO system.

Block diagram of one fuzzy PI+D (sample period T, z^-1 = one-sample delay)::

                 +-- K_i ---------------- x -+
    ref -(+)- e -+                           F -- K_uPI --(+)-- u_PI --(+)-- clip --> u
         -|      +-- K_p (1 - z^-1)/T --- z -+        z^-1 -^            -|
          |                                                               |
    y ----+--- K_d (1 - z^-1)/T -- v --+------- x_D -+                    |
                                       +- z^-1 - z_D -F -- K_uD --(+)-- u_D
                                                           -z^-1 -^

``F`` is the fuzzy block of :mod:`flexctl.controllers.fuzzy` (closed form).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .._guards import check_finite_result
from .._lazy import control as ct
from .._ops import clip, where
from .._pickling import callback
from .._validate import check_name, check_positive, check_real, show
from ..controllers.fuzzy import check_universe, fuzzy_block

__all__ = ["fuzzy_pid", "fuzzy_pid_step", "equivalent_pid", "PIDGains", "FUZZY_PID_STATES"]

#: State names of the controller returned by :func:`fuzzy_pid`.
FUZZY_PID_STATES = ("e_prev", "u_pi", "y_prev", "v_prev", "u_d", "started")


class PIDGains(NamedTuple):
    """Continuous-time PID gains: u = kp e + ki * int(e) dt - kd * dy/dt."""

    kp: float
    ki: float
    kd: float


class FuzzyPidSpec(NamedTuple):
    """The constants of a :func:`fuzzy_pid` block (``block.spec``), as given to it (checked).

    kp, ki, kd, kupi, kud: the scalings; L, L_d: the PI and D universes; u_max: the output
    limit, N·m (None: none); dt: the sample period, s.
    """

    kp: float
    ki: float
    kd: float
    kupi: float
    kud: float
    L: float
    L_d: float
    u_max: float | None
    dt: float


def _check_gains(kp, ki, kd, kupi, kud, dt):
    gains = {name: check_real(name, value)
             for name, value in (("kp", kp), ("ki", ki), ("kd", kd), ("kupi", kupi), ("kud", kud))}
    return gains, check_positive("dt", dt)


def equivalent_pid(kp, ki, kd, kupi, kud, dt) -> PIDGains:
    r"""Small-signal PID gains of :func:`fuzzy_pid`.

    Parameters
    ----------
    kp, ki, kd, kupi, kud : float
        Fuzzy PI+D scalings, as in :func:`fuzzy_pid`.
    dt : float
        Sample period T, s.

    Returns
    -------
    PIDGains
        ``kp = kupi*kp/(4T)``, ``ki = kupi*ki/(4T)``, ``kd = kud*kd/4``: near
        the origin the controller is the discrete PI+D
        :math:`u(nT) = K_P e(nT) + K_I T \sum_{k \le n} e(kT) - K_D (y(nT) - y(nT-T))/T`.

    Notes
    -----
    Inverse (to pick the fuzzy scalings from a tuned PID with given input
    scalings kp, kd): ``kupi = 4 T K_P / kp``, ``ki = 4 T K_I / kupi``,
    ``kud = 4 K_D / kd``.

    Examples
    --------
    >>> from flexctl import equivalent_pid
    >>> equivalent_pid(kp=4000, ki=100, kd=800, kupi=0.01, kud=0.05, dt=1e-3)
    PIDGains(kp=10000.0, ki=250.0, kd=10.0)
    """
    g, dt = _check_gains(kp, ki, kd, kupi, kud, dt)
    with np.errstate(all="ignore"):
        out = PIDGains(g["kupi"] * g["kp"] / (4 * dt), g["kupi"] * g["ki"] / (4 * dt),
                       g["kud"] * g["kd"] / 4)
    check_finite_result(np.array(out), "The equivalent PID gains", "kp, ki, kd, kupi, kud or dt")
    return out


def _names(name: str, value, n: int) -> list[str]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, (list, tuple)):
        raise TypeError(f"{name} must be a string or a list/tuple of {n} strings, got {show(value)}.")
    value = list(value)
    if len(value) != n or not all(isinstance(v, str) and v for v in value):
        raise ValueError(f"{name} must be {n} non-empty string(s), got {show(value)}.")
    if any("." in v for v in value):
        raise ValueError(f"{name} must not contain '.' (python-control reserves it), got {value!r}.")
    return value


def fuzzy_pid_step(state, ref, y, kp, ki, kd, kupi, kud, L, L_d, dt, u_max=math.inf):
    r"""One sample of the fuzzy PI+D controller (eq. 33): the law of :func:`fuzzy_pid`.

    Parameters
    ----------
    state : sequence of 6 floats or ndarrays
        (e_prev, u_pi, y_prev, v_prev, u_d, started), see
        :data:`FUZZY_PID_STATES`; all zero at start.
    ref, y : float or ndarray
        Reference and measured output at nT.
    kp, ki, kd, kupi, kud, L, L_d : float or ndarray
        Scalings and universes, as in :func:`fuzzy_pid` (arrays: one value
        per element of a batch).
    dt : float
        Sample period T, s.
    u_max : float or ndarray, optional
        Torque limit, N m (``inf``: none).

    Returns
    -------
    new_state : tuple of 6
        The state at nT + T.
    u : float or ndarray
        The output at nT, N m.

    Notes
    -----
    Written once for plain floats (the python-control callbacks) and for
    arrays broadcasting over a batch (:func:`flexctl.simulate_batch`); the
    formulas are in :func:`fuzzy_pid`.
    """
    e_prev, u_pi, y_prev, v_prev, u_d, started = state
    e = ref - y
    u_pi = u_pi + kupi * fuzzy_block(ki * e, kp * (e - e_prev) / dt, L)
    first = started < 0.5           # first sample: at rest, y(-T) = y(-2T) = y(0)
    y_prev = where(first, y, y_prev)
    v_prev = where(first, 0.0, v_prev)
    u_d = where(first, 0.0, u_d)
    v = (y - y_prev) / dt
    u_d = -u_d + kud * fuzzy_block(kd * v, kd * v_prev, L_d)
    u_pi = clip(u_pi, -u_max, u_max)
    out = clip(u_pi - u_d, -u_max, u_max)
    return (e, u_pi, y, v, u_d, 1.0), out


def _fuzzy_update(consts, t, x, u, params):
    """``updfcn`` of :func:`fuzzy_pid`: the state at nT + T (:func:`fuzzy_pid_step` on floats)."""
    r, y = u.tolist()
    return np.array(fuzzy_pid_step(x.tolist(), r, y, *consts)[0])


def _fuzzy_output(consts, t, x, u, params):
    """``outfcn`` of :func:`fuzzy_pid`: the output at nT."""
    r, y = u.tolist()
    return np.array([fuzzy_pid_step(x.tolist(), r, y, *consts)[1]])


def fuzzy_pid(kp, ki, kd, kupi, kud, L, dt, *, L_d=None, u_max=None, name=None,
              inputs=("ref", "y"), outputs="u") -> ct.NonlinearIOSystem:
    r"""Discrete-time fuzzy PI+D controller (Sooraksa & Chen; paper eq. 33).

    Parameters
    ----------
    kp : float
        Scaling of the error rate into the PI block, ``z = kp*(e(nT) - e(nT-T))/T``
        (units of L per unit of e/s).
    ki : float
        Scaling of the error into the PI block, ``x = ki*e(nT)`` (units of L
        per unit of e).
    kd : float
        Scaling of the output rate into the D block (units of L per unit of y/s).
    kupi, kud : float
        Output scalings of the PI and D blocks (torque per unit of L), N m.
    L : float
        Universe half-width of the PI block (and of the D block unless
        ``L_d`` is given), in [1e-150, 1e150] (:data:`flexctl.controllers.fuzzy.L_RANGE`).
    dt : float
        Sample period T, s, > 0.
    L_d : float, optional
        Universe half-width of the D block, in [1e-150, 1e150] (default ``L``).
    u_max : float, optional
        Torque limit, N m, > 0.  The output is clipped to +-u_max and the PI
        state is clamped to the same interval (anti-windup).  ``None``: no limit.
    name : str, optional
        System name (python-control generates one if omitted).
    inputs : sequence of two str, optional
        Names of the reference and the measured output, default
        ``('ref', 'y')`` (e.g. ``('theta_ref', 'theta')``).
    outputs : str, optional
        Name of the control output, default ``'u'``.

    Returns
    -------
    control.NonlinearIOSystem
        Discrete-time (``dt``) system with inputs ``inputs``, one output and the
        states :data:`FUZZY_PID_STATES`.  Start it from the zero state.  No
        parameters: the constants are bound to module-level callbacks (the
        block pickles), so nothing can collide in an interconnect's flat
        parameter namespace.

    Notes
    -----
    With F the fuzzy block (:func:`flexctl.fuzzy_increment`), e = ref - y,
    v(nT) = (y(nT) - y(nT-T))/T, the controller computes at each sample

    .. math::

        u_{PI}(nT) &= \mathrm{clip}_{u_{max}}\bigl(u_{PI}(nT-T)
                     + K_{uPI}\,F(K_i e(nT),\; K_p (e(nT) - e(nT-T))/T)\bigr) \\
        u_D(nT) &= -u_D(nT-T) + K_{uD}\,F_{L_d}(K_d v(nT),\; K_d v(nT-T)) \\
        u(nT) &= \mathrm{clip}_{u_{max}}\bigl(u_{PI}(nT) - u_D(nT)\bigr)

    which is eq. 33, :math:`u = u_{PI}(nT-T) + K_{uPI}\Delta u_{PI}
    + u_D(nT-T) - K_{uD}\Delta u_D`.  The output uses the current sample
    e(nT), y(nT) (direct feedthrough): close the loop with a strictly proper
    (sampled) plant, e.g. :func:`flexctl.sampling.sampled`, so python-control
    sees no algebraic loop.

    *Small signal.*  With :math:`F \approx (x+z)/4`,
    :math:`u_{PI}(nT) \approx \frac{K_{uPI}}{4T}(K_p e(nT) + K_i T \sum_{k\le n} e(kT))`
    and, because the D block sees the rate at nT and at nT-T, the recursion
    :math:`u_D(nT) + u_D(nT-T) = \frac{K_{uD} K_d}{4}(v(nT) + v(nT-T))` gives
    exactly :math:`u_D(nT) = \frac{K_{uD}}{4} K_d v(nT)` -- the factor
    :math:`1 + z^{-1}` of the input cancels the pole at z = -1 of the
    :math:`-u_D(nT-T)` recursion, so no :math:`(-1)^n` mode is excited in the
    linear range.  See :func:`equivalent_pid`.  Where F is not linear the
    cancellation is inexact (a rate step from 0 to any a, and back, still
    cancels exactly since F(a, a) = 2 F(a, 0)); a change between two nonzero
    rates in the non-linear range can leave an alternating component, which
    the marginally stable pole at z = -1 of the paper's recursion never
    damps.

    *Start-up* (zero initial state).  e(-T) = 0, i.e. the error before a step,
    so the first PI rate input is :math:`K_p e(0)/T` and the incremental PI
    produces its proportional jump (limited by the block to
    :math:`K_{uPI} L`).  The D part starts at rest: at the first sample
    (state ``started`` = 0) it takes y(-T) = y(-2T) = y(0) and
    :math:`u_D(-T) = 0`, the consistent value, so a constant y gives
    :math:`u_D \equiv 0` without alternation.

    *Anti-windup.*  With ``u_max`` the accumulated :math:`u_{PI}` is clamped to
    [-u_max, u_max] before it is stored, so the integral cannot wind up beyond
    the torque the actuator can give, and the output reacts on the first
    sample after the error changes sign.

    Examples
    --------
    >>> import numpy as np, control as ct
    >>> from flexctl import fuzzy_pid
    >>> c = fuzzy_pid(kp=1.0, ki=2.0, kd=0.5, kupi=0.4, kud=0.2, L=10.0, dt=0.01,
    ...               inputs=("theta_ref", "theta"), outputs="tau_hub", name="hub_fpid")
    >>> t = np.arange(0, 0.05, 0.01)
    >>> r = ct.input_output_response(c, t, [np.ones_like(t), np.zeros_like(t)])
    >>> np.round(r.outputs[0], 4)     # proportional jump, then integral action
    array([2.4   , 2.6222, 2.8444, 3.0667, 3.2889])
    """
    g, dt = _check_gains(kp, ki, kd, kupi, kud, dt)
    L = check_universe("L", L)
    L_d = L if L_d is None else check_universe("L_d", L_d)
    check_name("name", name, allow_none=True)
    if u_max is not None:
        u_max = check_positive("u_max", u_max, allow_inf=True)
        if np.isinf(u_max):
            u_max = None
    inputs = _names("inputs", inputs, 2)
    outputs = _names("outputs", outputs, 1)

    kp_, ki_, kd_, kupi_, kud_ = g["kp"], g["ki"], g["kd"], g["kupi"], g["kud"]
    umax = math.inf if u_max is None else u_max

    consts = (kp_, ki_, kd_, kupi_, kud_, L, L_d, dt, umax)
    sys = ct.nlsys(callback(_fuzzy_update, consts), callback(_fuzzy_output, consts),
                   inputs=inputs, outputs=outputs, states=list(FUZZY_PID_STATES), dt=dt, name=name)
    # the constants of the callbacks (read by flexctl.export_c)
    sys.spec = FuzzyPidSpec(kp=kp_, ki=ki_, kd=kd_, kupi=kupi_, kud=kud_, L=L, L_d=L_d, u_max=u_max,
                            dt=dt)
    return sys
