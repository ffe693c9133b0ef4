"""Command line: ``flexctl model``, ``analyze``, ``compare``, ``sweep``.

The CLI is a thin layer over the library: every number it prints comes from
the same functions users import. Bad input exits with status 2 and a
one-line message, never a traceback.
"""

from __future__ import annotations

import argparse
import sys

# Only the vocabulary at import time: `flexctl --help` must not load numpy or python-control;
# each command imports what it uses.
from .vocabulary import (
    ENGINES,
    FIG_FORMATS,
    FORMATS,
    MAX_MODES,
    PARAMETER_LABELS,
    PAYLOADS,
    PLANT_CHOICES,
    SAMPLERS,
    SHAPES,
    SWEEP_CONTROLLERS,
)

__all__ = ["main", "build_parser"]


class CLIError(Exception):
    """A user error: printed as one line, exit status 2."""


def _matrix(name, A):
    from .readout import num

    rows = ["  [" + "  ".join(f"{num(v, '.6g'):>12}" for v in row) + "]" for row in A]
    return f"{name} =\n" + "\n".join(rows)


def _fmt_zeros(z):
    from .readout import num

    if z.size == 0:
        return "none"
    return ", ".join(f"{num(c.real, '.4g')}{num(c.imag, '+.4g')}j" if abs(c.imag) > 1e-9
                     else num(c.real, ".4g") for c in z)


def cmd_model(args) -> int:
    """Print M, D, K, model vs exact frequencies and output zeros."""
    import numpy as np

    from .beam import exact_frequencies
    from .model import FlexibleLink, paper_link
    from .params import TABLE1, load_params
    from .zeros import is_minimum_phase, transmission_zeros

    np.set_printoptions(linewidth=120)
    if args.paper:
        link = paper_link()
        params = TABLE1
        title = "paper_link(): the paper's printed 1-mode matrices"
    else:
        params = load_params(args.params) if args.params else TABLE1
        link = FlexibleLink(params, args.modes, args.shapes, args.payload)
        src = args.params or "TABLE1"
        title = (f"FlexibleLink({src}, n_modes={args.modes}, shapes={args.shapes!r}, "
                 f"payload={args.payload!r})")
    print(title)
    print(_matrix("M (delta = 0)", link.mass_matrix()))
    print(_matrix("D", link.damping_matrix()))
    print(_matrix("K", link.stiffness_matrix()))
    w = link.frequencies()
    we = exact_frequencies(params, len(w))
    print("\nFlexible natural frequencies (rad/s): model vs exact continuum "
          "(hub + beam + payload)")
    print(f"  {'mode':>4} {'model':>14} {'exact':>14} {'rel. error':>12}")
    for i, (a, b) in enumerate(zip(w, we, strict=True), 1):
        print(f"  {i:>4} {a:14.6f} {b:14.6f} {(a - b) / b:12.3e}")
    if args.paper or args.payload == "paper":
        print("  (the exact frequencies use the full payload physics; the model does not)")
    print("\nTransmission zeros (rad/s) of tau -> output")
    for out in ("theta", "y_tip"):
        z = transmission_zeros(link, out)
        mp = is_minimum_phase(link, out)
        print(f"  {out:>6}: {'minimum phase' if mp else 'NON-MINIMUM PHASE'}: {_fmt_zeros(z)}")
    return 0


def _progress(msg):
    print(f"  ... {msg}", file=sys.stderr, flush=True)


def cmd_analyze(args) -> int:
    """Pole-zero maps, Bode, root locus and the pole/zero table."""
    import time

    import matplotlib

    matplotlib.use("Agg")
    from .analysis import analyze
    from .params import TABLE1, load_params
    from .readout import plural
    from .reporting import table_text

    t0 = time.perf_counter()
    params = load_params(args.params) if args.params else TABLE1
    res = analyze(args.out, modes=args.modes, payload=args.payload, params=params,
                  shapes=args.shapes, formats=_fig_formats(args),
                  progress=None if args.quiet else _progress)
    cols = ["n_modes", "output", "minimum_phase", "rhp_zeros", "max_rhp_zero", "zeros"]
    print(table_text(res.table, "md", cols))
    print(f"wrote {plural(len(res.files), 'file')} to {args.out} in {time.perf_counter() - t0:.1f} s:")
    for f in res.files:
        print(f"  {f}")
    _close(res.figures)
    return 0


