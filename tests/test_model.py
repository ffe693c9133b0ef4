"""FlexibleLink: matrices, paper preset, Rayleigh–Ritz convergence, energy, IO systems.

Independent truths used here:

* the paper's printed matrices (section 5) and hand arithmetic for m11;
  since issue 10 the paper payload's J_p is its rigid inertia about the hub,
  m_p L² + payload_inertia (M_θθ = J_h + ρL³/3 + m_p L² + J_p,
  T_p = ½ m_p ẇ_L² + ½ (m_p L² + J_p) θ̇²: a definition change, written here);
* mode shapes built in this file on the cosh/sinh basis (the module uses an
  exponential basis) with scipy ``quad`` integrals, and the textbook
  clamped-free identities K_ii = EI β_i⁴, |φ_i(L)| = 2/√L, |φ_i''(0)| = 2β_i²/√L;
* the exact continuum frequencies (checked against finite elements in
  test_beam) as the Rayleigh–Ritz limit;
* the GUIDE §1 kinetic/potential energy formulas evaluated here as
  discretized integrals of w(x,t) = Σ φ_i δ_i, and Euler–Lagrange equations
  derived from them numerically (complex-step derivatives);
* ``control.linearize`` of the nonlinear system.
"""

import math

import control as ct
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad, solve_ivp
from scipy.optimize import brentq

from flexctl import MAX_MODES, TABLE1, FlexibleLink, exact_frequencies, paper_link
from flexctl.plant.params import TABLE1_CENTROIDAL_JP

PRINTED_M = np.array([[1.5623, 0.1837], [0.1837, 0.3910]])
PRINTED_D = np.array([[0.0, 0.0], [0.0, 0.1]])
PRINTED_K = np.array([[0.0, 0.0], [0.0, 31.6931]])

ARMS = {
    "table1": TABLE1,  # no payload inertia of its own since issue 10
    "heavy-payload": TABLE1.replace(payload_mass=0.5, payload_inertia=0.01),
    "light-hub": TABLE1.replace(hub_inertia=0.02),
    # the old reading of Table 1 (J_p = 0.067 of its own): keeps a large tip inertia tested
    "centroidal-jp": TABLE1_CENTROIDAL_JP,
}
#: Table 1 and the old reading with a large tip inertia (so J_p terms stay exercised).
TIP_CASES = {"table1": TABLE1, "centroidal-jp": TABLE1_CENTROIDAL_JP}


# ------------------------------------------------------------ independent shapes
class RefShapes:
    """Clamped beam shapes with tip mass/inertia on the cos, sin, cosh, sinh basis.

    φ = (cos βx − cosh βx) + c (sin βx − sinh βx) satisfies φ(0) = φ'(0) = 0; β and
    c from EI φ''(L) − J_p ω² φ'(L) = 0, EI φ'''(L) + m_p ω² φ(L) = 0 with
    ω² = EIβ⁴/ρ; normalized ∫φ² = 1 by ``quad``; sign φ(L) > 0.
    """

    def __init__(self, L, rho, n, m_p=0.0, j_p=0.0):
        self.L, self.rho = L, rho

        def tip_rows(bl):
            b = bl / L
            # derivatives k = 0..3 at x = L of u = cos − cosh and v = sin − sinh, scaled by bᵏ
            c, s, ch, sh = math.cos(bl), math.sin(bl), math.cosh(bl), math.sinh(bl)
            u = [c - ch, -s - sh, -c - ch, s - sh]
            v = [s - sh, c - ch, -s - sh, -c - ch]
            a2 = [u[2] - j_p * b**3 / rho * u[1], v[2] - j_p * b**3 / rho * v[1]]
            a3 = [u[3] + m_p * b / rho * u[0], v[3] + m_p * b / rho * v[0]]
            return np.array([a2, a3]) / ch

        roots, a = [], 0.3
        while len(roots) < n:
            if np.linalg.det(tip_rows(a)) * np.linalg.det(tip_rows(a + 0.01)) < 0:
                roots.append(brentq(lambda x: np.linalg.det(tip_rows(x)), a, a + 0.01,
                                    xtol=1e-15))
            a += 0.01
        self.betas = np.array(roots) / L
        self.c, self.scale = [], []
        for bl in roots:
            r = tip_rows(bl)[0]
            self.c.append(-r[0] / r[1])
        self.c = np.array(self.c)
        self.scale = np.ones(n)
        for i in range(n):
            norm = math.sqrt(quad(lambda x, i=i: self.phi(i, x) ** 2, 0, L, epsabs=1e-14)[0])
            self.scale[i] = 1.0 / norm
            if self.phi(i, L) < 0:
                self.scale[i] *= -1.0

    def phi(self, i, x, k=0):
        b = self.betas[i]
        bx = b * x
        cos = [math.cos(bx), -math.sin(bx), -math.cos(bx), math.sin(bx)][k]
        sin = [math.sin(bx), math.cos(bx), -math.sin(bx), -math.cos(bx)][k]
        cosh = [math.cosh(bx), math.sinh(bx)][k % 2]
        sinh = [math.sinh(bx), math.cosh(bx)][k % 2]
        return self.scale[i] * b**k * ((cos - cosh) + self.c[i] * (sin - sinh))

    def integral(self, f):
        return quad(f, 0.0, self.L, epsabs=1e-10, epsrel=1e-12, limit=200)[0]


