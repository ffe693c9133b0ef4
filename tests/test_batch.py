"""simulate_batch: one implementation of each law, agreement with python-control, batches, bad input.

Independent truths used here:

* the python-control path (``simulate(hybrid_loop(...))``, ``simulate(fuzzy_loop(...))``)
  as the reference, with the tolerances stated in TOL (measured on 10 s runs, see
  benchmarks/bench.py, and checked here on 5 s runs);
* python-control's own fixed-step RK4 at the batch's step (the sign law, whose end
  point depends on the step; the smooth laws too: equal to rounding);
* the laws evaluated on plain floats (the nlsys path) against the same laws on arrays;
* step_metrics on each trace against the batched metrics core.
"""

import control as ct
import numpy as np
import pytest

from flexctl import (
    TABLE1,
    FlexibleLink,
    fuzzy_loop,
    hybrid_loop,
    paper_link,
    pi_smc,
    simulate,
    simulate_batch,
    step_metrics,
    step_metrics_arrays,
)
from flexctl._ops import clip, maximum, sign, where
from flexctl.controllers.fuzzy import fuzzy_block, fuzzy_increment
from flexctl.controllers.fuzzy_pid import fuzzy_pid_step
from flexctl.controllers.hybrid import augmented_pd_torque, pi_smc_rate, pi_smc_torque, smc_surface
from flexctl.plant.model import link_state_derivative, stack_link_arrays
from flexctl.sim.batch import batch_params

TF = 5.0

#: Stated agreement of the batch path with python-control (max over the run of
#: |batch - python-control|), per loop type: theta [rad], tau [N m]. The PI laws run
#: the switching-aware RK4 (flexctl.sim.switching; tests/test_switching.py checks it at
#: 1e-6 rad / 1e-3 N m against a tight solve_ivp): what is left here is mostly solve_ivp's
#: own error at rtol 1e-6 (measured: zero-offset 2.7e-8 rad / 2.1e-6 N m, paper 6.5e-6 /
#: 5.7e-5, paper-saturated 1.1e-5 / 1.1e-4). The sign law and the fuzzy loop use the same
#: scheme as python-control: rounding.
TOL = {
    "pd": (1e-6, 1e-4),
    "zero-offset": (1e-7, 1e-5),
    "paper": (2e-5, 2e-4),
    "paper-saturated": (3e-5, 3e-4),
    "no-integral": (1e-5, 1e-3),         # measured 2.1e-6 rad, 3.2e-4 N m (solve_ivp's error)
    "modal": (1e-6, 1e-5),               # paper law, modal force: 4.8e-9 rad, 1.1e-7 N m
    "sign": (1e-12, 1e-9),
    "fuzzy": (1e-12, 1e-9),
}
#: ... and of the metrics computed from those runs (relative).
TOL_METRICS = {"pd": 1e-5, "zero-offset": 1e-3, "paper": 1e-3, "paper-saturated": 1e-3,
               "no-integral": 1e-4, "modal": 1e-6}


@pytest.fixture(scope="module")
def table1():
    return FlexibleLink(TABLE1, 1)


def _err(batch, i, resp, name):
    return float(np.max(np.abs(batch.outputs[name][i] - np.asarray(resp.outputs[name]))))


# ============================================================ the laws, written once
def test_dispatch_primitives_floats_and_arrays():
    a = np.array([-2.0, -0.5, 0.0, 0.5, 2.0])
    assert [clip(float(v), -1.0, 1.0) for v in a] == list(clip(a, -1.0, 1.0))
    assert [sign(float(v)) for v in a] == list(sign(a))
    assert [maximum(float(v), 0.1) for v in a] == list(maximum(a, 0.1))
    assert [where(bool(v > 0), 1.0, 2.0) for v in a] == list(where(a > 0, 1.0, 2.0))
    assert isinstance(clip(0.5, -1.0, 1.0), float) and isinstance(sign(-3.0), float)


