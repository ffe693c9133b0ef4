"""Milliseconds per 10 s trajectory of issue 13's continuous rows, both engines, one process.

The rows of ``benchmarks/bench.py`` (``simulate_batch(loop, params, law=..., tf=10.0,
outputs=())``, params ``reference`` ~ U(0.5, 1.5) and ``kp`` ~ U(4, 6); the 400-plant row over
``link_payload_mass`` × ``link_EI`` on a 20 × 20 grid), timed as the whole call (front end,
kernel, metrics) / B, the median of ``--reps`` calls after an untimed warm-up call; beside the
wall time, the process's CPU time (on a shared machine with more runnable processes than cores
the wall time also counts the waits for a core).

    python benchmarks/bench_continuous_rows.py [--B 10000] [--reps 3] [--engines numpy numba]
"""

from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench import LOOPS, PLANTS_ROW, batch_params, plant_params  # noqa: E402

import flexctl  # noqa: E402

ROWS = [name for name in LOOPS if LOOPS[name][0] != "fuzzy"] + [PLANTS_ROW]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--B", type=int, default=10000)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--engines", nargs="+", default=["numpy", "numba"])
    ap.add_argument("--rows", nargs="+", type=int, default=list(range(len(ROWS))),
                    help="indices into the rows: " + ", ".join(f"{i} {r}" for i, r in enumerate(ROWS)))
    args = ap.parse_args()
    link = flexctl.FlexibleLink(flexctl.TABLE1, 1)
    print(f"B = {args.B}, tf = 10 s, outputs=(), ms per trajectory (median of {args.reps})")
    for engine in args.engines:
        for i in args.rows:
            name = ROWS[i]
            loop, law = LOOPS.get(name, ("hybrid", "zero-offset"))
            if name == PLANTS_ROW:
                params, _ = plant_params(link, args.B)
            else:
                params = batch_params(loop, args.B, np.random.default_rng(0))
            flexctl.simulate_batch(loop, None, law=law, link=link, tf=0.1, outputs=(), engine=engine)
            runs, cpu = [], []
            for _ in range(args.reps):
                t0, c0 = time.perf_counter(), time.process_time()
                res = flexctl.simulate_batch(loop, params, law=law, link=link, tf=10.0, outputs=(),
                                             engine=engine)
                runs.append(time.perf_counter() - t0)
                cpu.append(time.process_time() - c0)
            per = [r / len(res) * 1e3 for r in runs]
            print(f"  {engine:6s} {name:34s} wall {statistics.median(per):7.3f} ms/traj "
                  f"(runs {', '.join(f'{p:.3f}' for p in per)}), CPU "
                  f"{statistics.median(cpu) / len(res) * 1e3:7.3f} ms/traj", flush=True)


if __name__ == "__main__":
    main()
