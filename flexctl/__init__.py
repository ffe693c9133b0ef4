"""flexctl — model, control and analyse a single flexible-link manipulator.

Built on python-control: the link is a ``control.StateSpace`` /
``control.NonlinearIOSystem``, each controller an IO system, and the closed
loops are wired with ``control.interconnect``.
"""

import importlib
import importlib.util

__version__ = "0.2.0"

#: Public name → (module, attribute). The package imports lazily (PEP 562, as scipy
#: does): ``import flexctl`` and ``flexctl --help`` load no numpy or python-control; the first
#: access to a name imports its module.
_LAZY = {
    "AnalysisResult": ("studies.analyze", "AnalysisResult"),
    "analyze": ("studies.analyze", "analyze"),
    "channel_tf": ("analysis.pole_zero", "channel_tf"),
    "pole_zero_table": ("analysis.pole_zero", "pole_zero_table"),
    "BatchResult": ("sim.batch", "BatchResult"),
    "simulate_batch": ("sim.batch", "simulate_batch"),
    "MAX_MODES": ("vocabulary", "MAX_MODES"),
    "ModeShapes": ("plant.beam", "ModeShapes"),
    "exact_betas": ("plant.beam", "exact_betas"),
    "exact_frequencies": ("plant.beam", "exact_frequencies"),
    "CompareResult": ("studies.comparison", "CompareResult"),
    "compare": ("studies.comparison", "compare"),
    "fuzzy_increment": ("controllers.fuzzy", "fuzzy_increment"),
    "fuzzy_rule_base": ("controllers.fuzzy", "fuzzy_rule_base"),
    "lukasiewicz_or": ("controllers.fuzzy", "lukasiewicz_or"),
    "skfuzzy_increment": ("controllers.fuzzy", "skfuzzy_increment"),
    "PIDGains": ("controllers.fuzzy_pid", "PIDGains"),
    "equivalent_pid": ("controllers.fuzzy_pid", "equivalent_pid"),
    "fuzzy_pid": ("controllers.fuzzy_pid", "fuzzy_pid"),
    "PAPER_FUZZY": ("controllers.presets", "PAPER_FUZZY"),
    "FuzzyPreset": ("controllers.presets", "FuzzyPreset"),
    "fuzzy_loop": ("loops", "fuzzy_loop"),
    "sampled_hybrid_loop": ("loops", "sampled_hybrid_loop"),
    "torque_alternation": ("sim.metrics", "torque_alternation"),
    "tune_fuzzy": ("studies.tuning", "tune_fuzzy"),
    "vibration_sign": ("controllers.presets", "vibration_sign"),
    "SMC_LAWS": ("vocabulary", "SMC_LAWS"),
    "augmented_pd": ("controllers.hybrid", "augmented_pd"),
    "coupling_signs": ("controllers.hybrid", "coupling_signs"),
    "hybrid_loop": ("loops", "hybrid_loop"),
    "pi_smc": ("controllers.hybrid", "pi_smc"),
    "TorqueMatch": ("studies.tuning", "TorqueMatch"),
    "lqr_controller": ("controllers.lqr", "lqr_controller"),
    "lqr_gain": ("controllers.lqr", "lqr_gain"),
    "lqr_loop": ("loops", "lqr_loop"),
    "lqr_weights": ("controllers.lqr", "lqr_weights"),
    "Controller": ("controllers.registry", "Controller"),
    "register_controller": ("controllers.registry", "register"),
    "get_controller": ("controllers.registry", "get"),
    "controller_names": ("controllers.registry", "names"),
    "LqgSpec": ("controllers.lqg", "LqgSpec"),
    "lqg_design": ("controllers.lqg", "lqg_design"),
    "lqg_loop": ("controllers.lqg", "lqg_loop"),
    "match_peak_torque": ("studies.tuning", "match_peak_torque"),
    "StepMetrics": ("sim.metrics", "StepMetrics"),
    "step_metrics": ("sim.metrics", "step_metrics"),
    "step_metrics_arrays": ("sim.metrics", "step_metrics_arrays"),
    "PAYLOADS": ("vocabulary", "PAYLOADS"),
    "SHAPES": ("vocabulary", "SHAPES"),
    "FlexibleLink": ("plant.model", "FlexibleLink"),
    "Plant": ("plant.base", "Plant"),
    "PlantStack": ("plant.base", "PlantStack"),
    "stack_plants": ("plant.base", "stack_plants"),
    "LumpedParams": ("plant.lumped", "LumpedParams"),
    "LumpedFlexLink": ("plant.lumped", "LumpedFlexLink"),
    "plant_class": ("plant.registry", "plant_class"),
    "PLANT_KINDS": ("vocabulary", "PLANT_KINDS"),
    "paper_link": ("plant.model", "paper_link"),
    "TABLE1": ("plant.params", "TABLE1"),
    "LinkParams": ("plant.params", "LinkParams"),
    "load_params": ("plant.params", "load_params"),
    "parse_params": ("plant.params", "parse_params"),
    "rk4_substeps": ("sampling", "rk4_substeps"),
    "sampled": ("sampling", "sampled"),
    "zoh_matrices": ("sampling", "zoh_matrices"),
    "Shaper": ("controllers.shaping", "Shaper"),
    "design_shaper": ("controllers.shaping", "design_shaper"),
    "residual_vibration": ("controllers.shaping", "residual_vibration"),
    "shape_reference": ("controllers.shaping", "shape_reference"),
    "shaped_response": ("sim.shaped", "shaped_response"),
    "shaped_step": ("controllers.shaping", "shaped_step"),
    "zv_shaper": ("controllers.shaping", "zv_shaper"),
    "zvd_shaper": ("controllers.shaping", "zvd_shaper"),
    "convolve_shapers": ("controllers.shaping", "convolve"),
    "SimulationError": ("sim.simulation", "SimulationError"),
    "simulate": ("sim.simulation", "simulate"),
    "SweepResult": ("studies.sweeps", "SweepResult"),
    "sweep": ("studies.sweeps", "sweep"),
    "resume_sweep": ("studies.sweeps", "resume_sweep"),
    "SweepInterrupted": ("studies.sweeps", "SweepInterrupted"),
    "is_minimum_phase": ("analysis.zeros", "is_minimum_phase"),
    "siso": ("analysis.zeros", "siso"),
    "transmission_zeros": ("analysis.zeros", "transmission_zeros"),
    "TABLE1_CENTROIDAL_JP": ("plant.params", "TABLE1_CENTROIDAL_JP"),
    "DE_LUCA_SICILIANO_1989": ("plant.params", "DE_LUCA_SICILIANO_1989"),
    "from_imperial": ("plant.params", "from_imperial"),
    "ACTUATIONS": ("vocabulary", "ACTUATIONS"),
    "LAW_DESCRIPTIONS": ("vocabulary", "LAW_DESCRIPTIONS"),
    "predicted_offset": ("analysis.offset", "predicted_offset"),
    "OffsetPrediction": ("analysis.offset", "OffsetPrediction"),
    "hybrid_peak_torque": ("studies.tuning", "hybrid_peak_torque"),
    "free_vibration": ("rig.identify", "free_vibration"),
    "FreeVibration": ("rig.identify", "FreeVibration"),
    "invert_frequency": ("rig.identify", "invert_frequency"),
    "fit_link": ("rig.identify", "fit_link"),
    "LinkFit": ("rig.identify", "LinkFit"),
    "RigRecord": ("rig.identify", "RigRecord"),
    "export_c": ("rig.codegen", "export_c"),
    "ExportedC": ("rig.codegen", "ExportedC"),
    "CController": ("rig.codegen", "CController"),
    "run_closed_loop": ("rig.codegen", "run_closed_loop"),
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
    "parse_params",
    "FlexibleLink",
    "paper_link",
    # any plant: the protocol, the lumped link, the registry
    "Plant",
    "PlantStack",
    "stack_plants",
    "LumpedParams",
    "LumpedFlexLink",
    "plant_class",
    "PLANT_KINDS",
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
    "LqgSpec",
    "lqg_design",
    "lqg_loop",
    # the controller registry: every controller by name (compare, sweep, the CLI, export_c)
    "Controller",
    "register_controller",
    "get_controller",
    "controller_names",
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

#: Submodules reachable as short attributes without an import (``flexctl.plots.style(...)``,
#: ``flexctl.identify.fit_link``) → their module.
_SUBMODULES = {"plots": "studies.plots", "frames": "studies.frames", "readout": "readout",
               "guards": "guards", "identify": "rig.identify"}


def __getattr__(name):
    if name in _SUBMODULES:
        value = importlib.import_module(f".{_SUBMODULES[name]}", __name__)
        globals()[name] = value
        return value
    try:
        module, attr = _LAZY[name]
    except KeyError:
        # a submodule reached as an attribute (flexctl.studies), as before the lazy import; a 0.1 path
        # (flexctl.batch) imports its deprecated shim, which warns (flexctl._moved)
        if not name.startswith("_") and importlib.util.find_spec(f"{__name__}.{name}") is not None:
            return importlib.import_module(f".{name}", __name__)
        raise AttributeError(f"module 'flexctl' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(f".{module}", __name__), attr)
    globals()[name] = value          # cache: later look-ups are plain attribute access
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
