"""Per-trajectory time of the continuous batch engines, ratios against a baseline in the same process.

Baseline ("before"): the numpy engine with classical RK4 (``solver="fixed-step"``: the PI laws at
h <= reset_time = 1 ms, as before the switching-aware integrator). Against it: the numpy engine
with the switching-aware RK4 (the PI laws' new default) and the numba engine (when installed).
Also one python-control run per loop (``simulate``), the reference. Medians of 3, 10 s runs.

    python benchmarks/bench_continuous_engines.py [--sizes 1 100 10000] [--tf 10]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench import timed_median  # noqa: E402

from flexctl import TABLE1, FlexibleLink, hybrid_loop, pi_smc, simulate, simulate_batch
from flexctl.sim.batch import _numba_available

CASES = {"pd": ("pd", "zero-offset"), "zero-offset": ("hybrid", "zero-offset"),
         "paper": ("hybrid", "paper"), "sign": ("hybrid", "sign")}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 100, 10000])
    ap.add_argument("--tf", type=float, default=10.0)
    ap.add_argument("--cases", nargs="+", default=list(CASES))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--repeat-large", type=int, default=None,
                    help="repeats for B >= 10000 (default: --repeat)")
    args = ap.parse_args()
    link = FlexibleLink(TABLE1, 1)
    numba = _numba_available()
    if numba:      # compile / load the cached kernels outside the timings
        for case in args.cases:
            loop, law = CASES[case]
            simulate_batch(loop, {"reference": [1.0, 0.5]}, law=law, link=link, tf=0.1, engine="numba")
    print(f"tf = {args.tf:g} s, per trajectory [ms], medians of {args.repeat}; numba installed: {numba}")
    for case in args.cases:
        loop, law = CASES[case]
        smc = None if loop == "pd" else pi_smc(link, law=law)
        pc = timed_median(lambda smc=smc: simulate(hybrid_loop(link, smc=smc), tf=args.tf), 1)
        print(f"\n{case}: python-control simulate (one run) {pc * 1e3:.0f} ms")
        for B in args.sizes:
            ref = np.linspace(0.5, 1.5, B)
            row = {}
            rep = args.repeat if B < 10000 or args.repeat_large is None else args.repeat_large

            def run(engine, solver=None, ref=ref, loop=loop, law=law):
                return simulate_batch(loop, {"reference": ref}, law=law, link=link, tf=args.tf,
                                      engine=engine, solver=solver, outputs=())

            row["before (numpy, RK4)"] = timed_median(lambda: run("numpy", "fixed-step"), rep) / B
            if law != "sign" and loop == "hybrid":
                row["numpy, switching"] = timed_median(lambda: run("numpy"), rep) / B
            if numba:
                if law != "sign" and loop == "hybrid":
                    row["numba, RK4"] = timed_median(lambda: run("numba", "fixed-step"), rep) / B
                    row["numba, switching"] = timed_median(lambda: run("numba"), rep) / B
                else:
                    row["numba"] = timed_median(lambda: run("numba"), rep) / B
            base = row["before (numpy, RK4)"]
            cells = "  ".join(f"{k} {v * 1e3:.3f} ({base / v:.1f}x, {pc / v:.0f}x pc)"
                              for k, v in row.items())
            print(f"  B = {B:>6}: {cells}")


if __name__ == "__main__":
    main()
