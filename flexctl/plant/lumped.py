"""The lumped flexible link: rigid hub + torsional spring + rigid link (the teaching rigs' model).

States (θ, α, θ̇, α̇): the hub angle θ and the link's deflection angle α relative to the hub, so
that the link's absolute angle is θ + α; input the hub torque τ. This is the model of the
rotary-flexible-link workbooks of the teaching rigs, a one-mode stand-in for
:class:`flexctl.FlexibleLink`.

Signals of :meth:`LumpedFlexLink.linear` and :meth:`LumpedFlexLink.nonlinear`::

                 +-------------------------------+
      tau [N·m] →|  hub J_hub --K_s, B_link-- link|→ theta, alpha                [rad]
                 |  states: theta, alpha,        |→ theta_dot, alpha_dot        [rad/s]
                 |  theta_dot, alpha_dot         |→ tip_angle = theta + alpha   [rad]
                 +-------------------------------+→ y_tip = L (theta + alpha)   [m] (with L)
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .._guards import check_finite_result
from .._lazy import control as ct
from .._pickling import callback, picklable
from .._validate import check_choice, check_finite_array, check_name, check_nonnegative, check_positive
from ..plant.base import check_out, check_plants
from ..plant.params import SCALE_RANGE
from ..vocabulary import LINK_OUTPUTS

__all__ = ["LumpedParams", "LumpedFlexLink", "LumpedStack", "lumped_state_derivative"]

#: Prefix of the plant's keys in a python-control ``params`` dict (as FlexibleLink's).
PARAM_PREFIX = "link_"
_UNITS = {"J_hub": "kg m^2", "J_link": "kg m^2", "K_s": "N m/rad", "B_hub": "N m s/rad",
          "B_link": "N m s/rad", "L": "m"}


@dataclass(frozen=True)
class LumpedParams:
    """Parameters of the lumped flexible link, SI units; immutable and validated.

    Parameters
    ----------
    J_hub : float
        Hub inertia about the motor axis (motor, gears and hub), kg·m², in [1e-30, 1e30].
    J_link : float
        Link inertia about the hub axis, kg·m², in [1e-30, 1e30] (a uniform bar of mass m and
        length L: m L²/3).
    K_s : float
        Torsional stiffness of the link's root spring, N·m/rad, in [1e-30, 1e30].
    B_hub : float, optional
        Viscous damping of the hub against the ground, N·m·s/rad, in [0, 1e30].
    B_link : float, optional
        Viscous damping of the deflection (in parallel with the spring), N·m·s/rad, in [0, 1e30].
    L : float or None, optional
        Link length, m, in [1e-30, 1e30]: adds the output ``y_tip`` = L(θ + α). None: no tip
        position.

    Notes
    -----
    The bounds are those of floating point (:data:`flexctl.plant.params.SCALE_RANGE`, as
    :class:`flexctl.LinkParams`'s): within them every entry of A = f(e_j) (ratios such as
    K_s/J_hub) is finite.

    Raises
    ------
    ValueError
        A value out of its range (the message names the field, its unit and the range).
    TypeError
        A value that is not a real number.

    Examples
    --------
    >>> from flexctl import LumpedParams
    >>> p = LumpedParams(J_hub=2e-3, J_link=4e-3, K_s=1.3)
    >>> p.replace(B_hub=4e-3).B_hub
    0.004
    """

    J_hub: float
    J_link: float
    K_s: float
    B_hub: float = 0.0
    B_link: float = 0.0
    L: float | None = None

    def __post_init__(self):
        lo, hi = SCALE_RANGE
        for key in ("J_hub", "J_link", "K_s"):
            object.__setattr__(self, key, check_positive(key, getattr(self, key), lo=lo, hi=hi,
                                                         unit=_UNITS[key]))
        for key in ("B_hub", "B_link"):
            object.__setattr__(self, key, check_nonnegative(key, getattr(self, key), hi=hi,
                                                            unit=_UNITS[key]))
        if self.L is not None:
            object.__setattr__(self, "L", check_positive("L", self.L, lo=lo, hi=hi, unit="m"))

    def replace(self, **changes) -> LumpedParams:
        """A validated copy with the given fields changed."""
        names = [f.name for f in dataclasses.fields(self)]
        unknown = sorted(set(changes) - set(names))
        if unknown:
            raise TypeError(f"LumpedParams has no field(s) {unknown}; fields are {names}.")
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict:
        """The parameters as a plain ``{field: value}`` dict."""
        return dataclasses.asdict(self)


def lumped_state_derivative(x, tau, J_hub, J_link, K_s, B_hub, B_link, out=None):
    """ẋ of the lumped link for x = (θ, α, θ̇, α̇) and hub torque τ: its one right-hand side.

    Parameters
    ----------
    x : ndarray, shape (4,) or (B, 4)
        State(s): θ [rad], α [rad], θ̇ [rad/s], α̇ [rad/s].
    tau : float or ndarray, shape (B,)
        Hub torque, N·m.
    J_hub, J_link, K_s, B_hub, B_link : float or ndarray, shape (B,)
        Parameters (:class:`LumpedParams`), one value or one per run.
    out : ndarray, optional
        Where ẋ goes (the result's shape, float, not ``x`` itself).

    Returns
    -------
    ndarray
        ẋ = (θ̇, α̇, θ̈, α̈) (``out`` when given).

    Notes
    -----
    With the spring and damper torque on the hub s = K_s α + B_link α̇:
    θ̈ = (τ − B_hub θ̇ + s)/J_hub and α̈ = −s/J_link − θ̈ (see :class:`LumpedFlexLink`).
    """
    thd, ald = x[..., 2], x[..., 3]
    s = K_s * x[..., 1] + B_link * ald
    thdd = (tau - B_hub * thd + s) / J_hub
    aldd = -s / J_link - thdd
    if out is None:
        out = np.empty(np.broadcast_shapes(x.shape, np.shape(thdd) + (4,)))
    out[..., 0] = thd
    out[..., 1] = ald
    out[..., 2] = thdd
    out[..., 3] = aldd
    return out


def _lumped_update(plant, t, x, u, params):
    """``updfcn`` of :meth:`LumpedFlexLink.nonlinear`."""
    return plant._for(params, run=True).rhs(x, u)


def _lumped_output(plant, t, x, u, params):
    """``outfcn`` of :meth:`LumpedFlexLink.nonlinear`."""
    return plant._for(params, run=True).output(x, u)


def _array(name, value, last):
    """``value`` as a finite float array of shape (last,) or (B, last), else an error naming it."""
    a = check_finite_array(name, value)
    if a.ndim not in (1, 2) or a.shape[-1] != last:
        raise ValueError(f"{name} must have shape ({last},) or (B, {last}), got shape {a.shape}.")
    return a


class LumpedFlexLink:
    """Rigid hub + torsional spring + rigid link: the lumped model of the rotary flexible link.

    Parameters
    ----------
    params : LumpedParams
        Inertias, stiffness, damping (and optionally the length L), SI units.
    name : str, optional
        Name of the IO systems made by :meth:`linear` and :meth:`nonlinear`.

    Attributes
    ----------
    kind : str
        ``"lumped"`` (:data:`flexctl.vocabulary.PLANT_KINDS`).
    state_labels : list of str
        ``theta``, ``alpha``, ``theta_dot``, ``alpha_dot`` (rad, rad, rad/s, rad/s).
    input_labels : list of str
        ``tau`` (hub torque, N·m).
    output_labels : list of str
        ``theta``, ``alpha``, ``theta_dot``, ``alpha_dot``, ``tip_angle`` = θ + α [rad], and
        ``y_tip`` = L(θ + α) [m] when ``params.L`` is given.

    Notes
    -----
    Hub angle θ, deflection α of the link relative to the hub (the link's absolute angle is
    θ + α). Lagrange with

    T = ½ J_hub θ̇² + ½ J_link (θ̇ + α̇)²,  V = ½ K_s α²,

    and the non-conservative forces Q_θ = τ − B_hub θ̇, Q_α = −B_link α̇ gives

    (J_hub + J_link) θ̈ + J_link α̈ = τ − B_hub θ̇,
    J_link (θ̈ + α̈) = −K_s α − B_link α̇,

    i.e. M q̈ + D q̇ + K q = [1, 0]ᵀ τ with M = [[J_hub + J_link, J_link], [J_link, J_link]],
    D = diag(B_hub, B_link), K = diag(0, K_s); the difference of the two rows is the hub's
    equation J_hub θ̈ = τ − B_hub θ̇ + K_s α + B_link α̇ (the form of the workbooks). The model is
    linear: :meth:`nonlinear` is the same dynamics as an nlsys, :meth:`linear` is exact (its
    A and B are the right-hand side at the unit states and inputs).

    Undamped, with τ = 0: the flexible frequency is ω = √(K_s (J_hub + J_link)/(J_hub J_link))
    with the hub free, and √(K_s/J_link) with the hub clamped. The energy
    E = ½ J_hub θ̇² + ½ J_link (θ̇ + α̇)² + ½ K_s α² obeys dE/dt = τ θ̇ − B_hub θ̇² − B_link α̇².

    Examples
    --------
    >>> from flexctl import LumpedFlexLink, LumpedParams
    >>> plant = LumpedFlexLink(LumpedParams(J_hub=2e-3, J_link=4e-3, K_s=1.3))
    >>> plant.linear().output_labels
    ['theta', 'alpha', 'theta_dot', 'alpha_dot', 'tip_angle']
    >>> round(plant.frequency(), 3)         # sqrt(K_s (J_hub + J_link) / (J_hub J_link)), rad/s
    31.225
    """

    kind = "lumped"

    def __init__(self, params: LumpedParams, name: str = "link"):
        if not isinstance(params, LumpedParams):
            raise TypeError(f"params must be a LumpedParams, got {type(params).__name__}.")
        self.params = params
        self.name = check_name("name", name)
        p = params
        self._args = (p.J_hub, p.J_link, p.K_s, p.B_hub, p.B_link)
        # linear: A, B are the right-hand side at the unit states and the unit torque (exact)
        eye = np.eye(4)
        self._A = lumped_state_derivative(eye, 0.0, *self._args).T.copy()
        self._B = lumped_state_derivative(np.zeros(4), 1.0, *self._args).reshape(4, 1)
        rows = [eye[0], eye[1], eye[2], eye[3], eye[0] + eye[1]]
        if p.L is not None:
            rows.append(p.L * (eye[0] + eye[1]))
        self._C = np.array(rows)
        self._cache = {}

    # ----------------------------------------------------------- signals
    @property
    def state_labels(self) -> list[str]:
        """``["theta", "alpha", "theta_dot", "alpha_dot"]``."""
        return ["theta", "alpha", "theta_dot", "alpha_dot"]

    @property
    def input_labels(self) -> list[str]:
        """``["tau"]`` (hub torque, N·m)."""
        return ["tau"]

    @property
    def output_labels(self) -> list[str]:
        """θ, α, θ̇, α̇, ``tip_angle`` = θ + α (rad, rad/s) and ``y_tip`` = L(θ + α) (m) with L."""
        out = ["theta", "alpha", "theta_dot", "alpha_dot", "tip_angle"]
        return out + (["y_tip"] if self.params.L is not None else [])

    @property
    def n_states(self) -> int:
        """4."""
        return 4

    # -------------------------------------------------------------- math
    def rhs(self, x, u, out=None):
        """ẋ for x = (θ, α, θ̇, α̇) (4,) or (B, 4) and u = (τ,) (1,) or (B, 1): :class:`~flexctl.Plant`.

        Calls :func:`lumped_state_derivative` (the formula); ``out``: where ẋ goes.
        """
        if not (type(x) is np.ndarray and x.dtype == np.float64 and x.ndim in (1, 2)
                and x.shape[-1] == 4):
            x = _array("x", x, 4)
        if not (type(u) is np.ndarray and u.dtype == np.float64 and u.ndim in (1, 2)
                and u.shape[-1] == 1):
            u = _array("u", u, 1)
        if x.ndim == 2 and u.ndim == 2 and u.shape[0] not in (1, x.shape[0]):
            raise ValueError(f"u of shape {u.shape} does not broadcast with x of shape {x.shape} "
                             "(one input row per state row).")
        if out is not None:
            check_out(out, np.broadcast_shapes(x.shape, u.shape[:-1] + (4,)))
        xdot = lumped_state_derivative(x, u[..., 0], *self._args, out=out)
        if not np.isfinite(xdot).all():           # NaN/inf in x or u, or an overflow: name them
            _array("x", x, 4)
            _array("u", u, 1)
            check_finite_result(xdot, "The state derivatives", "x or u")
        return xdot

    def output(self, x, u=None):
        """Outputs (:attr:`output_labels`) at x (4,) or (B, 4); ``u`` is unused (no feedthrough)."""
        x = _array("x", x, 4)
        return check_finite_result(x @ self._C.T, "The outputs", "x")

    def energy(self, x):
        """E = ½ J_hub θ̇² + ½ J_link (θ̇ + α̇)² + ½ K_s α², J, at x (4,) or (B, 4)."""
        x = _array("x", x, 4)
        p = self.params
        E = (0.5 * p.J_hub * x[..., 2] ** 2 + 0.5 * p.J_link * (x[..., 2] + x[..., 3]) ** 2
             + 0.5 * p.K_s * x[..., 1] ** 2)
        return check_finite_result(E, "The energy", "x")

    def frequency(self) -> float:
        """Undamped flexible frequency with the hub free, √(K_s (J_hub + J_link)/(J_hub J_link)), rad/s.

        (With the hub clamped it would be √(K_s/J_link).)
        """
        p = self.params
        return math.sqrt(p.K_s * (p.J_hub + p.J_link) / (p.J_hub * p.J_link))

    # -------------------------------------------------------- IO systems
    def linear(self, name: str | None = None, *, outputs: str = "signals") -> ct.StateSpace:
        """The model as a named ``control.StateSpace`` (exact: the model is linear).

        Parameters
        ----------
        name : str, optional
            System name (default :attr:`name`).
        outputs : {"signals", "states"}, optional
            ``"signals"``: :attr:`output_labels`; ``"states"``: C = I, outputs named
            :attr:`state_labels` (for ``control.lqr``, ``create_statefbk_iosystem``).

        Returns
        -------
        control.StateSpace
            Input ``tau`` [N·m], states :attr:`state_labels`. Picklable.
        """
        check_name("name", name, allow_none=True)
        outputs = check_choice("outputs", outputs, LINK_OUTPUTS)
        if outputs == "states":
            C, labels = np.eye(4), self.state_labels
        else:
            C, labels = self._C.copy(), self.output_labels
        return picklable(ct.ss(self._A.copy(), self._B.copy(), C, np.zeros((C.shape[0], 1)),
                               inputs=self.input_labels, outputs=labels, states=self.state_labels,
                               name=name or self.name))

    def nonlinear(self, name: str | None = None, *, params=None) -> ct.NonlinearIOSystem:
        """The model as a ``control.NonlinearIOSystem`` whose update is :meth:`rhs`.

        Parameters
        ----------
        name : str, optional
            System name (default :attr:`name`).
        params : dict, optional
            Values of the system's params to start from (keys of :meth:`system_params`:
            ``link_J_hub`` [kg·m²], ``link_K_s`` [N·m/rad], …).

        Returns
        -------
        control.NonlinearIOSystem
            The signals of :meth:`linear`; params :meth:`system_params` (changed for a run by
            ``control.input_output_response(..., params=...)``). Picklable.

        Raises
        ------
        ValueError
            For a key of ``params`` that is not one of the plant's (they are listed) or a value
            :class:`LumpedParams` rejects.
        """
        check_name("name", name, allow_none=True)
        plant = self if params is None else self.with_params(params)
        return ct.nlsys(callback(_lumped_update, plant), callback(_lumped_output, plant),
                        inputs=plant.input_labels, outputs=plant.output_labels,
                        states=plant.state_labels, params=plant.system_params(), name=name or self.name)

    # -------------------------------------------------------- parameters
    def system_params(self) -> dict:
        """``link_<field>`` → value of every :class:`LumpedParams` field that is set."""
        return {PARAM_PREFIX + k: v for k, v in self.params.as_dict().items() if v is not None}

    def with_params(self, params) -> LumpedFlexLink:
        """This plant with the ``link_<field>`` values of ``params`` changed (same name).

        Raises
        ------
        TypeError
            If ``params`` is not a dict.
        ValueError
            For a key that is not ``link_<field>`` of :class:`LumpedParams` (the accepted keys are
            listed), or a value out of its range (the field is named).
        """
        if not hasattr(params, "keys"):
            raise TypeError(f"params must be a dict of parameter name to value, got "
                            f"{type(params).__name__}.")
        names = [f.name for f in dataclasses.fields(LumpedParams)]
        accepted = [PARAM_PREFIX + k for k in names]
        unknown = [k for k in params if k not in accepted]
        if unknown:
            raise ValueError(f"params {unknown} are not parameters of the lumped link; accepted keys "
                             f"are {accepted}.")
        try:
            return self._for(params)
        except (TypeError, ValueError) as exc:
            raise type(exc)(f"params {sorted(params)}: {exc}") from None

    def _for(self, params, run: bool = False):
        """The plant for a python-control params dict (keys not its own are other blocks').

        ``run``: at simulation time a plant without a length L ignores ``link_L`` (the outputs
        of its nlsys are fixed).
        """
        p = self.params
        key = tuple(params.get(PARAM_PREFIX + k, v) for k, v in p.as_dict().items())
        if run and p.L is None:
            key = key[:-1] + (None,)
        if key == tuple(p.as_dict().values()):
            return self
        plant = self._cache.get(key)
        if plant is None:
            if len(self._cache) >= 256:
                self._cache.clear()
            plant = self._cache[key] = LumpedFlexLink(LumpedParams(*key), self.name)
        return plant

    @classmethod
    def stack(cls, plants) -> LumpedStack:
        """A :class:`LumpedStack`: run b of a batch uses ``plants[b]`` (:func:`flexctl.stack_plants`)."""
        return LumpedStack(check_plants(plants, cls))

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_cache"] = {}
        return state

    def __repr__(self):
        name = "" if self.name == "link" else f", name={self.name!r}"
        return f"LumpedFlexLink({self.params!r}{name})"


class LumpedStack:
    """A batch of :class:`LumpedFlexLink` plants (:class:`flexctl.plant.base.PlantStack`).

    Parameters
    ----------
    plants : tuple of LumpedFlexLink
        The plant of each run (checked by :func:`flexctl.plant.base.check_plants`).

    Notes
    -----
    The parameters are held as one float when every run shares it, else as a (B,) array, and
    :meth:`rhs` calls :func:`lumped_state_derivative` once for the whole batch.
    """

    def __init__(self, plants):
        self.plants = tuple(plants)
        self.size = len(self.plants)
        first = self.plants[0]
        self.state_labels = first.state_labels
        self.input_labels = first.input_labels
        self.output_labels = first.output_labels
        self.n_states = 4
        cols = np.array([p._args for p in self.plants])                    # (B, 5)
        self._args = tuple(float(c[0]) if np.all(c == c[0]) else c.copy() for c in cols.T)
        Cs = np.array([p._C for p in self.plants])                          # (B, p, 4)
        self._C = Cs[0] if np.all(Cs == Cs[0]) else Cs

    def rhs(self, x, u, out=None):
        """ẋ of every run: ``x`` (B, 4), ``u`` (B, 1) → (B, 4) (``out`` when given)."""
        B = self.size
        if not (type(x) is np.ndarray and x.shape == (B, 4)):
            x = np.asarray(x, dtype=float)
            if x.shape != (B, 4):
                raise ValueError(f"x must have shape ({B}, 4) (one state per run), got {x.shape}.")
        if not (type(u) is np.ndarray and u.shape == (B, 1)):
            u = np.asarray(u, dtype=float)
            if u.shape != (B, 1):
                raise ValueError(f"u must have shape ({B}, 1) (one torque per run), got {u.shape}.")
        return lumped_state_derivative(x, u[:, 0], *self._args, out=out)

    def output(self, x, u=None):
        """y of every run: ``x`` (B, 4) → (B, p)."""
        x = np.asarray(x, dtype=float)
        if x.shape != (self.size, 4):
            raise ValueError(f"x must have shape ({self.size}, 4) (one state per run), got {x.shape}.")
        if self._C.ndim == 2:
            return x @ self._C.T
        return np.einsum("bpn,bn->bp", self._C, x)
