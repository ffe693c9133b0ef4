"""The switching-aware RK4 of the PI laws (flexctl.sim.switching).

Independent truths used here:

* closed forms: the root of a known cubic (Hermite interpolation reproduces cubics), and a
  piecewise system whose crossing times and end values are known exactly (tan(t + c) inside
  the layer, a straight line outside, the integral's exact decay);
* the same integrator at a 50x smaller step (the crossing times of the real loop);
* python-control's own simulation (solve_ivp at rtol 1e-10, itself checked against rtol 1e-12):
  the agreement per PI law on random gains and references.
"""

import math

import numpy as np
import pytest

from flexctl import TABLE1, FlexibleLink, augmented_pd, hybrid_loop, pi_smc, simulate, simulate_batch
from flexctl.controllers.hybrid import smc_branch
from flexctl.sim.switching import hermite_crossing, switching_rk4_step

PI = ("zero-offset", "paper", "paper-saturated", "no-integral")
#: Agreement with python-control of the switching-aware engine at its default step (max over the
#: grid): theta [rad], tau [N m]. Measured on the 20 draws: 9e-8 rad, 7e-6 N m (worst law).
TOL_THETA, TOL_TAU = 1e-6, 1e-3
TF = 5.0


@pytest.fixture(scope="module")
def table1():
    return FlexibleLink(TABLE1, 1)


# ============================================================ crossing localisation
def test_hermite_crossing_finds_the_root_of_a_cubic():
    # y(t) = (t - 0.37)(1 + t^2) on [0, 1]: a cubic, reproduced by its Hermite interpolant
    def y(t):
        return (t - 0.37) * (1 + t * t)

    def dy(t):
        return (1 + t * t) + (t - 0.37) * 2 * t

    th = hermite_crossing(y(0.0), y(1.0), dy(0.0), dy(1.0), 1.0, 0.0)
    assert th == pytest.approx(0.37, abs=1e-14)
    # scaled step h: the slopes are per second
    h = 0.02
    th = hermite_crossing(y(0.0), y(1.0), dy(0.0) * 1 / h, dy(1.0) / h, h, 0.0)
    assert th == pytest.approx(0.37, abs=1e-14)
    # vectorized, with a level and a falling curve; no bracket -> 0
    got = hermite_crossing(np.array([-y(0.0), 0.5]), np.array([-y(1.0), 0.7]),
                           np.array([-dy(0.0), 0.2]), np.array([-dy(1.0), 0.2]), 1.0, np.array([0.0, 1.0]))
    assert got[0] == pytest.approx(0.37, abs=1e-14) and got[1] == 0.0


class _Toy:
    """x' = 1 + x^2 inside |x| <= 1 (x = tan(t + c)), x' = 2 outside; I' = x inside, I' = -I/eps outside.

    The branch changes where x crosses +-1: the crossing times are known in closed form.
    """

    eps = 0.01

    def f(self, X, br, runs, t=0.0):
        x = X[0]
        inside = br[0] == 0.0
        return np.array([np.where(inside, 1 + x * x, 2.0), np.where(inside, x, -X[1] / self.eps)])

    def sigma(self, X, dX, runs, br):
        return X[:1], dX[:1]

    def decay(self, X_new, X_old, br, dt, runs):
        X_new[1] = np.where(br[0] != 0.0, X_old[1] * np.exp(-dt / self.eps), X_new[1])


def test_crossing_times_and_end_values_match_the_closed_form():
    toy = _Toy()
    x0 = np.array([0.2, -0.5, -2.0])          # crosses +1 / does not cross / enters at -1
    X = np.array([x0, np.zeros(3)])
    br = smc_branch(x0)[None, :]
    k = toy.f(X, br, None)
    stats = {"crossings": []}
    h, n = 0.02, 50                            # t in [0, 1]
    for j in range(n):
        X, br, k = switching_rk4_step(toy.f, X, h, br, k, toy.sigma, toy.decay, smc_branch, stats=stats,
                                      t=j * h)
    t_a = math.pi / 4 - math.atan(0.2)        # run 0 leaves the layer at x = +1
    t_c = 0.5                                  # run 2 enters it at x = -1
    found = {int(r): float(t) for ts, rs, _ in stats["crossings"] for t, r in zip(ts, rs, strict=True)}
    assert set(found) == {0, 2}
    # the located time is where the RK4 solution reaches the level: its error is RK4's state
    # error there over x' (~1e-9 at h = 0.02); the line of run 2 is integrated exactly
    assert found[0] == pytest.approx(t_a, abs=1e-8)
    assert found[2] == pytest.approx(t_c, abs=1e-12)
    # end values: run 0 on the line 1 + 2(t - t_a), its integral decayed exactly from
    # I(t_a) = -ln cos(t_a + atan 0.2) + ln cos(atan 0.2); run 1 on tan; run 2 back on tan
    assert X[0, 0] == pytest.approx(1 + 2 * (1 - t_a), abs=1e-8)
    i_a = -math.log(math.cos(math.pi / 4)) + math.log(math.cos(math.atan(0.2)))
    assert X[1, 0] == pytest.approx(i_a * math.exp(-(1 - t_a) / toy.eps), rel=1e-6)
    assert X[0, 1] == pytest.approx(math.tan(1 + math.atan(-0.5)), abs=1e-8)
    assert X[0, 2] == pytest.approx(math.tan(0.5 - math.pi / 4), abs=1e-8)
    assert br.tolist() == [[1.0, 0.0, 0.0]]


