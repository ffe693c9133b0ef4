"""Hybrid controller: augmented PD (eq. 22-23), PI sliding mode (eq. 25-32), closed loop.

Independent truths used here:

* eq. 22-23 and 25-30 worked by hand in this file (Table 1 arithmetic for
  M_θθ(0), the 2x2 inverse for the coupling, explicit σ, ρ, u_f values,
  the boundary-layer edges |σ| = 1 and the integral reset);
* the rigid second-order loop of eq. 20: poles at the roots of
  s² + K_D s + K_P and its analytic step response, on a link made rigid
  (EI = 1e9);
* measured closed-loop behaviour (residual vibration vs PD alone, final
  hub errors) asserted as the values found, on Table 1 and paper_link().
"""

import math
import time
import warnings

import control as ct
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flexctl.controllers.hybrid import (
    DEFAULT_RESET_TIME,
    DEFAULT_WASHOUT,
    augmented_pd,
    coupling_signs,
    pi_smc,
)
from flexctl.loops import hybrid_loop
from flexctl.plant.model import FlexibleLink, paper_link
from flexctl.plant.params import TABLE1
from flexctl.sim.simulation import simulate
from flexctl.vocabulary import SMC_LAWS

LINKS = {"table1": lambda: FlexibleLink(TABLE1, 1), "paper": paper_link}

# Table 1 by hand: J_h + ρL³/3 + m_p L² (+ J_p = 0: the printed 0.067 is m_p L² itself).
M_TT_TABLE1 = 1.35 + 0.24 * 1.22**3 / 3 + 0.045 * 1.22**2


def _linearized(loop):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return ct.linearize(loop, np.zeros(loop.nstates), np.zeros(loop.ninputs))


# ======================================================== augmented PD by hand
class TestAugmentedPD:
    def test_linear_law_by_hand(self):
        link = FlexibleLink(TABLE1, 1)
        pd = augmented_pd(link, nonlinear=False)
        assert pd.input_labels == ["theta_ref", "theta", "theta_dot"]
        assert pd.output_labels == ["u_r"] and pd.nstates == 0
        # θ_d = 1, θ = 0.2, θ̇ = 0.3: ü_r = 5(1 − 0.2) + 5(0 − 0.3) = 2.5.
        y = pd.output(0.0, [], [1.0, 0.2, 0.3])
        assert y[0] == pytest.approx(M_TT_TABLE1 * 2.5, rel=1e-9)

    def test_nonlinear_law_by_hand(self):
        link = FlexibleLink(TABLE1, 1)
        pd = augmented_pd(link)
        assert pd.input_labels == ["theta_ref", "theta", "theta_dot", "delta_1", "delta_1_dot"]
        phi_L = float(link.phi_tip[0])
        G = 0.24 * 1.0 + 0.045 * phi_L**2  # ρ∫φ² (= ρ, shapes normalized) + m_p φ_L²
        d, dd, thd = 0.01, -0.05, 0.3
        m_r = M_TT_TABLE1 + G * d * d
        coriolis = 2.0 * thd * G * d * dd
        y = pd.output(0.0, [], [1.0, 0.2, thd, d, dd])
        assert y[0] == pytest.approx(m_r * 2.5 + coriolis, rel=1e-9)

    def test_reference_derivatives_by_hand(self):
        link = paper_link()
        pd = augmented_pd(link, reference_derivatives=True)
        assert pd.input_labels[:3] == ["theta_ref", "theta_ref_dot", "theta_ref_ddot"]
        # ü_r = 0.7 + 5(0.4 − 0.3) + 5(1 − 0.2) = 5.2; paper: M_r = 1.5623 + ρδ² (G = ρ).
        d, dd = 0.02, 0.1
        y = pd.output(0.0, [], [1.0, 0.4, 0.7, 0.2, 0.3, d, dd])
        assert y[0] == pytest.approx((1.5623 + 0.24 * d * d) * 5.2 + 2 * 0.3 * 0.24 * d * dd,
                                     rel=1e-9)

    def test_omega_zeta_gains(self):
        # eq. 21: ω = 2, ζ = 0.7 → K_P = 4, K_D = 2.8; ü_r = 4·0.8 − 2.8·0.3 = 2.36.
        pd = augmented_pd(FlexibleLink(TABLE1, 1), omega=2.0, zeta=0.7, nonlinear=False)
        assert (pd.spec.kp, pd.spec.kd) == pytest.approx((4.0, 2.8))
        assert pd.output(0.0, [], [1.0, 0.2, 0.3])[0] == pytest.approx(M_TT_TABLE1 * 2.36)

    @pytest.mark.parametrize("kw, name", [
        ({"kp": 0.0}, "kp"), ({"kp": -1.0}, "kp"), ({"kd": 0.0}, "kd"),
        ({"kd": float("nan")}, "kd"), ({"omega": 2.0}, "zeta"),
        ({"omega": -2.0, "zeta": 1.0}, "omega"), ({"omega": 2.0, "zeta": 0.0}, "zeta"),
        ({"kp": 3.0, "omega": 2.0, "zeta": 1.0}, "kp"),
    ])
    def test_bad_gains(self, kw, name):
        with pytest.raises(ValueError, match=name):
            augmented_pd(FlexibleLink(TABLE1, 1), **kw)


