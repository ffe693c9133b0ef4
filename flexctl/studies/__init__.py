"""Studies built on simulation: :mod:`.comparison` (``flexctl compare``), :mod:`.sweeps`,
:mod:`.tuning` (fuzzy and LQR tuning), figures (:mod:`.plots`), tables (:mod:`.frames`,
:mod:`.reporting`). Computation and figures are apart: figures take results.
"""

from .._lazy import submodule_getattr

__getattr__ = submodule_getattr(__name__)     # submodules as attributes, imported on first use
