"""The words flexctl's options accept, defined once.

Every choice a function or the CLI accepts (shape families, payload models, actuation readings,
sliding-mode laws, loop structures, comparison controllers, …) is a constant here. The modules that
implement them import these constants (and re-export them under their historical names), and the
CLI builds its ``choices`` from them, so a new law or reading is added in one place. This module
imports nothing but the standard library: ``flexctl --help`` reads it without loading numpy or
python-control.

Two words keep two meanings for compatibility (the public arguments are unchanged); each
docstring says which one it takes:

- ``plant``: in the loops, :func:`flexctl.simulate_batch` and :func:`flexctl.sweep` it is the
  *link model in the loop*, :data:`PLANTS` (``"nonlinear"``/``"linear"``); in
  :func:`flexctl.compare` and ``flexctl compare --plant`` it is *which parameter reading*,
  :data:`PLANT_CHOICES` (``"consistent"`` Table 1 model, ``"paper"`` printed matrices, ``"both"``).
  Neither is the *kind of plant model* (flexible link, lumped spring, ...): that word is
  :data:`PLANT_KINDS`.
- ``dt``: in :func:`flexctl.simulate` the *output grid* of a continuous loop (the sample period
  of a discrete one); in :func:`flexctl.simulate_batch`, :func:`flexctl.fuzzy_loop` and
  :func:`flexctl.sampled_hybrid_loop` the *sample period* of a sampled controller (the batch's
  output grid of continuous loops is ``output_step``).
"""

from __future__ import annotations

__all__ = [
    "SHAPES", "PAYLOADS", "ACTUATIONS", "PLANTS", "LINK_OUTPUTS", "MAX_MODES",
    "SMC_LAWS", "PI_LAWS", "LAW_DESCRIPTIONS", "LAW_STATES", "LAW_LEAKS", "LAW_SATURATES", "LAW_NO_INTEGRAL",
    "LOOPS", "BATCH_ENGINES", "CONTINUOUS_SOLVERS", "CONTROLLER_MODELS", "SWEEP_CONTROLLERS", "SWEEP_ALL",
    "COMPARE_CONTROLLERS", "CLAIM_HYBRIDS", "PLANT_CHOICES", "ENGINES", "FORMATS", "FIG_FORMATS",
    "SAMPLERS", "SWEEP_CHOICES", "PARAMETER_LABELS", "LOOP_KINDS", "SOLVERS", "IVP_METHODS",
    "SAMPLING_METHODS", "SETTLE_ABOUT", "SHAPER_KINDS", "HOLDS", "CONSEQUENTS", "COMPARE_TABLES",
    "ZERO_OUTPUTS", "PRECISIONS", "FITTABLE", "INVERTIBLE", "residual_window", "PLANT_KINDS", "LQG_MEASURES",
]

#: Shape-function families of :class:`flexctl.FlexibleLink`.
SHAPES = ("clamped-free", "clamped-mass")
#: Payload models: the full kinetic energy, or the paper's T_p = ½ m_p ẇ_L² + ½ J_p θ̇².
PAYLOADS = ("consistent", "paper")
#: Where the inputs act: ``"hub"`` — the motor torque τ alone (eq. 11, B = [1, 0 … 0]ᵀ, the
#: physical link); ``"modal"`` — τ plus a generalized force f_i on each modal equation (inputs
#: ``f_delta_i``; B = I), the reading under which the paper's hybrid results are reproduced. One hub
#: motor cannot apply f_i: ``"modal"`` is not physically realizable.
ACTUATIONS = ("hub", "modal")
#: Link model in a closed loop.
PLANTS = ("nonlinear", "linear")
#: Outputs of the link's IO systems (:meth:`flexctl.FlexibleLink.linear`, ``.nonlinear``):
#: ``"signals"`` — θ, θ̇, tip and root signals, δ_i, δ̇_i (``output_labels``); ``"states"`` — the
#: state itself (C = I, the state names), for python-control's state-feedback tools.
LINK_OUTPUTS = ("signals", "states")
#: Largest number of assumed modes.
MAX_MODES = 30

