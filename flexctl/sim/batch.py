r"""Many closed loops of one structure at once: :func:`simulate_batch`.

The python-control path (``simulate(hybrid_loop(...))``,
``simulate(fuzzy_loop(...))``) is the reference for correctness; it costs
about a second per 10 s hybrid loop (five for the fuzzy loop), mostly
python-control's per-call overhead. :func:`simulate_batch` runs B loops
of the same structure together, every signal an array of shape (B,), with
the *same* functions as the IO systems:

=====================  ==================================================
block                  function (shared with the nlsys callbacks)
=====================  ==================================================
link                   :func:`flexctl.plant.model.link_state_derivative`,
                       :func:`flexctl.plant.model.link_output` (per-element
                       matrices from :func:`flexctl.plant.model.stack_link_arrays`)
augmented PD           :func:`flexctl.controllers.hybrid.augmented_pd_torque` with
                       :func:`flexctl.plant.model.rigid_inertia`,
                       :func:`flexctl.plant.model.hub_coriolis`
PI sliding mode        :func:`flexctl.controllers.hybrid.smc_surface`,
                       :func:`flexctl.controllers.hybrid.pi_smc_torque`,
                       :func:`flexctl.controllers.hybrid.pi_smc_rate`
fuzzy PI+D             :func:`flexctl.controllers.fuzzy_pid.fuzzy_pid_step`
                       (:func:`flexctl.controllers.fuzzy.fuzzy_block`)
integration            :func:`flexctl.sampling.rk4_step`,
                       :func:`flexctl.sampling.zoh_step`
metrics                :func:`flexctl.step_metrics_arrays`
                       (metrics-only runs: accumulated by
                       :class:`flexctl.sim.engines.MetricsRecorder`)
=====================  ==================================================

Only the wiring is written here, and it is that of
:func:`flexctl.hybrid_loop` / :func:`flexctl.fuzzy_loop`
(the controllers read the link outputs named theta, theta_dot, delta_i,
delta_i_dot, w_tip; τ = u_r + u_f; u_f = s·u_vib with
s = :func:`~flexctl.vibration_sign`; the sliding mode's signs
from :func:`~flexctl.coupling_signs`).

Engines (``engine=``): the numpy implementation above; optional numba
kernels (:mod:`flexctl.sim._numba_continuous`, ``pip install flexctl[fast]``)
for large batches; the plain-float engine (:mod:`flexctl.sim.engine_scalar`,
the laws and rk4_step above on Python floats, the link transcribed) for a
few runs. Both are second implementations of the loop math, tested against
the numpy one.

Integration (stated in ``BatchResult.info``):

- continuous loops (``"hybrid"``, ``"pd"``): fixed-step RK4, outputs every
  ``output_step`` (5 ms, the grid of :func:`flexctl.simulate`), step
  h = ``output_step``/m with m = ⌈output_step/step⌉ and default step
  min(5 ms, 0.5/max|λ|) — the rule of ``simulate(..., solver="fixed-step")``
  — with max|λ| the larger of the undamped ω_max and the fastest eigenvalue
  of the linearized closed loops (:func:`stable_step`: plant damping and
  gains included, so a stiff but stable run is not flagged as diverged);
  at most ``MAX_BATCH_STEPS`` (500 000) steps per run;
- the PI laws (default ``solver="switching"``): the switching-aware RK4 of
  :mod:`flexctl.sim.switching` (branches frozen per step, the reset decay
  outside the layer applied exactly, each crossing of |σ| = 1 located on
  σ's Hermite cubic and the step split there), default step
  min(2.5 ms, 0.25/max|λ|) (:data:`SWITCHING_STEP`,
  :data:`SWITCHING_STEP_FACTOR` of the stability bound: an accuracy rule;
  ``reset_time`` does not limit it). With
  ``solver="fixed-step"`` they take classical RK4 with the step also
  ≤ ``reset_time`` (1 ms: the decay −I/ε resolved, |λh| ≤ 1);
- ``"fuzzy"``: the sampled scheme of :func:`~flexctl.fuzzy_loop`
  at ``dt`` (1 ms): controllers at nT, τ held, the link integrated over the
  period by RK4 with :func:`~flexctl.sampling.rk4_substeps` substeps (exact
  ZOH for the linear plant).
"""

from __future__ import annotations

import inspect
import math
import threading
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from .._guards import MAX_BATCH_STEPS, check_step_count, grid_points
from .._trace import Trace
from .._validate import check_choice, check_int, check_positive, show
from ..controllers.hybrid import (
    augmented_pd,
    coupling_signs,
    pi_smc,
)
from ..controllers.presets import PAPER_FUZZY, FuzzyPreset, vibration_sign
from ..guards import warn_reference
from ..loops import loop_outputs, undamped_step_bound
from ..plant.model import (
    _FIELDS,
    PARAM_PREFIX,
    FlexibleLink,
    LinkArrays,
    cached_link,
    check_link,
    default_link,
    stack_link_arrays,
)
from ..progress import bar
from ..sampling import _substeps_for, central_jacobian, zoh_matrices
from ..sim.metrics import METRIC_FIELDS, step_metrics_arrays
from ..sim.scales import resolve_scales, scale_base
from ..sim.simulation import FIXED_STEP, MAX_STATE, OUTPUT_STEP, _grid
from ..vocabulary import (
    ACTUATIONS,
    BATCH_ENGINES,
    CONTINUOUS_SOLVERS,
    CONTROLLER_MODELS,
    LAW_LEAKS,
    LAW_NO_INTEGRAL,
    LAW_SATURATES,
    LOOPS,
    PI_LAWS,
    PLANTS,
    SMC_LAWS,
    residual_window,
)
from .engine_continuous import rest_jacobian, run_continuous
from .engine_fuzzy import run_fuzzy
from .engine_scalar import run_continuous_scalar, run_fuzzy_scalar
from .engines import EngineInput, MetricsRecorder, SeriesRecorder
from .reference import parse_reference, reference_path

__all__ = ["simulate_batch", "BatchResult", "batch_params", "LOOPS", "CONTROLLER_MODELS",
           "METRIC_SIGNALS", "MEMORY_BUDGET", "METRICS_CHUNK", "STREAM_CHUNK"]

