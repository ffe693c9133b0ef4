"""Time simulation: :mod:`.simulation` (python-control, the reference), :mod:`.sampling`
(RK4, ZOH, sampled blocks), :mod:`.metrics`, :mod:`.batch` (vectorized front end) and
its engines, :mod:`.shaped` (a loop driven by a shaped reference).

Imports the loops, controllers, plant and base layer.
"""

from .._lazy import submodule_getattr

__getattr__ = submodule_getattr(__name__)     # submodules as attributes, imported on first use
