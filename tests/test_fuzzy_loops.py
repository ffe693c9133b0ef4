"""Tests of the fuzzy (PI+D)^2 loop, the sampled hybrid loop and the fuzzy preset.

Independent truths: the torque coupling from the mass matrix, the rule base of
the fuzzy block written out literally, python-control's own poles of the
linear loop, the continuous hybrid loop, and closed-form offsets of the
incremental PI.  Measured numbers are asserted tightly with the value in the
test name or message, so a change of behaviour shows.
"""

import math
from dataclasses import replace

import control as ct
import numpy as np
import pytest

from flexctl import TABLE1, FlexibleLink, FuzzyPreset, augmented_pd, fuzzy_pid, paper_link, simulate_batch
from flexctl.controllers.presets import (
    PAPER_FUZZY,
    PAPER_FUZZY_DESIGN,
    FuzzyBlockGains,
    design_preset,
    vibration_sign,
)
from flexctl.loops import fuzzy_loop, hybrid_loop, sampled_hybrid_loop
from flexctl.sim.metrics import step_metrics, torque_alternation
from flexctl.sim.simulation import simulate
from flexctl.studies.tuning import hybrid_peak_torque, tune_fuzzy, vibration_design

DT = 1e-3
TF = 10.0


def F_ref(x, z, L):
    """The fuzzy block evaluated literally from its rule base (independent truth)."""
    px = min(max((x + L) / (2 * L), 0.0), 1.0)
    pz = min(max((z + L) / (2 * L), 0.0), 1.0)
    nx, nz = 1 - px, 1 - pz
    a, b = min(nx, nz), min(px, pz)
    c = min(1.0, min(nx, pz) + min(px, nz))
    return L * (b - a) / (a + b + c)


def out(resp, name):
    return np.asarray(resp.outputs)[list(resp.output_labels).index(name)]


def fuzzy_batch(link, hub=None, vib="paper", plant="nonlinear", tf=None):
    """One fuzzy-loop step response through simulate_batch("fuzzy") (equal to the interconnect:
    tests/test_batch.py), as ``fuzzy_loop(link, hub, vib, plant=plant)`` would give it;
    ``vib=None``: no vibration block (its output scalings K_uPI = K_uD = 0, so u_vib = 0)."""
    hub = PAPER_FUZZY.hub if hub is None else hub
    preset = FuzzyPreset(hub=hub, vib=PAPER_FUZZY.vib if vib in ("paper", None) else vib)
    params = {"vib_kupi": 0.0, "vib_kud": 0.0} if vib is None else {}
    res = simulate_batch("fuzzy", params, link=link, plant=plant, tf=TF if tf is None else tf, dt=DT,
                         preset=preset, outputs="all")
    return res.response(0)


@pytest.fixture(scope="module")
def table1():
    return FlexibleLink(TABLE1, 1)


@pytest.fixture(scope="module")
def paper():
    return paper_link()


@pytest.fixture(scope="module")
def fuzzy_table1(table1):
    """10 s, 1 ms step of the preset loop on the nonlinear Table 1 link (~5 s)."""
    return simulate(fuzzy_loop(table1), TF)


@pytest.fixture(scope="module")
def fuzzy_paper(paper):
    return simulate(fuzzy_loop(paper), TF)


@pytest.fixture(scope="module")
def hybrid_pair(table1):
    """Sampled (1 ms) and continuous hybrid loops, nonlinear Table 1, outputs every 1 ms."""
    return (simulate(sampled_hybrid_loop(table1, dt=DT), TF),
            simulate(hybrid_loop(table1), TF, dt=DT))


@pytest.fixture(scope="module")
def hub_only_table1(table1):
    return fuzzy_batch(table1, vib=None)


