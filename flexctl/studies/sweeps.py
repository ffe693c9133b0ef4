"""Parameter and gain studies: :func:`sweep` (grid or Monte Carlo), chunked over an Executor.

A study is a set of design points (a full grid over the given values, or N
uniform Monte Carlo draws over their ranges) run for each controller with
:func:`flexctl.simulate_batch`. The points of each controller are cut into
chunks of ``chunk`` runs; each chunk is one task on a
``concurrent.futures.Executor`` — a local ``ProcessPoolExecutor`` by
default, or e.g. ``dask.distributed.Client(...).get_executor()`` for a
cluster (``pip install flexctl[dask]``). A task returns the metrics of its
runs only (and, when asked, writes its time series to an NPZ file), so the
memory held is one chunk's time series per worker, whatever the study size.

Nothing is lost (issue 14). With ``out``, each finished chunk is appended to
``sweep_metrics.csv`` as whole lines with fsync, and ``sweep_manifest.json``
(the study's parameters, seed, chunks done, CSV length, NPZ index; written to
a temporary file and renamed) records it; at the end the CSV is rewritten in
design order (temporary file + rename): the journal, :mod:`flexctl.studies.journal`.
An interrupted sweep (Ctrl-C, a crash, a full disk) keeps every finished chunk, and
:func:`resume_sweep`
(``flexctl sweep --resume DIR``) runs the rest, giving the same CSV as an
uninterrupted run. A point that fails (invalid values, an error inside the
simulation) is kept as a row with its ``error``; the other points run on
(a failing chunk is split in halves until the failing points are isolated).
A new sweep in a folder replaces the sweep files there (an unfinished one
only with ``overwrite=True``), so an older sweep is never mistaken for it.
"""

from __future__ import annotations

import concurrent.futures as cf
import itertools
import math
import os
import signal
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._guards import grid_points
from .._validate import (
    check_bool,
    check_choice,
    check_int,
    check_nonnegative,
    check_path,
    check_positive,
    check_real,
    show,
)
from ..controllers import registry
from ..guards import warn_reference
from ..plant.model import PARAM_PREFIX, FlexibleLink, default_link
from ..plant.params import LinkParams
from ..sim.batch import METRIC_SIGNALS, batch_params, simulate_batch
from ..sim.metrics import METRIC_FIELDS
from ..sim.scales import SCALE_SUFFIX, resolve_scales  # link_EI_scale: simulate_batch's parser too
from ..vocabulary import (
    CONTROLLER_MODELS,
    PLANTS,
    SAMPLERS,
    SWEEP_ALL,
    SWEEP_CONTROLLERS,
    residual_window,
)
from .journal import (
    CSV_NAME,
    FIGURE_NAME,
    MANIFEST_NAME,
    Deferred,
    SweepFiles,
    atomic_write,
    link_from_spec,
    points_hash,
    read_manifest,
)

__all__ = ["sweep", "resume_sweep", "SweepResult", "SweepInterrupted", "SWEEP_CONTROLLERS",
           "SCALE_SUFFIX", "parse_range", "CSV_NAME", "MANIFEST_NAME", "FIGURE_NAME", "MAX_POINTS"]

#: Most design points of one study (grid product or Monte Carlo draws).
MAX_POINTS = 10_000_000

#: Controllers of a sweep (:data:`flexctl.vocabulary.SWEEP_CONTROLLERS`).
SWEEP_CONTROLLERS = SWEEP_CONTROLLERS
#: What ``controllers="all"`` runs.
ALL = SWEEP_ALL
_METRICS = [k for k in METRIC_FIELDS if k not in ("reference", "settle_about")]


@dataclass
class SweepResult:
    """What :func:`sweep` computed.

    Attributes
    ----------
    table : dict
        Column → ndarray (one entry per run, all controllers stacked):
        ``controller`` (str), ``point`` (index of the design point), the
        swept keys, the parameters given to the batch, ``diverged`` and the
        metrics of :class:`flexctl.StepMetrics`.
    points : dict
        Swept key → ndarray (P,) of the design points.
    controllers : list of str
    files : list of Path
        Written files (the CSV, the manifest ``sweep_manifest.json`` that
        ``resume_sweep`` reads, the NPZ series, the figure).
    figure : matplotlib.figure.Figure or None
    wall_time : float
        Seconds.
    info : dict
        Chunks, workers, executor, runs, ``failed`` (rows with an error),
        ``run_id``, ``resumed`` and ``manifest`` (path, with ``out``).
    """

    table: dict
    points: dict
    controllers: list
    files: list = field(default_factory=list)
    figure: object = None
    wall_time: float = 0.0
    info: dict = field(default_factory=dict)

    def __repr__(self) -> str:     # short: no arrays
        from ..readout import repr_sweep

        return repr_sweep(self)

    def to_frame(self):
        """The table as a ``pandas.DataFrame``, one row per run (``sweep_metrics.csv`` is written from it)."""
        from ..studies.frames import sweep_frame

        return sweep_frame(self)

    def to_xarray(self):
        """The table as an ``xarray.Dataset`` with one dimension per swept key (xarray is optional)."""
        from ..studies.frames import sweep_xarray

        return sweep_xarray(self)

    def rows(self) -> list[dict]:
        """The table as one dict per run."""
        keys = list(self.table)
        n = len(self.table["controller"])
        return [{k: _py(self.table[k][i]) for k in keys} for i in range(n)]

    def column(self, controller, name) -> np.ndarray:
        """Column ``name`` for one controller, in design-point order."""
        check_choice("controller", controller, tuple(self.controllers))
        check_choice("name", name, tuple(self.table))
        m = self.table["controller"] == controller
        return self.table[name][m]