#: Sliding-mode laws of :func:`flexctl.pi_smc` (the first is the default).
SMC_LAWS = ("zero-offset", "paper", "paper-saturated", "no-integral", "sign")
#: The laws of the PI structure (one batch structure: they differ in leak, K_I and clipping).
PI_LAWS = ("zero-offset", "paper", "paper-saturated", "no-integral")
#: What each law is (used in labels and tables).
LAW_DESCRIPTIONS = {
    "paper": "the paper's eq. 30 taken literally (PI inside the layer, integral reset outside)",
    "paper-saturated": "eq. 30 with rho clipped to [-1, 1] (eq. 30 calls rho a 'saturated PI "
                       "function')",
    "no-integral": "eq. 30 with K_I = 0: the saturated proportional law sat(sigma)",
    "zero-offset": "flexctl's own modification: a leaky (washout) integral, not in the paper",
    "sign": "the ideal discontinuous law of eq. 28, u_f = -K_s sgn(S)",
}
#: Laws whose controller has an integral state per mode.
LAW_STATES = ("paper", "paper-saturated", "zero-offset")
#: Laws whose integral leaks with 1/T_w (the others: no leak).
LAW_LEAKS = ("zero-offset",)
#: Laws that clip ρ = σ + K_I I to [−1, 1].
LAW_SATURATES = ("paper-saturated",)
#: Laws whose K_I is 0 (the saturated P law sat σ).
LAW_NO_INTEGRAL = ("no-integral",)

#: Loop structures of :func:`flexctl.simulate_batch` (and ``flexctl export --controller``).
LOOPS = ("hybrid", "pd", "fuzzy")
#: What a :class:`flexctl.loops.LoopSpec` can describe.
LOOP_KINDS = ("hybrid", "pd", "sampled-hybrid", "fuzzy", "lqr", "lqg")
#: Integration choices of :func:`flexctl.simulate` for continuous loops (``solver=``).
SOLVERS = ("adaptive", "fixed-step", "switching")
#: ``scipy.integrate.solve_ivp`` methods accepted by :func:`flexctl.simulate` (``method=``).
IVP_METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")
#: Discretizations of :func:`flexctl.sampled` (``method=``).
SAMPLING_METHODS = ("zoh", "rk4")
#: What the settling band of :func:`flexctl.step_metrics` is centred on (``settle_about=``).
SETTLE_ABOUT = ("reference", "final")
#: Integrators of the batch's continuous loops (:func:`flexctl.simulate_batch` ``solver=``).
CONTINUOUS_SOLVERS = ("fixed-step", "switching")
#: Implementations of :func:`flexctl.simulate_batch` (``engine=``): numba only with ``flexctl[fast]``;
#: ``"scalar"``, the plain-float engine of small batches.
BATCH_ENGINES = ("auto", "numpy", "numba", "scalar")
#: Which model the controllers use when the plant parameters vary.
CONTROLLER_MODELS = ("nominal", "plant")
#: Controllers of a sweep: name → (loop, law) of :func:`flexctl.simulate_batch`.
SWEEP_CONTROLLERS = {
    "hybrid": ("hybrid", "zero-offset"),
    **{f"hybrid-{law}": ("hybrid", law) for law in SMC_LAWS if law != "zero-offset"},   # every law
    "fuzzy": ("fuzzy", "zero-offset"),
    "pd": ("pd", "zero-offset"),
}
#: What ``controllers="all"`` of a sweep runs.
SWEEP_ALL = ("hybrid", "fuzzy", "pd")
#: What a sweep's ``controllers`` (``flexctl sweep --controller``) accepts.
SWEEP_CHOICES = (*SWEEP_CONTROLLERS, "all")

#: Controllers of :func:`flexctl.compare`: key → (family, SMC law or None, actuation). The hybrid
#: under each law with the physical hub motor (τ = u_r + u_f), the hybrid as the paper simulated it
#: (u_f as a generalized force on the modal equation: not physically realizable with one hub
#: motor), the fuzzy (PI+D)² stand-in (its scalings T, L, K_i, K_uPI, K_uD are flexctl's, not the
#: paper's) and the PD baseline.
COMPARE_CONTROLLERS = {
    "PD only": ("pd", None, "hub"),
    "hybrid (paper law)": ("hybrid", "paper", "hub"),
    "hybrid (paper-saturated)": ("hybrid", "paper-saturated", "hub"),
    "hybrid (no-integral)": ("hybrid", "no-integral", "hub"),
    "hybrid (zero-offset)": ("hybrid", "zero-offset", "hub"),
    "hybrid (sign law)": ("hybrid", "sign", "hub"),
    "hybrid (paper law, modal force)": ("hybrid", "paper", "modal"),
    "fuzzy (PI+D)^2": ("fuzzy", None, "hub"),
}
#: The hybrid controllers whose claims are judged (the sign law is for the chattering study).
CLAIM_HYBRIDS = ("hybrid (paper law, modal force)", "hybrid (paper law)",
                 "hybrid (paper-saturated)", "hybrid (no-integral)", "hybrid (zero-offset)")
