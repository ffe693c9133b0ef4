"""LinkParams, TABLE1 and load_params: values, immutability, validation, TOML files.

Truths used here: the paper's Table 1 as printed (paper section 5 / Table 1),
hand arithmetic, the definitions of the imperial units, the paper's printed
mass matrix, a finite-element model (test_beam) and TOML text written by the
test itself.
"""

import dataclasses
import math
import re

import numpy as np
import pytest
from test_beam import clamped_tip_mass_roots, fe_frequencies

import flexctl
from flexctl import TABLE1, FlexibleLink, LinkParams, exact_frequencies, load_params
from flexctl.plant.params import (
    DE_LUCA_SICILIANO_1989,
    DE_LUCA_SICILIANO_1989_IMPERIAL,
    TABLE1_CENTROIDAL_JP,
    from_imperial,
)

# Table 1 of the paper (Azad et al. 2003), typed in from the paper.
PAPER_TABLE1 = dict(length=1.22, rho=0.24, EI=11.82, hub_mass=2.0, hub_inertia=1.35,
                    payload_mass=0.045, payload_inertia=0.067, damping=0.1)
# Issue 10: the printed "payload inertia 0.067 kg·m²" is m_p L² = 0.045·1.22² = 0.06698,
# the payload's inertia about the hub axis. LinkParams counts m_p L² through payload_mass
# and payload_inertia is the payload's own (centroidal) inertia, so TABLE1 holds 0 there.
TABLE1_FIELDS = PAPER_TABLE1 | {"payload_inertia": 0.0}

POSITIVE = ("length", "rho", "EI", "hub_inertia")
NONNEGATIVE = ("hub_mass", "payload_mass", "payload_inertia", "damping")


def test_table1_is_the_printed_table():
    # Every printed value but the payload inertia, which is read as m_p L² (issue 10) ...
    assert TABLE1.as_dict() == TABLE1_FIELDS
    # ... and the printed 0.067 is m_p L² rounded to the three printed decimals.
    assert round(0.045 * 1.22**2, 3) == PAPER_TABLE1["payload_inertia"]
    # The literal reading (0.067 as the payload's own inertia) is kept for comparison.
    assert TABLE1_CENTROIDAL_JP.as_dict() == PAPER_TABLE1


def test_derived_quantities_by_hand():
    # ρL = 0.24·1.22; J_h + ρL³/3 + m_p L² + J_p = 1.35 + 0.14526784 + 0.066978 + 0.
    assert TABLE1.beam_mass == pytest.approx(0.2928, rel=1e-12)
    by_hand = 1.35 + 0.24 * 1.22**3 / 3 + 0.045 * 1.22**2 + 0.0
    assert TABLE1.rigid_inertia == pytest.approx(by_hand, rel=1e-14)
    assert TABLE1.rigid_inertia == pytest.approx(1.56224584, abs=1e-8)
    # the old reading adds the 0.067 on top of m_p L² (counting it twice): 1.62924584
    assert TABLE1_CENTROIDAL_JP.rigid_inertia == pytest.approx(by_hand + 0.067, rel=1e-14)
    assert TABLE1_CENTROIDAL_JP.rigid_inertia == pytest.approx(1.62924584, abs=1e-8)


# ---------------------------------------------------------------- issue 10: Table 1's J_p
def _m11_by_hand():
    # J_h + ρL³/3 + m_p L² (TABLE1's own payload inertia is 0) = 1.35 + 0.14526784 + 0.066978
    return 1.35 + 0.24 * 1.22**3 / 3 + 0.045 * 1.22**2


@pytest.mark.parametrize("payload", ["consistent", "paper"])
def test_table1_m11_is_the_printed_one_in_both_payload_models(payload):
    for n in (1, 3):
        m11 = FlexibleLink(TABLE1, n, payload=payload).mass_matrix()[0, 0]
        assert m11 == pytest.approx(_m11_by_hand(), rel=1e-14)
        assert round(m11, 4) == 1.5622
    # The printed 1.5623 is this sum with m_p L² rounded to Table 1's 0.067.
    assert round(_m11_by_hand() - 0.045 * 1.22**2 + 0.067, 4) == 1.5623


