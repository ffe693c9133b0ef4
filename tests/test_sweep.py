"""flexctl.sweep and `flexctl sweep`: chunks on executors (process pool, Dask), Monte Carlo, files, bad input.

Independent truths used here: a study run as one chunk in this process is the
reference for the same study cut into chunks on a process pool or a Dask
LocalCluster (each run is independent, so only rounding may differ), and
simulate_batch of the design points for the table's numbers.
"""

import concurrent.futures as cf
import csv

import numpy as np
import pytest
from conftest import assert_cli_fails_with_one_line

from flexctl import TABLE1, FlexibleLink, paper_link, simulate_batch, sweep
from flexctl.cli import main
from flexctl.studies.sweeps import parse_range

TF = 1.0
GRID = {"link_payload_mass": [0.0, 0.25, 0.5], "link_EI_scale": [0.8, 1.2]}


def _same_tables(a, b, rtol=1e-12):
    assert list(a.table) == list(b.table)
    for k in a.table:
        x, y = a.table[k], b.table[k]
        if x.dtype == object:
            assert (x == y).all(), k
        else:
            np.testing.assert_allclose(x.astype(float), y.astype(float), rtol=rtol, atol=1e-15,
                                       err_msg=k)


@pytest.fixture(scope="module")
def one_chunk():
    return sweep(GRID, "all", tf=TF, chunk=1000, workers=0, progress=False, figure=False)


def test_table_is_the_batch_of_the_design_points(one_chunk):
    res = one_chunk
    assert res.controllers == ["hybrid", "fuzzy", "pd"]
    assert len(res.table["controller"]) == 3 * 6 and res.info["points"] == 6
    # full grid in product order; EI from the scale
    np.testing.assert_array_equal(res.column("pd", "link_payload_mass"), [0, 0, .25, .25, .5, .5])
    np.testing.assert_allclose(res.column("pd", "link_EI"), np.tile([0.8, 1.2], 3) * TABLE1.EI)
    ref = simulate_batch("pd", {"link_payload_mass": res.column("pd", "link_payload_mass"),
                                "link_EI": res.column("pd", "link_EI")}, tf=TF, outputs=())
    np.testing.assert_allclose(res.column("pd", "iae").astype(float), ref.metrics["iae"], rtol=1e-12)
    assert not res.column("hybrid", "diverged").astype(bool).any()


def test_chunks_on_a_process_pool_give_the_same_numbers(one_chunk):
    with cf.ProcessPoolExecutor(max_workers=2) as pool:
        res = sweep(GRID, "all", tf=TF, chunk=4, executor=pool, progress=False, figure=False)
    assert res.info["chunks"] == 3 * 2 and res.info["executor"] == "ProcessPoolExecutor"
    _same_tables(res, one_chunk)


def test_default_local_pool(one_chunk):
    res = sweep(GRID, "all", tf=TF, chunk=5, workers=2, progress=False, figure=False)
    assert res.info["executor"] == "ProcessPoolExecutor" and res.info["chunks"] == 6
    _same_tables(res, one_chunk)


def test_dask_local_cluster_equals_the_local_run(one_chunk):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        res = sweep(GRID, "all", tf=TF, chunk=3, executor=client.get_executor(), progress=False,
                    figure=False)
    assert res.info["chunks"] == 3 * 2
    _same_tables(res, one_chunk)


def test_monte_carlo_draws_in_the_ranges_reproducibly():
    kw = dict(monte_carlo=7, seed=3, tf=TF, workers=0, progress=False, figure=False)
    a = sweep(GRID, "pd", **kw)
    b = sweep(GRID, "pd", **kw)
    c = sweep(GRID, "pd", **{**kw, "seed": 4})
    m = a.column("pd", "link_payload_mass")
    assert m.size == 7 and np.all((m >= 0) & (m <= 0.5))
    s = a.column("pd", "link_EI_scale")
    assert np.all((s >= 0.8) & (s <= 1.2))
    _same_tables(a, b, rtol=0)
    assert not np.array_equal(m, c.column("pd", "link_payload_mass"))


def test_gain_sweep_and_progress_callback():
    seen = []
    res = sweep({"kp": [3.0, 5.0, 8.0]}, ["pd", "hybrid"], tf=TF, workers=0, chunk=2,
                progress=lambda done, total: seen.append((done, total)), figure=False)
    assert seen[-1] == (6, 6) and len(seen) == 4
    ts = res.column("pd", "iae").astype(float)
    assert ts[0] > ts[1] > ts[2]         # stiffer PD, smaller error integral


def test_files_only_metrics_unless_series_are_asked(tmp_path, capsys):
    res = sweep({"link_payload_mass": [0.0, 0.5]}, "pd", tf=TF, workers=0, out=tmp_path,
                progress=True)
    names = sorted(p.name for p in res.files)
    assert names == ["sweep.png", "sweep_manifest.json", "sweep_metrics.csv"]
    assert sorted(p.name for p in tmp_path.iterdir()) == names      # every file written is listed
    assert "sweep [" in capsys.readouterr().err
    res = sweep({"link_payload_mass": [0.0, 0.5, 0.2]}, "pd", tf=TF, workers=0, chunk=2,
                out=tmp_path / "s", save_series=True, progress=False, figure=False)
    npz = sorted(p for p in res.files if p.suffix == ".npz")
    assert [p.name for p in npz] == ["series_pd_0.npz", "series_pd_1.npz"]
    with np.load(npz[1]) as z:
        assert z["theta"].shape == (1, z["time"].size) and z["point"].tolist() == [2]
        assert set(z.files) == {"time", "point", "theta", "tau", "w_tip"}


