"""simulate(): grids, solver choice, discrete loops, failure detection.

Independent truths: closed-form responses of small loops built here
(first-order lag, undamped oscillator, first-order difference equation),
the fourth-order convergence of classical RK4, and blow-ups known in closed
form (ẋ = x, ẋ = 1 + x²).
"""

import math

import control as ct
import numpy as np
import pytest

from flexctl.controllers.hybrid import pi_smc
from flexctl.loops import LoopSpec, hybrid_loop
from flexctl.plant.model import FlexibleLink
from flexctl.plant.params import TABLE1
from flexctl.sim.simulation import FIXED_STEP, OUTPUT_STEP, SimulationError, simulate


def _lag(a=2.0, name="lag"):
    """ẋ = a (r − x), y = x: step response 1 − e^{−a t}."""
    return ct.nlsys(lambda t, x, u, p: a * (u - x), lambda t, x, u, p: x,
                    inputs=["theta_ref"], outputs=["theta"], states=["x"], name=name)


def _oscillator(w=10.0):
    """ẍ = −ω² (x − r): step response 1 − cos ω t (undamped)."""
    return ct.nlsys(lambda t, x, u, p: [x[1], -w * w * (x[0] - u[0])],
                    lambda t, x, u, p: x[:1], inputs=["theta_ref"], outputs=["theta"],
                    states=["x", "v"], name="osc")


# ------------------------------------------------------------------ validation
@pytest.mark.parametrize("tf", [0.0, -1.0, math.inf, math.nan])
def test_bad_tf(tf):
    with pytest.raises(ValueError, match="tf"):
        simulate(_lag(), tf=tf)


@pytest.mark.parametrize("ref", [math.inf, -math.inf, math.nan])
def test_reference_not_finite(ref):
    with pytest.raises(ValueError, match="reference"):
        simulate(_lag(), reference=ref)


@pytest.mark.parametrize("kw, name", [
    ({"dt": 0.0}, "dt"), ({"dt": 20.0}, "dt"), ({"solver": "euler"}, "solver"),
    ({"step_time": 10.0}, "step_time"), ({"step_time": -1.0}, "step_time"),
    ({"input_name": "tau"}, "input_name"), ({"initial_state": [0.0, 1.0]}, "initial_state"),
    ({"rtol": 0.0}, "rtol"), ({"solver": "fixed-step", "step": -1e-3}, "step"),
])
def test_bad_options(kw, name):
    with pytest.raises(ValueError, match=name):
        simulate(_lag(), **kw)


def test_not_a_system():
    with pytest.raises(TypeError, match="loop"):
        simulate("loop")


def test_several_inputs_need_input_name():
    sys = ct.nlsys(lambda t, x, u, p: u[0] - x, lambda t, x, u, p: x, inputs=["a", "b"],
                   outputs=["theta"], states=1)
    with pytest.raises(ValueError, match="input_name"):
        simulate(sys)
    resp = simulate(sys, tf=1.0, input_name="a")
    assert resp.inputs[1].max() == 0.0 and resp.inputs[0].min() == 1.0


# ------------------------------------------------------------- continuous time
def test_adaptive_grid_and_accuracy():
    resp = simulate(_lag(), tf=5.0, reference=0.5)
    t = resp.time
    assert len(t) == round(5.0 / OUTPUT_STEP) + 1 and t[-1] == 5.0
    assert resp.solver == {"solver": "adaptive", "method": "RK45", "rtol": 1e-6, "atol": 1e-8}
    np.testing.assert_allclose(resp.outputs, 0.5 * (1 - np.exp(-2 * t)), atol=1e-6)


def test_step_time_on_the_grid():
    resp = simulate(_lag(), tf=3.0, step_time=1.0)
    t, y = resp.time, resp.outputs
    # u = 0 up to the sample before 1 s, ramping to 1 over the last interval (linear
    # interpolation); only the solver's dense output leaks a trace into t < 1 s.
    assert np.abs(y[t <= 1.0 - 1e-9]).max() < 1e-6
    assert resp.inputs[t < 1.0 - 1e-9].max() == 0.0 and resp.inputs[t >= 1.0].min() == 1.0
    # After the ramp over [1 − h, 1]: the lag's exact response to that ramp-step,
    # (ρ(t − t₁) − ρ(t − 1))/h with the ramp response ρ(s) = s − (1 − e^{−2s})/2.
    h = t[1] - t[0]
    late = t >= 1.0

    def rho(s):
        return s - (1 - np.exp(-2 * s)) / 2

    exact = (rho(t[late] - (1.0 - h)) - rho(t[late] - 1.0)) / h
    np.testing.assert_allclose(y[late], exact, atol=1e-6)


def test_fixed_step_rk4_is_fourth_order():
    t_err = []
    for h in (1e-2, 5e-3):
        resp = simulate(_oscillator(), tf=2.0, dt=1e-2, solver="fixed-step", step=h)
        assert resp.solver == {"solver": "fixed-step", "method": "RK4", "step": h}
        exact = 1 - np.cos(10.0 * resp.time)
        t_err.append(np.abs(resp.outputs - exact).max())
    assert t_err[1] < 1e-6
    assert t_err[0] / t_err[1] == pytest.approx(16.0, rel=0.1)


