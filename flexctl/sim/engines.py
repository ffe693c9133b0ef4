"""What the batch engines share: their typed input (:class:`EngineInput`) and the bookkeeping
of recording and divergence. The engines are :mod:`.engine_continuous` (hybrid and PD-only
loops) and :mod:`.engine_fuzzy` (the sampled fuzzy (PI+D)² loop); :func:`flexctl.simulate_batch`
is their front end.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..plant.model import LinkArrays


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

    def result(self) -> dict:
        """Signal name → ndarray (nb, nT)."""
        return {s: rows(v) for s, v in self.data.items()}


def link_output_labels(n):
    """The link's output names, in the order of :meth:`flexctl.FlexibleLink.output_labels`."""
    d = [f"delta_{i + 1}" for i in range(n)]
    return ["theta", "theta_dot", "w_tip", "w_tip_dot", "y_tip", "y_tip_dot", "root_curvature",
            *d, *[f"{s}_dot" for s in d]]


def check_unit_rows(C, labels_idx):
    for label, (row, col) in labels_idx.items():
        r = C[row]
        unit = np.zeros(r.shape[0])
        unit[col] = 1.0
        r2 = r if r.ndim == 1 else r.reshape(r.shape[0], -1).T
        if not np.all(np.atleast_2d(r2) == unit):
            raise AssertionError(f"link output {label!r} is not the state component it names.")


def rows(v):
    """(T, B) → contiguous (B, T), transposed in blocks of 64 columns (cache-friendly)."""
    out = np.empty(v.shape[::-1])
    for j in range(0, v.shape[1], 64):
        out[j:j + 64] = v[:, j:j + 64].T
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