def _py(v):
    return v.item() if isinstance(v, np.generic) else v


def parse_range(text: str, name: str = "range") -> np.ndarray:
    """``"a:b:n"`` → ``linspace(a, b, n)``; ``"a"`` → ``[a]``; ``"a,b,c"`` → the values.

    Raises ``ValueError`` naming ``name`` for anything else (n must be ≥ 1, a ≤ b).
    """
    if not isinstance(name, str) or not name:
        raise TypeError(f"name must be a non-empty string (the option named in messages), got "
                        f"{show(name)}.")
    if not isinstance(text, (str, int, float)) or isinstance(text, bool):
        raise TypeError(f"{name} must be a string 'start:stop:count' or comma-separated numbers, got "
                        f"{show(text)}.")
    s = str(text).strip()
    try:
        if ":" in s:
            parts = s.split(":")
            if len(parts) != 3:
                raise ValueError
            a, b, n = float(parts[0]), float(parts[1]), int(parts[2])
            if n > MAX_POINTS:
                raise ValueError(f"{name} asks for {n:,} values, more than the limit of {MAX_POINTS:,}.")
            if n < 1 or not (math.isfinite(a) and math.isfinite(b)) or b < a or (n == 1 and a != b):
                raise ValueError
            return np.linspace(a, b, n)
        vals = np.array([float(v) for v in s.split(",")])
    except ValueError:
        raise ValueError(f"{name} must be 'start:stop:count' (count >= 1, start <= stop) or "
                         f"comma-separated numbers, got {show(text)}.") from None
    except OverflowError:
        raise ValueError(f"{name} must hold finite numbers, got {show(text)}.") from None
    if vals.size == 0 or not np.all(np.isfinite(vals)):
        raise ValueError(f"{name} must hold finite numbers, got {show(text)}.")
    if vals.size > MAX_POINTS:
        raise ValueError(f"{name} gives {vals.size:,} values, more than the limit of {MAX_POINTS:,}.")
    return vals


def _controllers(controllers):
    if isinstance(controllers, str):
        names = list(ALL) if controllers == "all" else [controllers]
    elif isinstance(controllers, (Sequence, set, frozenset)) and not isinstance(controllers, bytes):
        names = list(controllers)
    else:
        raise TypeError(f"controllers must be a name or a sequence of names of registered controllers, "
                        f"got {show(controllers)}.")
    if not names:
        raise ValueError("controllers must name at least one controller.")
    for c in names:
        if c != "all":
            registry.get(c)          # unknown: ValueError listing the registered ones
    return list(dict.fromkeys(names))


#: Parameters of a controller without a batch run (the python-control path): the step and the link.
PYTHON_CONTROL_PARAMS = ("reference", *(PARAM_PREFIX + f for f in LinkParams.__dataclass_fields__))


def _params_of(name):
    """Names a sweep controller takes in its grid (:func:`flexctl.sim.batch.batch_params`)."""
    run = registry.get(name).batch
    return PYTHON_CONTROL_PARAMS if run is None else batch_params(run.loop, run.law)


def _qmc_unit(sampler, d, n, seed):
    """n points of scipy.stats.qmc's Latin hypercube or scrambled Sobol' sequence in [0, 1)^d."""
    import warnings

    from scipy.stats import qmc

    cls = qmc.LatinHypercube if sampler == "lhs" else qmc.Sobol
    try:
        engine = cls(d, rng=seed)
    except TypeError:                      # scipy < 1.15: the keyword was seed
        engine = cls(d, seed=seed)
    with warnings.catch_warnings():
        # Sobol' balance is exact for n a power of 2; other n are allowed (documented in sweep)
        warnings.filterwarnings("ignore", message=".*balance properties.*")
        return engine.random(n)


