"""flexctl.plots: one palette everywhere, labelled axes with units, legends that name every controller."""

import re

import control as ct
import matplotlib
import numpy as np
import pytest
from matplotlib.colors import to_hex
from PIL import Image

import flexctl
from flexctl import plots
from flexctl.studies.plots import PALETTE, controller_key, label, style
from flexctl.vocabulary import COMPARE_CONTROLLERS, PARAMETER_LABELS, SWEEP_CONTROLLERS

TF = 1.5
UNIT = re.compile(r"\((?:rad|rad/s|mm|mm/s|N m|s|dB|deg|kg|-|m|N m\^2|1/s\^?2?)\)")


@pytest.fixture(scope="module")
def compared():
    return flexctl.compare(None, plant="both", tf=TF)


def _curves(ax):
    """Legend label → colour of the lines drawn on an axes (labels not starting with '_')."""
    return {ln.get_label(): to_hex(ln.get_color()) for ln in ax.get_lines()
            if not ln.get_label().startswith("_")}


# ------------------------------------------------------------------ the palette
def test_one_style_per_controller_and_every_name_resolves():
    # every compare and sweep controller has an entry, and the names of one controller agree
    for name, triple in COMPARE_CONTROLLERS.items():
        assert controller_key(name) == triple
        assert style(name) == PALETTE[triple]
    assert style("hybrid") == style("hybrid (zero-offset)") == style("zero-offset")  # sweep, compare, lab 04
    assert style("hybrid-paper") == style("hybrid (paper law)") == style("paper")
    assert style("hybrid-sign") == style("hybrid (sign law)") == style("sign")
    assert style("fuzzy") == style("fuzzy (PI+D)^2") and style("pd") == style("PD only")
    for name in SWEEP_CONTROLLERS:
        controller_key(name)
    # the compared controllers look different from each other
    looks = {(s["color"], s["ls"]) for s in (PALETTE[t] for t in COMPARE_CONTROLLERS.values())}
    assert len(looks) == len(COMPARE_CONTROLLERS)
    with pytest.raises(KeyError, match="names no controller"):
        style("lqr-pid")


def test_labels_render_the_square_and_flag_the_modal_reading():
    assert label("fuzzy (PI+D)^2") == "fuzzy (PI+D)²"
    assert label("hybrid (paper law, modal force)").endswith("[not realizable]")
    assert "^2" in "fuzzy (PI+D)^2" and "fuzzy (PI+D)^2" in COMPARE_CONTROLLERS   # table keys unchanged


# ------------------------------------------------------------------ compare figures
@pytest.mark.parametrize("fig", ["fig4_tracking", "fig5_vibration", "fig6_torque", "fig7_errors"])
def test_compare_figures_label_units_and_take_colours_from_the_palette(compared, fig):
    for plant in ("consistent", "paper"):
        f = compared.figures[f"{fig}_{plant}"]
        assert isinstance(f, matplotlib.figure.Figure)
        named = {}
        for ax in f.axes:
            if ax.get_ylabel():
                assert UNIT.search(ax.get_ylabel()), (fig, ax.get_ylabel())
            if ax.get_xlabel():
                assert ax.get_xlabel() == "time t (s)"
            named.update(_curves(ax))
            if ax.get_legend() is not None:
                texts = [t.get_text() for t in ax.get_legend().get_texts()]
                assert texts, fig
        # every controller is drawn, with its palette colour, under its label
        for ctrl in COMPARE_CONTROLLERS:
            assert named.get(label(ctrl)) == to_hex(style(ctrl)["color"]), (fig, ctrl, named)
        legends = " ".join(t.get_text() for ax in f.axes if ax.get_legend()
                           for t in ax.get_legend().get_texts())
        for ctrl in COMPARE_CONTROLLERS:
            if fig == "fig5_vibration" and ctrl == "PD only":
                assert "PD only" in legends      # on its own panel (c), with its own legend
            else:
                assert label(ctrl) in legends, (fig, ctrl)


