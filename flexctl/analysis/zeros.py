"""Transmission zeros and minimum-phase checks of the link's SISO channels."""

from __future__ import annotations

import control as ct
import numpy as np
import scipy.linalg

from .._validate import check_positive, show

__all__ = ["transmission_zeros", "is_minimum_phase", "siso"]


def siso(system, output: str = "y_tip", input: str = "tau") -> ct.StateSpace:
    """The SISO channel ``input → output`` of a link or StateSpace.

    ``system`` may be a :class:`flexctl.FlexibleLink` (its ``linear()`` model
    is used) or a ``control.StateSpace`` with named signals.
    """
    sys = system.linear() if hasattr(system, "linear") and not isinstance(system, ct.LTI) else system
    if not isinstance(sys, ct.StateSpace):
        raise TypeError(
            f"system must be a FlexibleLink or a control.StateSpace, got {type(system).__name__}."
        )
    if sys.dt not in (0, None):
        raise ValueError(f"system must be continuous-time (dt = 0), got dt = {sys.dt!r}.")
    for nm, v, labels in (("output", output, sys.output_labels), ("input", input, sys.input_labels)):
        if not isinstance(v, str):
            raise TypeError(f"{nm} must be a signal name (str), one of {labels}; got {show(v)}.")
        if v not in labels:
            raise ValueError(f"{nm} must be one of {labels} (the system's {nm}s); got {v!r}.")
    if not all(np.all(np.isfinite(np.asarray(m, dtype=float))) for m in (sys.A, sys.B, sys.C, sys.D)):
        raise ValueError("system has non-finite matrices A, B, C or D.")
    return sys[sys.output_labels.index(output), sys.input_labels.index(input)]


def transmission_zeros(system, output: str = "y_tip", input: str = "tau") -> np.ndarray:
    """Finite transmission zeros of the channel ``input → output``, sorted by real part.

    Parameters
    ----------
    system : FlexibleLink or control.StateSpace
        The link (its linear model about rest is used) or a named StateSpace.
    output, input : str, optional
        Signal names; the defaults give the tip position τ → y_tip.

    Returns
    -------
    numpy.ndarray
        Complex zeros, rad/s, sorted by (real part, imaginary part).

    Notes
    -----
    The zeros are the finite generalized eigenvalues of the Rosenbrock pencil
    ([[A, B], [C, D]], [[I, 0], [0, 0]]), computed with QZ
    (:func:`scipy.linalg.eigvals`); infinite eigenvalues (β ≈ 0) are dropped.
    """
    g = siso(system, output, input)
    A, B, C, D = (np.asarray(m, dtype=float) for m in (g.A, g.B, g.C, g.D))
    n = A.shape[0]
    P = np.block([[A, B], [C, D]])
    E = np.zeros_like(P)
    E[:n, :n] = np.eye(n)
    alpha, beta = scipy.linalg.eigvals(P, E, homogeneous_eigvals=True)
    scale = max(1.0, np.abs(P).max())
    finite = np.abs(beta) > 1e-10 * np.abs(alpha) / scale
    z = alpha[finite] / beta[finite]
    z = z[np.abs(z) < 1e12 * scale]
    # Sort on real parts rounded to 10 significant digits so that the two
    # members of a conjugate pair always come out as (−j, +j).
    key = np.array([float(f"{r:.10g}") for r in z.real])
    return z[np.lexsort((z.imag, key))]


def is_minimum_phase(system, output: str = "y_tip", input: str = "tau", rtol: float = 1e-9) -> bool:
    """Whether the channel ``input → output`` has no zero in the open right half-plane.

    A zero counts as right-half-plane when Re z > rtol·max(1, |z|); zeros on
    the imaginary axis (undamped antiresonances) do not make a channel
    non-minimum phase.
    """
    rtol = check_positive("rtol", rtol)
    z = transmission_zeros(system, output, input)
    return bool(not np.any(z.real > rtol * np.maximum(1.0, np.abs(z))))
