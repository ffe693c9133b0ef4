"""Figures of flexctl: one palette, one style per controller, the same in every figure.

:data:`PALETTE` maps a controller — its family, sliding-mode law and actuation, the triple of
:data:`flexctl.vocabulary.COMPARE_CONTROLLERS` — to one colour, line style and width;
:func:`style` finds it from any name flexctl uses for a controller (a :func:`flexctl.compare`
key, a :func:`flexctl.sweep` controller, a law name as lab 04 uses them, or the triple itself).
:func:`flexctl.compare`, :func:`flexctl.analyze`, :func:`flexctl.sweep` and the CLI draw with the
functions below, so a controller has the same look in the paper's figures, the sweep maps and
the labs.

Where python-control has the plot kind the functions return its ``control.ControlPlot``
(:func:`pzmap`, :func:`bode`, :func:`rlocus`); the time-response and sweep figures are plain
``matplotlib.figure.Figure`` objects. :func:`save` writes either at 150 dpi or more, as PNG, SVG
or PDF.

=====================  ======================================================================
function               figure
=====================  ======================================================================
:func:`tracking`       Fig. 4: hub angle (full range, and a zoom about θ_d with the 2 % and
                       5 % bands and each controller's settling times marked), hub rate
:func:`vibration`      Fig. 5: tip deflection and its rate; the PD-only baseline on its own
                       panel and scale
:func:`torque`         Fig. 6: total τ, u_r and u_f; the first 0.5 s (the initial-torque
                       claim) shaded
:func:`errors`         Fig. 7: hub error θ_d − θ and tip position error y_tip − Lθ_d (the
                       rigid and flexible parts; symmetric-log scale, linear within the band)
:func:`compare_figures` Figs. 4–7 for each plant of a comparison
:func:`pzmap`          poles and zeros for several mode counts, one marker size per n
:func:`bode`           Bode magnitude (dB) and phase
:func:`rlocus`         root locus with a zoom panel on the first flexible mode
:func:`sweep_map`      sweep metrics: maps (2-D grids) or curves, labelled axes, one colour
                       scale per metric
=====================  ======================================================================
"""

from __future__ import annotations

import weakref
from pathlib import Path

import numpy as np

from ..vocabulary import COMPARE_CONTROLLERS, FIG_FORMATS, PARAMETER_LABELS, SWEEP_CONTROLLERS

__all__ = ["PALETTE", "style", "label", "controller_key", "DPI", "INITIAL_WINDOW",
           "tracking", "vibration", "torque", "errors", "compare_figures", "pzmap", "bode",
           "rlocus", "sweep_map", "parameter_label", "save", "SWEEP_METRICS"]

#: Smallest resolution of a saved raster figure, dots per inch.
DPI = 150
#: The initial window of the paper's torque claim, s (shaded in :func:`torque`).
INITIAL_WINDOW = 0.5

# matplotlib's tab10, spelled out: the palette does not depend on the rcParams colour cycle.
_TAB = {"blue": "#1f77b4", "orange": "#ff7f0e", "green": "#2ca02c", "red": "#d62728",
        "purple": "#9467bd", "brown": "#8c564b", "pink": "#e377c2", "grey": "#7f7f7f",
        "olive": "#bcbd22", "cyan": "#17becf"}

#: (family, law, actuation) → line style. The one palette of flexctl's figures.
PALETTE = {
    ("hybrid", "paper", "modal"): {"color": _TAB["blue"], "ls": "-", "lw": 2.0},
    ("hybrid", "paper", "hub"): {"color": _TAB["green"], "ls": "--", "lw": 1.4},
    ("hybrid", "paper-saturated", "hub"): {"color": _TAB["olive"], "ls": "--", "lw": 1.2},
    ("hybrid", "no-integral", "hub"): {"color": _TAB["orange"], "ls": "-", "lw": 1.4},
    ("hybrid", "zero-offset", "hub"): {"color": _TAB["cyan"], "ls": "-.", "lw": 1.3},
    ("hybrid", "sign", "hub"): {"color": _TAB["purple"], "ls": ":", "lw": 0.9},
    ("fuzzy", None, "hub"): {"color": _TAB["red"], "ls": "-", "lw": 1.6},
    ("pd", None, "hub"): {"color": _TAB["grey"], "ls": "-.", "lw": 1.0},
    ("lqr", None, "hub"): {"color": _TAB["brown"], "ls": "-", "lw": 1.4},
}
# The modal-force reading of the other laws (not in compare; e.g. a user's own study).
for (_f, _law, _a), _st in list(PALETTE.items()):
    if _f == "hybrid" and _a == "hub" and (_f, _law, "modal") not in PALETTE:
        PALETTE[(_f, _law, "modal")] = {**_st, "lw": _st["lw"] + 0.6}

