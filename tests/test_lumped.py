"""LumpedFlexLink (rigid hub + torsional spring + rigid link) against closed forms written here.

Truths, derived by hand from the Lagrangian T = ½J_h θ̇² + ½J_l(θ̇ + α̇)², V = ½K_s α² with the
forces τ − B_h θ̇ on θ and −B_l α̇ on α: P(s) [Θ; A] = [1; 0] T with
P(s) = [[a, b], [b, c]], a = (J_h + J_l)s² + B_h s, b = J_l s², c = J_l s² + B_l s + K_s, so
Θ/T = c/det, A/T = −b/det, (Θ + A)/T = (c − b)/det, det = ac − b²; undamped free frequency
ω² = K_s(J_h + J_l)/(J_h J_l), clamped ω² = K_s/J_l; dE/dt = τθ̇ − B_h θ̇² − B_l α̇².
"""

import math
import pickle

import control as ct
import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid

import flexctl
from flexctl import LumpedFlexLink, LumpedParams, simulate, step_metrics

JH, JL, KS, BH, BL, L = 2e-3, 4e-3, 1.3, 4e-3, 1e-3, 0.42
P = LumpedParams(J_hub=JH, J_link=JL, K_s=KS, B_hub=BH, B_link=BL, L=L)
UNDAMPED = LumpedParams(J_hub=JH, J_link=JL, K_s=KS)


def omega_free(jh, jl, ks):
    return math.sqrt(ks * (jh + jl) / (jh * jl))


def tf_closed_form(s, jh=JH, jl=JL, ks=KS, bh=BH, bl=BL):
    """(Θ/T, A/T, (Θ + A)/T) at the complex frequency s, from Cramer's rule on P(s)."""
    a = (jh + jl) * s**2 + bh * s
    b = jl * s**2
    c = jl * s**2 + bl * s + ks
    det = a * c - b * b
    return c / det, -b / det, (c - b) / det


def char_poly(jh=JH, jl=JL, ks=KS, bh=BH, bl=BL):
    """det P(s) = s [J_h J_l s³ + ((J_h + J_l)B_l + B_h J_l) s² + ((J_h + J_l)K_s + B_h B_l) s + B_h K_s]."""
    cubic = [jh * jl, (jh + jl) * bl + bh * jl, (jh + jl) * ks + bh * bl, bh * ks]
    return np.polymul(cubic, [1.0, 0.0])


def sorted_roots(r):
    r = np.asarray(r, dtype=complex)
    return r[np.lexsort((np.round(r.imag, 6), np.round(r.real, 6)))]


# ------------------------------------------------------------------ parameters
@pytest.mark.parametrize("field", ["J_hub", "J_link", "K_s"])
@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf, 1e-31, 1e31])
def test_inertias_and_stiffness_must_be_positive(field, bad):
    with pytest.raises(ValueError, match=field):
        P.replace(**{field: bad})


@pytest.mark.parametrize("field", ["B_hub", "B_link"])
def test_damping_must_be_nonnegative(field):
    assert getattr(P.replace(**{field: 0.0}), field) == 0.0
    with pytest.raises(ValueError, match=rf"{field} must be non-negative \(accepted range \[0, 1e\+30\]\)"):
        P.replace(**{field: -1e-3})
    with pytest.raises(ValueError, match=rf"{field} must be in \[0, 1e\+30\]"):
        P.replace(**{field: 1e31})


def test_length_is_optional_and_positive():
    assert UNDAMPED.L is None
    with pytest.raises(ValueError, match="L must be positive"):
        P.replace(L=0.0)
    with pytest.raises(TypeError, match="J_hub must be a real number"):
        LumpedParams(J_hub="2e-3", J_link=JL, K_s=KS)
    with pytest.raises(TypeError, match="no field"):
        P.replace(J_h=1.0)
    with pytest.raises(TypeError, match="must be a LumpedParams"):
        LumpedFlexLink(flexctl.TABLE1)


# ------------------------------------------------------------------ signals
def test_signals_and_the_tip_outputs():
    plant = LumpedFlexLink(P)
    assert plant.state_labels == ["theta", "alpha", "theta_dot", "alpha_dot"]
    assert plant.input_labels == ["tau"]
    assert plant.output_labels == ["theta", "alpha", "theta_dot", "alpha_dot", "tip_angle", "y_tip"]
    assert "y_tip" not in LumpedFlexLink(UNDAMPED).output_labels
    assert repr(LumpedFlexLink(UNDAMPED, name="rig")) == f"LumpedFlexLink({UNDAMPED!r}, name='rig')"
    x = np.array([0.3, -0.05, 1.2, 4.0])
    y = dict(zip(plant.output_labels, plant.output(x), strict=True))
    assert y["tip_angle"] == pytest.approx(0.25, abs=1e-15)
    assert y["y_tip"] == pytest.approx(L * 0.25, abs=1e-15)
    assert (y["theta_dot"], y["alpha_dot"]) == (1.2, 4.0)