def ref_matrices(p, n, payload, m_shape, j_shape):
    """M₀, K, G of GUIDE §1 with RefShapes and quad (independent of flexctl)."""
    s = RefShapes(p.length, p.rho, n, m_shape, j_shape)
    L = p.length
    phiL = np.array([s.phi(i, L) for i in range(n)])
    dphiL = np.array([s.phi(i, L, 1) for i in range(n)])
    xphi = np.array([s.integral(lambda x, i=i: x * s.phi(i, x)) for i in range(n)])
    pp = np.array([[s.integral(lambda x, i=i, j=j: s.phi(i, x) * s.phi(j, x)) for j in range(n)]
                   for i in range(n)])
    dd = np.array([[s.integral(lambda x, i=i, j=j: s.phi(i, x, 2) * s.phi(j, x, 2))
                    for j in range(n)] for i in range(n)])
    M = np.zeros((n + 1, n + 1))
    if payload == "consistent":
        M[0, 0] = p.hub_inertia + p.rho * L**3 / 3 + p.payload_mass * L**2 + p.payload_inertia
        M[0, 1:] = p.rho * xphi + p.payload_mass * L * phiL + p.payload_inertia * dphiL
        M[1:, 1:] = (p.rho * pp + p.payload_mass * np.outer(phiL, phiL)
                     + p.payload_inertia * np.outer(dphiL, dphiL))
        G = p.rho * pp + p.payload_mass * np.outer(phiL, phiL)
    else:
        # paper payload (issue 10): J_p of the paper = m_p L² + the payload's own inertia
        M[0, 0] = p.hub_inertia + p.rho * L**3 / 3 + p.payload_mass * L**2 + p.payload_inertia
        M[0, 1:] = p.rho * xphi
        M[1:, 1:] = p.rho * pp + p.payload_mass * np.outer(phiL, phiL)
        G = p.rho * pp
    M[1:, 0] = M[0, 1:]
    K = np.zeros((n + 1, n + 1))
    K[1:, 1:] = p.EI * dd
    return M, K, G, s


# ------------------------------------------------------------ the paper's matrices
def test_paper_payload_reproduces_printed_mass_matrix():
    link = FlexibleLink(TABLE1, 1, "clamped-mass", "paper")
    M = link.mass_matrix()
    # m12, m22 to the printed four decimals
    assert np.all(np.abs(M - PRINTED_M)[[0, 1, 1], [1, 0, 1]] <= 0.5e-4)
    np.testing.assert_array_equal(np.round(M, 4)[[0, 1, 1], [1, 0, 1]], [0.1837, 0.1837, 0.3910])
    # m11 = 1.56224584 rounds to 1.5622, not the printed 1.5623 (measured since issue 10,
    # 5.4e-5 off): the paper added Table 1's m_p L² rounded to 0.067 (0.066978 exactly);
    # with that rounding the printed value comes out.
    assert round(M[0, 0], 4) == 1.5622
    assert round(M[0, 0] - 0.045 * 1.22**2 + 0.067, 4) == PRINTED_M[0, 0]


def test_m11_by_hand():
    # Paper payload since issue 10 (definition change): m11 = J_h + ρL³/3 + m_p L² + J_p
    # = 1.35 + 0.24·1.22³/3 + 0.045·1.22² + 0 = 1.56224584 (was J_h + 0.067 + ρL³/3).
    link = FlexibleLink(TABLE1, 1, "clamped-mass", "paper")
    by_hand = 1.35 + 0.24 * 1.22**3 / 3 + 0.045 * 1.22**2
    assert link.mass_matrix()[0, 0] == pytest.approx(by_hand, rel=1e-14)
    assert link.mass_matrix()[0, 0] == pytest.approx(1.56224584, abs=1e-8)
    # the payload's own inertia adds on top (old reading of Table 1: 1.62924584)
    old = FlexibleLink(TABLE1_CENTROIDAL_JP, 1, "clamped-mass", "paper")
    assert old.mass_matrix()[0, 0] == pytest.approx(by_hand + 0.067, rel=1e-14)


