"""The package's shape (issues 11, 22): one-way layers, the deprecated 0.1 paths, one vocabulary.

The layer table below is the architecture of ARCHITECTURE.md; a test parses every import of
every module (function-level imports included) and fails on one that points up a layer.
"""

import ast
import importlib
import re
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

import flexctl
from flexctl._moved import MOVED, REMOVAL

ROOT = Path(flexctl.__file__).resolve().parent
REPO = ROOT.parent

#: Layer of each top-level module or subpackage: a module may import its own layer and below.
LAYERS = {
    # 0: words, checks, numerics and display helpers, no physics
    "vocabulary": 0, "_validate": 0, "_guards": 0, "_ops": 0, "_sentinel": 0, "_wiring": 0,
    "_moved": 0, "_lazy": 0, "_trace": 0, "_pickling": 0, "guards": 0, "readout": 0, "progress": 0,
    "sampling": 0,
    "plant": 1,          # parameters, beam, model
    "controllers": 2,    # the laws and their IO blocks
    "loops": 3,          # every closed loop (interconnect) and its LoopSpec
    "sim": 4,            # simulation, metrics, batch front end and engines
    "analysis": 5,       # linear analysis
    "studies": 6,        # compare, sweeps, tuning, figures, tables
    "rig": 7,            # identification and C export
    "cli": 8,
    # the deprecated 0.1 paths (flexctl/batch.py, ...): shims above everything, imported by nothing
    **{old: 9 for old in MOVED},
}
#: Modules above their package's layer: the controller registry and LQG build closed loops.
MODULE_LAYERS = {("controllers", "registry"): 3, ("controllers", "lqg"): 3}

#: Public names of the modules that were split, as their __all__ read before 0.2.
SPLIT_BEFORE = {
    "hybrid": ["augmented_pd", "pi_smc", "augmented_pd_torque", "smc_surface", "pi_smc_torque",
               "pi_smc_rate", "hybrid_loop", "coupling_signs", "predicted_offset", "OffsetPrediction",
               "SMC_LAWS", "LAW_DESCRIPTIONS", "ACTUATIONS", "PLANTS", "DEFAULT_WASHOUT",
               "DEFAULT_RESET_TIME"],
    "fuzzy_loops": ["FuzzyBlockGains", "FuzzyDesign", "FuzzyPreset", "FuzzyTuning", "Alternation",
                    "PAPER_FUZZY", "PAPER_FUZZY_DESIGN", "PAPER_KP", "PAPER_KD_HUB", "PAPER_KD_VIB",
                    "fuzzy_loop", "sampled_hybrid_loop", "vibration_sign", "design_preset",
                    "vibration_design", "tune_fuzzy", "hybrid_peak_torque", "torque_alternation"],
    "lqr": ["lqr_weights", "lqr_gain", "lqr_controller", "lqr_loop", "match_peak_torque", "TorqueMatch",
            "LQR_PLANTS"],
    "shaping": ["Shaper", "Modes", "zv_shaper", "zvd_shaper", "convolve", "residual_vibration",
                "mode_parameters", "design_shaper", "shape_reference", "shaped_step", "shaped_response",
                "SHAPER_KINDS", "HOLDS"],
}
#: Names removed in 0.2 (CHANGELOG.md says why and what replaces them).
REMOVED = {"fuzzy_loops": ["fast_response"], "hybrid": ["SOLVER_ATTR", "STEP_ATTR"]}


def _modules():
    for p in sorted(ROOT.rglob("*.py")):
        rel = p.relative_to(ROOT).with_suffix("").parts
        if rel != ("__init__",):
            yield p, rel


def _imports(path, rel):
    """(line, target top-level name) of every flexctl-internal import in a module."""
    pkg = ["flexctl", *rel[:-1]]
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level:
            base = pkg[:len(pkg) - (node.level - 1)]
            target = base + (node.module.split(".") if node.module else [])
            heads = [target[1]] if len(target) > 1 else [a.name for a in node.names]
            for h in heads:
                yield node.lineno, h
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("flexctl."):
            yield node.lineno, node.module.split(".")[1]
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("flexctl."):
                    yield node.lineno, a.name.split(".")[1]


