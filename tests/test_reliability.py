"""Issue 14: bounded work, true divergence only, sweeps that lose nothing, a CLI without tracebacks.

Independent truths used here:

* the cases of the issue that used to hang end, each in its own Python
  process killed after 10 s, with a clear error naming the parameter;
* python-control's own integration (implicit Radau, tight tolerances) and the
  closed loop's linearized poles for the stiff runs that simulate_batch used
  to flag as diverged (damping = 1e4, kd × 1e4);
* an uninterrupted sweep's CSV for the interrupted-and-resumed one (byte for
  byte), and simulate_batch of the valid points for a sweep with a failing one.
"""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import control as ct
import numpy as np
import pytest

import flexctl
from flexctl import (
    TABLE1,
    FlexibleLink,
    augmented_pd,
    hybrid_loop,
    resume_sweep,
    simulate,
    simulate_batch,
    sweep,
)
from flexctl.cli import main
from flexctl.studies.sweeps import CSV_NAME, MANIFEST_NAME, SweepInterrupted

ROOT = Path(__file__).resolve().parent.parent
ENV = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""),
       "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MPLBACKEND": "Agg"}

# ------------------------------------------------------------------ the hangs of the issue
_PRE = ("import flexctl\nfrom flexctl import *\nlink = FlexibleLink(TABLE1, 1)\n"
        "try:\n    {code}\n    print('NO ERROR')\n"
        "except Exception as e:\n"
        # the input checks raise UserInputError, a ValueError: named by its built-in class
        "    kind = type(e).__name__ if type(e).__module__ != 'flexctl._validate' else "
        "next(c.__name__ for c in type(e).__mro__ if c.__module__ == 'builtins')\n"
        "    print(kind + ': ' + str(e))\n")

HANGS = {
    "simulate step=1e-300": ("simulate(hybrid_loop(link, smc=pi_smc(link, law='sign')), step=1e-300)",
                             "ValueError: step"),
    "simulate_batch step=1e-300": ("simulate_batch('hybrid', step=1e-300)", "ValueError: step"),
    "fuzzy_loop dt=1e300": ("fuzzy_loop(link, dt=1e300)", "ValueError: dt"),
    "batch with a very light beam (fast modes)": (
        "simulate_batch('hybrid', link=FlexibleLink(TABLE1.replace(rho=1e-30, payload_mass=0.0, "
        "payload_inertia=0.0), 1))", "ValueError: step"),
    "link rho=1e-300": ("FlexibleLink(TABLE1.replace(rho=1e-300))", "ValueError: rho"),
    "simulate reference=1e30": ("simulate(hybrid_loop(link), reference=1e30)", "ValueError: reference"),
    "simulate kp x 1e4": ("simulate(hybrid_loop(link, pd=augmented_pd(link, kp=5e4)))",
                          "SimulationError: "),
    "simulate ks x 1e4": ("simulate(hybrid_loop(link, smc=pi_smc(link, ks=4e4)))", "SimulationError: "),
    "simulate reference=90": ("simulate(hybrid_loop(link), reference=90.0)", "SimulationError: "),
    "simulate tf=1e300": ("simulate(hybrid_loop(link), tf=1e300)", "ValueError: tf"),
    "discrete simulate tf=1e-300": ("simulate(fuzzy_loop(link), tf=1e-300)", "ValueError: tf"),
}


@pytest.mark.parametrize("name", list(HANGS))
def test_former_hangs_end_within_10_s_with_a_clear_error(name):
    code, expected = HANGS[name]
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-c", _PRE.format(code=code)], capture_output=True, text=True,
                       timeout=10, env=ENV, cwd=ROOT)
    assert time.perf_counter() - t0 < 10
    out = r.stdout.strip().splitlines()[-1]
    assert r.returncode == 0 and out.startswith(expected), (out, r.stderr[-500:])


def test_simulation_errors_name_the_signal_time_and_value():
    link = FlexibleLink(TABLE1, 1)
    with pytest.raises(flexctl.SimulationError,
                       match=r"diverged at t = [0-9.e+-]+ s: link_\w+ = -?[0-9.e+-]+ exceeds max_state"):
        simulate(hybrid_loop(link), reference=90.0)


