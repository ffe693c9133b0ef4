"""flexctl — model, control and analyse a single flexible-link manipulator.

Built on python-control: the link is a ``control.StateSpace`` /
``control.NonlinearIOSystem``, each controller an IO system, and the closed
loops are wired with ``control.interconnect``.
"""

from .analysis import AnalysisResult, analyze, channel_tf, pole_zero_table
from .batch import BatchResult, simulate_batch
from .beam import MAX_MODES, ModeShapes, exact_betas, exact_frequencies
from .comparison import CompareResult, compare
from .fuzzy import fuzzy_increment, fuzzy_rule_base, lukasiewicz_or, skfuzzy_increment
from .fuzzy_controller import PIDGains, equivalent_pid, fuzzy_pid
from .fuzzy_loops import (
    PAPER_FUZZY,
    FuzzyPreset,
    fast_response,
    fuzzy_loop,
    sampled_hybrid_loop,
    torque_alternation,
    tune_fuzzy,
    vibration_sign,
)
from .hybrid import SMC_LAWS, augmented_pd, coupling_signs, hybrid_loop, pi_smc
from .lqr import TorqueMatch, lqr_controller, lqr_gain, lqr_loop, lqr_weights, match_peak_torque
from .metrics import StepMetrics, step_metrics, step_metrics_arrays
from .model import PAYLOADS, SHAPES, FlexibleLink, paper_link
from .params import TABLE1, LinkParams, load_params
from .sampling import rk4_substeps, sampled, zoh_matrices
from .shaping import (
    Shaper,
    design_shaper,
    residual_vibration,
    shape_reference,
    shaped_response,
    shaped_step,
    zv_shaper,
    zvd_shaper,
)
from .shaping import convolve as convolve_shapers
from .simulation import SimulationError, simulate
from .sweeps import SweepInterrupted, SweepResult, resume_sweep, sweep
from .zeros import is_minimum_phase, siso, transmission_zeros

__version__ = "0.1.0"

__all__ = [
    "__version__",
    # model
    "LinkParams",
    "TABLE1",
    "load_params",
    "FlexibleLink",
    "paper_link",
    "SHAPES",
    "PAYLOADS",
    "MAX_MODES",
    "ModeShapes",
    "exact_frequencies",
    "exact_betas",
    "transmission_zeros",
    "is_minimum_phase",
    "siso",
    # fuzzy (PI+D)
    "fuzzy_increment",
    "fuzzy_rule_base",
    "skfuzzy_increment",
    "lukasiewicz_or",
    "fuzzy_pid",
    "equivalent_pid",
    "PIDGains",
    "fuzzy_loop",
    "sampled_hybrid_loop",
    "fast_response",
    "PAPER_FUZZY",
    "FuzzyPreset",
    "tune_fuzzy",
    "vibration_sign",
    "torque_alternation",
    # hybrid controller
    "augmented_pd",
    "pi_smc",
    "hybrid_loop",
    "coupling_signs",
    "SMC_LAWS",
    # simulation and metrics
    "simulate",
    "SimulationError",
    "step_metrics",
    "StepMetrics",
    # speed and scale
    "simulate_batch",
    "BatchResult",
    "step_metrics_arrays",
    "sweep",
    "resume_sweep",
    "SweepResult",
    "SweepInterrupted",
    # paper reproduction
    "compare",
    "CompareResult",
    # sampled-data
    "sampled",
    "rk4_substeps",
    "zoh_matrices",
    # analysis
    "analyze",
    "AnalysisResult",
    "channel_tf",
    "pole_zero_table",
    # beyond the paper: input shaping and LQR
    "Shaper",
    "zv_shaper",
    "zvd_shaper",
    "convolve_shapers",
    "design_shaper",
    "residual_vibration",
    "shape_reference",
    "shaped_step",
    "shaped_response",
    "lqr_weights",
    "lqr_gain",
    "lqr_controller",
    "lqr_loop",
    "match_peak_torque",
    "TorqueMatch",
]
