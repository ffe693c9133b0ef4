"""flexctl speed and scale benchmark: ``python benchmarks/bench.py [--quick]``.

Prints, measured in one run on this machine:

1. seconds per simulated 10 s trajectory, python-control path
   (``simulate(hybrid_loop(...))``, ``simulate(fuzzy_loop(...))``) against
   :func:`flexctl.simulate_batch` at batch sizes 1, 100 and 10 000, and the
   ratio, for each loop type (PD only, hybrid with each law, fuzzy (PI+D)²);
2. the agreement of the batch path with python-control on one run of each;
3. the closed-form fuzzy block against scikit-fuzzy, per evaluation;
4. the wall time of ``flexctl compare`` (subprocess, default arguments);
5. peak memory of a 10 000-run ``flexctl.sweep`` (metrics only).

The batches vary gains and references on one plant (shared matrices); one
extra row varies the plant (400 distinct models, stacked matrices).
Single-threaded BLAS (tiny matrices): set before numpy is imported.
"""

from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import platform  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

TF = 10.0
LOOPS = {  # name → (simulate_batch loop, law)
    "PD only": ("pd", "zero-offset"),
    "hybrid (zero-offset)": ("hybrid", "zero-offset"),
    "hybrid (paper law)": ("hybrid", "paper"),
    "hybrid (sign law)": ("hybrid", "sign"),
    "fuzzy (PI+D)^2": ("fuzzy", "zero-offset"),
}


def machine():
    cpu = "unknown"
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return f"nproc = {os.cpu_count()}, CPU: {cpu}, Python {platform.python_version()}"


def import_time():
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import control"], check=True)
    return time.perf_counter() - t0


def python_control_times(link):
    import flexctl

    out, resp = {}, {}
    for name, (loop, law) in LOOPS.items():
        if loop == "fuzzy":
            sys_ = flexctl.fuzzy_loop(link)
        else:
            sys_ = flexctl.hybrid_loop(link, smc=None if loop == "pd" else flexctl.pi_smc(link, law=law))
        t0 = time.perf_counter()
        resp[name] = flexctl.simulate(sys_, TF)
        out[name] = time.perf_counter() - t0
    return out, resp


def batch_params(loop, B, rng):
    if B == 1:
        return None
    p = {"reference": rng.uniform(0.5, 1.5, B)}
    if loop == "fuzzy":
        p["hub_kupi"] = 1.466321256e-05 * rng.uniform(0.8, 1.2, B)
    else:
        p["kp"] = rng.uniform(4.0, 6.0, B)
    return p


def batch_times(link, sizes):
    import numpy as np

    import flexctl

    rng = np.random.default_rng(0)
    out = {}
    for name, (loop, law) in LOOPS.items():
        for B in sizes:
            t0 = time.perf_counter()
            res = flexctl.simulate_batch(loop, batch_params(loop, B, rng), law=law, link=link, tf=TF,
                                         outputs=())
            wall = time.perf_counter() - t0
            out[(name, B)] = (wall / B, res.info)
            print(f"    {name:22s} B = {B:6d}: {wall:8.2f} s  ({wall / B * 1e3:.3f} ms per trajectory)",
                  flush=True)
    return out