def test_rhs_is_the_workbook_equations():
    """J_h θ̈ = τ − B_h θ̇ + K_s α + B_l α̇ and J_l(θ̈ + α̈) = −K_s α − B_l α̇, on random states."""
    rng = np.random.default_rng(1)
    plant = LumpedFlexLink(P)
    x = rng.normal(size=(20, 4))
    tau = rng.normal(size=(20, 1))
    xd = plant.rhs(x, tau)
    th, al, thd, ald = x.T
    np.testing.assert_allclose(xd[:, :2], x[:, 2:], rtol=0, atol=0)
    np.testing.assert_allclose(JH * xd[:, 2], tau[:, 0] - BH * thd + KS * al + BL * ald, rtol=1e-13,
                               atol=1e-13)
    np.testing.assert_allclose(JL * (xd[:, 2] + xd[:, 3]), -KS * al - BL * ald, rtol=1e-12, atol=1e-13)
    # one state, and out=
    out = np.empty(4)
    assert plant.rhs(x[3], tau[3], out=out) is out
    np.testing.assert_array_equal(out, xd[3])
    with pytest.raises(ValueError, match=r"x must have shape \(4,\) or \(B, 4\)"):
        plant.rhs(np.zeros(3), [0.0])
    with pytest.raises(ValueError, match=r"u must have shape \(1,\) or \(B, 1\)"):
        plant.rhs(np.zeros(4), [0.0, 1.0])
    with pytest.raises(ValueError, match="x must contain only finite values"):
        plant.rhs([0.0, math.nan, 0.0, 0.0], [0.0])
    with pytest.raises(ValueError, match="overflow .* x or u"), np.errstate(over="ignore"):
        plant.rhs([0.0, 1e306, 0.0, 0.0], [0.0])
    with pytest.raises(TypeError, match="u must be an array of real numbers"):
        plant.rhs(np.zeros(4), [1j])
    with pytest.raises(ValueError, match=r"out must be a writable float64 array of shape \(4,\)"):
        plant.rhs(np.zeros(4), [0.0], out=np.empty(3))


# ------------------------------------------------------------------ linear model
def test_undamped_poles_are_the_closed_form_frequency():
    plant = LumpedFlexLink(UNDAMPED)
    w = omega_free(JH, JL, KS)
    poles = sorted_roots(ct.poles(plant.linear()))
    np.testing.assert_allclose(poles, sorted_roots([0, 0, -1j * w, 1j * w]), atol=1e-6)
    assert plant.frequency() == pytest.approx(w, rel=1e-15)
    assert w == pytest.approx(31.2249899, rel=1e-8)      # sqrt(1.3 * 6e-3 / 8e-6)


def test_clamped_hub_limit():
    """J_hub ≫ J_link: ω → √(K_s/J_link); ω²/ (K_s/J_l) − 1 = J_l/J_h exactly."""
    jh = 1e6 * JL
    plant = LumpedFlexLink(UNDAMPED.replace(J_hub=jh))
    w = float(np.max(np.abs(ct.poles(plant.linear()))))
    assert w**2 / (KS / JL) - 1.0 == pytest.approx(JL / jh, rel=1e-6)
    assert w == pytest.approx(math.sqrt(KS / JL), rel=1e-6)


def test_damped_poles_are_the_roots_of_det_P():
    poles = sorted_roots(ct.poles(LumpedFlexLink(P).linear()))
    np.testing.assert_allclose(poles, sorted_roots(np.roots(char_poly())), rtol=1e-9, atol=1e-9)


def test_frequency_response_matches_the_transfer_functions():
    sys = LumpedFlexLink(P).linear()
    out = sys.output_labels
    for w in (0.3, 5.0, 31.0, 200.0):
        s = 1j * w
        G = np.asarray(sys(s)).reshape(-1)
        th, al, tip = tf_closed_form(s)
        np.testing.assert_allclose(G[out.index("theta")], th, rtol=1e-9)
        np.testing.assert_allclose(G[out.index("alpha")], al, rtol=1e-9)
        np.testing.assert_allclose(G[out.index("tip_angle")], tip, rtol=1e-9)
        np.testing.assert_allclose(G[out.index("y_tip")], L * tip, rtol=1e-9)
        np.testing.assert_allclose(G[out.index("theta_dot")], s * th, rtol=1e-9)


