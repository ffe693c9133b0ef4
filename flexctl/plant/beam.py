"""Euler–Bernoulli beam eigenproblems: exact frequencies and mode shapes.

One well-conditioned formulation serves both the exact continuum
frequencies of hub + beam + payload (:func:`exact_frequencies`) and the
assumed-mode shape functions of the clamped-free and clamped-mass families
(:class:`ModeShapes`).

Notes
-----
Free vibration of the beam gives ω² = EI β⁴/ρ and
φ(x) = a₁ cos βx + a₂ sin βx + a₃ e^{−βx} + a₄ e^{β(x−L)}.
The two exponentials replace cosh/sinh so that every basis function and its
scaled derivatives φ⁽ᵏ⁾/βᵏ stay within [−1, 1] on [0, L]: the 4×4
boundary-condition matrix stays well conditioned for any βL, and its
determinant needs no cosh βL scaling. Boundary conditions (GUIDE §1):

* x = 0, clamped: φ(0) = 0, φ'(0) = 0;
* x = 0, hub of inertia J_h: φ(0) = 0, EI φ''(0) + J_h ω² φ'(0) = 0;
* x = L, payload (m_p, J_p): EI φ''(L) − J_p ω² φ'(L) = 0 and
  EI φ'''(L) + m_p ω² φ(L) = 0.

Each row is divided by (1 + its frequency-dependent coefficient) so that
J_h → ∞ turns the hub condition continuously into φ'(0) = 0.
Roots of the determinant are bracketed on a fine grid of βL and refined with
:func:`scipy.optimize.brentq`.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from scipy.optimize import brentq

from .._validate import check_finite_array, check_int, check_nonnegative, check_positive
from ..plant.params import SCALE_RANGE, LinkParams, check_payload
from ..vocabulary import MAX_MODES


@functools.lru_cache(maxsize=8)
def _gauss_legendre(m: int) -> tuple[np.ndarray, np.ndarray]:
    """The m-point Gauss–Legendre nodes and weights on [-1, 1], computed once per m.

    ``numpy.polynomial.legendre.leggauss(120)`` costs ~7 ms, about half of building a
    :class:`FlexibleLink`; a 400-plant batch builds 400 shapes with the same m. The arrays are
    returned read-only (shared by every shape).
    """
    xg, wg = np.polynomial.legendre.leggauss(m)
    xg.flags.writeable = False
    wg.flags.writeable = False
    return xg, wg

__all__ = ["exact_frequencies", "exact_betas", "ModeShapes", "MAX_MODES"]

#: Largest number of modes any shape family supports here (quadrature and
#: root-bracketing are sized for it).
#: Largest number of assumed modes (:data:`flexctl.vocabulary.MAX_MODES`).
MAX_MODES = MAX_MODES


def _basis(beta: np.ndarray, x: np.ndarray, length: float, k: int) -> np.ndarray:
    """Scaled k-th derivative φ⁽ᵏ⁾/βᵏ of the four basis functions.

    ``beta`` and ``x`` broadcast; the result has a trailing axis of size 4.
    """
    bx = beta * x
    ph = 0.5 * math.pi * k
    return np.stack(
        [
            np.cos(bx + ph),
            np.sin(bx + ph),
            (-1.0) ** k * np.exp(-bx),
            np.exp(beta * (x - length)),
        ],
        axis=-1,
    )


def _bc_matrix(beta, length, rho, hub_inertia, tip_mass, tip_inertia):
    """Boundary-condition matrix (…, 4, 4) at the wavenumbers ``beta`` (1/m).

    ``hub_inertia=None`` means a clamped root (φ'(0) = 0), which is also the
    limit J_h → ∞.
    """
    beta = np.asarray(beta, dtype=float)[..., None]
    L = length
    rows = [_basis(beta, 0.0, L, 0)[..., 0, :]]
    if hub_inertia is None or math.isinf(hub_inertia):
        rows.append(_basis(beta, 0.0, L, 1)[..., 0, :])
    else:
        h = hub_inertia * beta**3 / rho
        rows.append(
            (_basis(beta, 0.0, L, 2)[..., 0, :] + h * _basis(beta, 0.0, L, 1)[..., 0, :]) / (1 + h)
        )
    j = tip_inertia * beta**3 / rho
    rows.append((_basis(beta, L, L, 2)[..., 0, :] - j * _basis(beta, L, L, 1)[..., 0, :]) / (1 + j))
    mu = tip_mass * beta / rho
    rows.append((_basis(beta, L, L, 3)[..., 0, :] + mu * _basis(beta, L, L, 0)[..., 0, :]) / (1 + mu))
    return np.stack(rows, axis=-2)


def _roots(n, length, rho, hub_inertia, tip_mass, tip_inertia):
    """First ``n`` positive roots β (1/m) of the boundary-condition determinant."""

    def det(bl):
        return np.linalg.det(_bc_matrix(np.asarray(bl) / length, length, rho, hub_inertia,
                                        tip_mass, tip_inertia))

    # Geometric grid at low βL (very heavy payloads push the first root
    # towards 0), then a uniform grid finer than any root spacing.
    grid = np.concatenate([np.geomspace(1e-3, 1.0, 400, endpoint=False),
                           np.arange(1.0, math.pi * (n + 2) + 1.0, 0.01)])
    values = det(grid)
    roots = []
    for i in np.flatnonzero(np.sign(values[:-1]) * np.sign(values[1:]) < 0):
        r = brentq(lambda b: float(det(b)), grid[i], grid[i + 1], xtol=1e-14, rtol=1e-15,
                   maxiter=200)
        roots.append(r / length)
        if len(roots) == n:
            break
    if len(roots) < n:  # pragma: no cover - grid covers n roots by construction
        raise RuntimeError(f"found only {len(roots)} of {n} beam roots; please report this")
    return np.array(roots)


def exact_betas(params: LinkParams, n: int = 3) -> np.ndarray:
    """Wavenumbers β_k (1/m) of the first ``n`` flexible modes of the continuum.

    See :func:`exact_frequencies`; ω_k = β_k² √(EI/ρ).
    """
    if not isinstance(params, LinkParams):
        raise TypeError(f"params must be a LinkParams, got {type(params).__name__}.")
    n = check_int("n", n, 1, MAX_MODES)
    return _roots(n, params.length, params.rho, params.hub_inertia, params.payload_mass,
                  params.payload_inertia)


def exact_frequencies(params: LinkParams, n: int = 3) -> np.ndarray:
    """Exact natural frequencies (rad/s) of hub + Euler–Bernoulli beam + payload.

    Solves the continuum boundary-value problem (not assumed modes): the hub
    of inertia J_h turns freely (no torque), the beam carries a tip mass m_p
    and tip inertia J_p. The rigid-body mode ω = 0 is excluded.

    Parameters
    ----------
    params : LinkParams
        Physical parameters; a huge ``hub_inertia`` (1e12) gives the clamped
        beam to rounding.
    n : int, optional
        Number of frequencies, 1 to ``MAX_MODES``.

    Returns
    -------
    numpy.ndarray
        The first ``n`` flexible natural frequencies, rad/s, ascending.

    Notes
    -----
    With ω² = EIβ⁴/ρ the boundary conditions are φ(0) = 0,
    EI φ''(0) + J_h ω² φ'(0) = 0, EI φ''(L) − J_p ω² φ'(L) = 0 and
    EI φ'''(L) + m_p ω² φ(L) = 0; see the module notes for the
    well-conditioned basis. Limits: J_h → ∞ and m_p = J_p = 0 gives
    β₁L = 1.875104…; J_h = m_p = J_p = 0 gives tan βL = tanh βL
    (β₁L = 3.926602…).

    Examples
    --------
    >>> from flexctl import TABLE1, exact_frequencies
    >>> exact_frequencies(TABLE1, 2).round(3)  # doctest: +SKIP
    """
    betas = exact_betas(params, n)
    return betas**2 * math.sqrt(params.EI / params.rho)


class ModeShapes:
    """Clamped-root beam mode shapes φ_i(x) normalized so that ∫₀ᴸ φ_i² dx = 1.

    The eigenfunctions of a beam clamped at x = 0 with a tip mass and tip
    inertia at x = L (both zero gives the clamped-free family
    φ = cosh βx − cos βx − σ(sinh βx − sin βx), β₁L = 1.8751…).

    Parameters
    ----------
    length, rho : float
        Beam length (m) and mass per length (kg/m), each in [1e-30, 1e30]
        (:data:`flexctl.plant.params.SCALE_RANGE`).
    n : int
        Number of shapes, 1 to ``MAX_MODES``.
    tip_mass, tip_inertia : float, optional
        Tip mass (kg) and inertia (kg·m²) used in the boundary conditions,
        in [0, 1e9 ρL] and [0, 1e9 ρL³] (:data:`flexctl.plant.params.MAX_PAYLOAD_RATIO`).

    Attributes
    ----------
    betas : numpy.ndarray
        Wavenumbers β_i, 1/m.
    coeffs : numpy.ndarray
        (n, 4) coefficients on the basis cos βx, sin βx, e^{−βx}, e^{β(x−L)}.
    """

    def __init__(self, length, rho, n, tip_mass=0.0, tip_inertia=0.0):
        lo, hi = SCALE_RANGE
        self.length = check_positive("length", length, lo=lo, hi=hi, unit="m")
        self.rho = check_positive("rho", rho, lo=lo, hi=hi, unit="kg/m")
        self.n = check_int("n_modes", n, 1, MAX_MODES)
        self.tip_mass = check_nonnegative("tip_mass", tip_mass, hi=hi, unit="kg")
        self.tip_inertia = check_nonnegative("tip_inertia", tip_inertia, hi=hi, unit="kg m^2")
        check_payload("tip_mass", self.tip_mass, "tip_inertia", self.tip_inertia, self.rho, self.length)
        self.betas = _roots(self.n, self.length, self.rho, None, self.tip_mass, self.tip_inertia)
        coeffs = []
        for b in self.betas:
            B = _bc_matrix(b, self.length, self.rho, None, self.tip_mass, self.tip_inertia)
            coeffs.append(np.linalg.svd(B)[2][-1])
        self.coeffs = np.array(coeffs)
        # Gauss–Legendre nodes on [0, L]: exact to rounding for these shapes.
        xg, wg = _gauss_legendre(max(120, 12 * self.n))
        self.quad_x = 0.5 * self.length * (xg + 1.0)
        self.quad_w = 0.5 * self.length * wg
        raw = self._eval_raw(self.quad_x, 0)
        scale = 1.0 / np.sqrt(raw**2 @ self.quad_w)
        tip = self._eval_raw(np.array([self.length]), 0)[:, 0]
        scale *= np.where(tip < 0, -1.0, 1.0)  # sign: φ_i(L) > 0
        self.coeffs = self.coeffs * scale[:, None]

    def _eval_raw(self, x, derivative):
        x = np.asarray(x, dtype=float)
        basis = _basis(self.betas[:, None], x[None, :], self.length, derivative)  # (n, m, 4)
        return np.einsum("nmk,nk->nm", basis, self.coeffs) * self.betas[:, None] ** derivative

    def __call__(self, x, derivative: int = 0) -> np.ndarray:
        """φ_i⁽ᵏ⁾(x) for all shapes: array (n, len(x)) in 1/m^(k+1/2)."""
        derivative = check_int("derivative", derivative, 0, 4)
        try:
            x = np.atleast_1d(check_finite_array("x", x))
        except ValueError:
            raise ValueError(f"x must lie in [0, {self.length}] m (the beam), got non-finite "
                             "values.") from None
        if x.ndim != 1:
            raise ValueError(f"x must be a number or a 1-D array of positions (m), got shape {x.shape}.")
        if np.any((x < -1e-12) | (x > self.length * (1 + 1e-12))):
            raise ValueError(f"x must lie in [0, {self.length}] m (the beam), got values in "
                             f"[{x.min():.3g}, {x.max():.3g}].")
        return self._eval_raw(x, derivative)

    def integral(self, f) -> np.ndarray:
        """∫₀ᴸ f(x) dx by the stored quadrature; ``f`` maps x → array (…, len(x))."""
        return f(self.quad_x) @ self.quad_w
