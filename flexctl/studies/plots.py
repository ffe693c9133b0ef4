"""Figures of flexctl: one palette, one style per controller, the same in every figure.

:data:`PALETTE` maps a controller — its family, sliding-mode law and actuation, the triple of
:attr:`flexctl.controllers.registry.Controller.key` — to one colour, line style and width;
:func:`style` finds it from any name flexctl uses for a controller (a registered name or alias
of :mod:`flexctl.controllers.registry`, a law name as lab 04 uses them, or the triple itself;
a registered controller without a palette entry draws in :data:`UNLISTED_STYLE`).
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
:func:`torque`         Fig. 6: hub torque τ (u_r + u_f; u_r alone for the modal-force
                       reading), u_r and u_f; the first 0.5 s (the initial-torque claim)
                       shaded; the sign law as a 50 ms moving mean over its raw range
:func:`errors`         Fig. 7: hub error θ_d − θ (the rigid part) and tip deflection
                       w(L) = y_tip − L θ (the flexible part), linear axes, each with a zoom
                       about zero beside it
:func:`compare_figures` Figs. 4–7 for each plant of a comparison
:func:`pzmap`          poles and zeros for several mode counts, one marker size per n;
                       optionally a zoom panel on the slow ones, each annotated
:func:`bode`           Bode magnitude (dB) and phase
:func:`rlocus`         root locus with a zoom panel on the first flexible mode's branch
:func:`sweep_map`      sweep metrics: maps (2-D grids) or curves, labelled axes, one colour
                       scale per metric
=====================  ======================================================================
"""

from __future__ import annotations

import weakref
from pathlib import Path

import numpy as np

from ..vocabulary import (
    FIG_FORMATS,
    PARAMETER_LABELS,
    PI_LAWS,
    SMC_LAWS,
)