def _compat_lines(path):
    """Lines of the compat hooks (``__getattr__`` of a package __init__), exempt from the layers."""
    if path.name != "__init__.py":
        return set()
    out = set()
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.FunctionDef) and node.name == "__getattr__":
            out |= set(range(node.lineno, node.end_lineno + 1))
    return out


def test_every_module_has_a_layer_and_imports_only_its_own_or_lower_ones():
    bad = []
    for path, rel in _modules():
        assert rel[0] in LAYERS, f"{path}: not in the layer table of tests/test_layout.py"
        mine = MODULE_LAYERS.get(rel[:2], LAYERS[rel[0]])
        exempt = _compat_lines(path)
        for line, head in _imports(path, rel):
            if head in LAYERS and LAYERS[head] > mine and line not in exempt:
                bad.append(f"{path.relative_to(REPO)}:{line} (layer {mine}) imports {head} "
                           f"(layer {LAYERS[head]})")
    assert not bad, "imports pointing up a layer:\n" + "\n".join(bad)


def test_the_layer_check_catches_an_upward_import(tmp_path):
    # negative control: a controller module importing the loops is flagged
    p = tmp_path / "bad.py"
    p.write_text("from ..loops import hybrid_loop\n\ndef f():\n    from ..studies import plots\n")
    heads = [h for _, h in _imports(p, ("controllers", "bad"))]
    assert heads == ["loops", "studies"]
    assert all(LAYERS[h] > LAYERS["controllers"] for h in heads)


def _reimport(name):
    """Import ``name`` as if for the first time (its deprecation warning fires again)."""
    sys.modules.pop(name, None)
    return importlib.import_module(name)


@pytest.mark.parametrize("old", sorted(MOVED))
def test_module_paths_of_0_1_import_with_a_deprecation_warning_naming_the_new_path(old):
    target = MOVED[old]
    new = [target] if isinstance(target, str) else list(target)
    with pytest.warns(DeprecationWarning, match=rf"flexctl\.{old} is deprecated and will be removed in "
                      rf"flexctl {re.escape(REMOVAL)}: .*flexctl\.{re.escape(new[0])}"):
        _reimport(f"flexctl.{old}")
    mod = importlib.import_module(f"flexctl.{old}")
    if isinstance(target, str):
        # the same module object: monkeypatching either name patches both
        assert mod is importlib.import_module(f"flexctl.{target}")
        assert mod.__spec__.name == f"flexctl.{target}"
    else:
        homes = [importlib.import_module(f"flexctl.{t}") for t in target]
        assert sorted(mod.__all__) == sorted(SPLIT_BEFORE[old])
        for name in SPLIT_BEFORE[old]:
            # the very object of the module it moved to
            assert any(getattr(h, name, None) is getattr(mod, name) for h in homes), (old, name)
        for name in REMOVED.get(old, ()):
            assert not hasattr(mod, name), (old, name)


def test_the_deprecation_warning_points_at_the_importing_line():
    # the warning is attributed to the user's import (so Python's default filters show it), not to
    # the import machinery
    with pytest.warns(DeprecationWarning) as rec:
        _reimport("flexctl.hybrid")
    assert rec[0].filename == __file__
    sys.modules.pop("flexctl.sweeps", None)
    vars(flexctl).pop("sweeps", None)
    with pytest.warns(DeprecationWarning) as rec:       # through flexctl's own __getattr__ as well
        assert flexctl.sweeps is flexctl.studies.sweeps
    assert rec[0].filename == __file__


