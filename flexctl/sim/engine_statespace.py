"""A numpy batch engine for any plant closed by a continuous linear state-space controller.

The plant is duck-typed on the :class:`flexctl.plant.base.Plant` protocol (branch h22-plant):
``rhs(x, u, out=None)`` → ẋ and ``output(x)`` → y, run-first ((B, n), (B, m), (B, p)), with
``state_labels``, ``output_labels`` and ``input_labels``. A :class:`flexctl.FlexibleLink`
without ``rhs`` is taken through its ``state_derivative`` (the one right-hand side of the
model) and ``output``. The controller is a continuous ``control.StateSpace`` (e.g.
:func:`flexctl.controllers.lqr.lqr_controller`, an LQG observer-controller) whose inputs are
named ``theta_ref`` (the reference θ_d(t)) or after the plant's outputs or states, and whose
outputs are named after the plant's inputs or, for a one-input plant, summed into that input
(as :func:`flexctl.lqr_loop` sums ``u_r + u_f`` into τ)::

    theta_ref(t) --> [ controller: ẋc = A xc + B v,  w = C xc + D v ] --w--> (Σ) --u--> [ plant ] --y, x--+
                        ^ v = (θ_d, plant outputs / states)                                               |
                        +-------------------------------------------------------------------------------+

Integration: classical RK4 (:func:`flexctl.sampling.rk4_step`) at the step
h = output_step/m, m = ⌈output_step/step⌉, default step 0.5/max|λ| of the closed loop
linearized at rest (:func:`flexctl.sampling.central_jacobian` of this right-hand side), at
most 5 ms; the reference between its samples linearly (:func:`~flexctl.sim.engines.reference_at`).
"""

from __future__ import annotations

import math

import numpy as np

from .._lazy import control as ct
from .._validate import check_positive
from ..sampling import central_jacobian, rk4_step
from .engines import reference_at

__all__ = ["run_plant_controller"]

#: The controller input that receives the reference.
REFERENCE_INPUT = "theta_ref"


def _labels(obj, name):
    v = getattr(obj, name)
    return list(v() if callable(v) else v)


def _plant_functions(plant):
    """(rhs(x, u, out), output(x)) of the plant, run-first."""
    if hasattr(plant, "rhs"):
        return plant.rhs, plant.output

    def rhs(x, u, out=None):               # FlexibleLink: one input, τ
        dx = plant.state_derivative(x, u[..., 0])
        if out is None:
            return dx
        out[...] = dx
        return out

    return rhs, plant.output