__all__ = ["PALETTE", "style", "label", "controller_key", "DPI", "INITIAL_WINDOW",
           "UNLISTED_STYLE", "CHATTERING_LAWS", "CHATTER_WINDOW", "moving_window", "RLOCUS_ZOOM_REACH",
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

#: (family, law, actuation) → line style (color, ls, lw; zorder where a curve must stay on top).
#: The one palette of flexctl's figures.
PALETTE = {
    ("hybrid", "paper", "modal"): {"color": _TAB["blue"], "ls": "-", "lw": 2.0},
    ("hybrid", "paper", "hub"): {"color": _TAB["green"], "ls": "--", "lw": 1.4},
    ("hybrid", "paper-saturated", "hub"): {"color": _TAB["olive"], "ls": "--", "lw": 1.2},
    ("hybrid", "no-integral", "hub"): {"color": _TAB["orange"], "ls": "-", "lw": 1.4},
    ("hybrid", "zero-offset", "hub"): {"color": _TAB["cyan"], "ls": "-.", "lw": 1.3},
    ("hybrid", "sign", "hub"): {"color": _TAB["purple"], "ls": ":", "lw": 0.9},
    ("fuzzy", None, "hub"): {"color": _TAB["red"], "ls": "-", "lw": 1.6},
    # PD only draws on top (zorder 3 > matplotlib's 2 for lines), with hollow markers spaced along
    # the curve (markevery: a fraction of the axes diagonal): its hub angle coincides with the
    # modal reading's (the same rigid poles), whose thick line hid it.
    ("pd", None, "hub"): {"color": _TAB["grey"], "ls": (0, (6, 2, 1.5, 2)), "lw": 1.4, "zorder": 3,
                          "marker": "o", "ms": 3.5, "mfc": "white", "markevery": 0.045},
    ("lqr", None, "hub"): {"color": _TAB["brown"], "ls": "-", "lw": 1.4},
}
# The modal-force reading of the other laws (not in compare; e.g. a user's own study).
for (_f, _law, _a), _st in list(PALETTE.items()):
    if _f == "hybrid" and _a == "hub" and (_f, _law, "modal") not in PALETTE:
        PALETTE[(_f, _law, "modal")] = {**_st, "lw": _st["lw"] + 0.6}

#: The style of a registered controller whose (family, law, actuation) has no entry above
#: (:func:`flexctl.controllers.registry.register` needs no edit here).
UNLISTED_STYLE = {"color": _TAB["pink"], "ls": "-", "lw": 1.4}


def controller_key(name) -> tuple:
    """The (family, law, actuation) of a controller named any way flexctl names one.

    Parameters
    ----------
    name : str or tuple
        A registered controller (:func:`flexctl.controllers.registry.names`, e.g.
        ``"hybrid (no-integral)"``, ``"PD only"``, ``"LQG"``) or one of its aliases (the sweep's
        ``"hybrid"`` — the zero-offset law —, ``"hybrid-paper"``, ``"fuzzy"``, ``"pd"``, ``"lqr"``),
        a law name (``"paper"``, ``"sign"``, …: the hybrid with the hub motor, as lab 04 names
        them), or the triple itself.

    Raises
    ------
    KeyError
        For a name that names no controller.
    """
    from ..controllers import registry

    if isinstance(name, tuple):
        key = name
    elif isinstance(name, str) and ("hybrid", name, "hub") in PALETTE and name not in registry.aliases():
        key = ("hybrid", name, "hub")
    else:
        try:
            return registry.get(name).key
        except ValueError as exc:
            raise KeyError(f"{name!r} names no controller of flexctl's palette ({exc}); or use a "
                           "law name.") from None
    if key not in PALETTE:
        raise KeyError(f"{key!r} is not in flexctl.studies.plots.PALETTE.")
    return key


def style(name) -> dict:
    """Line style of a controller (a copy of its :data:`PALETTE` entry: color, ls, lw, and for
    PD only zorder and markers, drawn on top of the curve it coincides with)."""
    return dict(PALETTE.get(controller_key(name), UNLISTED_STYLE))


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


#: Laws whose u_f is discontinuous (the sign law, eq. 28): their torque chatters from sample to
#: sample, so :func:`torque` draws a moving mean with the raw range shaded.
CHATTERING_LAWS = tuple(law for law in SMC_LAWS if law not in PI_LAWS)
#: Window of the moving mean and range of a chattering torque in :func:`torque`, s.
CHATTER_WINDOW = 0.05


def _chatters(ctrl) -> bool:
    try:
        return controller_key(ctrl)[1] in CHATTERING_LAWS
    except KeyError:
        return False


def moving_window(t, y, window: float):
    """Centred moving mean, minimum and maximum of ``y`` over ``window`` seconds.

    Parameters
    ----------
    t, y : array_like
        Uniformly sampled time (s) and signal.
    window : float
        Width of the window, s (at least one sample; shortened at both ends of the record).

    Returns
    -------
    (mean, lo, hi) : tuple of ndarray
        Same length as ``y``.
    """
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    dt = float(t[1] - t[0]) if t.size > 1 else 1.0
    half = max(int(round(0.5 * window / dt)), 0)
    n = y.size
    idx = np.arange(n)
    lo_i, hi_i = np.maximum(idx - half, 0), np.minimum(idx + half, n - 1)
    c = np.concatenate([[0.0], np.cumsum(y)])
    mean = (c[hi_i + 1] - c[lo_i]) / (hi_i - lo_i + 1)
    from numpy.lib.stride_tricks import sliding_window_view

    pad = np.pad(y, half, mode="edge")
    win = sliding_window_view(pad, 2 * half + 1)
    # edge padding repeats the end samples, which lie in the shortened window: min/max exact
    return mean, win.min(axis=1), win.max(axis=1)


def _plot_torque(ax, resp, ctrl, signal, window):
    """One controller's torque signal on ``ax``; a chattering law as a moving mean over its
    raw range (shaded), so that its chatter does not cover the other curves."""
    if not _chatters(ctrl):
        return _plot(ax, resp, ctrl, signal)
    st = style(ctrl)
    mean, lo, hi = moving_window(resp.time, _sig(resp, signal), window)
    ax.fill_between(resp.time, lo, hi, color=st["color"], alpha=0.22, lw=0, zorder=1,
                    label=f"{label(ctrl)}: raw range over {1e3 * window:g} ms")
    return ax.plot(resp.time, mean, label=f"{label(ctrl)}: {1e3 * window:g} ms mean",
                   **{**st, "ls": "-", "lw": max(st["lw"], 1.1)})


def torque(responses: dict, *, title=None, window: float = INITIAL_WINDOW,
           chatter_window: float = CHATTER_WINDOW):
    """Fig. 6: hub torque τ, rigid part u_r and flexible part u_f; the first ``window`` s shaded.

    Parameters
    ----------
    responses : dict
        Controller name → step response (``tau``, ``u_r``, ``u_f`` [N m] outputs).
    title : str, optional
    window : float, optional
        Initial window of the paper's "higher initial torque" claim, s (default 0.5).
    chatter_window : float, optional
        Window of the moving mean and range of a chattering law's torque, s (default 50 ms).

    Returns
    -------
    matplotlib.figure.Figure
        Axes, all in N m: (a) the hub torque τ each controller applies — u_r + u_f with the hub
        motor, u_r alone for the modal-force reading (whose u_f acts on δ, not on the hub),
        (b) u_r, (c) u_f (a hub torque, or for the modal reading the generalized force on the
        modal equation). The sign law's (:data:`CHATTERING_LAWS`) τ and u_f switch from sample
        to sample: drawn as their ``chatter_window`` moving mean, the raw min–max range shaded.
    """
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(10.5, 8.6), sharex=True)
    modal = []
    for ctrl, resp in responses.items():
        _plot_torque(axes[0], resp, ctrl, "tau", chatter_window)
        _plot(axes[1], resp, ctrl, "u_r")               # the PD part: smooth for every law
        _plot_torque(axes[2], resp, ctrl, "u_f", chatter_window)
        try:
            if controller_key(ctrl)[2] == "modal":
                modal.append(label(ctrl))
        except KeyError:
            pass
    for k, ax in enumerate(axes):
        ax.axvspan(0.0, window, color="0.9", zorder=0,
                   label=f"first {window:g} s (initial-torque claim)" if k == 0 else None)
    axes[0].set_ylabel("hub torque τ (N m)")
    axes[1].set_ylabel("u_r (N m)")
    axes[2].set_ylabel("u_f (N m)")
    axes[0].set_title("(a) hub torque τ: u_r + u_f with the hub motor"
                      + ("; u_r alone for the modal-force reading" if modal else ""),
                      fontsize="medium", loc="left")
    axes[1].set_title("(b) rigid part u_r (PD, eq. 22–23)", fontsize="medium", loc="left")
    axes[2].set_title("(c) flexible part u_f: a hub torque"
                      + ("; for the modal-force reading a generalized force on δ_1, not a hub torque"
                         if modal else ""), fontsize="medium", loc="left")
    return _finish(fig, list(axes), title or "Fig. 6 — control torque")


