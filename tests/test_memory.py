"""Metrics accumulated as the runs go (:class:`flexctl.sim.engines.MetricsRecorder`) and the
memory of metrics-only batches.

The independent truth for the recorder is :func:`flexctl.sim.metrics.step_metrics_arrays` on
the whole recorded series (the metrics' one definition): every field, to rounding.

Memory is measured with ``tracemalloc`` (numpy's allocations are traced). A metrics-only run
of the numpy continuous engine with ``settle_about="reference"`` holds no series: θ is
streamed (``MetricsRecorder(theta="stream")``, :class:`~flexctl.sim.engines.ThetaStream`:
per-run sums, per-block min/max of θ, the engine's state every ~√(nT/2) samples for the replay
of the block of the last exit about θ(t_f)), in chunks of at most ``STREAM_CHUNK`` runs.
Otherwise (``settle_about="final"``, the fuzzy and numba engines) the θ series is kept
(8 bytes per sample: the settling time about θ(t_f) needs the past), ~20 kB per run at
tf = 10 s, 5 ms output, in chunks of at most ``METRICS_CHUNK`` (1024) runs. Either way the
peak does not grow with B. Measured at 10 000 PD runs, tf = 10 s, metrics only: 26 MB with
the θ series (918 MB before the recorder; 190 MB in one chunk of 10 000).
"""

import tracemalloc

import numpy as np
import pytest
from conftest import require_numba

import flexctl.sim.batch as batch_module
from flexctl import TABLE1, FlexibleLink
from flexctl.sim.batch import METRICS_CHUNK, STREAM_CHUNK, simulate_batch
from flexctl.sim.engines import MetricsRecorder, SeriesRecorder
from flexctl.sim.metrics import METRIC_FIELDS, step_metrics_arrays

MB = 2 ** 20
#: Peak bound of the 10 000-run metrics-only sweep (measured 26 MB).
PEAK_10K = 40 * MB
#: Allocations beside the recorders (models, eigenvalue blocks of the step rule, parameter table).
OVERHEAD = 16 * MB
#: Beside a chunk's recorder: the temporaries of step_metrics_arrays (row blocks of ~1 MB per
#: array) and the engine's state arrays, independent of B (measured 5.3 MB).
FIXED = 8 * MB


def _responses(rng, nb, nT):
    t = np.linspace(0.0, 10.0, nT)
    ref = rng.uniform(0.5, 2.0, nb) * rng.choice([-1.0, 1.0], nb)
    rate = rng.uniform(0.3, 3.0, (nb, 1))
    wd = rng.uniform(0.5, 6.0, (nb, 1))
    th = ref[:, None] * (1 - np.exp(-rate * t) * np.cos(wd * t)) + 0.01 * rng.standard_normal((nb, nT))
    if nb > 2:
        th[1] = ref[1] * (1 - np.exp(-0.3 * t))           # monotone, slow: settles late or never
        th[2, -40:] = th[2, -41]                           # flat tail
    tau = rng.standard_normal((nb, nT)) * np.exp(-t)
    w = 0.01 * rng.standard_normal((nb, nT))
    return t, th, ref, tau, w


def _feed(rec, th, tau, w, by_block, **result_kw):
    """Write the series into ``rec`` (in blocks of 37 samples, or sample by sample) and return
    ``rec.result(**result_kw)``."""
    nb, nT = th.shape
    if by_block:
        for k0 in range(0, nT, 37):
            for s, v in (("theta", th), ("tau", tau), ("w_tip", w)):
                rec.write_block(k0, s, v[:, k0:k0 + 37].T)
    else:
        for k in range(nT):
            for s, v in (("theta", th), ("tau", tau), ("w_tip", w)):
                rec.write(k, s, v[:, k] if nb > 1 else float(v[0, k]))
    return rec.result(**result_kw)


def _assert_same_metrics(got, want, rtol=1e-12):
    assert set(got) == set(METRIC_FIELDS) == set(want)
    for k in METRIC_FIELDS:
        if isinstance(want[k], str):
            assert got[k] == want[k]
        else:
            np.testing.assert_allclose(got[k], want[k], rtol=rtol, atol=0.0, equal_nan=True, err_msg=k)