def test_table1_consistent_m12_exceeds_the_printed_one_by_the_payload_coupling():
    consistent = FlexibleLink(TABLE1, 1)
    paper = FlexibleLink(TABLE1, 1, payload="paper")
    # same clamped-mass shape (tip mass only: TABLE1's own J_p is 0) in both models
    np.testing.assert_array_equal(consistent.phi_tip, paper.phi_tip)
    coupling = 0.045 * 1.22 * consistent.phi_tip[0]  # m_p L φ(L), φ(L) = 1.831877
    m12_c, m12_p = consistent.mass_matrix()[0, 1], paper.mass_matrix()[0, 1]
    assert m12_c - m12_p == pytest.approx(coupling, abs=1e-12)
    assert round(m12_p, 4) == 0.1837  # the printed m12 (paper model: ρ∫xφ only)
    assert round(m12_c - coupling, 4) == 0.1837
    assert round(m12_c, 4) == 0.2842  # 0.18367 + 0.10057


def test_table1_first_exact_frequency():
    # 13.973869 rad/s (10.041375 with the old J_p = 0.067): hub + beam + 45 g payload.
    # Physically sensible: it lies between the clamped-hub limit (β₁L = 1.66155 for
    # m_p/ρL = 0.154: (1.66155/1.22)²·√(EI/ρ) = 13.017 rad/s) and the massless-hub
    # limit (60.61 rad/s), close to the former since J_h = 1.35 ≫ ρL³/3 = 0.145.
    w1 = exact_frequencies(TABLE1, 1)[0]
    assert w1 == pytest.approx(13.973869, abs=1e-6)
    assert w1 == pytest.approx(fe_frequencies(TABLE1, 1, 60)[0], rel=1e-7)  # test_beam's FEM
    beta_l = clamped_tip_mass_roots(1, 0.045 / (0.24 * 1.22))[0]  # test_beam's root finder
    assert beta_l == pytest.approx(1.6615548, abs=1e-7)
    clamped = (beta_l / 1.22) ** 2 * math.sqrt(11.82 / 0.24)
    assert exact_frequencies(TABLE1.replace(hub_inertia=1e12), 1)[0] == pytest.approx(
        clamped, rel=1e-7)
    assert clamped < w1 < exact_frequencies(TABLE1.replace(hub_inertia=1e-9), 1)[0]
    assert exact_frequencies(TABLE1_CENTROIDAL_JP, 1)[0] == pytest.approx(10.041375, abs=1e-6)


@pytest.mark.parametrize("payload", ["consistent", "paper"])
def test_centroidal_jp_gives_the_old_m11(payload):
    # 1.35 + 0.14526784 + 0.066978 + 0.067 = 1.62924584, i.e. 1.629 (m_p L² counted twice)
    m11 = FlexibleLink(TABLE1_CENTROIDAL_JP, 1, payload=payload).mass_matrix()[0, 0]
    assert m11 == pytest.approx(_m11_by_hand() + 0.067, rel=1e-14)
    assert round(m11, 3) == 1.629


# Imperial units from their definitions (written here, not the library's constants).
FT = 0.3048                       # m
LBF = 0.45359237 * 9.80665        # N: the pound-mass times standard gravity
SLUG = LBF / FT                   # kg: 1 slug = 1 lbf·s²/ft
TO_SI = {"length": FT, "rho": SLUG / FT, "EI": LBF * FT**2, "hub_inertia": SLUG * FT**2,
         "payload_mass": SLUG, "payload_inertia": SLUG * FT**2}


def test_de_luca_siciliano_1989_imperial_to_si():
    assert SLUG == pytest.approx(14.5939029372, rel=1e-11)
    imperial = DE_LUCA_SICILIANO_1989_IMPERIAL
    assert set(imperial) == set(TO_SI)
    assert imperial["payload_inertia"] == 0.00852  # slug·ft², the value cited in issue 10
    for key, value in imperial.items():
        assert getattr(DE_LUCA_SICILIANO_1989, key) == pytest.approx(value * TO_SI[key],
                                                                     rel=1e-13), key
    assert from_imperial(**imperial).replace(damping=0.1) == DE_LUCA_SICILIANO_1989
    assert DE_LUCA_SICILIANO_1989.damping == 0.1
    # Table 1 is this arm in SI, rounded (all within 0.07 %) ...
    for key in ("length", "rho", "EI", "hub_inertia", "payload_mass"):
        assert getattr(DE_LUCA_SICILIANO_1989, key) == pytest.approx(getattr(TABLE1, key),
                                                                     rel=5e-3), key
    # ... except the payload's own inertia: 0.00852 slug·ft² = 0.011552 kg·m², which is
    # neither TABLE1's 0 nor the printed 0.067 (5.8 times larger).
    assert DE_LUCA_SICILIANO_1989.payload_inertia == pytest.approx(0.011552, abs=5e-7)
    assert TABLE1.payload_inertia == 0.0
    assert 0.067 / DE_LUCA_SICILIANO_1989.payload_inertia == pytest.approx(5.8, abs=0.05)


