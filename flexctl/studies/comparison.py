"""Paper reproduction: the hybrid and fuzzy (PI+D)² controllers on a 1 rad step.

:func:`compare` simulates every controller on the chosen plant(s), computes
:func:`flexctl.step_metrics`, checks the paper's claims against the
measured numbers and draws the paper's Figs. 4–7. The CLI ``flexctl compare``
is a thin layer over it.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field

import numpy as np

from .._trace import ResponseMap
from .._validate import check_choice, check_int, check_nonnegative, check_positive, check_real, show
from ..controllers import registry
from ..guards import warn_reference
from ..plant.model import FlexibleLink, paper_link
from ..plant.params import TABLE1
from ..progress import bar
from ..readout import DRIFT_RULE, drift, num, overshoot_text, plural
from ..sim.metrics import step_metrics
from ..studies.reporting import prepare_out, save_figure
from ..studies.verdict import OWN_HYBRID_CLAIMS, claims_by_reading, short_verdict, verdict, verdict_by_reading
from ..vocabulary import (
    CLAIM_HYBRIDS,
    COMPARE_CONTROLLERS,
    ENGINES,
    FIG_FORMATS,
    FORMATS,
    PLANT_CHOICES,
    residual_window,
)

__all__ = ["compare", "CompareResult", "CONTROLLERS", "CLAIM_HYBRIDS", "PLANT_CHOICES",
           "PAPER_CLAIMS", "OWN_HYBRID_CLAIMS", "plant_links", "check_claims", "claims_by_reading",
           "verdict", "short_verdict", "verdict_by_reading", "reading", "metrics_rows", "ENGINES"]

#: Controllers compared by default (:data:`flexctl.vocabulary.COMPARE_CONTROLLERS`, registered
#: in :mod:`flexctl.controllers.registry` with ``compared=True``): key → (family, SMC law or
#: None, actuation). ``compare(controllers=...)`` takes any registered name.
CONTROLLERS = COMPARE_CONTROLLERS
#: The paper's numbers (section 5 and conclusions), by controller family.
PAPER_CLAIMS = {
    "hybrid": {"settling_time": 2.5, "steady_state_error": 0.0, "overshoot": 0.0},
    "fuzzy": {"settling_time": 4.7, "steady_state_error": 0.1},
}
def reading(controller: str) -> str:
    """How a registered controller is read: actuation and law, in words."""
    c = registry.get(controller)
    fam, law, act = c.key
    if fam == "fuzzy":
        return "hub motor, fuzzy stand-in (flexctl's scalings)"
    if fam == "pd":
        return "hub motor, PD only"
    if fam != "hybrid":
        return f"hub motor, {c.description}"
    where = ("modal force (not physically realizable)" if act == "modal" else "hub motor")
    what = {"zero-offset": "flexctl zero-offset (not in the paper)"}.get(law, f"{law} law"
                                                                            if law in ("paper", "sign")
                                                                            else law)
    return f"{where}, {what}"


def plant_links(plant: str = "both", params=None, n_modes: int = 1) -> dict[str, FlexibleLink]:
    """The plants of the comparison, by name.

    ``"consistent"``: ``FlexibleLink(params, n_modes, "clamped-mass", "consistent")``
    (the physics; default Table 1, one mode); ``"paper"``: :func:`flexctl.paper_link`
    (the printed 1-mode matrices, which ``params`` and ``n_modes`` do not change);
    ``"both"``: both.
    """
    plant = check_choice("plant", plant, PLANT_CHOICES)
    params = TABLE1 if params is None else params
    out = {}
    if plant in ("consistent", "both"):
        out["consistent"] = FlexibleLink(params, n_modes, "clamped-mass", "consistent")
    if plant in ("paper", "both"):
        out["paper"] = paper_link()
    return out


def _build_loop(link, ctrl, dt, preset):
    """The python-control loop of a registered controller (the fuzzy one with ``preset``)."""
    c = registry.get(ctrl)
    return c.build(link, preset if c.family == "fuzzy" else None, dt=dt)


@dataclass
class CompareResult:
    """Everything :func:`compare` computed.

    Attributes
    ----------
    responses : Mapping
        ``(plant, controller) → control.TimeResponseData``: a read-only mapping
        (:class:`flexctl._trace.ResponseMap`) that builds each response from the batch
        run's arrays the first time it is read (python-control is imported then; the
        CLI, which reads none, never imports it).
    metrics : dict
        ``(plant, controller) → StepMetrics``.
    rows : list of dict
        The metrics table (one row per plant and controller), as written.
    claims : list of dict
        The paper's claims with the measured number and held / not held.
    figures : dict
        Name → matplotlib figure (empty when ``figures=False``).
    files : list of Path
        Files written.
    timings : dict
        Wall time (s) of each simulation and of the whole call.
    verdict : list of str
        The verdict in plain words, one paragraph each (:func:`verdict`): what was compared,
        the physically realizable result (one hub motor), then, marked "Paper's own figures",
        the modal-force reading and why it is not physically realizable.
    by_reading : list of dict
        Claims held per plant and controller (:func:`claims_by_reading`).
    verdict_by_reading : list of str
        The counts of every reading, one line each (:func:`verdict_by_reading`; what
        ``flexctl compare --verbose`` prints after the verdict).
    """

    responses: dict
    metrics: dict
    rows: list
    claims: list
    figures: dict = field(default_factory=dict)
    files: list = field(default_factory=list)
    timings: dict = field(default_factory=dict)
    verdict: list = field(default_factory=list)
    by_reading: list = field(default_factory=list)
    verdict_by_reading: list = field(default_factory=list)

    def __repr__(self) -> str:     # short: counts, no responses
        from ..readout import repr_compare

        return repr_compare(self)

    def to_frame(self, table: str = "metrics"):
        """A table as a ``pandas.DataFrame``: ``"metrics"`` (default), ``"claims"`` or ``"by_reading"``.

        The files ``metrics.csv``, ``claims.csv`` and ``claims_by_reading.csv`` are written from
        the same rows, byte for byte as :func:`flexctl.studies.frames.write_frame` writes these
        frames (:func:`flexctl.studies.frames.write_compare_tables`): ``pandas.read_csv`` reads them
        back equal.
        """
        from ..studies.frames import compare_frame

        return compare_frame(self, table)


def metrics_rows(metrics: dict, responses: dict | None = None, reference: float = 1.0) -> list[dict]:
    """Table rows from ``{(plant, controller): StepMetrics}`` with the paper's values beside.

    Settling times at the 2 % and 5 % bands about the reference (the paper's
    2.5 s is the 5 % time) and at ``band`` about the final value. With the
    ``responses`` (same keys), three more columns: ``final_angle_rad`` θ(t_f),
    ``drifting`` (still moving at t_f, :data:`flexctl.readout.DRIFT_RULE`) and
    ``overshoot_or_drift`` (the overshoot, or the drift in words when the
    "overshoot" is one: "drifts to 2.26 rad (not settled …)").
    """
    rows = []
    for (plant, ctrl), m in metrics.items():
        fam, law, act = registry.get(ctrl).key
        claim = PAPER_CLAIMS.get(fam, {})
        rows.append({
            "plant": plant,
            "controller": ctrl,
            "actuation": act,
            "law": law or "",
            "settling_2pct_s": m.settling_time_2pct,
            "settling_5pct_s": m.settling_time_5pct,
            "paper_settling_time_s": claim.get("settling_time", float("nan")),
            "settling_final_2pct_s": m.settling_time_final_2pct,
            "overshoot_pct": m.overshoot,
            "steady_state_error_rad": m.steady_state_error,
            "paper_steady_state_error_rad": claim.get("steady_state_error", float("nan")),
            "iae": m.iae,
            "itae": m.itae,
            "peak_torque_Nm": m.peak_torque,
            "mean_torque_Nm": m.mean_torque,
            "peak_tip_deflection_mm": 1e3 * m.peak_tip_deflection,
            "residual_vibration_mm": 1e3 * m.residual_vibration,
            "residual_after_s": m.residual_after,
            "band": m.band,
            "settling_time_s": m.settling_time,
        })
        if responses is not None and (plant, ctrl) in responses:
            d = _drift(responses[(plant, ctrl)], reference, m.band)
            rows[-1].update({"final_angle_rad": d.final_value, "drifting": d.drifting,
                             "overshoot_or_drift": overshoot_text(m.overshoot, None, d)})
    return rows


def _early_peak_torque(resp, window=0.5):
    t = np.asarray(resp.time)
    tau = np.asarray(resp.outputs[resp.output_labels.index("tau")])
    return float(np.max(np.abs(tau[t <= t[0] + window])))


def _oscillates(resp, reference, until):
    t = np.asarray(resp.time)
    e = reference - np.asarray(resp.outputs[resp.output_labels.index("theta")])
    sel = (t > t[0]) & (t <= until)
    s = np.sign(e[sel])
    s = s[s != 0]
    return int(np.count_nonzero(s[1:] != s[:-1]))


def _secs(t):
    """Settling time as text: 'never' when the response did not settle by t_f."""
    return f"{t:.3g} s" if math.isfinite(t) else "never"


def _pct(v):
    return f"{num(max(v, 0.0))} %"        # num: no "-0 %"


def _drift(resp, reference, band=0.02):
    """:func:`flexctl.readout.drift` of a response's hub angle."""
    return drift(resp.time, _sig(resp, "theta"), reference, band)


