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
"""

from __future__ import annotations

import concurrent.futures as cf
import itertools
import math
import os
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._validate import check_choice, check_int, check_positive
from .batch import METRIC_SIGNALS, batch_params, simulate_batch
from .guards import warn_reference
from .metrics import METRIC_FIELDS
from .model import PARAM_PREFIX, FlexibleLink
from .params import TABLE1
from .vocabulary import SAMPLERS, SWEEP_ALL, SWEEP_CONTROLLERS, residual_window

__all__ = ["sweep", "SweepResult", "SWEEP_CONTROLLERS", "SCALE_SUFFIX", "parse_range"]

#: Controllers of a sweep (:data:`flexctl.vocabulary.SWEEP_CONTROLLERS`).
SWEEP_CONTROLLERS = SWEEP_CONTROLLERS
#: What ``controllers="all"`` runs.
ALL = SWEEP_ALL
#: A grid key ``link_<field>_scale`` multiplies the nominal link's field (e.g. ``link_EI_scale``).
SCALE_SUFFIX = "_scale"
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
        Written files (CSV, figure, NPZ series).
    figure : matplotlib.figure.Figure or None
    wall_time : float
        Seconds.
    info : dict
        Chunks, workers, executor, runs.
    """

    table: dict
    points: dict
    controllers: list
    files: list = field(default_factory=list)
    figure: object = None
    wall_time: float = 0.0
    info: dict = field(default_factory=dict)

    def __repr__(self) -> str:     # short: no arrays
        from .readout import repr_sweep

        return repr_sweep(self)

    def to_frame(self):
        """The table as a ``pandas.DataFrame``, one row per run (``sweep_metrics.csv`` is written from it)."""
        from .frames import sweep_frame

        return sweep_frame(self)

    def to_xarray(self):
        """The table as an ``xarray.Dataset`` with one dimension per swept key (xarray is optional)."""
        from .frames import sweep_xarray

        return sweep_xarray(self)

    def rows(self) -> list[dict]:
        """The table as one dict per run."""
        keys = list(self.table)
        n = len(self.table["controller"])
        return [{k: _py(self.table[k][i]) for k in keys} for i in range(n)]

    def column(self, controller, name) -> np.ndarray:
        """Column ``name`` for one controller, in design-point order."""
        m = self.table["controller"] == controller
        return self.table[name][m]


def _py(v):
    return v.item() if isinstance(v, np.generic) else v


def parse_range(text: str, name: str = "range") -> np.ndarray:
    """``"a:b:n"`` → ``linspace(a, b, n)``; ``"a"`` → ``[a]``; ``"a,b,c"`` → the values.

    Raises ``ValueError`` naming ``name`` for anything else (n must be ≥ 1, a ≤ b).
    """
    s = str(text).strip()
    try:
        if ":" in s:
            parts = s.split(":")
            if len(parts) != 3:
                raise ValueError
            a, b, n = float(parts[0]), float(parts[1]), int(parts[2])
            if n < 1 or not (math.isfinite(a) and math.isfinite(b)) or b < a or (n == 1 and a != b):
                raise ValueError
            return np.linspace(a, b, n)
        vals = np.array([float(v) for v in s.split(",")])
    except ValueError:
        raise ValueError(f"{name} must be 'start:stop:count' (count >= 1, start <= stop) or "
                         f"comma-separated numbers, got {text!r}.") from None
    if vals.size == 0 or not np.all(np.isfinite(vals)):
        raise ValueError(f"{name} must hold finite numbers, got {text!r}.")
    return vals


