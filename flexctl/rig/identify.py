r"""From a measured record to the model: identify a flexible link.

Three tools, each a step a lab takes with a real link (motor, beam, encoder, tip sensor or
strain gauge) before it designs on the model:

- :func:`free_vibration` — natural frequency and damping ratio of the dominant mode(s) of a
  free-decay record ("pluck the tip, record the deflection"): FFT peak picking, refined by a
  least-squares fit of damped sinusoids, with standard errors; the classical logarithmic
  decrement as a cross-check.
- :func:`invert_frequency` — one physical parameter (by default EI) from one measured natural
  frequency, by one root find on :func:`flexctl.exact_frequencies`.
- :func:`fit_link` — the :class:`~flexctl.LinkParams` that make the model's response to the
  measured torque match the measured channels (hub angle and any of tip deflection, tip
  position, tip acceleration, strain or curvature at a stated x), by
  ``scipy.optimize.least_squares``, with bounds, standard errors and correlations from the
  Jacobian, and a report (residual RMS per channel, a fit figure).

Records are :class:`RigRecord` objects: a time vector and named channels in SI units, read from
and written to CSV with the units in the header (``time [s],tau [N m],theta [rad],w_tip [mm]``).

The model is never re-implemented here: :func:`fit_link` drives the links' own right-hand side
(:func:`flexctl.plant.model.link_state_derivative`, on a batch of models stacked with
:func:`flexctl.plant.model.stack_link_arrays`, the arrays of :func:`flexctl.simulate_batch`) with the
recorded torque, stepping with :func:`flexctl.sampling.rk4_step` (or exactly,
:func:`flexctl.sampling.zoh_step`, for the linear model); the finite-difference Jacobian is one
batched run of all the perturbed models.
"""

from __future__ import annotations

import csv
import math
import re
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.optimize
import scipy.signal

from .._validate import check_choice, check_int, check_path, check_positive, check_real
from ..plant.beam import exact_frequencies
from ..plant.model import FlexibleLink, cached_link, link_state_derivative, stack_link_arrays
from ..plant.params import LinkParams
from ..sampling import rk4_step, rk4_substeps, zoh_matrices, zoh_step
from ..vocabulary import FITTABLE, HOLDS, INVERTIBLE, MAX_MODES, PAYLOADS, SHAPES
from ..vocabulary import PLANTS as _VOCAB_PLANTS

__all__ = [
    "free_vibration",
    "FreeVibration",
    "LogDecrement",
    "invert_frequency",
    "FrequencyInversion",
    "RigRecord",
    "CHANNELS",
    "UNITS",
    "FITTABLE",
    "fit_link",
    "LinkFit",
]


# ==========================================================================
# Free vibration
# ==========================================================================
@dataclass(frozen=True)
class LogDecrement:
    """The classical logarithmic-decrement estimate of one mode (see :func:`free_vibration`).

    Attributes
    ----------
    omega, omega_se : float
        Natural frequency and its standard error, rad/s.
    zeta, zeta_se : float
        Damping ratio and its standard error (-).
    delta : float
        Logarithmic decrement per cycle, ln(A_k / A_{k+1}) over one period (-).
    n_peaks : int
        Peaks (maxima and minima) used.
    peak_times, peak_values : ndarray
        Their times (s, from the first sample) and values (signal units, offset removed).
    """

    omega: float
    omega_se: float
    zeta: float
    zeta_se: float
    delta: float
    n_peaks: int
    peak_times: np.ndarray = field(repr=False)
    peak_values: np.ndarray = field(repr=False)


@dataclass(frozen=True)
class FreeVibration:
    r"""Result of :func:`free_vibration`; arrays hold one entry per mode, ascending frequency.

    Attributes
    ----------
    omega, omega_se : ndarray
        Natural frequencies :math:`\omega_n` and standard errors, rad/s.
    zeta, zeta_se : ndarray
        Damping ratios :math:`\zeta` and standard errors (-).
    damped_omega : ndarray
        :math:`\omega_d = \omega_n\sqrt{1-\zeta^2}`, rad/s.
    decay_rate : ndarray
        :math:`\sigma = \zeta\omega_n`, 1/s.
    amplitude, phase : ndarray
        Amplitude (signal units) and phase (rad) of each mode at the first sample:
        :math:`A e^{-\sigma\tau}\cos(\omega_d\tau - \varphi)`.
    offset, offset_se : float
        Constant offset of the signal and its standard error (signal units).
    residual_rms : float
        RMS of the fit residual (signal units): an estimate of the noise.
    snr_db : float
        10 log10(mean square of the fitted decay / mean square of the residual), dB.
    spectrum_omega : ndarray
        The FFT peak frequencies the fit started from, rad/s.
    covariance : ndarray
        Covariance of the fitted parameters (offset, then per mode a, b, ω_d, σ).
    log_decrement : LogDecrement
        Cross-check on the dominant mode (largest amplitude).
    dominant : int
        Index of that mode.
    t0 : float
        Time of the first sample, s (τ = t − t0 in the model).
    """

    omega: np.ndarray
    omega_se: np.ndarray
    zeta: np.ndarray
    zeta_se: np.ndarray
    damped_omega: np.ndarray
    decay_rate: np.ndarray
    amplitude: np.ndarray
    phase: np.ndarray
    offset: float
    offset_se: float
    residual_rms: float
    snr_db: float
    spectrum_omega: np.ndarray
    covariance: np.ndarray = field(repr=False)
    log_decrement: LogDecrement = field(repr=False)
    dominant: int = 0
    t0: float = 0.0
    _coef: np.ndarray = field(repr=False, default=None)

    def model(self, t) -> np.ndarray:
        """The fitted decay at times ``t`` (s): offset + Σ e^{−σ τ}(a cos ω_d τ + b sin ω_d τ)."""
        tau = np.asarray(t, dtype=float) - self.t0
        return _decay_basis(tau, self.damped_omega, self.decay_rate) @ self._coef

    @property
    def frequency_hz(self) -> np.ndarray:
        """Natural frequencies in Hz."""
        return self.omega / (2.0 * math.pi)


def _as_series(name, value, n=None):
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise TypeError(f"{name} must be a 1-D array of real (float-sized) numbers, got "
                        f"{type(value).__name__}.") from None
    if arr.ndim != 1:
        raise ValueError(f"{name} must be a 1-D array, got shape {arr.shape}.")
    if n is not None and arr.size != n:
        raise ValueError(f"{name} has {arr.size} samples but t has {n}; give one value per time.")
    bad = ~np.isfinite(arr)
    if bad.any():
        k = int(np.argmax(bad))
        raise ValueError(f"{name} must be finite; it has {float(arr[k])!r} at index {k}.")
    return arr


def _check_time(t, name="t", min_samples=3):
    t = _as_series(name, t)
    if t.size < min_samples:
        raise ValueError(f"{name} must have at least {min_samples} samples, got {t.size}.")
    d = np.diff(t)
    if not np.all(d > 0):
        k = int(np.argmax(~(d > 0)))
        raise ValueError(f"{name} must be strictly increasing; {name}[{k + 1}] = {float(t[k + 1])!r} s "
                         f"follows {name}[{k}] = {float(t[k])!r} s.")
    return t


def _decay_basis(tau, wd, sig):
    """Columns 1, e^{−στ}cos ω_dτ, e^{−στ}sin ω_dτ per mode: (N, 1 + 2n)."""
    e = np.exp(-np.outer(tau, sig))
    ph = np.outer(tau, wd)
    cols = [np.ones((tau.size, 1))]
    for k in range(wd.size):
        cols.append((e[:, k] * np.cos(ph[:, k]))[:, None])
        cols.append((e[:, k] * np.sin(ph[:, k]))[:, None])
    return np.hstack(cols)


def _varpro(tau, x, wd, sig):
    """Linear coefficients and residual for given (ω_d, σ) (variable projection)."""
    A = _decay_basis(tau, wd, sig)
    coef, *_ = np.linalg.lstsq(A, x, rcond=None)
    return coef, x - A @ coef


def _spectrum_peaks(tau, x, n_modes, omega_max):
    """The n largest peaks of the Hann-windowed, zero-padded spectrum, rad/s (interpolated)."""
    n = x.size
    dt = (tau[-1] - tau[0]) / (n - 1)
    nfft = 1 << int(math.ceil(math.log2(8 * n)))
    spec = np.abs(np.fft.rfft((x - x.mean()) * np.hanning(n), nfft))
    w = 2.0 * math.pi * np.fft.rfftfreq(nfft, dt)
    bin_w = 2.0 * math.pi / (n * dt)                 # one bin of the unpadded record
    keep = (w > 1.5 * bin_w) & (w <= omega_max)
    spec_k = np.where(keep, spec, 0.0)
    peaks, _ = scipy.signal.find_peaks(spec_k, distance=max(1, int(2 * nfft / n)))
    # a peak must stand above rounding: 1e-9 of the spectrum of a full-scale sinusoid
    floor = 1e-9 * 0.25 * n * max(float(np.max(np.abs(x))), 1e-300)
    peaks = peaks[spec_k[peaks] > floor]
    if peaks.size < n_modes:
        raise ValueError(f"The spectrum of signal has {peaks.size} peak(s) between "
                         f"{1.5 * bin_w:.4g} and {omega_max:.4g} rad/s; n_modes = {n_modes} needs as "
                         "many. Use a longer record or fewer modes.")
    top = peaks[np.argsort(spec_k[peaks])[::-1][:n_modes]]
    out = []
    for i in top:
        if 0 < i < spec.size - 1:
            a, b, c = np.log(spec[i - 1:i + 2] + 1e-300)
            den = a - 2 * b + c
            shift = 0.5 * (a - c) / den if den != 0 else 0.0
        else:
            shift = 0.0
        out.append(w[i] + shift * (w[1] - w[0]))
    return np.sort(np.array(out))