@pytest.mark.parametrize("arm", TIP_CASES)
def test_paper_payload_matrices_match_independent_shapes(arm):
    # clamped-mass shape with the tip mass alone (no J_p), ∫φ² = 1
    p = TIP_CASES[arm]
    M, K, G, s = ref_matrices(p, 1, "paper", p.payload_mass, 0.0)
    link = FlexibleLink(p, 1, "clamped-mass", "paper")
    np.testing.assert_allclose(link.mass_matrix(), M, rtol=1e-11, atol=1e-13)
    np.testing.assert_allclose(link.stiffness_matrix(), K, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(link.centrifugal_matrix(), G, rtol=1e-11)
    assert s.betas[0] * p.length == pytest.approx(1.6615548, abs=1e-7)
    # the tip outputs of the model and of the printed preset use this φ(L), φ''(0)
    for lk in (link, paper_link()):
        assert lk.phi_tip[0] == pytest.approx(s.phi(0, p.length), rel=1e-11)
        assert lk.ddphi_root[0] == pytest.approx(s.phi(0, 0.0, 2), rel=1e-11)
    # m22 = ρ∫φ² + m_p φ_L² = ρ + m_p φ_L²; the paper's 0.3910
    assert M[1, 1] == pytest.approx(p.rho + p.payload_mass * s.phi(0, p.length) ** 2, rel=1e-12)


def test_k22_discrepancy_with_the_printed_value():
    """The printed K22 = 31.6931 is NOT EI∫φ''² of the shape that reproduces M.

    With that shape (clamped-mass, tip mass only, ∫φ² = 1) EI∫φ''² = 66.2542,
    2.0905 times the printed value. By parts, with φ''(L) = 0 and
    φ'''(L) = −(m_p β⁴/ρ) φ(L): ∫φ''² = β⁴ (1 + m_p φ(L)²/ρ) = β⁴ m22/ρ.
    """
    p = TABLE1
    link = FlexibleLink(p, 1, "clamped-mass", "paper")
    k22 = link.stiffness_matrix()[1, 1]
    printed = 31.6931
    assert k22 == pytest.approx(66.2542, abs=1e-4)
    assert k22 / printed == pytest.approx(2.0905, abs=1e-4)
    _, _, _, s = ref_matrices(p, 1, "paper", p.payload_mass, 0.0)
    beta = s.betas[0]
    closed_form = p.EI * beta**4 * (1.0 + p.payload_mass * s.phi(0, p.length) ** 2 / p.rho)
    assert k22 == pytest.approx(closed_form, rel=1e-10)
    assert k22 == pytest.approx(p.EI * beta**4 / p.rho * link.mass_matrix()[1, 1], rel=1e-10)
    # The printed pair gives a 9.26 rad/s mode, the physics 13.39 rad/s (same M).
    assert paper_link().frequencies()[0] == pytest.approx(9.2626, abs=1e-4)
    assert link.frequencies()[0] == pytest.approx(13.3921, abs=1e-4)


def test_paper_link_is_exactly_the_printed_model():
    link = paper_link()
    np.testing.assert_array_equal(link.mass_matrix(), PRINTED_M)
    np.testing.assert_array_equal(link.damping_matrix(), PRINTED_D)
    np.testing.assert_array_equal(link.stiffness_matrix(), PRINTED_K)
    assert link.n_modes == 1
    sys = link.linear()
    Minv = np.linalg.inv(PRINTED_M)
    np.testing.assert_allclose(sys.A[2:, :2], -Minv @ PRINTED_K, rtol=1e-13)
    np.testing.assert_allclose(sys.A[2:, 2:], -Minv @ PRINTED_D, rtol=1e-13)
    np.testing.assert_allclose(sys.B[2:, 0], Minv[:, 0], rtol=1e-13)
    # the nonlinear system of the preset ignores link_* params (printed numbers are fixed)
    nl = link.nonlinear()
    x = np.array([0.1, 0.01, 0.3, -0.2])
    np.testing.assert_allclose(nl.dynamics(0, x, [0.5], {"link_EI": 1.0}),
                               nl.dynamics(0, x, [0.5]), rtol=0)


# ------------------------------------------------------------ consistent matrices
@pytest.mark.parametrize("arm", TIP_CASES)
@pytest.mark.parametrize("shapes", ["clamped-free", "clamped-mass"])
def test_consistent_matrices_match_independent_shapes(shapes, arm):
    p = TIP_CASES[arm]
    n = 3
    m_s, j_s = (0.0, 0.0) if shapes == "clamped-free" else (p.payload_mass, p.payload_inertia)
    M, K, G, _ = ref_matrices(p, n, "consistent", m_s, j_s)
    link = FlexibleLink(p, n, shapes, "consistent")
    np.testing.assert_allclose(link.mass_matrix(), M, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(link.stiffness_matrix(), K, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(link.centrifugal_matrix(), G, rtol=1e-10, atol=1e-12)
    np.testing.assert_array_equal(link.damping_matrix(), np.diag([0.0, 0.1, 0.1, 0.1]))


def test_clamped_free_textbook_identities():
    p = TABLE1
    link = FlexibleLink(p, 4, "clamped-free")
    bl = np.array([1.875104068711961, 4.694091132974175, 7.854757438237613, 10.99554073487547])
    beta = bl / p.length
    K = link.stiffness_matrix()[1:, 1:]
    np.testing.assert_allclose(np.diag(K), p.EI * beta**4, rtol=1e-10)
    assert np.abs(K - np.diag(np.diag(K))).max() < 1e-9 * K.max()
    np.testing.assert_allclose(link.phi_tip, 2.0 / math.sqrt(p.length), rtol=1e-10)
    sign = (-1.0) ** np.arange(4)  # φ(L) > 0 flips every other textbook shape
    np.testing.assert_allclose(link.ddphi_root, sign * 2.0 * beta**2 / math.sqrt(p.length),
                               rtol=1e-10)
    # rigid row: J_h + ρL³/3 + m_p L² + J_p
    assert link.mass_matrix()[0, 0] == pytest.approx(TABLE1.rigid_inertia, rel=1e-14)


def test_mass_matrix_with_deflection():
    link = FlexibleLink(TABLE1, 2)
    d = np.array([0.03, -0.01])
    G = link.centrifugal_matrix()
    M = link.mass_matrix(d)
    expected = link.mass_matrix().copy()
    expected[0, 0] += d @ G @ d
    np.testing.assert_allclose(M, expected, rtol=1e-15)
    assert link.rigid_inertia(d) == pytest.approx(expected[0, 0], rel=1e-15)
    assert np.all(np.linalg.eigvalsh(link.mass_matrix()) > 0)


# ------------------------------------------------------------ Rayleigh–Ritz
@pytest.mark.parametrize("arm", ARMS)
@pytest.mark.parametrize("shapes", ["clamped-free", "clamped-mass"])
def test_assumed_modes_are_upper_bounds_and_decrease(arm, shapes):
    p = ARMS[arm]
    exact = exact_frequencies(p, 6)
    prev = None
    for n in range(1, 7):
        f = FlexibleLink(p, n, shapes).frequencies()
        assert f.shape == (n,)
        assert np.all(f >= exact[:n] * (1 - 1e-10)), (n, f, exact[:n])
        if prev is not None:
            assert np.all(f[:-1] <= prev * (1 + 1e-10)), (n, f, prev)
        prev = f


@pytest.mark.parametrize("arm", ["table1", "heavy-payload", "centroidal-jp"])
def test_clamped_mass_converges_by_four_modes(arm):
    p = ARMS[arm]
    exact = exact_frequencies(p, 3)
    f = FlexibleLink(p, 4, "clamped-mass").frequencies()[:3]
    assert np.all(np.abs(f / exact - 1) < 1e-5)


def test_clamped_mass_light_hub_needs_five_modes():
    """J_h = 0.02 with the large tip inertia J_p = 0.067 (the old Table 1 reading):
    the clamped shapes fit a nearly pinned root poorly.

    Measured relative errors of modes 1–3: n = 4: 4.1e-7, 1.40e-5, 1.92e-5
    (modes 2, 3 miss 1e-5); n = 5: 6.5e-8, 2.2e-6, 3.0e-6.
    """
    p = TABLE1_CENTROIDAL_JP.replace(hub_inertia=0.02)
    exact = exact_frequencies(p, 3)
    err4 = FlexibleLink(p, 4, "clamped-mass").frequencies()[:3] / exact - 1
    err5 = FlexibleLink(p, 5, "clamped-mass").frequencies()[:3] / exact - 1
    np.testing.assert_allclose(err4, [4.054e-7, 1.398e-5, 1.923e-5], rtol=2e-3)
    assert np.all(err5 < 1e-5)


def test_clamped_mass_light_hub_needs_four_modes_on_table1():
    """J_h = 0.02 on Table 1 (no payload inertia of its own since issue 10).

    The conclusion changed with issue 10: four modes now suffice (five were needed
    with J_p = 0.067, test above). Measured relative errors of modes 1–3: n = 3:
    1.48e-5, 3.85e-5, 4.25e-5 (all miss 1e-5); n = 4: 2.03e-6, 5.16e-6, 4.83e-6. The
    light hub still costs modes: Table 1's own hub meets 1e-5 from n = 1 (6.1e-6).
    """
    p = ARMS["light-hub"]
    exact = exact_frequencies(p, 3)
    err3 = FlexibleLink(p, 3, "clamped-mass").frequencies() / exact - 1
    err4 = FlexibleLink(p, 4, "clamped-mass").frequencies()[:3] / exact - 1
    np.testing.assert_allclose(err3, [1.4832e-5, 3.8527e-5, 4.2504e-5], rtol=2e-3)
    np.testing.assert_allclose(err4, [2.0275e-6, 5.1632e-6, 4.8292e-6], rtol=2e-3)
    assert np.all(err3 > 1e-5) and np.all(err4 < 1e-5)
    assert FlexibleLink(TABLE1, 1).frequencies()[0] / exact_frequencies(TABLE1, 1)[0] - 1 < 1e-5


def test_clamped_free_converges_slowly_on_table1():
    """Relative error of modes 1–3, measured (README / closing note table).

    Since issue 10 Table 1 has no payload inertia of its own and the clamped-free
    shapes (which lack only the 45 g tip mass) do far better than before (mode 1 at
    n = 1: 2.4e-3, was 8.2e-2 with J_p = 0.067; test below). They still converge
    slowly, algebraically, against the clamped-mass shapes: at n = 5 their errors are
    ≥ 1e5 times larger (1.7e-10, 1.9e-10, 1.9e-10 for clamped-mass).
    """
    exact = exact_frequencies(TABLE1, 3)
    expected = {1: [2.4491e-3], 3: [1.1253e-4, 2.3214e-3, 1.2279e-2],
                5: [2.4981e-5, 5.1477e-4, 2.5184e-3]}
    for n, err in expected.items():
        f = FlexibleLink(TABLE1, n, "clamped-free").frequencies()[:3]
        np.testing.assert_allclose(f / exact[:len(f)] - 1, err, rtol=2e-3)
    err_cm = FlexibleLink(TABLE1, 5, "clamped-mass").frequencies()[:3] / exact - 1
    assert np.all(np.asarray(expected[5]) > 1e5 * err_cm)


def test_clamped_free_converges_slowly_with_centroidal_jp():
    # The old Table 1 reading: the clamped-free shapes miss the 0.067 kg·m² tip inertia
    # (J_p ≈ 0.15 ρL³) in their boundary conditions: mode 1 still 1.5 % high at n = 5.
    p = TABLE1_CENTROIDAL_JP
    exact = exact_frequencies(p, 3)
    expected = {1: [8.199e-2], 3: [2.563e-2, 1.981e-1, 3.253e-1], 5: [1.517e-2, 1.076e-1, 1.567e-1]}
    for n, err in expected.items():
        f = FlexibleLink(p, n, "clamped-free").frequencies()[:3]
        np.testing.assert_allclose(f / exact[:len(f)] - 1, err, rtol=2e-3)


# ------------------------------------------------------------ energy (GUIDE §1)
class Energy:
    """T and V of GUIDE §1 (or the paper's payload) as discretized integrals over x."""

    def __init__(self, link, n_gauss=80):
        self.link, p = link, link.params
        self.p = p
        xg, wg = np.polynomial.legendre.leggauss(n_gauss)
        self.x = 0.5 * p.length * (xg + 1)
        self.w = 0.5 * p.length * wg
        self.phi = link.shape(self.x)
        self.ddphi = link.shape(self.x, 2)
        self.phiL = link.shape(p.length)[:, 0]
        self.dphiL = link.shape(p.length, 1)[:, 0]

    def kinetic(self, q, qd):
        p, x = self.p, self.x
        th_d = qd[..., 0:1]
        w = q[..., 1:] @ self.phi
        w_d = qd[..., 1:] @ self.phi
        beam = 0.5 * p.rho * (((x * th_d + w_d) ** 2 + w**2 * th_d**2) @ self.w)
        th_d = qd[..., 0]
        wL, wL_d = q[..., 1:] @ self.phiL, qd[..., 1:] @ self.phiL
        dwL_d = qd[..., 1:] @ self.dphiL
        if self.link.payload == "consistent":
            tip = (0.5 * p.payload_mass * ((p.length * th_d + wL_d) ** 2 + wL**2 * th_d**2)
                   + 0.5 * p.payload_inertia * (th_d + dwL_d) ** 2)
        else:
            # T_p = ½ m_p ẇ_L² + ½ J_p θ̇² with the paper's J_p the payload's rigid inertia
            # about the hub, m_p L² + its own inertia (issue 10: a definition change)
            j_paper = p.payload_mass * p.length**2 + p.payload_inertia
            tip = 0.5 * p.payload_mass * wL_d**2 + 0.5 * j_paper * th_d**2
        return 0.5 * p.hub_inertia * th_d**2 + beam + tip

    def potential(self, q):
        w2 = q[..., 1:] @ self.ddphi
        return 0.5 * self.p.EI * (w2**2 @ self.w)

    def total(self, x):
        nq = self.link.n_modes + 1
        return self.kinetic(x[..., :nq], x[..., nq:]) + self.potential(x[..., :nq])


@pytest.mark.parametrize("arm", TIP_CASES)
@pytest.mark.parametrize("payload", ["consistent", "paper"])
def test_energy_method_matches_integral(payload, arm):
    link = FlexibleLink(TIP_CASES[arm], 3, payload=payload)
    rng = np.random.default_rng(1)
    x = rng.normal(size=(20, 8)) * np.array([1, 0.05, 0.01, 0.002, 2, 0.5, 0.5, 0.5])
    np.testing.assert_allclose(link.energy(x), Energy(link).total(x), rtol=1e-12)


# The paper payload's 2-mode model has an 88.9 rad/s second mode; since issue 10 the
# consistent one has 88.1 rad/s too (28.9 before), so both 2-mode runs take ~0.7 s:
# the consistent one runs by default, the paper's stays in the slow set (its 1-mode
# run is fast).
ENERGY_CASES = [("consistent", 2), ("paper", 1),
                pytest.param("paper", 2, marks=pytest.mark.slow)]


@pytest.mark.parametrize("payload, n", ENERGY_CASES)
def test_energy_conserved_without_damping_and_torque(payload, n):
    p = TABLE1.replace(damping=0.0)
    link = FlexibleLink(p, n, payload=payload)
    E = Energy(link)
    # deflected and spinning at 2 rad/s
    x0 = np.r_[0.0, [0.02, -0.003][:n], 2.0, [0.5, -0.2][:n]]
    T = np.linspace(0.0, 5.0, 251)
    r = ct.input_output_response(link.nonlinear(), T, 0.0, x0, solve_ivp_method="DOP853",
                                 solve_ivp_kwargs=dict(rtol=1e-10, atol=1e-12))
    assert r.success
    e = E.total(r.states.T)
    assert np.abs(e / e[0] - 1).max() < 1e-6
    # the trajectory is not trivial: the arm turned and the modes exchanged energy
    assert r.states[0, -1] > 8.0
    assert np.ptp(E.potential(r.states[:n + 1].T)) > 1e-3 * e[0]


@pytest.mark.parametrize("payload, n", ENERGY_CASES)
def test_power_balance_along_forced_damped_trajectory(payload, n):
    # dE/dt = τ θ̇ − q̇ᵀDq̇ with D = diag(0, d, …, d): integrate the power beside the state.
    p = TABLE1.replace(damping=0.3)
    link = FlexibleLink(p, n, payload=payload)
    E = Energy(link)
    sys = link.nonlinear()
    nq = n + 1

    def tau(t):
        return 0.2 + 0.3 * math.sin(7.0 * t)

    def rhs(t, y):
        x = y[:-1]
        power = tau(t) * x[nq] - p.damping * np.sum(x[nq + 1:] ** 2)
        return np.append(sys.dynamics(t, x, [tau(t)]), power)

    y0 = np.r_[0.0, [0.01, 0.0][:n], 0.5, [0.0, 0.1][:n], 0.0]
    sol = solve_ivp(rhs, (0, 3.0), y0, method="DOP853", rtol=1e-11, atol=1e-12,
                    t_eval=np.linspace(0, 3.0, 61))
    assert sol.success
    e = E.total(sol.y[:-1].T)
    work = sol.y[-1]
    scale = np.abs(e).max()
    assert np.abs(e - e[0] - work).max() < 1e-8 * scale
    # both the torque and the damper did noticeable work
    assert abs(work[-1]) > 1e-2 * scale


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-1, 1), min_size=8, max_size=8),
       st.floats(-5, 5), st.sampled_from(["consistent", "paper"]),
       st.sampled_from(["clamped-mass", "clamped-free"]), st.sampled_from(list(TIP_CASES)))
