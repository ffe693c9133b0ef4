r"""Fuzzy (PI+D)^2 closed loop (paper Fig. 3) and the sampled hybrid loop it is compared with.

- :func:`fuzzy_loop` -- one fuzzy PI+D (:func:`flexctl.fuzzy_controller.fuzzy_pid`) on
  the hub angle, one on the tip deflection, outputs summed into the hub
  torque, with the link sampled at the controller period (zero-order hold on
  tau).  Same signal names as :func:`flexctl.hybrid.hybrid_loop`.
- :func:`sampled_hybrid_loop` -- the hybrid controller (augmented PD + PI
  sliding mode) run as a digital controller at the same period, for a fair
  comparison with the fuzzy loop.
- :data:`PAPER_FUZZY` -- the one preset of all fuzzy scalings: the paper's
  K_P = 4000, K_D = 800 (hub) and K_P = 4000, K_D = 600 (flexible), and the
  values the paper does not give, chosen by :func:`tune_fuzzy` (procedure and
  result in the docstring of :class:`FuzzyPreset` and :data:`PAPER_FUZZY`).
- :func:`fast_response` -- the same discrete loop stepped without
  python-control's interconnect machinery (2.5x faster on the nonlinear
  link, 9x on the linear one; tested to agree sample by sample), used by the
  search.

Measured signal of the vibration block: the tip deflection ``w_tip`` = w(L, t)
[m], as the paper says ("tip deflection control").  With one mode it is
:math:`\varphi_1(L)\,\delta_1`, a fixed multiple of the modal coordinate the
sliding mode uses; with several modes it is their sum at the tip.  Its sign
into the torque is derived from the model (:func:`vibration_sign`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import NamedTuple

import control as ct
import numpy as np

from ._guards import grid_points
from ._validate import (
    check_bool,
    check_choice,
    check_finite_array,
    check_name,
    check_nonnegative,
    check_positive,
    check_real,
    check_response,
    show,
)
from ._wiring import ERROR_SUM, error_junction
from .fuzzy import check_universe
from .fuzzy_controller import FUZZY_PID_STATES, PIDGains, equivalent_pid, fuzzy_pid
from .guards import warn_reference
from .hybrid import _DEFAULT, PLANTS, coupling_signs, resolve_hybrid_blocks, wire_hybrid
from .metrics import step_metrics
from .progress import bar
from .sampling import rk4_substeps, sampled

__all__ = [
    "FuzzyBlockGains",
    "FuzzyDesign",
    "FuzzyPreset",
    "FuzzyTuning",
    "Alternation",
    "PAPER_FUZZY",
    "PAPER_FUZZY_DESIGN",
    "PAPER_KP",
    "PAPER_KD_HUB",
    "PAPER_KD_VIB",
    "fuzzy_loop",
    "sampled_hybrid_loop",
    "fast_response",
    "vibration_sign",
    "design_preset",
    "vibration_design",
    "tune_fuzzy",
    "hybrid_peak_torque",
    "torque_alternation",
]


#: The paper's input scalings (section 5): K_P on the error rate of both
#: blocks, K_D on the output rate of the hub and of the deflection.
PAPER_KP = 4000.0
PAPER_KD_HUB = 800.0
PAPER_KD_VIB = 600.0
#: Universe half-width of the D blocks: 1000x their largest input in the
#: preset's runs (see :class:`FuzzyPreset`), so the D recursion stays linear.
_L_D = 1.0e6


# --------------------------------------------------------------------------
# Parameters
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class FuzzyBlockGains:
    """Scalings of one fuzzy PI+D block, for the sample period ``dt``.

    Attributes
    ----------
    kp : float
        Error-rate scaling of the PI block, units of L per (unit of e / s).
    ki : float
        Error scaling of the PI block, units of L per unit of e (0: no
        integral input).
    kd : float
        Output-rate scaling of the D block, units of L_d per (unit of y / s).
    kupi, kud : float
        Output scalings of the PI and D blocks, N m per unit of L.
    L, L_d : float
        Universe half-widths of the PI and D blocks (> 0).
    u_max : float or None
        Torque limit of the block, N m (None: none).
    dt : float
        Sample period T the scalings are meant for, s.

    Notes
    -----
    All values must be finite (``ki`` >= 0, the others > 0); a bad value
    raises ``ValueError`` when the object is made.  :meth:`at` moves the
    block to another period keeping its small-signal PID
    (:meth:`equivalent`) and its input scalings: only ``kupi`` changes,
    proportionally to T, because the PI part adds one increment per sample.
    """

    kp: float
    ki: float
    kd: float
    kupi: float
    kud: float
    L: float
    L_d: float
    u_max: float | None = None
    dt: float = 1e-3

    def __post_init__(self):
        for name in ("kp", "kd", "kupi", "kud", "dt"):
            object.__setattr__(self, name, check_positive(name, getattr(self, name)))
        for name in ("L", "L_d"):
            object.__setattr__(self, name, check_universe(name, getattr(self, name)))
        ki = check_real("ki", self.ki, accepted="[0, inf)")
        if ki < 0:
            raise ValueError(f"ki must be non-negative (accepted range [0, inf)), got {self.ki!r}.")
        object.__setattr__(self, "ki", ki)
        if self.u_max is not None:
            object.__setattr__(self, "u_max", check_positive("u_max", self.u_max))

    def at(self, dt) -> FuzzyBlockGains:
        """The same block for sample period ``dt`` (s): ``kupi`` scaled by dt/self.dt."""
        dt = check_positive("dt", dt)
        if math.isclose(dt, self.dt, rel_tol=1e-12):
            return self
        try:
            return replace(self, kupi=self.kupi * dt / self.dt, dt=dt)
        except ValueError as exc:
            raise ValueError(f"dt = {dt:g} s moves kupi = {self.kupi:g} out of range: {exc}") from None

    def equivalent(self) -> PIDGains:
        """Small-signal PID (``equivalent_pid``): kp [N m/unit], ki [N m/(unit s)], kd [N m s/unit]."""
        return equivalent_pid(self.kp, self.ki, self.kd, self.kupi, self.kud, self.dt)

    def block(self, dt=None, *, name, inputs, outputs) -> ct.NonlinearIOSystem:
        """The block as a :func:`~flexctl.fuzzy_controller.fuzzy_pid` system at period ``dt``.

        ``dt`` defaults to the preset's own period.
        """
        g = self if dt is None else self.at(dt)
        return fuzzy_pid(g.kp, g.ki, g.kd, g.kupi, g.kud, g.L, g.dt, L_d=g.L_d, u_max=g.u_max,
                         name=name, inputs=inputs, outputs=outputs)


@dataclass(frozen=True)
class FuzzyDesign:
    """The few design numbers from which :func:`design_preset` makes a :class:`FuzzyPreset`.

    Attributes
    ----------
    omega_r : float
        Rigid bandwidth, rad/s: the hub PD is K_P = J ω², K_D = 2 J ω
        (critically damped rigid error dynamics on the rigid inertia J).
    integral_time : float
        T_i = K_P/K_I of the hub PI, s.
    L_ratio : float
        Hub PI universe L as a multiple of ``K_P_in * reference / T``, the
        rate input the PI block sees at the first sample of the design step.
    vib_kp, vib_kd : float
        Equivalent P and D gains of the vibration block on w_tip, N m/m and
        N m s/m (u_vib = -vib_kp w - vib_kd dw/dt in the linear range).
    L_vib : float
        Universe of the vibration PI block (units of its rate input,
        ``PAPER_KP`` x m/s).
    reference : float
        Design step, rad.
    vib_integral_time : float
        T_i = kp/ki of the vibration PI block, s, in (0, inf]; ``inf`` (the
        default) is no integral input (ki = 0).
    """

    omega_r: float
    integral_time: float
    L_ratio: float
    vib_kp: float
    vib_kd: float
    L_vib: float
    reference: float = 1.0
    vib_integral_time: float = math.inf

    def __post_init__(self):
        for name in ("omega_r", "integral_time", "L_ratio", "vib_kp", "vib_kd", "L_vib", "reference"):
            object.__setattr__(self, name, check_positive(name, getattr(self, name)))
        ti = check_real("vib_integral_time", self.vib_integral_time, allow_inf=True,
                        accepted="(0, inf]")
        if not ti > 0:
            raise ValueError("vib_integral_time must be in (0, inf] (inf: no integral), got "
                             f"{self.vib_integral_time!r}.")
        object.__setattr__(self, "vib_integral_time", ti)


@dataclass(frozen=True)
class FuzzyPreset:
    """All scalings of the fuzzy (PI+D)^2 controller, in one place.

    Attributes
    ----------
    hub : FuzzyBlockGains
        The block on the hub angle (reference theta_ref, measured theta), N m.
    vib : FuzzyBlockGains
        The block on the tip deflection (reference 0, measured w_tip), N m;
        its output enters tau with the sign of :func:`vibration_sign`.
    design : FuzzyDesign or None
        The design numbers the scalings were made from (:func:`design_preset`).
    note : str
        Where the numbers come from.

    Notes
    -----
    *Procedure* (:func:`tune_fuzzy`; the paper gives only the four input
    scalings kp, kd).  T = 1 ms.

    1. Small-signal equivalence.  Near zero the fuzzy block is
       F(x, z) ≈ (x + z)/4, so a block is the discrete PI+D
       u = K_P e + K_I T Σe − K_D Δy/T with K_P = K_uPI kp/(4T),
       K_I = K_uPI ki/(4T), K_D = K_uD kd/4 (:func:`equivalent_pid`).
       Inverted: K_uPI = 4T K_P/kp, ki = kp/T_i, K_uD = 4 K_D/kd.
    2. Linear design on Table 1 (one clamped-mass mode, consistent payload;
       rigid inertia J = M_θθ(0) = 1.5622 kg m²).  Hub: K_P = J ω_r²,
       K_D = 2 J ω_r; integral K_I = K_P/T_i.  Vibration block (on w_tip):
       the (K_Pf, K_Df) on a grid (0..200 N m/m by 5, 0..60 N m s/m by 1) that
       maximize the smallest damping ratio of the linear closed loop
       (:func:`vibration_design`; 0.910 at ω_r = 4).
    3. Grid over ω_r ∈ {2, 2.5, 3, 4} rad/s, T_i ∈ {4, 2, 1.5, 1} s and
       L/z_0 ∈ {1/8, 1/4, 1/3, 1/2, 1, 4, 64}, with z_0 = kp · 1 rad / T =
       4·10⁶ the rate input of the first sample of the 1 rad step (L < z_0/2
       clips the proportional jump to K_uPI L/2 < K_P; L = z_0/2 gives
       exactly K_P; z_0/2 < L gives up to 2 K_P, the block's gain rises to
       twice (x+z)/4 at the edge of its square).  Each candidate runs 10 s of
       a 1 rad step on the sampled linear Table 1 plant (:func:`fast_response`);
       those with peak |τ| above the cap are rejected.  **The cap is the
       hybrid's own peak torque** on the same link and step
       (:func:`hybrid_peak_torque`: M_θθ(0) K_P θ_d = 7.811 N m), so the two
       controllers are compared at an equal torque budget (an earlier preset
       used a 10 N m cap, above the hybrid's, which decided the paper's
       "hybrid has the higher initial torque" claim by itself).  The score is
       ITAE/(1 rad s²) + (RMS w_tip after 3 s)/(0.25 mm); the lowest wins.
       Then, with that hub block, the vibration block's L_vib ∈ {250, 1000,
       4000, 10⁶} and integral time T_i,vib ∈ {∞, 8, 4, 2, 1} s by the same
       score.
    4. L_d = 10⁶ for both D blocks: ≥ 1000x their largest input (kd times
       the output rate, below 10³ here).  A D block outside its linear range
       leaves a (−1)^n torque component that the z = −1 pole of the
       recursion never damps (measured with :func:`torque_alternation` in the
       tests: thousands of sign changes of Δτ at L_d = 300, none at 10⁶).

    *Result* (``tune_fuzzy()``: 131 candidates, 48 simulated in stage 1 --
    the rest exceed the cap at their first sample -- and 19 in stage 2; ~15 s):

    ====  ====  =====  =====  =====  ======  ======  =====  =====  =====
    ω_r   T_i   L/z_0  L_vib  score  ITAE    w_res   t_s    OS     peak
    ====  ====  =====  =====  =====  ======  ======  =====  =====  =====
    4     1     1/8    1e6    1.076  0.589   122 µm  3.18   5.6 %  6.30
    3     2     1/4    1e6    1.099  0.749   87 µm   2.72   0.3 %  7.04
    3     1.5   1/4    1e6    1.198  0.836   90 µm   4.19   6.4 %  7.05
    4     1.5   1/8    1e6    1.384  0.938   112 µm  3.29   0.0 %  6.28
    2.5   2     1/3    1e6    1.755  1.259   124 µm  5.26   9.2 %  6.52
    ====  ====  =====  =====  =====  ======  ======  =====  =====  =====

    (t_s: 2 % settling, s; peak: max |τ|, N m, always the first sample; no
    vibration integral.)  Stage 2, the vibration block's integral, with the
    winner's hub block (score; L_vib = 10⁶ / 4000 / 1000 / 250):

    ==========  =====  =====  =====  =====
    T_i,vib     1e6    4000   1000   250
    ==========  =====  =====  =====  =====
    ∞ (ki = 0)  1.076  1.082  1.098  1.312
    8 s         1.096  1.102  1.117  1.322
    4 s         1.115  1.121  1.135  1.331
    2 s         1.154  1.159  1.172  1.348
    1 s         1.228  1.232  1.243  1.382
    ==========  =====  =====  =====  =====

    **Why the vibration block has no integral (measured):** every
    integral time makes the score worse, monotonically with K_I (ITAE 0.589
    → 0.600 → 0.611 → 0.634 → 0.681 rad s², overshoot 5.6 → 6.8 %, settling
    3.18 → 3.43 s from ∞ to 1 s); the deflection rests at zero without help
    and a second integrator on the one torque only fights the hub's.  So
    the vibration block is a fuzzy P+D (ki = 0), the hub block a fuzzy PI+D.

    ki = 0 (no integral) is not offered to the hub: the incremental PI sums
    increments, and whenever F is outside its linear range (the first
    sample of a step, at any finite L) the sum is not K_P e, so without an
    integral the loop keeps a hub error that depends on L and on the step
    height (for L < z_0: e_ss ≈ e(0) − K_uPI L/(2 K_P) on the hub loop) --
    measured in the tests.
    """

    hub: FuzzyBlockGains
    vib: FuzzyBlockGains
    design: FuzzyDesign | None = None
    note: str = ""

    def __post_init__(self):
        for name in ("hub", "vib"):
            if not isinstance(getattr(self, name), FuzzyBlockGains):
                raise TypeError(f"{name} must be a FuzzyBlockGains, got "
                                f"{type(getattr(self, name)).__name__}.")
        if self.design is not None and not isinstance(self.design, FuzzyDesign):
            raise TypeError(f"design must be a FuzzyDesign or None, got {type(self.design).__name__}.")
        if not isinstance(self.note, str):
            raise TypeError(f"note must be a string, got {type(self.note).__name__}.")
    def __repr__(self) -> str:     # short: gains to 3 digits, no float noise
        from .readout import repr_fuzzy_preset

        return repr_fuzzy_preset(self)

    def blocks(self, dt=None, *, hub_name="hub", vib_name="vib"):
        """The two fuzzy_pid systems (hub, vib) at period ``dt`` (default the preset's).

        Named ``hub`` (inputs theta_ref, theta; output u_r) and ``vib``
        (inputs w_tip_ref, w_tip; output u_vib), as :func:`fuzzy_loop` uses them.
        """
        check_name("hub_name", hub_name)
        check_name("vib_name", vib_name)
        return (self.hub.block(dt, name=hub_name, inputs=("theta_ref", "theta"), outputs="u_r"),
                self.vib.block(dt, name=vib_name, inputs=("w_tip_ref", "w_tip"), outputs="u_vib"))


def _rigid_inertia(link) -> float:
    return float(link.rigid_inertia(None))


def design_preset(design: FuzzyDesign, link=None, dt=1e-3, *, kp=PAPER_KP, kd_hub=PAPER_KD_HUB,
                  kd_vib=PAPER_KD_VIB, L_d=_L_D, note="") -> FuzzyPreset:
    """Fuzzy scalings from design numbers, by the small-signal equivalence.

    Parameters
    ----------
    design : FuzzyDesign
        Bandwidth, integral time, L ratio and vibration gains.
    link : FlexibleLink, optional
        Link whose rigid inertia J = M_θθ(0) (kg m²) sets the hub gains;
        default ``FlexibleLink(TABLE1, 1)``.
    dt : float, optional
        Sample period T, s.
    kp, kd_hub, kd_vib : float, optional
        Input scalings (the paper's 4000, 800, 600).
    L_d : float, optional
        Universe of both D blocks.
    note : str, optional
        Stored in the preset.

    Returns
    -------
    FuzzyPreset
        hub: K_uPI = 4T J ω²/kp, ki = kp/T_i, K_uD = 8 J ω/kd_hub,
        L = L_ratio kp r/T; vib: K_uPI = 4T K_Pf/kp, ki = kp/T_i,vib (0 for inf),
        K_uD = 4 K_Df/kd_vib, L = L_vib.
    """
    if not isinstance(design, FuzzyDesign):
        raise TypeError(f"design must be a FuzzyDesign, got {type(design).__name__}.")
    dt = check_positive("dt", dt)
    kp = check_positive("kp", kp)
    kd_hub = check_positive("kd_hub", kd_hub)
    kd_vib = check_positive("kd_vib", kd_vib)
    L_d = check_universe("L_d", L_d)
    if link is None:
        from .model import FlexibleLink
        from .params import TABLE1
        link = FlexibleLink(TABLE1, 1)
    _check_link(link)
    J = _rigid_inertia(link)
    try:
        KP = J * design.omega_r ** 2
    except OverflowError:
        raise ValueError(f"design.omega_r = {design.omega_r:g} rad/s is too large: K_P = J omega_r^2 "
                         "overflows.") from None
    KD = 2.0 * J * design.omega_r
    try:
        with np.errstate(all="ignore"):
            hub = FuzzyBlockGains(kp=kp, ki=kp / design.integral_time, kd=kd_hub,
                                  kupi=4 * dt * KP / kp, kud=4 * KD / kd_hub,
                                  L=design.L_ratio * kp * design.reference / dt, L_d=L_d, dt=dt)
            vib = FuzzyBlockGains(kp=kp, ki=kp / design.vib_integral_time, kd=kd_vib,
                                  kupi=4 * dt * design.vib_kp / kp,
                                  kud=4 * design.vib_kd / kd_vib, L=design.L_vib, L_d=L_d, dt=dt)
    except ValueError as exc:
        raise ValueError(f"design_preset: the scalings made from design (L_ratio = {design.L_ratio:g}, "
                         f"reference = {design.reference:g} rad), dt = {dt:g} s, kp = {kp:g}, "
                         f"kd_hub = {kd_hub:g}, kd_vib = {kd_vib:g} are out of range: {exc}") from None
    return FuzzyPreset(hub=hub, vib=vib, design=design, note=note)


#: Design numbers of :data:`PAPER_FUZZY` (result of :func:`tune_fuzzy`).
PAPER_FUZZY_DESIGN = FuzzyDesign(omega_r=4.0, integral_time=1.0, L_ratio=1 / 8, vib_kp=95.0,
                                 vib_kd=19.0, L_vib=1.0e6)

#: The preset: ``design_preset(PAPER_FUZZY_DESIGN, FlexibleLink(TABLE1, 1), 1e-3)``
#: written out.  Equivalent PIDs: hub K_P = 25.00 N m/rad, K_I = 25.00 N m/(rad s),
#: K_D = 12.50 N m s/rad; vibration K_P = 95 N m/m, K_D = 19 N m s/m.
PAPER_FUZZY = FuzzyPreset(
    hub=FuzzyBlockGains(kp=4000.0, ki=4000.0, kd=800.0, kupi=2.4995933440000002e-05,
                        kud=0.0624898336, L=500000.0, L_d=1.0e6, dt=1e-3),
    vib=FuzzyBlockGains(kp=4000.0, ki=0.0, kd=600.0, kupi=9.5e-05, kud=0.12666666666666668,
                        L=1.0e6, L_d=1.0e6, dt=1e-3),
    design=PAPER_FUZZY_DESIGN,
    note="tune_fuzzy() on FlexibleLink(TABLE1, 1), T = 1 ms, torque cap = the hybrid's peak "
         "(7.811 N m); see FuzzyPreset.",
)


# --------------------------------------------------------------------------
# Loops
# --------------------------------------------------------------------------
def _check_link(link):
    for attr in ("n_modes", "mass_matrix", "rigid_inertia", "linear", "nonlinear", "phi_tip"):
        if not hasattr(link, attr):
            raise TypeError(f"link must be a flexctl.FlexibleLink (missing {attr!r}), got "
                            f"{type(link).__name__}.")
    return link


def vibration_sign(link) -> int:
    """Sign s with which the vibration block's output enters τ: τ = u_r + s·u_vib.

    Parameters
    ----------
    link : FlexibleLink

    Returns
    -------
    int
        ``coupling_signs(link)[0] * sign(phi_1(L))``: the sign of the torque's
        coupling to mode 1 as seen at the tip, b_1 φ_1(L) with
        b = M(0)⁻¹[1:, 0] (:func:`flexctl.hybrid.coupling_signs`).

    Notes
    -----
    In the linear range the block gives u_vib = −K_Pf w − K_Df ẇ (error 0 − w,
    D on the measured w).  Mode 1 obeys δ̈_1 = b_1 τ + …, and
    w ≈ φ_1(L) δ_1, so τ = s u_vib puts −|b_1 φ_1(L)| K_Df ẇ into ẅ: damping.
    The opposite sign pumps the mode (tested).  With several modes, w_tip
    sums them and the sign follows mode 1, the mode the paper controls;
    for Table 1 it agrees with the sign of the whole tip coupling
    Σ_i φ_i(L) b_i for up to 3 modes.

    Examples
    --------
    >>> from flexctl import TABLE1, FlexibleLink
    >>> vibration_sign(FlexibleLink(TABLE1, 1))
    -1
    """
    _check_link(link)
    return int(coupling_signs(link)[0] * np.sign(np.asarray(link.phi_tip, dtype=float)[0]))


def _sampled_link(link, plant, dt):
    plant = check_choice("plant", plant, PLANTS)
    cont = link.nonlinear(name="link") if plant == "nonlinear" else link.linear(name="link")
    return plant, sampled(cont, dt, name="link")


def _check_sign(value):
    try:
        if isinstance(value, (str, bytes)):
            raise TypeError
        s = float(value)
    except (TypeError, ValueError, OverflowError) as exc:
        raise ValueError(f"vib_sign must be +1 or -1, got {value!r}.") from exc
    if s not in (1.0, -1.0):
        raise ValueError(f"vib_sign must be +1 or -1, got {value!r}.")
    return int(s)


def _check_fuzzy_block(role, sys, dt):
    if not isinstance(sys, ct.NonlinearIOSystem):
        raise TypeError(f"{role} must be a control IO system made by flexctl.fuzzy_pid, got "
                        f"{type(sys).__name__}.")
    if sys.ninputs != 2 or sys.noutputs != 1:
        raise ValueError(f"{role} must have 2 inputs (reference, measured) and 1 output, like "
                         f"fuzzy_pid; got inputs {sys.input_labels}, outputs {sys.output_labels}.")
    if sys.dt in (0, None) or sys.dt is True or not math.isclose(sys.dt, dt, rel_tol=1e-9):
        raise ValueError(f"{role} must be discrete-time with the loop's period dt = {dt!r} s; "
                         f"got dt = {sys.dt!r}. Make it with fuzzy_pid(..., dt={dt!r}).")


def fuzzy_loop(link, hub=_DEFAULT, vib=_DEFAULT, dt=1e-3, plant="nonlinear", *, vib_sign=None,
               name="fuzzy") -> ct.InterconnectedSystem:
    """Fuzzy (PI+D)^2 closed loop of the paper's Fig. 3, sampled at ``dt``.

    Parameters
    ----------
    link : FlexibleLink
        The link (any number of modes, or :func:`flexctl.paper_link`).
    hub : control.NonlinearIOSystem or FuzzyBlockGains, optional
        Fuzzy PI+D on the hub angle, from :func:`~flexctl.fuzzy_controller.fuzzy_pid`
        at period ``dt``: input 0 the reference (driven by ``theta_ref``),
        input 1 the measurement (driven by ``theta``), one output = u_r [N m].
        A :class:`FuzzyBlockGains` is made into such a block (named ``hub``).
        Default ``PAPER_FUZZY.hub`` at ``dt``.
    vib : control.NonlinearIOSystem, FuzzyBlockGains or None, optional
        Fuzzy PI+D on the tip deflection: input 0 the reference (held at 0),
        input 1 the measurement (driven by ``w_tip``), one output u_vib [N m]
        (a FuzzyBlockGains is made into a block named ``vib``).
        Default ``PAPER_FUZZY.vib`` at ``dt``; ``None``: hub loop only (u_f ≡ 0).
    dt : float, optional
        Sample period T, s (> 0).  The preset's K_uPI is scaled by T/1 ms
        (:meth:`FuzzyBlockGains.at`), which keeps its equivalent PID.
    plant : {"nonlinear", "linear"}, optional
        ``sampled(link.nonlinear())`` (RK4 over each period, τ held) or
        ``sampled(link.linear())`` (exact ZOH).
    vib_sign : {+1, -1}, optional
        Override the derived sign of u_vib in τ (for the negative test only);
        default :func:`vibration_sign`.
    name : str, optional
        Name of the loop.

    Returns
    -------
    control.InterconnectedSystem
        Discrete-time (``dt``).  Input ``theta_ref`` [rad].  Outputs, as
        :func:`~flexctl.hybrid.hybrid_loop`: the link's outputs (``theta``,
        ``theta_dot``, ``w_tip``, ``w_tip_dot``, ``y_tip``, ``y_tip_dot``,
        ``root_curvature``, ``delta_i``, ``delta_i_dot``), then ``tau``,
        ``u_r`` (hub block), ``u_f`` = s·u_vib (the flexible part of τ)
        [N m] and ``theta_error`` = θ_d − θ [rad]; τ = u_r + u_f.
        Attributes ``vib_sign``, ``plant``, ``preset`` (the FuzzyPreset or
        None for foreign blocks) and ``fuzzy_blocks`` (the sampled link, hub,
        vib systems; used by :func:`fast_response`).

    Raises
    ------
    ValueError
        For dt ≤ 0 or not finite, an unknown ``plant``, a bad ``vib_sign``,
        blocks that are not 2-input/1-output discrete systems at ``dt``, or
        clashing block names.

    Notes
    -----
    At each sample nT the blocks read θ(nT), w(nT) and the reference,
    τ(nT) = u_r(nT) + s u_vib(nT) is held over [nT, nT + T), and the link
    is integrated over the period (:func:`flexctl.sampling.sampled`).  The
    link output has no feedthrough, so the blocks' direct feedthrough makes
    no algebraic loop.  Start from the zero state (the blocks' start-up
    takes e(−T) = 0 and y at rest, see :func:`~flexctl.fuzzy_controller.fuzzy_pid`).

    Examples
    --------
    >>> from flexctl import TABLE1, FlexibleLink
    >>> from flexctl.fuzzy_loops import fuzzy_loop
    >>> loop = fuzzy_loop(FlexibleLink(TABLE1, 1))
    >>> loop.dt, loop.input_labels, loop.vib_sign
    (0.001, ['theta_ref'], -1)
    """
    _check_link(link)
    dt = check_positive("dt", dt)
    check_name("name", name)
    plant, link_d = _sampled_link(link, plant, dt)
    preset = None
    if hub is _DEFAULT or vib is _DEFAULT:
        hub_p, vib_p = PAPER_FUZZY.blocks(dt)
        if hub is _DEFAULT and vib is _DEFAULT:
            preset = PAPER_FUZZY
        hub = hub_p if hub is _DEFAULT else hub
        vib = vib_p if vib is _DEFAULT else vib
    if isinstance(hub, FuzzyBlockGains):
        hub = hub.block(dt, name="hub", inputs=("theta_ref", "theta"), outputs="u_r")
    if isinstance(vib, FuzzyBlockGains):
        vib = vib.block(dt, name="vib", inputs=("w_tip_ref", "w_tip"), outputs="u_vib")
    _check_fuzzy_block("hub", hub, dt)
    if vib is not None:
        _check_fuzzy_block("vib", vib, dt)
    s = vibration_sign(link) if vib_sign is None else _check_sign(vib_sign)
    names = [link_d.name, hub.name] + ([vib.name] if vib is not None else [])
    if len(set(names)) != len(names):
        raise ValueError(f"hub and vib need distinct names other than 'link'; got hub.name = "
                         f"{hub.name!r}, vib.name = {getattr(vib, 'name', None)!r}.")

    #  theta_ref --+-----------------------------------------------------> (+)--> theta_error
    #              | ref                                                    ^ -theta
    #              v                                                        |
    #        +-----------+ u_r                                              |
    #        | hub fuzzy |-----+   tau(nT) = u_r + u_f   +----------------+ |
    #   +--->| PI+D    y |     +--->( + )--- ZOH ------->| link, sampled  |-+--> theta, theta_dot,
    #   |    +-----------+            ^  held [nT,nT+T)  | (RK4 or exact) |      w_tip, y_tip, ...,
    #   |    +-----------+ u_vib      | u_f              +----------------+      delta_i, delta_i_dot
    #   | 0->| vib fuzzy |---->[ s ]--+                       |         |
    #   |    | PI+D    y |<-------------- w_tip ---------------+         |
    #   |    +-----------+                                              |
    #   +------------------------- theta -------------------------------+
    #
    # s = vibration_sign(link) (mode-1 torque coupling seen at the tip).
    hub_out = f"{hub.name}.{hub.output_labels[0]}"
    conn = [[f"{hub.name}.{hub.input_labels[1]}", "link.theta"]]
    tau_sum = ["link.tau", hub_out]
    ignore = []
    if vib is not None:
        vib_term = (vib.name, vib.output_labels[0], float(s))
        conn.append([f"{vib.name}.{vib.input_labels[1]}", "link.w_tip"])
        tau_sum.append(vib_term)
        ignore.append(f"{vib.name}.{vib.input_labels[0]}")     # reference held at 0
        uf = [vib_term]
    else:
        uf = []
    conn.append(tau_sum)
    outputs = list(link_d.output_labels) + ["tau", "u_r", "u_f", "theta_error"]
    # every output a block output (print(loop) works): tau = u_r + s u_vib of the blocks'
    # outputs, theta_error from a summing junction (flexctl._wiring)
    conn.append([f"{ERROR_SUM}.theta", "link.theta"])
    outlist = [f"link.{o}" for o in link_d.output_labels] + [
        tau_sum[1:], hub_out, uf, f"{ERROR_SUM}.theta_error"]
    blocks = [link_d, hub] + ([vib] if vib is not None else []) + [error_junction(dt)]
    loop = ct.interconnect(blocks, connections=conn,
                           inplist=[[f"{hub.name}.{hub.input_labels[0]}", f"{ERROR_SUM}.theta_ref"]],
                           inputs=["theta_ref"], outlist=outlist, outputs=outputs,
                           ignore_inputs=ignore, dt=dt, name=name)
    loop.vib_sign = s
    loop.plant = plant
    loop.preset = preset
    loop.fuzzy_blocks = (link_d, hub, vib)
    return loop


def _controller_substeps(block, dt):
    """RK4 substeps for a sampled controller: its linearization, and its reset time if it has one."""
    if block.nstates == 0:
        return 1
    n = rk4_substeps(block, dt)
    reset = getattr(block, "reset_time", None)
    if reset:
        # |λ| h <= 0.5 on the reset decay dI/dt = -I/reset: RK4 then matches
        # exp(-h/reset) to 4e-4 relative per substep.
        n = max(n, math.ceil(dt / (0.5 * reset) - 1e-9))
        from ._guards import MAX_SUBSTEPS
        if n > MAX_SUBSTEPS:
            raise ValueError(f"dt = {dt:g} s needs {n:,} RK4 substeps per sample to resolve the "
                             f"{block.name!r} block's reset time {reset:g} s, more than the limit of "
                             f"{MAX_SUBSTEPS:,}; shorten dt (at most {MAX_SUBSTEPS * 0.5 * reset:g} s).")
    return n


def sampled_hybrid_loop(link, pd=_DEFAULT, smc=_DEFAULT, dt=1e-3, plant="nonlinear", *,
                        name="hybrid_sampled") -> ct.InterconnectedSystem:
    """The hybrid loop of :func:`~flexctl.hybrid.hybrid_loop` as a digital controller at ``dt``.

    Parameters
    ----------
    link : FlexibleLink
        The link.
    pd : control IO system, optional
        Continuous rigid controller with output ``u_r``; default
        ``augmented_pd(link, nonlinear=(plant == "nonlinear"))``.
    smc : control IO system or None, optional
        Continuous flexible controller with output ``u_f``; default
        ``pi_smc(link)``; None: PD only.
    dt : float, optional
        Sample period T, s (> 0).
    plant : {"nonlinear", "linear"}, optional
        The link model, sampled like the blocks.
    name : str, optional
        Name of the loop.

    Returns
    -------
    control.InterconnectedSystem
        Discrete-time (``dt``), with the input and output names of
        ``hybrid_loop(link, pd, smc, plant)`` (``theta_ref``; link outputs,
        ``tau``, ``u_r``, ``u_f``, ``theta_error``, and the smc's
        ``sigma_i``).  Attributes ``law``, ``plant``, ``substeps`` (RK4
        substeps of each sampled block) and ``hybrid_blocks`` (the continuous
        pd and smc blocks, smc None for PD only; read by
        :func:`flexctl.codegen.export_c`).

    Raises
    ------
    ValueError
        For dt ≤ 0, an unknown plant, blocks without the needed output, with
        inputs the loop does not provide, or already discrete.

    Notes
    -----
    Each block is discretized with :func:`flexctl.sampling.sampled` -- its
    own continuous right-hand side integrated over the period with its
    inputs held -- and its output is read at the sample: the controller sees
    the link's outputs at nT, and τ(nT) = u_r(nT) + u_f(nT) is held over
    [nT, nT + T) (zero-order hold).  The static PD has no state; the sliding
    mode's integral is integrated by RK4 with enough substeps for its reset
    decay (:func:`~flexctl.hybrid.pi_smc`'s ``reset_time``).  The
    difference from the continuous loop is the hold: a delay of about T/2.

    Examples
    --------
    >>> from flexctl import TABLE1, FlexibleLink
    >>> from flexctl.fuzzy_loops import sampled_hybrid_loop
    >>> loop = sampled_hybrid_loop(FlexibleLink(TABLE1, 1))
    >>> loop.dt, loop.input_labels
    (0.001, ['theta_ref'])
    """
    _check_link(link)
    dt = check_positive("dt", dt)
    check_name("name", name)
    plant, link_d = _sampled_link(link, plant, dt)
    has_smc = smc is not None
    pd, smc, law, ref_all = resolve_hybrid_blocks(
        link, link_d, pd, smc, plant, dt=dt, dt_reason="(sampled_hybrid_loop samples it itself)")
    smc_d = smc  # the zero block is already discrete; a real smc is sampled below
    substeps = {pd.name: _controller_substeps(pd, dt)}
    pd_d = sampled(pd, dt, substeps=substeps[pd.name], name=pd.name)
    if has_smc:
        substeps[smc.name] = _controller_substeps(smc, dt)
        smc_d = sampled(smc, dt, substeps=substeps[smc.name], name=smc.name)

    #                      theta_ref (+ theta_ref_dot, theta_ref_ddot)
    #   --------------------+---------------------------------------> (+) theta_error
    #                       v                                          ^ -theta
    #            +-----------------------+ u_r(nT)                     |
    #       +--->| pd (sampled: outputs  |------+                      |
    #       |    |  at nT, no state)     |      | tau(nT) = u_r + u_f  |
    #       |    +-----------------------+      v                      |
    #       |                                 ( + ) -- ZOH --> +---------------+
    #       |    +-----------------------+      ^              | link, sampled |--+--> theta, ...,
    #       +--->| smc (sampled: integral|------+              | (RK4 / exact) |  |    w_tip, y_tip,
    #       |    |  by RK4, input held)  | u_f(nT)             +---------------+  |    delta_i, ...
    #       |    +-----------------------+                                      |
    #       +--------------- theta, theta_dot, delta_i, delta_i_dot (at nT) ----+
    loop = wire_hybrid(link_d, pd_d, smc_d, ref_all, name, dt=dt)
    loop.law = law
    loop.plant = plant
    loop.substeps = substeps
    loop.hybrid_blocks = (pd, smc if has_smc else None)   # continuous blocks (for export_c)
    return loop


# --------------------------------------------------------------------------
# Fast stepping of a fuzzy loop
# --------------------------------------------------------------------------
def fast_response(loop, tf=10.0, reference=1.0) -> ct.TimeResponseData:
    """Step response of a :func:`fuzzy_loop` without python-control's interconnect overhead.

    Parameters
    ----------
    loop : control.InterconnectedSystem
        A loop made by :func:`fuzzy_loop` (it carries ``fuzzy_blocks``).
    tf : float, optional
        Final time, s (> 0).
    reference : float, optional
        Step height, rad, applied from t = 0.

    Returns
    -------
    control.TimeResponseData
        On ``arange(0, tf + dt/2, dt)``, with the loop's outputs (same
        names and order) and input ``theta_ref``; the same samples as
        ``flexctl.simulation.simulate(loop, tf, reference)`` (to rounding).

    Notes
    -----
    Calls the very blocks of the loop -- ``updfcn``/``outfcn`` of the
    sampled link and of the two fuzzy_pid systems -- in the loop's order
    (measure at nT, blocks, τ = u_r + s u_vib, integrate the link over the
    period), so there is one implementation of the dynamics; only the
    wiring is written out here.  A 10 s, 1 ms run takes ~2.2 s on the
    nonlinear Table 1 link and ~0.35 s on the linear one, against ~5.4 s
    and ~3.1 s through the interconnect (python-control propagates the
    interconnect's outputs through several passes per call).
    """
    blocks = getattr(loop, "fuzzy_blocks", None)
    if blocks is None:
        raise TypeError("loop must be made by flexctl.fuzzy_loops.fuzzy_loop (it has no "
                        "'fuzzy_blocks').")
    from .simulation import MAX_STATE, _check_bounds, _diverged, _worst

    tf = check_positive("tf", tf)
    reference = check_real("reference", reference)
    if not abs(reference) < MAX_STATE:
        raise ValueError(f"reference must satisfy |reference| < {MAX_STATE:g} rad (states beyond "
                         f"count as divergence), got {show(reference)}.")
    warn_reference(reference)
    link_d, hub, vib = blocks
    dt = float(loop.dt)
    if tf < dt:
        raise ValueError(f"tf must be at least the loop's sampling time dt = {dt:g} s, got {tf:g}.")
    grid_points(tf, dt, step_name="dt (the loop's sampling time)")
    s = float(loop.vib_sign)
    t = np.arange(0.0, tf + dt / 2, dt)
    n = t.size
    lab = list(link_d.output_labels)
    i_th, i_w = lab.index("theta"), lab.index("w_tip")
    p_link = link_d.params
    f_link, g_link = link_d.updfcn, link_d.outfcn
    f_hub, g_hub = hub.updfcn, hub.outfcn
    xl = np.zeros(link_d.nstates)
    xh = np.zeros(hub.nstates)
    xv = np.zeros(vib.nstates) if vib is not None else None
    ny = len(lab)
    Y = np.empty((ny + 4, n))
    X = np.empty((loop.nstates, n))
    zero = np.zeros(1)
    for k in range(n):
        tk = t[k]
        _check_bounds(link_d, xl, tk, MAX_STATE)
        y = np.asarray(g_link(tk, xl, zero, p_link), dtype=float)
        uh = np.array([reference, y[i_th]])
        ur = float(g_hub(tk, xh, uh, {})[0])
        X[:xl.size, k] = xl
        X[xl.size:xl.size + xh.size, k] = xh
        new_h = f_hub(tk, xh, uh, {})
        if vib is not None:
            uv = np.array([0.0, y[i_w]])
            uf = s * float(vib.outfcn(tk, xv, uv, {})[0])
            X[xl.size + xh.size:, k] = xv
            xv = np.asarray(vib.updfcn(tk, xv, uv, {}), dtype=float)
        else:
            uf = 0.0
        tau = ur + uf
        Y[:ny, k] = y
        Y[ny:, k] = (tau, ur, uf, reference - y[i_th])
        if not math.isfinite(tau):
            name, v = _worst(["tau", "u_r", "u_f"], [tau, ur, uf])
            raise _diverged(loop.name, name, tk, v, MAX_STATE)
        xh = np.asarray(new_h, dtype=float)
        xl = np.asarray(f_link(tk, xl, np.array([tau]), p_link), dtype=float)
    return ct.TimeResponseData(t, Y, X, np.full((1, n), reference), issiso=False,
                               output_labels=list(loop.output_labels),
                               state_labels=list(loop.state_labels), input_labels=["theta_ref"],
                               sysname=loop.name, title="Fast response of " + loop.name)


class Alternation(NamedTuple):
    """Sample-to-sample alternation of the torque (the (−1)^n mode of the D recursion)."""

    sign_changes: int   #: sign changes of Δτ with |Δτ| > tol on both sides
    amplitude: float    #: amplitude of the (−1)^n component of τ, N m


def torque_alternation(response, after=1.0, tol=1e-6) -> Alternation:
    r"""Measure a (−1)^n component of τ in a sampled response.

    Parameters
    ----------
    response : control.TimeResponseData
        With an output ``tau`` [N m] on a uniform grid.
    after : float, optional
        Only samples at t ≥ ``after`` (s) count (skip the start-up).
    tol : float, optional
        Increments |Δτ| ≤ tol (N m) are treated as zero when counting sign
        changes (rounding noise changes sign at random).

    Returns
    -------
    Alternation
        ``sign_changes``: how often Δτ changes sign (both increments above
        ``tol``); ``amplitude``: :math:`|\overline{(-1)^n d_n}|` with
        :math:`d_n = (\tau_n - (\tau_{n-1} + \tau_{n+1})/2)/2`, the mean
        over the window -- exactly a for a component :math:`a(-1)^n`, while
        a smooth τ (d_n ≈ −τ'' T²/4, slowly varying) nearly averages out.

    Examples
    --------
    >>> import numpy as np, control as ct
    >>> from flexctl.fuzzy_loops import torque_alternation
    >>> t = np.arange(0, 2, 1e-3)
    >>> tau = np.exp(-t) + 1e-3 * (-1.0) ** np.arange(t.size)
    >>> resp = ct.TimeResponseData(t, tau[None, :], output_labels=["tau"], issiso=False)
    >>> alt = torque_alternation(resp)
    >>> alt.sign_changes, round(alt.amplitude, 6)
    (998, 0.001)
    """
    check_response("response", response)
    labels = list(response.output_labels)
    if "tau" not in labels:
        raise ValueError(f"response has no output 'tau'; its outputs are {labels}.")
    after = check_real("after", after)
    tol = check_nonnegative("tol", tol)
    y = np.asarray(response.y, dtype=float)
    t = np.asarray(response.time, dtype=float).reshape(-1)
    if y.size != len(labels) * t.size:
        raise ValueError(f"response must hold one trace (outputs x time), got outputs of shape "
                         f"{y.shape} for {t.size} times.")
    tau = y.reshape(len(labels), -1)[labels.index("tau")]
    if not (np.all(np.isfinite(tau)) and np.all(np.isfinite(t))):
        raise ValueError("response holds non-finite times or torques tau.")
    m = t >= after
    tau = tau[m]
    if tau.size < 3:
        raise ValueError(f"response must have at least 3 samples after t = {after} s.")
    d = np.diff(tau)
    big = np.abs(d) > tol
    changes = int(np.sum((d[1:] * d[:-1] < 0) & big[1:] & big[:-1]))
    dn = (tau[1:-1] - 0.5 * (tau[:-2] + tau[2:])) / 2.0
    sign = np.where(np.arange(dn.size) % 2 == 0, 1.0, -1.0)
    return Alternation(changes, float(abs(np.mean(sign * dn))))


# --------------------------------------------------------------------------
# Tuning
# --------------------------------------------------------------------------
def _loop_rows(link):
    """A, B and the output rows theta, theta_dot, w_tip, w_tip_dot of the linear link."""
    P = link.linear()
    C = np.asarray(P.C)
    lab = list(P.output_labels)
    rows = np.array([C[lab.index(k)] for k in ("theta", "theta_dot", "w_tip", "w_tip_dot")])
    return np.asarray(P.A), np.asarray(P.B), rows


def _closed_loop_poles(mats, kp, kd, kpf, kdf, sign):
    """Poles of the linear link with τ = −kp θ − kd θ̇ + sign(−kpf w − kdf ẇ) (continuous equivalent)."""
    A, B, rows = mats
    K = np.array([-kp, -kd, -sign * kpf, -sign * kdf]) @ rows
    return np.linalg.eigvals(A + B @ K[None, :])


def vibration_design(link, omega_r, kpf_grid=None, kdf_grid=None):
    """Equivalent (K_Pf, K_Df) of the vibration block that best damp the linear loop.

    Parameters
    ----------
    link : FlexibleLink
        Design link (its ``linear()`` model).
    omega_r : float
        Rigid bandwidth of the hub PD, rad/s (K_P = J ω², K_D = 2 J ω).
    kpf_grid, kdf_grid : array_like, optional
        Candidate K_Pf [N m/m] and K_Df [N m s/m]; defaults
        ``0..200`` by 5 and ``0..60`` by 1.

    Returns
    -------
    dict
        ``vib_kp``, ``vib_kd`` (the maximizer, first on ties), ``zeta_min``
        (smallest damping ratio of the closed-loop poles) and ``poles``.

    Notes
    -----
    Continuous equivalent of the linear range: τ = −K_P θ − K_D θ̇ + K_P θ_d
    + s(−K_Pf w − K_Df ẇ), s = :func:`vibration_sign`; the hub integral is
    left out (it is slow and is chosen afterwards).
    """
    _check_link(link)
    omega_r = check_positive("omega_r", omega_r)
    kpf_grid = np.arange(0.0, 200.0 + 1e-9, 5.0) if kpf_grid is None else \
        check_finite_array("kpf_grid", kpf_grid, ndim=1, min_size=1, max_abs=1e100)
    kdf_grid = np.arange(0.0, 60.0 + 1e-9, 1.0) if kdf_grid is None else \
        check_finite_array("kdf_grid", kdf_grid, ndim=1, min_size=1, max_abs=1e100)
    if kpf_grid.size * kdf_grid.size > 1_000_000:
        raise ValueError(f"kpf_grid x kdf_grid has {kpf_grid.size * kdf_grid.size:,} candidates, more "
                         "than the limit of 1,000,000.")
    J = _rigid_inertia(link)
    try:
        kp, kd = J * omega_r ** 2, 2 * J * omega_r
    except OverflowError:
        kp = kd = math.inf
    if not (math.isfinite(kp) and kp > 0 and math.isfinite(kd) and kd > 0):
        raise ValueError(f"omega_r = {omega_r:g} rad/s gives the hub gains K_P = J omega_r^2 = {kp:g}, "
                         f"K_D = 2 J omega_r = {kd:g}, which must be finite and positive.")
    s = vibration_sign(link)
    mats = _loop_rows(link)
    best = None
    for kdf in kdf_grid:
        for kpf in kpf_grid:
            with np.errstate(all="ignore"):
                ev = _closed_loop_poles(mats, kp, kd, kpf, kdf, s)
                zeta = float(np.min(-ev.real / np.abs(ev)))
            if not np.isfinite(zeta):
                raise ValueError(f"The closed-loop poles are not finite for K_Pf = {kpf:g}, K_Df = "
                                 f"{kdf:g} (kpf_grid, kdf_grid) with omega_r = {omega_r:g}: the gains "
                                 "are too large.")
            if best is None or zeta > best["zeta_min"] + 1e-12:
                best = {"vib_kp": float(kpf), "vib_kd": float(kdf), "zeta_min": zeta, "poles": ev}
    return best


@dataclass(frozen=True)
class FuzzyTuning:
    """Result of :func:`tune_fuzzy`.

    Attributes
    ----------
    preset : FuzzyPreset
        The winner.
    design : FuzzyDesign
        Its design numbers.
    score : float
        Its score.
    rows : tuple of dict
        Every candidate: design numbers, ``first_torque`` [N m], and for the
        simulated ones ``score``, ``itae``, ``residual_vibration``,
        ``peak_torque``, ``settling_time``, ``overshoot``,
        ``steady_state_error``; ``feasible`` (peak torque within the cap).
    vibration : dict
        ``{omega_r: vibration_design(...)}``.
    """

    preset: FuzzyPreset
    design: FuzzyDesign
    score: float
    rows: tuple = field(repr=False)
    vibration: dict = field(repr=False)


def _score_candidate(link, preset, dt, tf, reference, plant, tau_cap, itae_scale, vib_scale):
    hub, vib = preset.blocks(dt)
    loop = fuzzy_loop(link, hub, vib, dt, plant)
    from .simulation import SimulationError

    try:
        resp = fast_response(loop, tf, reference)
    except SimulationError as exc:       # a diverging candidate is infeasible, the search goes on
        nan = math.nan
        return {"score": math.inf, "itae": nan, "residual_vibration": nan, "peak_torque": nan,
                "settling_time": nan, "overshoot": nan, "steady_state_error": nan,
                "feasible": False, "error": str(exc)}
    m = step_metrics(resp, reference, residual_after=min(3.0, 0.5 * tf))
    score = m.itae / itae_scale + m.residual_vibration / vib_scale
    return {"score": score, "itae": m.itae, "residual_vibration": m.residual_vibration,
            "peak_torque": m.peak_torque, "settling_time": m.settling_time,
            "overshoot": m.overshoot, "steady_state_error": m.steady_state_error,
            "feasible": bool(m.peak_torque <= tau_cap)}


def hybrid_peak_torque(link, reference=1.0, kp=None) -> float:
    """Peak |τ| of the hybrid controller on a step: its torque at t = 0, N m.

    At rest δ = δ̇ = 0, so σ = 0 and u_f = 0, and the augmented PD gives
    u_r = M_θθ(0) K_P θ_d (:func:`flexctl.hybrid.augmented_pd_torque`); it is
    the hybrid's peak on the plants of :func:`flexctl.compare` (checked there).

    Parameters
    ----------
    link : FlexibleLink
        The link (its M_θθ(0), kg m²).
    reference : float, optional
        Step height θ_d, rad.
    kp : float, optional
        K_P of the augmented PD, 1/s² (default that of ``augmented_pd``: 5).
    """
    from .hybrid import augmented_pd, augmented_pd_torque

    _check_link(link)
    reference = check_real("reference", reference)
    if kp is None:
        import inspect

        kp = float(inspect.signature(augmented_pd).parameters["kp"].default)
    peak = abs(float(augmented_pd_torque(reference, 0.0, 0.0, check_positive("kp", kp), 0.0,
                                         _rigid_inertia(link))))
    if not math.isfinite(peak):
        raise ValueError(f"The hybrid's peak torque M_theta_theta(0) * kp * reference overflows for "
                         f"reference = {reference:g} rad and kp = {kp:g} 1/s^2: they are too large.")
    return peak
def _positive_list(name, values):
    """A non-empty 1-D sequence of finite positive floats, as a tuple."""
    arr = check_finite_array(name, values, ndim=1, min_size=1)
    if not np.all(arr > 0):
        raise ValueError(f"{name} must hold positive values, got {show(values)}.")
    return tuple(float(v) for v in arr)


def tune_fuzzy(link=None, *, dt=1e-3, omegas=(2.0, 2.5, 3.0, 4.0), integral_times=(4.0, 2.0, 1.5, 1.0),
               L_ratios=(1 / 8, 1 / 4, 1 / 3, 1 / 2, 1.0, 4.0, 64.0),
               L_vibs=(250.0, 1000.0, 4000.0, 1.0e6), vib_integral_times=(math.inf, 8.0, 4.0, 2.0, 1.0),
               tau_cap=None, tf=10.0, reference=1.0, plant="linear", itae_scale=1.0,
               vibration_scale=2.5e-4, verbose=False, progress=False) -> FuzzyTuning:
    """Choose the fuzzy scalings the paper does not give, by the procedure of :class:`FuzzyPreset`.

    Parameters
    ----------
    link : FlexibleLink, optional
        Design link; default ``FlexibleLink(TABLE1, 1)``.
    dt : float, optional
        Sample period T, s.
    omegas : sequence of float, optional
        Rigid bandwidths ω_r tried, rad/s.
    integral_times : sequence of float, optional
        Hub integral times T_i tried, s.
    L_ratios : sequence of float, optional
        Hub L / (kp·reference/T) tried.
    L_vibs : sequence of float, optional
        Vibration-block L tried (second stage).
    vib_integral_times : sequence of float, optional
        Vibration-block integral times T_i,vib = kp/ki tried in the second
        stage, s (``inf``: no integral), together with ``L_vibs``.
    tau_cap : float, optional
        Largest admissible peak |τ|, N m. Default: the hybrid controller's
        peak torque on the same link and step, :func:`hybrid_peak_torque`
        (the augmented PD's torque at t = 0, M_θθ(0) K_P θ_d), so that the
        two controllers are compared at an equal torque budget.
    tf : float, optional
        Length of each run, s.
    reference : float, optional
        Step height, rad.
    plant : {"linear", "nonlinear"}, optional
        Plant of the runs (default the sampled linear model: ~0.5 s a run).
    itae_scale, vibration_scale : float, optional
        Score = ITAE/itae_scale + residual_vibration/vibration_scale
        (rad s², m).
    verbose : bool, optional
        Print each candidate.
    progress : bool, optional
        Show a progress bar over the candidates (tqdm, on stderr).

    Returns
    -------
    FuzzyTuning
        The winner and the whole table.

    Notes
    -----
    Candidates whose first-sample torque already exceeds the cap (it is
    the hub PI's jump K_uPI F(ki r, kp r/T), computed from the block at
    rest) are not simulated.  With the defaults the search runs 67
    simulations (~15 s) and returns :data:`PAPER_FUZZY_DESIGN` (the table
    is in :class:`FuzzyPreset`).
    """
    if link is None:
        from .model import FlexibleLink
        from .params import TABLE1
        link = FlexibleLink(TABLE1, 1)
    _check_link(link)
    dt = check_positive("dt", dt)
    omegas = _positive_list("omegas", omegas)
    integral_times = _positive_list("integral_times", integral_times)
    L_ratios = _positive_list("L_ratios", L_ratios)
    L_vibs = _positive_list("L_vibs", L_vibs)
    try:
        vib_integral_times = tuple(float(v) for v in vib_integral_times)
    except (TypeError, ValueError):
        raise TypeError(f"vib_integral_times must be a sequence of numbers in (0, inf], got "
                        f"{show(vib_integral_times)}.") from None
    if not vib_integral_times or not all(v > 0 for v in vib_integral_times):
        raise ValueError(f"vib_integral_times must hold values in (0, inf] (inf: no integral), got "
                         f"{show(vib_integral_times)}.")
    verbose = check_bool("verbose", verbose)
    tf = check_positive("tf", tf)
    if dt > tf:
        raise ValueError(f"dt must not exceed tf = {tf:g} s, got {dt!r}.")
    reference = check_positive("reference", reference)
    tau_cap = hybrid_peak_torque(link, reference) if tau_cap is None else check_positive("tau_cap",
                                                                                          tau_cap)
    itae_scale = check_positive("itae_scale", itae_scale)
    vibration_scale = check_positive("vibration_scale", vibration_scale)
    plant = check_choice("plant", plant, PLANTS)
    args = (dt, tf, reference, plant, tau_cap, itae_scale, vibration_scale)
    rows = []
    vibd = {}
    best = None
    ref_in = np.array([reference, 0.0])
    pbar = bar(len(omegas) * len(integral_times) * len(L_ratios)
               + len(vib_integral_times) * len(L_vibs), "tune_fuzzy", bool(progress), unit="candidate")
    for w in omegas:
        try:
            vibd[w] = vibration_design(link, w)
        except ValueError as exc:
            raise ValueError(f"omegas holds omega_r = {w:g} rad/s, for which the vibration design "
                             f"fails: {exc}") from None
        for ti in integral_times:
            for lr in L_ratios:
                try:
                    design = FuzzyDesign(omega_r=w, integral_time=ti, L_ratio=lr,
                                         vib_kp=vibd[w]["vib_kp"], vib_kd=vibd[w]["vib_kd"],
                                         L_vib=max(L_vibs), reference=reference)
                    preset = design_preset(design, link, dt)
                except ValueError as exc:
                    # e.g. the best vibration gain on the grid is zero for this omega_r: no block
                    rows.append({"omega_r": w, "integral_time": ti, "L_ratio": lr,
                                 "feasible": False, "error": f"omega_r = {w:g}: {exc}"})
                    continue
                hub = preset.hub.block(name="hub", inputs=("r", "y"), outputs="u")
                first = abs(float(hub.outfcn(0.0, np.zeros(len(FUZZY_PID_STATES)), ref_in, {})[0]))
                row = {"omega_r": w, "integral_time": ti, "L_ratio": lr, "L_vib": design.L_vib,
                       "first_torque": first}
                if first <= tau_cap:
                    row.update(_score_candidate(link, preset, *args))
                    if row["feasible"] and (best is None or row["score"] < best[0]):
                        best = (row["score"], design)
                else:
                    row["feasible"] = False
                rows.append(row)
                pbar.update(1)
                if verbose:
                    print(row, flush=True)
    if best is None:
        pbar.close()
        errors = [r["error"] for r in rows if r.get("error")]
        why = f" (the candidates could not be built or run, e.g.: {errors[0]})" if errors else ""
        raise ValueError(f"No candidate of the grid (omegas, integral_times, L_ratios, L_vibs) keeps the "
                         f"peak torque within tau_cap = {tau_cap!r} N m for a "
                         f"step of reference = {reference:g} rad at dt = {dt:g} s{why}; raise the cap or "
                         "widen the grid.")
    stage1 = best[1]
    for ti_v in vib_integral_times:
        for lv in L_vibs:
            if lv == stage1.L_vib and ti_v == stage1.vib_integral_time:
                pbar.update(1)                 # the stage-1 winner: scored already
                continue
            design = replace(stage1, L_vib=lv, vib_integral_time=ti_v)
            row = {"omega_r": design.omega_r, "integral_time": design.integral_time,
                   "L_ratio": design.L_ratio, "L_vib": lv, "vib_integral_time": ti_v}
            row.update(_score_candidate(link, design_preset(design, link, dt), *args))
            rows.append(row)
            pbar.update(1)
            if verbose:
                print(row, flush=True)
            if row["feasible"] and row["score"] < best[0]:
                best = (row["score"], design)
    pbar.close()
    design = best[1]
    preset = design_preset(design, link, dt, note="tune_fuzzy()")
    return FuzzyTuning(preset=preset, design=design, score=best[0], rows=tuple(rows),
                       vibration=vibd)