def free_vibration(t, signal, n_modes=1, *, omega_max=None) -> FreeVibration:
    r"""Natural frequencies and damping ratios from a free-decay record.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times, s: strictly increasing and uniformly spaced (relative spread of the
        steps ≤ 1e-6; resample a jittery record first).
    signal : array_like, shape (N,)
        The decaying signal (any unit: tip deflection, strain, acceleration, ...).
    n_modes : int, optional
        Number of modes to fit (1 to ``flexctl.MAX_MODES``): the ``n_modes`` largest
        peaks of the spectrum.
    omega_max : float, optional
        Highest frequency searched, rad/s (default: the Nyquist frequency).

    Returns
    -------
    FreeVibration
        ω_n, ζ with standard errors (and ω_d, σ, amplitudes, offset, noise estimate, SNR), and
        the logarithmic-decrement cross-check of the dominant mode.

    Raises
    ------
    ValueError
        Non-finite values, non-monotone or non-uniform time, mismatched lengths, fewer than 16
        samples, or fewer spectral peaks than ``n_modes``.

    Notes
    -----
    *Model.* :math:`x(t) = c + \sum_k e^{-\sigma_k \tau}(a_k\cos\omega_{dk}\tau +
    b_k\sin\omega_{dk}\tau)`, :math:`\tau = t - t_0`, with :math:`\omega_n = \sqrt{\omega_d^2 +
    \sigma^2}` and :math:`\zeta = \sigma/\omega_n`.

    1. *FFT peak picking.* Hann window, 8× zero padding, the ``n_modes`` highest local maxima
       above 1.5 bins, refined by a parabola through the log magnitudes.
    2. *Damping start.* For each mode in turn, σ on a logarithmic grid (ζ = 1e-4 … 0.5) with
       the amplitudes solved linearly (variable projection).
    3. *Least squares.* ``scipy.optimize.least_squares`` on (ω_d, σ) of all modes, the
       amplitudes and the offset again solved linearly at each step.
    4. *Standard errors.* Covariance :math:`s^2 (J^\mathsf{T}J)^{-1}` with the analytic
       Jacobian of all 1 + 4n parameters at the optimum and
       :math:`s^2 = \mathrm{RSS}/(N - 1 - 4n)` (independent noise), mapped to (ω_n, ζ) by the
       delta method.
    5. *Log decrement* (classical cross-check, dominant mode; for several modes the other
       fitted modes are first subtracted). The signal, offset removed, is smoothed by a
       moving average over 1/20 of the period (which scales every peak alike) and cut into half
       cycles at its zero crossings (with a hysteresis of 3 smoothed-noise levels); the extremum
       of each half cycle is refined by a parabola over ±1/16 of a period; those above 10× the
       smoothed noise level, up to the first one below it, are kept. The decay rate σ is the
       slope of ln|peak| against time and the damped period twice the slope of peak time
       against peak number (least squares weighted by peak², since a peak's log and time
       errors scale as noise/|peak|; with their standard errors);
       ζ = σ/√(ω_d² + σ²) = δ/√(4π² + δ²) with δ = σT_d.

    Examples
    --------
    >>> import numpy as np
    >>> from flexctl import free_vibration
    >>> t = np.arange(0, 10, 1e-3)
    >>> x = np.exp(-0.02 * 14 * t) * np.cos(14 * np.sqrt(1 - 0.02**2) * t)
    >>> fv = free_vibration(t, x)
    >>> round(float(fv.omega[0]), 6), round(float(fv.zeta[0]), 6)
    (14.0, 0.02)
    """
    t = _check_time(t, "t", min_samples=16)
    x = _as_series("signal", signal, t.size)
    n_modes = check_int("n_modes", n_modes, 1, MAX_MODES)
    d = np.diff(t)
    dt = (t[-1] - t[0]) / (t.size - 1)
    if np.max(np.abs(d - dt)) > 1e-6 * dt:
        raise ValueError("t must be uniformly sampled (largest step deviation "
                         f"{np.max(np.abs(d - dt)) / dt:.2e} of the mean step, accepted 1e-6); "
                         "resample the record first.")
    nyquist = math.pi / dt
    omega_max = nyquist if omega_max is None else check_positive("omega_max", omega_max)
    tau = t - t[0]
    n = x.size

    # 1. spectrum, 2. damping start by variable projection
    wd = _spectrum_peaks(tau, x, n_modes, min(omega_max, nyquist))
    spectrum_omega = wd.copy()
    sig = np.zeros(n_modes)
    zetas = np.geomspace(1e-4, 0.5, 60)
    amp_order = np.arange(n_modes)
    for k in amp_order:
        best = None
        for z in zetas:
            trial = sig.copy()
            trial[k] = z * wd[k]
            rss = float(np.sum(_varpro(tau, x, wd, trial)[1] ** 2))
            if best is None or rss < best[0]:
                best = (rss, trial[k])
        sig[k] = best[1]

    # 3. nonlinear least squares on (omega_d, sigma), amplitudes by projection
    def resid(p):
        return _varpro(tau, x, p[:n_modes], p[n_modes:])[1]

    p0 = np.concatenate([wd, sig])
    lo = np.concatenate([np.full(n_modes, 1e-9), np.full(n_modes, -np.inf)])
    hi = np.concatenate([np.full(n_modes, nyquist), np.full(n_modes, np.inf)])
    p0 = np.clip(p0, lo + 1e-12, hi - 1e-12)
    scale = np.concatenate([wd, np.maximum(sig, 1e-3 * wd)])
    sol = scipy.optimize.least_squares(resid, p0, bounds=(lo, hi), x_scale=scale, xtol=1e-12,
                                       ftol=1e-12, gtol=1e-12, method="trf")
    wd, sig = sol.x[:n_modes], sol.x[n_modes:]
    coef, r = _varpro(tau, x, wd, sig)

    # 4. covariance from the analytic Jacobian of all parameters
    e = np.exp(-np.outer(tau, sig))
    ph = np.outer(tau, wd)
    cols = [np.ones(n)]
    for k in range(n_modes):
        a, b = coef[1 + 2 * k], coef[2 + 2 * k]
        c, s = np.cos(ph[:, k]), np.sin(ph[:, k])
        yk = e[:, k] * (a * c + b * s)
        cols += [e[:, k] * c, e[:, k] * s, e[:, k] * tau * (-a * s + b * c), -tau * yk]
    J = np.column_stack(cols)
    dof = n - J.shape[1]
    if dof <= 0:
        raise ValueError(f"signal has {n} samples, too few for {J.shape[1]} parameters.")
    s2 = float(r @ r) / dof
    cov = s2 * np.linalg.pinv(J.T @ J)
    wn = np.sqrt(wd**2 + sig**2)
    zeta = sig / wn
    wn_se, z_se = np.empty(n_modes), np.empty(n_modes)
    for k in range(n_modes):
        i = 1 + 4 * k + 2
        C = cov[i:i + 2, i:i + 2]                      # (omega_d, sigma)
        g_w = np.array([wd[k], sig[k]]) / wn[k]
        g_z = np.array([-sig[k] * wd[k], wd[k] ** 2]) / wn[k] ** 3
        wn_se[k] = math.sqrt(max(g_w @ C @ g_w, 0.0))
        z_se[k] = math.sqrt(max(g_z @ C @ g_z, 0.0))
    amp = np.hypot(coef[1::2], coef[2::2])
    phase = np.arctan2(coef[2::2], coef[1::2])
    fitted = x - r
    snr = 10 * math.log10(max(float(np.mean((fitted - coef[0]) ** 2)), 1e-300)
                          / max(float(np.mean(r**2)), 1e-300))
    dom = int(np.argmax(amp))

    # 5. log decrement on the dominant mode
    others = np.zeros(n)
    for k in range(n_modes):
        if k != dom:
            others += e[:, k] * (coef[1 + 2 * k] * np.cos(ph[:, k]) + coef[2 + 2 * k] * np.sin(ph[:, k]))
    ld = _log_decrement(tau, x - coef[0] - others, spectrum_omega[dom], dt, math.sqrt(s2))

    # reorder: modes are already ascending in omega_d (spectrum sorted; the fit keeps order)
    order = np.argsort(wn)
    cov_order = [0] + [1 + 4 * k + j for k in order for j in range(4)]
    coef_order = np.concatenate([[coef[0]], np.ravel([[coef[1 + 2 * k], coef[2 + 2 * k]] for k in order])])
    return FreeVibration(
        omega=wn[order], omega_se=wn_se[order], zeta=zeta[order], zeta_se=z_se[order],
        damped_omega=wd[order], decay_rate=sig[order], amplitude=amp[order], phase=phase[order],
        offset=float(coef[0]), offset_se=float(math.sqrt(cov[0, 0])),
        residual_rms=float(math.sqrt(np.mean(r**2))), snr_db=snr,
        spectrum_omega=spectrum_omega[order], covariance=cov[np.ix_(cov_order, cov_order)],
        log_decrement=ld, dominant=int(np.flatnonzero(order == dom)[0]), t0=float(t[0]),
        _coef=coef_order)