def test_power_balance_pointwise(v, tau, payload, shapes, arm):
    # Directional derivative of the independent energy along ẋ (complex step, exact).
    link = _LINKS[(arm, payload, shapes)]
    x = np.array(v) * np.array([3, 0.05, 0.01, 0.002, 4, 1.0, 1.0, 1.0])
    xdot = link.state_derivative(x, tau)
    h = 1e-30
    E = _ENERGY[(arm, payload, shapes)]
    dEdt = E.total(x + 1j * h * xdot).imag / h
    dVdt = E.potential(x[:4] + 1j * h * xdot[:4]).imag / h  # for the rounding scale
    qd = x[4:]
    expected = tau * qd[0] - link.params.damping * np.sum(qd[1:] ** 2)
    # rounding scale: the power terms, dV/dt and the size of dT/dt's parts (M q̇)·q̈
    scale = (abs(tau * qd[0]) + link.params.damping * np.sum(qd[1:] ** 2) + abs(dVdt)
             + 2.0 * np.abs(qd).max() * np.abs(xdot[4:]).max())
    assert abs(dEdt - expected) <= 1e-10 * scale + 1e-14


_LINKS = {(arm, pl, sh): FlexibleLink(p, 3, sh, pl) for arm, p in TIP_CASES.items()
          for pl in ("consistent", "paper") for sh in ("clamped-mass", "clamped-free")}
