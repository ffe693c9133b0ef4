"""The module paths of flexctl 0.1, kept as deprecated shims until flexctl 0.4.

Each 0.1 path is a small module of its own (``flexctl/batch.py``, ``flexctl/hybrid.py``, ...),
as scipy keeps its old private paths: importing one raises a :class:`DeprecationWarning` that
names the new path and the version that removes it.

* A module that moved whole (``flexctl.batch`` → ``flexctl.sim.batch``) is answered by the new
  module itself (:func:`alias_module` puts it in ``sys.modules`` under the old name), so
  ``flexctl.batch is flexctl.sim.batch`` and monkeypatching either name patches both.
* A module that was split (``hybrid``, ``fuzzy_loops``, ``lqr``, ``shaping``) re-exports its 0.1
  names from the modules it was split into (the same objects).

The table is :data:`MOVED`; CHANGELOG.md lists the moves.
"""

from __future__ import annotations

import importlib
import sys
import warnings

#: The flexctl version that removes the 0.1 paths.
REMOVAL = "0.4"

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
    "fuzzy_loops": ("controllers.presets", "loops", "sim.metrics", "studies.tuning"),
    "lqr": ("controllers.lqr", "loops", "studies.tuning"),
    "shaping": ("controllers.shaping", "sim.shaped"),
}

_PKG = __name__.rpartition(".")[0]


def _stacklevel() -> int:
    """The ``stacklevel`` of the first frame outside the import machinery and the shims.

    ``warnings.warn`` skips the frames of ``importlib._bootstrap`` itself, so they are not counted.
    """
    frame, level = sys._getframe(1), 1
    while frame is not None:
        name, module = frame.f_code.co_filename, frame.f_globals.get("__name__", "")
        if not ("importlib" in name and "_bootstrap" in name):
            if not (name == __file__ or module in ("importlib", _PKG)
                    or (module.startswith(f"{_PKG}.") and module[len(_PKG) + 1:] in MOVED)):
                return level
            level += 1
        frame = frame.f_back
    return 1


def warn_moved(name: str) -> None:
    """Warn that the 0.1 module ``name`` (``"flexctl.hybrid"``) is deprecated, naming the new path."""
    leaf = name.rpartition(".")[2]
    target = MOVED[leaf]
    new = (f"use {_PKG}.{target}" if isinstance(target, str)
           else "it was split into " + ", ".join(f"{_PKG}.{t}" for t in target) + f" (use {_PKG}.<name>)")
    warnings.warn(f"{name} is deprecated and will be removed in flexctl {REMOVAL}: {new}",
                  DeprecationWarning, stacklevel=_stacklevel())


def alias_module(name: str) -> None:
    """Answer the 0.1 module ``name`` with the module it became (after a DeprecationWarning)."""
    warn_moved(name)
    sys.modules[name] = importlib.import_module(f"{_PKG}.{MOVED[name.rpartition('.')[2]]}")