def check_claims(responses: dict, metrics: dict, reference: float = 1.0) -> list[dict]:
    """Each claim of the paper's section 5 / conclusions, held or not by the numbers.

    Every row names the plant, the claim, the ``reading`` it is judged under
    (actuation and law, :func:`reading`), the settling ``band`` it is judged at
    (the paper's 2.5 s at 5 %, with the 2 % value beside it), the ``rule``
    (what "held" means), the measured number and ``held``. The hybrid claims are
    judged for each controller of :data:`CLAIM_HYBRIDS`.
    """
    claims = []

    def add(plant, ctrl, claim, band, rule, value, held):
        claims.append({"plant": plant, "controller": ctrl, "reading": reading(ctrl),
                       "claim": claim, "band": band, "rule": rule, "measured": value,
                       "held": bool(held)})

    plants = sorted({p for p, _ in metrics}, key=["consistent", "paper"].index)
    for plant in plants:
        fz = metrics.get((plant, "fuzzy (PI+D)^2"))
        fz_resp = responses.get((plant, "fuzzy (PI+D)^2"))
        for ctrl in CLAIM_HYBRIDS:
            m = metrics.get((plant, ctrl))
            if m is None:
                continue
            r = responses[(plant, ctrl)]
            add(plant, ctrl, "settles in 2.5 s", "5 %", "settling time (5 % band) <= 2.75 s",
                f"{_secs(m.settling_time_5pct)} at 5 % ({_secs(m.settling_time_2pct)} at 2 %)",
                m.settling_time_5pct <= 2.75)
            add(plant, ctrl, "almost no overshoot or undershoot", "—",
                f"overshoot and undershoot <= 2 % ({DRIFT_RULE})",
                overshoot_text(m.overshoot, m.undershoot, _drift(r, reference)),
                m.overshoot <= 2 and m.undershoot <= 2)
            add(plant, ctrl, "zero steady-state error after about 3 s", "2 %",
                "abs(theta_d - theta) <= 1e-3 rad at t_f and settled (2 % band) by 3.3 s",
                f"error {num(m.steady_state_error)} rad, settled {_secs(m.settling_time_2pct)} at 2 %",
                abs(m.steady_state_error) <= 1e-3 and m.settling_time_2pct <= 3.3)
            add(plant, ctrl, "virtually no ripple", "—",
                f"RMS w_tip after {m.residual_after:g} s <= 1 % of peak abs(w_tip)",
                f"{1e3 * m.residual_vibration:.3g} mm vs peak {1e3 * m.peak_tip_deflection:.3g} mm",
                m.residual_vibration <= 0.01 * m.peak_tip_deflection)
            if fz is not None:
                add(plant, ctrl, "better tracking than fuzzy (PI+D)^2", "—", "IAE hybrid < IAE fuzzy",
                    f"IAE {m.iae:.3g} vs {fz.iae:.3g} rad s", m.iae < fz.iae)
                ph, pf = _early_peak_torque(r), _early_peak_torque(fz_resp)
                add(plant, ctrl, "higher initial torque than fuzzy", "—",
                    "peak abs(tau) (hub torque) in the first 0.5 s: hybrid > fuzzy",
                    f"{ph:.3g} vs {pf:.3g} N m", ph > pf)
                add(plant, ctrl, "lower mean torque than fuzzy", "—",
                    "mean abs(tau) (hub torque): hybrid < fuzzy",
                    f"{m.mean_torque:.3g} vs {fz.mean_torque:.3g} N m", m.mean_torque < fz.mean_torque)
        if fz is not None:
            ctrl = "fuzzy (PI+D)^2"
            t_end = fz.settling_time_2pct if math.isfinite(fz.settling_time_2pct) else fz.final_time
            n = _oscillates(fz_resp, reference, t_end)
            add(plant, ctrl, "small oscillations in the transient", "2 %",
                "hub error changes sign >= 2 times before settling (2 % band), overshoot <= 20 %",
                f"{plural(n, 'sign change')}, overshoot {_pct(fz.overshoot)}",
                n >= 2 and fz.overshoot <= 20)
            add(plant, ctrl, "settles in 4.7 s (also quoted 3.5 s)", "5 %",
                "settling time (5 % band) in [3.15, 5.17] s",
                f"{_secs(fz.settling_time_5pct)} at 5 % ({_secs(fz.settling_time_2pct)} at 2 %)",
                3.15 <= fz.settling_time_5pct <= 5.17)
            add(plant, ctrl, "0.1 steady-state error", "—",
                "abs(theta_d - theta) at t_f in [0.05, 0.15] rad",
                f"{num(fz.steady_state_error)} rad", 0.05 <= abs(fz.steady_state_error) <= 0.15)
    return claims


