"""The teaching notebooks (notebooks/NN_*.ipynb) run top to bottom, their committed outputs are
current, and their key physical numbers hold.

Design of the check — the notebooks are the source, ``python notebooks/run_all.py`` regenerates
their outputs (full mode, one top-to-bottom run in a fresh kernel), and this test:

1. executes every committed notebook with nbclient in *fast* mode (``FLEXCTL_FAST=1``: shorter
   simulations, fewer sweep points), so the whole suite stays within a few minutes — any cell that
   raises fails the test;
2. compares the committed notebook with that fresh run (:func:`run_all.check_outputs`): the hash
   of the code cells stored by run_all.py equals the hash of the current code cells (a cell edited
   without rerunning the generator is caught), the stored mode is "full", the execution counts
   are 1, 2, 3, ... (one top-to-bottom run), no output is an error, and every code cell has the
   same *structure* of outputs in both runs (stdout text, figures as image/png, other rich outputs
   by MIME type; stderr ignored);
3. evaluates each lab's key physical numbers (``notebooks/key_numbers.py``, 3–12 per lab: M_θθ,
   K₂₂, exact frequencies, the RHP tip zero, settling times of the rigid design's closed form,
   shaper impulse times, identified parameters against the rig's truth, the exported C's torque
   against Python's ...) in the fresh run's kernel, right after the cell that computes them
   (:func:`run_all.measure`), and requires each within its physical tolerance of an independent
   truth (a closed form — recomputed here by hand —, the README's course-kit checks, the GUIDE);
4. checks what a course needs from each lab: learning goals at the top, 2–4 exercises at the
   end (then the solutions, tagged ``solution``), imports from flexctl, PNG figures, a modest
   size, and a README entry. The course kit itself (explorers, specs, solutions, the student
   version) is tested in ``tests/test_course_kit.py``.

The printed text is never compared with the committed one: it moves with the versions of numpy,
scipy, matplotlib or the C compiler that the registry serves (a generated C file two bytes
shorter, a least-squares fit that needs 22 evaluations instead of 19, another float formatting),
not with flexctl. ``test_printed_numbers_are_never_compared`` fails if such a comparison comes
back. Figures are compared by presence only (PNG bytes depend on fonts and library versions).
"""

import importlib.util
import re
import time
from pathlib import Path

import nbformat
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("run_all", ROOT / "notebooks" / "run_all.py")
run_all = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(run_all)

LABS = ["01_modeling", "02_poles_zeros", "03_bode_rootlocus", "04_hybrid", "05_fuzzy",
        "06_comparison", "07_beyond", "08_rig"]
PATHS = run_all.notebook_paths()
TIMINGS = {}


def _read(path):
    return nbformat.read(path, as_version=4)


def test_the_labs_are_there():
    assert [p.stem for p in PATHS] == LABS


@pytest.mark.parametrize("path", PATHS, ids=[p.stem for p in PATHS])
def test_lab_structure(path):
    nb = _read(path)
    nbformat.validate(nb)
    cells = nb.cells
    assert cells[0].cell_type == "markdown" and "Learning goals" in cells[0].source, path.name
    assert cells[0].source.lstrip().startswith("# Lab"), "first cell: '# Lab N — title'"
    # the solutions (cells tagged "solution", stripped by notebooks/make_student.py) come after
    last_md = [c for c in cells if c.cell_type == "markdown"
               and "solution" not in c.metadata.get("tags", [])][-1].source
    assert "## Exercises" in last_md, "the last markdown cell (solutions aside) holds the exercises"
    exercises = re.findall(r"^\d+\. ", last_md.split("## Exercises", 1)[1], flags=re.M)
    assert 2 <= len(exercises) <= 4, f"{len(exercises)} exercises"
    code = "\n".join(c.source for c in cells if c.cell_type == "code")
    assert "import flexctl" in code or "from flexctl" in code
    assert "%matplotlib inline" in code
    n_png = sum("image/png" in o.get("data", {}) for c in cells if c.cell_type == "code"
                for o in c.outputs)
    assert n_png >= 2, "each lab shows figures (committed as PNG)"
    assert path.stat().st_size < 1.5e6, f"{path.name} is {path.stat().st_size / 1e6:.2f} MB"


def test_total_size_of_the_committed_notebooks():
    total = sum(p.stat().st_size for p in PATHS)
    assert total < 5e6, f"{total / 1e6:.2f} MB"


def test_readme_lists_every_lab():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    section = readme.split("## Teaching labs", 1)
    assert len(section) == 2, "README has a 'Teaching labs' section"
    text = section[1].split("\n## ", 1)[0]
    for lab in LABS:
        assert f"{lab}.ipynb" in text, lab
    assert 'pip install -e ".[notebooks]"' in text and "jupyter lab notebooks/" in text
    assert "python notebooks/run_all.py" in text