# ------------------------------------------------------------------ no false divergence
STIFF = {
    "damping=1e4": (FlexibleLink(TABLE1.replace(damping=1e4), 1), {}),
    "kd x 1e4": (FlexibleLink(TABLE1, 1), {"kd": 5e4}),
}


@pytest.mark.parametrize("case", list(STIFF))
@pytest.mark.parametrize("loop", ["pd", "hybrid"])
def test_stiff_but_stable_runs_are_not_diverged_and_agree_with_python_control(case, loop):
    link, params = STIFF[case]
    tf = 0.3
    res = simulate_batch(loop, params or None, link=link, tf=tf, outputs="all")
    assert not res.diverged.any()
    pd = augmented_pd(link, **params)
    ref = hybrid_loop(link, pd=pd, smc=None) if loop == "pd" else hybrid_loop(link, pd=pd)
    # stable: every pole of python-control's linearization of the loop in the left half-plane
    lin = ct.linearize(ref, np.zeros(ref.nstates), [0.0])
    assert np.all(lin.poles().real < 0)
    r = simulate(ref, tf=tf, method="Radau", rtol=1e-9, atol=1e-11)
    for s, tol in (("theta", 1e-8), ("w_tip", 1e-8), ("tau", 1e-6)):
        y = r.outputs[r.output_labels.index(s)]
        assert np.max(np.abs(res.outputs[s][0] - y)) < tol, s
    assert np.all(np.isfinite([res.metrics[k][0] for k in ("iae", "overshoot", "peak_torque")]))


def test_step_rule_is_unchanged_where_the_undamped_rule_was_right():
    # Table 1 with its own gains: the PI laws under classical RK4 keep the 1 ms reset bound (the
    # switching-aware default takes 2.5 ms, tests/test_switching.py), the PD the 5 ms output step.
    assert simulate_batch("hybrid", tf=0.1, solver="fixed-step").info["step"] == pytest.approx(1e-3)
    assert simulate_batch("hybrid", tf=0.1).info["step"] == pytest.approx(2.5e-3)
    assert simulate_batch("pd", tf=0.1).info["step"] == pytest.approx(5e-3)
    assert simulate_batch("hybrid", law="sign", tf=0.1).info["step"] == pytest.approx(5e-3)
    # ... and follows the fastest closed-loop eigenvalue where that is faster: |lambda| h <= 0.5
    link = FlexibleLink(TABLE1, 1)
    res = simulate_batch("pd", {"kd": 5e4}, tf=0.01)
    loop = hybrid_loop(link, pd=augmented_pd(link, kd=5e4, nonlinear=False), smc=None, plant="linear")
    rate = np.max(np.abs(ct.linearize(loop, np.zeros(loop.nstates), [0.0]).poles()))
    assert res.info["step"] <= 0.5 / rate * (1 + 1e-9)
    assert res.info["step"] > 0.25 / rate


# ------------------------------------------------------------------ sweeps
def _run_cli(args, **kw):
    return subprocess.run([sys.executable, "-m", "flexctl.cli", *args], capture_output=True, text=True,
                          env=ENV, cwd=ROOT, **kw)


SWEEP_ARGS = ["sweep", "--controller", "hybrid", "--payload", "0:0.5:24", "--chunk", "2", "--tf", "2",
              "--workers", "2", "--quiet"]


