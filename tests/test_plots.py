"""flexctl.studies.plots: one palette, labelled axes with units, legends naming every controller."""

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
        # every controller is drawn, with its palette colour, under its label (Fig. 6: a
        # chattering law as its moving mean, labelled so)
        for ctrl in COMPARE_CONTROLLERS:
            shown = label(ctrl) + (f": {1e3 * plots.CHATTER_WINDOW:g} ms mean"
                                   if fig == "fig6_torque" and ctrl == "hybrid (sign law)" else "")
            assert named.get(shown) == to_hex(style(ctrl)["color"]), (fig, ctrl, named)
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


def _line(ax, text):
    return next(ln for ln in ax.get_lines() if ln.get_label() == text)


def _sig(r, name):
    return np.asarray(r.outputs[r.output_labels.index(name)], dtype=float)


def test_fig4_pd_only_stays_visible_over_the_curve_it_coincides_with(compared):
    f = compared.figures["fig4_tracking_consistent"]
    pd_r = compared.responses[("consistent", "PD only")]
    modal_r = compared.responses[("consistent", "hybrid (paper law, modal force)")]
    # why it matters: the modal reading leaves the PD's rigid response, θ within 1 % of PD only's
    assert np.max(np.abs(_sig(pd_r, "theta") - _sig(modal_r, "theta"))) < 0.01
    for ax in f.axes[:3]:
        pd = _line(ax, "PD only")
        others = [ln for ln in ax.get_lines() if ln.get_label() in
                  {label(c) for c in COMPARE_CONTROLLERS if c != "PD only"}]
        assert others and pd.get_zorder() > max(ln.get_zorder() for ln in others)
        assert pd.get_marker() not in ("None", "", None)           # and markers along it
        assert all(ln.get_marker() in ("None", "", None) for ln in others)


def _window_mean(y, half):
    """Centred mean over 2*half+1 samples, shortened at the ends (a plain loop)."""
    return np.array([y[max(0, i - half):i + half + 1].mean() for i in range(y.size)])


def test_fig6a_draws_each_controllers_hub_torque(compared):
    for plant in ("consistent", "paper"):
        f = compared.figures[f"fig6_torque_{plant}"]
        ax = f.axes[0]
        assert "τ" in ax.get_ylabel() and "u_r" in f.axes[1].get_ylabel()
        title = ax.get_title(loc="left")
        assert "τ = u_r + u_f" not in title and "u_r alone for the modal-force reading" in title
        for ctrl, (_, law, act) in COMPARE_CONTROLLERS.items():
            r = compared.responses[(plant, ctrl)]
            # the hub torque: u_r + u_f with the hub motor; u_r alone when u_f is a modal force
            hub = _sig(r, "u_r") + (0.0 if act == "modal" else _sig(r, "u_f"))
            if law == "sign":
                half = int(round(0.5 * plots.CHATTER_WINDOW / (r.time[1] - r.time[0])))
                line = _line(ax, f"{label(ctrl)}: {1e3 * plots.CHATTER_WINDOW:g} ms mean")
                np.testing.assert_allclose(line.get_ydata(), _window_mean(hub, half), atol=1e-12)
            else:
                np.testing.assert_allclose(_line(ax, label(ctrl)).get_ydata(), hub, atol=1e-12)
        if plant == "consistent":
            # the modal reading's u_f is not in its hub torque (it is not zero: it acts on δ)
            r = compared.responses[(plant, "hybrid (paper law, modal force)")]
            assert np.max(np.abs(_sig(r, "u_f"))) > 0.5
        # the sign law's raw chatter: one light band (its min-max over the window), not a line
        bands = [c for c in ax.collections if "raw range" in c.get_label()]
        assert len(bands) == 1 and bands[0].get_alpha() < 0.5
        r = compared.responses[(plant, "hybrid (sign law)")]
        raw = _sig(r, "u_r") + _sig(r, "u_f")
        verts = np.concatenate([p.vertices for p in bands[0].get_paths()])
        assert verts[:, 1].max() == pytest.approx(raw.max()) and verts[:, 1].min() == pytest.approx(raw.min())
        spans = [p for p in ax.patches if abs(p.get_width() - plots.INITIAL_WINDOW) < 1e-12]
        assert spans, "first 0.5 s shaded"


def test_fig7_is_linear_with_zooms_and_b_is_the_flexible_deflection(compared):
    band = 0.02
    for plant in ("consistent", "paper"):
        f = compared.figures[f"fig7_errors_{plant}"]
        ax_a, ax_az, ax_b, ax_bz = f.axes[:4]
        assert all(ax.get_yscale() == "linear" for ax in f.axes)       # no symlog corner at the band
        # (a') zooms about zero: its window lies within 1.5 bands and shows settled data
        lo, hi = ax_az.get_ylim()
        assert -1.5 * band - 1e-12 <= lo < -band and band < hi <= 1.5 * band + 1e-12
        r = compared.responses[(plant, "hybrid (no-integral)")]
        line = _line(ax_az, label("hybrid (no-integral)"))
        np.testing.assert_allclose(line.get_ydata(), 1.0 - _sig(r, "theta"), atol=1e-12)
        # the full view holds the literal law's offset
        drift = 1.0 - _sig(compared.responses[(plant, "hybrid (paper law)")], "theta")
        assert ax_a.get_ylim()[0] <= drift.min()
        # (b): the flexible part y_tip - L θ is the link's own w_tip output, in mm
        assert "y_tip − L θ" in ax_b.get_ylabel() and "(mm)" in ax_b.get_ylabel()
        assert "deflection" in ax_b.get_title(loc="left") and "hub error" not in ax_b.get_title(loc="left")
        for ctrl in COMPARE_CONTROLLERS:
            rr = compared.responses[(plant, ctrl)]
            np.testing.assert_allclose(_line(ax_b, label(ctrl)).get_ydata(), 1e3 * _sig(rr, "w_tip"),
                                       atol=1e-9)
        blo, bhi = ax_bz.get_ylim()
        assert 0 < bhi < 0.5 * np.max(np.abs(ax_b.get_ylim()))          # a zoom, not the full range