_ENERGY = {k: Energy(v) for k, v in _LINKS.items()}


def _lagrange_accelerations(E, q, qd, tau, d):
    """q̈ from Euler–Lagrange on the independent T, V (complex-step derivatives)."""
    nq = q.size
    eye = np.eye(nq)
    h = 1e-30

    def mass(qq):
        t0 = [E.kinetic(qq, eye[i]) for i in range(nq)]
        return np.array([[E.kinetic(qq, eye[i] + eye[j]) - t0[i] - t0[j] for j in range(nq)]
                         for i in range(nq)])

    M = mass(q.astype(complex)).real
    # (∂²T/∂q̇∂q) q̇ = d/dε [M(q + εq̇) q̇]
    gyro = (mass(q + 1j * h * qd) @ qd).imag / h
    dTdq = np.array([E.kinetic(q + 1j * h * eye[k], qd).imag / h for k in range(nq)])
    dVdq = np.array([E.potential(q + 1j * h * eye[k]).imag / h for k in range(nq)])
    force = -gyro + dTdq - dVdq - d * np.r_[0.0, qd[1:]]
    force[0] += tau
    return np.linalg.solve(M, force)


@pytest.mark.parametrize("arm", TIP_CASES)
@pytest.mark.parametrize("payload", ["consistent", "paper"])
def test_accelerations_are_euler_lagrange(payload, arm):
    link = _LINKS[(arm, payload, "clamped-mass")]
    E = _ENERGY[(arm, payload, "clamped-mass")]
    rng = np.random.default_rng(7)
    for _ in range(5):
        q = rng.normal(size=4) * [1.0, 0.05, 0.01, 0.002]
        qd = rng.normal(size=4) * [3.0, 1.0, 1.0, 1.0]
        tau = rng.normal()
        ref = _lagrange_accelerations(E, q, qd, tau, link.params.damping)
        got = link.accelerations(q, qd, tau)
        np.testing.assert_allclose(got, ref, rtol=1e-8, atol=1e-9 * np.abs(ref).max())
    # batched evaluation equals the loop
    Q = rng.normal(size=(3, 4)) * 0.01
    QD = rng.normal(size=(3, 4))
    T = rng.normal(size=3)
    batch = link.accelerations(Q, QD, T)
    for k in range(3):
        np.testing.assert_allclose(batch[k], link.accelerations(Q[k], QD[k], T[k]), rtol=1e-13)