def test_fig4_zooms_on_the_reference_and_marks_the_settling_times():
    t = np.linspace(0.0, 10.0, 2001)
    curves = {"hybrid (no-integral)": 1.0 - np.exp(-1.5 * t) * np.cos(2.0 * t),
              "hybrid (paper law)": 2.3 * (1.0 - np.exp(-t / 4.0))}          # drifts away
    rs = {c: ct.TimeResponseData(t, np.vstack([y, np.gradient(y, t)]),
                                 output_labels=["theta", "theta_dot"], issiso=False)
          for c, y in curves.items()}
    f = plots.tracking(rs, 1.0)
    zoom = f.axes[1]
    lo, hi = zoom.get_ylim()
    assert lo == pytest.approx(0.92) and hi == pytest.approx(1.08)   # the drift does not squash it
    assert f.axes[0].get_ylim()[1] >= curves["hybrid (paper law)"].max()   # the full view shows it
    texts = [t.get_text() for t in zoom.get_legend().get_texts()]
    assert {"±2 % band", "±5 % band", "settled, 2 % band", "settled, 5 % band"} <= set(texts)
    y = curves["hybrid (no-integral)"]
    for marker, band in (("o", 0.02), ("^", 0.05)):
        # last time outside the band, found on the samples (an independent, coarse estimate)
        ts = t[np.nonzero(np.abs(y - 1.0) >= band)[0][-1]]
        marks = [ln for ln in zoom.get_lines() if ln.get_marker() == marker
                 and len(ln.get_xdata()) == 1]
        assert len(marks) == 1 and abs(marks[0].get_xdata()[0] - ts) <= t[1] - t[0], (marker, ts)
        assert to_hex(marks[0].get_markeredgecolor()) == to_hex(style("hybrid (no-integral)")["color"])


def test_fig5_keeps_the_pd_baseline_off_the_controllers_panels(compared):
    f = compared.figures["fig5_vibration_consistent"]
    top = _curves(f.axes[0])
    assert "PD only" not in top and label("hybrid (no-integral)") in top
    assert "PD only" in _curves(f.axes[2])
    # the controllers' panel is scaled to them, not to the PD's first-mode ringing
    pd = compared.responses[("consistent", "PD only")]
    pd_peak = 1e3 * np.max(np.abs(pd.outputs[pd.output_labels.index("w_tip")]))
    assert f.axes[0].get_ylim()[0] > -pd_peak


def test_fig6_shows_the_total_torque_and_shades_the_initial_window(compared):
    f = compared.figures["fig6_torque_consistent"]
    assert "τ" in f.axes[0].get_ylabel() and "u_r" in f.axes[1].get_ylabel()
    r = compared.responses[("consistent", "hybrid (no-integral)")]
    line = next(ln for ln in f.axes[0].get_lines() if ln.get_label() == "hybrid (no-integral)")
    np.testing.assert_allclose(line.get_ydata(), r.outputs[r.output_labels.index("u_r")]
                               + r.outputs[r.output_labels.index("u_f")], atol=1e-12)
    spans = [p for p in f.axes[0].patches if abs(p.get_width() - plots.INITIAL_WINDOW) < 1e-12]
    assert spans, "first 0.5 s shaded"


def test_fig7b_is_the_tip_position_error_not_a_repeat_of_fig5(compared):
    f = compared.figures["fig7_errors_paper"]
    assert f.axes[1].get_ylabel() == "y_tip − L θ_d (mm)"
    r = compared.responses[("paper", "hybrid (no-integral)")]
    y = r.outputs[r.output_labels.index("y_tip")]
    line = next(ln for ln in f.axes[1].get_lines() if ln.get_label() == "hybrid (no-integral)")
    np.testing.assert_allclose(line.get_ydata(), 1e3 * (y - 1.22 * 1.0), atol=1e-9)   # paper_link L


# ------------------------------------------------------------------ analyze figures
@pytest.fixture(scope="module")
def analysed(tmp_path_factory):
    out = tmp_path_factory.mktemp("analyze")
    return flexctl.analyze(out, modes=3, formats=("png", "pdf")), out


def test_pzmap_does_not_hide_smaller_mode_counts(analysed):
    res, _ = analysed
    cplt = res.plots["pzmap_theta"]
    assert isinstance(cplt, ct.ControlPlot)
    sizes = [[ln.get_markersize() for group in cplt.lines[i] for ln in group] for i in range(3)]
    # n = 1 draws the largest markers and n = 3 the smallest: a shared pole shows as rings
    assert min(sizes[0]) > max(sizes[1]) > 0 and min(sizes[1]) > max(sizes[2]) > 0
    ax = cplt.axes[0, 0]
    assert "rad/s" in ax.get_xlabel() and "rad/s" in ax.get_ylabel()
    assert {"n = 1", "n = 2", "n = 3"} <= {t.get_text() for t in ax.get_legend().get_texts()}


