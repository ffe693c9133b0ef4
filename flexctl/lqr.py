r"""LQR state feedback on the linear link model, with reference tracking via the rigid mode.

What the paper does not do: one optimal linear state feedback for both the
hub and the vibration, instead of the hybrid's two sub-controllers.

- :func:`lqr_weights` — Q from weights on named outputs (θ, w_tip, rates);
- :func:`lqr_gain` — K of ``control.lqr`` on ``link.linear()``;
- :func:`lqr_controller`, :func:`lqr_loop` — the controller and the closed
  loop (``control.interconnect``), with the signal names of
  :func:`flexctl.hybrid_loop`;
- :func:`match_peak_torque` — the R that gives a stated peak torque on a
  step (bisection), for comparisons on the same torque budget.

Tracking: the rigid mode makes every x_ref = θ_d e_θ (hub at θ_d, no
deflection, at rest) an equilibrium of the link with τ = 0 — the stiffness
matrix has a zero hub column, and the nonlinear terms vanish at δ = 0. So
τ = −K (x − θ_d e_θ) = −K x + K_θ θ_d tracks a constant θ_d with zero
steady-state error without an integrator, on the linear and on the
nonlinear model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control as ct
import numpy as np

from ._guards import check_finite_result, grid_points
from ._validate import (
    check_choice,
    check_finite_array,
    check_int,
    check_name,
    check_nonnegative,
    check_positive,
    show,
)

__all__ = [
    "lqr_weights",
    "lqr_gain",
    "lqr_controller",
    "lqr_loop",
    "match_peak_torque",
    "TorqueMatch",
    "LQR_PLANTS",
]

#: Plant variants accepted by :func:`lqr_loop`.
LQR_PLANTS = ("nonlinear", "linear")


def _check_link(link):
    for attr in ("n_modes", "linear", "nonlinear", "state_labels", "output_labels"):
        if not hasattr(link, attr):
            raise TypeError(f"link must be a flexctl.FlexibleLink (missing {attr!r}), got "
                            f"{type(link).__name__}.")
    return link


def lqr_weights(link, theta: float = 1.0, w_tip: float = 0.0, theta_dot: float = 0.0,
                w_tip_dot: float = 0.0, delta: float = 0.0) -> np.ndarray:
    r"""State weight Q built from weights on named outputs of the link.

    Parameters
    ----------
    link : FlexibleLink
        The link (its ``linear()`` output matrix C is used).
    theta : float, optional
        Weight on θ², 1/rad² (> 0: the rigid mode must be seen by the cost).
    w_tip : float, optional
        Weight on the tip deflection w(L)², 1/m² (≥ 0).
    theta_dot : float, optional
        Weight on θ̇², s²/rad² (≥ 0).
    w_tip_dot : float, optional
        Weight on ẇ(L)², s²/m² (≥ 0).
    delta : float, optional
        Weight on each modal coordinate δ_i² (≥ 0).

    Returns
    -------
    numpy.ndarray
        Q, symmetric positive semidefinite, 2(n+1) × 2(n+1), over the states
        :attr:`FlexibleLink.state_labels`, with
        xᵀQx = θ_w θ² + w_w w_tip² + θ̇_w θ̇² + ẇ_w ẇ_tip² + δ_w Σδ_i².

    Notes
    -----
    Bryson's rule is a good start: each weight 1/(largest acceptable value)²,
    e.g. ``theta=1`` (1 rad) and ``w_tip=1/0.01**2`` (1 cm).
    """
    _check_link(link)
    theta = check_positive("theta", theta)
    weights = {"theta": theta, "w_tip": check_nonnegative("w_tip", w_tip),
               "theta_dot": check_nonnegative("theta_dot", theta_dot),
               "w_tip_dot": check_nonnegative("w_tip_dot", w_tip_dot)}
    delta = check_nonnegative("delta", delta)
    sys = link.linear()
    C = np.asarray(sys.C, dtype=float)
    lab = list(sys.output_labels)
    Q = np.zeros((sys.nstates, sys.nstates))
    for name, q in weights.items():
        c = C[lab.index(name)]
        Q += q * np.outer(c, c)
    for i in range(link.n_modes):
        Q[1 + i, 1 + i] += delta
    return check_finite_result(0.5 * (Q + Q.T), "The state weight Q",
                               "theta, w_tip, theta_dot, w_tip_dot or delta")


def _check_q_r(link, Q, R):
    n = 2 * (link.n_modes + 1)
    if Q is None:
        Q = lqr_weights(link)
    Q = check_finite_array("Q", Q)
    if Q.shape != (n, n):
        raise ValueError(f"Q must be {n}x{n} (the link's states {link.state_labels}), got shape "
                         f"{Q.shape}.")
    if not np.allclose(Q, Q.T, rtol=1e-10, atol=1e-12 * max(1.0, float(np.abs(Q).max()))):
        raise ValueError("Q must be symmetric.")
    ev = np.linalg.eigvalsh(0.5 * (Q + Q.T))
    if ev.min() < -1e-10 * max(1.0, float(np.abs(ev).max())):
        raise ValueError(f"Q must be positive semidefinite; its smallest eigenvalue is {ev.min():.3g}.")
    if Q[0, 0] <= 0:
        raise ValueError("Q must weight the hub angle (Q[0, 0] > 0): the rigid mode is otherwise "
                         "invisible to the cost and not stabilized.")
    R = check_positive("R", R)
    return 0.5 * (Q + Q.T), R


def lqr_gain(link, Q=None, R: float = 1.0) -> np.ndarray:
    r"""LQR state-feedback gain of the linear link, τ = −K x.

    Parameters
    ----------
    link : FlexibleLink
        The design model (``link.linear()``: x = (θ, δ, θ̇, δ̇)).
    Q : array_like, optional
        State weight, 2(n+1) square, symmetric positive semidefinite with
        Q[0, 0] > 0; default ``lqr_weights(link)`` (θ² only).
    R : float, optional
        Torque weight, 1/(N·m)² (> 0).

    Returns
    -------
    numpy.ndarray
        K, shape (1, 2(n+1)): N·m/rad, N·m per modal unit, N·m·s/rad, ...

    Notes
    -----
    K = R⁻¹BᵀS with S the stabilizing solution of
    AᵀS + SA − SBR⁻¹BᵀS + Q = 0 (``control.lqr``); it minimizes
    ∫ xᵀQx + R τ² dt. Because A e_θ = 0 (the hub angle does not appear in
    the dynamics), e_θᵀ(ARE)e_θ gives (BᵀS e_θ)² = R Q_θθ, i.e. the hub-angle
    gain is K_θ = √(Q_θθ/R) whatever the rest of Q — and the torque at the
    start of a step of height r is K_θ r.

    Examples
    --------
    >>> from flexctl import TABLE1, FlexibleLink
    >>> from flexctl.lqr import lqr_gain
    >>> K = lqr_gain(FlexibleLink(TABLE1, 1), R=0.01)
    >>> round(float(K[0, 0]), 6)      # sqrt(Q_theta_theta / R)
    10.0
    """
    _check_link(link)
    Q, R = _check_q_r(link, Q, R)
    sys = link.linear()
    try:
        with np.errstate(all="ignore"):
            K, _, _ = ct.lqr(np.asarray(sys.A), np.asarray(sys.B), Q, R)
    except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
        raise ValueError(f"control.lqr found no finite solution for Q (largest entry "
                         f"{float(np.abs(Q).max()):.3g}) and R = {R:g}: the weights differ by too many "
                         f"orders of magnitude ({exc}).") from None
    K = np.asarray(K, dtype=float).reshape(1, -1)
    if not np.all(np.isfinite(K)):
        raise ValueError(f"control.lqr gave a non-finite gain for Q and R = {R:g}: the weights differ by "
                         "too many orders of magnitude.")
    return K


def lqr_controller(link, K, name: str = "lqr") -> ct.StateSpace:
    r"""Static state feedback with reference, split as the hybrid's u_r + u_f.

    Parameters
    ----------
    link : FlexibleLink
        Gives the state names.
    K : array_like
        Gain (1 × 2(n+1)) over :attr:`FlexibleLink.state_labels`.
    name : str, optional
        System name.

    Returns
    -------
    control.StateSpace
        No states (a pure D matrix). Inputs ``theta_ref`` [rad], ``theta``,
        ``delta_1..n``, ``theta_dot``, ``delta_1..n_dot`` (the link's outputs
        of the same names); outputs ``u_r`` = K_θ(θ_d − θ) − K_θ̇ θ̇ (rigid part)
        and ``u_f`` = −Σ K_δi δ_i − Σ K_δ̇i δ̇_i (flexible part), N·m;
        τ = u_r + u_f = −K(x − θ_d e_θ).
    """
    _check_link(link)
    check_name("name", name)
    n = link.n_modes
    K = check_finite_array("K", K).reshape(-1)
    if K.size != 2 * (n + 1):
        raise ValueError(f"K must have {2 * (n + 1)} entries (one per state {link.state_labels}), "
                         f"got {K.size}.")
    states = list(link.state_labels)
    inputs = ["theta_ref"] + states
    D = np.zeros((2, 1 + len(states)))
    D[0, 0] = K[0]
    rigid = [0, n + 1]
    for j, k in enumerate(K):
        D[0 if j in rigid else 1, 1 + j] = -k
    sys = ct.ss(np.zeros((0, 0)), np.zeros((0, D.shape[1])), np.zeros((2, 0)), D,
                inputs=inputs, outputs=["u_r", "u_f"], name=name)
    return sys


def lqr_loop(link, Q=None, R: float = 1.0, *, K=None, plant: str = "nonlinear",
             name: str = "lqr") -> ct.InterconnectedSystem:
    """Closed loop of the link with LQR state feedback and reference tracking.

    Parameters
    ----------
    link : FlexibleLink
        Plant and design model.
    Q, R : optional
        Weights for :func:`lqr_gain` (ignored when ``K`` is given).
    K : array_like, optional
        Use this gain instead of designing one (e.g. a gain designed on a
        model with fewer modes, padded — not for a different state order).
    plant : {"nonlinear", "linear"}, optional
        ``link.nonlinear()`` or ``link.linear()``; with ``"linear"`` the loop
        is a ``StateSpace`` (poles, Bode, exact simulation).
    name : str, optional
        Name of the loop.

    Returns
    -------
    control.InterconnectedSystem or control.StateSpace
        Input ``theta_ref`` [rad]; outputs as :func:`flexctl.hybrid_loop`:
        the link's outputs, then ``tau``, ``u_r``, ``u_f`` [N·m] and
        ``theta_error`` = θ_d − θ [rad]. Attributes ``K``, ``Q``, ``R``
        (None when K was given), ``plant``, ``flexctl_solver`` = "adaptive".

    Examples
    --------
    >>> from flexctl import TABLE1, FlexibleLink
    >>> from flexctl.lqr import lqr_loop
    >>> loop = lqr_loop(FlexibleLink(TABLE1, 1), R=0.01, plant="linear")
    >>> bool(all(loop.poles().real < 0)), loop.input_labels
    (True, ['theta_ref'])
    """
    from ._wiring import ERROR_SUM, error_junction
    from .hybrid import SOLVER_ATTR, STEP_ATTR

    _check_link(link)
    plant = check_choice("plant", plant, LQR_PLANTS)
    check_name("name", name)
    if K is None:
        Q, R = _check_q_r(link, Q, R)
        K = lqr_gain(link, Q, R)
    else:
        Q = R = None
    ctrl = lqr_controller(link, K, name="lqr_ctrl")
    link_sys = link.nonlinear(name="link") if plant == "nonlinear" else link.linear(name="link")

    #  theta_ref ----+------------------------------------------> (+) --> theta_error
    #                |                                             ^ -theta
    #                v                                             |
    #        +----------------------+ u_r                          |
    #   +--->| lqr_ctrl (static):   |------+                       |
    #   |    | u_r = K_th (r - th)  |      v    tau   +---------+  |
    #   |    |       - K_thd th_dot |    ( + ) ------>|  link   |--+--> theta, theta_dot, w_tip,
    #   |    | u_f = -K_d d - ...   |------^          | (plant) |  |    y_tip, ..., delta_i, ...,
    #   |    +----------------------+ u_f             +---------+  |    tau, u_r, u_f
    #   +----------- theta, delta_i, theta_dot, delta_i_dot -------+
    connections = [["link.tau", "lqr_ctrl.u_r", "lqr_ctrl.u_f"]]
    for s in link.state_labels:
        connections.append([f"lqr_ctrl.{s}", f"link.{s}"])
    outputs = list(link_sys.output_labels) + ["tau", "u_r", "u_f", "theta_error"]
    # every output a block output (print(loop) works): tau = u_r + u_f of the controller's
    # outputs, theta_error from a summing junction (flexctl._wiring)
    connections.append([f"{ERROR_SUM}.theta", "link.theta"])
    outlist = [f"link.{s}" for s in link_sys.output_labels] + [
        ["lqr_ctrl.u_r", "lqr_ctrl.u_f"], "lqr_ctrl.u_r", "lqr_ctrl.u_f", f"{ERROR_SUM}.theta_error"]
    err = error_junction(linear=all(isinstance(b, ct.StateSpace) for b in (link_sys, ctrl)))
    loop = ct.interconnect([link_sys, ctrl, err], connections=connections,
                           inplist=[["lqr_ctrl.theta_ref", f"{ERROR_SUM}.theta_ref"]],
                           inputs=["theta_ref"], outlist=outlist, outputs=outputs, name=name)
    # fastest open-loop mode, for simulate's step budget (as hybrid_loop sets it)
    setattr(loop, STEP_ATTR, 0.5 / float(np.max(link.frequencies())))
    loop.K = np.asarray(K, dtype=float).reshape(1, -1)
    loop.Q, loop.R, loop.plant = Q, R, plant
    setattr(loop, SOLVER_ATTR, "adaptive")
    return loop


@dataclass(frozen=True)
class TorqueMatch:
    """Result of :func:`match_peak_torque`.

    Attributes
    ----------
    R : float
        Torque weight found, 1/(N·m)².
    K : numpy.ndarray
        The LQR gain at that R.
    peak_torque : float
        max |τ| of the step response at that R, N·m.
    target : float
        The requested peak, N·m.
    iterations : int
        Bisection steps taken.
    history : tuple of (float, float)
        Every (R, peak |τ|) evaluated, in order.
    """

    R: float
    K: np.ndarray
    peak_torque: float
    target: float
    iterations: int
    history: tuple = field(repr=False)


def _peak_torque(link, Q, R, reference, tf, dt):
    loop = lqr_loop(link, Q, R, plant="linear")
    T = np.linspace(0.0, tf, max(1, int(round(tf / dt))) + 1)
    resp = ct.forced_response(loop, T, np.full(T.shape, reference))
    tau = np.asarray(resp.outputs)[loop.output_labels.index("tau")]
    return float(np.max(np.abs(tau)))


def match_peak_torque(link, peak_torque: float, Q=None, *, reference: float = 1.0,
                      tf: float = 10.0, dt: float = 5e-3, bracket=(1e-8, 1e8), rtol: float = 1e-6,
                      max_iter: int = 200) -> TorqueMatch:
    r"""The R for which the LQR loop's step needs a given peak torque (bisection on log R).

    Parameters
    ----------
    link : FlexibleLink
        Plant and design model.
    peak_torque : float
        Target max |τ| over the step response, N·m (> 0), e.g. the hybrid's.
    Q : array_like, optional
        State weight (default ``lqr_weights(link)``).
    reference : float, optional
        Step height, rad (> 0).
    tf, dt : float, optional
        Horizon and output step of the (exact, linear) step response that
        measures the peak, s.
    bracket : (float, float), optional
        R_lo < R_hi, 1/(N·m)²: the peak at R_lo must be ≥ the target and at
        R_hi ≤ the target.
    rtol : float, optional
        Stop when the bracket's R_hi/R_lo − 1 < rtol.
    max_iter : int, optional
        Bisection step limit.

    Returns
    -------
    TorqueMatch

    Raises
    ------
    ValueError
        If the bracket does not contain the target.

    Notes
    -----
    Procedure: evaluate p(R) = max_t |τ(t)| of the exact step response of the
    *linear* loop ``lqr_loop(link, Q, R, plant="linear")`` on
    [0, tf]. A larger R penalizes torque more, so p decreases with R;
    check p(R_lo) ≥ target ≥ p(R_hi), then halve the bracket in log R
    (geometric mean) keeping the target inside, until R_hi/R_lo < 1 + rtol,
    and return R_hi's side (the peak at or just below the target). The
    linear loop is used because the peak occurs at the start of the step,
    τ(0) = K_θ r, before the deflection grows — so the nonlinear loop has the
    same peak — and an exact linear response costs milliseconds. Since
    K_θ = √(Q_θθ/R) (:func:`lqr_gain`), when the peak is at t = 0 the
    answer is R = Q_θθ r²/τ_peak²; the bisection does not assume it, and the
    tests check the two agree.
    """
    _check_link(link)
    target = check_positive("peak_torque", peak_torque)
    reference = check_positive("reference", reference)
    tf = check_positive("tf", tf)
    dt = check_positive("dt", dt)
    rtol = check_positive("rtol", rtol, lo=1e-14, hi=1.0)
    max_iter = check_int("max_iter", max_iter, 1, 10_000)
    grid_points(tf, dt, step_name="dt")
    try:
        if isinstance(bracket, (str, bytes, dict)) or len(bracket) != 2:
            raise TypeError
        lo, hi = (check_positive("bracket", b) for b in bracket)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"bracket must be two positive numbers R_lo < R_hi, got {show(bracket)}.") from exc
    if not lo < hi:
        raise ValueError(f"bracket must satisfy R_lo < R_hi, got {bracket!r}.")
    Q, _ = _check_q_r(link, Q, 1.0)
    history = []

    def peak(R):
        p = _peak_torque(link, Q, R, reference, tf, dt)
        history.append((R, p))
        return p

    p_lo, p_hi = peak(lo), peak(hi)
    if not p_lo >= target >= p_hi:
        raise ValueError(f"The bracket R in [{lo:g}, {hi:g}] gives peak torques [{p_lo:.6g}, "
                         f"{p_hi:.6g}] N m for a step of reference = {reference:g} rad, which do not "
                         f"contain the target peak_torque = {target:.6g} N m; widen the bracket.")
    it = 0
    while hi / lo - 1.0 > rtol and it < max_iter:
        mid = math.sqrt(lo * hi)
        p_mid = peak(mid)
        if p_mid > target:
            lo = mid
        else:
            hi, p_hi = mid, p_mid
        it += 1
    return TorqueMatch(R=hi, K=lqr_gain(link, Q, hi), peak_torque=p_hi, target=target,
                       iterations=it, history=tuple(history))