# ------------------------------------------------------------ IO systems
@pytest.mark.parametrize("payload", ["consistent", "paper"])
@pytest.mark.parametrize("n", [1, 3])
def test_linear_is_linearized_nonlinear(payload, n):
    link = FlexibleLink(TABLE1, n, payload=payload)
    lin = link.linear()
    num = ct.linearize(link.nonlinear(), np.zeros(2 * (n + 1)), 0.0)
    for a, b in ((lin.A, num.A), (lin.B, num.B), (lin.C, num.C), (lin.D, num.D)):
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-5 * max(1.0, np.abs(a).max()))
    assert lin.input_labels == ["tau"]
    assert lin.output_labels == link.output_labels
    assert lin.state_labels == link.state_labels


def test_linear_poles_rigid_and_flexible():
    p = TABLE1.replace(damping=0.0)
    n = 4
    link = FlexibleLink(p, n)
    poles = link.linear().poles()
    small = np.abs(poles) < 1e-6
    assert small.sum() == 2  # the rigid-body double pole at 0
    flex = poles[~small]
    np.testing.assert_allclose(flex.real, 0.0, atol=1e-9 * np.abs(flex).max())
    w = np.sort(flex.imag[flex.imag > 0])
    np.testing.assert_allclose(w, link.frequencies(), rtol=1e-10)
    np.testing.assert_allclose(w[:3], exact_frequencies(p, 3), rtol=1e-5)