@pytest.mark.parametrize("path", PATHS, ids=[p.stem for p in PATHS])
def test_lab_runs_in_fast_mode_its_outputs_are_current_and_its_key_numbers_hold(path):
    committed = _read(path)
    fresh = _read(path)
    keys = run_all.KEYS[path.stem]
    t0 = time.perf_counter()
    _, values, problems = run_all.measure(fresh, keys, fast=True)
    TIMINGS[path.stem] = time.perf_counter() - t0
    problems += run_all.check_outputs(committed, fresh, values, keys)
    assert not problems, f"{path.name} is stale or broken:\n  " + "\n  ".join(problems)
    assert [c.source for c in fresh.cells] == [c.source for c in committed.cells], "probes left behind"


# ------------------------------------------------------------------ the key numbers
def test_every_lab_has_key_numbers():
    assert sorted(run_all.KEYS) == LABS
    for lab, keys in run_all.KEYS.items():
        assert 3 <= len(keys) <= 12, lab
        names = [k.name for k in keys]
        assert len(set(names)) == len(names), lab
        for k in keys:
            assert k.lo <= k.hi and k.why, (lab, k.name)
            compile(k.expr, k.name, "eval")
            # physics, not bookkeeping: no iteration count, byte size or formatted text
            assert not re.search(r"iteration|evaluations|nfev|sizes|bytes|str\(|repr\(|format\(", k.expr), k


def _rigid_settling(band, kp=5.0, kd=5.0):
    """Settling time of θ'' + K_D θ' + K_P θ = K_P r (overdamped): last time |e| = band r, by hand."""
    from scipy.optimize import brentq

    disc = np.sqrt(kd**2 - 4 * kp)
    p1, p2 = (-kd + disc) / 2, (-kd - disc) / 2
    e = lambda t: (p2 * np.exp(p1 * t) - p1 * np.exp(p2 * t)) / (p2 - p1)  # noqa: E731
    return brentq(lambda t: e(t) - band, 0.5, 20.0, xtol=1e-12)


def _clamped_mass_k22(EI=11.82, rho=0.24, L=1.22, m_p=0.045):
    """K₂₂ = EI ∫φ''² of the first clamped-mass shape with ∫φ² = 1, from the beam's boundary-value
    problem by scipy: φ(0) = φ'(0) = 0, φ''(L) = 0 and EI φ'''(L) = -m_p ω² φ(L), ω² = EI β⁴/ρ."""
    from scipy.integrate import quad
    from scipy.optimize import brentq

    def shape(b):
        s = (np.cosh(b * L) + np.cos(b * L)) / (np.sinh(b * L) + np.sin(b * L))    # φ''(L) = 0
        phi = lambda x: np.cosh(b * x) - np.cos(b * x) - s * (np.sinh(b * x) - np.sin(b * x))  # noqa: E731
        d2 = lambda x: b**2 * (np.cosh(b * x) + np.cos(b * x) - s * (np.sinh(b * x) + np.sin(b * x)))  # noqa: E731
        d3 = b**3 * (np.sinh(b * L) - np.sin(b * L) - s * (np.cosh(b * L) + np.cos(b * L)))
        return phi, d2, d3

    def tip(b):
        phi, _, d3 = shape(b)
        return d3 + m_p * b**4 / rho * phi(L)

    beta = brentq(tip, 0.5 / L, 1.875 / L, xtol=1e-14)
    phi, d2, _ = shape(beta)
    norm = quad(lambda x: phi(x) ** 2, 0, L, epsabs=1e-14)[0]
    return EI * quad(lambda x: d2(x) ** 2, 0, L, epsabs=1e-14)[0] / norm


def test_the_truths_of_the_key_numbers_are_their_closed_forms():
    kn = run_all.key_numbers
    assert kn.M_RIGID == pytest.approx(1.35 + 0.24 * 1.22**3 / 3 + 0.045 * 1.22**2, rel=1e-15)
    assert round(kn.M_RIGID, 4) == 1.5622                      # README, GUIDE
    assert kn.PEAK_PD == pytest.approx(5.0 * kn.M_RIGID, rel=1e-15)
    assert _rigid_settling(0.05) == pytest.approx(kn.TS5_RIGID, abs=1e-6)
    assert _rigid_settling(0.02) == pytest.approx(kn.TS2_RIGID, abs=1e-6)
    assert round(_rigid_settling(0.05), 2) == 2.51 and round(_rigid_settling(0.02), 2) == 3.18  # GUIDE
    assert _clamped_mass_k22() == pytest.approx(kn.K22, abs=1e-5)
    assert round(kn.K22, 2) == 66.25                           # README