# --------------------------------------------------------------------------
# Sign, preset, linear design
# --------------------------------------------------------------------------
@pytest.mark.parametrize("which", ["table1", "paper"])
def test_vibration_sign_from_the_mass_matrix(which, request):
    link = request.getfixturevalue(which)
    M = link.mass_matrix()
    b1 = np.linalg.solve(M, [1.0, 0.0])[1]      # mode-1 response to a unit torque
    expected = int(np.sign(b1 * link.phi_tip[0]))
    assert b1 < 0 and link.phi_tip[0] > 0
    assert vibration_sign(link) == expected == -1


def test_preset_is_the_design_written_out(table1):
    made = design_preset(PAPER_FUZZY_DESIGN, table1, DT)
    for block in ("hub", "vib"):
        a, b = getattr(made, block), getattr(PAPER_FUZZY, block)
        for f in ("kp", "ki", "kd", "kupi", "kud", "L", "L_d", "dt"):
            assert getattr(a, f) == pytest.approx(getattr(b, f), rel=1e-9, abs=0), (block, f)
        assert a.u_max is b.u_max is None
    # The paper's four input scalings are kept.
    assert (PAPER_FUZZY.hub.kp, PAPER_FUZZY.hub.kd) == (4000.0, 800.0)
    assert (PAPER_FUZZY.vib.kp, PAPER_FUZZY.vib.kd) == (4000.0, 600.0)


def test_preset_equivalent_pid_by_hand(table1):
    J = 1.35 + 0.24 * 1.22**3 / 3 + 0.045 * 1.22**2   # M_theta_theta(0) of Table 1 by hand
    assert float(table1.rigid_inertia(None)) == pytest.approx(J, rel=1e-12)
    hub = PAPER_FUZZY.hub.equivalent()
    # omega_r = 4 rad/s, zeta = 1, T_i = 1 s: K_P = 16 J, K_D = 8 J, K_I = K_P / 1.
    assert hub.kp == pytest.approx(16 * J, rel=1e-9)
    assert hub.kd == pytest.approx(8 * J, rel=1e-9)
    assert hub.ki == pytest.approx(16 * J, rel=1e-9)
    vib = PAPER_FUZZY.vib.equivalent()
    assert (vib.kp, vib.ki, vib.kd) == pytest.approx((95.0, 0.0, 19.0), rel=1e-12)


def test_other_period_keeps_the_equivalent_pid(table1):
    g = PAPER_FUZZY.hub.at(2e-3)
    assert g.kupi == pytest.approx(2 * PAPER_FUZZY.hub.kupi)
    assert tuple(g.equivalent()) == pytest.approx(tuple(PAPER_FUZZY.hub.equivalent()))
    loop = fuzzy_loop(table1, dt=2e-3)
    assert loop.dt == 2e-3


def test_vibration_design_poles_match_python_control(table1):
    d = vibration_design(table1, 4.0)
    assert (d["vib_kp"], d["vib_kd"]) == (95.0, 19.0)
    # Independent: the same linear loop closed by python-control's feedback().
    J = float(table1.rigid_inertia(None))
    s = vibration_sign(table1)
    plant = table1.linear()

    def closed(gains):
        row = np.zeros((1, plant.noutputs))
        for name, g in zip(("theta", "theta_dot", "w_tip", "w_tip_dot"), gains, strict=True):
            row[0, plant.output_labels.index(name)] = g
        gain = ct.ss(np.zeros((0, 0)), np.zeros((0, row.shape[1])), np.zeros((1, 0)), row)
        return ct.feedback(plant, gain, sign=+1)     # tau = row @ y

    # omega_r = 4: K_P = 16 J, K_D = 8 J
    poles = np.sort_complex(ct.poles(closed([-16 * J, -8 * J, -s * 95.0, -s * 19.0])))
    assert np.allclose(poles, np.sort_complex(d["poles"]), atol=1e-9)
    zeta = -poles.real / np.abs(poles)
    assert zeta.min() == pytest.approx(d["zeta_min"], abs=1e-9)
    assert d["zeta_min"] > 0.90                       # measured 0.910
    # The derived sign is what makes it damp: flipped, the same gains are unstable.
    assert np.max(ct.poles(closed([-16 * J, -8 * J, s * 95.0, s * 19.0])).real) > 0