#: Plants of :func:`flexctl.compare`.
PLANT_CHOICES = ("consistent", "paper", "both")
#: Kinds of plant model (:data:`flexctl.plant.registry.PLANT_TYPES`, :func:`flexctl.plant_class`):
#: ``"flexible-link"`` — the assumed-modes :class:`flexctl.FlexibleLink` (hub + Euler–Bernoulli
#: beam + payload); ``"lumped"`` — :class:`flexctl.LumpedFlexLink`, the rigid hub + torsional
#: spring + rigid link model of the teaching rigs' workbooks (hub angle θ, deflection angle α).
PLANT_KINDS = ("flexible-link", "lumped")
#: The second measurement of the LQG controller (beside the hub angle θ): the tip position or
#: the root curvature (a strain gauge).
LQG_MEASURES = ("y_tip", "root_curvature")
#: Simulation engines of :func:`flexctl.compare`.
ENGINES = ("batch", "python-control")
#: Table formats written by the studies.
FORMATS = ("md", "csv", "json")
#: Figure formats.
FIG_FORMATS = ("png", "svg", "pdf")
#: The tables of a comparison: ``CompareResult.to_frame(table)``.
COMPARE_TABLES = ("metrics", "claims", "by_reading")
#: Outputs of :func:`flexctl.channel_tf` and :func:`flexctl.analyze` (the zeros studied).
ZERO_OUTPUTS = ("theta", "y_tip")
#: Input-shaper families of :func:`flexctl.design_shaper` (``kind=``).
SHAPER_KINDS = ("zv", "zvd")
#: How a reference or a rig record's input is reconstructed between samples (``hold=`` of
#: :func:`flexctl.shape_reference` and :func:`flexctl.fit_link`).
HOLDS = ("linear", "zoh")
#: Consequent membership shapes of the fuzzy block (``consequent=``).
CONSEQUENTS = ("box", "triangle")
#: Precisions of :func:`flexctl.export_c`'s generated ``<prefix>_real`` type.
PRECISIONS = ("double", "float")
#: LinkParams fields :func:`flexctl.fit_link` can free (hub_mass has no effect on the dynamics).
FITTABLE = ("length", "rho", "EI", "hub_inertia", "payload_mass", "payload_inertia", "damping")
#: LinkParams fields :func:`flexctl.invert_frequency` can solve for.
INVERTIBLE = ("EI", "rho", "length", "hub_inertia", "payload_mass", "payload_inertia")
#: Monte Carlo samplers of :func:`flexctl.sweep`: numpy's uniform ``"random"`` draws, or
#: ``scipy.stats.qmc``'s Latin hypercube and scrambled Sobol' sequences.
SAMPLERS = ("random", "lhs", "sobol")
#: Every parameter a sweep (:func:`flexctl.simulate_batch`) accepts, with its label and unit
#: (axis labels of :mod:`flexctl.studies.plots`, the list in ``flexctl sweep --help``). A key
#: ``link_<field>_scale`` scales the nominal link's field. ``tests/test_plots.py`` checks this
#: list against :func:`flexctl.sim.batch.batch_params`.
PARAMETER_LABELS = {
    "reference": "step height theta_d (rad)",
    "link_length": "link length L (m)",
    "link_rho": "mass per length rho (kg/m)",
    "link_EI": "flexural rigidity EI (N m^2)",
    "link_hub_inertia": "hub inertia J_h (kg m^2)",
    "link_hub_mass": "hub mass m_h (kg)",
    "link_payload_mass": "payload mass m_p (kg)",
    "link_payload_inertia": "payload inertia J_p (kg m^2)",
    "link_damping": "modal damping d (N m s)",
    "kp": "PD gain K_P (1/s^2)",
    "kd": "PD gain K_D (1/s)",
    "lam": "surface slope lambda (1/s)",
    "phi": "boundary layer Phi (1/s)",
    "ki": "SMC integral gain K_I (1/s)",
    "ks": "sliding gain K_s (N m)",
    "washout": "washout time T_w (s)",
    "reset_time": "integral reset time eps (s)",
    **{f"{b}_{f}": f"{b} fuzzy block {f}" + {"u_max": " (N m)", "L": "", "L_d": ""}.get(f, "")
       for b in ("hub", "vib") for f in ("kp", "ki", "kd", "kupi", "kud", "L", "L_d", "u_max")},
}


def residual_window(tf: float, after: float = 3.0) -> float:
    """Start of the residual-vibration window, s: ``after`` (3 s), or tf/2 for shorter runs.

    The one rule used by :func:`flexctl.step_metrics`' callers, :func:`flexctl.compare`,
    :func:`flexctl.simulate_batch` and :func:`flexctl.sweep`.
    """
    return min(after, 0.5 * tf)
