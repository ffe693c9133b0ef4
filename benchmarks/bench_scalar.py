"""The plain-float engine against the numpy engine on the loops ``flexctl compare`` runs.

Wall time of one simulate_batch call of B runs (10 s, ``outputs="all"``, as compare asks) for
``engine="numpy"`` and ``engine="scalar"``, medians of 3 in the same process, on Table 1's
link: the per-run times behind :data:`flexctl.sim.batch.SCALAR_AUTO_MAX_RUNS` (the largest B
at which ``engine="auto"`` takes the plain-float engine).

    python benchmarks/bench_scalar.py [--sizes 1 2 4 8 16] [--tf 10]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench import timed_median  # noqa: E402

from flexctl import TABLE1, FlexibleLink, simulate_batch

#: compare's loop structures: name -> simulate_batch keywords.
CASES = {
    "pd": {"loop": "pd"},
    "PI laws": {"loop": "hybrid", "law": ("paper", "paper-saturated", "no-integral", "zero-offset")},
    "sign": {"loop": "hybrid", "law": "sign"},
    "modal": {"loop": "hybrid", "law": "paper", "actuation": "modal"},
    "fuzzy": {"loop": "fuzzy"},
}


def _call(case, B, engine, link, tf):
    kw = dict(CASES[case])
    if isinstance(kw.get("law"), tuple):
        kw["law"] = [kw["law"][b % len(kw["law"])] for b in range(B)]
    params = {"reference": np.linspace(0.9, 1.1, B)} if B > 1 else None
    return lambda: simulate_batch(params=params, link=link, tf=tf, outputs="all", engine=engine, **kw)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 2, 4, 8, 16])
    ap.add_argument("--tf", type=float, default=10.0)
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    link = FlexibleLink(TABLE1, 1)
    print(f"{'loop':>8} {'B':>4} {'numpy (s)':>10} {'scalar (s)':>11} {'scalar/run (s)':>15}")
    for case in args.cases:
        for B in args.sizes:
            t = {e: timed_median(_call(case, B, e, link, args.tf), args.repeat) for e in ("numpy", "scalar")}
            print(f"{case:>8} {B:>4} {t['numpy']:>10.3f} {t['scalar']:>11.3f} {t['scalar'] / B:>15.3f}",
                  flush=True)


if __name__ == "__main__":
    main()