#: Outputs the metrics are computed from (always recorded).
METRIC_SIGNALS = ("theta", "tau", "w_tip")
#: The switching-aware integrator's default step is at most this fraction of the stability
#: bound 0.5/max|λ| (i.e. |λ|h ≤ 0.25) ...
SWITCHING_STEP_FACTOR = 0.5
#: ... and at most this, s. Measured on 20 random draws of gains and references (5 s, Table 1,
#: against solve_ivp at rtol 1e-10): worst |θ error| 1.5e-6 rad at 5 ms (the paper law, whose
#: zero eigenvalue keeps every error), 9e-8 rad at 2.5 ms; the error is RK4's smooth h⁴ term.
SWITCHING_STEP = 2.5e-3
#: ``engine="auto"`` runs batches of at most this many runs on the plain-float engine
#: (:mod:`flexctl.sim.engine_scalar`, one run at a time): measured on compare's 10 s loops
#: (benchmarks/bench_scalar.py), a run costs 0.02–0.14 s of CPU there against 0.14–0.87 s on
#: the numpy engine, whose per-step overhead is shared by the batch: one call of B runs on
#: either engine costs about the same at B = 7–10, depending on the loop.
SCALAR_AUTO_MAX_RUNS = 8
#: Above it, ``engine="auto"`` runs numba (when installed) from this many runs on, once its kernels are
#: compiled and cached on this machine: below it the numpy engine finishes before numba is
#: imported and its cached kernels loaded (~0.5 s) ...
NUMBA_AUTO_MIN_RUNS = 64
#: ... and, before the first compilation (6–20 s per loop structure), from this many runs on.
NUMBA_AUTO_COLD_RUNS = 5000
#: Bytes of recorded data (series, their transposed copy, metric accumulators) per chunk of
#: runs when ``chunk_size`` is None.
MEMORY_BUDGET = 512 * 2**20
#: Most runs per chunk of a metrics-only batch (``outputs=()``) when ``chunk_size`` is None:
#: memory then stays constant in B, the chunks' buffers are reused instead of fresh memory
#: (first touches dominated the larger chunks: 2000 runs took 1.5x the time per run of 1000
#: with the numba fuzzy engine), and the numpy engines' per-call cost is still amortized
#: (1000 and 2000 runs per chunk equally fast).
METRICS_CHUNK = 1024
#: The same for the numpy continuous engine with θ streamed (``settle_about="reference"``: no θ
#: series, ~3 kB per run in the recorder): larger chunks amortize numpy's per-call cost (the
#: right-hand side: 92 ns per run at 1024 runs, 71 at 2048, 58 at 4096, measured; 2048 keeps
#: the peak of a 10 000-run sweep under that of 1024 runs with the θ series).
STREAM_CHUNK = 2048

_PLANT = tuple(PARAM_PREFIX + f for f in _FIELDS)
_PLANT_POSITIVE = {PARAM_PREFIX + f for f in ("length", "rho", "EI", "hub_inertia")}
_PD = ("kp", "kd")
_SMC_PI = ("lam", "phi", "ki", "ks", "washout", "reset_time")
_SMC_SIGN = ("lam", "phi", "ks")
_FUZZY_FIELDS = ("kp", "ki", "kd", "kupi", "kud", "L", "L_d", "u_max")
_FUZZY = tuple(f"{b}_{f}" for b in ("hub", "vib") for f in _FUZZY_FIELDS)
#: Metric fields that depend on the run (NaN for a diverged run).
_RUN_METRICS = tuple(k for k in METRIC_FIELDS
                     if k not in ("reference", "band", "settle_about", "residual_after", "final_time"))


def _defaults(func, names):
    sig = inspect.signature(func).parameters
    return {k: float(sig[k].default) for k in names}


#: Controller defaults, read from the IO-system factories (one source).
_PD_DEFAULTS = _defaults(augmented_pd, _PD)
_SMC_DEFAULTS = _defaults(pi_smc, _SMC_PI)


def batch_params(loop: str, law: str = "zero-offset") -> tuple[str, ...]:
    """Names accepted in ``params`` of :func:`simulate_batch` for a loop (and law).

    ``reference`` [rad]; the link's ``link_*`` fields (:class:`flexctl.LinkParams`,
    SI units; the plant); ``kp``, ``kd`` (augmented PD); ``lam``, ``phi``,
    ``ki``, ``ks``, ``washout``, ``reset_time`` (PI sliding mode; the sign law
    takes ``lam``, ``phi``, ``ks``); ``hub_*``/``vib_*`` with the fields of
    :class:`flexctl.controllers.presets.FuzzyBlockGains` (fuzzy loop). Each
    ``link_<field>`` may be given instead as ``link_<field>_scale``, a factor on
    the nominal link's field (:data:`flexctl.sim.scales.SCALE_KEYS`, not listed here).
    """
    loop = check_choice("loop", loop, LOOPS)
    law = check_choice("law", law, SMC_LAWS)
    if loop == "fuzzy":
        return ("reference",) + _PLANT + _FUZZY
    if loop == "pd":
        return ("reference",) + _PLANT + _PD
    return ("reference",) + _PLANT + _PD + (_SMC_SIGN if law == "sign" else _SMC_PI)


# --------------------------------------------------------------------------
# Result
# --------------------------------------------------------------------------
@dataclass
class BatchResult:
    """What :func:`simulate_batch` computed, for B runs on one time grid.

    Attributes
    ----------
    loop : str
        ``"hybrid"``, ``"pd"`` or ``"fuzzy"``.
    law : str or tuple of str or None
        Sliding-mode law (per run when a sequence was given); None otherwise.
    plant : str
        ``"nonlinear"`` or ``"linear"``.
    time : ndarray, shape (T,)
        Output times, s.
    outputs : dict
        Output name → ndarray (B, T) for the kept outputs (NaN for diverged runs).
    metrics : dict
        :class:`flexctl.StepMetrics` field → ndarray (B,) (NaN for diverged runs).
    params : dict
        Every parameter of the runs, name → ndarray (B,) (defaults filled in).
    diverged : ndarray of bool, shape (B,)
        Runs whose state became non-finite or exceeded ``max_state``.
    output_labels : list of str
        All outputs of the loop, in the order of the python-control loop.
    info : dict
        Integration (``solver``, ``step``/``dt``, ``substeps``, ``output_step``),
        ``n_models`` (distinct plants built), ``chunk_size``, ``engine``,
        ``threads`` (chunks run side by side) and ``wall_time`` [s].
    """

    loop: str
    law: object
    plant: str
    time: np.ndarray
    outputs: dict
    metrics: dict
    params: dict
    diverged: np.ndarray
    output_labels: list
    info: dict = field(default_factory=dict)

    def __repr__(self) -> str:     # short: no arrays
        from ..readout import repr_batch

        return repr_batch(self)

    def __len__(self) -> int:
        return int(self.diverged.size)

    def response(self, i: int):
        """Run ``i`` as a ``control.TimeResponseData`` with the kept outputs (all by ``outputs="all"``).

        Same output names and order as the python-control loop; input
        ``theta_ref``; no states. ``self.trace(i).to_response()``.
        """
        return self.trace(i).to_response()

    def trace(self, i: int):
        """Run ``i`` as plain arrays (:class:`flexctl._trace.Trace`), without python-control.

        The data of :meth:`response` (``time``, ``outputs`` (n, T), ``output_labels``, the input
        ``theta_ref``); :func:`flexctl.step_metrics` and the figures read it as a response, and
        ``.to_response()`` gives the ``control.TimeResponseData``.
        """
        i = check_int("i", i, -len(self), len(self) - 1)
        names = [s for s in self.output_labels if s in self.outputs]
        Y = np.array([self.outputs[s][i] for s in names])
        U = np.full((1, self.time.size), float(self.params["reference"][i]))
        return Trace(self.time, Y, names, U, ["theta_ref"], sysname=f"batch_{self.loop}[{i}]",
                     title=f"Batch response {i} ({self.loop})")

    def to_frame(self):
        """The runs as a ``pandas.DataFrame``: one row per run, the columns of :meth:`rows`
        (the parameters in their units, ``diverged``, the metrics of :class:`flexctl.StepMetrics`)."""
        import pandas as pd

        rows = self.rows()
        return pd.DataFrame(rows, columns=list(rows[0]) if rows else None)

    def rows(self) -> list[dict]:
        """One dict per run: its parameters, ``diverged`` and the metrics (for CSV tables)."""
        keys = list(self.params)
        mkeys = [k for k in METRIC_FIELDS if k not in keys]
        out = []
        for b in range(len(self)):
            row = {k: _py(self.params[k][b]) for k in keys}
            row["diverged"] = bool(self.diverged[b])
            for k in mkeys:
                v = self.metrics[k]
                row[k] = v if isinstance(v, str) else _py(v[b])
            out.append(row)
        return out