def test_fixed_step_fits_output_step():
    resp = simulate(_lag(), tf=1.0, dt=0.01, solver="fixed-step", step=0.003)
    assert resp.solver["step"] == pytest.approx(0.0025)  # 4 steps per 10 ms sample


def test_loop_metadata_selects_solver():
    loop = _lag()
    assert simulate(loop, tf=0.1).solver["solver"] == "adaptive"        # a foreign loop: no spec
    loop.spec = LoopSpec(kind="hybrid", link=FlexibleLink(TABLE1, 1), solver="fixed-step")
    assert simulate(loop, tf=0.1).solver["solver"] == "fixed-step"
    assert simulate(loop, tf=0.1, solver="adaptive").solver["solver"] == "adaptive"


def test_sign_law_loop_step_follows_fastest_mode():
    link = FlexibleLink(TABLE1, 3)  # highest mode 255.9 rad/s: 0.5/255.9 = 1.95 ms < 5 ms
    resp = simulate(hybrid_loop(link, smc=pi_smc(link, law="sign")), tf=0.02)
    assert resp.solver["solver"] == "fixed-step"
    assert resp.solver["step"] == pytest.approx(OUTPUT_STEP / 3)   # 3 steps per 5 ms sample
    assert FIXED_STEP == 5e-3


def test_statespace_loop_is_exact():
    sys = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]], inputs=["theta_ref"],
                outputs=["theta"])
    resp = simulate(sys, tf=4.0)
    assert resp.solver["solver"] == "lti-exact"
    np.testing.assert_allclose(resp.outputs, 1 - np.exp(-resp.time), atol=1e-12)


def test_params_reach_the_plant():
    link = FlexibleLink(TABLE1, 1)
    loop = hybrid_loop(link, smc=None)
    base = simulate(loop, tf=2.0, dt=0.01)
    damped = simulate(loop, tf=2.0, dt=0.01, params={"link_damping": 5.0})
    w0, w1 = base.outputs["w_tip"], damped.outputs["w_tip"]
    late = base.time > 1.0
    assert np.abs(w1[late]).max() < 0.5 * np.abs(w0[late]).max()


def test_initial_state():
    resp = simulate(_lag(), tf=2.0, reference=0.0, initial_state=[1.0])
    np.testing.assert_allclose(resp.outputs, np.exp(-2 * resp.time), atol=1e-6)


# --------------------------------------------------------------- discrete time
def _discrete_lag(a=0.99, dt=1e-3):
    return ct.nlsys(lambda t, x, u, p: a * x + (1 - a) * u, lambda t, x, u, p: x,
                    inputs=["theta_ref"], outputs=["theta"], states=1, dt=dt, name="dlag")


def test_discrete_loop_grid_and_values():
    resp = simulate(_discrete_lag(), tf=0.5)
    t = resp.time
    np.testing.assert_allclose(t, np.arange(0, 0.5 + 0.5e-3, 1e-3))
    assert len(t) == 501
    k = np.arange(len(t))
    np.testing.assert_allclose(resp.outputs, 1 - 0.99**k, atol=1e-12)
    assert resp.solver == {"solver": "discrete", "dt": 1e-3}


def test_discrete_dt_must_match():
    with pytest.raises(ValueError, match="dt"):
        simulate(_discrete_lag(), tf=0.1, dt=2e-3)
    unspecified = ct.nlsys(lambda t, x, u, p: x, lambda t, x, u, p: x, inputs=["theta_ref"],
                           outputs=["theta"], states=1, dt=True)
    with pytest.raises(ValueError, match="dt"):
        simulate(unspecified, tf=0.1)


def test_discrete_divergence():
    with pytest.raises(SimulationError, match="diverged"):
        simulate(_discrete_lag(a=1.1), tf=0.5)  # 1.1^500 ≈ 5e20


# ------------------------------------------------------------------- failures
@pytest.mark.parametrize("solver", ["adaptive", "fixed-step"])
def test_exponential_divergence(solver):
    unstable = ct.nlsys(lambda t, x, u, p: x + u, lambda t, x, u, p: x, inputs=["theta_ref"],
                        outputs=["theta"], states=1)
    with pytest.raises(SimulationError, match="diverged"):
        simulate(unstable, tf=20.0, dt=0.05, solver=solver)  # e^20 ≈ 5e8 > 1e6


def test_finite_time_blow_up():
    # ẋ = r + x², r = 1: x = tan t, infinite at π/2 < 2 s.
    sys = ct.nlsys(lambda t, x, u, p: u + x**2, lambda t, x, u, p: x, inputs=["theta_ref"],
                   outputs=["theta"], states=1)
    with pytest.raises(SimulationError, match="failed|diverged"):
        simulate(sys, tf=2.0)


def test_solver_failure_is_reported():
    def nan_after_one(t, x, u, p):
        return np.array([u[0] if t < 1.0 else np.nan])

    sys = ct.nlsys(nan_after_one, lambda t, x, u, p: x, inputs=["theta_ref"],
                   outputs=["theta"], states=1)
    with pytest.raises(SimulationError, match="failed|diverged"):
        simulate(sys, tf=2.0)