def _toy(prints, tags=(), figure=False, mode="full"):
    """A committed-looking notebook: one code cell printing ``prints`` (and a figure), finalized."""
    from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook, new_output

    outputs = [new_output("stream", name="stdout", text=prints)]
    if figure:
        outputs.append(new_output("display_data", data={"image/png": "iVBORw0KGgo=",
                                                        "text/plain": "<Figure size 640x480 with 1 Axes>"}))
    cell = new_code_cell("print(x)", execution_count=1, outputs=outputs)
    cell.metadata["tags"] = list(tags)
    nb = new_notebook(cells=[new_markdown_cell("# Lab 0"), cell])
    return run_all.finalize(nb, mode)


_DIGITS = re.compile(r"\d+")


def _perturbed(nb):
    """A copy whose printed numbers all differ: each digit shifted by 3, one digit more per number
    (3663 -> 69967, 19 -> 427), in every stdout stream and text/plain result."""
    import copy

    shift = lambda m: "".join(str((int(d) + 3) % 10) for d in m.group()) + "7"  # noqa: E731
    out = copy.deepcopy(nb)
    for cell in out.cells:
        for o in cell.get("outputs", []):
            if o.output_type == "stream":
                o.text = _DIGITS.sub(shift, o.text)
            elif "text/plain" in o.get("data", {}):
                o.data["text/plain"] = _DIGITS.sub(shift, o.data["text/plain"])
    return out


@pytest.mark.parametrize("path", PATHS, ids=[p.stem for p in PATHS])
def test_printed_numbers_are_never_compared(path):
    """Every number printed by a lab, changed: the check must not see it (library versions move
    printed numbers — C sizes, optimizer evaluation counts, formatting —; the physics is checked
    by the key numbers instead)."""
    committed = _read(path)
    perturbed = _perturbed(committed)
    texts = lambda nb: [o.get("text", "") for c in nb.cells for o in c.get("outputs", [])]  # noqa: E731
    changed = sum(a != b for a, b in zip(texts(committed), texts(perturbed), strict=True))
    assert changed >= 3, "the perturbation changes the printed numbers"
    assert run_all.check_outputs(perturbed, committed) == []
    assert run_all.check_outputs(committed, perturbed) == []
    # the numbers that moved with the registry's versions (lab 08: 3663 vs 3661 bytes, 19 vs 22
    # evaluations), and another formatting of the same number
    assert run_all.check_outputs(_toy("rig_hybrid.c: 3663 bytes, 19 evaluations\n"),
                                 _toy("rig_hybrid.c: 3661 bytes, 22 evaluations\n")) == []
    assert run_all.check_outputs(_toy("K22 = 66.2542\n"), _toy("K22 =  66.25420 (N/m^2)\n")) == []


def test_check_outputs_catches_edited_code_missing_figures_errors_and_fast_outputs():
    import copy

    from nbformat.v4 import new_output

    committed = _toy("K22 = 66.2542\n", figure=True)
    assert run_all.check_outputs(committed, copy.deepcopy(committed)) == []
    # code edited after the outputs were generated
    edited = copy.deepcopy(committed)
    edited.cells[1].source = "print(x + 1)"
    assert any("code cells changed" in p for p in run_all.check_outputs(edited, edited))
    assert any("different code cells" in p for p in run_all.check_outputs(committed, edited))
    # a figure missing from the committed notebook, or from the fresh run
    no_fig = copy.deepcopy(committed)
    no_fig.cells[1].outputs = no_fig.cells[1].outputs[:1]
    assert any("image/png" in p for p in run_all.check_outputs(no_fig, committed))
    assert any("image/png" in p for p in run_all.check_outputs(committed, no_fig))
    # a print missing
    silent = copy.deepcopy(committed)
    silent.cells[1].outputs = silent.cells[1].outputs[1:]
    assert any("stream:stdout" in p for p in run_all.check_outputs(silent, committed))
    # an error output, committed or fresh
    broken = copy.deepcopy(committed)
    broken.cells[1].outputs.append(new_output("error", ename="ValueError", evalue="kp", traceback=[]))
    assert any("error output in the committed" in p for p in run_all.check_outputs(broken, committed))
    assert any("error output in the fresh run" in p for p in run_all.check_outputs(committed, broken))
    # outputs from a fast-mode run are not accepted as committed, nor an out-of-order run
    fast = run_all.finalize(copy.deepcopy(committed), mode="fast")
    assert any("mode 'fast'" in p for p in run_all.check_outputs(fast, committed))
    twice = copy.deepcopy(committed)
    twice.cells[1].execution_count = 2
    assert any("execution counts" in p for p in run_all.check_outputs(twice, committed))


