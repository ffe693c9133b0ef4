"""The hybrid controller's two blocks: augmented (inverse-dynamics) PD and PI sliding mode.

The paper's hybrid controller (section 3) splits the hub torque into a slow rigid part and a
fast flexible part, τ = u_r + u_f:

- :func:`augmented_pd` — u_r from the rigid inverse dynamics, eq. 22–23 (law
  :func:`augmented_pd_torque`, gains :class:`PdSpec`);
- :func:`pi_smc` — u_f from a PI sliding mode on the modal coordinates, eq. 25–32 (laws
  :func:`smc_surface`, :func:`pi_smc_torque`, :func:`pi_smc_rate`; gains and law
  :class:`SmcSpec`; law names :data:`flexctl.vocabulary.SMC_LAWS`).

Each block carries its typed, frozen spec as ``block.spec``; the loops
(:func:`flexctl.hybrid_loop`), the batch engines (:func:`flexctl.simulate_batch`) and the C
export (:func:`flexctl.export_c`) read it. Controller constants are bound to module-level
callbacks (``flexctl._pickling.callback``: the blocks pickle), not put in python-control
``params`` (the params namespace is flat across an interconnect; the link owns the ``link_*``
keys): changing ``link_*`` params at simulation time changes the plant but not the model the
controllers were built from — a deliberate model-mismatch knob.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from .._lazy import control as ct
from .._ops import clip, sign, where
from .._pickling import callback, picklable
from .._sentinel import DEFAULT
from .._validate import (
    check_bool,
    check_choice,
    check_name,
    check_positive,
    check_real,
    show,
)
from ..plant.model import check_link, modal_force_labels
from ..vocabulary import ACTUATIONS, LAW_LEAKS, LAW_NO_INTEGRAL, LAW_SATURATES, LAW_STATES, SMC_LAWS

__all__ = ["augmented_pd", "pi_smc", "augmented_pd_torque", "smc_surface", "pi_smc_torque",
           "pi_smc_rate", "coupling_signs", "PdSpec", "SmcSpec", "DEFAULT_WASHOUT",
           "DEFAULT_RESET_TIME"]

#: Washout (leak) time constant of the ``"zero-offset"`` integral, s.
DEFAULT_WASHOUT = 0.02
#: Time constant of the integral reset outside the boundary layer, s.
DEFAULT_RESET_TIME = 1e-3

_PI_LAW_SET = frozenset(SMC_LAWS) - {"sign"}
_DEFAULT = DEFAULT  # sentinel: "build the paper's default block" (repr: DEFAULT)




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
        M_r(q) [kg·m²]: M_θθ(δ) (:func:`flexctl.plant.model.rigid_inertia`) or the
        constant M_θθ(0) of the linear model.
    coriolis : float or ndarray, optional
        K_r(q, q̇) [N·m] (:func:`flexctl.plant.model.hub_coriolis`; None: none, the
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


def pi_smc_torque(sigma, integral, ki, ks, coupling_sign, law, saturate=None, branch=None,
                  clip_branch=None):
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
    branch : float or ndarray, optional
        The side of the boundary layer to use instead of testing σ
        (:func:`smc_branch`): 0 inside (ρ = σ + K_I I), ±1 outside (ρ = ±1).
        The switching-aware integrator (:mod:`flexctl.sim.switching`) freezes
        it over a step. Default: from σ (|σ| > 1 outside).
    clip_branch : float or ndarray, optional
        With ``branch``: the side of the clip of ρ inside the layer, frozen
        likewise: 0 unclipped (ρ = σ + K_I I), ±1 clipped (ρ = ±1); it then
        replaces the clipping (``saturate`` is not applied). Default: clip
        σ + K_I I when ``saturate``.

    Returns
    -------
    float or ndarray
        −K_s s_i ρ_i, N·m.
    """
    if law == "sign":
        rho = sign(sigma)
    else:
        if law not in _PI_LAW_SET:
            raise ValueError(f"law must be one of {SMC_LAWS}, got {law!r}.")
        if law in LAW_NO_INTEGRAL:
            ki = 0.0
        if branch is None:
            rho = where(abs(sigma) > 1.0, sign(sigma), sigma + ki * integral)
        else:
            inner = sigma + ki * integral
            if clip_branch is not None:
                inner = where(clip_branch == 0.0, inner, clip_branch)
            rho = where(branch == 0.0, inner, branch)
        sat = (law in LAW_SATURATES) if saturate is None else saturate
        if clip_branch is not None:
            pass                               # the clip is the frozen clip_branch
        elif sat is True:
            rho = clip(rho, -1.0, 1.0)
        elif sat is not False:
            rho = where(sat, clip(rho, -1.0, 1.0), rho)
    return (-ks * coupling_sign) * rho


