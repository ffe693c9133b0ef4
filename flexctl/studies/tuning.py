"""Tuning studies: the fuzzy (PI+D)² search (:func:`tune_fuzzy`, its vibration design and the
hybrid's peak torque that caps it) and the LQR torque match (:func:`match_peak_torque`).

Candidates are simulated together with :func:`flexctl.simulate_batch` (one batch per stage).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import control as ct
import numpy as np

from .._guards import grid_points
from .._validate import (
    check_bool,
    check_choice,
    check_finite_array,
    check_int,
    check_positive,
    check_real,
    show,
)
from ..controllers.fuzzy_pid import FUZZY_PID_STATES
from ..controllers.lqr import _check_q_r, lqr_gain
from ..controllers.presets import FuzzyDesign, FuzzyPreset, _rigid_inertia, design_preset, vibration_sign
from ..loops import lqr_loop
from ..plant.model import check_link, default_link
from ..progress import bar
from ..vocabulary import PLANTS, residual_window

__all__ = ["vibration_design", "FuzzyTuning", "hybrid_peak_torque", "tune_fuzzy", "TorqueMatch",
           "match_peak_torque"]


# --------------------------------------------------------------------------
# Fast stepping of a fuzzy loop
# --------------------------------------------------------------------------
# --------------------------------------------------------------------------
# Tuning
# --------------------------------------------------------------------------
def _loop_rows(link):
    """A, B and the output rows theta, theta_dot, w_tip, w_tip_dot of the linear link."""
    P = link.linear()
    C = np.asarray(P.C)
    lab = list(P.output_labels)
    rows = np.array([C[lab.index(k)] for k in ("theta", "theta_dot", "w_tip", "w_tip_dot")])
    return np.asarray(P.A), np.asarray(P.B), rows


def _closed_loop_poles(mats, kp, kd, kpf, kdf, sign):
    """Poles of the linear link with τ = −kp θ − kd θ̇ + sign(−kpf w − kdf ẇ) (continuous equivalent)."""
    A, B, rows = mats
    K = np.array([-kp, -kd, -sign * kpf, -sign * kdf]) @ rows
    return np.linalg.eigvals(A + B @ K[None, :])


def vibration_design(link, omega_r, kpf_grid=None, kdf_grid=None):
    """Equivalent (K_Pf, K_Df) of the vibration block that best damp the linear loop.

    Parameters
    ----------
    link : FlexibleLink
        Design link (its ``linear()`` model).
    omega_r : float
        Rigid bandwidth of the hub PD, rad/s (K_P = J ω², K_D = 2 J ω).
    kpf_grid, kdf_grid : array_like, optional
        Candidate K_Pf [N m/m] and K_Df [N m s/m]; defaults
        ``0..200`` by 5 and ``0..60`` by 1.

    Returns
    -------
    dict
        ``vib_kp``, ``vib_kd`` (the maximizer, first on ties), ``zeta_min``
        (smallest damping ratio of the closed-loop poles) and ``poles``.

    Notes
    -----
    Continuous equivalent of the linear range: τ = −K_P θ − K_D θ̇ + K_P θ_d
    + s(−K_Pf w − K_Df ẇ), s = :func:`vibration_sign`; the hub integral is
    left out (it is slow and is chosen afterwards).
    """
    check_link(link)
    omega_r = check_positive("omega_r", omega_r)
    kpf_grid = np.arange(0.0, 200.0 + 1e-9, 5.0) if kpf_grid is None else \
        check_finite_array("kpf_grid", kpf_grid, ndim=1, min_size=1, max_abs=1e100)
    kdf_grid = np.arange(0.0, 60.0 + 1e-9, 1.0) if kdf_grid is None else \
        check_finite_array("kdf_grid", kdf_grid, ndim=1, min_size=1, max_abs=1e100)
    if kpf_grid.size * kdf_grid.size > 1_000_000:
        raise ValueError(f"kpf_grid x kdf_grid has {kpf_grid.size * kdf_grid.size:,} candidates, more "
                         "than the limit of 1,000,000.")
    J = _rigid_inertia(link)
    try:
        kp, kd = J * omega_r ** 2, 2 * J * omega_r
    except OverflowError:
        kp = kd = math.inf
    if not (math.isfinite(kp) and kp > 0 and math.isfinite(kd) and kd > 0):
        raise ValueError(f"omega_r = {omega_r:g} rad/s gives the hub gains K_P = J omega_r^2 = {kp:g}, "
                         f"K_D = 2 J omega_r = {kd:g}, which must be finite and positive.")
    s = vibration_sign(link)
    mats = _loop_rows(link)
    best = None
    for kdf in kdf_grid:
        for kpf in kpf_grid:
            with np.errstate(all="ignore"):
                ev = _closed_loop_poles(mats, kp, kd, kpf, kdf, s)
                zeta = float(np.min(-ev.real / np.abs(ev)))
            if not np.isfinite(zeta):
                raise ValueError(f"The closed-loop poles are not finite for K_Pf = {kpf:g}, K_Df = "
                                 f"{kdf:g} (kpf_grid, kdf_grid) with omega_r = {omega_r:g}: the gains "
                                 "are too large.")
            if best is None or zeta > best["zeta_min"] + 1e-12:
                best = {"vib_kp": float(kpf), "vib_kd": float(kdf), "zeta_min": zeta, "poles": ev}
    return best


@dataclass(frozen=True)
class FuzzyTuning:
    """Result of :func:`tune_fuzzy`.

    Attributes
    ----------
    preset : FuzzyPreset
        The winner.
    design : FuzzyDesign
        Its design numbers.
    score : float
        Its score.
    rows : tuple of dict
        Every candidate: design numbers, ``first_torque`` [N m], and for the
        simulated ones ``score``, ``itae``, ``residual_vibration``,
        ``peak_torque``, ``settling_time``, ``overshoot``,
        ``steady_state_error``; ``feasible`` (peak torque within the cap).
    vibration : dict
        ``{omega_r: vibration_design(...)}``.
    """

    preset: FuzzyPreset
    design: FuzzyDesign
    score: float
    rows: tuple = field(repr=False)
    vibration: dict = field(repr=False)


_SCORE_FIELDS = ("itae", "residual_vibration", "peak_torque", "settling_time", "overshoot",
                 "steady_state_error")


def _score_presets(link, presets, dt, tf, reference, plant, tau_cap, itae_scale, vib_scale):
    """Score fuzzy presets on a step, all in one :func:`flexctl.simulate_batch` ("fuzzy") run.

    Score = ITAE/itae_scale + residual vibration/vib_scale; feasible when the peak |τ| stays
    within ``tau_cap``. A diverging candidate is infeasible (score inf) and the search goes on.
    Returns one dict per preset, in order.
    """
    from ..sim.batch import simulate_batch

    if not presets:
        return []
    gains = {}
    for preset in presets:
        for role, g in (("hub", preset.hub.at(dt)), ("vib", preset.vib.at(dt))):
            for f in ("kp", "ki", "kd", "kupi", "kud", "L", "L_d", "u_max"):
                v = getattr(g, f)
                gains.setdefault(f"{role}_{f}", []).append(math.inf if v is None else float(v))
    res = simulate_batch("fuzzy", {"reference": reference, **gains}, link=link, plant=plant, tf=tf,
                         dt=dt, preset=presets[0], outputs=(), residual_after=residual_window(tf))
    out = []
    for b in range(len(presets)):
        if res.diverged[b]:
            nan = math.nan
            out.append({"score": math.inf, **{k: nan for k in _SCORE_FIELDS}, "feasible": False,
                        "error": "the simulation diverged"})
            continue
        m = {k: float(res.metrics[k][b]) for k in _SCORE_FIELDS}
        out.append({"score": m["itae"] / itae_scale + m["residual_vibration"] / vib_scale, **m,
                    "feasible": bool(m["peak_torque"] <= tau_cap)})
    return out


def hybrid_peak_torque(link, reference=1.0, kp=None) -> float:
    """Peak |τ| of the hybrid controller on a step: its torque at t = 0, N m.

    At rest δ = δ̇ = 0, so σ = 0 and u_f = 0, and the augmented PD gives
    u_r = M_θθ(0) K_P θ_d (:func:`flexctl.controllers.hybrid.augmented_pd_torque`); it is
    the hybrid's peak on the plants of :func:`flexctl.compare` (checked there).

    Parameters
    ----------
    link : FlexibleLink
        The link (its M_θθ(0), kg m²).
    reference : float, optional
        Step height θ_d, rad.
    kp : float, optional
        K_P of the augmented PD, 1/s² (default that of ``augmented_pd``: 5).
    """
    from ..controllers.hybrid import augmented_pd, augmented_pd_torque

    check_link(link)
    reference = check_real("reference", reference)
    if kp is None:
        import inspect

        kp = float(inspect.signature(augmented_pd).parameters["kp"].default)
    peak = abs(float(augmented_pd_torque(reference, 0.0, 0.0, check_positive("kp", kp), 0.0,
                                         _rigid_inertia(link))))
    if not math.isfinite(peak):
        raise ValueError(f"The hybrid's peak torque M_theta_theta(0) * kp * reference overflows for "
                         f"reference = {reference:g} rad and kp = {kp:g} 1/s^2: they are too large.")
    return peak
def _positive_list(name, values):
    """A non-empty 1-D sequence of finite positive floats, as a tuple."""
    arr = check_finite_array(name, values, ndim=1, min_size=1)
    if not np.all(arr > 0):
        raise ValueError(f"{name} must hold positive values, got {show(values)}.")
    return tuple(float(v) for v in arr)


def tune_fuzzy(link=None, *, dt=1e-3, omegas=(2.0, 2.5, 3.0, 4.0), integral_times=(4.0, 2.0, 1.5, 1.0),
               L_ratios=(1 / 8, 1 / 4, 1 / 3, 1 / 2, 1.0, 4.0, 64.0),
               L_vibs=(250.0, 1000.0, 4000.0, 1.0e6), vib_integral_times=(math.inf, 8.0, 4.0, 2.0, 1.0),
               tau_cap=None, tf=10.0, reference=1.0, plant="linear", itae_scale=1.0,
               vibration_scale=2.5e-4, verbose=False, progress=False) -> FuzzyTuning:
    """Choose the fuzzy scalings the paper does not give, by the procedure of :class:`FuzzyPreset`.

    Parameters
    ----------
    link : FlexibleLink, optional
        Design link; default ``FlexibleLink(TABLE1, 1)``.
    dt : float, optional
        Sample period T, s.
    omegas : sequence of float, optional
        Rigid bandwidths ω_r tried, rad/s.
    integral_times : sequence of float, optional
        Hub integral times T_i tried, s.
    L_ratios : sequence of float, optional
        Hub L / (kp·reference/T) tried.
    L_vibs : sequence of float, optional
        Vibration-block L tried (second stage).
    vib_integral_times : sequence of float, optional
        Vibration-block integral times T_i,vib = kp/ki tried in the second
        stage, s (``inf``: no integral), together with ``L_vibs``.
    tau_cap : float, optional
        Largest admissible peak |τ|, N m. Default: the hybrid controller's
        peak torque on the same link and step, :func:`hybrid_peak_torque`
        (the augmented PD's torque at t = 0, M_θθ(0) K_P θ_d), so that the
        two controllers are compared at an equal torque budget.
    tf : float, optional
        Length of each run, s.
    reference : float, optional
        Step height, rad.
    plant : {"linear", "nonlinear"}, optional
        Plant of the runs (default the sampled linear model: ~0.5 s a run).
    itae_scale, vibration_scale : float, optional
        Score = ITAE/itae_scale + residual_vibration/vibration_scale
        (rad s², m).
    verbose : bool, optional
        Print each candidate.
    progress : bool, optional
        Show a progress bar over the candidates (tqdm, on stderr).

    Returns
    -------
    FuzzyTuning
        The winner and the whole table.

    Notes
    -----
    Candidates whose first-sample torque already exceeds the cap (it is
    the hub PI's jump K_uPI F(ki r, kp r/T), computed from the block at
    rest) are not simulated.  With the defaults the search runs 67
    simulations (~15 s) and returns :data:`PAPER_FUZZY_DESIGN` (the table
    is in :class:`FuzzyPreset`).
    """
    if link is None:
        link = default_link()
    check_link(link)
    dt = check_positive("dt", dt)
    omegas = _positive_list("omegas", omegas)
    integral_times = _positive_list("integral_times", integral_times)
    L_ratios = _positive_list("L_ratios", L_ratios)
    L_vibs = _positive_list("L_vibs", L_vibs)
    try:
        vib_integral_times = tuple(float(v) for v in vib_integral_times)
    except (TypeError, ValueError):
        raise TypeError(f"vib_integral_times must be a sequence of numbers in (0, inf], got "
                        f"{show(vib_integral_times)}.") from None
    if not vib_integral_times or not all(v > 0 for v in vib_integral_times):
        raise ValueError(f"vib_integral_times must hold values in (0, inf] (inf: no integral), got "
                         f"{show(vib_integral_times)}.")
    verbose = check_bool("verbose", verbose)
    tf = check_positive("tf", tf)
    if dt > tf:
        raise ValueError(f"dt must not exceed tf = {tf:g} s, got {dt!r}.")
    reference = check_positive("reference", reference)
    tau_cap = hybrid_peak_torque(link, reference) if tau_cap is None else check_positive("tau_cap",
                                                                                          tau_cap)
    itae_scale = check_positive("itae_scale", itae_scale)
    vibration_scale = check_positive("vibration_scale", vibration_scale)
    plant = check_choice("plant", plant, PLANTS)
    args = (dt, tf, reference, plant, tau_cap, itae_scale, vibration_scale)
    rows = []
    vibd = {}
    best = None
    ref_in = np.array([reference, 0.0])
    pending = []                 # (row, design, preset) of the candidates within the torque cap
    pbar = bar(len(omegas) * len(integral_times) * len(L_ratios)
               + len(vib_integral_times) * len(L_vibs), "tune_fuzzy", bool(progress), unit="candidate")
    for w in omegas:
        try:
            vibd[w] = vibration_design(link, w)
        except ValueError as exc:
            raise ValueError(f"omegas holds omega_r = {w:g} rad/s, for which the vibration design "
                             f"fails: {exc}") from None
        for ti in integral_times:
            for lr in L_ratios:
                try:
                    design = FuzzyDesign(omega_r=w, integral_time=ti, L_ratio=lr,
                                         vib_kp=vibd[w]["vib_kp"], vib_kd=vibd[w]["vib_kd"],
                                         L_vib=max(L_vibs), reference=reference)
                    preset = design_preset(design, link, dt)
                except ValueError as exc:
                    # e.g. the best vibration gain on the grid is zero for this omega_r: no block
                    rows.append({"omega_r": w, "integral_time": ti, "L_ratio": lr,
                                 "feasible": False, "error": f"omega_r = {w:g}: {exc}"})
                    continue
                hub = preset.hub.block(name="hub", inputs=("r", "y"), outputs="u")
                first = abs(float(hub.outfcn(0.0, np.zeros(len(FUZZY_PID_STATES)), ref_in, {})[0]))
                row = {"omega_r": w, "integral_time": ti, "L_ratio": lr, "L_vib": design.L_vib,
                       "first_torque": first}
                if first <= tau_cap:
                    pending.append((row, design, preset))
                else:
                    row["feasible"] = False
                rows.append(row)
    for (row, design, _), score in zip(pending, _score_presets(link, [c[2] for c in pending], *args),
                                       strict=True):
        row.update(score)
        if row["feasible"] and (best is None or row["score"] < best[0]):
            best = (row["score"], design)
    pbar.update(len(omegas) * len(integral_times) * len(L_ratios))
    if verbose:
        for row in rows:
            print(row, flush=True)
    if best is None:
        pbar.close()
        errors = [r["error"] for r in rows if r.get("error")]
        why = f" (the candidates could not be built or run, e.g.: {errors[0]})" if errors else ""
        raise ValueError(f"No candidate of the grid (omegas, integral_times, L_ratios, L_vibs) keeps the "
                         f"peak torque within tau_cap = {tau_cap!r} N m for a "
                         f"step of reference = {reference:g} rad at dt = {dt:g} s{why}; raise the cap or "
                         "widen the grid.")
    stage1 = best[1]
    stage2 = []
    for ti_v in vib_integral_times:
        for lv in L_vibs:
            if lv == stage1.L_vib and ti_v == stage1.vib_integral_time:
                continue                       # the stage-1 winner: scored already
            design = replace(stage1, L_vib=lv, vib_integral_time=ti_v)
            row = {"omega_r": design.omega_r, "integral_time": design.integral_time,
                   "L_ratio": design.L_ratio, "L_vib": lv, "vib_integral_time": ti_v}
            stage2.append((row, design, design_preset(design, link, dt)))
    for (row, design, _), score in zip(stage2, _score_presets(link, [c[2] for c in stage2], *args),
                                       strict=True):
        row.update(score)
        rows.append(row)
        if verbose:
            print(row, flush=True)
        if row["feasible"] and row["score"] < best[0]:
            best = (row["score"], design)
    pbar.update(len(vib_integral_times) * len(L_vibs))
    pbar.close()
    design = best[1]
    preset = design_preset(design, link, dt, note="tune_fuzzy()")
    return FuzzyTuning(preset=preset, design=design, score=best[0], rows=tuple(rows),
                       vibration=vibd)


@dataclass(frozen=True)
class TorqueMatch:
    """Result of :func:`match_peak_torque`.

    Attributes
    ----------
    R : float
        Torque weight found, 1/(N·m)².
    K : numpy.ndarray
        The LQR gain at that R.
    peak_torque : float
        max |τ| of the step response at that R, N·m.
    target : float
        The requested peak, N·m.
    iterations : int
        Bisection steps taken.
    history : tuple of (float, float)
        Every (R, peak |τ|) evaluated, in order.
    """

    R: float
    K: np.ndarray
    peak_torque: float
    target: float
    iterations: int
    history: tuple = field(repr=False)


def _peak_torque(link, Q, R, reference, tf, dt):
    loop = lqr_loop(link, Q, R, plant="linear")
    T = np.linspace(0.0, tf, max(1, int(round(tf / dt))) + 1)
    resp = ct.forced_response(loop, T, np.full(T.shape, reference))
    tau = np.asarray(resp.outputs)[loop.output_labels.index("tau")]
    return float(np.max(np.abs(tau)))


def match_peak_torque(link, peak_torque: float, Q=None, *, reference: float = 1.0,
                      tf: float = 10.0, dt: float = 5e-3, bracket=(1e-8, 1e8), rtol: float = 1e-6,
                      max_iter: int = 200) -> TorqueMatch:
    r"""The R for which the LQR loop's step needs a given peak torque (bisection on log R).

    Parameters
    ----------
    link : FlexibleLink
        Plant and design model.
    peak_torque : float
        Target max |τ| over the step response, N·m (> 0), e.g. the hybrid's.
    Q : array_like, optional
        State weight (default ``lqr_weights(link)``).
    reference : float, optional
        Step height, rad (> 0).
    tf, dt : float, optional
        Horizon and output step of the (exact, linear) step response that
        measures the peak, s.
    bracket : (float, float), optional
        R_lo < R_hi, 1/(N·m)²: the peak at R_lo must be ≥ the target and at
        R_hi ≤ the target.
    rtol : float, optional
        Stop when the bracket's R_hi/R_lo − 1 < rtol.
    max_iter : int, optional
        Bisection step limit.

    Returns
    -------
    TorqueMatch

    Raises
    ------
    ValueError
        If the bracket does not contain the target.

    Notes
    -----
    Procedure: evaluate p(R) = max_t |τ(t)| of the exact step response of the
    *linear* loop ``lqr_loop(link, Q, R, plant="linear")`` on
    [0, tf]. A larger R penalizes torque more, so p decreases with R;
    check p(R_lo) ≥ target ≥ p(R_hi), then halve the bracket in log R
    (geometric mean) keeping the target inside, until R_hi/R_lo < 1 + rtol,
    and return R_hi's side (the peak at or just below the target). The
    linear loop is used because the peak occurs at the start of the step,
    τ(0) = K_θ r, before the deflection grows — so the nonlinear loop has the
    same peak — and an exact linear response costs milliseconds. Since
    K_θ = √(Q_θθ/R) (:func:`lqr_gain`), when the peak is at t = 0 the
    answer is R = Q_θθ r²/τ_peak²; the bisection does not assume it, and the
    tests check the two agree.
    """
    check_link(link)
    target = check_positive("peak_torque", peak_torque)
    reference = check_positive("reference", reference)
    tf = check_positive("tf", tf)
    dt = check_positive("dt", dt)
    rtol = check_positive("rtol", rtol, lo=1e-14, hi=1.0)
    max_iter = check_int("max_iter", max_iter, 1, 10_000)
    grid_points(tf, dt, step_name="dt")
    try:
        if isinstance(bracket, (str, bytes, dict)) or len(bracket) != 2:
            raise TypeError
        lo, hi = (check_positive("bracket", b) for b in bracket)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"bracket must be two positive numbers R_lo < R_hi, got {show(bracket)}.") from exc
    if not lo < hi:
        raise ValueError(f"bracket must satisfy R_lo < R_hi, got {bracket!r}.")
    Q, _ = _check_q_r(link, Q, 1.0)
    history = []

    def peak(R):
        p = _peak_torque(link, Q, R, reference, tf, dt)
        history.append((R, p))
        return p

    p_lo, p_hi = peak(lo), peak(hi)
    if not p_lo >= target >= p_hi:
        raise ValueError(f"The bracket R in [{lo:g}, {hi:g}] gives peak torques [{p_lo:.6g}, "
                         f"{p_hi:.6g}] N m for a step of reference = {reference:g} rad, which do not "
                         f"contain the target peak_torque = {target:.6g} N m; widen the bracket.")
    it = 0
    while hi / lo - 1.0 > rtol and it < max_iter:
        mid = math.sqrt(lo * hi)
        p_mid = peak(mid)
        if p_mid > target:
            lo = mid
        else:
            hi, p_hi = mid, p_mid
        it += 1
    return TorqueMatch(R=hi, K=lqr_gain(link, Q, hi), peak_torque=p_hi, target=target,
                       iterations=it, history=tuple(history))
