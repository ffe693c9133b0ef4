"""First contact (issue 12): loops print, short reprs, unit and key mistakes caught, runs that end.

Every check is something a new user meets in the first minutes: ``print(loop)``, ``help()``,
a reference in degrees, ``params={"EI": 20}``, a link in millimetres, a gain that diverges, and
the words and numbers the tables print.
"""

import inspect
import re
import subprocess
import sys
import textwrap
import time
import warnings

import control as ct
import numpy as np
import pytest

import flexctl
from flexctl.cli import build_parser, main
from flexctl.guards import UnitsWarning, check_loop_params
from flexctl.readout import drift, num, overshoot_text, plural

LINK = flexctl.FlexibleLink(flexctl.TABLE1, 1)
LINK2 = flexctl.FlexibleLink(flexctl.TABLE1, 2)


def _loops():
    pd_lin = ct.linearize(flexctl.augmented_pd(LINK, nonlinear=False), [], [0.0, 0.0, 0.0],
                          copy_names=True)
    return {
        "hybrid hub": flexctl.hybrid_loop(LINK2),
        "hybrid modal": flexctl.hybrid_loop(LINK2, actuation="modal"),
        "PD only": flexctl.hybrid_loop(LINK, smc=None),
        "PD only linear": flexctl.hybrid_loop(LINK, pd=pd_lin, smc=None, plant="linear"),
        "sign law": flexctl.hybrid_loop(LINK, smc=flexctl.pi_smc(LINK, law="sign")),
        "fuzzy": flexctl.fuzzy_loop(LINK2),
        "fuzzy hub only": flexctl.fuzzy_loop(LINK, vib=None),
        "sampled hybrid": flexctl.sampled_hybrid_loop(LINK),
        "sampled PD": flexctl.sampled_hybrid_loop(LINK, smc=None),
        "lqr": flexctl.lqr_loop(LINK, R=0.01),
        "lqr linear": flexctl.lqr_loop(LINK, R=0.01, plant="linear"),
    }


LOOPS = _loops()


# ------------------------------------------------------------------ loops print
@pytest.mark.parametrize("name", list(LOOPS))
def test_every_loop_prints_and_lists_its_connections(name, capsys):
    loop = LOOPS[name]
    text = str(loop)
    print(loop)
    assert capsys.readouterr().out.strip() == text.strip()
    # every output of the loop is named with the block output it comes from
    outputs = text.split("Outputs:", 2)[-1]
    for out in ("tau", "theta_error", "u_r", "u_f", "theta"):
        if out == "u_f" and name == "fuzzy hub only":
            assert "u_f <-" not in outputs        # u_f = 0: no source (python-control prints none)
            continue
        assert re.search(rf"^ \* {out} <- \S", outputs, flags=re.M), (name, out)
    if isinstance(loop, ct.InterconnectedSystem):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")   # python-control: "only useful for implicit ..."
            loop.connection_table(show_names=True)
        table = capsys.readouterr().out
        assert re.search(r"^theta_error\s*\|\s*error_sum\s*\|\s*output", table, flags=re.M), table