def smc_branch(sigma):
    """Side of the boundary layer of σ: 0.0 inside (|σ| ≤ 1), sgn σ outside; floats or arrays.

    The branch of :func:`pi_smc_torque` (its PI branch on the closed layer |σ| ≤ 1).
    """
    return where(abs(sigma) > 1.0, sign(sigma), 0.0 * sigma)


def pi_smc_rate(sigma, integral, leak, reset_time, branch=None):
    """İ_i of the PI sliding mode's integral (the state law of :func:`pi_smc`).

    Parameters
    ----------
    sigma, integral : float or ndarray
        σ_i and I_i [s].
    leak : float or ndarray
        1/T_w [1/s] (``"zero-offset"``; 0 for ``"paper"``).
    reset_time : float or ndarray
        ε [s], the time constant of the reset outside the layer.
    branch : float or ndarray, optional
        The side of the layer to use instead of testing σ (:func:`smc_branch`;
        0 inside). Default: from σ (|σ| < 1 inside).

    Returns
    -------
    float or ndarray
        σ − I/T_w for |σ| < 1, −I/ε otherwise [1].
    """
    inside = abs(sigma) < 1.0 if branch is None else branch == 0.0
    return where(inside, sigma - leak * integral, -integral / reset_time)


def reset_decay(integral, dt, reset_time):
    """The integral after ``dt`` [s] outside the layer: I·exp(−dt/ε), the exact solution of İ = −I/ε."""
    return integral * np.exp(-dt / reset_time)


# --------------------------------------------------------------------------
# Typed specs of the two blocks (read by the loops, the batch engines, export_c)
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class PdSpec:
    """Gains and form of an :func:`augmented_pd` block (``pd.spec``).

    Attributes
    ----------
    kp : float
        K_P, 1/s² (> 0).
    kd : float
        K_D, 1/s (> 0).
    nonlinear : bool
        M_r(δ) and the Coriolis term included (for the nonlinear plant).
    reference_derivatives : bool
        Inputs θ̇_d, θ̈_d present.
    link : FlexibleLink
        The model of M_r and K_r (not compared).
    """

    kp: float = 5.0
    kd: float = 5.0
    nonlinear: bool = True
    reference_derivatives: bool = False
    link: object = field(default=None, compare=False, repr=False)

    def __post_init__(self):
        check_positive("kp", self.kp)
        check_positive("kd", self.kd)
        check_bool("nonlinear", self.nonlinear)
        check_bool("reference_derivatives", self.reference_derivatives)


@dataclass(frozen=True)
class SmcSpec:
    """Law and gains of a :func:`pi_smc` block (``smc.spec``), and the rules that follow from the law.

    Attributes
    ----------
    law : str
        One of :data:`flexctl.vocabulary.SMC_LAWS`.
    lam : float
        λ of the surface S = λδ + δ̇, 1/s.
    phi : float
        Boundary-layer width Φ (σ = S/Φ), m/s.
    ki : float
        K_I of the PI branch, 1/s (as given; :attr:`effective_ki` is what the law uses).
    ks : float
        Switching gain K_s, N·m.
    washout : float
        T_w of the ``"zero-offset"`` integral, s (used by the laws in ``LAW_LEAKS``).
    reset_time : float
        ε of the integral's reset outside the layer, s.
    actuation : {"hub", "modal"}
        u_f by the hub motor or as a modal force.
    coupling_sign : tuple of int
        s_i = ±1 per mode (:func:`coupling_signs`; +1 for a modal force); ``()``: not resolved.
    """

    law: str = "zero-offset"
    lam: float = 10.0
    phi: float = 0.1
    ki: float = 10.0
    ks: float = 4.0
    washout: float = DEFAULT_WASHOUT
    reset_time: float = DEFAULT_RESET_TIME
    actuation: str = "hub"
    coupling_sign: tuple = ()

    def __post_init__(self):
        for k in ("lam", "phi", "ki", "ks", "washout", "reset_time"):
            object.__setattr__(self, k, check_positive(k, getattr(self, k)))
        check_choice("law", self.law, SMC_LAWS)
        check_choice("actuation", self.actuation, ACTUATIONS)

    @property
    def has_integral(self) -> bool:
        """The law has the integral states I_i (``LAW_STATES``)."""
        return self.law in LAW_STATES

    @property
    def leak(self) -> float:
        """1/T_w of İ = σ − I/T_w inside the layer, 1/s (0: the literal, leak-free integral)."""
        return 1.0 / self.washout if self.law in LAW_LEAKS else 0.0

    @property
    def effective_ki(self) -> float:
        """K_I as the law uses it (0 for ``"no-integral"``), 1/s."""
        return 0.0 if self.law in LAW_NO_INTEGRAL else self.ki

    @property
    def saturate(self) -> bool:
        """ρ clipped to [−1, 1] (``"paper-saturated"``)."""
        return self.law in LAW_SATURATES

    @property
    def discontinuous(self) -> bool:
        """The ideal sign law: u_f jumps at σ = 0 (needs a fixed-step integrator)."""
        return self.law == "sign"

    @property
    def solver(self) -> str:
        """``"fixed-step"`` for the sign law, else ``"adaptive"``."""
        return "fixed-step" if self.discontinuous else "adaptive"

    @property
    def modal(self) -> bool:
        """u_f applied as a generalized force on the modal equations."""
        return self.actuation == "modal"