def _zoom_window(ax, lo, hi, t0, t1):
    """Outline on the full view ``ax`` the window of its zoom panel."""
    from matplotlib.patches import Rectangle

    ax.add_patch(Rectangle((t0, lo), t1 - t0, hi - lo, fill=False, ec="0.35", lw=0.8, ls="--",
                           zorder=6))


def errors(responses: dict, reference: float = 1.0, band: float = 0.02, *, length: float,
           title=None, zoom: float = 1.5, w_zoom: float = 0.1, baseline="PD only"):
    """Fig. 7: the rigid part's error θ_d − θ and the flexible part's tip deflection w(L).

    Parameters
    ----------
    responses : dict
        Controller name → step response (``theta``, ``theta_error`` [rad], ``y_tip`` [m]
        outputs).
    reference : float, optional
        θ_d, rad.
    band : float, optional
        Settling band, fraction of |θ_d| (shaded in (a) and its zoom).
    length : float
        Link length L, m: the flexible part of the tip position is y_tip − L θ.
    title : str, optional
    zoom : float, optional
        Half-height of the zoom on the hub error, in bands (default 1.5: ±3 % of |θ_d|).
    w_zoom : float, optional
        Half-height of the zoom on the deflection, a fraction of the largest |w(L)| of the
        controllers other than ``baseline`` (default 10 %).
    baseline : str, optional
        The controller whose undamped first mode would fill the deflection panels (default the
        PD-only loop): drawn there beneath the others, half transparent, and left out of the
        zoom's scale.

    Returns
    -------
    matplotlib.figure.Figure
        Axes, all linear: (a) θ_d − θ [rad] over the run, (a′) the same about zero (±``zoom``
        bands, the band shaded), (b) y_tip − L θ = w(L) [mm], the tip's elastic deflection (the
        tip position error y_tip − L θ_d is L(θ − θ_d) + w(L): (a) times L plus (b)), (b′) the
        same about zero. The zoom windows are outlined on the full views; they start 0.3 s
        before the first hub error enters the zoom of (a′).
    """
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(12.5, 7.2))
    gs = fig.add_gridspec(2, 2, width_ratios=[1.0, 1.0])
    ax_a = fig.add_subplot(gs[0, 0])
    ax_az = fig.add_subplot(gs[0, 1])
    ax_b = fig.add_subplot(gs[1, 0], sharex=ax_a)
    ax_bz = fig.add_subplot(gs[1, 1], sharex=ax_az)
    r = float(reference)
    L = float(length)
    e_half = zoom * band * abs(r)
    defl = {c: 1e3 * (_sig(rs, "y_tip") - L * _sig(rs, "theta")) for c, rs in responses.items()}
    w_peak = max((float(np.max(np.abs(w))) for c, w in defl.items() if c != baseline),
                 default=0.0) or max((float(np.max(np.abs(w))) for w in defl.values()), default=1.0)
    w_half = w_zoom * (w_peak or 1.0)
    for ctrl, resp in responses.items():
        for ax in (ax_a, ax_az):
            _plot(ax, resp, ctrl, "theta_error")
        st = style(ctrl) if ctrl != baseline else {**style(ctrl), "zorder": 1.5, "alpha": 0.55}
        for ax in (ax_b, ax_bz):
            ax.plot(resp.time, defl[ctrl], label=label(ctrl), **st)
    for ax in (ax_a, ax_az):
        ax.axhspan(-band * abs(r), band * abs(r), color="0.85", zorder=0,
                   label=f"±{100 * band:g} % band" if ax is ax_az else None)
    enter = []
    for rs in responses.values():
        inside = np.abs(_sig(rs, "theta_error")) < e_half
        if inside.any():
            enter.append(float(np.asarray(rs.time)[np.argmax(inside)]))
    t_end = max(float(np.asarray(rs.time)[-1]) for rs in responses.values())
    t0 = max(0.0, min(enter) - 0.3) if enter else 0.0
    ax_az.set_xlim(t0, t_end)
    ax_az.set_ylim(-e_half, e_half)
    ax_bz.set_ylim(-w_half, w_half)
    _zoom_window(ax_a, -e_half, e_half, t0, t_end)
    _zoom_window(ax_b, -w_half, w_half, t0, t_end)
    for ax in (ax_a, ax_az, ax_b, ax_bz):
        ax.axhline(0.0, color="k", lw=0.6)
    ax_a.set_ylabel("θ_d − θ (rad)")
    ax_az.set_ylabel("θ_d − θ (rad)")
    ax_b.set_ylabel("w(L) = y_tip − L θ (mm)")
    ax_bz.set_ylabel("w(L) (mm)")
    ax_a.set_title("(a) rigid part: hub error θ_d − θ", fontsize="medium", loc="left")
    ax_az.set_title(f"(a′) hub error about 0 (±{100 * zoom * band:g} % of θ_d)",
                    fontsize="medium", loc="left")
    ax_b.set_title(f"(b) flexible part: tip deflection w(L) = y_tip − L θ (L = {L:g} m)",
                   fontsize="medium", loc="left")
    ax_bz.set_title(f"(b′) w(L) about 0 (±{w_half:.3g} mm: {100 * w_zoom:g} % of the peak"
                    + (f" without {label(baseline)}" if baseline in responses else "") + ")",
                    fontsize="medium", loc="left")
    ax_b.set_xlabel("time t (s)")
    return _finish(fig, [ax_a, ax_az, ax_b, ax_bz], title or "Fig. 7 — tracking errors",
                   legend_ax=ax_az, rows=2, cols=2, hgap=0.9, wgap=0.95)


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
        Plant → link length L [m] (for Fig. 7's w(L) = y_tip − L θ; default 1.22 m, Table 1).
    """
    return {name: draw() for name, draw in
            _compare_figure_makers(responses, plants, controllers, reference, band, lengths).items()}


def _compare_figure_makers(responses: dict, plants, controllers, reference: float = 1.0,
                          band: float = 0.02, lengths=None) -> dict:
    """What :func:`compare_figures` draws, not drawn yet: ``{name: draw}``, ``draw()`` → Figure.

    Same parameters, names and order as :func:`compare_figures`; each figure can be drawn on its
    own.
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


def _style_pz(cplt, k):
    for i in range(k):
        size = _PZ_SIZES[min(i, len(_PZ_SIZES) - 1)]
        for j, group in enumerate(cplt.lines[i]):
            for line in group:
                line.set_markersize(size)
                line.set_zorder(2 + i)
                if j == 1:                  # zeros: hollow rings
                    line.set_markerfacecolor("none")
                    line.set_markeredgewidth(1.4)


def _pz_points(systems):
    """Every pole and zero of ``systems``: (complex array, is_zero bool array, system index)."""
    pts, kind, who = [], [], []
    for i, g in enumerate(systems):
        for arr, z in ((np.asarray(g.poles()), False), (np.asarray(g.zeros()), True)):
            pts += list(arr)
            kind += [z] * arr.size
            who += [i] * arr.size
    return np.asarray(pts, dtype=complex), np.asarray(kind, dtype=bool), np.asarray(who)


def pzmap(systems, labels, *, ax=None, title=None, zoom=None):
    """Poles (x) and zeros (o) of several systems, e.g. τ → y_tip for n = 1, 2, 3 modes.

    Parameters
    ----------
    systems : sequence of control LTI systems
        Drawn in order; the first gets the largest markers (underneath), so that a pole or zero
        that n = 1, 2, 3 share shows as concentric rings, not one marker hiding the others.
    labels : sequence of str
        Legend label of each system.
    ax : matplotlib axes, optional
        Draw the full view there (no zoom panel).
    title : str, optional
    zoom : float, optional
        Radius R of a zoom panel beside the full view, rad/s: the poles and zeros with
        |s| ≤ R, each of the last system's (upper half-plane) annotated with its value. Without
        it, one panel.

    Returns
    -------
    control.ControlPlot
        From ``control.pole_zero_plot``; axes (one, or the full view and the zoom) labelled
        Re s, Im s (rad/s); ``lines`` are the full view's. When every pole and zero lies within
        5 % of the largest |Im s| from the imaginary axis (lightly damped modes, e.g. the
        collocated τ → θ), the full view's real axis is widened to ±15 % of it — so that the
        map shows them on the jω axis instead of stretching a real-part spread of 0.2 rad/s over
        the width — and each upper pole (right) and zero (left) of the last system is labelled
        with its imaginary part.
    """
    import control as ct
    import matplotlib.pyplot as plt

    systems = list(systems)
    k = len(systems)
    if ax is None:                      # a new figure (python-control would draw on plt.gca())
        if zoom is None:
            _, ax = plt.subplots(figsize=(7.5, 5.5))
        else:
            fig, (ax, axz) = plt.subplots(1, 2, figsize=(13.5, 5.8),
                                          gridspec_kw={"width_ratios": [1.15, 1.0]})
    if zoom is None:
        axz = None
    cplt = ct.pole_zero_plot(systems, ax=ax, label=list(labels), title="")
    _style_pz(cplt, k)
    pts, is_zero, who = _pz_points(systems)
    finite = np.isfinite(pts)
    pts, is_zero, who = pts[finite], is_zero[finite], who[finite]
    ymax = float(np.max(np.abs(pts.imag))) if pts.size else 1.0
    re_lo, re_hi = (float(pts.real.min()), float(pts.real.max())) if pts.size else (-1.0, 1.0)
    on_axis = pts.size and ymax > 0 and max(abs(re_lo), abs(re_hi)) < 0.05 * ymax
    last = who == k - 1
    if on_axis:
        ax.set_xlim(-0.15 * ymax, 0.15 * ymax)
        for p, z in zip(pts[last], is_zero[last], strict=True):
            if p.imag > 1e-9 * ymax:
                ax.annotate(f"{p.imag:.4g}", (p.real, p.imag), xytext=(-9 if z else 9, 0),
                            textcoords="offset points", ha="right" if z else "left",
                            va="center", fontsize="x-small")
        ax.text(0.99, 0.01, f"labels: Im s (rad/s) of {labels[-1]}; poles right, zeros left; "
                            f"all |Re s| ≤ {max(abs(re_lo), abs(re_hi)):.2g} rad/s",
                transform=ax.transAxes, ha="right", va="bottom", fontsize="x-small")
    axes = [ax]
    if axz is not None:
        c2 = ct.pole_zero_plot(systems, ax=axz, label=list(labels), title="")
        _style_pz(c2, k)
        near = np.abs(pts) <= zoom
        sel = pts[near] if near.any() else np.array([0j])
        lo, hi = float(sel.real.min()), float(sel.real.max())
        pad = 0.12 * max(hi - lo, 1e-3 * zoom)
        axz.set_xlim(lo - pad, hi + pad)
        axz.set_ylim(-1.05 * zoom, 1.05 * zoom)
        count = {}
        for p, z in zip(pts[near & last], is_zero[near & last], strict=True):
            key = (bool(z), f"{p.real:.3g}", f"{p.imag:.4g}")
            count.setdefault(key, [p, 0])[1] += 1
        for (z, _, _), (p, m) in count.items():
            if p.imag >= 0:
                txt = (f"{p.real:.3g}" + (f" ± {p.imag:.4g}j" if p.imag > 0 else "")
                       + (f" (×{m})" if m > 1 else ""))
                right = p.real > 0.5 * (lo + hi)        # in the right half: text to the left
                axz.annotate(("zero " if z else "pole ") + txt, (p.real, p.imag),
                             xytext=(-8 if right else 8, -12 if z else 6),
                             textcoords="offset points", ha="right" if right else "left",
                             fontsize="x-small")
        axz.set_title(f"(b) zoom: |s| ≤ {zoom:.3g} rad/s (Re and Im scales differ)",
                      fontsize="medium", loc="left")
        ax.set_title("(a) all poles and zeros", fontsize="medium", loc="left")
        axes.append(axz)
        if axz.get_legend() is not None:
            axz.get_legend().remove()
    for a in axes:
        a.set_xlabel("Re s (rad/s)")
        a.set_ylabel("Im s (rad/s)")
        a.axvline(0.0, color="0.6", lw=0.6, zorder=0)
    fig = ax.figure
    if title:
        (fig.suptitle if axz is not None else ax.set_title)(title)
    ax.legend(loc="upper left", fontsize="small")
    if axz is None:
        return cplt
    fig.tight_layout()
    return ct.ControlPlot(cplt.lines, np.array([[ax, axz]], dtype=object), fig)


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


#: How far the zoom of :func:`rlocus` follows the first mode's branch: up to this many times the
#: design gain, unless the branch ends at a zero next to the mode (then to that zero).
RLOCUS_ZOOM_REACH = 1.5


def _branch_window(loop, gains, center, design_gain):
    """The box (re_lo, re_hi, im_lo, im_hi) of the root-locus branch that starts at ``center``.

    The branch is followed to a zero of ``loop`` within 10 % of |center| when it ends there
    (the collocated arc), else up to :data:`RLOCUS_ZOOM_REACH` × ``design_gain`` (or, without
    one, until it has moved 20 % of |center| away).
    """
    import control as ct

    g = np.asarray(gains, dtype=float)
    loci = np.asarray(ct.root_locus_map(loop, g).loci)
    col = int(np.argmin(np.abs(loci[0] - center)))
    branch = loci[:, col]
    zeros = np.asarray(loop.zeros())
    scale = max(abs(center), 1e-9)
    near = zeros[np.abs(zeros - center) < 0.1 * scale] if zeros.size else zeros
    if near.size and np.abs(branch[-1] - near).min() < 0.1 * scale:
        seg = np.concatenate([branch, near])
    elif design_gain is not None:
        seg = branch[g <= RLOCUS_ZOOM_REACH * design_gain]
    else:
        seg = branch[: max(int(np.argmax(np.abs(branch - center) > 0.2 * scale)), 2)]
    seg = np.concatenate([seg, [center]])
    lo, hi = float(seg.real.min()), float(seg.real.max())
    blo, bhi = float(seg.imag.min()), float(seg.imag.max())
    pad = 0.15 * max(hi - lo, bhi - blo, 1e-3 * scale)
    return lo - pad, hi + pad, blo - pad, bhi + pad, bool(near.size)


def rlocus(loop, gains, *, design_gain=None, zoom_center=None, zoom_size=None,
           view=None, title=None):
    """Root locus with a zoom panel on the branch of the first flexible mode (as lab 03 draws it).

    Parameters
    ----------
    loop : control.TransferFunction
        Open loop k·L(s) of the locus.
    gains : array_like
        Gains k.
    design_gain : float, optional
        The design k (its closed-loop poles are marked).
    zoom_center : complex, optional
        Open-loop pole whose branch the zoom follows, rad/s (default: the pole with the smallest
        positive imaginary part — the first flexible mode).
    zoom_size : (float, float), optional
        Width (Re) and height (Im) of the zoom panel about ``zoom_center``, rad/s. Default: the
        box of the branch from that pole — to a zero next to it where the branch ends there
        (the collocated θ loop's arc), else up to :data:`RLOCUS_ZOOM_REACH` × ``design_gain``
        (the tip loop's branch, which leaves into the right half-plane towards its
        non-minimum-phase zero) — padded by 15 %.
    view : float, optional
        Half-width of the main panel, rad/s (default 1.3 × the second flexible frequency, or
        3 × the first).
    title : str, optional

    Returns
    -------
    control.ControlPlot
        Two axes: the whole locus and the zoom, where the first mode's branch (hidden at the
        scale of the whole locus) shows.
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
    zoom_center = complex(zoom_center)
    if view is None:
        view = 1.3 * flex[1] if flex.size > 1 else (3.0 * flex[0] if flex.size else 10.0)
    ax.set_xlim(-view, view)
    ax.set_ylim(-view, view)
    if zoom_size is None:
        x0, x1, y0, y1, to_zero = _branch_window(loop, gains, zoom_center, design_gain)
        what = ("to its zero" if to_zero else
                f"to k = {RLOCUS_ZOOM_REACH:g} × design" if design_gain is not None else "")
    else:
        w, h = zoom_size
        x0, x1 = zoom_center.real - 0.5 * w, zoom_center.real + 0.5 * w
        y0, y1 = zoom_center.imag - 0.5 * h, zoom_center.imag + 0.5 * h
        what = ""
    axz.set_xlim(x0, x1)
    axz.set_ylim(y0, y1)
    ax.indicate_inset_zoom(axz, edgecolor="0.3")
    ztitle = (f"zoom: branch from the first flexible mode ({abs(zoom_center):.4g} rad/s)"
              + (f" {what}" if what else ""))
    for a, t in ((ax, "whole locus"), (axz, ztitle)):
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
                    ax.plot(x, values[c], ".", color=st["color"], label=label(c), ms=4)  # points only
                else:
                    ax.plot(x[order], values[c][order], label=label(c),
                            **{**st, "marker": "o", "ms": 3.5, "markevery": None})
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
