"""Zeros of the link's channels: tip non-minimum phase, hub minimum phase.

Independent truths used here:

* toy systems with zeros known by construction;
* python-control's ``zeros`` and the numerator of ``ss2tf`` (small n);
* singularity of the second-order Rosenbrock matrix [[M s² + D s + K, e₁], [c, 0]];
* closed forms for one mode: the numerator of τ → y_tip is
  (L m22 − φ_L m12) s² + L d s + L k, of τ → θ it is m22 s² + d s + k;
* the continuum: an undamped zero s of τ → y_tip is a value where the beam
  ρ s² v + EI v'''' = 0 admits v ≠ 0 with the output v(L) = 0 and the torque
  left free: v(0) = 0, v(L) = 0, EI v''(L) + J_p s² v'(L) = 0, v'''(L) = 0
  (m_p and J_h drop out). The zeros of τ → θ are, likewise, the frequencies of
  the beam clamped at the hub, i.e. exact_frequencies with J_h → ∞.

Since issue 10 Table 1 has no payload inertia of its own (the printed 0.067 kg·m²
is m_p L²): its tip zeros are the no-tip-inertia ones (a real RHP zero from n = 1).
The tip-inertia physics is kept on the old reading, TABLE1_CENTROIDAL_JP (J_p =
0.067 of its own: a near-axis pair, and a real RHP zero only from n = 2).
"""

import functools
import math

import control as ct
import numpy as np
import pytest
from scipy.optimize import brentq

from flexctl import (
    TABLE1,
    FlexibleLink,
    exact_frequencies,
    is_minimum_phase,
    paper_link,
    siso,
    transmission_zeros,
)
from flexctl.plant.params import TABLE1_CENTROIDAL_JP

NO_TIP_INERTIA = TABLE1.replace(payload_inertia=0.0)  # == TABLE1 since issue 10
TIP_INERTIA = TABLE1_CENTROIDAL_JP  # Table 1 with J_p = 0.067 of its own (the old reading)


# ------------------------------------------------------------ continuum tip zeros
def _tip_zero_det(lam, p):
    """Determinant of the y_tip = 0 boundary-value problem at s² = lam (sign-stable)."""
    L, EI, rho, Jp = p.length, p.EI, p.rho, p.payload_inertia
    if lam > 0:  # real zeros ±√lam: v'''' = −4κ⁴ v
        kap = (rho * lam / (4 * EI)) ** 0.25
        mus = [kap * (1 + 1j), kap * (-1 + 1j)]
        shifts = [L, 0.0]  # e^{κ(x−L)}… and e^{−κx}… stay bounded on [0, L]

        def der(x, k):
            out = []
            for mu, x0 in zip(mus, shifts, strict=True):
                val = mu**k * np.exp(mu * x - mu.real * x0)
                out += [val.real, val.imag]
            return np.array(out)
    else:  # imaginary zeros ±j√(−lam): v'''' = β⁴ v
        b = (rho * -lam / EI) ** 0.25

        def der(x, k):
            e = (1j * b) ** k * np.exp(1j * b * x)
            return np.array([e.real, e.imag, b**k * np.exp(b * (x - L)),
                             (-b) ** k * np.exp(-b * x)])
    B = np.array([der(0, 0), der(L, 0), EI * der(L, 2) + Jp * lam * der(L, 1), der(L, 3)])
    return np.linalg.det(B / np.abs(B).max(axis=1, keepdims=True))


@functools.lru_cache
def continuum_tip_zeros(p, kind, upto):
    """Real (kind='real', returns a > 0) or imaginary (returns ω > 0) undamped tip zeros."""
    sign = 1.0 if kind == "real" else -1.0
    grid = np.arange(0.5, upto, 0.5)
    f = [_tip_zero_det(sign * g * g, p) for g in grid]
    return np.array([brentq(lambda g: _tip_zero_det(sign * g * g, p), grid[i], grid[i + 1],
                            xtol=1e-12)
                     for i in range(len(grid) - 1) if f[i] * f[i + 1] < 0])