# --------------------------------------------------------------------------
# Augmented PD (eq. 22-23)
# --------------------------------------------------------------------------
def _gain_output(D, t, x, u, params):
    """``outfcn`` of a static ``StateSpace`` gain: y = D u."""
    return D @ u


def _pd_output(link, kp, kd, k, n, refd, t, x, u, params):
    """``outfcn`` of :func:`augmented_pd`: the law is :func:`augmented_pd_torque`, the signals
    are picked here (``k`` reference inputs, then θ, θ̇, δ_i, δ̇_i; the nonlinear block)."""
    rd, rdd = (u[1], u[2]) if refd else (None, None)
    r, th, thd = u[0], u[k], u[k + 1]
    d = u[k + 2:k + 2 + n]
    dd = u[k + 2 + n:k + 2 + 2 * n]
    return np.array([augmented_pd_torque(r, th, thd, kp, kd, link.rigid_inertia(d),
                                         link.hub_coriolis(d, dd, thd), rd, rdd)])


def augmented_pd(link, kp=PdSpec.kp, kd=PdSpec.kd, *, omega=None, zeta=None, nonlinear=True,
                 reference_derivatives=False, name="pd") -> ct.NonlinearIOSystem | ct.StateSpace:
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
    control.NonlinearIOSystem or control.StateSpace
        Static system (no states). Inputs: ``theta_ref`` [rad] (plus
        ``theta_ref_dot`` [rad/s], ``theta_ref_ddot`` [rad/s²]), ``theta``
        [rad], ``theta_dot`` [rad/s] (plus ``delta_i``, ``delta_i_dot``);
        output ``u_r`` [N·m]. A ``NonlinearIOSystem`` when ``nonlinear`` is
        True; a ``StateSpace`` (a pure gain, D = M_θθ(0)·[K_P, −K_P, −K_D]
        over ``theta_ref``, ``theta``, ``theta_dot``) when it is False.
        Either carries ``spec``, a :class:`PdSpec`; both pickle.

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

    With ``nonlinear=False`` the law is linear in its inputs and the block is
    that ``StateSpace`` gain (its D row is :func:`augmented_pd_torque` on each
    unit input): with a linear plant and no sliding mode,
    :func:`~flexctl.hybrid_loop` returns a ``StateSpace`` loop
    (``control.poles``, ``zeros``, Bode).

    Examples
    --------
    >>> from flexctl import TABLE1, FlexibleLink
    >>> from flexctl import augmented_pd
    >>> pd = augmented_pd(FlexibleLink(TABLE1, 1), omega=2.0, zeta=1.0)
    >>> pd.output_labels
    ['u_r']
    """
    check_link(link)
    check_name("name", name)
    kp_, kd_ = check_real("kp", kp), check_real("kd", kd)
    if omega is not None or zeta is not None:
        if omega is None or zeta is None:
            raise ValueError("omega and zeta must be given together (eq. 21: kp = omega**2, "
                             f"kd = 2*zeta*omega); got omega={show(omega)}, zeta={show(zeta)}.")
        if (kp_, kd_) != (PdSpec.kp, PdSpec.kd):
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

    spec = PdSpec(kp=kp, kd=kd, nonlinear=nonlinear, reference_derivatives=refd, link=link)
    if not nonlinear:
        # Linear in its inputs: the law evaluated on each unit input is the row of D (exact,
        # the law stays in augmented_pd_torque), so a loop of linear blocks is a StateSpace.
        eye = np.eye(len(inputs))
        D = np.array([[augmented_pd_torque(e[0], e[k], e[k + 1], kp, kd, m0, None,
                                           *((e[1], e[2]) if refd else (None, None)))
                       for e in eye]])
        sys = ct.ss(np.zeros((0, 0)), np.zeros((0, len(inputs))), np.zeros((1, 0)), D, 0,
                    inputs=inputs, outputs=["u_r"], name=name)
        # The same y = D u as python-control's own outfcn (C x + D u after shape checks, 5.4 µs),
        # in 2.4 µs per _out (the nlsys law: 3.6 µs): evaluated ~3 times per right-hand side.
        sys.outfcn = functools.partial(_gain_output, sys.D)
        sys.spec = spec
        return picklable(sys)

    sys = picklable(ct.nlsys(None, callback(_pd_output, link, kp, kd, k, n, refd),
                             inputs=inputs, outputs=["u_r"], params={}, name=name))
    sys.spec = spec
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
    >>> from flexctl import coupling_signs
    >>> coupling_signs(FlexibleLink(TABLE1, 1))
    array([-1])
    """
    check_link(link)
    b = np.linalg.inv(link.mass_matrix())[1:, 0]
    scale = np.max(np.abs(b)) if b.size else 0.0
    if not np.all(np.abs(b) > 1e-12 * max(scale, 1e-300)):
        raise ValueError(f"The torque does not couple to every mode: (M^-1)[1:, 0] = {b}.")
    return np.sign(b).astype(int)


