"""Deprecated 0.1 module ``flexctl.shaping``, split in 0.2; will be removed in flexctl 0.4.

Its names now live in :mod:`flexctl.controllers.shaping` and :mod:`flexctl.sim.shaped`
(``shaped_response``); each public one is also ``flexctl.<name>``.
"""

from ._moved import warn_moved
from .controllers.shaping import (
    HOLDS,
    SHAPER_KINDS,
    Modes,
    Shaper,
    convolve,
    design_shaper,
    mode_parameters,
    residual_vibration,
    shape_reference,
    shaped_step,
    zv_shaper,
    zvd_shaper,
)
from .sim.shaped import shaped_response

__all__ = ["Shaper", "Modes", "zv_shaper", "zvd_shaper", "convolve", "residual_vibration", "mode_parameters",
           "design_shaper", "shape_reference", "shaped_step", "shaped_response", "SHAPER_KINDS", "HOLDS"]

warn_moved(__name__)
