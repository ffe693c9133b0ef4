"""The public entry points of flexctl, their valid arguments and the sanity of their results.

Shared by the property-based tests (``tests/test_robustness.py``) and the random
campaign (``benchmarks/campaign.py``): each :class:`Entry` calls one public
function or method with keyword arguments; :func:`bad_values` gives the bad and
extreme values of an argument's kind; :func:`classify` runs a call and sorts the
outcome into clean error / vague error / crash / insane (silent NaN) / accepted.

Rules (the contract of issue 14):

* a clean error is a ``ValueError`` or ``TypeError`` (``SimulationError`` for a
  simulation) raised by flexctl itself whose message names one of the arguments
  that were changed (or the file, for a parameter file);
* an accepted call returns a result that passes the entry's sanity check (finite
  numbers, the stated shapes and bounds; NaN only where documented);
* anything else — another exception type, an error raised inside numpy / scipy /
  python-control, a message that names nothing, a NaN or insane result — is a
  failure.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import numbers
import os
import tempfile
import traceback
from dataclasses import dataclass, field
from pathlib import Path

import control as ct
import numpy as np

import flexctl
from flexctl import (
    TABLE1,
    FlexibleLink,
    LinkParams,
    SimulationError,
)
from flexctl.controllers.presets import FuzzyBlockGains, FuzzyDesign

FLEXCTL_DIR = os.path.dirname(flexctl.__file__)
TF = 0.05          # simulated time of the simulation entry points, s (cheap runs)

# ------------------------------------------------------------------ value pools
class _Opaque:
    def __repr__(self):
        return "<opaque object>"


GENERIC_BAD = [None, "", "abc", b"\xff\xfe", [], [1.0, 2.0], (1, 2, 3), {}, {"a": 1},
               np.array([1.0, 2.0]), np.array([[1.0]]), np.array(["a"]), math.nan, math.inf,
               -math.inf, True, 1 + 1j, _Opaque(), 0, -1, 10 ** 400, -(10 ** 400)]

REAL_BAD = [math.nan, math.inf, -math.inf, 0.0, -0.0, -1.0, 1e-300, 5e-324, 1e300, -1e300, 1e30,
            1e-30, 1e10, 1e4, 1e-8, 10 ** 400, np.float32(2.0), np.int64(3), np.float64(1e200),
            np.nan, "1.0", True, None, 1 + 0j, np.array(1.0), np.array([1.0])]
INT_BAD = [0, -1, 1.5, 2.0, "3", None, True, 10 ** 9, 10 ** 400, np.int64(2), -(2 ** 63),
           np.array([1]), math.nan]
COUNT_BAD = [0, -1, 1.5, "3", None, True, 10 ** 8, 10 ** 400, np.int64(2), 3, math.nan]
CHOICE_BAD = ["nope", "", " ", None, 1, 1.0, np.array(["a", "b"]), np.array("x"), ["a"], b"a",
              _Opaque()]
NAME_BAD = [1, 1.5, None, "", b"name", ["a"], np.array(["a"]), _Opaque(), "a.b", "x$y"]
BOOL_BAD = [None, "yes", np.array([True, False]), 2, _Opaque()]


def log_uniform(rng, lo=-320, hi=308, sign=False):
    """A float with a random decimal exponent in [lo, hi] (random sign when ``sign``)."""
    v = float(10.0 ** rng.uniform(lo, hi))
    if sign and rng.random() < 0.5:
        v = -v
    return v


def bad_values(kind, rng, n=1):
    """``n`` draws of bad or extreme values for an argument of ``kind``."""
    out = []
    for _ in range(n):
        r = rng.random()
        if r < 0.35:
            v = GENERIC_BAD[rng.integers(len(GENERIC_BAD))]
        elif kind in ("pos", "nonneg", "real", "time"):
            if r < 0.75:
                v = REAL_BAD[rng.integers(len(REAL_BAD))]
            else:
                v = log_uniform(rng, sign=(kind == "real" or rng.random() < 0.2))
        elif kind == "int":
            v = INT_BAD[rng.integers(len(INT_BAD))]
        elif kind == "count":      # a number of runs: bad values, or small valid ones (work ~ count)
            v = COUNT_BAD[rng.integers(len(COUNT_BAD))]
        elif kind == "choice":
            v = CHOICE_BAD[rng.integers(len(CHOICE_BAD))]
        elif kind == "name":
            v = NAME_BAD[rng.integers(len(NAME_BAD))]
        elif kind == "bool":
            v = BOOL_BAD[rng.integers(len(BOOL_BAD))]
        elif kind == "array":
            v = _bad_array(rng)
        else:
            v = GENERIC_BAD[rng.integers(len(GENERIC_BAD))]
        out.append(v)
    return out


def _bad_array(rng):
    choices = [
        lambda: np.full(int(rng.integers(1, 6)), math.nan),
        lambda: np.full(int(rng.integers(1, 6)), math.inf),
        lambda: rng.normal(size=int(rng.integers(0, 7))) * 10.0 ** rng.uniform(-300, 300),
        lambda: rng.normal(size=(2, 3)),
        lambda: [1.0, "a"],
        lambda: [[1.0, 2.0], [3.0]],
        lambda: np.array([1e300, -1e300, 1e300]),
        lambda: np.zeros(0),
        lambda: "abc",
        lambda: np.array([1 + 1j, 2]),
    ]
    return choices[rng.integers(len(choices))]()


# ------------------------------------------------------------------ prebuilt objects
@functools.cache
def obj(name):
    """Cached valid objects the entries take as arguments."""
    if name == "link":
        return FlexibleLink(TABLE1, 1)
    if name == "link2":
        return FlexibleLink(TABLE1, 2)
    if name == "paper":
        return flexctl.paper_link()
    if name == "hybrid":
        return flexctl.hybrid_loop(obj("link"))
    if name == "pd_loop":
        return flexctl.hybrid_loop(obj("link"), smc=None)
    if name == "pd_linear":
        pd = flexctl.augmented_pd(obj("link"), nonlinear=False)
        return flexctl.hybrid_loop(obj("link"), pd=ct.linearize(pd, [], [0.0, 0.0, 0.0],
                                                                 copy_names=True, name="pd"),
                                   smc=None, plant="linear")
    if name == "fuzzy":
        return flexctl.fuzzy_loop(obj("link"), plant="linear")
    if name == "pd":
        return flexctl.augmented_pd(obj("link"))
    if name == "smc":
        return flexctl.pi_smc(obj("link"))
    if name == "response":
        return flexctl.simulate(obj("hybrid"), tf=1.0)
    if name == "fuzzy_response":
        return flexctl.simulate_batch("fuzzy", tf=1.0, outputs="all").response(0)
    if name == "shaper":
        return flexctl.zv_shaper(10.0, 0.01)
    if name == "lin":
        return obj("link").linear()
    if name == "batch":
        return flexctl.simulate_batch("pd", {"kp": [4.0, 5.0]}, tf=0.2)
    if name == "sweep_result":
        return flexctl.sweep({"kp": [4.0, 5.0]}, "pd", tf=0.2, workers=0, progress=False, figure=False)
    raise KeyError(name)


def bad_objects(kind, rng):
    """Wrong objects where a system, response, link, ... is expected."""
    pool = GENERIC_BAD + [obj("shaper"), ct.tf([1], [1, 1]), ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]]),
                          ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]], 0.1), TABLE1]
    if kind == "response":
        t = np.linspace(0, 1, 11)
        pool = pool + [
            ct.TimeResponseData(t, np.ones(11), output_labels=["y"], issiso=True),
            ct.TimeResponseData(t, np.full(11, math.nan), output_labels=["theta"], issiso=True),
            ct.TimeResponseData(t[:1], np.ones(1), output_labels=["theta"], issiso=True),
            ct.TimeResponseData(t, np.full((1, 11), math.inf), output_labels=["tau"], issiso=False),
            obj("batch"),
        ]
    if kind == "link":
        pool = pool + [obj("hybrid"), obj("lin")]
    if kind == "system":
        pool = pool + [obj("link"), ct.nlsys(lambda t, x, u, p: -x, None, inputs=1, outputs=1,
                                             states=1, dt=True)]
    return pool[rng.integers(len(pool))]


# ------------------------------------------------------------------ sanity checks
class Insane(AssertionError):
    """The call returned, but its result is not finite or breaks a stated property."""


def _nan_ok(path, allow_nan):
    return any(path.endswith(a) or path.endswith(f"[{a!r}]") for a in allow_nan)


def _finite_walk(value, path="result", allow_nan=(), depth=0):
    if depth > 6:
        return
    if isinstance(value, (bool, np.bool_, str, bytes, type(None))):
        return
    if isinstance(value, numbers.Number):
        if isinstance(value, numbers.Complex) and not math.isfinite(abs(value)):
            if not _nan_ok(path, allow_nan):
                raise Insane(f"{path} = {value!r} is not finite")
        return
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "fc" and not np.all(np.isfinite(value)):
            if not _nan_ok(path, allow_nan):
                raise Insane(f"{path} has non-finite entries")
        elif value.dtype == object:
            for i, v in enumerate(value.reshape(-1)[:50]):
                _finite_walk(v, f"{path}[{i}]", allow_nan, depth + 1)
        return
    if isinstance(value, ct.TimeResponseData):
        for attr in ("time", "outputs", "states", "inputs"):
            v = getattr(value, attr, None)
            if v is not None:
                _finite_walk(np.asarray(v, dtype=float), f"{path}.{attr}", allow_nan, depth + 1)
        return
    if isinstance(value, ct.InputOutputSystem):
        if isinstance(value, ct.StateSpace):
            for m in ("A", "B", "C", "D"):
                _finite_walk(np.asarray(getattr(value, m), dtype=float), f"{path}.{m}", allow_nan,
                             depth + 1)
        return
    if isinstance(value, FlexibleLink):
        check_link(value)
        return
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        for f in dataclasses.fields(value):
            _finite_walk(getattr(value, f.name), f"{path}.{f.name}", allow_nan, depth + 1)
        return
    if isinstance(value, tuple) and hasattr(value, "_fields"):
        for k in value._fields:
            _finite_walk(getattr(value, k), f"{path}.{k}", allow_nan, depth + 1)
        return
    if isinstance(value, dict):
        for k, v in list(value.items())[:200]:
            _finite_walk(v, f"{path}[{k!r}]", allow_nan, depth + 1)
        return
    if isinstance(value, (list, tuple)):
        for i, v in enumerate(value[:200]):
            _finite_walk(v, f"{path}[{i}]", allow_nan, depth + 1)
        return


def check_link(link):
    """A link's matrices are finite, M is symmetric positive definite, frequencies sane."""
    M = link.mass_matrix()
    K = link.stiffness_matrix()
    for nm, A in (("M", M), ("K", K), ("D", link.damping_matrix())):
        if not np.all(np.isfinite(A)):
            raise Insane(f"link.{nm} is not finite")
    if not np.allclose(M, M.T, rtol=1e-12, atol=0):
        raise Insane("M is not symmetric")
    try:
        np.linalg.cholesky(M)
    except np.linalg.LinAlgError:
        raise Insane("M is not positive definite") from None
    w = link.frequencies()
    if not (np.all(np.isfinite(w)) and np.all(w > 0)):
        raise Insane(f"frequencies {w} are not finite and positive")
    sysl = link.linear()
    if not np.all(np.isfinite(sysl.A)):
        raise Insane("link.linear().A is not finite")