# --------------------------------------------------------------------------
# Signals
# --------------------------------------------------------------------------
def test_fuzzy_loop_signal_names_equal_hybrid_loop(table1, paper):
    for link in (table1, paper):
        loop = fuzzy_loop(link)
        ref = hybrid_loop(link, smc=None)
        assert loop.input_labels == ref.input_labels == ["theta_ref"]
        assert loop.output_labels == ref.output_labels
        for name in ("theta", "theta_dot", "w_tip", "w_tip_dot", "y_tip", "tau", "u_r", "u_f",
                     "delta_1", "delta_1_dot", "theta_error"):
            assert name in loop.output_labels
        assert loop.dt == DT and loop.vib_sign == -1 and loop.plant == "nonlinear"
        assert loop.spec.preset is PAPER_FUZZY
    for n in (2, 3):
        link = FlexibleLink(TABLE1, n)
        assert fuzzy_loop(link).output_labels == hybrid_loop(link, smc=None).output_labels


def test_tau_is_u_r_plus_u_f_sample_by_sample(fuzzy_table1):
    r = fuzzy_table1
    tau, ur, uf = out(r, "tau"), out(r, "u_r"), out(r, "u_f")
    assert np.max(np.abs(tau - (ur + uf))) <= 1e-12 * np.max(np.abs(tau))
    assert np.max(np.abs(uf)) > 0.1                   # the vibration block does act
    assert np.allclose(out(r, "theta_error"), 1.0 - out(r, "theta"), rtol=0, atol=1e-15)
    assert np.allclose(np.diff(r.time), DT)


def test_first_torque_is_the_clipped_proportional_jump(fuzzy_table1):
    """τ(0) = K_uPI F(K_i e, K_p e / T) with e(-T) = 0: the rule base by hand."""
    h = PAPER_FUZZY.hub
    expected = h.kupi * F_ref(h.ki * 1.0, h.kp * 1.0 / DT, h.L)
    assert expected == pytest.approx(h.kupi * (h.L + h.ki) / 2)   # z clipped to L, x < z
    assert out(fuzzy_table1, "tau")[0] == pytest.approx(expected, rel=1e-12)
    assert expected == pytest.approx(6.2990, abs=1e-4)


def test_sampled_hybrid_signal_names_and_sum(table1, hybrid_pair):
    sampled_r, _ = hybrid_pair
    loop = sampled_hybrid_loop(table1)
    ref = hybrid_loop(table1)
    assert loop.input_labels == ref.input_labels
    assert loop.output_labels == ref.output_labels
    assert loop.dt == DT and loop.law == "zero-offset" and loop.plant == "nonlinear"
    pd_only = sampled_hybrid_loop(table1, smc=None)
    assert pd_only.output_labels == hybrid_loop(table1, smc=None).output_labels
    tau = out(sampled_r, "tau")
    assert np.max(np.abs(tau - out(sampled_r, "u_r") - out(sampled_r, "u_f"))) <= 1e-12 * 10


# --------------------------------------------------------------------------
# Sampled hybrid against the continuous one
# --------------------------------------------------------------------------
def test_sampled_hybrid_matches_continuous_within_the_hold_error(hybrid_pair):
    """1 ms ZOH against the continuous loop: max |Δθ| = 7.6e-4 rad, max |Δw_tip| = 1.3e-4 m.

    The error is the hold's (about a T/2 delay): it halves with T
    (test_sampled_hybrid_error_is_first_order_in_T), so 1 ms gives < 1e-3 rad.
    """
    s, c = hybrid_pair
    assert np.array_equal(s.time, c.time)
    dtheta = np.max(np.abs(out(s, "theta") - out(c, "theta")))
    dw = np.max(np.abs(out(s, "w_tip") - out(c, "w_tip")))
    assert 5e-4 < dtheta < 1e-3, dtheta
    assert dw < 2e-4, dw
    ms, mc = step_metrics(s), step_metrics(c)
    assert abs(ms.settling_time - mc.settling_time) < 5e-3       # 4.1558 vs 4.1575 s
    assert abs(ms.overshoot - mc.overshoot) < 0.05                # 6.962 vs 6.956 %
    assert ms.residual_vibration == pytest.approx(mc.residual_vibration, rel=0.01)


