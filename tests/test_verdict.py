"""Issue 21: the verdict of `flexctl compare` in plain words.

Its order (what was compared -> the physically realizable result -> the paper's modal-force
reading, marked), its words (each term defined where it first appears, or absent), its numbers
(those of the metrics table) and its sentences (built from the claims table: a flipped claim
changes them), on a real comparison and on hand-made tables whose verdict is known in advance.
"""

import re

import pytest

from flexctl.studies.comparison import CLAIM_HYBRIDS, compare, reading, short_verdict, verdict
from flexctl.studies.verdict import OWN_HYBRID_CLAIMS, VERDICT_WIDTH, verdict_by_reading

FUZZY = "fuzzy (PI+D)^2"
MODAL = "hybrid (paper law, modal force)"
VERSUS = ("better tracking than fuzzy (PI+D)^2", "higher initial torque than fuzzy",
          "lower mean torque than fuzzy")
FUZZY_CLAIMS = ("small oscillations in the transient", "settles in 4.7 s (also quoted 3.5 s)",
                "0.1 steady-state error")
OWN = "(2.5 s settling, no overshoot, zero error by 3 s, no ripple)"   # the four, named once
CRYPTIC = re.compile(r"\b\d+/\d+\b")            # "paper 0/0", "3/2": counts without words


@pytest.fixture(scope="module")
def res():
    return compare(None, plant="both", tf=10.0, figures=False)


# ------------------------------------------------------------------ hand-made tables

def _tables(fails=None):
    """A claims table and metrics rows for both plants, every claim held unless in ``fails``.

    ``fails``: a set of (plant, controller, claim). The rows hold round numbers chosen here, so
    the verdict's numbers are known without running anything.
    """
    fails = set() if fails is None else set(fails)
    claims, rows = [], []
    for plant in ("consistent", "paper"):
        for ctrl in CLAIM_HYBRIDS:
            for name in OWN_HYBRID_CLAIMS + VERSUS:
                claims.append({"plant": plant, "controller": ctrl, "reading": reading(ctrl),
                               "claim": name, "band": "—", "rule": "r", "measured": "m",
                               "held": (plant, ctrl, name) not in fails})
        for name in FUZZY_CLAIMS:
            claims.append({"plant": plant, "controller": FUZZY, "reading": reading(FUZZY),
                           "claim": name, "band": "—", "rule": "r", "measured": "m",
                           "held": (plant, FUZZY, name) not in fails})
        for k, ctrl in enumerate(("PD only", *CLAIM_HYBRIDS, FUZZY)):
            rows.append({"plant": plant, "controller": ctrl, "settling_5pct_s": 2.0 + k / 10,
                         "settling_2pct_s": 3.0 + k / 10, "overshoot_pct": 1.5 if plant == "paper" else 0.5,
                         "steady_state_error_rad": 1e-5, "final_angle_rad": 1.0, "drifting": False})
    return claims, rows


def _all_fail(plant, ctrl, names=OWN_HYBRID_CLAIMS):
    return {(plant, ctrl, n) for n in names}


def _paper_like():
    """Fails like the paper's comparison: every hub law misses some own claims, fuzzy all three."""
    fails = set()
    for p in ("consistent", "paper"):
        for c in ("hybrid (paper law)", "hybrid (paper-saturated)"):
            fails |= _all_fail(p, c)
        fails |= _all_fail(p, "hybrid (zero-offset)", OWN_HYBRID_CLAIMS[1:3])
        fails |= _all_fail(p, FUZZY, FUZZY_CLAIMS)
        fails |= {(p, c, VERSUS[0]) for c in CLAIM_HYBRIDS}
    fails.add(("consistent", "hybrid (no-integral)", OWN_HYBRID_CLAIMS[1]))
    fails |= _all_fail("paper", "hybrid (no-integral)", OWN_HYBRID_CLAIMS[1:3])
    return fails


