"""Random-input campaign over every public entry point of flexctl (issue 14).

``python benchmarks/campaign.py [--cases 10000] [--sim-cases 500] [--cli] [--seed 0]``

Each case calls one entry point of ``tests/_entry_points.py`` with its valid
arguments, one or two of them replaced by a bad or extreme value (or, for a
fifth of the cases, a plausible valid value), under an alarm of ``--timeout``
seconds, and sorts the outcome:

* clean — ``ValueError``/``TypeError`` raised by flexctl naming a changed
  argument, or ``SimulationError``;
* accepted — a result that passes the entry's sanity check;
* vague — an error raised inside numpy/scipy/python-control, or one that names
  none of the changed arguments;
* crash — any other exception;
* insane — a NaN or otherwise insane result (silent NaN);
* hang — the case ran longer than the timeout.

``--cli`` adds the command-line cases: ``flexctl model|analyze|compare|sweep``
with bad options, parameter files (junk bytes, extremes) and sweep grids, run
in-process; a case fails when an exception escapes ``main`` (a traceback) or
the exit status is not 0/1/2, or an error is not one line.

Prints the counts per entry point and in total, and the first failures.
Single-threaded BLAS (tiny matrices): set before numpy is imported.
"""

from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")
os.environ.setdefault("MPLBACKEND", "Agg")

import argparse  # noqa: E402
import contextlib  # noqa: E402
import io  # noqa: E402
import signal  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from collections import Counter, defaultdict  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

import _entry_points as ep  # noqa: E402
import numpy as np  # noqa: E402


def _alarm(signum, frame):
    raise ep.TimeoutError_("case timed out")


def plausible(arg, rng):
    """A valid-looking value near the arg's valid one (None when it has no numeric valid value)."""
    v = arg.valid
    if callable(v) and not isinstance(v, type):
        return None
    if arg.kind in ("pos", "nonneg", "real", "time") and isinstance(v, float) and v != 0.0:
        return v * float(10.0 ** rng.uniform(-1, 1))
    if arg.kind == "int" and isinstance(v, int) and not isinstance(v, bool):
        return int(max(1, v + rng.integers(-1, 3)))
    return None


def run_case(entry, rng, timeout):
    kwargs = entry.valid_kwargs()
    names = ()
    cands = [a for a in entry.args if plausible(a, rng) is not None]
    if cands and rng.random() < 0.2:
        for a in cands[: 1 + int(rng.random() < 0.5)]:
            kwargs[a.name] = plausible(a, rng)
            names += (a.name,) + tuple(a.aliases)
    else:
        k = 1 if rng.random() < 0.8 or len(entry.args) < 2 else 2
        for i in rng.choice(len(entry.args), size=k, replace=False):
            a = entry.args[int(i)]
            v, nm = ep.draw(a, rng)
            kwargs[a.name] = v
            names += tuple(nm)
    t0 = time.perf_counter()
    signal.setitimer(signal.ITIMER_REAL, timeout)
    try:
        outcome, detail = ep.classify(entry, kwargs, names)
    except ep.TimeoutError_:
        outcome, detail = "hang", f"> {timeout} s"
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
    dt = time.perf_counter() - t0
    return outcome, detail, {k: ep._short(v) for k, v in kwargs.items() if k in names}, dt


# ------------------------------------------------------------------ CLI
def cli_cases(rng, n_random):
    files = {name: ep._toml_file(content) for name, content in
             zip([f"case{i}" for i in range(len(ep.TOML_CASES))], ep.TOML_CASES, strict=True)}
    out = tempfile.mkdtemp(prefix="flexctl_campaign_out_")
    cases = [
        ["model", "--modes", "0"], ["model", "--modes", "x"], ["model", "--modes", "31"],
        ["model", "--shapes", "pinned"], ["model", "--payload", "nope"], ["model", "--params", ""],
        ["model", "--params", "/nonexistent.toml"], ["model", "--params", tempfile.gettempdir()],
        ["model", "--paper", "--modes", "3"], ["analyze", "--modes", "0..1", "--out", out],
        ["analyze", "--modes", "abc", "--out", out], ["analyze", "--out", "/proc/forbidden"],
        ["compare", "--tf", "0", "--out", out], ["compare", "--tf", "1e300", "--out", out],
        ["compare", "--dt", "1e-300", "--tf", "0.1", "--out", out],
        ["compare", "--dt", "1", "--tf", "0.5", "--out", out],
        ["sweep", "--payload", "0:1e300:2", "--controller", "pd", "--tf", "0.05", "--workers", "0",
         "--out", out, "--quiet"],
        ["sweep", "--param", "kp=1e300:1e300:1", "--controller", "pd", "--tf", "0.05", "--workers",
         "0", "--out", out, "--quiet"],
        ["sweep", "--param", "link_rho=1e-300:1e-300:1", "--controller", "hybrid", "--tf", "0.05",
         "--workers", "0", "--out", out, "--quiet"],
        ["sweep", "--param", "link_damping=1e4:1e4:1", "--controller", "pd", "--tf", "0.05",
         "--workers", "0", "--out", out, "--quiet"],
        ["sweep", "--payload", "0:0.5:2", "--seed", "-1", "--monte-carlo", "2", "--tf", "0.05",
         "--workers", "0", "--out", out, "--quiet", "--controller", "pd"],
        ["sweep", "--payload", "0:0.5:2", "--tf", "1e300", "--workers", "0", "--out", out, "--quiet"],
        ["sweep", "--payload", "0:0.5:2", "--dt", "1e-300", "--tf", "0.05", "--workers", "0",
         "--out", out, "--quiet", "--controller", "fuzzy"],
        ["sweep", "--payload", "0:0.5:2", "--dt", "1e300", "--tf", "0.05", "--workers", "0",
         "--out", out, "--quiet", "--controller", "fuzzy"],
        ["sweep", "--resume", "/nonexistent/dir"], ["sweep", "--resume", out],
        ["nope"], [], ["--help-me"],
    ]
    for path in files.values():
        cases.append(["model", "--params", path])
        cases.append(["sweep", "--params", path, "--payload", "0:0.1:2", "--controller", "pd",
                      "--tf", "0.05", "--workers", "0", "--out", out, "--quiet"])
    opts = ["--modes", "--tf", "--dt", "--payload", "--ei-scale", "--param", "--chunk", "--workers",
            "--seed", "--monte-carlo"]
    for _ in range(n_random):
        cmd = ["model", "sweep", "compare", "analyze"][rng.integers(4)]
        argv = [cmd]
        for _k in range(rng.integers(1, 3)):
            o = opts[rng.integers(len(opts))]
            v = ep.bad_values("pos", rng)[0]
            argv += [o, str(v) if not isinstance(v, bytes) else v.decode("latin-1")]
        if cmd == "sweep":
            argv += ["--controller", "pd", "--tf", "0.05", "--workers", "0", "--out", out, "--quiet"]
            if "--payload" not in argv and "--param" not in argv and "--ei-scale" not in argv:
                argv += ["--payload", "0:0.1:2"]
        if cmd == "compare":
            argv += ["--out", out, "--plant", "consistent"]
            if "--tf" not in argv:
                argv += ["--tf", "0.2"]
        if cmd == "analyze":
            argv += ["--out", out]
            if "--modes" not in argv:
                argv += ["--modes", "1"]
        cases.append(argv)
    return cases