@pytest.mark.slow
def test_sampled_hybrid_error_is_first_order_in_T(table1):
    """Halving T halves the difference from the continuous loop (measured ratio 2.16)."""
    errs = []
    for dt in (1e-3, 5e-4):
        s = simulate(sampled_hybrid_loop(table1, dt=dt, plant="linear"), TF)
        c = simulate(hybrid_loop(table1, plant="linear"), TF, dt=dt)
        errs.append(np.max(np.abs(out(s, "theta") - out(c, "theta"))))
    assert 1.8 < errs[0] / errs[1] < 2.5, errs


# --------------------------------------------------------------------------
# The vibration loop
# --------------------------------------------------------------------------
def test_vibration_loop_damps_and_flipped_sign_does_not(table1, fuzzy_table1, hub_only_table1):
    with_vib = step_metrics(fuzzy_table1).residual_vibration          # 1.22e-4 m
    hub_only = step_metrics(hub_only_table1).residual_vibration       # 9.84e-4 m (8.1x)
    flipped = step_metrics(simulate(fuzzy_loop(table1, vib_sign=+1), 5.0))
    assert with_vib < hub_only / 8, (with_vib, hub_only)
    assert flipped.residual_vibration > hub_only, (flipped.residual_vibration, hub_only)
    assert out(hub_only_table1, "u_f").max() == out(hub_only_table1, "u_f").min() == 0.0


def test_no_torque_alternation_with_linear_d_blocks(fuzzy_table1):
    alt = torque_alternation(fuzzy_table1)
    # One turn of tau (an extremum) is one sign change of its increments; the (-1)^n
    # mode gives one per sample (> 1000 with L_d = 300, below). Measured: 1.
    assert alt.sign_changes <= 1
    assert alt.amplitude < 3e-8            # 2.2e-8 N m measured (noise; L_d = 1e4 gives ~3e-6)


def test_nonlinear_d_block_leaves_an_alternating_torque(table1):
    """L_d = 300 < the D input (~740): the z = -1 mode of the D recursion shows."""
    hub = replace(PAPER_FUZZY.hub, L_d=300.0)
    r = fuzzy_batch(table1, hub=hub, plant="linear", tf=5.0)
    alt = torque_alternation(r)
    assert alt.sign_changes > 1000, alt
    assert alt.amplitude > 1e-3, alt


@pytest.mark.parametrize("ratio, e_ss", [(0.25, 0.5), (0.45, 0.1)],
                         ids=["L=z0/4->e_ss=0.5", "L=0.45z0->e_ss=0.1"])
def test_without_integral_the_clipped_jump_is_never_recovered(table1, ratio, e_ss):
    """ki = 0: u_PI sums increments, the first is clipped to K_uPI L/2, so e_ss = 1 - K_uPI L/(2 K_P)."""
    hub = replace(PAPER_FUZZY.hub, ki=0.0, L=ratio * 4000.0 / DT)
    predicted = 1.0 - hub.kupi * hub.L / 2 / hub.equivalent().kp
    assert predicted == pytest.approx(e_ss, abs=1e-12)
    m = step_metrics(fuzzy_batch(table1, hub=hub, vib=None, plant="linear"))
    assert m.steady_state_error == pytest.approx(e_ss, abs=2e-3)   # 0.5004, 0.1007 measured