def test_hand_made_tables_give_the_expected_sentences():
    claims, rows = _tables(_paper_like())
    v = verdict(claims, rows, tf=10.0)
    assert v[1].startswith("Physically realizable (one hub motor: τ = u_r + u_f, PD + sliding-mode "
                           "torque), best law no-integral (the paper's, without its integral term): "
                           f"3 of the hybrid's 4 claims about itself {OWN} hold (consistent; not "
                           "held: no overshoot), 2 of 4 (paper; not held: no overshoot, zero error by "
                           "3 s); "
                           "settles in 2.4 s at ±5 % (3.4 s at ±2 %), overshoot 0.5 / 1.5 %, final "
                           "error 1e-05 rad.")
    assert "The paper's literal law: 0 of 4 hold on both models" in v[1]
    assert v[2].startswith("Fuzzy (PI+D)² (hub motor; scalings chosen by flexctl, the paper gives "
                           "none): 0 of its 3 claims (small oscillations, 4.7 s settling, 0.1 rad "
                           "error) hold on both models")
    # the comparisons name the laws they were checked on (the sign law has no claims)
    assert v[2].endswith("Versus fuzzy: each hub-motor hybrid law checked (paper, paper-saturated, "
                         "no-integral, zero-offset) has the higher initial torque and the lower mean "
                         "torque, none of them has better tracking (smaller ∫|error| dt).")
    assert v[3].endswith("4 of the 4 claims about the hybrid itself hold on both models; settles in "
                         "2.1 s at ±5 % (3.1 s at ±2 %), overshoot 0.5 / 1.5 %, final error 1e-05 rad.")


def test_the_pd_baseline_is_reported_with_its_residual_vibration():
    """PD only (the compared baseline) gets its own sentence: its motion and its residual tip
    vibration beside the best hub-motor law's, read from the rows; without the residual column
    the sentence is left out rather than guessed."""
    claims, rows = _tables(_paper_like())
    assert not any("PD only (the baseline" in p for p in verdict(claims, rows))
    for r in rows:
        r["residual_vibration_mm"] = 2.5 if r["controller"] == "PD only" else 0.25
        r["residual_after_s"] = 3.0
    v = verdict(claims, rows)
    assert "PD only (no vibration damper) settles in 2 s at ±5 %, overshoot 0.5 / 1.5 %, but " \
           "leaves 2.5 mm of tip vibration (RMS after 3 s; no-integral: 0.25 mm)." in v[1]
    assert v[1].index("PD only") > v[1].index("The paper's literal law")


def test_a_flipped_claim_changes_the_verdict():
    base = _paper_like()
    claims, rows = _tables(base)
    before = verdict(claims, rows)
    # the overshoot claim of the best law now holds on the consistent model
    claims, _ = _tables(base - {("consistent", "hybrid (no-integral)", OWN_HYBRID_CLAIMS[1])})
    after = verdict(claims, rows)
    assert after != before
    assert f"4 of the hybrid's 4 claims about itself {OWN} hold (consistent), 2 of 4 (paper; " \
           "not held: no overshoot, zero error by 3 s)" in after[1]
    # a law that meets all four everywhere becomes the best one
    claims, _ = _tables(base - _all_fail("consistent", "hybrid (zero-offset)")
                        - _all_fail("paper", "hybrid (zero-offset)"))
    v = verdict(claims, rows)
    assert "best law zero-offset (flexctl's own leaky-integral law, not in the paper): 4 of the " \
           f"hybrid's 4 claims about itself {OWN} hold on both models" in v[1]
    # the modal reading loses its ripple claim; one run tracks better than the fuzzy loop
    claims, _ = _tables((base | {(p, MODAL, OWN_HYBRID_CLAIMS[3]) for p in ("consistent", "paper")})
                        - {("paper", "hybrid (zero-offset)", VERSUS[0])})
    v = verdict(claims, rows)
    assert "3 of the 4 claims about the hybrid itself hold on both models (not held: no ripple)" in v[3]
    assert "1 of 8 runs has better tracking" in v[2]


def test_without_rows_the_verdict_gives_the_counts_only():
    claims, _ = _tables(_paper_like())
    v = verdict(claims)
    assert f"3 of the hybrid's 4 claims about itself {OWN} hold (consistent" in v[1]
    assert not any("settles in" in p or "overshoot" in p.replace("no overshoot", "") for p in v)