def cmd_compare(args) -> int:
    """Reproduce the paper's comparison: figures, metrics table, claims."""
    import time

    import matplotlib

    matplotlib.use("Agg")
    from .comparison import compare, short_verdict
    from .params import load_params
    from .readout import plural
    from .reporting import table_text

    t0 = time.perf_counter()
    formats = ("md", "csv") + (("json",) if args.format == "json" else ())
    params = load_params(args.params) if args.params else None
    fig_formats = _fig_formats(args)
    res = compare(args.out, plant=args.plant, tf=args.tf, dt=args.dt, formats=formats,
                  fig_formats=fig_formats, progress=None if args.quiet else _progress,
                  engine=args.engine, params=params, n_modes=args.modes)
    _close(res.figures)
    for line in short_verdict(res.claims, args.out, fig_formats):
        print(line)
    if not args.verbose:
        return 0
    src = f"{args.params}" if args.params else ("Table 1 read with J_p = m_p L^2 "
                                                "(payload_inertia = 0)")
    print(f"\nThe paper's 1 rad step, t_f = {args.tf:g} s; consistent plant: {src}, "
          f"{plural(args.modes, 'mode')}. Verdict by reading:")
    for line in res.verdict:
        print(f"  - {line}")
    print()
    cols = ["plant", "controller", "settling_2pct_s", "settling_5pct_s", "paper_settling_time_s",
            "overshoot_pct", "steady_state_error_rad", "paper_steady_state_error_rad", "iae",
            "peak_torque_Nm", "mean_torque_Nm", "residual_vibration_mm"]
    print(f"Settling bands 2 % and 5 % of the reference; residual vibration = RMS of w_tip after "
          f"{res.rows[0]['residual_after_s']:g} s\n")
    print(table_text(res.rows, args.format, cols if args.format == "md" else None))
    if args.format == "md":
        print("Claims of the paper, checked (reading: actuation, law; band: settling band judged):")
        for c in res.claims:
            mark = "held    " if c["held"] else "NOT held"
            print(f"  [{mark}] {c['plant']:>10}, {c['reading']}: {c['claim']} — {c['measured']} "
                  f"({c['rule']})")
    else:
        print(table_text(res.claims, args.format))
    print(f"\nwrote {plural(len(res.files), 'file')} to {args.out} in {time.perf_counter() - t0:.1f} s")
    return 0


def cmd_sweep(args) -> int:
    """Grid or Monte Carlo study of each controller: metrics CSV, figure (and NPZ series)."""
    import time

    import matplotlib
    import numpy as np

    matplotlib.use("Agg")
    from .model import FlexibleLink
    from .params import TABLE1, load_params
    from .readout import plural
    from .sweeps import parse_range, sweep

    t0 = time.perf_counter()
    grid = {}
    if args.payload is not None:
        grid["link_payload_mass"] = parse_range(args.payload, "--payload")
    if args.ei_scale is not None:
        grid["link_EI_scale"] = parse_range(args.ei_scale, "--ei-scale")
    for item in args.param or []:
        name, sep, rng = item.partition("=")
        if not sep or not name:
            raise CLIError(f"--param must be NAME=start:stop:count, got {item!r}")
        grid[name] = parse_range(rng, f"--param {name}")
    if not grid:
        raise CLIError("give at least one swept parameter (--payload, --ei-scale or --param)")
    params = load_params(args.params) if args.params else TABLE1
    res = sweep(grid, args.controller, monte_carlo=args.monte_carlo, seed=args.seed,
                sampler=args.sampler, link=FlexibleLink(params, args.modes), tf=args.tf,
                dt=args.dt, out=args.out, chunk=args.chunk, workers=args.workers,
                save_series=args.save_series, progress=not args.quiet,
                fig_formats=_fig_formats(args))
    workers = res.info["workers"]
    print(f"{plural(res.info['runs'], 'run')} ({plural(res.info['points'], 'point')} x "
          f"{plural(len(res.controllers), 'controller')}) in {plural(res.info['chunks'], 'chunk')} "
          f"on {res.info['executor']} ({'all' if not workers else workers} "
          f"{'worker' if workers == 1 else 'workers'})")
    print(f"  {'controller':>14} {'settled':>8} {'diverged':>8} {'t_s median (s)':>15} "
          f"{'resid. vib. median (mm)':>24}")
    def med(v):
        return f"{np.nanmedian(v):.4g}" if np.any(np.isfinite(v)) else "—"

    for c in res.controllers:
        ts = res.column(c, "settling_time").astype(float)
        rv = res.column(c, "residual_vibration").astype(float)
        dv = res.column(c, "diverged").astype(bool)
        print(f"  {c:>14} {int(np.sum(np.isfinite(ts))):>8} {int(dv.sum()):>8} {med(ts):>15} "
              f"{med(1e3 * rv):>24}")
    print(f"wrote {plural(len(res.files), 'file')} to {args.out} in {time.perf_counter() - t0:.1f} s")
    if res.figure is not None:
        import matplotlib.pyplot as plt

        plt.close(res.figure)
    return 0