def _linfit(x, y, w=None):
    """Slope, intercept and the slope's standard error of y = a + b x (weighted least squares).

    ``w``: relative weights (inverse variances up to a common factor, estimated from the
    residuals).
    """
    sw = np.ones_like(x) if w is None else np.sqrt(w)
    A = np.column_stack([np.ones_like(x), x]) * sw[:, None]
    coef, *_ = np.linalg.lstsq(A, y * sw, rcond=None)
    r = y * sw - A @ coef
    dof = max(x.size - 2, 1)
    cov = float(r @ r) / dof * np.linalg.inv(A.T @ A)
    return float(coef[1]), float(coef[0]), float(math.sqrt(max(cov[1, 1], 0.0)))


def _log_decrement(tau, x, omega_guess, dt, noise):
    """Classical log decrement of a single-mode decay ``x`` (offset removed); see free_vibration."""
    period = 2.0 * math.pi / omega_guess
    w = max(1, int(round(period / (20 * dt))))
    w += (w + 1) % 2                                   # odd width: centred average
    xs = np.convolve(x, np.ones(w) / w, mode="same") if w > 1 else x.copy()
    half = w // 2
    noise_s = noise / math.sqrt(w)
    # half cycles: runs of one sign of the smoothed signal, with a hysteresis of 3 smoothed-noise
    # levels so that noise near a zero crossing does not split a half cycle
    sgn = np.where(xs > 3 * noise_s, 1.0, np.where(xs < -3 * noise_s, -1.0, 0.0))
    nz = np.flatnonzero(sgn)
    if nz.size == 0:
        nan = float("nan")
        return LogDecrement(nan, nan, nan, nan, nan, 0, np.empty(0), np.empty(0))
    filled = sgn[nz[np.maximum(np.searchsorted(nz, np.arange(x.size), side="right") - 1, 0)]]
    filled[:nz[0]] = 0.0
    edges = np.flatnonzero(np.diff(filled) != 0) + 1
    bounds = np.concatenate([[0], edges, [x.size]])
    m = max(2, int(round(period / (16 * dt))))
    level = 10.0 * noise_s
    times, values = [], []
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        sg = filled[a]
        if sg == 0 or b - a < 3:
            continue
        i = a + int(np.argmax(sg * xs[a:b]))
        if i <= max(a, half) or i >= min(b, x.size - half) - 1:
            continue                                   # the extremum is cut by the record's ends
        lo, hi = max(0, i - m), min(x.size, i + m + 1)
        tt, yy = tau[lo:hi] - tau[i], xs[lo:hi]
        c2, c1, c0 = np.polyfit(tt, yy, 2)
        tv = -c1 / (2 * c2) if c2 != 0 else 0.0
        v = c0 + c1 * tv + c2 * tv * tv
        if abs(tv) > m * dt:
            tv, v = 0.0, xs[i]
        if abs(v) < level:
            break
        times.append(tau[i] + tv)
        values.append(v)
    times, values = np.array(times), np.array(values)
    nan = float("nan")
    if times.size < 3:
        return LogDecrement(nan, nan, nan, nan, nan, int(times.size), times, values)
    k = np.round((times - times[0]) / (0.5 * period)).astype(float)
    # A peak's amplitude error is about the smoothed noise, so ln|A| and the peak time have
    # errors ∝ 1/|A|: weights A².
    wts = values**2
    slope_t, _, se_t = _linfit(k, times, wts)          # half period
    slope_a, _, se_a = _linfit(times, np.log(np.abs(values)), wts)
    sig, sig_se = -slope_a, se_a
    wd = math.pi / slope_t
    wd_se = math.pi * se_t / slope_t**2
    wn = math.hypot(wd, sig)
    zeta = sig / wn
    g_w = np.array([wd, sig]) / wn
    g_z = np.array([-sig * wd, wd**2]) / wn**3
    C = np.diag([wd_se**2, sig_se**2])
    return LogDecrement(omega=wn, omega_se=float(math.sqrt(g_w @ C @ g_w)), zeta=zeta,
                        zeta_se=float(math.sqrt(g_z @ C @ g_z)), delta=sig * 2 * math.pi / wd,
                        n_peaks=int(times.size), peak_times=times, peak_values=values)


# ==========================================================================
# Frequency inversion
# ==========================================================================
@dataclass(frozen=True)
class FrequencyInversion:
    """Result of :func:`invert_frequency`.

    Attributes
    ----------
    parameter : str
        The LinkParams field solved for.
    value, se : float
        Its value and standard error (SI units; se NaN when ``omega_se`` was not given).
    params : LinkParams
        ``initial`` with the value put in.
    mode : int
        The mode whose frequency was matched (1 = first flexible mode).
    omega : float
        The matched frequency, rad/s.
    """

    parameter: str
    value: float
    se: float
    params: LinkParams
    mode: int
    omega: float


def invert_frequency(omega, initial, parameter="EI", *, mode=1, omega_se=None,
                     bracket=None) -> FrequencyInversion:
    r"""The value of one link parameter that gives a measured natural frequency.

    Parameters
    ----------
    omega : float
        Measured natural frequency of mode ``mode``, rad/s (> 0), e.g. ``free_vibration(...).omega[0]``
        of a record taken with the hub free (motor off) — the boundary conditions of
        :func:`flexctl.exact_frequencies`.
    initial : LinkParams
        The other parameters (and the start of the search).
    parameter : str, optional
        Field of :class:`~flexctl.LinkParams` to solve for (default ``"EI"``); one of
        ``"EI"``, ``"rho"``, ``"length"``, ``"hub_inertia"``, ``"payload_mass"``,
        ``"payload_inertia"``.
    mode : int, optional
        Which flexible mode ``omega`` belongs to (1 to ``MAX_MODES``).
    omega_se : float, optional
        Standard error of ``omega``, rad/s; propagated to ``se`` through the derivative
        dω/dp.
    bracket : (float, float), optional
        Search interval of the parameter (SI units); default initial/1000 … initial·1000
        (0 … a mass/inertia 1000 times the beam's for the payload).

    Returns
    -------
    FrequencyInversion

    Raises
    ------
    ValueError
        Bad ``omega``, unknown ``parameter``, or no value in the bracket gives ``omega``.

    Notes
    -----
    One root find (:func:`scipy.optimize.brentq` on ln p) of
    ``exact_frequencies(initial.replace(parameter=p), mode)[mode - 1] - omega``: the continuum
    boundary-value problem, no assumed modes. For EI the root has a closed form — the
    boundary conditions involve EI only through ω²ρ/EI = β⁴, so β_k does not depend on EI and
    ω_k ∝ √EI, EI = ρω²/β_k⁴ — which the tests use as the independent truth.

    Examples
    --------
    >>> from flexctl import TABLE1, exact_frequencies
    >>> from flexctl import invert_frequency
    >>> w = exact_frequencies(TABLE1.replace(EI=10.0), 1)[0]
    >>> round(invert_frequency(w, TABLE1).value, 9)
    10.0
    """
    omega = check_positive("omega", omega)
    if not isinstance(initial, LinkParams):
        raise TypeError(f"initial must be a LinkParams, got {type(initial).__name__}.")
    parameter = check_choice("parameter", parameter, INVERTIBLE)
    mode = check_int("mode", mode, 1, MAX_MODES)
    p0 = float(getattr(initial, parameter))
    if bracket is None:
        ref = p0 if p0 > 0 else (initial.beam_mass if parameter == "payload_mass"
                                 else initial.rho * initial.length**3 / 3.0)
        lo, hi = (0.0 if parameter.startswith("payload") else ref / 1e3), ref * 1e3
    else:
        lo, hi = (check_real("bracket[0]", bracket[0]), check_real("bracket[1]", bracket[1]))
        if not 0 <= lo < hi:
            raise ValueError(f"bracket must be (lo, hi) with 0 <= lo < hi, got {bracket!r}.")

    def w_of(p):
        return float(exact_frequencies(initial.replace(**{parameter: p}), mode)[mode - 1])

    def g(p):
        return w_of(p) - omega

    if lo <= 0 and parameter in ("EI", "rho", "length", "hub_inertia"):
        raise ValueError(f"bracket for {parameter} must start above 0, got {bracket!r}.")
    glo, ghi = g(lo), g(hi)
    if glo * ghi > 0:
        raise ValueError(f"No {parameter} in [{lo:.6g}, {hi:.6g}] gives mode {mode} at omega = "
                         f"{omega!r} rad/s (the bracket spans [{glo + omega:.6g}, {ghi + omega:.6g}] "
                         "rad/s); pass a wider bracket.")
    value = float(scipy.optimize.brentq(g, lo, hi, xtol=1e-14 * max(hi, 1e-300), rtol=1e-13,
                                        maxiter=200))
    se = float("nan")
    if omega_se is not None:
        omega_se = check_real("omega_se", omega_se)
        h = 1e-6 * max(value, 1e-6 * hi)
        dw = (w_of(value + h) - w_of(max(value - h, 0.0))) / (value + h - max(value - h, 0.0))
        se = abs(omega_se / dw) if dw != 0 else float("inf")
    return FrequencyInversion(parameter, value, se, initial.replace(**{parameter: value}), mode, omega)