def check_frequencies(w, n):
    w = np.asarray(w)
    if w.shape != (n,) or not np.all(np.isfinite(w)) or not np.all(w > 0) or not np.all(np.diff(w) > 0):
        raise Insane(f"frequencies {w} are not {n} finite, positive, ascending values")


_METRIC_NAN_OK = ("rise_time", "settling_time", "settling_time_2pct", "settling_time_5pct",
                  "settling_time_final_2pct", "settling_time_final_5pct", "peak_torque", "mean_torque",
                  "peak_tip_deflection", "residual_vibration")


def check_metrics(m):
    _finite_walk(m, "metrics", allow_nan=_METRIC_NAN_OK)


def check_batch(res):
    ok = ~np.asarray(res.diverged)
    for k, v in res.metrics.items():
        if isinstance(v, str) or k in _METRIC_NAN_OK:
            continue
        if not np.all(np.isfinite(np.asarray(v)[ok])):
            raise Insane(f"metrics[{k!r}] of a run not marked diverged is not finite")
    for k, v in res.outputs.items():
        if not np.all(np.isfinite(np.asarray(v)[ok])):
            raise Insane(f"outputs[{k!r}] of a run not marked diverged is not finite")


def check_sweep(res):
    err = res.table.get("error")
    ok = np.ones(len(res.table["controller"]), bool) if err is None else (err == "")
    ok &= ~res.table["diverged"].astype(bool)
    for k in ("iae", "ise", "steady_state_error", "overshoot"):
        if not np.all(np.isfinite(res.table[k][ok].astype(float))):
            raise Insane(f"sweep column {k!r} is not finite on a run that did not fail")


def check_fuzzy(F, L):
    F = np.asarray(F, dtype=float)
    if not np.all(np.isfinite(F)) or np.any(np.abs(F) > L * (1 + 1e-12)):
        raise Insane(f"fuzzy output {F} breaks |F| <= L = {L}")


def check_generic(result, _kwargs=None):
    _finite_walk(result)


# ------------------------------------------------------------------ entries
@dataclass
class Arg:
    """One argument of an entry: its name, kind, a valid value and other acceptable names."""

    name: str
    kind: str
    valid: object
    aliases: tuple = ()
    extra_bad: list = field(default_factory=list)