#: Lab and shorthand names of controllers → their (family, law, actuation).
_ALIASES = {"PD only": ("pd", None, "hub"), "pd": ("pd", None, "hub"),
            "fuzzy": ("fuzzy", None, "hub"), "lqr": ("lqr", None, "hub"), "LQR": ("lqr", None, "hub")}


def controller_key(name) -> tuple:
    """The (family, law, actuation) of a controller named any way flexctl names one.

    Parameters
    ----------
    name : str or tuple
        A key of :data:`flexctl.vocabulary.COMPARE_CONTROLLERS` (``"hybrid (no-integral)"``), of
        :data:`flexctl.vocabulary.SWEEP_CONTROLLERS` (``"hybrid"`` is the zero-offset law,
        ``"hybrid-paper"``, ``"fuzzy"``, ``"pd"``), a law name (``"paper"``, ``"sign"``, …: the
        hybrid with the hub motor, as lab 04 names them), ``"PD only"``, ``"lqr"``, or the
        triple itself.

    Raises
    ------
    KeyError
        For a name that names no controller.
    """
    if isinstance(name, tuple):
        key = name
    elif name in COMPARE_CONTROLLERS:
        key = COMPARE_CONTROLLERS[name]
    elif name in _ALIASES:
        key = _ALIASES[name]
    elif name in SWEEP_CONTROLLERS:
        loop, law = SWEEP_CONTROLLERS[name]
        key = (loop, law if loop == "hybrid" else None, "hub")
    elif isinstance(name, str) and ("hybrid", name, "hub") in PALETTE:
        key = ("hybrid", name, "hub")
    else:
        raise KeyError(f"{name!r} names no controller of flexctl's palette; use a compare "
                       f"controller ({', '.join(COMPARE_CONTROLLERS)}), a sweep controller "
                       f"({', '.join(SWEEP_CONTROLLERS)}) or a law name.")
    if key not in PALETTE:
        raise KeyError(f"{key!r} is not in flexctl.studies.plots.PALETTE.")
    return key


def style(name) -> dict:
    """Line style of a controller (a copy of its :data:`PALETTE` entry: color, ls, lw)."""
    return dict(PALETTE[controller_key(name)])


def label(name) -> str:
    """Legend label: the name with (PI+D)² and, for the modal reading, "[not realizable]"."""
    text = name if isinstance(name, str) else " ".join(str(v) for v in name if v)
    text = text.replace("^2", "²")
    try:
        modal = controller_key(name)[2] == "modal"
    except KeyError:
        modal = False
    return text + (" [not realizable]" if modal else "")


def parameter_label(key: str) -> str:
    """Axis label with name and unit of a sweep key (``link_EI_scale``: "EI / nominal EI (–)")."""
    if key in PARAMETER_LABELS:
        return PARAMETER_LABELS[key]
    if key.endswith("_scale") and key[:-len("_scale")] in PARAMETER_LABELS:
        base = PARAMETER_LABELS[key[:-len("_scale")]]
        name = base.rsplit(" (", 1)[0]
        return f"{name} / nominal (-)"
    return key


def _sig(resp, name, scale=1.0):
    return np.asarray(resp.outputs[list(resp.output_labels).index(name)], dtype=float) * scale


def _plot(ax, resp, ctrl, signal, scale=1.0, **kw):
    return ax.plot(resp.time, _sig(resp, signal, scale), label=label(ctrl), **{**style(ctrl), **kw})


#: Figures laid out by :func:`_fixed_layout`: :func:`save` writes them without the tight bounding
#: box (which would lay the figure out again, a second draw of every text).
_FIXED = weakref.WeakSet()

#: Margins of the fixed layout, inches: left (y tick labels and label), bottom (x tick labels and
#: label), top (suptitle and the first panel title), right pad beyond the outside legend.
_MARGINS = {"left": 1.0, "bottom": 0.62, "top": 0.72, "right": 0.22}