# ==========================================================================
# Records
# ==========================================================================
#: Channels a record may hold: name → (SI unit, meaning). ``strain`` and ``curvature`` need a
#: position along the beam, written ``strain@X`` (X in m from the hub).
CHANNELS = {
    "tau": ("N m", "hub torque (the input the model is driven with)"),
    "theta": ("rad", "hub angle (encoder)"),
    "theta_dot": ("rad/s", "hub angular velocity (tachometer)"),
    "w_tip": ("m", "tip deflection w(L) in the hub frame"),
    "y_tip": ("m", "tip position L theta + w(L)"),
    "tip_acc": ("m/s^2", "tangential tip acceleration d2(y_tip)/dt2 (accelerometer)"),
    "strain": ("1", "surface strain -c w''(x) at X (gauge at distance c from the neutral axis)"),
    "curvature": ("1/m", "curvature w''(x) at X"),
}
_POSITIONED = ("strain", "curvature")
#: Accepted units per channel (and for ``time``): unit → factor to SI.
UNITS = {
    "time": {"s": 1.0, "ms": 1e-3},
    "tau": {"N m": 1.0, "N·m": 1.0, "Nm": 1.0, "N*m": 1.0, "mN m": 1e-3},
    "theta": {"rad": 1.0, "mrad": 1e-3, "deg": math.pi / 180.0},
    "theta_dot": {"rad/s": 1.0, "deg/s": math.pi / 180.0},
    "w_tip": {"m": 1.0, "mm": 1e-3, "um": 1e-6},
    "y_tip": {"m": 1.0, "mm": 1e-3, "um": 1e-6},
    "tip_acc": {"m/s^2": 1.0, "m/s²": 1.0, "g": 9.80665},
    "strain": {"1": 1.0, "-": 1.0, "m/m": 1.0, "ustrain": 1e-6, "µstrain": 1e-6,
               "microstrain": 1e-6},
    "curvature": {"1/m": 1.0, "m^-1": 1.0},
}
_META_UNITS = {"gauge_distance": {"m": 1.0, "mm": 1e-3}}
_HEADER = re.compile(r"^\s*([A-Za-z_]+)(?:@([^\s\[\(]+))?\s*(?:[\[\(]\s*(.*?)\s*[\]\)])?\s*$")


def _accepted_channels():
    return ", ".join(f"{k}{'@X' if k in _POSITIONED else ''} [{v[0]}]" for k, v in CHANNELS.items())


def _parse_channel_name(name):
    """('strain', 0.05) for 'strain@0.05'; ('w_tip', None) for 'w_tip'; ValueError otherwise."""
    if not isinstance(name, str):
        raise TypeError(f"channel names must be strings, got {name!r}.")
    base, _, pos = name.partition("@")
    if base not in CHANNELS:
        raise ValueError(f"unknown channel {name!r}; accepted channels are {_accepted_channels()}.")
    if base in _POSITIONED:
        if not pos:
            raise ValueError(f"channel {name!r} needs a position along the beam: write "
                             f"'{base}@X' with X in m from the hub (e.g. '{base}@0.05').")
        try:
            x = float(pos)
        except ValueError:
            raise ValueError(f"channel {name!r}: position {pos!r} is not a number (m).") from None
        if not (math.isfinite(x) and x >= 0):
            raise ValueError(f"channel {name!r}: position must be a finite number >= 0 m, got {pos!r}.")
        return base, x
    if pos:
        raise ValueError(f"channel {name!r}: only {', '.join(_POSITIONED)} take a position '@X'.")
    return base, None