@dataclass
class Entry:
    """A public entry point: ``call(**kwargs)``; ``check(result, kwargs)`` for accepted calls."""

    name: str
    call: object
    args: list
    check: object = check_generic
    sim: bool = False

    def valid_kwargs(self):
        return {a.name: (a.valid() if callable(a.valid) and not isinstance(a.valid, type)
                         and not isinstance(a.valid, ct.InputOutputSystem) else a.valid)
                for a in self.args}


def _o(name):
    return lambda: obj(name)


_LINK_FIELDS = [f.name for f in dataclasses.fields(LinkParams)]


def _params_with(field_name, value):
    """TABLE1 with one field replaced (built inside the call, so its errors count)."""
    return lambda: TABLE1.replace(**{field_name: value})


def _call_link_params(**kw):
    return LinkParams(**kw)


def _link_kwargs():
    return {k: getattr(TABLE1, k) for k in _LINK_FIELDS}


def _method(objname, meth):
    def call(**kw):
        return getattr(obj(objname), meth)(**kw)
    return call


def _with_params(func):
    """Entries taking ``params``: a LinkParams built from the field arguments inside the call."""
    def call(**kw):
        fields_ = {k: kw.pop(k) for k in list(kw) if k in _LINK_FIELDS}
        if fields_:
            kw["params"] = TABLE1.replace(**fields_)
        return func(**kw)
    return call


def _toml_file(content: bytes) -> str:
    fd, path = tempfile.mkstemp(suffix=".toml", prefix="flexctl_campaign_")
    with os.fdopen(fd, "wb") as fh:
        fh.write(content)
    return path


TOML_CASES = [
    b"[link]\nlength = 1.22\nrho = 0.24\nEI = 11.82\nhub_inertia = 1.35\n",
    b"\xff\xfe\x00junk\x80\x81",
    b"[link]\nlength = 1.22\nrho = 0.24\nEI = " + b"9" * 400 + b"\nhub_inertia = 1.35\n",
    b"[link]\nlength = 1e300\nrho = 0.24\nEI = 11.82\nhub_inertia = 1.35\n",
    b"[link]\nlength = 1e-300\nrho = 0.24\nEI = 11.82\nhub_inertia = 1.35\n",
    b"[link]\nlength = 1.22\nrho = 0.24\nEI = 11.82\nhub_inertia = 1.35\npayload_mass = 1e300\n",
    b"[link]\nlength = 1.22\nrho = 0.24\nEI = 11.82\nhub_inertia = 1.35\npayload_inertia = 1e300\n",
    b"[link]\nlength = inf\nrho = 0.24\nEI = 11.82\nhub_inertia = 1.35\n",
    b"[link]\nlength = nan\nrho = 0.24\nEI = 11.82\nhub_inertia = 1.35\n",
    b"[link]\nlength = '1.22'\nrho = 0.24\nEI = 11.82\nhub_inertia = 1.35\n",
    b"[link]\nlength = 1.22\n",
    b"link = 3\n",
    b"[link]\nlength = 1.22\nrho = 0.24\nEI = 11.82\nhub_inertia = 1.35\ncolour = 'red'\n",
    b"not toml at all = = =\n",
    b"",
    b"[link]\nlength = [1, 2]\nrho = 0.24\nEI = 11.82\nhub_inertia = 1.35\n",
    b"[link]\nlength = 1.22\nrho = 1e-300\nEI = 11.82\nhub_inertia = 1.35\n",
]


def toml_values(rng):
    """A parameter-file path (content drawn from TOML_CASES) or a bad path-like value."""
    r = rng.random()
    if r < 0.75:
        content = TOML_CASES[rng.integers(len(TOML_CASES))]
        p = _toml_file(content)
        return p, (os.path.basename(p),)
    other = [0, None, 1.5, b"\xff", ["a"], "/nonexistent/flexctl.toml", tempfile.gettempdir(),
             "", np.array(["a"])]
    v = other[rng.integers(len(other))]
    return v, ("path", str(v)[:30] if isinstance(v, str) and v else "path")


def toml_text_values(rng):
    """TOML text (TOML_CASES decoded, undecodable bytes replaced) or a value that is not text."""
    if rng.random() < 0.75:
        return TOML_CASES[rng.integers(len(TOML_CASES))].decode("utf-8", "replace"), ("TOML text",)
    other = [0, None, 1.5, b"EI = 1.0", ["a"], np.array(["a"])]
    return other[rng.integers(len(other))], ("text",)


def _step_metrics_ref():
    return obj("response")


ENTRIES: list[Entry] = []


def entry(name, call, args, check=check_generic, sim=False):
    ENTRIES.append(Entry(name, call, args, check, sim))


# --- model
entry("LinkParams", _call_link_params,
      [Arg(k, "pos" if k in ("length", "rho", "EI", "hub_inertia") else "nonneg", getattr(TABLE1, k))
       for k in _LINK_FIELDS])
entry("LinkParams.replace", lambda **kw: TABLE1.replace(**kw),
      [Arg(k, "pos" if k in ("length", "rho", "EI", "hub_inertia") else "nonneg", getattr(TABLE1, k))
       for k in _LINK_FIELDS])
entry("load_params", lambda path: flexctl.load_params(path), [Arg("path", "toml", None)])
entry("parse_params", lambda text: flexctl.parse_params(text), [Arg("text", "toml_text", "EI = 9.5")])
entry("FlexibleLink", _with_params(lambda **kw: FlexibleLink(**kw)),
      [Arg("n_modes", "int", 1), Arg("shapes", "choice", "clamped-mass"),
       Arg("payload", "choice", "consistent"), Arg("name", "name", "link")]
      + [Arg(k, "pos" if k in ("length", "rho", "EI", "hub_inertia") else "nonneg", getattr(TABLE1, k))
         for k in _LINK_FIELDS if k != "hub_mass"],
      check=lambda r, kw: check_link(r))
entry("FlexibleLink(params=)", lambda params: FlexibleLink(params), [Arg("params", "object", TABLE1)],
      check=lambda r, kw: check_link(r))
entry("FlexibleLink.linear", _method("link", "linear"), [Arg("name", "name", "x")])
entry("FlexibleLink.nonlinear", _method("link", "nonlinear"), [Arg("name", "name", "x")])
entry("FlexibleLink.mass_matrix", _method("link2", "mass_matrix"), [Arg("delta", "array", [0.01, 0.0])])
entry("FlexibleLink.shape", _method("link2", "shape"),
      [Arg("x", "array", [0.0, 0.5, 1.22]), Arg("derivative", "int", 1)])
entry("FlexibleLink.accelerations", _method("link", "accelerations"),
      [Arg("q", "array", [0.1, 0.01]), Arg("qd", "array", [0.0, 0.0]), Arg("tau", "array", 1.0),
       Arg("nonlinear", "bool", True)])
entry("FlexibleLink.state_derivative", _method("link", "state_derivative"),
      [Arg("x", "array", [0.1, 0.01, 0.0, 0.0]), Arg("tau", "array", 1.0)])
