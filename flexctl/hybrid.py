"""Hybrid controller: augmented (inverse-dynamics) PD + PI sliding mode.

The paper's hybrid controller (section 3) splits the hub torque into a slow
rigid part and a fast flexible part, τ = u_r + u_f:

- :func:`augmented_pd` — u_r from the rigid inverse dynamics, eq. 22–23;
- :func:`pi_smc` — u_f from a PI sliding mode on the modal coordinates,
  eq. 25–32 (laws :data:`SMC_LAWS`: the paper's literal ``"paper"``, its
  ``"paper-saturated"`` reading, ``"no-integral"``, flexctl's own
  ``"zero-offset"`` modification, and the ideal ``"sign"`` law);
- :func:`hybrid_loop` — the closed loop with the link, wired with
  ``control.interconnect``, with u_f applied by the hub motor
  (``actuation="hub"``, τ = u_r + u_f, physical) or as a generalized force on
  the modal equation (``actuation="modal"``, the paper's simulation, not
  physically realizable);
- :func:`predicted_offset` — the literal law's final hub error in closed form.

Controller constants live in closures, not in python-control ``params``
(the params namespace is flat across an interconnect; the link owns the
``link_*`` keys). Changing ``link_*`` params at simulation time therefore
changes the plant but not the model the controllers were built from — a
deliberate model-mismatch knob.

Solver metadata: each system made here carries the attribute
:data:`SOLVER_ATTR` (``"flexctl_solver"``), ``"adaptive"`` for the smooth
laws and ``"fixed-step"`` for the discontinuous ``"sign"`` law;
:func:`hybrid_loop` copies the most demanding one onto the loop and
:func:`flexctl.simulation.simulate` reads it.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import control as ct
import numpy as np

from ._guards import spectral_radius
from ._ops import clip, sign, where
from ._sentinel import DEFAULT
from ._validate import (
    check_bool,
    check_choice,
    check_name,
    check_positive,
    check_real,
    check_response,
    show,
)
from ._wiring import ERROR_SUM, error_junction
from .model import modal_force_labels
from .vocabulary import ACTUATIONS, LAW_DESCRIPTIONS, LAW_LEAKS, LAW_STATES, PLANTS, SMC_LAWS

__all__ = [
    "augmented_pd",
    "pi_smc",
    "augmented_pd_torque",
    "smc_surface",
    "pi_smc_torque",
    "pi_smc_rate",
    "hybrid_loop",
    "coupling_signs",
    "predicted_offset",
    "OffsetPrediction",
    "SMC_LAWS",
    "LAW_DESCRIPTIONS",
    "ACTUATIONS",
    "PLANTS",
    "SOLVER_ATTR",
    "STEP_ATTR",
    "DEFAULT_WASHOUT",
    "DEFAULT_RESET_TIME",
]

#: Attribute naming the integration a system needs: "adaptive" or "fixed-step".
SOLVER_ATTR = "flexctl_solver"
#: Attribute of a loop bounding the fixed integration step, s (ω_max·h ≤ 0.5).
STEP_ATTR = "flexctl_max_step"
#: Washout (leak) time constant of the ``"zero-offset"`` integral, s.
DEFAULT_WASHOUT = 0.02
#: Time constant of the integral reset outside the boundary layer, s.
DEFAULT_RESET_TIME = 1e-3

_DEFAULT = DEFAULT  # sentinel: "build the paper's default block" (repr: DEFAULT)


def _check_link(link):
    # Duck-typed so that subclasses and paper_link() pass; the names used here
    # are the whole interface the controllers need.
    for attr in ("n_modes", "mass_matrix", "rigid_inertia", "hub_coriolis"):
        if not hasattr(link, attr):
            raise TypeError(
                f"link must be a flexctl.FlexibleLink (missing {attr!r}), got {type(link).__name__}.")
    return link


def _mode_labels(n):
    d = [f"delta_{i + 1}" for i in range(n)]
    return d, [f"{s}_dot" for s in d]


# --------------------------------------------------------------------------
# The laws: one pure function each, on floats or on (B,) arrays
# --------------------------------------------------------------------------
def augmented_pd_torque(theta_ref, theta, theta_dot, kp, kd, inertia, coriolis=None,
                        theta_ref_dot=None, theta_ref_ddot=None):
    """Augmented PD torque u_r of eq. 22–23 (the law of :func:`augmented_pd`).

    Parameters
    ----------
    theta_ref, theta, theta_dot : float or ndarray
        θ_d [rad], θ [rad], θ̇ [rad/s] (arrays broadcast: one value per loop
        of a batch).
    kp, kd : float or ndarray
        K_P [1/s²], K_D [1/s].
    inertia : float or ndarray
        M_r(q) [kg·m²]: M_θθ(δ) (:func:`flexctl.model.rigid_inertia`) or the
        constant M_θθ(0) of the linear model.
    coriolis : float or ndarray, optional
        K_r(q, q̇) [N·m] (:func:`flexctl.model.hub_coriolis`; None: none, the
        linear model).
    theta_ref_dot, theta_ref_ddot : float or ndarray, optional
        θ̇_d [rad/s], θ̈_d [rad/s²] (None, both: a step, θ̇_d = θ̈_d = 0).

    Returns
    -------
    float or ndarray
        u_r = M_r (θ̈_d + K_D(θ̇_d − θ̇) + K_P(θ_d − θ)) + K_r, N·m.
    """
    if theta_ref_dot is None and theta_ref_ddot is None:
        v = kd * -theta_dot + kp * (theta_ref - theta)
    else:
        rd = 0.0 if theta_ref_dot is None else theta_ref_dot
        rdd = 0.0 if theta_ref_ddot is None else theta_ref_ddot
        v = rdd + kd * (rd - theta_dot) + kp * (theta_ref - theta)
    return inertia * v if coriolis is None else inertia * v + coriolis


def smc_surface(delta, delta_dot, lam, phi):
    """Normalized sliding surface σ = (λδ + δ̇)/Φ of one mode (eq. 25, 29); floats or arrays."""
    return (lam * delta + delta_dot) / phi


def pi_smc_torque(sigma, integral, ki, ks, coupling_sign, law, saturate=None):
    """One mode's term of u_f = −K_s Σ_i s_i ρ_i (the output law of :func:`pi_smc`).

    Parameters
    ----------
    sigma : float or ndarray
        σ_i = S_i/Φ (:func:`smc_surface`).
    integral : float or ndarray
        The integral state I_i [s] (ignored by ``"sign"`` and ``"no-integral"``).
    ki : float or ndarray
        K_I [1/s].
    ks : float or ndarray
        K_s [N·m].
    coupling_sign : float or ndarray
        s_i = ±1 (:func:`coupling_signs`; +1 for a modal force).
    law : str
        One of :data:`SMC_LAWS`. ``"sign"``: ρ = sgn σ; ``"no-integral"``:
        ρ = sat σ; otherwise ρ = σ + K_I I inside the layer (|σ| ≤ 1) and
        sgn σ outside, clipped to [−1, 1] for ``"paper-saturated"``.
    saturate : bool or ndarray of bool, optional
        Clip ρ to [−1, 1] (per element of a batch); default: ``law ==
        "paper-saturated"``.

    Returns
    -------
    float or ndarray
        −K_s s_i ρ_i, N·m.
    """
    if law == "sign":
        rho = sign(sigma)
    else:
        if law == "no-integral":
            ki = 0.0
        rho = where(abs(sigma) > 1.0, sign(sigma), sigma + ki * integral)
        sat = (law == "paper-saturated") if saturate is None else saturate
        if sat is True:
            rho = clip(rho, -1.0, 1.0)
        elif sat is not False:
            rho = where(sat, clip(rho, -1.0, 1.0), rho)
    return (-ks * coupling_sign) * rho


def pi_smc_rate(sigma, integral, leak, reset_time):
    """İ_i of the PI sliding mode's integral (the state law of :func:`pi_smc`).

    Parameters
    ----------
    sigma, integral : float or ndarray
        σ_i and I_i [s].
    leak : float or ndarray
        1/T_w [1/s] (``"zero-offset"``; 0 for ``"paper"``).
    reset_time : float or ndarray
        ε [s], the time constant of the reset outside the layer.

    Returns
    -------
    float or ndarray
        σ − I/T_w for |σ| < 1, −I/ε otherwise [1].
    """
    return where(abs(sigma) < 1.0, sigma - leak * integral, -integral / reset_time)



# --------------------------------------------------------------------------
# Augmented PD (eq. 22-23)
# --------------------------------------------------------------------------
def augmented_pd(link, kp=5.0, kd=5.0, *, omega=None, zeta=None, nonlinear=True,
                 reference_derivatives=False, name="pd") -> ct.NonlinearIOSystem:
    """Augmented (inverse-dynamics) PD controller of the rigid motion, eq. 22–23.

    Parameters
    ----------
    link : FlexibleLink
        Link whose rigid inertia M_r(δ) = ``link.rigid_inertia(delta)``
        (kg·m²) and hub Coriolis torque ``link.hub_coriolis`` the law uses.
    kp : float, optional
        Proportional gain K_P, 1/s² (> 0). Paper: 5.
    kd : float, optional
        Derivative gain K_D, 1/s (> 0). Paper: 5.
    omega, zeta : float, optional
        Natural frequency ω (rad/s) and damping ratio ζ of the rigid error
        dynamics (eq. 21); when given (both together, with kp, kd left at
        their defaults) they set K_P = ω², K_D = 2ζω.
    nonlinear : bool, optional
        True (default): M_r(δ) = M_θθ(0) + δᵀGδ and the Coriolis term
        2θ̇δᵀGδ̇ are included (for the nonlinear plant); the inputs then also
        carry δ_i, δ̇_i. False: the constant M_θθ(0) of the linear model and
        inputs theta_ref(…), theta, theta_dot only.
    reference_derivatives : bool, optional
        False (default): input ``theta_ref`` only, θ̇_d = θ̈_d = 0 (a step).
        True: inputs ``theta_ref``, ``theta_ref_dot``, ``theta_ref_ddot``.
    name : str, optional
        System name.

    Returns
    -------
    control.NonlinearIOSystem
        Static system (no states). Inputs: ``theta_ref`` [rad] (plus
        ``theta_ref_dot`` [rad/s], ``theta_ref_ddot`` [rad/s²]), ``theta``
        [rad], ``theta_dot`` [rad/s] (plus ``delta_i``, ``delta_i_dot``);
        output ``u_r`` [N·m].

    Raises
    ------
    ValueError
        If a gain is not a finite positive number, or ω, ζ are given half or
        together with non-default kp, kd.

    Notes
    -----
    .. math::

        u_r = M_r(q)\\,\\ddot u_r + K_r(q, \\dot q), \\qquad
        \\ddot u_r = \\ddot\\theta_d + K_D(\\dot\\theta_d - \\dot\\theta)
                    + K_P(\\theta_d - \\theta)

    with M_r(q) = M_θθ(δ) and K_r = 2θ̇ δᵀGδ̇ (zero when ``nonlinear`` is
    False). On a rigid link (θ̈ = u_r/M_r) the hub error obeys eq. 20,
    ë + K_D ė + K_P e = 0: with K_P = K_D = 5 the poles are
    (−5 ± √5)/2 = −1.382, −3.618.

    The system is static and linear in its inputs when ``nonlinear`` is
    False; ``control.linearize(pd, [], u0)`` then gives an exact
    ``StateSpace`` (pure D matrix), and with a linear plant and no sliding
    mode :func:`hybrid_loop` returns a ``StateSpace`` loop.

    Examples
    --------
    >>> from flexctl import TABLE1, FlexibleLink
    >>> from flexctl.hybrid import augmented_pd
    >>> pd = augmented_pd(FlexibleLink(TABLE1, 1), omega=2.0, zeta=1.0)
    >>> pd.output_labels
    ['u_r']
    """
    _check_link(link)
    check_name("name", name)
    kp_, kd_ = check_real("kp", kp), check_real("kd", kd)
    if omega is not None or zeta is not None:
        if omega is None or zeta is None:
            raise ValueError("omega and zeta must be given together (eq. 21: kp = omega**2, "
                             f"kd = 2*zeta*omega); got omega={show(omega)}, zeta={show(zeta)}.")
        if (kp_, kd_) != (5.0, 5.0):
            raise ValueError("Give either kp, kd or omega, zeta, not both; got "
                             f"kp={kp!r}, kd={kd!r}, omega={omega!r}, zeta={zeta!r}.")
        omega = check_positive("omega", omega)
        zeta = check_positive("zeta", zeta)
        try:
            kp, kd = omega**2, 2.0 * zeta * omega
        except OverflowError:
            kp = kd = math.inf
        if not (0.0 < kp < math.inf and 0.0 < kd < math.inf):
            raise ValueError(f"omega = {omega:g} and zeta = {zeta:g} give kp = omega**2 = {kp:g} and "
                             f"kd = 2*zeta*omega = {kd:g}, which must be finite and positive.")
    kp = check_positive("kp", kp)
    kd = check_positive("kd", kd)
    nonlinear = check_bool("nonlinear", nonlinear)
    refd = check_bool("reference_derivatives", reference_derivatives)
    n = link.n_modes
    m0 = float(link.rigid_inertia(None))

    ref_labels = ["theta_ref", "theta_ref_dot", "theta_ref_ddot"] if refd else ["theta_ref"]
    d_labels, dd_labels = _mode_labels(n)
    inputs = ref_labels + ["theta", "theta_dot"] + (d_labels + dd_labels if nonlinear else [])
    k = len(ref_labels)

    def outfcn(t, x, u, params):
        # The law is augmented_pd_torque; only the signals are picked here.
        rd, rdd = (u[1], u[2]) if refd else (None, None)
        r, th, thd = u[0], u[k], u[k + 1]
        if not nonlinear:
            return np.array([augmented_pd_torque(r, th, thd, kp, kd, m0, None, rd, rdd)])
        d = u[k + 2:k + 2 + n]
        dd = u[k + 2 + n:k + 2 + 2 * n]
        return np.array([augmented_pd_torque(r, th, thd, kp, kd, link.rigid_inertia(d),
                                             link.hub_coriolis(d, dd, thd), rd, rdd)])

    sys = ct.nlsys(None, outfcn, inputs=inputs, outputs=["u_r"], params={},
                   name=name)
    sys.kp, sys.kd, sys.nonlinear = kp, kd, nonlinear
    sys.link = link       # the model of M_r and K_r (read by flexctl.codegen.export_c)
    setattr(sys, SOLVER_ATTR, "adaptive")
    return sys


# --------------------------------------------------------------------------
# PI sliding mode (eq. 25-32)
# --------------------------------------------------------------------------
def coupling_signs(link) -> np.ndarray:
    """Sign of the torque-to-mode coupling b_i = (M⁻¹)_{δ_i θ} at rest, one per mode.

    The hub torque reaches mode i only through the inertia coupling,
    δ̈_i = b_i τ + (terms without τ), with b = M(0)⁻¹[1:, 0] from
    ``link.mass_matrix()``. Returns an int array of ±1 (shape (n,)).

    Raises
    ------
    ValueError
        If some b_i is zero (the torque cannot act on that mode).

    Examples
    --------
    >>> from flexctl import TABLE1, FlexibleLink
    >>> from flexctl.hybrid import coupling_signs
    >>> coupling_signs(FlexibleLink(TABLE1, 1))
    array([-1])
    """
    _check_link(link)
    b = np.linalg.inv(link.mass_matrix())[1:, 0]
    scale = np.max(np.abs(b)) if b.size else 0.0
    if not np.all(np.abs(b) > 1e-12 * max(scale, 1e-300)):
        raise ValueError(f"The torque does not couple to every mode: (M^-1)[1:, 0] = {b}.")
    return np.sign(b).astype(int)


def pi_smc(link, lam=10.0, phi=0.1, ki=10.0, ks=4.0, law="zero-offset", *,
           washout=DEFAULT_WASHOUT, reset_time=DEFAULT_RESET_TIME, coupling_sign=None,
           actuation="hub", name="smc") -> ct.NonlinearIOSystem:
    """PI sliding-mode controller of the flexible modes, eq. 25–32.

    Parameters
    ----------
    link : FlexibleLink
        Link whose mass matrix gives the sign of the torque-to-mode coupling.
    lam : float, optional
        Surface slope λ, 1/s (> 0), S_i = λδ_i + δ̇_i. Paper: 10.
    phi : float, optional
        Boundary-layer thickness Φ (> 0, modal units/s), σ_i = S_i/Φ. Paper: 0.1.
    ki : float, optional
        Integral gain K_I, 1/s (> 0). Paper: 10. Unused by ``"sign"``.
    ks : float, optional
        Sliding gain K_s, N·m (> 0), the torque per surface at saturation.
        Paper: 4.
    law : {"zero-offset", "paper", "paper-saturated", "no-integral", "sign"}, optional
        ``"paper"``: the literal law of eq. 30 with the integral reset (the
        law :func:`flexctl.compare` reproduces first). ``"paper-saturated"``:
        the same with ρ clipped to [−1, 1] (eq. 30 calls ρ a "saturated PI
        function"). ``"no-integral"``: K_I = 0, ρ = sat(σ) (no states).
        ``"zero-offset"`` (default; **flexctl's own modification, not in the
        paper**): a leaky (washout) integral, so u_f → 0 once the mode is at
        rest and the hub offset left by the literal law disappears.
        ``"sign"``: the ideal discontinuous law u_f = −K_s sgn(S) of eq. 28
        (chatters; needs fixed-step simulation).
    washout : float, optional
        Leak time constant T_w of the ``"zero-offset"`` integral, s (> 0).
    reset_time : float, optional
        Time constant ε of the integral reset outside the boundary layer, s
        (> 0); see Notes.
    coupling_sign : array_like of ±1, optional
        Override the derived coupling signs (one per mode, or a scalar). For
        studies and the negative test only: the default ``None`` derives them
        from ``link.mass_matrix()`` (:func:`coupling_signs`).
    actuation : {"hub", "modal"}, optional
        ``"hub"`` (default, physical): u_f is a hub torque and the coupling
        signs apply. ``"modal"``: f_i = −K_s ρ_i is a generalized force on
        mode i's own equation (the paper's simulation; **not physically
        realizable** with one hub motor), no coupling sign (the force acts
        through (M⁻¹)_{δδ} > 0); extra outputs ``f_delta_1..n``.
    name : str, optional
        System name.

    Returns
    -------
    control.NonlinearIOSystem
        Inputs ``delta_1..n``, ``delta_1_dot..n`` (modal coordinates, as the
        link outputs them); outputs ``u_f`` [N·m] (the sum of the modes'
        terms), ``f_delta_1..n`` (modal actuation only) and ``sigma_1..n``
        (the normalized surfaces S_i/Φ); states ``integral_1..n`` (∫σ_i dt,
        s) for ``"paper"``, ``"paper-saturated"`` and ``"zero-offset"``,
        none for ``"no-integral"`` and ``"sign"``.

    Raises
    ------
    ValueError
        For non-positive or non-finite gains, an unknown law, or a
        ``coupling_sign`` that is not ±1 per mode.

    Notes
    -----
    Per mode i, with S_i = λδ_i + δ̇_i, σ_i = S_i/Φ and integral state I_i:

    .. math::

        \\rho_i = \\begin{cases} \\sigma_i + K_I I_i & |\\sigma_i| \\le 1 \\\\
                   \\operatorname{sgn}\\sigma_i & |\\sigma_i| > 1 \\end{cases}
        \\qquad
        u_f = -K_s \\sum_i s_i\\,\\rho_i, \\quad s_i = \\operatorname{sgn}(M^{-1})_{\\delta_i\\theta}

    **Sign.** The law is written for "u acting on δ": Ṡ_i = … + b_i τ with
    b_i = (M⁻¹)_{δ_iθ}. Fed straight into τ, −K_s ρ(S) gives
    S Ṡ ∋ −b K_s ρ S > 0 when b < 0 (it is < 0 for mode 1 of these shapes,
    −0.536 on Table 1, −0.318 for ``paper_link()``), i.e. it pumps the mode
    instead of damping it. Multiplying by s_i = sgn b_i restores
    S_i Ṡ_i ∋ −|b_i| K_s ρ_i S_i ≤ 0. K_s keeps its unit (N·m).

    **Several modes.** One surface per mode, each signed by its own coupling
    (mode 3 of Table 1 couples with the opposite sign of modes 1–2), the
    terms summed into the single hub torque; |u_f| ≤ n K_s outside the
    layers.

    **Reset** (``"paper"``, ``"zero-offset"``). Eq. 30 resets the integral to
    zero whenever |σ| ≥ 1. A true state jump is not expressible in a
    continuous-time IO system, so the reset is a fast stated decay:

    .. math::

        \\dot I_i = \\begin{cases} \\sigma_i - I_i/T_w & |\\sigma_i| < 1 \\\\
                     -I_i/\\varepsilon & |\\sigma_i| \\ge 1 \\end{cases}

    with ε = ``reset_time`` (1 ms: the integral is < 1 % of its value 5 ms
    after leaving the layer, against a mode period of ~0.6 s) and
    1/T_w = 0 for ``"paper"``. At |σ| = 1 exactly the output uses the PI
    branch (eq. 30 is closed on [−1, 1]) while the integral already decays.

    **Sign law.** With S on δ alone, ideal sliding (δ = δ̇ = 0) forces
    M_δθ θ̈ = 0: the hub coasts while |u_r| < K_s, and the sliding surface
    has double-integrator zero dynamics. Every state with θ̇ = δ = 0 and
    |M_r K_P e| ≤ K_s is then a (Filippov) equilibrium, so the final hub
    error is anywhere in |e| ≤ K_s/(M_r K_P) (0.51 rad on Table 1) and
    depends on the switching details, i.e. on the integration step: on
    Table 1, e(10 s) = −0.35 rad with RK4 at 1 ms and +0.20 rad at 5 ms.
    The law is for the chattering study, not for tracking.

    **Why the literal law leaves an offset.** Inside the layer, under a slow
    hub motion the mode is quasi-static, δ ≈ −(M_δθ/K) θ̈, so
    I = ∫σ ≈ (λ/Φ)∫δ + δ/Φ is a memory of the hub velocity at layer entry:
    the SMC keeps pushing the hub, and at rest the PD balances the constant
    u_f = −K_s K_I Σ s_i I_i with a hub error e = u_f/(M_r K_P). Linearized
    at rest the literal loop has an eigenvalue at 0 (a continuum of
    equilibria) and a slow one at −0.34 /s; measured, θ(10 s) = 2.25 rad on
    Table 1 (2.70 on ``paper_link()``) for a 1 rad step, still creeping
    towards the closed form of :func:`predicted_offset` (2.34 / 2.92 rad).

    **Zero-offset design.** The washout İ = σ − I/T_w makes I a first-order
    lag of σ; a constant I would need a constant σ ≠ 0, i.e. a moving mode,
    so at rest u_f → 0 and e → 0 (one equilibrium, no zero eigenvalue).
    Sweep of T_w (Table 1, 1 rad step, 10 s, :func:`flexctl.simulate_batch`;
    PD alone: 3.19 s, 0.004 %, 2.3 mm):

    =========== ======  ======  ======  ======  ======  ======
    T_w [s]     0.005   0.01    0.02    0.05    0.1     0.2
    =========== ======  ======  ======  ======  ======  ======
    t_s 2 % [s] 3.40    3.53    3.71    4.08    4.48    6.74
    overshoot % 2.4     2.7     3.5     5.7     9.5     15.9
    |e(10 s)|   5e-6    7e-6    1.2e-5  5.5e-5  4.1e-4  2.6e-3
    RMS w [mm]  0.080   0.084   0.095   0.14    0.22    0.37
    =========== ======  ======  ======  ======  ======  ======

    (RMS w: tip deflection after 3 s.) Every metric improves as T_w → 0,
    where the law tends to the saturated P law sat(σ)(1 + K_I T_w): on this
    plant the integral's low-frequency action is only extra feedback of the
    hub acceleration (added virtual hub inertia), not damping. The default
    T_w = 0.02 s keeps a PI inside the layer (I is σ lagged by 20 ms, a
    twentieth of the 0.45 s mode period) with 24× less residual vibration
    than PD alone, a final error below 1e-4 rad and 3.5 % overshoot, while
    1/T_w = 50 /s keeps the equations non-stiff for RK45 (T_w = 1 ms costs
    ~6× the simulation time). Even without the integral the proportional
    part adds the virtual inertia (K_s λ/Φ) M_δθ/K ≈ 1.7 kg·m² to the hub,
    hence the ~2 % overshoot floor of the sweep, which ``"no-integral"``
    (K_I = 0, T_w → 0) reaches: 3.18 s, 2.1 %.

    Examples
    --------
    >>> from flexctl import TABLE1, FlexibleLink
    >>> from flexctl.hybrid import pi_smc
    >>> smc = pi_smc(FlexibleLink(TABLE1, 1), law="paper")
    >>> smc.state_labels, smc.output_labels
    (['integral_1'], ['u_f', 'sigma_1'])
    """
    _check_link(link)
    check_name("name", name)
    lam = check_positive("lam", lam)
    phi = check_positive("phi", phi)
    ki = check_positive("ki", ki)
    ks = check_positive("ks", ks)
    law = check_choice("law", law, SMC_LAWS)
    washout = check_positive("washout", washout)
    reset_time = check_positive("reset_time", reset_time)
    actuation = check_choice("actuation", actuation, ACTUATIONS)
    n = link.n_modes
    modal = actuation == "modal"
    if coupling_sign is None:
        signs = np.ones(n) if modal else coupling_signs(link).astype(float)
    else:
        try:
            if isinstance(coupling_sign, (str, bytes)):
                raise TypeError
            signs = np.broadcast_to(np.asarray(coupling_sign, dtype=float), (n,)).copy()
        except (TypeError, ValueError, OverflowError) as exc:
            raise ValueError(f"coupling_sign must be +1 or -1 per mode ({n} modes), "
                             f"got {show(coupling_sign)}.") from exc
        if not np.all(np.abs(signs) == 1.0):
            raise ValueError(f"coupling_sign must be +1 or -1 per mode, got {show(coupling_sign)}.")
    leak = 1.0 / washout if law in LAW_LEAKS else 0.0
    d_labels, dd_labels = _mode_labels(n)
    f_labels = modal_force_labels(n) if modal else []
    outputs = ["u_f", *f_labels, *[f"sigma_{i + 1}" for i in range(n)]]
    sign_list = signs.tolist()
    n_out = len(outputs)
    n_f = len(f_labels)
    n_states = n if law in LAW_STATES else 0

    # Plain-float loops over the modes: these run ~10 times per right-hand-side
    # evaluation of the loop, where numpy's per-call overhead on 1-element
    # arrays would dominate. The laws are smc_surface, pi_smc_torque and
    # pi_smc_rate (one source of truth, shared with flexctl.simulate_batch).
    def outfcn(t, x, u, params):
        u, x = u.tolist(), (x.tolist() if n_states else [0.0] * n)
        y = [0.0] * n_out
        uf = 0.0
        for i in range(n):
            s = smc_surface(u[i], u[n + i], lam, phi)
            y[1 + n_f + i] = s
            term = pi_smc_torque(s, x[i], ki, ks, sign_list[i], law)
            if n_f:
                y[1 + i] = term
            uf += term
        y[0] = uf
        return np.array(y)

    def updfcn(t, x, u, params):
        u, x = u.tolist(), x.tolist()
        return np.array([pi_smc_rate(smc_surface(u[i], u[n + i], lam, phi), x[i], leak, reset_time)
                         for i in range(n)])

    if n_states == 0:
        sys = ct.nlsys(None, outfcn, inputs=d_labels + dd_labels, outputs=outputs,
                       params={}, name=name)
        setattr(sys, SOLVER_ATTR, "fixed-step" if law == "sign" else "adaptive")
    else:
        sys = ct.nlsys(updfcn, outfcn, inputs=d_labels + dd_labels, outputs=outputs,
                       states=[f"integral_{i + 1}" for i in range(n)], params={}, name=name)
        setattr(sys, SOLVER_ATTR, "adaptive")
    sys.law, sys.coupling_sign = law, signs.astype(int)
    sys.lam, sys.phi, sys.ki, sys.ks = lam, phi, ki, ks
    sys.washout = washout if law in LAW_LEAKS else None
    sys.reset_time = reset_time if n_states else None
    sys.actuation = actuation
    return sys


class OffsetPrediction(NamedTuple):
    """The literal law's predicted final state (:func:`predicted_offset`)."""

    theta_error: float        #: predicted final hub error e∞ = θ_d − θ∞, rad
    integral: np.ndarray      #: predicted final integrals I∞ (one per mode), s
    Q: np.ndarray             #: the conserved quantity at the last layer entry (NaN: none, leaky/no integral)
    entry_time: float         #: time of the last entry into the layer, s


