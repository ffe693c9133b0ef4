"""Results as DataFrames (and xarray), the CSVs written from them, progress bars, qmc samplers,
and the library trapezoid and ZOH checked against the hand-written formulas they replaced."""

import sys

import control as ct
import numpy as np
import pandas as pd
import pytest
import scipy.linalg

import flexctl
from flexctl.sampling import zoh_matrices
from flexctl.sim.metrics import _trapz
from flexctl.studies.frames import COMPARE_TABLES
from flexctl.studies.sweeps import _design
from flexctl.studies.verdict import TABLE_LEGENDS


@pytest.fixture(scope="module")
def compared(tmp_path_factory):
    out = tmp_path_factory.mktemp("cmp")
    return flexctl.compare(out, plant="both", tf=1.5, figures=False, formats=("md", "csv", "json")), out


@pytest.mark.parametrize("table, name", [("metrics", "metrics"), ("claims", "claims"),
                                         ("by_reading", "claims_by_reading")])
def test_compare_csv_round_trips_to_the_frame(compared, table, name):
    res, out = compared
    frame = res.to_frame(table)
    assert isinstance(frame, pd.DataFrame) and table in COMPARE_TABLES
    rows = {"metrics": res.rows, "claims": res.claims, "by_reading": res.by_reading}[table]
    assert list(frame.columns) == list(rows[0]) and len(frame) == len(rows)
    read = pd.read_csv(out / f"{name}.csv")
    pd.testing.assert_frame_equal(read, frame, check_dtype=False)        # floats: exact (repr)
    md = (out / f"{name}.md").read_text()
    legend = TABLE_LEGENDS[name]                   # the glossary, then a blank line, then the table
    assert md.startswith(legend.rstrip("\n") + "\n\n|")
    table = md[len(legend.rstrip("\n")) + 2:].splitlines()
    assert table[0] == "| " + " | ".join(frame.columns) + " |"
    assert len(table) == len(frame) + 2


def test_compare_files_are_the_frames_written_out(compared, tmp_path):
    """compare writes its tables from the rows (no pandas import): the same bytes as write_frame."""
    from flexctl.studies.frames import COMPARE_FILES, write_frame

    res, out = compared
    for table, name in COMPARE_FILES.items():
        for p in write_frame(res.to_frame(table), tmp_path, name, ("md", "csv", "json"),
                             legend=TABLE_LEGENDS[name]):
            assert (out / p.name).read_bytes() == p.read_bytes(), p.name


def test_metrics_frame_holds_the_metrics(compared):
    res, _ = compared
    f = res.to_frame().set_index(["plant", "controller"])
    for (plant, ctrl), m in res.metrics.items():
        assert f.loc[(plant, ctrl), "iae"] == m.iae
        assert f.loc[(plant, ctrl), "peak_torque_Nm"] == m.peak_torque
    assert f["law"].isna().sum() == 4                    # PD only and fuzzy: no law (empty cell)


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep")
    res = flexctl.sweep({"link_payload_mass": [0.0, 0.3], "kp": [4.0, 5.0, 6.0]}, ("pd", "hybrid"),
                        tf=1.0, workers=0, progress=False, figure=False, out=out)
    return res, out


def test_sweep_csv_round_trips_to_the_frame(swept):
    res, out = swept
    frame = res.to_frame()
    assert len(frame) == 12 and list(frame.columns) == list(res.table)
    read = pd.read_csv(out / "sweep_metrics.csv")
    if "error" in read:            # an empty cell: no error ('' in the frame, NaN when read back)
        read["error"] = read["error"].astype(object).where(read["error"].notna(), "")
    pd.testing.assert_frame_equal(read, frame, check_dtype=False)
    sel = frame[(frame.controller == "pd") & (frame.kp == 6.0) & (frame.link_payload_mass == 0.3)]
    one = flexctl.simulate_batch("pd", {"kp": 6.0, "link_payload_mass": 0.3}, tf=1.0)
    assert sel["iae"].item() == pytest.approx(one.metrics["iae"][0], rel=1e-12)


def test_sweep_to_xarray_has_one_dimension_per_swept_key(swept):
    pytest.importorskip("xarray")
    res, _ = swept
    ds = res.to_xarray()
    assert dict(ds.sizes) == {"controller": 2, "link_payload_mass": 2, "kp": 3}
    f = res.to_frame()
    want = f[(f.controller == "hybrid") & (f.kp == 5.0) & (f.link_payload_mass == 0.0)]["iae"].item()
    assert float(ds["iae"].sel(controller="hybrid", kp=5.0, link_payload_mass=0.0)) == want
    mc = flexctl.sweep({"kp": [3.0, 6.0]}, "pd", monte_carlo=5, tf=0.5, workers=0, progress=False,
                       figure=False)
    assert dict(mc.to_xarray().sizes) == {"controller": 1, "point": 5}


def test_to_xarray_without_xarray_says_how_to_get_it(swept, monkeypatch):
    monkeypatch.setitem(sys.modules, "xarray", None)          # import xarray raises ImportError
    with pytest.raises(ImportError, match="pip install xarray"):
        swept[0].to_xarray()