def _fixed_layout(fig, rows: int, cols: int = 1, *, outside=(), hgap: float = 0.45,
                  wgap: float = 0.0):
    """Lay ``fig`` out once, from fixed margins in inches, with room for the ``outside`` legends.

    ``tight_layout`` and ``bbox_inches="tight"`` each measure every text of the figure (a draw
    without output) — two thirds of the time of building and saving Figs. 4–7. The margins
    here are fixed (:data:`_MARGINS`), the gaps between panels are ``hgap`` (rows) and ``wgap``
    (columns) inches, and only the legends placed outside the axes (right of them) are measured,
    to set the right margin. The figure size is kept.
    """
    renderer = fig.canvas.get_renderer() if hasattr(fig.canvas, "get_renderer") else fig._get_renderer()
    W, H = fig.get_size_inches()
    leg = max((lg.get_window_extent(renderer).width / fig.dpi for lg in outside), default=0.0)
    left, right = _MARGINS["left"] / W, 1.0 - (leg + _MARGINS["right"]) / W
    bottom, top = _MARGINS["bottom"] / H, 1.0 - _MARGINS["top"] / H
    ax_h = (H * (top - bottom) - (rows - 1) * hgap) / rows
    ax_w = (W * (right - left) - (cols - 1) * wgap) / cols
    fig.subplots_adjust(left=left, right=right, bottom=bottom, top=top,
                        hspace=hgap / ax_h if rows > 1 else 0.0,
                        wspace=wgap / ax_w if cols > 1 else 0.0)
    _FIXED.add(fig)
    return fig


def _finish(fig, axes, title, legend_ax=None, *, rows=None, cols=1, hgap=0.45, wgap=0.0,
            outside=()):
    axes[-1].set_xlabel("time t (s)")
    for ax in axes:
        ax.grid(True, lw=0.4)
    leg = (legend_ax or axes[0]).legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.suptitle(title)
    return _fixed_layout(fig, rows or len(axes), cols, outside=(leg, *outside), hgap=hgap, wgap=wgap)


def _settling_marks(ax, resp, ctrl, reference):
    """Mark a controller's 2 % (circle) and 5 % (triangle) settling times on its θ curve."""
    from ..sim.metrics import step_metrics

    m = step_metrics(resp, reference)
    t = np.asarray(resp.time)
    th = _sig(resp, "theta")
    st = style(ctrl)
    for ts, marker in ((m.settling_time_2pct, "o"), (m.settling_time_5pct, "^")):
        if np.isfinite(ts):
            ax.plot([ts], [np.interp(ts, t, th)], marker, ms=6, mfc="none", mec=st["color"],
                    mew=1.4, zorder=5)