def _py(v):
    return v.item() if isinstance(v, np.generic) else v


# --------------------------------------------------------------------------
# Validation and preparation
# --------------------------------------------------------------------------
def _as_values(name, value):
    try:
        if isinstance(value, (str, bytes)) or value is None or np.iscomplexobj(value):
            raise TypeError
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"params[{name!r}] must be a number or a 1-D array of numbers, got "
                         f"{show(value)}.") from None
    if arr.ndim > 1:
        raise ValueError(f"params[{name!r}] must be a number or a 1-D array (one value per run), "
                         f"got shape {arr.shape}.")
    if arr.ndim == 1 and arr.size == 0:
        raise ValueError(f"params[{name!r}] is empty: give at least one value.")
    return arr


def _check_range(name, arr):
    bad = None
    if name == "reference":
        ok = np.isfinite(arr) & (arr != 0.0)
        rng = "finite and non-zero (rad)"
    elif name.endswith("_u_max"):
        ok = arr > 0.0
        rng = "in (0, inf]"
    elif name in ("hub_ki", "vib_ki", "vib_kupi", "vib_kud") or (
            name in _PLANT and name not in _PLANT_POSITIVE):
        # vib_kupi = vib_kud = 0: the vibration block's output is 0 (the hub-only loop)
        ok = np.isfinite(arr) & (arr >= 0.0)
        rng = "in [0, inf)"
    else:
        ok = np.isfinite(arr) & (arr > 0.0)
        rng = "in (0, inf)"
    if not np.all(ok):
        bad = float(arr[~ok].reshape(-1)[0]) if arr.ndim else float(arr)
        raise ValueError(f"params[{name!r}] must be {rng}, got {bad!r}.")


def _check_params(params, allowed, loop, law):
    if params is None:
        params = {}
    if not isinstance(params, Mapping):
        raise TypeError(f"params must be a mapping of parameter name to value(s), got "
                        f"{type(params).__name__}.")
    values = {}
    for name, value in params.items():
        if not isinstance(name, str):
            raise TypeError(f"params keys must be parameter names (str), got {show(name)}.")
        scale = scale_base(name) is not None
        if name not in allowed and not scale:
            what = f"loop {loop!r}" + (f" with law {law!r}" if loop == "hybrid" else "")
            raise ValueError(f"params has unknown key {name!r} for {what}; accepted keys are "
                             f"{', '.join(allowed)} (and link_<field>_scale, a factor on the link's "
                             "<field>, e.g. link_EI_scale).")
        arr = _as_values(name, value)
        if not scale:                  # a scale's range: resolve_scales, the one parser
            _check_range(name, arr)
        values[name] = arr
    sizes = {k: v.size for k, v in values.items() if v.ndim == 1}
    if len(set(sizes.values())) > 1:
        (k1, n1), (k2, n2) = sorted(sizes.items(), key=lambda kv: kv[1])[::len(sizes) - 1]
        raise ValueError(f"params arrays must all have the same length (one value per run): "
                         f"params[{k1!r}] has {n1} values but params[{k2!r}] has {n2}.")
    return values, (next(iter(sizes.values())) if sizes else None)


def _batch_size(sizes: dict):
    """B from the lengths of the per-run inputs (None: shared)."""
    known = {k: n for k, n in sizes.items() if n is not None}
    if len(set(known.values())) > 1:
        what = {"params": "the params arrays have {} values", "link": "link has {} models",
                "law": "law has {} entries", "reference": "reference has {} rows"}
        desc = ", ".join(what[k].format(n) for k, n in known.items())
        raise ValueError(f"The batch sizes disagree: {desc}; give one value (shared) or the "
                         "same number B for each.")
    return next(iter(known.values())) if known else 1




def _model(template, overrides):
    """The plant for ``template`` with ``overrides`` (link_* → value): one FlexibleLink per set, cached."""
    if not overrides:
        return template
    if template.is_printed:
        raise ValueError(f"link is paper_link() (the printed matrices), which plant parameters "
                         f"cannot change; got {sorted(overrides)}.")
    try:
        p = template.params.replace(**{k[len(PARAM_PREFIX):]: v for k, v in overrides.items()})
    except ValueError as exc:
        named = [k for k in overrides if k[len(PARAM_PREFIX):] in str(exc).split(" ")[0]] or \
            sorted(overrides)
        raise ValueError(f"params[{named[0]!r}]: {exc}") from None
    if p == template.params:
        return template
    try:
        return cached_link(p, template.n_modes, template.shapes, template.payload)
    except ValueError as exc:
        raise ValueError(f"params {', '.join(repr(k) for k in sorted(overrides))}: {exc}") from None


def _per_run(value, rows):
    """A parameter for the rows of a chunk: a float if shared, else the rows' values."""
    if isinstance(value, np.ndarray) and value.ndim == 1:
        return value[rows]
    return float(value)


def _take_runs(stacked, index):
    """The runs' columns ``index`` of models stacked along the last axis (``stack_link_arrays``)."""
    return LinkArrays(stacked.n_modes, *(np.asarray(getattr(stacked, f))[..., index]
                                         for f in LinkArrays._fields[1:]))


def _stack_scalars(values, index, rows):
    """Per-element scalars from one value per model: float if all equal, else (B_chunk,)."""
    vals = np.asarray(values, dtype=float)[index[rows]]
    return float(vals[0]) if np.all(vals == vals[0]) else vals