def _design(grid, monte_carlo, seed, sampler="random"):
    if not isinstance(grid, Mapping) or not grid:
        raise ValueError("grid must be a non-empty mapping of parameter name to values, e.g. "
                         "{'link_payload_mass': np.linspace(0, 0.5, 6)}.")
    axes = {}
    for k, v in grid.items():
        if not isinstance(k, str):
            raise TypeError(f"grid keys must be parameter names (str), got {show(k)}.")
        try:
            if isinstance(v, (str, bytes, Mapping)) or v is None or np.iscomplexobj(v):
                raise TypeError
            a = np.atleast_1d(np.asarray(v, dtype=float))
        except (TypeError, ValueError, OverflowError):
            raise ValueError(f"grid[{k!r}] must be numbers, got {show(v)}.") from None
        if a.ndim != 1 or a.size == 0:
            raise ValueError(f"grid[{k!r}] is empty: give at least one value.")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"grid[{k!r}] must hold finite values.")
        axes[k] = a
    if monte_carlo is None:
        total = math.prod(a.size for a in axes.values())
        if total > MAX_POINTS:
            raise ValueError(f"grid has {total:,} points (the product of its value counts), more than "
                             f"the limit of {MAX_POINTS:,}; use monte_carlo or fewer values.")
        combos = list(itertools.product(*axes.values()))
        return {k: np.array([c[i] for c in combos]) for i, k in enumerate(axes)}, axes
    n = check_int("monte_carlo", monte_carlo, lo=1, hi=MAX_POINTS)
    sampler = check_choice("sampler", sampler, SAMPLERS)
    if sampler == "random":
        rng = np.random.default_rng(seed)
        return {k: rng.uniform(a.min(), a.max(), n) for k, a in axes.items()}, axes
    u = _qmc_unit(sampler, len(axes), n, seed)
    return {k: a.min() + (a.max() - a.min()) * u[:, i] for i, (k, a) in enumerate(axes.items())}, axes


def _resolve(points, link, allowed, controller):
    """Batch params of one controller from the design points (scales → absolute values)."""
    params = resolve_scales(points, link, what="grid")   # the parser of simulate_batch too
    for k in params:
        if k not in allowed:
            raise ValueError(f"grid key {k!r} is not a parameter of the {controller!r} controller; "
                             f"its parameters are {', '.join(allowed)} (and link_<field>_scale).")
    return params


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C during :func:`sweep`: what was kept, and how to finish (``str(exc)`` says it)."""

    def __init__(self, message, *, done_chunks=0, chunks=0, done_runs=0, runs=0, out=None):
        super().__init__(message)
        self.message = message
        self.done_chunks, self.chunks = done_chunks, chunks
        self.done_runs, self.runs = done_runs, runs
        self.out = out

    def __str__(self):
        return self.message


# --------------------------------------------------------------------------
# One chunk (runs in a worker process)
# --------------------------------------------------------------------------
def _one_line(exc):
    return " ".join(f"{type(exc).__name__}: {exc}".split())


def _subset(params, idx):
    return {k: (v[idx] if np.ndim(v) else v) for k, v in params.items()}


def _simulate_python_control(task, idx):
    """The runs ``idx`` of a controller without a batch run: ``simulate`` of its registered loop."""
    from ..sim.batch import _model
    from ..sim.metrics import step_metrics
    from ..sim.simulation import SimulationError, simulate

    ctrl = registry.get(task["controller"])
    n = idx.size
    params = _subset(task["params"], idx)
    metrics = {k: np.full(n, np.nan) for k in _METRICS}
    diverged = np.zeros(n, dtype=bool)
    outputs, times = {}, None
    full = {k: np.broadcast_to(np.asarray(v, dtype=float), (n,)).copy() for k, v in params.items()}
    full.setdefault("reference", np.ones(n))
    for j in range(n):
        ref = float(full["reference"][j])
        link = _model(task["link"], {k: float(v[j]) for k, v in full.items() if k != "reference"})
        if task["controller_model"] == "nominal" and link is not task["link"]:
            # designed on the nominal link, the point's link in the loop (as the batch runs)
            loop = ctrl.build(task["link"], plant=task["plant"], dt=task["dt"], plant_link=link)
        else:
            loop = ctrl.build(link, plant=task["plant"], dt=task["dt"])
        x0 = None if ctrl.initial_state is None else ctrl.initial_state(loop)
        try:
            resp = simulate(loop, tf=task["tf"], reference=ref, initial_state=x0)
        except SimulationError:
            diverged[j] = True
            continue
        m = step_metrics(resp, ref, task["band"], residual_after=task["residual_after"])
        for k in _METRICS:
            metrics[k][j] = getattr(m, k)
        if task["npz"]:
            times = np.asarray(resp.time)
            for s_ in task["series"]:
                y = np.asarray(resp.outputs[resp.output_labels.index(s_)])
                outputs.setdefault(s_, np.full((n, y.size), np.nan))[j] = y

    class _Result:               # the fields of a BatchResult that _run_chunk reads
        pass

    res = _Result()
    res.metrics, res.diverged, res.params = metrics, diverged, full
    res.info = {"n_models": n}
    res.time = np.zeros(0) if times is None else times
    res.outputs = outputs
    return res


def _simulate(task, idx):
    if task["loop"] is None:
        return _simulate_python_control(task, idx)
    return simulate_batch(task["loop"], _subset(task["params"], idx), law=task["law"], link=task["link"],
                          plant=task["plant"], tf=task["tf"], dt=task["dt"],
                          controller_model=task["controller_model"],
                          outputs=task["series"] if task["npz"] else (),
                          residual_after=task["residual_after"], band=task["band"],
                          actuation=task.get("actuation", "hub"))


def _run_points(task, idx, found):
    """simulate_batch on the chunk's points ``idx``; a failing batch is split in halves."""
    try:
        res = _simulate(task, idx)
    except Exception as exc:  # noqa: BLE001 - a failing point becomes a row with its error
        if idx.size == 1:
            found["errors"][int(idx[0])] = _one_line(exc)
            return
        half = idx.size // 2
        _run_points(task, idx[:half], found)
        _run_points(task, idx[half:], found)
        return
    found["parts"].append((idx, res))


