"""The optional numba engine (``simulate_batch(..., engine="numba")``) against the numpy engine.

The numba kernels (flexctl.sim._numba_continuous) are the one allowed second implementation of
the continuous loops' math; the numpy engine (flexctl.sim.engine_continuous, itself checked
against python-control in test_batch.py / test_switching.py) is their truth. Stated agreement:
relative 1e-12 of each signal's scale (measured: bit-identical on every case below on x86-64;
summation order may differ elsewhere). numba is in the ``dev`` extra, so the README's test line
runs them; skipped where numba is not installed, failed there on CI (``conftest.require_numba``).
The engine plumbing without numba is tested at the end (it runs everywhere).
"""

import importlib.util
import sys

import numpy as np
import pytest
from conftest import require_numba

from flexctl import TABLE1, FlexibleLink, paper_link, simulate_batch
from flexctl.sim import batch as batch_mod
from flexctl.vocabulary import BATCH_ENGINES

#: numba vs numpy, relative to max(1, max|signal|).
TOL_REL = 1e-12

CASES = [
    ("pd", "zero-offset", {}),
    ("hybrid", "sign", {}),
    ("hybrid", "zero-offset", {}),
    ("hybrid", "paper", {}),
    ("hybrid", "paper-saturated", {}),
    ("hybrid", ["zero-offset", "paper", "paper-saturated", "no-integral"], {}),
    ("hybrid", "paper", {"actuation": "modal"}),
    ("hybrid", "zero-offset", {"solver": "fixed-step"}),
    ("hybrid", "zero-offset", {"plant": "linear"}),
]


@pytest.fixture(scope="module")
def table1():
    return FlexibleLink(TABLE1, 1)


def _agree(a, b):
    assert a.output_labels == b.output_labels and set(a.outputs) == set(b.outputs)
    np.testing.assert_array_equal(a.diverged, b.diverged)
    for s, v in a.outputs.items():
        scale = max(1.0, float(np.nanmax(np.abs(v))))
        err = float(np.nanmax(np.abs(v - b.outputs[s])))
        assert err <= TOL_REL * scale, (s, err)
    for k, v in a.metrics.items():
        if not isinstance(v, str):
            np.testing.assert_allclose(b.metrics[k], v, rtol=1e-9, atol=1e-12, err_msg=k)


@pytest.mark.parametrize("loop, law, kw", CASES,
                         ids=["pd", "sign", "zero-offset", "paper", "paper-saturated", "mixed-laws",
                              "modal", "rk4-zero-offset", "linear"])
def test_numba_engine_equals_the_numpy_engine(table1, loop, law, kw):
    require_numba()
    p = {"kp": [4.0, 5.0, 6.0, 5.5], "reference": [1.0, -0.5, 1.2, 0.8],
         "link_EI": [11.82, 9.0, 14.0, 11.82]}
    a = simulate_batch(loop, p, law=law, link=table1, tf=3.0, outputs="all", engine="numpy", **kw)
    b = simulate_batch(loop, p, law=law, link=table1, tf=3.0, outputs="all", engine="numba", **kw)
    assert a.info["engine"] == "numpy" and b.info["engine"] == "numba"
    assert a.info["rhs_per_run"] == b.info["rhs_per_run"]      # the same steps and splits
    assert a.info.get("split_steps") == b.info.get("split_steps")
    _agree(a, b)


@pytest.mark.parametrize("law", ["zero-offset", "paper-saturated"])
def test_numba_engine_two_modes_other_links_one_run_and_divergence(law):
    require_numba()
    two = FlexibleLink(TABLE1, 2)
    for kw in ({"link": two}, {"link": [paper_link(), FlexibleLink(TABLE1, 1)]},
               {"link": two, "params": {"ks": 3.0}}):
        a = simulate_batch("hybrid", law=law, tf=1.5, outputs="all", engine="numpy", **kw)
        b = simulate_batch("hybrid", law=law, tf=1.5, outputs="all", engine="numba", **kw)
        _agree(a, b)
    p = {"reference": [0.5, 3.0]}
    a = simulate_batch("pd", p, tf=2.0, max_state=2.0, engine="numpy")
    b = simulate_batch("pd", p, tf=2.0, max_state=2.0, engine="numba")
    assert b.diverged.tolist() == [False, True]
    _agree(a, b)