@pytest.mark.parametrize("law", ["zero-offset", "paper", "sign"])
def test_smc_law_on_arrays_equals_the_float_path(law):
    rng = np.random.default_rng(1)
    d, dd, integ = rng.normal(0, 0.02, 200), rng.normal(0, 0.5, 200), rng.normal(0, 0.1, 200)
    ks, lam = rng.uniform(1, 5, 200), rng.uniform(5, 15, 200)
    s = smc_surface(d, dd, lam, 0.1)
    tq = pi_smc_torque(s, integ, 10.0, ks, -1.0, law)
    rate = pi_smc_rate(s, integ, 50.0, 1e-3)
    for i in range(200):
        si = smc_surface(float(d[i]), float(dd[i]), float(lam[i]), 0.1)
        assert si == s[i]
        assert pi_smc_torque(si, float(integ[i]), 10.0, float(ks[i]), -1.0, law) == tq[i]
        assert pi_smc_rate(si, float(integ[i]), 50.0, 1e-3) == rate[i]
    # by hand: inside the layer rho = sigma + ki I, outside sgn(sigma)
    assert pi_smc_torque(0.5, 0.02, 10.0, 4.0, -1.0, "paper") == pytest.approx(4.0 * 0.7)
    assert pi_smc_torque(3.0, 0.02, 10.0, 4.0, -1.0, "paper") == 4.0
    assert pi_smc_torque(0.5, 0.02, 10.0, 4.0, -1.0, "sign") == 4.0
    assert pi_smc_rate(0.5, 0.2, 50.0, 1e-3) == pytest.approx(0.5 - 10.0)
    assert pi_smc_rate(1.5, 0.2, 50.0, 1e-3) == pytest.approx(-200.0)


def test_pd_and_fuzzy_laws_on_arrays_equal_the_float_path():
    rng = np.random.default_rng(2)
    th, thd, kp = rng.normal(0, 1, 50), rng.normal(0, 1, 50), rng.uniform(1, 9, 50)
    u = augmented_pd_torque(1.0, th, thd, kp, 5.0, 1.6, 0.01)
    x, z, L = rng.normal(0, 3, 50), rng.normal(0, 3, 50), rng.uniform(0.5, 4, 50)
    F = fuzzy_block(x, z, L)
    state = tuple(rng.normal(0, 1, 50) for _ in range(5)) + (1.0,)
    new, out = fuzzy_pid_step(state, 1.0, th, 4000.0, 2000.0, 800.0, 1.5e-5, 0.05, 1.3e6, 1e6,
                              1e-3, 10.0)
    for i in range(50):
        assert augmented_pd_torque(1.0, th[i], thd[i], kp[i], 5.0, 1.6, 0.01) == u[i]
        assert fuzzy_block(x[i], z[i], L[i]) == F[i] == fuzzy_increment(x[i], z[i], L[i])
        n_i, o_i = fuzzy_pid_step(tuple(float(s[i]) for s in state[:5]) + (1.0,), 1.0, th[i],
                                  4000.0, 2000.0, 800.0, 1.5e-5, 0.05, 1.3e6, 1e6, 1e-3, 10.0)
        assert o_i == out[i]
        assert all(a == (b if np.ndim(b) == 0 else b[i]) for a, b in zip(n_i, new, strict=True))


def test_stacked_link_arrays_equal_each_model(table1):
    links = [table1, FlexibleLink(TABLE1.replace(payload_mass=0.5, EI=9.0), 1), paper_link()]
    rng = np.random.default_rng(3)
    idx = rng.integers(0, 3, 40)
    x = rng.normal(0, 0.3, (4, 40))
    tau = rng.normal(0, 2, 40)
    stacked = link_state_derivative(x, tau, stack_link_arrays([lk.arrays for lk in links], idx))
    for b in range(40):
        ref = links[idx[b]].state_derivative(x[:, b], tau[b])
        np.testing.assert_allclose(stacked[:, b], ref, rtol=1e-13, atol=1e-15)
    shared = link_state_derivative(x, tau, stack_link_arrays([table1.arrays]))
    np.testing.assert_allclose(shared.T, table1.state_derivative(x.T, tau), rtol=1e-13, atol=1e-15)


