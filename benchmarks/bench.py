"""flexctl speed and scale benchmark: ``python benchmarks/bench.py [--quick] [--json FILE]``.

Everything is measured in one run, on this machine, each time the median of ``--reps`` (3)
repetitions, and every ratio is formed from two numbers of this run:

1. seconds per simulated 10 s trajectory of the python-control path (``simulate(hybrid_loop(...))``,
   ``simulate(fuzzy_loop(...))``, one run each) and of :func:`flexctl.simulate_batch` at B = 1,
   100 and 10 000, for each loop (PD only, hybrid with the zero-offset, paper and sign laws, fuzzy
   (PI+D)²) and each engine ``simulate_batch(engine=...)`` offers here (``numpy``, and ``numba``
   when it imports — on its default ``numba.get_num_threads()`` threads, the table says how
   many, and again held to one thread, ``numba, 1 thread``; before the engines had the keyword:
   the one engine); the ratio
   python-control / batch, the goals (≤ 0.5 ms per trajectory and ≥ 2000× at the largest B) and
   whether they are met;
2. the same batch over 400 distinct plants (payload × EI, stacked matrices) against one plant
   (goal: within 1.5×);
3. the agreement of one batch run with the python-control run;
4. the closed-form fuzzy block against scikit-fuzzy, per evaluation;
5. one run (B = 1) on the plain-float engine (``engine="scalar"``), beside python-control and
   the B = 1 column of the engines;
6. ``flexctl compare`` (default arguments, fresh subprocess) and ``flexctl --help``: wall time
   and CPU time (user + sys, its worker processes included);
7. the peak memory of a metrics-only batch of the largest B (fresh subprocess, VmHWM).

``--quick``: B = 1 and 10, one repetition, the memory batch at B = 1000 (under a minute on two
cores). ``--json FILE`` writes every number, the machine and the settings.
Single-threaded BLAS (tiny matrices): set before numpy is imported.
"""

from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import importlib.util  # noqa: E402
import inspect  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import resource  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

TF = 10.0
#: name → (simulate_batch loop, law)
LOOPS = {
    "PD only": ("pd", "zero-offset"),
    "hybrid (zero-offset)": ("hybrid", "zero-offset"),
    "hybrid (paper law)": ("hybrid", "paper"),
    "hybrid (sign law)": ("hybrid", "sign"),
    "fuzzy (PI+D)^2": ("fuzzy", "zero-offset"),
}
PLANTS_ROW = "hybrid (zero-offset), 400 plants"
#: Goals of issue 13 at the largest B: seconds per trajectory, speed-up over python-control, and
#: the many-plant batch against the one-plant batch (per trajectory).
GOAL_PER_TRAJ = 0.5e-3
GOAL_RATIO = 2000.0
GOAL_PLANTS = 1.5