# ============================================================ rigid loop (eq. 20)
class TestRigidLoop:
    """A link with EI = 1e9 is rigid for the PD: e'' + K_D e' + K_P e = 0."""

    rigid = FlexibleLink(TABLE1.replace(EI=1e9), 1)

    @staticmethod
    def _slow_poles(poles, k=2):
        return np.sort_complex(sorted(poles, key=abs)[:k])

    def test_poles_of_linearized_nonlinear_loop(self):
        lin = _linearized(hybrid_loop(self.rigid, smc=None))
        # roots of s² + 5s + 5: (−5 ± √5)/2
        expected = np.array([(-5 - math.sqrt(5)) / 2, (-5 + math.sqrt(5)) / 2])
        np.testing.assert_allclose(self._slow_poles(lin.poles()).real, expected, rtol=1e-5)
        assert expected == pytest.approx([-3.618, -1.382], abs=1e-3)

    def test_omega_zeta_poles(self):
        pd = augmented_pd(self.rigid, omega=2.0, zeta=0.8)
        lin = _linearized(hybrid_loop(self.rigid, pd=pd, smc=None))
        # s² + 3.2 s + 4: −1.6 ± 1.2j
        np.testing.assert_allclose(self._slow_poles(lin.poles()), [-1.6 - 1.2j, -1.6 + 1.2j],
                                   rtol=1e-5)

    def test_all_linear_loop_is_statespace_with_analytic_step(self):
        # issue 21: the default PD of the linear plant is a StateSpace gain, so the PD-only
        # linear loop is a StateSpace without linearizing anything by hand
        loop = hybrid_loop(self.rigid, smc=None, plant="linear")
        assert isinstance(loop, ct.StateSpace)
        np.testing.assert_allclose(self._slow_poles(loop.poles()).real,
                                   [(-5 - math.sqrt(5)) / 2, (-5 + math.sqrt(5)) / 2], rtol=1e-6)
        resp = simulate(loop, tf=8.0)
        assert resp.solver["solver"] == "lti-exact"
        t = resp.time
        s1, s2 = (-5 + math.sqrt(5)) / 2, (-5 - math.sqrt(5)) / 2
        analytic = 1 - (s2 * np.exp(s1 * t) - s1 * np.exp(s2 * t)) / (s2 - s1)
        np.testing.assert_allclose(resp.outputs["theta"], analytic, atol=1e-6)

    def test_linear_pd_on_rigid_hub_gives_analytic_step(self):
        # The augmented PD (a StateSpace gain for nonlinear=False) on a rigid hub θ̈ = τ/M_θθ,
        # wired by hand: python-control keeps the interconnect a StateSpace (exact step).
        # (A stiff flexible link cannot be integrated explicitly at reasonable cost:
        # EI = 1e9 puts its mode at 9e4 rad/s.)
        m = float(self.rigid.rigid_inertia())
        hub = ct.ss([[0, 1], [0, 0]], [[0], [1 / m]], np.eye(2), np.zeros((2, 1)),
                    inputs=["tau"], outputs=["theta", "theta_dot"], name="hub")
        pd = augmented_pd(self.rigid, nonlinear=False)
        loop = ct.interconnect([hub, pd], connections=[["hub.tau", "pd.u_r"],
                                                       ["pd.theta", "hub.theta"],
                                                       ["pd.theta_dot", "hub.theta_dot"]],
                               inplist=["pd.theta_ref"], inputs=["theta_ref"],
                               outlist=["hub.theta"], outputs=["theta"])
        assert isinstance(loop, ct.StateSpace)
        resp = simulate(loop, tf=8.0)
        assert resp.solver["solver"] == "lti-exact"
        t = resp.time
        s1, s2 = (-5 + math.sqrt(5)) / 2, (-5 - math.sqrt(5)) / 2
        analytic = 1 - (s2 * np.exp(s1 * t) - s1 * np.exp(s2 * t)) / (s2 - s1)
        np.testing.assert_allclose(resp.outputs["theta"], analytic, atol=1e-6)


