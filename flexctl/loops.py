"""Every closed loop of flexctl, wired with ``control.interconnect``, and the spec each carries.

- :func:`hybrid_loop` — link + augmented PD + PI sliding mode, τ = u_r + u_f (or u_f as a
  modal force, ``actuation="modal"``); ``smc=None`` gives the PD-only baseline;
- :func:`sampled_hybrid_loop` — the same controller sampled at T (a discrete-time loop);
- :func:`fuzzy_loop` — the sampled fuzzy (PI+D)² loop, τ = u_r + s·u_vib;
- :func:`lqr_loop` — full-state LQR on the linearized link.

Each loop carries ``loop.spec``, a :class:`LoopSpec`: what it is (``kind``), its link, plant
reading and actuation, the blocks' typed specs (:class:`~flexctl.controllers.hybrid.PdSpec`,
:class:`~flexctl.controllers.hybrid.SmcSpec`, the fuzzy preset), the solver it needs and the RK4
step bound. :func:`flexctl.simulate`, :func:`flexctl.simulate_batch` and :func:`flexctl.export_c`
read it; nothing else is attached to python-control objects except the documented mirrors
``loop.law``, ``loop.plant`` (and ``loop.vib_sign`` of the fuzzy loop) and
``loop.connection_table``, python-control's table read from the explicit connections, blocks
named (:func:`flexctl._wiring.connection_table`).

Every controller block of the hybrid loops may read, by name, the link's outputs, the reference
signals (:data:`REFERENCE_SIGNALS`) and ``theta_error`` = θ_d − θ (:data:`ERROR_SIGNAL`, from the
error junction): any python-control system with output ``u_r`` (``u_f``) and such inputs can be
the PD (the vibration controller), e.g. ``control.tf`` on ``theta_error``.

Every loop pickles, its spec included (``pickle.loads(pickle.dumps(loop))`` simulates
bit-identically; for a process pool or a file): the blocks' callbacks are module-level
(``flexctl._pickling``).

The outputs of every loop are the link's, then :data:`CONTROL_OUTPUTS` (``tau``, ``u_r``, ``u_f``,
``theta_error``), then the blocks' extra outputs (``f_delta_i``, ``sigma_i``): :func:`loop_outputs`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ._guards import spectral_radius
from ._lazy import control as ct
from ._pickling import picklable
from ._validate import (
    check_choice,
    check_name,
    check_positive,
)
from ._wiring import ERROR_SUM, error_junction, name_connections
from .controllers.hybrid import _DEFAULT, PdSpec, SmcSpec, augmented_pd, augmented_pd_torque, pi_smc
from .controllers.lqr import LQR_PLANTS, _check_q_r, lqr_controller, lqr_gain
from .controllers.presets import PAPER_FUZZY, FuzzyBlockGains, vibration_sign
from .plant.model import check_link, modal_force_labels
from .sampling import central_jacobian, rk4_substeps, sampled
from .vocabulary import ACTUATIONS, LOOP_KINDS, PLANTS

__all__ = ["CONTROL_OUTPUTS", "LOOP_KINDS", "loop_outputs", "LoopSpec", "spec_of", "wire_hybrid",
           "STEP_FACTOR", "undamped_step_bound", "fixed_step_bound", "REFERENCE_SIGNALS",
           "ERROR_SIGNAL",
           "resolve_hybrid_blocks", "hybrid_loop",
           "fuzzy_loop", "sampled_hybrid_loop", "lqr_loop"]

#: Outputs every loop adds after the link's: hub torque, its two parts, hub error.
CONTROL_OUTPUTS = ("tau", "u_r", "u_f", "theta_error")


def loop_outputs(link, kind: str = "hybrid", actuation: str = "hub") -> list[str]:
    """The output names of a loop on ``link``, in order (the one table of loop outputs).

    The link's outputs (:meth:`flexctl.FlexibleLink.output_labels`), then
    :data:`CONTROL_OUTPUTS`, then for the hybrid loops with a sliding mode the modal forces
    ``f_delta_i`` (``actuation="modal"``) and the surfaces ``sigma_i``.
    """
    kind = check_choice("kind", kind, LOOP_KINDS)
    n = link.n_modes
    out = list(link.output_labels) + list(CONTROL_OUTPUTS)
    if kind in ("hybrid", "sampled-hybrid"):
        out += (modal_force_labels(n) if actuation == "modal" else []) + [f"sigma_{i + 1}" for i in range(n)]
    return out


@dataclass(frozen=True, eq=False)
class LoopSpec:
    """What a loop of :mod:`flexctl.loops` is, typed (``loop.spec``).

    Attributes
    ----------
    kind : str
        One of :data:`LOOP_KINDS`.
    link : FlexibleLink
        The model the loop was built on (its controllers' model).
    plant : {"nonlinear", "linear"}
        The link model in the loop.
    actuation : {"hub", "modal"}
        How u_f reaches the link.
    pd : PdSpec or None
        The augmented PD's spec (hybrid loops; None for a foreign block).
    smc : SmcSpec or None
        The sliding mode's spec (None: PD only or a foreign block).
    preset : FuzzyPreset or None
        The fuzzy loop's scalings.
    dt : float or None
        Sample period of a sampled loop, s.
    solver : {"adaptive", "fixed-step"}
        The integration the loop needs (``"fixed-step"``: a discontinuous block).
    max_step : float
        RK4 step bound 0.5/max|λ| of the loop, s (:func:`fixed_step_bound`).
    blocks : tuple
        The controller IO systems: ``(pd, smc)`` (continuous, for the sampled hybrid loop:
        ``smc`` None for PD only) or ``(link_d, hub, vib)`` (fuzzy).
    substeps : dict
        RK4 substeps of the sampled controller blocks (sampled hybrid loop; None for a
        ``StateSpace`` block, sampled exactly).
    vib_sign : float or None
        s of τ = u_r + s·u_vib (fuzzy loop).
    """

    kind: str
    link: object
    plant: str = "nonlinear"
    actuation: str = "hub"
    pd: PdSpec | None = None
    smc: SmcSpec | None = None
    preset: object = None
    dt: float | None = None
    solver: str = "adaptive"
    max_step: float = math.inf
    blocks: tuple = ()
    substeps: dict = field(default_factory=dict)
    vib_sign: float | None = None

    def __post_init__(self):
        check_choice("kind", self.kind, LOOP_KINDS)
        check_choice("plant", self.plant, PLANTS)
        check_choice("actuation", self.actuation, ACTUATIONS)

    @property
    def law(self) -> str | None:
        """The sliding-mode law (None without a flexctl sliding mode)."""
        return None if self.smc is None else self.smc.law


def spec_of(sys) -> LoopSpec | None:
    """The :class:`LoopSpec` of a loop made here (None for any other system)."""
    spec = getattr(sys, "spec", None)
    return spec if isinstance(spec, LoopSpec) else None


def _attach(loop, spec: LoopSpec):
    """Give ``loop`` its spec, the documented mirrors (``law``, ``plant``) and its named
    ``connection_table`` (:class:`flexctl._wiring.ConnectionTable`); make it picklable."""
    name_connections(loop)
    picklable(loop)                  # python-control's own closures (flexctl._pickling)
    for block in spec.blocks:
        picklable(block)
    loop.spec = spec
    loop.law = spec.law
    loop.plant = spec.plant
    return loop


def _block_spec(sys, cls):
    spec = getattr(sys, "spec", None)
    return spec if isinstance(spec, cls) else None


# --------------------------------------------------------------------------
# Closed loop
# --------------------------------------------------------------------------
def _check_block(role, sys, output, available,
                 dt_reason="to be wired with the continuous link"):
    """Validate a continuous controller block for a hybrid loop (shared with the sampled loop)."""
    factory = "augmented_pd" if role == "pd" else "pi_smc"
    if not isinstance(sys, ct.InputOutputSystem):
        raise TypeError(f"{role} must be a control IO system (e.g. from flexctl."
                        f"{factory}), got {type(sys).__name__}.")
    if output not in sys.output_labels:
        raise ValueError(f"{role} must have an output named {output!r}; its outputs are "
                         f"{sys.output_labels}.")
    if sys.dt not in (0, None):
        raise ValueError(f"{role} must be a continuous-time system (dt = 0) {dt_reason}; "
                         f"got dt = {sys.dt!r}.")
    missing = [s for s in sys.input_labels if s not in available]
    if missing:
        raise ValueError(f"{role} has inputs {missing} that the loop does not provide; "
                         f"available signals are {sorted(available)}.")


def wire_hybrid(link_sys, pd, smc, ref_all, name, actuation="hub", **kwargs):
    """Interconnect ``link`` + ``pd`` + ``smc`` with τ = u_r + u_f (the hybrid loop's wiring).

    Shared by :func:`hybrid_loop` and :func:`flexctl.sampled_hybrid_loop` (which
    passes sampled blocks and ``dt``); ``kwargs`` go to ``control.interconnect``. Inputs:
    ``theta_ref`` (it feeds the error junction) and the other reference signals of ``ref_all``
    that a block reads; a block input named ``theta_error`` reads the junction's output, any
    other the link output of that name. Outputs: the link's, then ``tau``, ``u_r``, ``u_f``,
    ``theta_error`` and the blocks' extra outputs (e.g. ``sigma_i``).
    With ``actuation="modal"`` the hub gets τ = u_r alone and each ``link.f_delta_i`` the
    smc's ``f_delta_i`` (not physically realizable).
    """
    refs = [s for s in ref_all
            if s == "theta_ref" or s in pd.input_labels or s in smc.input_labels]
    # Every loop output is a block output (python-control then prints the loop: print(loop)):
    # tau is the sum u_r + u_f of the blocks' outputs, as the link's input is, and theta_error
    # comes from a summing junction (flexctl._wiring). A junction *feeding* link.tau (the
    # name-based wiring) would add one output-propagation pass per right-hand side (1.33x
    # the run time, measured); the connections stay explicit and loop.connection_table reads
    # them (_attach). A block reading theta_error adds that pass (link -> junction -> block).
    dt = kwargs.get("dt", 0)
    if actuation == "modal":
        forces = [s for s in link_sys.input_labels if s != "tau"]
        tau_terms = [f"{pd.name}.u_r"]
        connections = [["link.tau", *tau_terms]] + [
            [f"link.{s}", f"{smc.name}.{s}"] for s in forces]
    else:
        tau_terms = [f"{pd.name}.u_r", f"{smc.name}.u_f"]
        connections = [["link.tau", *tau_terms]]
    connections.append([f"{ERROR_SUM}.theta", "link.theta"])
    for block in (pd, smc):
        for s in block.input_labels:
            if s == ERROR_SIGNAL:
                connections.append([f"{block.name}.{s}", f"{ERROR_SUM}.{s}"])
            elif s not in ref_all:
                connections.append([f"{block.name}.{s}", f"link.{s}"])
    inplist = [[f"{b.name}.{s}" for b in (pd, smc) if s in b.input_labels]
               + ([f"{ERROR_SUM}.theta_ref"] if s == "theta_ref" else []) for s in refs]
    outputs = list(link_sys.output_labels) + ["tau", "u_r", "u_f", "theta_error"]
    outlist = [f"link.{s}" for s in link_sys.output_labels] + [
        tau_terms, f"{pd.name}.u_r", f"{smc.name}.u_f", f"{ERROR_SUM}.theta_error"]
    for block, main in ((pd, "u_r"), (smc, "u_f")):
        for s in block.output_labels:
            if s != main and s not in outputs:
                outputs.append(s)
                outlist.append(f"{block.name}.{s}")
    linear = all(isinstance(b, ct.StateSpace) for b in (link_sys, pd, smc))
    err = error_junction(dt, linear=linear)
    return ct.interconnect([link_sys, pd, smc, err], connections=connections,
                           inplist=inplist, inputs=refs, outlist=outlist, outputs=outputs, name=name,
                           **kwargs)


#: |λ|·h of the RK4 step rule: the fastest eigenvalue resolved with |λ| h ≤ STEP_FACTOR.
STEP_FACTOR = 0.5


def undamped_step_bound(link) -> float:
    """STEP_FACTOR/ω_max (s): the RK4 step that resolves the link's fastest undamped mode."""
    return STEP_FACTOR / float(np.max(link.frequencies()))


def fixed_step_bound(link, pd=None) -> float:
    """Largest RK4 step (s) resolving the link's fastest eigenvalue with |λ|·h ≤ 0.5.

    |λ|max is the largest of the undamped ω_max (the former rule), the
    eigenvalues of the link linearized at rest (its damping included: a large
    damping gives a fast real eigenvalue −d/m that ω_max misses) and, when
    ``pd`` carries its gains (``pd.spec``, a :class:`~flexctl.controllers.hybrid.PdSpec` made by
    :func:`augmented_pd`), those of the link closed by the PD at rest,
    τ = M_θθ(0) (K_P(θ_d − θ) − K_D θ̇). Both are the central-difference Jacobian
    (:func:`flexctl.sampling.central_jacobian`) of the link's one right-hand side
    (:meth:`~flexctl.FlexibleLink.state_derivative`, the PD by
    :func:`~flexctl.controllers.hybrid.augmented_pd_torque`). The sliding mode is
    left out: the fixed-step path is for the discontinuous sign law, which has no
    linearization.
    """
    rate = float(np.max(link.frequencies()))
    nq = link.n_modes + 1
    x0 = np.zeros(2 * nq)
    with np.errstate(all="ignore"):
        rate = max(rate, spectral_radius(central_jacobian(
            lambda x: link.state_derivative(x, 0.0, nonlinear=False), x0)))
    spec = _block_spec(pd, PdSpec)
    if spec is not None:
        m00 = float(link.rigid_inertia(None))

        def closed(x):
            tau = augmented_pd_torque(0.0, x[0], x[nq], spec.kp, spec.kd, m00)
            return link.state_derivative(x, tau, nonlinear=False)

        with np.errstate(all="ignore"):
            rate = max(rate, spectral_radius(central_jacobian(closed, x0)))
    return STEP_FACTOR / rate if rate > 0 else np.inf


#: Reference inputs a rigid controller may read.
REFERENCE_SIGNALS = ("theta_ref", "theta_ref_dot", "theta_ref_ddot")
#: The error junction's output θ_d − θ (rad), offered to every controller block of a hybrid loop.
ERROR_SIGNAL = "theta_error"


def _as_state_space(block):
    """A ``control.TransferFunction`` block as the ``StateSpace`` interconnect makes of it, named
    as it is (so that a loop of linear blocks stays linear and the sampled loop can ZOH it)."""
    if isinstance(block, ct.TransferFunction):
        return ct.ss(block, name=block.name)
    return block


def resolve_hybrid_blocks(link, link_sys, pd, smc, plant, *, dt=0,
                          dt_reason="to be wired with the continuous link", actuation="hub"):
    """Default, validate and name-check the pd / smc blocks of a hybrid loop.

    Shared by :func:`hybrid_loop` and :func:`flexctl.sampled_hybrid_loop`. A block may read
    the link's outputs, :data:`REFERENCE_SIGNALS` and :data:`ERROR_SIGNAL` (``theta_error``).
    ``smc=None`` becomes a zero static gain ``no_smc`` (timebase ``dt``), so an all-linear loop
    stays linear. Returns ``(pd, smc, law, ref_all)``.
    """
    if pd is _DEFAULT:
        pd = augmented_pd(link, nonlinear=(plant == "nonlinear"))
    if smc is _DEFAULT:
        smc = pi_smc(link, actuation=actuation)
    pd, smc = _as_state_space(pd), _as_state_space(smc)
    ref_all = list(REFERENCE_SIGNALS)
    available = set(link_sys.output_labels) | set(ref_all) | {ERROR_SIGNAL}
    _check_block("pd", pd, "u_r", available, dt_reason)
    if smc is None:
        smc = ct.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[0.0]], dt,
                    inputs=["theta"], outputs=["u_f"], name="no_smc")
        law = None
    else:
        _check_block("smc", smc, "u_f", available, dt_reason)
        spec = _block_spec(smc, SmcSpec)
        law = None if spec is None else spec.law
        if actuation == "modal":
            missing = [s for s in link_sys.input_labels if s != "tau" and s not in smc.output_labels]
            if missing:
                raise ValueError(f"actuation='modal' needs an smc with outputs {missing} (the modal "
                                 "forces), e.g. pi_smc(link, actuation='modal'); its outputs are "
                                 f"{smc.output_labels}.")
    if len({link_sys.name, pd.name, smc.name, ERROR_SUM}) < 4:
        raise ValueError(f"pd and smc need distinct names other than 'link' and {ERROR_SUM!r}; "
                         f"got pd.name = {pd.name!r}, smc.name = {smc.name!r}.")
    return pd, smc, law, ref_all