entry("FlexibleLink.energy", _method("link", "energy"), [Arg("x", "array", [0.1, 0.01, 0.2, 0.0])])
entry("FlexibleLink.output", _method("link", "output"), [Arg("x", "array", [0.1, 0.01, 0.2, 0.0])])
entry("FlexibleLink.rigid_inertia", _method("link", "rigid_inertia"), [Arg("delta", "array", [0.01])])
entry("FlexibleLink.hub_coriolis", _method("link", "hub_coriolis"),
      [Arg("delta", "array", [0.01]), Arg("delta_dot", "array", [0.1]), Arg("theta_dot", "array", 1.0)])
entry("paper_link", lambda name: flexctl.paper_link(name), [Arg("name", "name", "link")])
entry("FlexibleLink.rhs", _method("link", "rhs"),
      [Arg("x", "array", [0.1, 0.01, 0.0, 0.0]), Arg("u", "array", [1.0], aliases=("tau",))])
entry("FlexibleLink.with_params", _method("link", "with_params"),
      [Arg("params", "object", {"link_EI": 20.0})], check=lambda r, kw: check_link(r))
# --- any plant (issue 22): the lumped link, stacks, the registry
_LUMPED = {"J_hub": 2e-3, "J_link": 4e-3, "K_s": 1.3, "B_hub": 4e-3, "B_link": 1e-3, "L": 0.42}
_LUMPED_ARGS = [Arg(k, "nonneg" if k.startswith("B_") else "pos", v) for k, v in _LUMPED.items()]


def check_plant(plant, _kw=None):
    """A plant built from valid-looking arguments: finite A, B and frequency."""
    sysl = plant.linear()
    for m in ("A", "B", "C"):
        if not np.all(np.isfinite(getattr(sysl, m))):
            raise Insane(f"plant.linear().{m} is not finite")
    if not math.isfinite(plant.frequency()):
        raise Insane(f"frequency {plant.frequency()} is not finite")


def _lumped(**kw):
    """A LumpedFlexLink whose LumpedParams is built from the field arguments inside the call."""
    fields_ = {k: kw.pop(k) for k in list(kw) if k in _LUMPED}
    return flexctl.LumpedFlexLink(flexctl.LumpedParams(**{**_LUMPED, **fields_}), **kw)


entry("LumpedParams", lambda **kw: flexctl.LumpedParams(**kw), _LUMPED_ARGS)
entry("LumpedParams.replace", lambda **kw: flexctl.LumpedParams(**_LUMPED).replace(**kw), _LUMPED_ARGS)
entry("LumpedFlexLink", _lumped, _LUMPED_ARGS + [Arg("name", "name", "link")], check=check_plant)
entry("LumpedFlexLink(params=)", lambda params: flexctl.LumpedFlexLink(params),
      [Arg("params", "object", flexctl.LumpedParams(**_LUMPED))], check=check_plant)
entry("LumpedFlexLink.rhs", lambda **kw: _lumped().rhs(**kw),
      [Arg("x", "array", [0.1, 0.01, 0.0, 0.0]), Arg("u", "array", [0.5])])
entry("LumpedFlexLink.output", lambda **kw: _lumped().output(**kw),
      [Arg("x", "array", [0.1, 0.01, 0.2, 0.0])])
entry("LumpedFlexLink.energy", lambda **kw: _lumped().energy(**kw),
      [Arg("x", "array", [0.1, 0.01, 0.2, 0.0])])
entry("LumpedFlexLink.linear", lambda **kw: _lumped().linear(**kw),
      [Arg("name", "name", "x"), Arg("outputs", "choice", "states")])
entry("LumpedFlexLink.nonlinear", lambda **kw: _lumped().nonlinear(**kw),
      [Arg("name", "name", "x"), Arg("params", "object", {"link_K_s": 2.0})])
entry("LumpedFlexLink.with_params", lambda **kw: _lumped().with_params(**kw),
      [Arg("params", "object", {"link_K_s": 2.0})], check=check_plant)
entry("stack_plants", lambda plants: flexctl.stack_plants(plants),
      [Arg("plants", "object", lambda: [_lumped(), _lumped(K_s=2.0)])], check=lambda r, kw: None)
entry("plant_class", lambda kind: flexctl.plant_class(kind), [Arg("kind", "choice", "lumped")],
      check=lambda r, kw: None)
entry("exact_frequencies", _with_params(lambda **kw: flexctl.exact_frequencies(**kw)),
      [Arg("n", "int", 3)] + [Arg(k, "pos" if k in ("length", "rho", "EI", "hub_inertia") else "nonneg",
                                  getattr(TABLE1, k)) for k in _LINK_FIELDS if k != "hub_mass"],
      check=lambda r, kw: check_frequencies(r, int(kw.get("n", 3))))
entry("exact_betas", lambda params, n: flexctl.exact_betas(params, n),
      [Arg("params", "object", TABLE1), Arg("n", "int", 2)])
entry("ModeShapes", lambda **kw: flexctl.ModeShapes(**kw),
      [Arg("length", "pos", 1.22), Arg("rho", "pos", 0.24), Arg("n", "int", 2),
       Arg("tip_mass", "nonneg", 0.045, aliases=("payload",)),
       Arg("tip_inertia", "nonneg", 0.0, aliases=("payload",))],
      check=lambda r, kw: (check_frequencies(r.betas, r.n), _finite_walk(r.coeffs)))
entry("transmission_zeros", lambda **kw: flexctl.transmission_zeros(**kw),
      [Arg("system", "system", _o("link")), Arg("output", "choice", "y_tip"),
       Arg("input", "choice", "tau")])
entry("is_minimum_phase", lambda **kw: flexctl.is_minimum_phase(**kw),
      [Arg("system", "system", _o("link")), Arg("output", "choice", "y_tip"),
       Arg("input", "choice", "tau"), Arg("rtol", "pos", 1e-9)])
entry("siso", lambda **kw: flexctl.siso(**kw),
      [Arg("system", "system", _o("lin")), Arg("output", "choice", "theta"),
       Arg("input", "choice", "tau")])
# --- fuzzy
entry("fuzzy_increment", lambda x, z, L: flexctl.fuzzy_increment(x, z, L),
      [Arg("x", "real", 0.3), Arg("z", "real", -0.1), Arg("L", "pos", 1.0)],
      check=lambda r, kw: check_fuzzy(r, float(kw["L"])))
def check_or(r, _kw):
    r = np.asarray(r, dtype=float)
    if not (np.all(np.isfinite(r)) and np.all((r >= 0) & (r <= 1))):
        raise Insane(f"Lukasiewicz OR {r} is not in [0, 1]")


entry("lukasiewicz_or", lambda a, b: flexctl.lukasiewicz_or(a, b),
      [Arg("a", "real", 0.3), Arg("b", "real", 0.5)], check=check_or)