def test_metrics_core_rows_equal_step_metrics():
    t = np.linspace(0, 6, 1201)
    rates = np.array([0.8, 1.5, 3.0])
    theta = 1 - np.exp(-np.outer(rates, t)) * np.cos(np.outer(rates * 2, t))
    tau = np.exp(-np.outer(rates, t))
    w = 1e-3 * np.sin(5 * t)[None, :] * tau
    got = step_metrics_arrays(t, theta, [1.0, 1.0, 1.0], 0.02, tau=tau, w_tip=w, residual_after=3.0)
    for i in range(3):
        resp = ct.TimeResponseData(t, np.vstack([theta[i], tau[i], w[i]]),
                                   output_labels=["theta", "tau", "w_tip"], issiso=False)
        m = step_metrics(resp, 1.0, 0.02, residual_after=3.0).as_dict()
        for k, v in m.items():
            if isinstance(v, str):
                assert got[k] == v
            else:
                assert got[k][i] == pytest.approx(v, rel=1e-12, abs=1e-15, nan_ok=True), k


# ============================================================ agreement with python-control
@pytest.fixture(scope="module")
def hybrid_batches(table1):
    smooth = simulate_batch("hybrid", law=["zero-offset", "paper"], link=table1, tf=TF,
                            outputs="all")
    rk4 = simulate_batch("hybrid", law=["zero-offset", "paper"], link=table1, tf=2.0,
                         outputs="all", solver="fixed-step")
    return {"zero-offset": (smooth, 0), "paper": (smooth, 1),
            "rk4 zero-offset": (rk4, 0), "rk4 paper": (rk4, 1),
            "sign": (simulate_batch("hybrid", law="sign", link=table1, tf=TF, outputs="all"), 0),
            "pd": (simulate_batch("pd", link=table1, tf=TF, outputs="all"), 0)}


@pytest.mark.parametrize("law", ["pd", "zero-offset", "paper"])
def test_continuous_loops_agree_with_solve_ivp(table1, hybrid_batches, law):
    batch, i = hybrid_batches[law]
    smc = None if law == "pd" else pi_smc(table1, law=law)
    ref = simulate(hybrid_loop(table1, smc=smc), tf=TF)
    assert batch.output_labels == list(ref.output_labels)
    tol_th, tol_tau = TOL[law]
    assert _err(batch, i, ref, "theta") <= tol_th
    assert _err(batch, i, ref, "tau") <= tol_tau
    assert _err(batch, i, ref, "w_tip") <= tol_th        # m; the tip deflection is mm-sized
    m = step_metrics(ref, 1.0, 0.02, residual_after=3.0)
    for k in ("iae", "itae", "peak_torque", "mean_torque", "peak_tip_deflection"):
        assert batch.metrics[k][i] == pytest.approx(getattr(m, k), rel=TOL_METRICS[law]), k


@pytest.mark.parametrize("law", ["zero-offset", "paper", "sign"])
def test_continuous_loops_equal_python_controls_fixed_step_at_the_same_step(table1, hybrid_batches,
                                                                            law):
    batch, i = hybrid_batches[law if law == "sign" else f"rk4 {law}"]     # classical RK4
    tf = 2.0                           # python-control's RK4 at 1 ms: ~2.5 s per simulated s
    ref = simulate(hybrid_loop(table1, smc=pi_smc(table1, law=law)), tf=tf, solver="fixed-step",
                   step=batch.info["step"])
    assert ref.solver["step"] == batch.info["step"]
    k = ref.time.size
    np.testing.assert_array_equal(batch.time[:k], ref.time)
    for name in ref.output_labels:
        err = float(np.max(np.abs(batch.outputs[name][i, :k] - np.asarray(ref.outputs[name]))))
        assert err <= TOL["sign"][0] * max(1.0, np.max(np.abs(ref.outputs[name])))