# ----------------------------------------------------------------------------------------- machine
def machine() -> dict:
    import control
    import numpy as np

    import flexctl

    cpu = "unknown"
    try:
        with open("/proc/cpuinfo") as fh:
            cpu = next((ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")), cpu)
    except OSError:
        pass
    info = {"nproc": os.cpu_count(), "cpu": cpu, "platform": platform.platform(),
            "python": platform.python_version(), "numpy": np.__version__,
            "control": control.__version__, "flexctl": flexctl.__version__,
            "flexctl_path": str(Path(flexctl.__file__).parent)}
    if importlib.util.find_spec("numba") is not None:
        import numba

        info["numba"] = numba.__version__
    return info


def load() -> list[float]:
    """The 1, 5 and 15 min load averages (the machine may be shared: read the spread with them)."""
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except OSError:
        return []


def engines() -> list:
    """The engines to time: ``[None]`` (the one engine) when simulate_batch has no ``engine``."""
    from flexctl import simulate_batch

    if "engine" not in inspect.signature(simulate_batch).parameters:
        return [None]
    if importlib.util.find_spec("numba") is None:
        return ["numpy"]
    return ["numpy", "numba", ONE_THREAD]


#: The numba engine held to one thread (``numba.set_num_threads(1)``): what one core does.
ONE_THREAD = "numba, 1 thread"


def engine_name(engine) -> str:
    return "numpy (only engine)" if engine is None else engine


def _median(values):
    return statistics.median(values) if values else float("nan")


def timed_median(fn, repeat=3):
    """Median wall time, s, of ``repeat`` calls of ``fn()`` (the benchmarks' one timing loop)."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


# ---------------------------------------------------------------------------------- python-control
def python_control_loop(link, name):
    import flexctl

    loop, law = LOOPS[name]
    if loop == "fuzzy":
        return flexctl.fuzzy_loop(link)
    return flexctl.hybrid_loop(link, smc=None if loop == "pd" else flexctl.pi_smc(link, law=law))


def python_control_times(link, reps):
    import flexctl

    out, resp = {}, {}
    for name in LOOPS:
        sys_ = python_control_loop(link, name)
        runs = []
        for _ in range(reps):
            t0 = time.perf_counter()
            resp[name] = flexctl.simulate(sys_, TF)
            runs.append(time.perf_counter() - t0)
        out[name] = {"runs_s": runs, "median_s": _median(runs)}
        print(f"    {name:34s} {out[name]['median_s']:8.3f} s per trajectory", flush=True)
    return out, resp


# ------------------------------------------------------------------------------------------ batch
def batch_params(loop, B, rng):
    if B == 1:
        return None
    p = {"reference": rng.uniform(0.5, 1.5, B)}
    if loop == "fuzzy":
        p["hub_kupi"] = 1.466321256e-05 * rng.uniform(0.8, 1.2, B)
    else:
        p["kp"] = rng.uniform(4.0, 6.0, B)
    return p


def plant_params(link, B):
    """B runs over min(400, B) distinct plants: payload mass × EI on a grid, references varied."""
    import numpy as np

    side = int(round(min(400, B) ** 0.5))
    pm, ei = np.meshgrid(np.linspace(0.0, 0.5, side), np.linspace(0.8, 1.2, side) * link.params.EI)
    reps = max(1, B // side**2)
    return {"link_payload_mass": np.repeat(pm.ravel(), reps), "link_EI": np.repeat(ei.ravel(), reps),
            "reference": np.tile(np.linspace(0.5, 1.5, reps), side**2)}, side**2


def _call(engine, loop, params, law, link, tf=TF, outputs=()):
    import flexctl

    if engine == ONE_THREAD:
        import numba

        before = numba.get_num_threads()
        numba.set_num_threads(1)
        try:
            return _call("numba", loop, params, law, link, tf, outputs)
        finally:
            numba.set_num_threads(before)

    kw = {} if engine is None else {"engine": engine}
    return flexctl.simulate_batch(loop, params, law=law, link=link, tf=tf, outputs=outputs, **kw)


def batch_times(link, sizes, reps, engine_list):
    """{(row, engine, B): {...}}: per-trajectory medians of ``reps`` calls (after a warm-up call)."""
    import numpy as np

    out = {}
    for engine in engine_list:
        for name, (loop, law) in [*LOOPS.items(), (PLANTS_ROW, ("hybrid", "zero-offset"))]:
            t0 = time.perf_counter()
            try:                              # warm-up (a JIT engine compiles here), not timed
                _call(engine, loop, None, law, link, tf=0.1)
            except Exception as exc:  # noqa: BLE001 - an engine that cannot run is reported
                out[(name, engine_name(engine), None)] = {"error": f"{type(exc).__name__}: {exc}"}
                print(f"    {engine_name(engine)} {name}: {type(exc).__name__}: {exc}", flush=True)
                continue
            warm = time.perf_counter() - t0
            for B in sizes:
                rng = np.random.default_rng(0)
                if name == PLANTS_ROW:
                    params, n_plants = plant_params(link, B)
                else:
                    params, n_plants = batch_params(loop, B, rng), 1
                runs, res = [], None
                for _ in range(reps):
                    t0 = time.perf_counter()
                    res = _call(engine, loop, params, law, link)
                    runs.append(time.perf_counter() - t0)
                n = len(res)
                row = {"loop": name, "engine": engine_name(engine), "B": n, "plants": n_plants,
                       "runs_s": runs, "per_traj_s": _median(runs) / n, "warmup_s": warm,
                       "step_s": res.info.get("step", res.info.get("dt")),
                       "chunk_size": res.info.get("chunk_size"), "n_models": res.info.get("n_models"),
                       "threads": res.info.get("threads", 1)}
                out[(name, engine_name(engine), B)] = row
                print(f"    {engine_name(engine):20s} {name:34s} B = {n:6d}: {_median(runs):8.2f} s "
                      f"({row['per_traj_s'] * 1e3:.3f} ms per trajectory)", flush=True)
    return out


def single_run_times(link, reps):
    """{loop: seconds} of one run (B = 1) on the plain-float engine (``engine="scalar"``, what
    ``engine="auto"`` takes for at most ``SCALAR_AUTO_MAX_RUNS`` runs, e.g. ``flexctl compare``'s);
    ``{}`` before the engine existed."""
    from flexctl.vocabulary import BATCH_ENGINES

    if "scalar" not in BATCH_ENGINES:
        return {}
    out = {}
    for name, (loop, law) in LOOPS.items():
        _call("scalar", loop, None, law, link, tf=0.1)
        runs = []
        for _ in range(reps):
            t0 = time.perf_counter()
            _call("scalar", loop, None, law, link)
            runs.append(time.perf_counter() - t0)
        out[name] = {"runs_s": runs, "median_s": _median(runs)}
        print(f"    scalar               {name:34s} B =      1: {out[name]['median_s']:8.3f} s", flush=True)
    return out


def goal_rows(pc, bt, sizes):
    """The goal table: one row per loop and engine, ratios against the python-control medians."""
    big = sizes[-1]
    rows = []
    for (name, engine, B), r in bt.items():
        if B != big or "error" in r:
            continue
        ref = "hybrid (zero-offset)" if name == PLANTS_ROW else name
        ratio = pc[ref]["median_s"] / r["per_traj_s"]
        row = {"loop": name, "engine": engine, "B": B, "threads": r.get("threads", 1),
               "python_control_s": pc[ref]["median_s"],
               "per_traj_s": {b: bt[(name, engine, b)]["per_traj_s"] for b in sizes
                              if (name, engine, b) in bt},
               "ratio": ratio, "goal_per_traj_met": r["per_traj_s"] <= GOAL_PER_TRAJ,
               "goal_ratio_met": ratio >= GOAL_RATIO}
        if name == PLANTS_ROW:
            one = bt.get(("hybrid (zero-offset)", engine, B))
            row["vs_one_plant"] = r["per_traj_s"] / one["per_traj_s"] if one else float("nan")
            row["goal_plants_met"] = bool(one) and row["vs_one_plant"] <= GOAL_PLANTS
        rows.append(row)
    return rows


# -------------------------------------------------------------------------------------- agreement
def agreement(link, resp, engine_list):
    import numpy as np

    import flexctl

    rows = []
    for engine in [e for e in engine_list if e != ONE_THREAD]:     # the same numbers as numba
        for name, (loop, law) in LOOPS.items():
            ref = resp[name]
            try:
                res = _call(engine, loop, None, law, link, outputs="all")
            except Exception:  # noqa: BLE001 - reported by batch_times
                continue
            what = "same scheme" if law == "sign" or loop == "fuzzy" else "vs solve_ivp"
            e = {s: float(np.max(np.abs(res.outputs[s][0] - ref.outputs[ref.output_labels.index(s)])))
                 for s in ("theta", "tau", "w_tip")}
            m = flexctl.step_metrics(ref)
            ts_b = float(res.metrics["settling_time"][0])
            both_unsettled = not (math.isfinite(ts_b) or math.isfinite(m.settling_time))
            rows.append({"loop": name, "engine": engine_name(engine), "reference": what,
                         "step_s": res.info.get("step", res.info.get("dt")), "max_abs_err": e,
                         "settling_time_err_s": 0.0 if both_unsettled else abs(ts_b - m.settling_time),
                         "both_unsettled": both_unsettled,
                         "iae_rel_err": abs(float(res.metrics["iae"][0]) / m.iae - 1)})
    return rows


# ---------------------------------------------------------------------------------- fuzzy block
def fuzzy_eval():
    import numpy as np

    from flexctl.controllers.fuzzy import fuzzy_block, fuzzy_increment, skfuzzy_increment

    rng = np.random.default_rng(1)
    x, z = rng.uniform(-2, 2, 1_000_000), rng.uniform(-2, 2, 1_000_000)
    fuzzy_increment(x[:10], z[:10], 1.0)
    t0 = time.perf_counter()
    F = fuzzy_increment(x, z, 1.0)
    vec = (time.perf_counter() - t0) / x.size
    xs, zs = x[:20000].tolist(), z[:20000].tolist()
    t0 = time.perf_counter()
    for a, b in zip(xs, zs, strict=True):
        fuzzy_block(a, b, 1.0)
    scal = (time.perf_counter() - t0) / len(xs)
    skfuzzy_increment(x[:5], z[:5], 1.0)          # builds and caches the rule base
    n = 300
    t0 = time.perf_counter()
    S = skfuzzy_increment(x[:n], z[:n], 1.0)
    sk = (time.perf_counter() - t0) / n
    return {"vectorized_s": vec, "scalar_s": scal, "skfuzzy_s": sk,
            "max_abs_diff": float(np.max(np.abs(S - F[:n])))}


# ------------------------------------------------------------------------------------ subprocesses
def _root() -> str:
    import flexctl

    return str(Path(flexctl.__file__).resolve().parent.parent)


def _env():
    """The subprocesses import the flexctl this script imported (they also run in its folder:
    ``python -m`` puts the working directory first on the path)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = _root() + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def _timed(cmd, reps):
    """Wall and CPU (user + sys of the process and its reaped children) of ``cmd``, ``reps`` times."""
    wall, cpu = [], []
    for _ in range(reps):
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True, text=True, env=_env(), cwd=_root())
        wall.append(time.perf_counter() - t0)
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu.append((r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime))
    return {"wall_s": wall, "cpu_s": cpu, "median_wall_s": _median(wall), "median_cpu_s": _median(cpu)}


def cli_times(reps):
    cli = [sys.executable, "-m", "flexctl.cli"]
    with tempfile.TemporaryDirectory() as d:
        comp = _timed([*cli, "compare", "--out", d, "--quiet"], reps)
    return {"compare": comp, "help": _timed([*cli, "--help"], reps),
            "import_control": _timed([sys.executable, "-c", "import control"], reps)}


MEMORY_CODE = """
import json, os, sys, time
for v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(v, "1")
import numpy as np
import flexctl
def hwm():
    return [int(ln.split()[1]) for ln in open("/proc/self/status") if ln.startswith("VmHWM")][0] / 1024
B, engine = int(sys.argv[1]), sys.argv[2]
kw = {} if engine == "-" else {"engine": engine}
flexctl.simulate_batch("pd", None, tf=0.1, outputs=(), **kw)
before = hwm()
t0 = time.perf_counter()
res = flexctl.simulate_batch("pd", {"kp": np.linspace(3.0, 7.0, B)}, tf=10.0, outputs=(), **kw)
wall = time.perf_counter() - t0
nbytes = sum(np.asarray(v).nbytes for v in res.metrics.values() if not isinstance(v, str))
print(json.dumps({"B": B, "hwm_before_mb": before, "hwm_after_mb": hwm(), "wall_s": wall,
                  "metrics_mb": nbytes / 2**20, "chunk_size": res.info.get("chunk_size")}))
"""


def batch_memory(B, engine):
    if not Path("/proc/self/status").exists():
        return {"error": "no /proc/self/status (VmHWM) on this platform"}
    r = subprocess.run([sys.executable, "-c", MEMORY_CODE, str(B), "-" if engine is None else engine],
                       capture_output=True, text=True, check=True, env=_env(), cwd=_root())
    out = json.loads(r.stdout.strip().splitlines()[-1])
    out["engine"] = engine_name(engine)
    out["batch_mb"] = out["hwm_after_mb"] - out["hwm_before_mb"]
    return out


# ------------------------------------------------------------------------------------------ report
def _ms(s):
    return f"{s * 1e3:.3g}"


def print_report(data, sizes):
    big = sizes[-1]
    m = data["machine"]
    print(f"\n# flexctl benchmark — {m['cpu']}, nproc = {m['nproc']}, Python {m['python']}, numpy "
          f"{m['numpy']}, python-control {m['control']}" + (f", numba {m['numba']}" if "numba" in m else "")
          + f"; load average {data['load_start']} → {data['load_end']}")
    print(f"Medians of {data['reps']} (the spread: every repetition is in --json).\n")
    print(f"## Milliseconds per simulated {TF:g} s trajectory; ratio python-control / batch at B = {big}\n")
    print("| loop | engine | python-control (ms) | " + " | ".join(f"B = {b}" for b in sizes)
          + f" | ratio | ≤ {GOAL_PER_TRAJ * 1e3:g} ms | ≥ {GOAL_RATIO:g}× |")
    print("|---|---|---|" + "---|" * len(sizes) + "---|---|---|")
    for r in data["goals"]:
        cells = " | ".join(_ms(r["per_traj_s"][b]) if b in r["per_traj_s"] else "—" for b in sizes)
        eng = r["engine"] + (f", {r['threads']} threads" if r.get("threads", 1) > 1 else "")
        print(f"| {r['loop']} | {eng} | {_ms(r['python_control_s'])} | {cells} | "
              f"{r['ratio']:.0f}× | {'yes' if r['goal_per_traj_met'] else 'NO'} | "
              f"{'yes' if r['goal_ratio_met'] else 'NO'} |")
    for r in data["goals"]:
        if "vs_one_plant" in r:
            plants = data["batch"][f"{PLANTS_ROW}|{r['engine']}|{big}"]["plants"]
            print(f"\n{plants} distinct plants vs one plant ({r['engine']}, B = {big}): "
                  f"{r['vs_one_plant']:.2f}× per trajectory (goal ≤ {GOAL_PLANTS:g}×: "
                  f"{'met' if r['goal_plants_met'] else 'NOT met'})")
    errors = [f"{k}: {v['error']}" for k, v in data["batch"].items() if "error" in v]
    if errors:
        print("\nNot run: " + "; ".join(errors))
    some = next(iter(v for v in data["batch"].values() if "error" not in v and v["B"] == big), None)
    if some is not None:
        steps = {v["loop"]: v["step_s"] for v in data["batch"].values()
                 if "error" not in v and v["B"] == big and v["engine"] == some["engine"]}
        print("Steps: " + "; ".join(f"{n}: {1e3 * s:g} ms" for n, s in steps.items() if s))
        warm = {}
        for v in data["batch"].values():
            if "error" not in v:
                warm[v["engine"]] = max(warm.get(v["engine"], 0.0), v["warmup_s"])
        print("Untimed warm-up call before each loop (JIT compilation, caches), longest per engine: "
              + ", ".join(f"{e}: {w:.2f} s" for e, w in warm.items()))

    if data.get("single_run"):
        print("\n## One run (B = 1), seconds per 10 s trajectory: python-control, the numpy and numba "
              "engines, the plain-float engine (`engine=\"scalar\"`, which `engine=\"auto\"` takes "
              "for a few runs)\n")
        engs = [e for e in ("numpy", "numba") if any(k.endswith(f"|{e}|1") for k in data["batch"])]
        print("| loop | python-control | " + " | ".join(engs)
              + " | plain-float | python-control / plain-float |")
        print("|---|---|" + "---|" * len(engs) + "---|---|")
        for name, r in data["single_run"].items():
            pc = data["python_control"][name]["median_s"]
            cells = []
            for e in engs:
                v = data["batch"].get(f"{name}|{e}|1", {})
                cells.append(f"{v['per_traj_s']:.3f}" if "per_traj_s" in v else "—")
            print(f"| {name} | {pc:.3f} | " + " | ".join(cells) + f" | {r['median_s']:.3f} | "
                  f"{pc / r['median_s']:.1f}× |")

    print("\n## Agreement of one batch run with the python-control run (10 s, Table 1)\n")
    print("| loop | engine | reference | step | max abs err θ (rad) | τ (N m) | w_tip (m) "
          "| settling time (s) | IAE (rel) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in data["agreement"]:
        e = r["max_abs_err"]
        print(f"| {r['loop']} | {r['engine']} | {r['reference']} | {1e3 * r['step_s']:g} ms | "
              f"{e['theta']:.1e} | {e['tau']:.1e} | {e['w_tip']:.1e} | "
              f"{'neither settles' if r['both_unsettled'] else format(r['settling_time_err_s'], '.1e')} | "
              f"{r['iae_rel_err']:.1e} |")

    f = data["fuzzy_block"]
    print("\n## Fuzzy block, per evaluation\n")
    print("| closed form, vectorized (1e6) | closed form, scalar call | scikit-fuzzy | ratio "
          "(vectorized) | ratio (scalar) | max abs diff |")
    print("|---|---|---|---|---|---|")
    print(f"| {f['vectorized_s'] * 1e9:.1f} ns | {f['scalar_s'] * 1e6:.2f} µs | "
          f"{f['skfuzzy_s'] * 1e3:.2f} ms | "
          f"{f['skfuzzy_s'] / f['vectorized_s']:.0f}× | {f['skfuzzy_s'] / f['scalar_s']:.0f}× | "
          f"{f['max_abs_diff']:.1e} |")

    c = data["cli"]
    print("\n## Command line (fresh subprocess; CPU = user + sys, worker processes included)\n")
    print("| command | wall, median (s) | wall, each run (s) | CPU, median (s) | goal |")
    print("|---|---|---|---|---|")
    for key, label, goal in (("compare", "flexctl compare --quiet", 3.0), ("help", "flexctl --help", 1.0),
                             ("import_control", "python -c 'import control'", None)):
        t = c[key]
        met = "" if goal is None else f"< {goal:g} s: " + ("met" if t["median_wall_s"] < goal else "NOT met")
        print(f"| {label} | {t['median_wall_s']:.2f} | {', '.join(f'{v:.2f}' for v in t['wall_s'])} | "
              f"{t['median_cpu_s']:.2f} | {met} |")

    print("\n## Peak memory of a metrics-only batch (PD only, fresh subprocess)\n")
    for mem in data["memory"]:
        if "error" in mem:
            print(mem["error"])
            continue
        print(f"B = {mem['B']}: VmHWM {mem['hwm_after_mb']:.0f} MB, of which {mem['hwm_before_mb']:.0f} MB "
              f"after the imports and a warm-up call: the batch adds {mem['batch_mb']:.0f} MB "
              f"({mem['engine']}, chunk "
              f"{mem['chunk_size']}, {mem['wall_s']:.1f} s); its metrics take {mem['metrics_mb']:.1f} MB.")


def run(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="B = 1 and 10, one repetition, memory at B = 1000 (under a minute)")
    ap.add_argument("--reps", type=int, default=None, help="repetitions per number (default 3; --quick 1)")
    ap.add_argument("--json", metavar="FILE", help="also write every number to FILE (JSON)")
    args = ap.parse_args(argv)
    sizes = (1, 10) if args.quick else (1, 100, 10_000)
    reps = args.reps if args.reps is not None else (1 if args.quick else 3)
    if reps < 1:
        ap.error(f"--reps must be >= 1, got {reps}")
    data = {"load_start": load(), "reps": reps, "sizes": list(sizes), "tf_s": TF, "quick": args.quick,
            "goal_thresholds": {"per_traj_s": GOAL_PER_TRAJ, "ratio": GOAL_RATIO, "plants": GOAL_PLANTS}}
    import flexctl

    data["machine"] = machine()
    engine_list = engines()
    data["engines"] = [engine_name(e) for e in engine_list]
    print(f"flexctl benchmark: engines {', '.join(data['engines'])}; B = {', '.join(map(str, sizes))}; "
          f"{reps} repetition(s)", flush=True)
    link = flexctl.FlexibleLink(flexctl.TABLE1, 1)
    print("python-control path (one 10 s step response each) ...", flush=True)
    pc, resp = python_control_times(link, reps)
    data["python_control"] = pc
    print("batch path (metrics only; gains and references vary; one plant, and 400 plants) ...", flush=True)
    bt = batch_times(link, sizes, reps, engine_list)
    data["batch"] = {f"{k[0]}|{k[1]}|{k[2]}": v for k, v in bt.items()}
    data["goals"] = goal_rows(pc, bt, sizes)
    print("one run on the plain-float engine ...", flush=True)
    data["single_run"] = single_run_times(link, reps)
    print("agreement, fuzzy block ...", flush=True)
    data["agreement"] = agreement(link, resp, engine_list)
    data["fuzzy_block"] = fuzzy_eval()
    print("flexctl compare / --help (subprocesses) ...", flush=True)
    data["cli"] = cli_times(max(reps, 1))
    print("memory (subprocess) ...", flush=True)
    data["memory"] = [batch_memory(1000 if args.quick else sizes[-1], e) for e in engine_list
                      if e != ONE_THREAD]
    data["load_end"] = load()
    print_report(data, sizes)
    if args.json:
        Path(args.json).write_text(json.dumps(data, indent=1, default=float))
        print(f"\nwrote {args.json}")
    return data


def main(argv=None) -> int:
    run(argv)
    return 0


if __name__ == "__main__":
    sys.exit(main())