def test_short_verdict_with_no_claims():
    lines = short_verdict([], "out/dir")
    assert lines == ["No claim of the paper was checked: neither the hybrid nor the fuzzy "
                     "controller was run.",
                     "Files: out/dir (tables .md/.csv, Figs. 4–7 .png); --verbose prints the tables."]
    assert verdict_by_reading([]) == ["No claim of the paper was checked."]
    # PD only: what was compared, then that no claim was checked (no "0 of 0")
    _, rows = _tables()
    v = verdict([], [r for r in rows if r["controller"] == "PD only"], tf=2.0)
    assert v[0].startswith("Compared: a PD-only baseline; a 1 rad step of θ, t_f = 2 s")
    assert v[1].startswith("No claim of the paper was checked")
    assert not any(CRYPTIC.search(p) or "0 of 0" in p for p in v)


# ------------------------------------------------------------------ the real comparison

def test_the_verdict_says_what_was_compared_first_then_the_realizable_result(res):
    v = res.verdict
    assert [p.split(" ")[0] for p in v] == ["Compared:", "Physically", "Fuzzy", "Paper's"]
    first = v[0]
    for words in ("the paper's hybrid (a PD on the hub angle θ plus a sliding-mode vibration damper)",
                  "its fuzzy (PI+D)² controller", "a PD-only baseline", "a 1 rad step of θ",
                  "t_f = 10 s", "Table 1's flexible link, one bending mode",
                  "consistent (physically consistent)", "paper (the paper's printed matrices)"):
        assert words in first, words
    assert v[1].startswith("Physically realizable (one hub motor: τ = u_r + u_f")
    assert v[3].startswith("Paper's own figures (NOT physically realizable): they need u_f to act "
                           "as a force directly on the bending mode's (\"modal\") equation, an "
                           "actuator the link lacks (its only input is the hub torque).")
    text = " ".join(v)
    # the modal reading and its count come after the realizable result, never before
    modal = by_ctrl(res)[MODAL]
    assert text.index("Physically realizable") < text.index('"modal"')
    assert text.index(f"{modal} of the 4 claims about the hybrid itself") > text.index("Paper's own figures")
    assert "modal" not in " ".join(v[:3]).lower()


def by_ctrl(res):
    """Own claims held by the modal reading, the same on both plants (else the test says so)."""
    counts = {c: {sum(x["held"] for x in res.claims if x["controller"] == c and x["plant"] == p
                      and x["claim"] in OWN_HYBRID_CLAIMS) for p in ("consistent", "paper")}
              for c in (MODAL,)}
    assert len(counts[MODAL]) == 1, counts
    return {c: next(iter(k)) for c, k in counts.items()}


#: Each term of the verdict and the words that define it where it first appears.
DEFINED = {"plant": '("plants")', "claim": "Claim: a result the paper states, checked by a rule",
           "settling": "settling: θ stays within ±5 % (or ±2 %) of 1 rad",
           "modal": "the bending mode's (\"modal\") equation", "u_f": "τ = u_r + u_f",
           "sliding-mode": "a sliding-mode vibration damper", "hub motor": "one hub motor: τ"}
#: Words of the old verdict that a student cannot read: they must be gone.
ABSENT = ("reading", "stand-in", "own claim", "paper 0", "modal force (", "plants hold")


def test_every_term_is_defined_where_it_first_appears(res):
    text = " ".join(res.verdict)
    low = text.lower()
    for word, definition in DEFINED.items():
        at = low.find(word.lower())
        assert at >= 0, word
        where = text.find(definition)
        assert where >= 0, (word, definition)
        assert where <= at < where + len(definition), (word, text[max(0, at - 40):at + 40])
    for word in ABSENT:
        assert word not in low, word
    assert not CRYPTIC.search(text), CRYPTIC.search(text)


def _values(segment, pattern):
    """The numbers of 'a / b <unit>' (or one value for both models) after ``pattern``."""
    m = re.search(pattern + r"\s*(-?[\d.e+-]+)(?: / (-?[\d.e+-]+))?", segment)
    assert m, (pattern, segment)
    vals = [float(x) for x in m.groups() if x is not None]
    return vals * 2 if len(vals) == 1 else vals