def tracking(responses: dict, reference: float = 1.0, band: float = 0.02, *, title=None,
             zoom: float = 0.08):
    """Fig. 4: hub angle and rate of each controller on one plant.

    Parameters
    ----------
    responses : dict
        Controller name → step response (``theta`` [rad], ``theta_dot`` [rad/s] outputs).
    reference : float, optional
        Step height θ_d, rad.
    band : float, optional
        The band of the main panel, a fraction of |θ_d| (the zoom shows 2 % and 5 %).
    title : str, optional
        Figure title.
    zoom : float, optional
        Half-height of the zoom panel, a fraction of |θ_d| (default ±8 %).

    Returns
    -------
    matplotlib.figure.Figure
        Axes: (a) θ over the whole run, (a′) θ about θ_d with the ±2 % and ±5 % bands and each
        controller's settling times (circle: 2 %, triangle: 5 %) — a response that leaves the
        window (the literal law's drift) does not squash it —, (b) θ̇.
    """
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(12.5, 7.2))
    gs = fig.add_gridspec(2, 2, width_ratios=[1.0, 1.0])
    ax_a = fig.add_subplot(gs[0, 0])
    ax_z = fig.add_subplot(gs[0, 1])
    ax_b = fig.add_subplot(gs[1, :], sharex=ax_a)
    r = float(reference)
    for ctrl, resp in responses.items():
        _plot(ax_a, resp, ctrl, "theta")
        _plot(ax_z, resp, ctrl, "theta")
        _settling_marks(ax_z, resp, ctrl, r)
        _plot(ax_b, resp, ctrl, "theta_dot")
    ax_a.axhline(r, color="k", lw=0.8, label="reference θ_d")
    ax_a.axhspan(r * (1 - band), r * (1 + band), color="0.85", label=f"±{100 * band:g} % band")
    ax_z.axhline(r, color="k", lw=0.8)
    marks = [ax_z.axhspan(r * 0.95, r * 1.05, color="0.93", label="±5 % band"),
             ax_z.axhspan(r * 0.98, r * 1.02, color="0.80", label="±2 % band"),
             ax_z.plot([], [], "o", mfc="none", mec="k", label="settled, 2 % band")[0],
             ax_z.plot([], [], "^", mfc="none", mec="k", label="settled, 5 % band")[0]]
    lo, hi = sorted((r * (1 - zoom), r * (1 + zoom)))
    ax_z.set_ylim(lo, hi)
    # x range: from the first entry of any response into the window to t_f
    enter = [float(np.asarray(rs.time)[np.argmax(np.abs(_sig(rs, "theta") - r) < zoom * abs(r))])
             for rs in responses.values() if np.any(np.abs(_sig(rs, "theta") - r) < zoom * abs(r))]
    t_end = max(float(np.asarray(rs.time)[-1]) for rs in responses.values())
    ax_z.set_xlim(max(0.0, min(enter) - 0.3) if enter else 0.0, t_end)
    ax_a.set_ylabel("hub angle θ (rad)")
    ax_z.set_ylabel("hub angle θ (rad)")
    ax_b.set_ylabel("hub rate θ̇ (rad/s)")
    ax_a.set_title("(a) position", fontsize="medium", loc="left")
    ax_z.set_title(f"(a′) position about θ_d (±{100 * zoom:g} %)", fontsize="medium", loc="left")
    ax_b.set_title("(b) velocity", fontsize="medium", loc="left")
    zleg = ax_z.legend(handles=marks, fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax_z.set_xlabel("time t (s)")
    return _finish(fig, [ax_a, ax_z, ax_b], title or "Fig. 4 — hub tracking", legend_ax=ax_b,
                   rows=2, cols=2, hgap=0.9, wgap=0.95, outside=(zleg,))


def vibration(responses: dict, *, title=None, baseline="PD only"):
    """Fig. 5: tip deflection w(L) and its rate; the PD-only baseline on its own panel.

    Parameters
    ----------
    responses : dict
        Controller name → step response (``w_tip`` [m], ``w_tip_dot`` [m/s] outputs).
    title : str, optional
    baseline : str, optional
        The controller drawn on the separate panel (c), on its own scale (default the PD-only
        loop, whose undamped first mode would otherwise set the scale of (a) and (b)).

    Returns
    -------
    matplotlib.figure.Figure
        Axes: (a) w(L) [mm] and (b) ẇ(L) [mm/s] of the controllers, (c) w(L) of the baseline
        with the controllers' envelope (their largest |w(L)|) for scale.
    """
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(10.5, 8.2), sharex=True,
                             gridspec_kw={"height_ratios": [1.2, 1.0, 0.8]})
    env = 0.0
    for ctrl, resp in responses.items():
        if ctrl == baseline:
            continue
        _plot(axes[0], resp, ctrl, "w_tip", 1e3)
        _plot(axes[1], resp, ctrl, "w_tip_dot", 1e3)
        env = max(env, float(np.max(np.abs(_sig(resp, "w_tip", 1e3)))))
    if baseline in responses:
        _plot(axes[2], responses[baseline], baseline, "w_tip", 1e3)
        if env > 0:
            axes[2].axhspan(-env, env, color="0.88", label="range of (a)")
        axes[2].legend(fontsize="small", loc="upper right")
    axes[0].set_ylabel("tip deflection w(L) (mm)")
    axes[1].set_ylabel("tip rate ẇ(L) (mm/s)")
    axes[2].set_ylabel("w(L) (mm)")
    axes[0].set_title("(a) tip deflection", fontsize="medium", loc="left")
    axes[1].set_title("(b) tip deflection rate", fontsize="medium", loc="left")
    axes[2].set_title(f"(c) baseline: {label(baseline)} (own scale)", fontsize="medium", loc="left")
    return _finish(fig, list(axes), title or "Fig. 5 — first-mode suppression")


def torque(responses: dict, *, title=None, window: float = INITIAL_WINDOW):
    """Fig. 6: total torque τ, rigid part u_r and flexible part u_f; the first ``window`` s shaded.

    Parameters
    ----------
    responses : dict
        Controller name → step response (``tau``, ``u_r``, ``u_f`` [N m] outputs).
    title : str, optional
    window : float, optional
        Initial window of the paper's "higher initial torque" claim, s (default 0.5).

    Returns
    -------
    matplotlib.figure.Figure
        Axes (a) τ = u_r + u_f (the hub torque; for the modal reading τ = u_r and u_f is the
        modal force), (b) u_r, (c) u_f, all in N m.
    """
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(10.5, 8.2), sharex=True)
    for ctrl, resp in responses.items():
        for ax, sig in zip(axes, ("tau", "u_r", "u_f"), strict=True):
            _plot(ax, resp, ctrl, sig)
    for k, ax in enumerate(axes):
        ax.axvspan(0.0, window, color="0.9", zorder=0,
                   label=f"first {window:g} s (initial-torque claim)" if k == 0 else None)
    axes[0].set_ylabel("hub torque τ (N m)")
    axes[1].set_ylabel("u_r (N m)")
    axes[2].set_ylabel("u_f (N m)")
    axes[0].set_title("(a) total torque τ = u_r + u_f", fontsize="medium", loc="left")
    axes[1].set_title("(b) rigid part u_r", fontsize="medium", loc="left")
    axes[2].set_title("(c) flexible part u_f", fontsize="medium", loc="left")
    return _finish(fig, list(axes), title or "Fig. 6 — control torque")


