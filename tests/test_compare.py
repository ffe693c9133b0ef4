"""`flexctl compare`: end to end, metrics equal the responses, claims rules, bad input."""

import csv
import json
import math

import numpy as np
import pytest
from conftest import assert_cli_fails_with_one_line

from flexctl.cli import main
from flexctl.sim.metrics import step_metrics
from flexctl.studies.comparison import (
    CONTROLLERS,
    OWN_HYBRID_CLAIMS,
    check_claims,
    claims_by_reading,
    compare,
)

TF = 1.5


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    code = main(["compare", "--out", str(out), "--tf", str(TF), "--plant", "both",
                 "--format", "json"])
    return out, code


def test_cli_writes_every_promised_file(run):
    out, code = run
    assert code == 0
    for plant in ("consistent", "paper"):
        for fig in ("fig4_tracking", "fig5_vibration", "fig6_torque", "fig7_errors"):
            p = out / f"{fig}_{plant}.png"
            assert p.exists() and p.stat().st_size > 10_000, p
    for table in ("metrics", "claims", "claims_by_reading"):
        for ext in ("md", "csv", "json"):
            assert (out / f"{table}.{ext}").exists()


def test_csv_metrics_equal_metrics_of_the_responses(run):
    out, _ = run
    with open(out / "metrics.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert {(r["plant"], r["controller"]) for r in rows} == {
        (p, c) for p in ("consistent", "paper") for c in CONTROLLERS}
    # recompute every row of one plant from fresh responses with the library (same settings)
    res = compare(None, plant="paper", tf=TF, figures=False)
    for (plant, ctrl), resp in res.responses.items():
        m = step_metrics(resp, 1.0, 0.02, residual_after=min(3.0, TF / 2))
        m5 = step_metrics(resp, 1.0, 0.05, residual_after=min(3.0, TF / 2))
        row = next(r for r in rows if r["plant"] == plant and r["controller"] == ctrl)
        for col, val in [("settling_2pct_s", m.settling_time), ("settling_5pct_s", m5.settling_time)]:
            assert (row[col] == "" and math.isnan(val)) or float(row[col]) == pytest.approx(
                val, rel=1e-9), (ctrl, col)
        for col, val in [("iae", m.iae), ("itae", m.itae), ("peak_torque_Nm", m.peak_torque),
                         ("mean_torque_Nm", m.mean_torque), ("overshoot_pct", m.overshoot),
                         ("steady_state_error_rad", m.steady_state_error),
                         ("peak_tip_deflection_mm", 1e3 * m.peak_tip_deflection),
                         ("residual_vibration_mm", 1e3 * m.residual_vibration)]:
            assert float(row[col]) == pytest.approx(val, rel=1e-9, abs=1e-12), (ctrl, col)
        # and the integral is what the samples say
        t = np.asarray(resp.time)
        e = 1.0 - resp.outputs[resp.output_labels.index("theta")]
        assert float(row["iae"]) == pytest.approx(np.trapezoid(np.abs(e), t), rel=1e-9)


def test_json_and_markdown_agree(run):
    out, _ = run
    data = json.loads((out / "metrics.json").read_text())
    md = (out / "metrics.md").read_text()
    assert len(data) == 2 * len(CONTROLLERS)
    assert all(r["controller"] in md for r in data)
    claims = json.loads((out / "claims.json").read_text())
    assert all(isinstance(c["held"], bool) and c["rule"] and c["measured"] for c in claims)


def test_claims_follow_their_rules():
    res = compare(None, plant="consistent", tf=10.0,
                  controllers=["hybrid (paper law)", "hybrid (zero-offset)",
                               "hybrid (paper law, modal force)"], figures=False)
    claims = {f"{c['controller']}: {c['claim']}": c for c in check_claims(res.responses, res.metrics)}
    m = res.metrics[("consistent", "hybrid (paper law)")]
    # the literal PI integral leaves a hub offset: the zero-error claim cannot hold
    assert abs(m.steady_state_error) > 0.1
    assert not claims["hybrid (paper law): zero steady-state error after about 3 s"]["held"]
    # the paper's 2.5 s is judged at the 5 % band, with the 2 % value beside it
    mz = res.metrics[("consistent", "hybrid (zero-offset)")]
    c = claims["hybrid (zero-offset): settles in 2.5 s"]
    assert c["band"] == "5 %"
    assert c["held"] == (mz.settling_time_5pct <= 2.75)
    assert f"{mz.settling_time_5pct:.3g} s at 5 %" in c["measured"]
    assert f"{mz.settling_time_2pct:.3g} s at 2 %" in c["measured"]
    # the modal reading is named as not physically realizable, and meets the hybrid's own claims
    modal = [v for k, v in claims.items() if k.startswith("hybrid (paper law, modal force)")]
    assert all("not physically realizable" in c["reading"] for c in modal)
    assert all(claims[f"hybrid (paper law, modal force): {n}"]["held"] for n in OWN_HYBRID_CLAIMS)
    assert not any(claims[f"hybrid (paper law): {n}"]["held"] for n in OWN_HYBRID_CLAIMS)