def test_bode_is_in_db(analysed):
    res, _ = analysed
    cplt = res.plots["bode"]
    assert isinstance(cplt, ct.ControlPlot)
    mag = cplt.axes[0, 0]
    assert mag.get_ylabel() == "magnitude (dB)"
    # the plotted magnitude is 20 log10 |G(jw)| of tau -> theta
    line = mag.get_lines()[0]
    w, db = line.get_xdata(), line.get_ydata()
    g = flexctl.siso(res.links[3], "theta")
    k = len(w) // 3
    assert db[k] == pytest.approx(20 * np.log10(abs(g(1j * w[k]))), rel=1e-9)


def test_root_locus_has_a_zoom_on_the_first_flexible_mode(analysed):
    res, _ = analysed
    cplt = res.plots["rlocus_theta"]
    assert isinstance(cplt, ct.ControlPlot) and cplt.axes.shape == (1, 2)
    w1 = res.links[3].frequencies()[0]
    zoom = cplt.axes[0, 1]
    lo, hi = zoom.get_ylim()
    assert lo < w1 < hi and hi - lo < 0.2 * w1                      # the first mode's arc, close up
    assert cplt.axes[0, 0].get_ylim()[1] > 5 * w1                   # the whole locus beside it


def test_saved_figures_are_150_dpi_and_pdf_on_request(analysed):
    res, out = analysed
    for name in res.figures:
        assert (out / f"{name}.pdf").read_bytes()[:4] == b"%PDF"
        with Image.open(out / f"{name}.png") as im:
            dpi = im.info.get("dpi", (0, 0))
            assert round(dpi[0]) >= 150, (name, dpi)


# ------------------------------------------------------------------ sweep figure
def test_sweep_map_labels_axes_and_shares_one_colour_scale_per_metric(tmp_path):
    res = flexctl.sweep({"link_payload_mass": [0.0, 0.2, 0.4], "link_EI_scale": [0.8, 1.2]},
                        ("hybrid", "pd"), tf=3.0, workers=0, progress=False, out=tmp_path,
                        fig_formats=("png", "svg"))
    assert {p.name for p in res.files} >= {"sweep.png", "sweep.svg", "sweep_metrics.csv"}
    f = res.figure
    maps = [ax for ax in f.axes if ax.collections and ax.get_xlabel()]
    assert len(maps) == 4                                         # 2 metrics x 2 controllers
    for ax in maps:
        assert ax.get_xlabel() == PARAMETER_LABELS["link_payload_mass"]
        assert ax.get_ylabel() == "flexural rigidity EI / nominal (-)"
    norms = [ax.collections[0].norm for ax in maps]
    rows = {}
    for ax, n in zip(maps, norms, strict=True):
        rows.setdefault(ax.get_subplotspec().rowspan.start, []).append((n.vmin, n.vmax))
    for limits in rows.values():                                  # one scale per metric row
        assert len(set(limits)) == 1
    assert all(ax.collections[0].cmap.name.startswith("viridis_r") for ax in maps)
    # the titles carry the palette's colours
    titled = {ax.get_title(): to_hex(ax.title.get_color()) for ax in maps if ax.get_title()}
    assert titled == {label("hybrid"): to_hex(style("hybrid")["color"]),
                      label("pd"): to_hex(style("pd")["color"])}


def test_one_dimensional_sweep_draws_palette_curves():
    res = flexctl.sweep({"link_payload_mass": [0.0, 0.1, 0.3]}, ("pd", "fuzzy"), tf=1.0, workers=0,
                        progress=False)
    ax = res.figure.axes[0]
    assert ax.get_xlabel() == "payload mass m_p (kg)"
    assert _curves(ax) == {label(c): to_hex(style(c)["color"]) for c in ("pd", "fuzzy")}


def test_parameter_labels_cover_every_sweep_parameter():
    from flexctl.sim.batch import batch_params

    accepted = {k for loop, law in SWEEP_CONTROLLERS.values() for k in batch_params(loop, law)}
    assert set(PARAMETER_LABELS) == accepted
    assert plots.parameter_label("link_EI_scale") == "flexural rigidity EI / nominal (-)"