def hybrid_loop(link, pd=_DEFAULT, smc=_DEFAULT, plant="nonlinear", name="hybrid", *,
                actuation="hub"):
    """Closed loop of the link with the hybrid controller τ = u_r + u_f.

    Parameters
    ----------
    link : FlexibleLink
        The link (any number of modes, or :func:`flexctl.paper_link`).
    pd : control IO system, optional
        Rigid controller: any continuous python-control system with output
        ``u_r`` [N·m] whose inputs, matched by name, are among the link's
        outputs (``theta``, ``theta_dot``, ``delta_i``, ...), the reference
        signals (``theta_ref``, ``theta_ref_dot``, ``theta_ref_ddot``) and
        ``theta_error`` = θ_d − θ [rad] (the error junction's output), e.g.
        ``control.tf2io(control.tf([kd, kp], [tau_f, 1]), inputs="theta_error",
        outputs="u_r", name="mypd")``. Default
        ``augmented_pd(link, nonlinear=(plant == "nonlinear"))`` (K_P = K_D = 5;
        a ``StateSpace`` gain for the linear plant).
    smc : control IO system or None, optional
        Flexible controller with output ``u_f``, inputs as ``pd``; default
        ``pi_smc(link)`` (the paper's gains, ``"zero-offset"`` law). ``None``
        gives the PD-only loop (u_f ≡ 0), the baseline.
    plant : {"nonlinear", "linear"}, optional
        ``link.nonlinear()`` or ``link.linear()``.
    name : str, optional
        Name of the loop.
    actuation : {"hub", "modal"}, optional
        ``"hub"`` (default, physical): one hub motor applies τ = u_r + u_f
        (eq. 11, B = [1, 0]ᵀ). ``"modal"``: the hub gets τ = u_r and u_f acts
        as a generalized force on the modal equation (U = [u_r, u_f], the
        reading under which the paper's hybrid figures are reproduced) —
        **not physically realizable with one hub motor**. The default smc is
        then ``pi_smc(link, actuation="modal")``; the output ``tau`` is the hub
        torque u_r and ``u_f`` the modal force.

    Returns
    -------
    control.InterconnectedSystem or control.StateSpace
        Input ``theta_ref`` [rad] (plus ``theta_ref_dot``, ``theta_ref_ddot``
        when ``pd`` takes them). Outputs: the link's outputs (``theta``,
        ``theta_dot``, ``w_tip``, ``w_tip_dot``, ``y_tip``, ``y_tip_dot``,
        ``root_curvature``, ``delta_i``, ``delta_i_dot``), then ``tau``,
        ``u_r``, ``u_f`` [N·m], ``theta_error`` = θ_d − θ [rad] and the
        controller's ``sigma_i`` if it has them. Attribute
        ``spec.solver`` (:class:`LoopSpec`) is ``"fixed-step"`` if a
        block needs it (the ``"sign"`` law), else ``"adaptive"``; attribute
        ``law`` is the sliding-mode law (None for PD-only or a foreign smc).
        With linear blocks (``plant="linear"``, ``smc=None`` and the default
        or any ``StateSpace`` pd) the loop is a ``StateSpace``
        (``control.poles``, zeros, Bode). ``loop.connection_table()``
        prints its connections, blocks named (``link``, ``pd``, ``smc``,
        ``error_sum``).

    Raises
    ------
    ValueError
        Unknown ``plant``, or blocks without the needed output, with inputs
        the loop does not provide, or not in continuous time.

    Examples
    --------
    >>> from flexctl import TABLE1, FlexibleLink
    >>> from flexctl import hybrid_loop
    >>> loop = hybrid_loop(FlexibleLink(TABLE1, 1))
    >>> loop.input_labels, loop.spec.solver
    (['theta_ref'], 'adaptive')

    A linear loop is a ``StateSpace``; any python-control system can be the PD:

    >>> import control as ct
    >>> link = FlexibleLink(TABLE1, 1)
    >>> pd_only = hybrid_loop(link, smc=None, plant="linear")
    >>> isinstance(pd_only, ct.StateSpace), bool(all(ct.poles(pd_only).real < 0))
    (True, True)
    >>> mypd = ct.tf([5.0, 5.0], [0.01, 1.0], inputs="theta_error", outputs="u_r", name="mypd")
    >>> hybrid_loop(link, pd=mypd, smc=None, plant="linear").nstates      # link + filter
    5
    """
    check_link(link)
    plant = check_choice("plant", plant, PLANTS)
    check_name("name", name)
    actuation = check_choice("actuation", actuation, ACTUATIONS)
    link_sys = (link.nonlinear(name="link", actuation=actuation) if plant == "nonlinear"
                else link.linear(name="link", actuation=actuation))
    pd, smc, law, ref_all = resolve_hybrid_blocks(link, link_sys, pd, smc, plant,
                                                  actuation=actuation)

    #  theta_ref (+ _dot, _ddot)
    #  ----------+--------------------------------------------> (+) --> theta_error
    #            |                                               ^ -theta
    #            v                                               |
    #      +-------------------+ u_r                            |
    #  +-->| pd                |-----+                          |
    #  |   | M_r(d) u_r'' + C  |     |                          |
    #  |   +-------------------+     v   tau    +---------+     |
    #  |                            (+) ------->|  link   |-----+----> theta, theta_dot,
    #  |   +-------------------+     ^          | (plant) |  |        w_tip, y_tip, ...,
    #  +-->| smc               |-----+          +---------+  |        tau, u_r, u_f
    #  |   | -Ks sum s_i rho_i | u_f                         |
    #  |   +-------------------+                             |
    #  +-----------------------------------------------------+
    #       theta, theta_dot, delta_i, delta_i_dot (each block reads what it needs)
    #
    # Explicit connections (a list of sources sums them: tau = u_r + u_f) keep
    # the chain link -> pd/smc -> link.tau at two blocks: no junction in front
    # of the link, no extra pass of python-control's output propagation per
    # right-hand-side evaluation (the error junction only feeds outputs, and
    # the blocks that read theta_error).
    loop = wire_hybrid(link_sys, pd, smc, ref_all, name, actuation)
    pd_spec, smc_spec = _block_spec(pd, PdSpec), _block_spec(smc, SmcSpec)
    # Fixed-step bound: the fastest mode (damping and PD gains included) resolved with |λ|·h ≤ 0.5.
    return _attach(loop, LoopSpec(
        kind="pd" if smc.name == "no_smc" else "hybrid", link=link, plant=plant, actuation=actuation,
        pd=pd_spec, smc=smc_spec, solver=smc_spec.solver if smc_spec else "adaptive",
        max_step=fixed_step_bound(link, pd), blocks=(pd, None if smc.name == "no_smc" else smc)))