# --------------------------------------------------------------------------
# The public function
# --------------------------------------------------------------------------
def simulate_batch(loop="hybrid", params=None, *, law="zero-offset", link=None,
                   plant="nonlinear", tf=10.0, step=None, output_step=None, dt=1e-3,
                   preset=None, controller_model="nominal", outputs=METRIC_SIGNALS,
                   band=0.02, residual_after=None, settle_about="reference",
                   max_state=MAX_STATE, chunk_size=None, actuation="hub",
                   progress=False, solver=None, engine="auto", reference=None) -> BatchResult:
    """Simulate B step responses of closed loops of one structure, vectorized over the batch.

    Parameters
    ----------
    loop : {"hybrid", "pd", "fuzzy"}, optional
        ``hybrid_loop(link, smc=pi_smc(link, law=law))``, the PD-only
        ``hybrid_loop(link, smc=None)`` or ``fuzzy_loop(link)``.
    params : mapping, optional
        Parameter name → a number (shared) or a 1-D array with one value per
        run (all arrays of one length B); names in :func:`batch_params`:
        ``reference`` (step height, rad; default 1), plant ``link_*``
        (e.g. ``link_EI``, ``link_payload_mass``; default the link's) or
        ``link_<field>_scale``, a factor in (0, inf) on each run's nominal
        link field (``link_EI_scale``: EI = scale × the link's EI; the keys
        :func:`flexctl.sweep` takes, read by the same parser,
        :func:`flexctl.sim.scales.resolve_scales`; ``res.params`` holds both
        the scale and the resulting ``link_EI``; giving ``link_EI`` and
        ``link_EI_scale`` together is a ``ValueError``), gains (defaults those
        of :func:`~flexctl.augmented_pd`, :func:`~flexctl.pi_smc`, or
        ``preset`` at ``dt``).
    law : str or sequence of str, optional
        Sliding-mode law of ``"hybrid"`` (:data:`flexctl.SMC_LAWS`); a
        sequence of B laws may mix ``"zero-offset"``, ``"paper"``,
        ``"paper-saturated"`` and ``"no-integral"`` (one structure: they differ
        in the washout, the clipping of ρ and K_I).
    link : FlexibleLink or sequence of FlexibleLink, optional
        The nominal model of each run (one for all, or B of them with the
        same number of modes; e.g. ``paper_link()``). Default
        ``FlexibleLink(TABLE1, 1)``.
    plant : {"nonlinear", "linear"}, optional
        Link model in the loop (and, as in ``hybrid_loop``, the PD's
        nonlinear terms when ``"nonlinear"``).
    tf : float, optional
        Final time, s.
    step : float, optional
        RK4 step of the continuous loops, s (default in the module notes:
        min(2.5 ms, 0.25/max|λ|) for the PI laws under ``solver="switching"``;
        min(5 ms, 0.5/max|λ|) otherwise, and also ≤ ``reset_time`` for the PI
        laws under ``solver="fixed-step"``).
    output_step : float, optional
        Output grid of the continuous loops, s (default 5 ms, as ``simulate``).
    dt : float, optional
        Sample period of the fuzzy loop, s.
    preset : FuzzyPreset, optional
        Fuzzy scalings (default :data:`flexctl.PAPER_FUZZY`, moved to ``dt``
        with :meth:`~flexctl.controllers.presets.FuzzyBlockGains.at`); ``hub_*`` /
        ``vib_*`` params override them and are taken as given, at ``dt``.
    controller_model : {"nominal", "plant"}, optional
        ``"nominal"`` (default): the controllers use ``link`` (their M_r, G,
        coupling and vibration signs) while ``link_*`` params change the
        plant — a robustness study, as ``simulate(hybrid_loop(link),
        params={"link_EI": ...})``. ``"plant"``: each run's controllers use
        its own plant, as ``hybrid_loop(FlexibleLink(p_i))``.
    outputs : "all" or sequence of str, optional
        Time series to keep (default the metric signals theta, tau, w_tip;
        ``()`` keeps none, ``"all"`` every output of the loop). With ``()``
        the metrics are accumulated as the runs go
        (:class:`~flexctl.sim.engines.MetricsRecorder`); the same metrics as
        with the series, to rounding. The numpy continuous engine with
        ``settle_about="reference"`` holds no series (θ streamed,
        :class:`~flexctl.sim.engines.ThetaStream`: the settling times about
        θ(t_f) from the replay of one block per run); otherwise the θ series is
        held, 8 bytes per output sample and run, for the settling times about θ(t_f).
    band, residual_after, settle_about : optional
        Passed to :func:`flexctl.step_metrics_arrays` (2 %,
        min(3 s, tf/2) as in :func:`flexctl.compare`, "reference").
    max_state : float, optional
        A run whose |state| exceeds this (or is non-finite) is marked
        diverged; its outputs and metrics become NaN (the others go on).
    chunk_size : int, optional
        Runs simulated together; default: as many as keep what a chunk
        holds within :data:`MEMORY_BUDGET` (512 MB): with kept ``outputs``
        the recorded series and their transposed copy
        (:meth:`~flexctl.sim.engines.SeriesRecorder.bytes_per_run`), metrics-only
        (``outputs=()``) the θ series (or its stream) alone, the other metrics being
        accumulated as the runs go (:class:`~flexctl.sim.engines.MetricsRecorder`),
        and at most :data:`METRICS_CHUNK` (1024) runs (:data:`STREAM_CHUNK`, 2048,
        with θ streamed).
    actuation : {"hub", "modal"}, optional
        As in :func:`flexctl.hybrid_loop`: ``"modal"`` applies u_f as a
        generalized force on the modal equations (the paper's simulation,
        not physically realizable); ``tau`` is then the hub torque u_r.
        ``"hybrid"`` loops only.
    progress : bool, optional
        Show a progress bar over the chunks of runs (tqdm, on stderr).
    solver : {"switching", "fixed-step"}, optional
        Integration of the continuous loops: ``"switching"`` (default for the
        PI laws), the switching-aware RK4 of :mod:`flexctl.sim.switching`;
        ``"fixed-step"`` (default, and the only choice, for ``"pd"`` and the
        ``"sign"`` law), classical RK4 as ``simulate(..., solver="fixed-step")``.
    engine : {"auto", "numpy", "numba", "scalar"}, optional
        Which implementation runs the loops
        (:data:`flexctl.vocabulary.BATCH_ENGINES`): ``"numpy"``; ``"numba"``,
        compiled kernels (``pip install flexctl[fast]``; ImportError without
        numba; the same integrators, equal to the numpy engine to 1e-12 of each
        signal, tests/test_numba_engine.py); ``"scalar"``, the plain-float
        engine (:mod:`flexctl.sim.engine_scalar`: one run at a time, no numpy
        per step, ``chunk_size`` 1; equal to the numpy engine to rounding,
        tests/test_engine_scalar.py); ``"auto"`` (default), one rule:
        ``"scalar"`` for at most :data:`SCALAR_AUTO_MAX_RUNS` runs, else numba
        when it is installed and the batch has at least
        :data:`NUMBA_AUTO_MIN_RUNS` runs (:data:`NUMBA_AUTO_COLD_RUNS` before
        its kernels are first compiled), else numpy. The fuzzy loop uses a
        compiled kernel only if ``flexctl.sim._numba_fuzzy`` provides one.
        ``info["engine"]`` says which ran. The numba engine runs the chunks on
        ``numba.get_num_threads()`` threads side by side (its kernels release
        the GIL; the cores by default, ``NUMBA_NUM_THREADS`` or
        ``numba.set_num_threads`` to change it; each run's numbers do not
        depend on it, tests/test_numba_engine.py); ``info["threads"]`` says how
        many ran (1 for the other engines).
    reference : None, float, array_like, callable or Shaper, optional
        θ_d(t), rad (:mod:`flexctl.sim.reference`): None (default) or a number,
        a step (of height ``params["reference"]``, or this number); an array of
        shape (N,) (shared) or (B, N) (per run) on the simulation grid
        ``res.time`` (N points: ``tf``/``output_step`` + 1, or ``tf``/``dt`` + 1
        for the fuzzy loop); a callable ``r(t)`` of the grid t returning
        those shapes; a :class:`~flexctl.Shaper` (e.g.
        :func:`flexctl.design_shaper`) applied to the step of height
        ``params["reference"]``, as :func:`flexctl.shaped_response` applies it.
        Between the samples the continuous loops take θ_d linearly
        interpolated (python-control's input interpolation); the fuzzy loop
        reads it at the samples. The metrics settle about θ_d(t_f)
        (``res.params["reference"]``); ``info["reference"]`` names the kind.

    Returns
    -------
    BatchResult

    Raises
    ------
    ValueError
        Unknown ``loop``/``law``/``plant``/``controller_model`` or parameter
        name, arrays of different lengths, an empty array, values out of
        range (plant values by :class:`flexctl.LinkParams`' ranges, named as
        ``params['link_...']``), a scale that is not finite and > 0, a field
        and its scale both given, plant parameters for ``paper_link()``, more
        than 10⁶ output samples (``tf``/``output_step``, ``tf``/``dt``) or more
        than 500 000 RK4 steps per run (``step``, ``dt``).

    Notes
    -----
    Equals the python-control path to the tolerances measured in
    ``tests/test_batch.py`` (the fuzzy loop to rounding; the continuous loops
    to the RK4 error against solve_ivp — for the PI laws, with the
    switching-aware RK4, ≤ 1e-6 rad and 1e-3 N·m on random gains,
    ``tests/test_switching.py``; the sign law against
    ``simulate(..., solver="fixed-step")`` at the same step).
    Distinct plants are built once each (``FlexibleLink`` costs ~10 ms);
    runs sharing one plant share its matrices.

    Examples
    --------
    >>> import numpy as np
    >>> from flexctl import simulate_batch
    >>> res = simulate_batch("pd", {"kp": [4.0, 5.0, 6.0]}, tf=2.0)
    >>> res.outputs["theta"].shape, res.metrics["overshoot"].shape
    ((3, 401), (3,))
    """
    t_start = time.perf_counter()
    loop = check_choice("loop", loop, LOOPS)
    plant = check_choice("plant", plant, PLANTS)
    controller_model = check_choice("controller_model", controller_model, CONTROLLER_MODELS)
    tf = check_positive("tf", tf)
    max_state = check_positive("max_state", max_state)
    if residual_after is None:
        residual_after = residual_window(tf)

    actuation = check_choice("actuation", actuation, ACTUATIONS)
    if actuation == "modal" and loop != "hybrid":
        raise ValueError(f"actuation='modal' applies to the 'hybrid' loop only, got loop={loop!r}.")
    law, laws = _resolve_laws(loop, law)
    solver = _resolve_solver(loop, law, solver)
    engine = check_choice("engine", engine, BATCH_ENGINES)
    run_cont, run_fz, engine_used = _engines(engine, loop)
    allowed = batch_params(loop, "sign" if law == "sign" else "zero-offset")
    values, n_par = _check_params(params, allowed, loop, law)
    ref_kind, ref_spec, ref_rows = parse_reference(reference, values)

    templates = _templates(link)
    B = _batch_size({"params": n_par, "link": len(templates) if len(templates) > 1 else None,
                     "law": len(laws) if laws else None, "reference": ref_rows})
    n = templates[0].n_modes
    tidx = np.zeros(B, dtype=int) if len(templates) == 1 else np.arange(B)
    # link_<field>_scale → link_<field> = scale × each run's nominal field (flexctl.sim.scales)
    scales = {k: v for k, v in values.items() if scale_base(k) is not None}
    if scales:
        values = resolve_scales(values, templates)

    # full per-run parameter table (defaults filled in)
    table = {"reference": values.get("reference", np.asarray(1.0))}
    if ref_kind in ("step", "shaped"):
        warn_reference(table["reference"])     # |reference| > 2 pi: degrees?
    if loop in ("hybrid", "pd"):
        for k in _PD:
            table[k] = values.get(k, np.asarray(_PD_DEFAULTS[k]))
    if loop == "hybrid":
        for k in (_SMC_SIGN if law == "sign" else _SMC_PI):
            table[k] = values.get(k, np.asarray(_SMC_DEFAULTS[k]))
    if loop == "fuzzy":
        preset = PAPER_FUZZY if preset is None else preset
        if not isinstance(preset, FuzzyPreset):
            raise TypeError(f"preset must be a FuzzyPreset, got {type(preset).__name__}.")
        dt = check_positive("dt", dt)
        if dt > tf:
            raise ValueError(f"dt must not exceed tf = {tf:g} s, got {dt!r}.")
        grid_points(tf, dt, step_name="dt")
        blocks = {"hub": preset.hub.at(dt), "vib": preset.vib.at(dt)}
        for b, g in blocks.items():
            for f in _FUZZY_FIELDS:
                v = getattr(g, f)
                table[f"{b}_{f}"] = values.get(f"{b}_{f}", np.asarray(math.inf if v is None else v))
    plant_keys = [k for k in _PLANT if k in values]

    try:
        models, midx, cmodels, cidx = _plants(values, plant_keys, templates, tidx, B, controller_model)
    except ValueError as exc:
        given = [k for k in scales if repr(scale_base(k)) in str(exc)]
        if not given:
            raise
        raise ValueError(f"{str(exc).rstrip('.')} (from params[{given[0]!r}] times the nominal "
                         "link's value).") from None
    for k in plant_keys:
        table[k] = values[k]

    # integration settings
    if loop == "fuzzy":
        T, n_sub, info = _fuzzy_grid(tf, dt, plant, controller_model, templates, cmodels, models)
        m_sub = None
    else:
        T, m_sub, info = _continuous_grid(tf, output_step, step, solver, loop, law, laws, table,
                                          templates, models, midx, cmodels, cidx, B,
                                          controller_model, actuation)
        n_sub = None

    path = None
    if ref_kind != "step":
        path, final = reference_path(ref_kind, ref_spec, T, B, table["reference"],
                                     "zoh" if loop == "fuzzy" else "linear")
        if ref_kind != "shaped":
            warn_reference(path)
        table["reference"] = np.asarray(final)
    labels = loop_outputs(templates[0], loop, actuation)
    keep = _kept_outputs(outputs, labels, loop)
    record = list(dict.fromkeys(keep + list(METRIC_SIGNALS)))
    nT = T.size
    metrics_only = not keep
    if metrics_only:
        # the metrics' arguments are checked before anything runs (as the series path does per chunk)
        step_metrics_arrays(T, np.ones(nT), 1.0, band, residual_after=residual_after,
                            settle_about=settle_about)
        per_run = MetricsRecorder.bytes_per_run(nT)
    else:
        per_run = SeriesRecorder.bytes_per_run(record, nT)
    if engine == "auto":                 # a few runs: plain floats; many: numba if installed
        run_cont, run_fz, engine_used = _engines(_auto_engine(B), loop)
    # θ streamed (no series) where the engine can replay a block: the numpy continuous engine,
    # settling about the reference (MetricsRecorder(theta="stream"))
    stream = metrics_only and loop != "fuzzy" and settle_about == "reference" and engine_used == "numpy"
    if stream:
        per_run = MetricsRecorder.bytes_per_run(nT, theta="stream", state_rows=4 * n + 2)
    threads = _engine_threads(engine_used)
    if chunk_size is None:
        cap = (STREAM_CHUNK if stream else METRICS_CHUNK) if metrics_only else B
        # the chunks in flight (one per thread) share the memory budget
        chunk_size = max(1, min(B, MEMORY_BUDGET // (per_run * threads), cap))
        if metrics_only and engine_used == "numba" and loop != "fuzzy":
            # the continuous kernel runs blocks of NUMBA_BLOCK runs: one block per chunk hands
            # the metrics recorder whole samples without a second copy of the series (and the
            # recorder's passes over θ stay in the core's cache)
            from ._numba_continuous import _BLOCK as NUMBA_BLOCK

            chunk_size = min(chunk_size, NUMBA_BLOCK)
    chunk_size = check_int("chunk_size", chunk_size, lo=1)
    if engine_used == "scalar":          # the plain-float engine takes one run at a time
        chunk_size = 1

    local = threading.local()    # one θ buffer per thread for the metrics-only chunks

    def recorder(nb, reference):
        if metrics_only:
            if stream and nb > 1:        # θ reduced as it arrives: no series, no buffer
                return MetricsRecorder(T, nb, reference, band, residual_after=residual_after,
                                       settle_about=settle_about, theta="stream")
            store = getattr(local, "theta", None)
            if store is None:        # reused by the thread's next chunks: no fresh pages
                store = local.theta = np.empty((nT, min(B, chunk_size)))
            return MetricsRecorder(T, nb, reference, band, residual_after=residual_after,
                                   settle_about=settle_about, theta_store=store[:, :nb])
        return SeriesRecorder(record, nT, nb)

    series = {s: np.empty((B, nT)) for s in keep}
    metrics = {}
    diverged = np.zeros(B, dtype=bool)
    leak_all, ki_all, sat_all = _pi_terms(loop, law, laws, table, B)
    plant_arrays = [m.arrays for m in models]
    ctrl_arrays = [m.arrays for m in cmodels]
    # the distinct models stacked once (..., P); a chunk takes its runs' columns (the values of
    # stack_link_arrays(arrays, index) without restacking every model per chunk)
    plant_stack, ctrl_stack = (stack_link_arrays(a) if len(a) > 1 else None
                               for a in (plant_arrays, ctrl_arrays))
    if loop == "fuzzy":
        vsigns = [float(vibration_sign(m)) for m in cmodels]
        zoh = [zoh_matrices(m._A, m._Bv[:, None], dt) for m in models] if plant == "linear" else None
    else:
        csigns = [coupling_signs(m).astype(float) for m in cmodels]

    def run_chunk(b0):
        """Chunk b0's runs: (rows, diverged, metrics, the recorded series or None, stats)."""
        rows = slice(b0, min(B, b0 + chunk_size))
        nb = rows.stop - rows.start
        st = {}
        if nb == 1:
            # One run: no batch axis at all -- the signals are numpy scalars and the
            # laws take their plain-float paths, as in the python-control callbacks.
            p = {k: float(_per_run(v, rows)[0]) if np.ndim(_per_run(v, rows)) else _per_run(v, rows)
                 for k, v in table.items()}
            pa, ca = plant_arrays[midx[b0]], ctrl_arrays[cidx[b0]]
        else:
            p = {k: _per_run(v, rows) for k, v in table.items()}
            pa = _take_runs(plant_stack, midx[rows]) if plant_stack is not None \
                else stack_link_arrays(plant_arrays)
            ca = _take_runs(ctrl_stack, cidx[rows]) if ctrl_stack is not None \
                else stack_link_arrays(ctrl_arrays)
        rp = None
        if path is not None:
            rp = path if path.ndim == 1 else (path[b0] if nb == 1 else path[rows])
        common = dict(n=n, nb=nb, plant=pa, ctrl=ca, p=p, nonlinear=plant == "nonlinear", T=T,
                      max_state=max_state, ref_path=rp)
        if loop == "fuzzy":
            z = None
            if zoh is not None:
                z = zoh[midx[b0]] if nb == 1 else _stack_zoh(zoh, midx[rows])
            ctx = EngineInput(**common, vsign=_stack_scalars(vsigns, cidx, rows), zoh=z, n_sub=n_sub)
            rec, bad = run_fz(ctx, dt, recorder(nb, p["reference"]))
        else:
            sg = np.asarray(csigns)[cidx[rows]]           # (nb, n)
            pi_terms = {}
            if leak_all is not None:
                for key, v in (("leak", leak_all), ("ki", ki_all), ("sat", sat_all)):
                    v = v[rows]
                    pi_terms[key] = v[0].item() if np.all(v == v[0]) else v
            ctx = EngineInput(**common, law="sign" if law == "sign" else ("none" if loop == "pd" else "pi"),
                              modal=actuation == "modal",
                              signs=tuple(float(sg[0, i]) if np.all(sg[:, i] == sg[0, i]) else sg[:, i].copy()
                                          for i in range(n)), **pi_terms)
            rec, bad = run_cont(ctx, m_sub, recorder(nb, p["reference"]), solver=solver, stats=st)
        if metrics_only:
            m = rec
            if bad.any():          # as the series path: a diverged run's metrics are NaN
                for k in _RUN_METRICS:
                    m[k] = np.where(bad, np.nan, m[k])
            return rows, bad, m, None, st
        for s in record:
            if bad.any():
                rec[s][bad] = np.nan
        m = step_metrics_arrays(T, rec["theta"], p["reference"], band, tau=rec["tau"],
                                w_tip=rec["w_tip"], residual_after=residual_after,
                                settle_about=settle_about)
        return rows, bad, m, rec, st

    stats = {}
    pbar = bar(B, f"simulate_batch {loop}", bool(progress) and B > chunk_size, unit="run")
    starts = range(0, B, chunk_size)
    threads = min(threads, len(starts))
    if threads > 1:              # the compiled kernels release the GIL: chunks side by side
        from concurrent.futures import ThreadPoolExecutor

        pool = ThreadPoolExecutor(max_workers=threads, thread_name_prefix="flexctl-batch")
        done = pool.map(run_chunk, starts)
    else:
        pool, done = None, map(run_chunk, starts)
    try:
        for rows, bad, m, rec, st in done:
            diverged[rows] = bad
            if rec is not None:
                for s in keep:
                    series[s][rows] = rec[s]
            del rec
            for k in ("rhs", "splits"):
                if k in st:
                    stats[k] = stats.get(k, 0) + st[k]
            for k, v in m.items():
                if isinstance(v, str):
                    metrics[k] = v
                else:
                    metrics.setdefault(k, np.empty(B))[rows] = v
            pbar.update(rows.stop - rows.start)
    finally:
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
    pbar.close()
    for s in keep:
        series[s][diverged] = np.nan
    params_out = {k: np.broadcast_to(np.asarray(v, dtype=float), (B,)).copy()
                  for k, v in (table | scales).items()}
    info.update({"n_models": len(models), "chunk_size": chunk_size, "controller_model": controller_model,
                 "wall_time": time.perf_counter() - t_start})
    info["actuation"] = actuation
    info["engine"] = engine_used
    info["reference"] = ref_kind
    info["threads"] = threads
    if "rhs" in stats:
        info["rhs_per_run"] = stats["rhs"] / B
        if solver == "switching":
            info["split_steps"] = stats.get("splits", 0)
    return BatchResult(loop=loop, law=laws if laws else law, plant=plant, time=T, outputs=series,
                       metrics=metrics, params=params_out, diverged=diverged, output_labels=labels,
                       info=info)


def _engine_threads(engine_used):
    """Threads running the chunks side by side: numba's thread count (``numba.get_num_threads()``:
    the cores, or ``NUMBA_NUM_THREADS``, or what ``numba.set_num_threads`` set) for the compiled
    engine, whose kernels release the GIL; 1 for the others."""
    if engine_used != "numba":
        return 1
    import numba
    from numba.np.ufunc import parallel

    if getattr(parallel, "_is_initialized", False):   # set_num_threads was called: its value
        return max(1, int(numba.get_num_threads()))
    # numba.get_num_threads() would launch numba's own thread pool, which the engine does not use
    return max(1, int(numba.config.NUMBA_NUM_THREADS))


def _numba_available() -> bool:
    import importlib.util

    return importlib.util.find_spec("numba") is not None


def _numba_cache_warm() -> bool:
    """True when the compiled continuous kernels are in numba's on-disk cache (next to the module)."""
    from pathlib import Path

    cache = Path(__file__).with_name("__pycache__")
    return any(cache.glob("_numba_continuous.kernel-*.nbi"))


def _auto_engine(B):
    """The engine ``engine="auto"`` runs for B runs (the one rule, stated in :func:`simulate_batch`)."""
    if B <= SCALAR_AUTO_MAX_RUNS:
        return "scalar"
    if not _numba_available():
        return "numpy"
    return "numba" if B >= (NUMBA_AUTO_MIN_RUNS if _numba_cache_warm() else
                            NUMBA_AUTO_COLD_RUNS) else "numpy"


def _engines(engine, loop):
    """(continuous runner, fuzzy runner, engine name) for ``engine``; "auto" is resolved later."""
    if engine == "scalar":
        return run_continuous_scalar, run_fuzzy_scalar, "scalar"
    if engine == "numpy" or (engine == "auto" and not _numba_available()):
        return run_continuous, run_fuzzy, "numpy"
    if engine == "auto":
        return run_continuous, run_fuzzy, "auto"
    if not _numba_available():
        raise ImportError("engine='numba' needs numba, which is not installed: pip install "
                          "'flexctl[fast]' (or use engine='numpy' / 'auto').")
    if loop == "fuzzy":
        try:
            from ._numba_fuzzy import run_fuzzy_numba
        except ImportError:           # no compiled fuzzy kernel in this version: numpy
            return run_continuous, run_fuzzy, "numpy"
        return run_continuous, run_fuzzy_numba, "numba"
    from ._numba_continuous import run_continuous_numba

    return run_continuous_numba, run_fuzzy, "numba"


# --------------------------------------------------------------------------
# The phases of simulate_batch
# --------------------------------------------------------------------------
def _resolve_laws(loop, law):
    """(law, laws): the law (``"pi"`` for a per-run sequence; None off the hybrid loop), the per-run laws."""
    if loop != "hybrid":
        return None, None
    if isinstance(law, str):
        return check_choice("law", law, SMC_LAWS), None
    laws = tuple(law) if isinstance(law, Sequence) else None
    if not laws:
        raise ValueError(f"law must be one of {SMC_LAWS} or a non-empty sequence of "
                         f"{PI_LAWS}, got {show(law)}.")
    for item in laws:
        check_choice("law", item, PI_LAWS)
    return "pi", laws


def _resolve_solver(loop, law, solver):
    """The continuous loops' integrator: ``"switching"`` for the PI laws, else ``"fixed-step"``."""
    pi_structure = loop == "hybrid" and law != "sign"
    if solver is None:
        return "switching" if pi_structure else "fixed-step"
    if loop == "fuzzy":
        raise ValueError(f"solver applies to the continuous loops ('hybrid', 'pd'); the fuzzy loop "
                         f"is sampled, got solver={solver!r}.")
    solver = check_choice("solver", solver, CONTINUOUS_SOLVERS)
    if solver == "switching" and not pi_structure:
        raise ValueError(f"solver='switching' is for the PI laws {PI_LAWS} of the 'hybrid' loop, "
                         f"got loop={loop!r}" + (f", law={law!r}" if loop == "hybrid" else "")
                         + "; use solver='fixed-step'.")
    return solver


def _templates(link):
    """The nominal link of each run: one, or one per run (same number of modes)."""
    if link is None:
        templates = [default_link()]
    elif isinstance(link, FlexibleLink):
        templates = [link]
    elif isinstance(link, Sequence) and not isinstance(link, str):
        templates = [check_link(lk, sequence=True) for lk in link]
        if not templates:
            raise ValueError("link must be a FlexibleLink or a non-empty sequence of them.")
    else:
        raise TypeError(f"link must be a flexctl.FlexibleLink (or a sequence of them), got "
                        f"{type(link).__name__}.")
    if len({lk.n_modes for lk in templates}) != 1:
        raise ValueError("every link of a batch must have the same number of modes, got "
                         f"{sorted({lk.n_modes for lk in templates})}.")
    return templates


def _plants(values, plant_keys, templates, tidx, B, controller_model):
    """The distinct plants (one FlexibleLink per parameter set) and the controllers' models.

    Returns ``models, midx, cmodels, cidx``: the plants and the plant of each run, the models the
    controllers use (the nominal ``templates`` or the plants, by ``controller_model``) and each
    run's.
    """
    models, model_of = [], {}
    midx = np.empty(B, dtype=int)
    pv = [np.broadcast_to(values[k], (B,)) for k in plant_keys]
    for b in range(B):
        key = (int(tidx[b]),) + tuple(float(a[b]) for a in pv)
        j = model_of.get(key)
        if j is None:
            j = model_of[key] = len(models)
            models.append(_model(templates[key[0]], dict(zip(plant_keys, key[1:], strict=True))))
        midx[b] = j
    if controller_model == "nominal":
        return models, midx, templates, tidx
    return models, midx, models, midx


def _link_substeps(link, dt):
    """``rk4_substeps(link.nonlinear(), dt)`` without building the nlsys (nor importing python-control).

    The same central-difference Jacobian of the link's right-hand side at rest with τ = 0
    (what :func:`flexctl.sampling.rk4_substeps` takes of the nlsys's ``updfcn``), the same rule.
    """
    x0 = np.zeros(2 * (link.n_modes + 1))
    with np.errstate(all="ignore"):
        A = central_jacobian(lambda x: link.state_derivative(x, 0.0), x0)
    return _substeps_for(A, dt)


def _fuzzy_grid(tf, dt, plant, controller_model, templates, cmodels, models):
    """The fuzzy loop's sample grid and plant substeps: ``(T, n_sub, info)`` (n_sub None: exact ZOH)."""
    T = np.arange(0.0, tf + dt / 2, dt)
    if plant == "nonlinear":
        steppers = cmodels if controller_model == "plant" else templates
        n_sub = max(_link_substeps(m, dt) for m in list(steppers) + models)
        check_step_count((T.size - 1) * n_sub, MAX_BATCH_STEPS,
                         f"tf = {tf:g} s at dt = {dt:g} s with {n_sub} RK4 substeps per sample",
                         name="dt")
    else:
        n_sub = None
    info = {"solver": "sampled", "dt": dt, "substeps": n_sub,
            "integrator": "RK4 over each period, tau held" if n_sub else "exact ZOH"}
    return T, n_sub, info


def _continuous_grid(tf, output_step, step, solver, loop, law, laws, table, templates, models, midx,
                     cmodels, cidx, B, controller_model, actuation):
    """The continuous loops' output grid and RK4 step: ``(T, m_sub, info)`` (the step rule of the
    module notes; a given ``step`` is honoured)."""
    output_step = OUTPUT_STEP if output_step is None else check_positive("output_step", output_step)
    if output_step > tf:
        raise ValueError(f"output_step must not exceed tf = {tf:g} s, got {output_step!r}.")
    T = _grid(tf, output_step, "output_step")
    dt_out = T[1] - T[0]
    freq_models = cmodels if controller_model == "plant" else templates
    max_step = min(undamped_step_bound(m) for m in freq_models)
    max_step = min(max_step, stable_step(loop, law, laws, table, models, midx, cmodels, cidx, B,
                                               actuation=actuation))
    given = step is not None
    if step is None:
        if not max_step > 0.0:
            raise ValueError("step: the closed loop's fastest eigenvalue is not finite (gains such "
                             "as kp, kd, ks/phi or link parameters too large), so no stable RK4 "
                             "step exists; check params.")
        step = min(FIXED_STEP, max_step)
        if solver == "fixed-step" and loop == "hybrid" and law != "sign":
            step = min(step, float(np.min(table["reset_time"])))
        elif solver == "switching":
            # accuracy, not stability: |lambda h| <= 0.25 (RK4's per-step error on the
            # fastest closed-loop mode ~ (lambda h)^5/120 <= 8e-6 of it), and <= 2.5 ms
            step = min(SWITCHING_STEP, SWITCHING_STEP_FACTOR * max_step)
    step = check_positive("step", step)
    n_steps = (T.size - 1) * (dt_out / step)
    check_step_count(n_steps, MAX_BATCH_STEPS, f"tf = {tf:g} s at step = {step:.3g} s" + (
        "" if given else f" (the step rule 0.5/|lambda|max of the closed loop: |lambda|max = "
        f"{0.5 / max_step:.3g} 1/s)"), name="step")
    m_sub = max(1, int(math.ceil(dt_out / step - 1e-9)))
    info = {"solver": solver, "method": "RK4" if solver == "fixed-step" else
            "switching-aware RK4 (flexctl.sim.switching)", "step": float(dt_out / m_sub),
            "substeps_per_output": m_sub, "output_step": float(dt_out)}

    return T, m_sub, info


def _kept_outputs(outputs, labels, loop):
    """The outputs to keep as series: ``"all"``, or a sequence of names among ``labels``."""
    if isinstance(outputs, str):
        if outputs != "all":
            raise ValueError(f"outputs must be 'all' or a sequence of output names, got {outputs!r}.")
        return list(labels)
    if not isinstance(outputs, (Sequence, set, frozenset)) or not all(
            isinstance(o, str) for o in outputs):
        raise TypeError(f"outputs must be 'all' or a sequence of output names (str), got "
                        f"{show(outputs)}.")
    keep = list(outputs)
    unknown = [s for s in keep if s not in labels]
    if unknown:
        raise ValueError(f"outputs {unknown} are not outputs of the {loop!r} loop; its outputs "
                         f"are {labels}.")
    return keep


def _pi_terms(loop, law, laws, table, B):
    """The PI laws' per-run (leak 1/T_w, K_I, ρ clipping), or Nones (PD only, sign law).

    The PI laws differ only in the washout (zero-offset), K_I (0 for no-integral) and the
    clipping of ρ (paper-saturated): per-run values of one structure.
    """
    if loop != "hybrid" or law == "sign":
        return None, None, None
    per = np.broadcast_to(np.array(laws if laws is not None else (law,)), (B,))
    leak = np.where(np.isin(per, LAW_LEAKS), 1.0 / np.broadcast_to(table["washout"], (B,)), 0.0)
    ki = np.where(np.isin(per, LAW_NO_INTEGRAL), 0.0, np.broadcast_to(table["ki"], (B,)))
    return leak, ki, np.isin(per, LAW_SATURATES)


def stable_step(loop, law, laws, table, models, midx, cmodels, cidx, B, block=4096, actuation="hub",
                plant="linear"):
    """The RK4 step bound 0.5/max|λ| of the batch's linearized closed loops (s), at rest.

    Parameters
    ----------
    loop : {"hybrid", "pd"}
        Loop structure (the fuzzy loop holds τ over a period: its step comes
        from the plant alone, :func:`flexctl.sampling.rk4_substeps`).
    law : str or None
        ``"zero-offset"``, ``"paper"``, ``"sign"`` or ``"pi"`` (a mix given by ``laws``).
    laws : tuple of str or None
        Per-run laws when ``law == "pi"``.
    table : dict
        The per-run parameters of :func:`simulate_batch` (gains; arrays (B,) or scalars).
    models, midx : list of FlexibleLink, ndarray of int
        The plants and the plant of each run.
    cmodels, cidx : list of FlexibleLink, ndarray of int
        The controllers' models (M_r, coupling signs) and the one of each run.
    B : int
        Number of runs.
    block : int, optional
        Distinct runs linearized together.
    actuation : {"hub", "modal"}, optional
        Where u_f acts: in τ, or as the generalized modal force.
    plant : {"nonlinear", "linear"}, optional
        The link model of the right-hand side (equal Jacobians at rest).

    Returns
    -------
    float
        0.5 / max over the runs of max|λ|, the largest eigenvalue magnitude of
        the closed loop linearized at rest — the Jacobian of the numpy engine's
        own right-hand side (:func:`flexctl.sim.engine_continuous.rest_jacobian`,
        by :func:`flexctl.sampling.central_jacobian`): the plant (its damping
        included), the augmented PD and, for the PI laws, the sliding mode
        inside its boundary layer with its integral states — the fastest
        closed-loop eigenvalue, where the undamped ω_max misses a large damping
        or gain. The sign law is not linearizable; its runs use the PD and the
        plant. The integral's reset decay −1/ε is bounded apart (step ≤
        ``reset_time``). Runs with equal gains and models are linearized once.
    """
    n = models[0].n_modes
    smc = loop == "hybrid" and law != "sign"

    def per_run(key):
        return np.broadcast_to(np.asarray(table[key], dtype=float), (B,))

    leak, ki, sat = _pi_terms(loop, law, laws, table, B)
    p = {"reference": np.zeros(B), "kp": per_run("kp"), "kd": per_run("kd")}
    if loop == "hybrid":
        p.update(lam=per_run("lam"), phi=per_run("phi"), ks=per_run("ks"))
    if smc:
        p["reset_time"] = per_run("reset_time")
    cols = [midx.astype(float), cidx.astype(float)] + list(p.values())[1:]
    if smc:
        cols += [leak, ki]
    _, first = np.unique(np.stack(cols, axis=1), axis=0, return_index=True)
    pa_all = [m.arrays for m in models]
    ca_all = [m.arrays for m in cmodels]
    sg = np.array([coupling_signs(m).astype(float) for m in cmodels]) if loop == "hybrid" else None
    structure = "sign" if law == "sign" else ("none" if loop == "pd" else "pi")
    rate = 0.0
    with np.errstate(all="ignore"):
        for j0 in range(0, len(first), block):
            rows = first[j0:j0 + block]
            kw = {}
            if smc:
                kw = dict(leak=leak[rows], ki=ki[rows], sat=sat[rows])
            ctx = EngineInput(
                n=n, nb=rows.size, plant=stack_link_arrays(pa_all, midx[rows]),
                ctrl=stack_link_arrays(ca_all, cidx[rows]), p={k: v[rows] for k, v in p.items()},
                nonlinear=plant == "nonlinear", T=np.zeros(2), max_state=math.inf, law=structure,
                modal=actuation == "modal",
                signs=() if sg is None else tuple(sg[cidx[rows], i] for i in range(n)), **kw)
            A = rest_jacobian(ctx)
            if not np.all(np.isfinite(A)):
                return 0.0
            rate = max(rate, float(np.max(np.abs(np.linalg.eigvals(A)))))
    return 0.5 / rate if rate > 0 else math.inf


def _stack_zoh(zoh, index):
    if len(zoh) == 1:
        return zoh[0]
    Ad = np.stack([z[0] for z in zoh], axis=-1)[..., index]
    Bd = np.stack([z[1] for z in zoh], axis=-1)[..., index]
    return Ad, Bd