def test_sign_law_step_is_simulates_fixed_step(hybrid_batches):
    batch, _ = hybrid_batches["sign"]
    assert batch.info["step"] == 5e-3 and batch.info["solver"] == "fixed-step"


@pytest.mark.parametrize("plant", ["nonlinear", "linear"])
def test_fuzzy_loop_agrees_with_python_control(table1, plant):
    tf = 2.0
    batch = simulate_batch("fuzzy", link=table1, tf=tf, plant=plant, outputs="all")
    ref = simulate(fuzzy_loop(table1, plant=plant), tf=tf)
    assert batch.output_labels == list(ref.output_labels)
    np.testing.assert_array_equal(batch.time, ref.time)
    for name in ref.output_labels:
        assert _err(batch, 0, ref, name) <= TOL["fuzzy"][0] * max(1.0, np.max(np.abs(ref.outputs[name])))


def test_paper_link_and_params_reach_the_plant_as_in_python_control(table1):
    # nominal controllers, plant changed through link_* params (the model-mismatch knob)
    p = {"link_payload_mass": 0.3, "link_EI": 9.0}
    batch = simulate_batch("pd", {k: [v] for k, v in p.items()}, link=table1, tf=3.0)
    ref = simulate(hybrid_loop(table1, smc=None), tf=3.0, params={f"link_{k[5:]}": v for k, v in p.items()})
    assert _err(batch, 0, ref, "theta") <= TOL["pd"][0]
    # controllers built from each run's plant
    own = FlexibleLink(TABLE1.replace(payload_mass=0.3, EI=9.0), 1)
    batch = simulate_batch("pd", p, link=table1, tf=3.0, controller_model="plant")
    ref = simulate(hybrid_loop(own, smc=None), tf=3.0)
    assert _err(batch, 0, ref, "theta") <= TOL["pd"][0]
    # paper_link() is fixed
    batch = simulate_batch("pd", link=paper_link(), tf=3.0)
    ref = simulate(hybrid_loop(paper_link(), smc=None), tf=3.0)
    assert _err(batch, 0, ref, "tau") <= TOL["pd"][1]


# ============================================================ batches
MIXED = {"link_payload_mass": [0.0, 0.2, 0.5], "link_EI": [9.456, 11.82, 14.184],
         "reference": [1.0, -0.5, 2.0]}


@pytest.mark.parametrize("loop, law, extra", [
    ("pd", "zero-offset", {"kp": [4.0, 5.0, 6.0]}),
    ("hybrid", ["zero-offset", "paper", "zero-offset"], {"ks": [3.0, 4.0, 5.0]}),
    ("hybrid", "sign", {"lam": [8.0, 10.0, 12.0]}),
    ("fuzzy", "zero-offset", {"vib_kud": [0.1, 0.12, 0.14]}),
], ids=["pd", "hybrid-mixed-laws", "sign", "fuzzy"])
@pytest.mark.parametrize("controller_model", ["nominal", "plant"])
def test_mixed_batch_equals_the_cases_one_by_one(table1, loop, law, extra, controller_model):
    params = {**MIXED, **extra}
    tf = 1.5
    batch = simulate_batch(loop, params, law=law, link=table1, tf=tf, outputs="all",
                           controller_model=controller_model)
    assert len(batch) == 3 and batch.info["n_models"] == 3
    for i in range(3):
        one = simulate_batch(loop, {k: v[i] for k, v in params.items()},
                             law=law[i] if isinstance(law, list) else law, link=table1, tf=tf,
                             outputs="all", controller_model=controller_model)
        for name in batch.output_labels:
            np.testing.assert_allclose(batch.outputs[name][i], one.outputs[name][0], rtol=1e-12,
                                       atol=1e-13, err_msg=name)
        for k, v in batch.metrics.items():
            if not isinstance(v, str):
                assert v[i] == pytest.approx(one.metrics[k][0], rel=1e-10, abs=1e-13, nan_ok=True), k


