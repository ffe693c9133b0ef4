"""Deprecated 0.1 module ``flexctl.fuzzy_loops``, split in 0.2; will be removed in flexctl 0.4.

Its names now live in :mod:`flexctl.controllers.presets`, :mod:`flexctl.loops`,
:mod:`flexctl.sim.metrics` and :mod:`flexctl.studies.tuning`; each public one is also
``flexctl.<name>``.
"""

from ._moved import warn_moved
from .controllers.presets import (
    PAPER_FUZZY,
    PAPER_FUZZY_DESIGN,
    PAPER_KD_HUB,
    PAPER_KD_VIB,
    PAPER_KP,
    FuzzyBlockGains,
    FuzzyDesign,
    FuzzyPreset,
    design_preset,
    vibration_sign,
)
from .loops import fuzzy_loop, sampled_hybrid_loop
from .sim.metrics import Alternation, torque_alternation
from .studies.tuning import FuzzyTuning, hybrid_peak_torque, tune_fuzzy, vibration_design

__all__ = ["FuzzyBlockGains", "FuzzyDesign", "FuzzyPreset", "FuzzyTuning", "Alternation", "PAPER_FUZZY",
           "PAPER_FUZZY_DESIGN", "PAPER_KP", "PAPER_KD_HUB", "PAPER_KD_VIB", "fuzzy_loop",
           "sampled_hybrid_loop", "vibration_sign", "design_preset", "vibration_design", "tune_fuzzy",
           "hybrid_peak_torque", "torque_alternation"]

warn_moved(__name__)
