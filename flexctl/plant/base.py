"""What every plant offers the rest of flexctl: the :class:`Plant` protocol and its batch form.

A plant is a continuous-time model ẋ = f(x, u), y = h(x, u) with named signals. The protocol is
structural (``typing.Protocol``, runtime-checkable): :class:`flexctl.FlexibleLink` and
:class:`flexctl.LumpedFlexLink` implement it without inheriting from it, and so can any user
class. Its members, in one place:

===========================================  ==================================================
member                                       what
===========================================  ==================================================
``kind``                                     the registry name (:data:`flexctl.vocabulary.PLANT_KINDS`)
``name``                                     name of the IO systems it makes (``"link"``)
``state_labels``, ``input_labels``,          signal names, lists of str (as python-control's
``output_labels``                            systems have them); ``n_states`` = len(state_labels)
``rhs(x, u, out=None)``                      ẋ: the one right-hand side, vectorized over runs
``output(x, u=None)``                        y (every output of ``output_labels``)
``linear(name=None, *, outputs="signals")``  ``control.StateSpace`` about rest; ``outputs="states"``:
                                             C = I with the state names as outputs
``nonlinear(name=None, *, params=None)``     ``control.NonlinearIOSystem`` built from ``rhs``/``output``
``system_params()``                          the nlsys's params, ``link_<field>`` → value
``with_params(params)``                      the same kind of plant with those params changed
``stack(plants)`` (classmethod)              a :class:`PlantStack`: run b of a batch uses ``plants[b]``
===========================================  ==================================================

Array layout (run-first, as ``FlexibleLink.state_derivative``): one state is ``(n,)``, a batch of
B runs ``(B, n)``; inputs ``(m,)`` or ``(B, m)``; outputs ``(p,)`` or ``(B, p)``. (The batch
engines of :mod:`flexctl.sim` work state-first, ``(n, B)``, inside; ``x.T`` is a view.)

:func:`stack_plants` is the entry of a numpy batch engine::

    stacked = stack_plants([plant.with_params(p) for p in runs])  # one plant per run
    xdot = np.empty((B, stacked.n_states))
    for k in range(steps):
        stacked.rhs(x, u, out=xdot)                               # (B, n), every run at once
        ...
    y = stacked.output(x)                                         # (B, p)

What the loops and the batch engines of flexctl still read of a :class:`flexctl.FlexibleLink`
beyond this protocol (the inventory for the generic engines of issue 22):

- ``check_link`` (:data:`flexctl.plant.model.LINK_INTERFACE`) asks every loop, controller and
  batch link for ``n_modes``, ``mass_matrix``, ``rigid_inertia``, ``hub_coriolis``, ``linear``,
  ``nonlinear``, ``state_labels``, ``output_labels``, ``phi_tip``.
- Loops (:mod:`flexctl.loops`): ``n_modes`` (``loop_outputs``: ``sigma_i``, ``f_delta_i``),
  ``output_labels``, ``state_labels`` (``lqr_loop`` wires ``lqr_ctrl.<state>``),
  ``frequencies()`` (``undamped_step_bound``, ``fixed_step_bound``), ``rigid_inertia(None)``
  (the PD's gains in the step bound), ``linear(name=, actuation=)`` / ``nonlinear(name=,
  actuation=)`` (``actuation="modal"`` adds ``f_delta_i`` inputs); the wiring names the signals
  ``link.tau``, ``link.theta``, ``link.theta_dot``, ``link.delta_i``, ``link.delta_i_dot`` and
  (fuzzy) ``link.w_tip``; the IO system must be named ``"link"``.
- Controllers: ``augmented_pd`` — ``rigid_inertia(delta)``, ``hub_coriolis(delta, delta_dot,
  theta_dot)``, ``n_modes``; ``coupling_signs`` / ``pi_smc`` — ``mass_matrix()`` (the sign of
  (M⁻¹)_{i0}), ``n_modes``; ``vibration_sign`` (fuzzy) — ``coupling_signs``, ``phi_tip``;
  ``lqr_weights`` / ``lqr_gain`` — ``linear()`` with the outputs ``theta``, ``w_tip``,
  ``theta_dot``, ``w_tip_dot``, the state order (θ, δ, θ̇, δ̇) (``Q[1 + i, 1 + i]``, ``Q[0, 0]``),
  ``n_modes``, ``state_labels``.
- ``simulate_batch`` (:mod:`flexctl.sim.batch`): ``isinstance(link, FlexibleLink)`` (a sequence
  goes through ``check_link``); ``n_modes``; ``arrays`` (:class:`~flexctl.plant.model.LinkArrays`:
  ``Al``, ``u``, ``u00``, ``M0invT``, ``G``, ``m00``, ``C``), stacked by ``stack_link_arrays``
  into the ``EngineInput``'s ``plant`` and ``ctrl`` and read by every engine (numpy, numba,
  scalar: ``link_state_derivative``/``link_output`` transcribed, ``m00`` and ``G`` for the PD's
  M_r(δ) and Coriolis term); to build the per-run plants ``params`` (a ``LinkParams``:
  ``.replace``), ``shapes``, ``payload``, ``is_printed`` and ``cached_link``; ``state_derivative``
  (the fuzzy loop's RK4 substeps), ``_A``, ``_Bv`` (exact ZOH of the linear fuzzy plant);
  ``frequencies()`` and ``arrays`` (``Al``, ``u``, ``M0invT``, ``m00``) again in the step rule
  ``stable_step``; ``coupling_signs`` and ``vibration_sign``; the outputs ``theta``, ``tau``,
  ``w_tip`` for the metrics. ``simulate(solver="switching")`` hands a hybrid loop's link to it.
- Elsewhere: ``sweep`` — ``isinstance(link, FlexibleLink)``, ``params``, ``name``,
  ``is_printed``, ``shapes``, ``payload``, ``n_modes``, ``output_labels``; ``export_c`` — also
  ``centrifugal_matrix()``, ``rigid_inertia``, ``hub_coriolis``; ``analysis`` —
  ``isinstance(link, FlexibleLink)``, ``mass_matrix()``, ``stiffness_matrix()``,
  ``damping_matrix()``.
- ``simulate`` itself needs nothing of the plant: it integrates any python-control system, so a
  :class:`Plant`'s ``nonlinear()`` or ``linear()`` wired with ``control.interconnect`` runs as is.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np

from .._validate import show

__all__ = ["Plant", "PlantStack", "stack_plants", "check_plants", "check_out"]


@runtime_checkable
class Plant(Protocol):
    """A continuous-time plant ẋ = f(x, u), y = h(x, u) with named signals (structural type).

    ``isinstance(obj, Plant)`` checks that every member below exists (not their signatures).

    Attributes
    ----------
    kind : str
        Registry name of the plant's class (:data:`flexctl.vocabulary.PLANT_KINDS`).
    name : str
        Name of the IO systems made by :meth:`linear` and :meth:`nonlinear`.
    state_labels, input_labels, output_labels : list of str
        Signal names, in the order of ``x``, ``u`` and ``y``.
    n_states : int
        Number of states n (``len(state_labels)``).
    """

    kind: str
    name: str

    @property
    def state_labels(self) -> list[str]: ...

    @property
    def input_labels(self) -> list[str]: ...

    @property
    def output_labels(self) -> list[str]: ...

    @property
    def n_states(self) -> int: ...

    def rhs(self, x, u, out=None):
        """ẋ = f(x, u): the plant's one right-hand side.

        Parameters
        ----------
        x : array_like, shape (n,) or (B, n)
            State(s), in the order of ``state_labels``.
        u : array_like, shape (m,) or (B, m)
            Input(s), in the order of ``input_labels`` (broadcast against ``x``).
        out : ndarray, optional
            Float array of the result's shape (not ``x`` itself) to write ẋ into.

        Returns
        -------
        ndarray, shape of the broadcast (n,) or (B, n)
            ẋ (``out`` when given).
        """

    def output(self, x, u=None):
        """y = h(x, u): every output of ``output_labels``, shape (p,) or (B, p)."""

    def linear(self, name=None, *, outputs="signals"):
        """The model linearized about rest as a named ``control.StateSpace``.

        ``outputs``: ``"signals"`` (``output_labels``) or ``"states"`` (C = I, D = 0, outputs named
        ``state_labels``, for ``control.lqr`` / ``create_statefbk_iosystem``),
        :data:`flexctl.vocabulary.LINK_OUTPUTS`.
        """

    def nonlinear(self, name=None, *, params=None):
        """The model as a ``control.NonlinearIOSystem`` whose update calls :meth:`rhs`.

        Its params are :meth:`system_params` (``params`` overrides some of them);
        ``control.input_output_response(..., params=...)`` changes them for a run.
        """

    def system_params(self) -> dict:
        """The nlsys's parameters: ``link_<field>`` → value (SI units)."""

    def with_params(self, params):
        """The same kind of plant with the ``link_<field>`` values of ``params`` changed."""

    @classmethod
    def stack(cls, plants):
        """A :class:`PlantStack` of ``plants`` (this class, one per run): see :func:`stack_plants`."""