def _sig(resp, name, scale=1.0):
    return np.asarray(resp.outputs[resp.output_labels.index(name)]) * scale


def _figures(responses, plants, controllers, reference, band, lengths=None):
    """Figs. 4–7 per plant, drawn by :func:`flexctl.studies.plots.compare_figures` (one palette)."""
    from ..studies.plots import compare_figures

    return compare_figures(responses, plants, controllers, reference, band, lengths)


def _batch_groups(ctrls):
    """Controllers grouped by loop structure: the runs of a group can share one simulate_batch call.

    Only controllers with a batch run (``registry.get(c).batch``); the others run on the
    python-control path.
    """
    groups = {}
    for c in ctrls:
        run = registry.get(c).batch
        if run is None:
            continue
        if run.loop in ("fuzzy", "pd"):
            key = run.loop
        elif run.law == "sign":
            key = "sign"
        else:
            key = "modal" if run.actuation == "modal" else "hybrid"
        groups.setdefault(key, []).append(c)
    return groups


def _call_cost(key, n_runs, tf, dt):
    """Rough relative cost of one simulate_batch call, to start the longest calls first.

    Steps of a run (the PI laws step at 2.5 ms with their crossings, the sign law and PD only
    at 5 ms, the fuzzy loop at ``dt`` with 4 link right-hand sides and two controllers per
    sample) times the runs (compare's calls are small: the plain-float engine, one run at a
    time). Only the order of the calls depends on it, never a number.
    """
    step = {"hybrid": 2.5e-3, "modal": 2.5e-3, "fuzzy": dt / 2}.get(key, 5e-3)
    return tf / step * n_runs


