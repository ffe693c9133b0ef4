"""flexctl — model, control and analyse a single flexible-link manipulator.

Built on python-control: the link is a ``control.StateSpace`` /
``control.NonlinearIOSystem``, each controller an IO system, and the closed
loops are wired with ``control.interconnect``.
"""

import importlib
import importlib.util

__version__ = "0.1.0"

#: Public name → (module, attribute). The package imports lazily (PEP 562, as scipy
#: does): ``import flexctl`` and ``flexctl --help`` load no numpy or python-control; the first
#: access to a name imports its module.
_LAZY = {
    "AnalysisResult": ("analysis", "AnalysisResult"),
    "analyze": ("analysis", "analyze"),
    "channel_tf": ("analysis", "channel_tf"),
    "pole_zero_table": ("analysis", "pole_zero_table"),
    "BatchResult": ("batch", "BatchResult"),
    "simulate_batch": ("batch", "simulate_batch"),
    "MAX_MODES": ("beam", "MAX_MODES"),
    "ModeShapes": ("beam", "ModeShapes"),
    "exact_betas": ("beam", "exact_betas"),
    "exact_frequencies": ("beam", "exact_frequencies"),
    "CompareResult": ("comparison", "CompareResult"),
    "compare": ("comparison", "compare"),
    "fuzzy_increment": ("fuzzy", "fuzzy_increment"),
    "fuzzy_rule_base": ("fuzzy", "fuzzy_rule_base"),
    "lukasiewicz_or": ("fuzzy", "lukasiewicz_or"),
    "skfuzzy_increment": ("fuzzy", "skfuzzy_increment"),
    "PIDGains": ("fuzzy_controller", "PIDGains"),
    "equivalent_pid": ("fuzzy_controller", "equivalent_pid"),
    "fuzzy_pid": ("fuzzy_controller", "fuzzy_pid"),
    "PAPER_FUZZY": ("fuzzy_loops", "PAPER_FUZZY"),
    "FuzzyPreset": ("fuzzy_loops", "FuzzyPreset"),
    "fast_response": ("fuzzy_loops", "fast_response"),
    "fuzzy_loop": ("fuzzy_loops", "fuzzy_loop"),
    "sampled_hybrid_loop": ("fuzzy_loops", "sampled_hybrid_loop"),
    "torque_alternation": ("fuzzy_loops", "torque_alternation"),
    "tune_fuzzy": ("fuzzy_loops", "tune_fuzzy"),
    "vibration_sign": ("fuzzy_loops", "vibration_sign"),
    "SMC_LAWS": ("hybrid", "SMC_LAWS"),
    "augmented_pd": ("hybrid", "augmented_pd"),
    "coupling_signs": ("hybrid", "coupling_signs"),
    "hybrid_loop": ("hybrid", "hybrid_loop"),
    "pi_smc": ("hybrid", "pi_smc"),
    "TorqueMatch": ("lqr", "TorqueMatch"),
    "lqr_controller": ("lqr", "lqr_controller"),
    "lqr_gain": ("lqr", "lqr_gain"),
    "lqr_loop": ("lqr", "lqr_loop"),
    "lqr_weights": ("lqr", "lqr_weights"),
    "match_peak_torque": ("lqr", "match_peak_torque"),
    "StepMetrics": ("metrics", "StepMetrics"),
    "step_metrics": ("metrics", "step_metrics"),
    "step_metrics_arrays": ("metrics", "step_metrics_arrays"),
    "PAYLOADS": ("model", "PAYLOADS"),
    "SHAPES": ("model", "SHAPES"),
    "FlexibleLink": ("model", "FlexibleLink"),
    "paper_link": ("model", "paper_link"),
    "TABLE1": ("params", "TABLE1"),
    "LinkParams": ("params", "LinkParams"),
    "load_params": ("params", "load_params"),
    "rk4_substeps": ("sampling", "rk4_substeps"),
    "sampled": ("sampling", "sampled"),
    "zoh_matrices": ("sampling", "zoh_matrices"),
    "Shaper": ("shaping", "Shaper"),
    "design_shaper": ("shaping", "design_shaper"),
    "residual_vibration": ("shaping", "residual_vibration"),
    "shape_reference": ("shaping", "shape_reference"),
    "shaped_response": ("shaping", "shaped_response"),
    "shaped_step": ("shaping", "shaped_step"),
    "zv_shaper": ("shaping", "zv_shaper"),
    "zvd_shaper": ("shaping", "zvd_shaper"),
    "convolve_shapers": ("shaping", "convolve"),
    "SimulationError": ("simulation", "SimulationError"),
    "simulate": ("simulation", "simulate"),
    "SweepResult": ("sweeps", "SweepResult"),
    "sweep": ("sweeps", "sweep"),
    "resume_sweep": ("sweeps", "resume_sweep"),
    "SweepInterrupted": ("sweeps", "SweepInterrupted"),
    "is_minimum_phase": ("zeros", "is_minimum_phase"),
    "siso": ("zeros", "siso"),
    "transmission_zeros": ("zeros", "transmission_zeros"),
    "TABLE1_CENTROIDAL_JP": ("params", "TABLE1_CENTROIDAL_JP"),
    "DE_LUCA_SICILIANO_1989": ("params", "DE_LUCA_SICILIANO_1989"),
    "from_imperial": ("params", "from_imperial"),
    "ACTUATIONS": ("vocabulary", "ACTUATIONS"),
    "LAW_DESCRIPTIONS": ("vocabulary", "LAW_DESCRIPTIONS"),
    "predicted_offset": ("hybrid", "predicted_offset"),
    "OffsetPrediction": ("hybrid", "OffsetPrediction"),
    "hybrid_peak_torque": ("fuzzy_loops", "hybrid_peak_torque"),
    "free_vibration": ("identify", "free_vibration"),
    "FreeVibration": ("identify", "FreeVibration"),
    "invert_frequency": ("identify", "invert_frequency"),
    "fit_link": ("identify", "fit_link"),
    "LinkFit": ("identify", "LinkFit"),
    "RigRecord": ("identify", "RigRecord"),
    "export_c": ("codegen", "export_c"),
    "ExportedC": ("codegen", "ExportedC"),
    "CController": ("codegen", "CController"),
    "run_closed_loop": ("codegen", "run_closed_loop"),
}


