"""Free vibration of a plucked link: natural frequencies and damping ratios from a free decay.

:func:`free_vibration` — FFT peak picking, refined by a least-squares fit of damped sinusoids,
with standard errors; the classical logarithmic decrement (:class:`LogDecrement`) as a
cross-check. Part of :mod:`flexctl.rig.identify`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.optimize
import scipy.signal

from .._validate import check_int, check_positive
from ..vocabulary import MAX_MODES

__all__ = ["free_vibration", "FreeVibration", "LogDecrement"]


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