def test_numba_tiles_lanes_crossing_at_different_steps_and_partial_tiles(table1):
    """Lanes of one tile cross |sigma| = 1 at different steps (only those redo the step), the last
    tile is partial (B not a multiple of the lanes) and a chunk spans two kernel blocks; per-run
    plants and controllers (controller_model="plant")."""
    require_numba()
    from flexctl.sim._numba_continuous import _BLOCK, _LANES

    B = _BLOCK + _LANES // 2 + 3                   # two blocks, the last tile partial
    assert B % _LANES
    rng = np.random.default_rng(7)
    p = {"kp": rng.uniform(3.0, 8.0, B), "reference": rng.uniform(0.5, 1.5, B),
         "ks": rng.uniform(0.3, 3.0, B), "lam": rng.uniform(2.0, 12.0, B),
         "phi": rng.uniform(0.02, 0.3, B), "link_EI": rng.choice([10.0, 11.82, 13.0], B)}
    kw = dict(law="zero-offset", link=table1, tf=1.5, outputs=("theta", "tau", "sigma_1"),
              controller_model="plant", chunk_size=B)
    a = simulate_batch("hybrid", p, engine="numpy", **kw)
    b = simulate_batch("hybrid", p, engine="numba", **kw)
    assert a.info["split_steps"] == b.info["split_steps"] > B      # many crossings ...
    assert a.info["rhs_per_run"] == b.info["rhs_per_run"]
    s = a.outputs["sigma_1"]
    outside = np.abs(s) > 1.0
    first = np.where(outside.any(axis=1), np.argmax(outside, axis=1), -1)
    # ... at different output steps across the runs (hence across the lanes of each tile)
    for t0 in range(0, B, _LANES):
        assert np.unique(first[t0:t0 + _LANES]).size > 1
    _agree(a, b)


@pytest.mark.parametrize("loop, law", [("hybrid", "paper"), ("fuzzy", "zero-offset")])
def test_numba_threads_run_chunks_side_by_side_with_the_same_runs(table1, loop, law):
    """numba.get_num_threads() threads take the chunks (the kernels release the GIL): every run,
    metric and divergence flag as on one thread, chunks assembled in order."""
    numba = require_numba()
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("numba allows one thread here (NUMBA_NUM_THREADS=1)")
    B = 150
    rng = np.random.default_rng(5)
    p = {"reference": rng.uniform(0.5, 1.5, B)}
    if loop == "hybrid":
        p["kp"] = rng.uniform(4.0, 6.0, B)
        p["kp"][7] = 1e7                     # one run diverges: flagged in its own chunk only
    kw = dict(law=law, link=table1, tf=1.0, engine="numba", chunk_size=64)
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = simulate_batch(loop, p, outputs=("theta", "tau"), **kw)
        numba.set_num_threads(2)
        two = simulate_batch(loop, p, outputs=("theta", "tau"), **kw)
        two_m = simulate_batch(loop, p, outputs=(), **kw)
    finally:
        numba.set_num_threads(before)
    assert one.info["threads"] == 1 and two.info["threads"] == 2 == two_m.info["threads"]
    assert one.info["chunk_size"] == 64 == two.info["chunk_size"]
    if loop == "hybrid":
        assert one.diverged[7] and one.diverged.sum() == 1
    np.testing.assert_array_equal(two.diverged, one.diverged)
    for s in ("theta", "tau"):
        np.testing.assert_array_equal(two.outputs[s], one.outputs[s])
    for k, v in one.metrics.items():
        if not isinstance(v, str):
            np.testing.assert_array_equal(two.metrics[k], v, err_msg=k)
            np.testing.assert_allclose(two_m.metrics[k], v, rtol=1e-12, atol=1e-12, err_msg=k)


def test_auto_engine_and_numba_without_numba(monkeypatch, table1):
    assert BATCH_ENGINES == ("auto", "numpy", "numba", "scalar")
    monkeypatch.setattr(batch_mod, "_numba_available", lambda: False)
    many = {"kp": np.linspace(4.0, 6.0, batch_mod.SCALAR_AUTO_MAX_RUNS + 1)}   # a few: "scalar"
    res = simulate_batch("pd", many, link=table1, tf=0.5)
    assert res.info["engine"] == "numpy" and res.info["threads"] == 1
    with pytest.raises(ImportError, match=r"flexctl\[fast\]"):
        simulate_batch("pd", link=table1, tf=0.5, engine="numba")
    with pytest.raises(ValueError, match="engine"):
        simulate_batch("pd", link=table1, tf=0.5, engine="cuda")
    # the fuzzy loop runs numpy unless a compiled fuzzy kernel exists
    res = simulate_batch("fuzzy", link=table1, tf=0.2, engine="numpy")
    assert res.info["engine"] == "numpy"


@pytest.mark.parametrize("ci, outcome", [("true", "fail"), ("1", "fail"), ("", "skip"), ("false", "skip")])
def test_without_numba_the_engine_tests_skip_for_users_and_fail_on_ci(monkeypatch, ci, outcome):
    """numba is in the dev extra: a CI run whose install lost it must not skip ~900 lines of kernels."""
    monkeypatch.setitem(sys.modules, "numba", None)      # import numba -> ImportError
    monkeypatch.setenv("CI", ci)
    expected = pytest.fail.Exception if outcome == "fail" else pytest.skip.Exception
    with pytest.raises(expected, match="numba"):
        require_numba()
    monkeypatch.undo()
    if importlib.util.find_spec("numba") is not None:
        assert require_numba().__name__ == "numba"      # installed (the dev extra): the module