def predicted_offset(response, link, *, kp=5.0, lam=10.0, phi=0.1, ki=10.0, ks=4.0,
                     law="paper", reference=None) -> OffsetPrediction:
    """Final hub error of the hybrid loop with hub actuation, in closed form.

    Parameters
    ----------
    response : control.TimeResponseData
        A hybrid-loop step response (``simulate(hybrid_loop(link, smc=pi_smc(link,
        law=law)))``, or a :class:`flexctl.BatchResult` response) that ends
        inside the boundary layer. The integral is read from its states
        (``…integral_i``) when present, else recovered from ``u_f`` and
        ``sigma_1`` (one mode, ρ unclipped).
    link : FlexibleLink
        The model of the loop (its M, D, K).
    kp, lam, phi, ki, ks : float, optional
        K_P [1/s²] of the augmented PD and λ [1/s], Φ, K_I [1/s], K_s [N·m]
        of the sliding mode (the paper's defaults).
    law : {"paper", "paper-saturated", "zero-offset", "no-integral"}, optional
        ``"zero-offset"`` and ``"no-integral"`` have the single equilibrium
        e = 0 (returned with I∞ = 0).
    reference : float, optional
        Step height (to state the entry time only); default the response's input.

    Returns
    -------
    OffsetPrediction

    Raises
    ------
    ValueError
        For ``"sign"`` (no unique equilibrium), a response that ends outside
        the layer, or a response without the signals needed.

    Notes
    -----
    On the linear plant with torque at the hub the modal equations are
    M_δθ θ̈ + M_δδ δ̈ + D δ̇ + K δ = 0. Inside the layer İ = σ = (λδ + δ̇)/Φ, so

    .. math:: Q = M_{\\delta\\theta}\\dot\\theta + M_{\\delta\\delta}\\dot\\delta
              + (D - K/\\lambda)\\,\\delta + (K\\Phi/\\lambda)\\,I

    has Q̇ = −Kδ − (K/λ)δ̇ + (K/λ)(λδ + δ̇) = 0: it keeps its value from the
    last layer entry on. At rest (θ̇ = δ = δ̇ = 0) I∞ = (λ/Φ) K⁻¹ Q, so
    ρ∞ = K_I I∞ (clipped to ±1 for ``"paper-saturated"``), u_f∞ = −K_s Σ s_i ρ_i
    and the hub rests where the PD balances it, u_r = M_r K_P e∞ = −u_f∞:

    .. math:: e_\\infty = K_s \\sum_i s_i\\,\\rho_i(K_I I_{\\infty,i}) / (M_r K_P)

    (M_r = M_θθ(0)). With ρ clipped the offset is at most K_s/(M_r K_P) per mode.
    On the nonlinear plant the centrifugal term θ̇²Gδ makes Q drift slightly
    while the hub moves; the tests measure both.
    """
    check_response("response", response)
    law = check_choice("law", law, ("paper", "paper-saturated", "zero-offset", "no-integral"))
    kp, lam, phi = check_positive("kp", kp), check_positive("lam", lam), check_positive("phi", phi)
    ki, ks = check_positive("ki", ki), check_positive("ks", ks)
    _check_link(link)
    n = link.n_modes
    t = np.asarray(response.time, dtype=float)
    labels = list(response.output_labels)

    def out(name):
        if name not in labels:
            raise ValueError(f"response has no output {name!r} (needed by predicted_offset); its "
                             f"outputs are {labels}.")
        return np.asarray(response.outputs[labels.index(name)], dtype=float)

    d_l, dd_l = _mode_labels(n)
    sig = np.array([out(f"sigma_{i + 1}") for i in range(n)])
    inside = np.all(np.abs(sig) < 1.0, axis=0)
    if not inside[-1]:
        raise ValueError("The response ends outside the boundary layer (|sigma| >= 1 at the "
                         "final time): no final offset can be predicted from it.")
    outside = np.nonzero(~inside)[0]
    k0 = int(outside[-1] + 1) if outside.size else 0
    signs = coupling_signs(link).astype(float)
    if law in ("zero-offset", "no-integral"):
        return OffsetPrediction(0.0, np.zeros(n), np.full(n, np.nan), float(t[k0]))
    states = list(getattr(response, "state_labels", None) or [])
    idx = [next((j for j, s in enumerate(states) if s.endswith(f"integral_{i + 1}")), None)
           for i in range(n)]
    if all(j is not None for j in idx):
        X = np.asarray(response.states, dtype=float)
        I0 = np.array([X[j, k0] for j in idx])
    elif n == 1:
        # inside the layer u_f = -K_s s (sigma + K_I I) (unclipped)
        I0 = np.array([(-out("u_f")[k0] / (ks * signs[0]) - sig[0, k0]) / ki])
    else:
        raise ValueError("response has no integral states; with several modes they are needed "
                         "(simulate the python-control loop).")
    M, K, D = link.mass_matrix(), link.stiffness_matrix()[1:, 1:], link.damping_matrix()[1:, 1:]
    thd = out("theta_dot")[k0]
    d = np.array([out(s)[k0] for s in d_l])
    dd = np.array([out(s)[k0] for s in dd_l])
    Q = M[1:, 0] * thd + M[1:, 1:] @ dd + (D - K / lam) @ d + (K * phi / lam) @ I0
    I_inf = (lam / phi) * np.linalg.solve(K, Q)
    rho = ki * I_inf
    if law == "paper-saturated":
        rho = np.clip(rho, -1.0, 1.0)
    e_inf = ks * float(signs @ rho) / (float(M[0, 0]) * kp)
    return OffsetPrediction(e_inf, I_inf, Q, float(t[k0]))


