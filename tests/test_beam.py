"""Exact beam frequencies and the assumed-mode shape functions.

Independent truths used here (none of them calls flexctl's root finder):

* textbook characteristic equations solved in the test with brentq —
  clamped-free cos βL cosh βL + 1 = 0, pinned-free tan βL = tanh βL,
  clamped with tip mass 1 + cos cosh + μβL (cos sinh − sin cosh) = 0 —
  and their large-k asymptotes (k − ½)π and (k + ¼)π;
* a finite-element model written here: Hermite-cubic Euler–Bernoulli
  elements with consistent mass, the hub inertia on the root rotation, the
  payload mass and inertia on the tip translation and rotation;
* the textbook clamped-free shape cosh βx − cos βx − σ(sinh βx − sin βx);
* the beam ODE, boundary conditions and orthogonality, evaluated with a
  quadrature rule chosen here (not the module's).
"""

import math

import numpy as np
import pytest
import scipy.linalg
from scipy.optimize import brentq

from flexctl import MAX_MODES, TABLE1, LinkParams, ModeShapes, exact_betas, exact_frequencies
from flexctl.plant.params import TABLE1_CENTROIDAL_JP

#: A hub this heavy is the clamped root to rounding (ρL³/J_h ≈ 1e-13).
CLAMPED = 1e12

ARMS = {
    "table1": TABLE1,  # no payload inertia of its own since issue 10
    "heavy-payload": TABLE1.replace(payload_mass=0.5, payload_inertia=0.01),
    "light-hub": TABLE1.replace(hub_inertia=0.02),
    # the old reading of Table 1 (J_p = 0.067 of its own): keeps a large tip inertia tested
    "centroidal-jp": TABLE1_CENTROIDAL_JP,
}


def _bare(**kw):
    return TABLE1.replace(payload_mass=0.0, payload_inertia=0.0, **kw)


def _char_roots(f, n, lo=0.5, step=0.05):
    """First n sign-change roots of f on (lo, ...), refined by brentq (written here)."""
    roots, a = [], lo
    while len(roots) < n:
        b = a + step
        if f(a) * f(b) < 0:
            roots.append(brentq(f, a, b, xtol=1e-15, rtol=1e-15))
        a = b
    return np.array(roots)


def clamped_free_roots(n):
    # cos x cosh x + 1 = 0, divided by cosh x.
    return _char_roots(lambda x: math.cos(x) + 1.0 / math.cosh(x), n)


def pinned_free_roots(n):
    # tan x = tanh x  <=>  sin x − cos x tanh x = 0 (no poles).
    return _char_roots(lambda x: math.sin(x) - math.cos(x) * math.tanh(x), n)


def clamped_tip_mass_roots(n, mu):
    # 1 + cos cosh + μx (cos sinh − sin cosh) = 0, divided by cosh x; μ = m_p/(ρL).
    def f(x):
        return (1.0 / math.cosh(x) + math.cos(x)
                + mu * x * (math.cos(x) * math.tanh(x) - math.sin(x)))
    return _char_roots(f, n)


