"""Deprecated 0.1 module ``flexctl.lqr``, split in 0.2; will be removed in flexctl 0.4.

Its names now live in :mod:`flexctl.controllers.lqr`, :mod:`flexctl.loops` (``lqr_loop``) and
:mod:`flexctl.studies.tuning`; each public one is also ``flexctl.<name>``.
"""

from ._moved import warn_moved
from .controllers.lqr import LQR_PLANTS, lqr_controller, lqr_gain, lqr_weights
from .loops import lqr_loop
from .studies.tuning import TorqueMatch, match_peak_torque

__all__ = ["lqr_weights", "lqr_gain", "lqr_controller", "lqr_loop", "match_peak_torque", "TorqueMatch",
           "LQR_PLANTS"]

warn_moved(__name__)