def test_fig7_zoom_window_follows_the_settled_errors():
    t = np.linspace(0.0, 10.0, 2001)
    L = 1.22
    e = np.exp(-t) * np.cos(3.0 * t)                       # enters +-3 % for good after ~3.4 s
    w = 0.02 * np.exp(-0.8 * t) * np.sin(14.0 * t)         # m
    th = 1.0 - e
    r = ct.TimeResponseData(t, np.vstack([th, e, L * th + w]),
                            output_labels=["theta", "theta_error", "y_tip"], issiso=False)
    f = plots.errors({"hybrid (no-integral)": r}, 1.0, 0.02, length=L)
    ax_a, ax_az, ax_b, ax_bz = f.axes[:4]
    t_in = t[np.nonzero(np.abs(e) < 0.03)[0][0]]           # first entry into the zoom
    assert ax_az.get_xlim()[0] == pytest.approx(max(0.0, t_in - 0.3))
    x, y = _line(ax_az, label("hybrid (no-integral)")).get_data()
    shown = (x >= ax_az.get_xlim()[0]) & (np.abs(y) <= 0.03)
    assert np.count_nonzero(shown) > 0.5 * np.count_nonzero(x >= ax_az.get_xlim()[0])
    # (b): y_tip - L θ is w, in mm; its zoom is 10 % of the peak
    np.testing.assert_allclose(_line(ax_b, label("hybrid (no-integral)")).get_ydata(), 1e3 * w,
                               atol=1e-9)
    assert ax_bz.get_ylim()[1] == pytest.approx(0.1 * 1e3 * np.max(np.abs(w)))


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


@pytest.mark.parametrize("out", ["theta", "y_tip"])
def test_root_locus_zoom_shows_the_branch_and_the_design_pole(analysed, out):
    from flexctl.analysis.pole_zero import channel_tf

    res, _ = analysed
    zoom = res.plots[f"rlocus_{out}"].axes[0, 1]
    (x0, x1), (y0, y1) = zoom.get_xlim(), zoom.get_ylim()
    inside = 0
    for ln in zoom.get_lines():
        x, y = np.asarray(ln.get_xdata(), float), np.asarray(ln.get_ydata(), float)
        if x.size > 2:                                              # a branch, not a marker
            inside += np.count_nonzero((x0 <= x) & (x <= x1) & (y0 <= y) & (y <= y1))
    assert inside >= 20, (out, inside)                              # not an empty window
    # the design closed-loop pole of the first mode, from the characteristic polynomial
    link = res.links[3]
    L = link.params.length
    g = ct.tf([1.0, 1.0], [1.0]) * channel_tf(link, out, 1.0 if out == "theta" else 1.0 / L)
    k = link.rigid_inertia() * 5.0
    num, den = np.ravel(g.num[0][0]), np.ravel(g.den[0][0])
    num = np.concatenate([np.zeros(den.size - num.size), num])
    cl = np.roots(den + k * num)
    w1 = link.frequencies()[0]
    p = cl[np.argmin(np.abs(cl - 1j * w1))]
    assert x0 < p.real < x1 and y0 < p.imag < y1, (out, p, zoom.get_xlim(), zoom.get_ylim())


def test_pzmap_theta_is_readable_full_view_and_zoom_on_the_slow_poles(analysed):
    res, _ = analysed
    cplt = res.plots["pzmap_theta"]
    assert cplt.axes.shape == (1, 2)
    full, zoom = cplt.axes[0]
    g = flexctl.siso(res.links[3], "theta")
    poles, zeros = np.asarray(g.poles()), np.asarray(g.zeros())
    w1 = res.links[3].frequencies()[0]
    # full view: the real axis is not stretched over a 0.2 rad/s spread against ~260 rad/s
    xs, ys = np.ptp(full.get_xlim()), np.ptp(full.get_ylim())
    assert xs > 0.1 * ys and ys >= 2 * np.max(np.abs(poles.imag))
    # zoom: every pole and zero with |s| <= w1 * 1.4, resolved (a window under 1 rad/s wide)
    (x0, x1), (y0, y1) = zoom.get_xlim(), zoom.get_ylim()
    slow = np.concatenate([poles, zeros])
    slow = slow[np.abs(slow) <= 1.4 * w1]
    assert slow.size >= 5                                           # 0 (x2), first mode, its zeros
    assert np.all((x0 < slow.real) & (slow.real < x1) & (y0 < slow.imag) & (slow.imag < y1))
    assert x1 - x0 < 1.0 and y1 - y0 > 2 * w1
    for ax in (full, zoom):
        assert ax.get_xlabel() == "Re s (rad/s)" and ax.get_ylabel() == "Im s (rad/s)"
    notes = " ".join(t.get_text() for t in zoom.texts)
    assert f"{w1:.4g}j" in notes and "(×2)" in notes                # each slow pole marked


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