def _run_group(job):
    """One simulate_batch call of :func:`compare` (module level: it runs in a worker process)."""
    from ..sim.batch import simulate_batch

    key, laws, kw = job
    t0 = time.perf_counter()
    if key in ("hybrid", "modal"):
        res = simulate_batch("hybrid", law=laws, actuation="modal" if key == "modal" else "hub", **kw)
    elif key == "sign":
        res = simulate_batch("hybrid", law="sign", **kw)
    else:
        res = simulate_batch(key, **kw)
    return res, time.perf_counter() - t0


def _simulate_batches(links, ctrls, tf, dt, reference, band, res_after, say, workers, preset,
                      show_bar=False, while_waiting=None):
    """Every (plant, controller) response by the batch path, as a :class:`flexctl._trace.Trace`.

    Each loop structure is one simulate_batch call over its controllers and plants; its
    ``engine="auto"`` rule picks the engine (compare's calls, 2 to 8 runs, take the
    plain-float engine). The calls are independent: they run in ``workers`` processes, the
    longest first. Returns the responses and the wall time of each call.
    """
    from ..sim.batch import SCALAR_AUTO_MAX_RUNS, simulate_batch  # noqa: F401 - once, before the workers

    groups = _batch_groups(ctrls)
    jobs, cases_of = [], []
    for key, members in groups.items():
        cases = [(pname, c) for c in members for pname in links]
        # A structure of several controllers is one call per plant when its runs go to the
        # plain-float engine one at a time anyway: the workers then get equal shares (the
        # four PI-law runs of a plant against the rest), not one call of 8 runs on one core.
        split = len(members) > 1 and len(cases) <= SCALAR_AUTO_MAX_RUNS and len(links) > 1
        for part in ([[cs for cs in cases if cs[0] == p] for p in links] if split else [cases]):
            laws = [registry.get(c).batch.law for _, c in part]
            kw = dict(link=[links[p] for p, _ in part], tf=tf, params={"reference": reference},
                      outputs="all", band=band, residual_after=res_after)
            if key == "fuzzy":
                kw["dt"] = dt
                kw["preset"] = preset
            jobs.append((key, laws, kw))
            cases_of.append(part)
    for k, members in enumerate(groups.values(), 1):
        n = len(members) * len(links)
        say(f"[{k}/{len(groups)}] {plural(n, 'run')}: {', '.join(members)} on the "
            f"{' and '.join(links)} plant(s)")
    # Longest first (list scheduling): the batch of the PI laws (1 ms steps) is the longest.
    order = sorted(range(len(jobs)), key=lambda i: -_call_cost(jobs[i][0], len(cases_of[i]), tf, dt))
    workers = min(len(jobs), os.cpu_count() or 1) if workers is None else workers
    pbar = bar(len(jobs), "compare", show_bar, unit="call")
    done = {}
    if workers > 1 and len(jobs) > 1:
        import concurrent.futures as cf

        with cf.ProcessPoolExecutor(max_workers=min(workers, len(jobs))) as pool:
            futs = {pool.submit(_run_group, jobs[i]): i for i in order}
            if while_waiting is not None:     # e.g. the figures' imports, while the workers run
                while_waiting()
            for f in cf.as_completed(futs):
                done[futs[f]] = f.result()
                pbar.update(1)
    else:
        for i in order:
            done[i] = _run_group(jobs[i])
            pbar.update(1)
    pbar.close()
    responses, timings = {}, {}
    for i, (key, _, _) in enumerate(jobs):
        res, wall = done[i]
        timings[("batch", key)] = timings.get(("batch", key), 0.0) + wall
        for b, case in enumerate(cases_of[i]):
            responses[case] = res.trace(b)     # arrays: no python-control until read
    return responses, timings


