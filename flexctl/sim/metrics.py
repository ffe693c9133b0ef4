"""Step-response metrics of the hub angle, the torque and the tip vibration.

:func:`step_metrics` reduces a ``control.TimeResponseData`` with outputs named
``theta`` (rad), ``tau`` (N·m) and ``w_tip`` (m) to a :class:`StepMetrics`.
The step-shape fields follow the definitions of ``control.step_info``
(RiseTimeLimits = (0.1, 0.9), SettlingTimeThreshold = ``band``, final
value = the reference), with crossing times interpolated linearly between
samples instead of rounded to the next sample.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .._validate import (
    check_choice,
    check_finite_array,
    check_nonnegative,
    check_positive,
    check_real,
    check_response,
    is_complex,
    show,
)
from ..vocabulary import SETTLE_ABOUT, residual_window

__all__ = ["StepMetrics", "step_metrics", "step_metrics_arrays", "SETTLE_ABOUT", "METRIC_FIELDS",
           "SETTLING_BANDS"]



@dataclass(frozen=True)
class StepMetrics:
    """Metrics of one step response (units in brackets).

    Attributes
    ----------
    reference : float
        Step height θ_d [rad].
    band : float
        Settling band, a fraction of |reference| (0.02 = 2 %).
    settle_about : str
        ``"reference"`` or ``"final"``: the value the band is centred on.
    rise_time : float
        10 %–90 % rise time [s]; NaN if 90 % is never reached.
    settling_time : float
        Time after which θ stays inside the band [s]; NaN if it is outside at
        the final time.
    overshoot : float
        Peak beyond the reference, % of |reference| (0 if none).
    undershoot : float
        Largest excursion in the wrong direction (below 0 for a positive
        step), % of |reference| (0 if none).
    steady_state_error : float
        θ_d − θ at the final time [rad].
    iae, ise, itae : float
        ∫|e| dt [rad·s], ∫e² dt [rad²·s], ∫t|e| dt [rad·s²] of e = θ_d − θ.
    peak_torque, mean_torque : float
        max |τ| and time-average of |τ| [N·m]; NaN without a ``tau`` output.
    peak_tip_deflection : float
        max |w_tip| [m]; NaN without a ``w_tip`` output.
    residual_vibration : float
        time-RMS of w_tip over t ≥ ``residual_after`` [m] (about zero: the rest
        deflection is zero in the horizontal plane); NaN without ``w_tip``.
    residual_after : float
        Start of the residual window [s].
    final_time : float
        Last time of the response [s].
    settling_time_2pct, settling_time_5pct : float
        Settling time in a ±2 % / ±5 % band about the reference [s] (NaN if
        not settled at the final time), whatever ``band`` is.
    settling_time_final_2pct, settling_time_final_5pct : float
        The same about the final value θ(t_f), as ``control.step_info`` [s]
        (NaN when θ(t_f) = 0).
    """

    reference: float
    band: float
    settle_about: str
    rise_time: float
    settling_time: float
    overshoot: float
    undershoot: float
    steady_state_error: float
    iae: float
    ise: float
    itae: float
    peak_torque: float
    mean_torque: float
    peak_tip_deflection: float
    residual_vibration: float
    residual_after: float
    final_time: float
    settling_time_2pct: float = float("nan")
    settling_time_5pct: float = float("nan")
    settling_time_final_2pct: float = float("nan")
    settling_time_final_5pct: float = float("nan")

    def __repr__(self) -> str:
        """Short: settling (2 %, 5 %), overshoot, error, IAE, torque, residual (all fields: as_dict)."""
        from ..readout import repr_step_metrics

        return repr_step_metrics(self)

    def as_dict(self) -> dict:
        """Return the metrics as a plain ``{field: value}`` dict."""
        return dataclasses.asdict(self)


#: The fixed settling bands reported beside ``band`` (fractions), by field suffix.
SETTLING_BANDS = {"2pct": 0.02, "5pct": 0.05}

#: Field names of :class:`StepMetrics` (the keys of :func:`step_metrics_arrays`).
METRIC_FIELDS = tuple(f.name for f in dataclasses.fields(StepMetrics))


def _first_crossing(t, y, level):
    """First time each row of y (B, T) reaches ``level`` (B,) (rising), interpolated; NaN if never."""
    hit = y >= level[:, None]
    k = hit.argmax(axis=1)
    km = np.maximum(k - 1, 0)
    rows = np.arange(y.shape[0])
    y0, y1 = y[rows, km], y[rows, k]
    with np.errstate(divide="ignore", invalid="ignore"):
        tc = t[km] + (level - y0) / (y1 - y0) * (t[k] - t[km])
    return np.where(hit[rows, k], np.where(k == 0, t[0], tc), np.nan)     # hit[k]: any hit (argmax)


def trapezoid_weights(t, k0=0):
    """Weights c (T,) with Σ_k c_k y_k the trapezoidal ∫ y dt over t[k0:] (c is zero before k0).

    c_k = ½ (t_{k+1} − t_{k−1}) inside, ½ Δt at the two ends: the rule ½ Σ_k (y_k + y_{k+1}) Δt_k
    as one weighted sum (one pass over the data, :func:`weighted_sum`). Used by :func:`_trapz`
    and by :class:`flexctl.sim.engines.MetricsRecorder`, block by block.
    """
    t = np.asarray(t, dtype=float)
    c = np.zeros(t.size)
    d = 0.5 * np.diff(t[k0:])
    c[k0:-1] += d
    c[k0 + 1:] += d
    return c


def weighted_sum(y, c):
    """Σ_k y[..., k] c[k] (the last axis of ``y``), by numpy's einsum loop.

    Not ``y @ c``: a multithreaded BLAS matrix–vector product on a shared machine costs
    from 4 µs to 0.5 ms for the same 10 000 samples (measured); einsum is one
    single-threaded pass, 5× faster than numpy.trapezoid.
    """
    return np.einsum("...k,k->...", y, c)


def _trapz(y, t):
    """Trapezoidal ∫ y dt along the last axis, ½ Σ_k (y_k + y_{k+1}) Δt_k (``numpy.trapezoid``).

    As the weighted sum with :func:`trapezoid_weights`: one pass instead of numpy.trapezoid's
    four, equal to it to rounding.
    """
    return weighted_sum(y, trapezoid_weights(t))


def step_metrics_arrays(t, theta, reference=1.0, band=0.02, *, tau=None, w_tip=None,
                        residual_after=None, settle_about="reference") -> dict:
    """The metrics of :class:`StepMetrics` for a batch of step responses on one time grid.

    The one implementation of the metrics: :func:`step_metrics` calls it
    with one trace, :func:`flexctl.simulate_batch` and :func:`flexctl.sweep`
    with many.

    Parameters
    ----------
    t : array_like, shape (T,)
        Common time grid, s (T ≥ 2, increasing); the step starts at t[0] from θ = 0.
    theta : array_like, shape (B, T) or (T,)
        Hub angles, rad.
    reference : float or array_like, shape (B,)
        Step heights θ_d, rad (non-zero).
    band : float, optional
        Settling band, fraction of |reference| in (0, 1).
    tau, w_tip : array_like, shape of ``theta``, optional
        Torque [N·m] and tip deflection [m]; their fields are NaN when absent.
    residual_after : float, optional
        Start of the residual-vibration window, s, in [0, t[-1]); default
        min(3 s, half the run) (:func:`flexctl.vocabulary.residual_window`).
    settle_about : {"reference", "final"}, optional
        Centre of the settling band (see :func:`step_metrics`).

    Returns
    -------
    dict
        ``{field: ndarray (B,)}`` for every field of :class:`StepMetrics`
        (``settle_about`` as the string); shape () entries for a (T,) input.
        Rows with a non-finite angle (e.g. a diverged run of a batch) get NaN.

    Notes
    -----
    Definitions in :func:`step_metrics`. Each row is computed with the same
    operations as a single trace, so a batch row equals ``step_metrics`` of
    the same data.
    """
    band = check_positive("band", band)
    if not band < 1.0:
        raise ValueError(f"band must be a fraction in (0, 1), got {band!r}.")
    settle_about = check_choice("settle_about", settle_about, SETTLE_ABOUT)
    t = check_finite_array("t", t).reshape(-1)
    if t.size >= 2 and not np.all(np.diff(t) > 0):
        raise ValueError("t must be strictly increasing.")
    if residual_after is None and t.size >= 2:
        residual_after = t[0] + residual_window(t[-1] - t[0])
    residual_after = check_nonnegative("residual_after", residual_after)
    theta = _float_array("theta", theta)
    single = theta.ndim == 1
    th = np.atleast_2d(theta)
    if th.ndim != 2 or th.shape[1] != t.size or t.size < 2:
        raise ValueError(f"theta must have shape (B, T) with T = len(t) >= 2; got theta of shape "
                         f"{theta.shape} and {t.size} times.")
    if not residual_after < t[-1]:
        raise ValueError(f"residual_after must be before the final time {t[-1]:g} s, got "
                         f"{residual_after!r}.")
    nb, nt = th.shape
    try:
        ref = np.broadcast_to(_float_array("reference", reference), (nb,))
    except ValueError:
        raise ValueError(f"reference must be a scalar or have one value per trace ({nb}), got "
                         f"shape {np.shape(reference)}.") from None
    if not np.all(np.isfinite(ref) & (ref != 0.0)):
        raise ValueError("reference must be finite and non-zero (the metrics are relative to the "
                         "step height).")

    def signal(name, v):
        if v is None:
            return None
        a = _float_array(name, v)
        a2 = np.atleast_2d(a)
        if a2.shape != th.shape:
            raise ValueError(f"{name} must have the shape of theta {theta.shape}, got {a.shape}.")
        return a2

    tau = signal("tau", tau)
    w = signal("w_tip", w_tip)
    # Rows in blocks of ~1 MB per array: the ~25 passes over the data then run in cache.
    step = max(1, (2 ** 17) // nt)
    if nb > step:
        parts = [_block_metrics(t, th[i:i + step], ref[i:i + step], band,
                                None if tau is None else tau[i:i + step],
                                None if w is None else w[i:i + step], residual_after, settle_about)
                 for i in range(0, nb, step)]
        out = {k: (parts[0][k] if isinstance(parts[0][k], str)
                   else np.concatenate([p[k] for p in parts])) for k in parts[0]}
    else:
        out = _block_metrics(t, th, ref, band, tau, w, residual_after, settle_about)
    _check_metrics_finite(out, th, tau, w)
    if single:
        out = {k: (v if isinstance(v, str) else v[0]) for k, v in out.items()}
    return out


def _settling(t, y, c, band, dev=None):
    """Interpolated time after which each row of y (B, T) stays within band·|c| of c (B,); NaN if not.

    ``dev``: |y − c| when the caller has it (several bands about one centre).
    """
    nb, nt = y.shape
    rows = np.arange(nb)
    lim = band * np.abs(c)
    if dev is None:
        dev = np.abs(y - c[:, None])
    outside = dev >= lim[:, None]
    last = nt - 1 - outside[:, ::-1].argmax(axis=1)
    k = np.minimum(last, nt - 2)
    d0, d1 = np.abs(y[rows, k] - c), np.abs(y[rows, k + 1] - c)
    frac = np.where(d0 != d1, (d0 - lim) / (d0 - d1), 1.0)
    settling = t[k] + np.minimum(np.maximum(frac, 0.0), 1.0) * (t[k + 1] - t[k])
    # outside[last]: any sample outside (argmax gives 0, so last = nt − 1, when none is)
    return np.where(outside[rows, last], np.where(last == nt - 1, np.nan, settling), t[0])


def _float_array(name, value):
    """``value`` as a float array (NaN allowed: a diverged run), or a ``TypeError`` naming it."""
    if isinstance(value, (str, bytes, dict)) or value is None or is_complex(value):
        raise TypeError(f"{name} must be an array of real numbers, got {show(value)}.")
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise TypeError(f"{name} must be an array of real numbers, got {show(value)}.") from None


#: Fields that may be NaN for a finite trace (documented in StepMetrics).
_MAY_BE_NAN = ("rise_time", "settling_time", "settling_time_2pct", "settling_time_5pct",
               "settling_time_final_2pct", "settling_time_final_5pct", "peak_torque", "mean_torque",
               "peak_tip_deflection", "residual_vibration")


def _check_metrics_finite(out, th, tau, w):
    """Raise if a metric that must be finite overflowed on a finite trace (values too large)."""
    ok = np.all(np.isfinite(th), axis=1)
    if tau is not None:
        ok_tau = ok & np.all(np.isfinite(tau), axis=1)
    if w is not None:
        ok_w = ok & np.all(np.isfinite(w), axis=1)
    for key, v in out.items():
        if isinstance(v, str):
            continue
        rows = ok
        if key in ("peak_torque", "mean_torque"):
            if tau is None:
                continue
            rows = ok_tau
        elif key in ("peak_tip_deflection", "residual_vibration"):
            if w is None:
                continue
            rows = ok_w
        elif key == "rise_time" or key.startswith("settling_time"):
            v = np.where(np.isnan(v), 0.0, v)
        if not np.all(np.isfinite(np.asarray(v)[rows])):
            blame = {"peak_torque": "tau", "mean_torque": "tau", "peak_tip_deflection": "w_tip",
                     "residual_vibration": "w_tip"}.get(key, "theta, t or reference")
            raise ValueError(f"The metric {key!r} overflows (non-finite) for these values of {blame}: "
                             "they are too large in magnitude.")


def _block_metrics(t, th, ref, band, tau, w, residual_after, settle_about):
    nb, nt = th.shape
    sgn = np.where(ref > 0, 1.0, -1.0)
    y = sgn[:, None] * th
    r = np.abs(ref)
    c = r if settle_about == "reference" else y[:, -1]
    with np.errstate(divide="ignore", invalid="ignore"):
        rise = _first_crossing(t, y, 0.9 * c) - _first_crossing(t, y, 0.1 * c)
        # |y − centre| once per centre, shared by its bands
        fin = y[:, -1]
        dev_r, dev_f = y - r[:, None], y - fin[:, None]
        np.abs(dev_r, out=dev_r)            # in place: a fresh (B, T) temporary costs its page faults
        np.abs(dev_f, out=dev_f)
        fixed = {}
        for suffix, b in SETTLING_BANDS.items():
            fixed[f"settling_time_{suffix}"] = _settling(t, y, r, b, dev_r)
            fixed[f"settling_time_final_{suffix}"] = np.where(fin != 0.0,
                                                               _settling(t, y, fin, b, dev_f), np.nan)
        same = [sfx for sfx, b in SETTLING_BANDS.items() if b == band]
        if settle_about == "reference":
            settling = fixed[f"settling_time_{same[0]}"] if same else _settling(t, y, r, band, dev_r)
        else:
            settling = _settling(t, y, c, band, dev_f)
        overshoot = np.maximum(0.0, 100.0 * (y.max(axis=1) - c) / c)
        undershoot = np.maximum(0.0, 100.0 * (-y.min(axis=1)) / c)

        e = np.subtract(ref[:, None], th, out=dev_r)      # into the buffers of dev_r, dev_f
        ae = np.abs(e, out=dev_f)
        del dev_r, dev_f
        c_t = trapezoid_weights(t)
        sse = e[:, -1].copy()
        iae, itae = weighted_sum(ae, c_t), weighted_sum(ae, c_t * (t - t[0]))   # ∫|e|, ∫(t − t0)|e| dt
        ise = weighted_sum(np.square(e, out=e), c_t)       # e is not needed after this
        nan = np.full(nb, np.nan)
        if tau is not None:
            peak_tau = np.max(np.abs(tau), axis=1)
            mean_tau = _trapz(np.abs(tau), t) / (t[-1] - t[0])
        else:
            peak_tau = mean_tau = nan
        if w is not None:
            m = t >= residual_after
            peak_w = np.max(np.abs(w), axis=1)
            tm = t[m]
            wm = w[:, m]
            resid = (np.sqrt(_trapz(wm ** 2, tm) / (tm[-1] - tm[0])) if tm.size > 1
                     else np.abs(wm[:, 0]))
        else:
            peak_w = resid = nan
    out = {
        "reference": ref.copy(), "band": np.full(nb, band), "settle_about": settle_about,
        "rise_time": rise, "settling_time": settling, "overshoot": overshoot,
        "undershoot": undershoot, "steady_state_error": sse, "iae": iae,
        "ise": ise, "itae": itae, "peak_torque": peak_tau,
        "mean_torque": mean_tau, "peak_tip_deflection": peak_w, "residual_vibration": resid,
        "residual_after": np.full(nb, residual_after), "final_time": np.full(nb, t[-1]),
        **fixed,
    }
    bad = ~np.all(np.isfinite(th), axis=1)
    if bad.any():
        for key in METRIC_FIELDS:
            if key not in ("reference", "band", "settle_about", "residual_after", "final_time"):
                out[key] = np.where(bad, np.nan, out[key])
    return out


def _signal(response, name, required):
    labels = list(response.output_labels)
    if name not in labels:
        if required:
            raise ValueError(f"response has no output named {name!r}; its outputs are {labels}.")
        return None
    y = _float_array("response.outputs", response.y)
    if y.ndim == 1 and len(labels) == 1:
        y = y[None, :]
    if y.ndim != 2:
        raise ValueError("response must hold a single trace (outputs × time), got an array of "
                         f"shape {y.shape}.")
    return y[labels.index(name)]


def step_metrics(response, reference=1.0, band=0.02, *, residual_after=None,
                 settle_about="reference", output="theta") -> StepMetrics:
    """Rise, settling, overshoot, error integrals, torque and vibration of a step response.

    Parameters
    ----------
    response : control.TimeResponseData
        One trace with outputs named ``theta`` [rad] (or ``output``), and
        optionally ``tau`` [N·m] and ``w_tip`` [m], e.g. from
        :func:`flexctl.simulate`. The step is assumed to start at
        the first time point, from θ = 0.
    reference : float, optional
        Step height θ_d, rad (finite, non-zero).
    band : float, optional
        Settling band as a fraction of |reference|, in (0, 1); default 2 %.
    residual_after : float, optional
        Start of the residual-vibration window, s (≥ 0, before the final time);
        default min(3 s, half the response), as :func:`flexctl.compare` uses.
    settle_about : {"reference", "final"}, optional
        Centre of the settling band: the reference (default; a response
        with a steady offset beyond the band never settles) or the final
        value θ(t_f) as in ``control.step_info``'s default.
    output : str, optional
        Name of the angle output.

    Returns
    -------
    StepMetrics

    Raises
    ------
    ValueError
        For a non-finite or zero reference, a band outside (0, 1), a
        residual window outside the response, a missing ``output``, or data
        that are not one finite trace.

    Notes
    -----
    With y = θ·sgn(θ_d) and r = |θ_d|, and c the band centre (``r`` or the
    final value): rise time t(0.9 c) − t(0.1 c), crossings interpolated;
    settling time: the interpolated exit from the last excursion with
    |y − c| ≥ band·|c|; overshoot 100 (max y − c)/c if positive; undershoot
    100 (−min y)/c if positive — the definitions of ``control.step_info``
    (which takes the next sample instead of interpolating, so its times are
    at most one sample later). Integrals use the trapezoidal rule on the
    response's samples.

    Examples
    --------
    >>> import numpy as np, control as ct
    >>> from flexctl import step_metrics
    >>> t = np.linspace(0, 10, 2001)
    >>> y = 1 - np.exp(-t)
    >>> resp = ct.TimeResponseData(t, y, output_labels=["theta"], issiso=True)
    >>> round(step_metrics(resp).rise_time, 4)  # ln 9
    2.1972
    """
    reference = check_real("reference", reference)
    if reference == 0.0:
        raise ValueError("reference must be non-zero (the metrics are relative to the step "
                         "height), got 0.")
    band = check_positive("band", band)
    if not band < 1.0:
        raise ValueError(f"band must be a fraction in (0, 1), got {band!r}.")
    settle_about = check_choice("settle_about", settle_about, SETTLE_ABOUT)
    check_response("response", response)
    if not isinstance(output, str):
        raise TypeError(f"output must be the name (str) of the angle output, got {show(output)}.")
    t = _float_array("response.time", response.time).reshape(-1)
    if residual_after is None and t.size >= 2 and np.all(np.isfinite(t[[0, -1]])):
        residual_after = float(t[0] + residual_window(t[-1] - t[0]))
    theta = _signal(response, output, required=True)
    if t.size < 2 or theta.size != t.size:
        raise ValueError(f"response must have at least 2 samples and one value per time point; "
                         f"got {t.size} times and {theta.size} values.")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(theta))):
        raise ValueError("response holds non-finite times or angles.")
    residual_after = check_nonnegative("residual_after", residual_after)
    if not residual_after < t[-1]:
        raise ValueError(f"residual_after must be before the final time {t[-1]:g} s, got "
                         f"{residual_after!r}.")

    if settle_about == "final" and theta[-1] == 0.0:
        raise ValueError("The final value is zero: settle_about='final' has no scale.")
    tau = _signal(response, "tau", required=False)
    w = _signal(response, "w_tip", required=False)
    m = step_metrics_arrays(t, theta[None, :], reference, band, residual_after=residual_after,
                            settle_about=settle_about, tau=None if tau is None else tau[None, :],
                            w_tip=None if w is None else w[None, :])
    return StepMetrics(**{k: (v if isinstance(v, str) else float(v[0])) for k, v in m.items()})


class Alternation(NamedTuple):
    """Sample-to-sample alternation of the torque (the (−1)^n mode of the D recursion)."""

    sign_changes: int   #: sign changes of Δτ with |Δτ| > tol on both sides
    amplitude: float    #: amplitude of the (−1)^n component of τ, N m


def torque_alternation(response, after=1.0, tol=1e-6) -> Alternation:
    r"""Measure a (−1)^n component of τ in a sampled response.

    Parameters
    ----------
    response : control.TimeResponseData
        With an output ``tau`` [N m] on a uniform grid.
    after : float, optional
        Only samples at t ≥ ``after`` (s) count (skip the start-up).
    tol : float, optional
        Increments |Δτ| ≤ tol (N m) are treated as zero when counting sign
        changes (rounding noise changes sign at random).

    Returns
    -------
    Alternation
        ``sign_changes``: how often Δτ changes sign (both increments above
        ``tol``); ``amplitude``: :math:`|\overline{(-1)^n d_n}|` with
        :math:`d_n = (\tau_n - (\tau_{n-1} + \tau_{n+1})/2)/2`, the mean
        over the window -- exactly a for a component :math:`a(-1)^n`, while
        a smooth τ (d_n ≈ −τ'' T²/4, slowly varying) nearly averages out.

    Examples
    --------
    >>> import numpy as np, control as ct
    >>> from flexctl import torque_alternation
    >>> t = np.arange(0, 2, 1e-3)
    >>> tau = np.exp(-t) + 1e-3 * (-1.0) ** np.arange(t.size)
    >>> resp = ct.TimeResponseData(t, tau[None, :], output_labels=["tau"], issiso=False)
    >>> alt = torque_alternation(resp)
    >>> alt.sign_changes, round(alt.amplitude, 6)
    (998, 0.001)
    """
    check_response("response", response)
    labels = list(response.output_labels)
    if "tau" not in labels:
        raise ValueError(f"response has no output 'tau'; its outputs are {labels}.")
    after = check_real("after", after)
    tol = check_nonnegative("tol", tol)
    y = np.asarray(response.y, dtype=float)
    t = np.asarray(response.time, dtype=float).reshape(-1)
    if y.size != len(labels) * t.size:
        raise ValueError(f"response must hold one trace (outputs x time), got outputs of shape "
                         f"{y.shape} for {t.size} times.")
    tau = y.reshape(len(labels), -1)[labels.index("tau")]
    if not (np.all(np.isfinite(tau)) and np.all(np.isfinite(t))):
        raise ValueError("response holds non-finite times or torques tau.")
    m = t >= after
    tau = tau[m]
    if tau.size < 3:
        raise ValueError(f"response must have at least 3 samples after t = {after} s.")
    d = np.diff(tau)
    big = np.abs(d) > tol
    changes = int(np.sum((d[1:] * d[:-1] < 0) & big[1:] & big[:-1]))
    dn = (tau[1:-1] - 0.5 * (tau[:-2] + tau[2:])) / 2.0
    sign = np.where(np.arange(dn.size) % 2 == 0, 1.0, -1.0)
    return Alternation(changes, float(abs(np.mean(sign * dn))))
