"""flexctl.rig.codegen: the exported C99 controllers against the Python sampled controllers.

The reference is the Python sampled controller of flexctl.sampled_hybrid_loop / fuzzy_loop,
stepped against the sampled plant (and, first, checked against python-control's own simulation
of the loop). The exported C is compiled with the system compiler in strict C99 and loaded with
ctypes; run in closed loop with the same plant it must give the same torque to 1e-12 N m over a
10 s step, per controller, and the float build stays within FLOAT_TOL of the peak torque.
"""

import math
import re
import subprocess

import numpy as np
import pytest

import flexctl
from flexctl import TABLE1
from flexctl.controllers.hybrid import augmented_pd, pi_smc
from flexctl.loops import fuzzy_loop, hybrid_loop, sampled_hybrid_loop
from flexctl.rig.codegen import (
    C_LAWS,
    CFLAGS,
    CController,
    HybridSpec,
    controller_spec,
    export_c,
    find_c_compiler,
    run_closed_loop,
)

CC = find_c_compiler()
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler (cc, gcc, clang or $CC) on this machine")
#: Float build: largest |tau_float - tau_python| over a 10 s closed-loop step, as a fraction of the
#: peak |tau|. Measured 1.5e-7 (hybrid laws, PD) and 1.2e-4 (fuzzy: its hub PI amplifies the float
#: rounding of theta by K_p/T = 4e6 in the error-rate input).
FLOAT_TOL = 5e-4
TF = 10.0

LINK = flexctl.FlexibleLink(TABLE1, 1)
CONTROLLERS = [*flexctl.SMC_LAWS, "pd-only", "fuzzy"]


def _loop(name, link=LINK):
    if name == "fuzzy":
        return fuzzy_loop(link)
    if name == "pd-only":
        return sampled_hybrid_loop(link, smc=None)
    return sampled_hybrid_loop(link, smc=pi_smc(link, law=name))


@pytest.fixture(scope="module")
def python_runs():
    return {}


def _python_run(cache, name):
    if name not in cache:
        loop = _loop(name)
        cache[name] = (loop, run_closed_loop(loop, tf=TF))
    return cache[name]


def test_the_python_reference_is_the_loop_python_control_simulates():
    # run_closed_loop's Python path steps the loop's own blocks as the interconnect does
    for name in ("zero-offset", "fuzzy"):
        loop = _loop(name)
        ref = flexctl.simulate(loop, tf=1.0)
        mine = run_closed_loop(loop, tf=1.0)
        np.testing.assert_array_equal(mine.time, ref.time)
        for s in ("tau", "theta", "w_tip"):
            np.testing.assert_allclose(mine.outputs[s], ref.outputs[ref.output_labels.index(s)],
                                       rtol=0, atol=1e-12)


@needs_cc
@pytest.mark.parametrize("name", CONTROLLERS)
def test_exported_c_equals_the_python_sampled_controller_in_closed_loop(name, python_runs, tmp_path):
    loop, py = _python_run(python_runs, name)
    code = export_c(loop, out_dir=tmp_path)
    assert [p.name for p in code.paths] == [code.header_name, code.source_name]
    c = CController(code, tmp_path / "double")
    assert c.command[1:1 + len(CFLAGS)] == list(CFLAGS)
    run = run_closed_loop(loop, c, tf=TF)
    dtau = np.max(np.abs(run.outputs["tau"] - py.outputs["tau"]))
    assert dtau <= 1e-12, dtau
    assert np.max(np.abs(run.outputs["u_f"] - py.outputs["u_f"])) <= 1e-12
    assert np.max(np.abs(run.outputs["theta"] - py.outputs["theta"])) <= 1e-12
    peak = np.max(np.abs(py.outputs["tau"]))
    assert peak > 1.0 and run.time[-1] == pytest.approx(TF)          # a real 10 s step
    # the float build, same closed loop
    cf = CController(code, tmp_path / "float", precision="float")
    runf = run_closed_loop(loop, cf, tf=TF)
    assert np.max(np.abs(runf.outputs["tau"] - py.outputs["tau"])) <= FLOAT_TOL * peak