# ======================================================== PI sliding mode by hand
class TestCouplingSign:
    def test_paper_link_coupling_by_hand(self):
        # 2x2 inverse of the printed M: (M⁻¹)_21 = −m12 / (m11 m22 − m12²)
        b = -0.1837 / (1.5623 * 0.3910 - 0.1837**2)
        assert b == pytest.approx(-0.318308, rel=1e-5)
        assert np.linalg.inv(paper_link().mass_matrix())[1, 0] == pytest.approx(b, rel=1e-9)
        assert coupling_signs(paper_link()).tolist() == [-1]

    def test_table1_coupling_by_hand(self):
        M = FlexibleLink(TABLE1, 1).mass_matrix()
        b = -M[0, 1] / (M[0, 0] * M[1, 1] - M[0, 1] ** 2)
        assert b == pytest.approx(-0.53625, rel=1e-4)
        assert coupling_signs(FlexibleLink(TABLE1, 1)).tolist() == [-1]

    def test_three_modes_have_their_own_signs(self):
        # Table 1, 3 modes: (M⁻¹)[1:, 0] = (−0.538, +0.095, −0.034): modes 2 and 3 differ.
        link = FlexibleLink(TABLE1, 3)
        b = np.linalg.solve(link.mass_matrix(), [1.0, 0.0, 0.0, 0.0])[1:]
        assert b == pytest.approx([-0.5384, 0.0948, -0.0344], abs=5e-4)
        assert coupling_signs(link).tolist() == [-1, 1, -1]


