"""The compiled fuzzy (PI+D)² engine (numba) against the numpy engine.

The numpy engine (:func:`flexctl.sim.engine_fuzzy.run_fuzzy`) is the reference here: it
equals ``simulate(fuzzy_loop(...))`` to rounding (tests/test_batch.py) and is built from the
functions of the IO systems. The numba kernel is the one second implementation of that math
(fuzzy block, fuzzy PI+D step, link right-hand side, RK4, ZOH); both engines run through
:func:`flexctl.simulate_batch` (the same chunking, recorders and metrics).

Stated agreement (max over the run of |numba − numpy| / max(1, max |numpy|)), from the sums
of the matrix products (fixed order there, BLAS here): 1e-12 for θ and the link outputs,
1e-10 for the torques, whose PI+D amplifies the states' rounding by K/dt. Measured on the
cases below: 0 (nonlinear, one run: bit-identical), ≤ 2e-14 for θ and the link outputs,
≤ 9.1e-13 for the torques.
"""

import numpy as np
import pytest
from conftest import require_numba

numba = require_numba()

import flexctl.sim.batch as batch_module  # noqa: E402
from flexctl import TABLE1, FlexibleLink  # noqa: E402
from flexctl.controllers.fuzzy import fuzzy_block  # noqa: E402
from flexctl.controllers.fuzzy_pid import fuzzy_pid_step  # noqa: E402
from flexctl.sim import _numba_fuzzy  # noqa: E402
from flexctl.sim._numba_fuzzy import run_fuzzy_numba  # noqa: E402
from flexctl.sim.engine_fuzzy import run_fuzzy  # noqa: E402

TOL_STATE = 1e-12
TOL_TORQUE = 1e-10
TORQUES = ("tau", "u_r", "u_f")


@pytest.fixture(scope="module")
def link1():
    return FlexibleLink(TABLE1, 1)


def _both(monkeypatch, *args, **kw):
    monkeypatch.setattr(batch_module, "run_fuzzy", run_fuzzy)
    a = batch_module.simulate_batch("fuzzy", *args, **kw)
    monkeypatch.setattr(batch_module, "run_fuzzy", run_fuzzy_numba)
    b = batch_module.simulate_batch("fuzzy", *args, **kw)
    return a, b


def _assert_close(a, b):
    np.testing.assert_array_equal(a.diverged, b.diverged)
    assert a.outputs.keys() == b.outputs.keys()
    for s, ya in a.outputs.items():
        yb = b.outputs[s]
        np.testing.assert_array_equal(np.isnan(ya), np.isnan(yb), err_msg=s)
        ok = ~np.isnan(ya)
        scale = max(1.0, float(np.max(np.abs(ya[ok]), initial=0.0)))
        err = float(np.max(np.abs(ya[ok] - yb[ok]), initial=0.0))
        assert err <= (TOL_TORQUE if s in TORQUES else TOL_STATE) * scale, (s, err)
    for k, va in a.metrics.items():
        if isinstance(va, str):
            assert va == b.metrics[k]
        else:
            np.testing.assert_allclose(b.metrics[k], va, rtol=1e-9, atol=1e-12, equal_nan=True, err_msg=k)


@pytest.mark.parametrize("plant", ["nonlinear", "linear"])
def test_one_run_all_outputs(monkeypatch, link1, plant):
    a, b = _both(monkeypatch, link=link1, tf=2.0, plant=plant, outputs="all")
    _assert_close(a, b)
    if plant == "nonlinear":           # one run, one mode: the same operations in the same order
        for s in ("theta", "w_tip", "tau"):
            np.testing.assert_array_equal(a.outputs[s], b.outputs[s])


@pytest.mark.parametrize("plant", ["nonlinear", "linear"])
@pytest.mark.parametrize("controller_model", ["nominal", "plant"])
def test_mixed_plants_gains_and_references(monkeypatch, link1, plant, controller_model):
    params = {"link_payload_mass": [0.0, 0.2, 0.5, 0.1], "link_EI": [9.456, 11.82, 14.184, 10.0],
              "reference": [1.0, -0.5, 2.0, 0.3], "vib_kud": [0.1, 0.12, 0.14, 0.05],
              "hub_kupi": [1e-5, 2e-5, 1.5e-5, 3e-5]}
    a, b = _both(monkeypatch, params, link=link1, tf=1.5, plant=plant, outputs="all",
                 controller_model=controller_model)
    _assert_close(a, b)


def test_two_modes_saturation_and_metrics_only(monkeypatch):
    link2 = FlexibleLink(TABLE1, 2)
    params = {"hub_u_max": [0.5, 2.0, np.inf], "vib_u_max": [0.05, 0.2, np.inf]}
    a, b = _both(monkeypatch, params, link=link2, tf=1.5, outputs="all")
    _assert_close(a, b)
    assert np.max(np.abs(a.outputs["u_r"][0])) == pytest.approx(0.5)      # the clip is active
    a, b = _both(monkeypatch, params, link=link2, tf=1.5, outputs=())       # MetricsRecorder
    _assert_close(a, b)


def test_divergence_flags_the_same_runs(monkeypatch, link1):
    params = {"hub_kupi": [1.5e-5, 5e-2, 1.5e-5, 1.0]}
    a, b = _both(monkeypatch, params, link=link1, tf=1.0, outputs=("theta", "tau"), max_state=50.0)
    assert a.diverged.any() and not a.diverged.all()
    _assert_close(a, b)


def test_many_runs_across_lane_groups_and_blocks(monkeypatch, link1):
    n = 3 * _numba_fuzzy.LANES + 7                 # a partial lane group (padded lanes)
    params = {"vib_kud": np.linspace(0.05, 0.2, n), "reference": np.linspace(0.2, 1.5, n)}
    tf = (_numba_fuzzy.BLOCK + 3) * 1e-3           # a partial block of samples
    a, b = _both(monkeypatch, params, link=link1, tf=tf, outputs=("theta", "tau", "w_tip", "u_f"))
    _assert_close(a, b)


def test_compiled_fuzzy_block_and_pid_step_equal_the_numpy_ones():
    rng = np.random.default_rng(3)
    L = 10.0 ** rng.uniform(-3, 6, 2000)
    x = L * rng.uniform(-3, 3, L.size)             # inside and outside [-L, L]
    z = L * rng.uniform(-3, 3, L.size)
    z[:50] = -x[:50]
    F = fuzzy_block(x, z, L)
    for i in range(L.size):
        assert _numba_fuzzy._block(x[i], z[i], L[i]) == F[i]
    state = (rng.normal(size=8), rng.normal(size=8), rng.normal(size=8), rng.normal(size=8),
             rng.normal(size=8), np.array([0.0, 1.0] * 4))
    y = rng.normal(size=8)
    gains = (4000.0, 2000.0, 800.0, 1.5e-5, 0.05, 1.3e6, 1e6)
    for u_max in (np.inf, 0.3):
        for i in range(8):
            st = tuple(float(s[i]) for s in state)
            new, u = fuzzy_pid_step(st, 1.0, y[i], *gains, 1e-3, u_max)
            got = _numba_fuzzy._pid(*st, 1.0, y[i], *gains, 1e-3, u_max)
            assert got == (*new, u)