def test_from_imperial_rejects_unknown_fields():
    with pytest.raises(TypeError, match=r"unknown field\(s\) \['lenght'\]"):
        from_imperial(lenght=4.0)


def test_defaults_are_zero():
    p = LinkParams(length=1.0, rho=1.0, EI=1.0, hub_inertia=1.0)
    assert (p.hub_mass, p.payload_mass, p.payload_inertia, p.damping) == (0.0, 0.0, 0.0, 0.0)


def test_values_are_stored_as_float():
    p = LinkParams(length=1, rho=np.float32(0.5), EI=np.int64(3), hub_inertia=2)
    for f in dataclasses.fields(p):
        assert type(getattr(p, f.name)) is float
    assert p.rho == 0.5 and p.EI == 3.0


# ---------------------------------------------------------------- immutability
def test_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        TABLE1.length = 2.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        TABLE1.payload_mass = 0.0
    assert TABLE1.length == 1.22
    assert hash(TABLE1) == hash(LinkParams(**TABLE1_FIELDS))


def test_replace_returns_modified_copy():
    heavy = TABLE1.replace(payload_mass=0.5, payload_inertia=0.01)
    assert heavy.payload_mass == 0.5 and heavy.payload_inertia == 0.01
    assert heavy.length == TABLE1.length
    assert TABLE1.payload_mass == 0.045  # the original is untouched
    assert TABLE1.replace() == TABLE1


@pytest.mark.parametrize("field", POSITIVE + NONNEGATIVE)
def test_replace_validates(field):
    with pytest.raises(ValueError, match=rf"^{field} must be"):
        TABLE1.replace(**{field: -1.0})
    with pytest.raises(ValueError, match=rf"^{field} must be finite.*accepted range"):
        TABLE1.replace(**{field: math.nan})


def test_replace_unknown_field():
    with pytest.raises(TypeError, match=r"no field.*'lenght'.*fields are"):
        TABLE1.replace(lenght=1.0)


# ---------------------------------------------------------------- bad input
@pytest.mark.parametrize("field", POSITIVE)
@pytest.mark.parametrize("value", [0, 0.0, -1, -1e-300])
def test_positive_fields_reject_nonpositive(field, value):
    with pytest.raises(ValueError, match=rf"^{field} must be positive \(accepted range "
                                         rf"\[1e-30, 1e\+30\]\), got {re.escape(repr(value))}"):
        TABLE1.replace(**{field: value})


def _range(field):
    # issue 14: the ranges are those in which the model stays finite (SCALE_RANGE)
    return r"\[1e-30, 1e\+30\]" if field in POSITIVE else r"\[0, 1e\+30\]"


@pytest.mark.parametrize("field", POSITIVE + NONNEGATIVE)
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, np.nan, np.float64(np.inf)])
def test_fields_reject_nonfinite(field, value):
    # hub_inertia = inf included: since commit 54657f1 the clamped limit is a
    # huge finite J_h (see test_beam), not inf.
    with pytest.raises(ValueError, match=rf"^{field} must be finite, got .*accepted range "
                                         rf"{_range(field)}"):
        TABLE1.replace(**{field: value})


@pytest.mark.parametrize("field", NONNEGATIVE)
@pytest.mark.parametrize("value", [-1, -1e-12])
def test_nonnegative_fields_reject_negative(field, value):
    with pytest.raises(ValueError, match=rf"^{field} must be non-negative \(accepted range "
                                         rf"\[0, 1e\+30\]\), got {re.escape(repr(value))}"):
        TABLE1.replace(**{field: value})