def test_continuum_reference_values():
    # Guard the reference: with J_p = 0.067 there is one imaginary pair below 1000 rad/s
    # and real pairs at 90.0, 371.5, …; without tip inertia (Table 1 since issue 10)
    # there is no imaginary pair and the real pairs are at 52.7, 285.0, ….
    assert NO_TIP_INERTIA == TABLE1
    np.testing.assert_allclose(continuum_tip_zeros(TIP_INERTIA, "imag", 1000), [17.634087],
                               rtol=1e-6)
    np.testing.assert_allclose(continuum_tip_zeros(TIP_INERTIA, "real", 1000),
                               [90.00309, 371.50921, 837.29194], rtol=1e-6)
    assert continuum_tip_zeros(NO_TIP_INERTIA, "imag", 1000).size == 0
    np.testing.assert_allclose(continuum_tip_zeros(NO_TIP_INERTIA, "real", 300),
                               [52.745234, 285.030900], rtol=1e-6)


def assert_same_roots(actual, desired, rtol, atol=0.0):
    """Equal as multisets: match each root to the nearest unused one (order-free)."""
    actual, desired = np.asarray(actual, complex), list(np.asarray(desired, complex))
    assert actual.size == len(desired), (actual, desired)
    for a in actual:
        k = int(np.argmin([abs(a - d) for d in desired]))
        assert abs(a - desired[k]) <= atol + rtol * abs(desired[k]), (a, desired[k])
        desired.pop(k)


def _first_rhp_real(z):
    r = z[(np.abs(z.imag) < 1e-9 * np.abs(z)) & (z.real > 0)].real
    return r.min() if r.size else np.nan


# ------------------------------------------------------------ tip: non-minimum phase
def test_no_tip_inertia_real_rhp_zero_from_one_mode():
    # Table 1 itself since issue 10 (with J_p = 0.067: from n = 2 only, test below).
    measured = {1: 44.4427, 2: 57.4285, 3: 56.1380, 4: 56.2584, 5: 56.2371}  # damping 0.1
    for n, value in measured.items():
        link = FlexibleLink(NO_TIP_INERTIA, n)
        z = transmission_zeros(link)
        assert not is_minimum_phase(link)
        assert _first_rhp_real(z) == pytest.approx(value, abs=1e-4)


def test_no_tip_inertia_one_mode_closed_form():
    link = FlexibleLink(NO_TIP_INERTIA, 1)
    M, D, K = link.mass_matrix(), link.damping_matrix(), link.stiffness_matrix()
    L, phiL = NO_TIP_INERTIA.length, link.phi_tip[0]
    num = [L * M[1, 1] - phiL * M[0, 1], L * D[1, 1], L * K[1, 1]]
    assert num[0] < 0  # m_p L φ_L in m12 makes the s² coefficient negative: a real ± pair
    assert_same_roots(transmission_zeros(link), np.roots(num), rtol=1e-10)


def test_no_tip_inertia_undamped_converges_to_continuum():
    ref = continuum_tip_zeros(NO_TIP_INERTIA, "real", 100)[0]  # 52.745234
    p = NO_TIP_INERTIA.replace(damping=0.0)
    err = [abs(_first_rhp_real(transmission_zeros(FlexibleLink(p, n))) / ref - 1)
           for n in range(1, 7)]
    # measured: 1.8e-1, 1.5e-2, 1.4e-3, 2.3e-4, 5.6e-5, 1.4e-5
    assert err[0] > 0.1
    assert all(b < a for a, b in zip(err[1:], err[2:], strict=False))
    assert err[5] < 5e-5


