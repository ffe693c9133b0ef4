"""The plant: link parameters (:mod:`.params`), the clamped beam's assumed modes
(:mod:`.beam`) and the Lagrange model of the rotating link (:mod:`.model`).

Imports only the base layer (vocabulary, validation). Nothing here knows of controllers.
"""


def __getattr__(name):        # submodules as attributes, imported on first use (as scipy does)
    import importlib
    import importlib.util

    if not name.startswith("_") and importlib.util.find_spec(f"{__name__}.{name}") is not None:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