def test_controller_model_matters_when_the_plant_changes(table1):
    p = {"link_payload_mass": [0.5]}
    nom = simulate_batch("hybrid", p, link=table1, tf=1.5)
    own = simulate_batch("hybrid", p, link=table1, tf=1.5, controller_model="plant")
    assert np.max(np.abs(nom.outputs["tau"] - own.outputs["tau"])) > 1e-3


def test_one_plant_shares_its_matrices_and_chunks_do_not_change_results(table1):
    p = {"kp": np.linspace(3, 7, 7), "reference": np.linspace(0.5, 1.5, 7)}
    whole = simulate_batch("pd", p, link=table1, tf=2.0)
    parts = simulate_batch("pd", p, link=table1, tf=2.0, chunk_size=3)
    assert whole.info["n_models"] == 1
    for k in ("theta", "tau", "w_tip"):
        np.testing.assert_array_equal(whole.outputs[k], parts.outputs[k])
    np.testing.assert_allclose(whole.metrics["itae"], parts.metrics["itae"], rtol=1e-13)


def test_batch_of_links_and_response_objects(table1):
    res = simulate_batch("pd", link=[table1, paper_link()], tf=1.0, outputs="all")
    assert len(res) == 2 and res.info["n_models"] == 2
    r = res.response(1)
    assert isinstance(r, ct.TimeResponseData)
    assert list(r.output_labels) == list(hybrid_loop(paper_link(), smc=None).output_labels)
    m = step_metrics(r, 1.0, 0.02, residual_after=0.5)
    assert m.iae == pytest.approx(res.metrics["iae"][1], rel=1e-12)
    rows = res.rows()
    assert rows[1]["iae"] == res.metrics["iae"][1] and rows[0]["diverged"] is False


def test_batch_to_frame_one_row_per_run(table1):
    pd = pytest.importorskip("pandas")
    res = simulate_batch("pd", {"kp": [4.0, 6.0], "reference": [0.5, 3.0]}, link=table1, tf=2.0,
                         max_state=2.0)
    df = res.to_frame()
    assert isinstance(df, pd.DataFrame) and len(df) == 2
    assert list(df.columns[:2]) == ["reference", "kp"] and "settling_time" in df.columns
    assert df["kp"].tolist() == [4.0, 6.0] and df["diverged"].tolist() == [False, True]
    assert df["iae"][0] == res.metrics["iae"][0] and np.isnan(df["iae"][1])   # diverged: NaN


def test_diverged_runs_are_marked_and_the_others_go_on(table1):
    res = simulate_batch("pd", {"reference": [0.5, 3.0]}, link=table1, tf=2.0, max_state=2.0)
    assert res.diverged.tolist() == [False, True]
    assert np.all(np.isnan(res.outputs["theta"][1])) and np.isnan(res.metrics["iae"][1])
    assert np.isfinite(res.metrics["iae"][0])


def test_only_the_asked_series_are_kept(table1):
    res = simulate_batch("hybrid", {"kp": [4.0, 5.0]}, link=table1, tf=1.0, outputs=())
    assert res.outputs == {} and res.metrics["iae"].shape == (2,)
    res = simulate_batch("hybrid", link=table1, tf=1.0, outputs=["u_f"])
    assert list(res.outputs) == ["u_f"]


# ============================================================ scale keys (the parser sweep uses)
def _zero_crossing_frequency(t, w):
    """Angular frequency of an oscillation from its mean crossings (linear interpolation), rad/s."""
    x = w - np.mean(w)
    z = np.flatnonzero(np.signbit(x[:-1]) != np.signbit(x[1:]))
    tz = t[z] - x[z] * (t[z + 1] - t[z]) / (x[z + 1] - x[z])
    return np.pi * (tz.size - 1) / (tz[-1] - tz[0])


