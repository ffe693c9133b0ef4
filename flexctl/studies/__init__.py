"""Studies built on simulation: :mod:`.comparison` (``flexctl compare``), :mod:`.sweeps`,
:mod:`.tuning` (fuzzy and LQR tuning), figures (:mod:`.plots`), tables (:mod:`.frames`,
:mod:`.reporting`). Computation and figures are apart: figures take results.
"""


def __getattr__(name):        # submodules as attributes, imported on first use (as scipy does)
    import importlib
    import importlib.util

    if not name.startswith("_") and importlib.util.find_spec(f"{__name__}.{name}") is not None:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
