"""From model to rig: :mod:`.identify` (fit the link to measured records) and
:mod:`.codegen` (export the controllers to C and run them against the model).
"""

from .._lazy import submodule_getattr

__getattr__ = submodule_getattr(__name__)     # submodules as attributes, imported on first use
