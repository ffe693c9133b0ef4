"""Issue 10: the readings that reproduce the paper, checked against independent truths.

- the modal-force reading (u_f as a generalized force on the modal equation) reproduces the
  paper's hybrid figures on its printed model; the physical hub motor does not;
- the literal law's final offset has a closed form (``predicted_offset``), checked against long
  simulations; the saturated law's is K_s/(M_r K_P);
- the modal input enters the energy balance as f·δ̇ and the linear model as M⁻¹;
- the new laws by hand; the settling bands against closed forms.
"""

import math

import control as ct
import numpy as np
import pytest

from flexctl import TABLE1, FlexibleLink, paper_link, simulate, simulate_batch
from flexctl.analysis.offset import predicted_offset
from flexctl.controllers.hybrid import pi_smc, pi_smc_torque
from flexctl.loops import hybrid_loop
from flexctl.sim.metrics import step_metrics
from flexctl.studies.tuning import hybrid_peak_torque
from flexctl.vocabulary import LAW_DESCRIPTIONS, SMC_LAWS

KP = KD = 5.0


def _rigid_error(t):
    """e(t) of ë + K_D ė + K_P e = 0, e(0) = 1, ė(0) = 0 (K_P = K_D = 5): the PD's rigid design."""
    r1, r2 = (-5 + math.sqrt(5)) / 2, (-5 - math.sqrt(5)) / 2      # −1.382, −3.618
    return (r2 * math.exp(r1 * t) - r1 * math.exp(r2 * t)) / (r2 - r1)


def _theta(resp):
    return np.asarray(resp.outputs[resp.output_labels.index("theta")])


@pytest.fixture(scope="module")
def modal_paper():
    link = paper_link()
    loop = hybrid_loop(link, smc=pi_smc(link, law="paper", actuation="modal"), actuation="modal")
    return simulate(loop, tf=10.0)


# ------------------------------------------------------------------ the modal reading
def test_modal_reading_reproduces_the_paper_hybrid(modal_paper):
    m2 = step_metrics(modal_paper, band=0.02)
    m5 = step_metrics(modal_paper, band=0.05)
    assert abs(m5.settling_time - 2.5) < 0.1                  # 2.515 s: the paper's "2.5 s"
    assert m5.settling_time == pytest.approx(m2.settling_time_5pct, abs=1e-12)
    assert abs(m2.settling_time - 3.18) < 0.02                 # the paper's "about 3 s" at 2 %
    assert m2.overshoot < 0.5 and m2.undershoot < 0.5         # 0 % measured
    # Deviation from the "|e(5 s)| < 1e-3": the rigid PD design itself still has
    # e(5 s) = 1.6146e-3 rad (closed form below), so no reading can meet it; the modal
    # reading follows the rigid design to 1e-5 and is below 1e-3 from 5.35 s on.
    t = np.asarray(modal_paper.time)
    e = 1.0 - _theta(modal_paper)
    k5 = int(np.argmin(abs(t - 5.0)))
    assert _rigid_error(5.0) == pytest.approx(1.6146e-3, abs=1e-7)
    assert e[k5] == pytest.approx(_rigid_error(5.0), abs=1e-5)
    assert np.all(np.abs(e[t >= 5.4]) < 1e-3)
    assert abs(m2.steady_state_error) < 1e-5                  # ~1.6e-6 rad at 10 s
    assert m2.residual_vibration < 1e-5                       # ~0.002 mm


def test_modal_reading_tracks_the_rigid_design(modal_paper):
    # With u_f on δ the SMC does not feed back into the hub: θ follows ë + 5ė + 5e = 0.
    t = np.asarray(modal_paper.time)
    e = 1.0 - _theta(modal_paper)
    ref = np.array([_rigid_error(x) for x in t])
    assert np.max(np.abs(e - ref)) < 2e-4                      # 6.5e-5 rad measured


