"""The reference θ_d(t) of :func:`flexctl.simulate_batch` (``reference=``): a step, a sampled
trajectory, a callable of t or a shaped step, turned into what the engines read.

=====================================  ==============================================================
``reference=``                         the engines get
=====================================  ==============================================================
None (default) or a number             a constant step (``params["reference"]``, or the number, as
                                       today: the fast path, no path at all)
array (N,) or (B, N)                   the samples on the simulation grid ``res.time`` (output grid
                                       of the continuous loops, sample grid of the fuzzy loop)
callable ``r(t)``                      ``r(res.time)`` ((N,) or (B, N)): the same samples
a :class:`~flexctl.controllers.shaping.Shaper`  the shaped step of height ``params["reference"]``:
                                       :func:`~flexctl.controllers.shaping.shaped_step` on the grid,
                                       ``hold="linear"`` (continuous) or ``"zoh"`` (fuzzy) — the
                                       input :func:`flexctl.sim.shaped.shaped_response` feeds
=====================================  ==============================================================

Between the samples the continuous engines interpolate linearly at every RK4 stage
(:func:`flexctl.sim.engines.reference_at`), as python-control interpolates an input between
its time points, so a batch run equals ``simulate(loop, T, U)`` with U the same samples; the
fuzzy engine reads θ_d(nT) at the samples. The batch's PD takes no reference derivatives
(θ̇_d = θ̈_d = 0, the default :func:`~flexctl.augmented_pd` and :func:`~flexctl.hybrid_loop`),
so no derivative of the path is formed. The metrics settle about the final value θ_d(t_f).
"""

from __future__ import annotations

import numpy as np

from .._validate import show

__all__ = ["parse_reference", "reference_path"]


def parse_reference(reference, values):
    """(kind, spec, rows): check ``reference`` before the grid exists.

    kind is ``"step"`` (None or a number: ``values["reference"]`` set), ``"array"``,
    ``"callable"`` or ``"shaped"``; rows the number of runs a (B, N) array fixes (else None).
    """
    if reference is None:                # the constant step: nothing imported (flexctl compare's
        return "step", None, None        # path imports no python-control, tests/test_lazy_control.py)
    from ..controllers.shaping import Shaper

    if isinstance(reference, Shaper):
        return "shaped", reference, None
    given = "reference" in values
    if callable(reference):
        kind, spec, rows = "callable", reference, None
    else:
        try:
            if isinstance(reference, (str, bytes)) or np.iscomplexobj(reference):
                raise TypeError
            arr = np.asarray(reference, dtype=float)
        except (TypeError, ValueError):
            raise TypeError(f"reference must be None, a number (rad), an array over the time grid, "
                            f"a callable r(t) or a Shaper, got {show(reference)}.") from None
        if arr.ndim == 0:
            if given:
                raise ValueError("reference: give the step height either as reference= or as "
                                 "params['reference'], not both.")
            if not (np.isfinite(arr) and arr != 0.0):
                raise ValueError(f"reference must be finite and non-zero (rad), got {float(arr)!r}.")
            values["reference"] = arr
            return "step", None, None
        if arr.ndim > 2:
            raise ValueError(f"reference as an array must have shape (N,) or (B, N) (N time points), "
                             f"got shape {arr.shape}.")
        if not np.all(np.isfinite(arr)):
            raise ValueError("reference must hold finite values (rad).")
        kind, spec, rows = "array", arr, (arr.shape[0] if arr.ndim == 2 else None)
    if given:
        raise ValueError(f"reference: a {kind} reference sets θ_d(t) itself; params['reference'] "
                         "(a step height) goes with a number or a Shaper only.")
    return kind, spec, rows


def reference_path(kind, spec, T, B, heights, hold):
    """The path on the grid ``T`` ((N,) or (B, N)) and the final values (float or (B,)).

    ``heights``: the step heights (float or (B,)) for a shaped step; ``hold``: ``"linear"``
    or ``"zoh"`` (shaped steps).
    """
    N = T.size
    if kind == "shaped":
        from ..controllers.shaping import shaped_step

        unit = shaped_step(spec, T, 1.0, hold=hold)
        h = np.asarray(heights, dtype=float)
        path = unit * h if h.ndim == 0 else h[:, None] * unit[None, :]
    elif kind == "callable":
        try:
            path = np.asarray(spec(T.copy()), dtype=float)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"reference(t) must return numbers for the time grid t (shape "
                             f"({N},)): {exc}") from None
        if path.ndim == 0:
            path = np.full(N, float(path))
        if path.shape not in ((N,), (B, N)):
            raise ValueError(f"reference(t) must return shape ({N},) or ({B}, {N}) for the {N} "
                             f"time points, got {path.shape}.")
        if not np.all(np.isfinite(path)):
            raise ValueError("reference(t) returned non-finite values.")
    else:
        path = spec
        if path.shape[-1] != N or (path.ndim == 2 and path.shape[0] != B):
            raise ValueError(f"reference as an array must have shape ({N},) or ({B}, {N}) on the "
                             f"time grid of {N} points, got {path.shape}.")
    final = path[..., -1]
    return path, (float(final) if path.ndim == 1 else final.copy())
