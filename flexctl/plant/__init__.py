"""The plant: link parameters (:mod:`.params`), the clamped beam's assumed modes
(:mod:`.beam`) and the Lagrange model of the rotating link (:mod:`.model`).

Imports only the base layer (vocabulary, validation). Nothing here knows of controllers.
"""

from .._lazy import submodule_getattr

__getattr__ = submodule_getattr(__name__)     # submodules as attributes, imported on first use
