r"""The fuzzy (PI+D)² controller's scalings: one block's gains, the design rule, the paper's preset.

- :class:`FuzzyBlockGains` — the scalings of one fuzzy PI+D block at a sample period;
- :class:`FuzzyDesign`, :func:`design_preset` — the design rule (rigid bandwidth ω_r, integral
  time, universe ratio, vibration gains) that turns a few numbers into a :class:`FuzzyPreset`;
- :data:`PAPER_FUZZY` — the one preset of all fuzzy scalings: the paper's K_P = 4000, K_D = 800
  (hub) and K_P = 4000, K_D = 600 (flexible), and the values the paper does not give, chosen by
  :func:`flexctl.tune_fuzzy` (procedure and result in :class:`FuzzyPreset`);
- :func:`vibration_sign` — the sign with which the vibration block enters τ = u_r + s·u_vib.

Measured signal of the vibration block: the tip deflection ``w_tip`` = w(L, t) [m], as the paper
says ("tip deflection control"); its sign into the torque is derived from the model. The loop
itself is :func:`flexctl.fuzzy_loop` (:mod:`flexctl.loops`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .._lazy import control as ct
from .._validate import (
    check_name,
    check_positive,
    check_real,
)
from ..controllers.fuzzy import check_universe
from ..controllers.fuzzy_pid import PIDGains, equivalent_pid, fuzzy_pid
from ..controllers.hybrid import coupling_signs
from ..plant.model import check_link, default_link

__all__ = ["PAPER_KP", "PAPER_KD_HUB", "PAPER_KD_VIB", "FuzzyBlockGains", "FuzzyDesign",
           "FuzzyPreset", "design_preset", "PAPER_FUZZY_DESIGN", "PAPER_FUZZY", "vibration_sign"]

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
        """The block as a :func:`~flexctl.fuzzy_pid` system at period ``dt``.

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
       a 1 rad step on the sampled linear Table 1 plant (one :func:`flexctl.simulate_batch` run);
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
        from ..readout import repr_fuzzy_preset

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
        link = default_link()
    check_link(link)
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
        b = M(0)⁻¹[1:, 0] (:func:`flexctl.coupling_signs`).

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
    check_link(link)
    return int(coupling_signs(link)[0] * np.sign(np.asarray(link.phi_tip, dtype=float)[0]))
