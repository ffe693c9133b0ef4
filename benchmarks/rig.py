"""From model to rig, measured: ``python benchmarks/rig.py``.

Prints, from one run on this machine:

1. the identification table of :func:`flexctl.fit_link` for three synthetic links (truth,
   estimate, standard error, error %, z = error / standard error): each link is simulated in
   closed loop by a digital controller designed on Table 1 (1 ms, torque held), measured by a
   4096-line quadrature encoder (quantized θ) and a tip sensor with white noise, and fitted
   starting from Table 1;
2. the largest |τ_C − τ_Python| of the exported C controllers (double and float builds)
   against the Python sampled controllers over a 10 s closed-loop step, per controller;
3. the sizes of the exported files.

Single-threaded BLAS (tiny matrices): set before numpy is imported.
"""

from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import math  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

import flexctl  # noqa: E402
from flexctl import TABLE1  # noqa: E402
from flexctl.controllers.hybrid import pi_smc  # noqa: E402
from flexctl.loops import fuzzy_loop, sampled_hybrid_loop  # noqa: E402
from flexctl.rig.codegen import CController, export_c, find_c_compiler, run_closed_loop  # noqa: E402
from flexctl.rig.identify import RigRecord, fit_link  # noqa: E402

ENCODER_STEP = 2 * math.pi / (4 * 4096)     # rad
T1 = TABLE1


def links():
    """(name, truth, n_modes, controller of the experiment, record length s, tip noise m)."""
    return [
        ("A: soft beam, heavy payload", T1.replace(EI=0.9 * T1.EI, payload_mass=0.25,
                                                    damping=1.5 * T1.damping), 1, "fuzzy", 3.0, 1e-4),
        ("B: stiff beam, light payload, low damping",
         T1.replace(EI=1.15 * T1.EI, payload_mass=0.10, damping=0.5 * T1.damping), 1, "hybrid", 3.0, 1e-4),
        ("C: two modes, 0.5 kg payload", T1.replace(EI=0.8 * T1.EI, payload_mass=0.5,
                                                     damping=2.0 * T1.damping), 2, "pd", 4.0, 2e-4),
    ]


def record_of(truth, n_modes, controller, tf, noise, seed):
    """A step of a digital controller designed on Table 1, on the true link, measured."""
    model = flexctl.FlexibleLink(T1, n_modes)
    plant = flexctl.FlexibleLink(truth, n_modes)
    if controller == "fuzzy":
        loop = fuzzy_loop(plant, *flexctl.PAPER_FUZZY.blocks())
    else:
        from flexctl.controllers.hybrid import augmented_pd
        smc = pi_smc(model) if controller == "hybrid" else None
        loop = sampled_hybrid_loop(plant, pd=augmented_pd(model), smc=smc)
    run = run_closed_loop(loop, tf=tf)
    rec = RigRecord(run.time, {k: run.outputs[k] for k in ("tau", "theta", "w_tip")})
    return rec.with_noise({"w_tip": noise}, quantization={"theta": ENCODER_STEP}, seed=seed)


def identification_table():
    rows = []
    for i, (name, truth, n, ctl, tf, noise) in enumerate(links()):
        rec = record_of(truth, n, ctl, tf, noise, seed=100 + i)
        t0 = time.perf_counter()
        fit = fit_link(rec, T1, free=("EI", "damping", "payload_mass"), n_modes=n)
        wall = time.perf_counter() - t0
        print(f"\n{name}: {len(rec)} samples of a 1 rad step ({ctl} controller designed on Table 1),"
              f" encoder q = {ENCODER_STEP:.3g} rad, tip noise {noise * 1e3:g} mm; fit {wall:.1f} s,"
              f" {fit.nfev} evaluations")
        print(f"  {'parameter':13s} {'truth':>10s} {'estimate':>11s} {'std. error':>11s} "
              f"{'error %':>8s} {'z':>6s}")
        for r in fit.table(truth):
            print(f"  {r['parameter']:13s} {r['truth']:10.5g} {r['estimate']:11.6g} {r['se']:11.3g} "
                  f"{r['error_pct']:8.3f} {r['z']:6.2f}")
            rows.append({"link": name, **r})
        print("  residual RMS: " + ", ".join(f"{c} {v:.3g}" for c, v in fit.residual_rms.items()))
    return rows


def c_versus_python():
    if find_c_compiler() is None:
        print("\nno C compiler: C comparison skipped")
        return
    link = flexctl.FlexibleLink(T1, 1)
    loops = {law: sampled_hybrid_loop(link, smc=pi_smc(link, law=law)) for law in flexctl.SMC_LAWS}
    loops["PD only"] = sampled_hybrid_loop(link, smc=None)
    loops["fuzzy (PI+D)^2"] = fuzzy_loop(link)
    print("\nExported C vs the Python sampled controller, 1 rad step, 10 s closed loop, Table 1, 1 ms")
    print(f"  {'controller':16s} {'max |dtau| double':>18s} {'max |dtau| float':>17s} "
          f"{'peak |tau|':>11s} {'.h bytes':>9s} {'.c bytes':>9s}")
    with tempfile.TemporaryDirectory() as tmp:
        for name, loop in loops.items():
            py = run_closed_loop(loop, tf=10.0)
            code = export_c(loop, out_dir=Path(tmp) / name.replace(" ", "_"))
            d = []
            for prec in ("double", "float"):
                c = CController(code, Path(tmp) / f"{name}_{prec}".replace(" ", "_"), precision=prec)
                run = run_closed_loop(loop, c, tf=10.0)
                d.append(float(np.max(np.abs(run.outputs["tau"] - py.outputs["tau"]))))
            s = code.sizes
            print(f"  {name:16s} {d[0]:18.3g} {d[1]:17.3g} {np.max(np.abs(py.outputs['tau'])):11.3f} "
                  f"{s[code.header_name]:9d} {s[code.source_name]:9d}")


if __name__ == "__main__":
    t0 = time.perf_counter()
    identification_table()
    c_versus_python()
    print(f"\ntotal {time.perf_counter() - t0:.1f} s")
