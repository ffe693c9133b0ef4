"""python-control, imported on first use (``flexctl compare`` runs without it).

``import control`` costs about a second (it loads ``scipy.signal`` and ``scipy.stats``).
The modules on the path of :func:`flexctl.compare` and :func:`flexctl.simulate_batch`
(the plant, the laws, the loops, the batch front end) hold python-control only in
functions that build systems, so they import it as ::

    from .._lazy import control as ct

and the module ``control`` is imported the first time an attribute of ``ct`` is read
(``ct.StateSpace``, ``ct.nlsys``, ...). Type checks that must not import it use
:func:`is_control`: an object cannot be a ``control.StateSpace`` while ``control`` has
not been imported.
"""

from __future__ import annotations

import importlib
import sys
import types

__all__ = ["control", "LazyModule", "is_control", "submodule_getattr"]


class LazyModule(types.ModuleType):
    """A stand-in for a module that imports it on the first attribute access.

    Parameters
    ----------
    name : str
        The module's import name (``"control"``).

    Notes
    -----
    After the first access every attribute is read from the real module
    (``sys.modules[name]``), so ``ct.StateSpace is control.StateSpace`` and
    monkeypatching ``control`` is seen through ``ct``.
    """

    def __init__(self, name: str):
        super().__init__(name, f"{name}, imported on first use (flexctl._lazy)")

    def _load(self) -> types.ModuleType:
        mod = sys.modules.get(self.__name__)
        return mod if mod is not None else importlib.import_module(self.__name__)

    def __getattr__(self, attr: str):
        # called only for names the stand-in itself lacks (not __name__, __doc__, ...)
        return getattr(self._load(), attr)

    def __dir__(self):
        return dir(self._load())

    def __repr__(self) -> str:
        state = "imported" if self.__name__ in sys.modules else "not imported yet"
        return f"<lazy module {self.__name__!r} ({state})>"


#: python-control, imported on the first attribute access.
control = LazyModule("control")


def is_control(obj, *names: str) -> bool:
    """Whether ``obj`` is an instance of one of python-control's classes ``names``.

    ``is_control(x, "StateSpace")`` is ``isinstance(x, control.StateSpace)``, without
    importing python-control when it has not been imported (no object can be an
    instance of its classes then).

    Parameters
    ----------
    obj : object
        The object to test.
    *names : str
        Class names in the ``control`` namespace (``"StateSpace"``, ``"TimeResponseData"``).

    Returns
    -------
    bool
    """
    mod = sys.modules.get("control")
    if mod is None:
        return False
    return isinstance(obj, tuple(getattr(mod, n) for n in names))


def submodule_getattr(package: str):
    """A PEP 562 ``__getattr__`` for ``package`` that imports its submodules on first use.

    ``flexctl.studies.tuning`` then works without an import of its own (as scipy's subpackages do);
    any other name raises AttributeError.
    """
    import importlib.util

    def __getattr__(name):
        if not name.startswith("_") and importlib.util.find_spec(f"{package}.{name}") is not None:
            return importlib.import_module(f"{package}.{name}")
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    return __getattr__