# --------------------------------------------------------------------------
# Step responses (measured values)
# --------------------------------------------------------------------------
MEASURED = {
    # settling 2 %, overshoot %, final error rad, peak |tau| N m, mean |tau| N m, residual m
    "table1": (3.18368, 5.60173, 2.8218e-6, 6.29898, 0.316129, 1.2185e-4),
    "paper": (3.03946, 5.97150, 3.5229e-7, 6.29898, 0.333121, 1.8716e-4),
}


@pytest.mark.parametrize("which", ["table1", "paper"],
                         ids=["table1-settles-3.184s-error-2.8e-6rad",
                              "paper_link-settles-3.039s-error-3.5e-7rad"])
def test_fuzzy_step_metrics_equal_the_measured_values(which, request):
    resp = request.getfixturevalue(f"fuzzy_{which}")
    m = step_metrics(resp)
    ts, os_, ess, peak, mean, res = MEASURED[which]
    for v in (m.settling_time, m.overshoot, m.steady_state_error, m.peak_torque, m.mean_torque,
              m.residual_vibration, m.itae):
        assert np.isfinite(v)
    assert m.settling_time == pytest.approx(ts, abs=1e-3), f"settling {m.settling_time} s, was {ts}"
    assert m.overshoot == pytest.approx(os_, abs=1e-3), f"overshoot {m.overshoot} %, was {os_}"
    assert m.steady_state_error == pytest.approx(ess, abs=1e-7), m.steady_state_error
    assert m.peak_torque == pytest.approx(peak, abs=1e-4)
    assert m.mean_torque == pytest.approx(mean, abs=1e-5)
    assert m.residual_vibration == pytest.approx(res, rel=1e-3)
    # Not the paper's numbers (4.7 s, 0.1 rad): see the report.
    assert abs(m.steady_state_error) < 1e-4


def test_linear_plant_gives_nearly_the_same_step(table1, fuzzy_table1):
    lin = step_metrics(fuzzy_batch(table1, plant="linear"))
    non = step_metrics(fuzzy_table1)
    assert lin.settling_time == pytest.approx(non.settling_time, abs=5e-3)   # 3.8433 vs 3.8417
    assert lin.itae == pytest.approx(non.itae, rel=1e-3)


# --------------------------------------------------------------------------
# Tuning
# --------------------------------------------------------------------------
def test_small_tuning_grid_picks_the_preset_and_prunes_by_first_torque(table1):
    res = tune_fuzzy(table1, omegas=(4.0,), integral_times=(1.0,), L_ratios=(1 / 8, 1 / 4),
                     L_vibs=(4000.0, 1.0e6), vib_integral_times=(math.inf, 8.0))
    assert res.design == PAPER_FUZZY_DESIGN
    assert res.score == pytest.approx(1.07629, abs=1e-4)
    pruned = [r for r in res.rows if r.get("L_ratio") == 0.25]
    assert len(pruned) == 1 and not pruned[0]["feasible"] and "score" not in pruned[0]
    h = design_preset(replace(PAPER_FUZZY_DESIGN, L_ratio=0.25), table1).hub
    assert pruned[0]["first_torque"] == pytest.approx(h.kupi * (h.L + h.ki) / 2, rel=1e-12)
    # > the default cap: the hybrid's peak torque M_theta_theta(0) K_P = 7.811 N m
    assert pruned[0]["first_torque"] == pytest.approx(12.548, abs=1e-3)
    cap = hybrid_peak_torque(table1)
    assert cap == pytest.approx((1.35 + 0.24 * 1.22**3 / 3 + 0.045 * 1.22**2) * 5.0, rel=1e-12)
    assert all(r["peak_torque"] <= cap for r in res.rows if r["feasible"])
    # the vibration integral was tried and measured worse (FuzzyPreset's stage-2 table)
    with_int = [r for r in res.rows if r.get("vib_integral_time") == 8.0]
    assert with_int and all(r["score"] > res.score for r in with_int)