entry("fuzzy_rule_base", lambda **kw: flexctl.fuzzy_rule_base(**kw),
      [Arg("L", "pos", 1.0), Arg("n_points", "int", 21), Arg("consequent", "choice", "box"),
       Arg("width", "pos", 0.5), Arg("ramp", "pos", 1e-9)], check=lambda r, kw: None)
entry("skfuzzy_increment", lambda x, z, L: flexctl.skfuzzy_increment(x, z, L),
      [Arg("x", "real", 0.3), Arg("z", "real", -0.1), Arg("L", "pos", 1.0)],
      check=lambda r, kw: check_fuzzy(r, float(kw["L"])))
_FPID = [Arg("kp", "real", 1.0), Arg("ki", "real", 2.0), Arg("kd", "real", 0.5),
         Arg("kupi", "real", 0.4), Arg("kud", "real", 0.2), Arg("L", "pos", 10.0),
         Arg("dt", "pos", 0.01)]
entry("fuzzy_pid", lambda **kw: flexctl.fuzzy_pid(**kw),
      _FPID + [Arg("L_d", "pos", 5.0), Arg("u_max", "pos", 10.0), Arg("name", "name", "c"),
               Arg("inputs", "object", ("r", "y")), Arg("outputs", "object", "u")])
entry("equivalent_pid", lambda **kw: flexctl.equivalent_pid(**kw),
      [Arg("kp", "real", 1.0), Arg("ki", "real", 2.0), Arg("kd", "real", 0.5),
       Arg("kupi", "real", 0.4), Arg("kud", "real", 0.2), Arg("dt", "pos", 0.01)])
entry("FuzzyBlockGains", lambda **kw: FuzzyBlockGains(**kw),
      [Arg("kp", "pos", 4000.0), Arg("ki", "nonneg", 2000.0), Arg("kd", "pos", 800.0),
       Arg("kupi", "pos", 1e-5), Arg("kud", "pos", 0.05), Arg("L", "pos", 1e6),
       Arg("L_d", "pos", 1e6), Arg("u_max", "pos", None), Arg("dt", "pos", 1e-3)])
entry("FuzzyBlockGains.at", lambda dt: flexctl.PAPER_FUZZY.hub.at(dt), [Arg("dt", "pos", 2e-3)])
entry("FuzzyDesign", lambda **kw: FuzzyDesign(**kw),
      [Arg("omega_r", "pos", 3.0), Arg("integral_time", "pos", 2.0), Arg("L_ratio", "pos", 1 / 3),
       Arg("vib_kp", "pos", 70.0), Arg("vib_kd", "pos", 18.0), Arg("L_vib", "pos", 1000.0)],
      check=lambda r, kw: _finite_walk(r, allow_nan=("vib_integral_time",)))   # inf: no integral
entry("design_preset", lambda **kw: flexctl.controllers.presets.design_preset(**kw),
      [Arg("design", "object", flexctl.controllers.presets.PAPER_FUZZY_DESIGN),
       Arg("link", "link", _o("link")),
       Arg("dt", "pos", 1e-3), Arg("kp", "pos", 4000.0), Arg("kd_hub", "pos", 800.0),
       Arg("kd_vib", "pos", 600.0), Arg("L_d", "pos", 1e6)],
      check=lambda r, kw: _finite_walk(r, allow_nan=("vib_integral_time",)))
entry("fuzzy_loop", lambda **kw: flexctl.fuzzy_loop(**kw),
      [Arg("link", "link", _o("link")), Arg("dt", "pos", 1e-3), Arg("plant", "choice", "linear"),
       Arg("vib_sign", "object", None), Arg("name", "name", "fz"),
       Arg("hub", "object", flexctl.PAPER_FUZZY.hub), Arg("vib", "object", flexctl.PAPER_FUZZY.vib)])
entry("sampled_hybrid_loop", lambda **kw: flexctl.sampled_hybrid_loop(**kw),
      [Arg("link", "link", _o("link")), Arg("dt", "pos", 1e-3), Arg("plant", "choice", "linear"),
       Arg("name", "name", "sh"), Arg("pd", "system", _o("pd")), Arg("smc", "system", _o("smc"))])
entry("vibration_sign", lambda link: flexctl.vibration_sign(link), [Arg("link", "link", _o("link"))])
entry("torque_alternation", lambda **kw: flexctl.torque_alternation(**kw),
      [Arg("response", "response", _o("fuzzy_response")), Arg("after", "real", 0.5),
       Arg("tol", "nonneg", 1e-6)])
entry("vibration_design", lambda **kw: flexctl.studies.tuning.vibration_design(**kw),
      [Arg("link", "link", _o("link")), Arg("omega_r", "pos", 3.0),
       Arg("kpf_grid", "array", [0.0, 50.0, 100.0]), Arg("kdf_grid", "array", [0.0, 10.0, 20.0])])
entry("tune_fuzzy", lambda **kw: flexctl.tune_fuzzy(**kw),
      [Arg("link", "link", _o("link")), Arg("dt", "pos", 1e-3), Arg("omegas", "array", (3.0,)),
       Arg("integral_times", "array", (2.0,)), Arg("L_ratios", "array", (1 / 3,)),
       Arg("L_vibs", "array", (1000.0,)), Arg("tau_cap", "pos", 10.0), Arg("tf", "time", TF),
       Arg("reference", "pos", 1.0), Arg("plant", "choice", "linear")],
      check=lambda r, kw: _finite_walk(r, allow_nan=_METRIC_NAN_OK), sim=True)
# --- hybrid
entry("augmented_pd", lambda **kw: flexctl.augmented_pd(**kw),
      [Arg("link", "link", _o("link")), Arg("kp", "pos", 5.0), Arg("kd", "pos", 5.0),
       Arg("nonlinear", "bool", True), Arg("reference_derivatives", "bool", False),
       Arg("name", "name", "pd")])
entry("augmented_pd(omega, zeta)", lambda **kw: flexctl.augmented_pd(**kw),
      [Arg("link", "link", _o("link")), Arg("omega", "pos", 2.0), Arg("zeta", "pos", 1.0)])
entry("pi_smc", lambda **kw: flexctl.pi_smc(**kw),
      [Arg("link", "link", _o("link")), Arg("lam", "pos", 10.0), Arg("phi", "pos", 0.1),
       Arg("ki", "pos", 10.0), Arg("ks", "pos", 4.0), Arg("law", "choice", "zero-offset"),
       Arg("washout", "pos", 0.02), Arg("reset_time", "pos", 1e-3),
       Arg("coupling_sign", "array", None), Arg("name", "name", "smc")])
entry("hybrid_loop", lambda **kw: flexctl.hybrid_loop(**kw),
      [Arg("link", "link", _o("link")), Arg("pd", "system", _o("pd")), Arg("smc", "system", _o("smc")),
       Arg("plant", "choice", "nonlinear"), Arg("name", "name", "h")])
