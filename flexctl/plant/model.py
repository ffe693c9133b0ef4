"""The flexible link: Lagrange–assumed-modes model and its IO systems.

Generalized coordinates q = (θ, δ_1..δ_n), deflection w(x,t) = Σ φ_i(x) δ_i(t),
equations of motion (paper eq. 10–11, GUIDE §1)

    M(δ) q̈ + c(q, q̇) + D q̇ + K q = [1, 0 … 0]ᵀ τ

with M(δ) = M₀ + (δᵀGδ) e₁e₁ᵀ, hub Coriolis term 2 θ̇ δᵀGδ̇ and modal
centrifugal term −θ̇² Gδ.

Signals (both :meth:`FlexibleLink.linear` and :meth:`FlexibleLink.nonlinear`)::

                 +-----------------------------+
      tau [N·m] →|  hub + beam + payload        |→ theta, theta_dot       [rad, rad/s]
                 |  states: theta, delta_i,     |→ w_tip, w_tip_dot       [m, m/s]
                 |  theta_dot, delta_i_dot      |→ y_tip, y_tip_dot       [m, m/s]
                 +-----------------------------+→ root_curvature [1/m], delta_i, delta_i_dot

``linear(outputs="states")`` outputs the state instead (C = I, named theta, delta_i, theta_dot,
delta_i_dot), for python-control's state-feedback tools (``create_statefbk_iosystem``).
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numpy as np
import scipy.linalg

from .._guards import check_finite_result
from .._lazy import control as ct
from .._ops import dot, mv, nonzero_columns
from .._pickling import callback, picklable
from .._validate import (
    check_bool,
    check_choice,
    check_finite_array,
    check_int,
    check_name,
    is_complex,
    show,
)
from ..guards import check_param_keys
from ..plant.beam import ModeShapes
from ..plant.params import TABLE1, LinkParams
from ..vocabulary import ACTUATIONS, LINK_OUTPUTS, MAX_MODES, PAYLOADS, SHAPES

__all__ = ["FlexibleLink", "paper_link", "check_link", "cached_link", "default_link", "SHAPES", "PAYLOADS",
           "ACTUATIONS", "PARAM_PREFIX",
           "LinkArrays", "modal_force_labels",
           "link_state_derivative", "link_plan", "link_output", "rigid_inertia", "hub_coriolis",
           "stack_link_arrays", "FlexibleLinkStack", "InputLabels"]


#: Prefix of the link's keys in a python-control ``params`` dict (the
#: namespace is flat across an interconnect, so the prefix keeps the link's
#: keys apart from controller parameters).
PARAM_PREFIX = "link_"
_FIELDS = ("length", "rho", "EI", "hub_inertia", "hub_mass", "payload_mass",
           "payload_inertia", "damping")
_PARAM_KEYS = tuple(PARAM_PREFIX + f for f in _FIELDS)


class LinkArrays(NamedTuple):
    """The arrays of the equations of motion, in the state-first convention.

    Vectors are (n, *batch) and matrices (rows, cols, *batch) (see
    :mod:`flexctl._ops`); for one model the batch axes are absent, for a
    batch sharing one model they are singletons, for a batch of different
    models (:func:`stack_link_arrays`) they hold one entry per element.

    Attributes
    ----------
    n_modes : int
        Number of assumed modes n (nq = n + 1 coordinates).
    Al : ndarray, (nq, 2 nq)
        [−M₀⁻¹K, −M₀⁻¹D]: the linear accelerations per state (the lower
        block rows of the linear model's A).
    u : ndarray, (nq,)
        M₀⁻¹e₁, the accelerations per unit hub torque [1/(kg·m²)].
    u00 : float
        u[0].
    M0invT : ndarray, (nq, nq)
        (M₀⁻¹)ᵀ (M₀⁻¹ up to rounding).
    G : ndarray, (n, n)
        Centrifugal matrix, M_θθ(δ) = M_θθ(0) + δᵀGδ.
    m00 : float
        M_θθ(0) [kg·m²].
    C : ndarray, (ny, 2 nq)
        Output map of :attr:`FlexibleLink.output_labels`.
    """

    n_modes: int
    Al: np.ndarray
    u: np.ndarray
    u00: float
    M0invT: np.ndarray
    G: np.ndarray
    m00: float
    C: np.ndarray

    def with_batch_axes(self, nb: int) -> LinkArrays:
        """The same arrays with ``nb`` trailing singleton axes on the vectors (shared by a batch)."""
        if nb == 0:
            return self
        return self._replace(u=self.u.reshape(self.u.shape + (1,) * nb))


def stack_link_arrays(arrays, index=None) -> LinkArrays:
    """One :class:`LinkArrays` for a batch whose element b uses ``arrays[index[b]]``.

    Parameters
    ----------
    arrays : sequence of LinkArrays
        Distinct models (same ``n_modes``), each from ``FlexibleLink.arrays``.
    index : array_like of int, shape (B,), optional
        Model of each batch element; default ``range(len(arrays))``.

    Returns
    -------
    LinkArrays
        With one model: its matrices (shared, 2-D) and vectors (n, 1).
        Otherwise matrices (r, c, B), vectors (n, B), scalars (B,).
    """
    arrays = list(arrays)
    if not arrays:
        raise ValueError("arrays must hold at least one model.")
    if len({a.n_modes for a in arrays}) != 1:
        raise ValueError("all models of a batch must have the same number of modes, got "
                         f"{sorted({a.n_modes for a in arrays})}.")
    if len(arrays) == 1:
        return arrays[0].with_batch_axes(1)
    idx = np.arange(len(arrays)) if index is None else np.asarray(index, dtype=int)

    def pick(name):
        return np.stack([np.asarray(getattr(a, name), dtype=float) for a in arrays], axis=-1)[..., idx]

    return LinkArrays(arrays[0].n_modes, pick("Al"), pick("u"), pick("u00"),
                      pick("M0invT"), pick("G"), pick("m00"), pick("C"))


def modal_force_labels(n_modes: int) -> list[str]:
    """Names of the generalized modal forces of ``actuation="modal"``: f_delta_1..n."""
    return [f"f_delta_{i + 1}" for i in range(n_modes)]


def link_state_derivative(x, tau, m: LinkArrays, nonlinear: bool = True, force=None, out=None, *,
                          plan=None):
    """ẋ of the link for x = (q, q̇) and hub torque τ: the one right-hand side of the model.

    Parameters
    ----------
    x : ndarray, shape (2(n+1), *batch)
        State (θ [rad], δ, θ̇ [rad/s], δ̇), state-first (see :mod:`flexctl._ops`).
    tau : float or ndarray, shape (*batch)
        Hub torque, N·m.
    m : LinkArrays
        The model (``FlexibleLink.arrays``) or a stacked batch of models
        (:func:`stack_link_arrays`).
    nonlinear : bool, optional
        Include the δ-dependent inertia, Coriolis and centrifugal terms.
    force : ndarray, shape (n, *batch), optional
        Generalized forces f on the modal equations (``actuation="modal"``,
        not physically realizable with a hub motor); None: none.
    out : ndarray, optional
        Where ẋ goes (C-contiguous float, the shape of ``x``, not ``x`` itself): the
        accelerations are accumulated in its rows, so that a caller stepping many times
        (the batch engines) allocates no result. The same operations in the same order:
        the values equal those without ``out``.
    plan : dict, optional
        :func:`link_plan` of ``m`` (the non-zero columns of its per-element
        matrices): the products then skip exact zeros (same result).

    Returns
    -------
    ndarray, shape (2(n+1), *batch)
        ẋ (``out`` when given).

    Notes
    -----
    q̈ = −M₀⁻¹K q − M₀⁻¹D q̇ + M₀⁻¹e₁ τ (+ M₀⁻¹[0; f]) (the linear model) plus, when
    ``nonlinear``, the configuration-dependent part: with g = δᵀGδ the
    inertia is M(δ) = M₀ + g e₁e₁ᵀ, the hub gets −2θ̇ δᵀGδ̇ and the modes
    +θ̇² Gδ, and M(δ)⁻¹ = M₀⁻¹ − g u uᵀ/(1 + g u₀) with u = M₀⁻¹e₁
    (Sherman–Morrison: exact, no per-step factorization).
    Used by :meth:`FlexibleLink.state_derivative` (hence the IO systems and
    the sampled plants) and by :func:`flexctl.simulate_batch`.
    """
    nq = m.n_modes + 1
    q, qd = x[:nq], x[nq:]
    cols = plan.get if plan is not None else {}.get
    if out is None:
        acc = mv(m.Al, x, cols=cols("Al")) + m.u * tau      # the batch shape of x, m and tau
    else:                                                   # in place: the same operations, in order
        acc = mv(m.Al, x, out=out[nq:], cols=cols("Al"))
        acc += m.u * tau
    if force is not None:
        acc += mv(m.M0invT[:, 1:], force, cols=cols("M0invT_f"))
    if nonlinear:
        d, thd, dd = q[1:], qd[0], qd[1:]
        Gd = mv(m.G, d, cols=cols("G"))
        g = dot(Gd, d)
        c = np.empty(acc.shape)
        c[0] = -2.0 * thd * dot(Gd, dd)
        c[1:] = (thd * thd) * Gd
        acc += mv(m.M0invT, c, cols=cols("M0invT"))             # a0 = acc + M0⁻¹ c
        coef = g * acc[0] / (1.0 + g * m.u00)
        acc -= coef * m.u
    if out is not None:                                     # acc is out[nq:]
        out[:nq] = qd
        return out
    xdot = np.empty((2 * nq,) + acc.shape[1:])
    xdot[:nq] = qd
    xdot[nq:] = acc
    return xdot


def link_plan(m: LinkArrays) -> dict | None:
    """The non-zero columns of the per-element matrices of ``m`` (None: shared matrices, nothing to skip).

    The ``plan`` of :func:`link_state_derivative`, computed once per batch chunk: with
    stacked models the products skip the zero columns (the θ and θ̇ columns of
    [−M₀⁻¹K, −M₀⁻¹D] when the hub has no stiffness and no damping).
    """
    if np.ndim(m.Al) == 2:
        return None
    return {"Al": nonzero_columns(m.Al), "G": nonzero_columns(m.G), "M0invT": nonzero_columns(m.M0invT),
            "M0invT_f": nonzero_columns(m.M0invT[:, 1:])}


def link_output(x, m: LinkArrays):
    """Outputs (:attr:`FlexibleLink.output_labels`) at states x (2(n+1), *batch), state-first."""
    return mv(m.C, x)


def _link_update(link, fixed, modal, t, x, u, params):
    """``updfcn`` of :meth:`FlexibleLink.nonlinear`: ẋ of the model for ``params``."""
    model = link if fixed else link._model_for(params)     # paper_link(): params ignored
    return model.state_derivative(x, u[0], force=u[1:] if modal else None)


def _link_outputs(link, fixed, t, x, u, params):
    """``outfcn`` of :meth:`FlexibleLink.nonlinear`: the output map (φ(L), φ''(0), L) of the model."""
    model = link if fixed else link._model_for(params)
    return link_output(x, model._arrays)


def _check_link_keys(link, params, strict):
    """Raise ``ValueError`` for a params key meant for the link that it does not have.

    ``strict``: every key must be one of the link's (``nonlinear(params=...)``). Otherwise (the
    merged params python-control passes at run time, shared by every block of an
    interconnection) only the certain mistakes: a LinkParams field without the prefix
    (``EI``) and an unknown ``link_*`` key.
    """
    accepted = () if link._printed else _PARAM_KEYS
    what = (f"the nonlinear link {link.name!r}" if not link._printed
            else f"paper_link() (system {link.name!r})")
    if not strict:
        params = [k for k in params if isinstance(k, str) and k not in accepted
                  and (k in _FIELDS or k.startswith(PARAM_PREFIX))]
        if not params:
            return
    check_param_keys(params, accepted, what, "its printed matrices are fixed; use "
                     "FlexibleLink(LinkParams(...), payload='paper') for a model whose parameters change")


def rigid_inertia(m00, G, delta, cols=None):
    """Hub-row inertia M_θθ(δ) = M_θθ(0) + δᵀGδ, kg·m²; δ state-first (n, *batch).

    ``cols``: the non-zero columns of a per-element G (:func:`flexctl._ops.nonzero_columns`).
    """
    return m00 + dot(delta, mv(G, delta, cols=cols))


def hub_coriolis(G, delta, delta_dot, theta_dot, cols=None):
    """Hub-equation Coriolis torque 2 θ̇ δᵀGδ̇, N·m; δ, δ̇ state-first (n, *batch).

    ``cols`` as in :func:`rigid_inertia`.
    """
    return 2.0 * theta_dot * dot(delta, mv(G, delta_dot, cols=cols))


class InputLabels(list):
    """:attr:`FlexibleLink.input_labels`: the list ``["tau"]``, callable for an actuation reading.

    ``link.input_labels`` is the hub input, as the :class:`~flexctl.plant.base.Plant` protocol
    and python-control's systems have it; ``link.input_labels(actuation)`` (the method of
    before) gives the inputs of :meth:`FlexibleLink.linear` for ``actuation``: ``["tau"]``
    (``"hub"``) or ``["tau", "f_delta_1", …]`` (``"modal"``).
    """

    def __init__(self, n_modes: int):
        super().__init__(["tau"])
        self.n_modes = n_modes

    def __call__(self, actuation: str = "hub") -> list[str]:
        actuation = check_choice("actuation", actuation, ACTUATIONS)
        return ["tau"] + (modal_force_labels(self.n_modes) if actuation == "modal" else [])


class FlexibleLinkStack:
    """A batch of :class:`FlexibleLink` plants (:class:`flexctl.plant.base.PlantStack`).

    Made by :meth:`FlexibleLink.stack` (or :func:`flexctl.stack_plants`): the distinct models'
    arrays stacked once (:func:`stack_link_arrays`), so that :meth:`rhs` is one call of
    :func:`link_state_derivative` (nonlinear) for the whole batch.

    Attributes
    ----------
    plants : tuple of FlexibleLink
        The plant of each run.
    size : int
        Number of runs B.
    arrays : LinkArrays
        The stacked arrays (state-first batch axes) the engines use.
    """

    def __init__(self, plants):
        self.plants = tuple(plants)
        self.size = len(self.plants)
        first = self.plants[0]
        self.state_labels = first.state_labels
        self.input_labels = list(first.input_labels)
        self.output_labels = first.output_labels
        self.n_states = first.n_states
        distinct, seen, index = [], {}, []
        for p in self.plants:                  # runs sharing a model share its arrays
            j = seen.setdefault(id(p), len(distinct))
            if j == len(distinct):
                distinct.append(p)
            index.append(j)
        self.arrays = stack_link_arrays([p.arrays for p in distinct],
                                        index if len(distinct) > 1 else None)
        self._plan = link_plan(self.arrays)

    def _check(self, name, a, last):
        if not (type(a) is np.ndarray and a.shape == (self.size, last)):
            a = _signal_array(name, a, last)
            if a.shape != (self.size, last):
                raise ValueError(f"{name} must have shape ({self.size}, {last}) (one row per run), got "
                                 f"shape {a.shape}.")
        return a

    def rhs(self, x, u, out=None):
        """ẋ of every run (nonlinear model): ``x`` (B, 2(n+1)), ``u`` (B, 1) hub torques → (B, 2(n+1)).

        ``out`` (B, 2(n+1)): where ẋ goes. Non-finite values are not checked here (the
        engines check divergence).
        """
        x = self._check("x", x, self.n_states)
        u = self._check("u", u, 1)
        xdot = link_state_derivative(x.T, u[:, 0], self.arrays, True, plan=self._plan)
        if out is None:
            return xdot.T
        if not (type(out) is np.ndarray and out.shape == x.shape):
            from .base import check_out

            check_out(out, x.shape)
        out[...] = xdot.T
        return out

    def output(self, x, u=None):
        """Outputs of every run: ``x`` (B, 2(n+1)) → (B, p)."""
        x = self._check("x", x, self.n_states)
        return link_output(x.T, self.arrays).T


class FlexibleLink:
    """Single flexible link modelled with Lagrange and assumed modes.

    Parameters
    ----------
    params : LinkParams
        Physical parameters (SI units), e.g. :data:`flexctl.TABLE1`.
    n_modes : int, optional
        Number of assumed modes n, 1 to ``flexctl.MAX_MODES`` (30).
    shapes : {"clamped-mass", "clamped-free"}, optional
        Shape-function family. ``"clamped-mass"`` takes β, σ from the tip
        boundary conditions of the payload as the payload model sees it (m_p
        and J_p for ``"consistent"``, m_p alone for ``"paper"``);
        ``"clamped-free"`` ignores the payload. Shapes satisfy ∫₀ᴸ φ_i² dx = 1.
    payload : {"consistent", "paper"}, optional
        ``"consistent"``: the full payload kinetic energy
        ½ m_p [(Lθ̇ + ẇ_L)² + w_L²θ̇²] + ½ J_p (θ̇ + ẇ'_L)².
        ``"paper"``: the paper's T_p = ½ m_p ẇ_L² + ½ J_p θ̇² (no m_p L φ_i(L)
        coupling), its J_p being the payload's rigid inertia about the hub,
        m_p L² + ``payload_inertia`` (Table 1 prints m_p L² = 0.067).
    name : str, optional
        Name of the IO systems made by :meth:`linear` and :meth:`nonlinear`.

    Notes
    -----
    Consistent model (GUIDE §1):
    M_θθ = J_h + ρL³/3 + m_p L² + J_p, M_θi = ρ∫xφ_i + m_p L φ_i(L) + J_p φ'_i(L),
    M_ij = ρ∫φ_iφ_j + m_p φ_i(L)φ_j(L) + J_p φ'_i(L)φ'_j(L), K_ij = EI∫φ''_iφ''_j,
    G = ρ∫φφᵀ + m_p φ_L φ_Lᵀ. Paper model: M_θθ = J_h + ρL³/3 + m_p L² + J_p,
    M_θi = ρ∫xφ_i, M_ij = ρ∫φ_iφ_j + m_p φ_i(L)φ_j(L), G = ρ∫φφᵀ.
    D = diag(0, d, …, d). Assumed-mode frequencies are Rayleigh–Ritz upper
    bounds of :func:`flexctl.exact_frequencies`.

    Examples
    --------
    >>> from flexctl import TABLE1, FlexibleLink
    >>> link = FlexibleLink(TABLE1, n_modes=2)
    >>> sys = link.linear()
    >>> sys.input_labels
    ['tau']
    """

    #: Registry name (:data:`flexctl.vocabulary.PLANT_KINDS`).
    kind = "flexible-link"

    def __init__(self, params: LinkParams = TABLE1, n_modes: int = 1, shapes: str = "clamped-mass",
                 payload: str = "consistent", name: str = "link"):
        if not isinstance(params, LinkParams):
            raise TypeError(f"params must be a LinkParams, got {type(params).__name__}.")
        self.params = params
        self.n_modes = check_int("n_modes", n_modes, 1, MAX_MODES)
        self.shapes = check_choice("shapes", shapes, SHAPES)
        self.payload = check_choice("payload", payload, PAYLOADS)
        self.name = check_name("name", name)
        p = params
        if shapes == "clamped-free":
            tip_m, tip_j = 0.0, 0.0
        elif payload == "consistent":
            tip_m, tip_j = p.payload_mass, p.payload_inertia
        else:
            tip_m, tip_j = p.payload_mass, 0.0
        self.mode_shapes = ModeShapes(p.length, p.rho, self.n_modes, tip_m, tip_j)
        try:
            self._build_matrices()
        except np.linalg.LinAlgError:
            _model_error(self, "the mass matrix M is singular")
        check_model(self)

    # ------------------------------------------------------------------ math
    def _build_matrices(self):
        p, s, n = self.params, self.mode_shapes, self.n_modes
        L = p.length
        phi_L = s(L, 0)[:, 0]
        dphi_L = s(L, 1)[:, 0]
        x_phi = s.integral(lambda x: x * s(x, 0))
        phi_phi = s.integral(lambda x: s(x, 0)[:, None, :] * s(x, 0)[None, :, :])
        dd = s.integral(lambda x: s(x, 2)[:, None, :] * s(x, 2)[None, :, :])
        M = np.zeros((n + 1, n + 1))
        if self.payload == "consistent":
            M[0, 0] = p.hub_inertia + p.rho * L**3 / 3 + p.payload_mass * L**2 + p.payload_inertia
            m_tf = p.rho * x_phi + p.payload_mass * L * phi_L + p.payload_inertia * dphi_L
            M_ff = (p.rho * phi_phi + p.payload_mass * np.outer(phi_L, phi_L)
                    + p.payload_inertia * np.outer(dphi_L, dphi_L))
            G = p.rho * phi_phi + p.payload_mass * np.outer(phi_L, phi_L)
        else:
            # The paper's J_p is the payload's rigid inertia about the hub: m_p L² (+ its own).
            M[0, 0] = p.hub_inertia + p.rho * L**3 / 3 + p.payload_mass * L**2 + p.payload_inertia
            m_tf = p.rho * x_phi
            M_ff = p.rho * phi_phi + p.payload_mass * np.outer(phi_L, phi_L)
            G = p.rho * phi_phi
        M[0, 1:] = M[1:, 0] = m_tf
        M[1:, 1:] = M_ff
        K = np.zeros((n + 1, n + 1))
        K[1:, 1:] = p.EI * dd
        D = np.zeros((n + 1, n + 1))
        D[1:, 1:] = p.damping * np.eye(n)
        self._printed = False        # paper_link() sets it (the printed matrices)
        self._set_matrices(M, D, K, G, phi_L, dphi_L, s(0.0, 2)[:, 0])

    def _set_matrices(self, M, D, K, G, phi_L, dphi_L, ddphi_0):
        sym = lambda A: 0.5 * (A + A.T)  # noqa: E731 - remove quadrature asymmetry
        self._M0, self._D, self._K, self._G = sym(M), sym(D), sym(K), sym(G)
        self.phi_tip = np.asarray(phi_L, dtype=float)
        self.dphi_tip = np.asarray(dphi_L, dtype=float)
        self.ddphi_root = np.asarray(ddphi_0, dtype=float)
        n = self.n_modes
        # Sherman–Morrison pieces for M(δ)⁻¹ = (M₀ + g e₁e₁ᵀ)⁻¹.
        self._M0inv = np.linalg.inv(self._M0)
        self._u = self._M0inv[:, 0].copy()
        self._u00 = float(self._u[0])
        nq0 = n + 1
        self._A = np.zeros((2 * nq0, 2 * nq0))
        self._A[:nq0, nq0:] = np.eye(nq0)
        self._A[nq0:, :nq0] = -self._M0inv @ self._K
        self._A[nq0:, nq0:] = -self._M0inv @ self._D
        self._Bv = np.zeros(2 * nq0)
        self._Bv[nq0:] = self._u
        # Output matrix over the state x = (q, q̇).
        L = self.params.length
        nq = n + 1
        C = np.zeros((len(self.output_labels), 2 * nq))
        C[0, 0] = 1.0
        C[1, nq] = 1.0
        C[2, 1:nq] = self.phi_tip
        C[3, nq + 1:] = self.phi_tip
        C[4, 0], C[4, 1:nq] = L, self.phi_tip
        C[5, nq], C[5, nq + 1:] = L, self.phi_tip
        C[6, 1:nq] = self.ddphi_root
        for i in range(n):
            C[7 + i, 1 + i] = 1.0
            C[7 + n + i, nq + 1 + i] = 1.0
        self._C = C
        self._arrays = LinkArrays(n, self._A[nq:].copy(), self._u.copy(),
                                  self._u00, self._M0inv.T.copy(), self._G, float(self._M0[0, 0]), C)
        self._model_cache = {}
        self._param_keys = _PARAM_KEYS
        self._key = tuple(getattr(self.params, f) for f in _FIELDS)

    @property
    def is_printed(self) -> bool:
        """True for :func:`paper_link` (the paper's printed matrices, which ``params`` cannot change)."""
        return self._printed

    @property
    def state_labels(self) -> list[str]:
        """State names: theta, delta_1..n, theta_dot, delta_1_dot..n."""
        d = [f"delta_{i + 1}" for i in range(self.n_modes)]
        return ["theta", *d, "theta_dot", *[f"{s}_dot" for s in d]]

    @property
    def output_labels(self) -> list[str]:
        """Output names, units: rad, rad/s, m, m/s, m, m/s, 1/m, modal, modal/s."""
        d = [f"delta_{i + 1}" for i in range(self.n_modes)]
        return ["theta", "theta_dot", "w_tip", "w_tip_dot", "y_tip", "y_tip_dot",
                "root_curvature", *d, *[f"{s}_dot" for s in d]]

    def mass_matrix(self, delta=None) -> np.ndarray:
        """Inertia matrix M(δ), (n+1)×(n+1), kg·m² (hub row) — δ = 0 when None."""
        M = self._M0.copy()
        if delta is not None:
            d = self._check_delta(delta)
            M[0, 0] += d @ self._G @ d
            check_finite_result(M, "The mass matrix entries", "delta")
        return M

    def stiffness_matrix(self) -> np.ndarray:
        """Stiffness matrix K, (n+1)×(n+1); the hub row and column are zero."""
        return self._K.copy()

    def damping_matrix(self) -> np.ndarray:
        """Damping matrix D = diag(0, d·I_n)."""
        return self._D.copy()

    def centrifugal_matrix(self) -> np.ndarray:
        """G (n×n): M_θθ(δ) = M_θθ(0) + δᵀGδ."""
        return self._G.copy()

    def frequencies(self) -> np.ndarray:
        """Flexible natural frequencies of the linear (undamped) model, rad/s, ascending."""
        w2 = scipy.linalg.eigh(self._K, self._M0, eigvals_only=True)
        return np.sqrt(np.clip(np.sort(w2)[1:], 0.0, None))

    def shape(self, x, derivative: int = 0) -> np.ndarray:
        """Shape functions φ_i⁽ᵏ⁾(x), array (n_modes, len(x)); x in m on [0, L]."""
        return self.mode_shapes(x, derivative)

    @property
    def arrays(self) -> LinkArrays:
        """The model's arrays for :func:`link_state_derivative` and the batch simulator."""
        return self._arrays

    def rigid_inertia(self, delta=None):
        """Hub-row inertia M_θθ(δ) = M_θθ(0) + δᵀGδ, kg·m² (vectorized over δ[..., n]).

        Called on every right-hand side of a simulation (the augmented PD): a
        float ndarray of n entries takes a fast path; a non-finite result
        (non-finite or overflowing δ) is a ``ValueError`` naming ``delta``.
        """
        if delta is None:
            return float(self._M0[0, 0])
        n = self.n_modes
        if type(delta) is np.ndarray and delta.dtype == np.float64 and delta.shape == (n,):
            r = rigid_inertia(self._M0[0, 0], self._G, delta)
            if not math.isfinite(r):
                _finite_signal("delta", delta)
                check_finite_result(r, "The rigid inertia", "delta")
            return r
        d = _signal_array("delta", delta, n)
        _finite_signal("delta", d)
        if d.ndim > 1:
            d = np.moveaxis(d, -1, 0)
        return check_finite_result(rigid_inertia(self._M0[0, 0], self._G, d), "The rigid inertia",
                                   "delta")

    def hub_coriolis(self, delta, delta_dot, theta_dot):
        """Hub-equation Coriolis torque 2 θ̇ δᵀGδ̇, N·m (vectorized over δ[..., n]).

        Shapes and finiteness are checked, with a fast path as in :meth:`rigid_inertia`.
        """
        n = self.n_modes
        if (type(delta) is np.ndarray and type(delta_dot) is np.ndarray and delta.dtype == np.float64
                and delta_dot.dtype == np.float64 and delta.shape == (n,) and delta_dot.shape == (n,)
                and isinstance(theta_dot, (float, np.floating))):
            r = hub_coriolis(self._G, delta, delta_dot, np.asarray(theta_dot))
            if not math.isfinite(r):
                for nm, v in (("delta", delta), ("delta_dot", delta_dot), ("theta_dot", theta_dot)):
                    _finite_signal(nm, v)
                check_finite_result(r, "The Coriolis torque", "delta, delta_dot or theta_dot")
            return r
        d = _signal_array("delta", delta, n)
        dd = _signal_array("delta_dot", delta_dot, n)
        thd = _signal_array("theta_dot", theta_dot, None)
        for nm, v in (("delta", d), ("delta_dot", dd), ("theta_dot", thd)):
            _finite_signal(nm, v)
        if d.shape != dd.shape:
            raise ValueError(f"delta and delta_dot must have the same shape, got {d.shape} and "
                             f"{dd.shape}.")
        try:
            np.broadcast_shapes(d.shape[:-1], thd.shape)
        except ValueError:
            raise ValueError(f"theta_dot of shape {thd.shape} does not broadcast with delta of shape "
                             f"{d.shape} (one value per delta[..., :]).") from None
        if d.ndim > 1 or dd.ndim > 1:
            d, dd = np.moveaxis(np.atleast_1d(d), -1, 0), np.moveaxis(np.atleast_1d(dd), -1, 0)
        return check_finite_result(hub_coriolis(self._G, d, dd, thd), "The Coriolis torque",
                                   "delta, delta_dot or theta_dot")

    def accelerations(self, q, qd, tau, nonlinear: bool = True) -> np.ndarray:
        """Generalized accelerations q̈ from the equations of motion.

        Parameters
        ----------
        q, qd : array_like, shape (..., n+1)
            Coordinates (θ [rad], δ) and their rates; leading axes batch.
        tau : array_like, shape (...)
            Hub torque, N·m.
        nonlinear : bool, optional
            Include δ-dependent inertia, Coriolis and centrifugal terms.

        Returns
        -------
        numpy.ndarray, shape (..., n+1)
        """
        nq = self.n_modes + 1
        q = check_finite_array("q", q)
        qd = check_finite_array("qd", qd)
        for nm, a in (("q", q), ("qd", qd)):
            if a.ndim == 0 or a.shape[-1] != nq:
                raise ValueError(f"{nm} must have shape (..., {nq}) (theta and {self.n_modes} modal "
                                 f"coordinates), got shape {a.shape}.")
        if q.shape != qd.shape:
            raise ValueError(f"q and qd must have the same shape, got {q.shape} and {qd.shape}.")
        tau = check_finite_array("tau", tau)
        nonlinear = check_bool("nonlinear", nonlinear)
        x = np.concatenate([q, qd], axis=-1)
        try:
            shape = np.broadcast_shapes(x.shape[:-1], tau.shape)
        except ValueError:
            raise ValueError(f"tau of shape {tau.shape} does not broadcast with q of shape {q.shape} "
                             f"(one torque per q[..., :]).") from None
        xs = np.moveaxis(np.broadcast_to(x, shape + x.shape[-1:]), -1, 0)
        m = self._arrays.with_batch_axes(len(shape))
        with np.errstate(all="ignore"):
            xdot = link_state_derivative(xs, np.broadcast_to(tau, shape), m, nonlinear)
        acc = np.moveaxis(xdot, 0, -1)[..., nq:]
        return check_finite_result(acc, "The accelerations", "q, qd or tau")

    def state_derivative(self, x, tau, nonlinear: bool = True, force=None) -> np.ndarray:
        """ẋ for x = (q, q̇) (..., 2(n+1)) and torque τ (...): the one RHS of the model.

        ``force`` (n,) or (..., n): generalized modal forces (``actuation="modal"``).

        Used by :meth:`nonlinear`, :meth:`accelerations` and the sampled
        plants; leading axes of ``x`` and ``tau`` batch. It calls
        :func:`link_state_derivative` (the formula, in Notes there), which
        :func:`flexctl.simulate_batch` calls too, with the model's arrays.
        """
        N = 2 * (self.n_modes + 1)
        if not (type(x) is np.ndarray and x.dtype == np.float64):
            x = _signal_array("x", x, N)
        tau = np.asarray(tau, dtype=float) if isinstance(tau, (float, np.floating)) else \
            _signal_array("tau", tau, None)
        f = None if force is None else _signal_array("force", force, self.n_modes)
        if x.ndim == 1 and tau.ndim == 0 and x.shape[0] == N and (f is None or f.ndim == 1):
            # The right-hand side of every simulation: one dot product guards it (NaN or inf in
            # x, tau or force make ẋ non-finite; then the inputs are checked to name the culprit).
            xdot = link_state_derivative(x, tau, self._arrays, nonlinear, f)
            if not math.isfinite(xdot.dot(xdot)):
                _finite_signal("x", x)
                _finite_signal("tau", tau)
                if f is not None:
                    _finite_signal("force", f)
                check_finite_result(xdot, "The state derivatives", "x, tau or force")
            return xdot
        if x.ndim == 0 or x.shape[-1] != N:
            raise ValueError(f"x must have shape (..., {N}) (the states {self.state_labels}), got "
                             f"shape {x.shape}.")
        _finite_signal("x", x)
        _finite_signal("tau", tau)
        if f is not None:
            _finite_signal("force", f)
        try:
            shape = np.broadcast_shapes(x.shape[:-1], tau.shape, () if f is None else f.shape[:-1])
        except ValueError:
            raise ValueError(f"tau of shape {tau.shape} (or force) does not broadcast with x of shape "
                             f"{x.shape} (one torque per state x[..., :]).") from None
        xs = np.moveaxis(np.broadcast_to(x, shape + x.shape[-1:]), -1, 0)
        fs = None if f is None else np.moveaxis(np.broadcast_to(f, shape + f.shape[-1:]), -1, 0)
        m = self._arrays.with_batch_axes(len(shape))
        xdot = np.moveaxis(link_state_derivative(xs, np.broadcast_to(tau, shape), m, nonlinear, fs),
                           0, -1)
        return check_finite_result(xdot, "The state derivatives", "x, tau or force")

    def energy(self, x) -> np.ndarray:
        """Total mechanical energy T + V, J, at states x (..., 2(n+1)) (nonlinear model)."""
        x = self._check_state(x)
        nq = self.n_modes + 1
        q, qd = x[..., :nq], x[..., nq:]
        d = q[..., 1:]
        g = np.einsum("...i,ij,...j->...", d, self._G, d)
        T = 0.5 * np.einsum("...i,ij,...j->...", qd, self._M0, qd) + 0.5 * g * qd[..., 0] ** 2
        V = 0.5 * np.einsum("...i,ij,...j->...", q, self._K, q)
        return check_finite_result(T + V, "The energy", "x")

    def output(self, x, u=None) -> np.ndarray:
        """Outputs (see :attr:`output_labels`) at states x (..., 2(n+1)); ``u`` unused (no feedthrough)."""
        x = self._check_state(x)
        if x.ndim == 1:
            return check_finite_result(link_output(x, self._arrays), "The outputs", "x")
        y = np.moveaxis(link_output(np.moveaxis(x, -1, 0), self._arrays), 0, -1)
        return check_finite_result(y, "The outputs", "x")

    # ------------------------------------------- the Plant protocol (flexctl.plant.base)
    @property
    def n_states(self) -> int:
        """Number of states 2(n+1)."""
        return 2 * (self.n_modes + 1)

    def rhs(self, x, u, out=None) -> np.ndarray:
        """ẋ of the nonlinear model for x (2(n+1),) or (B, 2(n+1)) and u = (τ,) (1,) or (B, 1).

        The :class:`~flexctl.plant.base.Plant` form of :meth:`state_derivative` (hub torque τ in
        N·m as the one input of :attr:`input_labels`); ``out``: where ẋ goes (the result's shape).
        """
        if not (type(u) is np.ndarray and u.dtype == np.float64 and u.ndim in (1, 2)
                and u.shape[-1] == 1):
            u = _signal_array("u", u, 1)
            if u.ndim > 2:
                raise ValueError(f"u must have shape (1,) or (B, 1) (the input tau), got shape {u.shape}.")
        xdot = self.state_derivative(x, u[..., 0])
        if out is None:
            return xdot
        from .base import check_out

        check_out(out, xdot.shape)
        out[...] = xdot
        return out

    def with_params(self, params) -> FlexibleLink:
        """This link with the ``link_<field>`` values of ``params`` changed (:meth:`system_params`).

        Same modes, shapes, payload model and name; built once per parameter set (the package's
        bounded model cache, :func:`cached_link`, for the default name ``"link"``).

        Raises
        ------
        TypeError
            If ``params`` is not a dict.
        ValueError
            For a key that is not ``link_<field>`` of :class:`LinkParams` (the accepted keys are
            listed), a value :class:`LinkParams` rejects, or any key for :func:`paper_link`
            (its printed matrices are fixed).
        """
        if not hasattr(params, "keys"):
            raise TypeError(f"params must be a dict of parameter name to value, got "
                            f"{type(params).__name__}.")
        if self._printed and len(params):
            raise ValueError(f"params {sorted(params)}: paper_link()'s printed matrices are fixed; use "
                             "FlexibleLink(LinkParams(...), payload='paper') for a model whose "
                             "parameters change.")
        unknown = [k for k in params if k not in _PARAM_KEYS]
        if unknown:
            raise ValueError(f"params {unknown} are not parameters of the link; accepted keys are "
                             f"{list(_PARAM_KEYS)}.")
        try:
            p = self.params.replace(**{k[len(PARAM_PREFIX):]: v for k, v in params.items()})
            if p == self.params:
                return self
            if self.name == "link":
                return cached_link(p, self.n_modes, self.shapes, self.payload)
            return FlexibleLink(p, self.n_modes, self.shapes, self.payload, self.name)
        except (TypeError, ValueError) as exc:
            raise type(exc)(f"params {sorted(params)}: {exc}") from None

    @classmethod
    def stack(cls, plants) -> FlexibleLinkStack:
        """A :class:`FlexibleLinkStack`: run b of a batch uses ``plants[b]`` (:func:`flexctl.stack_plants`).

        The links must have the same number of modes.
        """
        from .base import check_plants

        return FlexibleLinkStack(check_plants(plants, cls))

    def _check_delta(self, delta):
        d = check_finite_array("delta", delta).reshape(-1)
        if d.shape != (self.n_modes,):
            raise ValueError(f"delta must have {self.n_modes} entries (one per mode), got {d.size}.")
        return d

    def _check_state(self, x):
        x = check_finite_array("x", x)
        N = 2 * (self.n_modes + 1)
        if x.ndim == 0 or x.shape[-1] != N:
            raise ValueError(f"x must have shape (..., {N}) (the states {self.state_labels}), got "
                             f"shape {x.shape}.")
        return x

    # --------------------------------------------------------- IO systems
    def system_params(self) -> dict:
        """Params dict carried by :meth:`nonlinear`: LinkParams fields prefixed ``link_``."""
        return {PARAM_PREFIX + f: getattr(self.params, f) for f in _FIELDS}

    def _model_for(self, params):
        """The model for a python-control params dict (rebuilt when link_* keys change)."""
        if len(params) != len(self._param_keys):
            _check_link_keys(self, params, strict=False)
        key = tuple([params.get(k, v) for k, v in zip(self._param_keys, self._key, strict=True)])
        if key == self._key:
            return self
        model = self._model_cache.get(key)
        if model is None:
            model = FlexibleLink(LinkParams(*key), self.n_modes, self.shapes, self.payload, self.name)
            self._model_cache[key] = model
        return model


    @property
    def input_labels(self) -> InputLabels:
        """Input names ``["tau"]``; ``input_labels(actuation)``: ``["tau", "f_delta_1", …]`` (modal)."""
        return InputLabels(self.n_modes)

    def linear(self, name: str | None = None, actuation: str = "hub",
               outputs: str = "signals") -> ct.StateSpace:
        """Linearized model about rest (q = q̇ = 0) as a named ``control.StateSpace``.

        Input ``tau`` (N·m); states :attr:`state_labels`;
        A = [[0, I], [−M₀⁻¹K, −M₀⁻¹D]], B = [0; M₀⁻¹e₁].

        ``actuation="modal"`` adds the inputs ``f_delta_i`` (generalized forces
        on the modal equations, B = [0; M₀⁻¹]): the reading under which the
        paper's hybrid figures are reproduced, **not physically realizable**
        with one hub motor (see :data:`ACTUATIONS`).

        ``outputs`` (:data:`~flexctl.vocabulary.LINK_OUTPUTS`): ``"signals"``
        (default) gives :attr:`output_labels` (θ, θ̇, w_tip, …, δ_i, δ̇_i);
        ``"states"`` gives the state, C = I and D = 0, its outputs named
        :attr:`state_labels`, as ``control.create_statefbk_iosystem`` and
        ``control.lqr`` expect.

        Examples
        --------
        >>> import control as ct
        >>> from flexctl import TABLE1, FlexibleLink, lqr_gain
        >>> link = FlexibleLink(TABLE1, 1)
        >>> plant = link.linear(outputs="states")
        >>> plant.output_labels
        ['theta', 'delta_1', 'theta_dot', 'delta_1_dot']
        >>> ctrl, loop = ct.create_statefbk_iosystem(plant, lqr_gain(link, R=0.01))
        >>> bool(all(loop.poles().real < 0))
        True
        """
        check_name("name", name, allow_none=True)
        inputs = self.input_labels(actuation)
        outputs = check_choice("outputs", outputs, LINK_OUTPUTS)
        nq = self.n_modes + 1
        if outputs == "states":
            out_labels, C = list(self.state_labels), np.eye(2 * nq)
        else:
            out_labels, C = list(self.output_labels), self._C.copy()
        B = np.zeros((2 * nq, len(inputs)))
        B[:, 0] = self._Bv
        if actuation == "modal":
            B[nq:, 1:] = self._M0inv[:, 1:]
        return ct.ss(self._A.copy(), B, C, np.zeros((C.shape[0], len(inputs))),
                     inputs=inputs, outputs=out_labels, states=self.state_labels,
                     name=name or self.name)

    def nonlinear(self, name: str | None = None, actuation: str = "hub", *,
                  params=None) -> ct.NonlinearIOSystem:
        """Nonlinear model (Coriolis and centrifugal terms) as a ``control.NonlinearIOSystem``.

        Parameters
        ----------
        name : str, optional
            System name (default the link's ``name``).
        actuation : {"hub", "modal"}, optional
            ``"modal"`` adds the inputs ``f_delta_i`` (generalized forces on the modal
            equations, not physically realizable), as :meth:`linear`.
        params : dict, optional
            Values of the system's params to start from instead of this link's:
            keys ``link_<field>`` of :class:`LinkParams` (``link_EI`` [N·m²],
            ``link_payload_mass`` [kg], …; :meth:`system_params`).

        Returns
        -------
        control.NonlinearIOSystem
            Same signals as :meth:`linear`; its params are the LinkParams fields with
            prefix ``link_`` (``{}`` for :func:`paper_link`, whose printed matrices
            are fixed). New values passed to
            ``control.input_output_response(..., params=...)`` rebuild the model.
            Picklable (module-level callbacks holding this link).

        Raises
        ------
        ValueError
            If ``params`` has a key that is not one of the ``link_*`` keys (the
            message lists them: ``{"EI": 20}`` → did you mean ``'link_EI'``?) or a
            value :class:`LinkParams` rejects. At simulation time, params that name
            a LinkParams field without the prefix (``EI``) or an unknown ``link_*``
            key raise the same error (python-control would ignore them and run the
            nominal link); other keys may belong to other blocks of an
            interconnection and pass. (:func:`paper_link`'s printed matrices
            ignore params at simulation time; ``params=`` here raises for it.)
        """
        check_name("name", name, allow_none=True)
        fixed = self._printed
        inputs = self.input_labels(actuation)
        modal = actuation == "modal"
        own = {} if fixed else self.system_params()
        if params is not None:
            if not hasattr(params, "keys"):
                raise TypeError(f"params must be a dict of parameter name to value, got "
                                f"{type(params).__name__}.")
            _check_link_keys(self, params, strict=True)
            own.update(params)
            self._model_for(own)          # a value LinkParams rejects raises here
        return ct.nlsys(callback(_link_update, self, fixed, modal), callback(_link_outputs, self, fixed),
                        inputs=inputs, outputs=self.output_labels, states=self.state_labels,
                        params=own, name=name or self.name)

    def __getstate__(self):
        # pickled without the models built for other params (_model_for's cache, rebuilt on demand)
        state = self.__dict__.copy()
        state["_model_cache"] = {}
        return state

    def __repr__(self):
        kind = "paper_link()" if self._printed else (
            f"FlexibleLink({self.params!r}, n_modes={self.n_modes}, shapes={self.shapes!r}, "
            f"payload={self.payload!r})")
        return kind


def _picklable_result(method):
    """``method`` returning :func:`flexctl._pickling.picklable` of its result (same signature, doc)."""
    @functools.wraps(method)
    def wrapper(*args, **kwargs):
        return picklable(method(*args, **kwargs))
    return wrapper


# python-control's StateSpace stores lambdas over itself: linear()'s system gets module-level
# equivalents, so that it pickles (wrapped here, apart from the method's own code).
FlexibleLink.linear = _picklable_result(FlexibleLink.linear)


#: The paper's printed one-mode matrices (section 5).
PAPER_M = np.array([[1.5623, 0.1837], [0.1837, 0.3910]])
PAPER_D = np.array([[0.0, 0.0], [0.0, 0.1]])
PAPER_K = np.array([[0.0, 0.0], [0.0, 31.6931]])


def _signal_array(name, value, last):
    """``value`` as a float array (non-finite allowed) whose last axis is ``last`` (None: any)."""
    if isinstance(value, (str, bytes, dict)) or value is None or is_complex(value):
        raise TypeError(f"{name} must be a real number or an array of real numbers, got "
                        f"{show(value)}.")
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise TypeError(f"{name} must be a real number or an array of real numbers, got "
                        f"{show(value)}.") from None
    if last is not None and (a.ndim == 0 or a.shape[-1] != last):
        raise ValueError(f"{name} must have shape (..., {last}), got shape {a.shape}.")
    return a


def _finite_signal(name, a):
    """Raise ``ValueError`` naming ``name`` unless every entry of ``a`` is finite."""
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must contain only finite values (no NaN or inf).")


def _blame(params: LinkParams, mass: bool = True) -> str:
    """The parameter most likely to blame (for messages).

    ``mass``: a singular / indefinite mass matrix — the payload's ratio to the beam (the
    larger of m_p/(ρL), J_p/(ρL³)), else the hub's. Otherwise an overflow — the scale field
    farthest from 1.
    """
    p = params
    if mass:
        ratios = {"payload_mass": p.payload_mass / (p.rho * p.length),
                  "payload_inertia": p.payload_inertia / (p.rho * p.length ** 3)}
        worst = max(ratios, key=ratios.get)
        if ratios[worst] == 0.0:
            worst, ratios = "hub_inertia", {"hub_inertia": p.hub_inertia / (p.rho * p.length ** 3)}
        return f"{worst} (its ratio to the beam's {'mass' if worst == 'payload_mass' else 'inertia'} " \
               f"is {ratios[worst]:.3g})"
    scale = {k: getattr(p, k) for k in ("length", "rho", "EI", "hub_inertia")}
    worst = max(scale, key=lambda k: abs(math.log10(scale[k])))
    return f"{worst} = {scale[worst]:g}"


def _model_error(link, what, mass=True):
    raise ValueError(f"FlexibleLink({link.params!r}, n_modes={link.n_modes}): {what}; check "
                     f"{_blame(link.params, mass)}.")


def check_model(link: FlexibleLink) -> None:
    """Check that a built model is regular (called by :class:`FlexibleLink`).

    Parameters
    ----------
    link : FlexibleLink

    Raises
    ------
    ValueError
        Unless M, D, K and M⁻¹ are finite, M is symmetric positive definite
        and the natural frequencies are finite and positive; the message
        names the parameter to blame (the payload's or hub's ratio to the
        beam for M, the scale farthest from 1 for an overflow).
    """
    M, K, D = link._M0, link._K, link._D
    for nm, A in (("M", M), ("K", K), ("D", D), ("M^-1", link._M0inv)):
        if not np.all(np.isfinite(A)):
            _model_error(link, f"the matrix {nm} is not finite", mass=False)
    if not np.allclose(M, M.T, rtol=1e-12, atol=0.0):
        _model_error(link, "the mass matrix M is not symmetric")
    try:
        np.linalg.cholesky(M)
        w2 = scipy.linalg.eigh(K, M, eigvals_only=True)
    except (np.linalg.LinAlgError, ValueError):
        _model_error(link, "the mass matrix M is not positive definite")
    w2 = np.sort(w2)[1:]
    if not (np.all(np.isfinite(w2)) and np.all(w2 > 0)):
        _model_error(link, f"the natural frequencies are not finite and positive (omega^2 = {w2})",
                     mass=False)


_LINKS: dict = {}
#: Entries of the model cache of :func:`cached_link` before it is emptied.
LINK_CACHE_SIZE = 1024


def cached_link(params: LinkParams = TABLE1, n_modes: int = 1, shapes: str = "clamped-mass",
                payload: str = "consistent") -> FlexibleLink:
    """The :class:`FlexibleLink` of these arguments, built once (the package's one model cache).

    Building a model costs ~10 ms (mode shapes, integrals); batches, sweeps and fits that meet
    the same parameters again share one object. At most :data:`LINK_CACHE_SIZE` models are kept.
    """
    key = (params, n_modes, shapes, payload)
    link = _LINKS.get(key)
    if link is None:
        if len(_LINKS) >= LINK_CACHE_SIZE:
            _LINKS.clear()
        link = _LINKS[key] = FlexibleLink(params, n_modes, shapes, payload)
    return link


def default_link() -> FlexibleLink:
    """The default model of every function taking ``link=None``: ``FlexibleLink(TABLE1, 1)``."""
    return cached_link(TABLE1, 1)


#: What the controllers, loops and studies use of a link: the duck-typed interface
#: :func:`check_link` asks for (subclasses and ``paper_link()`` pass).
LINK_INTERFACE = ("n_modes", "mass_matrix", "rigid_inertia", "hub_coriolis", "linear", "nonlinear",
                  "state_labels", "output_labels", "phi_tip")


def check_link(link, name: str = "link", *, sequence: bool = False):
    """``link`` if it has the interface of a :class:`FlexibleLink`, else a TypeError naming ``name``.

    The one link check of the package (controllers, loops, batch, studies).
    ``sequence=True`` says in the message that a sequence of links is accepted too.
    """
    for attr in LINK_INTERFACE:
        if not hasattr(link, attr):
            what = "a flexctl.FlexibleLink (or a sequence of them)" if sequence else "a flexctl.FlexibleLink"
            raise TypeError(f"{name} must be {what} (missing {attr!r}), got {type(link).__name__}.")
    return link


def paper_link(name: str = "link") -> FlexibleLink:
    """The paper's printed 1-mode model: M, D, K exactly as printed in section 5.

    M = [[1.5623, 0.1837], [0.1837, 0.3910]], D = diag(0, 0.1),
    K = diag(0, 31.6931). The tip outputs use φ(L), φ'(L) of the matching
    shape — clamped-mass with the payload mass alone, ∫φ² = 1, on Table 1 —
    and the nonlinear terms use G = ρ∫φ² = ρ of the paper's payload model.

    Notes
    -----
    The printed K₂₂ = 31.6931 does not follow from Table 1 with that shape:
    EI∫φ''² is about twice as large (see the tests and README). The printed
    matrices are kept verbatim; physical parameters changed through
    ``params`` do not affect this model.
    """
    check_name("name", name)
    link = FlexibleLink(TABLE1, 1, "clamped-mass", "paper", name=name)
    link._printed = True
    link._set_matrices(PAPER_M, PAPER_D, PAPER_K, link._G, link.phi_tip, link.dphi_tip,
                       link.ddphi_root)
    return link


_ = math  # keep import for users' introspection of constants