def test_linear_poles_damped():
    link = FlexibleLink(TABLE1, 3)
    poles = link.linear().poles()
    small = np.abs(poles) < 1e-6
    assert small.sum() == 2
    flex = poles[~small]
    assert np.all(flex.real < 0)
    w = np.sort(flex.imag[flex.imag > 0])
    np.testing.assert_allclose(w, link.frequencies(), rtol=2e-3)


def test_outputs_by_hand():
    p = TABLE1
    link = FlexibleLink(p, 2, "clamped-free")
    beta = np.array([1.875104068711961, 4.694091132974175]) / p.length
    phiL = np.full(2, 2.0 / math.sqrt(p.length))
    ddphi0 = np.array([1.0, -1.0]) * 2.0 * beta**2 / math.sqrt(p.length)
    x = np.array([0.3, 0.02, -0.004, 1.5, 0.2, -0.1])
    expected = np.r_[x[0], x[3], phiL @ x[1:3], phiL @ x[4:6],
                     p.length * x[0] + phiL @ x[1:3], p.length * x[3] + phiL @ x[4:6],
                     ddphi0 @ x[1:3], x[1:3], x[4:6]]
    np.testing.assert_allclose(link.output(x), expected, rtol=1e-10)
    np.testing.assert_allclose(link.linear().C @ x, expected, rtol=1e-10)
    np.testing.assert_allclose(link.nonlinear().output(0, x, [0.0]), expected, rtol=1e-10)
    assert link.output_labels == ["theta", "theta_dot", "w_tip", "w_tip_dot", "y_tip",
                                  "y_tip_dot", "root_curvature", "delta_1", "delta_2",
                                  "delta_1_dot", "delta_2_dot"]


def test_nonlinear_params_rebuild_dynamics_and_outputs():
    # link_* params passed to python-control rebuild the model: the dynamics AND the
    # output map (φ(L) of the clamped-mass shapes depends on the payload).
    link = FlexibleLink(TABLE1, 2)
    sys = link.nonlinear()
    assert sys.params["link_EI"] == TABLE1.EI
    heavy = FlexibleLink(TABLE1.replace(payload_mass=0.5, length=1.0), 2)
    prm = {"link_payload_mass": 0.5, "link_length": 1.0}
    x = np.array([0.1, 0.01, 0.002, 0.3, 0.1, 0.05])
    np.testing.assert_allclose(sys.dynamics(0, x, [0.2], prm), heavy.state_derivative(x, 0.2),
                               rtol=1e-13)
    np.testing.assert_allclose(sys.output(0, x, [0.2], prm), heavy.output(x), rtol=1e-13)
    np.testing.assert_allclose(sys.output(0, x, [0.2]), link.output(x), rtol=1e-13)
    T = np.linspace(0, 0.2, 11)
    r = ct.input_output_response(sys, T, 0.1, params=prm)
    np.testing.assert_allclose(r.outputs, heavy.output(r.states.T).T, rtol=1e-12, atol=1e-15)