entry("coupling_signs", lambda link: flexctl.coupling_signs(link), [Arg("link", "link", _o("link"))])
# --- issue 10: readings, presets, the literal law's offset
entry("from_imperial", lambda **kw: flexctl.from_imperial(**kw),
      [Arg("length", "pos", 4.0), Arg("rho", "pos", 0.005), Arg("EI", "pos", 28.6),
       Arg("hub_inertia", "pos", 1.0), Arg("payload_mass", "nonneg", 0.003),
       Arg("payload_inertia", "nonneg", 0.0085)])
entry("hybrid_peak_torque", lambda **kw: flexctl.hybrid_peak_torque(**kw),
      [Arg("link", "link", _o("link")), Arg("reference", "real", 1.0), Arg("kp", "pos", 5.0)])
entry("predicted_offset", lambda **kw: flexctl.predicted_offset(**kw),
      [Arg("response", "response", _o("response")), Arg("link", "link", _o("link")),
       Arg("kp", "pos", 5.0), Arg("lam", "pos", 10.0), Arg("phi", "pos", 0.1), Arg("ki", "pos", 10.0),
       Arg("ks", "pos", 4.0), Arg("law", "choice", "zero-offset")],
      check=lambda r, kw: _finite_walk(r, allow_nan=("Q",)))     # Q: NaN for laws with no conserved Q
# --- issue 15: identification (fit_link, export_c, CController and run_closed_loop compile C or
# fit for seconds; their bad input is covered in tests/test_identify.py and tests/test_codegen.py)
entry("free_vibration", lambda **kw: flexctl.free_vibration(**kw),
      [Arg("t", "array", np.linspace(0.0, 4.0, 801)),
       Arg("signal", "array", np.exp(-0.2 * np.linspace(0.0, 4.0, 801))
           * np.cos(14.0 * np.linspace(0.0, 4.0, 801)))])
entry("invert_frequency", lambda **kw: flexctl.invert_frequency(**kw),
      [Arg("omega", "pos", 13.97), Arg("initial", "object", TABLE1), Arg("parameter", "choice", "EI")],
      check=lambda r, kw: _finite_walk(r, allow_nan=("se",)))     # se: NaN when omega_se is not given
entry("RigRecord", lambda **kw: flexctl.RigRecord(**kw),
      [Arg("time", "array", np.linspace(0.0, 1.0, 11)),
       Arg("channels", "object", {"tau": np.zeros(11), "theta": np.zeros(11)})])
# --- simulation, metrics, batch, sweep
entry("simulate", lambda **kw: flexctl.simulate(**kw),
      [Arg("loop", "system", _o("hybrid")), Arg("tf", "time", TF), Arg("reference", "real", 1.0),
       Arg("dt", "pos", None), Arg("solver", "choice", None), Arg("method", "choice", "RK45"),
       Arg("rtol", "pos", 1e-6), Arg("atol", "pos", 1e-8), Arg("step", "pos", None),
       Arg("step_time", "nonneg", 0.0), Arg("initial_state", "array", None),
       Arg("params", "object", None), Arg("input_name", "choice", None),
       Arg("max_state", "pos", 1e6)], sim=True)
entry("simulate(fuzzy)", lambda **kw: flexctl.simulate(**kw),
      [Arg("loop", "system", _o("fuzzy")), Arg("tf", "time", TF), Arg("reference", "real", 1.0),
       Arg("dt", "pos", None), Arg("max_state", "pos", 1e6)], sim=True)
entry("simulate(pd linear)", lambda **kw: flexctl.simulate(**kw),
      [Arg("loop", "system", _o("pd_linear")), Arg("tf", "time", TF), Arg("reference", "real", 1.0),
       Arg("dt", "pos", None), Arg("initial_state", "array", None)], sim=True)
entry("simulate(fixed-step)", lambda **kw: flexctl.simulate(solver="fixed-step", **kw),
      [Arg("loop", "system", _o("pd_loop")), Arg("tf", "time", TF), Arg("reference", "real", 1.0),
       Arg("step", "pos", None), Arg("dt", "pos", None)], sim=True)
entry("step_metrics", lambda **kw: flexctl.step_metrics(**kw),
      [Arg("response", "response", _o("response")), Arg("reference", "real", 1.0),
       Arg("band", "pos", 0.02), Arg("residual_after", "nonneg", 0.5),
       Arg("settle_about", "choice", "reference"), Arg("output", "choice", "theta")],
      check=lambda r, kw: check_metrics(r))
entry("step_metrics_arrays", lambda **kw: flexctl.step_metrics_arrays(**kw),
      [Arg("t", "array", np.linspace(0, 1, 11)), Arg("theta", "array", 1 - np.exp(-np.linspace(0, 5, 11))),
       Arg("reference", "real", 1.0), Arg("band", "pos", 0.02), Arg("tau", "array", None),
       Arg("w_tip", "array", None), Arg("residual_after", "nonneg", 0.5),
       Arg("settle_about", "choice", "reference")],
      check=lambda r, kw: _finite_walk(r, allow_nan=tuple(f"[{k!r}]" for k in _METRIC_NAN_OK)))
_BATCH_PARAM_KEYS = ["kp", "kd", "reference", "link_EI", "link_damping", "link_payload_mass",
                     "link_rho", "link_length", "ks", "phi", "lam", "ki"]


def batch_param_values(rng):
    """A params dict for simulate_batch with one key set to a bad or extreme value."""
    k = _BATCH_PARAM_KEYS[rng.integers(len(_BATCH_PARAM_KEYS))]
    v = bad_values("pos", rng)[0]
    return {k: v}, ("params", k)


entry("simulate_batch", lambda **kw: flexctl.simulate_batch(**kw),
      [Arg("loop", "choice", "hybrid"), Arg("params", "batch_params", None),
       Arg("law", "choice", "zero-offset"), Arg("link", "link", None), Arg("plant", "choice", "nonlinear"),
       Arg("tf", "time", TF), Arg("step", "pos", None), Arg("output_step", "pos", None),
       Arg("dt", "pos", 1e-3), Arg("controller_model", "choice", "nominal"),
       Arg("outputs", "object", ("theta", "tau", "w_tip")), Arg("band", "pos", 0.02),
       Arg("residual_after", "nonneg", None), Arg("settle_about", "choice", "reference"),
       Arg("max_state", "pos", 1e6), Arg("chunk_size", "int", None)],
      check=lambda r, kw: check_batch(r), sim=True)
entry("simulate_batch(fuzzy)", lambda **kw: flexctl.simulate_batch("fuzzy", **kw),
      [Arg("params", "batch_params_fuzzy", None), Arg("plant", "choice", "nonlinear"),
       Arg("tf", "time", TF), Arg("dt", "pos", 1e-3), Arg("preset", "object", None)],
      check=lambda r, kw: check_batch(r), sim=True)
entry("BatchResult.response", lambda i: obj("batch").response(i), [Arg("i", "int", 1)])
entry("batch_params", lambda **kw: flexctl.sim.batch.batch_params(**kw),
      [Arg("loop", "choice", "hybrid"), Arg("law", "choice", "zero-offset")])