def _import_plots() -> None:
    """Import what drawing Figs. 4–7 takes (matplotlib.pyplot, the plotting modules: ~0.4 s)."""
    import matplotlib.pyplot  # noqa: F401

    from ..sim import metrics  # noqa: F401 - Fig. 4's settling marks
    from . import plots, reporting  # noqa: F401


def _figures_and_files(result, responses, links, ctrls, reference, band, outdir, formats,
                       fig_formats, say, figures, keep_figures):
    """Draw Figs. 4–7 of ``responses`` (if ``figures``) and write the files of ``result``.

    The figures are kept in ``result.figures`` when ``keep_figures``, closed once saved otherwise
    (not drawn at all without ``outdir``). Fills ``result.files``: the figures, then the tables.
    """
    drawn = {}
    if figures and (keep_figures or outdir is not None):
        say("figures")
        drawn = _figures(responses, list(links), ctrls, reference, band,
                         {p: lk.params.length for p, lk in links.items()})
    try:
        if outdir is not None:
            from ..studies.frames import write_compare_tables

            for name, fig in drawn.items():
                result.files += save_figure(fig, outdir, name, fig_formats)
            result.files += write_compare_tables(result, outdir, formats)
    finally:
        if keep_figures:
            result.figures = drawn
        elif drawn:
            import matplotlib.pyplot as plt

            for fig in drawn.values():
                plt.close(fig)