def test_scale_keys_are_the_nominal_value_times_the_scale():
    scales = [0.5, 1.0, 2.0]
    kw = dict(tf=8.0, plant="linear", output_step=1e-3, outputs="all")
    res = simulate_batch("pd", {"link_EI_scale": scales}, **kw)
    ref = simulate_batch("pd", {"link_EI": [5.91, 11.82, 23.64]}, **kw)    # Table 1's EI, by hand
    np.testing.assert_allclose(res.params["link_EI"], [5.91, 11.82, 23.64], rtol=1e-15)
    np.testing.assert_array_equal(res.params["link_EI_scale"], scales)
    for s in res.output_labels:
        np.testing.assert_allclose(res.outputs[s], ref.outputs[s], rtol=0, atol=1e-13)
    # physics: the tip oscillates at the flexible closed-loop poles of python-control's
    # linearization of the loop built on each EI (9.73, 13.86, 19.68 rad/s: ~sqrt(EI))
    late = res.time > 2.0
    for i, scale in enumerate(scales):
        loop = hybrid_loop(FlexibleLink(TABLE1.replace(EI=scale * 11.82), 1), smc=None, plant="linear")
        wd = np.max(np.abs(ct.linearize(loop, np.zeros(loop.nstates), [0.0]).poles().imag))
        w = _zero_crossing_frequency(res.time[late], res.outputs["w_tip"][i][late])
        assert w == pytest.approx(wd, rel=5e-3), (scale, w, wd)
    assert 1.95 < _zero_crossing_frequency(res.time[late], res.outputs["w_tip"][2][late]) \
        / _zero_crossing_frequency(res.time[late], res.outputs["w_tip"][0][late]) < 2.05


def test_scale_keys_multiply_each_runs_own_link(table1):
    other = FlexibleLink(TABLE1.replace(EI=5.0, payload_mass=0.2), 1)
    res = simulate_batch("pd", {"link_EI_scale": 2.0, "link_payload_mass_scale": [1.0, 0.5]},
                         link=[table1, other], tf=0.5)
    np.testing.assert_allclose(res.params["link_EI"], [23.64, 10.0], rtol=1e-15)
    np.testing.assert_allclose(res.params["link_payload_mass"], [0.045, 0.1], rtol=1e-15)


@pytest.mark.parametrize("params, match", [
    ({"link_EI_scale": 0.0}, r"params\['link_EI_scale'\] must be a finite number in \(0, inf\).*got 0.0"),
    ({"link_EI_scale": [1.0, -2.0]}, r"params\['link_EI_scale'\] must be .*\(0, inf\).*got -2.0"),
    ({"link_damping_scale": np.nan}, r"params\['link_damping_scale'\] must be .*\(0, inf\).*got nan"),
    ({"link_EI_scale": np.inf}, r"params\['link_EI_scale'\] must be .*\(0, inf\)"),
    ({"link_EI_scale": "x"}, r"params\['link_EI_scale'\] must be a number"),
    ({"link_EI": 10.0, "link_EI_scale": 2.0}, r"both 'link_EI' and 'link_EI_scale'"),
    ({"link_nope_scale": 2.0}, r"params\['link_nope_scale'\]: 'nope' is not a link parameter; "
                               r"the scale keys are link_length_scale, link_rho_scale, link_EI_scale"),
    ({"link_payload_inertia_scale": 2.0}, r"nominal link's payload_inertia is 0"),
    ({"link_EI_scale": 1e40}, r"params\['link_EI'\]: EI must be .*from params\['link_EI_scale'\]"),
    ({"link_EI_scale": [1.0, 2.0], "kp": [1.0, 2.0, 3.0]}, r"params\['link_EI_scale'\] has 2 values"),
])
def test_bad_scale_names_the_key_and_the_range(params, match):
    with pytest.raises(ValueError, match=match):
        simulate_batch("pd", params, tf=0.5)