def sweep_grid_values(rng):
    keys = ["link_payload_mass", "kp", "link_EI_scale", "link_damping", "kd", "ks", "reference"]
    k = keys[rng.integers(len(keys))]
    vals = bad_values("pos", rng, 2)
    if rng.random() < 0.5:
        vals = [0.5, vals[0]]
    return {k: vals}, ("grid", k)


entry("sweep", lambda **kw: flexctl.sweep(workers=0, progress=False, figure=False, **kw),
      [Arg("grid", "sweep_grid", {"link_payload_mass": [0.0, 0.5]}), Arg("controllers", "choice", "pd"),
       Arg("monte_carlo", "count", None), Arg("seed", "int", 0), Arg("tf", "time", TF),
       Arg("dt", "pos", 1e-3), Arg("plant", "choice", "nonlinear"), Arg("reference", "real", None),
       Arg("band", "pos", 0.02), Arg("chunk", "int", 1000)],
      check=lambda r, kw: check_sweep(r), sim=True)
entry("parse_range", lambda text: flexctl.studies.sweeps.parse_range(text, "--payload"),
      [Arg("text", "object", "0:1:3", aliases=("--payload",))])
entry("parse_range(name)", lambda name: flexctl.studies.sweeps.parse_range("0:1:3", name),
      [Arg("name", "name", "--payload")])
entry("compare", lambda **kw: flexctl.compare(figures=False, workers=0, **kw),
      [Arg("plant", "choice", "consistent"), Arg("tf", "time", 0.2), Arg("dt", "pos", 1e-3),
       Arg("controllers", "object", ["PD only"]), Arg("reference", "real", 1.0),
       Arg("band", "pos", 0.02), Arg("residual_after", "nonneg", 0.05),
       Arg("engine", "choice", "batch")],
      check=lambda r, kw: _finite_walk(r.metrics, "metrics", allow_nan=_METRIC_NAN_OK), sim=True)
# --- sampling
entry("sampled", lambda **kw: flexctl.sampled(**kw),
      [Arg("system", "system", _o("lin")), Arg("dt", "pos", 1e-3), Arg("method", "choice", None),
       Arg("substeps", "int", None), Arg("max_phase", "pos", 0.1), Arg("name", "name", None)])
entry("sampled(nonlinear)", lambda **kw: flexctl.sampled(obj("link").nonlinear(), **kw),
      [Arg("dt", "pos", 1e-3), Arg("substeps", "int", None), Arg("max_phase", "pos", 0.1)])
entry("rk4_substeps", lambda **kw: flexctl.rk4_substeps(**kw),
      [Arg("system", "system", _o("lin")), Arg("dt", "pos", 1e-3), Arg("max_phase", "pos", 0.1),
       Arg("x0", "array", None), Arg("u0", "array", None)])
entry("zoh_matrices", lambda **kw: flexctl.zoh_matrices(**kw),
      [Arg("A", "array", [[0.0, 1.0], [-4.0, -0.1]]), Arg("B", "array", [[0.0], [1.0]]),
       Arg("dt", "pos", 0.1)])
# --- analysis
entry("channel_tf", lambda **kw: flexctl.channel_tf(**kw),
      [Arg("link", "link", _o("link")), Arg("output", "choice", "y_tip"), Arg("scale", "real", 1.0)])
entry("pole_zero_table", _with_params(lambda **kw: flexctl.pole_zero_table(**kw)),
      [Arg("modes", "object", 1), Arg("payload", "choice", "consistent"),
       Arg("shapes", "choice", "clamped-mass"), Arg("length", "pos", 1.22), Arg("EI", "pos", 11.82)],
      check=lambda r, kw: _finite_walk(r, allow_nan=("['max_rhp_zero']",)))
entry("analyze", lambda **kw: flexctl.analyze(None, **kw),
      [Arg("modes", "object", 1), Arg("payload", "choice", "consistent"), Arg("params", "object", TABLE1),
       Arg("shapes", "choice", "clamped-mass"), Arg("kp", "pos", 5.0), Arg("kd", "pos", 5.0)],
      check=lambda r, kw: _finite_walk(r.table, allow_nan=("['max_rhp_zero']",)), sim=True)
entry("parse_modes", lambda text: flexctl.analysis.parse_modes(text),
      [Arg("text", "object", "1..2", aliases=("modes",))])
# --- shaping
entry("Shaper", lambda **kw: flexctl.Shaper(**kw),
      [Arg("times", "array", [0.0, 0.3]), Arg("amplitudes", "array", [0.5, 0.5]),
       Arg("name", "name", "s")])
entry("zv_shaper", lambda **kw: flexctl.zv_shaper(**kw),
      [Arg("omega", "pos", 10.0), Arg("zeta", "nonneg", 0.05)])
entry("zvd_shaper", lambda **kw: flexctl.zvd_shaper(**kw),
      [Arg("omega", "pos", 10.0), Arg("zeta", "nonneg", 0.05)])
entry("convolve_shapers", lambda a, b: flexctl.convolve_shapers(a, b),
      [Arg("a", "object", _o("shaper")), Arg("b", "object", _o("shaper"))])
entry("design_shaper", lambda **kw: flexctl.design_shaper(**kw),
      [Arg("system", "system", _o("link2")), Arg("kind", "choice", "zvd"), Arg("modes", "int", 1),
       Arg("max_zeta", "pos", 0.7)])
entry("residual_vibration", lambda **kw: flexctl.residual_vibration(**kw),
      [Arg("shaper", "object", _o("shaper")), Arg("omega", "array", [5.0, 10.0]),
       Arg("zeta", "nonneg", 0.01)])
entry("shape_reference", lambda **kw: flexctl.shape_reference(**kw),
      [Arg("shaper", "object", _o("shaper")), Arg("t", "array", np.linspace(0, 1, 11)),
       Arg("r", "array", np.ones(11)), Arg("initial", "real", 0.0), Arg("hold", "choice", "linear")])
entry("shaped_step", lambda **kw: flexctl.shaped_step(**kw),
      [Arg("shaper", "object", _o("shaper")), Arg("t", "array", np.linspace(0, 1, 11)),
       Arg("amplitude", "real", 1.0), Arg("hold", "choice", "linear")])
entry("shaped_response", lambda **kw: flexctl.shaped_response(**kw),
      [Arg("loop", "system", _o("pd_linear")), Arg("shaper", "object", _o("shaper")),
       Arg("tf", "time", TF), Arg("reference", "real", 1.0), Arg("dt", "pos", None)], sim=True)
entry("mode_parameters", lambda **kw: flexctl.controllers.shaping.mode_parameters(**kw),
      [Arg("system", "system", _o("link")), Arg("max_zeta", "pos", 0.7)])
