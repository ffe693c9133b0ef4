"""``flexctl analyze``: the pole/zero table of the link for n = 1…N modes, with its figures
(pole-zero maps, Bode magnitudes, root loci) and tables written to a folder.

The linear analysis itself is :mod:`flexctl.analysis`; this module draws and writes.
"""


from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import control as ct
import numpy as np

from .._validate import check_choice, check_positive, show
from ..analysis.pole_zero import OUTPUTS, channel_tf, parse_modes, pole_zero_table
from ..analysis.zeros import siso, transmission_zeros
from ..plant.model import FlexibleLink
from ..plant.params import TABLE1, LinkParams
from ..studies.reporting import prepare_out, save_figure, write_table
from ..vocabulary import PAYLOADS, SHAPES

__all__ = ["analyze", "AnalysisResult"]


@dataclass
class AnalysisResult:
    """What :func:`analyze` computed: the table, the links, figures and files.

    ``figures`` holds matplotlib figures by name; ``plots`` the same as the
    ``control.ControlPlot`` objects :mod:`flexctl.studies.plots` returned (lines, axes, legend).
    """

    table: list[dict]
    links: dict[int, FlexibleLink]
    figures: dict = field(default_factory=dict)
    files: list[Path] = field(default_factory=list)
    plots: dict = field(default_factory=dict)


def _mark_rhp(ax, zeros, n, first, note=True):
    """Circle the right-half-plane zeros; annotate the slowest one with n (if ``note``)."""
    rhp = [z for z in zeros if z.real > 1e-9 * max(1.0, abs(z))]
    if rhp:
        ax.plot([z.real for z in rhp], [z.imag for z in rhp], "o", ms=20, mfc="none",
                mec="red", mew=1.2, label="non-minimum-phase zero" if first else None)
        if not note:
            return True
        z0 = min(rhp, key=abs)
        ax.annotate(f"n={n}: {z0.real:.3g}", (z0.real, z0.imag), xytext=(-10, 16 + 11 * (n - 1)),
                    textcoords="offset points", color="red", fontsize="small")
    return bool(rhp)


