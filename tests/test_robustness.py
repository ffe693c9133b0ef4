"""Property-based robustness of every public entry point (issue 14).

For each entry of ``tests/_entry_points.py`` (every name of ``flexctl.__all__``
that takes arguments, and the methods of FlexibleLink), hypothesis replaces
one argument of a valid call by a bad or extreme value — wrong types, NaN,
±inf, 0, negatives, 1e±300, subnormals, 400-digit integers, ndarrays where
a choice or a name is expected, ragged lists, junk parameter files — and the
call must either

* raise ``ValueError``/``TypeError`` from flexctl whose message names that
  argument (``SimulationError`` for a simulation), or
* return a finite, sane result (the entry's check: finite numbers, stated
  shapes and bounds, NaN only where documented),

within a time bound (an alarm; a case that runs longer fails as a hang).

The work caps are lowered for this module (``MAX_STEPS`` 5 000,
``MAX_BATCH_STEPS`` 20 000) so that a drawn step just under the real cap
does not make the suite slow; the caps' own code path is the same. The large
random campaign (``benchmarks/campaign.py``) runs under ``-m slow``.
"""

from __future__ import annotations

import math
import os
import signal
import sys
import warnings
from pathlib import Path

import _entry_points as ep
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

CHEAP = [e.name for e in ep.ENTRIES if not e.sim]
SIMS = [e.name for e in ep.ENTRIES if e.sim]
#: Examples per entry point in the default run (a few hundred for the cheap ones).
N_CHEAP, N_SIM, N_ANALYZE = 250, 40, 15
TIMEOUT = 60.0          # s, per example: beyond it the case is a hang


@pytest.fixture(autouse=True)
def _low_caps(monkeypatch):
    import flexctl.sim.batch
    import flexctl.sim.simulation

    monkeypatch.setattr(flexctl.sim.simulation, "MAX_STEPS", 5_000)
    monkeypatch.setattr(flexctl.sim.batch, "MAX_BATCH_STEPS", 20_000)


def _floats():
    return st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                     st.floats(min_value=1e-320, max_value=1e308).map(lambda v: -v),
                     st.floats(min_value=-400.0, max_value=308.0).map(lambda e: 10.0 ** e))


def _arrays():
    return st.one_of(
        hnp.arrays(np.float64, hnp.array_shapes(min_dims=0, max_dims=2, max_side=4),
                   elements=st.floats(allow_nan=True, allow_infinity=True)),
        st.lists(st.one_of(st.floats(allow_nan=True), st.text(max_size=2)), max_size=4),
        st.sampled_from([[[1.0, 2.0], [3.0]], np.array([1 + 1j, 2.0]), np.zeros(0), "abc"]),
    )