def test_tip_inertia_tip_zeros():
    # (Was test_table1_tip_zeros: Table 1 had this J_p = 0.067 before issue 10.)
    # n = 1: the heavy tip inertia keeps the s² coefficient positive: a lightly
    # damped pair near the axis, no RHP zero.
    link1 = FlexibleLink(TIP_INERTIA, 1)
    z1 = transmission_zeros(link1)
    assert_same_roots(z1, [-0.31463884 - 22.05296612j, -0.31463884 + 22.05296612j], rtol=1e-8)
    assert is_minimum_phase(link1)
    M, D, K = link1.mass_matrix(), link1.damping_matrix(), link1.stiffness_matrix()
    L, phiL = TIP_INERTIA.length, link1.phi_tip[0]
    assert_same_roots(z1, np.roots([L * M[1, 1] - phiL * M[0, 1], L * D[1, 1], L * K[1, 1]]),
                      rtol=1e-10)
    # n ≥ 2: a real RHP zero appears (damping 0.1, measured)
    measured = {2: 69.512742, 3: 103.726949, 4: 93.855544, 5: 94.768058, 6: 94.5712}
    for n, value in measured.items():
        link = FlexibleLink(TIP_INERTIA, n)
        z = transmission_zeros(link)
        assert not is_minimum_phase(link)
        assert _first_rhp_real(z) == pytest.approx(value, rel=1e-6)
        # the lightly damped pair near ±17.63j stays in the left half-plane
        near = z[np.abs(np.abs(z) - 17.63) < 0.1]
        assert near.size == 2 and np.all(near.real < 0) and np.all(near.real > -0.2)


def test_tip_inertia_undamped_tip_zeros_converge_to_continuum():
    # (Was test_table1_undamped_tip_zeros_converge_to_continuum, J_p = 0.067.)
    real_ref = continuum_tip_zeros(TIP_INERTIA, "real", 200)[0]  # 90.00309
    imag_ref = continuum_tip_zeros(TIP_INERTIA, "imag", 200)[0]  # 17.634087
    p = TIP_INERTIA.replace(damping=0.0)
    # measured first real zero: 68.11, 95.95, 89.44, 90.12, 89.97 (n = 2..6)
    err_r, err_i = [], []
    for n in range(2, 7):
        z = transmission_zeros(FlexibleLink(p, n))
        # undamped: zeros in ± pairs (polynomial in s²); the near-axis pair exactly on it
        np.testing.assert_allclose(np.sort(z.real[np.abs(z.imag) < 1e-9]),
                                   -np.sort(z.real[np.abs(z.imag) < 1e-9])[::-1],
                                   rtol=1e-8)
        near = z[np.abs(np.abs(z) - imag_ref) < 1.0]
        assert near.size == 2
        assert np.all(np.abs(near.real) < 1e-9 * imag_ref)
        err_i.append(abs(np.abs(near.imag).mean() / imag_ref - 1))
        err_r.append(abs(_first_rhp_real(z) / real_ref - 1))
    # measured relative errors: 2.4e-1, 6.6e-2, 6.3e-3, 1.3e-3, 3.4e-4
    assert err_r[0] > 0.2 and err_r[-1] < 5e-4
    assert all(b < a for a, b in zip(err_r, err_r[1:], strict=False))
    assert err_i[-1] < 1e-6 and all(b < a for a, b in zip(err_i, err_i[1:], strict=False))


# ------------------------------------------------------------ hub angle: minimum phase
@pytest.mark.parametrize("payload", ["consistent", "paper"])
@pytest.mark.parametrize("shapes", ["clamped-mass", "clamped-free"])
def test_theta_minimum_phase_for_every_n(payload, shapes):
    for n in range(1, 7):
        link = FlexibleLink(TABLE1, n, shapes, payload)
        z = transmission_zeros(link, "theta")
        assert z.size == 2 * n
        assert np.all(z.real < 0)
        assert is_minimum_phase(link, "theta")