def fe_squared_frequencies(p, n_el=60, clamped=False):
    """ω² of hub + beam + payload from Hermite-cubic beam elements (consistent mass).

    DOFs (v_k, v'_k) per node, v the absolute transverse displacement; the
    root displacement is fixed, the root rotation carries J_h (or is fixed
    too when ``clamped``), the tip carries m_p and J_p.
    """
    L, rho, EI = p.length, p.rho, p.EI
    h = L / n_el
    ke = EI / h**3 * np.array([[12, 6 * h, -12, 6 * h],
                               [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                               [-12, -6 * h, 12, -6 * h],
                               [6 * h, 2 * h * h, -6 * h, 4 * h * h]])
    me = rho * h / 420 * np.array([[156, 22 * h, 54, -13 * h],
                                   [22 * h, 4 * h * h, 13 * h, -3 * h * h],
                                   [54, 13 * h, 156, -22 * h],
                                   [-13 * h, -3 * h * h, -22 * h, 4 * h * h]])
    nd = 2 * (n_el + 1)
    K = np.zeros((nd, nd))
    M = np.zeros((nd, nd))
    for e in range(n_el):
        K[2 * e:2 * e + 4, 2 * e:2 * e + 4] += ke
        M[2 * e:2 * e + 4, 2 * e:2 * e + 4] += me
    M[1, 1] += 0.0 if clamped else p.hub_inertia
    M[-2, -2] += p.payload_mass
    M[-1, -1] += p.payload_inertia
    keep = slice(2, None) if clamped else slice(1, None)
    return scipy.linalg.eigh(K[keep, keep], M[keep, keep], eigvals_only=True)


def fe_frequencies(p, n, n_el=60, clamped=False):
    w2 = fe_squared_frequencies(p, n_el, clamped)
    if not clamped:
        # The hub turns freely: one rigid-body eigenvalue ω² = 0 (to rounding).
        assert abs(w2[0]) < 1e-6 * w2[1]
        w2 = w2[1:]
    return np.sqrt(w2[:n])


# ------------------------------------------------------------ textbook limits
def test_reference_roots_are_the_textbook_values():
    # Guard the test's own root finder against the published constants.
    np.testing.assert_allclose(clamped_free_roots(3),
                               [1.875104068711961, 4.694091132974175, 7.854757438237613],
                               rtol=1e-14)
    np.testing.assert_allclose(pinned_free_roots(2), [3.926602312047919, 7.068582745628732],
                               rtol=1e-14)


def test_clamped_free_limit():
    p = _bare(hub_inertia=CLAMPED)
    np.testing.assert_allclose(exact_betas(p, 3) * p.length,
                               [1.875104068711961, 4.694091132974175, 7.854757438237613],
                               rtol=1e-10)
    np.testing.assert_allclose(exact_betas(p, 8) * p.length, clamped_free_roots(8), rtol=1e-10)
    # ω = β² √(EI/ρ)
    np.testing.assert_allclose(exact_frequencies(p, 3),
                               (clamped_free_roots(3) / p.length) ** 2 * math.sqrt(p.EI / p.rho),
                               rtol=1e-10)


def test_pinned_free_limit():
    p = _bare(hub_inertia=1e-12)
    np.testing.assert_allclose(exact_betas(p, 2) * p.length,
                               [3.926602312047919, 7.068582745628732], rtol=1e-10)
    # a residual J_h shifts mode k by ~J_h β_k³/ρ: make it negligible for 8 modes
    p = _bare(hub_inertia=1e-18)
    np.testing.assert_allclose(exact_betas(p, 8) * p.length, pinned_free_roots(8), rtol=1e-12)


def test_clamped_with_tip_mass_characteristic_equation():
    p = TABLE1.replace(hub_inertia=CLAMPED, payload_inertia=0.0)
    mu = p.payload_mass / (p.rho * p.length)
    np.testing.assert_allclose(exact_betas(p, 5) * p.length, clamped_tip_mass_roots(5, mu),
                               rtol=1e-10)
    shapes = ModeShapes(p.length, p.rho, 5, tip_mass=p.payload_mass)
    np.testing.assert_allclose(shapes.betas * p.length, clamped_tip_mass_roots(5, mu), rtol=1e-12)


def test_all_max_modes_roots_found_none_skipped():
    # Large-k asymptotes: clamped-free (k − ½)π + O(e^{−kπ}), pinned-free (k + ¼)π + O(e^{−2kπ}).
    k = np.arange(1, MAX_MODES + 1)
    cf = exact_betas(_bare(hub_inertia=CLAMPED), MAX_MODES) * TABLE1.length
    pf = exact_betas(_bare(hub_inertia=1e-18), MAX_MODES) * TABLE1.length
    np.testing.assert_allclose(cf[9:], (k[9:] - 0.5) * math.pi, rtol=1e-12)
    np.testing.assert_allclose(pf[4:], (k[4:] + 0.25) * math.pi, rtol=1e-12)
    np.testing.assert_allclose(cf[:8], clamped_free_roots(8), rtol=1e-10)
    # Table 1 at MAX_MODES: increasing, spacing → π (no double roots, no gaps) …
    b = exact_betas(TABLE1, MAX_MODES) * TABLE1.length
    gaps = np.diff(b)
    assert np.all(gaps > 1.0) and np.all(np.abs(gaps[2:] - math.pi) < 0.15)
    # … and the first 12 are the first 12 of a fine finite-element model
    fe = fe_frequencies(TABLE1, 12, n_el=200)
    np.testing.assert_allclose(exact_frequencies(TABLE1, 12), fe, rtol=1e-5)


def test_frequencies_scale_with_material():
    # ω ∝ √(EI/ρ) at fixed mass ratios: doubling EI scales every ω by √2.
    f1 = exact_frequencies(TABLE1, 4)
    f2 = exact_frequencies(TABLE1.replace(EI=2 * TABLE1.EI), 4)
    np.testing.assert_allclose(f2 / f1, math.sqrt(2.0), rtol=1e-11)


def test_interlacing_between_clamped_and_pinned():
    # A finite hub lies between the clamped and the (almost) massless hub.
    lo = exact_frequencies(TABLE1.replace(hub_inertia=CLAMPED), 5)
    mid = exact_frequencies(TABLE1, 5)
    hi = exact_frequencies(TABLE1.replace(hub_inertia=1e-9), 5)
    assert np.all(lo < mid) and np.all(mid < hi)


# ------------------------------------------------------------ finite elements
def test_fe_reference_converges():
    """The FE reference itself: h⁴ convergence, and 60 elements good to well below 1e-6.

    Since issue 10 Table 1's mode 3 is at 255.9 rad/s (130.4 with J_p = 0.067), so its
    60-element error is larger: 60 and 100 elements now differ by 1.23e-7 in mode 3
    (the old check "agree to 1e-7" no longer holds for it; modes 1, 2: 8.5e-8, 1.4e-8).
    Measured: halving h (30 → 60 → 120 elements) divides the change of mode 3 by 16.01;
    the Richardson estimate (f₃₀ − f₆₀)/15 of the 60-element error is 9.4e-10, 1.5e-8,
    1.41e-7 (modes 1–3), a seventh of the 1e-6 the comparisons below use.
    """
    a, b, c = (fe_frequencies(TABLE1, 3, n) for n in (30, 60, 120))
    assert (a[2] - b[2]) / (b[2] - c[2]) == pytest.approx(16.0, rel=0.02)
    # consistent-mass Hermite elements converge from above (mode 1: within rounding, ~1e-8)
    assert np.all(a[1:] > b[1:])
    assert np.all(np.abs(a - b) / 15 / b < 2e-7)
    # 60 vs 100 elements: the change of mode 3 is the h⁴ prediction (1 − 0.6⁴) e₆₀
    d = fe_frequencies(TABLE1, 3, 100)
    assert b[2] / d[2] - 1 == pytest.approx((1 - 0.6**4) * (a[2] - b[2]) / 15 / b[2], rel=0.02)


@pytest.mark.parametrize("arm", ARMS)
def test_exact_frequencies_match_finite_elements(arm):
    p = ARMS[arm]
    np.testing.assert_allclose(exact_frequencies(p, 3), fe_frequencies(p, 3, 60), rtol=1e-6)


@pytest.mark.parametrize("arm", ARMS)
def test_clamped_limit_matches_finite_elements(arm):
    p = ARMS[arm].replace(hub_inertia=CLAMPED)
    fe = fe_frequencies(p, 3, 60, clamped=True)
    np.testing.assert_allclose(exact_frequencies(p, 3), fe, rtol=1e-6)
    # …and the clamped-mass shape family has exactly these wavenumbers.
    s = ModeShapes(p.length, p.rho, 3, p.payload_mass, p.payload_inertia)
    np.testing.assert_allclose(s.betas**2 * math.sqrt(p.EI / p.rho), fe, rtol=1e-6)


def test_no_payload_arbitrary_arm_matches_finite_elements():
    p = LinkParams(length=0.7, rho=1.3, EI=40.0, hub_inertia=0.3, payload_mass=0.2,
                   payload_inertia=0.002)
    np.testing.assert_allclose(exact_frequencies(p, 3), fe_frequencies(p, 3, 60), rtol=1e-6)


# ------------------------------------------------------------ shape functions
def _gauss(L, m=200):
    x, w = np.polynomial.legendre.leggauss(m)
    return 0.5 * L * (x + 1.0), 0.5 * L * w


def textbook_clamped_free(x, bl, L):
    b = bl / L
    sigma = (math.cosh(bl) + math.cos(bl)) / (math.sinh(bl) + math.sin(bl))
    return (np.cosh(b * x) - np.cos(b * x) - sigma * (np.sinh(b * x) - np.sin(b * x)))


def test_clamped_free_shapes_are_the_textbook_ones():
    L = TABLE1.length
    s = ModeShapes(L, TABLE1.rho, 4)
    x = np.linspace(0.0, L, 41)
    xg, wg = _gauss(L)
    for i, bl in enumerate(clamped_free_roots(4)):
        norm = math.sqrt(np.sum(wg * textbook_clamped_free(xg, bl, L) ** 2))
        ref = textbook_clamped_free(x, bl, L) / norm
        ref *= np.sign(ref[-1])
        np.testing.assert_allclose(s(x)[i], ref, atol=1e-9)
    # textbook tip value of the normalized clamped-free shape: |φ_i(L)| = 2/√L
    np.testing.assert_allclose(s(L)[:, 0], 2.0 / math.sqrt(L), rtol=1e-9)


SHAPE_CASES = {
    "clamped-free": (0.0, 0.0),
    "tip-mass": (TABLE1.payload_mass, 0.0),  # = Table 1 since issue 10 (its own J_p is 0)
    "centroidal-jp": (TABLE1_CENTROIDAL_JP.payload_mass, TABLE1_CENTROIDAL_JP.payload_inertia),
    "heavy": (0.5, 0.01),
}


@pytest.mark.parametrize("case", SHAPE_CASES)
def test_shapes_solve_the_beam_ode_and_bcs(case):
    m_p, j_p = SHAPE_CASES[case]
    L, rho = TABLE1.length, TABLE1.rho
    n = 6
    s = ModeShapes(L, rho, n, m_p, j_p)
    x = np.linspace(0.0, L, 57)
    b4 = s.betas[:, None] ** 4
    scale = np.abs(s(x, 4)).max(axis=1, keepdims=True)
    np.testing.assert_allclose(s(x, 4) / scale, b4 * s(x, 0) / scale, atol=1e-10)  # φ'''' = β⁴φ
    for k in range(4):
        # derivatives agree with central differences of the next-lower one
        h = 1e-6
        xi = x[1:-1]
        fd = (s(xi + h, k) - s(xi - h, k)) / (2 * h)
        d = s(xi, k + 1)
        np.testing.assert_allclose(fd, d, atol=1e-6 * np.abs(d).max())
    phi0, dphi0 = s(0.0, 0)[:, 0], s(0.0, 1)[:, 0]
    np.testing.assert_allclose(phi0, 0.0, atol=1e-12)
    np.testing.assert_allclose(dphi0 / s.betas, 0.0, atol=1e-12)
    # tip: EI φ''(L) − J_p ω² φ'(L) = 0, EI φ'''(L) + m_p ω² φ(L) = 0, ω² = EIβ⁴/ρ
    phiL, d1, d2, d3 = (s(L, k)[:, 0] for k in range(4))
    beta4 = s.betas**4
    # (each condition scaled by the size of its largest term, φ⁽ᵏ⁾ ~ βᵏ)
    tip_m = 1.0 + m_p * s.betas / rho
    tip_j = 1.0 + j_p * s.betas**3 / rho
    np.testing.assert_allclose((d2 - j_p * beta4 / rho * d1) / (s.betas**2 * tip_j), 0,
                               atol=1e-10)
    np.testing.assert_allclose((d3 + m_p * beta4 / rho * phiL) / (s.betas**3 * tip_m), 0,
                               atol=1e-10)
    if m_p == j_p == 0:
        np.testing.assert_allclose(d2 / s.betas**2, 0, atol=1e-12)
        np.testing.assert_allclose(d3 / s.betas**3, 0, atol=1e-12)
    assert np.all(phiL > 0)  # sign convention


@pytest.mark.parametrize("case", SHAPE_CASES)
def test_shapes_orthonormality(case):
    m_p, j_p = SHAPE_CASES[case]
    L, rho = TABLE1.length, TABLE1.rho
    s = ModeShapes(L, rho, 6, m_p, j_p)
    xg, wg = _gauss(L, 300)
    phi = s(xg)
    np.testing.assert_allclose(phi**2 @ wg, 1.0, rtol=1e-12)  # ∫φ_i² = 1
    phiL, dphiL = s(L, 0)[:, 0], s(L, 1)[:, 0]
    G = rho * (phi * wg) @ phi.T + m_p * np.outer(phiL, phiL) + j_p * np.outer(dphiL, dphiL)
    off = G - np.diag(np.diag(G))
    assert np.abs(off).max() < 1e-11 * np.abs(np.diag(G)).max()
    # stiffness orthogonality with the eigenvalues on the diagonal:
    # ∫φ_i''φ_j'' = β_i⁴ (ρ∫φ_iφ_j + m_p φφ + J_p φ'φ')/ρ
    d2 = s(xg, 2)
    Kn = (d2 * wg) @ d2.T
    np.testing.assert_allclose(Kn, np.diag(s.betas**4) @ G / rho, atol=1e-9 * np.abs(Kn).max())


@pytest.mark.parametrize("p", [TABLE1, TABLE1_CENTROIDAL_JP], ids=["table1", "centroidal-jp"])
def test_max_modes_shapes_stay_orthonormal(p):
    s = ModeShapes(p.length, p.rho, MAX_MODES, p.payload_mass, p.payload_inertia)
    xg, wg = _gauss(p.length, 600)
    phi = s(xg)
    np.testing.assert_allclose(phi**2 @ wg, 1.0, rtol=1e-10)
    phiL, dphiL = s(p.length, 0)[:, 0], s(p.length, 1)[:, 0]
    G = (p.rho * (phi * wg) @ phi.T + p.payload_mass * np.outer(phiL, phiL)
         + p.payload_inertia * np.outer(dphiL, dphiL))
    assert np.abs(G - np.diag(np.diag(G))).max() < 1e-10


# ------------------------------------------------------------ bad input
def test_exact_frequencies_bad_input():
    with pytest.raises(TypeError, match="params must be a LinkParams"):
        exact_frequencies({"length": 1.22}, 3)
    for n in (0, -1, MAX_MODES + 1):
        with pytest.raises(ValueError, match=rf"n must be an integer in \[1, {MAX_MODES}\]"):
            exact_frequencies(TABLE1, n)
    for n in (1.5, 2.0, "3", None):
        with pytest.raises(TypeError, match="n must be an integer"):
            exact_betas(TABLE1, n)


def test_mode_shapes_bad_input():
    with pytest.raises(ValueError, match=r"length must be positive"):
        ModeShapes(-1.0, 0.24, 2)
    with pytest.raises(ValueError, match=r"rho must be finite"):
        ModeShapes(1.0, math.nan, 2)
    with pytest.raises(ValueError, match=r"n_modes must be an integer in \[1, 30\]"):
        ModeShapes(1.0, 0.24, 0)
    with pytest.raises(ValueError, match=r"tip_mass must be non-negative"):
        ModeShapes(1.0, 0.24, 2, tip_mass=-0.1)
    with pytest.raises(ValueError, match=r"tip_inertia must be finite"):
        ModeShapes(1.0, 0.24, 2, tip_inertia=math.inf)
    s = ModeShapes(1.0, 0.24, 2)
    with pytest.raises(ValueError, match=r"x must lie in \[0, 1.0\] m"):
        s([0.5, 1.5])
    with pytest.raises(ValueError, match=r"x must lie in"):
        s(math.nan)
    with pytest.raises(ValueError, match=r"derivative must be an integer in \[0, 4\]"):
        s(0.5, 5)