@runtime_checkable
class PlantStack(Protocol):
    """A batch of B plants of one kind, for numpy batch engines (made by :func:`stack_plants`).

    Run b uses ``plants[b]``; runs sharing a plant share its arrays.

    Attributes
    ----------
    plants : tuple of Plant
        The plant of each run (B entries).
    size : int
        B.
    state_labels, input_labels, output_labels : list of str
        As the plants' (equal across the batch).
    n_states : int
        n.
    """

    plants: tuple
    size: int
    state_labels: list
    input_labels: list
    output_labels: list
    n_states: int

    def rhs(self, x, u, out=None):
        """ẋ of every run: ``x`` (B, n), ``u`` (B, m) → (B, n) (``out`` (B, n) when given)."""

    def output(self, x, u=None):
        """y of every run: ``x`` (B, n) → (B, p)."""


def check_plants(plants, kind=None) -> tuple:
    """``plants`` as a non-empty tuple of one class with equal signal names, else a clear error.

    Parameters
    ----------
    plants : sequence of Plant
        One plant per run.
    kind : type, optional
        The class every plant must be (the caller of ``stack``); default the first one's.

    Raises
    ------
    TypeError
        If ``plants`` is not a sequence of objects of one class implementing :class:`Plant`.
    ValueError
        If it is empty, or the plants' state, input or output names differ.
    """
    if isinstance(plants, (str, bytes)) or not isinstance(plants, Sequence):
        raise TypeError(f"plants must be a sequence of plants (one per run), got {type(plants).__name__}.")
    plants = tuple(plants)
    if not plants:
        raise ValueError("plants must hold at least one plant (one per run).")
    cls = type(plants[0]) if kind is None else kind
    for i, p in enumerate(plants):
        if not isinstance(p, cls):
            raise TypeError(f"plants must all be {cls.__name__} objects (one kind per batch), got "
                            f"{type(p).__name__} at index {i}.")
        if not isinstance(p, Plant):
            raise TypeError(f"plants[{i}] ({cls.__name__}) does not implement flexctl.Plant.")
    first = plants[0]
    for what in ("state_labels", "input_labels", "output_labels"):
        ref = list(getattr(first, what))
        for i, p in enumerate(plants[1:], 1):
            if list(getattr(p, what)) != ref:
                raise ValueError(f"the plants of a batch must have the same {what}: plants[0] has "
                                 f"{ref}, plants[{i}] has {list(getattr(p, what))}.")
    return plants


