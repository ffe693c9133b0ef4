"""From model to rig: :mod:`.identify` (fit the link to measured records) and
:mod:`.codegen` (export the controllers to C and run them against the model).
"""


def __getattr__(name):        # submodules as attributes, imported on first use (as scipy does)
    import importlib
    import importlib.util

    if not name.startswith("_") and importlib.util.find_spec(f"{__name__}.{name}") is not None:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