def plant_batch(link, B):
    import numpy as np

    import flexctl

    pm, ei = np.meshgrid(np.linspace(0.0, 0.5, 20), np.linspace(0.8, 1.2, 20) * link.params.EI)
    reps = max(1, B // 400)
    p = {"link_payload_mass": np.repeat(pm.ravel(), reps), "link_EI": np.repeat(ei.ravel(), reps),
         "reference": np.tile(np.linspace(0.5, 1.5, reps), 400)}
    t0 = time.perf_counter()
    res = flexctl.simulate_batch("hybrid", p, link=link, tf=TF, outputs=())
    return (time.perf_counter() - t0) / len(res), res.info, len(res)


def agreement(link, resp):
    import numpy as np

    import flexctl

    rows = []
    for name, (loop, law) in LOOPS.items():
        ref = resp[name]
        res = flexctl.simulate_batch(loop, law=law, link=link, tf=TF, outputs="all")
        if law == "sign" or loop == "fuzzy":
            what = "same scheme"
        else:
            what = "vs solve_ivp"
        e = {s: float(np.max(np.abs(res.outputs[s][0] - ref.outputs[s]))) for s in ("theta", "tau", "w_tip")}
        m = flexctl.step_metrics(ref)
        ts = abs(res.metrics["settling_time"][0] - m.settling_time)
        rows.append((name, what, res.info.get("step", res.info.get("dt")), e, ts,
                     abs(res.metrics["iae"][0] / m.iae - 1)))
    return rows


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
    return vec, scal, sk, float(np.max(np.abs(S - F[:n])))


def compare_wall():
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        r = subprocess.run([sys.executable, "-m", "flexctl.cli", "compare", "--out", d],
                           capture_output=True, text=True, check=True)
        wall = time.perf_counter() - t0
    inner = [ln for ln in r.stdout.splitlines() if ln.startswith("wrote")]
    return wall, inner[-1] if inner else ""


SWEEP_CODE = """
import os, resource, time
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
import numpy as np, flexctl
t0 = time.perf_counter()
res = flexctl.sweep({"link_payload_mass": np.linspace(0, 0.5, 10),
                     "link_EI_scale": np.linspace(0.8, 1.2, 10), "kp": np.linspace(3, 7, 100)},
                    "pd", tf=10.0, chunk=1000, workers=2, progress=False, figure=False)
wall = time.perf_counter() - t0
me = [int(ln.split()[1]) for ln in open("/proc/self/status") if ln.startswith("VmHWM")][0] / 1024
kids = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
print(len(res.table["controller"]), res.info["chunks"], f"{wall:.1f}", f"{me:.0f}", f"{kids:.0f}",
      sum(v.nbytes for v in res.table.values() if v.dtype != object))
"""


def sweep_memory():
    r = subprocess.run([sys.executable, "-c", SWEEP_CODE], capture_output=True, text=True, check=True)
    runs, chunks, wall, me, kids, nbytes = r.stdout.split()
    return int(runs), int(chunks), float(wall), float(me), float(kids), int(nbytes)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="batch sizes 1, 100, 1000 only")
    args = ap.parse_args(argv)
    sizes = (1, 100, 1000) if args.quick else (1, 100, 10_000)
    big = sizes[-1]
    print(f"flexctl benchmark — {machine()}")
    t_imp = import_time()
    import control
    import numpy as np

    import flexctl

    print(f"numpy {np.__version__}, python-control {control.__version__}, flexctl {flexctl.__version__}")
    print(f"`import control` in a fresh interpreter: {t_imp:.2f} s\n")
    link = flexctl.FlexibleLink(flexctl.TABLE1, 1)
    print("python-control path (one 10 s step response each) ...", flush=True)
    pc, resp = python_control_times(link)
    print("batch path (metrics only; gains and references vary, one plant) ...", flush=True)
    bt = batch_times(link, sizes)
    print(f"    plant batch: {big} runs over 400 distinct plants ...", flush=True)
    pb, pb_info, pb_n = plant_batch(link, big)

    print("\n## Seconds per simulated 10 s trajectory\n")
    head = f"| loop | python-control | {' | '.join(f'batch B={b}' for b in sizes)} | ratio at B={big} |"
    print(head)
    print("|" + "---|" * (len(sizes) + 3))
    for name in LOOPS:
        cells = " | ".join(f"{bt[(name, b)][0]:.4g}" for b in sizes)
        print(f"| {name} | {pc[name]:.3g} | {cells} | {pc[name] / bt[(name, big)][0]:.0f}x |")
    print(f"| hybrid (zero-offset), {pb_n} runs on 400 plants | {pc['hybrid (zero-offset)']:.3g} | "
          + " | " * (len(sizes) - 1) + f"{pb:.4g} | "
          f"{pc['hybrid (zero-offset)'] / pb:.0f}x |")
    steps = {name: bt[(name, big)][1].get("step", bt[(name, big)][1].get("dt")) for name in LOOPS}
    print("\nSteps: " + "; ".join(f"{n}: {1e3 * s:g} ms" for n, s in steps.items())
          + " (continuous: fixed-step RK4, outputs every 5 ms; fuzzy: sampled at dt, RK4 "
          f"{bt[('fuzzy (PI+D)^2', big)][1]['substeps']} substep per period)")
    print(f"Chunk sizes at B={big} (memory budget): "
          + ", ".join(f"{n}: {bt[(n, big)][1]['chunk_size']}" for n in LOOPS)
          + f"; plant batch: {pb_info['n_models']} models, chunk {pb_info['chunk_size']}")

    print("\n## Agreement of one batch run with the python-control run (10 s, Table 1)\n")
    print("| loop | reference | step | max abs err theta (rad) | tau (N m) | w_tip (m) "
          "| settling time (s) | IAE (rel) |")
    print("|---|---|---|---|---|---|---|---|")
    for name, what, step, e, ts, iae in agreement(link, resp):
        print(f"| {name} | {what} | {1e3 * step:g} ms | {e['theta']:.1e} | {e['tau']:.1e} | "
              f"{e['w_tip']:.1e} | {ts:.1e} | {iae:.1e} |")

    vec, scal, sk, err = fuzzy_eval()
    print("\n## Fuzzy block, per evaluation\n")
    print("| closed form, vectorized (1e6) | closed form, scalar call | scikit-fuzzy | ratio "
          "(vectorized) | ratio (scalar) | max abs diff |")
    print("|---|---|---|---|---|---|")
    print(f"| {vec * 1e9:.1f} ns | {scal * 1e6:.2f} us | {sk * 1e3:.2f} ms | {sk / vec:.0f}x | "
          f"{sk / scal:.0f}x | {err:.1e} |")

    wall, inner = compare_wall()
    print("\n## `flexctl compare` (default arguments, subprocess)\n")
    print(f"wall time {wall:.1f} s (including interpreter start and imports); the command says: "
          f"'{inner}'")

    runs, chunks, swall, me, kids, nbytes = sweep_memory()
    print("\n## Memory of a 10 000-run sweep (PD only, 10 payloads x 10 EI x 100 kp, chunk 1000, "
          "2 workers)\n")
    print(f"{runs} runs in {chunks} chunks, {swall:.1f} s; peak RSS (VmHWM): main process {me:.0f} MB "
          f"(~140 MB of it is numpy/scipy/control/matplotlib imports); largest worker (ru_maxrss, "
          f"forked from it) {kids:.0f} MB; metrics table {nbytes / 2**20:.1f} MB. Holding every "
          f"series (17 outputs x 2001 samples) would take {runs * 17 * 2001 * 8 / 2**30:.1f} GB.")


if __name__ == "__main__":
    main()