class RigRecord:
    """A measured (or synthetic) record of a flexible link: time and named channels, SI units.

    Parameters
    ----------
    time : array_like, shape (N,)
        Sample times, s, strictly increasing (N ≥ 3).
    channels : mapping of str to array_like
        Channel name → N values in SI units. Names (:data:`CHANNELS`): ``tau`` [N m],
        ``theta`` [rad], ``theta_dot`` [rad/s], ``w_tip`` [m], ``y_tip`` [m], ``tip_acc``
        [m/s²], ``strain@X`` [1] and ``curvature@X`` [1/m] at X m from the hub.
    gauge_distance : float, optional
        Signed distance c of the strain gauges from the beam's neutral axis, m (strain = −c·w'');
        required when a ``strain@X`` channel is present.
    name : str, optional
        A label (the file name for :meth:`from_csv`).

    Raises
    ------
    ValueError
        Naming the channel: unknown channel, wrong length, non-finite value (with its row and
        time), time not strictly increasing, a strain channel without ``gauge_distance``.

    Examples
    --------
    >>> import numpy as np
    >>> from flexctl import RigRecord
    >>> rec = RigRecord(np.arange(4) * 1e-3, {"tau": np.zeros(4), "theta": np.zeros(4)})
    >>> rec.names
    ('tau', 'theta')
    """

    def __init__(self, time, channels, *, gauge_distance=None, name=""):
        self._time = _check_time(time, "time")
        if not isinstance(channels, Mapping) or not channels:
            raise TypeError("channels must be a non-empty mapping of channel name to values, got "
                            f"{type(channels).__name__}.")
        data = {}
        for key, values in channels.items():
            base, _ = _parse_channel_name(key)
            try:
                arr = np.array(values, dtype=float)
            except (TypeError, ValueError):
                raise TypeError(f"channel {key!r} must be an array of numbers.") from None
            if arr.ndim != 1 or arr.size != self._time.size:
                raise ValueError(f"channel {key!r} has {arr.size if arr.ndim == 1 else arr.shape} "
                                 f"samples but time has {self._time.size}; every channel needs one "
                                 "value per time.")
            bad = ~np.isfinite(arr)
            if bad.any():
                k = int(np.argmax(bad))
                raise ValueError(f"channel {key!r} has a non-finite value ({float(arr[k])!r}) at row {k} "
                                 f"(t = {self._time[k]:.6g} s).")
            arr.setflags(write=False)
            data[key] = arr
        if gauge_distance is not None:
            gauge_distance = check_real("gauge_distance", gauge_distance)
            if gauge_distance == 0:
                raise ValueError("gauge_distance must be non-zero (m from the neutral axis).")
        if any(k.startswith("strain@") for k in data) and gauge_distance is None:
            raise ValueError("a strain channel needs gauge_distance (signed distance of the gauge "
                             "from the neutral axis, m; strain = -gauge_distance * w''(x)).")
        self._time.setflags(write=False)
        self._data = data
        self.gauge_distance = gauge_distance
        self.name = str(name)

    # ---------------------------------------------------------------- access
    @property
    def time(self) -> np.ndarray:
        """Sample times, s (read-only)."""
        return self._time

    @property
    def names(self) -> tuple[str, ...]:
        """Channel names, in order."""
        return tuple(self._data)

    @property
    def channels(self) -> dict[str, np.ndarray]:
        """Channel name → values (SI units, read-only arrays)."""
        return dict(self._data)

    def __getitem__(self, name) -> np.ndarray:
        if name == "time":
            return self._time
        if name not in self._data:
            raise KeyError(f"record has no channel {name!r}; its channels are {list(self._data)}.")
        return self._data[name]

    def __contains__(self, name) -> bool:
        return name in self._data

    def __len__(self) -> int:
        return int(self._time.size)

    def __repr__(self):
        return (f"RigRecord({len(self)} samples, {self._time[0]:g}..{self._time[-1]:g} s, "
                f"channels {list(self._data)})")

    def window(self, t_start=None, t_stop=None) -> RigRecord:
        """The samples with t_start ≤ t ≤ t_stop (s) as a new record."""
        m = np.ones(len(self), dtype=bool)
        if t_start is not None:
            m &= self._time >= check_real("t_start", t_start)
        if t_stop is not None:
            m &= self._time <= check_real("t_stop", t_stop)
        return RigRecord(self._time[m], {k: v[m] for k, v in self._data.items()},
                         gauge_distance=self.gauge_distance, name=self.name)

    # ------------------------------------------------------------- synthetic
    @classmethod
    def from_response(cls, response, channels=("tau", "theta", "w_tip"), *, name="") -> RigRecord:
        """A record from a simulated response (``control.TimeResponseData`` or ``BatchResult.response(i)``).

        ``channels`` are output names of the response with the meaning of :data:`CHANNELS`
        (``tau``, ``theta``, ``theta_dot``, ``w_tip``, ``y_tip``); values are copied exactly.
        Add sensor effects with :meth:`with_noise`.
        """
        labels = list(getattr(response, "output_labels", []) or [])
        y = np.asarray(response.outputs, dtype=float).reshape(len(labels), -1)
        data = {}
        for c in channels:
            _parse_channel_name(c)
            if c not in labels:
                raise ValueError(f"response has no output {c!r}; its outputs are {labels}.")
            data[c] = y[labels.index(c)]
        return cls(np.asarray(response.time, dtype=float), data, name=name)

    def with_noise(self, noise=None, *, quantization=None, seed=None) -> RigRecord:
        """A copy with sensor effects: Gaussian noise and quantization per channel.

        Parameters
        ----------
        noise : mapping, optional
            Channel → standard deviation of white Gaussian noise (SI units).
        quantization : mapping, optional
            Channel → quantization step q (SI units): values are rounded to multiples of q
            after the noise is added (an encoder of N lines read in quadrature: q = 2π/(4N)).
        seed : int or numpy.random.Generator, optional
            Random source.
        """
        rng = np.random.default_rng(seed)
        noise = dict(noise or {})
        quantization = dict(quantization or {})
        for what, table in (("noise", noise), ("quantization", quantization)):
            for k, v in table.items():
                if k not in self._data:
                    raise ValueError(f"{what} names channel {k!r}, which the record does not have; "
                                     f"its channels are {list(self._data)}.")
                if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                    raise ValueError(f"{what}[{k!r}] must be a finite number >= 0, got {v!r}.")
        data = {}
        for k, v in self._data.items():
            out = v + noise[k] * rng.standard_normal(v.size) if noise.get(k) else v.copy()
            if quantization.get(k):
                q = quantization[k]
                out = q * np.round(out / q)
            data[k] = out
        return RigRecord(self._time, data, gauge_distance=self.gauge_distance, name=self.name)

    # ------------------------------------------------------------------ CSV
    @classmethod
    def from_csv(cls, path, *, delimiter=",") -> RigRecord:
        """Load a record from CSV, converting every column to SI units.

        Format: optional comment lines starting with ``#`` (``# gauge_distance = 1.5 mm`` sets
        the gauge distance; other comments are ignored), one header line naming the columns
        with their units, then one line of numbers per sample::

            # flexctl rig record
            time [s],tau [N m],theta [rad],w_tip [mm],strain@0.05 [ustrain]
            0.000,0.0,0.0,0.0,0.0

        The first column is ``time``; units per channel are those of :data:`UNITS`.

        Raises
        ------
        ValueError
            Naming the column (and the line): a missing or unknown unit, an unknown or repeated
            column, a line with the wrong number of values, a value that is not a number or is
            NaN, time not strictly increasing.
        """
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise ValueError(f"Cannot read record file {str(path)!r}: {exc.strerror}.") from exc
        where = f"Record file {str(path)!r}"
        meta = {}
        header, header_line, rows, lines = None, 0, [], []
        for lineno, line in enumerate(text.splitlines(), 1):
            s = line.strip()
            if not s:
                continue
            if s.startswith("#"):
                key, eq, val = s[1:].partition("=")
                key = key.strip()
                if eq and key in _META_UNITS:
                    meta[key] = _parse_meta(where, lineno, key, val)
                continue
            cells = next(csv.reader([s], delimiter=delimiter))
            if header is None:
                header, header_line = [c.strip() for c in cells], lineno
                continue
            rows.append(cells)
            lines.append(lineno)
        if header is None:
            raise ValueError(f"{where} has no header line (e.g. 'time [s],tau [N m],theta [rad]').")
        names, factors = [], []
        for col, cell in enumerate(header):
            m = _HEADER.match(cell)
            if not m:
                raise ValueError(f"{where}, line {header_line}: cannot read column {col + 1} header "
                                 f"{cell!r}; write it as 'name [unit]', e.g. 'w_tip [mm]'.")
            base, pos, unit = m.group(1), m.group(2), m.group(3)
            full = base + (f"@{pos}" if pos else "")
            if col == 0:
                if full != "time":
                    raise ValueError(f"{where}, line {header_line}: the first column must be "
                                     f"'time [s]', got {cell!r}.")
            else:
                if base not in CHANNELS:
                    raise ValueError(f"{where}, line {header_line}: unknown column {full!r}; "
                                     f"accepted channels are {_accepted_channels()}.")
                _parse_channel_name(full)
            if not unit:
                raise ValueError(f"{where}, line {header_line}: column {full!r} has no unit; write "
                                 f"it as '{full} [{next(iter(UNITS[base]))}]'.")
            unit_n = " ".join(unit.split())
            if unit_n not in UNITS[base]:
                raise ValueError(f"{where}, line {header_line}: column {full!r} has unit {unit!r}; "
                                 f"accepted units are {list(UNITS[base])}.")
            if full in names:
                raise ValueError(f"{where}, line {header_line}: column {full!r} appears twice.")
            names.append(full)
            factors.append(UNITS[base][unit_n])
        if not rows:
            raise ValueError(f"{where} has a header but no data lines.")
        values = np.empty((len(rows), len(names)))
        for i, (cells, lineno) in enumerate(zip(rows, lines, strict=True)):
            if len(cells) != len(names):
                raise ValueError(f"{where}, line {lineno}: {len(cells)} values, but the header has "
                                 f"{len(names)} columns ({', '.join(names)}).")
            for j, c in enumerate(cells):
                try:
                    v = float(c)
                except ValueError:
                    raise ValueError(f"{where}, line {lineno}, column {names[j]!r}: {c.strip()!r} "
                                     "is not a number.") from None
                if not math.isfinite(v):
                    raise ValueError(f"{where}, line {lineno}, column {names[j]!r}: the value is "
                                     f"{c.strip()!r}; every value must be finite (no NaN).")
                values[i, j] = v
        values *= np.array(factors)
        t = values[:, 0]
        d = np.diff(t)
        if not np.all(d > 0):
            k = int(np.argmax(~(d > 0)))
            raise ValueError(f"{where}, line {lines[k + 1]}, column 'time': time must be strictly "
                             f"increasing, but {float(t[k + 1])!r} s follows {float(t[k])!r} s.")
        try:
            return cls(t, {n: values[:, j + 1] for j, n in enumerate(names[1:])},
                       gauge_distance=meta.get("gauge_distance"), name=path.name)
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}") from None

    def to_csv(self, path, *, digits=12) -> Path:
        """Write the record as CSV in SI units (the format of :meth:`from_csv`); returns the path."""
        path = Path(path)
        digits = check_int("digits", digits, 3, 17)
        head = ["time [s]"] + [f"{k} [{CHANNELS[_parse_channel_name(k)[0]][0]}]" for k in self._data]
        cols = np.column_stack([self._time] + list(self._data.values()))
        with path.open("w", encoding="utf-8", newline="") as f:
            f.write("# flexctl rig record (SI units)\n")
            if self.gauge_distance is not None:
                f.write(f"# gauge_distance = {self.gauge_distance!r} m\n")
            f.write(",".join(head) + "\n")
            fmt = f"%.{digits}g"
            np.savetxt(f, cols, delimiter=",", fmt=fmt)
        return path


def _parse_meta(where, lineno, key, val):
    parts = val.split()
    try:
        v = float(parts[0])
    except (ValueError, IndexError):
        raise ValueError(f"{where}, line {lineno}: {key} must be 'number unit', got "
                         f"{val.strip()!r}.") from None
    unit = parts[1] if len(parts) > 1 else ""
    if unit not in _META_UNITS[key]:
        raise ValueError(f"{where}, line {lineno}: {key} unit {unit!r} is not one of "
                         f"{list(_META_UNITS[key])}.")
    return v * _META_UNITS[key][unit]


# ==========================================================================
# Fitting the model to a record
# ==========================================================================
_PARAM_UNITS = {"length": "m", "rho": "kg/m", "EI": "N m^2", "hub_inertia": "kg m^2",
                "payload_mass": "kg", "payload_inertia": "kg m^2", "damping": "N m s"}
_POSITIVE = ("length", "rho", "EI", "hub_inertia")
PLANTS = _VOCAB_PLANTS           # the one list (flexctl.vocabulary.PLANTS)