def run_plant_controller(plant, controller, tf=10.0, reference=1.0, *, runs=None, output_step=5e-3,
                         step=None, x0=None):
    """Simulate B runs of ``plant`` closed by the linear ``controller``, all runs at once.

    Parameters
    ----------
    plant : Plant
        The plant (see the module notes).
    controller : control.StateSpace
        Continuous-time controller (``dt = 0``), signals named as in the module notes.
    tf : float, optional
        Final time, s.
    reference : float, ndarray or callable, optional
        θ_d: a step height (float, or (B,) per run), samples on the output grid ((N,) or
        (B, N); a 1-D array of N values is samples, of another length heights), or a
        callable ``r(t)`` of the grid returning those.
    runs : int, optional
        B (default: from ``reference`` or ``x0``, else 1).
    output_step : float, optional
        Output grid, s.
    step : float, optional
        RK4 step, s (default in the module notes).
    x0 : ndarray, optional
        Initial plant states, (n,) or (B, n) (default rest); the controller starts at rest.

    Returns
    -------
    dict
        ``"time"`` (N,), ``"outputs"`` {name: (B, N)} for the plant's outputs, its inputs and the
        controller's outputs, ``"step"`` (s).
    """
    if not isinstance(controller, ct.StateSpace) or not ct.isctime(controller):
        raise TypeError("controller must be a continuous-time control.StateSpace.")
    tf = check_positive("tf", tf)
    output_step = check_positive("output_step", output_step)
    T = np.arange(0.0, tf + output_step / 2, output_step)
    N = T.size
    rhs, output = _plant_functions(plant)
    states, outs, ins = (_labels(plant, k) for k in ("state_labels", "output_labels", "input_labels"))
    n, m = len(states), len(ins)
    A, Bc, C, D = (np.asarray(M, dtype=float) for M in (controller.A, controller.B, controller.C,
                                                         controller.D))
    nc = A.shape[0]
    # the controller's inputs: the reference, a plant output or a plant state
    src = []
    for s in controller.input_labels:
        if s == REFERENCE_INPUT:
            src.append(("r", 0))
        elif s in outs:
            src.append(("y", outs.index(s)))
        elif s in states:
            src.append(("x", states.index(s)))
        else:
            raise ValueError(f"controller input {s!r} is neither {REFERENCE_INPUT!r} nor a plant "
                             f"output {outs} or state {states}.")
    # its outputs into the plant's inputs: by name, or all summed into a one-input plant
    S = np.zeros((m, C.shape[0]))
    for j, s in enumerate(controller.output_labels):
        if s in ins:
            S[ins.index(s), j] = 1.0
        elif m == 1:
            S[0, j] = 1.0
        else:
            raise ValueError(f"controller output {s!r} is not a plant input {ins}.")
    # the reference: a step, or its samples on T
    path = reference(T.copy()) if callable(reference) else reference
    path = np.asarray(path, dtype=float)
    steps = path.ndim == 0 or (path.ndim == 1 and path.size != N)     # heights, not samples
    sizes = []
    if path.ndim == 2 or (path.ndim == 1 and steps):
        sizes.append(path.shape[0])
    if x0 is not None:
        x0 = np.asarray(x0, dtype=float)
        if x0.ndim == 2:
            sizes.append(x0.shape[0])
    B = runs if runs is not None else (sizes[0] if sizes else 1)
    if any(b != B for b in sizes):
        raise ValueError(f"reference and x0 give different numbers of runs: {sizes} (runs={B}).")
    r_const = np.broadcast_to(path, (B,)) if steps else None
    r_path = None if steps else path
    need_y = any(k == "y" for k, _ in src)

    def ref_at(t):
        if r_path is None:
            return r_const
        return np.broadcast_to(reference_at(r_path, T[0], T[1] - T[0], t), (B,))

    def signals(t, Z, at_rest=False):
        x, xc = Z[:, :n], Z[:, n:]
        y = output(x) if need_y else None
        v = np.empty((Z.shape[0], len(src)))
        for j, (k, i) in enumerate(src):
            if k == "r":
                v[:, j] = 0.0 if at_rest else ref_at(t)
            else:
                v[:, j] = y[:, i] if k == "y" else x[:, i]
        w = xc @ C.T + v @ D.T
        return x, xc, v, w, w @ S.T

    def f(t, Z, at_rest=False):
        x, xc, v, w, u = signals(t, Z, at_rest)
        dZ = np.empty_like(Z)
        rhs(x, u, out=dZ[:, :n])
        dZ[:, n:] = xc @ A.T + v @ Bc.T
        return dZ

    Z = np.zeros((B, n + nc))
    if x0 is not None:
        Z[:, :n] = x0
    if step is None:
        with np.errstate(all="ignore"):
            J = central_jacobian(lambda z: f(0.0, z[None, :], True)[0], np.zeros(n + nc))
        rate = float(np.max(np.abs(np.linalg.eigvals(J)))) if J.size else 0.0
        step = min(5e-3, 0.5 / rate) if rate > 0 else 5e-3
    step = check_positive("step", step)
    m_sub = max(1, int(math.ceil(output_step / step - 1e-9)))
    h = output_step / m_sub
    names = outs + ins + list(controller.output_labels)
    rec = {s: np.empty((B, N)) for s in names}
    for k in range(N):
        x, _, _, w, u = signals(T[k], Z)
        y = output(x)
        for i, s in enumerate(outs):
            rec[s][:, k] = y[:, i]
        for i, s in enumerate(ins):
            rec[s][:, k] = u[:, i]
        for i, s in enumerate(controller.output_labels):
            rec[s][:, k] = w[:, i]
        if k == N - 1:
            break
        for j in range(m_sub):
            Z = rk4_step(f, T[k] + j * h, Z, h)
    return {"time": T, "outputs": rec, "step": h}
