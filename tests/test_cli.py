"""`flexctl model` on the command line."""

import subprocess
import sys

import numpy as np
import pytest
from conftest import assert_cli_fails_with_one_line

from flexctl.cli import main


def test_model_prints_matrices_frequencies_and_zeros(capsys):
    assert main(["model", "--modes", "2"]) == 0
    out = capsys.readouterr().out
    assert "M (delta = 0)" in out and "K =" in out and "D =" in out
    # exact first two frequencies of Table 1 (hub + beam + payload continuum; checked
    # against finite elements in test_beam): 13.973869, 88.064362 rad/s since issue 10
    # (10.041375, 28.901224 with the old J_p = 0.067)
    assert "13.973869" in out and "88.064362" in out
    assert "y_tip: NON-MINIMUM PHASE" in out
    assert "theta: minimum phase" in out


def test_model_paper_prints_the_printed_matrices(capsys):
    assert main(["model", "--paper"]) == 0
    out = capsys.readouterr().out
    for v in ("1.5623", "0.1837", "0.391", "31.6931"):
        assert v in out
    assert "y_tip: minimum phase" in out


def test_model_reads_a_parameter_file(tmp_path, capsys):
    f = tmp_path / "arm.toml"
    f.write_text("[link]\nlength = 1.0\nrho = 1.0\nEI = 1.0\nhub_inertia = 1e12\n")
    assert main(["model", "--params", str(f), "--modes", "3"]) == 0
    out = capsys.readouterr().out
    # clamped-free beam (J_h huge, no payload): omega_1 = 1.875104^2 sqrt(EI/(rho L^4))
    assert f"{1.8751040687**2:.6f}" in out


@pytest.mark.parametrize("argv", [
    ["model", "--modes", "0"],
    ["model", "--shapes", "pinned"],
    ["model", "--params", "/nonexistent.toml"],
])
def test_model_bad_input_exits_2_with_one_line(argv, capsys):
    assert_cli_fails_with_one_line(argv, capsys)


def test_console_script_runs():
    r = subprocess.run([sys.executable, "-m", "flexctl.cli", "model"], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "rel. error" in r.stdout
    freq_line = [ln for ln in r.stdout.splitlines() if ln.strip().startswith("1 ")][0]
    model, exact = (float(v) for v in freq_line.split()[1:3])
    assert model > exact  # Rayleigh-Ritz upper bound
    assert np.isclose(model, exact, rtol=1e-3)


def test_main_help_loads_neither_numpy_nor_python_control():
    """`flexctl --help` through main() (the console script), not only build_parser()."""
    code = ("import sys\nfrom flexctl.cli import main\ntry:\n    main(['--help'])\nexcept SystemExit:\n"
            "    pass\nprint('control' in sys.modules, 'numpy' in sys.modules, file=sys.stderr)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert "usage: flexctl" in r.stdout
    assert r.stderr.split() == ["False", "False"]


def test_a_simulation_error_still_exits_1_with_one_line(monkeypatch, capsys):
    import flexctl.cli as cli
    from flexctl.sim.simulation import SimulationError

    def fails(args):
        raise SimulationError("the closed loop diverged at t = 1.2 s")

    monkeypatch.setattr(cli, "cmd_model", fails)
    assert cli.main(["model"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["flexctl model: error: the simulation failed: the closed loop diverged at t = 1.2 s"]


def test_only_the_command_line_entry_freezes_the_collector(capsys):
    """main(None) ends the process (gc.freeze: a shorter shutdown); main(argv) in a process that
    goes on (the tests, a notebook) leaves its collector alone."""
    import gc

    before = gc.get_freeze_count()
    assert main(["model", "--paper"]) == 0
    assert gc.get_freeze_count() == before
    code = ("import gc, sys\nsys.argv = ['flexctl', 'model', '--paper']\nfrom flexctl.cli import main\n"
            "code = main()\nprint(code, gc.get_freeze_count() > 0, file=sys.stderr)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert r.stderr.split()[-2:] == ["0", "True"], r.stderr