def stack_plants(plants) -> PlantStack:
    """One :class:`PlantStack` for a batch whose run b uses ``plants[b]``.

    Parameters
    ----------
    plants : sequence of Plant
        One plant per run, all of one class with the same signals (e.g. the same number of modes).

    Returns
    -------
    PlantStack
        ``type(plants[0]).stack(plants)``.

    Raises
    ------
    TypeError, ValueError
        As :func:`check_plants`.

    Examples
    --------
    >>> import numpy as np
    >>> from flexctl import LumpedFlexLink, LumpedParams, stack_plants
    >>> p = LumpedFlexLink(LumpedParams(J_hub=2e-3, J_link=4e-3, K_s=1.3))
    >>> batch = stack_plants([p, p.with_params({"link_K_s": 2.6})])
    >>> x = np.array([[0.0, 0.1, 0.0, 0.0], [0.0, 0.1, 0.0, 0.0]])     # α = 0.1 rad, at rest
    >>> batch.rhs(x, np.zeros((2, 1)))[:, 3].round(2).tolist()      # α̈ = −K_s α (1/J_l + 1/J_h)
    [-97.5, -195.0]
    """
    plants = check_plants(plants)
    return type(plants[0]).stack(plants)


def check_out(out, shape):
    """``out`` of a right-hand side: None, or a writable float ndarray of ``shape`` (ValueError naming it)."""
    if out is not None and not (isinstance(out, np.ndarray) and out.shape == shape
                                and out.dtype == np.float64 and out.flags.writeable):
        raise ValueError(f"out must be a writable float64 array of shape {shape} (the shape of the "
                         f"result), got {show(out)}.")