def test_nonlinear_rejects_unknown_params_naming_the_accepted_keys():
    """Issue 21, point 4: params={"EI": 20} no longer runs the nominal link in silence."""
    link = FlexibleLink(TABLE1, 1)
    with pytest.raises(ValueError, match=r"unknown key 'EI' .*accepted keys are link_length, link_rho, "
                                         r"link_EI, .*link_damping\. Did you mean 'link_EI'\?"):
        link.nonlinear(params={"EI": 20})
    with pytest.raises(ValueError, match=r"'link_ei'.*Did you mean 'link_EI'"):
        link.nonlinear(params={"link_ei": 20})
    with pytest.raises(ValueError, match="EI"):                   # a value LinkParams rejects
        link.nonlinear(params={"link_EI": -1.0})
    with pytest.raises(TypeError, match="params must be a dict"):
        link.nonlinear(params=[("link_EI", 20)])
    with pytest.raises(ValueError, match=r"paper_link\(\).*no parameters.*printed matrices"):
        paper_link().nonlinear(params={"link_EI": 20})
    # at simulation time (python-control merges params into the callbacks' dict): the link's
    # field names without the prefix, and unknown link_* keys, raise the same error ...
    T = np.linspace(0, 0.1, 6)
    for bad in ({"EI": 20}, {"link_mass": 1.0}):
        with pytest.raises(ValueError, match=r"accepted keys are link_length"):
            ct.input_output_response(link.nonlinear(), T, 0.1, params=bad)
    # ... while a key of another block of an interconnection passes
    r = ct.input_output_response(link.nonlinear(), T, 0.1, params={"gain": 2.0})
    assert np.all(np.isfinite(r.outputs))


def test_nonlinear_params_reach_the_plant():
    """link_EI scales K alone (the shapes do not depend on EI): 4 EI doubles the frequencies."""
    link = FlexibleLink(TABLE1.replace(damping=0.0), 2)
    sys = link.nonlinear(params={"link_EI": 4 * TABLE1.EI})
    assert sys.params["link_EI"] == 4 * TABLE1.EI and sys.params["link_rho"] == TABLE1.rho
    lin = ct.linearize(sys, np.zeros(sys.nstates), [0.0])
    w = np.sort(np.abs(np.linalg.eigvals(lin.A).imag))[::2][1:]      # conjugate pairs, rigid pair 0
    np.testing.assert_allclose(w, 2.0 * link.frequencies(), rtol=1e-6)
    stiff = FlexibleLink(TABLE1.replace(damping=0.0, EI=4 * TABLE1.EI), 2)
    ev, ev_stiff = np.linalg.eigvals(lin.A), np.linalg.eigvals(stiff.linear().A)
    np.testing.assert_allclose(np.sort(ev.imag), np.sort(ev_stiff.imag), rtol=1e-6, atol=1e-6)
    assert np.abs(ev.real).max() < 1e-6                               # undamped
    # the nominal system is unchanged
    assert link.nonlinear().params["link_EI"] == TABLE1.EI


# ------------------------------------------------------------ bad input
@pytest.mark.parametrize("n", [0, -1, MAX_MODES + 1])
def test_bad_n_modes_value(n):
    with pytest.raises(ValueError, match=rf"n_modes must be an integer in \[1, {MAX_MODES}\]"):
        FlexibleLink(TABLE1, n)


@pytest.mark.parametrize("n", [1.0, 2.5, "2", None, True])
def test_bad_n_modes_type(n):
    with pytest.raises(TypeError, match=r"n_modes must be an integer"):
        FlexibleLink(TABLE1, n)


def test_bad_shapes_and_payload():
    with pytest.raises(ValueError, match=r"shapes must be one of 'clamped-free', 'clamped-mass'"):
        FlexibleLink(TABLE1, 1, "pinned-free")
    with pytest.raises(ValueError, match=r"payload must be one of 'consistent', 'paper'"):
        FlexibleLink(TABLE1, 1, payload="exact")
    with pytest.raises(TypeError, match=r"params must be a LinkParams"):
        FlexibleLink(TABLE1.as_dict(), 1)
    with pytest.raises(TypeError, match=r"name must be a non-empty string"):
        FlexibleLink(TABLE1, 1, name="")


def test_bad_delta():
    link = FlexibleLink(TABLE1, 2)
    with pytest.raises(ValueError, match=r"delta must have 2 entries"):
        link.mass_matrix([0.1])
    with pytest.raises(ValueError, match=r"delta must contain only finite values"):
        link.mass_matrix([0.1, math.nan])


@pytest.mark.parametrize("nonlinear", [True, False])
@pytest.mark.parametrize("stacked", [False, True])
def test_link_state_derivative_into_out_equals_the_allocating_call(nonlinear, stacked):
    """``out=`` (the batch engines' path): the same operations in the same order, the same bits."""
    from flexctl.plant.model import link_state_derivative, stack_link_arrays

    links = [FlexibleLink(TABLE1, 2), FlexibleLink(TABLE1.replace(payload_mass=0.3), 2)]
    m = (stack_link_arrays([a.arrays for a in links], [0, 1, 1, 0, 1]) if stacked
         else stack_link_arrays([links[0].arrays]))
    rng = np.random.default_rng(1)
    x = rng.normal(size=(6, 5))
    tau = rng.normal(size=5)
    force = rng.normal(size=(2, 5))
    for f in (None, force):
        want = link_state_derivative(x, tau, m, nonlinear, force=f)
        out = np.full_like(x, np.nan)
        got = link_state_derivative(x, tau, m, nonlinear, force=f, out=out)
        assert got is out
        np.testing.assert_array_equal(got, want)
    one = links[0].arrays                    # one run: no batch axis
    out = np.empty(6)
    np.testing.assert_array_equal(link_state_derivative(x[:, 0], 0.7, one, nonlinear, out=out),
                                  link_state_derivative(x[:, 0], 0.7, one, nonlinear))
