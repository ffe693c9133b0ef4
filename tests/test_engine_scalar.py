"""The plain-float engine (flexctl.sim.engine_scalar) against the numpy engine, on the same inputs.

Independent truth: the numpy engine (flexctl.sim.engine_continuous / engine_fuzzy), which
tests/test_batch.py checks against python-control. The scalar engine writes the link
dynamics and the integrators out again in Python floats (the laws are the same functions);
every recorded signal must equal the numpy engine's to 1e-9 of its peak and the metrics to
1e-9 (relative), for every law, both plants, nonlinear and linear, modal actuation, the fuzzy
loop, two modes, per-run parameters and a diverged run.
"""

import numpy as np
import pytest

import flexctl.sim.batch as batch_mod
from flexctl import TABLE1, FlexibleLink, paper_link, simulate_batch
from flexctl.sim.batch import SCALAR_AUTO_MAX_RUNS
from flexctl.vocabulary import SMC_LAWS

TF = 3.0
REL = 1e-9

LINKS = {"table1": lambda: FlexibleLink(TABLE1, 1), "paper": paper_link}
CASES = ([("pd", {})] + [("hybrid", {"law": law}) for law in SMC_LAWS]
         + [("hybrid", {"law": "paper", "actuation": "modal"}), ("fuzzy", {})])


def _ids(case):
    loop, kw = case
    return "-".join([loop] + [str(v) for v in kw.values()])


def _agree(a, b):
    """Every output of ``a`` equals ``b``'s to REL of its peak; the metrics to REL; same flags."""
    assert a.info["engine"] == "numpy" and b.info["engine"] == "scalar"
    assert a.diverged.tolist() == b.diverged.tolist()
    assert sorted(a.outputs) == sorted(b.outputs)
    for s, ya in a.outputs.items():
        yb = b.outputs[s]
        ok = np.isfinite(ya)
        assert np.array_equal(ok, np.isfinite(yb)), s
        peak = np.max(np.abs(ya[ok])) if ok.any() else 0.0
        assert np.max(np.abs(ya[ok] - yb[ok]), initial=0.0) <= REL * peak, s
    for k, va in a.metrics.items():
        if isinstance(va, str):
            assert b.metrics[k] == va
        else:
            np.testing.assert_allclose(b.metrics[k], va, rtol=REL, atol=1e-13, equal_nan=True,
                                       err_msg=k)
    for k in ("rhs_per_run", "split_steps", "step", "substeps_per_output", "substeps"):
        assert a.info.get(k) == b.info.get(k), k


def _pair(loop, **kw):
    a = simulate_batch(loop, outputs="all", engine="numpy", **kw)
    b = simulate_batch(loop, outputs="all", engine="scalar", **kw)
    return a, b


@pytest.mark.parametrize("plant", ["nonlinear", "linear"])
@pytest.mark.parametrize("link", sorted(LINKS))
@pytest.mark.parametrize("case", CASES, ids=_ids)
def test_scalar_engine_equals_the_numpy_engine(case, link, plant):
    loop, kw = case
    _agree(*_pair(loop, link=LINKS[link](), plant=plant, tf=TF, **kw))


@pytest.mark.parametrize("case", CASES, ids=_ids)
def test_two_modes_and_per_run_parameters(case):
    """n = 2 (the unrolled right-hand side of two modes) and a batch of three runs with its
    own gains and plants (controller_model='plant': the controllers' model is each run's)."""
    loop, kw = case
    two = FlexibleLink(TABLE1, 2)
    p = {"reference": [0.5, 1.0, 1.5], "link_payload_mass": [0.03, 0.045, 0.06]}
    if loop != "fuzzy":
        p["kp"] = [4.0, 5.0, 6.0]
    a, b = _pair(loop, link=two, params=p, tf=1.0, controller_model="plant", **kw)
    assert b.info["chunk_size"] == 1
    _agree(a, b)


def test_diverged_runs_and_metrics_only():
    p = {"reference": [0.5, 3.0]}
    a, b = _pair("pd", params=p, tf=2.0, max_state=2.0)
    assert b.diverged.tolist() == [False, True]
    _agree(a, b)
    a = simulate_batch("hybrid", p, law="zero-offset", tf=2.0, outputs=(), engine="numpy")
    b = simulate_batch("hybrid", p, law="zero-offset", tf=2.0, outputs=(), engine="scalar")
    for k, v in a.metrics.items():
        if not isinstance(v, str):
            np.testing.assert_allclose(b.metrics[k], v, rtol=REL, atol=1e-13, err_msg=k)


def test_auto_rule_small_batches_run_on_plain_floats(monkeypatch):
    monkeypatch.setattr(batch_mod, "_numba_available", lambda: False)
    small = simulate_batch("pd", {"kp": np.linspace(4.0, 6.0, SCALAR_AUTO_MAX_RUNS)}, tf=0.5)
    large = simulate_batch("pd", {"kp": np.linspace(4.0, 6.0, SCALAR_AUTO_MAX_RUNS + 1)}, tf=0.5)
    assert small.info["engine"] == "scalar" and small.info["chunk_size"] == 1
    assert large.info["engine"] == "numpy"
    assert simulate_batch("fuzzy", tf=0.2).info["engine"] == "scalar"
