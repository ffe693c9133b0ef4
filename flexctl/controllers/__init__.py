"""Controllers as python-control IO systems and their pure laws.

:mod:`.hybrid` (augmented PD + PI sliding mode, the typed :class:`~.hybrid.SmcSpec`),
:mod:`.fuzzy` (the fuzzy PI+D block's rule base), :mod:`.fuzzy_pid` (the fuzzy PI+D
controller), :mod:`.presets` (its scalings), :mod:`.lqr`, :mod:`.shaping` (input shapers).
Imports the plant and the base layer; no loop, no simulation.
"""

from .._lazy import submodule_getattr

__getattr__ = submodule_getattr(__name__)     # submodules as attributes, imported on first use