def _run_chunk(task):
    """One chunk: metrics, parameters and errors of its runs (and series to an NPZ when asked)."""
    n = task["rows"].stop - task["rows"].start
    found = {"parts": [], "errors": {}}
    t0 = time.perf_counter()
    _run_points(task, np.arange(n), found)
    metrics = {k: np.full(n, np.nan) for k in _METRICS}
    diverged = np.zeros(n, dtype=bool)
    params = {}
    error = [""] * n
    series, times = {}, None
    n_models = 0
    for idx, res in found["parts"]:
        for k in _METRICS:
            metrics[k][idx] = res.metrics[k]
        diverged[idx] = res.diverged
        for k, v in res.params.items():
            params.setdefault(k, np.full(n, np.nan))[idx] = v
        n_models += res.info["n_models"]
        if task["npz"]:
            times = res.time
            for k, v in res.outputs.items():
                series.setdefault(k, np.full((n, v.shape[1]), np.nan))[idx] = v
    for i, msg in found["errors"].items():
        error[i] = msg
        for k, v in task["params"].items():
            params.setdefault(k, np.full(n, np.nan))[i] = v[i] if np.ndim(v) else v
    out = {"metrics": metrics, "diverged": diverged, "params": params, "error": error,
           "wall_time": time.perf_counter() - t0, "n_models": n_models, "npz": None}
    if task["npz"]:
        if times is None:
            times = np.zeros(0)
            series = {s: np.full((n, 0), np.nan) for s in task["series"]}
        atomic_write(Path(task["npz"]), lambda fh: np.savez_compressed(
            fh, time=times, point=task["point"], **series))
        out["npz"] = task["npz"]
    return out


def _ignore_sigint():
    """Pool initializer: Ctrl-C is the main process's to handle (no worker tracebacks)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


# --------------------------------------------------------------------------
# The study: validation, points, tasks, columns (shared by sweep and resume_sweep)
# --------------------------------------------------------------------------
def _columns(points, names, task_params):
    """The table's columns, in the order of the former (result-ordered) table."""
    cols = ["controller", "point", *points]
    for c in names:
        bp = _params_of(c)
        given = task_params[c]
        keys = (["reference"] + [k for k in bp if k != "reference" and not k.startswith(PARAM_PREFIX)]
                + [k for k in bp if k.startswith(PARAM_PREFIX) and k in given])
        cols += [k for k in keys if k not in cols]
    return cols + ["diverged", *_METRICS, "error"]


def _prepare(study, link):
    """Validated points, tasks and columns of a study (a dict of the sweep's arguments)."""
    names = _controllers(study["controllers"])
    points, axes = _design(study["grid"], study["monte_carlo"], study["seed"],
                           study.get("sampler", "random"))
    tf, dt = study["tf"], study["dt"]
    grid_points(tf, dt, step_name="dt")           # the fuzzy loop's samples
    grid_points(tf, 5e-3, step_name="the output step 5 ms")
    P = next(iter(points.values())).size
    base = {} if study["reference"] is None else {"reference": study["reference"]}
    outputs = list(link.output_labels) + ["tau", "u_r", "u_f", "theta_error"]
    bad = [s for s in study["series"] if s not in outputs and not s.startswith("sigma_")]
    if bad:
        raise ValueError(f"series {bad} are not outputs of the loops; they are {outputs} (and sigma_i "
                         "for the hybrid loops).")
    tasks, task_params = [], {}
    residual_after = residual_window(tf) if study["residual_after"] is None else study["residual_after"]
    for c in names:
        run = registry.get(c).batch
        loop, law, actuation = (None, None, "hub") if run is None else (run.loop, run.law, run.actuation)
        params = {**base, **_resolve(points, link, _params_of(c), c)}
        task_params[c] = params
        for k, b0 in enumerate(range(0, P, study["chunk"])):
            rows = slice(b0, min(P, b0 + study["chunk"]))
            tasks.append({"controller": c, "rows": rows, "loop": loop, "law": law,
                          "actuation": actuation, "link": link,
                          "params": {k2: (v[rows] if np.ndim(v) else v) for k2, v in params.items()},
                          "plant": study["plant"], "tf": tf, "dt": dt,
                          "controller_model": study["controller_model"],
                          "residual_after": residual_after, "band": study["band"],
                          "series": list(study["series"]), "point": np.arange(P)[rows],
                          "npz_name": f"series_{c}_{k}.npz", "npz": None})
    return names, points, axes, tasks, _columns(points, names, task_params), P


