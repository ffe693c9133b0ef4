"""Linear analysis: :mod:`.pole_zero` (transfer functions, the pole/zero table), :mod:`.zeros`
(transmission zeros, minimum phase), :mod:`.offset` (the literal law's final error in closed form).

``flexctl.analysis`` was a module before 0.2; its names are still reached here (``analyze`` and
``AnalysisResult``, the ``flexctl analyze`` job, now live in :mod:`flexctl.studies.analyze`).
"""

from .._lazy import submodule_getattr
from .pole_zero import OUTPUTS, channel_tf, parse_modes, pole_zero_table

__all__ = ["channel_tf", "pole_zero_table", "parse_modes", "OUTPUTS"]

_MOVED_UP = {"analyze": "analyze", "AnalysisResult": "AnalysisResult"}


_submodule = submodule_getattr(__name__)


def __getattr__(name):        # compat: the 0.1 path flexctl.analysis.analyze (a study, one layer up)
    if name in _MOVED_UP:
        import importlib

        return getattr(importlib.import_module("flexctl.studies.analyze"), _MOVED_UP[name])
    return _submodule(name)
