"""The literal law's final hub error in closed form: :func:`predicted_offset`.

Under the paper's literal PI sliding mode (no leak, integral kept) the hub settles with an
offset; linearized at rest the loop has a continuum of equilibria, and the final error follows
from the integral gathered during the transient (derivation in :func:`predicted_offset`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .._validate import (
    check_choice,
    check_positive,
    check_response,
)
from ..controllers.hybrid import _mode_labels, coupling_signs
from ..plant.model import check_link
from ..vocabulary import PI_LAWS

__all__ = ["OffsetPrediction", "predicted_offset"]


class OffsetPrediction(NamedTuple):
    """The literal law's predicted final state (:func:`predicted_offset`)."""

    theta_error: float        #: predicted final hub error e∞ = θ_d − θ∞, rad
    integral: np.ndarray      #: predicted final integrals I∞ (one per mode), s
    Q: np.ndarray             #: the conserved quantity at the last layer entry (NaN: none, leaky/no integral)
    entry_time: float         #: time of the last entry into the layer, s


def predicted_offset(response, link, *, kp=5.0, lam=10.0, phi=0.1, ki=10.0, ks=4.0,
                     law="paper", reference=None) -> OffsetPrediction:
    """Final hub error of the hybrid loop with hub actuation, in closed form.

    Parameters
    ----------
    response : control.TimeResponseData
        A hybrid-loop step response (``simulate(hybrid_loop(link, smc=pi_smc(link,
        law=law)))``, or a :class:`flexctl.BatchResult` response) that ends
        inside the boundary layer. The integral is read from its states
        (``…integral_i``) when present, else recovered from ``u_f`` and
        ``sigma_1`` (one mode, ρ unclipped).
    link : FlexibleLink
        The model of the loop (its M, D, K).
    kp, lam, phi, ki, ks : float, optional
        K_P [1/s²] of the augmented PD and λ [1/s], Φ, K_I [1/s], K_s [N·m]
        of the sliding mode (the paper's defaults).
    law : {"paper", "paper-saturated", "zero-offset", "no-integral"}, optional
        ``"zero-offset"`` and ``"no-integral"`` have the single equilibrium
        e = 0 (returned with I∞ = 0).
    reference : float, optional
        Step height (to state the entry time only); default the response's input.

    Returns
    -------
    OffsetPrediction

    Raises
    ------
    ValueError
        For ``"sign"`` (no unique equilibrium), a response that ends outside
        the layer, or a response without the signals needed.

    Notes
    -----
    On the linear plant with torque at the hub the modal equations are
    M_δθ θ̈ + M_δδ δ̈ + D δ̇ + K δ = 0. Inside the layer İ = σ = (λδ + δ̇)/Φ, so

    .. math:: Q = M_{\\delta\\theta}\\dot\\theta + M_{\\delta\\delta}\\dot\\delta
              + (D - K/\\lambda)\\,\\delta + (K\\Phi/\\lambda)\\,I

    has Q̇ = −Kδ − (K/λ)δ̇ + (K/λ)(λδ + δ̇) = 0: it keeps its value from the
    last layer entry on. At rest (θ̇ = δ = δ̇ = 0) I∞ = (λ/Φ) K⁻¹ Q, so
    ρ∞ = K_I I∞ (clipped to ±1 for ``"paper-saturated"``), u_f∞ = −K_s Σ s_i ρ_i
    and the hub rests where the PD balances it, u_r = M_r K_P e∞ = −u_f∞:

    .. math:: e_\\infty = K_s \\sum_i s_i\\,\\rho_i(K_I I_{\\infty,i}) / (M_r K_P)

    (M_r = M_θθ(0)). With ρ clipped the offset is at most K_s/(M_r K_P) per mode.
    On the nonlinear plant the centrifugal term θ̇²Gδ makes Q drift slightly
    while the hub moves; the tests measure both.
    """
    check_response("response", response)
    law = check_choice("law", law, PI_LAWS)
    kp, lam, phi = check_positive("kp", kp), check_positive("lam", lam), check_positive("phi", phi)
    ki, ks = check_positive("ki", ki), check_positive("ks", ks)
    check_link(link)
    n = link.n_modes
    t = np.asarray(response.time, dtype=float)
    labels = list(response.output_labels)

    def out(name):
        if name not in labels:
            raise ValueError(f"response has no output {name!r} (needed by predicted_offset); its "
                             f"outputs are {labels}.")
        return np.asarray(response.outputs[labels.index(name)], dtype=float)

    d_l, dd_l = _mode_labels(n)
    sig = np.array([out(f"sigma_{i + 1}") for i in range(n)])
    inside = np.all(np.abs(sig) < 1.0, axis=0)
    if not inside[-1]:
        raise ValueError("The response ends outside the boundary layer (|sigma| >= 1 at the "
                         "final time): no final offset can be predicted from it.")
    outside = np.nonzero(~inside)[0]
    k0 = int(outside[-1] + 1) if outside.size else 0
    signs = coupling_signs(link).astype(float)
    if law in ("zero-offset", "no-integral"):
        return OffsetPrediction(0.0, np.zeros(n), np.full(n, np.nan), float(t[k0]))
    states = list(getattr(response, "state_labels", None) or [])
    idx = [next((j for j, s in enumerate(states) if s.endswith(f"integral_{i + 1}")), None)
           for i in range(n)]
    if all(j is not None for j in idx):
        X = np.asarray(response.states, dtype=float)
        I0 = np.array([X[j, k0] for j in idx])
    elif n == 1:
        # inside the layer u_f = -K_s s (sigma + K_I I) (unclipped)
        I0 = np.array([(-out("u_f")[k0] / (ks * signs[0]) - sig[0, k0]) / ki])
    else:
        raise ValueError("response has no integral states; with several modes they are needed "
                         "(simulate the python-control loop).")
    M, K, D = link.mass_matrix(), link.stiffness_matrix()[1:, 1:], link.damping_matrix()[1:, 1:]
    thd = out("theta_dot")[k0]
    d = np.array([out(s)[k0] for s in d_l])
    dd = np.array([out(s)[k0] for s in dd_l])
    Q = M[1:, 0] * thd + M[1:, 1:] @ dd + (D - K / lam) @ d + (K * phi / lam) @ I0
    I_inf = (lam / phi) * np.linalg.solve(K, Q)
    rho = ki * I_inf
    if law == "paper-saturated":
        rho = np.clip(rho, -1.0, 1.0)
    e_inf = ks * float(signs @ rho) / (float(M[0, 0]) * kp)
    return OffsetPrediction(e_inf, I_inf, Q, float(t[k0]))