def errors(responses: dict, reference: float = 1.0, band: float = 0.02, *, length: float,
           title=None):
    """Fig. 7: the rigid part's error θ_d − θ and the flexible part's tip position error.

    Parameters
    ----------
    responses : dict
        Controller name → step response (``theta`` [rad], ``y_tip`` [m] outputs).
    reference : float, optional
        θ_d, rad.
    band : float, optional
        Settling band, fraction of |θ_d| (shaded in (a); the linear range of its scale).
    length : float
        Link length L, m (the tip's reference position is L θ_d).
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure
        Axes (a) θ_d − θ [rad] and (b) y_tip − L θ_d [mm] — the tip's distance from where a
        rigid link at θ_d would put it: hub error and deflection together (Fig. 5 shows w(L)
        alone). Both on a symmetric-log scale, linear within ±band (a), ±band·L (b), so that the
        literal law's offset and the settled responses share one axis.
    """
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(10.5, 6.8), sharex=True)
    r = float(reference)
    y0 = float(length) * r
    for ctrl, resp in responses.items():
        _plot(axes[0], resp, ctrl, "theta_error")
        axes[1].plot(resp.time, 1e3 * (_sig(resp, "y_tip") - y0), label=label(ctrl), **style(ctrl))
    axes[0].axhspan(-band * abs(r), band * abs(r), color="0.85", label=f"±{100 * band:g} % band")
    axes[1].axhspan(-1e3 * band * abs(y0), 1e3 * band * abs(y0), color="0.85",
                    label=f"±{100 * band:g} % of L θ_d")
    axes[0].set_yscale("symlog", linthresh=band * abs(r))
    axes[1].set_yscale("symlog", linthresh=1e3 * band * abs(y0))
    axes[0].set_ylabel("θ_d − θ (rad)")
    axes[1].set_ylabel("y_tip − L θ_d (mm)")
    axes[0].set_title("(a) rigid part: hub error", fontsize="medium", loc="left")
    axes[1].set_title(f"(b) flexible part: tip position error (L = {length:g} m)",
                      fontsize="medium", loc="left")
    for ax in axes:
        ax.axhline(0.0, color="k", lw=0.6)
    return _finish(fig, list(axes), title or "Fig. 7 — tracking errors")


def compare_figures(responses: dict, plants, controllers, reference: float = 1.0,
                    band: float = 0.02, lengths=None) -> dict:
    """Figs. 4–7 for each plant: ``{"fig4_tracking_<plant>": Figure, …}``.

    Parameters
    ----------
    responses : dict
        ``(plant, controller) → response`` (:attr:`flexctl.CompareResult.responses`).
    plants, controllers : sequence of str
        Which plants and controllers, in drawing order.
    reference, band : float, optional
        θ_d [rad] and settling band.
    lengths : dict, optional
        Plant → link length L [m] (for Fig. 7's tip error; default 1.22 m, Table 1).
    """
    return {name: draw() for name, draw in
            _compare_figure_makers(responses, plants, controllers, reference, band, lengths).items()}


def _compare_figure_makers(responses: dict, plants, controllers, reference: float = 1.0,
                          band: float = 0.02, lengths=None) -> dict:
    """What :func:`compare_figures` draws, not drawn yet: ``{name: draw}``, ``draw()`` → Figure.

    Same parameters, names and order as :func:`compare_figures`; each figure can be drawn on its
    own (a share of them in another process: :func:`flexctl.studies._forked.save_compare_figures`).
    """
    from functools import partial

    makers = {}
    for plant in plants:
        rs = {c: responses[(plant, c)] for c in controllers if (plant, c) in responses}
        if not rs:
            continue
        sub = f", {reference:g} rad step — plant: {plant}"
        L = (lengths or {}).get(plant, 1.22)
        makers[f"fig4_tracking_{plant}"] = partial(tracking, rs, reference, band,
                                                   title="Fig. 4 — hub tracking" + sub)
        makers[f"fig5_vibration_{plant}"] = partial(vibration, rs,
                                                    title="Fig. 5 — first-mode suppression" + sub)
        makers[f"fig6_torque_{plant}"] = partial(torque, rs, title="Fig. 6 — control torque" + sub)
        makers[f"fig7_errors_{plant}"] = partial(errors, rs, reference, band, length=L,
                                                 title="Fig. 7 — tracking errors" + sub)
    return makers