def _sampled_link(link, plant, dt):
    plant = check_choice("plant", plant, PLANTS)
    cont = link.nonlinear(name="link") if plant == "nonlinear" else link.linear(name="link")
    return plant, sampled(cont, dt, name="link")


def _check_sign(value):
    try:
        if isinstance(value, (str, bytes)):
            raise TypeError
        s = float(value)
    except (TypeError, ValueError, OverflowError) as exc:
        raise ValueError(f"vib_sign must be +1 or -1, got {value!r}.") from exc
    if s not in (1.0, -1.0):
        raise ValueError(f"vib_sign must be +1 or -1, got {value!r}.")
    return int(s)


def _check_fuzzy_block(role, sys, dt):
    if not isinstance(sys, ct.NonlinearIOSystem):
        raise TypeError(f"{role} must be a control IO system made by flexctl.fuzzy_pid, got "
                        f"{type(sys).__name__}.")
    if sys.ninputs != 2 or sys.noutputs != 1:
        raise ValueError(f"{role} must have 2 inputs (reference, measured) and 1 output, like "
                         f"fuzzy_pid; got inputs {sys.input_labels}, outputs {sys.output_labels}.")
    if sys.dt in (0, None) or sys.dt is True or not math.isclose(sys.dt, dt, rel_tol=1e-9):
        raise ValueError(f"{role} must be discrete-time with the loop's period dt = {dt!r} s; "
                         f"got dt = {sys.dt!r}. Make it with fuzzy_pid(..., dt={dt!r}).")