@needs_cc
def test_two_modes_linear_pd_and_reference_derivatives(tmp_path):
    link = flexctl.FlexibleLink(TABLE1, 2)
    pd = augmented_pd(link, kp=4.0, kd=4.5, reference_derivatives=True)
    loops = {"two-mode zero-offset": sampled_hybrid_loop(link, pd=pd, smc=pi_smc(link)),
             "linear PD": sampled_hybrid_loop(link, pd=augmented_pd(link, nonlinear=False), smc=None,
                                              plant="linear"),
             "paper_link": sampled_hybrid_loop(flexctl.paper_link(), smc=pi_smc(flexctl.paper_link()))}
    for i, (what, loop) in enumerate(loops.items()):
        py = run_closed_loop(loop, tf=3.0)
        c = CController(export_c(loop, prefix=f"ctl{i}"), tmp_path / str(i))
        run = run_closed_loop(loop, c, tf=3.0)
        assert np.max(np.abs(run.outputs["tau"] - py.outputs["tau"])) <= 1e-12, what
    assert [k for k, _ in export_c(loops["two-mode zero-offset"]).measurements] == [
        "theta_ref", "theta_ref_dot", "theta_ref_ddot", "theta", "theta_dot", "delta", "delta_dot"]
    assert [k for k, _ in export_c(loops["linear PD"]).measurements] == ["theta_ref", "theta", "theta_dot"]


def _hand_law(law, sigma, integral, ki, ks, s):
    """rho of the laws, written here from their definitions (not from flexctl)."""
    sat = np.sign(sigma) if abs(sigma) > 1 else None
    if law == "sign":
        rho = np.sign(sigma)
    elif law == "no-integral":
        rho = sat if sat is not None else sigma
    else:
        rho = sat if sat is not None else sigma + ki * integral
        if law == "paper-saturated":
            rho = min(1.0, max(-1.0, rho))
    return -ks * s * rho


@needs_cc
@pytest.mark.parametrize("law", list(C_LAWS))
def test_every_law_of_the_table_computes_its_definition(law, tmp_path):
    # One sample from a given integral state, against the law written out by hand; this covers
    # the laws pi_smc does not offer yet ("paper-saturated", "no-integral").
    spec = controller_spec(sampled_hybrid_loop(LINK, smc=pi_smc(LINK, law="paper")))
    row = C_LAWS[law]
    spec = HybridSpec(**{**spec.__dict__, "law": law, "ki": 0.0 if law == "no-integral" else spec.ki,
                         "leak": 50.0 if row.leak == "washout" else 0.0})
    c = CController(export_c(spec, prefix="law"), tmp_path)
    rng = np.random.default_rng(0)
    s = float(spec.coupling_sign[0])
    for _ in range(50):
        c.reset()
        integral = float(rng.normal(0, 0.2))
        if row.integral:
            c.state.integral[0] = integral
        th, thd, d, dd = rng.normal(0, [1.0, 1.0, 0.02, 0.2])
        tau = c.step(theta_ref=1.0, theta=th, theta_dot=thd, delta=[d], delta_dot=[dd])
        sigma = (spec.lam * d + dd) / spec.phi
        u_f = _hand_law(law, sigma, integral, spec.ki, spec.ks, s)
        m = spec.m00 + spec.G[0][0] * d * d
        u_r = m * (spec.kd * -thd + spec.kp * (1.0 - th)) + 2 * thd * spec.G[0][0] * d * dd
        assert c.u_f == pytest.approx(u_f, rel=1e-12, abs=1e-12)
        assert tau == pytest.approx(u_r + u_f, rel=1e-12, abs=1e-12)
        if row.integral:        # the integral advanced by the exact solution of its held ODE
            lam = -spec.leak if abs(sigma) < 1 else -1.0 / spec.reset_time
            forcing = sigma if abs(sigma) < 1 else 0.0
            if lam == 0.0:
                exact = integral + forcing * spec.dt
            else:
                exact = (integral + forcing / lam) * math.exp(lam * spec.dt) - forcing / lam
            # RK4 at |lambda h| = 0.5 on the reset decay (2 substeps of 0.5 ms, eps = 1 ms) is
            # within 8e-4 of the exponential; inside the layer (|lambda h| = 0.025) within 1e-10
            assert c.state.integral[0] == pytest.approx(exact, rel=1e-3, abs=1e-12)