def _rows_of(task, res, points, columns):
    """The table rows (plain Python values) of one finished chunk."""
    n = task["rows"].stop - task["rows"].start
    rows = []
    for j in range(n):
        i = task["rows"].start + j
        row = {"controller": task["controller"], "point": int(task["point"][j])}
        for k in points:
            row[k] = float(points[k][i])
        for k in columns:
            if k in row or k in ("diverged", "error") or k in _METRICS:
                continue
            v = res["params"].get(k)
            row[k] = float(v[j]) if v is not None else math.nan
        row["diverged"] = bool(res["diverged"][j])
        for k in _METRICS:
            row[k] = float(res["metrics"][k][j])
        row["error"] = res["error"][j]
        rows.append(row)
    return rows


def _table(rows, columns):
    table = {}
    for k in columns:
        vals = [r.get(k) for r in rows]
        if k in ("controller", "error"):
            table[k] = np.array(vals, dtype=object)
        elif k == "point":
            table[k] = np.array(vals, dtype=int)
        elif k == "diverged":
            table[k] = np.array(vals, dtype=bool)
        else:
            table[k] = np.array([math.nan if v is None else v for v in vals], dtype=float)
    return table


# --------------------------------------------------------------------------
# Running a study
# --------------------------------------------------------------------------
def _terminate_pool(pool):
    """Stop the processes of our own pool now (after Ctrl-C): by their handles, nothing else."""
    stop = getattr(pool, "terminate_workers", None)
    if stop is not None:
        stop()
        return
    procs = list((getattr(pool, "_processes", None) or {}).values())
    for p in procs:
        if p.is_alive():
            p.terminate()
    for p in procs:
        p.join(timeout=5)


class _Progress:
    """Progress of a sweep: a tqdm bar on stderr (:mod:`flexctl.progress`) or a user callback."""

    def __init__(self, total_runs, total_chunks, progress):
        from ..progress import bar

        self.runs, self.chunks = total_runs, total_chunks
        self.done_runs = self.done_chunks = 0
        self.cb = progress if callable(progress) else None
        self.bar = bar(total_runs, "sweep", progress is True, unit="run",
                       bar_format="sweep [{bar:30}] {n_fmt}/{total_fmt} runs{postfix}, {elapsed}, "
                                  "ETA {remaining}")
        self.bar.set_postfix_str(f"0/{total_chunks} chunks")

    def start(self, runs, chunks):
        """Count chunks already done (a resumed sweep)."""
        self.done_runs += runs
        self.done_chunks += chunks
        if runs:
            self.bar.set_postfix_str(f"{self.done_chunks}/{self.chunks} chunks", refresh=False)
            self.bar.update(runs)

    def close(self):
        """End the bar (before an error message or an interruption)."""
        self.bar.close()

    def update(self, runs):
        self.done_runs += runs
        self.done_chunks += 1
        if self.cb is not None:
            self.cb(self.done_runs, self.runs)
        self.bar.set_postfix_str(f"{self.done_chunks}/{self.chunks} chunks", refresh=False)
        self.bar.update(runs)
        if self.done_chunks == self.chunks:
            self.bar.close()


