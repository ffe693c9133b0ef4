"""Linear analysis: :mod:`.pole_zero` (transfer functions, the pole/zero table), :mod:`.zeros`
(transmission zeros, minimum phase), :mod:`.offset` (the literal law's final error in closed form).

``flexctl.analysis`` was a module before 0.2; its names are still reached here (``analyze`` and
``AnalysisResult``, the ``flexctl analyze`` job, now live in :mod:`flexctl.studies.analyze`).
"""

from .pole_zero import OUTPUTS, channel_tf, parse_modes, pole_zero_table

__all__ = ["channel_tf", "pole_zero_table", "parse_modes", "OUTPUTS"]

_MOVED_UP = {"analyze": "analyze", "AnalysisResult": "AnalysisResult"}


def __getattr__(name):        # compat: the 0.1 path flexctl.analysis.analyze (a study, one layer up)
    if name in _MOVED_UP:
        import importlib

        return getattr(importlib.import_module("flexctl.studies.analyze"), _MOVED_UP[name])
    import importlib
    import importlib.util

    if not name.startswith("_") and importlib.util.find_spec(f"{__name__}.{name}") is not None:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module 'flexctl.analysis' has no attribute {name!r}")