@pytest.mark.parametrize("nb, nT, block, band, about, residual_after, by_block", [
    (40, 2001, 64, 0.02, "reference", None, False),
    (40, 2001, 64, 0.03, "final", 2.5, True),
    (7, 700, 5, 0.05, "reference", 0.0, False),
    (1, 300, 2, 0.02, "final", None, False),          # one run: plain floats are written
    (5, 401, 64, 0.1, "reference", 9.99, True),       # the residual window holds the last sample only
])
def test_recorder_equals_step_metrics_arrays(nb, nT, block, band, about, residual_after, by_block):
    rng = np.random.default_rng(nb + nT)
    t, th, ref, tau, w = _responses(rng, nb, nT)
    want = step_metrics_arrays(t, th, ref, band, tau=tau, w_tip=w, residual_after=residual_after,
                               settle_about=about)
    rec = MetricsRecorder(t, nb, ref, band, residual_after=residual_after, settle_about=about, block=block)
    _assert_same_metrics(_feed(rec, th, tau, w, by_block), want)


def _series_replay(th):
    """A replay from the true series: θ (m + 1, P) at k0 .. k0+m of each run (clipped at the end)."""
    def replay(runs, k0, m):
        idx = np.minimum(np.asarray(k0)[None, :] + np.arange(m + 1)[:, None], th.shape[1] - 1)
        return th[runs[None, :], idx]
    return replay


@pytest.mark.parametrize("nb, nT, block, band, residual_after, by_block", [
    (40, 2001, 64, 0.02, None, False),
    (40, 2001, 64, 0.03, 2.5, True),                  # a band of its own beside 2 % and 5 %
    (7, 700, 5, 0.05, 0.0, False),
    (5, 401, 64, 0.1, 9.99, True),
])
def test_streamed_theta_equals_step_metrics_arrays(nb, nT, block, band, residual_after, by_block):
    rng = np.random.default_rng(nb + nT)
    t, th, ref, tau, w = _responses(rng, nb, nT)
    th[3, 100:] = np.nan                               # a diverged run: NaN metrics
    want = step_metrics_arrays(t, th, ref, band, tau=tau, w_tip=w, residual_after=residual_after)
    rec = MetricsRecorder(t, nb, ref, band, residual_after=residual_after, block=block, theta="stream")
    assert rec.theta is None and rec.checkpoint_every == MetricsRecorder.stream_every(nT)
    replayed = []
    replay = _series_replay(th)

    def spy(runs, k0, m):
        replayed.append(runs.size)
        return replay(runs, k0, m)

    _assert_same_metrics(_feed(rec, th, tau, w, by_block, replay=spy), want)
    assert replayed == [2 * (nb - 1)]                  # one block per run and final band (2 %, 5 %)


def test_streamed_theta_needs_the_reference_band_and_the_replay():
    t = np.linspace(0, 1, 11)
    with pytest.raises(ValueError, match="settle_about='reference'"):
        MetricsRecorder(t, 2, settle_about="final", theta="stream")
    rec = MetricsRecorder(t, 2, theta="stream")
    for k in range(11):
        for s in ("theta", "tau", "w_tip"):
            rec.write(k, s, np.full(2, t[k]))
    with pytest.raises(ValueError, match="replay"):
        rec.result()
    rec = MetricsRecorder(t, 2, theta="stream")
    for k in range(11):
        for s in ("theta", "tau", "w_tip"):
            rec.write(k, s, np.full(2, t[k]))
    with pytest.raises(RuntimeError, match="reproduce"):        # a replay that is not the run
        rec.result(replay=lambda runs, k0, m: np.ones((m + 1, runs.size)))


def test_recorder_wants_the_samples_in_order():
    rec = MetricsRecorder(np.linspace(0, 1, 11), 2)
    rec.write(0, "tau", np.zeros(2))
    with pytest.raises(ValueError, match="index 2, expected 1"):
        rec.write(2, "tau", np.zeros(2))


@pytest.fixture(scope="module")
def link1():
    return FlexibleLink(TABLE1, 1)


@pytest.mark.parametrize("loop, params, kw", [
    ("pd", {"kp": [3.0, 5.0, 7.0], "reference": [1.0, -0.5, 2.0]}, {}),
    ("hybrid", {"ks": [3.0, 4.0, 5.0], "link_payload_mass": [0.0, 0.2, 0.5]}, {"settle_about": "final"}),
    ("hybrid", {"ks": [3.0, 4.0, 5.0], "link_payload_mass": [0.0, 0.2, 0.5]}, {}),      # θ streamed
    ("hybrid", {"kp": [3.0, 5.0, 7.0], "reference": [1.0, -0.5, 2.0]},
     {"law": "paper-saturated", "band": 0.03}),                                           # replayed branches
    ("hybrid", {"kp": [3.0, 5.0, 7.0]}, {"law": "sign", "solver": "fixed-step"}),
    ("fuzzy", {"vib_kud": [0.1, 0.12, 0.14], "reference": [1.0, 0.5, -1.5]}, {"band": 0.05}),
    ("fuzzy", {"hub_kupi": [1.5e-5, 5e-2, 1.0]}, {"max_state": 50.0}),     # diverging runs
], ids=["pd", "hybrid-final", "hybrid-stream", "saturated-stream", "sign-stream", "fuzzy-5pct",
        "fuzzy-diverged"])