@pytest.mark.slow
def test_full_tuning_reproduces_the_preset():
    res = tune_fuzzy()
    assert res.design == PAPER_FUZZY_DESIGN
    assert res.score == pytest.approx(1.07629, abs=1e-4)
    simulated = [r for r in res.rows if "score" in r]
    assert (len(res.rows), len(simulated)) == (131, 67)
    ranked = sorted(simulated, key=lambda r: r["score"])
    assert [round(r["score"], 3) for r in ranked[:4]] == [1.076, 1.082, 1.096, 1.098]


# --------------------------------------------------------------------------
# Bad input
# --------------------------------------------------------------------------
@pytest.mark.parametrize("kw, match", [
    ({"dt": 0.0}, "dt must be positive"),
    ({"dt": -1e-3}, "dt must be positive"),
    ({"dt": float("nan")}, "dt must be finite"),
    ({"plant": "rigid"}, "plant must be one of"),
    ({"vib_sign": 0}, "vib_sign must be"),
])
def test_fuzzy_loop_bad_input(table1, kw, match):
    with pytest.raises(ValueError, match=match):
        fuzzy_loop(table1, **kw)


@pytest.mark.parametrize("kw, match", [
    ({"kp": float("nan")}, "kp must be finite"),
    ({"kupi": float("inf")}, "kupi must be finite"),
    ({"L": 0.0}, "L must be positive"),
    ({"ki": -1.0}, "ki must be non-negative"),
    ({"ki": float("nan")}, "ki must be finite"),
])
def test_non_finite_gains_rejected(kw, match):
    base = dict(kp=4000.0, ki=2000.0, kd=800.0, kupi=1e-5, kud=0.05, L=1e6, L_d=1e6)
    base.update(kw)
    with pytest.raises(ValueError, match=match):
        FuzzyBlockGains(**base)
    if "ki" not in kw or kw["ki"] != -1.0:
        args = {k: base[k] for k in ("kp", "ki", "kd", "kupi", "kud", "L")}
        with pytest.raises(ValueError):
            fuzzy_pid(**args, dt=DT)


def test_bad_blocks(table1):
    other_dt = fuzzy_pid(4000, 0, 800, 1e-5, 0.05, 1e6, 2e-3, name="hub")
    with pytest.raises(ValueError, match="period dt"):
        fuzzy_loop(table1, hub=other_dt)
    cont = ct.ss([], [], [], [[1.0, -1.0]], inputs=["r", "y"], outputs=["u"], name="hub")
    with pytest.raises(ValueError, match="discrete-time"):
        fuzzy_loop(table1, hub=cont)
    three = ct.nlsys(None, lambda t, x, u, p: u[:1], inputs=3, outputs=1, dt=DT, name="hub")
    with pytest.raises(ValueError, match="2 inputs"):
        fuzzy_loop(table1, hub=three)
    with pytest.raises(TypeError, match="fuzzy_pid"):
        fuzzy_loop(table1, hub="hub")
    same = PAPER_FUZZY.vib.block(name="hub", inputs=("a", "b"), outputs="c")
    with pytest.raises(ValueError, match="distinct names"):
        fuzzy_loop(table1, vib=same)
    with pytest.raises(TypeError, match="FlexibleLink"):
        fuzzy_loop("link")


def test_sampled_hybrid_bad_input(table1):
    with pytest.raises(ValueError, match="dt must be positive"):
        sampled_hybrid_loop(table1, dt=0.0)
    with pytest.raises(ValueError, match="plant must be one of"):
        sampled_hybrid_loop(table1, plant="rigid")
    from flexctl.controllers.hybrid import augmented_pd
    from flexctl.sampling import sampled
    with pytest.raises(ValueError, match="continuous-time"):
        sampled_hybrid_loop(table1, pd=sampled(augmented_pd(table1), DT, name="pd"))


def test_tuning_bad_input(table1):
    with pytest.raises(ValueError, match="No candidate"):
        tune_fuzzy(table1, tau_cap=0.1)           # every first-sample torque is above it
    with pytest.raises(ValueError, match="tau_cap must be positive"):
        tune_fuzzy(table1, tau_cap=-1.0)