def test_torque_to_theta_has_a_double_integrator_without_hub_damping():
    """B_h = 0: s² Θ/T → 1/(J_h + J_l) as s → 0 (the whole link accelerates rigidly)."""
    sys = LumpedFlexLink(P.replace(B_hub=0.0)).linear()
    s = 1e-3j
    g = complex(np.asarray(sys(s)).reshape(-1)[0])
    assert s**2 * g == pytest.approx(1.0 / (JH + JL), rel=1e-6)


def test_dc_gain_torque_to_deflection_free_hub():
    """B_h = 0: A/T = −J_l/(J_h J_l s² + (J_h + J_l)B_l s + (J_h + J_l)K_s), DC −J_l/(K_s(J_h + J_l))."""
    dc = -JL / (KS * (JH + JL))
    bl = 5e-3                     # deflection decays as exp(−(J_h + J_l) B_l t/(2 J_h J_l)) = exp(−1.875 t)
    plant = LumpedFlexLink(P.replace(B_hub=0.0, B_link=bl))
    sys = plant.linear()
    alpha = ct.minreal(ct.tf(sys[sys.output_labels.index("alpha"), 0]), verbose=False)
    num, den = (np.asarray(v[0][0], dtype=float) for v in (alpha.num, alpha.den))
    num = np.trim_zeros(np.where(np.abs(num) < 1e-12 * np.abs(num).max(), 0.0, num), "f")  # rounding
    assert len(den) == 3
    # the s² of the rigid mode cancels: what is left is −J_l/(J_h J_l s² + …), normalized
    np.testing.assert_allclose(num / den[0], [-JL / (JH * JL)], rtol=1e-9)
    np.testing.assert_allclose(den / den[0], [1.0, (JH + JL) * bl / (JH * JL), (JH + JL) * KS / (JH * JL)],
                               rtol=1e-9)
    assert float(np.real(ct.dcgain(alpha))) == pytest.approx(dc, rel=1e-9)
    # the nonlinear system (built from rhs) under a constant torque: α settles to the DC value
    tau0 = 0.01
    resp = simulate(plant.nonlinear(), tf=10.0, reference=tau0, input_name="tau")
    a = resp.outputs[plant.output_labels.index("alpha")]
    assert math.exp(-(JH + JL) * bl / (2 * JH * JL) * 10.0) < 1e-8
    assert a[-1] == pytest.approx(dc * tau0, rel=1e-4)
    # while θ grows as τ t²/(2(J_h + J_l)) (plus a constant of the order of α)
    t = resp.time[-1]
    theta = resp.outputs[0][-1]
    assert theta == pytest.approx(tau0 * t**2 / (2 * (JH + JL)), rel=1e-3)


def test_linear_states_output_for_state_feedback():
    plant = LumpedFlexLink(P)
    sys = plant.linear(outputs="states", name="p")
    assert sys.output_labels == plant.state_labels and sys.name == "p"
    np.testing.assert_array_equal(sys.C, np.eye(4))
    np.testing.assert_array_equal(sys.D, np.zeros((4, 1)))
    with pytest.raises(ValueError, match="outputs must be one of"):
        plant.linear(outputs="all")


# ------------------------------------------------------------------ nonlinear system
def test_free_oscillation_is_alpha0_cos_omega_t():
    """Undamped, τ = 0, at rest with α(0) = α0: zero angular momentum, so α̈ = −ω² α exactly."""
    plant = LumpedFlexLink(UNDAMPED)
    a0 = 0.02
    w = omega_free(JH, JL, KS)
    resp = simulate(plant.nonlinear(), tf=1.0, reference=0.0, input_name="tau", dt=1e-3,
                    initial_state=[0.0, a0, 0.0, 0.0], rtol=1e-10, atol=1e-12)
    a = resp.outputs[plant.output_labels.index("alpha")]
    np.testing.assert_allclose(a, a0 * np.cos(w * resp.time), rtol=0, atol=1e-7 * a0 * w)
    # the hub moves against the link: (J_h + J_l) θ̇ + J_l α̇ = 0
    thd, ald = resp.states[2], resp.states[3]
    np.testing.assert_allclose((JH + JL) * thd + JL * ald, 0.0, atol=1e-9)


