"""Time simulation: :mod:`.simulation` (python-control, the reference), :mod:`.sampling`
(RK4, ZOH, sampled blocks), :mod:`.metrics`, :mod:`.batch` (vectorized front end) and
its engines, :mod:`.shaped` (a loop driven by a shaped reference).

Imports the loops, controllers, plant and base layer.
"""


def __getattr__(name):        # submodules as attributes, imported on first use (as scipy does)
    import importlib
    import importlib.util

    if not name.startswith("_") and importlib.util.find_spec(f"{__name__}.{name}") is not None:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