@pytest.mark.parametrize("arm", [TABLE1, TIP_INERTIA], ids=["table1", "tip-inertia"])
@pytest.mark.parametrize("payload", ["consistent", "paper"])
def test_undamped_theta_zeros_are_clamped_frequencies(payload, arm):
    # Constraining θ = 0 clamps the beam at the hub; with clamped-mass shapes of the
    # same tip (J_p included only for the consistent payload) they are exact.
    p = arm.replace(damping=0.0)
    clamped = arm.replace(hub_inertia=1e12)
    if payload == "paper":
        clamped = clamped.replace(payload_inertia=0.0)
    for n in (1, 3, 5):
        z = transmission_zeros(FlexibleLink(p, n, "clamped-mass", payload), "theta")
        np.testing.assert_allclose(z.real, 0.0, atol=1e-9 * np.abs(z).max())
        w = np.sort(z.imag[z.imag > 0])
        np.testing.assert_allclose(w, exact_frequencies(clamped, n), rtol=1e-9)


def test_theta_zeros_clamped_free_shapes_are_upper_bounds():
    p = TABLE1.replace(damping=0.0)
    exact = exact_frequencies(TABLE1.replace(hub_inertia=1e12), 3)
    for n in (3, 4, 5):
        z = transmission_zeros(FlexibleLink(p, n, "clamped-free"), "theta")
        w = np.sort(z.imag[z.imag > 0])[:3]
        assert np.all(w >= exact * (1 - 1e-10))


# ------------------------------------------------------------ the paper's payload
def test_paper_link_tip_is_minimum_phase():
    link = paper_link()
    z = transmission_zeros(link)
    assert_same_roots(z, [-0.43415089 - 16.58322244j, -0.43415089 + 16.58322244j], rtol=1e-8)
    assert is_minimum_phase(link) and is_minimum_phase(link, "theta")
    # closed forms on the printed numbers
    m11, m12, m22, d, k = 1.5623, 0.1837, 0.3910, 0.1, 31.6931
    L, phiL = TABLE1.length, link.phi_tip[0]
    assert_same_roots(z, np.roots([L * m22 - phiL * m12, L * d, L * k]), rtol=1e-10)
    assert_same_roots(transmission_zeros(link, "theta"), np.roots([m22, d, k]), rtol=1e-10)
    assert m11 > 0  # (m11 does not enter either numerator)


def test_paper_payload_tip_zeros():
    """The paper's payload model: no real RHP zero, but for n ≥ 2 a lightly damped
    pair near ±60j lies just right of the axis (damping 0.1) — exactly on it when
    damping = 0. is_minimum_phase therefore says False for n ≥ 2."""
    link = FlexibleLink(TABLE1, 1, payload="paper")
    assert_same_roots(transmission_zeros(link),
                      [-0.4339676 - 23.97613433j, -0.4339676 + 23.97613433j], rtol=1e-8)
    assert is_minimum_phase(link)
    measured = {2: 0.130998 + 60.308932j, 3: 0.136721 + 60.023590j,
                4: 0.138179 + 59.952712j, 5: 0.138436 + 59.940292j}
    for n, value in measured.items():
        link = FlexibleLink(TABLE1, n, payload="paper")
        z = transmission_zeros(link)
        assert np.all(np.abs(z.imag) > 1.0)  # no real zero at all
        rhp = z[z.real > 0]
        np.testing.assert_allclose(rhp[rhp.imag > 0], [value], atol=2e-6)
        assert not is_minimum_phase(link)
        # undamped: every zero on the imaginary axis
        z0 = transmission_zeros(FlexibleLink(TABLE1.replace(damping=0.0), n, payload="paper"))
        assert np.all(np.abs(z0.real) < 1e-9 * np.abs(z0))
        assert np.abs(z0).min() > 20.0


# ------------------------------------------------------------ cross-checks
def _pencil_singularity(link, z, output="y_tip"):
    """Relative smallest singular value of [[M z² + D z + K, e₁], [c, 0]]."""
    M, D, K = link.mass_matrix(), link.damping_matrix(), link.stiffness_matrix()
    nq = link.n_modes + 1
    c = link.linear().C[link.output_labels.index(output), :nq]
    P = np.zeros((nq + 1, nq + 1), dtype=complex)
    P[:nq, :nq] = M * z**2 + D * z + K
    P[0, nq] = 1.0
    P[nq, :nq] = c
    s = np.linalg.svd(P, compute_uv=False)
    return s[-1] / s[0]