def test_energy_balance_along_a_trajectory():
    """E(t) − E(0) = ∫ τθ̇ − B_h θ̇² − B_l α̇² dt under a torque step, both dampers on."""
    plant = LumpedFlexLink(P)
    tau0 = 0.02
    resp = simulate(plant.nonlinear(), tf=2.0, reference=tau0, input_name="tau", dt=5e-4,
                    initial_state=[0.0, 0.01, 0.5, -0.3], rtol=1e-10, atol=1e-12)
    th, al, thd, ald = resp.states
    E = 0.5 * JH * thd**2 + 0.5 * JL * (thd + ald) ** 2 + 0.5 * KS * al**2
    power = tau0 * thd - BH * thd**2 - BL * ald**2
    work = cumulative_trapezoid(power, resp.time, initial=0.0)
    tol = 1e-5 * np.max(np.abs(work))            # trapezoid error ~ (ω dt)²/12 ≈ 2e-5 of a cycle's
    np.testing.assert_allclose(E - E[0], work, rtol=0, atol=tol)
    # each term matters: leaving out the smallest, the link's damping, would fail by far
    assert cumulative_trapezoid(BL * ald**2, resp.time)[-1] > 100 * tol
    assert np.max(E) > 2 * E[0]                  # the torque did work


def test_energy_rate_pointwise():
    """∇E · f(x, τ) = τθ̇ − B_h θ̇² − B_l α̇² on random states (E's gradient by hand)."""
    rng = np.random.default_rng(7)
    plant = LumpedFlexLink(P)
    x = rng.normal(size=(50, 4))
    tau = rng.normal(size=(50, 1))
    xd = plant.rhs(x, tau)
    th, al, thd, ald = x.T
    grad = np.stack([np.zeros(50), KS * al, JH * thd + JL * (thd + ald), JL * (thd + ald)], axis=1)
    rate = np.sum(grad * xd, axis=1)
    np.testing.assert_allclose(rate, tau[:, 0] * thd - BH * thd**2 - BL * ald**2, rtol=1e-10, atol=1e-12)
    E = 0.5 * JH * thd**2 + 0.5 * JL * (thd + ald) ** 2 + 0.5 * KS * al**2
    np.testing.assert_allclose(plant.energy(x), E, rtol=1e-15)


def test_nonlinear_params_change_the_model():
    plant = LumpedFlexLink(P)
    stiff = LumpedFlexLink(P.replace(K_s=2 * KS))
    x, u = np.array([0.1, 0.05, -0.2, 0.3]), np.array([0.01])
    sys = plant.nonlinear()
    assert sys.params == {"link_J_hub": JH, "link_J_link": JL, "link_K_s": KS, "link_B_hub": BH,
                          "link_B_link": BL, "link_L": L}
    np.testing.assert_array_equal(sys._rhs(0.0, x, u), plant.rhs(x, u))
    sys2 = plant.nonlinear(params={"link_K_s": 2 * KS})
    np.testing.assert_array_equal(sys2._rhs(0.0, x, u), stiff.rhs(x, u))
    # run-time params (python-control's params=) too
    free = simulate(plant.nonlinear(), tf=0.5, reference=0.0, input_name="tau",
                    initial_state=[0, 0.02, 0, 0], params={"link_K_s": 2 * KS})
    ref = simulate(stiff.nonlinear(), tf=0.5, reference=0.0, input_name="tau",
                   initial_state=[0, 0.02, 0, 0])
    np.testing.assert_allclose(free.outputs, ref.outputs, rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match=r"accepted keys are \['link_J_hub'"):
        plant.nonlinear(params={"K_s": 1.0})
    with pytest.raises(ValueError, match="K_s must be positive"):
        plant.nonlinear(params={"link_K_s": -1.0})
    pickle.loads(pickle.dumps(sys))


def test_systems_pickle():
    plant = LumpedFlexLink(P)
    x, u = np.array([0.1, 0.05, -0.2, 0.3]), np.array([0.01])
    for sys in (plant.linear(), plant.linear(outputs="states"), plant.nonlinear()):
        back = pickle.loads(pickle.dumps(sys))
        np.testing.assert_array_equal(back._rhs(0.0, x, u), sys._rhs(0.0, x, u))
        assert back.output_labels == sys.output_labels


