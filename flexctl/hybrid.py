"""Deprecated 0.1 module ``flexctl.hybrid``, split in 0.2; will be removed in flexctl 0.4.

Its names now live in :mod:`flexctl.controllers.hybrid` (the laws and their blocks),
:mod:`flexctl.loops` (``hybrid_loop``), :mod:`flexctl.analysis.offset` and
:mod:`flexctl.vocabulary`; each public one is also ``flexctl.<name>``.
"""

from ._moved import warn_moved
from .analysis.offset import OffsetPrediction, predicted_offset
from .controllers.hybrid import (
    DEFAULT_RESET_TIME,
    DEFAULT_WASHOUT,
    augmented_pd,
    augmented_pd_torque,
    coupling_signs,
    pi_smc,
    pi_smc_rate,
    pi_smc_torque,
    smc_surface,
)
from .loops import hybrid_loop
from .vocabulary import ACTUATIONS, LAW_DESCRIPTIONS, PLANTS, SMC_LAWS

__all__ = ["augmented_pd", "pi_smc", "augmented_pd_torque", "smc_surface", "pi_smc_torque", "pi_smc_rate",
           "hybrid_loop", "coupling_signs", "predicted_offset", "OffsetPrediction", "SMC_LAWS",
           "LAW_DESCRIPTIONS", "ACTUATIONS", "PLANTS", "DEFAULT_WASHOUT", "DEFAULT_RESET_TIME"]

warn_moved(__name__)