def _crossings(monkeypatch, **kw):
    import flexctl.sim.batch as batch
    from flexctl.sim import engine_continuous

    crossings = {"crossings": []}

    def run(ctx, m_sub, out, solver="fixed-step", stats=None):
        return engine_continuous.run_continuous(ctx, m_sub, out, solver=solver, stats=crossings)

    monkeypatch.setattr(batch, "run_continuous", run)
    res = simulate_batch("hybrid", engine="numpy", **kw)
    times = np.sort(np.concatenate([c[0] for c in crossings["crossings"]]))
    return res, times


def test_crossing_times_of_the_loop_equal_a_50x_finer_run(table1, monkeypatch):
    kw = dict(law="paper", link=table1, tf=1.0, outputs=("theta", "tau", "sigma_1"))
    res, coarse = _crossings(monkeypatch, **kw)
    fine_res, fine = _crossings(monkeypatch, step=res.info["step"] / 50, **kw)
    assert res.info["solver"] == "switching" and coarse.size >= 2
    assert coarse.size == fine.size
    np.testing.assert_allclose(coarse, fine, rtol=0, atol=1e-8)
    # at each located crossing |sigma| = 1 lies between the output samples around it
    s = np.abs(fine_res.outputs["sigma_1"][0])
    for t in fine:
        k = int(t // 5e-3)
        assert (s[k] - 1.0) * (s[k + 1] - 1.0) <= 0.0


# ============================================================ agreement with python-control
def _draws(n, seed=13):
    rng = np.random.default_rng(seed)
    return {"reference": rng.uniform(0.3, 1.5, n) * rng.choice([-1.0, 1.0], n),
            "kp": rng.uniform(3, 8, n), "kd": rng.uniform(3, 8, n), "lam": rng.uniform(6, 14, n),
            "ki": rng.uniform(4, 20, n), "ks": rng.uniform(2, 6, n)}


def _reference(link, law, d, i, rtol=1e-10, atol=1e-12, method="RK45"):
    loop = hybrid_loop(link, pd=augmented_pd(link, d["kp"][i], d["kd"][i]),
                       smc=pi_smc(link, lam=d["lam"][i], ki=d["ki"][i], ks=d["ks"][i], law=law))
    return simulate(loop, tf=TF, reference=d["reference"][i], rtol=rtol, atol=atol, method=method)


def _check_agreement(link, law, n):
    d = _draws(n)
    batch = simulate_batch("hybrid", d, law=law, link=link, tf=TF, outputs=("theta", "tau"))
    assert batch.info["solver"] == "switching"
    for i in range(n):
        ref = _reference(link, law, d, i)
        e_th = np.max(np.abs(batch.outputs["theta"][i] - ref.outputs["theta"]))
        e_tau = np.max(np.abs(batch.outputs["tau"][i] - ref.outputs["tau"]))
        assert e_th <= TOL_THETA, (law, i, e_th)
        assert e_tau <= TOL_TAU, (law, i, e_tau)


def test_the_reference_is_accurate_enough(table1):
    # the python-control reference at rtol 1e-10 against rtol 1e-12 (DOP853): far inside TOL
    d = _draws(1, seed=7)
    for law in ("paper", "zero-offset"):
        a = _reference(table1, law, d, 0)
        b = _reference(table1, law, d, 0, rtol=1e-12, atol=1e-14, method="DOP853")
        assert np.max(np.abs(a.outputs["theta"] - b.outputs["theta"])) <= TOL_THETA / 100
        assert np.max(np.abs(a.outputs["tau"] - b.outputs["tau"])) <= TOL_TAU / 100


@pytest.mark.parametrize("law", PI)
def test_agrees_with_python_control_on_three_draws(table1, law):
    _check_agreement(table1, law, 3)


@pytest.mark.slow
@pytest.mark.parametrize("law", PI)
def test_agrees_with_python_control_on_twenty_draws(table1, law):
    _check_agreement(table1, law, 20)


def test_far_more_accurate_than_rk4_at_the_reset_step(table1):
    # the paper's gains: sigma leaves and re-enters the layer (RK4 drops to first order there)
    ref = simulate(hybrid_loop(table1, smc=pi_smc(table1, law="paper")), tf=TF, rtol=1e-10, atol=1e-12)
    assert np.any(np.abs(ref.outputs["sigma_1"]) > 1.0)
    sw = simulate_batch("hybrid", law="paper", link=table1, tf=TF, outputs=("theta",))
    rk = simulate_batch("hybrid", law="paper", link=table1, tf=TF, outputs=("theta",),
                        solver="fixed-step")
    e_sw = np.max(np.abs(sw.outputs["theta"][0] - ref.outputs["theta"]))
    e_rk = np.max(np.abs(rk.outputs["theta"][0] - ref.outputs["theta"]))
    assert rk.info["step"] == 1e-3 and sw.info["step"] == 2.5e-3
    assert e_sw < e_rk / 100


# ============================================================ simulate(..., solver="switching")
def test_simulate_switching_is_the_batch_engine_and_agrees(table1):
    loop = hybrid_loop(table1, smc=pi_smc(table1, law="zero-offset", ki=7.0))
    resp = simulate(loop, tf=2.0, reference=0.7, solver="switching")
    assert resp.solver["solver"] == "switching" and list(resp.output_labels) == list(loop.output_labels)
    batch = simulate_batch("hybrid", {"reference": 0.7, "ki": 7.0}, link=table1, tf=2.0, outputs="all")
    for name in loop.output_labels:
        np.testing.assert_array_equal(np.asarray(resp.outputs[name]), batch.outputs[name][0])
    ref = simulate(loop, tf=2.0, reference=0.7, rtol=1e-10, atol=1e-12)
    assert np.max(np.abs(resp.outputs["theta"] - ref.outputs["theta"])) <= TOL_THETA
    # plant parameters reach the plant (the controllers keep the nominal link), as in python-control
    p = {"link_EI": 9.0}
    resp = simulate(loop, tf=2.0, solver="switching", params=p)
    ref = simulate(loop, tf=2.0, params=p, rtol=1e-10, atol=1e-12)
    assert np.max(np.abs(resp.outputs["theta"] - ref.outputs["theta"])) <= TOL_THETA


@pytest.mark.parametrize("make, match", [
    (lambda lk: hybrid_loop(lk, smc=pi_smc(lk, law="sign")), "PI law"),
    (lambda lk: hybrid_loop(lk, smc=None), "PI law"),
    (lambda lk: hybrid_loop(lk, pd=augmented_pd(lk, reference_derivatives=True)), "theta_ref only"),
    (lambda lk: hybrid_loop(lk, smc=pi_smc(lk, coupling_sign=1)), "coupling signs"),
])
def test_simulate_switching_refuses_loops_it_does_not_run(table1, make, match):
    with pytest.raises(ValueError, match=match):
        simulate(make(table1), tf=0.5, solver="switching")


def test_simulate_switching_refuses_unsupported_arguments(table1):
    loop = hybrid_loop(table1)
    with pytest.raises(ValueError, match="step_time"):
        simulate(loop, tf=0.5, solver="switching", step_time=0.1)
    with pytest.raises(ValueError, match="initial_state"):
        simulate(loop, tf=0.5, solver="switching", initial_state=[0.1, 0, 0, 0, 0])


@pytest.mark.parametrize("kwargs, match", [
    ({"loop": "pd", "solver": "switching"}, "PI laws"),
    ({"law": "sign", "solver": "switching"}, "PI laws"),
    ({"solver": "euler"}, "solver"),
    ({"loop": "fuzzy", "solver": "switching"}, "sampled"),
])
def test_batch_solver_choice_is_checked(kwargs, match):
    with pytest.raises(ValueError, match=match):
        simulate_batch(**{"tf": 0.5, **kwargs})