# ------------------------------------------------------------------ closed loops through simulate
def pd_loop(plant, kp, kd, linear=False):
    """τ = kp (θ_ref − θ) − kd θ̇, a static python-control gain wired by signal names."""
    ctrl = ct.ss([], [], [], [[kp, -kp, -kd]], inputs=["theta_ref", "theta", "theta_dot"],
                 outputs=["tau"], name="pd")
    sys = plant.linear() if linear else plant.nonlinear()
    return ct.interconnect([sys, ctrl], inputs=["theta_ref"], check_unused=False,
                           outputs=["theta", "alpha", "tip_angle", "tau"], name="pd_loop")


KP, KD = 0.05, 0.03


def test_pd_loop_poles_and_dc_gains():
    """Closed loop: det P(s) + (K_P + K_D s) c(s) = 0; DC θ/θ_ref = 1, α/θ_ref = 0."""
    plant = LumpedFlexLink(P)
    loop = pd_loop(plant, KP, KD, linear=True)
    assert isinstance(loop, ct.StateSpace)
    c = [JL, BL, KS]
    poly = np.polyadd(char_poly(), np.polymul([KD, KP], c))
    np.testing.assert_allclose(sorted_roots(ct.poles(loop)), sorted_roots(np.roots(poly)), rtol=1e-8)
    assert np.all(np.roots(poly).real < 0)
    dc = np.asarray(ct.dcgain(loop)).reshape(-1)
    np.testing.assert_allclose(dc[:3], [1.0, 0.0, 1.0], atol=1e-12)


def test_pd_loop_through_simulate():
    plant = LumpedFlexLink(P)
    loop = pd_loop(plant, KP, KD)
    resp = simulate(loop, tf=15.0, reference=0.5)
    assert resp.solver["solver"] == "adaptive"
    th, al, tip, tau = resp.outputs
    slowest = -max(np.roots(np.polyadd(char_poly(), np.polymul([KD, KP], [JL, BL, KS]))).real)
    assert math.exp(-slowest * 15.0) < 1e-4              # the run is long enough to settle
    assert th[-1] == pytest.approx(0.5, abs=1e-4)
    assert abs(al[-1]) < 1e-5 and tip[-1] == pytest.approx(0.5, abs=1e-4)
    assert tau[0] == pytest.approx(KP * 0.5, rel=1e-12)  # the PD's kick at the step
    m = step_metrics(resp, reference=0.5)
    assert abs(m.steady_state_error) < 1e-3 and m.settling_time < 15.0


def test_lqr_on_the_lumped_plant():
    """python-control's lqr + create_statefbk_iosystem on linear(outputs="states").

    A e_θ = 0 (the hub angle appears nowhere in the dynamics), so the ARE gives K_θ = √(Q_θθ/R).
    """
    plant = LumpedFlexLink(P)
    sys = plant.linear(outputs="states")
    Q, R = np.diag([10.0, 50.0, 0.1, 0.01]), 1.0
    K, _, _ = ct.lqr(sys, Q, R)
    assert K[0, 0] == pytest.approx(math.sqrt(10.0 / R), rel=1e-9)
    ctrl, clsys = ct.create_statefbk_iosystem(sys, K)
    A, B = np.asarray(sys.A), np.asarray(sys.B)
    np.testing.assert_allclose(sorted_roots(ct.poles(clsys)),
                               sorted_roots(np.linalg.eigvals(A - B @ K)), rtol=1e-9)
    assert np.all(ct.poles(clsys).real < 0)
    # tracking: x_d = (θ_d, 0, 0, 0), u_d = 0 is an equilibrium, so θ → θ_d
    resp = simulate(clsys, tf=10.0, reference=0.4, input_name=clsys.input_labels[0])
    th = resp.outputs[clsys.output_labels.index("theta")]
    assert th[-1] == pytest.approx(0.4, abs=1e-6)


def test_compare_style_pd_against_lqr():
    """Two controllers on one plant, metrics side by side, with hand-checkable torques."""
    plant = LumpedFlexLink(P)
    r = 0.5
    sys = plant.linear(outputs="states")
    K, _, _ = ct.lqr(sys, np.diag([1.0, 0.0, 0.0, 0.0]), 0.1)
    lqr_ctrl = ct.ss([], [], [], np.hstack([[[K[0, 0]]], -K]),
                     inputs=["theta_ref", *plant.state_labels], outputs=["tau"], name="lqr")
    lqr = ct.interconnect([plant.nonlinear(), lqr_ctrl], inputs=["theta_ref"], check_unused=False,
                          outputs=["theta", "alpha", "tip_angle", "tau"], name="lqr_loop")
    rows = {}
    for name, loop in (("PD", pd_loop(plant, KP, KD)), ("LQR", lqr)):
        resp = simulate(loop, tf=15.0, reference=r)
        rows[name] = step_metrics(resp, reference=r)
    # the peak torque is the kick at the step: K_P r and K_θ r = √(Q_θθ/R) r
    assert rows["PD"].peak_torque == pytest.approx(KP * r, rel=1e-9)
    assert rows["LQR"].peak_torque == pytest.approx(math.sqrt(1.0 / 0.1) * r, rel=1e-6)
    for m in rows.values():
        assert abs(m.steady_state_error) < 1e-3
    # the faster, stronger LQR settles first
    assert rows["LQR"].settling_time < rows["PD"].settling_time


