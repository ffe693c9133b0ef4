"""Deprecated 0.1 path of :mod:`flexctl.plant.model`.

Will be removed in flexctl 0.4 (see ``flexctl._moved``).
"""

from ._moved import alias_module

alias_module(__name__)      # this name now answers with flexctl.plant.model itself