def fuzzy_loop(link, hub=_DEFAULT, vib=_DEFAULT, dt=1e-3, plant="nonlinear", *, vib_sign=None,
               name="fuzzy") -> ct.InterconnectedSystem:
    """Fuzzy (PI+D)^2 closed loop of the paper's Fig. 3, sampled at ``dt``.

    Parameters
    ----------
    link : FlexibleLink
        The link (any number of modes, or :func:`flexctl.paper_link`).
    hub : control.NonlinearIOSystem or FuzzyBlockGains, optional
        Fuzzy PI+D on the hub angle, from :func:`~flexctl.fuzzy_pid`
        at period ``dt``: input 0 the reference (driven by ``theta_ref``),
        input 1 the measurement (driven by ``theta``), one output = u_r [N m].
        A :class:`FuzzyBlockGains` is made into such a block (named ``hub``).
        Default ``PAPER_FUZZY.hub`` at ``dt``.
    vib : control.NonlinearIOSystem, FuzzyBlockGains or None, optional
        Fuzzy PI+D on the tip deflection: input 0 the reference (held at 0),
        input 1 the measurement (driven by ``w_tip``), one output u_vib [N m]
        (a FuzzyBlockGains is made into a block named ``vib``).
        Default ``PAPER_FUZZY.vib`` at ``dt``; ``None``: hub loop only (u_f ≡ 0).
    dt : float, optional
        Sample period T, s (> 0).  The preset's K_uPI is scaled by T/1 ms
        (:meth:`FuzzyBlockGains.at`), which keeps its equivalent PID.
    plant : {"nonlinear", "linear"}, optional
        ``sampled(link.nonlinear())`` (RK4 over each period, τ held) or
        ``sampled(link.linear())`` (exact ZOH).
    vib_sign : {+1, -1}, optional
        Override the derived sign of u_vib in τ (for the negative test only);
        default :func:`vibration_sign`.
    name : str, optional
        Name of the loop.

    Returns
    -------
    control.InterconnectedSystem
        Discrete-time (``dt``).  Input ``theta_ref`` [rad].  Outputs, as
        :func:`~flexctl.hybrid_loop`: the link's outputs (``theta``,
        ``theta_dot``, ``w_tip``, ``w_tip_dot``, ``y_tip``, ``y_tip_dot``,
        ``root_curvature``, ``delta_i``, ``delta_i_dot``), then ``tau``,
        ``u_r`` (hub block), ``u_f`` = s·u_vib (the flexible part of τ)
        [N m] and ``theta_error`` = θ_d − θ [rad]; τ = u_r + u_f.
        Attributes ``vib_sign`` and ``plant``; ``loop.spec`` (a
        :class:`LoopSpec`) holds ``preset`` (the FuzzyPreset or None for
        foreign blocks), ``dt`` and ``blocks`` (the sampled link, hub and vib
        systems, read by the batch's fuzzy engine).

    Raises
    ------
    ValueError
        For dt ≤ 0 or not finite, an unknown ``plant``, a bad ``vib_sign``,
        blocks that are not 2-input/1-output discrete systems at ``dt``, or
        clashing block names.

    Notes
    -----
    At each sample nT the blocks read θ(nT), w(nT) and the reference,
    τ(nT) = u_r(nT) + s u_vib(nT) is held over [nT, nT + T), and the link
    is integrated over the period (:func:`flexctl.sampling.sampled`).  The
    link output has no feedthrough, so the blocks' direct feedthrough makes
    no algebraic loop.  Start from the zero state (the blocks' start-up
    takes e(−T) = 0 and y at rest, see :func:`~flexctl.fuzzy_pid`).

    Examples
    --------
    >>> from flexctl import TABLE1, FlexibleLink
    >>> from flexctl import fuzzy_loop
    >>> loop = fuzzy_loop(FlexibleLink(TABLE1, 1))
    >>> loop.dt, loop.input_labels, loop.vib_sign
    (0.001, ['theta_ref'], -1)
    """
    check_link(link)
    dt = check_positive("dt", dt)
    check_name("name", name)
    plant, link_d = _sampled_link(link, plant, dt)
    preset = None
    if hub is _DEFAULT or vib is _DEFAULT:
        hub_p, vib_p = PAPER_FUZZY.blocks(dt)
        if hub is _DEFAULT and vib is _DEFAULT:
            preset = PAPER_FUZZY
        hub = hub_p if hub is _DEFAULT else hub
        vib = vib_p if vib is _DEFAULT else vib
    if isinstance(hub, FuzzyBlockGains):
        hub = hub.block(dt, name="hub", inputs=("theta_ref", "theta"), outputs="u_r")
    if isinstance(vib, FuzzyBlockGains):
        vib = vib.block(dt, name="vib", inputs=("w_tip_ref", "w_tip"), outputs="u_vib")
    _check_fuzzy_block("hub", hub, dt)
    if vib is not None:
        _check_fuzzy_block("vib", vib, dt)
    s = vibration_sign(link) if vib_sign is None else _check_sign(vib_sign)
    names = [link_d.name, hub.name] + ([vib.name] if vib is not None else [])
    if len(set(names)) != len(names):
        raise ValueError(f"hub and vib need distinct names other than 'link'; got hub.name = "
                         f"{hub.name!r}, vib.name = {getattr(vib, 'name', None)!r}.")

    #  theta_ref --+-----------------------------------------------------> (+)--> theta_error
    #              | ref                                                    ^ -theta
    #              v                                                        |
    #        +-----------+ u_r                                              |
    #        | hub fuzzy |-----+   tau(nT) = u_r + u_f   +----------------+ |
    #   +--->| PI+D    y |     +--->( + )--- ZOH ------->| link, sampled  |-+--> theta, theta_dot,
    #   |    +-----------+            ^  held [nT,nT+T)  | (RK4 or exact) |      w_tip, y_tip, ...,
    #   |    +-----------+ u_vib      | u_f              +----------------+      delta_i, delta_i_dot
    #   | 0->| vib fuzzy |---->[ s ]--+                       |         |
    #   |    | PI+D    y |<-------------- w_tip ---------------+         |
    #   |    +-----------+                                              |
    #   +------------------------- theta -------------------------------+
    #
    # s = vibration_sign(link) (mode-1 torque coupling seen at the tip).
    hub_out = f"{hub.name}.{hub.output_labels[0]}"
    conn = [[f"{hub.name}.{hub.input_labels[1]}", "link.theta"]]
    tau_sum = ["link.tau", hub_out]
    ignore = []
    if vib is not None:
        vib_term = (vib.name, vib.output_labels[0], float(s))
        conn.append([f"{vib.name}.{vib.input_labels[1]}", "link.w_tip"])
        tau_sum.append(vib_term)
        ignore.append(f"{vib.name}.{vib.input_labels[0]}")     # reference held at 0
        uf = [vib_term]
    else:
        uf = []
    conn.append(tau_sum)
    outputs = list(link_d.output_labels) + ["tau", "u_r", "u_f", "theta_error"]
    # every output a block output (print(loop) works): tau = u_r + s u_vib of the blocks'
    # outputs, theta_error from a summing junction (flexctl._wiring)
    conn.append([f"{ERROR_SUM}.theta", "link.theta"])
    outlist = [f"link.{o}" for o in link_d.output_labels] + [
        tau_sum[1:], hub_out, uf, f"{ERROR_SUM}.theta_error"]
    blocks = [link_d, hub] + ([vib] if vib is not None else []) + [error_junction(dt)]
    loop = ct.interconnect(blocks, connections=conn,
                           inplist=[[f"{hub.name}.{hub.input_labels[0]}", f"{ERROR_SUM}.theta_ref"]],
                           inputs=["theta_ref"], outlist=outlist, outputs=outputs,
                           ignore_inputs=ignore, dt=dt, name=name)
    loop.vib_sign = s
    return _attach(loop, LoopSpec(kind="fuzzy", link=link, plant=plant, preset=preset, dt=dt,
                                  blocks=(link_d, hub, vib), vib_sign=float(s)))