def _execute(study, link, *, files, executor, workers, progress, figure, resumed, overwrite):
    t_start = time.perf_counter()
    names, points, axes, tasks, columns, P = _prepare(study, link)
    warn_reference(points.get("reference", 1.0 if study["reference"] is None else study["reference"]))
    if files is not None:
        for t in tasks:
            if study["save_series"]:
                t["npz"] = str(files.dir / t["npz_name"])
    results = [None] * len(tasks)
    done = []
    if resumed:
        m = files.manifest
        if m.get("points_hash") != points_hash(points) or m.get("columns") != columns or \
                len(m.get("tasks", [])) != len(tasks):
            raise ValueError(f"the study recorded in {str(files.manifest_path)!r} does not give the same "
                             "design points here (another numpy version?); cannot resume.")
        rows = files.read_done_rows(columns)
        where = {(t["controller"], int(p)): i for i, t in enumerate(tasks) for p in t["point"]}
        by_task = {}
        for r in rows:
            i = where.get((r["controller"], r["point"]))
            if i is None:
                raise ValueError(f"{str(files.csv)!r} holds a row ({r['controller']!r}, point "
                                 f"{r['point']}) that is not in the study; cannot resume.")
            by_task.setdefault(i, []).append(r)
        for i in m["done"]:
            t = tasks[i]
            got = by_task.get(i, [])
            if len(got) != t["rows"].stop - t["rows"].start:
                raise ValueError(f"{str(files.csv)!r} does not hold every row of chunk {i}; cannot "
                                 "resume.")
            results[i] = got
        done = list(m["done"])
        if m.get("status") != "complete":
            m["status"] = "running"
            files.write_manifest()
    elif files is not None:
        files.start(study, link, points, columns, tasks, overwrite)
    bar = _Progress(P * len(names), len(tasks), progress)
    bar.start(sum(len(results[i]) for i in done), len(done))
    pending = [i for i in range(len(tasks)) if results[i] is None]
    walls = []

    def commit(i, res):
        rows = _rows_of(tasks[i], res, points, columns)
        with Deferred():
            if files is not None:
                files.commit(i, rows, columns, res["npz"])
            results[i] = rows
            done.append(i)
        walls.append(res["wall_time"])
        bar.update(len(rows))

    own = None
    if pending and executor is None and workers != 0:
        own = executor = cf.ProcessPoolExecutor(max_workers=workers or os.cpu_count(),
                                                initializer=_ignore_sigint)
    futs = {}
    try:
        if executor is None or not pending:
            for i in pending:
                commit(i, _run_chunk(tasks[i]))
        else:
            futs = {executor.submit(_run_chunk, tasks[i]): i for i in pending}
            for f in cf.as_completed(futs):
                commit(futs[f], f.result())
    except KeyboardInterrupt:
        bar.close()
        for f in futs:
            f.cancel()
        if own is not None:
            own.shutdown(wait=False, cancel_futures=True)
            _terminate_pool(own)
            own = None
        kept = sum(len(results[i]) for i in done)
        if files is not None:
            files.manifest["status"] = "interrupted"
            files.write_manifest()
            msg = (f"interrupted: kept {len(done)} of {len(tasks)} chunks ({kept} of {P * len(names)} "
                   f"runs) in {files.csv}; finish with: flexctl sweep --resume {files.dir}")
        else:
            msg = (f"interrupted after {len(done)} of {len(tasks)} chunks; nothing kept (no out "
                   "folder)")
        raise SweepInterrupted(msg, done_chunks=len(done), chunks=len(tasks), done_runs=kept,
                               runs=P * len(names), out=None if files is None else files.dir) from None
    except BaseException:
        bar.close()
        for f in futs:
            f.cancel()
        raise
    finally:
        if own is not None:
            own.shutdown()

    rows = [r for i in range(len(tasks)) for r in results[i]]
    table = _table(rows, columns)
    failed = int(np.sum(table["error"] != ""))
    n_valid_errors = sum(1 for r in rows if r["error"].startswith(("ValueError", "TypeError")))
    result = SweepResult(table=table, points=points, controllers=names,
                         info={"chunks": len(tasks), "chunk": study["chunk"], "runs": P * len(names),
                               "points": P, "executor": type(executor).__name__ if executor else "none",
                               "workers": workers, "monte_carlo": study["monte_carlo"],
                               "seed": study["seed"],
                               "sampler": study.get("sampler") if study["monte_carlo"] is not None else None,
                               "task_time": float(sum(walls)), "failed": failed,
                               "resumed": resumed})
    if rows and n_valid_errors == len(rows):
        # No point of the study is valid: a usage error, reported as such.
        if files is not None:
            files.finish(rows, columns)
        raise ValueError(rows[0]["error"].split(": ", 1)[1])
    if files is not None:
        files.finish(rows, columns)
        result.files.append(files.csv)
        result.files += [files.dir / n for n in files.manifest["series"]]
        result.files = [result.files[0], files.manifest_path] + sorted(result.files[1:])
        result.info["run_id"] = files.manifest["run_id"]
        result.info["manifest"] = files.manifest_path
    if figure:
        result.figure = _figure(result, axes, study["monte_carlo"] is not None)
        if files is not None:
            from ..studies.reporting import save_figure
            result.files += save_figure(result.figure, files.dir, "sweep",
                                        tuple(study.get("fig_formats", ("png",))))
    result.wall_time = time.perf_counter() - t_start
    return result