# --------------------------------------------------------------------------
# Closed loop
# --------------------------------------------------------------------------
def _check_block(role, sys, output, available,
                 dt_reason="to be wired with the continuous link"):
    """Validate a continuous controller block for a hybrid loop (shared with the sampled loop)."""
    factory = "augmented_pd" if role == "pd" else "pi_smc"
    if not isinstance(sys, ct.InputOutputSystem):
        raise TypeError(f"{role} must be a control IO system (e.g. from flexctl.hybrid."
                        f"{factory}), got {type(sys).__name__}.")
    if output not in sys.output_labels:
        raise ValueError(f"{role} must have an output named {output!r}; its outputs are "
                         f"{sys.output_labels}.")
    if sys.dt not in (0, None):
        raise ValueError(f"{role} must be a continuous-time system (dt = 0) {dt_reason}; "
                         f"got dt = {sys.dt!r}.")
    missing = [s for s in sys.input_labels if s not in available]
    if missing:
        raise ValueError(f"{role} has inputs {missing} that the loop does not provide; "
                         f"available signals are {sorted(available)}.")


def wire_hybrid(link_sys, pd, smc, ref_all, name, actuation="hub", **kwargs):
    """Interconnect ``link`` + ``pd`` + ``smc`` with τ = u_r + u_f (the hybrid loop's wiring).

    Shared by :func:`hybrid_loop` and :func:`flexctl.fuzzy_loops.sampled_hybrid_loop` (which
    passes sampled blocks and ``dt``); ``kwargs`` go to ``control.interconnect``. Inputs: the
    reference signals of ``ref_all`` that a block reads; outputs: the link's, then ``tau``,
    ``u_r``, ``u_f``, ``theta_error`` and the blocks' extra outputs (e.g. ``sigma_i``).
    With ``actuation="modal"`` the hub gets τ = u_r alone and each ``link.f_delta_i`` the
    smc's ``f_delta_i`` (not physically realizable).
    """
    refs = [s for s in ref_all if s in pd.input_labels or s in smc.input_labels]
    # Every loop output is a block output (python-control then prints the loop: print(loop),
    # connection_table()): tau is the sum u_r + u_f of the blocks' outputs, as the link's input
    # is, and theta_error comes from a summing junction (flexctl._wiring). A junction *feeding*
    # link.tau would add one output-propagation pass per right-hand side (1.7x the run time).
    dt = kwargs.get("dt", 0)
    if actuation == "modal":
        forces = [s for s in link_sys.input_labels if s != "tau"]
        tau_terms = [f"{pd.name}.u_r"]
        connections = [["link.tau", *tau_terms]] + [
            [f"link.{s}", f"{smc.name}.{s}"] for s in forces]
    else:
        tau_terms = [f"{pd.name}.u_r", f"{smc.name}.u_f"]
        connections = [["link.tau", *tau_terms]]
    connections.append([f"{ERROR_SUM}.theta", "link.theta"])
    for block in (pd, smc):
        for s in block.input_labels:
            if s not in ref_all:
                connections.append([f"{block.name}.{s}", f"link.{s}"])
    inplist = [[f"{b.name}.{s}" for b in (pd, smc) if s in b.input_labels]
               + ([f"{ERROR_SUM}.theta_ref"] if s == "theta_ref" else []) for s in refs]
    outputs = list(link_sys.output_labels) + ["tau", "u_r", "u_f", "theta_error"]
    outlist = [f"link.{s}" for s in link_sys.output_labels] + [
        tau_terms, f"{pd.name}.u_r", f"{smc.name}.u_f", f"{ERROR_SUM}.theta_error"]
    for block, main in ((pd, "u_r"), (smc, "u_f")):
        for s in block.output_labels:
            if s != main and s not in outputs:
                outputs.append(s)
                outlist.append(f"{block.name}.{s}")
    linear = all(isinstance(b, ct.StateSpace) for b in (link_sys, pd, smc))
    err = error_junction(dt, linear=linear)
    return ct.interconnect([link_sys, pd, smc, err], connections=connections,
                           inplist=inplist, inputs=refs, outlist=outlist, outputs=outputs, name=name,
                           **kwargs)