def _positive_float(text):
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (v > 0 and v < float("inf")):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return v


def _positive_int(text):
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if not 1 <= v <= MAX_MODES:
        raise argparse.ArgumentTypeError(f"must be in 1..{MAX_MODES}, got {v}")
    return v


def _count(text):
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {v}")
    return v


def _count0(text):
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {v}")
    return v


def _close(figures):
    """Close the figures a command wrote (the CLI may run in-process, e.g. from the tests)."""
    import matplotlib.pyplot as plt

    for fig in figures.values():
        plt.close(fig)


def _fig_formats(args) -> tuple:
    """Figure formats from --svg, --pdf and --fig-format (PNG always)."""
    fmts = ["png"] + (["svg"] if getattr(args, "svg", False) else []) \
        + (["pdf"] if getattr(args, "pdf", False) else []) + list(getattr(args, "fig_format", None) or [])
    return tuple(dict.fromkeys(fmts))


def _figure_options(p):
    p.add_argument("--svg", action="store_true", help="also write SVG figures")
    p.add_argument("--pdf", action="store_true", help="also write PDF figures")
    p.add_argument("--fig-format", action="append", choices=FIG_FORMATS, metavar="FMT",
                   help=f"also write figures as FMT ({', '.join(FIG_FORMATS)}); repeatable. PNG "
                        "is always written (150 dpi)")


_EPILOG_MODEL = """examples:
  flexctl model --modes 3
  flexctl model --paper
  flexctl model --modes 2 --payload paper --params my_link.toml"""
_EPILOG_ANALYZE = """examples:
  flexctl analyze --modes 5
  flexctl analyze --modes 1..3 --payload paper --out out/analyze_paper
  flexctl analyze --modes 3 --pdf --quiet"""
_EPILOG_COMPARE = """examples:
  flexctl compare
  flexctl compare --plant consistent --tf 15 --verbose
  flexctl compare --params my_link.toml --modes 2 --svg --format json"""