def _check_numbers(segment, rows, rtol_error=0.051):
    s5, s2 = _values(segment, "settles in"), _values(segment, r"at ±5 % \(")
    ov, err = _values(segment, "overshoot"), _values(segment, "final error")
    for k, r in enumerate(rows):
        assert s5[k] == pytest.approx(r["settling_5pct_s"], rel=0.006)
        assert s2[k] == pytest.approx(r["settling_2pct_s"], rel=0.006)
        assert ov[k] == pytest.approx(max(r["overshoot_pct"], 0.0), rel=0.006, abs=1e-12)
        assert err[k] == pytest.approx(r["steady_state_error_rad"], rel=rtol_error)   # 2 digits


def test_the_numbers_are_those_of_the_metrics_table(res):
    rows = {(r["plant"], r["controller"]): r for r in res.rows}
    plants = ("consistent", "paper")
    v = res.verdict
    law = re.search(r"best law (\S+) ", v[1]).group(1)
    best = [rows[(p, f"hybrid ({law})")] for p in plants]
    assert not any(r["drifting"] for r in best)
    _check_numbers(v[1].split("The paper's literal law")[0], best)
    lit = [rows[(p, "hybrid (paper law)")] for p in plants]
    if all(r["drifting"] for r in lit):
        ends = _values(v[1], "θ drifts to")
        assert ends == pytest.approx([r["final_angle_rad"] for r in lit], rel=0.006)
    fz = [rows[(p, FUZZY)] for p in plants]
    ov, s5 = _values(v[2], "overshoot"), _values(v[2], "settles in")
    assert ov == pytest.approx([r["overshoot_pct"] for r in fz], rel=0.006)
    assert s5 == pytest.approx([r["settling_5pct_s"] for r in fz], rel=0.006)
    _check_numbers(v[3], [rows[(p, MODAL)] for p in plants])


def test_the_counts_are_those_of_the_claims_table(res):
    held = {p: sum(c["held"] for c in res.claims if c["controller"] == FUZZY and c["plant"] == p)
            for p in ("consistent", "paper")}
    if held["consistent"] == held["paper"]:
        assert f"{held['paper']} of its 3 claims" in res.verdict[2]
    law = re.search(r"best law (\S+) ", res.verdict[1]).group(1)
    own = {p: sum(c["held"] for c in res.claims if c["controller"] == f"hybrid ({law})"
                  and c["plant"] == p and c["claim"] in OWN_HYBRID_CLAIMS) for p in ("consistent", "paper")}
    best_other = max(sum(c["held"] for c in res.claims if c["controller"] == h
                         and c["claim"] in OWN_HYBRID_CLAIMS)
                     for h in CLAIM_HYBRIDS if h != MODAL)
    assert sum(own.values()) == best_other                  # it is the best hub-motor law
    assert f"{own['consistent']} of the hybrid's 4 claims about itself {OWN} hold" in res.verdict[1]


def test_the_printed_verdict_is_short_and_wrapped(res):
    lines = short_verdict(res.claims, "out", rows=res.rows, tf=10.0)
    assert all(len(ln) <= VERDICT_WIDTH for ln in lines[:-1])
    assert len(lines) <= 23          # 22 paragraph lines (the PD baseline has its sentence) + files
    assert not any(re.search(r"±\d+$|^\s*%", ln) for ln in lines)     # "±5 %" is never split
    assert " ".join(ln.strip() for ln in lines[:-1]) == " ".join(res.verdict)


def test_verdict_by_reading_keeps_the_detail_in_words(res):
    lines = res.verdict_by_reading
    assert lines and not any(CRYPTIC.search(ln) for ln in lines), lines
    assert lines[0].startswith("Modal force, paper law (u_f applied directly on the modal equation; "
                               "NOT physically realizable")
    for law in ("paper", "paper-saturated", "no-integral", "zero-offset"):
        assert f"{law} law " in lines[1]


@pytest.mark.parametrize("call, err, words", [
    (lambda: verdict("claims"), TypeError, "claims must be a list of dicts"),
    (lambda: verdict([{"plant": "paper"}]), ValueError, "a row lacks controller, reading, claim, held"),
    (lambda: verdict([], [{"plant": "paper", "controller": "PD only"}]), ValueError, "rows need the columns"),
    (lambda: verdict_by_reading(None), TypeError, "claims must be a list of dicts"),
])
def test_bad_tables_are_named(call, err, words):
    with pytest.raises(err, match=re.escape(words)):
        call()
