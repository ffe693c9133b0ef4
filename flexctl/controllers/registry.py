"""The controller registry: each controller of flexctl is one registered :class:`Controller`.

A :class:`Controller` holds everything the toolbox needs to run a controller by name: its
``name`` (and ``aliases``, the sweep's spellings ``"hybrid-<law>"``, ``"pd"``, ``"fuzzy"``), its
``family`` and reading (``law``, ``actuation``), its one typed parameter spec (``spec()``, the
default: ``(PdSpec, SmcSpec)`` of a hybrid, ``(PdSpec, None)`` of PD only, the
:class:`~flexctl.controllers.presets.FuzzyPreset`, the :class:`~flexctl.controllers.lqg.LqgSpec`
…), the factory of its python-control closed loop (``loop(link, spec, **kw)``, built with the
factories of :mod:`flexctl.loops`; :meth:`Controller.build` fills in the default spec), how
:func:`flexctl.simulate_batch` runs it (``batch``: its loop structure, law and actuation; None
when only the python-control path exists) and whether :func:`flexctl.export_c` transcribes it
(``c_export``). :func:`flexctl.compare`, :func:`flexctl.sweep`, the CLI's
``--controllers``/``--controller`` choices, the figures' palette
(:func:`flexctl.studies.plots.style`) and :func:`flexctl.export_c` read it.

Adding a controller is one module (its loop factory and spec), one :func:`register` call
(below, for the controllers shipped with flexctl) and its tests; LQG is the example
(:mod:`flexctl.controllers.lqg`). A controller without a batch engine runs on the
python-control path: :func:`flexctl.compare` and :func:`flexctl.sweep` then call
:func:`flexctl.simulate` on :meth:`Controller.build` for each run (compare's ``timings`` hold
it under ``(plant, controller)`` instead of ``("batch", structure)``).

This module imports only the vocabulary at import time (``flexctl --help`` lists the names
without numpy); the factories import the loops when called. It sits at the loops' layer
(``tests/test_layout.py``): its factories build closed loops.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ..vocabulary import ACTUATIONS, COMPARE_CONTROLLERS, LAW_DESCRIPTIONS, SMC_LAWS

__all__ = ["Controller", "BatchRun", "register", "get", "names", "controllers", "aliases",
           "compared", "FAMILIES"]

#: Families of the registered controllers (the figures' palette and compare's claims read them).
FAMILIES = ("pd", "hybrid", "fuzzy", "lqr", "lqg")


@dataclass(frozen=True)
class BatchRun:
    """How :func:`flexctl.simulate_batch` runs a controller: ``simulate_batch(loop, law=law,
    actuation=actuation)``."""

    loop: str
    law: str = "zero-offset"
    actuation: str = "hub"


@dataclass(frozen=True, eq=False)
class Controller:
    """One registered controller.

    Attributes
    ----------
    name : str
        The registered name (compare's spelling, e.g. ``"hybrid (paper law, modal force)"``).
    description : str
        One line, for listings.
    family : str
        One of :data:`FAMILIES`.
    loop : callable
        ``loop(link, spec, *, plant="nonlinear", dt=1e-3) -> control.InputOutputSystem``:
        the closed loop, input ``theta_ref``, outputs :func:`flexctl.loops.loop_outputs`
        (``dt``: the sample period of a sampled controller, ignored by continuous ones).
        Call it through :meth:`build`, which gives it the default ``spec()``. A controller
        without a batch run should accept ``plant_link=`` too (the link in the loop, designed on
        ``link``): a sweep's default ``controller_model="nominal"`` passes it.
    spec : callable
        ``spec() -> the default parameter spec`` (typed: the object ``loop`` takes).
    law : str or None
        The sliding-mode law (:data:`flexctl.vocabulary.SMC_LAWS`), None without one.
    actuation : {"hub", "modal"}
        Where u_f acts.
    batch : BatchRun or None
        Its :func:`flexctl.simulate_batch` run; None: python-control only.
    c_export : bool
        :func:`flexctl.export_c` transcribes its sampled controller.
    aliases : tuple of str
        Other accepted names (the sweep's spellings).
    compared : bool
        In :func:`flexctl.compare`'s default set.
    initial_state : callable or None
        ``initial_state(loop) -> x0`` of its python-control runs (None: the zero state, at rest).
    """

    name: str
    description: str
    family: str
    loop: Callable
    spec: Callable
    law: str | None = None
    actuation: str = "hub"
    batch: BatchRun | None = None
    c_export: bool = False
    aliases: tuple = ()
    compared: bool = False
    initial_state: Callable | None = None

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name.strip():
            raise ValueError(f"a controller's name must be a non-empty str, got {self.name!r}.")
        if self.family not in FAMILIES:
            raise ValueError(f"family must be one of {FAMILIES}, got {self.family!r}.")
        if self.actuation not in ACTUATIONS:
            raise ValueError(f"actuation must be one of {ACTUATIONS}, got {self.actuation!r}.")
        if not callable(self.loop) or not callable(self.spec):
            raise TypeError(f"controller {self.name!r}: loop and spec must be callables.")

    def build(self, link, spec=None, *, plant: str = "nonlinear", dt: float = 1e-3, plant_link=None):
        """The closed loop on ``link``: ``self.loop(link, spec or self.spec(), plant=, dt=)``.

        ``plant_link``: the link in the loop when it differs from the design model ``link``
        (passed on to the factory, which must then accept it: LQR and LQG do).
        """
        kw = {} if plant_link is None else {"plant_link": plant_link}
        return self.loop(link, self.spec() if spec is None else spec, plant=plant, dt=dt, **kw)

    @property
    def key(self) -> tuple:
        """``(family, law, actuation)``: the triple of :data:`flexctl.vocabulary.COMPARE_CONTROLLERS`."""
        return (self.family, self.law, self.actuation)


_REGISTRY: dict[str, Controller] = {}
_ALIASES: dict[str, str] = {}


def register(controller: Controller, *, replace: bool = False) -> Controller:
    """Register ``controller`` under its name and aliases; returns it.

    Raises ValueError if a name or alias is taken (``replace=True`` replaces a controller of
    the same name).
    """
    if not isinstance(controller, Controller):
        raise TypeError(f"controller must be a flexctl Controller, got {type(controller).__name__}.")
    taken = [n for n in (controller.name, *controller.aliases)
             if (n in _REGISTRY or n in _ALIASES)
             and not (replace and _resolve(n) == controller.name)]
    if taken:
        raise ValueError(f"controller name(s) {taken} already registered; registered: {names()}.")
    old = _REGISTRY.get(controller.name)
    if old is not None:
        for a in old.aliases:
            _ALIASES.pop(a, None)
    _REGISTRY[controller.name] = controller
    for a in controller.aliases:
        _ALIASES[a] = controller.name
    return controller


def _resolve(name):
    return name if name in _REGISTRY else _ALIASES.get(name)


def get(name: str) -> Controller:
    """The registered controller ``name`` (a name or an alias).

    Raises
    ------
    ValueError
        An unknown name; the message lists the registered names and aliases.
    """
    if isinstance(name, Controller):
        return name
    if not isinstance(name, str):
        raise TypeError(f"a controller name must be a str, got {type(name).__name__}.")
    key = _resolve(name)
    if key is None:
        raise ValueError(f"unknown controller name {name!r}; registered controllers: "
                         f"{', '.join(map(repr, names()))} (aliases: {', '.join(map(repr, _ALIASES))}).")
    return _REGISTRY[key]


def names() -> tuple[str, ...]:
    """The registered names, in registration order (aliases not included)."""
    return tuple(_REGISTRY)


def aliases() -> dict[str, str]:
    """Alias → registered name."""
    return dict(_ALIASES)


def controllers() -> tuple[Controller, ...]:
    """The registered controllers, in registration order."""
    return tuple(_REGISTRY.values())


def compared() -> tuple[str, ...]:
    """The names :func:`flexctl.compare` runs by default."""
    return tuple(c.name for c in _REGISTRY.values() if c.compared)


# --------------------------------------------------------------------------
# The controllers shipped with flexctl
# --------------------------------------------------------------------------
def _hybrid_spec(law, actuation):
    def spec():
        from .hybrid import PdSpec, SmcSpec

        return (PdSpec(), None if law is None else SmcSpec(law=law, actuation=actuation))
    return spec


def _hybrid_loop(default):
    def loop(link, spec=None, *, plant="nonlinear", dt=1e-3):
        from ..loops import hybrid_loop
        from .hybrid import PdSpec, SmcSpec, augmented_pd, pi_smc

        pd, smc = default() if spec is None else spec
        if not isinstance(pd, PdSpec) or not (smc is None or isinstance(smc, SmcSpec)):
            raise TypeError("a hybrid controller's spec is (PdSpec, SmcSpec or None), got "
                            f"({type(pd).__name__}, {type(smc).__name__}).")
        pd_sys = augmented_pd(link, kp=pd.kp, kd=pd.kd, nonlinear=pd.nonlinear,
                              reference_derivatives=pd.reference_derivatives)
        if smc is None:
            return hybrid_loop(link, pd_sys, smc=None, plant=plant)
        smc_sys = pi_smc(link, smc.lam, smc.phi, smc.ki, smc.ks, smc.law, washout=smc.washout,
                         reset_time=smc.reset_time, actuation=smc.actuation,
                         coupling_sign=smc.coupling_sign or None)
        return hybrid_loop(link, pd_sys, smc_sys, plant=plant, actuation=smc.actuation)
    return loop


def _fuzzy_spec():
    from .presets import PAPER_FUZZY

    return PAPER_FUZZY


def _fuzzy_loop(link, spec=None, *, plant="nonlinear", dt=1e-3):
    from ..loops import fuzzy_loop
    from .presets import FuzzyPreset

    preset = _fuzzy_spec() if spec is None else spec
    if not isinstance(preset, FuzzyPreset):
        raise TypeError(f"the fuzzy controller's spec is a FuzzyPreset, got {type(preset).__name__}.")
    hub, vib = preset.blocks(dt)
    return fuzzy_loop(link, hub, vib, dt=dt, plant=plant)


def _lqr_spec():
    return {"Q": None, "R": 0.01}


def _lqr_loop(link, spec=None, *, plant="nonlinear", dt=1e-3, plant_link=None):
    from ..loops import lqr_loop
    from .lqr import lqr_gain

    spec = _lqr_spec() if spec is None else spec
    if plant_link is None:
        return lqr_loop(link, spec.get("Q"), spec.get("R", 0.01), plant=plant, name="lqr")
    return lqr_loop(plant_link, K=lqr_gain(link, spec.get("Q"), spec.get("R", 0.01)), plant=plant,
                    name="lqr")


def _lqg_spec():
    from .lqg import LqgSpec

    return LqgSpec()


def _lqg_loop(link, spec=None, *, plant="nonlinear", dt=1e-3, plant_link=None):
    from .lqg import lqg_loop

    return lqg_loop(link, spec, plant=plant, plant_link=plant_link)


def _lqg_start(loop):
    return loop.x0          # at rest, the stationary covariance: the time-invariant LQG


_SWEEP_NAME = {"zero-offset": "hybrid"}       # the sweep's spelling of the default law


def _register_shipped():
    for name, (fam, law, act) in COMPARE_CONTROLLERS.items():
        if fam == "hybrid":
            alias = () if act != "hub" else (_SWEEP_NAME.get(law, f"hybrid-{law}"),)
            what = LAW_DESCRIPTIONS[law] + (" — u_f as a modal force, not physically realizable"
                                           if act == "modal" else "")
            spec = _hybrid_spec(law, act)
            register(Controller(name, f"augmented PD + PI sliding mode: {what}", "hybrid",
                                _hybrid_loop(spec), spec, law=law, actuation=act,
                                batch=BatchRun("hybrid", law, act), c_export=act == "hub",
                                aliases=alias, compared=True))
        elif fam == "pd":
            spec = _hybrid_spec(None, "hub")
            register(Controller(name, "the augmented PD alone (eq. 22-23), the baseline", "pd",
                                _hybrid_loop(spec), spec, batch=BatchRun("pd"), c_export=True,
                                aliases=("pd",), compared=True))
        elif fam == "fuzzy":
            register(Controller(name, "fuzzy (PI+D)^2 stand-in, sampled (flexctl's scalings)", "fuzzy",
                                _fuzzy_loop, _fuzzy_spec, batch=BatchRun("fuzzy"), c_export=True,
                                aliases=("fuzzy",), compared=True))
    for law in SMC_LAWS:          # a law the compared set leaves out still runs in a sweep
        alias = _SWEEP_NAME.get(law, f"hybrid-{law}")
        if _resolve(alias) is None:
            spec = _hybrid_spec(law, "hub")
            register(Controller(alias, f"augmented PD + PI sliding mode: {LAW_DESCRIPTIONS[law]}",
                                "hybrid", _hybrid_loop(spec), spec, law=law,
                                batch=BatchRun("hybrid", law), c_export=True))
    register(Controller("LQR", "full-state LQR designed on the linear model, every state measured, R = 0.01",
                        "lqr", _lqr_loop, _lqr_spec, aliases=("lqr",)))
    register(Controller("LQG", "LQR on a Kalman estimate from theta and y_tip, python-control's "
                        "create_estimator_iosystem and create_statefbk_iosystem", "lqg",
                        _lqg_loop, _lqg_spec, aliases=("lqg",), initial_state=_lqg_start))


_register_shipped()
