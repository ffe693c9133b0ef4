"""The public API: every name of ``flexctl.__all__`` imports, and importing flexctl is cheap."""

import subprocess
import sys

import pytest

import flexctl

#: Names of the public API before the lazy import (issue 11): they must all still be there.
API_BEFORE = {
    "__version__", "LinkParams", "TABLE1", "load_params", "FlexibleLink", "paper_link", "SHAPES",
    "PAYLOADS", "MAX_MODES", "ModeShapes", "exact_frequencies", "exact_betas",
    "transmission_zeros", "is_minimum_phase", "siso", "fuzzy_increment", "fuzzy_rule_base",
    "skfuzzy_increment", "lukasiewicz_or", "fuzzy_pid", "equivalent_pid", "PIDGains", "fuzzy_loop",
    "sampled_hybrid_loop", "PAPER_FUZZY", "FuzzyPreset", "tune_fuzzy",
    "vibration_sign", "torque_alternation", "augmented_pd", "pi_smc", "hybrid_loop",
    "coupling_signs", "SMC_LAWS", "simulate", "SimulationError", "step_metrics", "StepMetrics",
    "simulate_batch", "BatchResult", "step_metrics_arrays", "sweep", "SweepResult", "compare",
    "CompareResult", "sampled", "rk4_substeps", "zoh_matrices", "analyze", "AnalysisResult",
    "channel_tf", "pole_zero_table", "Shaper", "zv_shaper", "zvd_shaper", "convolve_shapers",
    "design_shaper", "residual_vibration", "shape_reference", "shaped_step", "shaped_response",
    "lqr_weights", "lqr_gain", "lqr_controller", "lqr_loop", "match_peak_torque", "TorqueMatch",
}


def test_every_public_name_imports():
    assert API_BEFORE <= set(flexctl.__all__)
    assert len(set(flexctl.__all__)) == len(flexctl.__all__)
    for name in flexctl.__all__:
        assert getattr(flexctl, name) is not None, name
    assert set(flexctl.__all__) <= set(dir(flexctl))


def test_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        flexctl.nope  # noqa: B018


def _fresh(code):
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True).stdout.split()


def test_import_flexctl_does_not_import_control():
    out = _fresh("import sys, flexctl; print('control' in sys.modules, 'numpy' in sys.modules);"
                 "flexctl.TABLE1; print('control' in sys.modules);"
                 "flexctl.FlexibleLink; print('control' in sys.modules);"
                 "flexctl.FlexibleLink().linear(); print('control' in sys.modules)")
    # nothing heavy at import; LinkParams and the link's arrays need no python-control (it is
    # imported on first use, flexctl._lazy); its StateSpace does
    assert out == ["False", "False", "False", "False", "True"]


def test_cli_help_does_not_import_control():
    out = _fresh("import sys; from flexctl.cli import build_parser; build_parser();"
                 "print('control' in sys.modules, 'numpy' in sys.modules)")
    assert out == ["False", "False"]
