"""Analysis: pole/zero table, channel transfer functions, figures, `flexctl analyze`."""

import csv

import control as ct
import numpy as np
import pytest
from conftest import assert_cli_fails_with_one_line

from flexctl import TABLE1, FlexibleLink, paper_link
from flexctl.analysis import channel_tf, parse_modes, pole_zero_table
from flexctl.cli import main
from flexctl.plant.params import TABLE1_CENTROIDAL_JP
from flexctl.studies.analyze import analyze


@pytest.fixture(scope="module")
def table():
    return pole_zero_table(modes=5, payload="consistent")


@pytest.fixture(scope="module")
def table_tip_inertia():
    # Table 1 with J_p = 0.067 of its own (the reading before issue 10): a heavy tip inertia
    return pole_zero_table(modes=5, payload="consistent", params=TABLE1_CENTROIDAL_JP)


def _flags_agree_with_python_control(rows, params):
    # the flag agrees with the zeros themselves, computed by python-control
    for n, r in rows.items():
        z = ct.zeros(FlexibleLink(params, n).linear()[4, 0])
        has_rhp = bool(np.any(z.real > 1e-6 * np.maximum(1, abs(z))))
        assert has_rhp == (not r["minimum_phase"]), n


def test_theta_minimum_phase_for_every_n(table):
    rows = [r for r in table if r["output"] == "theta"]
    assert [r["n_modes"] for r in rows] == [1, 2, 3, 4, 5]
    assert all(r["minimum_phase"] and r["rhp_zeros"] == 0 for r in rows)


def test_y_tip_flagged_nmp_exactly_where_rhp_zero(table):
    rows = {r["n_modes"]: r for r in table if r["output"] == "y_tip"}
    # Table 1 (no payload inertia of its own since issue 10): the real right-half-plane
    # zero is there from n = 1 (+44.44 rad/s; 57.43 and 135.29 at n = 2, measured).
    for n in range(1, 6):
        assert not rows[n]["minimum_phase"]
        assert rows[n]["rhp_zeros"] >= 1
    assert rows[1]["rhp_zeros"] == 1
    assert rows[1]["max_rhp_zero"] == pytest.approx(44.44, rel=1e-3)
    assert rows[2]["rhp_zeros"] == 2
    assert rows[2]["max_rhp_zero"] == pytest.approx(135.29, rel=1e-3)
    _flags_agree_with_python_control(rows, TABLE1)


def test_y_tip_tip_inertia_flagged_nmp_from_two_modes(table_tip_inertia):
    rows = {r["n_modes"]: r for r in table_tip_inertia if r["output"] == "y_tip"}
    # heavy tip inertia, so n = 1 has only the near-axis pair ...
    assert rows[1]["minimum_phase"] and rows[1]["rhp_zeros"] == 0
    # ... and the real right-half-plane zero appears from n = 2 (69.5 rad/s).
    for n in range(2, 6):
        assert not rows[n]["minimum_phase"]
        assert rows[n]["rhp_zeros"] >= 1
    assert rows[2]["max_rhp_zero"] == pytest.approx(69.51, rel=1e-3)
    _flags_agree_with_python_control(rows, TABLE1_CENTROIDAL_JP)


def test_channel_tf_matches_state_space_frequency_response():
    link = FlexibleLink(TABLE1, 3)
    for out in ("theta", "y_tip"):
        g_tf = channel_tf(link, out)
        g_ss = link.linear()[link.linear().output_labels.index(out), 0]
        w = np.array([0.7, 5.0, 17.0, 60.0, 300.0])
        np.testing.assert_allclose(g_tf(1j * w), g_ss(1j * w), rtol=1e-7)
        # no spurious leading coefficient: numerator degree = number of zeros
        assert len(g_tf.num[0][0]) - 1 == len(ct.zeros(g_ss))


def test_paper_model_tip_is_minimum_phase():
    assert ct.zeros(paper_link().linear()[4, 0]).real.max() < 0


@pytest.mark.parametrize("text, expected", [("3", [1, 2, 3]), ("2..4", [2, 3, 4]), (2, [1, 2])])
def test_parse_modes(text, expected):
    assert parse_modes(text) == expected


@pytest.mark.parametrize("bad", ["0", "3..2", "x", "1..99", []])
def test_parse_modes_rejects(bad):
    with pytest.raises(ValueError, match="modes"):
        parse_modes(bad)


def test_analyze_writes_every_file(tmp_path):
    res = analyze(tmp_path, modes="1..2", payload="consistent", formats=("png", "svg"))
    names = {p.name for p in res.files}
    for fig in ("pzmap_theta", "pzmap_y_tip", "bode", "rlocus_theta", "rlocus_y_tip"):
        assert {f"{fig}.png", f"{fig}.svg"} <= names
        assert (tmp_path / f"{fig}.png").stat().st_size > 5000
    assert {"pole_zero_table.md", "pole_zero_table.csv"} <= names
    with open(tmp_path / "pole_zero_table.csv") as fh:
        rows = list(csv.DictReader(fh))
    # Table 1's tip is non-minimum phase from n = 1 since issue 10 (was from n = 2)
    assert [(r["n_modes"], r["output"], r["minimum_phase"]) for r in rows] == [
        ("1", "theta", "True"), ("1", "y_tip", "False"), ("2", "theta", "True"), ("2", "y_tip", "False")]
    # axes labelled with units
    ax = res.figures["pzmap_y_tip"].axes[0]
    assert "rad/s" in ax.get_xlabel() and "rad/s" in ax.get_ylabel()


def test_cli_analyze(tmp_path, capsys):
    assert main(["analyze", "--out", str(tmp_path / "a"), "--modes", "2", "--payload", "paper"]) == 0
    out = capsys.readouterr().out
    assert "| 2 | y_tip |" in out
    assert (tmp_path / "a" / "bode.png").exists()


@pytest.mark.parametrize("argv", [
    ["analyze", "--payload", "nope"],
    ["analyze", "--modes", "0"],
    ["analyze", "--out", "/proc/forbidden/x"],
])
def test_cli_analyze_bad_input_exit_2(argv, capsys):
    assert_cli_fails_with_one_line(argv, capsys)
