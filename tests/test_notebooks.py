"""The teaching notebooks (notebooks/NN_*.ipynb) run top to bottom, and their committed outputs are current.

Design of the staleness check — the notebooks are the source, ``python notebooks/run_all.py``
regenerates their outputs (full mode, one top-to-bottom run in a fresh kernel), and this test:

1. executes every committed notebook with nbclient in *fast* mode (``FLEXCTL_FAST=1``: shorter
   simulations, fewer sweep points), so the whole suite stays within a few minutes — any cell that
   raises fails the test;
2. compares the committed notebook with that fresh run (:func:`run_all.check_outputs`):

   * the hash of the code cells stored by run_all.py equals the hash of the current code cells
     (a cell edited without rerunning the generator is caught), the stored mode is "full", the
     execution counts are 1, 2, 3, ... (one top-to-bottom run) and no output is an error;
   * every code cell has the same *structure* of outputs in both runs (stdout text, figures as
     image/png, other rich outputs by MIME type; stderr ignored);
   * every cell not tagged ``varies-with-fast`` prints the same text, numbers compared up to one
     unit of their last printed digit — so a library change that moves a printed number (a
     matrix, a frequency, a zero, a gain, a shaper) fails here until the outputs are regenerated.

   Figures are compared by presence only (PNG bytes depend on fonts and library versions), and
   the numbers of fast-dependent cells by structure only (they come from shorter runs).

3. checks what a course needs from each lab: learning goals at the top, 2–4 exercises at the
   end (then the solutions, tagged ``solution``), imports from flexctl, PNG figures, a modest
   size, and a README entry. The course kit itself (explorers, specs, solutions, the student
   version) is tested in ``tests/test_course_kit.py``.

Why not regenerate and compare bytes? Full-mode outputs take minutes and PNG bytes are not
reproducible across machines; comparing code + output structure + the mode-independent text is
exact where the outputs are deterministic and tolerant where they cannot be.
"""

import importlib.util
import re
import time
from pathlib import Path

import nbformat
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
def test_lab_runs_in_fast_mode_and_its_committed_outputs_are_current(path):
    committed = _read(path)
    fresh = _read(path)
    t0 = time.perf_counter()
    run_all.execute(fresh, fast=True)
    TIMINGS[path.stem] = time.perf_counter() - t0
    problems = run_all.check_outputs(committed, fresh)
    assert not problems, f"{path.name} is stale or broken:\n  " + "\n  ".join(problems)


def test_texts_match_up_to_number_formatting():
    assert run_all.texts_match("omega = 10.0414 rad/s", "omega =  10.04140 rad/s") is None
    assert run_all.texts_match("x = 1.5e-02", "x = 1.6e-02") is None          # last digit
    assert run_all.texts_match("x = 1.5e-02", "x = 1.7e-02") is not None
    assert run_all.texts_match("[ 0.  -0.1]", "[-0.  -0.1]") is None           # signed zero, spacing
    assert run_all.texts_match("K22 = 66.2542", "K22 = 66.2552") is not None
    assert run_all.texts_match("stable", "unstable") is not None
    assert run_all.texts_match("<Legend at 0x7f00ab>", "<Legend at 0x7f11cd>") is None


def _toy(prints, tags=()):
    """A committed-looking notebook: one code cell printing ``prints``, finalized by run_all."""
    from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook, new_output

    cell = new_code_cell("print(x)", execution_count=1,
                         outputs=[new_output("stream", name="stdout", text=prints)])
    cell.metadata["tags"] = list(tags)
    nb = new_notebook(cells=[new_markdown_cell("# Lab 0"), cell])
    return run_all.finalize(nb)


def test_check_outputs_flags_stale_numbers_edited_code_and_missing_outputs():
    import copy

    committed = _toy("K22 = 66.2542\n")
    assert run_all.check_outputs(committed, _toy("K22 =  66.25420\n")) == []
    assert any("66.2552" in p for p in run_all.check_outputs(_toy("K22 = 66.2552\n"), committed))
    # a cell tagged varies-with-fast is compared by structure only
    tagged = _toy("t_s = 4.16 s\n", tags=[run_all.FAST_TAG])
    assert run_all.check_outputs(tagged, _toy("t_s = 3.1 s\n", tags=[run_all.FAST_TAG])) == []
    # code edited after the outputs were generated
    edited = copy.deepcopy(committed)
    edited.cells[1].source = "print(x + 1)"
    assert any("code cells changed" in p for p in run_all.check_outputs(edited, edited))
    # a figure or a print missing from the committed notebook
    empty = copy.deepcopy(committed)
    empty.cells[1].outputs = []
    assert any("outputs []" in p for p in run_all.check_outputs(empty, committed))
    # outputs from a fast-mode run are not accepted as committed
    fast = run_all.finalize(copy.deepcopy(committed), mode="fast")
    assert any("mode 'fast'" in p for p in run_all.check_outputs(fast, committed))