def test_lumped_is_a_registered_plant():
    assert flexctl.plant_class("lumped") is LumpedFlexLink
    assert LumpedFlexLink.kind == "lumped"


def test_a_numpy_batch_through_the_stacked_form():
    """What a generic batch engine does: RK4 (flexctl.sampling.rk4_step, in place) on a PlantStack of
    three stiffnesses under the PD, against python-control's exact LTI response of each run."""
    from flexctl.sampling import rk4_step

    base = LumpedFlexLink(P)
    runs = [base, base.with_params({"link_K_s": 2 * KS}), base.with_params({"link_K_s": 0.5 * KS})]
    stacked = flexctl.stack_plants(runs)
    r, h, n = 0.5, 1e-3, 4000
    tau = np.empty((3, 1))

    def f(t, x, out):
        tau[:, 0] = KP * (r - x[:, 0]) - KD * x[:, 2]
        return stacked.rhs(x, tau, out=out)

    x = np.zeros((3, 4))
    work = tuple(np.empty((3, 4)) for _ in range(5))
    theta = np.empty((n + 1, 3))
    theta[0] = x[:, 0]
    for k in range(n):
        rk4_step(f, k * h, x, h, work=work)
        theta[k + 1] = x[:, 0]
    T = np.arange(n + 1) * h
    for b, p in enumerate(runs):
        exact = ct.forced_response(pd_loop(p, KP, KD, linear=True), T, np.full(T.size, r))
        np.testing.assert_allclose(theta[:, b], exact.outputs[0], rtol=0, atol=1e-8)
    assert not np.allclose(theta[:, 1], theta[:, 2], atol=1e-3)      # the runs differ


def test_lumped_through_the_generic_batch_engine():
    """flexctl.sim.engine_statespace (any Plant × a linear controller, all runs at once) on the lumped
    plant under LQR, three step heights: python-control's exact LTI response of each run."""
    from flexctl.sim.engine_statespace import run_plant_controller

    plant = LumpedFlexLink(P)
    sys = plant.linear(outputs="states")
    K, _, _ = ct.lqr(sys, np.diag([1.0, 10.0, 0.0, 0.0]), 0.1)
    # τ = K_θ θ_d − K x: the LQR with reference tracking through the rigid mode (A e_θ = 0)
    ctrl = ct.ss([], [], [], np.hstack([[[K[0, 0]]], -K]), inputs=["theta_ref", *plant.state_labels],
                 outputs=["tau"], name="lqr")
    heights = np.array([1.0, 0.5, -0.2])
    loop = ct.interconnect([plant.linear(), ctrl], inputs=["theta_ref"], outputs=["theta", "alpha", "tau"],
                           check_unused=False)
    rate = float(np.max(np.abs(ct.poles(loop))))
    # RK4 at |λ|h = 0.05 (the engine's default 0.5 is for stability, its error ~ (λh)⁵/120 a step)
    res = run_plant_controller(plant, ctrl, tf=3.0, reference=heights, step=0.05 / rate)
    T = res["time"]
    for i, h in enumerate(heights):
        exact = ct.forced_response(loop, T, np.full(T.size, h))
        np.testing.assert_allclose(res["outputs"]["theta"][i], exact.outputs[0], rtol=0, atol=1e-7)
        np.testing.assert_allclose(res["outputs"]["alpha"][i], exact.outputs[1], rtol=0, atol=1e-7)
        np.testing.assert_allclose(res["outputs"]["tau"][i], exact.outputs[2], rtol=0,
                                   atol=1e-6 * abs(K[0, 0] * h))
    # and the torque's kick at the step is K_θ θ_d = √(Q_θθ/R) θ_d
    np.testing.assert_allclose(res["outputs"]["tau"][:, 0], np.sqrt(1.0 / 0.1) * heights, rtol=1e-9)