# --------------------------------------------------------------------------
# python-control plot kinds: ControlPlot
# --------------------------------------------------------------------------
#: Marker size of the n-th system of :func:`pzmap` (largest first, drawn underneath).
_PZ_SIZES = (15, 11, 7.5, 5, 3.5)


def pzmap(systems, labels, *, ax=None, title=None):
    """Poles (x) and zeros (o) of several systems, e.g. τ → y_tip for n = 1, 2, 3 modes.

    Parameters
    ----------
    systems : sequence of control LTI systems
        Drawn in order; the first gets the largest markers (underneath), so that a pole or zero
        that n = 1, 2, 3 share shows as concentric rings, not one marker hiding the others.
    labels : sequence of str
        Legend label of each system.
    ax : matplotlib axes, optional
    title : str, optional

    Returns
    -------
    control.ControlPlot
        From ``control.pole_zero_plot``; axes labelled Re s, Im s (rad/s).
    """
    import control as ct
    import matplotlib.pyplot as plt

    if ax is None:                      # a new figure (python-control would draw on plt.gca())
        _, ax = plt.subplots(figsize=(7.5, 5.5))
    cplt = ct.pole_zero_plot(list(systems), ax=ax, label=list(labels), title=title or "")
    k = len(systems)
    for i in range(k):
        size = _PZ_SIZES[min(i, len(_PZ_SIZES) - 1)]
        for j, group in enumerate(cplt.lines[i]):
            for line in group:
                line.set_markersize(size)
                line.set_zorder(2 + i)
                if j == 1:                  # zeros: hollow rings
                    line.set_markerfacecolor("none")
                    line.set_markeredgewidth(1.4)
    ax0 = cplt.axes[0, 0]
    ax0.set_xlabel("Re s (rad/s)")
    ax0.set_ylabel("Im s (rad/s)")
    if title:
        ax0.set_title(title)
    ax0.legend(loc="upper left", fontsize="small")
    return cplt


def bode(systems, labels, *, omega_limits=None, omega_num=2000, title=None):
    """Bode plot, magnitude in dB, phase in degrees (``control.bode_plot``).

    Parameters
    ----------
    systems : sequence of control LTI systems
    labels : sequence of str
    omega_limits : (float, float), optional
        Frequency range, rad/s.
    omega_num : int, optional
    title : str, optional

    Returns
    -------
    control.ControlPlot
        Axes labelled "magnitude (dB)", "phase (deg)", "frequency ω (rad/s)".
    """
    import control as ct
    import matplotlib.pyplot as plt

    plt.figure(figsize=(8.5, 6.5))      # a new figure (python-control draws on the current one)
    cplt = ct.bode_plot(list(systems), omega_limits=omega_limits, omega_num=omega_num, dB=True,
                        label=list(labels), title=title)
    mag, ph = cplt.axes[0, 0], cplt.axes[1, 0]
    mag.set_ylabel("magnitude (dB)")
    ph.set_ylabel("phase (deg)")
    ph.set_xlabel("frequency ω (rad/s)")
    return cplt


