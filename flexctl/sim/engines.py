"""What the batch engines share: their typed input (:class:`EngineInput`) and the bookkeeping
of recording and divergence. The engines are :mod:`.engine_continuous` (hybrid and PD-only
loops) and :mod:`.engine_fuzzy` (the sampled fuzzy (PI+D)² loop); :func:`flexctl.simulate_batch`
is their front end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..plant.model import LinkArrays
from ..vocabulary import residual_window
from .metrics import METRIC_FIELDS, step_metrics_arrays, trapezoid_weights, weighted_sum


@dataclass(frozen=True)
class EngineInput:
    """One chunk of runs of one loop structure, as :func:`flexctl.simulate_batch` hands it to an engine.

    Per-run values are floats when shared by the chunk, else arrays (nb,).

    Attributes
    ----------
    n : int
        Number of modes.
    nb : int
        Runs in the chunk (1: plain-float signals, no batch axis).
    plant : LinkArrays
        The plants' matrices (stacked per element when they differ).
    ctrl : LinkArrays
        The controllers' models (M_r, G) — the plant's under ``controller_model="plant"``.
    p : dict
        Parameter name → value(s) of the chunk (``reference``, gains, ...).
    nonlinear : bool
        Nonlinear link (and the PD's nonlinear terms) or the linearized one.
    T : ndarray
        Output (or sample) times, s.
    max_state : float
        |state| bound beyond which a run is diverged.
    law : {"pi", "sign", "none"}
        Structure of the sliding mode in the continuous loops (``"none"``: PD only).
    modal : bool
        u_f applied as a generalized modal force (``actuation="modal"``).
    signs : tuple
        Per-mode coupling signs of the sliding mode (float or (nb,) each).
    leak, ki, sat : float, ndarray or None
        The PI laws' per-run washout rate 1/T_w (0: none), K_I and ρ clipping.
    vsign : float or ndarray
        Vibration sign of the fuzzy loop.
    zoh : tuple or None
        Exact ZOH matrices (linear plant of the fuzzy loop).
    n_sub : int or None
        RK4 substeps per sample period (nonlinear plant of the fuzzy loop).
    ref_path : ndarray or None
        A time-varying reference θ_d on the grid ``T``, (nT,) shared or (nb, nT) per run
        (None: the constant step ``p["reference"]``, the fast path). The continuous
        engines read it at every RK4 stage by :func:`reference_at` (linear between the
        samples, as python-control's input interpolation); the fuzzy engine at the samples.
    """

    n: int
    nb: int
    plant: LinkArrays
    ctrl: LinkArrays
    p: dict
    nonlinear: bool
    T: np.ndarray
    max_state: float
    law: str = "none"
    modal: bool = False
    signs: tuple = ()
    leak: object = None
    ki: object = None
    sat: object = None
    vsign: object = 1.0
    zoh: object = None
    n_sub: object = None
    ref_path: object = None


class SeriesRecorder:
    """Where an engine writes the recorded signals: time-major arrays (nT, nb), one per name.

    The engines call :meth:`write` at each output time ``k`` for the names in :attr:`names`
    and the front end reads :meth:`result`. Another recorder with the same three members
    (e.g. one that accumulates the metrics instead of storing series) can take its place.
    """

    def __init__(self, names, nT: int, nb: int):
        self.names = tuple(names)
        self.data = {s: np.empty((nT, nb)) for s in self.names}    # time-major: contiguous writes

    def write(self, k: int, name: str, value) -> None:
        """Store ``value`` (float or (nb,)) of signal ``name`` at output index ``k``."""
        self.data[name][k] = value

    def write_block(self, k0: int, name: str, values) -> None:
        """Store the rows ``values`` (m, nb) of ``name`` at output indices k0 .. k0+m-1."""
        self.data[name][k0:k0 + len(values)] = values

    def result(self) -> dict:
        """Signal name → ndarray (nb, nT); each time-major array is released once transposed."""
        return {s: rows(self.data.pop(s)) for s in self.names}

    @staticmethod
    def bytes_per_run(names, nT: int) -> int:
        """Bytes held per run at the peak (in :meth:`result`): every series plus one transposed copy."""
        return 8 * nT * (len(tuple(names)) + 1)


class MetricsRecorder:
    """A recorder that reduces the signals to the step metrics as they are written.

    Same members as :class:`SeriesRecorder` (:attr:`names`, :meth:`write`, :meth:`result`);
    :meth:`result` returns the metrics of :func:`flexctl.sim.metrics.step_metrics_arrays`
    (field → ndarray (nb,)) instead of the series.

    Parameters
    ----------
    t : ndarray, shape (nT,)
        Output times, s (those of the engine's index ``k``).
    nb : int
        Runs in the chunk.
    reference, band, residual_after, settle_about
        As in :func:`~flexctl.sim.metrics.step_metrics_arrays`.
    block : int, optional
        Samples of ``tau`` and ``w_tip`` buffered before they are reduced.
    theta_store : ndarray, shape (nT, nb), optional
        Where the θ series goes (e.g. one buffer reused by the chunks of a batch: a fresh
        80 MB array costs its first-touch page faults, measured 0.02–0.5 s); default a new one.
        Not used with ``theta="stream"``.
    theta : {"series", "stream"}, optional
        ``"series"``: θ is kept as a series (below). ``"stream"`` (``settle_about="reference"``
        only, an engine that can replay a block: :func:`flexctl.sim.engine_continuous.run_continuous`):
        θ is reduced as it arrives (:class:`ThetaStream`), no series; the engine keeps its
        state every :attr:`checkpoint_every` samples and passes ``replay`` to :meth:`result`.

    Notes
    -----
    What is accumulated, per run (O(nb) memory for ``tau`` and ``w_tip``):
    max |τ| and the trapezoidal ∫|τ| dt (peak and mean torque), max |w_tip|
    and the trapezoidal ∫w_tip² dt over t ≥ ``residual_after`` (residual
    vibration), in blocks of ``block`` samples (the trapezoidal rule as weights per
    sample, a block's rows times their weights: equal to the one-pass rule to rounding).

    The angle θ is kept as a series (8 bytes per sample and run, time-major):
    ``settling_time_final_2pct``/``_5pct`` are the last exit from a band about
    θ(t_f), which is known only at the final time, and no bounded summary of the
    past answers "last time with |θ − c| ≥ b|c|" for a ``c`` given later (a
    monotone approach keeps every sample a candidate). The θ fields are then
    :func:`step_metrics_arrays` itself, on blocks of runs, at :meth:`result`:
    identical to the series path. Memory per run: 8·nT bytes instead of the
    3 series and their transposed copy (48·nT).

    With ``theta="stream"`` nothing grows with nT but the per-block min/max of θ
    (and the engine's checkpoints): 2 + (state rows) numbers per block of
    :attr:`checkpoint_every` ≈ √(nT/2) samples (:class:`ThetaStream`).
    """

    names = ("theta", "tau", "w_tip")

    def __init__(self, t, nb: int, reference=1.0, band=0.02, *, residual_after=None,
                 settle_about="reference", block: int = 64, theta_store=None,
                 theta: str = "series"):
        t = np.asarray(t, dtype=float)
        self.t, self.nb = t, nb
        nT = t.size
        if residual_after is None and nT >= 2:
            residual_after = t[0] + residual_window(t[-1] - t[0])
        self.reference, self.band = reference, band
        self.residual_after, self.settle_about = residual_after, settle_about
        if theta not in ("series", "stream"):
            raise ValueError(f"theta must be 'series' or 'stream', got {theta!r}.")
        if theta == "stream" and settle_about != "reference":
            raise ValueError("theta='stream' needs settle_about='reference' (the band about θ(t_f) "
                             "needs the θ series).")
        #: Samples per checkpoint of the engine (theta="stream"), else None: no replay wanted.
        self.checkpoint_every = self.stream_every(nT) if theta == "stream" else None
        self._stream = (ThetaStream(t, nb, reference, band, self.checkpoint_every)
                        if theta == "stream" else None)
        if theta == "stream":
            self.theta = None
        elif theta_store is None:
            self.theta = np.empty((nT, nb))
        elif np.shape(theta_store) != (nT, nb):
            raise ValueError(f"theta_store must have shape {(nT, nb)}, got {np.shape(theta_store)}.")
        else:
            self.theta = theta_store
        self.block = max(2, int(block))
        # tau and w_tip are buffered per ``block`` samples, then folded into per-run sums
        self._buf = {s: np.empty((self.block, nb)) for s in ("tau", "w_tip")}
        self._scratch = np.empty((self.block, nb))      # |v| of one reduction (no fresh temporary)
        self._k0 = {s: 0 for s in self._buf}          # time index of buffer row 0
        self._n = {s: 0 for s in self._buf}           # rows filled
        self._next = {s: 0 for s in self._buf}        # next index to reduce
        zero = np.zeros(nb)
        self._peak = {s: zero.copy() for s in self._buf}
        self._w_at_kr = np.full(nb, np.nan)
        self._tau_int = zero.copy()
        self._w2_int = zero.copy()
        # first index inside the residual window t >= residual_after
        self._kr = int(np.argmax(t >= residual_after)) if np.any(t >= residual_after) else nT
        # the trapezoidal rule as weights per sample: over the run (tau) and the window (w_tip²)
        self._c_run = trapezoid_weights(t, 0)
        self._c_window = trapezoid_weights(t, self._kr)

    @staticmethod
    def stream_every(nT: int) -> int:
        """Samples per block of ``theta="stream"``: ≈ √(nT/2) (memory ∝ nT/every, replay ∝ every)."""
        return max(8, math.isqrt(max(nT, 2) // 2) + 1)

    @classmethod
    def bytes_per_run(cls, nT: int, block: int = 64, theta: str = "series", state_rows: int = 0) -> int:
        """Bytes held per run: θ (series, or its stream and ``state_rows`` checkpointed per block),
        the two buffers and the temporaries of one reduction."""
        fixed = 8 * (8 * (block + 1) + 16)
        if theta == "series":
            return fixed + 8 * nT
        every = cls.stream_every(nT)
        return fixed + ThetaStream.bytes_per_run(nT, every) + 8 * state_rows * (-(-nT // every))

    def write(self, k: int, name: str, value) -> None:
        """Take the value (float or (nb,)) of ``name`` at output index ``k`` (k = 0, 1, ... in order)."""
        if name == "theta":
            if self._stream is not None:
                self._stream.push(k, value)
            else:
                self.theta[k] = value
            return
        buf, n = self._buf[name], self._n[name]
        self._check_order(name, k, self._next[name] + n)
        if n == 0:
            self._k0[name] = k
        buf[n] = value
        self._n[name] = n + 1
        if n + 1 == buf.shape[0]:
            self._flush(name)

    def write_block(self, k0: int, name: str, values) -> None:
        """Take the rows ``values`` (m, nb) of ``name`` at output indices k0 .. k0+m-1."""
        if name == "theta":
            if self._stream is not None:
                for i, v in enumerate(values):
                    self._stream.push(k0 + i, v)
            else:
                self.theta[k0:k0 + len(values)] = values
            return
        self._flush(name)
        self._check_order(name, k0, self._next[name])
        values = np.asarray(values, dtype=float).reshape(len(values), self.nb)
        for i in range(0, len(values), self.block):        # temporaries of ``block`` rows
            self._reduce(name, k0 + i, values[i:i + self.block])

    def _check_order(self, name, k, expected):
        if k != expected:
            raise ValueError(f"MetricsRecorder: {name!r} written at index {k}, expected {expected} "
                             "(the samples must come in order).")

    def _flush(self, name) -> None:
        n = self._n[name]
        if n:
            self._reduce(name, self._k0[name], self._buf[name][:n])
            self._n[name] = 0

    def _reduce(self, name, k0, v) -> None:
        """Fold the samples v (m, nb) at indices k0 .. k0+m-1 into the sums (after those before k0).

        Each sum is the trapezoidal rule written as weights per sample (``_c_run``,
        ``_c_window``): a block adds its rows times their weights (one pass,
        :func:`~flexctl.sim.metrics.weighted_sum`), with nothing carried across the junction
        of two blocks.
        """
        m = v.shape[0]
        if m == 0:
            return
        with np.errstate(invalid="ignore", over="ignore"):
            a = np.abs(v, out=self._scratch[:m]) if m <= self.block else np.abs(v)
            self._peak[name] = np.maximum(self._peak[name], np.max(a, axis=0))
            if name == "tau":
                self._tau_int += weighted_sum(a.T, self._c_run[k0:k0 + m])
            else:
                j = max(0, self._kr - k0)              # first row with t >= residual_after
                if k0 <= self._kr < k0 + m:
                    self._w_at_kr = a[self._kr - k0].copy()
                if j < m:
                    self._w2_int += weighted_sum(np.square(a[j:], out=a[j:]).T, self._c_window[k0 + j:k0 + m])
        self._next[name] = k0 + m

    def result(self, replay=None) -> dict:
        """The metrics, field → ndarray (nb,) (``settle_about``: the string).

        ``replay(runs, k0, m)`` → θ (m + 1, len(runs)) at output indices k0 .. k0 + m of the
        runs ``runs`` (from the engine's checkpoints at k0): needed with ``theta="stream"``.
        """
        for s in self._buf:
            self._flush(s)
        t, nT, nb = self.t, self.t.size, self.nb
        ref = np.broadcast_to(np.asarray(self.reference, dtype=float), (nb,))
        if self._stream is not None:
            if replay is None:
                raise ValueError("MetricsRecorder(theta='stream').result needs the engine's replay.")
            out = {"reference": ref.copy(), "band": np.full(nb, float(self.band)),
                   "settle_about": self.settle_about,
                   "residual_after": np.full(nb, float(self.residual_after)),
                   "final_time": np.full(nb, t[-1]), **self._stream.result(replay)}
            ok = self._stream.finite
        else:
            cols = max(64, 2 ** 17 // nT)            # runs per contiguous copy of θ (cols, nT): whole
            #                                          cache lines of the time-major rows
            parts, oks = [], []
            part = np.empty((min(cols, nb), nT))       # one buffer for the transposed blocks
            for j in range(0, nb, cols):
                th = rows(self.theta[:, j:j + cols], out=part[:min(cols, nb - j)])
                parts.append(step_metrics_arrays(t, th, ref[j:j + cols], self.band,
                                                 residual_after=self.residual_after,
                                                 settle_about=self.settle_about))
                oks.append(np.all(np.isfinite(th), axis=1))
            out = {k: (parts[0][k] if isinstance(parts[0][k], str) else np.concatenate([p[k] for p in parts]))
                   for k in METRIC_FIELDS}
            ok = np.concatenate(oks)
        tm = t[self._kr:]
        with np.errstate(invalid="ignore", divide="ignore"):
            resid = (np.sqrt(self._w2_int / (tm[-1] - tm[0])) if tm.size > 1 else self._w_at_kr)
            fields = {"peak_torque": (self._peak["tau"], "tau"),
                      "mean_torque": (self._tau_int / (t[-1] - t[0]), "tau"),
                      "peak_tip_deflection": (self._peak["w_tip"], "w_tip"),
                      "residual_vibration": (resid, "w_tip")}
        for key, (v, sig) in fields.items():
            v = np.where(ok, v, np.nan)
            rows_ok = ok & np.isfinite(self._peak[sig])      # the signal finite: its max |.| is
            if not np.all(np.isfinite(v[rows_ok])):
                raise ValueError(f"The metric {key!r} overflows (non-finite) for these values of {sig}: "
                                 "they are too large in magnitude.")
            out[key] = v
        self.theta = self._stream = None               # released
        return {k: out[k] for k in METRIC_FIELDS}



class ThetaStream:
    """The θ fields of the step metrics, accumulated as the samples arrive (no θ series).

    What :class:`MetricsRecorder` uses for θ with ``theta="stream"``; same fields and values
    as :func:`~flexctl.sim.metrics.step_metrics_arrays` with ``settle_about="reference"``.

    Parameters
    ----------
    t : ndarray, shape (nT,)
        Output times, s.
    nb : int
        Runs.
    reference, band
        As in :func:`~flexctl.sim.metrics.step_metrics_arrays`.
    every : int
        Samples per block: the θ rows are reduced per block, and the engine keeps its state
        at the start of each block (a checkpoint) for :meth:`result`'s replay.

    Notes
    -----
    Per run, O(1): the trapezoidal sums of |e|, e², t|e| (IAE, ISE, ITAE; partial sums per
    block, equal to the one-pass rule to rounding), max and min of y = sgn(θ_d)·θ
    (overshoot, undershoot), the first crossings of 10 % and 90 % of |θ_d| (rise time), and
    for each band about the reference the last sample outside it with the next one (the
    settling time: the same interpolation as the series path).

    The settling times about the final value θ(t_f) (``settling_time_final_2pct``/``_5pct``)
    are the last exit from a band whose centre is known only at the end. Per block of
    ``every`` samples, min and max of y are kept (2 numbers per block and run): at the end
    they tell exactly which block holds the last sample outside each band (a block holds one
    iff max − c ≥ b|c| or c − min ≥ b|c|), and that block alone is recomputed from the
    engine's checkpoint (``replay``: bit-identical samples, the same right-hand sides on the
    same states). Memory per run: 2 numbers per block here, the engine's state per block.
    """

    fixed = {"2pct": 0.02, "5pct": 0.05}

    def __init__(self, t, nb: int, reference, band, every: int):
        self.t, self.nb, self.every = t, nb, int(every)
        ref = np.broadcast_to(np.asarray(reference, dtype=float), (nb,)).copy()
        self.ref, self.sgn, self.r = ref, np.where(ref > 0, 1.0, -1.0), np.abs(ref)
        self.band = band
        self.bands = dict(self.fixed)
        if band not in self.bands.values():
            self.bands["band"] = band
        self.lim = {key: b * self.r for key, b in self.bands.items()}
        self.buf = np.empty((self.every, nb))
        self.n = self.k0 = 0
        self.prev = None                              # the last sample reduced (θ, nb)
        z = np.zeros(nb)
        self.iae, self.ise, self.itae = z.copy(), z.copy(), z.copy()
        self.ymax, self.ymin = np.full(nb, -np.inf), np.full(nb, np.inf)
        self.cross = {lvl: np.full(nb, np.nan) for lvl in (0.1, 0.9)}     # first crossing times
        self.found = {lvl: np.zeros(nb, dtype=bool) for lvl in self.cross}
        self.last = {key: np.full(nb, -1) for key in self.bands}          # last index outside
        self.y_at = {key: np.zeros(nb) for key in self.bands}             # y there
        self.y_after = {key: np.zeros(nb) for key in self.bands}          # y at the next index
        self.pending = {key: np.zeros(nb, dtype=bool) for key in self.bands}
        self.bmin, self.bmax = [], []                 # per block (nb,) of y
        self.finite = np.ones(nb, dtype=bool)

    @staticmethod
    def bytes_per_run(nT: int, every: int) -> int:
        """Bytes per run: the block buffer, the per-block min/max and ~40 per-run sums and flags."""
        return 8 * (every + 2 * (-(-nT // every)) + 40)

    def push(self, k: int, value) -> None:
        """Take θ (float or (nb,)) at output index ``k`` (in order)."""
        if k != self.k0 + self.n:
            raise ValueError(f"MetricsRecorder: 'theta' written at index {k}, expected {self.k0 + self.n} "
                             "(the samples must come in order).")
        self.buf[self.n] = value
        self.n += 1
        if self.n == self.every or k == self.t.size - 1:
            self._reduce()

    def _reduce(self) -> None:
        n, k0, t = self.n, self.k0, self.t
        if n == 0:
            return
        th = self.buf[:n]
        with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
            self.finite &= np.all(np.isfinite(th), axis=0)
            y = self.sgn * th
            e = self.ref - th
            if self.prev is not None:                 # the trapezoid across the junction k0-1, k0
                e_ext, j0 = np.concatenate([(self.ref - self.prev)[None], e]), k0 - 1
                y_prev = self.sgn * self.prev
            else:
                e_ext, j0, y_prev = e, k0, None
            tt = t[j0:k0 + n]
            if e_ext.shape[0] > 1:
                ae = np.abs(e_ext)
                self.iae += np.trapezoid(ae, tt, axis=0)
                self.ise += np.trapezoid(e_ext ** 2, tt, axis=0)
                self.itae += np.trapezoid((tt - t[0])[:, None] * ae, tt, axis=0)
            self.ymax = np.maximum(self.ymax, np.max(y, axis=0))
            self.ymin = np.minimum(self.ymin, np.min(y, axis=0))
            self.bmin.append(np.min(y, axis=0))
            self.bmax.append(np.max(y, axis=0))
            cols = np.arange(self.nb)
            for lvl in self.cross:                    # the first k with y_k >= level (rising)
                level = lvl * self.r
                hit = y >= level
                new = hit.any(axis=0) & ~self.found[lvl]
                if new.any():
                    i = hit.argmax(axis=0)
                    kg = k0 + i
                    y1 = y[i, cols]
                    y0 = np.where(i > 0, y[np.maximum(i - 1, 0), cols],
                                  y_prev if y_prev is not None else y1)
                    km = np.maximum(kg - 1, 0)
                    tc = t[km] + (level - y0) / (y1 - y0) * (t[kg] - t[km])
                    self.cross[lvl] = np.where(new, np.where(kg == 0, t[0], tc), self.cross[lvl])
                    self.found[lvl] |= new
            for key in self.bands:                    # the last k with |y_k - r| >= lim
                pend = self.pending[key]
                self.y_after[key] = np.where(pend, y[0], self.y_after[key])
                out = np.abs(y - self.r) >= self.lim[key]
                anyo = out.any(axis=0)
                i = n - 1 - out[::-1].argmax(axis=0)
                self.last[key] = np.where(anyo, k0 + i, self.last[key])
                self.y_at[key] = np.where(anyo, y[i, cols], self.y_at[key])
                inside = i + 1 < n
                self.y_after[key] = np.where(anyo & inside, y[np.minimum(i + 1, n - 1), cols],
                                             self.y_after[key])
                self.pending[key] = anyo & ~inside
        self.prev = th[-1].copy()
        self.k0 += n
        self.n = 0

    def result(self, replay) -> dict:
        """The θ fields (field → (nb,)); ``replay(runs, k0, m)`` → θ (m + 1, len(runs)) at k0..k0+m."""
        self._reduce()
        nT = self.t.size
        if self.k0 != nT:
            raise ValueError(f"MetricsRecorder: {self.k0} samples of 'theta' of {nT} were written.")
        c = self.r
        with np.errstate(divide="ignore", invalid="ignore"):
            settle = {key: self._settling(self.last[key], self.y_at[key], self.y_after[key], c, self.lim[key])
                      for key in self.bands}
            y_end = self.sgn * self.prev
            out = {
                "rise_time": self.cross[0.9] - self.cross[0.1],
                "settling_time": settle["band" if "band" in settle else
                                        next(k for k, b in self.fixed.items() if b == self.band)],
                "overshoot": np.maximum(0.0, 100.0 * (self.ymax - c) / c),
                "undershoot": np.maximum(0.0, 100.0 * (-self.ymin) / c),
                "steady_state_error": self.ref - self.prev,
                "iae": self.iae, "ise": self.ise, "itae": self.itae,
                **{f"settling_time_{key}": settle[key] for key in self.fixed},
                **self._final(y_end, replay),
            }
        bad = ~self.finite
        for key, v in out.items():
            out[key] = np.where(bad, np.nan, v)
            check = np.where(np.isnan(v), 0.0, v) if key == "rise_time" or key.startswith("settling") else v
            if not np.all(np.isfinite(check[self.finite])):
                raise ValueError(f"The metric {key!r} overflows (non-finite) for these values of theta, t or "
                                 "reference: they are too large in magnitude.")
        self.bmin = self.bmax = None
        return out

    def _settling(self, last, y0, y1, c, lim):
        """The series path's interpolation (metrics._settling) from the last index outside and its y's."""
        t, nT = self.t, self.t.size
        k = np.clip(last, 0, nT - 2)
        d0, d1 = np.abs(y0 - c), np.abs(y1 - c)
        frac = np.where(d0 != d1, (d0 - lim) / (d0 - d1), 1.0)
        settling = t[k] + np.minimum(np.maximum(frac, 0.0), 1.0) * (t[k + 1] - t[k])
        return np.where(last >= 0, np.where(last == nT - 1, np.nan, settling), t[0])

    def _final(self, fin, replay) -> dict:
        """settling_time_final_*: the block of the last exit from min/max, that block replayed."""
        bmin, bmax = np.array(self.bmin), np.array(self.bmax)     # (blocks, nb)
        nT, K = self.t.size, self.every
        res, need = {}, []
        for key, b in self.fixed.items():
            lim = b * np.abs(fin)
            outb = (bmax - fin >= lim) | (fin - bmin >= lim)
            has = outb.any(axis=0)
            jb = outb.shape[0] - 1 - outb[::-1].argmax(axis=0)
            res[key] = [lim, has, jb, np.where(has, np.nan, self.t[0])]
            runs = np.flatnonzero(has & self.finite & (fin != 0.0))
            need.append((key, runs, jb[runs]))
        runs = np.concatenate([r for _, r, _ in need])
        if runs.size:
            k0 = np.concatenate([j for _, _, j in need]) * K
            th = replay(runs, k0, K)                   # (K + 1, P)
            pos = 0
            y = self.sgn[runs] * th
            for key, r, _ in need:
                sl = slice(pos, pos + r.size)
                pos += r.size
                lim, c = res[key][0][r], fin[r]
                yy = y[:, sl]
                rows = np.arange(K + 1)[:, None] + k0[sl][None, :]
                outside = (np.abs(yy - c) >= lim) & (rows < np.minimum(k0[sl] + K, nT))
                own = outside[:K]                      # the block's own samples (the next one: interpolation)
                if not np.all(own.any(axis=0)):
                    raise RuntimeError("MetricsRecorder: the replayed block does not hold the last exit "
                                       "its min/max showed (the replay must reproduce the samples).")
                i = K - 1 - own[::-1].argmax(axis=0)
                last = k0[sl] + i
                cc = np.arange(r.size)
                y0 = yy[i, cc]
                y1 = yy[np.minimum(i + 1, K), cc]
                res[key][3][r] = self._settling(last, y0, y1, c, lim)
        return {f"settling_time_final_{key}": np.where(fin != 0.0, v[3], np.nan) for key, v in res.items()}


def reference_at(path, t0, dto, t):
    """θ_d at time(s) ``t`` from its samples ``path`` on the grid t0 + k·dto: linear between them.

    ``path`` (nT,) (shared) or (nb, nT) (per run); ``t`` a float (every run at one time) or
    (nb,) (each run at its own time, e.g. within a split switching step). The one
    interpolation of the engines: r_k + w (r_{k+1} − r_k), k = ⌊(t − t0)/dto⌋ kept in
    [0, nT − 2], w = (t − t0)/dto − k — python-control's linear interpolation of an input
    between the time points (``simulate``, ``shaped_response``). The plain-float engine
    calls it with a list ``path`` and a float ``t`` (no numpy per call).
    """
    s = (t - t0) / dto
    if type(path) is list:                               # one run in plain floats
        k = min(max(math.floor(s), 0), len(path) - 2)
        a = path[k]
        return a + (s - k) * (path[k + 1] - a)
    k = np.clip(np.floor(s), 0, path.shape[-1] - 2).astype(np.intp)
    w = s - k
    if path.ndim == 1:
        a = path[k]
        return a + w * (path[k + 1] - a)
    if np.ndim(k) == 0:
        a = path[:, k]
        return a + w * (path[:, k + 1] - a)
    r = np.arange(path.shape[0])
    a = path[r, k]
    return a + w * (path[r, k + 1] - a)


def link_output_labels(n):
    """The link's output names, in the order of :meth:`flexctl.FlexibleLink.output_labels`."""
    d = [f"delta_{i + 1}" for i in range(n)]
    return ["theta", "theta_dot", "w_tip", "w_tip_dot", "y_tip", "y_tip_dot", "root_curvature",
            *d, *[f"{s}_dot" for s in d]]


def loop_signals(theta_error, u_r, u_f, tau, sig, forces, modal: bool) -> dict:
    """The continuous loop's recorded signals beside the link's outputs, name → value: ``tau``,
    ``u_r``, ``u_f``, ``theta_error``, ``sigma_i`` and (modal actuation) ``f_delta_i``."""
    out = {"tau": tau, "u_r": u_r, "u_f": u_f, "theta_error": theta_error}
    for i, s in enumerate(sig):
        out[f"sigma_{i + 1}"] = s
    if modal:
        for i, fi in enumerate(forces):
            out[f"f_delta_{i + 1}"] = fi
    return out


def check_continuous_input(C, n: int, solver: str, has_int: bool, law) -> bool:
    """The checks every continuous engine makes of its input; returns whether ``solver`` is
    ``"switching"``.

    The controllers read the link outputs theta, theta_dot, delta_i, delta_i_dot, which are
    rows of ``C`` equal to unit vectors (the state components the engines read instead); the
    switching-aware RK4 needs an integral state per mode (the PI laws).
    """
    nq = n + 1
    d = [f"delta_{i + 1}" for i in range(n)]
    check_unit_rows(C, {"theta": (0, 0), "theta_dot": (1, nq),
                        **{s: (7 + i, 1 + i) for i, s in enumerate(d)},
                        **{f"{s}_dot": (7 + n + i, nq + 1 + i) for i, s in enumerate(d)}})
    switching = solver == "switching"
    if switching and not has_int:
        raise ValueError("solver='switching' is for the PI laws (an integral state per mode), got "
                         f"law {law!r}.")
    return switching


def check_unit_rows(C, labels_idx):
    for label, (row, col) in labels_idx.items():
        r = C[row]
        unit = np.zeros(r.shape[0])
        unit[col] = 1.0
        r2 = r if r.ndim == 1 else r.reshape(r.shape[0], -1).T
        if not np.all(np.atleast_2d(r2) == unit):
            raise AssertionError(f"link output {label!r} is not the state component it names.")


def rows(v, out=None):
    """(T, B) → contiguous (B, T), transposed in tiles of 256 samples × 64 runs (128 kB, in cache).

    Tiles in both axes: a copy of 64 whole columns reads each time-major row's cache line
    once per output row (measured 5× slower at T = 10 001, B = 1024). ``out``: a (B, T)
    buffer to fill (default a new array).
    """
    if out is None:
        out = np.empty(v.shape[::-1])
    for j in range(0, v.shape[1], 64):
        for k in range(0, v.shape[0], 256):
            out[j:j + 64, k:k + 256] = v[k:k + 256, j:j + 64].T
    return out


def freeze_diverged(X, bad, max_state, nb):
    """Mark runs whose state left the bounds in ``bad`` (in place) and zero their state.

    Returns True when a run diverged at this step (the caller then resets its other states).
    """
    b = diverged(X, max_state)
    if not b.any():
        return False
    bad |= b
    if nb > 1:
        X[:, bad] = 0.0
    else:
        X.fill(0.0)
    return True


def diverged(X, max_state):
    with np.errstate(invalid="ignore"):
        return ~np.all(np.abs(X) <= max_state, axis=0)


