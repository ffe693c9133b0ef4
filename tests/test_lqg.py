"""LQG (issue 22): python-control's estimator + state feedback closed around the link.

Truths used: the separation principle (the regulator poles of ``control.lqr`` and the estimator
poles of ``control.lqe``, computed here apart from flexctl), the covariance modes λ_i + λ_j of
A − LC (the linearized Riccati equation), the error dynamics ė = (A − LC)e of a linear plant
(``scipy.linalg.expm``), the rigid mode's equilibrium (zero steady-state error without an
integrator) and the hub gain K_θ = √(Q_θθ/R) (the torque at the start of a step).
"""

import control as ct
import numpy as np
import pytest
from scipy.linalg import expm

import flexctl
from flexctl.controllers.lqg import LqgSpec, lqg_design, lqg_initial_state, lqg_loop


def _link(n=1):
    return flexctl.FlexibleLink(flexctl.TABLE1, n)


def _by_hand(link, spec):
    """K of control.lqr and L of control.lqe, from link.linear()'s matrices (not lqg_design)."""
    lin = link.linear()
    A, B, C = (np.asarray(m) for m in (lin.A, lin.B, lin.C))
    row = {s: C[i] for i, s in enumerate(lin.output_labels)}
    Q = spec.theta * np.outer(row["theta"], row["theta"]) + spec.w_tip_dot * np.outer(
        row["w_tip_dot"], row["w_tip_dot"])
    K, _, _ = ct.lqr(A, B, Q, spec.R)
    Cm = np.vstack([row["theta"], row[spec.measure]])
    L, _, _ = ct.lqe(A, B, Cm, spec.QN, np.diag(spec.RN))
    return A, B, Cm, np.asarray(K), np.asarray(L)


def _jacobian(loop, x0):
    """Central differences of the loop's right-hand side (exact for its at most quadratic terms)."""
    u = np.zeros(loop.ninputs)
    J = np.empty((x0.size, x0.size))
    for j in range(x0.size):
        h = 1e-4
        xp, xm = x0.copy(), x0.copy()
        xp[j] += h
        xm[j] -= h
        J[:, j] = (loop._rhs(0.0, xp, u) - loop._rhs(0.0, xm, u)) / (2 * h)
    return J


def _match(actual, expected):
    """Worst relative distance of a one-to-one matching of two multisets of eigenvalues."""
    assert actual.size == expected.size
    used = np.zeros(actual.size, dtype=bool)
    worst = 0.0
    for e in expected:
        d = np.abs(actual - e)
        d[used] = np.inf
        k = int(d.argmin())
        used[k] = True
        worst = max(worst, d[k] / abs(e))
    return worst


@pytest.mark.parametrize("n, measure", [(1, "y_tip"), (2, "y_tip"), (1, "root_curvature")])
def test_closed_loop_poles_are_the_lqr_and_lqe_poles(n, measure):
    link = _link(n)
    spec = LqgSpec(measure=measure)
    loop = lqg_loop(link, spec, plant="linear")
    A, B, C, K, L = _by_hand(link, spec)
    reg, est = np.linalg.eigvals(A - B @ K), np.linalg.eigvals(A - L @ C)
    assert np.all(reg.real < 0) and np.all(est.real < 0)
    J = _jacobian(loop, loop.x0)
    nx = A.shape[0]
    m = 2 * nx                                   # link states and estimates
    assert np.abs(loop._rhs(0.0, loop.x0, np.zeros(1))).max() < 1e-9   # an equilibrium
    # separation: the link+estimate block holds exactly the regulator and estimator poles ...
    assert _match(np.linalg.eigvals(J[:m, :m]), np.concatenate([reg, est])) < 1e-6
    # ... the covariance states do not feed them back, and their modes are λ_i + λ_j of A − LC
    assert np.all(J[:m, m:] == 0) and np.all(J[m:, :m] == 0)
    covariance = (est[:, None] + est[None, :]).ravel()
    assert _match(np.linalg.eigvals(J), np.concatenate([reg, est, covariance])) < 1e-6


def test_estimation_error_follows_a_minus_lc_from_a_wrong_initial_estimate():
    link = _link()
    loop = lqg_loop(link, plant="linear")
    A, B, C, K, L = _by_hand(link, loop.lqg)
    x = np.array([0.1, 0.01, 0.0, 0.2])          # θ = 0.1 rad, δ = 0.01, δ̇ = 0.2
    x0 = lqg_initial_state(loop, x=x, xhat=np.zeros(4))
    r = flexctl.simulate(loop, tf=2.0, reference=1.0, initial_state=x0)
    states = list(link.state_labels)
    sig = {s: np.asarray(r.outputs[r.output_labels.index(s)]) for s in r.output_labels}
    err = np.array([sig[s] - sig[f"{s}_hat"] for s in states])
    want = np.array([expm((A - L @ C) * t) @ x for t in r.time]).T
    assert np.abs(err - want).max() < 1e-4 * np.abs(x).max()
    # slowest estimator pole −7.9 1/s (Table 1, 1 mode): e^(−7.9·2) ~ 1e-7 of the start by 2 s
    assert np.abs(err[:, -1]).max() < 1e-3 * np.abs(x).max()


def test_step_on_the_nonlinear_link_settles_at_the_reference():
    link = _link()
    loop = lqg_loop(link)                         # plant="nonlinear"
    r = flexctl.simulate(loop, tf=10.0, reference=1.0, initial_state=loop.x0)
    y = {s: np.asarray(r.outputs[r.output_labels.index(s)]) for s in r.output_labels}
    assert abs(y["theta"][-1] - 1.0) < 1e-3                 # type 1: no steady-state error
    assert abs(y["w_tip"][-1]) < 1e-4 and abs(y["theta_dot"][-1]) < 1e-3
    np.testing.assert_allclose(y["tau"], y["u_r"] + y["u_f"], atol=1e-9)
    np.testing.assert_allclose(y["theta_error"], 1.0 - y["theta"], atol=1e-12)
    # at t = 0 the estimate is exact and at rest: τ = K_θ θ_d = √(Q_θθ/R) θ_d = 10 N·m
    assert y["tau"][0] == pytest.approx(np.sqrt(1.0 / 0.01), rel=1e-9)
    m = flexctl.step_metrics(r, 1.0)
    assert m.settling_time_2pct < 4.0 and m.overshoot < 10.0


def test_design_uses_the_spec_and_the_spec_checks_its_fields():
    link = _link()
    K, L, P = lqg_design(link, LqgSpec(R=0.04))
    assert K[0, 0] == pytest.approx(5.0, rel=1e-9)          # √(1/0.04)
    assert L.shape == (4, 2) and np.allclose(P, P.T)
    with pytest.raises(ValueError, match="R"):
        LqgSpec(R=0.0)
    with pytest.raises(ValueError, match="RN"):
        LqgSpec(RN=(1e-6,))
    with pytest.raises(ValueError, match="measure"):
        LqgSpec(measure="w_tip")
    with pytest.raises(TypeError, match="LqgSpec"):
        lqg_loop(link, {"R": 1.0})
    assert lqg_loop(link, plant="linear", R=0.04).K[0, 0] == pytest.approx(5.0, rel=1e-9)