def run_cli(argv, timeout):
    from flexctl.cli import main

    err, outb = io.StringIO(), io.StringIO()
    t0 = time.perf_counter()
    signal.setitimer(signal.ITIMER_REAL, timeout)
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(outb):
            try:
                code = main(argv)
            except SystemExit as exc:
                code = exc.code if isinstance(exc.code, int) else 2
        outcome = "accepted" if code == 0 else "clean"
        text = err.getvalue()
        errlines = [ln for ln in text.splitlines() if "error" in ln]
        if "Traceback" in text or code not in (0, 1, 2):
            outcome = "crash"
        elif code != 0 and len(errlines) != 1:
            outcome = "vague"
        detail = f"exit {code}: {text.strip().splitlines()[-1][:160] if text.strip() else ''}"
    except ep.TimeoutError_:
        outcome, detail = "hang", f"> {timeout} s"
    except BaseException as exc:  # noqa: BLE001 - a traceback escaping main
        outcome, detail = "crash", f"{type(exc).__name__}: {str(exc)[:160]}"
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
    return outcome, detail, time.perf_counter() - t0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=10000, help="cases on the cheap entry points")
    ap.add_argument("--sim-cases", type=int, default=500, help="cases on the simulation entry points")
    ap.add_argument("--cli", action="store_true", help="also run the command-line cases")
    ap.add_argument("--cli-random", type=int, default=100, help="random CLI cases (with --cli)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--timeout", type=float, default=30.0, help="seconds before a case counts as a hang")
    ap.add_argument("--only", default=None, help="only entries whose name contains this")
    ap.add_argument("--show", type=int, default=40, help="failures printed")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    signal.signal(signal.SIGALRM, _alarm)
    rng = np.random.default_rng(args.seed)
    entries = [e for e in ep.ENTRIES if args.only is None or args.only in e.name]
    cheap = [e for e in entries if not e.sim]
    sims = [e for e in entries if e.sim]
    tally = defaultdict(Counter)
    failures = []
    slowest = (0.0, None)
    t_start = time.perf_counter()
    plan = [(cheap, args.cases), (sims, args.sim_cases)]
    for pool, n in plan:
        if not pool:
            continue
        for _ in range(n):
            e = pool[rng.integers(len(pool))]
            outcome, detail, shown, dt = run_case(e, rng, args.timeout)
            tally[e.name][outcome] += 1
            if dt > slowest[0]:
                slowest = (dt, e.name)
            if outcome in ("vague", "crash", "insane", "hang"):
                failures.append((e.name, outcome, detail, shown))
    if args.cli:
        for argv_ in cli_cases(rng, args.cli_random):
            outcome, detail, dt = run_cli(argv_, args.timeout)
            tally["CLI " + (argv_[0] if argv_ else "")][outcome] += 1
            if dt > slowest[0]:
                slowest = (dt, "CLI " + " ".join(argv_))
            if outcome in ("vague", "crash", "insane", "hang"):
                failures.append(("CLI", outcome, detail, " ".join(map(str, argv_))))
    ep.cleanup_temp_files()
    total = Counter()
    print(f"{'entry point':<32} " + " ".join(f"{o:>8}" for o in ep.OUTCOMES))
    for name in sorted(tally):
        c = tally[name]
        total.update(c)
        print(f"{name:<32} " + " ".join(f"{c[o]:>8}" for o in ep.OUTCOMES))
    n_cases = sum(total.values())
    print(f"\ncases tried: {n_cases}; " + ", ".join(f"{o}: {total[o]}" for o in ep.OUTCOMES))
    print(f"entry points: {len(tally)}; slowest case {slowest[0]:.1f} s ({slowest[1]}); "
          f"wall time {time.perf_counter() - t_start:.0f} s")
    if failures:
        print(f"\nfirst {min(args.show, len(failures))} of {len(failures)} failures:")
        for name, outcome, detail, shown in failures[: args.show]:
            print(f"  [{outcome}] {name}: {detail}  <- {shown}")
    return 0 if not any(total[o] for o in ("crash", "insane", "hang")) else 1


if __name__ == "__main__":
    sys.exit(main())