def rlocus(loop, gains, *, design_gain=None, zoom_center=None, zoom_size=(2.0, 2.0),
           view=None, title=None):
    """Root locus with a zoom panel on the first flexible mode (as lab 03 draws it).

    Parameters
    ----------
    loop : control.TransferFunction
        Open loop k·L(s) of the locus.
    gains : array_like
        Gains k.
    design_gain : float, optional
        The design k (its closed-loop poles are marked).
    zoom_center : complex, optional
        Centre of the zoom panel, rad/s (default: the open-loop pole with the smallest
        positive imaginary part — the first flexible mode).
    zoom_size : (float, float), optional
        Width (Re) and height (Im) of the zoom panel, rad/s.
    view : float, optional
        Half-width of the main panel, rad/s (default 1.3 × the second flexible frequency, or
        3 × the first).
    title : str, optional

    Returns
    -------
    control.ControlPlot
        Two axes: the whole locus and the zoom, where the first mode's arc (hidden at the scale
        of the whole locus) shows.
    """
    import control as ct
    import matplotlib.pyplot as plt

    fig, (ax, axz) = plt.subplots(1, 2, figsize=(12.5, 5.2), gridspec_kw={"width_ratios": [1.4, 1.0]})
    c1 = ct.root_locus_plot(loop, gains=gains, ax=ax, initial_gain=design_gain)
    c2 = ct.root_locus_plot(loop, gains=gains, ax=axz, initial_gain=design_gain)
    poles = np.asarray(loop.poles())
    flex = np.sort(poles[poles.imag > 1e-6].imag)
    if zoom_center is None:
        zoom_center = poles[poles.imag > 1e-6][np.argmin(poles[poles.imag > 1e-6].imag)] if flex.size \
            else complex(0.0, 0.0)
    if view is None:
        view = 1.3 * flex[1] if flex.size > 1 else (3.0 * flex[0] if flex.size else 10.0)
    ax.set_xlim(-view, view)
    ax.set_ylim(-view, view)
    w, h = zoom_size
    axz.set_xlim(zoom_center.real - 0.75 * w, zoom_center.real + 0.25 * w)
    axz.set_ylim(zoom_center.imag - 0.5 * h, zoom_center.imag + 0.5 * h)
    ax.indicate_inset_zoom(axz, edgecolor="0.3")
    for a, t in ((ax, "whole locus"), (axz, f"zoom: first flexible mode ({abs(zoom_center):.4g} rad/s)")):
        a.axvline(0.0, color="k", lw=0.8)
        a.set_xlabel("Re s (rad/s)")
        a.set_ylabel("Im s (rad/s)")
        a.set_title(t, fontsize="medium", loc="left")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    lines = np.empty((1, 2), dtype=object)
    lines[0, 0], lines[0, 1] = c1.lines[0, 0], c2.lines[0, 0]
    return ct.ControlPlot(lines, np.array([[ax, axz]], dtype=object), fig)


# --------------------------------------------------------------------------
# Sweeps
# --------------------------------------------------------------------------
#: Metrics of :func:`sweep_map`: (field, scale, label with unit, log colour scale).
SWEEP_METRICS = (("settling_time", 1.0, "settling time, 2 % band (s)", False),
                 ("residual_vibration", 1e3, "residual vibration, RMS w(L) (mm)", True))


def _norm(values, log):
    import matplotlib.colors as mcolors

    v = np.concatenate([np.ravel(x) for x in values]) if values else np.array([])
    v = v[np.isfinite(v)]
    if log:
        v = v[v > 0]
    if v.size == 0:
        return mcolors.LogNorm(1e-3, 1.0) if log else mcolors.Normalize(0.0, 1.0)
    lo, hi = float(v.min()), float(v.max())
    if hi <= lo:
        hi = lo * 1.01 + (1e-12 if lo == 0 else 0.0)
    return mcolors.LogNorm(lo, hi) if log else mcolors.Normalize(lo, hi)