def _controller_substeps(block, dt):
    """RK4 substeps for a sampled controller: its linearization, and its reset time if it has one."""
    if block.nstates == 0:
        return 1
    n = rk4_substeps(block, dt)
    spec = _block_spec(block, SmcSpec)
    reset = spec.reset_time if spec is not None and spec.has_integral else None
    if reset:
        # |λ| h <= 0.5 on the reset decay dI/dt = -I/reset: RK4 then matches
        # exp(-h/reset) to 4e-4 relative per substep.
        n = max(n, math.ceil(dt / (0.5 * reset) - 1e-9))
        from ._guards import MAX_SUBSTEPS
        if n > MAX_SUBSTEPS:
            raise ValueError(f"dt = {dt:g} s needs {n:,} RK4 substeps per sample to resolve the "
                             f"{block.name!r} block's reset time {reset:g} s, more than the limit of "
                             f"{MAX_SUBSTEPS:,}; shorten dt (at most {MAX_SUBSTEPS * 0.5 * reset:g} s).")
    return n


def _sampled_block(block, dt, substeps):
    """``block`` sampled at ``dt`` (:func:`flexctl.sampling.sampled`): exact ZOH for a
    ``StateSpace`` (a static gain, e.g. ``augmented_pd(link, nonlinear=False)``, stays the same
    gain; a ``control.tf`` PD with a filter is sampled exactly), RK4 with
    :func:`_controller_substeps` otherwise; records the RK4 substeps in ``substeps`` (None for
    ZOH)."""
    if isinstance(block, ct.StateSpace):
        if block.dt is None:        # a static gain's timebase: continuous here
            block = ct.ss(block.A, block.B, block.C, block.D, 0, inputs=block.input_labels,
                          outputs=block.output_labels, name=block.name)
        substeps[block.name] = None
        return sampled(block, dt, name=block.name)
    substeps[block.name] = _controller_substeps(block, dt)
    return sampled(block, dt, substeps=substeps[block.name], name=block.name)