def test_tau_is_the_sum_of_the_blocks_outputs_and_theta_error_the_junction():
    """The output map reads tau = u_r + u_f and theta_error = theta_ref - theta (linear loop)."""
    loop = LOOPS["PD only linear"]
    assert isinstance(loop, ct.StateSpace)          # the junction keeps a linear loop linear
    resp = flexctl.simulate(loop, tf=1.0, reference=0.7)
    y = dict(zip(resp.output_labels, resp.outputs, strict=True))
    np.testing.assert_allclose(y["tau"], y["u_r"] + y["u_f"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(y["theta_error"], 0.7 - y["theta"], rtol=0, atol=1e-12)
    modal = flexctl.simulate(LOOPS["hybrid modal"], tf=0.5)
    ym = dict(zip(modal.output_labels, modal.outputs, strict=True))
    np.testing.assert_array_equal(ym["tau"], ym["u_r"])     # modal reading: the hub gets u_r


@pytest.mark.parametrize("factory", [flexctl.hybrid_loop, flexctl.fuzzy_loop,
                                     flexctl.sampled_hybrid_loop])
def test_signatures_read_cleanly(factory):
    sig = str(inspect.signature(factory))
    assert "object at 0x" not in sig and "=DEFAULT" in sig, sig
    import pydoc

    assert "object at 0x" not in pydoc.render_doc(factory, renderer=pydoc.plaintext)


# ------------------------------------------------------------------ short reprs
def test_reprs_are_short_and_informative():
    resp = flexctl.simulate(flexctl.hybrid_loop(LINK, smc=flexctl.pi_smc(LINK, law="no-integral")),
                            tf=4.0)
    m = flexctl.step_metrics(resp)
    texts = {
        "StepMetrics": (repr(m), [f"settling {m.settling_time_2pct:.3g} s at 2 %", "overshoot",
                                  "N m", "mm"]),
        "LinkParams": (repr(flexctl.TABLE1), ["length=1.22", "EI=11.82"]),
        "FuzzyPreset": (repr(flexctl.PAPER_FUZZY), ["hub: K_p 4000", "vib:", "T = 1 ms"]),
        "BatchResult": (repr(flexctl.simulate_batch("pd", {"kp": [4.0, 5.0, 6.0]}, tf=0.5)),
                        ["pd", "3 runs", "101 samples", "0 diverged"]),
        "SweepResult": (repr(flexctl.sweep({"kp": [4.0, 5.0]}, "pd", tf=0.5, workers=0,
                                           progress=False, figure=False)),
                        ["2 runs", "2 points x 1 controller (pd)", "grid over kp"]),
        "CompareResult": (repr(flexctl.compare(None, plant="paper", tf=0.5, figures=False,
                                               controllers=["PD only", "fuzzy (PI+D)^2"])),
                          ["2 responses", "2 controllers on paper", "claims"]),
    }
    for name, (text, must) in texts.items():
        assert text.startswith(name + "(") and len(text) < 400, (name, len(text), text)
        assert "array(" not in text and "\n" not in text, name
        for piece in must:
            assert piece in text, (name, piece, text)


# ------------------------------------------------------------------ mistakes caught
def test_reference_beyond_one_turn_warns_about_degrees():
    with pytest.warns(UnitsWarning, match=r"is 90 in degrees\? 90° is 1\.571 rad"):
        flexctl.simulate_batch("pd", {"reference": 90.0}, tf=0.2)
    with pytest.warns(UnitsWarning, match=r"in degrees\?"):      # in the main process too
        flexctl.sweep({"reference": [45.0]}, "pd", tf=0.2, workers=0, progress=False, figure=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error")             # 2 pi itself and below: no warning
        flexctl.simulate_batch("pd", {"reference": [1.0, 2 * np.pi]}, tf=0.2)


def test_unknown_params_key_names_the_accepted_ones():
    loop = LOOPS["PD only"]
    with pytest.raises(ValueError, match=r"'EI'.*link_EI.*Did you mean 'link_EI'\?"):
        flexctl.simulate(loop, tf=0.1, params={"EI": 20})
    with pytest.raises(ValueError, match="no parameters"):
        check_loop_params(LOOPS["PD only linear"], {"link_EI": 20})
    # the accepted name reaches the plant: a stiffer link rings faster
    soft = flexctl.simulate(loop, tf=2.0, params={"link_EI": 5.0})
    stiff = flexctl.simulate(loop, tf=2.0, params={"link_EI": 50.0})
    w = [np.asarray(r.outputs[r.output_labels.index("w_tip")]) for r in (soft, stiff)]
    zero_crossings = [int(np.count_nonzero(np.diff(np.sign(x[50:])))) for x in w]
    assert zero_crossings[1] > 2 * zero_crossings[0]


@pytest.mark.parametrize("changes, match", [
    ({"length": 1220.0}, r"length = 1220 m .*\[0\.001, 100\] m.*millimetres"),
    ({"payload_mass": 45.0}, r"payload_mass = 45 kg is 154 times the beam's mass.*grams"),
    ({"rho": 240e3}, r"rho = 240000 kg/m .*g/m"),
])
def test_si_mistakes_warn_with_the_plausible_range(changes, match):
    with pytest.warns(UnitsWarning, match=match) as rec:
        flexctl.TABLE1.replace(**changes)
    assert rec[0].filename == __file__          # points at the user's line, not at flexctl
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        flexctl.TABLE1.replace(payload_mass=0.5, hub_inertia=1e12)   # heavy but plausible


_RUNAWAY = textwrap.dedent("""
    import sys, time, warnings
    import flexctl
    link = flexctl.FlexibleLink(flexctl.TABLE1, 1)
    case = sys.argv[1]
    if case == "degrees":
        loop, ref, tf = flexctl.hybrid_loop(link), 90.0, 10.0
    elif case == "diverging-gain":
        loop, ref, tf = flexctl.hybrid_loop(link, pd=flexctl.augmented_pd(link, kp=1e4, kd=0.01)), 1.0, 10.0
    else:   # a sliding gain so large that the adaptive step collapses (chattering)
        loop, ref, tf = flexctl.hybrid_loop(link, smc=flexctl.pi_smc(link, ks=1e4)), 1.0, 2.0
    # the chattering run is stopped by the step guard (max_steps): with the default 50 000 steps it
    # takes ~26 s for 2 s simulated on an idle machine, too close to the 30 s bound under load
    kw = {"max_steps": 20_000} if case == "chattering-gain" else {}
    try:
        flexctl.simulate(loop, tf=tf, reference=ref, **kw)
    except flexctl.SimulationError as exc:
        print("SimulationError:", exc)
""")


@pytest.mark.parametrize("case, expect", [
    # the guard names the signal, the time and the value (issue 14's solve_ivp guard)
    ("degrees", r"(?s)UnitsWarning.*in degrees\?.*SimulationError: .*diverged at t = .* s: "
                r"\w+ = \S+ exceeds max_state = 1e\+06"),
    ("diverging-gain", r"SimulationError: .*diverged at t = .* s: \w+ = \S+ exceeds max_state = 1e\+06"),
    # K_s = 1e4: the step guard stops the chattering run with a message naming max_steps
    ("chattering-gain", r"SimulationError: .*(too stiff for the explicit method 'RK45'.*more than "
                        r"max_steps = 20,000|took [\d,]+ solver steps .*max_steps = 20,000)"),
])
def test_runaway_simulations_end_within_30_s_with_a_clear_error(case, expect):
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", _RUNAWAY, case], capture_output=True, text=True,
                          timeout=30)
    wall = time.perf_counter() - t0
    assert proc.returncode == 0, proc.stderr
    assert re.search(expect, proc.stderr + proc.stdout), proc.stderr + proc.stdout
    assert wall < 30


# ------------------------------------------------------------------ words and numbers
def test_num_never_writes_negative_zero():
    assert [num(-0.0), num(-1e-9, ".2f"), num(-0.0, "+.5g"), num(-4e-13, ".3g")] == \
        ["0", "0.00", "+0", "-4e-13"]


def test_plural():
    assert plural(1, "sign change") == "1 sign change"
    assert plural(2, "sign change") == "2 sign changes"


_NEG_ZERO = re.compile(r"(?<![\w.])-0(?:\.0*)?(?:e[+-]?\d+)?(?![\d.])")


def test_cli_tables_print_no_negative_zero(tmp_path, capsys):
    assert main(["model", "--modes", "3"]) == 0
    assert main(["analyze", "--modes", "2", "--out", str(tmp_path / "a"), "--quiet"]) == 0
    assert main(["compare", "--plant", "paper", "--tf", "1", "--out", str(tmp_path / "c"),
                 "--quiet", "--verbose"]) == 0
    out = capsys.readouterr().out
    assert "Claims of the paper" in out        # --verbose prints the tables
    bad = _NEG_ZERO.findall(out)
    assert not bad, bad
    for f in (tmp_path / "c").glob("*.md"):
        assert not _NEG_ZERO.findall(f.read_text()), f


def test_compare_prints_the_verdict_then_stops_unless_verbose(tmp_path, capsys):
    assert main(["compare", "--plant", "paper", "--tf", "1", "--out", str(tmp_path), "--quiet"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) <= 21 and all(len(ln) <= 100 for ln in lines[:-1]), lines
    heads = [ln for ln in lines if not ln.startswith("  ")]     # paragraphs start unindented
    assert heads[0].startswith("Compared: the paper's hybrid")
    assert heads[1].startswith("Physically realizable (one hub motor")
    assert heads[-2].startswith("Paper's own figures (NOT physically realizable)")
    assert "Claims of the paper" not in "\n".join(lines)        # the tables need --verbose
    assert lines[-1].startswith(f"Files: {tmp_path} ") and "--verbose" in lines[-1]


def test_drift_is_reported_as_drift_not_overshoot():
    t = np.linspace(0.0, 10.0, 2001)
    creeping = 2.34 * (1.0 - np.exp(-t / 6.0))        # still rising at t_f
    settled = 1.0 - np.exp(-2.0 * t) * np.cos(3.0 * t)
    d = drift(t, creeping, 1.0)
    assert d.drifting and d.drift_not_overshoot
    assert d.change == pytest.approx(creeping[-1] - creeping[np.searchsorted(t, 8.0)])
    text = overshoot_text(100 * (creeping[-1] - 1.0), 0.0, d)
    assert text.startswith(f"drifts to {creeping[-1]:.3g} rad (not settled: +") and "overshoot" not in text
    d2 = drift(t, settled, 1.0)
    assert not d2.drifting and overshoot_text(3.0, 0.0, d2) == "overshoot 3 %, undershoot 0 %"


def test_compare_reports_the_literal_law_as_drifting():
    res = flexctl.compare(None, plant="consistent", tf=10.0, figures=False,
                          controllers=["hybrid (paper law)", "hybrid (no-integral)"])
    c = next(c for c in res.claims if c["controller"] == "hybrid (paper law)"
             and c["claim"] == "almost no overshoot or undershoot")
    theta = res.responses[("consistent", "hybrid (paper law)")]
    th_end = float(theta.outputs[theta.output_labels.index("theta")][-1])
    assert c["measured"].startswith(f"drifts to {th_end:.3g} rad (not settled")
    assert "drifting:" in c["rule"] and not c["held"]
    row = next(r for r in res.rows if r["controller"] == "hybrid (paper law)")
    assert row["drifting"] and row["final_angle_rad"] == pytest.approx(th_end)
    other = next(r for r in res.rows if r["controller"] == "hybrid (no-integral)")
    assert not other["drifting"] and other["overshoot_or_drift"].startswith("overshoot ")


# ------------------------------------------------------------------ --help
def _subparsers():
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, type(parser._subparsers._group_actions[0])))
    return action.choices


@pytest.mark.parametrize("command", ["model", "analyze", "compare", "sweep"])
def test_every_help_has_examples(command):
    text = _subparsers()[command].format_help()
    examples = re.findall(rf"^  flexctl {command}\b.*$", text, flags=re.M)
    assert "examples:" in text and 2 <= len(examples) <= 3, text
    for ex in examples:            # every example parses
        build_parser().parse_args(ex.split()[1:])


def test_sweep_help_lists_every_parameter_it_accepts():
    from flexctl.sim.batch import batch_params
    from flexctl.vocabulary import SWEEP_CONTROLLERS

    text = _subparsers()["sweep"].format_help()
    accepted = {k for loop, law in SWEEP_CONTROLLERS.values() for k in batch_params(loop, law)}
    for k in accepted:
        assert re.search(rf"(?<![\w]){re.escape(k)}(?![\w])", text), k
    assert "link_<field>_scale" in text
