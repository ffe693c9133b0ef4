"""Picklable python-control systems: the callbacks of flexctl's systems live at module level.

``pickle`` saves a function by its importable name, so a system whose ``updfcn`` / ``outfcn``
is a nested function or a lambda cannot be pickled (nor sent to a process pool). flexctl's
blocks therefore pass :func:`callback` objects — a ``functools.partial`` of a module-level
function and the constants it needs — and :func:`picklable` replaces the closures that
python-control 0.10.2 itself stores on a system (``StateSpace`` and ``InterconnectedSystem``
store lambdas over ``self``; a static ``nlsys(None, outfcn)`` stores one returning no state)
by module-level equivalents bound to the same system::

    StateSpace             updfcn = A x + B u,  outfcn = C x + D u   (as python-control's lambdas)
    InterconnectedSystem   updfcn / outfcn = update the params, then its _rhs / _out
    static nlsys           updfcn = no state (an empty array)

A ``functools.partial`` of a module function costs ~50 ns more per call than a closure (a
few per right-hand side of a loop, against ~50 µs for the right-hand side itself) and pickles
its function by name and its arguments by value.
"""

from __future__ import annotations

import functools

import numpy as np

__all__ = ["callback", "picklable"]


def callback(func, *args):
    """``func`` with its leading arguments bound: a picklable ``updfcn`` / ``outfcn``.

    Parameters
    ----------
    func : callable
        A module-level function ``func(*args, t, x, u, params)``.
    *args
        Its constants (picklable values: floats, arrays, a :class:`flexctl.FlexibleLink`).

    Returns
    -------
    functools.partial
        Called as ``f(t, x, u, params)`` by python-control.
    """
    return functools.partial(func, *args)


def _no_state(t, x, u, params):
    """Update function of a static system: no state."""
    return np.zeros(0)


def _linear_update(sys, t, x, u, params):
    """python-control's StateSpace update, ``A x + B u``."""
    return sys.A @ np.atleast_1d(x) + sys.B @ np.atleast_1d(u)


def _linear_output(sys, t, x, u, params):
    """python-control's StateSpace output, ``C x + D u``."""
    return sys.C @ np.atleast_1d(x) + sys.D @ np.atleast_1d(u)


def _interconnect_update(sys, t, x, u, params):
    """python-control's InterconnectedSystem update: the subsystems' right-hand sides."""
    sys._update_params(params)
    return sys._rhs(t, x, u)


def _interconnect_output(sys, t, x, u, params):
    """python-control's InterconnectedSystem output: the subsystems' outputs."""
    sys._update_params(params)
    return sys._out(t, x, u)


#: (qualified name of python-control's closure, attribute) -> its module-level equivalent
#: (called with the system first), or None for one that does not use the system.
_REPLACEMENTS = {
    ("StateSpace.__init__.<locals>.<lambda>", "updfcn"): _linear_update,
    ("StateSpace.__init__.<locals>.<lambda>", "outfcn"): _linear_output,
    ("InterconnectedSystem.__init__.<locals>.updfcn", "updfcn"): _interconnect_update,
    ("InterconnectedSystem.__init__.<locals>.outfcn", "outfcn"): _interconnect_output,
    ("NonlinearIOSystem.__init__.<locals>.<lambda>", "updfcn"): None,
}


def picklable(sys):
    """``sys`` with python-control's own closures replaced by module-level equivalents.

    Walks ``sys`` and the subsystems of interconnections (``syslist``, recursively) and
    replaces, on each, the ``updfcn`` / ``outfcn`` that python-control made itself (see the
    module docstring) by a :func:`callback` computing the same thing; other callbacks are
    left as they are (flexctl's own are :func:`callback` objects already). The system is
    changed in place and returned.

    Parameters
    ----------
    sys : control.InputOutputSystem or None
        A system (None is returned as is).

    Returns
    -------
    control.InputOutputSystem
        The same object, now picklable if all its other callbacks are.
    """
    seen = set()
    stack = [sys]
    while stack:
        s = stack.pop()
        if s is None or id(s) in seen:
            continue
        seen.add(id(s))
        for attr in ("updfcn", "outfcn"):
            f = getattr(s, attr, None)
            if (getattr(f, "__module__", None) or "").split(".")[0] != "control":
                continue
            key = (getattr(f, "__qualname__", ""), attr)
            if key in _REPLACEMENTS:
                fn = _REPLACEMENTS[key]
                setattr(s, attr, _no_state if fn is None else callback(fn, s))
        stack.extend(getattr(s, "syslist", ()) or ())
    return sys