def test_old_paths_reach_the_same_objects_as_the_new_ones():
    with pytest.warns(DeprecationWarning):
        sys.modules.pop("flexctl.batch", None)
        from flexctl.batch import simulate_batch as a
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        import flexctl.sweeps  # noqa: F401
        from flexctl.hybrid import hybrid_loop as c
        from flexctl.hybrid import pi_smc as e

    from flexctl.loops import hybrid_loop as d
    from flexctl.sim.batch import simulate_batch as b

    assert a is b is flexctl.simulate_batch and c is d is flexctl.hybrid_loop
    assert e is flexctl.pi_smc
    assert flexctl.sweeps.parse_range is flexctl.studies.sweeps.parse_range


def test_import_flexctl_and_its_short_attributes_emit_no_warning():
    code = ("import warnings; warnings.simplefilter('error'); import flexctl; "
            "flexctl.plots.style; flexctl.frames; flexctl.identify.fit_link; flexctl.simulate_batch; "
            "import flexctl.studies.plots, flexctl.rig.identify; "
            "assert flexctl.identify is flexctl.rig.identify and flexctl.plots is flexctl.studies.plots")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr


def test_the_labs_tests_and_docs_use_only_the_new_paths():
    old = "|".join(sorted(MOVED, key=len, reverse=True))
    pattern = re.compile(rf"\bflexctl\.({old})(?![\w\\.])|\bflexctl\.({old})\.\w"
                         rf"|from flexctl import [^\n]*\b({old})\b")
    # negative control: the pattern sees each way of writing an old path, and not the new ones
    assert [bool(pattern.search(t)) for t in (
        "from flexctl.batch import x", "flexctl.params.TABLE1", "import flexctl.hybrid",
        "from flexctl import shaping", "flexctl.sim.batch", "flexctl.hybrid_loop(",
        "flexctl.fuzzy\\_pid")] == [True] * 4 + [False] * 3
    allowed = {"plots", "frames", "identify"}     # short attributes of flexctl (see flexctl.__init__)
    files = [*REPO.glob("notebooks/*.ipynb"), *REPO.glob("benchmarks/**/*.py"), *REPO.glob("docs/*.rst"),
             REPO / "README.md",
             *(p for p in REPO.glob("tests/*.py") if p.name != "test_layout.py")]
    bad = []
    for path in files:
        for n, line in enumerate(path.read_text().splitlines(), 1):
            for m in pattern.finditer(line):
                name = m.group(1) or m.group(2) or m.group(3)
                if name not in allowed and "0.1" not in line:
                    bad.append(f"{path.relative_to(REPO)}:{n}: {line.strip()[:100]}")
    assert not bad, "0.1 paths still in use:\n" + "\n".join(bad)


def test_removed_names_are_in_the_changelog():
    log = (REPO / "CHANGELOG.md").read_text()
    for names in REMOVED.values():
        for name in names:
            assert f"`{name}`" in log, name
    for old in MOVED:
        assert f"`flexctl.{old}`" in log, old


def test_law_and_choice_words_are_defined_once_in_the_vocabulary():
    """No module but vocabulary.py assigns a tuple of law or choice words."""
    from flexctl import vocabulary

    words = {w for name in ("SMC_LAWS", "LOOPS", "PLANTS", "ACTUATIONS", "SHAPES", "PAYLOADS", "PLANT_KINDS")
             for w in getattr(vocabulary, name)}
    literal = re.compile(r"^[A-Z_]+ = \((\"[a-z-]+\",? ?)+\)", re.M)
    offenders = []
    for path, _ in _modules():
        if path.name == "vocabulary.py":
            continue
        for m in literal.finditer(path.read_text()):
            found = set(re.findall(r'"([a-z-]+)"', m.group(0)))
            if found and found <= words:
                offenders.append(f"{path.relative_to(REPO)}: {m.group(0)}")
    assert not offenders, "\n".join(offenders)


def _str_literal(node) -> bool:
    """A tuple or list literal of two or more strings."""
    return (isinstance(node, (ast.Tuple, ast.List)) and len(node.elts) >= 2
            and all(isinstance(e, ast.Constant) and isinstance(e.value, str) for e in node.elts))