@needs_cc
def test_the_sources_are_portable_c99(tmp_path):
    for name in CONTROLLERS:
        code = export_c(_loop(name), out_dir=tmp_path / name)
        src = code.source + code.header
        assert not re.search(r"\b(malloc|calloc|realloc|free|printf|static\s+real\s+\w+\s*\[)\b", src)
        calls = set(re.findall(r"\b([a-z_]\w*)\s*\(", code.source))
        libm = {"sqrt", "exp", "sin", "cos", "pow", "fmin", "fmax", "floor", "ceil", "log", "tanh"}
        assert not calls & libm, calls & libm
        assert "fabs(" in code.source or name == "pd-only"
        for flag in ("0", "1"):
            r = subprocess.run([CC, *CFLAGS, f"-D{code.prefix.upper()}_USE_FLOAT={flag}", "-c",
                                str(code.paths[1]), "-o", str(tmp_path / name / f"o{flag}.o")],
                               capture_output=True, text=True)
            assert r.returncode == 0, r.stderr
        assert "Design:" in code.header and code.spec.design[:20] in code.header
        assert code.sizes[code.header_name] == code.paths[0].stat().st_size


def test_spec_from_loops_and_errors():
    sampled = sampled_hybrid_loop(LINK, smc=pi_smc(LINK, law="paper"), dt=2e-3)
    spec = controller_spec(sampled)
    assert spec.dt == 2e-3 and spec.law == "paper" and spec.leak == 0.0
    assert spec.substeps == sampled.spec.substeps["smc"]
    # a continuous hybrid_loop exported at dt is the sampled loop at dt
    cont = controller_spec(hybrid_loop(LINK, smc=pi_smc(LINK, law="paper")), dt=2e-3)
    assert cont == spec
    assert export_c(cont).source == export_c(sampled).source
    fz = controller_spec(fuzzy_loop(LINK))
    assert fz.hub == flexctl.PAPER_FUZZY.hub and fz.vib == flexctl.PAPER_FUZZY.vib
    assert fz.vib_sign == -1.0
    with pytest.raises(ValueError, match="dt is required"):
        controller_spec(hybrid_loop(LINK))
    with pytest.raises(ValueError, match="differs from the loop's sample period"):
        export_c(sampled, dt=1e-3)
    with pytest.raises(ValueError, match="prefix must be a C identifier"):
        export_c(sampled, prefix="2fast")
    with pytest.raises(ValueError, match="prefix must be a C identifier"):
        export_c(sampled, prefix="float")
    with pytest.raises(ValueError, match="precision must be one of"):
        export_c(sampled, precision="half")
    with pytest.raises(TypeError, match="loop_or_spec must be"):
        export_c("hybrid")
    with pytest.raises(TypeError, match="must be made by flexctl.sampled_hybrid_loop"):
        export_c(LINK.linear())
    with pytest.raises(ValueError, match="law must be one of"):
        HybridSpec(**{**spec.__dict__, "law": "bang-bang"})


@needs_cc
def test_cli_export_writes_compilable_files(tmp_path, capsys):
    from flexctl.cli import main

    out = tmp_path / "board"
    assert main(["export", "--law", "sign", "--out", str(out), "--prefix", "arm", "--float"]) == 0
    text = capsys.readouterr().out
    assert "arm.h" in text and "arm.c" in text and "float arithmetic" in text
    h, c = out / "arm.h", out / "arm.c"
    assert "#define ARM_USE_FLOAT 1" in h.read_text()
    assert "law 'sign'" in h.read_text()
    r = subprocess.run([CC, *CFLAGS, "-c", str(c), "-o", str(tmp_path / "arm.o")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert main(["export", "--controller", "fuzzy", "--dt", "0.002", "--out", str(out)]) == 0
    assert "#define FLEXCTL_FUZZY_DT 0.002" in (out / "flexctl_fuzzy.h").read_text()


@pytest.mark.parametrize("argv", [
    ["export", "--dt", "0"],
    ["export", "--law", "bang-bang"],
    ["export", "--controller", "fuzzy", "--kp", "3"],
    ["export", "--prefix", "1x"],
    ["export", "--params", "/nonexistent.toml"],
])
def test_cli_export_bad_input_exits_2_with_one_line(argv, capsys, tmp_path):
    from conftest import assert_cli_fails_with_one_line

    assert_cli_fails_with_one_line(argv + ["--out", str(tmp_path)], capsys)


def test_public_names():
    for name in ("export_c", "CController", "run_closed_loop", "ExportedC"):
        assert name in flexctl.__all__ and hasattr(flexctl, name)