# ------------------------------------------------------------------ progress bars
def test_progress_bars_on_request_and_quiet_otherwise(capsys):
    flexctl.simulate_batch("pd", {"kp": [4.0, 5.0, 6.0]}, tf=0.3, chunk_size=1, progress=True)
    assert "simulate_batch pd" in capsys.readouterr().err
    flexctl.simulate_batch("pd", {"kp": [4.0, 5.0, 6.0]}, tf=0.3, chunk_size=1)
    flexctl.sweep({"kp": [4.0, 5.0]}, "pd", tf=0.3, workers=0, progress=False, figure=False)
    assert capsys.readouterr().err == ""
    flexctl.sweep({"kp": [4.0, 5.0]}, "pd", tf=0.3, workers=0, chunk=1, figure=False)
    err = capsys.readouterr().err
    assert "sweep [" in err and "2/2 runs" in err and "2/2 chunks" in err
    flexctl.tune_fuzzy(omegas=(4.0,), integral_times=(1.0,), L_ratios=(1 / 8, 1 / 4),
                       L_vibs=(1e6, 1000.0), vib_integral_times=(float("inf"),), tf=1.0, progress=True)
    err = capsys.readouterr().err
    assert "tune_fuzzy" in err and "4/4" in err          # 2 + 2 candidates, every one counted


def test_cli_quiet_prints_no_progress(tmp_path, capsys):
    from flexctl.cli import main

    assert main(["sweep", "--controller", "pd", "--payload", "0:0.2:2", "--tf", "0.3", "--workers",
                 "0", "--out", str(tmp_path), "--quiet"]) == 0
    cap = capsys.readouterr()
    assert cap.err == "" and "2 runs (2 points x 1 controller) in 1 chunk" in cap.out
    assert "wrote 3 files" in cap.out


# ------------------------------------------------------------------ Monte Carlo samplers
@pytest.mark.parametrize("sampler", ["lhs", "sobol"])
def test_qmc_samplers_are_seeded_and_fill_the_box(sampler):
    grid = {"link_payload_mass": [0.0, 0.5], "kp": [3.0, 7.0]}
    a, _ = _design(grid, 16, 3, sampler)
    b, _ = _design(grid, 16, 3, sampler)
    c, _ = _design(grid, 16, 4, sampler)
    assert all(np.array_equal(a[k], b[k]) for k in grid)               # reproducible from the seed
    assert not np.array_equal(a["kp"], c["kp"])
    for k, (lo, hi) in grid.items():
        u = (a[k] - lo) / (hi - lo)
        assert np.all((u >= 0) & (u < 1))
        # stratified: each of the 16 equal bins of every axis holds exactly one point
        # (a Latin hypercube by construction; scrambled Sobol' for N = 2^4 points)
        assert np.array_equal(np.bincount(np.floor(16 * u).astype(int), minlength=16), np.ones(16))


def test_random_sampler_is_the_uniform_draws_it_always_was():
    grid = {"link_payload_mass": [0.0, 0.5]}
    pts, _ = _design(grid, 8, 0, "random")
    np.testing.assert_array_equal(pts["link_payload_mass"], np.random.default_rng(0).uniform(0.0, 0.5, 8))
    with pytest.raises(ValueError, match="sampler"):
        _design(grid, 8, 0, "halton")


def test_sweep_accepts_the_sampler():
    res = flexctl.sweep({"kp": [3.0, 7.0]}, "pd", monte_carlo=4, sampler="lhs", seed=1, tf=0.3,
                        workers=0, progress=False, figure=False)
    u = (res.points["kp"] - 3.0) / 4.0
    assert sorted(np.floor(4 * u).astype(int)) == [0, 1, 2, 3] and res.info["sampler"] == "lhs"


# ------------------------------------------------------------------ library trapezoid and ZOH
def _trapz_by_hand(y, t):
    """The hand-written trapezoid flexctl used before numpy.trapezoid: ½ Σ (y_k + y_{k+1}) Δt_k."""
    dt = np.diff(t)
    return 0.5 * (y[..., 1:] @ dt + y[..., :-1] @ dt)


def test_trapezoid_matches_the_hand_written_rule_and_the_closed_form():
    rng = np.random.default_rng(7)
    t = np.sort(rng.uniform(0.0, 3.0, 501))
    y = rng.normal(size=(4, 501))
    np.testing.assert_allclose(_trapz(y, t), _trapz_by_hand(y, t), rtol=1e-13, atol=1e-13)
    # t^2 on [0, 1] with N equal intervals: 1/3 + 1/(6 N^2) exactly
    n = 40
    tt = np.linspace(0.0, 1.0, n + 1)
    assert _trapz(tt ** 2, tt) == pytest.approx(1 / 3 + 1 / (6 * n ** 2), rel=1e-14)


def _zoh_by_hand(A, B, dt):
    """The hand-written ZOH flexctl used before scipy.signal.cont2discrete: one block expm."""
    n, m = B.shape
    big = np.zeros((n + m, n + m))
    big[:n, :n] = A * dt
    big[:n, n:] = B * dt
    E = scipy.linalg.expm(big)
    return E[:n, :n], E[:n, n:]


@pytest.mark.parametrize("n_modes", [1, 3])
def test_zoh_matches_the_hand_written_expm_and_python_control(n_modes):
    g = flexctl.FlexibleLink(flexctl.TABLE1, n_modes).linear()
    A, B = np.asarray(g.A), np.asarray(g.B)
    Ad, Bd = zoh_matrices(A, B, 1e-3)
    Ad0, Bd0 = _zoh_by_hand(A, B, 1e-3)
    np.testing.assert_allclose(Ad, Ad0, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(Bd, Bd0, rtol=1e-12, atol=1e-18)
    d = ct.sample_system(g, 1e-3, method="zoh")
    np.testing.assert_allclose(Ad, d.A, rtol=1e-12, atol=1e-15)
    # double integrator: Bd = (T^2/2, T) exactly
    Ad2, Bd2 = zoh_matrices([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], 0.1)
    np.testing.assert_allclose(Bd2.ravel(), [0.005, 0.1], rtol=1e-14)
    np.testing.assert_allclose(Ad2, [[1.0, 0.1], [0.0, 1.0]], rtol=1e-14)