def _controllers(controllers):
    if isinstance(controllers, str):
        names = list(ALL) if controllers == "all" else [controllers]
    else:
        names = list(controllers)
    if not names:
        raise ValueError("controllers must name at least one controller.")
    for c in names:
        check_choice("controller", c, tuple(SWEEP_CONTROLLERS) + ("all",))
    return list(dict.fromkeys(names))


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
        try:
            a = np.atleast_1d(np.asarray(v, dtype=float))
        except (TypeError, ValueError):
            raise ValueError(f"grid[{k!r}] must be numbers, got {v!r}.") from None
        if a.ndim != 1 or a.size == 0:
            raise ValueError(f"grid[{k!r}] is empty: give at least one value.")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"grid[{k!r}] must hold finite values.")
        axes[k] = a
    if monte_carlo is None:
        combos = list(itertools.product(*axes.values()))
        return {k: np.array([c[i] for c in combos]) for i, k in enumerate(axes)}, axes
    n = check_int("monte_carlo", monte_carlo, lo=1)
    sampler = check_choice("sampler", sampler, SAMPLERS)
    if sampler == "random":
        rng = np.random.default_rng(seed)
        return {k: rng.uniform(a.min(), a.max(), n) for k, a in axes.items()}, axes
    u = _qmc_unit(sampler, len(axes), n, seed)
    return {k: a.min() + (a.max() - a.min()) * u[:, i] for i, (k, a) in enumerate(axes.items())}, axes


def _resolve(points, link, allowed, controller):
    """Batch params of one controller from the design points (scales → absolute values)."""
    params = {}
    for k, v in points.items():
        if k.endswith(SCALE_SUFFIX) and k.startswith(PARAM_PREFIX):
            base = k[:-len(SCALE_SUFFIX)]
            field_ = base[len(PARAM_PREFIX):]
            if base not in allowed:
                raise ValueError(f"grid key {k!r}: {base!r} is not a link parameter.")
            if getattr(link, "_printed", False):
                raise ValueError(f"grid key {k!r}: paper_link() has fixed printed matrices.")
            params[base] = v * getattr(link.params, field_)
        elif k in allowed:
            params[k] = v
        else:
            raise ValueError(f"grid key {k!r} is not a parameter of the {controller!r} controller; "
                             f"its parameters are {', '.join(allowed)} (and link_<field>_scale).")
    dup = [k for k in params if k in points and k + SCALE_SUFFIX in points]
    if dup:
        raise ValueError(f"grid gives both {dup[0]!r} and {dup[0] + SCALE_SUFFIX!r}.")
    return params


def _run_chunk(task):
    """One chunk: simulate_batch on its runs; metrics (and series to NPZ when asked)."""
    res = simulate_batch(task["loop"], task["params"], law=task["law"], link=task["link"],
                         plant=task["plant"], tf=task["tf"], dt=task["dt"],
                         controller_model=task["controller_model"],
                         outputs=task["series"] if task["npz"] else (),
                         residual_after=task["residual_after"], band=task["band"])
    out = {"metrics": {k: res.metrics[k] for k in _METRICS}, "diverged": res.diverged,
           "params": res.params, "wall_time": res.info["wall_time"], "n_models": res.info["n_models"],
           "npz": None}
    if task["npz"]:
        np.savez_compressed(task["npz"], time=res.time, point=task["point"], **res.outputs)
        out["npz"] = task["npz"]
    return out


class _Progress:
    """Progress of a sweep: a tqdm bar on stderr (:mod:`flexctl.progress`) or a user callback."""

    def __init__(self, total_runs, total_chunks, progress):
        self.runs, self.chunks = total_runs, total_chunks
        self.done_runs = self.done_chunks = 0
        self.cb = progress if callable(progress) else None
        from .progress import bar

        self.bar = bar(total_runs, "sweep", progress is True, unit="run",
                       bar_format="sweep [{bar:30}] {n_fmt}/{total_fmt} runs{postfix}, {elapsed}, "
                                  "ETA {remaining}")
        self.bar.set_postfix_str(f"0/{total_chunks} chunks")

    def update(self, runs):
        self.done_runs += runs
        self.done_chunks += 1
        if self.cb is not None:
            self.cb(self.done_runs, self.runs)
        self.bar.set_postfix_str(f"{self.done_chunks}/{self.chunks} chunks", refresh=False)
        self.bar.update(runs)
        if self.done_chunks == self.chunks:
            self.bar.close()