def test_check_keys_catches_a_wrong_missing_or_failing_key_number():
    near, within = run_all.key_numbers.near, run_all.key_numbers.within
    keys = (near("K22", "model.stiffness_matrix()[1, 1]", 66.2542, 1e-3, "README"),
            within("z", "abs(z)", -3.0, 3.0, "standard errors"),
            within("C", "dtau", 0.0, 1e-12, "last bit", optional=True))
    good = {"K22": 66.2545, "z": -2.9, "C": None}
    assert run_all.check_keys(good, keys) == []
    assert run_all.check_outputs(_toy("x\n"), _toy("x\n"), good, keys) == []
    bad = run_all.check_keys({"K22": 31.6931, "z": 3.5, "C": 1e-9}, keys)
    assert len(bad) == 3 and "K22" in bad[0] and "31.6931" in bad[0] and "README" in bad[0]
    assert any("key number 'K22'" in p for p in
               run_all.check_outputs(_toy("x\n"), _toy("x\n"), {"K22": 66.3, "z": 0.0}, keys))
    missing = run_all.check_keys({"z": float("nan"), "C": None}, keys)
    assert len(missing) == 2 and "not measured" in missing[0] and "nan" in missing[1]
    failing = run_all.check_keys({"K22": "NameError: name 'model' is not defined", "z": 0.0}, keys)
    assert len(failing) == 2 and "NameError" in failing[0]
    assert run_all.check_keys({"K22": None}, keys[:1]) != []          # None only where optional


def test_measure_evaluates_each_key_after_its_cell_and_leaves_the_notebook_as_it_was():
    from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

    nb = new_notebook(cells=[new_markdown_cell("# Lab 0"), new_code_cell("x = 1.5\nprint('one')"),
                             new_code_cell("x = 2.5\nprint('two')")])
    nb.metadata["kernelspec"] = {"name": run_all.KERNEL, "display_name": "Python 3", "language": "python"}
    near = run_all.key_numbers.near
    keys = (near("x after cell 1", "x", 1.5, 0, "", after="x = 1.5"), near("x at the end", "x", 2.5, 0, ""),
            near("fails", "undefined_name", 0, 0, ""), near("lost", "x", 0, 0, "", after="x = 9"),
            near("none", "None", 0, 0, ""))
    _, values, problems = run_all.measure(nb, keys)
    assert values["x after cell 1"] == 1.5 and values["x at the end"] == 2.5
    assert values["fails"].startswith("NameError") and values["none"] is None and "lost" not in values
    assert problems == ["key number 'lost': no code cell contains 'x = 9'"]
    assert [c.source for c in nb.cells][1:] == ["x = 1.5\nprint('one')", "x = 2.5\nprint('two')"]
    assert [o.text for c in nb.cells[1:] for o in c.outputs] == ["one\n", "two\n"]


_WORDS = {7: "seven", 8: "eight", 9: "nine", 10: "ten"}


def test_the_lab_count_is_the_same_everywhere():
    """README (the labs section, its course-kit table, the documentation section) and the docs
    state the number of labs there are, and the course-kit table has a row for each."""
    word = _WORDS[len(LABS)]
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    labs = readme.split("## Teaching labs", 1)[1].split("\n## ", 1)[0]
    assert labs.lstrip().startswith(f"{word.capitalize()} Jupyter notebooks")
    table = labs.split("| lab | time |", 1)[1].split("\n\n", 1)[0]
    assert [re.match(r"\| `(\w+)` \|", row).group(1) for row in table.splitlines()[2:]] == LABS
    docs = readme.split("## Documentation", 1)[1].split("\n## ", 1)[0]
    assert f"the {word} labs" in docs
    index = (ROOT / "docs" / "index.rst").read_text(encoding="utf-8")
    assert f"({word} Jupyter labs)" in index
    for other in set(_WORDS.values()) - {word}:
        assert f"{other} labs" not in (labs + docs + index).lower()


def test_modal_coordinates_are_labelled_in_m_to_the_three_halves():
    """w = φ δ in m with ∫φ² dx = 1: φ in m^-1/2 (flexctl.plant.beam: φ⁽ᵏ⁾ in 1/m^(k+1/2)),
    so δ is in m^3/2 (and m22 = ρ∫φ² + m_p φ(L)² in kg/m makes ½ m22 δ̇² an energy)."""
    labels = [line for p in PATHS for c in _read(p).cells if c.cell_type == "code"
              for line in c.source.splitlines() if "set_xlabel" in line or "set_ylabel" in line]
    delta = [line for line in labels if "delta" in line and "(m" in line]
    assert delta and all("m$^{3/2}$" in line for line in delta), delta
    assert all("m$^{-1/2}$" in line for line in labels if "varphi_i(x)$" in line)
