r"""LQR state feedback on the linear link model, with reference tracking via the rigid mode.

What the paper does not do: one optimal linear state feedback for both the hub and the
vibration, instead of the hybrid's two sub-controllers.

- :func:`lqr_weights` — Q from weights on named outputs (θ, w_tip, rates);
- :func:`lqr_gain` — K of ``control.lqr`` on ``link.linear()``;
- :func:`lqr_controller` — the controller as a ``StateSpace``. The closed loop is
  :func:`flexctl.lqr_loop` (:mod:`flexctl.loops`), the torque match
  :func:`flexctl.match_peak_torque` (:mod:`flexctl.studies.tuning`).

Tracking: the rigid mode makes every x_ref = θ_d e_θ (hub at θ_d, no deflection, at rest) an
equilibrium of the link with τ = 0 — the stiffness matrix has a zero hub column, and the
nonlinear terms vanish at δ = 0. So τ = −K (x − θ_d e_θ) = −K x + K_θ θ_d tracks a constant θ_d
with zero steady-state error without an integrator, on the linear and on the nonlinear model.
"""

from __future__ import annotations

import numpy as np

from .._guards import check_finite_result
from .._lazy import control as ct
from .._pickling import picklable
from .._validate import (
    check_finite_array,
    check_name,
    check_nonnegative,
    check_positive,
)
from ..plant.model import check_link
from ..vocabulary import PLANTS

__all__ = ["LQR_PLANTS", "lqr_weights", "lqr_gain", "lqr_controller"]

#: Plant variants accepted by :func:`lqr_loop`.
LQR_PLANTS = PLANTS          # the one list (flexctl.vocabulary.PLANTS)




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
    check_link(link)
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
    >>> from flexctl import lqr_gain
    >>> K = lqr_gain(FlexibleLink(TABLE1, 1), R=0.01)
    >>> round(float(K[0, 0]), 6)      # sqrt(Q_theta_theta / R)
    10.0
    """
    check_link(link)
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
        τ = u_r + u_f = −K(x − θ_d e_θ). Picklable.
    """
    check_link(link)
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
    return picklable(sys)
