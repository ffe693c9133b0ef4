"""Time-varying references in simulate_batch (reference=): a shaped step, an array over the grid,
a callable of t — against python-control (shaped_response; forced_response of the linear loop;
solve_ivp at tight tolerances on the same input) and every engine against the numpy engine."""

import numpy as np
import pytest

from flexctl import (
    TABLE1,
    FlexibleLink,
    augmented_pd,
    fuzzy_loop,
    hybrid_loop,
    pi_smc,
    shaped_response,
    shaped_step,
    simulate_batch,
    zv_shaper,
)

ct = pytest.importorskip("control")

TF = 3.0


@pytest.fixture(scope="module")
def link():
    return FlexibleLink(TABLE1, 1)


@pytest.fixture(scope="module")
def zv(link):
    return zv_shaper(float(link.frequencies()[0]), 0.0)


def _err(res, i, resp, name):
    return float(np.max(np.abs(res.outputs[name][i] - np.asarray(resp.outputs[name]))))


@pytest.mark.parametrize("law", ["zero-offset", "paper"])
def test_zv_shaped_step_batched_equals_shaped_response(link, zv, law):
    """The batch (switching-aware RK4) against shaped_response (solve_ivp RK45, rtol 1e-6) on the
    python-control loop, within the bound the PI laws' integrator is held to against solve_ivp
    (tests/test_switching.py: 1e-6 rad, 1e-3 N m; measured here 1.7e-7 rad, 5e-5 N m for
    zero-offset: solve_ivp's own error, see the tight test below). Two heights per run."""
    res = simulate_batch("hybrid", {"reference": [1.0, 0.5]}, law=law, link=link, tf=TF,
                         reference=zv, outputs=("theta", "tau", "theta_error"))
    assert res.info["reference"] == "shaped"
    loop = hybrid_loop(link, smc=pi_smc(link, law=law))
    for i, height in enumerate((1.0, 0.5)):
        resp = shaped_response(loop, zv, tf=TF, reference=height)
        np.testing.assert_array_equal(res.time, resp.time)
        assert _err(res, i, resp, "theta") <= 1e-6
        assert _err(res, i, resp, "tau") <= 1e-3
        assert _err(res, i, resp, "theta_error") <= 1e-6
    np.testing.assert_array_equal(res.params["reference"], [1.0, 0.5])      # the final values


def test_shaped_step_equals_a_tight_solve_ivp_to_the_rk4_error(link, zv):
    """Same input U = shaped_step(zv, T) into solve_ivp at rtol 1e-10: what is left is RK4's
    h⁴ error (measured 5.6e-10 rad, 1.2e-6 N m at the default 5 ms; 7e-13 rad at 0.25 ms)."""
    from flexctl.sim.simulation import MAX_STATE, _solve_ivp_guarded

    loop = hybrid_loop(link, smc=pi_smc(link, law="zero-offset"))
    res = simulate_batch("hybrid", law="zero-offset", link=link, tf=2.0, reference=zv,
                         outputs=("theta", "tau"))
    T = res.time
    U = np.zeros((loop.ninputs, T.size))
    U[loop.input_labels.index("theta_ref")] = shaped_step(zv, T, 1.0)
    resp = _solve_ivp_guarded(loop, T, U, np.zeros(loop.nstates), {}, "RK45", 1e-10, 1e-13,
                              MAX_STATE, 10**7)
    assert _err(res, 0, resp, "theta") <= 1e-8
    assert _err(res, 0, resp, "tau") <= 1e-5


def test_fuzzy_loop_shaped_step_equals_shaped_response(link, zv):
    """The sampled loop (ZOH-held shaped step, the controllers at nT): equal to rounding."""
    res = simulate_batch("fuzzy", link=link, tf=TF, reference=zv, outputs=("theta", "tau"))
    resp = shaped_response(fuzzy_loop(link), zv, tf=TF)
    assert _err(res, 0, resp, "theta") <= 1e-12
    assert _err(res, 0, resp, "tau") <= 1e-9 * float(np.max(np.abs(resp.outputs["tau"])))


def test_ramp_on_the_linear_pd_loop_equals_forced_response(link):
    """A ramp then hold (linear between the grid points: exact for python-control's input
    interpolation) on the all-linear PD loop: control.forced_response of its linearization (the
    loop is linear) is exact; the batch's RK4 error is ~1e-9 rad here."""
    T = np.arange(0.0, TF + 2.5e-3, 5e-3)
    r = np.minimum(T / 1.5, 1.0)
    res = simulate_batch("pd", plant="linear", link=link, tf=TF, reference=r,
                         outputs=("theta", "tau"))
    loop = hybrid_loop(link, pd=augmented_pd(link, nonlinear=False), smc=None, plant="linear")
    lin = ct.linearize(loop, np.zeros(loop.nstates), [0.0])      # a linear loop: its own A, B, C, D
    y = np.asarray(ct.forced_response(lin, T, r).y)
    for name, tol in (("theta", 1e-7), ("tau", 1e-5)):
        err = np.max(np.abs(res.outputs[name][0] - y[loop.output_labels.index(name)]))
        assert err <= tol, name