@dataclass
class LinkFit:
    """Result of :func:`fit_link`.

    Attributes
    ----------
    params : LinkParams
        The fitted parameters (the free ones estimated, the others from ``initial``).
    link : FlexibleLink
        ``FlexibleLink(params, n_modes, shapes, payload)``: the identified model.
    initial : LinkParams
        Where the fit started.
    free : tuple of str
        The estimated fields.
    estimate, se : dict
        Field → estimate and standard error (SI units, :data:`FITTABLE`).
    correlation : ndarray, (p, p)
        Correlation of the estimates, in the order of ``free``.
    covariance : ndarray, (p, p)
        Their covariance (SI units).
    offsets : dict
        Channel → (fitted constant sensor offset, standard error), SI units.
    sigma : dict
        Channel → noise standard deviation the residuals were weighted with (SI units).
    residual_rms : dict
        Channel → RMS of measured − model (SI units).
    channels : tuple of str
        The channels fitted.
    time : ndarray
        Record time, s.
    measured, model : dict
        Channel → measured and fitted model series (SI units, offsets included in ``model``).
    cost : float
        ½ Σ (weighted residual)² at the solution.
    nfev : int
        Model evaluations (each a batched simulation).
    passes : int
        Least-squares passes (the noise levels are re-estimated from the residuals between passes).
    success : bool
        ``least_squares`` reported convergence in the last pass.
    message : str
        Its message.
    info : dict
        ``n_modes``, ``shapes``, ``payload``, ``plant``, ``hold``, ``substeps``, ``dof`` and the
        weighted residual variance ``s2`` (≈ 1 when the weights are the noise levels).
    """

    params: LinkParams
    link: FlexibleLink
    initial: LinkParams
    free: tuple
    estimate: dict
    se: dict
    correlation: np.ndarray
    covariance: np.ndarray
    offsets: dict
    sigma: dict
    residual_rms: dict
    channels: tuple
    time: np.ndarray = field(repr=False)
    measured: dict = field(repr=False)
    model: dict = field(repr=False)
    cost: float = 0.0
    nfev: int = 0
    passes: int = 0
    success: bool = True
    message: str = ""
    info: dict = field(default_factory=dict, repr=False)

    def table(self, truth=None) -> list[dict]:
        """One row per free parameter: name, unit, initial, estimate, se (and truth, error, z).

        ``truth`` (a LinkParams) adds ``truth``, ``error_pct`` = 100 (estimate − truth)/truth and
        ``z`` = (estimate − truth)/se.
        """
        rows = []
        for k in self.free:
            row = {"parameter": k, "unit": _PARAM_UNITS[k], "initial": getattr(self.initial, k),
                   "estimate": self.estimate[k], "se": self.se[k],
                   "se_pct": 100 * self.se[k] / abs(self.estimate[k]) if self.estimate[k] else math.inf}
            if truth is not None:
                tv = float(getattr(truth, k))
                row["truth"] = tv
                row["error_pct"] = 100 * (self.estimate[k] - tv) / tv if tv else math.nan
                row["z"] = (self.estimate[k] - tv) / self.se[k] if self.se[k] > 0 else math.inf
            rows.append(row)
        return rows

    def report(self, truth=None) -> str:
        """A plain-text report: the parameter table, correlations, offsets and residuals."""
        lines = [f"fit_link: {len(self.time)} samples, channels {', '.join(self.channels)}; "
                 f"{self.info.get('plant')} model, {self.info.get('n_modes')} mode(s), "
                 f"{self.passes} pass(es), {self.nfev} evaluations, "
                 f"{'converged' if self.success else 'NOT converged'}"]
        hdr = f"  {'parameter':15s} {'unit':8s} {'initial':>12s} {'estimate':>12s} {'std. error':>11s}"
        if truth is not None:
            hdr += f" {'truth':>12s} {'error %':>8s} {'z':>6s}"
        lines.append(hdr)
        for r in self.table(truth):
            s = (f"  {r['parameter']:15s} {r['unit']:8s} {r['initial']:12.6g} {r['estimate']:12.6g} "
                 f"{r['se']:11.3g}")
            if truth is not None:
                s += f" {r['truth']:12.6g} {r['error_pct']:8.3f} {r['z']:6.2f}"
            lines.append(s)
        if len(self.free) > 1:
            lines.append("  correlation: " + "; ".join(
                f"{self.free[i]}/{self.free[j]} {self.correlation[i, j]:+.3f}"
                for i in range(len(self.free)) for j in range(i + 1, len(self.free))))
        for c in self.channels:
            off = self.offsets.get(c)
            lines.append(f"  {c:15s} residual RMS {self.residual_rms[c]:.4g}, noise sigma "
                         f"{self.sigma[c]:.4g}" + (f", offset {off[0]:.4g} ± {off[1]:.2g}" if off else "")
                         + f" ({CHANNELS[_parse_channel_name(c)[0]][0]})")
        return "\n".join(lines)

    def to_toml(self, path=None):
        """The fitted parameters as ``[link]`` TOML text, the standard errors as comments.

        Parameters
        ----------
        path : str or os.PathLike, optional
            Where to write the text (UTF-8); without it nothing is written.

        Returns
        -------
        str or pathlib.Path
            The text when ``path`` is None, else the written ``Path``. Either
            reads back to :attr:`params` (every field is written):
            ``flexctl.parse_params(fit.to_toml()) == fit.params``,
            ``flexctl.load_params(fit.to_toml("rig.toml"))``, ``flexctl export
            --params rig.toml``.
        """
        lines = ["# LinkParams identified by flexctl.fit_link "
                 f"({len(self.time)} samples, channels {', '.join(self.channels)})", "[link]"]
        for k, v in self.params.as_dict().items():
            note = f"   # ± {self.se[k]:.3g} (std. error)" if k in self.se else "   # fixed"
            lines.append(f"{k} = {float(v)!r}{note}")
        text = "\n".join(lines) + "\n"
        if path is None:
            return text
        path = check_path("path", path)
        path.write_text(text, encoding="utf-8")
        return path

    def figure(self, channels=None):
        """Measured vs model and the residual for each channel: a matplotlib Figure."""
        import matplotlib.pyplot as plt

        chans = list(self.channels if channels is None else channels)
        fig, axes = plt.subplots(len(chans), 2, figsize=(10, 2.4 * len(chans)), squeeze=False,
                                 sharex=True, gridspec_kw={"width_ratios": [3, 2]})
        for i, c in enumerate(chans):
            unit = CHANNELS[_parse_channel_name(c)[0]][0]
            ax, axr = axes[i]
            ax.plot(self.time, self.measured[c], ".", ms=1.5, color="0.55", label="measured")
            ax.plot(self.time, self.model[c], "-", lw=1.0, label="identified model")
            ax.set_ylabel(f"{c} ({unit})")
            axr.plot(self.time, self.measured[c] - self.model[c], lw=0.6, color="C3")
            axr.set_ylabel(f"residual ({unit})")
            axr.set_title(f"RMS {self.residual_rms[c]:.3g}", fontsize="small")
            if i == 0:
                ax.legend(loc="best")
        axes[-1, 0].set_xlabel("time t (s)")
        axes[-1, 1].set_xlabel("time t (s)")
        fig.suptitle("fit_link: " + ", ".join(f"{k} = {self.estimate[k]:.4g} ± {self.se[k]:.2g}"
                                              for k in self.free), fontsize="medium")
        fig.tight_layout()
        return fig


def _scale_of(name, p: LinkParams):
    v = float(getattr(p, name))
    if v > 0:
        return v
    typical = {"payload_mass": 1e-2 * p.beam_mass, "payload_inertia": 1e-2 * p.rho * p.length**3 / 3,
               "damping": 1e-2}
    return typical[name]


class _Simulator:
    """Drive B models with the record's torque; output the record's channels (B, N) each."""

    def __init__(self, record, channels, n_modes, shapes, payload, plant, hold, gauge, theta0):
        self.t = np.asarray(record.time, dtype=float)
        self.tau = np.asarray(record["tau"], dtype=float)
        self.h = np.diff(self.t)
        self.channels = channels
        self.n_modes, self.shapes, self.payload = n_modes, shapes, payload
        self.nonlinear = plant == "nonlinear"
        self.hold = hold
        self.gauge = gauge
        self.theta0 = theta0
        self.uniform = bool(np.max(np.abs(self.h - self.h.mean())) <= 1e-9 * self.h.mean())
        self.n_sub = None

    def link(self, p: LinkParams) -> FlexibleLink:
        return cached_link(p, self.n_modes, self.shapes, self.payload)

    def set_substeps(self, link):
        sys = link.nonlinear() if self.nonlinear else link.linear()
        self.n_sub = rk4_substeps(sys, float(np.max(self.h)))

    def run(self, plist):
        """Simulate the models of ``plist`` (LinkParams) on the record; channel → (B, N)."""
        links = [self.link(p) for p in plist]
        B = len(links)
        single = B == 1
        # one model: plain 1-D state (the fastest path of link_state_derivative)
        m = links[0].arrays if single else stack_link_arrays([lk.arrays for lk in links])
        nq = self.n_modes + 1
        N = self.t.size
        x = np.zeros((2 * nq,) if single else (2 * nq, B))
        x[0] = self.theta0
        X = np.empty((N,) + x.shape)
        exact = (not self.nonlinear) and self.hold == "zoh" and self.uniform
        if exact:
            mats = [zoh_matrices(lk._A, lk._Bv[:, None], float(self.h.mean())) for lk in links]
            if single:
                Ad, Bd = mats[0]
            else:
                Ad = np.stack([a for a, _ in mats], axis=-1)
                Bd = np.stack([b for _, b in mats], axis=-1)
        n_sub = self.n_sub
        tau, t, hs = self.tau, self.t, self.h
        nonlinear, hold = self.nonlinear, self.hold
        u_shape = (1,) if single else (1, B)
        with np.errstate(all="ignore"):
            for k in range(N):
                X[k] = x
                if k == N - 1:
                    break
                if exact:
                    x = zoh_step(Ad, Bd, x, np.full(u_shape, tau[k]))
                    continue
                h = hs[k] / n_sub
                t0, tk = t[k], tau[k]
                if hold == "zoh":
                    def f(ti, xi, tk=tk):
                        return link_state_derivative(xi, tk, m, nonlinear)
                else:
                    slope = (tau[k + 1] - tk) / hs[k]

                    def f(ti, xi, tk=tk, slope=slope, t0=t0):
                        return link_state_derivative(xi, tk + slope * (ti - t0), m, nonlinear)
                for i in range(n_sub):
                    x = rk4_step(f, t0 + i * h, x, h)
        if single:
            X = X[:, :, None]
        X = np.nan_to_num(X, nan=1e30, posinf=1e30, neginf=-1e30)
        return self.outputs(links, X)

    def outputs(self, links, X):
        """The record's channels from the states X (N, 2 nq, B): channel → (B, N)."""
        nq = self.n_modes + 1
        labels = links[0].output_labels
        out = {}
        acc = None
        for c in self.channels:
            base, pos = _parse_channel_name(c)
            if base in labels:
                C = np.stack([lk.arrays.C[labels.index(base)] for lk in links], axis=-1)  # (2nq, B)
                out[c] = np.einsum("nsb,sb->bn", X, C)
            elif base in _POSITIONED:
                phi2 = np.stack([lk.shape(min(pos, lk.params.length), 2)[:, 0] for lk in links], axis=-1)
                kappa = np.einsum("nib,ib->bn", X[:, 1:nq], phi2)
                out[c] = kappa if base == "curvature" else -self.gauge * kappa
            else:                                       # tip_acc
                if acc is None:
                    acc = self._accelerations(links, X)
                phiL = np.stack([lk.phi_tip for lk in links], axis=-1)
                Ls = np.array([lk.params.length for lk in links])
                out[c] = (Ls[None, :] * acc[:, 0] + np.einsum("nib,ib->nb", acc[:, 1:], phiL)).T
        return out

    def _accelerations(self, links, X):
        """q̈ (N, nq, B) at each sample (torque of that sample), by the model's right-hand side."""
        nq = self.n_modes + 1
        out = np.empty((X.shape[0], nq, len(links)))
        for b, lk in enumerate(links):          # one model, all samples as its batch axis
            xs = np.ascontiguousarray(X[:, :, b].T)                   # (2nq, N)
            out[:, :, b] = link_state_derivative(xs, self.tau, lk.arrays.with_batch_axes(1),
                                                 self.nonlinear)[nq:].T
        return out