@pytest.mark.parametrize("law", ["paper", "paper-saturated", "no-integral", "zero-offset"])
def test_hub_actuation_does_not_reproduce_it(law):
    """Negative test: with one hub motor (τ = u_r + u_f) no law meets all three criteria."""
    link = paper_link()
    resp = simulate(hybrid_loop(link, smc=pi_smc(link, law=law)), tf=10.0)
    m5 = step_metrics(resp, band=0.05)
    e5 = abs(1.0 - _theta(resp)[int(np.argmin(abs(resp.time - 5.0)))])
    met = (abs(m5.settling_time - 2.5) < 0.1 if math.isfinite(m5.settling_time) else False,
           m5.overshoot < 0.5, e5 < abs(_rigid_error(5.0)) + 1e-4)
    assert not all(met), (law, m5.settling_time, m5.overshoot, e5)


def test_modal_loop_is_labelled_not_realizable():
    link = paper_link()
    loop = hybrid_loop(link, actuation="modal")
    assert loop.spec.actuation == "modal"
    assert "f_delta_1" in loop.output_labels
    assert "not physically realizable" in hybrid_loop.__doc__
    assert "not physically realizable" in pi_smc.__doc__.replace("\n        ", " ")
    with pytest.raises(ValueError, match="actuation"):
        hybrid_loop(link, actuation="tip")
    with pytest.raises(ValueError, match="modal forces"):
        hybrid_loop(link, smc=pi_smc(link), actuation="modal")    # an smc without f_delta_1


def test_batch_modal_and_new_laws_agree_with_python_control():
    link = paper_link()
    cases = [("paper", "modal", 1e-6), ("no-integral", "hub", 1e-5), ("paper-saturated", "hub", 2e-3)]
    res = {act: simulate_batch("hybrid", law=[c[0] for c in cases if c[1] == act], link=link,
                               actuation=act, outputs="all") for act in ("hub", "modal")}
    for law, act, tol in cases:
        b = res[act]
        i = [c[0] for c in cases if c[1] == act].index(law)
        r = simulate(hybrid_loop(link, smc=pi_smc(link, law=law, actuation=act), actuation=act), 10.0)
        assert list(b.output_labels) == list(r.output_labels)
        assert np.max(np.abs(b.outputs["theta"][i] - _theta(r))) <= tol, (law, act)


# ------------------------------------------------------------------ the literal law's offset
@pytest.mark.parametrize("which", ["consistent", "paper"])
@pytest.mark.parametrize("law", ["paper", "paper-saturated"])
def test_predicted_offset_equals_a_long_simulation(which, law):
    link = FlexibleLink(TABLE1, 1) if which == "consistent" else paper_link()
    resp = simulate(hybrid_loop(link, smc=pi_smc(link, law=law), plant="linear"), tf=200.0)
    pred = predicted_offset(resp, link, law=law)
    final = float(resp.outputs[resp.output_labels.index("theta_error")][-1])
    assert pred.theta_error == pytest.approx(final, abs=1e-6)  # linear plant: exact (≈1e-10)
    assert pred.entry_time < 1.0                               # last entry during the transient
    cap = 4.0 / (float(link.rigid_inertia(None)) * KP)         # K_s / (M_r K_P) = 0.512 rad
    if law == "paper-saturated":
        assert abs(final) == pytest.approx(cap, abs=1e-3)
        assert abs(pred.theta_error) == pytest.approx(cap, abs=1e-12)
    else:
        assert abs(final) > cap                                # 1.924 (paper), 1.344 (consistent)


@pytest.mark.slow
@pytest.mark.parametrize("which", ["consistent", "paper"])
def test_predicted_offset_on_the_nonlinear_plant(which):
    """The centrifugal term makes Q drift while the hub moves: measured 1.2e-3 / 4.3e-4 rad."""
    link = FlexibleLink(TABLE1, 1) if which == "consistent" else paper_link()
    resp = simulate(hybrid_loop(link, smc=pi_smc(link, law="paper")), tf=200.0)
    final = float(resp.outputs[resp.output_labels.index("theta_error")][-1])
    assert predicted_offset(resp, link).theta_error == pytest.approx(final, abs=2e-3)