def test_callable_ramp_equals_the_array_form_and_per_run_rows(link):
    def ramp(t):
        return np.minimum(t / 1.5, 1.0)

    kw = dict(law="paper", link=link, tf=TF, outputs="all")
    a = simulate_batch("hybrid", {"kp": [4.0, 6.0]}, reference=ramp, **kw)
    b = simulate_batch("hybrid", {"kp": [4.0, 6.0]}, reference=ramp(a.time), **kw)
    c = simulate_batch("hybrid", {"kp": [4.0, 6.0]}, reference=np.stack([ramp(a.time)] * 2), **kw)
    assert a.info["reference"] == "callable" and b.info["reference"] == "array"
    for s in a.outputs:
        np.testing.assert_array_equal(a.outputs[s], b.outputs[s], err_msg=s)
        np.testing.assert_array_equal(a.outputs[s], c.outputs[s], err_msg=s)
    # θ_d(t) itself is what the loop tracks: theta_error = ramp - theta at the samples
    np.testing.assert_allclose(a.outputs["theta_error"] + a.outputs["theta"],
                               np.broadcast_to(ramp(a.time), (2, a.time.size)), atol=1e-12)


def test_a_constant_array_equals_the_step(link):
    """The path machinery on a constant path gives the step's numbers (the interpolation
    adds exact zeros): the fast path and the path agree to rounding."""
    step = simulate_batch("hybrid", {"reference": 0.8}, link=link, tf=1.0, outputs="all")
    path = simulate_batch("hybrid", link=link, tf=1.0, outputs="all",
                          reference=np.full(step.time.size, 0.8))
    for s in step.outputs:
        np.testing.assert_allclose(path.outputs[s], step.outputs[s], rtol=0, atol=1e-13, err_msg=s)
    for k in ("iae", "overshoot", "peak_torque"):
        assert path.metrics[k][0] == pytest.approx(step.metrics[k][0], rel=1e-10), k


ENGINE_CASES = [("pd", {}), ("hybrid", {"law": "zero-offset"}), ("hybrid", {"law": "paper-saturated"}),
                ("hybrid", {"law": "sign"}), ("hybrid", {"law": "paper", "actuation": "modal"}),
                ("fuzzy", {})]


@pytest.mark.parametrize("case", ENGINE_CASES, ids=lambda c: "-".join([c[0], *c[1].values()]))
def test_scalar_engine_equals_numpy_on_a_shaped_reference(link, zv, case):
    loop, kw = case
    a = simulate_batch(loop, link=link, tf=TF, reference=zv, engine="numpy", outputs="all", **kw)
    b = simulate_batch(loop, link=link, tf=TF, reference=zv, engine="scalar", outputs="all", **kw)
    assert b.info["engine"] == "scalar"
    for s, ya in a.outputs.items():
        np.testing.assert_allclose(b.outputs[s], ya, rtol=0, atol=1e-9 * max(1.0, np.max(np.abs(ya))),
                                   err_msg=s)


@pytest.mark.parametrize("case", [ENGINE_CASES[0], ENGINE_CASES[1], ENGINE_CASES[-1]],
                         ids=lambda c: "-".join([c[0], *c[1].values()]))
def test_numba_engine_equals_numpy_on_a_shaped_reference(link, zv, case):
    """Per-run heights (a (B, N) path) and one shared row; 1e-12 of each signal's peak."""
    pytest.importorskip("numba")
    loop, kw = case
    for p, ref in (({"reference": [1.0, 0.5, 1.5]}, zv), ({}, lambda t: np.minimum(t, 1.0))):
        a = simulate_batch(loop, p, link=link, tf=2.0, reference=ref, engine="numpy", outputs="all", **kw)
        b = simulate_batch(loop, p, link=link, tf=2.0, reference=ref, engine="numba", outputs="all", **kw)
        assert b.info["engine"] == "numba"
        for s, ya in a.outputs.items():
            np.testing.assert_allclose(b.outputs[s], ya, rtol=0,
                                       atol=1e-12 * max(1.0, np.max(np.abs(ya))), err_msg=s)


def test_the_theta_stream_replays_a_path(link, zv):
    """Metrics-only numpy batches replay θ blocks (ThetaStream): with a path the replay runs at the
    runs' own times; the metrics equal those from the kept series."""
    kw = dict(law="zero-offset", link=link, tf=TF, reference=zv, engine="numpy")
    p = {"kp": [4.0, 5.0, 6.0]}
    full = simulate_batch("hybrid", p, outputs=("theta",), **kw)
    stream = simulate_batch("hybrid", p, outputs=(), **kw)
    for k in ("settling_time", "overshoot", "iae", "peak_torque"):
        np.testing.assert_allclose(stream.metrics[k], full.metrics[k], rtol=1e-9, err_msg=k)


def test_reference_errors(link, zv):
    with pytest.raises(ValueError, match="shape"):
        simulate_batch("pd", link=link, tf=1.0, reference=np.zeros(7))
    with pytest.raises(ValueError, match="not both"):
        simulate_batch("pd", {"reference": 1.0}, link=link, tf=1.0, reference=0.5)
    with pytest.raises(ValueError, match="params\\['reference'\\]"):
        simulate_batch("pd", {"reference": 1.0}, link=link, tf=1.0, reference=lambda t: t)
    with pytest.raises(ValueError, match="reference\\(t\\) must return shape"):
        simulate_batch("pd", link=link, tf=1.0, reference=lambda t: np.ones((3, t.size)))
    with pytest.raises(ValueError, match="finite"):
        simulate_batch("pd", link=link, tf=1.0, reference=np.full(201, np.nan))
    with pytest.raises(TypeError, match="reference must be"):
        simulate_batch("pd", link=link, tf=1.0, reference="ramp")
    with pytest.raises(ValueError, match="batch sizes disagree"):
        simulate_batch("pd", {"kp": [1.0, 2.0]}, link=link, tf=1.0, reference=np.ones((3, 201)))
    res = simulate_batch("pd", link=link, tf=1.0, reference=0.5)       # a number: the step
    assert res.info["reference"] == "step" and res.params["reference"][0] == 0.5