def test_linear_plant_loop_equals_the_hand_iterated_sampled_loop(table1):
    """fuzzy_loop(plant="linear") (its link a discrete StateSpace since issue 21) against the loop
    iterated by hand: the link by e^(A T) and ∫e^(As)ds B from scipy.linalg.expm, the blocks by
    their own callbacks, τ(nT) = u_r + s·u_vib held over the period."""
    import scipy.linalg

    dt = 1e-3
    loop = fuzzy_loop(table1, plant="linear", dt=dt)
    link_d, hub, vib = loop.spec.blocks
    assert isinstance(link_d, ct.StateSpace) and link_d.dt == dt
    lin = table1.linear()
    A, B, C = np.asarray(lin.A), np.asarray(lin.B), np.asarray(lin.C)
    n = A.shape[0]
    E = scipy.linalg.expm(np.block([[A, B], [np.zeros((1, n + 1))]]) * dt)
    Ad, Bd = E[:n, :n], E[:n, n:]
    s = loop.spec.vib_sign
    i_w = lin.output_labels.index("w_tip")
    N = 800
    t = np.arange(N) * dt
    x, xh, xv = np.zeros(n), np.zeros(hub.nstates), np.zeros(vib.nstates)
    theta, tau = np.empty(N), np.empty(N)
    for k in range(N):
        y = C @ x
        uh, uv = np.array([1.0, y[0]]), np.array([0.0, y[i_w]])
        tau[k] = hub.outfcn(t[k], xh, uh, {})[0] + s * vib.outfcn(t[k], xv, uv, {})[0]
        theta[k] = y[0]
        xh, xv = hub.updfcn(t[k], xh, uh, {}), vib.updfcn(t[k], xv, uv, {})
        x = Ad @ x + Bd[:, 0] * tau[k]
    res = ct.input_output_response(loop, t, np.ones_like(t))
    out = list(loop.output_labels)
    np.testing.assert_allclose(res.outputs[out.index("theta")], theta, rtol=0, atol=1e-9)
    np.testing.assert_allclose(res.outputs[out.index("tau")], tau, rtol=0, atol=1e-9 * np.abs(tau).max())
    assert np.abs(theta).max() > 0.1                   # it moved


def test_sampled_all_statespace_loop_is_a_statespace(table1):
    """plant="linear", smc=None and a StateSpace pd: the sampled hybrid loop is a discrete
    StateSpace whose A is A_d + B_d D_pd C (the PD on θ, θ̇ closing the exactly sampled link)."""
    import scipy.linalg

    pd = augmented_pd(table1, nonlinear=False)
    pd_ss = ct.linearize(pd, [], np.zeros(pd.ninputs), name="pd", inputs=pd.input_labels,
                         outputs=pd.output_labels)
    dt = 2e-3
    loop = sampled_hybrid_loop(table1, pd=pd_ss, smc=None, plant="linear", dt=dt)
    assert isinstance(loop, ct.StateSpace) and loop.dt == dt
    lin = table1.linear()
    A, B, C = np.asarray(lin.A), np.asarray(lin.B), np.asarray(lin.C)
    n = A.shape[0]
    E = scipy.linalg.expm(np.block([[A, B], [np.zeros((1, n + 1))]]) * dt)
    Ad, Bd = E[:n, :n], E[:n, n:]
    D = np.asarray(pd_ss.D)                                  # [theta_ref, theta, theta_dot] -> u_r
    rows = [lin.output_labels.index(s) for s in ("theta", "theta_dot")]
    A_cl = Ad + Bd @ D[:, 1:] @ C[rows]
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(loop.A)),
                               np.sort_complex(np.linalg.eigvals(A_cl)), rtol=1e-9, atol=1e-12)
    assert np.all(np.abs(np.linalg.eigvals(loop.A)) < 1)     # stable under the PD