# Plain-float loops over the modes: these run ~10 times per right-hand-side evaluation of the
# loop, where numpy's per-call overhead on 1-element arrays would dominate. The laws are
# smc_surface, pi_smc_torque and pi_smc_rate (one source of truth, shared with
# flexctl.simulate_batch).
def _smc_output(n, n_out, n_f, n_states, lam, phi, ki, ks, sign_list, law, t, x, u, params):
    """``outfcn`` of :func:`pi_smc`: u_f (the per-mode terms f_delta_i when modal), σ_i."""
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


def _smc_update(n, lam, phi, leak, reset_time, t, x, u, params):
    """``updfcn`` of :func:`pi_smc`: the integrals' rates."""
    u, x = u.tolist(), x.tolist()
    return np.array([pi_smc_rate(smc_surface(u[i], u[n + i], lam, phi), x[i], leak, reset_time)
                     for i in range(n)])


def pi_smc(link, lam=SmcSpec.lam, phi=SmcSpec.phi, ki=SmcSpec.ki, ks=SmcSpec.ks, law=SmcSpec.law, *,
           washout=SmcSpec.washout, reset_time=SmcSpec.reset_time, coupling_sign=None,
           actuation=SmcSpec.actuation, name="smc") -> ct.NonlinearIOSystem:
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
        none for ``"no-integral"`` and ``"sign"``. Picklable.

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
    >>> from flexctl import pi_smc
    >>> smc = pi_smc(FlexibleLink(TABLE1, 1), law="paper")
    >>> smc.state_labels, smc.output_labels
    (['integral_1'], ['u_f', 'sigma_1'])
    """
    check_link(link)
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
    spec = SmcSpec(law=law, lam=lam, phi=phi, ki=ki, ks=ks, washout=washout, reset_time=reset_time,
                   actuation=actuation, coupling_sign=tuple(int(v) for v in signs))
    leak = spec.leak
    d_labels, dd_labels = _mode_labels(n)
    f_labels = modal_force_labels(n) if modal else []
    outputs = ["u_f", *f_labels, *[f"sigma_{i + 1}" for i in range(n)]]
    sign_list = signs.tolist()
    n_out = len(outputs)
    n_f = len(f_labels)
    n_states = n if spec.has_integral else 0

    # The callbacks (module level: picklable) loop over the modes on plain floats.
    out = callback(_smc_output, n, n_out, n_f, n_states, lam, phi, ki, ks, sign_list, law)
    if n_states == 0:
        sys = ct.nlsys(None, out, inputs=d_labels + dd_labels, outputs=outputs, params={}, name=name)
    else:
        sys = ct.nlsys(callback(_smc_update, n, lam, phi, leak, reset_time), out,
                       inputs=d_labels + dd_labels, outputs=outputs,
                       states=[f"integral_{i + 1}" for i in range(n)], params={}, name=name)
    picklable(sys)
    sys.spec = spec
    return sys