def _choice_offenders(source: str) -> list[str]:
    """Choice lists given as literals: the choices of ``check_choice`` and of argparse ``choices=``
    written out, or a name bound to a literal tuple of strings in the same module (at any level)."""
    tree = ast.parse(source)
    literal_names = {t.id for node in ast.walk(tree) if isinstance(node, (ast.Assign, ast.AnnAssign))
                     and node.value is not None and _str_literal(node.value)
                     for t in (node.targets if isinstance(node, ast.Assign) else [node.target])
                     if isinstance(t, ast.Name)}
    out = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        fn = getattr(node.func, "id", getattr(node.func, "attr", ""))
        choices = [node.args[2]] if fn == "check_choice" and len(node.args) >= 3 else []
        choices += [k.value for k in node.keywords if k.arg == "choices"]
        for arg in choices:
            if any(_str_literal(sub) or (isinstance(sub, ast.Name) and sub.id in literal_names)
                   for sub in ast.walk(arg)):
                out.append(f"line {node.lineno}: {ast.unparse(arg)}")
    return out


def test_every_choice_list_is_one_name_of_the_vocabulary():
    """The accepted choices of every check and CLI option come from vocabulary.py, each defined once."""
    from flexctl import vocabulary

    # negative control: each way of writing a choice list out is caught
    assert len(_choice_offenders('A = ("x", "y")\ncheck_choice("a", a, A)\ncheck_choice("b", b, ("u", "v"))\n'
                                 'p.add_argument("--c", choices=("p", "q"))\n'
                                 'check_choice("d", d, tuple(B) + ("all", "none"))\n'
                                 'check_choice("e", e, SHAPES)\n')) == 4
    bad = [f"{path.relative_to(REPO)} {o}" for path, _ in _modules() if path.name != "vocabulary.py"
           for o in _choice_offenders(path.read_text())]
    assert not bad, "choice lists outside vocabulary.py:\n" + "\n".join(bad)
    # one definition each: no module rebinds a vocabulary name to a literal of its own
    words = set(vocabulary.__all__)
    again = []
    for path, _ in _modules():
        if path.name == "vocabulary.py":
            continue
        for node in ast.parse(path.read_text()).body:
            if isinstance(node, ast.Assign) and not isinstance(node.value, ast.Name):
                again += [f"{path.relative_to(REPO)}: {t.id}" for t in node.targets
                          if isinstance(t, ast.Name) and t.id in words]
    assert not again, "vocabulary names defined again:\n" + "\n".join(again)


def test_blocks_and_loops_carry_typed_specs_not_loose_attributes():
    from flexctl.controllers.hybrid import PdSpec, SmcSpec
    from flexctl.loops import LoopSpec

    link = flexctl.FlexibleLink(flexctl.TABLE1, 1)
    smc = flexctl.pi_smc(link, law="paper-saturated")
    assert isinstance(smc.spec, SmcSpec) and smc.spec.saturate and smc.spec.leak == 0.0
    assert smc.spec.coupling_sign == (-1,)
    pd = flexctl.augmented_pd(link, kp=4.0)
    assert isinstance(pd.spec, PdSpec) and pd.spec.kp == 4.0
    loop = flexctl.hybrid_loop(link, pd, smc)
    assert isinstance(loop.spec, LoopSpec) and loop.spec.smc is smc.spec and loop.spec.pd is pd.spec
    assert loop.spec.kind == "hybrid" and loop.law == "paper-saturated"
    for attr in ("flexctl_solver", "flexctl_max_step", "hybrid_blocks", "fuzzy_blocks", "washout"):
        assert not hasattr(loop, attr) and not hasattr(smc, attr), attr
    with pytest.raises(ValueError, match="law must be one of"):
        SmcSpec(law="pi")
    with pytest.raises(ValueError, match="law must be one of"):
        flexctl.controllers.hybrid.pi_smc_torque(0.5, 0.0, 1.0, 1.0, 1.0, "pi")
