"""LQR on the linear link: gain vs Riccati, closed loop, tracking, torque matching, bad input."""

import math

import control as ct
import numpy as np
import pytest
import scipy.linalg

from flexctl import TABLE1, FlexibleLink, simulate, step_metrics
from flexctl.controllers.lqr import lqr_controller, lqr_gain, lqr_weights
from flexctl.loops import hybrid_loop, lqr_loop
from flexctl.studies.tuning import match_peak_torque


@pytest.fixture(scope="module")
def link1():
    return FlexibleLink(TABLE1, 1)


@pytest.fixture(scope="module")
def link3():
    return FlexibleLink(TABLE1, 3)


def test_weights_are_the_weighted_outputs(link3):
    Q = lqr_weights(link3, theta=2.0, w_tip=3.0, theta_dot=0.5, w_tip_dot=0.25, delta=0.1)
    sys = link3.linear()
    C, lab = np.asarray(sys.C), sys.output_labels
    rng = np.random.default_rng(0)
    for _ in range(5):
        x = rng.normal(size=sys.nstates)
        y = dict(zip(lab, C @ x, strict=True))
        expected = (2 * y["theta"] ** 2 + 3 * y["w_tip"] ** 2 + 0.5 * y["theta_dot"] ** 2
                    + 0.25 * y["w_tip_dot"] ** 2 + 0.1 * np.sum(x[1:4] ** 2))
        assert x @ Q @ x == pytest.approx(expected, rel=1e-12)
    np.testing.assert_array_equal(Q, Q.T)
    assert np.linalg.eigvalsh(Q).min() > -1e-12


@pytest.mark.parametrize("n", [1, 2, 3])
def test_gain_equals_ct_lqr_and_the_riccati_solution(n):
    link = FlexibleLink(TABLE1, n)
    Q = lqr_weights(link, theta=1.0, w_tip=100.0, theta_dot=0.1)
    R = 0.02
    K = lqr_gain(link, Q, R)
    sys = link.linear()
    K_ct, _, _ = ct.lqr(sys, Q, R)
    np.testing.assert_allclose(K, K_ct, rtol=1e-12)
    # independent: scipy's CARE, K = R^-1 B^T S
    A, B = np.asarray(sys.A), np.asarray(sys.B)
    S = scipy.linalg.solve_continuous_are(A, B, Q, np.array([[R]]))
    np.testing.assert_allclose(K, (B.T @ S) / R, rtol=1e-7, atol=1e-9)
    # the hub-angle gain is sqrt(Q_thth / R) whatever the rest of Q (A e_theta = 0)
    assert K[0, 0] == pytest.approx(math.sqrt(Q[0, 0] / R), rel=1e-9)


@pytest.mark.parametrize("n", [1, 3])
def test_closed_loop_poles_in_lhp_and_equal_eig_a_minus_bk(n):
    link = FlexibleLink(TABLE1, n)
    Q = lqr_weights(link, w_tip=100.0)
    loop = lqr_loop(link, Q, 0.015, plant="linear")
    assert isinstance(loop, ct.StateSpace)
    p = loop.poles()
    assert np.all(p.real < 0)
    sys = link.linear()
    K = lqr_gain(link, Q, 0.015)
    expected = np.linalg.eigvals(np.asarray(sys.A) - np.asarray(sys.B) @ K)
    np.testing.assert_allclose(np.sort_complex(p), np.sort_complex(expected), rtol=1e-9)


def test_signals_match_hybrid_loop(link1):
    loop = lqr_loop(link1, R=0.01)
    hyb = hybrid_loop(link1, smc=None)
    assert loop.input_labels == ["theta_ref"]
    assert loop.output_labels == hyb.output_labels
    assert loop.spec.solver == "adaptive" and loop.plant == "nonlinear"


def test_controller_by_hand(link3):
    K = np.arange(1.0, 9.0)
    c = lqr_controller(link3, K)
    assert c.input_labels == ["theta_ref"] + link3.state_labels
    x = np.array([0.3, 0.01, -0.02, 0.005, 0.7, 0.1, 0.2, -0.3])
    r = 1.2
    u = np.asarray(c.D) @ np.concatenate([[r], x])
    u_r = K[0] * (r - x[0]) - K[4] * x[4]
    u_f = -(K[1:4] @ x[1:4]) - (K[5:] @ x[5:])
    np.testing.assert_allclose(u, [u_r, u_f], rtol=1e-14)
    assert u.sum() == pytest.approx(-K @ (x - np.r_[r, np.zeros(7)]), rel=1e-14)


