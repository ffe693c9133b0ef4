"""Tiny dispatch primitives: plain Python for floats, numpy for arrays.

The control laws and the plant are written once, as functions of their
signals, and run in two settings:

* inside python-control callbacks, on plain floats (``u.tolist()``), where
  numpy's per-call overhead on 1-element arrays (~1–3 µs an operation)
  would dominate the run time;
* in :func:`flexctl.simulate_batch`, on arrays of shape (B,) holding one
  value per closed loop of the batch.

Arithmetic (``+ - * /``, ``abs``) already works on both; the functions here
cover what does not (branching, clipping, the sign, the maximum, small
matrix products).  Each takes the Python path only when no argument is an
array, so a float gain with an array signal uses numpy.

Matrix convention of :func:`mv` and :func:`dot` ("state-first"): a vector
is ``(n, *batch)`` and a matrix ``(rows, cols, *batch)`` — the batch axes
trail, so that one element's state of a batch, ``x[:, b]``, is a column and
each state component ``x[i]`` is a contiguous ``(B,)`` row.  A 2-D matrix is
shared by the whole batch.
"""

from __future__ import annotations

import numpy as np

__all__ = ["where", "clip", "sign", "maximum", "mv", "dot", "nonzero_columns"]

_ARRAY = np.ndarray


def where(cond, a, b):
    """``a`` where ``cond`` else ``b`` (``a if cond else b`` for a Python/numpy bool)."""
    if isinstance(cond, (bool, np.bool_)):
        return a if cond else b
    return np.where(cond, a, b)


def clip(v, lo, hi):
    """``v`` clipped to [lo, hi] (NaN stays NaN, as with ``numpy.minimum/maximum``)."""
    if isinstance(v, _ARRAY) or isinstance(lo, _ARRAY) or isinstance(hi, _ARRAY):
        return np.minimum(np.maximum(v, lo), hi)
    return lo if v < lo else (hi if v > hi else v)


def sign(v):
    """sgn(v) as a float: −1.0, 0.0 or +1.0."""
    if isinstance(v, _ARRAY):
        return np.sign(v)
    return 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)


def maximum(a, b):
    """Elementwise maximum of ``a`` and ``b``."""
    if isinstance(a, _ARRAY) or isinstance(b, _ARRAY):
        return np.maximum(a, b)
    return a if a > b else b


def mv(M, v, out=None, cols=None):
    """Matrix–vector product Σ_j M[i, j] v[j] in the state-first convention.

    ``M`` is (r, c) (shared) or (r, c, *batch) (one matrix per element);
    ``v`` is (c,) or (c, *batch).  Returns (r,) or (r, *batch).

    ``out``: where to write the product (its shape). ``cols``: for per-element
    matrices, the columns that hold a non-zero entry (:func:`nonzero_columns`):
    the sum then runs over those alone, in the order of the einsum it replaces
    (the skipped terms are exact zeros), e.g. the zero θ and θ̇ columns of a
    stacked ``[−M₀⁻¹K, −M₀⁻¹D]``.
    """
    if M.ndim == 2 and v.ndim <= 2:
        return M.dot(v) if out is None else np.dot(M, v, out=out)
    if cols is None:
        return np.einsum("ij...,j...->i...", M, v, out=out)
    if not cols:
        z = np.zeros((M.shape[0],) + np.broadcast_shapes(M.shape[2:], v.shape[1:]))
        if out is None:
            return z
        out[...] = z
        return out
    j0 = cols[0]
    out = np.multiply(M[:, j0], v[j0], out=out)
    for j in cols[1:]:
        out += M[:, j] * v[j]
    return out


def nonzero_columns(M) -> tuple:
    """The columns j of ``M`` (r, c, *batch) with a non-zero (or NaN) entry, for :func:`mv`."""
    return tuple(j for j in range(M.shape[1]) if np.any(M[:, j] != 0.0))


def dot(a, b):
    """Σ_i a[i] b[i] over the leading (state) axis: a scalar or a (*batch) array."""
    if a.ndim == 1 and b.ndim == 1:
        return a.dot(b)
    if a.shape[0] <= 4:            # a few modes: elementwise products beat einsum's overhead
        s = a[0] * b[0]
        for i in range(1, a.shape[0]):
            s = s + a[i] * b[i]
        return s
    return np.einsum("i...,i...->...", a, b)