# ============================================================ bad input
@pytest.mark.parametrize("kwargs, match", [
    ({"loop": "lqr"}, "loop"),
    ({"params": {"kp": [1.0, 2.0], "kd": [1.0, 2.0, 3.0]}}, r"params\['kp'\] has 2 values but "
                                                           r"params\['kd'\] has 3"),
    ({"params": {"kp": []}}, r"params\['kp'\] is empty"),
    ({"params": {"kp": [[1.0, 2.0]]}}, r"params\['kp'\].*1-D"),
    ({"params": {"kp": [1.0, -2.0]}}, r"params\['kp'\] must be in \(0, inf\), got -2.0"),
    ({"params": {"reference": 0.0}}, r"params\['reference'\]"),
    ({"params": {"link_EI": np.nan}}, r"params\['link_EI'\]"),
    ({"params": {"gain": 1.0}}, "unknown key 'gain'"),
    ({"params": {"ki": 1.0}, "law": "sign"}, "unknown key 'ki'"),
    ({"params": {"hub_kp": 1.0}}, "unknown key 'hub_kp'"),
    ({"law": "bang"}, "law"),
    ({"law": ["zero-offset", "sign"]}, "law"),
    ({"law": []}, "law"),
    ({"plant": "rigid"}, "plant"),
    ({"controller_model": "both"}, "controller_model"),
    ({"outputs": ["theta", "nope"]}, "nope"),
    ({"tf": 0.0}, "tf"),
    ({"link": [None]}, "link"),
    ({"params": {"kp": [1.0, 2.0]}, "law": ["paper"] * 3}, "batch sizes disagree"),
])
def test_bad_input_names_the_parameter(kwargs, match):
    with pytest.raises((ValueError, TypeError), match=match):
        simulate_batch(**{"tf": 0.5, **kwargs})


def test_paper_link_rejects_plant_params():
    with pytest.raises(ValueError, match="paper_link"):
        simulate_batch("pd", {"link_EI": 10.0}, link=paper_link(), tf=0.5)
    with pytest.raises(ValueError, match=r"params\['link_EI_scale'\]: the link is paper_link"):
        simulate_batch("pd", {"link_EI_scale": 2.0}, link=paper_link(), tf=0.5)


def test_batch_params_lists():
    assert "ki" in batch_params("hybrid") and "ki" not in batch_params("hybrid", "sign")
    assert "hub_kupi" in batch_params("fuzzy") and "kp" not in batch_params("fuzzy")
    assert set(batch_params("pd")) >= {"reference", "kp", "kd", "link_EI", "link_payload_mass"}


# ============================================================ compare on both engines
def test_compare_engines_agree_and_return_the_same_responses():
    from flexctl.studies.comparison import CONTROLLERS, compare

    tf = 2.0
    kw = dict(plant="both", tf=tf, figures=False)
    fast = compare(None, engine="batch", **kw)
    ref = compare(None, engine="python-control", **kw)
    assert set(fast.responses) == set(ref.responses) == {
        (p, c) for p in ("consistent", "paper") for c in CONTROLLERS}

    def family(ctrl):
        fam, law, act = CONTROLLERS[ctrl]
        return fam if fam in ("fuzzy", "pd") else ("modal" if act == "modal" else law)

    for key, r in ref.responses.items():
        b = fast.responses[key]
        assert isinstance(b, ct.TimeResponseData)
        assert list(b.output_labels) == list(r.output_labels)
        law = family(key[1])
        tol_th, tol_tau = TOL[law]
        assert np.max(np.abs(b.outputs["theta"] - r.outputs["theta"])) <= tol_th, key
        assert np.max(np.abs(b.outputs["tau"] - r.outputs["tau"])) <= tol_tau, key
        mb, mr = fast.metrics[key], ref.metrics[key]
        rel = TOL_METRICS.get(law, 1e-9)
        for k in ("iae", "itae", "peak_torque", "mean_torque", "peak_tip_deflection"):
            assert getattr(mb, k) == pytest.approx(getattr(mr, k), rel=rel), (key, k)
    assert [c["held"] for c in fast.claims] == [c["held"] for c in ref.claims]
    assert {k[0] for k in fast.timings if k != "total"} == {"batch"}