class TestPISMCByHand:
    """λ = 10, Φ = 0.1, K_I = 10, K_s = 4, s = sgn(M⁻¹)_21 = −1: u_f = −K_s s ρ = 4ρ."""

    link = FlexibleLink(TABLE1, 1)

    @pytest.mark.parametrize("law", ["paper", "zero-offset"])
    def test_inside_layer(self, law):
        smc = pi_smc(self.link, law=law)
        # δ = 0.001, δ̇ = 0.002: S = 0.012, σ = 0.12; I = 0.05: ρ = 0.12 + 0.5 = 0.62.
        y = smc.output(0.0, [0.05], [0.001, 0.002])
        assert y[0] == pytest.approx(2.48, rel=1e-12)
        assert y[1] == pytest.approx(0.12, rel=1e-12)
        di = smc.dynamics(0.0, [0.05], [0.001, 0.002])[0]
        # paper: İ = σ; zero-offset: İ = σ − I/T_w = 0.12 − 0.05/0.02
        expected = 0.12 if law == "paper" else 0.12 - 0.05 / 0.02
        assert di == pytest.approx(expected, rel=1e-12)

    @pytest.mark.parametrize("law", ["paper", "zero-offset"])
    def test_layer_edges_and_reset(self, law):
        smc = pi_smc(self.link, law=law)
        i0 = 0.05
        reset = -i0 / DEFAULT_RESET_TIME  # −50 /s
        # σ = +1 exactly (δ = 0, δ̇ = 0.1): PI branch ρ = 1 + 0.5; integral resets.
        assert smc.output(0.0, [i0], [0.0, 0.1])[0] == pytest.approx(6.0)
        assert smc.dynamics(0.0, [i0], [0.0, 0.1])[0] == pytest.approx(reset)
        # σ = −1 exactly: ρ = −1 + 0.5 = −0.5.
        assert smc.output(0.0, [i0], [0.0, -0.1])[0] == pytest.approx(-2.0)
        assert smc.dynamics(0.0, [i0], [0.0, -0.1])[0] == pytest.approx(reset)
        # just outside: saturated, ρ = ±1, whatever the integral holds.
        assert smc.output(0.0, [i0], [0.0, 0.1 + 1e-9])[0] == pytest.approx(4.0)
        assert smc.output(0.0, [i0], [-0.02, -0.1])[0] == pytest.approx(-4.0)  # σ = −3
        assert smc.dynamics(0.0, [i0], [-0.02, -0.1])[0] == pytest.approx(reset)
        # just inside: the integral integrates again (σ ≈ 1).
        leak = 0.0 if law == "paper" else i0 / DEFAULT_WASHOUT
        assert smc.dynamics(0.0, [i0], [0.0, 0.1 - 1e-9])[0] == pytest.approx(1.0 - leak)

    def test_sign_law_by_hand(self):
        smc = pi_smc(self.link, law="sign")
        assert smc.nstates == 0
        assert smc.output(0.0, [], [0.001, 0.002])[0] == 4.0  # S > 0
        assert smc.output(0.0, [], [-0.02, -0.1])[0] == -4.0  # S < 0
        assert smc.output(0.0, [], [0.01, -0.1])[0] == 0.0  # S = 0: sgn(0) = 0 (eq. 29)

    def test_three_modes_summed_with_own_signs(self):
        smc = pi_smc(FlexibleLink(TABLE1, 3), law="paper")
        # σ = (0.1, 0, 0.2), I = 0, s = (−1, +1, −1):
        # u_f = −4 [(−1)(0.1) + (+1)(0) + (−1)(0.2)] = +1.2
        assert coupling_signs(FlexibleLink(TABLE1, 3)).tolist() == [-1, 1, -1]
        y = smc.output(0.0, [0.0, 0.0, 0.0], [0.001, 0.0, 0.002, 0.0, 0.0, 0.0])
        assert y[0] == pytest.approx(1.2)
        np.testing.assert_allclose(y[1:], [0.1, 0.0, 0.2])

    def test_integral_resets_to_zero_outside_layer(self):
        """σ = 0.5 for 0.1 s, σ = 2 for 0.1 s, σ = 0.5 again: I = 0.05, ≈0, 0.05."""
        smc = pi_smc(self.link, law="paper")

        def sig(t):
            return 2.0 if 0.1 <= t < 0.2 else 0.5

        def rhs(t, x):
            return smc.dynamics(t, x, [0.0, sig(t) * 0.1])  # δ̇ = Φσ

        sol = solve_ivp(rhs, (0.0, 0.3), [0.0], t_eval=[0.1, 0.2, 0.3], max_step=1e-3,
                        rtol=1e-10, atol=1e-12)
        i1, i2, i3 = sol.y[0]
        assert i1 == pytest.approx(0.05, rel=1e-6)
        assert abs(i2) < 1e-9  # reset: 0.05 e^{-0.1/ε} ≈ 0, up to solver noise
        assert i3 == pytest.approx(0.05, rel=1e-4)

    @pytest.mark.parametrize("kw, name", [
        ({"lam": 0.0}, "lam"), ({"phi": 0.0}, "phi"), ({"phi": -0.1}, "phi"),
        ({"ki": 0.0}, "ki"), ({"ks": -4.0}, "ks"), ({"ks": float("inf")}, "ks"),
        ({"law": "bang-bang"}, "law"), ({"washout": 0.0}, "washout"),
        ({"reset_time": 0.0}, "reset_time"), ({"coupling_sign": 0.5}, "coupling_sign"),
        ({"coupling_sign": [1, 1]}, "coupling_sign"),
    ])
    def test_bad_input(self, kw, name):
        with pytest.raises(ValueError, match=name):
            pi_smc(self.link, **kw)


