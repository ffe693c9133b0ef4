r"""LQG: an LQR state feedback on a Kalman estimate from two measurements (hub angle and tip or strain).

What the paper does not do, and the proof that a new controller is one module and one
registration (:mod:`flexctl.controllers.registry`): python-control's
``create_estimator_iosystem`` (the Kalman–Bucy filter) and ``create_statefbk_iosystem`` (the
state feedback u = u_d − K(x̂ − x_d)) closed around ``link.nonlinear()`` or ``link.linear()``.

- :class:`LqgSpec` — the one typed spec: regulator weights (Q, R) and noise intensities QN, RN;
- :func:`lqg_design` — K (``control.lqr``), the stationary Kalman gain L and covariance P
  (``control.lqe``) on the linear model measured by :func:`measured_model`;
- :func:`lqg_loop` — the closed loop (a :class:`flexctl.loops.LoopSpec` of ``kind="lqg"``);
- :func:`lqg_initial_state` — a loop state from the link's state, the estimate and P.

Measurements: θ (an encoder on the hub) and ``y_tip`` = Lθ + w(L) (a tip sensor) or
``root_curvature`` w''(0) (a strain gauge at the root; strain = curvature × half thickness),
rows of ``link.linear()``'s output matrix C. Tracking: x_d = θ_d e_θ and u_d = 0 — the rigid mode
makes x_d an equilibrium with τ = 0 (see :mod:`flexctl.controllers.lqr`), so a constant θ_d is
tracked with zero steady-state error without an integrator, and the estimator, fed the same τ,
has zero error there too.

The estimator of python-control integrates the covariance too (states ``P[i,j]``, the
Riccati equation dP/dt = AP + PAᵀ + G QN Gᵀ − P Cᵀ RN⁻¹ C P, L = P Cᵀ RN⁻¹). Started at the
stationary P (:func:`lqg_initial_state`, what ``lqg_loop(...).x0`` holds) P stays there and the
loop is the time-invariant LQG: its linearization has the regulator poles eig(A − BK), the
estimator poles eig(A − LC) (separation principle) and the covariance modes λ_i + λ_j of A − LC.
Started at P = 0 (``simulate``'s default zero state: the initial state known exactly) the
filter is the time-varying one and its gain grows to L within a few estimator time constants.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._lazy import control as ct
from .._validate import check_choice, check_finite_array, check_name, check_nonnegative, check_positive
from ..loops import LoopSpec, _attach, loop_outputs, undamped_step_bound
from ..plant.model import check_link
from ..vocabulary import LQG_MEASURES, PLANTS
from .lqr import lqr_controller, lqr_gain, lqr_weights

__all__ = ["LQG_MEASURES", "LqgSpec", "measured_model", "lqg_design", "lqg_loop", "lqg_initial_state"]


@dataclass(frozen=True, eq=False)
class LqgSpec:
    r"""The LQG's parameters, typed (one spec, read by :func:`lqg_loop` and the registry).

    Attributes
    ----------
    theta, w_tip, theta_dot, w_tip_dot, delta : float
        The regulator's state weight Q, as :func:`flexctl.lqr_weights` (1/rad², 1/m², s²/rad²,
        s²/m², per modal unit²; ``theta`` > 0, the others ≥ 0). Default θ² and 10 ẇ(L)²: the
        tip rate weight damps the first mode (−8.8 and −22 1/s on Table 1's link, rigid poles
        −1.7 ± 1.9j), which θ² alone leaves at its open-loop damping.
    R : float
        Torque weight, 1/(N·m)² (> 0); the hub gain is K_θ = √(theta/R) N·m/rad (default 0.01:
        10 N·m/rad, the torque at the start of a 1 rad step).
    QN : float
        Intensity of the torque disturbance (process noise entering with B), (N·m)²·s (> 0).
    RN : tuple of two floats
        Intensities of the measurement noises of θ (rad²·s) and of the second measurement
        (m²·s for ``y_tip``, m⁻²·s for ``root_curvature``), each > 0.
    measure : {"y_tip", "root_curvature"}
        The second measurement (:data:`LQG_MEASURES`).
    """

    theta: float = 1.0
    w_tip: float = 0.0
    theta_dot: float = 0.0
    w_tip_dot: float = 10.0
    delta: float = 0.0
    R: float = 0.01
    QN: float = 1.0
    RN: tuple = (1e-6, 1e-6)
    measure: str = "y_tip"

    def __post_init__(self):
        check_positive("theta", self.theta)
        for f in ("w_tip", "theta_dot", "w_tip_dot", "delta"):
            check_nonnegative(f, getattr(self, f))
        check_positive("R", self.R)
        check_positive("QN", self.QN)
        rn = check_finite_array("RN", self.RN).reshape(-1)
        if rn.size != 2 or not np.all(rn > 0):
            raise ValueError(f"RN must be two positive noise intensities (theta, {self.measure}), "
                             f"got {self.RN!r}.")
        object.__setattr__(self, "RN", tuple(float(v) for v in rn))
        check_choice("measure", self.measure, LQG_MEASURES)


def _spec(spec, overrides):
    spec = LqgSpec() if spec is None else spec
    if not isinstance(spec, LqgSpec):
        raise TypeError(f"spec must be an LqgSpec, got {type(spec).__name__}.")
    if overrides:
        from dataclasses import replace

        spec = replace(spec, **overrides)
    return spec


def measured_model(link, measure: str = "y_tip") -> ct.StateSpace:
    """``link.linear()`` restricted to the measured outputs θ and ``measure``.

    Returns
    -------
    control.StateSpace
        Input ``tau`` [N·m], states :attr:`flexctl.FlexibleLink.state_labels`, outputs
        ``theta`` [rad] and ``measure`` (rows of ``link.linear()``'s C).
    """
    check_link(link)
    measure = check_choice("measure", measure, LQG_MEASURES)
    lin = link.linear()
    rows = [list(lin.output_labels).index(s) for s in ("theta", measure)]
    return ct.ss(lin.A, lin.B, np.asarray(lin.C)[rows], np.zeros((2, 1)), inputs=["tau"],
                 outputs=["theta", measure], states=list(link.state_labels), name="measured")


def lqg_design(link, spec: LqgSpec | None = None):
    """The LQG's gains: ``(K, L, P)``.

    K (1 × 2(n+1), :func:`flexctl.lqr_gain`) minimizes ∫ xᵀQx + R τ² dt (Q of the spec's weights,
    :func:`flexctl.lqr_weights`); L (2(n+1) × 2) and the
    stationary error covariance P are ``control.lqe(A, B, C, QN, diag(RN))`` of
    :func:`measured_model` (process noise entering with B, the torque).
    """
    spec = _spec(spec, {})
    check_link(link)
    Q = lqr_weights(link, spec.theta, spec.w_tip, spec.theta_dot, spec.w_tip_dot, spec.delta)
    K = lqr_gain(link, Q, spec.R)
    meas = measured_model(link, spec.measure)
    L, P, _ = ct.lqe(np.asarray(meas.A), np.asarray(meas.B), np.asarray(meas.C),
                     np.array([[spec.QN]]), np.diag(spec.RN))
    return K, np.asarray(L, dtype=float), np.asarray(P, dtype=float)


def lqg_loop(link, spec: LqgSpec | None = None, *, plant: str = "nonlinear", name: str = "lqg",
             plant_link=None, **overrides):
    r"""Closed loop of the link with an LQG controller (Kalman estimator + LQR), reference θ_d.

    Parameters
    ----------
    link : FlexibleLink
        Plant and design model (the estimator and the gains use ``link.linear()``).
    spec : LqgSpec, optional
        Weights and noise intensities (default ``LqgSpec()``); keyword ``overrides``
        (``R=``, ``QN=``, ``measure=``, …) replace its fields.
    plant : {"nonlinear", "linear"}, optional
        ``link.nonlinear()`` or ``link.linear()`` in the loop.
    name : str, optional
        Name of the loop.
    plant_link : FlexibleLink, optional
        The link in the loop when it is not the design model ``link`` (e.g. a heavier payload:
        the controller designed on the nominal link, as ``controller_model="nominal"`` of a
        sweep); the same number of modes.

    Returns
    -------
    control.InterconnectedSystem
        Input ``theta_ref`` [rad]; outputs as :func:`flexctl.hybrid_loop` (the link's outputs,
        ``tau`` = u_r + u_f, ``u_r`` the part of −K(x̂ − x_d) on θ̂, θ̂̇, ``u_f`` the part on the
        modal estimates, N·m, ``theta_error`` = θ_d − θ, rad), then the estimates
        ``<state>_hat``. States: the link's, the estimates, the covariance ``P[i,j]``.
        Attributes ``K``, ``L``, ``P`` (stationary covariance), ``x0`` (the zero state with the
        stationary P: ``simulate(loop, initial_state=loop.x0)`` runs the time-invariant LQG),
        ``lqg`` (the :class:`LqgSpec`), ``spec`` (``LoopSpec(kind="lqg")``).

    Examples
    --------
    >>> from flexctl import TABLE1, FlexibleLink
    >>> from flexctl.controllers.lqg import lqg_loop
    >>> loop = lqg_loop(FlexibleLink(TABLE1, 1), plant="linear")
    >>> loop.input_labels, loop.output_labels[-4:]
    (['theta_ref'], ['theta_hat', 'delta_1_hat', 'theta_dot_hat', 'delta_1_dot_hat'])
    """
    from .._wiring import ERROR_SUM, error_junction

    check_link(link)
    plant = check_choice("plant", plant, PLANTS)
    check_name("name", name)
    spec = _spec(spec, overrides)
    plant_link = link if plant_link is None else check_link(plant_link, "plant_link")
    if plant_link.n_modes != link.n_modes:
        raise ValueError(f"plant_link must have the design link's {link.n_modes} mode(s), got "
                         f"{plant_link.n_modes}.")
    K, L, P = lqg_design(link, spec)
    meas = measured_model(link, spec.measure)
    states = list(link.state_labels)
    hats = [f"{s}_hat" for s in states]
    est = ct.create_estimator_iosystem(meas, np.array([[spec.QN]]), np.diag(spec.RN), P0=P,
                                       estimate_labels=hats, measurement_labels=["theta", spec.measure],
                                       name="estimator")     # (0.10.2 names them y[i] otherwise)
    xd = [f"xd_{s}" for s in states]
    ctrl, _ = ct.create_statefbk_iosystem(meas, K, estimator=est, xd_labels=xd, ud_labels=["ud"],
                                          name="lqg_ctrl")
    split = lqr_controller(link, K, name="split")       # u_r, u_f of −K(x̂ − θ_d e_θ), for the outputs
    link_sys = (plant_link.nonlinear(name="link") if plant == "nonlinear"
                else plant_link.linear(name="link"))
    err = error_junction(linear=False)

    #  theta_ref --+--> xd_theta +-----------+ tau  +---------+ theta, ..., y_tip, ...
    #              |   (xd_* = 0,| lqg_ctrl  |----->|  link   |--+----------------------> outputs
    #              |    ud = 0)  | ud-K(x^-xd)|  |   | (plant) |  | theta, y_tip (measured)
    #              |             +-----------+  |   +---------+  v
    #              |                  ^ x^      +-------> +-----------+
    #              |                  +-------------------| estimator |--> *_hat
    #              +--> split (u_r, u_f of the same law)  +-----------+
    #              +--> (+) theta_error <-- -theta
    connections = [["link.tau", "lqg_ctrl.tau"], ["estimator.tau", "lqg_ctrl.tau"],
                   ["estimator.theta", "link.theta"],
                   [f"estimator.{spec.measure}", f"link.{spec.measure}"],
                   [f"{ERROR_SUM}.theta", "link.theta"]]
    for s, h in zip(states, hats, strict=True):
        connections += [[f"lqg_ctrl.{h}", f"estimator.{h}"], [f"split.{s}", f"estimator.{h}"]]
    outputs = loop_outputs(link, "lqg") + hats
    outlist = ([f"link.{s}" for s in link_sys.output_labels]
               + ["lqg_ctrl.tau", "split.u_r", "split.u_f", f"{ERROR_SUM}.theta_error"]
               + [f"estimator.{h}" for h in hats])
    loop = ct.interconnect(
        [link_sys, est, ctrl, split, err], connections=connections,
        inplist=[["lqg_ctrl.xd_theta", "split.theta_ref", f"{ERROR_SUM}.theta_ref"]],
        inputs=["theta_ref"], outlist=outlist, outputs=outputs, name=name,
        ignore_inputs=[s for s in xd if s != "xd_theta"] + ["ud"])
    loop.K, loop.L, loop.P, loop.lqg = K, L, P, spec
    loop.x0 = lqg_initial_state(loop)
    return _attach(loop, LoopSpec(kind="lqg", link=link, plant=plant,
                                  max_step=undamped_step_bound(link), blocks=(est, ctrl)))


def lqg_initial_state(loop, x=None, xhat=None, P=None) -> np.ndarray:
    """A state of an :func:`lqg_loop`: the link's ``x``, the estimate ``xhat`` and covariance ``P``.

    Defaults: at rest (zeros), the estimate equal to ``x``, P the stationary ``loop.P``.
    Units those of :attr:`flexctl.FlexibleLink.state_labels` (rad, modal units, their rates).
    """
    nx = loop.P.shape[0]
    x = np.zeros(nx) if x is None else check_finite_array("x", x).reshape(-1)
    xhat = x if xhat is None else check_finite_array("xhat", xhat).reshape(-1)
    P = loop.P if P is None else check_finite_array("P", P)
    if x.size != nx or xhat.size != nx or P.shape != (nx, nx):
        raise ValueError(f"x and xhat must have {nx} entries and P be {nx}x{nx}.")
    return np.concatenate([x, xhat, np.asarray(P, dtype=float).reshape(-1)])
