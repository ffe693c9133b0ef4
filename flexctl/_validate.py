"""Input validation shared by every public entry point.

Each helper raises :class:`UserTypeError` or :class:`UserInputError` — a ``TypeError`` or
``ValueError`` for Python callers — with a full sentence that names the parameter, the value
received and the accepted range, so that bad input never reaches numpy/scipy/python-control
internals. The two share the marker :class:`UserError`: the ``flexctl`` command reports these as
the user's bad input (one line, exit 2) and any other exception as an internal error.
"""

from __future__ import annotations

import math
import numbers
import os
from pathlib import Path

import numpy as np

__all__ = [
    "UserError",
    "UserInputError",
    "UserTypeError",
    "check_real",
    "check_positive",
    "check_nonnegative",
    "check_int",
    "check_choice",
    "check_finite_array",
    "check_name",
    "check_bool",
    "check_path",
    "check_response",
    "is_complex",
    "show",
]


class UserError(Exception):
    """Marker of an error in what the user gave (an argument, a value, a file), not in flexctl."""


class UserInputError(UserError, ValueError):
    """A value outside what flexctl accepts (a ``ValueError``)."""


class UserTypeError(UserError, TypeError):
    """A value of a type flexctl does not accept (a ``TypeError``)."""


def show(value, limit: int = 60) -> str:
    """``repr(value)`` shortened to ``limit`` characters (a 400-digit integer stays readable)."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10 ** 20:
        return f"an integer of {len(str(abs(value)))} digits ({str(value)[:8]}...)"
    try:
        s = repr(value)
    except Exception:  # noqa: BLE001 - a repr that fails must not hide the real error
        s = f"<{type(value).__name__}>"
    s = " ".join(s.split())
    return s if len(s) <= limit else s[:limit - 3] + "..."


def _range_text(lo, hi, lo_open, hi_open):
    a = "(" if lo_open else "["
    b = ")" if hi_open else "]"
    fmt = lambda v: "inf" if v == math.inf else ("-inf" if v == -math.inf else f"{v:g}")  # noqa: E731
    return f"{a}{fmt(lo)}, {fmt(hi)}{b}"


def check_real(name: str, value, *, allow_inf: bool = False, accepted: str | None = None) -> float:
    """Return ``value`` as a float, or raise if it is not a finite real number.

    ``accepted`` (e.g. ``"(0, inf)"``) is quoted in the messages. An integer too
    large for a float (e.g. 400 digits from a TOML file) is a ``ValueError``.
    """
    rng = f"; accepted range {accepted}" if accepted else ""
    if isinstance(value, bool) or not isinstance(value, (numbers.Real, np.floating, np.integer)):
        raise UserTypeError(f"{name} must be a real number, got {show(value)} of type "
                        f"{type(value).__name__}{rng}.")
    try:
        v = float(value)
    except OverflowError:
        raise UserInputError(f"{name} must be finite, got {show(value)}, too large for a floating-point "
                         f"number{rng}.") from None
    if math.isnan(v) or (math.isinf(v) and not allow_inf):
        raise UserInputError(f"{name} must be finite, got {show(value)}{rng}.")
    return v


def _check_bounds(name, v, value, lo, hi, lo_open, hi_open, unit):
    if lo is None and hi is None:
        return v
    lo_ = -math.inf if lo is None else lo
    hi_ = math.inf if hi is None else hi
    bad = (v < lo_ or (lo_open and v == lo_)) or (v > hi_ or (hi_open and v == hi_))
    if bad:
        u = f" {unit}" if unit else ""
        raise UserInputError(f"{name} must be in {_range_text(lo_, hi_, lo_open, hi_open)}{u}, got "
                         f"{show(value)}.")
    return v


def check_positive(name: str, value, *, allow_inf: bool = False, lo: float | None = None,
                   hi: float | None = None, unit: str = "") -> float:
    """Return ``value`` as a float, or raise unless it is a real number > 0.

    ``lo``, ``hi`` (optional) narrow the accepted range to [lo, hi]: the
    range in which what is built from the value stays finite and regular.
    """
    rng = "(0, inf]" if allow_inf else "(0, inf)"
    if lo is not None or hi is not None:
        rng = _range_text(lo if lo is not None else 0.0, hi if hi is not None else math.inf,
                          lo is None, hi is None)
    v = check_real(name, value, allow_inf=allow_inf, accepted=rng)
    if not v > 0.0:
        raise UserInputError(f"{name} must be positive (accepted range {rng}), got {show(value)}.")
    return _check_bounds(name, v, value, lo if lo is not None else 0.0, hi, lo is None, False, unit)


def check_nonnegative(name: str, value, *, allow_inf: bool = False, hi: float | None = None,
                      unit: str = "") -> float:
    """Return ``value`` as a float, or raise unless it is a real number >= 0 (and <= ``hi``)."""
    rng = "[0, inf]" if allow_inf else "[0, inf)"
    if hi is not None:
        rng = _range_text(0.0, hi, False, False)
    v = check_real(name, value, allow_inf=allow_inf, accepted=rng)
    if v < 0.0:
        raise UserInputError(f"{name} must be non-negative (accepted range {rng}), got {show(value)}.")
    return _check_bounds(name, v, value, 0.0, hi, False, False, unit)


def check_int(name: str, value, lo: int | None = None, hi: int | None = None) -> int:
    """Return ``value`` as an int, or raise unless it is an integer in [lo, hi]."""
    if isinstance(value, bool) or not isinstance(value, (numbers.Integral, np.integer)):
        raise UserTypeError(f"{name} must be an integer, got {show(value)} of type "
                        f"{type(value).__name__}.")
    v = int(value)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        lo_s = "-inf" if lo is None else str(lo)
        hi_s = "inf" if hi is None else str(hi)
        raise UserInputError(f"{name} must be an integer in [{lo_s}, {hi_s}], got {show(value)}.")
    return v


def check_choice(name: str, value, choices) -> str:
    """Return ``value`` unchanged, or raise unless it is one of ``choices``.

    The choices are strings: anything else (an ndarray, a number, None) is a
    ``TypeError`` naming ``name`` and the choices.
    """
    choices = tuple(choices)
    opts = ", ".join(repr(c) for c in choices)
    if all(isinstance(c, str) for c in choices) and not isinstance(value, str):
        raise UserTypeError(f"{name} must be a string, one of {opts}; got {show(value)} of type "
                        f"{type(value).__name__}.")
    if value not in choices:
        raise UserInputError(f"{name} must be one of {opts}; got {show(value)}.")
    return value


def check_finite_array(name: str, value, *, shape=None, ndim=None, min_size: int | None = None,
                       max_abs: float | None = None) -> np.ndarray:
    """Return ``value`` as a float ndarray, or raise if it has NaN/inf or is not numeric.

    Optional checks: ``ndim``; ``shape`` (a tuple, ``None`` entries free);
    ``min_size`` (at least that many entries); ``max_abs`` (every |entry| at
    most that: the range in which what is computed from it stays finite).
    Complex values are a ``TypeError`` (never silently cast to real).
    """
    if isinstance(value, (str, bytes, dict)) or value is None:
        raise UserTypeError(f"{name} must be an array of real numbers, got {show(value)}.")
    try:
        if np.iscomplexobj(value):
            raise UserTypeError(f"{name} must be an array of real numbers, got complex values "
                            f"{show(value)}.")
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:
        raise UserTypeError(f"{name} must be an array of real numbers, got {show(value)}.") from exc
    if not np.all(np.isfinite(arr)):
        raise UserInputError(f"{name} must contain only finite values (no NaN or inf).")
    if ndim is not None and arr.ndim != ndim:
        raise UserInputError(f"{name} must be a {ndim}-D array, got shape {arr.shape}.")
    if shape is not None:
        ok = arr.ndim == len(shape) and all(s is None or s == a for s, a in zip(shape, arr.shape,
                                                                                   strict=False))
        if not ok:
            want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + \
                ("," if len(shape) == 1 else "") + ")"
            raise UserInputError(f"{name} must have shape {want}, got shape {arr.shape}.")
    if min_size is not None and arr.size < min_size:
        raise UserInputError(f"{name} must have at least {min_size} value(s), got {arr.size}.")
    if max_abs is not None and arr.size and float(np.max(np.abs(arr))) > max_abs:
        raise UserInputError(f"{name} must have every |value| <= {max_abs:g}, got "
                         f"{float(np.max(np.abs(arr))):.3g}.")
    return arr


def is_complex(value) -> bool:
    """``numpy.iscomplexobj(value)``, False for anything numpy cannot make an array of."""
    try:
        return bool(np.iscomplexobj(value))
    except Exception:  # noqa: BLE001 - ragged lists etc.: the conversion that follows reports them
        return False


def check_name(name: str, value, *, allow_none: bool = False) -> str | None:
    """Return a signal or system name, or raise: a non-empty string without '.'.

    (python-control reserves '.' for ``system.signal`` references.)
    """
    if value is None and allow_none:
        return None
    if not isinstance(value, str) or not value:
        raise UserTypeError(f"{name} must be a non-empty string, got {show(value)} of type "
                        f"{type(value).__name__}.")
    if "." in value:
        raise UserInputError(f"{name} must be a non-empty string without '.', got {value!r}.")
    return value


def check_bool(name: str, value) -> bool:
    """Return ``value`` as a bool, or raise unless it is True/False (or a numpy bool)."""
    if not isinstance(value, (bool, np.bool_)):
        raise UserTypeError(f"{name} must be True or False, got {show(value)} of type "
                        f"{type(value).__name__}.")
    return bool(value)


def check_path(name: str, value) -> Path:
    """Return ``value`` as a ``Path``, or raise unless it is a non-empty str or os.PathLike."""
    if isinstance(value, os.PathLike):
        value = os.fspath(value)
    if not isinstance(value, str):
        raise UserTypeError(f"{name} must be a file or folder path (str or os.PathLike), got "
                        f"{show(value)} of type {type(value).__name__}.")
    if not value or "\0" in value:
        raise UserInputError(f"{name} must be a non-empty path without NUL characters, got {value!r}.")
    return Path(value)


def check_response(name: str, value):
    """Return ``value``, or raise unless it is a ``control.TimeResponseData`` (or a ``_trace.Trace``).

    A :class:`flexctl._trace.Trace` (the arrays of a batch run) passes too; python-control is
    not imported for the check when it has not been imported (nothing is a
    ``TimeResponseData`` then).
    """
    from ._lazy import is_control
    from ._trace import Trace

    if not (isinstance(value, Trace) or is_control(value, "TimeResponseData")):
        raise UserTypeError(f"{name} must be a control.TimeResponseData (e.g. from flexctl.simulate), "
                        f"got {show(value)} of type {type(value).__name__}.")
    return value