def value_strategy(arg: ep.Arg, sim: bool):
    """Bad and extreme values for an argument of ``arg.kind`` (and the names a message may use)."""
    names = (arg.name,) + tuple(arg.aliases)
    generic = st.sampled_from(ep.GENERIC_BAD)
    kind = arg.kind
    if kind in ("pos", "nonneg", "real"):
        v = st.one_of(generic, st.sampled_from(ep.REAL_BAD), _floats(),
                      st.integers(min_value=-10 ** 400, max_value=10 ** 400))
    elif kind == "time":
        v = st.one_of(generic, st.sampled_from(ep.REAL_BAD),
                      st.floats(min_value=0.0, max_value=0.5 if sim else 1e308))
    elif kind == "int":
        v = st.one_of(generic, st.sampled_from(ep.INT_BAD), st.integers(min_value=-10 ** 12,
                                                                      max_value=10 ** 12))
    elif kind == "count":   # a number of runs: bad values, or small valid ones (the work grows with it)
        v = st.one_of(generic, st.sampled_from(ep.COUNT_BAD), st.integers(min_value=-5, max_value=20))
    elif kind == "choice":
        v = st.one_of(st.sampled_from(ep.CHOICE_BAD), st.text(max_size=6))
    elif kind == "name":
        v = st.one_of(st.sampled_from(ep.NAME_BAD), st.text(max_size=6))
    elif kind == "bool":
        v = st.sampled_from(ep.BOOL_BAD)
    elif kind == "array":
        v = st.one_of(generic, _arrays())
    elif kind == "toml":
        return st.one_of(
            st.sampled_from(ep.TOML_CASES).map(lambda c: (p := ep._toml_file(c), (os.path.basename(p),))),
            st.sampled_from([0, None, 1.5, b"\xff", ["a"], "/nonexistent/flexctl.toml", "", np.array(["a"])])
            .map(lambda v: (v, ("path",) + ((v,) if isinstance(v, str) and v else ()))))
    elif kind == "toml_text":
        return st.one_of(
            st.sampled_from(ep.TOML_CASES).map(lambda c: (c.decode("utf-8", "replace"), ("TOML text",))),
            st.sampled_from([0, None, 1.5, b"EI = 1.0", ["a"], np.array(["a"])])
            .map(lambda v: (v, ("text",))))
    elif kind in ("batch_params", "batch_params_fuzzy"):
        keys = ep._BATCH_PARAM_KEYS if kind == "batch_params" else ["hub_kp", "hub_L", "vib_kd", "link_EI",
                                                                     "link_rho", "reference"]
        return st.tuples(st.sampled_from(keys), st.one_of(st.sampled_from(ep.REAL_BAD), _floats(), generic)) \
            .map(lambda kv: ({kv[0]: kv[1]}, ("params", kv[0])))
    elif kind == "sweep_grid":
        keys = ["link_payload_mass", "kp", "link_EI_scale", "link_damping", "kd", "ks", "reference"]
        return st.tuples(st.sampled_from(keys), st.lists(st.one_of(st.sampled_from(ep.REAL_BAD), _floats()),
                                                          min_size=1, max_size=2)) \
            .map(lambda kv: ({kv[0]: [0.5] + kv[1]}, ("grid", kv[0])))
    else:   # system, response, link, object
        pool = ep.GENERIC_BAD + [ep.bad_objects(kind, np.random.default_rng(i)) for i in range(40)]
        v = st.one_of(st.sampled_from(pool), st.sampled_from(ep.REAL_BAD))
    return v.map(lambda x: (x, names))


def _alarm(signum, frame):
    raise ep.TimeoutError_("example timed out")


def _check_one(entry, arg_index, drawn):
    value, names = drawn
    kwargs = entry.valid_kwargs()
    kwargs[entry.args[arg_index].name] = value
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, TIMEOUT)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            outcome, detail = ep.classify(entry, kwargs, names)
    except ep.TimeoutError_:
        outcome, detail = "hang", f"more than {TIMEOUT} s"
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    assert outcome in ("clean", "accepted"), (
        f"{entry.name}({entry.args[arg_index].name}={ep._short(value)}): {outcome}: {detail}")


def _property(name, n):
    entry = ep.ENTRY_BY_NAME[name]
    strategies = [value_strategy(a, entry.sim) for a in entry.args]

    @settings(max_examples=n, deadline=None, derandomize=True, database=None,
              suppress_health_check=list(HealthCheck))
    @given(data=st.data())
    def run(data):
        i = data.draw(st.integers(min_value=0, max_value=len(entry.args) - 1), label="argument")
        _check_one(entry, i, data.draw(strategies[i], label=entry.args[i].name))

    run()


@pytest.mark.parametrize("name", CHEAP)
def test_cheap_entry_point_errors_are_clean_or_results_sane(name):
    _property(name, N_CHEAP)


@pytest.mark.parametrize("name", SIMS)
def test_simulation_entry_point_errors_are_clean_or_results_sane(name):
    _property(name, N_ANALYZE if name in ("analyze", "compare", "tune_fuzzy") else N_SIM)


@pytest.mark.slow
@pytest.mark.parametrize("name", CHEAP + SIMS)
def test_every_entry_point_many_examples(name):
    """The same property with 8x the examples (``-m slow``)."""
    base = N_CHEAP if name in CHEAP else (N_ANALYZE if name in ("analyze", "compare", "tune_fuzzy")
                                          else N_SIM)
    _property(name, 8 * base)