def sweep(grid, controllers="all", *, monte_carlo=None, seed=0, sampler="random", link=None,
          tf=10.0, dt=1e-3,
          plant="nonlinear", controller_model="nominal", reference=None, band=0.02,
          residual_after=None, out=None, chunk=1000, executor=None, workers=None,
          save_series=False, series=METRIC_SIGNALS, progress=True, figure=True,
          fig_formats=("png",)) -> SweepResult:
    """Run a parameter or gain study for each controller, in chunks on an Executor.

    Parameters
    ----------
    grid : mapping
        Swept key → values. Keys: any name of :func:`flexctl.batch.batch_params`
        for every selected controller (``link_payload_mass`` [kg], ``kp``, …),
        or ``link_<field>_scale`` to scale the nominal link's field (e.g.
        ``link_EI_scale``: EI = scale × nominal EI). Without ``monte_carlo``
        the design is the full grid (the product of the value lists).
    controllers : str or sequence of str, optional
        Names of :data:`SWEEP_CONTROLLERS` (``"hybrid"`` is the zero-offset
        law; also ``"hybrid-paper"``, ``"hybrid-paper-saturated"``, ``"hybrid-no-integral"``,
        ``"hybrid-sign"``, ``"fuzzy"``, ``"pd"``)
        or ``"all"`` (hybrid, fuzzy, pd).
    monte_carlo : int, optional
        Draw this many points uniformly over [min, max] of each grid entry
        (``numpy.random.default_rng(seed)``) instead of the grid.
    seed : int, optional
        Monte Carlo seed (every sampler is reproducible from it).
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
        Folder for ``sweep_metrics.csv``, ``sweep.png`` and (``save_series``)
        ``series_<controller>_<k>.npz``; nothing is written when None.
    chunk : int, optional
        Runs per task (the memory of a task is about
        chunk × samples × 3 series × 8 bytes).
    executor : concurrent.futures.Executor, optional
        Where the chunks run (used as is, not shut down), e.g. a Dask
        ``client.get_executor()``. Default: a local ``ProcessPoolExecutor``
        with ``workers`` processes (``workers=0``: in this process, no pool).
    workers : int, optional
        Processes of the default pool (default ``os.cpu_count()``).
    save_series : bool, optional
        Write the time series ``series`` of each chunk to an NPZ file (needs
        ``out``); otherwise only metrics are kept.
    series : sequence of str, optional
        Outputs saved with ``save_series`` (default theta, tau, w_tip).
    progress : bool or callable, optional
        True: a text progress bar on stderr; a callable gets (runs done, runs).
    figure : bool, optional
        Draw settling time and residual vibration against the swept keys
        (:func:`flexctl.plots.sweep_map`).
    fig_formats : tuple of {"png", "svg", "pdf"}, optional
        Formats of ``sweep.<fmt>`` (PNG at 150 dpi).

    Returns
    -------
    SweepResult

    Raises
    ------
    ValueError
        Empty grids or values, keys that a selected controller does not take,
        unknown controllers, bad ``chunk``/``workers``/``monte_carlo``,
        ``save_series`` without ``out``.

    Notes
    -----
    Each run is independent, so the numbers do not depend on the chunking or
    the executor (tested: a process pool against one chunk, and a Dask
    ``LocalCluster`` against the local pool).

    Examples
    --------
    >>> from flexctl import sweep
    >>> res = sweep({"link_payload_mass": [0.0, 0.5]}, "pd", tf=1.0, workers=0, progress=False,
    ...             figure=False)
    >>> res.column("pd", "settling_time").shape
    (2,)
    """
    t_start = time.perf_counter()
    names = _controllers(controllers)
    points, axes = _design(grid, monte_carlo, seed, sampler)
    link = FlexibleLink(TABLE1, 1) if link is None else link
    if not isinstance(link, FlexibleLink):
        raise TypeError(f"link must be a flexctl.FlexibleLink, got {type(link).__name__}.")
    tf = check_positive("tf", tf)
    chunk = check_int("chunk", chunk, lo=1)
    if workers is not None:
        workers = check_int("workers", workers, lo=0)
    if save_series and out is None:
        raise ValueError("save_series needs out (the folder for the NPZ files).")
    if executor is not None and not isinstance(executor, cf.Executor):
        raise TypeError(f"executor must be a concurrent.futures.Executor, got "
                        f"{type(executor).__name__}.")
    outdir = None
    if out is not None:
        from .reporting import prepare_out
        outdir = prepare_out(out)
    residual_after = residual_window(tf) if residual_after is None else residual_after
    P = next(iter(points.values())).size
    base = {} if reference is None else {"reference": reference}
    warn_reference(points.get("reference", 1.0 if reference is None else reference))  # degrees?

    tasks = []
    for c in names:
        loop, law = SWEEP_CONTROLLERS[c]
        params = {**base, **_resolve(points, link, batch_params(loop, law), c)}
        for k, b0 in enumerate(range(0, P, chunk)):
            rows = slice(b0, min(P, b0 + chunk))
            tasks.append({"controller": c, "rows": rows, "loop": loop, "law": law, "link": link,
                          "params": {k2: (v[rows] if np.ndim(v) else v) for k2, v in params.items()},
                          "plant": plant, "tf": tf, "dt": dt, "controller_model": controller_model,
                          "residual_after": residual_after, "band": band, "series": list(series),
                          "point": np.arange(P)[rows],
                          "npz": str(outdir / f"series_{c}_{k}.npz") if save_series else None})
    bar = _Progress(P * len(names), len(tasks), progress)
    results = [None] * len(tasks)
    own = None
    if executor is None and workers != 0:
        own = executor = cf.ProcessPoolExecutor(max_workers=workers or os.cpu_count())
    try:
        if executor is None:
            for i, task in enumerate(tasks):
                results[i] = _run_chunk(task)
                bar.update(task["rows"].stop - task["rows"].start)
        else:
            futs = {executor.submit(_run_chunk, task): i for i, task in enumerate(tasks)}
            for f in cf.as_completed(futs):
                i = futs[f]
                results[i] = f.result()
                bar.update(tasks[i]["rows"].stop - tasks[i]["rows"].start)
    finally:
        if own is not None:
            own.shutdown()

    # the table: controllers stacked, design-point order
    cols = {"controller": [], "point": []}
    for k in points:
        cols[k] = []
    pkeys = []
    for res in results:
        for k in res["params"]:
            if k not in pkeys:
                pkeys.append(k)
    for k in pkeys:
        cols.setdefault(k, [])
    cols["diverged"] = []
    for k in _METRICS:
        cols[k] = []
    for task, res in zip(tasks, results, strict=True):
        n = task["rows"].stop - task["rows"].start
        cols["controller"].append(np.full(n, task["controller"], dtype=object))
        cols["point"].append(task["point"])
        for k in points:
            cols[k].append(points[k][task["rows"]])
        for k in pkeys:
            if k in points:
                continue
            cols[k].append(res["params"].get(k, np.full(n, np.nan)))
        cols["diverged"].append(res["diverged"])
        for k in _METRICS:
            cols[k].append(res["metrics"][k])
    table = {k: np.concatenate(v) for k, v in cols.items()}
    result = SweepResult(table=table, points=points, controllers=names,
                         info={"chunks": len(tasks), "chunk": chunk, "runs": P * len(names),
                               "points": P, "executor": type(executor).__name__ if executor else "none",
                               "workers": workers, "monte_carlo": monte_carlo, "seed": seed,
                               "sampler": sampler if monte_carlo is not None else None,
                               "task_time": float(sum(r["wall_time"] for r in results))})
    if outdir is not None:
        from .frames import write_frame
        result.files += write_frame(result.to_frame(), outdir, "sweep_metrics", ("csv",))
        result.files += [Path(r["npz"]) for r in results if r["npz"]]
    if figure:
        result.figure = _figure(result, axes, monte_carlo is not None)
        if outdir is not None:
            from .reporting import save_figure
            result.files += save_figure(result.figure, outdir, "sweep", fig_formats)
    result.wall_time = time.perf_counter() - t_start
    return result


def _figure(result, axes, random):
    """Settling time and residual vibration against the swept keys (:func:`flexctl.plots.sweep_map`)."""
    from .plots import sweep_map

    return sweep_map(result, axes, random)