def fixed_step_bound(link, pd=None) -> float:
    """Largest RK4 step (s) resolving the link's fastest eigenvalue with |λ|·h ≤ 0.5.

    |λ|max is the largest of the undamped ω_max (the former rule), the
    eigenvalues of the link's linear model (its damping included: a large
    damping gives a fast real eigenvalue −d/m that ω_max misses) and, when
    ``pd`` carries its gains (``pd.kp``, ``pd.kd``, made by
    :func:`augmented_pd`), those of the link closed by the PD at rest,
    τ = M_θθ(0) (K_P(θ_d − θ) − K_D θ̇). The sliding mode is left out: the
    fixed-step path is for the discontinuous sign law, which has no
    linearization.
    """
    rate = float(np.max(link.frequencies()))
    sys = link.linear()
    A, B = np.asarray(sys.A, dtype=float), np.asarray(sys.B, dtype=float)[:, 0]
    rate = max(rate, spectral_radius(A))
    kp, kd = getattr(pd, "kp", None), getattr(pd, "kd", None)
    if isinstance(kp, float) and isinstance(kd, float):
        nq = link.n_modes + 1
        m00 = float(link.rigid_inertia(None))
        K = np.zeros(2 * nq)
        K[0], K[nq] = -m00 * kp, -m00 * kd
        with np.errstate(all="ignore"):
            rate = max(rate, spectral_radius(A + np.outer(B, K)))
    return 0.5 / rate if rate > 0 else np.inf