def test_every_public_name_with_arguments_has_an_entry():
    import flexctl

    covered = {e.name.split("(")[0].split(".")[0] for e in ep.ENTRIES}
    constants_or_types = {"TABLE1", "PAPER_FUZZY", "SHAPES", "PAYLOADS", "MAX_MODES", "SMC_LAWS",
                          "StepMetrics", "BatchResult", "SweepResult", "CompareResult", "AnalysisResult",
                          "SimulationError", "PIDGains", "FuzzyPreset", "TorqueMatch", "__version__",
                          "SweepInterrupted", "resume_sweep",
                          # issue 10: presets, vocabularies and result types
                          "TABLE1_CENTROIDAL_JP", "DE_LUCA_SICILIANO_1989", "OffsetPrediction",
                          "LAW_DESCRIPTIONS", "ACTUATIONS",
                          # issue 15: a module, result types, and entry points whose runs compile C
                          # or fit for seconds (their bad input: tests/test_identify.py, test_codegen.py)
                          "identify", "FreeVibration", "LinkFit", "ExportedC", "fit_link", "export_c",
                          "CController", "run_closed_loop",
                          # issue 22: the registry's record type, its listing (no arguments) and
                          # register, which changes the registry (its errors: tests/test_registry.py)
                          "Controller", "controller_names", "register_controller",
                          # issue 22: the plant protocol and its batch form (types), the kinds
                          "Plant", "PlantStack", "PLANT_KINDS"}
    missing = [n for n in flexctl.__all__ if n not in covered and n not in constants_or_types]
    assert missing == [], missing


@pytest.mark.slow
def test_random_campaign_has_no_crash_no_silent_nan_no_hang(capsys):
    """The closing note's campaign: 10 000 cheap cases, 500 simulations and the CLI table."""
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
    import campaign

    code = campaign.main(["--cases", "10000", "--sim-cases", "500", "--cli", "--timeout", "200"])
    out = capsys.readouterr().out
    print(out)
    total = [ln for ln in out.splitlines() if ln.startswith("cases tried")][0]
    assert code == 0, total
    for what in ("vague", "crash", "insane", "hang"):
        assert f"{what}: 0" in total, total


def test_float_edge_values_are_not_silently_accepted():
    """Spot checks of the issue's list (independent of the table above)."""
    import flexctl
    from flexctl import TABLE1, FlexibleLink

    with pytest.raises(ValueError, match="length"):
        FlexibleLink(TABLE1.replace(length=1e300))
    with pytest.raises(ValueError, match="length"):
        FlexibleLink(TABLE1.replace(length=1e-300))
    with pytest.raises(ValueError, match="payload_inertia"):
        TABLE1.replace(payload_inertia=1e300)
    with pytest.raises(ValueError, match="payload_mass"):
        FlexibleLink(TABLE1.replace(payload_mass=1e300))
    with pytest.raises(ValueError, match="length"):
        flexctl.exact_frequencies(TABLE1.replace(length=1e300))
    F = flexctl.fuzzy_increment(math.inf, 0.1, 1e100)
    assert abs(float(F)) <= 1e100
    with pytest.raises(ValueError, match="L"):
        flexctl.fuzzy_increment(math.inf, 0.1, 1e300)
    with pytest.raises(TypeError, match="response"):
        flexctl.step_metrics("")
    with pytest.raises(TypeError, match="response"):
        flexctl.torque_alternation(0)
    with pytest.raises(TypeError, match="A"):
        flexctl.zoh_matrices(None, [[1.0]], 0.1)
    with pytest.raises(ValueError, match="dt"):
        flexctl.sampled(FlexibleLink(TABLE1, 1).linear(), 1e300)
    with pytest.raises(TypeError, match="path"):
        flexctl.load_params(0)
    with pytest.raises(TypeError, match="name"):
        FlexibleLink(TABLE1, 1).linear(name=3)
    with pytest.raises(TypeError, match="shapes"):
        FlexibleLink(TABLE1, 1, shapes=np.array(["clamped-mass", "clamped-free"]))
    with pytest.raises(ValueError, match="seed"):
        flexctl.sweep({"kp": [5.0]}, "pd", monte_carlo=2, seed=-1, tf=0.1, workers=0, progress=False,
                      figure=False)
