"""Typed, frozen specifications of the controllers and loops.

One object per design instead of attributes scattered over python-control systems: the IO-system
factories (:func:`flexctl.augmented_pd`, :func:`flexctl.pi_smc`, the loop factories) and the batch
engines (:func:`flexctl.simulate_batch`) read the same spec, and every rule that depends on the
law (its integral state, its leak, whether ρ is clipped, whether it needs fixed-step integration)
is a property here, written once.

>>> from flexctl.specs import SmcSpec
>>> s = SmcSpec(law="paper-saturated")
>>> s.has_integral, s.leak, s.saturate, s.solver
(True, 0.0, True, 'adaptive')
>>> SmcSpec(law="no-integral").effective_ki
0.0
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from ._validate import check_choice, check_positive
from .vocabulary import ACTUATIONS, LAW_LEAKS, LAW_STATES, PLANTS, SMC_LAWS

__all__ = ["PdSpec", "SmcSpec", "HybridSpec", "DEFAULT_WASHOUT", "DEFAULT_RESET_TIME"]

#: Washout (leak) time constant of the ``"zero-offset"`` integral, s.
DEFAULT_WASHOUT = 0.02
#: Time constant of the integral reset outside the boundary layer, s.
DEFAULT_RESET_TIME = 1e-3


@dataclass(frozen=True)
class PdSpec:
    """The augmented (inverse-dynamics) PD of eq. 22–23.

    Attributes
    ----------
    kp : float
        K_P, 1/s² (> 0). Paper: 5.
    kd : float
        K_D, 1/s (> 0). Paper: 5.
    nonlinear : bool
        Use M_r(δ) = M_θθ(0) + δᵀGδ and the hub Coriolis term (the nonlinear plant's model);
        False: the constant M_θθ(0) of the linear model.
    """

    kp: float = 5.0
    kd: float = 5.0
    nonlinear: bool = True

    def __post_init__(self):
        object.__setattr__(self, "kp", check_positive("kp", self.kp))
        object.__setattr__(self, "kd", check_positive("kd", self.kd))
        if not isinstance(self.nonlinear, bool):
            raise TypeError(f"nonlinear must be True or False, got {self.nonlinear!r}.")

    def replace(self, **changes) -> PdSpec:
        """A validated copy with ``changes``."""
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class SmcSpec:
    """The PI sliding mode of eq. 25–32, with its law and actuation.

    Attributes
    ----------
    law : str
        One of :data:`flexctl.SMC_LAWS` (:data:`flexctl.LAW_DESCRIPTIONS`).
    lam : float
        Surface slope λ, 1/s (> 0). Paper: 10.
    phi : float
        Boundary-layer thickness Φ (> 0). Paper: 0.1.
    ki : float
        Integral gain K_I, 1/s (> 0). Paper: 10 (not used by ``"no-integral"`` and ``"sign"``).
    ks : float
        Sliding gain K_s, N·m (> 0). Paper: 4.
    washout : float
        Leak time constant T_w of ``"zero-offset"``, s (> 0).
    reset_time : float
        Time constant ε of the integral reset outside the layer, s (> 0).
    actuation : str
        ``"hub"`` (physical) or ``"modal"`` (u_f as a modal force: not physically realizable).
    """

    law: str = "zero-offset"
    lam: float = 10.0
    phi: float = 0.1
    ki: float = 10.0
    ks: float = 4.0
    washout: float = DEFAULT_WASHOUT
    reset_time: float = DEFAULT_RESET_TIME
    actuation: str = "hub"

    def __post_init__(self):
        object.__setattr__(self, "law", check_choice("law", self.law, SMC_LAWS))
        for name in ("lam", "phi", "ki", "ks", "washout", "reset_time"):
            object.__setattr__(self, name, check_positive(name, getattr(self, name)))
        object.__setattr__(self, "actuation", check_choice("actuation", self.actuation, ACTUATIONS))

    def replace(self, **changes) -> SmcSpec:
        """A validated copy with ``changes``."""
        return dataclasses.replace(self, **changes)

    # ---- the rules that depend on the law, written once
    @property
    def has_integral(self) -> bool:
        """The controller has one integral state per mode."""
        return self.law in LAW_STATES

    @property
    def leak(self) -> float:
        """1/T_w for the leaky law, else 0 (1/s)."""
        return 1.0 / self.washout if self.law in LAW_LEAKS else 0.0

    @property
    def effective_ki(self) -> float:
        """K_I as the law uses it (0 for ``"no-integral"`` and ``"sign"``), 1/s."""
        return self.ki if self.has_integral else 0.0

    @property
    def saturate(self) -> bool:
        """ρ is clipped to [−1, 1] (``"paper-saturated"``)."""
        return self.law == "paper-saturated"

    @property
    def solver(self) -> str:
        """``"fixed-step"`` for the discontinuous sign law, else ``"adaptive"``."""
        return "fixed-step" if self.law == "sign" else "adaptive"

    @property
    def modal(self) -> bool:
        """u_f acts on the modal equations (not physically realizable)."""
        return self.actuation == "modal"


@dataclass(frozen=True)
class HybridSpec:
    """A hybrid loop: the link model in the loop, the PD and the sliding mode (None: PD only).

    Attributes
    ----------
    pd : PdSpec
    smc : SmcSpec or None
    plant : str
        ``"nonlinear"`` or ``"linear"``.
    """

    pd: PdSpec = PdSpec()
    smc: SmcSpec | None = SmcSpec()
    plant: str = "nonlinear"

    def __post_init__(self):
        if not isinstance(self.pd, PdSpec):
            raise TypeError(f"pd must be a PdSpec, got {type(self.pd).__name__}.")
        if self.smc is not None and not isinstance(self.smc, SmcSpec):
            raise TypeError(f"smc must be an SmcSpec or None, got {type(self.smc).__name__}.")
        object.__setattr__(self, "plant", check_choice("plant", self.plant, PLANTS))

    @property
    def actuation(self) -> str:
        """The smc's actuation (``"hub"`` for PD only)."""
        return "hub" if self.smc is None else self.smc.actuation

    @property
    def solver(self) -> str:
        """The most demanding integration of the blocks."""
        return "adaptive" if self.smc is None else self.smc.solver