@pytest.mark.parametrize("kwargs, match", [
    ({"grid": {}}, "grid"),
    ({"grid": {"link_payload_mass": []}}, r"grid\['link_payload_mass'\] is empty"),
    ({"grid": {"link_payload_mass": [0.0, np.nan]}}, r"grid\['link_payload_mass'\]"),
    ({"grid": {"kp": [1.0]}, "controllers": "fuzzy"}, "'kp' is not a parameter of the 'fuzzy'"),
    ({"grid": {"link_nope_scale": [1.0]}}, "link_nope"),
    ({"grid": {"link_payload_mass": [0.1]}, "controllers": "nope"}, "controller"),   # lqr: registered
    ({"grid": {"kp": [1.0]}, "controllers": "lqg"}, "'kp' is not a parameter of the 'lqg'"),
    ({"grid": {"link_payload_mass": [0.1]}, "chunk": 0}, "chunk"),
    ({"grid": {"link_payload_mass": [0.1]}, "monte_carlo": 0}, "monte_carlo"),
    ({"grid": {"link_payload_mass": [0.1]}, "save_series": True}, "out"),
    ({"grid": {"link_payload_mass": [-0.1]}}, r"params\['link_payload_mass'\]"),
    # the scale keys through simulate_batch's parser (flexctl.sim.scales.resolve_scales)
    ({"grid": {"link_EI_scale": [1.0, 0.0]}}, r"grid\['link_EI_scale'\] must be a finite number in "
                                               r"\(0, inf\)"),
    ({"grid": {"link_EI_scale": [1.0], "link_EI": [10.0]}}, r"grid gives both 'link_EI' and 'link_EI_scale'"),
    ({"grid": {"link_EI_scale": [1.0]}, "link": paper_link()}, r"grid\['link_EI_scale'\]: the link is "
                                                               r"paper_link"),
])
def test_bad_input_names_the_parameter(kwargs, match):
    kw = {"controllers": "pd", "tf": 0.5, "workers": 0, "progress": False, "figure": False, **kwargs}
    with pytest.raises((ValueError, TypeError), match=match):
        sweep(**kw)


def test_sweep_and_simulate_batch_read_scale_keys_alike():
    grid = {"link_EI_scale": [0.5, 2.0], "link_damping_scale": [3.0]}
    res = sweep(grid, "pd", tf=1.0, workers=0, progress=False, figure=False)
    ref = simulate_batch("pd", {"link_EI_scale": [0.5, 2.0], "link_damping_scale": 3.0}, tf=1.0)
    np.testing.assert_allclose(res.column("pd", "link_EI").astype(float), [5.91, 23.64], rtol=1e-15)
    np.testing.assert_allclose(res.column("pd", "link_damping").astype(float), 0.3, rtol=1e-15)
    np.testing.assert_array_equal(res.column("pd", "iae").astype(float), ref.metrics["iae"])


def test_parse_range():
    np.testing.assert_allclose(parse_range("0:0.5:6"), np.linspace(0, 0.5, 6))
    np.testing.assert_allclose(parse_range("0.1,0.3"), [0.1, 0.3])
    for bad in ("0:1:0", "1:0:3", "a:b:c", "0:1", "", "nan"):
        with pytest.raises(ValueError, match="--payload"):
            parse_range(bad, "--payload")


# ------------------------------------------------------------------ CLI
def test_cli_sweep_end_to_end(tmp_path, capsys):
    out = tmp_path / "sw"
    code = main(["sweep", "--controller", "all", "--payload", "0:0.5:2", "--ei-scale", "0.8:1.2:2",
                 "--tf", "1", "--out", str(out), "--workers", "2", "--chunk", "3", "--quiet"])
    assert code == 0
    text = capsys.readouterr().out
    assert "12 runs (4 points x 3 controllers)" in text and "wrote 3 files" in text
    with open(out / "sweep_metrics.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 12 and {r["controller"] for r in rows} == {"hybrid", "fuzzy", "pd"}
    assert {"settling_time", "residual_vibration", "link_EI", "link_EI_scale"} <= set(rows[0])
    assert (out / "sweep.png").stat().st_size > 10_000
    ref = simulate_batch("hybrid", {"link_payload_mass": 0.5, "link_EI": 1.2 * TABLE1.EI}, tf=1.0,
                         link=FlexibleLink(TABLE1, 1))
    row = [r for r in rows if r["controller"] == "hybrid"][-1]
    assert float(row["iae"]) == pytest.approx(ref.metrics["iae"][0], rel=1e-12)


def test_cli_sweep_monte_carlo_and_series(tmp_path, capsys):
    out = tmp_path / "mc"
    assert main(["sweep", "--controller", "pd", "--payload", "0:0.5:2", "--monte-carlo", "3",
                 "--seed", "1", "--tf", "1", "--out", str(out), "--workers", "0", "--save-series"]) == 0
    assert "sweep [" in capsys.readouterr().err
    assert (out / "series_pd_0.npz").exists()


@pytest.mark.parametrize("argv", [
    ["sweep", "--payload", "0:0.5:0"],
    ["sweep", "--payload", "abc"],
    ["sweep", "--controller", "nope", "--payload", "0:1:2"],       # lqr is registered (issue 22)
    ["sweep"],
    ["sweep", "--payload", "0:0.5:2", "--chunk", "0"],
    ["sweep", "--param", "kp", "--controller", "pd"],
    ["sweep", "--param", "kp=1:2:2", "--controller", "fuzzy"],
    ["sweep", "--payload", "0:0.5:2", "--out", "/proc/forbidden/dir", "--tf", "0.1"],
])
def test_cli_sweep_bad_input_exit_2_one_line(argv, capsys):
    assert_cli_fails_with_one_line(argv, capsys)