def sweep(grid, controllers="all", *, monte_carlo=None, seed=0, sampler="random", link=None,
          tf=10.0, dt=1e-3, plant="nonlinear", controller_model="nominal", reference=None,
          band=0.02, residual_after=None, out=None, chunk=1000, executor=None, workers=None,
          save_series=False, series=METRIC_SIGNALS, progress=True, figure=True,
          fig_formats=("png",), overwrite=False) -> SweepResult:
    """Run a parameter or gain study for each controller, in chunks on an Executor.

    Parameters
    ----------
    grid : mapping
        Swept key → values. Keys: any name of :func:`flexctl.sim.batch.batch_params`
        for every selected controller (``link_payload_mass`` [kg], ``kp``, …),
        or ``link_<field>_scale`` to scale the nominal link's field (e.g.
        ``link_EI_scale``: EI = scale × nominal EI). Without ``monte_carlo``
        the design is the full grid (the product of the value lists; at most
        :data:`MAX_POINTS` points).
    controllers : str or sequence of str, optional
        Registered controllers (:func:`flexctl.controllers.registry.names` or an alias:
        ``"hybrid"`` is the zero-offset law; also ``"hybrid-paper"``,
        ``"hybrid-paper-saturated"``, ``"hybrid-no-integral"``, ``"hybrid-sign"``, ``"fuzzy"``,
        ``"pd"``, ``"lqr"``, ``"lqg"``, or compare's names) or ``"all"`` (hybrid, fuzzy, pd).
        A controller without a batch run (LQR, LQG) runs on the python-control path,
        :func:`flexctl.simulate` of its registered loop once per point (far slower; its grid
        takes ``reference`` and ``link_*`` keys; ``controller_model`` as for the others).
    monte_carlo : int, optional
        Draw this many points uniformly over [min, max] of each grid entry
        (``numpy.random.default_rng(seed)``) instead of the grid.
    seed : int, optional
        Monte Carlo seed, an integer >= 0 (or None: fresh entropy, not resumable); every
        sampler is reproducible from it.
    sampler : {"random", "lhs", "sobol"}, optional
        Monte Carlo design: ``"random"`` (default) independent uniform draws
        (``numpy.random.default_rng(seed).uniform``); ``"lhs"`` a Latin
        hypercube and ``"sobol"`` a scrambled Sobol' sequence
        (``scipy.stats.qmc``, seeded; Sobol' is balanced for N a power of 2),
        scaled to [min, max] of each grid entry. They fill the box more evenly
        than independent draws (lower discrepancy).
    link : FlexibleLink, optional
        Nominal link (default ``FlexibleLink(TABLE1, 1)``).
    tf, dt, plant, controller_model, band, residual_after : optional
        As in :func:`flexctl.simulate_batch` (``residual_after`` default
        min(3 s, tf/2)).
    reference : float, optional
        Step height, rad (default 1; or sweep ``reference`` in ``grid``).
    out : str or Path, optional
        Folder for ``sweep_metrics.csv``, ``sweep_manifest.json``, ``sweep.png``
        and (``save_series``) ``series_<controller>_<k>.npz``; nothing is
        written when None. Checked (and an older sweep's files replaced)
        before any run.
    chunk : int, optional
        Runs per task (the memory of a task is about
        chunk × samples × 3 series × 8 bytes); also the unit that is saved.
    executor : concurrent.futures.Executor, optional
        Where the chunks run (used as is, not shut down), e.g. a Dask
        ``client.get_executor()``. Default: a local ``ProcessPoolExecutor``
        with ``workers`` processes (``workers=0``: in this process, no pool).
    workers : int, optional
        Processes of the default pool (default ``os.cpu_count()``).
    save_series : bool, optional
        Write the time series ``series`` of each chunk to an NPZ file (needs
        ``out``; the manifest's ``series`` is their index); otherwise only
        metrics are kept.
    series : sequence of str, optional
        Outputs saved with ``save_series`` (default theta, tau, w_tip).
    progress : bool or callable, optional
        True: a text progress bar on stderr; a callable gets (runs done, runs).
    figure : bool, optional
        Draw settling time and residual vibration against the swept keys
        (:func:`flexctl.studies.plots.sweep_map`).
    fig_formats : tuple of {"png", "svg", "pdf"}, optional
        Formats of ``sweep.<fmt>`` (PNG at 150 dpi).
    overwrite : bool, optional
        Replace an unfinished sweep in ``out`` (otherwise that is an error:
        resume it with :func:`resume_sweep`).

    Returns
    -------
    SweepResult
        ``table`` has one row per run; ``table["error"]`` is "" or the error
        of a point that could not run (its metrics NaN).

    Raises
    ------
    ValueError
        Empty grids or values, keys that a selected controller does not take,
        unknown controllers, bad ``chunk``/``workers``/``monte_carlo``/``seed``,
        ``save_series`` without ``out``, an output path that cannot be written,
        an unfinished sweep in ``out``, or a study in which no point is valid.
    SweepInterrupted
        Ctrl-C (a ``KeyboardInterrupt``): finished chunks are kept in ``out``;
        the message says how many and how to resume.

    Notes
    -----
    Each run is independent, so the numbers do not depend on the executor
    (tested: a process pool against one chunk, and a Dask ``LocalCluster``
    against the local pool); a chunk's RK4 step is its stiffest run's (see
    :func:`flexctl.sim.batch.stable_step`), so a stiff point can change the others
    of its chunk to the RK4 error. A resumed sweep uses the same chunks.

    Examples
    --------
    >>> from flexctl import sweep
    >>> res = sweep({"link_payload_mass": [0.0, 0.5]}, "pd", tf=1.0, workers=0, progress=False,
    ...             figure=False)
    >>> res.column("pd", "settling_time").shape
    (2,)
    """
    link = default_link() if link is None else link
    if not isinstance(link, FlexibleLink):
        raise TypeError(f"link must be a flexctl.FlexibleLink, got {type(link).__name__}.")
    if seed is not None:
        seed = check_int("seed", seed, lo=0)
    if monte_carlo is not None:
        monte_carlo = check_int("monte_carlo", monte_carlo, lo=1, hi=MAX_POINTS)
    sampler = check_choice("sampler", sampler, SAMPLERS)
    if isinstance(fig_formats, str) or not all(isinstance(f, str) for f in fig_formats):
        raise TypeError(f"fig_formats must be a sequence of format names (str), got {show(fig_formats)}.")
    study = {
        "grid": grid, "controllers": controllers, "monte_carlo": monte_carlo, "seed": seed,
        "sampler": sampler, "fig_formats": list(fig_formats),
        "tf": check_positive("tf", tf), "dt": check_positive("dt", dt),
        "plant": check_choice("plant", plant, PLANTS),
        "controller_model": check_choice("controller_model", controller_model, CONTROLLER_MODELS),
        "reference": None if reference is None else check_real("reference", reference),
        "band": check_positive("band", band),
        "residual_after": None if residual_after is None else check_nonnegative("residual_after",
                                                                                residual_after),
        "chunk": check_int("chunk", chunk, lo=1), "save_series": check_bool("save_series", save_series),
        "series": series,
    }
    if isinstance(series, str) or not isinstance(series, (Sequence, set, frozenset)) or not all(
            isinstance(s, str) for s in series):
        raise TypeError(f"series must be a sequence of output names (str), got {show(series)}.")
    study["series"] = list(series)
    if workers is not None:
        workers = check_int("workers", workers, lo=0)
    if save_series and out is None:
        raise ValueError("save_series needs out (the folder for the NPZ files).")
    if executor is not None and not isinstance(executor, cf.Executor):
        raise TypeError(f"executor must be a concurrent.futures.Executor, got "
                        f"{type(executor).__name__}.")
    if not (isinstance(progress, bool) or callable(progress)):
        raise TypeError(f"progress must be True, False or a callable, got {show(progress)}.")
    figure = check_bool("figure", figure)
    overwrite = check_bool("overwrite", overwrite)
    names, points, axes, tasks, columns, P = _prepare(study, link)   # validate before any file
    study["controllers"] = names
    study["grid"] = {k: [float(x) for x in a] for k, a in axes.items()}
    files = None
    if out is not None:
        from ..studies.reporting import prepare_out
        files = SweepFiles(prepare_out(out))
    return _execute(study, link, files=files, executor=executor, workers=workers, progress=progress,
                    figure=figure, resumed=False, overwrite=overwrite)