def _rigid_start(record, initial, free, p0, lo, hi):
    """Start value of the one free inertia term from the rigid-body response θ ≈ θ₀ + ∬τ/J.

    J = J_h + ρL³/3 + m_p L² + J_p (:attr:`LinkParams.rigid_inertia`); used when exactly one of
    hub_inertia, payload_mass, payload_inertia is free (and neither rho nor length).
    """
    inertial = [k for k in free if k in ("hub_inertia", "payload_mass", "payload_inertia")]
    if len(inertial) != 1 or "rho" in free or "length" in free:
        return p0
    t = np.asarray(record.time, dtype=float)
    tau = np.asarray(record["tau"], dtype=float)
    h = np.diff(t)
    # the double integral of the held torque, exactly: ω_{k+1} = ω_k + τ_k h, φ_{k+1} = φ_k + ω_k h + τ_k h²/2
    w = np.concatenate([[0.0], np.cumsum(tau[:-1] * h)])
    phi = np.concatenate([[0.0], np.cumsum(w[:-1] * h + 0.5 * tau[:-1] * h * h)])
    A = np.column_stack([np.ones_like(phi), phi])
    coef, *_ = np.linalg.lstsq(A, np.asarray(record["theta"], dtype=float), rcond=None)
    if not coef[1] > 0:
        return p0
    J = 1.0 / coef[1]
    k = inertial[0]
    i = free.index(k)
    lever = initial.length**2 if k == "payload_mass" else 1.0
    value = float(getattr(initial, k)) + (J - initial.rigid_inertia) / lever
    out = p0.copy()
    out[i] = float(np.clip(value, lo[i], hi[i]))
    return out


def _noise_estimate(v):
    """σ of white noise on a smooth signal: RMS of the second difference / √6."""
    d2 = np.diff(v, 2)
    return float(math.sqrt(np.mean(d2 * d2) / 6.0)) if d2.size else 0.0