@pytest.mark.parametrize("engine", ["numpy", "scalar"])
def test_metrics_only_batch_equals_the_series_path(link1, loop, params, kw, engine):
    kw = {**kw, "engine": engine}
    series = simulate_batch(loop, params, link=link1, tf=2.0, outputs=("theta", "tau", "w_tip"), **kw)
    only = simulate_batch(loop, params, link=link1, tf=2.0, outputs=(), **kw)
    assert only.outputs == {}
    np.testing.assert_array_equal(only.diverged, series.diverged)
    if "max_state" in kw:
        assert series.diverged.any() and not series.diverged.all()
    # and the series path is step_metrics_arrays of its own series
    want = step_metrics_arrays(series.time, series.outputs["theta"], series.params["reference"],
                               kw.get("band", 0.02), tau=series.outputs["tau"], w_tip=series.outputs["w_tip"],
                               residual_after=series.metrics["residual_after"][0],
                               settle_about=kw.get("settle_about", "reference"))
    # numpy: one chunk of 3 runs, the same reductions bit for bit; scalar: chunks of one run,
    # whose per-run sums differ from the 3-run reductions in the last bit
    _assert_same_metrics(series.metrics, want, rtol=0 if engine == "numpy" else 1e-15)
    _assert_same_metrics(only.metrics, want)


def test_metrics_only_checks_its_arguments_before_running(link1):
    with pytest.raises(ValueError, match="band"):
        simulate_batch("pd", {"kp": [4.0]}, link=link1, tf=1.0, outputs=(), band=1.5)


def _peak(f):
    tracemalloc.start()
    try:
        res = f()
        return res, tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def _metrics_only_peak(link, B, tf, settle_about="final"):
    simulate_batch("pd", {"kp": [4.0, 5.0]}, link=link, tf=0.5, outputs=())    # imports, caches
    res, peak = _peak(lambda: simulate_batch("pd", {"kp": np.linspace(3, 7, B)}, link=link, tf=tf,
                                             outputs=(), engine="numpy",    # its chunk rule
                                             settle_about=settle_about))
    nT = res.time.size
    assert res.info["chunk_size"] == min(B, METRICS_CHUNK if settle_about == "final" else STREAM_CHUNK)
    assert np.all(np.isfinite(res.metrics["settling_time"]))
    return peak, nT


def test_metrics_only_memory_per_run_is_the_theta_series(link1):
    B = 1000
    peak, nT = _metrics_only_peak(link1, B, 10.0)
    assert peak <= B * MetricsRecorder.bytes_per_run(nT) + OVERHEAD, peak / MB
    assert peak <= B * 30e3, peak / MB                 # ~20 kB per run (96 kB before)


def test_streamed_metrics_hold_no_series(link1):
    # settle_about="reference" on the numpy continuous engine: no θ series; the peak at 1000 runs
    # (one chunk) is under that of the θ series alone (8 MB)
    B = 1000
    peak, nT = _metrics_only_peak(link1, B, 10.0, settle_about="reference")
    streamed = MetricsRecorder.bytes_per_run(nT, theta="stream", state_rows=6)
    assert streamed < MetricsRecorder.bytes_per_run(nT) / 2
    assert peak < B * 8 * nT, peak / MB


@pytest.mark.slow
@pytest.mark.parametrize("settle_about", ["final", "reference"])
def test_10000_run_metrics_only_sweep_stays_under_the_stated_peak(link1, settle_about):
    B = 10_000
    peak, nT = _metrics_only_peak(link1, B, 10.0, settle_about)
    assert peak <= PEAK_10K, peak / MB
    if settle_about == "final":
        # constant in B: one chunk's recorder (and the (B,) parameter and metric arrays)
        assert peak <= METRICS_CHUNK * MetricsRecorder.bytes_per_run(nT) + OVERHEAD, peak / MB


