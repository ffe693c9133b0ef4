"""Controllers as python-control IO systems and their pure laws.

:mod:`.hybrid` (augmented PD + PI sliding mode, the typed :class:`~.hybrid.SmcSpec`),
:mod:`.fuzzy` (the fuzzy PI+D block's rule base), :mod:`.fuzzy_pid` (the fuzzy PI+D
controller), :mod:`.presets` (its scalings), :mod:`.lqr`, :mod:`.shaping` (input shapers).
Imports the plant and the base layer; no loop, no simulation.
"""


def __getattr__(name):        # submodules as attributes, imported on first use (as scipy does)
    import importlib
    import importlib.util

    if not name.startswith("_") and importlib.util.find_spec(f"{__name__}.{name}") is not None:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