# --- lqr
entry("lqr_weights", lambda **kw: flexctl.lqr_weights(**kw),
      [Arg("link", "link", _o("link")), Arg("theta", "pos", 1.0), Arg("w_tip", "nonneg", 1e4),
       Arg("theta_dot", "nonneg", 0.0), Arg("w_tip_dot", "nonneg", 0.0), Arg("delta", "nonneg", 0.0)])
entry("lqr_gain", lambda **kw: flexctl.lqr_gain(**kw),
      [Arg("link", "link", _o("link")), Arg("Q", "array", None), Arg("R", "pos", 0.01)])
entry("lqr_controller", lambda **kw: flexctl.lqr_controller(**kw),
      [Arg("link", "link", _o("link")), Arg("K", "array", [10.0, 1.0, 5.0, 0.5]), Arg("name", "name", "k")])
entry("lqr_loop", lambda **kw: flexctl.lqr_loop(**kw),
      [Arg("link", "link", _o("link")), Arg("Q", "array", None), Arg("R", "pos", 0.01),
       Arg("plant", "choice", "linear"), Arg("name", "name", "l")])
# --- lqg and the controller registry (issue 22)
entry("LqgSpec", lambda **kw: flexctl.LqgSpec(**kw),
      [Arg("theta", "pos", 1.0), Arg("w_tip", "nonneg", 0.0), Arg("theta_dot", "nonneg", 0.0),
       Arg("w_tip_dot", "nonneg", 10.0), Arg("delta", "nonneg", 0.0), Arg("R", "pos", 0.01),
       Arg("QN", "pos", 1.0), Arg("RN", "array", (1e-6, 1e-6)), Arg("measure", "choice", "y_tip")])
entry("lqg_design", lambda **kw: flexctl.lqg_design(**kw),
      [Arg("link", "link", _o("link")), Arg("spec", "object", None)])
entry("lqg_loop", lambda **kw: flexctl.lqg_loop(**kw),
      [Arg("link", "link", _o("link")), Arg("spec", "object", None), Arg("plant", "choice", "linear"),
       Arg("name", "name", "g")])
entry("get_controller", lambda **kw: flexctl.get_controller(**kw), [Arg("name", "choice", "LQG")])
entry("match_peak_torque", lambda **kw: flexctl.match_peak_torque(**kw),
      [Arg("link", "link", _o("link")), Arg("peak_torque", "pos", 8.0), Arg("reference", "pos", 1.0),
       Arg("tf", "time", 1.0), Arg("dt", "pos", 5e-3), Arg("bracket", "object", (1e-4, 1e2)),
       Arg("rtol", "pos", 1e-3), Arg("max_iter", "int", 50)], sim=True)

entry("SweepResult.column", lambda controller, name: obj("sweep_result").column(controller, name),
      [Arg("controller", "choice", "pd"), Arg("name", "choice", "iae")])
entry("FuzzyPreset.blocks", lambda **kw: flexctl.PAPER_FUZZY.blocks(**kw),
      [Arg("dt", "pos", 2e-3), Arg("hub_name", "name", "h"), Arg("vib_name", "name", "v")])
entry("FuzzyBlockGains.block", lambda **kw: flexctl.PAPER_FUZZY.vib.block(**kw),
      [Arg("dt", "pos", 2e-3), Arg("name", "name", "v"), Arg("inputs", "object", ("r", "y")),
       Arg("outputs", "object", "u")])
entry("LinkParams.from_toml", lambda path: LinkParams.from_toml(path), [Arg("path", "toml", None)])

ENTRY_BY_NAME = {e.name: e for e in ENTRIES}


# ------------------------------------------------------------------ drawing and classifying
def draw(arg: Arg, rng):
    """A bad/extreme value for ``arg`` and the names an error message may use for it."""
    names = (arg.name,) + tuple(arg.aliases)
    if arg.kind == "toml":
        return toml_values(rng)
    if arg.kind == "toml_text":
        return toml_text_values(rng)
    if arg.kind == "batch_params":
        return batch_param_values(rng)
    if arg.kind == "batch_params_fuzzy":
        k = ["hub_kp", "hub_L", "vib_kd", "link_EI", "link_rho", "reference", "hub_u_max"][rng.integers(7)]
        return {k: bad_values("pos", rng)[0]}, ("params", k)
    if arg.kind == "sweep_grid":
        return sweep_grid_values(rng)
    if arg.kind in ("system", "response", "link", "object"):
        if rng.random() < 0.3:
            return bad_values("real", rng)[0], names
        return bad_objects(arg.kind, rng), names
    if arg.kind == "time":
        return bad_values("pos", rng)[0], names
    return bad_values(arg.kind, rng)[0], names


def _raised_in_flexctl(exc):
    tb = traceback.extract_tb(exc.__traceback__)
    if not tb:
        return False
    return tb[-1].filename.startswith(FLEXCTL_DIR)


def _short(v):
    s = repr(v)
    return s if len(s) < 80 else s[:77] + "..."


OUTCOMES = ("clean", "accepted", "vague", "crash", "insane", "hang")


def classify(entry_: Entry, kwargs, names):
    """Run ``entry_`` with ``kwargs``; return (outcome, detail)."""
    try:
        result = entry_.call(**kwargs)
    except SimulationError as exc:
        if _raised_in_flexctl(exc):
            return "clean", f"SimulationError: {str(exc)[:160]}"
        return "vague", f"SimulationError outside flexctl: {str(exc)[:160]}"
    except (ValueError, TypeError) as exc:
        msg = str(exc)
        if isinstance(exc, np.linalg.LinAlgError):
            return "crash", f"LinAlgError: {msg[:160]}"
        if not _raised_in_flexctl(exc):
            where = traceback.extract_tb(exc.__traceback__)[-1].filename
            return "vague", f"{type(exc).__name__} from {where}: {msg[:160]}"
        if not any(n and n in msg for n in names):
            return "vague", f"{type(exc).__name__} not naming {names}: {msg[:160]}"
        return "clean", f"{type(exc).__name__}: {msg[:160]}"
    except KeyboardInterrupt:
        raise
    except TimeoutError_ as exc:
        raise exc
    except BaseException as exc:  # noqa: BLE001 - a crash of any kind is what we count
        if isinstance(exc, TimeoutError_):
            raise
        tb = traceback.extract_tb(exc.__traceback__)
        where = f"{tb[-1].filename}:{tb[-1].lineno}" if tb else "?"
        return "crash", f"{type(exc).__name__} at {where}: {str(exc)[:160]}"
    try:
        entry_.check(result, kwargs)
    except Insane as exc:
        return "insane", str(exc)[:200]
    except Exception as exc:  # noqa: BLE001 - a check that cannot run on the result
        return "insane", f"result check failed: {type(exc).__name__}: {str(exc)[:160]}"
    return "accepted", ""


class TimeoutError_(Exception):
    """Raised by the campaign's alarm when a case runs too long (a hang)."""


def cleanup_temp_files():
    for p in Path(tempfile.gettempdir()).glob("flexctl_campaign_*.toml"):
        try:
            p.unlink()
        except OSError:
            pass