def test_steady_state_tracking_linear_and_nonlinear(link1):
    Q = lqr_weights(link1, w_tip=100.0)
    lin = lqr_loop(link1, Q, 0.015, plant="linear")
    g = ct.dcgain(lin)
    lab = lin.output_labels
    assert g[lab.index("theta"), 0] == pytest.approx(1.0, abs=1e-12)
    assert g[lab.index("w_tip"), 0] == pytest.approx(0.0, abs=1e-12)
    assert g[lab.index("tau"), 0] == pytest.approx(0.0, abs=1e-12)
    resp = simulate(lqr_loop(link1, Q, 0.015), tf=15.0, reference=0.8)
    m = step_metrics(resp, 0.8)
    assert abs(m.steady_state_error) < 1e-4
    assert m.residual_vibration < 5e-4
    w = resp.outputs[lab.index("w_tip")]
    assert abs(w[-1]) < 1e-5
    # tau = u_r + u_f and theta_error = theta_ref - theta in the loop outputs
    y = {k: resp.outputs[lab.index(k)] for k in ("tau", "u_r", "u_f", "theta_error", "theta")}
    np.testing.assert_allclose(y["tau"], y["u_r"] + y["u_f"], atol=1e-12)
    np.testing.assert_allclose(y["theta_error"], 0.8 - y["theta"], atol=1e-12)


def test_nonlinear_and_linear_loops_agree_on_a_small_step(link1):
    Q = lqr_weights(link1, w_tip=100.0)
    a = simulate(lqr_loop(link1, Q, 0.015), tf=3.0, reference=1e-3)
    b = simulate(lqr_loop(link1, Q, 0.015, plant="linear"), tf=3.0, reference=1e-3)
    i = a.output_labels.index("theta")
    np.testing.assert_allclose(a.outputs[i], b.outputs[i], atol=1e-8)


def test_match_peak_torque_bisection(link1):
    Q = lqr_weights(link1, w_tip=100.0)
    res = match_peak_torque(link1, 8.146, Q)
    assert res.peak_torque == pytest.approx(8.146, rel=1e-5)
    assert res.peak_torque <= 8.146 * (1 + 1e-12)
    # the peak is the step's first torque K_theta r, so R = Q_thth r^2 / peak^2
    assert res.R == pytest.approx(Q[0, 0] / 8.146**2, rel=1e-5)
    np.testing.assert_allclose(res.K, lqr_gain(link1, Q, res.R))
    # the history is monotone: a larger R never needs more peak torque
    hist = sorted(res.history)
    peaks = [p for _, p in hist]
    assert all(p1 >= p2 - 1e-12 for p1, p2 in zip(peaks, peaks[1:], strict=False))
    # the nonlinear loop's peak is the same (it is at t = 0)
    resp = simulate(lqr_loop(link1, Q, res.R), tf=3.0)
    assert step_metrics(resp, residual_after=1.0).peak_torque == pytest.approx(res.peak_torque, rel=1e-9)
    with pytest.raises(ValueError, match="do not contain the target"):
        match_peak_torque(link1, 8.146, Q, bracket=(1.0, 10.0))


@pytest.mark.parametrize("kw, err, match", [
    ({"R": 0.0}, ValueError, "R must be positive"),
    ({"R": float("nan")}, ValueError, "R must be finite"),
    ({"Q": np.eye(3)}, ValueError, "Q must be 4x4"),
    ({"Q": np.diag([1.0, -1.0, 0.0, 0.0])}, ValueError, "positive semidefinite"),
    ({"Q": np.diag([0.0, 1.0, 1.0, 1.0])}, ValueError, "weight the hub angle"),
    ({"Q": np.array([[1.0, 1.0, 0, 0], [0, 1.0, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1.0]])}, ValueError,
     "symmetric"),
])
def test_bad_weights(link1, kw, err, match):
    with pytest.raises(err, match=match):
        lqr_gain(link1, **kw)


def test_bad_input(link1):
    with pytest.raises(ValueError, match="theta must be positive"):
        lqr_weights(link1, theta=0.0)
    with pytest.raises(ValueError, match="w_tip must be non-negative"):
        lqr_weights(link1, w_tip=-1.0)
    with pytest.raises(ValueError, match="K must have 4 entries"):
        lqr_controller(link1, [1.0, 2.0])
    with pytest.raises(ValueError, match="plant must be one of"):
        lqr_loop(link1, plant="rigid")
    with pytest.raises(TypeError, match="FlexibleLink"):
        lqr_gain("link")
    with pytest.raises(ValueError, match="R_lo < R_hi"):
        match_peak_torque(link1, 5.0, bracket=(2.0, 1.0))
    with pytest.raises(ValueError, match="peak_torque must be positive"):
        match_peak_torque(link1, -5.0)