# ============================================================== the loop itself
class TestLoopWiring:
    def test_signals(self):
        loop = hybrid_loop(FlexibleLink(TABLE1, 1))
        assert loop.input_labels == ["theta_ref"]
        for s in ("theta", "theta_dot", "w_tip", "y_tip", "tau", "u_r", "u_f", "delta_1",
                  "delta_1_dot", "theta_error", "sigma_1"):
            assert s in loop.output_labels
        assert loop.spec.solver == "adaptive" and loop.law == "zero-offset"
        assert hybrid_loop(FlexibleLink(TABLE1, 1), smc=pi_smc(FlexibleLink(TABLE1, 1),
                           law="sign")).spec.solver == "fixed-step"

    def test_static_outputs_sum_torques(self):
        link = FlexibleLink(TABLE1, 2)
        loop = hybrid_loop(link, smc=pi_smc(link, law="paper"))
        x = np.array([0.2, 0.001, -0.0005, 0.3, 0.002, 0.001, 0.01, 0.0])
        y = dict(zip(loop.output_labels, loop.output(0.0, x, [1.0]), strict=True))
        assert y["tau"] == pytest.approx(y["u_r"] + y["u_f"])
        assert y["theta_error"] == pytest.approx(0.8)
        pd_alone = augmented_pd(link).output(0.0, [], [1.0, 0.2, 0.3, 0.001, -0.0005, 0.002,
                                                     0.001])
        assert y["u_r"] == pytest.approx(pd_alone[0])

    def test_pd_only_has_zero_uf(self):
        loop = hybrid_loop(paper_link(), smc=None)
        assert loop.law is None
        y = dict(zip(loop.output_labels, loop.output(0.0, [0.1, 0.01, 0.2, 0.05], [1.0]),
                     strict=True))
        assert y["u_f"] == 0.0 and y["tau"] == y["u_r"]

    def test_reference_derivative_inputs(self):
        link = FlexibleLink(TABLE1, 1)
        loop = hybrid_loop(link, pd=augmented_pd(link, reference_derivatives=True), smc=None)
        assert loop.input_labels == ["theta_ref", "theta_ref_dot", "theta_ref_ddot"]

    @pytest.mark.parametrize("n", [2, 3])
    def test_any_number_of_modes(self, n):
        link = FlexibleLink(TABLE1, n)
        resp = simulate(hybrid_loop(link), tf=1.0)
        y = resp.outputs
        assert f"delta_{n}" in resp.output_labels
        np.testing.assert_allclose(y["tau"], y["u_r"] + y["u_f"], atol=1e-12)
        np.testing.assert_allclose(y["theta_error"], 1.0 - y["theta"], atol=1e-12)

    def test_bad_plant_and_blocks(self):
        link = FlexibleLink(TABLE1, 1)
        with pytest.raises(ValueError, match="plant"):
            hybrid_loop(link, plant="rigid")
        with pytest.raises(ValueError, match="u_r"):
            hybrid_loop(link, pd=pi_smc(link))
        with pytest.raises(ValueError, match="u_f"):
            hybrid_loop(link, smc=augmented_pd(link))
        with pytest.raises(TypeError, match="pd"):
            hybrid_loop(link, pd="pd")
        bad = ct.nlsys(None, lambda t, x, u, p: [0.0], inputs=["gamma"], outputs=["u_f"],
                       name="bad")
        with pytest.raises(ValueError, match="gamma"):
            hybrid_loop(link, smc=bad)


# ============================================ damping: derived sign vs flipped sign
def _damps(loop, baseline):
    """The damping test: linearized at rest, the loop is asymptotically stable and its
    least-damped oscillatory pole (|Im| > 5 rad/s, the flexible mode) is better damped
    than with PD alone."""
    p = _linearized(loop).poles()
    if p.real.max() >= 0.0:
        return False

    def zeta(poles):
        osc = poles[np.abs(poles.imag) > 5.0]
        return np.min(-osc.real / np.abs(osc)) if osc.size else 1.0

    return zeta(p) > zeta(_linearized(baseline).poles())


@pytest.mark.parametrize("name", list(LINKS))
def test_derived_sign_damps_the_mode(name):
    link = LINKS[name]()
    assert _damps(hybrid_loop(link), hybrid_loop(link, smc=None))


@pytest.mark.parametrize("name", list(LINKS))
def test_flipped_sign_fails_the_damping_test(name):
    link = LINKS[name]()
    flipped = -coupling_signs(link)
    assert not _damps(hybrid_loop(link, smc=pi_smc(link, coupling_sign=flipped)),
                      hybrid_loop(link, smc=None))


def test_derived_sign_damps_three_modes_and_flipping_any_fails():
    link = FlexibleLink(TABLE1, 3)
    base = hybrid_loop(link, smc=None)
    assert _damps(hybrid_loop(link), base)
    # all taken as the mode-1 sign (−1): mode 3 (coupling +0.065) is then pumped.
    assert not _damps(hybrid_loop(link, smc=pi_smc(link, coupling_sign=[1, 1, 1])), base)


# ================================================ closed-loop step responses
_CACHE = {}


def _sim(name, law):
    """10 s, 1 rad step (shared across tests: ~1 s each, the sign law ~3 s)."""
    key = (name, law)
    if key not in _CACHE:
        link = LINKS[name]()
        smc = None if law == "pd" else pi_smc(link, law=law)
        t0 = time.perf_counter()
        resp = simulate(hybrid_loop(link, smc=smc), tf=10.0, reference=1.0)
        _CACHE[key] = (resp, time.perf_counter() - t0)
    return _CACHE[key][0]


def _residual(resp, after=3.0):
    t, w = resp.time, resp.outputs["w_tip"]
    return float(np.sqrt(np.mean(w[t >= after] ** 2)))