__all__ = [
    "__version__",
    # model
    "LinkParams",
    "TABLE1",
    "TABLE1_CENTROIDAL_JP",
    "DE_LUCA_SICILIANO_1989",
    "from_imperial",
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
    "predicted_offset",
    "OffsetPrediction",
    "SMC_LAWS",
    "LAW_DESCRIPTIONS",
    "ACTUATIONS",
    "hybrid_peak_torque",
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
    # from model to rig: identification and C export
    "identify",
    "free_vibration",
    "FreeVibration",
    "invert_frequency",
    "fit_link",
    "LinkFit",
    "RigRecord",
    "export_c",
    "ExportedC",
    "CController",
    "run_closed_loop",
]

#: Public submodules reached as attributes (``flexctl.identify.fit_link``).
_SUBMODULES = ("identify",)


#: Submodules reachable as attributes without an import (``flexctl.plots.style(...)``).
_SUBMODULES = ("plots", "frames", "readout", "guards")


def __getattr__(name):
    if name in _SUBMODULES:
        value = importlib.import_module(f".{name}", __name__)
        globals()[name] = value
        return value
    try:
        module, attr = _LAZY[name]
    except KeyError:
        # a submodule reached as an attribute (flexctl.sweeps.parse_range), as before the lazy import
        if not name.startswith("_") and importlib.util.find_spec(f"{__name__}.{name}") is not None:
            return importlib.import_module(f".{name}", __name__)
        raise AttributeError(f"module 'flexctl' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(f".{module}", __name__), attr)
    globals()[name] = value          # cache: later look-ups are plain attribute access
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