@pytest.mark.parametrize("field", NONNEGATIVE)
def test_nonnegative_fields_accept_zero(field):
    assert getattr(TABLE1.replace(**{field: 0}), field) == 0.0


@pytest.mark.parametrize("field", POSITIVE + NONNEGATIVE)
@pytest.mark.parametrize("value", ["1.0", None, True, [1.0], 1 + 0j])
def test_fields_reject_wrong_types(field, value):
    with pytest.raises(TypeError, match=rf"^{field} must be a real number, got .* of type"):
        TABLE1.replace(**{field: value})


def test_missing_required_argument():
    with pytest.raises(TypeError):
        LinkParams(length=1.0, rho=1.0, EI=1.0)  # no hub_inertia


# ---------------------------------------------------------------- TOML files
def _toml(params, table=True):
    lines = ["[link]"] if table else []
    lines += [f"{k} = {v!r}" for k, v in params.items()]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("table", [True, False])
def test_toml_round_trip(tmp_path, table):
    path = tmp_path / "table1.toml"
    path.write_text("# Table 1 of the paper\n" + _toml(TABLE1.as_dict(), table), encoding="utf-8")
    loaded = load_params(path)
    assert loaded == TABLE1
    assert LinkParams.from_toml(str(path)) == TABLE1


def test_toml_integers_and_optional_fields(tmp_path):
    path = tmp_path / "ints.toml"
    path.write_text("length = 1\nrho = 2\nEI = 3\nhub_inertia = 4\n", encoding="utf-8")
    p = load_params(path)
    # the fields the file leaves out are Table 1's (issue 21), as typed in from the paper
    assert p.as_dict() == TABLE1_FIELDS | {"length": 1.0, "rho": 2.0, "EI": 3.0, "hub_inertia": 4.0}
    assert all(type(v) is float for v in p.as_dict().values())


def _file(path):
    return re.escape(repr(str(path)))


def test_toml_missing_file(tmp_path):
    path = tmp_path / "nope.toml"
    with pytest.raises(ValueError, match=rf"Cannot read parameter file {_file(path)}"):
        load_params(path)


def test_toml_directory_is_not_a_file(tmp_path):
    with pytest.raises(ValueError, match=rf"Cannot read parameter file {_file(tmp_path)}"):
        load_params(tmp_path)


def test_toml_syntax_error(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[link]\nlength = = 1.22\n", encoding="utf-8")
    with pytest.raises(ValueError, match=rf"Parameter file {_file(path)} is not valid TOML"):
        load_params(path)


def test_toml_unknown_field(tmp_path):
    path = tmp_path / "unknown.toml"
    d = TABLE1.as_dict() | {"lenght": 1.0}
    path.write_text(_toml(d), encoding="utf-8")
    with pytest.raises(ValueError, match=rf"{_file(path)}: unknown field\(s\) \['lenght'\]; "
                                         r"accepted fields are \['length'"):
        load_params(path)


PARTIAL = [{"EI": 9.5}, {"payload_mass": 0.2, "damping": 0.0}, {"length": 0.8, "rho": 0.3},
           {"hub_inertia": 2.0, "payload_inertia": 1e-3, "hub_mass": 0.0},
           {k: v for k, v in TABLE1_FIELDS.items() if k != "damping"} | {"length": 1.5}]


@pytest.mark.parametrize("table", [True, False])
@pytest.mark.parametrize("given", PARTIAL)
def test_toml_partial_file_takes_the_rest_from_table1(tmp_path, given, table):
    path = tmp_path / "partial.toml"
    path.write_text("# a few fields\n" + _toml(given, table), encoding="utf-8")
    p = load_params(path)
    assert p == dataclasses.replace(TABLE1, **given)
    assert p.as_dict() == TABLE1_FIELDS | given      # the paper's printed values for the others
    assert LinkParams.from_toml(path) == p
    assert flexctl.parse_params(path.read_text(encoding="utf-8")) == p


@pytest.mark.parametrize("field", POSITIVE)
def test_toml_missing_field_is_table1s(tmp_path, field):
    path = tmp_path / "missing.toml"
    d = {k: v for k, v in TABLE1_FIELDS.items() if k != field} | {"hub_mass": 0.5}
    path.write_text(_toml(d), encoding="utf-8")
    assert getattr(load_params(path), field) == TABLE1_FIELDS[field]


@pytest.mark.parametrize("text", ["", "# only a comment\n", "[link]\n"])
def test_toml_file_without_fields_is_an_error(tmp_path, text):
    # a file that gives nothing is a mistake (a truncated or wrong file): for Table 1 give no file
    path = tmp_path / "empty.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ValueError, match=rf"{_file(path)} gives no field; accepted fields are "
                                         r"\['length', 'rho', 'EI', 'hub_inertia', 'hub_mass', "
                                         r"'payload_mass', 'payload_inertia', 'damping'\]"):
        load_params(path)


