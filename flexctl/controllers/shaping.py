r"""Input shaping: zero-vibration (ZV) and ZVD shapers designed from the model's modes.

What the paper does not do (its introduction lists shaped inputs as the open-loop alternative,
GUIDE §2): convolve the reference with a short sequence of impulses whose responses cancel at a
vibration mode, so the move itself leaves (almost) no residual vibration.

- :func:`zv_shaper`, :func:`zvd_shaper` — the textbook two- and three-impulse shapers for one
  mode (ω, ζ); :func:`convolve` — one shaper for several modes;
- :func:`mode_parameters`, :func:`design_shaper` — ω, ζ of the lightly damped modes of a link or
  of a (linear) closed loop, and a shaper for them;
- :func:`residual_vibration` — the shaper's residual vibration ratio V(ω, ζ);
- :func:`shape_reference`, :func:`shaped_step` — a reference on a time grid convolved with a
  shaper, sampled for python-control's linear interpolation of inputs. A closed loop's response
  to a shaped step is :func:`flexctl.shaped_response` (:mod:`flexctl.sim.shaped`).

Signal path::

    r(t) --> [ shaper: sum_i A_i delta(t - t_i) ] -- r_s(t) = sum_i A_i r(t - t_i) --> loop (theta_ref)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import control as ct
import numpy as np

from .._validate import (
    check_choice,
    check_finite_array,
    check_int,
    check_nonnegative,
    check_positive,
    check_real,
    show,
)
from ..vocabulary import HOLDS, SHAPER_KINDS

__all__ = ["MAX_IMPULSES", "SHAPER_KINDS", "HOLDS", "Shaper", "zv_shaper", "zvd_shaper", "convolve",
           "residual_vibration", "Modes", "mode_parameters", "design_shaper", "shape_reference",
           "shaped_step"]

#: Most impulses of one shaper (a convolution of many shapers multiplies their counts).
MAX_IMPULSES = 100_000



@dataclass(frozen=True, eq=False)
class Shaper:
    """A sequence of impulses ``sum_i A_i delta(t - t_i)`` with ``sum_i A_i = 1``.

    Attributes
    ----------
    times : numpy.ndarray
        Impulse times t_i, s, ascending, t_0 = 0.
    amplitudes : numpy.ndarray
        Impulse amplitudes A_i (dimensionless), summing to 1 so that a
        shaped step reaches the same final value.
    name : str
        E.g. ``"ZV(9.87 rad/s, 0.045)"``.
    omega, zeta : tuple of float
        Natural frequencies (rad/s) and damping ratios of the mode(s) it was
        designed for (one entry per mode; empty for a hand-made shaper).

    Raises
    ------
    ValueError
        If times and amplitudes differ in length, the times are not finite,
        non-negative and strictly ascending, or the amplitudes do not sum to 1.
    """

    times: np.ndarray
    amplitudes: np.ndarray
    name: str = ""
    omega: tuple = field(default=())
    zeta: tuple = field(default=())

    def __post_init__(self):
        t = check_finite_array("times", self.times).reshape(-1)
        a = check_finite_array("amplitudes", self.amplitudes).reshape(-1)
        if not isinstance(self.name, str):
            raise TypeError(f"name must be a string, got {show(self.name)}.")
        if t.size > MAX_IMPULSES:
            raise ValueError(f"times has {t.size:,} impulses, more than the limit of {MAX_IMPULSES:,}.")
        if t.size == 0 or t.size != a.size:
            raise ValueError(f"times and amplitudes must be non-empty and of equal length, got "
                             f"{t.size} times and {a.size} amplitudes.")
        if t[0] < 0 or np.any(np.diff(t) <= 0):
            raise ValueError(f"times must be non-negative and strictly ascending, got {t}.")
        if not math.isclose(float(a.sum()), 1.0, rel_tol=0, abs_tol=1e-9):
            raise ValueError(f"amplitudes must sum to 1 (a shaped step keeps its final value), got "
                             f"sum {a.sum()!r}.")
        t.setflags(write=False)
        a.setflags(write=False)
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "amplitudes", a)
        for nm in ("omega", "zeta"):
            v = check_finite_array(nm, getattr(self, nm)).reshape(-1)
            object.__setattr__(self, nm, tuple(float(x) for x in v))

    @property
    def duration(self) -> float:
        """Time of the last impulse, s: the delay the shaper adds to a move."""
        return float(self.times[-1])

    def __len__(self) -> int:
        return int(self.times.size)

    def __repr__(self):
        pairs = ", ".join(f"({t:.6g} s, {a:.6g})" for t, a in zip(self.times, self.amplitudes,
                                                                  strict=True))
        return f"Shaper({self.name!r}: {pairs})"


def _k_factor(omega, zeta):
    omega = check_positive("omega", omega)
    zeta = check_nonnegative("zeta", zeta)
    if not zeta < 1.0:
        raise ValueError(f"zeta must be in [0, 1) (an oscillatory mode), got {zeta!r}.")
    root = math.sqrt(1.0 - zeta * zeta)
    wd = omega * root
    if not (math.isfinite(2.0 * math.pi / wd) and 2.0 * math.pi / wd > 0.0):
        raise ValueError(f"omega = {omega:g} rad/s with zeta = {zeta:g} gives a damped period "
                         f"2*pi/omega_d that is not a finite positive time: omega is too small or "
                         "zeta too close to 1.")
    return omega, zeta, math.exp(-zeta * math.pi / root), wd


def zv_shaper(omega, zeta=0.0) -> Shaper:
    r"""Zero-vibration (ZV) shaper of one mode: two impulses.

    Parameters
    ----------
    omega : float
        Natural frequency ω of the mode, rad/s (> 0).
    zeta : float, optional
        Damping ratio ζ of the mode, in [0, 1).

    Returns
    -------
    Shaper
        Times (0, π/ω_d) s and amplitudes (1/(1+K), K/(1+K)).

    Notes
    -----
    With ω_d = ω√(1−ζ²) and K = exp(−ζπ/√(1−ζ²)), the two impulse responses
    of the mode, A_1 e^{−ζωt} sin ω_d t and A_2 e^{−ζω(t−t_2)} sin ω_d(t−t_2),
    cancel for t ≥ t_2 = π/ω_d (half a damped period) when A_2/A_1 = K;
    with A_1 + A_2 = 1 this gives the amplitudes above. The shaper delays a
    move by half a period; its residual vibration grows linearly with a
    frequency error (:func:`residual_vibration`).

    Examples
    --------
    >>> from flexctl import zv_shaper
    >>> s = zv_shaper(10.0)
    >>> s.times.round(6).tolist(), s.amplitudes.tolist()
    ([0.0, 0.314159], [0.5, 0.5])
    """
    omega, zeta, K, wd = _k_factor(omega, zeta)
    return Shaper(np.array([0.0, math.pi / wd]), np.array([1.0, K]) / (1.0 + K),
                  name=f"ZV({omega:.4g} rad/s, {zeta:.3g})", omega=(omega,), zeta=(zeta,))


def zvd_shaper(omega, zeta=0.0) -> Shaper:
    r"""Zero-vibration-and-derivative (ZVD) shaper of one mode: three impulses.

    Parameters
    ----------
    omega : float
        Natural frequency ω of the mode, rad/s (> 0).
    zeta : float, optional
        Damping ratio ζ, in [0, 1).

    Returns
    -------
    Shaper
        Times (0, π/ω_d, 2π/ω_d) s and amplitudes (1, 2K, K²)/(1+K)².

    Notes
    -----
    The ZV shaper convolved with itself: the residual vibration and its
    derivative with respect to ω vanish at the design mode, so a frequency
    error costs quadratically, not linearly — at the price of a move one
    full damped period longer.

    Examples
    --------
    >>> from flexctl import zvd_shaper
    >>> zvd_shaper(10.0).amplitudes.tolist()
    [0.25, 0.5, 0.25]
    """
    omega, zeta, K, wd = _k_factor(omega, zeta)
    return Shaper(np.array([0.0, math.pi / wd, 2.0 * math.pi / wd]),
                  np.array([1.0, 2.0 * K, K * K]) / (1.0 + K) ** 2,
                  name=f"ZVD({omega:.4g} rad/s, {zeta:.3g})", omega=(omega,), zeta=(zeta,))


def convolve(*shapers: Shaper) -> Shaper:
    """Convolution of shapers: one shaper cancelling every mode each of them cancels.

    Parameters
    ----------
    *shapers : Shaper
        One or more shapers (e.g. a ZV per mode).

    Returns
    -------
    Shaper
        Impulses at all sums t_i + t_j with amplitudes A_i A_j (coincident
        times, within 1e-12 s, merged); duration = sum of the durations.

    Examples
    --------
    >>> from flexctl.controllers.shaping import convolve, zv_shaper
    >>> len(convolve(zv_shaper(10.0), zv_shaper(30.0)))
    4
    """
    if not shapers:
        raise ValueError("convolve needs at least one Shaper.")
    for s in shapers:
        if not isinstance(s, Shaper):
            raise TypeError(f"convolve takes Shaper objects, got {type(s).__name__}.")
    count = math.prod(len(s) for s in shapers)
    if count > MAX_IMPULSES:
        raise ValueError(f"convolving these {len(shapers)} shapers makes up to {count:,} impulses, more "
                         f"than the limit of {MAX_IMPULSES:,}.")
    t, a = shapers[0].times, shapers[0].amplitudes
    for s in shapers[1:]:
        t = (t[:, None] + s.times[None, :]).ravel()
        a = (a[:, None] * s.amplitudes[None, :]).ravel()
        order = np.argsort(t, kind="stable")
        t, a = t[order], a[order]
        keep = np.concatenate([[True], np.diff(t) > 1e-12])
        groups = np.cumsum(keep) - 1
        a = np.bincount(groups, weights=a)
        t = t[keep]
    return Shaper(t - t[0], a, name=" * ".join(s.name for s in shapers),
                  omega=sum((s.omega for s in shapers), ()), zeta=sum((s.zeta for s in shapers), ()))


def residual_vibration(shaper: Shaper, omega, zeta=0.0) -> np.ndarray:
    r"""Residual vibration ratio V of a shaper on a mode (ω, ζ): 0 = none, 1 = unshaped.

    Parameters
    ----------
    shaper : Shaper
        The shaper.
    omega : float or array_like
        Natural frequency (frequencies) of the mode, rad/s (> 0).
    zeta : float, optional
        Damping ratio, in [0, 1).

    Returns
    -------
    numpy.ndarray
        V(ω) with the shape of ``omega``: the amplitude of the free vibration
        left after the last impulse, relative to the amplitude of the
        unshaped response (one unit impulse, or an unshaped step, at t = 0)
        at the same time — what a simulation of the two measures.

    Notes
    -----
    For t ≥ t_N both vibrations decay as e^{−ζωt}, so their ratio is

    .. math::

        V = \sqrt{C^2 + S^2},\quad
        C = \sum_i A_i e^{\zeta\omega t_i}\cos\omega_d t_i,\quad
        S = \sum_i A_i e^{\zeta\omega t_i}\sin\omega_d t_i .

    Singer & Seering (1990) write e^{−ζωt_N}√(C² + S²) instead, the same
    vibration measured against an unshaped impulse's at t − t_N; both vanish
    at the design mode, and they are equal for ζ = 0. Plotted against
    ω/ω_design, V is the shaper's sensitivity curve: how much vibration
    comes back when the model's frequency is wrong.
    """
    if not isinstance(shaper, Shaper):
        raise TypeError(f"shaper must be a Shaper, got {type(shaper).__name__}.")
    w = check_finite_array("omega", omega)
    if np.any(w <= 0):
        raise ValueError("omega must be positive (rad/s).")
    zeta = check_nonnegative("zeta", zeta)
    if not zeta < 1.0:
        raise ValueError(f"zeta must be in [0, 1), got {zeta!r}.")
    wd = w[..., None] * math.sqrt(1.0 - zeta * zeta)
    t, a = shaper.times, shaper.amplitudes
    with np.errstate(all="ignore"):
        decay = np.exp(zeta * w[..., None] * t)
        c = np.sum(a * decay * np.cos(wd * t), axis=-1)
        s = np.sum(a * decay * np.sin(wd * t), axis=-1)
        v = np.hypot(c, s)
    if not np.all(np.isfinite(v)):
        raise ValueError(f"The residual vibration overflows: zeta * omega * t = "
                         f"{zeta * float(np.max(w)) * shaper.duration:.3g} is too large for e^(zeta omega t) "
                         "(omega or zeta too large for this shaper's duration).")
    return v


class Modes(NamedTuple):
    """Oscillatory modes of a linear system: natural frequencies and damping ratios."""

    omega: np.ndarray  #: natural frequencies |p|, rad/s, ascending
    zeta: np.ndarray   #: damping ratios −Re p/|p|


def mode_parameters(system, max_zeta: float = 0.7) -> Modes:
    """Natural frequencies and damping ratios of the oscillatory poles of a linear system.

    Parameters
    ----------
    system : FlexibleLink, control.StateSpace or control.TransferFunction
        A link (its ``linear()`` model: the open-loop modes) or any linear
        system with ``poles()``, e.g. a linear closed loop — a shaper must
        cancel the modes of the system it commands.
    max_zeta : float, optional
        Only poles with damping ratio below this, in (0, 1], count as
        vibration modes (default 0.7).

    Returns
    -------
    Modes
        ``omega`` [rad/s] and ``zeta`` of each complex pole pair (Im p > 0),
        sorted by frequency.

    Raises
    ------
    ValueError
        If the system has no such pole pair.

    Examples
    --------
    >>> from flexctl import TABLE1, FlexibleLink
    >>> from flexctl.controllers.shaping import mode_parameters
    >>> mode_parameters(FlexibleLink(TABLE1, 1)).omega.round(3)
    array([13.974])
    """
    max_zeta = check_positive("max_zeta", max_zeta)
    if max_zeta > 1.0:
        raise ValueError(f"max_zeta must be in (0, 1], got {max_zeta!r}.")
    if hasattr(system, "linear") and not isinstance(system, ct.LTI):
        system = system.linear()
    if not isinstance(system, ct.LTI):
        raise TypeError(f"system must be a FlexibleLink or a linear control system with poles(), "
                        f"got {type(system).__name__}.")
    if system.dt not in (0, None):
        raise ValueError(f"system must be continuous-time (its poles give omega, zeta), got "
                         f"dt = {system.dt!r}.")
    p = np.asarray(system.poles(), dtype=complex)
    if not np.all(np.isfinite(p)):
        raise ValueError("system has non-finite poles.")
    p = p[p.imag > 1e-9 * np.maximum(1.0, np.abs(p))]
    w = np.abs(p)
    z = -p.real / w if p.size else np.array([])
    keep = z < max_zeta
    w, z = w[keep], z[keep]
    if w.size == 0:
        raise ValueError(f"The system has no oscillatory pole pair with damping ratio below "
                         f"max_zeta = {max_zeta:g}: nothing for a shaper to cancel.")
    order = np.argsort(w)
    return Modes(w[order], z[order])


def design_shaper(system, kind: str = "zvd", modes: int = 1, *, max_zeta: float = 0.7) -> Shaper:
    """A ZV or ZVD shaper for the ``modes`` slowest vibration modes of a system.

    Parameters
    ----------
    system : FlexibleLink or linear control system
        See :func:`mode_parameters` (use the closed loop the shaped
        reference will drive).
    kind : {"zvd", "zv"}, optional
        Shaper per mode.
    modes : int, optional
        Number of modes cancelled (≥ 1); the per-mode shapers are convolved.
    max_zeta : float, optional
        Passed to :func:`mode_parameters`.

    Returns
    -------
    Shaper

    Examples
    --------
    >>> from flexctl import TABLE1, FlexibleLink
    >>> from flexctl import design_shaper
    >>> len(design_shaper(FlexibleLink(TABLE1, 2), "zv", modes=2))
    4
    """
    kind = check_choice("kind", kind, SHAPER_KINDS)
    modes = check_int("modes", modes, 1)
    found = mode_parameters(system, max_zeta)
    if modes > found.omega.size:
        raise ValueError(f"modes = {modes} but the system has only {found.omega.size} vibration "
                         f"mode(s) (omega = {found.omega.round(4).tolist()} rad/s).")
    make = zv_shaper if kind == "zv" else zvd_shaper
    return convolve(*[make(w, z) for w, z in zip(found.omega[:modes], found.zeta[:modes],
                                                 strict=True)])


def _uniform_step(t):
    if t.ndim != 1 or t.size < 2:
        raise ValueError("t must be a 1-D time grid with at least 2 points.")
    d = np.diff(t)
    dt = float(d.mean())
    if not dt > 0 or not np.allclose(d, dt, rtol=1e-6, atol=1e-12):
        raise ValueError("t must be a uniform, increasing time grid (as simulate() and "
                         "numpy.linspace make).")
    return dt


def shape_reference(shaper: Shaper, t, r, *, initial: float = 0.0, hold: str = "linear") -> np.ndarray:
    r"""Convolve a sampled reference with a shaper: r_s(t) = Σ_i A_i r(t − t_i).

    Parameters
    ----------
    shaper : Shaper
        The shaper.
    t : array_like
        Uniform time grid, s (the simulation's grid).
    r : array_like
        Reference samples on ``t`` (e.g. rad); r(t[0]) may differ from
        ``initial`` (a step at t[0]).
    initial : float, optional
        Value of the reference before t[0] (default 0: at rest).
    hold : {"linear", "zoh"}, optional
        How the simulation reconstructs the input between samples:
        ``"linear"`` for continuous-time python-control simulations (they
        interpolate inputs linearly), ``"zoh"`` for discrete-time loops
        (each sample held for one period).

    Returns
    -------
    numpy.ndarray
        The shaped reference on ``t``.

    Notes
    -----
    Write r = initial + (r(t_0) − initial) H(t − t_0) + c(t) with c
    continuous (its samples linearly interpolated). The delayed continuous
    parts c(t − t_i) are sampled directly (error O(Δ²)). A delayed jump
    H(t − t_0 − t_i) is not on the grid in general; it is sampled so that the
    reconstructed input has the same first moment (the same "equivalent
    step time") as the ideal jump: with ``"linear"`` hold a one-sample ramp
    centred at the jump, clip((t_k − t_0 − t_i)/Δ + ½, 0, 1), and a jump at
    t_i = 0 stays at the first sample; with ``"zoh"`` the average of the jump
    over each hold interval, clip((t_{k+1} − t_0 − t_i)/Δ, 0, 1). The
    spectrum of the sampled input then equals the ideal one up to a relative
    error O((ωΔ)²) at frequency ω — to leading order at most (ωΔ)²/6 with
    ``"linear"`` hold and (ωΔ)²/8 with ``"zoh"`` (half the variance of the
    reconstructed jump's derivative times ω²) — so a shaper still cancels
    its mode to that order, whether or not t_i falls on the grid (5 ms
    samples on a 10 rad/s mode: ≤ 4e-4 of the unshaped vibration).
    """
    if not isinstance(shaper, Shaper):
        raise TypeError(f"shaper must be a Shaper, got {type(shaper).__name__}.")
    t = check_finite_array("t", t).reshape(-1)
    r = check_finite_array("r", r).reshape(-1)
    if r.size != t.size:
        raise ValueError(f"r must have one value per time point, got {r.size} values for "
                         f"{t.size} times.")
    initial = check_real("initial", initial)
    hold = check_choice("hold", hold, HOLDS)
    if len(shaper) * t.size > 100_000_000:
        raise ValueError(f"t has {t.size:,} samples: with {len(shaper)} impulses that is more than the "
                         "limit of 1e8 operations.")
    dt = _uniform_step(t)
    t0 = t[0]
    jump = r[0] - initial
    cont = r - r[0]
    out = np.full(t.shape, initial)
    for ti, ai in zip(shaper.times, shaper.amplitudes, strict=True):
        out += ai * np.interp(t - ti, t, cont, left=0.0)
        if ti <= 1e-12 * max(1.0, dt):
            h = (t >= t0).astype(float)
        elif hold == "linear":
            h = np.clip((t - t0 - ti) / dt + 0.5, 0.0, 1.0)
        else:
            h = np.clip((t + dt - t0 - ti) / dt, 0.0, 1.0)
        out += ai * jump * h
    return out


def shaped_step(shaper: Shaper, t, amplitude: float = 1.0, *, hold: str = "linear") -> np.ndarray:
    """A shaped step of height ``amplitude`` at t[0] on the grid ``t``.

    Equivalent to ``shape_reference(shaper, t, amplitude * ones, initial=0)``:
    a staircase Σ A_i·amplitude·H(t − t_i), sampled as described there.

    Examples
    --------
    >>> import numpy as np
    >>> from flexctl import shaped_step, zv_shaper
    >>> t = np.linspace(0.0, 1.0, 11)
    >>> shaped_step(zv_shaper(np.pi / 0.5), t).round(3).tolist()   # impulses at 0 and 0.5 s
    [0.5, 0.5, 0.5, 0.5, 0.5, 0.75, 1.0, 1.0, 1.0, 1.0, 1.0]
    """
    amplitude = check_real("amplitude", amplitude)
    t = check_finite_array("t", t).reshape(-1)
    return shape_reference(shaper, t, np.full(t.shape, amplitude), initial=0.0, hold=hold)