def _simulate_all(links, ctrls, engine, tf, dt, reference, band, res_after, say, workers, preset,
                  show_bar, while_waiting=None):
    """Every (plant, controller) response of :func:`compare` and its metrics: (responses, metrics, timings).

    ``engine="batch"``: :func:`_simulate_batches` (``while_waiting`` runs while its workers
    simulate) for the controllers with a batch run; ``"python-control"`` (and, with
    ``"batch"``, every controller without a batch run, e.g. LQG): one ``simulate`` per loop,
    here (timings under ``(plant, controller)``).
    """
    responses, metrics, timings = {}, {}, {}
    found = {}
    if engine == "batch" and any(registry.get(c).batch is not None for c in ctrls):
        found, timings = _simulate_batches(links, ctrls, tf, dt, reference, band, res_after, say,
                                           workers, preset, show_bar, while_waiting=while_waiting)
    total = sum(1 for p in links for c in ctrls if (p, c) not in found)
    k = 0
    for pname, link in links.items():
        for ctrl in ctrls:
            if (pname, ctrl) in found:
                resp = found[(pname, ctrl)]
            else:
                from ..sim.simulation import simulate

                k += 1
                say(f"[{k}/{total}] {ctrl} on the {pname} plant (python-control)")
                t0 = time.perf_counter()
                loop = _build_loop(link, ctrl, dt, preset)
                init = registry.get(ctrl).initial_state
                resp = simulate(loop, tf=tf, reference=reference,
                                initial_state=None if init is None else init(loop))
                timings[(pname, ctrl)] = time.perf_counter() - t0
            responses[(pname, ctrl)] = resp
            metrics[(pname, ctrl)] = step_metrics(resp, reference, band, residual_after=res_after)
    return responses, metrics, timings