def test_predicted_offset_from_outputs_alone_equals_from_states():
    link = paper_link()
    resp = simulate(hybrid_loop(link, smc=pi_smc(link, law="paper"), plant="linear"), tf=20.0)
    a = predicted_offset(resp, link)
    stripped = ct.TimeResponseData(resp.time, resp.outputs, None, resp.inputs,
                                   output_labels=resp.output_labels, issiso=False)
    b = predicted_offset(stripped, link)
    assert a.theta_error == pytest.approx(b.theta_error, abs=1e-9)


def test_predicted_offset_rejects_what_it_cannot_predict():
    link = paper_link()
    resp = simulate(hybrid_loop(link, smc=pi_smc(link, law="paper")), tf=0.1)   # still outside
    with pytest.raises(ValueError, match="outside the boundary layer"):
        predicted_offset(resp, link)
    with pytest.raises(ValueError, match="law"):
        predicted_offset(resp, link, law="sign")


# ------------------------------------------------------------------ the model's modal input
@pytest.mark.parametrize("make", [lambda: FlexibleLink(TABLE1, 2), paper_link])
def test_modal_input_is_m_inverse_in_the_linear_model(make):
    link = make()
    lin = link.linear(actuation="modal")
    n = link.n_modes
    assert lin.input_labels == ["tau"] + [f"f_delta_{i + 1}" for i in range(n)]
    Minv = np.linalg.inv(link.mass_matrix())
    np.testing.assert_allclose(np.asarray(lin.B)[n + 1:], Minv, rtol=1e-12, atol=1e-14)
    # and python-control's linearization of the nonlinear system agrees
    nl = ct.linearize(link.nonlinear(actuation="modal"), np.zeros(2 * (n + 1)), np.zeros(n + 1))
    np.testing.assert_allclose(np.asarray(nl.B), np.asarray(lin.B), atol=1e-12)
    assert link.linear().input_labels == ["tau"]              # the default is the physical hub


def test_power_balance_with_a_modal_force():
    """dE/dt = τ θ̇ + f·δ̇ − q̇ᵀDq̇ on the nonlinear model, at random states and inputs.

    E is test_model's independent energy (from the beam integrals, not the model's
    matrices), differentiated along ẋ by complex step.
    """
    from test_model import Energy

    link = FlexibleLink(TABLE1, 3)
    E = Energy(link)
    rng = np.random.default_rng(3)
    nq = 4
    for _ in range(20):
        x = rng.normal(size=2 * nq) * np.array([3, 0.05, 0.01, 0.002, 4, 1.0, 1.0, 1.0])
        tau, f = rng.normal(), rng.normal(size=3)
        xdot = link.state_derivative(x, tau, force=f)
        h = 1e-30
        dEdt = E.total(x + 1j * h * xdot).imag / h
        qd = x[nq:]
        power = tau * qd[0] + f @ qd[1:] - link.params.damping * np.sum(qd[1:] ** 2)
        scale = (abs(tau * qd[0]) + abs(f @ qd[1:]) + link.params.damping * np.sum(qd[1:] ** 2)
                 + 2.0 * np.abs(qd).max() * np.abs(xdot[nq:]).max())
        assert abs(dEdt - power) <= 1e-10 * scale + 1e-14
        # without the force the balance is off by exactly f·δ̇ (the force does enter)
        assert abs(E.total(x + 1j * h * link.state_derivative(x, tau)).imag / h
                   - (power - f @ qd[1:])) <= 1e-10 * scale + 1e-14