@pytest.mark.parametrize("payload", ["consistent", "paper"])
@pytest.mark.parametrize("n", [1, 2, 3])
@pytest.mark.parametrize("output", ["y_tip", "theta", "w_tip"])
def test_zeros_agree_with_python_control(payload, n, output):
    link = FlexibleLink(TABLE1, n, payload=payload)
    z = transmission_zeros(link, output)
    g = siso(link, output)
    assert_same_roots(z, ct.zeros(g), rtol=1e-8)
    # ss2tf numerator (leading coefficients ~1e-17 give spurious roots ≳ 1e12: drop them)
    zt = ct.ss2tf(g).zeros()
    assert_same_roots(z, zt[np.abs(zt) < 1e9], rtol=1e-6)
    for zi in z:
        assert _pencil_singularity(link, zi, output) < 1e-10


def test_siso_channel():
    link = FlexibleLink(TABLE1, 2)
    g = siso(link, "theta")
    assert g.ninputs == g.noutputs == 1 and g.nstates == 6
    s = 3.0j
    full = link.linear()
    np.testing.assert_allclose(g(s), full(s)[0, 0], rtol=1e-12)
    assert siso(full, "y_tip").output_labels == ["y_tip"]


def test_known_zeros_on_toy_systems():
    # (s − 2)(s + 3) / ((s + 1)(s + 4)(s + 5)): zeros 2 and −3 by construction
    sys = ct.tf2ss(ct.tf(np.polymul([1, -2], [1, 3]), np.polymul([1, 1], np.polymul([1, 4],
                                                                                     [1, 5]))))
    sys = ct.ss(sys.A, sys.B, sys.C, sys.D, inputs=["u"], outputs=["y"])
    np.testing.assert_allclose(transmission_zeros(sys, "y", "u"), [-3.0, 2.0], rtol=1e-10)
    assert not is_minimum_phase(sys, "y", "u")
    # undamped antiresonance s² + 4 on the axis: minimum phase by the documented rule
    sys2 = ct.tf2ss(ct.tf([1, 0, 4], [1, 2, 3, 1]))
    sys2 = ct.ss(sys2.A, sys2.B, sys2.C, sys2.D, inputs=["u"], outputs=["y"])
    assert_same_roots(transmission_zeros(sys2, "y", "u"), [-2j, 2j], rtol=0, atol=1e-10)
    assert is_minimum_phase(sys2, "y", "u")
    # D ≠ 0 (biproper): (s + 7)/(s + 1) → zero −7
    sys3 = ct.tf2ss(ct.tf([1, 7], [1, 1]))
    sys3 = ct.ss(sys3.A, sys3.B, sys3.C, sys3.D, inputs=["u"], outputs=["y"])
    np.testing.assert_allclose(transmission_zeros(sys3, "y", "u"), [-7.0], rtol=1e-12)
    # no finite zeros: 1/(s + 1)²
    sys4 = ct.tf2ss(ct.tf([1], [1, 2, 1]))
    sys4 = ct.ss(sys4.A, sys4.B, sys4.C, sys4.D, inputs=["u"], outputs=["y"])
    assert transmission_zeros(sys4, "y", "u").size == 0


def test_zeros_bad_input():
    link = FlexibleLink(TABLE1, 1)
    with pytest.raises(ValueError, match=r"output must be one of \['theta'"):
        transmission_zeros(link, "tip")
    with pytest.raises(ValueError, match=r"input must be one of \['tau'\]"):
        transmission_zeros(link, "y_tip", "force")
    with pytest.raises(TypeError, match=r"system must be a FlexibleLink or a control.StateSpace"):
        transmission_zeros(ct.tf([1], [1, 1]))
    with pytest.raises(TypeError, match=r"system must be a FlexibleLink"):
        siso("link")
    with pytest.raises(ValueError, match=r"rtol must be positive"):
        is_minimum_phase(link, rtol=0.0)
    with pytest.raises(ValueError, match=r"rtol must be finite"):
        is_minimum_phase(link, rtol=math.nan)