def test_sigint_halfway_then_resume_gives_the_uninterrupted_csv(tmp_path):
    full = tmp_path / "full"
    r = _run_cli([*SWEEP_ARGS, "--out", str(full)], timeout=600)
    assert r.returncode == 0, r.stderr

    part = tmp_path / "part"
    p = subprocess.Popen([sys.executable, "-m", "flexctl.cli", *SWEEP_ARGS, "--out", str(part)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV, cwd=ROOT,
                         start_new_session=True)   # its own process group, like a terminal's Ctrl-C
    t0 = time.time()
    done = 0
    while time.time() - t0 < 300:
        try:
            done = len(json.loads((part / MANIFEST_NAME).read_text())["done"])
        except (OSError, ValueError, KeyError):
            pass
        if done >= 4 or p.poll() is not None:
            break
        time.sleep(0.1)
    assert p.poll() is None, "the sweep ended before it could be interrupted"
    os.killpg(p.pid, signal.SIGINT)                 # SIGINT to the sweep and its workers
    out, err = p.communicate(timeout=60)
    assert p.returncode == 130
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert "interrupted: kept" in lines[0] and f"--resume {part}" in lines[0]
    m = json.loads((part / MANIFEST_NAME).read_text())
    assert m["status"] == "interrupted" and 4 <= len(m["done"]) < 12
    kept = list(csv.DictReader(open(part / CSV_NAME)))
    assert len(kept) == 2 * len(m["done"])          # whole chunks, nothing else
    assert os.path.getsize(part / CSV_NAME) == m["csv_bytes"]

    r = _run_cli(["sweep", "--resume", str(part), "--workers", "2", "--quiet"], timeout=600)
    assert r.returncode == 0, r.stderr
    assert (part / CSV_NAME).read_bytes() == (full / CSV_NAME).read_bytes()
    assert json.loads((part / MANIFEST_NAME).read_text())["status"] == "complete"


def test_a_failing_point_keeps_every_other_row(tmp_path):
    # payload 1e300 kg is out of range (the mass matrix would be singular); the others run
    grid = {"link_payload_mass": [0.0, 1e300, 0.2, 0.4]}
    res = sweep(grid, "pd", tf=0.5, chunk=4, workers=0, progress=False, figure=False, out=tmp_path)
    err = res.column("pd", "error")
    assert err[1].startswith("ValueError: params['link_payload_mass']") and "payload_mass" in err[1]
    assert list(err[[0, 2, 3]]) == ["", "", ""]
    ref = simulate_batch("pd", {"link_payload_mass": [0.0, 0.2, 0.4]}, tf=0.5, outputs=())
    np.testing.assert_allclose(res.column("pd", "iae")[[0, 2, 3]], ref.metrics["iae"], rtol=1e-12)
    assert np.isnan(res.column("pd", "iae")[1]) and res.info["failed"] == 1
    rows = list(csv.DictReader(open(tmp_path / CSV_NAME)))
    assert len(rows) == 4 and rows[1]["error"].startswith("ValueError") and rows[1]["iae"] == ""


def test_a_study_with_no_valid_point_is_a_usage_error():
    with pytest.raises(ValueError, match=r"params\['kp'\]"):
        sweep({"kp": [-1.0, -2.0]}, "pd", tf=0.2, workers=0, progress=False, figure=False)


def test_output_paths_are_checked_before_any_run(tmp_path):
    (tmp_path / CSV_NAME).mkdir()
    calls = []
    with pytest.raises(ValueError, match=CSV_NAME):
        sweep({"kp": [5.0, 6.0]}, "pd", tf=0.2, workers=0, out=tmp_path, figure=False,
              progress=lambda done, total: calls.append(done))
    assert calls == []
    with pytest.raises(ValueError, match="out"):
        sweep({"kp": [5.0]}, "pd", tf=0.2, workers=0, out=tmp_path / CSV_NAME / "x" / "\0",
              progress=False)


def test_an_older_sweep_is_never_taken_for_this_one(tmp_path):
    old = sweep({"kp": [3.0, 4.0, 5.0]}, "pd", tf=0.3, chunk=1, workers=0, out=tmp_path,
                save_series=True, progress=False, figure=False)
    assert len(list(tmp_path.glob("series_pd_*.npz"))) == 3
    seen = []

    def stop_after_one(done, total):
        seen.append(done)
        raise KeyboardInterrupt

    with pytest.raises(SweepInterrupted, match="kept 1 of 2 chunks") as info:
        sweep({"kp": [7.0, 8.0]}, "pd", tf=0.3, chunk=1, workers=0, out=tmp_path, progress=stop_after_one,
              figure=False)
    assert isinstance(info.value, KeyboardInterrupt)
    m = json.loads((tmp_path / MANIFEST_NAME).read_text())
    assert m["run_id"] != old.info["run_id"] and m["status"] == "interrupted"
    rows = list(csv.DictReader(open(tmp_path / CSV_NAME)))
    assert [float(r["kp"]) for r in rows] == [7.0]       # nothing of the older sweep is left
    assert list(tmp_path.glob("series_*.npz")) == [] and not (tmp_path / "sweep.png").exists()
    # an unfinished sweep is not replaced by accident ...
    with pytest.raises(ValueError, match="unfinished sweep.*--resume"):
        sweep({"kp": [9.0]}, "pd", tf=0.3, workers=0, out=tmp_path, progress=False)
    # ... it is resumed
    res = resume_sweep(tmp_path, workers=0, progress=False, figure=False)
    assert res.info["resumed"] and res.column("pd", "kp").tolist() == [7.0, 8.0]
    ref = sweep({"kp": [7.0, 8.0]}, "pd", tf=0.3, chunk=1, workers=0, progress=False, figure=False)
    np.testing.assert_array_equal(res.column("pd", "iae"), ref.column("pd", "iae"))


def test_series_files_have_an_index(tmp_path):
    res = sweep({"link_payload_mass": [0.0, 0.1, 0.2]}, "pd", tf=0.3, chunk=2, workers=0, out=tmp_path,
                save_series=True, progress=False, figure=False)
    m = json.loads((tmp_path / MANIFEST_NAME).read_text())
    assert m["series"] == {"series_pd_0.npz": {"controller": "pd", "points": [0, 2]},
                           "series_pd_1.npz": {"controller": "pd", "points": [2, 3]}}
    with np.load(tmp_path / "series_pd_1.npz") as z:
        assert z["point"].tolist() == [2] and z["theta"].shape == (1, z["time"].size)
    assert sorted(p.name for p in res.files if p.suffix == ".npz") == sorted(m["series"])


def test_a_full_disk_keeps_whole_chunks_and_names_the_file(tmp_path, monkeypatch):
    import flexctl.studies.journal as journal

    grid = {"kp": [3.0, 4.0, 5.0, 6.0]}
    ref = sweep(grid, "pd", tf=0.3, chunk=1, workers=0, out=tmp_path / "ref", progress=False, figure=False)
    writes = []

    def full_disk(fd, data):
        writes.append(len(data))
        if len(writes) == 3:                       # the third chunk: half a line, then ENOSPC
            os.write(fd, bytes(data[:len(data) // 2]))
            raise OSError(28, "No space left on device")
        return os.write(fd, data)

    monkeypatch.setattr(journal, "_os_write", full_disk)
    out = tmp_path / "full"
    with pytest.raises(OSError, match=rf"{CSV_NAME}.*No space left on device"):
        sweep(grid, "pd", tf=0.3, chunk=1, workers=0, out=out, progress=False, figure=False)
    m = json.loads((out / MANIFEST_NAME).read_text())
    assert len(m["done"]) == 2 and os.path.getsize(out / CSV_NAME) == m["csv_bytes"]
    assert len(list(csv.DictReader(open(out / CSV_NAME)))) == 2
    monkeypatch.undo()
    resume_sweep(out, workers=0, progress=False, figure=False)
    assert (out / CSV_NAME).read_bytes() == (tmp_path / "ref" / CSV_NAME).read_bytes()
    assert ref.info["failed"] == 0


def test_resume_errors_name_the_file(tmp_path):
    with pytest.raises(ValueError, match=MANIFEST_NAME):
        resume_sweep(tmp_path, workers=0)
    (tmp_path / MANIFEST_NAME).write_bytes(b"\xff\x00 not json")
    with pytest.raises(ValueError, match=MANIFEST_NAME):
        resume_sweep(tmp_path, workers=0)
    with pytest.raises(ValueError, match="not a folder"):
        resume_sweep(tmp_path / "missing", workers=0)


# ------------------------------------------------------------------ the CLI
def _toml(tmp_path, name, content: bytes):
    p = tmp_path / name
    p.write_bytes(content)
    return str(p)


def _bad_cli_inputs(tmp_path):
    good = b"length = 1.22\nrho = 0.24\nEI = 11.82\nhub_inertia = 1.35\n"
    files = {
        "junk": b"\xff\xfe\x00\x81junk",
        "huge_int": good.replace(b"EI = 11.82", b"EI = " + b"9" * 400),
        "long": good.replace(b"1.22", b"1e300"),
        "short": good.replace(b"1.22", b"1e-300"),
        "heavy": good + b"payload_mass = 1e300\n",
        "inertia": good + b"payload_inertia = 1e300\n",
        "light": good.replace(b"0.24", b"1e-300"),
    }
    paths = {k: _toml(tmp_path, f"{k}.toml", v) for k, v in files.items()}
    out = str(tmp_path / "out")
    quick = ["--tf", "0.05", "--workers", "0", "--quiet", "--out", out]
    table = []
    for p in paths.values():
        table.append(["model", "--params", p])
        table.append(["sweep", "--params", p, "--payload", "0:0.1:2", "--controller", "pd", *quick])
    table += [
        ["sweep", "--param", "kp=1e300:1e300:1", "--controller", "pd", *quick],
        ["sweep", "--param", "link_length=1e300:1e300:1", "--controller", "pd", *quick],
        ["sweep", "--param", "link_rho=1e-300:1e-300:1", "--controller", "hybrid", *quick],
        ["sweep", "--param", "ks=1e300:1e300:1", "--controller", "hybrid", *quick],
        ["sweep", "--payload", "0:1e300:2", "--controller", "pd", *quick],
        ["sweep", "--payload", "0:0.5:2", "--seed", "-1", "--monte-carlo", "2", *quick],
        ["sweep", "--payload", "0:0.5:2", "--dt", "1e300", "--controller", "fuzzy", *quick],
        ["sweep", "--resume", str(tmp_path / "nowhere")],
        ["sweep", "--resume", out, "--payload", "0:1:2"],
        ["model", "--params", str(tmp_path)],
        ["compare", "--tf", "1e300", "--out", out],
        ["compare", "--dt", "1e-300", "--tf", "0.1", "--out", out],
        ["analyze", "--modes", "0..1", "--out", out],
    ]
    return table


def test_ctrl_c_on_compare_is_one_line_and_exit_130(tmp_path):
    out = tmp_path / "cmp"
    p = subprocess.Popen([sys.executable, "-m", "flexctl.cli", "compare", "--out", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV, cwd=ROOT,
                         start_new_session=True)
    t0 = time.time()
    while not out.exists() and time.time() - t0 < 60 and p.poll() is None:
        time.sleep(0.05)
    time.sleep(1.0)                                   # the batches are running in the pool
    assert p.poll() is None
    os.killpg(p.pid, signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130 and "Traceback" not in err, err
    assert err.strip().splitlines()[-1] == "flexctl compare: interrupted; files written so far may be " \
                                           "incomplete"


def test_the_model_check_names_the_parameter_to_blame():
    from flexctl.plant.model import check_model

    link = FlexibleLink(TABLE1.replace(payload_mass=1e6 * TABLE1.rho * TABLE1.length), 1)
    check_model(link)                                 # a heavy payload is valid physics
    link._M0 = link._M0 * np.array([[1.0, 1.0], [1.0, -1.0]])   # not positive definite
    with pytest.raises(ValueError, match=r"not positive definite; check payload_mass"):
        check_model(link)
    bad = FlexibleLink(TABLE1, 1)
    bad._K = bad._K * np.nan
    with pytest.raises(ValueError, match="K is not finite"):
        check_model(bad)


def test_the_cli_never_prints_a_traceback(tmp_path, capsys):
    for argv in _bad_cli_inputs(tmp_path):
        try:
            code = main(argv)
        except SystemExit as exc:
            code = exc.code
        err = capsys.readouterr().err
        assert "Traceback" not in err, (argv, err)
        assert code in (0, 2), (argv, code, err)
        if code:
            lines = [ln for ln in err.strip().splitlines() if "error" in ln]
            assert len(lines) == 1 and err.strip().splitlines()[-1] == lines[0], (argv, err)


def test_file_errors_name_the_file(tmp_path, capsys):
    junk = _toml(tmp_path, "junk.toml", b"\xff\xfe\x00junk")
    assert main(["model", "--params", junk]) == 2
    err = capsys.readouterr().err
    assert "junk.toml" in err and "UTF-8" in err and "codec" not in err


def test_cli_subprocess_bad_input_one_line(tmp_path):
    r = _run_cli(["sweep", "--param", "kp=-1:-1:1", "--controller", "pd", "--tf", "0.1", "--workers", "0",
                  "--quiet", "--out", str(tmp_path / "never")], timeout=120)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "params['kp']" in r.stderr