def resume_sweep(out, *, executor=None, workers=None, progress=True, figure=True) -> SweepResult:
    """Finish the sweep in folder ``out`` (interrupted or complete) and return it.

    Reads ``out/sweep_manifest.json`` (the study's parameters, seed and the
    chunks done), keeps the rows of those chunks from ``sweep_metrics.csv``,
    runs the other chunks (same chunks, same design points) and rewrites the
    CSV in design order: the same file as an uninterrupted :func:`sweep`.

    Parameters
    ----------
    out : str or Path
        The sweep's folder.
    executor, workers, progress, figure : optional
        As in :func:`sweep` (how to run; the study itself is the manifest's).

    Raises
    ------
    ValueError
        When the folder holds no readable manifest, or the CSV does not
        match it (each error names the file).
    """
    outdir = check_path("out", out)
    if not outdir.is_dir():
        raise ValueError(f"cannot resume: {str(outdir)!r} is not a folder.")
    files = SweepFiles(outdir)
    if not files.manifest_path.exists():
        raise ValueError(f"cannot resume: {str(files.manifest_path)!r} does not exist (no sweep was "
                         "started in this folder).")
    files.manifest = read_manifest(files.manifest_path)
    files.check_paths()
    if workers is not None:
        workers = check_int("workers", workers, lo=0)
    figure = check_bool("figure", figure)
    try:
        link = link_from_spec(files.manifest["link"])
        study = dict(files.manifest["study"])
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"the sweep manifest {str(files.manifest_path)!r} is incomplete ({exc}).") from None
    return _execute(study, link, files=files, executor=executor, workers=workers, progress=progress,
                    figure=figure, resumed=True, overwrite=False)





def _figure(result, axes, random):
    """Settling time and residual vibration against the swept keys (:func:`.plots.sweep_map`)."""
    from ..studies.plots import sweep_map

    return sweep_map(result, axes, random)