def compare(out=None, plant: str = "both", tf: float = 10.0, dt: float = 1e-3, *,
            controllers=None, reference: float = 1.0, band: float = 0.02,
            residual_after: float = 3.0, formats=("md", "csv"), fig_formats=("png",),
            figures: bool = True, keep_figures: bool = True, progress=None, engine: str = "batch",
            workers=None, fuzzy_preset=None, params=None, n_modes: int = 1) -> CompareResult:
    """Reproduce the paper's comparison on a step of ``reference`` rad.

    Parameters
    ----------
    out : str or Path, optional
        Folder for figures and tables; nothing is written when None.
    plant : {"consistent", "paper", "both"}, optional
        Which plant(s): the physically consistent 1-mode model, the paper's
        printed matrices, or both (see :func:`plant_links`).
    tf : float, optional
        Final time, s (> 0).
    dt : float, optional
        Sample period of the fuzzy (PI+D)² loop, s (> 0).
    controllers : list of str, optional
        Registered controllers (:func:`flexctl.controllers.registry.names`, or their aliases;
        default :data:`CONTROLLERS`, the paper's set). One without a batch run (``LQR``,
        ``LQG``) runs on the python-control path whatever ``engine``; its timing is under
        ``(plant, controller)``.
    reference : float, optional
        Step height, rad (finite, non-zero).
    band : float, optional
        Settling band (fraction of the reference), default 0.02.
    residual_after : float, optional
        Start of the residual-vibration window, s (shortened to tf/2 when
        tf is shorter).
    formats : tuple of {"md", "csv", "json"}, optional
        Table formats written (metrics and claims).
    fig_formats : tuple of {"png", "svg", "pdf"}, optional
        Figure formats (PNG at 150 dpi).
    figures : bool, optional
        Draw the figures.
    keep_figures : bool, optional
        Keep the drawn figures in ``result.figures`` (default). False: the figures are drawn,
        written to ``out`` and closed, and ``result.figures`` stays empty (the CLI's way; the
        same files). Without ``out`` nothing is drawn then.
    progress : callable or bool, optional
        A callable is called with a one-line message before each simulation;
        a callable or True also shows a progress bar over the batches (tqdm,
        stderr). None or False: quiet.
    engine : {"batch", "python-control"}, optional
        ``"batch"`` (default): :func:`flexctl.simulate_batch` by loop structure
        over all plants — the PI laws of the hub motor together (switching-aware
        RK4, 2.5 ms), the modal reading (2.5 ms), the sign law (5 ms, the step of
        ``simulate``'s fixed-step path), PD only (5 ms), the fuzzy loop (sampled,
        ``dt``); one call per structure, whose ``engine="auto"`` rule picks the
        engine (for these few runs the plain-float one; the numbers are those of
        the numpy engine to rounding). ``"python-control"``:
        ``simulate(hybrid_loop(...))`` and ``simulate(fuzzy_loop(...))`` one by
        one (solve_ivp for the smooth laws). They agree to the tolerances of
        ``tests/test_batch.py``; the responses have the same output names either
        way. ``timings`` holds each structure's wall time (the sum of its calls)
        under ``("batch", structure)``.
    workers : int, optional
        Processes running the simulate_batch calls side by side (``engine="batch"``);
        default one per call up to the number of cores; 0 or 1: in this process.
    fuzzy_preset : FuzzyPreset, optional
        Scalings of the fuzzy stand-in (default :data:`flexctl.PAPER_FUZZY`,
        tuned by :func:`flexctl.tune_fuzzy` with the hybrid's own peak torque,
        7.81 N m, as its torque cap, so that the torque claims compare equal
        budgets).
    params : LinkParams, optional
        Parameters of the consistent plant (default :data:`flexctl.TABLE1`).
    n_modes : int, optional
        Assumed modes of the consistent plant (default 1); the printed model
        ``paper_link()`` always has one.

    Returns
    -------
    CompareResult
        ``verdict`` holds the verdict in plain words (what was compared, what held with the
        hub motor, then the paper's modal-force reading), ``verdict_by_reading`` the counts
        per reading; ``claims`` one row per claim, reading and plant.
    """
    from .._guards import grid_points
    from ..sim.simulation import OUTPUT_STEP

    tf = check_positive("tf", tf)
    dt = check_positive("dt", dt)
    if dt >= tf:
        raise ValueError(f"dt must be smaller than tf = {tf} s, got {dt}.")
    grid_points(tf, OUTPUT_STEP, step_name="the output step 5 ms")
    grid_points(tf, dt, step_name="dt")
    band = check_positive("band", band)
    reference = check_real("reference", reference)
    from ..sim.simulation import MAX_STATE
    if not 0.0 < abs(reference) < MAX_STATE:
        raise ValueError(f"reference must satisfy 0 < |reference| < {MAX_STATE:g} rad (states beyond count "
                         f"as divergence), got {show(reference)}.")
    warn_reference(reference)          # |reference| > 2 pi: degrees? (the batches run in workers)
    residual_after = check_nonnegative("residual_after", residual_after)
    if workers is not None:
        workers = check_int("workers", workers, lo=0)
    for nm, v in (("formats", formats), ("fig_formats", fig_formats)):
        if isinstance(v, str) or not all(isinstance(f, str) for f in v):
            raise TypeError(f"{nm} must be a sequence of format names (str), got {show(v)}.")
    if controllers is not None and (not isinstance(controllers, (list, tuple))
                                    or not all(isinstance(c, str) for c in controllers)):
        raise TypeError(f"controllers must be a list of registered controller names, got "
                        f"{show(controllers)}.")
    if progress is not None and not callable(progress) and not isinstance(progress, bool):
        raise TypeError(f"progress must be None, a bool or a callable, got {type(progress).__name__}.")
    engine = check_choice("engine", engine, ENGINES)
    for f in formats:
        check_choice("format", f, FORMATS)
    for f in fig_formats:
        check_choice("figure format", f, FIG_FORMATS)
    ctrls = list(CONTROLLERS) if controllers is None else list(
        dict.fromkeys(registry.get(c).name for c in controllers))   # unknown: ValueError listing them
    links = plant_links(plant, params, n_modes)
    from ..controllers.presets import PAPER_FUZZY, FuzzyPreset

    preset = PAPER_FUZZY if fuzzy_preset is None else fuzzy_preset
    if not isinstance(preset, FuzzyPreset):
        raise TypeError(f"fuzzy_preset must be a FuzzyPreset, got {type(preset).__name__}.")
    outdir = prepare_out(out) if out is not None else None
    say = progress if callable(progress) else (lambda msg: None)
    show_bar = progress is True          # a message callback (the CLI) prints its own lines
    res_after = residual_window(tf, residual_after)
    t_start = time.perf_counter()
    draw = figures and (keep_figures or outdir is not None)
    responses, metrics, timings = _simulate_all(
        links, ctrls, engine, tf, dt, reference, band, res_after, say, workers, preset, show_bar,
        while_waiting=_import_plots if draw else None)
    rows = metrics_rows(metrics, responses, reference)
    claims = check_claims(responses, metrics, reference)
    told = None if params is None or params == TABLE1 else "the given parameters"
    result = CompareResult(ResponseMap(responses), metrics, rows, claims, timings=timings,
                           verdict=verdict(claims, rows, reference=reference, tf=tf,
                                           n_modes=n_modes, params=told),
                           by_reading=claims_by_reading(claims),
                           verdict_by_reading=verdict_by_reading(claims))
    _figures_and_files(result, responses, links, ctrls, reference, band, outdir, formats,
                       fig_formats, say, figures, keep_figures)
    result.timings["total"] = time.perf_counter() - t_start
    return result