def _epilog_sweep() -> str:
    names = [k for k in PARAMETER_LABELS if not k.startswith(("hub_", "vib_"))]
    fuzzy = [k for k in PARAMETER_LABELS if k.startswith(("hub_", "vib_"))]
    width = max(len(k) for k in names)
    lines = [f"  {k:<{width}}  {PARAMETER_LABELS[k]}" for k in names]
    lines += ["  fuzzy blocks (FuzzyBlockGains fields of the hub and vib blocks):",
              "    " + ", ".join(k for k in fuzzy if k.startswith("hub_")),
              "    " + ", ".join(k for k in fuzzy if k.startswith("vib_"))]
    return ("examples:\n"
            "  flexctl sweep --payload 0:0.5:6 --ei-scale 0.8:1.2:5\n"
            "  flexctl sweep --controller hybrid --param kp=3:7:5 --param link_damping=0:0.2:3\n"
            "  flexctl sweep --payload 0:0.5:2 --ei-scale 0.8:1.2:2 --monte-carlo 64 --sampler sobol\n"
            "\nparameters (NAME of --param; hub_*/vib_* for the fuzzy controller, kp ... for the "
            "hybrid and PD;\nlink_<field>_scale multiplies the nominal link's field, e.g. "
            "link_EI_scale):\n" + "\n".join(lines))


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit status 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """The ``flexctl`` argument parser (subcommands)."""
    from . import __version__

    parser = _Parser(prog="flexctl", description="Flexible-link manipulator toolbox "
                     "(model, control, analysis) on python-control.")
    parser.add_argument("--version", action="version", version=f"flexctl {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    raw = argparse.RawDescriptionHelpFormatter
    p = sub.add_parser("model", help="print M, D, K, frequencies (model vs exact) and zeros",
                       epilog=_EPILOG_MODEL, formatter_class=raw)
    p.add_argument("--modes", type=_positive_int, default=1, help="number of assumed modes")
    p.add_argument("--shapes", choices=SHAPES, default="clamped-mass",
                   help="shape-function family (default clamped-mass)")
    p.add_argument("--payload", choices=PAYLOADS, default="consistent",
                   help="payload model (default consistent)")
    p.add_argument("--params", metavar="FILE.toml", help="link parameters (default Table 1)")
    p.add_argument("--paper", action="store_true",
                   help="use the paper's printed 1-mode matrices (paper_link())")
    p.set_defaults(func=cmd_model)

    p = sub.add_parser("analyze", help="pole-zero maps, Bode, root locus and a pole/zero table",
                       epilog=_EPILOG_ANALYZE, formatter_class=raw)
    p.add_argument("--out", default="flexctl_out/analyze", metavar="DIR",
                   help="output folder (default flexctl_out/analyze)")
    p.add_argument("--modes", default="3", metavar="N|a..b",
                   help="mode counts: N means 1..N (default 3)")
    p.add_argument("--payload", choices=PAYLOADS, default="consistent",
                   help="payload model (default consistent)")
    p.add_argument("--shapes", choices=SHAPES, default="clamped-mass",
                   help="shape-function family (default clamped-mass)")
    p.add_argument("--params", metavar="FILE.toml", help="link parameters (default Table 1)")
    _figure_options(p)
    p.add_argument("--quiet", action="store_true", help="no progress messages")
    p.set_defaults(func=cmd_analyze)

    p = sub.add_parser("compare", help="reproduce the paper: hybrid vs fuzzy (PI+D)^2 on a 1 rad step",
                       description="Reproduce the paper's comparison. Prints a three-line verdict "
                                   "(claims held, under which reading, where the files are); the "
                                   "tables are always written to the files, and printed with "
                                   "--verbose.", epilog=_EPILOG_COMPARE, formatter_class=raw)
    p.add_argument("--out", default="flexctl_out/compare", metavar="DIR",
                   help="output folder (default flexctl_out/compare)")
    p.add_argument("--plant", choices=PLANT_CHOICES, default="both",
                   help="consistent model of --params, the paper's printed matrices, or both (default)")
    p.add_argument("--params", metavar="FILE.toml",
                   help="link parameters of the consistent plant (default Table 1)")
    p.add_argument("--modes", type=_positive_int, default=1,
                   help="assumed modes of the consistent plant (default 1; the printed model has 1)")
    p.add_argument("--tf", type=_positive_float, default=10.0, help="final time, s (default 10)")
    p.add_argument("--dt", type=_positive_float, default=1e-3,
                   help="sample period of the fuzzy loop, s (default 0.001)")
    p.add_argument("--format", choices=FORMATS, default="md",
                   help="table format printed (md and csv files are always written; json on request)")
    _figure_options(p)
    p.add_argument("--engine", choices=ENGINES, default="batch",
                   help="simulation path: flexctl.simulate_batch (default) or python-control, one by one")
    p.add_argument("--verbose", action="store_true",
                   help="also print the verdict by reading, the metrics table and every claim")
    p.add_argument("--quiet", action="store_true", help="no progress messages or bar")
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("sweep", help="parameter/gain grid or Monte Carlo study: metrics CSV and figure",
                       epilog=_epilog_sweep(), formatter_class=raw)
    p.add_argument("--controller", choices=(*SWEEP_CONTROLLERS, "all"), default="all",
                   help="controller(s) (hybrid = zero-offset law; all = hybrid, fuzzy, pd)")
    p.add_argument("--payload", metavar="A:B:N", help="payload mass grid, kg (e.g. 0:0.5:6)")
    p.add_argument("--ei-scale", metavar="A:B:N", help="EI scale grid (e.g. 0.8:1.2:5)")
    p.add_argument("--param", action="append", metavar="NAME=A:B:N",
                   help="any batch parameter (e.g. kp=3:7:5, link_damping=0:0.2:3); repeatable")
    p.add_argument("--monte-carlo", type=_count, metavar="N",
                   help="N random points over the ranges instead of the grid")
    p.add_argument("--sampler", choices=SAMPLERS, default="random",
                   help="Monte Carlo design: independent uniform draws (random, default), a Latin "
                        "hypercube (lhs) or a scrambled Sobol' sequence (sobol; scipy.stats.qmc)")
    p.add_argument("--seed", type=int, default=0, help="Monte Carlo seed (default 0)")
    p.add_argument("--modes", type=_positive_int, default=1, help="number of assumed modes")
    p.add_argument("--params", metavar="FILE.toml", help="nominal link parameters (default Table 1)")
    p.add_argument("--tf", type=_positive_float, default=10.0, help="final time, s (default 10)")
    p.add_argument("--dt", type=_positive_float, default=1e-3,
                   help="sample period of the fuzzy loop, s (default 0.001)")
    p.add_argument("--out", default="flexctl_out/sweep", metavar="DIR",
                   help="output folder (default flexctl_out/sweep)")
    p.add_argument("--chunk", type=_count, default=1000, help="runs per task (default 1000)")
    p.add_argument("--workers", type=_count0, default=None,
                   help="local worker processes (default: all cores; 0: no pool)")
    p.add_argument("--save-series", action="store_true",
                   help="also write theta, tau, w_tip of every run to NPZ files")
    _figure_options(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_sweep)
    return parser


def main(argv=None) -> int:
    """Entry point of the ``flexctl`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (CLIError, ValueError, TypeError, OSError) as exc:
        print(f"flexctl {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