def sampled_hybrid_loop(link, pd=_DEFAULT, smc=_DEFAULT, dt=1e-3, plant="nonlinear", *,
                        name="hybrid_sampled") -> ct.InterconnectedSystem:
    """The hybrid loop of :func:`~flexctl.hybrid_loop` as a digital controller at ``dt``.

    Parameters
    ----------
    link : FlexibleLink
        The link.
    pd : control IO system, optional
        Continuous rigid controller with output ``u_r``, inputs among the
        link's outputs, the reference signals and ``theta_error`` (as
        :func:`~flexctl.hybrid_loop`); default
        ``augmented_pd(link, nonlinear=(plant == "nonlinear"))``.
    smc : control IO system or None, optional
        Continuous flexible controller with output ``u_f`` (same inputs);
        default ``pi_smc(link)``; None: PD only.
    dt : float, optional
        Sample period T, s (> 0).
    plant : {"nonlinear", "linear"}, optional
        The link model, sampled like the blocks.
    name : str, optional
        Name of the loop.

    Returns
    -------
    control.InterconnectedSystem or control.StateSpace
        Discrete-time (``dt``), with the input and output names of
        ``hybrid_loop(link, pd, smc, plant)`` (``theta_ref``; link outputs,
        ``tau``, ``u_r``, ``u_f``, ``theta_error``, and the smc's
        ``sigma_i``).  Attributes ``law`` and ``plant``; ``loop.spec`` (a
        :class:`LoopSpec`) holds ``substeps`` (RK4 substeps of each sampled
        block) and ``blocks`` (the continuous pd and smc blocks, smc None for
        PD only; read by :func:`flexctl.export_c`).

    Raises
    ------
    ValueError
        For dt ≤ 0, an unknown plant, blocks without the needed output, with
        inputs the loop does not provide, or already discrete.

    Notes
    -----
    Each block is discretized with :func:`flexctl.sampling.sampled` -- its
    own continuous right-hand side integrated over the period with its
    inputs held (exactly, by ZOH, for a ``StateSpace`` block such as
    ``augmented_pd(link, nonlinear=False)`` or a ``control.tf`` PD) -- and
    its output is read at the sample: the controller sees
    the link's outputs at nT, and τ(nT) = u_r(nT) + u_f(nT) is held over
    [nT, nT + T) (zero-order hold).  The static PD has no state; the sliding
    mode's integral is integrated by RK4 with enough substeps for its reset
    decay (:func:`~flexctl.pi_smc`'s ``reset_time``); a ``StateSpace`` block
    (and the link with ``plant="linear"``) is sampled exactly (ZOH), so that
    ``plant="linear"``, ``smc=None`` and a ``StateSpace`` pd give a discrete
    ``StateSpace`` loop.  The
    difference from the continuous loop is the hold: a delay of about T/2.

    Examples
    --------
    >>> from flexctl import TABLE1, FlexibleLink
    >>> from flexctl import sampled_hybrid_loop
    >>> loop = sampled_hybrid_loop(FlexibleLink(TABLE1, 1))
    >>> loop.dt, loop.input_labels
    (0.001, ['theta_ref'])
    """
    check_link(link)
    dt = check_positive("dt", dt)
    check_name("name", name)
    plant, link_d = _sampled_link(link, plant, dt)
    has_smc = smc is not None
    pd, smc, law, ref_all = resolve_hybrid_blocks(
        link, link_d, pd, smc, plant, dt=dt, dt_reason="(sampled_hybrid_loop samples it itself)")
    smc_d = smc  # the zero block is already discrete; a real smc is sampled below
    substeps = {}
    pd_d = _sampled_block(pd, dt, substeps)
    if has_smc:
        smc_d = _sampled_block(smc, dt, substeps)

    #                      theta_ref (+ theta_ref_dot, theta_ref_ddot)
    #   --------------------+---------------------------------------> (+) theta_error
    #                       v                                          ^ -theta
    #            +-----------------------+ u_r(nT)                     |
    #       +--->| pd (sampled: outputs  |------+                      |
    #       |    |  at nT, no state)     |      | tau(nT) = u_r + u_f  |
    #       |    +-----------------------+      v                      |
    #       |                                 ( + ) -- ZOH --> +---------------+
    #       |    +-----------------------+      ^              | link, sampled |--+--> theta, ...,
    #       +--->| smc (sampled: integral|------+              | (RK4 / exact) |  |    w_tip, y_tip,
    #       |    |  by RK4, input held)  | u_f(nT)             +---------------+  |    delta_i, ...
    #       |    +-----------------------+                                      |
    #       +--------------- theta, theta_dot, delta_i, delta_i_dot (at nT) ----+
    loop = wire_hybrid(link_d, pd_d, smc_d, ref_all, name, dt=dt)
    return _attach(loop, LoopSpec(
        kind="sampled-hybrid", link=link, plant=plant, pd=_block_spec(pd, PdSpec),
        smc=_block_spec(smc, SmcSpec) if has_smc else None, dt=dt,
        blocks=(pd, smc if has_smc else None), substeps=substeps))   # continuous blocks (export_c)