def sweep_map(result, axes: dict | None = None, random: bool | None = None, *, cmap="viridis_r"):
    """The metrics of a sweep against its swept parameters.

    Parameters
    ----------
    result : SweepResult
    axes : dict, optional
        Swept key → the grid values of each axis (default ``result.points`` reduced to its
        unique values).
    random : bool, optional
        A Monte Carlo design (default: from ``result.info["monte_carlo"]``).
    cmap : str, optional
        Colour map of the maps: ``"viridis_r"``, lab 06's sense (small = good = bright; NaN —
        not settled or diverged — white).

    Returns
    -------
    matplotlib.figure.Figure
        One row per metric of :data:`SWEEP_METRICS`. A 2-D grid: one map per controller, one
        colour scale per metric shared by the row (log for the residual vibration), labelled
        with name and unit. One swept key, or a Monte Carlo design: the metric against the
        first key, one curve or point cloud per controller in :data:`PALETTE`'s styles (a
        Monte Carlo design with two or more keys: a scatter of the first two keys coloured by
        the metric).
    """
    import matplotlib.pyplot as plt

    if random is None:
        random = bool(result.info.get("monte_carlo"))
    if axes is None:
        axes = {k: np.unique(np.asarray(v, dtype=float)) for k, v in result.points.items()}
    keys = list(axes)
    ctrls = list(result.controllers)
    nm = len(SWEEP_METRICS)
    grid2 = len(keys) == 2 and not random and all(np.size(axes[k]) > 1 for k in keys)
    scatter2 = len(keys) >= 2 and random
    per_ctrl = grid2 or scatter2
    ncol = len(ctrls) if per_ctrl else 1
    fig, grid = plt.subplots(nm, ncol, figsize=(4.6 * ncol + (1.2 if per_ctrl else 4.0), 3.3 * nm + 0.6),
                             squeeze=False, layout="constrained" if per_ctrl else None)
    band = np.asarray(result.table.get("band", [0.02]), dtype=float)
    band = float(band[0]) if band.size else 0.02
    for i, (metric, scale, mlabel, log) in enumerate(SWEEP_METRICS):
        mlabel = mlabel.replace("2 % band", f"{100 * band:g} % band")
        values = {c: result.column(c, metric).astype(float) * scale for c in ctrls}
        if per_ctrl:
            norm = _norm(list(values.values()), log)
            cm = plt.get_cmap(cmap).with_extremes(bad="white")
            mappable = None
            for j, c in enumerate(ctrls):
                ax = grid[i, j]
                v = values[c]
                if grid2:
                    a0, a1 = np.asarray(axes[keys[0]]), np.asarray(axes[keys[1]])
                    Z = np.ma.masked_invalid(v.reshape(a0.size, a1.size))
                    if log:
                        Z = np.ma.masked_less_equal(Z, 0.0)
                    mappable = ax.pcolormesh(a0, a1, Z.T, shading="nearest", norm=norm, cmap=cm)
                else:
                    x, y = result.column(c, keys[0]), result.column(c, keys[1])
                    ok = np.isfinite(v)
                    ax.scatter(x[~ok], y[~ok], s=14, facecolors="none", edgecolors="0.6",
                               label="not settled / diverged")
                    mappable = ax.scatter(x[ok], y[ok], c=v[ok], s=14, norm=norm, cmap=cm)
                ax.set_xlabel(parameter_label(keys[0]))
                ax.set_ylabel(parameter_label(keys[1]))
                ax.grid(False)
                if i == 0:
                    ax.set_title(label(c), color=style(c)["color"])
            fig.colorbar(mappable, ax=list(grid[i, :]), label=mlabel)
        else:
            ax = grid[i, 0]
            for c in ctrls:
                x = result.column(c, keys[0]).astype(float)
                order = np.argsort(x)
                st = style(c)
                if random:
                    ax.plot(x, values[c], ".", color=st["color"], label=label(c), ms=4)
                else:
                    ax.plot(x[order], values[c][order], marker="o", ms=3.5, label=label(c), **st)
            ax.set_xlabel(parameter_label(keys[0]))
            ax.set_ylabel(mlabel)
            if log:
                ax.set_yscale("log")
            ax.grid(True, lw=0.4)
            ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    design = "Monte Carlo" if random else "grid"
    fig.suptitle(f"Sweep: {result.info.get('runs', '?')} runs ({design})"
                 + (" — white: not settled within the run / diverged" if per_ctrl else
                    " — missing points: not settled / diverged"))
    if not per_ctrl:
        fig.tight_layout()
    return fig


#: zlib level of the PNGs :func:`save` writes (1: fast; matplotlib's default is 6).
PNG_COMPRESS_LEVEL = 1


def save(fig, out, name: str, formats=("png",), dpi: int = DPI) -> list[Path]:
    """Save a Figure or ControlPlot as ``out/name.<fmt>`` (png, svg, pdf) at ≥ 150 dpi.

    Figs. 4–7 (laid out once with fixed margins when drawn) are written as they are; any other
    figure with a tight bounding box (``bbox_inches="tight"``), which lays it out again.
    PNGs are compressed at zlib level :data:`PNG_COMPRESS_LEVEL` (lossless; measured on
    Figs. 4–7: 12 % larger files than matplotlib's level 6, the encoding 3–4× faster).
    """
    fig = getattr(fig, "figure", fig)
    bbox = None if fig in _FIXED else "tight"
    paths = []
    for fmt in formats:
        if fmt not in FIG_FORMATS:
            raise ValueError(f"figure format must be one of {FIG_FORMATS}; got {fmt!r}.")
        p = Path(out) / f"{name}.{fmt}"
        kw = {"pil_kwargs": {"compress_level": PNG_COMPRESS_LEVEL}} if fmt == "png" else {}
        fig.savefig(p, dpi=max(int(dpi), DPI), bbox_inches=bbox, **kw)
        paths.append(p)
    return paths