@pytest.mark.parametrize("name", list(LINKS))
def test_hybrid_cuts_residual_vibration_tenfold(name):
    pd_only, hybrid = _residual(_sim(name, "pd")), _residual(_sim(name, "zero-offset"))
    assert hybrid * 10.0 <= pd_only, (name, hybrid, pd_only)


# Measured ratio PD-only / literal law of the residual RMS after 3 s. The literal
# law's residual is mostly quasi-static bending: its hub is still decelerating
# (creeping towards the offset), not ringing.
PAPER_LAW_RESIDUAL_RATIO = {"table1": 6.03, "paper": 15.47}


@pytest.mark.parametrize("name, expected", list(PAPER_LAW_RESIDUAL_RATIO.items()),
                         ids=["table1_6.0x", "paper_link_15.5x"])
def test_paper_law_residual_vibration_ratio(name, expected):
    ratio = _residual(_sim(name, "pd")) / _residual(_sim(name, "paper"))
    assert ratio == pytest.approx(expected, rel=0.02), ratio


@pytest.mark.parametrize("name", list(LINKS))
def test_zero_offset_reaches_the_reference(name):
    theta = _sim(name, "zero-offset").outputs["theta"]
    assert abs(theta[-1] - 1.0) < 1e-3


# Measured: the literal law's integral keeps what it gathered and holds the hub
# moving (linearized, it has a pole at 0 and a slow one at -0.27/s): at 10 s
# the hub is at 2.255 rad (Table 1) / 2.704 rad (paper_link), still creeping
# (towards 2.344 / 2.924 rad: predicted_offset, tests/test_fidelity.py).
PAPER_LAW_ERROR_AT_10S = {"table1": -1.255, "paper": -1.704}


@pytest.mark.parametrize("name, expected", list(PAPER_LAW_ERROR_AT_10S.items()),
                         ids=["table1_error_-1.255rad", "paper_link_error_-1.704rad"])
def test_paper_law_leaves_measured_hub_error(name, expected):
    resp = _sim(name, "paper")
    error = float(resp.outputs["theta_error"][-1])
    assert error == pytest.approx(expected, rel=0.01), (
        f"literal PI-SMC hub error at 10 s: {error:.4f} rad (recorded {expected} rad)")


def test_pd_only_settles_as_the_rigid_design():
    # Overdamped (poles −1.38, −3.62): no overshoot beyond the small flexible ripple.
    theta = _sim("table1", "pd").outputs["theta"]
    assert theta.max() < 1.001 and abs(theta[-1] - 1.0) < 1e-3


def _sign_changes(u):
    s = np.sign(u)
    s = s[s != 0]
    return int(np.count_nonzero(np.diff(s)))


def test_sign_law_finishes_and_chatters():
    resp = _sim("table1", "sign")
    assert resp.solver["solver"] == "fixed-step"
    assert _CACHE[("table1", "sign")][1] < 60.0  # does not stall (≈3 s here)
    assert np.all(np.isfinite(resp.outputs["theta"]))
    n_sign = _sign_changes(resp.outputs["u_f"])
    n_layer = [_sign_changes(_sim("table1", law).outputs["u_f"])
               for law in ("zero-offset", "paper")]
    assert n_sign >= 50 and max(n_layer) <= 10 and n_sign >= 10 * max(n_layer), (
        n_sign, n_layer)
    # u_f of the sign law takes only the values ±K_s (and 0 exactly on S = 0).
    assert set(np.unique(np.abs(resp.outputs["u_f"]))) <= {0.0, 4.0}


@pytest.mark.slow
def test_sign_law_paper_link():
    resp = _sim("paper", "sign")
    assert _sign_changes(resp.outputs["u_f"]) >= 50


@pytest.mark.slow
@pytest.mark.parametrize("name", list(LINKS))
def test_flipped_sign_pumps_the_mode_in_simulation(name):
    """Negative test on the simulation: the flipped law fails the tenfold-damping test."""
    link = LINKS[name]()
    resp = simulate(hybrid_loop(link, smc=pi_smc(link, coupling_sign=-coupling_signs(link))))
    assert not _residual(resp) * 10.0 <= _residual(_sim(name, "pd"))


def test_laws_tuple():
    assert SMC_LAWS[0] == "zero-offset" and set(SMC_LAWS) == {
        "zero-offset", "paper", "paper-saturated", "no-integral", "sign"}
