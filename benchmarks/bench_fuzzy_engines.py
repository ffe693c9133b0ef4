"""Per-trajectory time of the fuzzy (PI+D)² batch (issue 13's bench), both engines.

``simulate_batch("fuzzy", params, tf=10.0, outputs=(), engine=...)``: the whole call (front end,
kernel, metrics) divided by B, median of ``--repeat`` calls, with the bench parameters
``reference ~ U(0.5, 1.5)``, ``hub_kupi = 1.466321256e-05 · U(0.8, 1.2)``. Issue 13's goal with
numba: ≤ 0.5 ms per trajectory at B = 10 000. On a shared machine compare runs made together
(absolute times move).

    python benchmarks/bench_fuzzy_engines.py [--sizes 100 10000] [--engines numba numpy] [--repeat 3]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from flexctl import simulate_batch
from flexctl.sim.batch import _numba_available


def bench_params(B, seed=0):
    """The bench's parameter table for B runs."""
    rng = np.random.default_rng(seed)
    return {"reference": rng.uniform(0.5, 1.5, B), "hub_kupi": 1.466321256e-05 * rng.uniform(0.8, 1.2, B)}


def per_trajectory(engine, B, tf=10.0, repeat=3):
    """Median over ``repeat`` calls of the wall time per trajectory, s, and the last result."""
    p = bench_params(B)
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = simulate_batch("fuzzy", p, tf=tf, outputs=(), engine=engine)
        times.append((time.perf_counter() - t0) / B)
    return statistics.median(times), res


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[100, 10000])
    ap.add_argument("--engines", nargs="+", default=["numba", "numpy"])
    ap.add_argument("--tf", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    engines = [e for e in args.engines if e != "numba" or _numba_available()]
    print("| engine | B | ms per trajectory | goal |")
    print("|---|---|---|---|")
    for engine in engines:
        simulate_batch("fuzzy", bench_params(4), tf=0.1, outputs=(), engine=engine)     # compile, import
        for B in args.sizes:
            t, res = per_trajectory(engine, B, args.tf, args.repeat)
            assert res.info["engine"] == engine
            goal = "≤ 0.5 ms (numba, B = 10 000)" if engine == "numba" and B == 10000 else ""
            print(f"| {engine} | {B} | {t * 1e3:.3f} | {goal} |", flush=True)


if __name__ == "__main__":
    main()