def test_toml_unknown_field_in_a_partial_file_lists_the_accepted_ones(tmp_path):
    path = tmp_path / "unknown.toml"
    path.write_text("[link]\nEI = 9.5\nstiffness = 3.0\n", encoding="utf-8")
    accepted = ", ".join(repr(f.name) for f in dataclasses.fields(LinkParams))
    with pytest.raises(ValueError, match=rf"{_file(path)}: unknown field\(s\) \['stiffness'\]; "
                                         rf"accepted fields are \[{re.escape(accepted)}\]"):
        load_params(path)


def test_toml_fields_both_outside_and_under_link_are_an_error(tmp_path):
    path = tmp_path / "both.toml"
    path.write_text("EI = 9.5\n[link]\nlength = 1.0\n", encoding="utf-8")
    with pytest.raises(ValueError, match=rf"{_file(path)}: key\(s\) \['EI'\] outside the \[link\] "
                                         r"table"):
        load_params(path)


def test_toml_partial_file_range_error_names_the_field_and_table1(tmp_path):
    path = tmp_path / "range.toml"
    path.write_text("[link]\nEI = -2.0\n", encoding="utf-8")
    with pytest.raises(ValueError, match=rf"{_file(path)}: EI must be .*the fields not given are "
                                         r"Table 1's: length, rho, hub_inertia"):
        load_params(path)
    path.write_text("[link]\nEI = true\n", encoding="utf-8")
    with pytest.raises(ValueError, match=rf"{_file(path)}: field 'EI' must be a number, got True"):
        load_params(path)


def test_parse_params_text():
    assert flexctl.parse_params("[link]\nEI = 20.0\n") == TABLE1.replace(EI=20.0)
    with pytest.raises(ValueError, match=r"TOML text: unknown field\(s\) \['x'\]"):
        flexctl.parse_params("x = 1")
    with pytest.raises(TypeError, match="text must be TOML text"):
        flexctl.parse_params(b"EI = 1")


@pytest.mark.parametrize("field", POSITIVE + NONNEGATIVE)
@pytest.mark.parametrize("text", ['"1.0"', "true", "[1.0]", "{ a = 1 }", "1979-05-27"])
def test_toml_non_numeric_field(tmp_path, field, text):
    path = tmp_path / "nonnum.toml"
    d = TABLE1.as_dict()
    body = _toml(d).replace(f"{field} = {d[field]!r}", f"{field} = {text}")
    path.write_text(body, encoding="utf-8")
    with pytest.raises(ValueError, match=rf"{_file(path)}: field '{field}' must be a number"):
        load_params(path)


@pytest.mark.parametrize("field, text", [("length", "-1.22"), ("EI", "0"), ("rho", "nan"),
                                         ("hub_inertia", "inf"), ("damping", "-0.1")])
def test_toml_out_of_range_field(tmp_path, field, text):
    path = tmp_path / "range.toml"
    d = TABLE1.as_dict()
    body = _toml(d).replace(f"{field} = {d[field]!r}", f"{field} = {text}")
    path.write_text(body, encoding="utf-8")
    with pytest.raises(ValueError, match=rf"Parameter file {_file(path)}: {field} must be"):
        load_params(path)


def test_toml_link_must_be_a_table(tmp_path):
    path = tmp_path / "link.toml"
    path.write_text('link = "table1"\n', encoding="utf-8")
    with pytest.raises(ValueError, match=rf"{_file(path)}: 'link' must be a table"):
        load_params(path)