#: Reference inputs a rigid controller may read.
REFERENCE_SIGNALS = ("theta_ref", "theta_ref_dot", "theta_ref_ddot")


def resolve_hybrid_blocks(link, link_sys, pd, smc, plant, *, dt=0,
                          dt_reason="to be wired with the continuous link", actuation="hub"):
    """Default, validate and name-check the pd / smc blocks of a hybrid loop.

    Shared by :func:`hybrid_loop` and :func:`flexctl.fuzzy_loops.sampled_hybrid_loop`.
    ``smc=None`` becomes a zero static gain ``no_smc`` (timebase ``dt``), so an all-linear loop
    stays linear. Returns ``(pd, smc, law, ref_all)``.
    """
    if pd is _DEFAULT:
        pd = augmented_pd(link, nonlinear=(plant == "nonlinear"))
    if smc is _DEFAULT:
        smc = pi_smc(link, actuation=actuation)
    ref_all = list(REFERENCE_SIGNALS)
    available = set(link_sys.output_labels) | set(ref_all)
    _check_block("pd", pd, "u_r", available, dt_reason)
    if "theta_ref" not in pd.input_labels:
        raise ValueError(f"pd must have an input named 'theta_ref'; its inputs are "
                         f"{pd.input_labels}.")
    if smc is None:
        smc = ct.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[0.0]], dt,
                    inputs=["theta"], outputs=["u_f"], name="no_smc")
        law = None
    else:
        _check_block("smc", smc, "u_f", available, dt_reason)
        law = getattr(smc, "law", None)
        if actuation == "modal":
            missing = [s for s in link_sys.input_labels if s != "tau" and s not in smc.output_labels]
            if missing:
                raise ValueError(f"actuation='modal' needs an smc with outputs {missing} (the modal "
                                 "forces), e.g. pi_smc(link, actuation='modal'); its outputs are "
                                 f"{smc.output_labels}.")
    if len({link_sys.name, pd.name, smc.name}) < 3:
        raise ValueError(f"pd and smc need distinct names other than 'link'; got pd.name = "
                         f"{pd.name!r}, smc.name = {smc.name!r}.")
    return pd, smc, law, ref_all


