"""Bounds on the work of a call, and checks of what is built (issue 14: no hang, no silent NaN).

Every simulation, grid and sampled system of flexctl is bounded by one of the
limits below; exceeding one is a ``ValueError`` that names the parameter
(``tf``, ``dt``, ``output_step``, ``step``, ...) and the limit, raised before
any work is done.

=====================  ===========  =============================================
limit                  value        what it bounds
=====================  ===========  =============================================
``MAX_SAMPLES``        1 000 000    time points of one simulation's output grid
``MAX_STEPS``          50 000       integration steps of one python-control run
                                    (:func:`flexctl.simulate`: RK4 steps or
                                    solve_ivp steps; ``max_steps`` changes it)
``MAX_BATCH_STEPS``    500 000      RK4 steps of each run of
                                    :func:`flexctl.simulate_batch`
``MAX_SUBSTEPS``       10 000       RK4 substeps per sample of a sampled system
                                    (:func:`flexctl.sampled`)
=====================  ===========  =============================================

Measured on the 2-core CI machine, a one-mode hybrid loop: the python-control
path costs ~0.4 ms an RK4 step and ~0.7 ms a solve_ivp step (50 000 steps ≈
20–35 s); :func:`flexctl.simulate_batch` ~0.35 ms a step for one run, ~0.9 ms
for a batch of 100 (500 000 steps ≈ 3 min for one run).
"""

from __future__ import annotations

import math

import numpy as np

from ._validate import UserInputError

__all__ = ["MAX_SAMPLES", "MAX_STEPS", "MAX_BATCH_STEPS", "MAX_SUBSTEPS", "grid_points",
           "check_step_count", "check_finite_result", "spectral_radius"]

MAX_SAMPLES = 1_000_000
MAX_STEPS = 50_000
MAX_BATCH_STEPS = 500_000
MAX_SUBSTEPS = 10_000


def grid_points(tf: float, step: float, *, step_name: str = "dt", limit: int = MAX_SAMPLES) -> int:
    """Number of intervals ``round(tf/step)`` of a time grid, or raise if it exceeds ``limit``.

    ``tf`` and ``step`` are validated positive floats. The error names both
    parameters and the limit.
    """
    ratio = tf / step
    if not ratio <= limit:          # also catches inf
        raise UserInputError(f"tf / {step_name} = {tf:g} s / {step:g} s gives {ratio:.3g} samples, more "
                         f"than the limit of {limit:,} samples of one simulation; shorten tf or "
                         f"lengthen {step_name}.")
    return max(1, int(round(ratio)))


def check_step_count(n_steps: float, limit: int, detail: str, *, name: str = "step") -> int:
    """Raise ``ValueError`` naming ``name`` when ``n_steps`` exceeds ``limit``; return it as int."""
    if not n_steps <= limit:
        raise UserInputError(f"{name}: {detail} needs {n_steps:.3g} integration steps, more than the limit "
                         f"of {limit:,}; {_advice(name)}")
    return int(n_steps)


def _advice(name):
    if name == "max_steps":
        return "raise max_steps, shorten tf or check the gains and the link parameters (a stiff loop)."
    return ("shorten tf, or check params: the gains (kp, kd, lam, phi, ki, ks) and the link parameters "
            "(link_*) make a very fast closed loop.")


def check_finite_result(value, what: str, blame: str):
    """Return ``value`` if every entry is finite; else raise ``ValueError`` blaming ``blame``.

    ``what`` says what was computed (e.g. "the accelerations"), ``blame`` which
    arguments are too large (e.g. "x or tau").
    """
    arr = np.asarray(value)
    if arr.dtype.kind in "fc" and not np.all(np.isfinite(arr)):
        raise ValueError(f"{what} overflow (non-finite) for these values of {blame}: they are too "
                         f"large in magnitude.")
    return value


def spectral_radius(A) -> float:
    """Largest eigenvalue magnitude of the square matrix (or stack of matrices) ``A``, 1/s."""
    A = np.asarray(A, dtype=float)
    if A.size == 0:
        return 0.0
    if not np.all(np.isfinite(A)):
        return math.inf
    return float(np.max(np.abs(np.linalg.eigvals(A))))