# ------------------------------------------------------------------ the laws by hand
def test_new_laws_by_hand():
    # σ = 0.5, I = 0.1, K_I = 10, K_s = 4, s = −1: ρ = 0.5 + 1 = 1.5
    assert pi_smc_torque(0.5, 0.1, 10.0, 4.0, -1.0, "paper") == pytest.approx(6.0)
    assert pi_smc_torque(0.5, 0.1, 10.0, 4.0, -1.0, "paper-saturated") == pytest.approx(4.0)
    assert pi_smc_torque(0.5, 0.1, 10.0, 4.0, -1.0, "no-integral") == pytest.approx(2.0)
    assert pi_smc_torque(-3.0, 0.1, 10.0, 4.0, -1.0, "no-integral") == pytest.approx(-4.0)
    # arrays: per-element saturation (the batch's mixed laws)
    out = pi_smc_torque(np.array([0.5, 0.5]), np.array([0.1, 0.1]), 10.0, 4.0, -1.0, "paper",
                        saturate=np.array([False, True]))
    np.testing.assert_allclose(out, [6.0, 4.0])
    assert set(LAW_DESCRIPTIONS) == set(SMC_LAWS)
    assert "flexctl" in LAW_DESCRIPTIONS["zero-offset"]


def test_new_laws_as_io_systems():
    link = paper_link()
    sat = pi_smc(link, law="paper-saturated")
    assert sat.state_labels == ["integral_1"]
    # δ = 0.001, δ̇ = 0.002 → σ = 0.12; I = 0.5: ρ = 0.12 + 5 → clipped to 1; s = −1: u_f = 4
    assert sat.output(0.0, [0.5], [0.001, 0.002])[0] == pytest.approx(4.0)
    noint = pi_smc(link, law="no-integral")
    assert noint.nstates == 0
    assert noint.output(0.0, [], [0.001, 0.002])[0] == pytest.approx(4 * 0.12)
    modal = pi_smc(link, law="paper", actuation="modal")
    y = modal.output(0.0, [0.0], [0.001, 0.002])
    assert modal.output_labels == ["u_f", "f_delta_1", "sigma_1"]
    assert y[1] == pytest.approx(-4 * 0.12) and y[0] == y[1]   # no coupling sign: −K_s ρ


def test_hybrid_peak_torque_is_the_hybrids_first_sample():
    for link in (FlexibleLink(TABLE1, 1), paper_link()):
        peak = hybrid_peak_torque(link)
        assert peak == pytest.approx(float(link.mass_matrix()[0, 0]) * KP, rel=1e-12)
        res = simulate_batch("hybrid", law=["paper", "no-integral", "zero-offset"], link=link, tf=5.0)
        assert np.allclose(res.metrics["peak_torque"], peak, rtol=1e-12)


# ------------------------------------------------------------------ settling bands
def test_settling_bands_against_closed_forms():
    t = np.linspace(0.0, 10.0, 20001)
    y = 1.0 - np.exp(-t)
    resp = ct.TimeResponseData(t, y, output_labels=["theta"], issiso=True)
    m = step_metrics(resp)
    assert m.settling_time_2pct == pytest.approx(math.log(50), abs=1e-6)
    assert m.settling_time_5pct == pytest.approx(math.log(20), abs=1e-6)
    # about the final value: an offset response 0.9(1 − e^{−t}) settles about 0.9(1 − e^{−10})
    y2 = 0.9 * (1.0 - np.exp(-t))
    m2 = step_metrics(ct.TimeResponseData(t, y2, output_labels=["theta"], issiso=True))
    yf = 0.9 * (1 - math.exp(-10))
    # |y − yf| = 0.9 (e^{−t} − e^{−10}) = band·yf
    for band, field in ((0.02, "settling_time_final_2pct"), (0.05, "settling_time_final_5pct")):
        expected = -math.log(band * yf / 0.9 + math.exp(-10))
        assert getattr(m2, field) == pytest.approx(expected, abs=1e-6)
    assert math.isnan(m2.settling_time_2pct)                  # 10 % below the reference