def fit_link(record, initial, free=("EI", "damping", "payload_mass"), n_modes=1, *, channels=None,
             shapes="clamped-mass", payload="consistent", plant="nonlinear", hold="zoh",
             bounds=None, sigma=None, offsets=True, passes=3, max_nfev=60,
             rigid_start=True) -> LinkFit:
    r"""Fit the link parameters to a measured record: the model driven by the record's torque.

    Parameters
    ----------
    record : RigRecord
        Must hold ``tau`` (the hub torque, N m: the commanded torque of the controller board,
        the model's input) and the channels fitted; the link is at rest at the first sample.
    initial : LinkParams
        Start of the search and the values of the fixed parameters.
    free : sequence of str, optional
        Fields to estimate (:data:`FITTABLE`), default EI, damping, payload_mass.
    n_modes : int, optional
        Assumed modes of the model (1 to ``MAX_MODES``).
    channels : sequence of str, optional
        Record channels to match (default every channel but ``tau``): ``theta``,
        ``theta_dot``, ``w_tip``, ``y_tip``, ``tip_acc``, ``strain@X``, ``curvature@X``.
    shapes, payload : str, optional
        Model family, as in :class:`~flexctl.FlexibleLink`.
    plant : {"nonlinear", "linear"}, optional
        Model integrated: ``link.nonlinear()``'s right-hand side (RK4, substeps by
        :func:`~flexctl.sampling.rk4_substeps` over the largest record step) or the linear model
        (exact zero-order hold when ``hold="zoh"`` and the record is uniform).
    hold : {"zoh", "linear"}, optional
        Torque between samples: held (``"zoh"``, a digital controller's output, default) or
        linearly interpolated (a continuous torque sampled by the record).
    bounds : mapping, optional
        Field → (lower, upper), SI units. Default: (initial/100, initial·100) for EI, rho,
        length, hub_inertia; (0, 100·max(initial, scale)) for payload_mass, payload_inertia,
        damping.
    sigma : mapping, optional
        Channel → noise standard deviation (SI units), the residual weights. Default: estimated
        from the data (second differences), then from the residuals of each pass.
    offsets : bool or sequence of str, optional
        Channels that get a fitted constant sensor offset (True: all fitted channels, the
        default; an encoder's zero and a gauge's bias are unknown), False: none.
    passes : int, optional
        Least-squares passes (≥ 1); between passes the noise levels of the channels without a
        given ``sigma`` are re-estimated from the residuals.
    max_nfev : int, optional
        Evaluations per pass.
    rigid_start : bool, optional
        When exactly one of hub_inertia, payload_mass, payload_inertia is free (consistent
        payload, ``theta`` fitted), start it from the rigid-body regression
        θ(t) ≈ θ₀ + ∬τ dt²/J (the flexible coupling averages out over a record that starts and
        ends at rest), which saves most of the iterations when the payload is far from
        ``initial``.
    Returns
    -------
    LinkFit
        Estimates with standard errors and correlations, offsets, residuals, the identified
        link; :meth:`LinkFit.report`, :meth:`LinkFit.figure` and :meth:`LinkFit.to_toml`.

    Raises
    ------
    TypeError, ValueError
        Naming the argument: not a RigRecord / LinkParams; a record without ``tau`` or without a
        requested channel; unknown or duplicate free fields; bounds not containing the initial
        value; a position outside the beam.

    Notes
    -----
    Residual of channel c at sample k: :math:`r_{ck} = (y_c(t_k; p) + o_c - m_{ck})/\sigma_c`,
    minimized by ``scipy.optimize.least_squares`` (trust-region reflective, bounds) over the
    free parameters p scaled by their initial values and the offsets :math:`o_c`. The model
    outputs :math:`y_c` come from integrating :func:`flexctl.plant.model.link_state_derivative` from
    rest with the recorded torque: θ, θ̇, w_tip, y_tip by the link's output map, curvature
    :math:`\sum_i \varphi_i''(x)\delta_i`, strain :math:`-c` times that, tip acceleration
    :math:`L\ddot\theta + \sum_i \varphi_i(L)\ddot\delta_i` from the same right-hand side. The
    Jacobian is a forward difference, all perturbed models in one batched run.

    Standard errors: covariance :math:`s^2 (J^\mathsf{T}J)^{-1}` at the solution, with
    :math:`s^2` the weighted residual variance (≈ 1 once the weights are the noise levels).
    They assume independent noise and a correct model; correlated residuals (model error,
    filtered sensors) make them optimistic.

    Examples
    --------
    >>> import flexctl
    >>> from flexctl import RigRecord, fit_link
    >>> truth = flexctl.TABLE1.replace(EI=10.0)
    >>> res = flexctl.simulate_batch("fuzzy", {"link_EI": truth.EI}, tf=2.0, outputs="all")
    >>> rec = RigRecord.from_response(res.response(0), ("tau", "theta", "w_tip"))
    >>> fit = fit_link(rec, flexctl.TABLE1, free=("EI",), sigma={"theta": 1e-4, "w_tip": 1e-4})
    >>> round(fit.estimate["EI"], 6)
    10.0
    """
    if not isinstance(record, RigRecord):
        raise TypeError(f"record must be a flexctl.RigRecord, got {type(record).__name__}.")
    if not isinstance(initial, LinkParams):
        raise TypeError(f"initial must be a LinkParams, got {type(initial).__name__}.")
    if isinstance(free, str):
        free = (free,)
    free = tuple(free)
    if not free:
        raise ValueError(f"free must name at least one of {FITTABLE}.")
    for k in free:
        if k == "hub_mass":
            raise ValueError("free: 'hub_mass' has no effect on the dynamics (w(0) = 0) and cannot "
                             f"be estimated; accepted fields are {FITTABLE}.")
        check_choice("free", k, FITTABLE)
    if len(set(free)) != len(free):
        raise ValueError(f"free names a field twice: {free}.")
    n_modes = check_int("n_modes", n_modes, 1, MAX_MODES)
    shapes = check_choice("shapes", shapes, SHAPES)
    payload = check_choice("payload", payload, PAYLOADS)
    plant = check_choice("plant", plant, PLANTS)
    hold = check_choice("hold", hold, HOLDS)
    passes = check_int("passes", passes, 1, 20)
    max_nfev = check_int("max_nfev", max_nfev, 1)
    if "tau" not in record:
        raise ValueError(f"record has no 'tau' channel (the hub torque, N m, that drives the model); "
                         f"its channels are {list(record.names)}.")
    if channels is None:
        channels = tuple(c for c in record.names if c != "tau")
    elif isinstance(channels, str):
        channels = (channels,)
    channels = tuple(channels)
    if not channels:
        raise ValueError("fit_link needs at least one measured channel besides 'tau' (e.g. 'theta', "
                         f"'w_tip'); the record has {list(record.names)}.")
    for c in channels:
        base, pos = _parse_channel_name(c)
        if c == "tau":
            raise ValueError("channels: 'tau' is the model's input, not a fitted output.")
        if c not in record:
            raise ValueError(f"record has no channel {c!r} to fit; its channels are "
                             f"{list(record.names)}.")
        if pos is not None and pos > initial.length * (1 + 1e-12):
            raise ValueError(f"channel {c!r}: position {pos} m is beyond the beam (length "
                             f"{initial.length} m).")
    if offsets is True:
        off_ch = channels
    elif offsets is False or offsets is None:
        off_ch = ()
    else:
        off_ch = (offsets,) if isinstance(offsets, str) else tuple(offsets)
        for c in off_ch:
            if c not in channels:
                raise ValueError(f"offsets names {c!r}, which is not a fitted channel {channels}.")
    sigma_given = {}
    for c, v in dict(sigma or {}).items():
        if c not in channels:
            raise ValueError(f"sigma names {c!r}, which is not a fitted channel {channels}.")
        sigma_given[c] = check_positive(f"sigma[{c!r}]", v)

    # parameters, scales and bounds
    scales = np.array([_scale_of(k, initial) for k in free])
    p0 = np.array([float(getattr(initial, k)) for k in free])
    lo, hi = np.empty(len(free)), np.empty(len(free))
    user_bounds = dict(bounds or {})
    for k in user_bounds:
        if k not in free:
            raise ValueError(f"bounds names {k!r}, which is not a free parameter {free}.")
    for i, k in enumerate(free):
        if k in user_bounds:
            b = user_bounds[k]
            try:
                lo[i], hi[i] = (float(b[0]), float(b[1]))
            except (TypeError, ValueError, IndexError):
                raise ValueError(f"bounds[{k!r}] must be (lower, upper), got {b!r}.") from None
        elif k in _POSITIVE:
            lo[i], hi[i] = p0[i] / 100.0, p0[i] * 100.0
        else:
            lo[i], hi[i] = 0.0, 100.0 * max(p0[i], scales[i])
        minimum = 0.0
        b_lo, b_hi, v0 = float(lo[i]), float(hi[i]), float(p0[i])
        if not (minimum <= b_lo < b_hi) or (k in _POSITIVE and b_lo <= 0):
            raise ValueError(f"bounds[{k!r}] = ({b_lo!r}, {b_hi!r}) must satisfy "
                             f"{'0 < lower' if k in _POSITIVE else '0 <= lower'} < upper.")
        if not b_lo <= v0 <= b_hi:
            raise ValueError(f"initial {k} = {v0!r} is outside bounds[{k!r}] = ({b_lo!r}, {b_hi!r}).")

    theta_in = "theta" in channels
    if rigid_start and theta_in and payload == "consistent":
        p0 = _rigid_start(record, initial, free, p0, lo, hi)
    theta0 = 0.0 if ("theta" in off_ch or not theta_in) else float(record["theta"][0])
    sim = _Simulator(record, channels, n_modes, shapes, payload, plant, hold,
                     record.gauge_distance, theta0)
    sim.set_substeps(sim.link(initial))
    meas = {c: np.asarray(record[c], dtype=float) for c in channels}
    sig = {c: sigma_given.get(c) or max(_noise_estimate(meas[c]), 1e-12 * (np.ptp(meas[c]) or 1.0))
           for c in channels}
    n_p, n_o = len(free), len(off_ch)
    N = len(record)

    def params_of(z):
        vals = z[:n_p] * scales
        return initial.replace(**{k: float(v) for k, v in zip(free, vals, strict=True)})

    def residual_from(series, z):
        parts = []
        for c in channels:
            r = series[c] - meas[c]
            if c in off_ch:
                r = r + z[n_p + off_ch.index(c)] * sig[c]
            parts.append(r / sig[c])
        return np.concatenate(parts)

    nfev = [0]

    def problem(simulator):
        """Residual and Jacobian functions of z on ``simulator`` (the last run cached)."""
        cache = {}

        def fun(z):
            key = z.tobytes()
            if key not in cache:
                cache.clear()
                nfev[0] += 1
                cache[key] = {c: v[0] for c, v in simulator.run([params_of(z)]).items()}
            return residual_from(cache[key], z)

        def jac(z):
            base = fun(z)
            steps, plist = [], []
            for i in range(n_p):
                hstep = 1e-6 * max(abs(z[i]), 1.0)
                if z[i] + hstep > zhi[i]:
                    hstep = -hstep
                zi = z.copy()
                zi[i] += hstep
                steps.append(hstep)
                plist.append(params_of(zi))
            nfev[0] += 1
            runs = simulator.run(plist)           # all perturbed models in one batched run
            J = np.empty((base.size, n_p + n_o))
            for i in range(n_p):
                zi = z.copy()
                zi[i] += steps[i]
                ri = residual_from({c: v[i] for c, v in runs.items()}, zi)
                J[:, i] = (ri - base) / steps[i]
            for j, c in enumerate(off_ch):
                col = np.zeros(base.size)
                start = channels.index(c) * N
                col[start:start + N] = 1.0
                J[:, n_p + j] = col
            return J

        return fun, jac, cache

    fun, jac, cache = problem(sim)
    z = np.concatenate([p0 / scales, np.zeros(n_o)])
    zlo = np.concatenate([lo / scales, np.full(n_o, -np.inf)])
    zhi = np.concatenate([hi / scales, np.full(n_o, np.inf)])
    # Stop when the cost changes by less than ~1e-3 (χ² units once the weights are right): a
    # parameter change far below one standard error.
    ftol = max(1e-12, 2e-3 / (N * len(channels)))
    sol = None
    done = 0
    while True:
        done += 1
        sol = scipy.optimize.least_squares(fun, z, jac=jac, bounds=(zlo, zhi), method="trf",
                                           x_scale=1.0, max_nfev=max_nfev, xtol=1e-9, ftol=ftol)
        z = sol.x
        r = fun(z)
        series = cache[z.tobytes()]
        new_sig = dict(sig)
        for c in channels:
            if c in sigma_given:
                continue
            rc = series[c] - meas[c] + (z[n_p + off_ch.index(c)] * sig[c] if c in off_ch else 0.0)
            new_sig[c] = max(float(np.sqrt(np.mean(rc * rc))), 1e-300)
        change = max(abs(new_sig[c] / sig[c] - 1.0) for c in channels)
        if change < 0.02 or done == passes:
            break
        for j, c in enumerate(off_ch):          # keep the offsets' physical values
            z[n_p + j] *= sig[c] / new_sig[c]
        sig = new_sig
    # covariance with the weights of the last pass, at its solution (sol.jac is J there)
    J = np.asarray(sol.jac, dtype=float)
    M, P = J.shape
    dof = M - P
    if dof <= 0:
        raise ValueError(f"record has {M} residuals, too few for {P} unknowns.")
    s2 = float(r @ r) / dof
    JtJ = J.T @ J
    try:
        cov_z = s2 * np.linalg.inv(JtJ)
    except np.linalg.LinAlgError:
        cov_z = s2 * np.linalg.pinv(JtJ)
    if np.linalg.cond(JtJ) > 1e14:
        warnings.warn("fit_link: the Jacobian is (nearly) rank deficient; some free parameters are "
                      "not identifiable from this record (standard errors unreliable).",
                      RuntimeWarning, stacklevel=2)
    S = np.concatenate([scales, np.array([sig[c] for c in off_ch])])
    cov = cov_z * np.outer(S, S)
    se_all = np.sqrt(np.maximum(np.diag(cov), 0.0))
    cov_p = cov[:n_p, :n_p]
    se_p = se_all[:n_p]
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov_p / np.outer(se_p, se_p)
    p_fit = params_of(z)
    series = cache[z.tobytes()]
    model = {}
    for c in channels:
        model[c] = series[c] + (z[n_p + off_ch.index(c)] * sig[c] if c in off_ch else 0.0)
    return LinkFit(
        params=p_fit, link=FlexibleLink(p_fit, n_modes, shapes, payload), initial=initial, free=free,
        estimate={k: float(getattr(p_fit, k)) for k in free},
        se={k: float(se_p[i]) for i, k in enumerate(free)}, correlation=corr, covariance=cov_p,
        offsets={c: (float(z[n_p + j] * sig[c]), float(se_all[n_p + j])) for j, c in enumerate(off_ch)},
        sigma=dict(sig),
        residual_rms={c: float(np.sqrt(np.mean((meas[c] - model[c]) ** 2))) for c in channels},
        channels=channels, time=np.asarray(record.time), measured=meas, model=model,
        cost=float(0.5 * r @ r), nfev=nfev[0], passes=done, success=bool(sol.success),
        message=str(sol.message),
        info={"n_modes": n_modes, "shapes": shapes, "payload": payload, "plant": plant,
              "hold": hold, "substeps": sim.n_sub, "dof": dof, "s2": s2})
