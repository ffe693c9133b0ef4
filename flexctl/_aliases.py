"""Module paths of flexctl before the subpackages (0.1 → 0.2), kept working.

``import flexctl.batch`` / ``from flexctl.hybrid import pi_smc`` still work: a
meta-path finder (installed by ``flexctl/__init__.py``; standard library only)
answers the old names. A module that moved whole is the *same* module object
under both names (``flexctl.batch is flexctl.sim.batch``, so monkeypatching
either works); a module that was split (``hybrid``, ``fuzzy_loops``, ``lqr``,
``shaping``) is a read-only view that looks each name up in the modules it was
split into. The table is :data:`MOVED`; CHANGELOG.md lists the moves.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import types

#: Old module (``flexctl.<key>``) → its new module, or the modules it was split into.
MOVED: dict[str, str | tuple[str, ...]] = {
    "params": "plant.params",
    "beam": "plant.beam",
    "model": "plant.model",
    "fuzzy": "controllers.fuzzy",
    "fuzzy_controller": "controllers.fuzzy_pid",
    "simulation": "sim.simulation",
    "metrics": "sim.metrics",
    "batch": "sim.batch",
    "zeros": "analysis.zeros",
    "identify": "rig.identify",
    "codegen": "rig.codegen",
    "comparison": "studies.comparison",
    "sweeps": "studies.sweeps",
    "plots": "studies.plots",
    "frames": "studies.frames",
    "reporting": "studies.reporting",
    "hybrid": ("controllers.hybrid", "loops", "analysis.offset", "vocabulary"),
    "fuzzy_loops": ("controllers.presets", "loops", "sim.metrics", "studies.tuning",
                    "sim.batch", "vocabulary"),
    "lqr": ("controllers.lqr", "loops", "studies.tuning"),
    "shaping": ("controllers.shaping", "sim.shaped"),
}

_PKG = __name__.rpartition(".")[0]


def _split_view(name: str, targets: tuple[str, ...]) -> types.ModuleType:
    mod = types.ModuleType(name, f"Former module {name}, split into "
                           + ", ".join(f"{_PKG}.{t}" for t in targets) + " (see flexctl._aliases).")
    modules = [importlib.import_module(f"{_PKG}.{t}") for t in targets]

    def __getattr__(attr):
        for m in modules:
            if hasattr(m, attr):
                return getattr(m, attr)
        raise AttributeError(f"module {name!r} has no attribute {attr!r} (it was split into "
                             f"{', '.join(m.__name__ for m in modules)})")

    def __dir__():
        return sorted({a for m in modules for a in dir(m) if not a.startswith("__")})

    mod.__getattr__ = __getattr__
    mod.__dir__ = __dir__
    mod.__all__ = sorted({a for m in modules for a in getattr(m, "__all__", ())})
    return mod


class _AliasFinder(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds ``flexctl.<old>`` and returns the module it became (see :data:`MOVED`)."""

    def find_spec(self, fullname, path=None, target=None):
        pkg, _, leaf = fullname.rpartition(".")
        if pkg == _PKG and leaf in MOVED:
            return importlib.util.spec_from_loader(fullname, self)
        return None

    def create_module(self, spec):
        target = MOVED[spec.name.rpartition(".")[2]]
        if isinstance(target, tuple):
            return _split_view(spec.name, target)
        module = importlib.import_module(f"{_PKG}.{target}")
        self._real_spec = module.__spec__       # the import system overwrites __spec__: restore it
        return module

    def exec_module(self, module):
        real = getattr(self, "_real_spec", None)
        if real is not None and module.__name__ == real.name:
            module.__spec__ = real
        self._real_spec = None


def submodule_getattr(package: str):
    """A PEP 562 ``__getattr__`` for ``package`` that imports its submodules on first use.

    ``flexctl.studies.tuning`` then works without an import of its own (as scipy's subpackages do);
    any other name raises AttributeError.
    """
    def __getattr__(name):
        if not name.startswith("_") and importlib.util.find_spec(f"{package}.{name}") is not None:
            return importlib.import_module(f"{package}.{name}")
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    return __getattr__


def install() -> None:
    """Put the finder on ``sys.meta_path`` (once)."""
    if not any(isinstance(f, _AliasFinder) for f in sys.meta_path):
        sys.meta_path.append(_AliasFinder())