def analyze(out=None, modes=3, payload: str = "consistent", params: LinkParams = TABLE1,
            shapes: str = "clamped-mass", kp: float = 5.0, kd: float = 5.0,
            formats=("png",), progress=None) -> AnalysisResult:
    """Pole–zero, Bode and root-locus analysis of the link for n = 1..N modes.

    Parameters
    ----------
    out : str or Path, optional
        Folder for the figures and tables; nothing is written when None.
    modes : int, str or list of int, optional
        Mode counts: ``N`` means 1..N; ``"a..b"`` a range.
    payload, shapes : str, optional
        Payload model and shape family of :class:`flexctl.FlexibleLink`.
    params : LinkParams, optional
        Physical parameters (default Table 1).
    kp, kd : float, optional
        PD gains (1/s², 1/s) of the root-locus loops; the locus gain k
        multiplies (s + kp/kd) and the augmented PD's linearization,
        k = M_θθ·kd, is marked.
    formats : tuple of {"png", "svg", "pdf"}
        Figure formats (PNG at 150 dpi).

    Returns
    -------
    AnalysisResult
        ``table`` (rows of :func:`pole_zero_table`), ``links`` by n,
        ``figures`` by name (matplotlib figures) and ``files`` written.

    Notes
    -----
    Figures: ``pzmap_theta``, ``pzmap_y_tip`` (all n overlaid, one marker size per n so
    that shared poles and zeros show as rings; NMP zeros circled; beside the full view a zoom
    on |s| ≤ 1.5 ω_1 (θ) or 1.2 × the slowest NMP zero (tip), its poles and zeros annotated),
    ``bode``
    (τ → θ and τ → y_tip/L at the largest n, magnitude in dB),
    ``rlocus_theta``, ``rlocus_y_tip`` (PD loop closed on θ and on y_tip/L at
    the largest n, with a zoom panel on the branch of the first flexible mode), drawn by
    :mod:`flexctl.studies.plots`.
    """
    from . import plots

    payload = check_choice("payload", payload, PAYLOADS)
    shapes = check_choice("shapes", shapes, SHAPES)
    kp, kd = check_positive("kp", kp), check_positive("kd", kd)
    if not isinstance(params, LinkParams):
        raise TypeError(f"params must be a LinkParams, got {type(params).__name__}.")
    if isinstance(formats, str) or not all(isinstance(f, str) for f in formats):
        raise TypeError(f"formats must be a sequence of figure formats ('png', 'svg'), got "
                        f"{show(formats)}.")
    from ..vocabulary import FIG_FORMATS
    for f in formats:
        check_choice("formats", f, FIG_FORMATS)
    if progress is not None and not callable(progress):
        raise TypeError(f"progress must be None or a callable taking one message, got "
                        f"{type(progress).__name__}.")
    mode_list = parse_modes(modes)
    outdir = prepare_out(out) if out is not None else None
    say = progress or (lambda msg: None)
    say(f"pole/zero table for n = {mode_list}")
    table = pole_zero_table(mode_list, payload, params, shapes)
    links = {n: FlexibleLink(params, n, shapes, payload) for n in mode_list}
    nmax = mode_list[-1]
    L = params.length
    res = AnalysisResult(table=table, links=links)

    w1 = links[nmax].frequencies()[0]
    for out_name in OUTPUTS:
        say(f"pole-zero map tau -> {out_name}")
        systems = [siso(links[n], out_name) for n in mode_list]
        # the zoom: the first flexible mode and, for the tip, each n's slowest right-half-plane zero
        slow_nmp = [min(abs(z) for z in rhp) for rhp in
                    ([z for z in transmission_zeros(links[n], out_name)
                      if z.real > 1e-9 * max(1.0, abs(z))] for n in mode_list) if rhp]
        zoom = 1.2 * max([w1, *slow_nmp]) if slow_nmp else 1.5 * w1
        cplt = plots.pzmap(systems, [f"n = {n}" for n in mode_list], zoom=zoom,
                           title=f"Poles (x) and zeros (o) of tau -> {out_name}, n = "
                                 f"{mode_list[0]}..{nmax} ({payload} payload)")
        first = True
        for ax in cplt.axes.flat:
            for n in mode_list:
                if _mark_rhp(ax, transmission_zeros(links[n], out_name), n, first,
                             note=ax is not cplt.axes[0, 0]):
                    first = False
        cplt.axes[0, 0].legend(loc="upper left", fontsize="small")
        res.plots[f"pzmap_{out_name}"] = cplt
        res.figures[f"pzmap_{out_name}"] = cplt.figure

    say("Bode plots")
    g_th = siso(links[nmax], "theta")
    g_y = siso(links[nmax], "y_tip") * (1.0 / L)
    w = links[nmax].frequencies()
    cplt = plots.bode([g_th, g_y], ["tau -> theta (collocated)", "tau -> y_tip/L (non-collocated)"],
                      omega_limits=(0.3 * w[0], 3 * w[-1]),
                      title=f"Bode, n = {nmax} ({payload} payload): rad/(N m), magnitude in dB")
    res.plots["bode"] = cplt
    res.figures["bode"] = cplt.figure

    kdesign = links[nmax].rigid_inertia() * kd
    for out_name, scale in (("theta", 1.0), ("y_tip", 1.0 / L)):
        say(f"root locus of the PD loop on {out_name}")
        loop = ct.tf([1.0, kp / kd], [1.0]) * channel_tf(links[nmax], out_name, scale)
        gains = np.concatenate([[0.0], np.logspace(-3, 3, 600) * kdesign])
        cplt = plots.rlocus(loop, gains, design_gain=kdesign,
                            title=f"Root locus, PD on {'theta' if scale == 1 else 'y_tip/L'}: "
                                  f"k (s + {kp / kd:g}), n = {nmax}; squares: design k = {kdesign:.3g}")
        res.plots[f"rlocus_{out_name}"] = cplt
        res.figures[f"rlocus_{out_name}"] = cplt.figure

    if outdir is not None:
        for name, fig in res.figures.items():
            res.files += save_figure(fig, outdir, name, formats)
        res.files += write_table(table, outdir, "pole_zero_table", ("md", "csv"))
    return res
