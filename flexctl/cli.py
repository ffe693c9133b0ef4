"""Command line: ``flexctl model``, ``analyze``, ``compare``, ``sweep``, ``export``.

The CLI is a thin layer over the library: every number it prints comes from
the same functions users import. Bad input exits with status 2 and a
one-line message, never a traceback; a simulation that fails exits with 1;
Ctrl-C exits with 130 and one line saying what was kept (``flexctl sweep``
keeps every finished chunk: ``flexctl sweep --resume DIR`` finishes it).
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading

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

    from .analysis.zeros import is_minimum_phase, transmission_zeros
    from .plant.beam import exact_frequencies

    np.set_printoptions(linewidth=120)
    link, params = _link_from_args(args)
    if args.paper:
        title = "paper_link(): the paper's printed 1-mode matrices"
    else:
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
    from .readout import plural
    from .studies.analyze import analyze
    from .studies.reporting import table_text

    t0 = time.perf_counter()
    params = _params_from_args(args)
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
    from .readout import plural
    from .studies.comparison import compare, short_verdict
    from .studies.reporting import table_text

    t0 = time.perf_counter()
    formats = ("md", "csv") + (("json",) if args.format == "json" else ())
    params = _params_from_args(args)
    fig_formats = _fig_formats(args)
    res = compare(args.out, plant=args.plant, tf=args.tf, dt=args.dt, formats=formats,
                  fig_formats=fig_formats, progress=None if args.quiet else _progress,
                  engine=args.engine, params=params, n_modes=args.modes, keep_figures=False,
                  controllers=args.controllers)
    for line in short_verdict(res.claims, args.out, fig_formats, formats, args.verbose,
                              rows=res.rows, tf=args.tf, n_modes=args.modes, params=args.params):
        print(line)
    if not args.verbose:
        return 0
    src = f"{args.params} (missing fields: Table 1)" if args.params else (
        "Table 1 read with J_p = m_p L^2 (payload_inertia = 0)")
    print(f"\nThe paper's 1 rad step, t_f = {args.tf:g} s; consistent plant: {src}, "
          f"{plural(args.modes, 'mode')}. Detail by reading (a reading = how u_f is applied, "
          "hub motor or modal force, and the sliding-mode law; a plant = a model of the link; "
          "the hybrid's own claims = the four about it alone):")
    for line in res.verdict_by_reading:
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

    matplotlib.use("Agg")
    from .plant.model import FlexibleLink
    from .studies.sweeps import parse_range, sweep

    t0 = time.perf_counter()
    if args.resume is not None:
        given = [opt for opt, dest in _STUDY_OPTIONS if getattr(args, dest) != _SWEEP_DEFAULTS[dest]]
        if given:
            raise CLIError(f"--resume takes the study from {args.resume}/sweep_manifest.json; do not "
                           f"give {', '.join(given)}")
        from .studies.sweeps import resume_sweep
        res = resume_sweep(args.resume, workers=args.workers, progress=not args.quiet)
        args.out = args.resume
        return _sweep_summary(res, args, t0)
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
    params = _params_from_args(args)
    res = sweep(grid, args.controller, monte_carlo=args.monte_carlo, seed=args.seed,
                sampler=args.sampler, link=FlexibleLink(params, args.modes), tf=args.tf,
                dt=args.dt, out=args.out, chunk=args.chunk, workers=args.workers,
                save_series=args.save_series, progress=not args.quiet,
                fig_formats=_fig_formats(args), overwrite=args.overwrite)
    return _sweep_summary(res, args, t0)


#: Options that define a sweep's study (not allowed with --resume): (option, dest).
_STUDY_OPTIONS = (("--controller", "controller"), ("--payload", "payload"), ("--ei-scale", "ei_scale"),
                  ("--param", "param"), ("--monte-carlo", "monte_carlo"), ("--seed", "seed"),
                  ("--sampler", "sampler"), ("--modes", "modes"), ("--params", "params"),
                  ("--tf", "tf"), ("--dt", "dt"), ("--chunk", "chunk"), ("--save-series", "save_series"),
                  ("--overwrite", "overwrite"))
_SWEEP_DEFAULTS = {}


def _sweep_summary(res, args, t0):
    import time

    import numpy as np

    from .readout import plural

    workers = res.info["workers"]
    print(f"{plural(res.info['runs'], 'run')} ({plural(res.info['points'], 'point')} x "
          f"{plural(len(res.controllers), 'controller')}) in {plural(res.info['chunks'], 'chunk')} "
          f"on {res.info['executor']} ({'all' if not workers else workers} "
          f"{'worker' if workers == 1 else 'workers'})")
    print(f"  {'controller':>14} {'settled':>8} {'diverged':>8} {'failed':>8} {'t_s median (s)':>15} "
          f"{'resid. vib. median (mm)':>24}")
    def med(v):
        return f"{np.nanmedian(v):.4g}" if np.any(np.isfinite(v)) else "—"

    for c in res.controllers:
        ts = res.column(c, "settling_time").astype(float)
        rv = res.column(c, "residual_vibration").astype(float)
        dv = res.column(c, "diverged").astype(bool)
        fl = int(np.sum(res.column(c, "error") != ""))
        print(f"  {c:>14} {int(np.sum(np.isfinite(ts))):>8} {int(dv.sum()):>8} {fl:>8} {med(ts):>15} "
              f"{med(1e3 * rv):>24}")
    if res.info.get("failed"):
        print(f"  {plural(res.info['failed'], 'run')} failed: their error is in the 'error' column of "
              "the CSV")
    print(f"wrote {plural(len(res.files), 'file')} to {args.out} in {time.perf_counter() - t0:.1f} s")
    if res.figure is not None:
        import matplotlib.pyplot as plt

        plt.close(res.figure)
    return 0


def cmd_export(args) -> int:
    """Write the sampled controller as C99 (one header, one source) into a folder."""
    from .controllers import registry
    from .controllers.hybrid import augmented_pd, pi_smc
    from .loops import fuzzy_loop, sampled_hybrid_loop
    from .rig.codegen import export_c

    ctrl = registry.get(args.controller)       # choices: the registered controllers with c_export
    law = args.law or ctrl.law
    if args.law is not None and ctrl.family != "hybrid":
        raise CLIError(f"--law applies to the hybrid controllers, not {args.controller!r}")
    if args.law is not None and args.controller != "hybrid" and args.law != ctrl.law:
        raise CLIError(f"{args.controller!r} is the {ctrl.law} law; --law {args.law} goes with "
                       "--controller hybrid")
    link, _ = _link_from_args(args)
    if ctrl.family == "fuzzy":
        given = [o for o in ("kp", "kd", "lam", "phi", "ki", "ks", "washout") if getattr(args, o) is not None]
        if given:
            raise CLIError(f"--{given[0]} applies to the hybrid and pd controllers; the fuzzy "
                           "controller uses flexctl.PAPER_FUZZY")
        loop = fuzzy_loop(link, dt=args.dt)
    else:
        pd_kw = {k: getattr(args, k) for k in ("kp", "kd") if getattr(args, k) is not None}
        pd = augmented_pd(link, **pd_kw)
        smc = None
        if ctrl.family == "hybrid":
            smc_kw = {k: getattr(args, k) for k in ("lam", "phi", "ki", "ks", "washout")
                      if getattr(args, k) is not None}
            smc = pi_smc(link, law=law, **smc_kw)
        loop = sampled_hybrid_loop(link, pd=pd, smc=smc, dt=args.dt)
    code = export_c(loop, prefix=args.prefix, out_dir=args.out,
                    precision="float" if args.float else "double")
    sizes = code.sizes
    print(f"{code.prefix}: {code.spec.design}")
    print(f"sample period {code.spec.dt:g} s, {code.precision} arithmetic by default "
          f"(-D{code.prefix.upper()}_USE_FLOAT=0/1 selects at compile time)")
    print("measurements: " + ", ".join(f"{k}[{m}]" if m else k for k, m in code.measurements))
    for path in code.paths:
        print(f"  wrote {path} ({sizes[path.name]} bytes)")
    print(f"build: cc -std=c99 -Wall -Wextra -Werror -pedantic -c {code.source_name}")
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
  flexctl compare --controllers LQG pd hybrid-no-integral --plant consistent --verbose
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


#: What --params says of its file (every command that takes it: one loader, flexctl.load_params).
_PARAMS_NOTE = (": a TOML file of LinkParams fields (SI units) at top level or under [link]; a "
                "field the file does not give takes its Table 1 value (default: Table 1)")


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit status 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def _add_link_options(p, params_help, paper_help):
    """--modes, --shapes, --payload, --params, --paper: the link of ``model`` and ``export``."""
    p.add_argument("--modes", type=_positive_int, default=1, help="number of assumed modes")
    p.add_argument("--shapes", choices=SHAPES, default="clamped-mass",
                   help="shape-function family (default clamped-mass)")
    p.add_argument("--payload", choices=PAYLOADS, default="consistent",
                   help="payload model (default consistent)")
    p.add_argument("--params", metavar="FILE.toml", help=params_help)
    p.add_argument("--paper", action="store_true", help=paper_help)


def _link_from_args(args):
    """The link the --paper / --params / --modes / --shapes / --payload options name, and its params."""
    from .plant.model import FlexibleLink, paper_link
    from .plant.params import TABLE1

    if args.paper:
        if args.params:
            raise CLIError("--paper uses the paper's printed matrices; do not give --params with it")
        return paper_link(), TABLE1
    params = _params_from_args(args)
    return FlexibleLink(params, args.modes, args.shapes, args.payload), params


def _params_from_args(args):
    """The LinkParams of --params (missing fields: Table 1's), Table 1 without it.

    One loader for every command (:func:`flexctl.load_params`). A file that leaves fields out
    gets a one-line note on stderr naming the Table 1 values used (not with --quiet).
    """
    from .plant.params import TABLE1, _read_params
    from .readout import num

    if not args.params:
        return TABLE1
    params, given = _read_params(args.params)
    rest = [k for k in params.as_dict() if k not in given]
    if rest and not getattr(args, "quiet", False):
        print(f"flexctl {args.command}: {args.params} gives {', '.join(given)}; Table 1 gives "
              + ", ".join(f"{k} = {num(getattr(params, k), 'g')}" for k in rest), file=sys.stderr)
    return params


def build_parser() -> argparse.ArgumentParser:
    """The ``flexctl`` argument parser (subcommands)."""
    from . import __version__

    parser = _Parser(prog="flexctl", description="Flexible-link manipulator toolbox "
                     "(model, control, analysis) on python-control.")
    parser.add_argument("--version", action="version", version=f"flexctl {__version__}")
    parser.add_argument("--debug", action="store_true",
                        help="on an internal error, print its traceback (for a bug report)")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    raw = argparse.RawDescriptionHelpFormatter
    from .controllers import registry  # its names only: no numpy, no python-control

    registered = (*registry.names(), *registry.aliases())
    p = sub.add_parser("model", help="print M, D, K, frequencies (model vs exact) and zeros",
                       epilog=_EPILOG_MODEL, formatter_class=raw)
    _add_link_options(p, "link parameters" + _PARAMS_NOTE,
                      "use the paper's printed 1-mode matrices (paper_link())")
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
    p.add_argument("--params", metavar="FILE.toml", help="link parameters" + _PARAMS_NOTE)
    _figure_options(p)
    p.add_argument("--quiet", action="store_true", help="no progress messages")
    p.set_defaults(func=cmd_analyze)

    p = sub.add_parser("compare", help="reproduce the paper: hybrid vs fuzzy (PI+D)^2 on a 1 rad step",
                       description="Reproduce the paper's comparison. Prints a verdict in plain words "
                                   "(what was compared; what held with the link's one hub motor; "
                                   "then, marked, the paper's own figures, which need an actuator "
                                   "the link does not have) and where the files are; the tables "
                                   "are always written to the files, and printed with --verbose.",
                       epilog=_EPILOG_COMPARE, formatter_class=raw)
    p.add_argument("--out", default="flexctl_out/compare", metavar="DIR",
                   help="output folder (default flexctl_out/compare)")
    p.add_argument("--plant", choices=PLANT_CHOICES, default="both",
                   help="consistent model of --params, the paper's printed matrices, or both (default)")
    p.add_argument("--params", metavar="FILE.toml",
                   help="link parameters of the consistent plant" + _PARAMS_NOTE)
    p.add_argument("--modes", type=_positive_int, default=1,
                   help="assumed modes of the consistent plant (default 1; the printed model has 1)")
    p.add_argument("--tf", type=_positive_float, default=10.0, help="final time, s (default 10)")
    p.add_argument("--dt", type=_positive_float, default=1e-3,
                   help="sample period of the fuzzy loop, s (default 0.001)")
    p.add_argument("--format", choices=FORMATS, default="md",
                   help="table format printed (md and csv files are always written; json on request)")
    _figure_options(p)
    p.add_argument("--engine", choices=ENGINES, default="batch",
                   help="simulation path: flexctl.simulate_batch (default) or python-control, one by one "
                        "(controllers without a batch run, LQR and LQG, always run on python-control)")
    p.add_argument("--controllers", nargs="+", choices=registered, default=None, metavar="NAME",
                   help="the controllers compared, registered names (quote those with spaces) or "
                        "aliases: " + ", ".join(repr(n) for n in registered)
                        + " (default: the paper's set, every registered name but LQR and LQG)")
    p.add_argument("--verbose", action="store_true",
                   help="also print the verdict by reading, the metrics table and every claim")
    p.add_argument("--quiet", action="store_true", help="no progress messages or bar")
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("sweep", help="parameter/gain grid or Monte Carlo study: metrics CSV and figure",
                       epilog=_epilog_sweep(), formatter_class=raw)
    p.add_argument("--controller", choices=(*registered, "all"), default="all", metavar="NAME",
                   help="a registered controller or alias (hybrid = zero-offset law, hybrid-<law>, pd, "
                        "fuzzy, lqr, lqg, or compare's names) or all (default: hybrid, fuzzy, pd)")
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
    p.add_argument("--params", metavar="FILE.toml", help="nominal link parameters" + _PARAMS_NOTE)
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
    p.add_argument("--resume", metavar="DIR", default=None,
                   help="finish the interrupted sweep in DIR (its study is read from "
                        "DIR/sweep_manifest.json)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace an unfinished sweep in --out instead of refusing")
    p.set_defaults(func=cmd_sweep)
    _SWEEP_DEFAULTS.update({dest: p.get_default(dest) for _, dest in _STUDY_OPTIONS})

    from .vocabulary import SMC_LAWS

    p = sub.add_parser(
        "export", help="write the sampled controller as portable C99 (a .h and a .c)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Write the digital controller that flexctl simulates (the sampled hybrid "
                    "controller with any sliding-mode law, PD only, or the fuzzy (PI+D)^2) as one "
                    "C99 header and one source: a measurement struct, a state struct, init and "
                    "step(state, measurements) -> torque; no dynamic memory, libm fabs only, "
                    "gains baked in.",
        epilog="""examples:
  flexctl export                                   # hybrid, zero-offset law, Table 1, 1 ms
  flexctl export --law paper --out board/          # the paper's literal PI sliding mode
  flexctl export --controller fuzzy --dt 0.002     # fuzzy (PI+D)^2 at 500 Hz
  flexctl export --params rig.toml --kp 4 --kd 4 --prefix arm --float
                                                   # gains for an identified link, float build
  cc -std=c99 -Wall -Wextra -Werror -pedantic -c flexctl_out/export/flexctl_hybrid.c""")
    exportable = tuple(n for c in registry.controllers() if c.c_export
                       for n in (c.name, *c.aliases))
    p.add_argument("--controller", choices=exportable, default="hybrid", metavar="NAME",
                   help="hybrid (augmented PD + sliding mode, default), pd (PD only), fuzzy, or any "
                        "registered controller with a C transcription: "
                        + ", ".join(repr(n) for n in exportable))
    p.add_argument("--law", choices=SMC_LAWS, default=None,
                   help=f"sliding-mode law of --controller hybrid (default {SMC_LAWS[0]})")
    p.add_argument("--dt", type=_positive_float, default=1e-3,
                   help="sample period of the board, s (default 0.001)")
    p.add_argument("--prefix", default=None,
                   help="C name prefix and file stem (default flexctl_hybrid / flexctl_pd / flexctl_fuzzy)")
    p.add_argument("--out", default="flexctl_out/export", metavar="DIR",
                   help="output folder (default flexctl_out/export)")
    p.add_argument("--float", action="store_true",
                   help="float arithmetic by default (small boards); double otherwise")
    _add_link_options(p, "link parameters the controller is designed on, e.g. those identified "
                      "by flexctl.fit_link (fit.to_toml(path))" + _PARAMS_NOTE,
                      "design on the paper's printed matrices")
    for name, unit in (("kp", "1/s^2"), ("kd", "1/s"), ("lam", "1/s"), ("phi", "-"), ("ki", "1/s"),
                       ("ks", "N m"), ("washout", "s")):
        p.add_argument(f"--{name}", type=_positive_float, default=None,
                       help=f"{name} ({unit}); default that of augmented_pd / pi_smc")
    p.set_defaults(func=cmd_export)
    return parser


def _one_line(exc) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def _is_simulation_error(exc) -> bool:
    """Whether ``exc`` is a :class:`flexctl.sim.simulation.SimulationError`.

    Looked up in ``sys.modules`` rather than imported: importing the module loads python-control
    (~1.5 s), which ``flexctl --help`` must not pay, and a SimulationError can only have been
    raised once the module was imported.
    """
    mod = sys.modules.get("flexctl.sim.simulation")
    return mod is not None and isinstance(exc, mod.SimulationError)


def main(argv=None) -> int:
    """Entry point of the ``flexctl`` console script.

    Exit status: 0 success; 2 bad input — an argument, a value or a file (one line on stderr:
    ``flexctl <cmd>: error: ...``); 1 a simulation that failed (one line); 70 an internal error,
    an exception that is not flexctl's verdict on the input (one line asking for a report; the
    global ``--debug`` prints the traceback); 130 Ctrl-C (one line saying what was kept). With
    ``argv`` None (the command line's arguments: the console script, ``python -m flexctl.cli``)
    the process ends next: the garbage collector is frozen first (``gc.freeze``), so that the
    interpreter's shutdown does not walk every object numpy and scipy created (measured: 70 →
    16 ms after importing scipy; every file is closed by then).
    """
    code = _main(sys.argv[1:] if argv is None else list(argv))
    if argv is None:
        import gc

        gc.freeze()
    return code


#: Exit status of an internal error (EX_SOFTWARE of sysexits.h).
EXIT_INTERNAL = 70


def _is_user_error(exc) -> bool:
    """Whether ``exc`` is flexctl's verdict on the user's input rather than a fault of its own.

    User errors: a :class:`CLIError`; a file the system refused (``OSError``); a
    ``flexctl._validate.UserError`` (what the input checks raise; looked up in ``sys.modules``
    like :func:`_is_simulation_error`); and a ``ValueError`` / ``TypeError`` raised by flexctl's
    own code (every one is a sentence naming the argument and what it accepts). Anything else
    is internal: a ``ValueError`` raised inside numpy, scipy, python-control or the standard
    library (bad input never reaches them: flexctl checks it first), or any other exception.
    """
    if isinstance(exc, (CLIError, OSError)):
        return True
    mod = sys.modules.get("flexctl._validate")
    if mod is not None and isinstance(exc, mod.UserError):
        return True
    if isinstance(exc, (ValueError, TypeError)):
        tb = exc.__traceback__
        while tb is not None and tb.tb_next is not None:
            tb = tb.tb_next
        where = tb.tb_frame.f_globals.get("__name__", "") if tb is not None else ""
        return where == "flexctl" or where.startswith("flexctl.")
    return False


def _main(argv: list) -> int:
    """:func:`main`'s work: parse ``argv``, run the command, map errors to exit statuses."""
    debug = "--debug" in argv[:argv.index("--")] if "--" in argv else "--debug" in argv
    argv = [a for a in argv if a != "--debug"]
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
    except KeyboardInterrupt:
        print("flexctl: interrupted; nothing was done.", file=sys.stderr)
        return 130
    cmd = f"flexctl {args.command}"
    main_pid = os.getpid()

    def on_sigint(signum, frame):
        # Forked worker processes (e.g. flexctl compare's pool) inherit this handler: only this
        # process turns Ctrl-C into KeyboardInterrupt, so no worker prints a traceback.
        if os.getpid() == main_pid:
            raise KeyboardInterrupt

    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGINT, on_sigint)
    try:
        return args.func(args)
    except KeyboardInterrupt as exc:
        kept = str(exc) if str(exc) else "interrupted; files written so far may be incomplete"
        print(f"{cmd}: {kept}", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - never a traceback unless --debug: one line
        if _is_user_error(exc):
            print(f"{cmd}: error: {_one_line(exc)}", file=sys.stderr)
            return 2
        if _is_simulation_error(exc):
            print(f"{cmd}: error: the simulation failed: {_one_line(exc)}", file=sys.stderr)
            return 1
        if debug:
            import traceback

            traceback.print_exc(file=sys.stderr)
        print(f"{cmd}: internal error: {type(exc).__name__}: {_one_line(exc)} — please report it "
              f"(rerun with --debug for the traceback)", file=sys.stderr)
        return EXIT_INTERNAL
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