@pytest.mark.parametrize("outputs, settle_about, budget", [
    ((), "final", 3 * MB), (("theta",), "reference", 3 * MB), ((), "reference", MB // 2)])
def test_chunk_rule_counts_what_a_chunk_holds(monkeypatch, link1, outputs, settle_about, budget):
    monkeypatch.setattr(batch_module, "MEMORY_BUDGET", budget)
    B, tf = 300, 4.0
    simulate_batch("pd", {"kp": [4.0, 5.0]}, link=link1, tf=0.5, outputs=outputs)
    res, peak = _peak(lambda: simulate_batch("pd", {"kp": np.linspace(3, 7, B)}, link=link1, tf=tf,
                                             outputs=outputs, engine="numpy",   # its chunk rule
                                             settle_about=settle_about))
    nT = res.time.size
    stream = not outputs and settle_about == "reference"
    per_run = (MetricsRecorder.bytes_per_run(nT, theta="stream", state_rows=6) if stream else
               MetricsRecorder.bytes_per_run(nT) if not outputs else
               SeriesRecorder.bytes_per_run(list(outputs) + ["tau", "w_tip"], nT))
    assert res.info["chunk_size"] == budget // per_run < B
    kept = B * nT * 8 * len(outputs)                   # the returned series themselves
    assert peak <= budget + kept + FIXED, (peak / MB, kept / MB)


def test_numba_metrics_only_memory_stays_bounded(link1):
    require_numba()
    simulate_batch("pd", {"kp": [4.0, 5.0]}, link=link1, tf=0.5, outputs=(), engine="numba")
    B = 2000
    res, peak = _peak(lambda: simulate_batch("pd", {"kp": np.linspace(3, 7, B)}, link=link1, tf=10.0,
                                             outputs=(), engine="numba"))
    # one kernel block (128 runs) per chunk, a chunk per thread: their buffers and recorders
    assert res.info["engine"] == "numba" and res.info["chunk_size"] == 128
    assert peak <= 40 * MB, peak / MB                   # 27 MB measured at B = 10 000 (2 threads)
    ref = simulate_batch("pd", {"kp": np.linspace(3, 7, B)}, link=link1, tf=10.0, outputs=(),
                         engine="numpy")
    for k in ("settling_time", "overshoot", "peak_torque", "residual_vibration"):
        # same series to rounding (overshoot in %: 2e-14 % measured on 6 runs of 2000, i.e. 2e-16 rad)
        np.testing.assert_allclose(res.metrics[k], ref.metrics[k], rtol=1e-12, atol=1e-9)


def test_recorder_into_a_given_theta_store():
    """``theta_store=`` (one buffer for a batch's chunks): the same metrics; a wrong shape is refused."""
    rng = np.random.default_rng(11)
    t, th, ref, tau, w = _responses(rng, 6, 500)
    want = _feed(MetricsRecorder(t, 6, ref), th, tau, w, True)
    store = np.full((500, 9), np.nan)[:, :6]           # a view of a wider buffer, as batch passes
    _assert_same_metrics(_feed(MetricsRecorder(t, 6, ref, theta_store=store), th, tau, w, True), want,
                         rtol=0)
    with pytest.raises(ValueError, match="theta_store must have shape"):
        MetricsRecorder(t, 6, ref, theta_store=np.empty((500, 5)))


def test_rows_into_a_buffer():
    from flexctl.sim.engines import rows

    v = np.random.default_rng(2).normal(size=(700, 130))        # partial tiles in both axes
    out = np.empty((130, 700))
    assert rows(v, out=out) is out
    np.testing.assert_array_equal(out, v.T)
    np.testing.assert_array_equal(rows(v[:, 3:70]), v[:, 3:70].T)


@pytest.mark.parametrize("engine", ["numpy", "numba"])
def test_metrics_only_chunks_share_one_theta_buffer(link1, engine):
    """Several chunks (the last one partial) through the one θ buffer: the series path's metrics."""
    if engine == "numba":
        require_numba()
    params = {"reference": [1.0, 0.5, -1.5, 0.8, 1.2], "hub_kupi": [1.5e-5, 1.2e-5, 1.8e-5, 5e-2, 1.4e-5]}
    kw = dict(link=link1, tf=1.0, engine=engine, max_state=50.0)
    series = simulate_batch("fuzzy", params, outputs=("theta", "tau", "w_tip"), **kw)
    only = simulate_batch("fuzzy", params, outputs=(), chunk_size=2, **kw)
    assert only.info["chunk_size"] == 2
    np.testing.assert_array_equal(only.diverged, series.diverged)
    _assert_same_metrics(only.metrics, series.metrics)