def lqr_loop(link, Q=None, R: float = 1.0, *, K=None, plant: str = "nonlinear",
             name: str = "lqr") -> ct.InterconnectedSystem:
    """Closed loop of the link with LQR state feedback and reference tracking.

    Parameters
    ----------
    link : FlexibleLink
        Plant and design model.
    Q, R : optional
        Weights for :func:`lqr_gain` (ignored when ``K`` is given).
    K : array_like, optional
        Use this gain instead of designing one (e.g. a gain designed on a
        model with fewer modes, padded — not for a different state order).
    plant : {"nonlinear", "linear"}, optional
        ``link.nonlinear()`` or ``link.linear()``; with ``"linear"`` the loop
        is a ``StateSpace`` (poles, Bode, exact simulation).
    name : str, optional
        Name of the loop.

    Returns
    -------
    control.InterconnectedSystem or control.StateSpace
        Input ``theta_ref`` [rad]; outputs as :func:`flexctl.hybrid_loop`:
        the link's outputs, then ``tau``, ``u_r``, ``u_f`` [N·m] and
        ``theta_error`` = θ_d − θ [rad]. Attributes ``K``, ``Q``, ``R``
        (None when K was given), ``plant``, ``spec`` (a :class:`LoopSpec`, ``kind="lqr"``).

    Examples
    --------
    >>> from flexctl import TABLE1, FlexibleLink
    >>> from flexctl import lqr_loop
    >>> loop = lqr_loop(FlexibleLink(TABLE1, 1), R=0.01, plant="linear")
    >>> bool(all(loop.poles().real < 0)), loop.input_labels
    (True, ['theta_ref'])
    """
    check_link(link)
    plant = check_choice("plant", plant, LQR_PLANTS)
    check_name("name", name)
    if K is None:
        Q, R = _check_q_r(link, Q, R)
        K = lqr_gain(link, Q, R)
    else:
        Q = R = None
    ctrl = lqr_controller(link, K, name="lqr_ctrl")
    link_sys = link.nonlinear(name="link") if plant == "nonlinear" else link.linear(name="link")

    #  theta_ref ----+------------------------------------------> (+) --> theta_error
    #                |                                             ^ -theta
    #                v                                             |
    #        +----------------------+ u_r                          |
    #   +--->| lqr_ctrl (static):   |------+                       |
    #   |    | u_r = K_th (r - th)  |      v    tau   +---------+  |
    #   |    |       - K_thd th_dot |    ( + ) ------>|  link   |--+--> theta, theta_dot, w_tip,
    #   |    | u_f = -K_d d - ...   |------^          | (plant) |  |    y_tip, ..., delta_i, ...,
    #   |    +----------------------+ u_f             +---------+  |    tau, u_r, u_f
    #   +----------- theta, delta_i, theta_dot, delta_i_dot -------+
    connections = [["link.tau", "lqr_ctrl.u_r", "lqr_ctrl.u_f"]]
    for s in link.state_labels:
        connections.append([f"lqr_ctrl.{s}", f"link.{s}"])
    outputs = list(link_sys.output_labels) + ["tau", "u_r", "u_f", "theta_error"]
    # every output a block output (print(loop) works): tau = u_r + u_f of the controller's
    # outputs, theta_error from a summing junction (flexctl._wiring)
    connections.append([f"{ERROR_SUM}.theta", "link.theta"])
    outlist = [f"link.{s}" for s in link_sys.output_labels] + [
        ["lqr_ctrl.u_r", "lqr_ctrl.u_f"], "lqr_ctrl.u_r", "lqr_ctrl.u_f", f"{ERROR_SUM}.theta_error"]
    err = error_junction(linear=all(isinstance(b, ct.StateSpace) for b in (link_sys, ctrl)))
    loop = ct.interconnect([link_sys, ctrl, err], connections=connections,
                           inplist=[["lqr_ctrl.theta_ref", f"{ERROR_SUM}.theta_ref"]],
                           inputs=["theta_ref"], outlist=outlist, outputs=outputs, name=name)
    loop.K = np.asarray(K, dtype=float).reshape(1, -1)
    loop.Q, loop.R = Q, R
    # fastest open-loop mode, for simulate's step budget (as hybrid_loop's bound)
    return _attach(loop, LoopSpec(kind="lqr", link=link, plant=plant,
                                  max_step=undamped_step_bound(link), blocks=(ctrl,)))