def test_every_claim_row_carries_its_band_and_reading(run):
    out, _ = run
    with open(out / "claims.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert rows
    for r in rows:
        assert r["band"] in ("2 %", "5 %", "—"), r
        assert r["reading"] and ("hub motor" in r["reading"] or "modal force" in r["reading"]), r
        if "settles" in r["claim"]:
            assert r["band"] == "5 %"
    readings = {r["reading"] for r in rows}
    assert any("not physically realizable" in x for x in readings)


def test_verdict_counts_the_claims_table():
    res = compare(None, plant="paper", tf=10.0, figures=False,
                  controllers=["hybrid (paper law)", "hybrid (paper law, modal force)",
                               "fuzzy (PI+D)^2"])
    by = {r["controller"]: r for r in claims_by_reading(res.claims)}
    modal = by["hybrid (paper law, modal force)"]
    assert modal["own_held"] == sum(c["held"] for c in res.claims
                                    if c["controller"] == "hybrid (paper law, modal force)"
                                    and c["claim"] in OWN_HYBRID_CLAIMS)
    k = modal["own_held"]
    last = res.verdict[-1]            # the modal reading comes last, marked, with its count
    assert last.startswith("Paper's own figures (NOT physically realizable)")
    verb = "holds" if k == 1 else "hold"
    assert f"{k} of the 4 claims about the hybrid itself {verb} on the paper model" in last
    lit = by["hybrid (paper law)"]["own_held"]
    assert f"{lit} of the hybrid's 4 claims about itself (2.5 s settling, no overshoot, zero error " \
           "by 3 s, no ripple) hold" in res.verdict[1]
    assert any(f"paper law {lit} of 4 on the paper plant" in line for line in res.verdict_by_reading)


@pytest.mark.parametrize("argv", [
    ["compare", "--plant", "nope"],
    ["compare", "--format", "xml"],
    ["compare", "--tf", "0"],
    ["compare", "--tf", "-1"],
    ["compare", "--dt", "0"],
    ["compare", "--dt", "nan"],
    ["compare", "--out", "/proc/forbidden/dir", "--tf", "0.1"],
])
def test_bad_input_exit_2_one_line(argv, capsys):
    assert_cli_fails_with_one_line(argv, capsys)


def test_library_rejects_bad_values():
    with pytest.raises(ValueError, match="plant"):
        compare(None, plant="rigid")
    with pytest.raises(ValueError, match="tf"):
        compare(None, tf=math.inf)
    with pytest.raises(ValueError, match="controller"):
        compare(None, controllers=["nope"])         # "lqr" is registered since issue 22


@pytest.fixture(scope="module")
def drawn():
    import matplotlib

    matplotlib.use("Agg")
    res = compare(None, plant="both", tf=TF)
    yield res
    import matplotlib.pyplot as plt

    for fig in res.figures.values():
        plt.close(fig)


def test_figures_fixed_layout_keeps_every_text_on_the_canvas(drawn):
    """Figs. 4-7 are laid out once with fixed margins (no tight bbox when saved): every axes with
    its tick labels, axis labels, title and legend, and the suptitle, lies inside the figure, and
    the panels do not overlap."""
    assert len(drawn.figures) == 8
    for name, fig in drawn.figures.items():
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        W, H = fig.bbox.width, fig.bbox.height
        boxes = [ax.get_tightbbox(renderer) for ax in fig.axes]
        for ax, bb in zip(fig.axes, boxes, strict=True):
            assert bb.x0 >= 0 and bb.y0 >= 0 and bb.x1 <= W and bb.y1 <= H, (name, ax.get_title(loc="left"),
                                                                              bb.bounds, (W, H))
        sup = fig._suptitle.get_window_extent(renderer)
        assert 0 <= sup.x0 and sup.x1 <= W and sup.y1 <= H, name
        frames = [ax.get_window_extent(renderer) for ax in fig.axes]
        for i, a in enumerate(frames):
            assert a.y1 < sup.y0, (name, "panel under the suptitle")
            for b in frames[i + 1:]:
                assert not a.overlaps(b), (name, a.bounds, b.bounds)


def test_numbers_do_not_depend_on_the_engine(monkeypatch):
    """compare's calls (2 to 8 runs) take the plain-float engine; the full study (10 s, both
    plants, every controller) gives the numpy engine's numbers: every metric to 1e-9, the claims,
    the verdict and its counts identical."""
    import flexctl.sim.batch as batch_mod

    engines = []
    run = batch_mod.simulate_batch

    def spy(*args, **kwargs):
        res = run(*args, **kwargs)
        engines.append(res.info["engine"])
        return res

    monkeypatch.setattr(batch_mod, "simulate_batch", spy)
    kw = dict(plant="both", figures=False, workers=0)
    fast = compare(None, **kw)
    assert engines and set(engines) == {"scalar"}
    monkeypatch.setattr(batch_mod, "SCALAR_AUTO_MAX_RUNS", 0)     # every call on the numpy engine
    engines.clear()
    ref = compare(None, **kw)
    assert engines and set(engines) == {"numpy"}
    assert fast.verdict == ref.verdict
    assert fast.claims == ref.claims and fast.by_reading == ref.by_reading
    for a, b in zip(fast.rows, ref.rows, strict=True):
        assert (a["plant"], a["controller"]) == (b["plant"], b["controller"])
        for col, v in b.items():
            if isinstance(v, float):
                assert a[col] == pytest.approx(v, rel=1e-9, abs=1e-15, nan_ok=True), (b["controller"], col)
            else:
                assert a[col] == v, (b["controller"], col)


def test_a_structure_of_several_controllers_is_one_call_per_plant(monkeypatch):
    """The PI-law structure (4 controllers × 2 plants) goes to the plain-float engine one run at a
    time: compare makes it one call per plant (equal shares for two workers), the others one
    call each; every (plant, controller) is simulated exactly once."""
    import flexctl.sim.batch as batch_mod

    calls = []
    run = batch_mod.simulate_batch

    def spy(loop, *args, **kwargs):
        calls.append((loop, kwargs.get("actuation", "hub"), kwargs.get("law"),
                      tuple(id(lk) for lk in kwargs["link"])))     # the plant objects
        return run(loop, *args, **kwargs)

    monkeypatch.setattr(batch_mod, "simulate_batch", spy)
    res = compare(None, plant="both", tf=0.2, figures=False, workers=0)
    pi = [c for c in calls if c[0] == "hybrid" and c[1] == "hub" and isinstance(c[2], list)]
    assert len(pi) == 2 and all(len(c[2]) == 4 and len(set(c[3])) == 1 for c in pi)
    assert pi[0][3] != pi[1][3]                                    # one call per plant
    assert sum(len(c[3]) for c in calls) == len(res.rows) == 2 * len(CONTROLLERS)


def test_the_files_line_names_what_was_written():
    from flexctl.studies.comparison import short_verdict

    line = short_verdict([], "out/dir", ("png", "svg"), ("md", "csv", "json"))[-1]
    assert line == "Files: out/dir (tables .md/.csv/.json, Figs. 4–7 .png/svg); --verbose prints the tables."
    line = short_verdict([], "out/dir", verbose=True)[-1]
    assert line == "Files: out/dir (tables .md/.csv, Figs. 4–7 .png)."


# ---------------------------------------------------------------- figures not kept (the CLI's way)

def _outputs(folder):
    """Every file of a compare folder: tables as bytes, PNGs as pixel arrays."""
    from PIL import Image

    out = {}
    for p in sorted(folder.iterdir()):
        out[p.name] = np.asarray(Image.open(p)) if p.suffix == ".png" else p.read_bytes()
    return out


def _same_outputs(a, b):
    assert list(a) == list(b)
    for name, v in a.items():
        if isinstance(v, np.ndarray):
            assert v.shape == b[name].shape and np.array_equal(v, b[name]), name
        else:
            assert v == b[name], name


@pytest.fixture(scope="module")
def kept(tmp_path_factory):
    """The reference: figures drawn and kept in this process (the API default), then saved."""
    out = tmp_path_factory.mktemp("kept")
    res = compare(out, plant="both", tf=TF)
    import matplotlib.pyplot as plt

    for fig in res.figures.values():
        plt.close(fig)
    return res, out


def test_figures_not_kept_are_the_same_files_and_closed(kept, tmp_path):
    """keep_figures=False (the CLI's way): Figs. 4-7 drawn, saved and closed; the same files in
    the same order as the figures kept, pixel for pixel, and no figure kept or left open."""
    import matplotlib.pyplot as plt

    ref, ref_out = kept
    open_before = plt.get_fignums()
    res = compare(tmp_path, plant="both", tf=TF, keep_figures=False)
    assert res.figures == {} and plt.get_fignums() == open_before
    assert [p.name for p in res.files] == [p.name for p in ref.files]
    assert len([p for p in res.files if p.suffix == ".png"]) == 8
    _same_outputs(_outputs(tmp_path), _outputs(ref_out))


def test_an_error_drawing_a_figure_is_raised(tmp_path, monkeypatch):
    from flexctl.studies import plots

    torque = plots.torque

    def fails(responses, *, title=None):
        if "plant: paper" in title:
            raise ValueError("no torque figure today")
        return torque(responses, title=title)

    monkeypatch.setattr(plots, "torque", fails)
    with pytest.raises(ValueError, match="no torque figure today"):
        compare(tmp_path, plant="both", tf=0.2, keep_figures=False)


def test_cli_error_writing_a_figure_is_one_line_and_exit_2(tmp_path, monkeypatch, capsys):
    """The CLI cannot write a figure (disk full): one line, status 2."""
    import errno

    from flexctl.studies import plots

    def full(fig, out, name, formats=("png",), dpi=150):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(plots, "save", full)
    import matplotlib.pyplot as plt

    open_before = plt.get_fignums()
    assert main(["compare", "--out", str(tmp_path), "--tf", "0.2", "--quiet"]) == 2
    assert plt.get_fignums() == open_before              # closed although not saved
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0], err
    assert err[0].startswith("flexctl compare: error: cannot write the figure 'fig4_tracking_")
    assert err[0].endswith("No space left on device")
