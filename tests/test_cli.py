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
    # every field given: the fields a file leaves out would be Table 1's (its 45 g payload)
    f.write_text("[link]\nlength = 1.0\nrho = 1.0\nEI = 1.0\nhub_inertia = 1e12\nhub_mass = 0.0\n"
                 "payload_mass = 0.0\npayload_inertia = 0.0\ndamping = 0.0\n")
    assert main(["model", "--params", str(f), "--modes", "3"]) == 0
    out = capsys.readouterr().out
    # clamped-free beam (J_h huge, no payload): omega_1 = 1.875104^2 sqrt(EI/(rho L^4))
    assert f"{1.8751040687**2:.6f}" in out


def test_model_reads_a_partial_parameter_file(tmp_path, capsys):
    f = tmp_path / "stiff.toml"
    f.write_text("[link]\nEI = 47.28\n")          # 4 x Table 1's EI, the rest Table 1's
    assert main(["model", "--params", str(f)]) == 0
    cap = capsys.readouterr()
    # the mass matrix does not depend on EI and every boundary condition of the continuum scales
    # with EI: the frequencies of 4 EI are twice Table 1's exact 13.973869 rad/s (test_beam)
    row = [ln for ln in cap.out.splitlines() if ln.strip().startswith("1 ")][0]
    assert float(row.split()[2]) == pytest.approx(2 * 13.973869, abs=2e-6)
    note = cap.err.strip().splitlines()
    assert len(note) == 1 and f"{f} gives EI; Table 1 gives length = 1.22, rho = 0.24" in note[0]
    assert "payload_mass = 0.045" in note[0] and "damping = 0.1" in note[0]


@pytest.mark.parametrize("command", [["model"], ["export"], ["analyze", "--modes", "1"],
                                     ["compare", "--plant", "consistent"], ["sweep", "--payload", "0:0.1:2"]])
def test_every_params_option_reads_files_through_one_loader(tmp_path, capsys, command):
    out = [] if command[0] == "model" else ["--out", str(tmp_path / "o")]
    bad = tmp_path / "bad.toml"
    bad.write_text("[link]\nEI = 9.5\nstifness = 2\n")
    empty = tmp_path / "empty.toml"
    empty.write_text("# nothing\n")
    for f, msg in ((bad, "unknown field(s) ['stifness']; accepted fields are ['length', 'rho', 'EI',"),
                   (empty, "gives no field; accepted fields are")):
        assert main([*command, "--params", str(f), *out]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and f"flexctl {command[0]}: error: Parameter file {str(f)!r}" in err[0]
        assert msg in err[0]
    assert not (tmp_path / "o").exists()         # refused before anything ran


def test_export_reads_a_partial_parameter_file(tmp_path, capsys):
    f = tmp_path / "rig.toml"
    f.write_text("payload_mass = 0.1\n")
    assert main(["export", "--params", str(f), "--out", str(tmp_path / "c")]) == 0
    assert "gives payload_mass; Table 1 gives length = 1.22" in capsys.readouterr().err


def test_paper_and_params_together_are_refused(tmp_path, capsys):
    f = tmp_path / "p.toml"
    f.write_text("EI = 9.5\n")
    assert_cli_fails_with_one_line(["model", "--paper", "--params", str(f)], capsys)


@pytest.mark.parametrize("argv", [
    ["model", "--modes", "0"],
    ["model", "--shapes", "pinned"],
    ["model", "--params", "/nonexistent.toml"],
])
def test_model_bad_input_exits_2_with_one_line(argv, capsys):
    assert_cli_fails_with_one_line(argv, capsys)


# ------------------------------------------------------ user errors vs internal errors (issue 22)
def _broken_compare(*args, **kwargs):
    """A failure inside flexctl's work, not about the input: numpy refuses a reshape."""
    np.reshape(np.arange(3), (2, 2))


@pytest.mark.parametrize("argv, start", [
    (["compare", "--tf", "-1"], "flexctl compare: error: argument --tf: must be a finite number > 0"),
    (["compare", "--tf", "1", "--dt", "2"], "flexctl compare: error: dt must be smaller than tf"),
])
def test_a_bad_flag_value_is_the_users_error_one_line_exit_2(argv, start, capsys):
    assert_cli_fails_with_one_line(argv, capsys)
    try:
        main(argv)
    except SystemExit:
        pass
    err = capsys.readouterr().err.strip().splitlines()
    assert err[0].startswith(start) and "internal" not in err[0], err


def test_an_internal_failure_is_one_line_asking_for_a_report(monkeypatch, capsys):
    import flexctl.studies.comparison as comparison

    monkeypatch.setattr(comparison, "compare", _broken_compare)
    code = main(["compare", "--out", "unused", "--quiet"])
    assert code not in (0, 2) and code == 70
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0], err
    assert err[0].startswith("flexctl compare: internal error: ValueError: cannot reshape")
    assert "please report it" in err[0] and "--debug" in err[0]


def test_debug_prints_the_traceback_of_an_internal_error(monkeypatch, capsys):
    import flexctl.studies.comparison as comparison

    monkeypatch.setattr(comparison, "compare", _broken_compare)
    assert main(["--debug", "compare", "--out", "unused", "--quiet"]) == 70
    err = capsys.readouterr().err
    assert err.startswith("Traceback (most recent call last):") and "_broken_compare" in err
    assert err.strip().splitlines()[-1].startswith("flexctl compare: internal error: ValueError")


def test_an_input_check_raises_a_value_error_marked_as_the_users():
    from flexctl._validate import UserError, UserInputError, UserTypeError, check_positive

    with pytest.raises(UserInputError, match="tf must be") as info:
        check_positive("tf", -1.0)
    assert isinstance(info.value, ValueError) and isinstance(info.value, UserError)
    assert issubclass(UserTypeError, TypeError) and issubclass(UserTypeError, UserError)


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