def hybrid_loop(link, pd=_DEFAULT, smc=_DEFAULT, plant="nonlinear", name="hybrid", *,
                actuation="hub"):
    """Closed loop of the link with the hybrid controller τ = u_r + u_f.

    Parameters
    ----------
    link : FlexibleLink
        The link (any number of modes, or :func:`flexctl.paper_link`).
    pd : control IO system, optional
        Rigid controller with output ``u_r``; default
        ``augmented_pd(link, nonlinear=(plant == "nonlinear"))`` (K_P = K_D = 5).
    smc : control IO system or None, optional
        Flexible controller with output ``u_f``; default ``pi_smc(link)``
        (the paper's gains, ``"zero-offset"`` law). ``None`` gives the PD-only
        loop (u_f ≡ 0), the baseline.
    plant : {"nonlinear", "linear"}, optional
        ``link.nonlinear()`` or ``link.linear()``.
    name : str, optional
        Name of the loop.
    actuation : {"hub", "modal"}, optional
        ``"hub"`` (default, physical): one hub motor applies τ = u_r + u_f
        (eq. 11, B = [1, 0]ᵀ). ``"modal"``: the hub gets τ = u_r and u_f acts
        as a generalized force on the modal equation (U = [u_r, u_f], the
        reading under which the paper's hybrid figures are reproduced) —
        **not physically realizable with one hub motor**. The default smc is
        then ``pi_smc(link, actuation="modal")``; the output ``tau`` is the hub
        torque u_r and ``u_f`` the modal force.

    Returns
    -------
    control.InterconnectedSystem or control.StateSpace
        Input ``theta_ref`` [rad] (plus ``theta_ref_dot``, ``theta_ref_ddot``
        when ``pd`` takes them). Outputs: the link's outputs (``theta``,
        ``theta_dot``, ``w_tip``, ``w_tip_dot``, ``y_tip``, ``y_tip_dot``,
        ``root_curvature``, ``delta_i``, ``delta_i_dot``), then ``tau``,
        ``u_r``, ``u_f`` [N·m], ``theta_error`` = θ_d − θ [rad] and the
        controller's ``sigma_i`` if it has them. Attribute
        ``flexctl_solver`` (:data:`SOLVER_ATTR`) is ``"fixed-step"`` if a
        block needs it (the ``"sign"`` law), else ``"adaptive"``; attribute
        ``law`` is the sliding-mode law (None for PD-only or a foreign smc).
        With linear blocks (e.g. ``plant="linear"``, ``smc=None`` and a
        ``StateSpace`` pd) the loop is a ``StateSpace``: poles, zeros, Bode.

    Raises
    ------
    ValueError
        Unknown ``plant``, or blocks without the needed output, with inputs
        the loop does not provide, or not in continuous time.

    Examples
    --------
    >>> from flexctl import TABLE1, FlexibleLink
    >>> from flexctl.hybrid import hybrid_loop
    >>> loop = hybrid_loop(FlexibleLink(TABLE1, 1))
    >>> loop.input_labels, loop.flexctl_solver
    (['theta_ref'], 'adaptive')
    """
    _check_link(link)
    plant = check_choice("plant", plant, PLANTS)
    check_name("name", name)
    actuation = check_choice("actuation", actuation, ACTUATIONS)
    link_sys = (link.nonlinear(name="link", actuation=actuation) if plant == "nonlinear"
                else link.linear(name="link", actuation=actuation))
    pd, smc, law, ref_all = resolve_hybrid_blocks(link, link_sys, pd, smc, plant,
                                                  actuation=actuation)

    #  theta_ref (+ _dot, _ddot)
    #  ----------+--------------------------------------------> (+) --> theta_error
    #            |                                               ^ -theta
    #            v                                               |
    #      +-------------------+ u_r                            |
    #  +-->| pd                |-----+                          |
    #  |   | M_r(d) u_r'' + C  |     |                          |
    #  |   +-------------------+     v   tau    +---------+     |
    #  |                            (+) ------->|  link   |-----+----> theta, theta_dot,
    #  |   +-------------------+     ^          | (plant) |  |        w_tip, y_tip, ...,
    #  +-->| smc               |-----+          +---------+  |        tau, u_r, u_f
    #  |   | -Ks sum s_i rho_i | u_f                         |
    #  |   +-------------------+                             |
    #  +-----------------------------------------------------+
    #       theta, theta_dot, delta_i, delta_i_dot (each block reads what it needs)
    #
    # Explicit connections (a list of sources sums them: tau = u_r + u_f) keep
    # the loop at three blocks: fewer blocks mean fewer passes of
    # python-control's output propagation per right-hand-side evaluation.
    loop = wire_hybrid(link_sys, pd, smc, ref_all, name, actuation)
    needs_fixed = any(getattr(s, SOLVER_ATTR, "adaptive") == "fixed-step" for s in (pd, smc))
    setattr(loop, SOLVER_ATTR, "fixed-step" if needs_fixed else "adaptive")
    # Fixed-step bound: the fastest mode (damping and PD gains included) resolved with |λ|·h ≤ 0.5.
    setattr(loop, STEP_ATTR, fixed_step_bound(link, pd))
    loop.law = law
    loop.plant = plant
    loop.actuation = actuation
    return loop


