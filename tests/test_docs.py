"""The Sphinx site (docs/) builds with warnings as errors, and holds what it promises.

One build per session (``python -m sphinx -W --keep-going -b html docs <tmp>``, the README's
command with another output folder), in a subprocess: about 20 s on 2 cores. The labs are
rendered from their committed outputs — the build must run no notebook. That default build is
the public site, the **student edition**: no solution of a lab (cells tagged ``solution``) may
appear in it. The **instructor edition** (``-t instructor``, the labs with their solutions) is a
second full build: marked slow.
"""

import importlib.util
import re
import subprocess
import sys
import time
from pathlib import Path

import nbformat
import pytest

import flexctl

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
_spec = importlib.util.spec_from_file_location("flexctl_docs", DOCS / "_ext" / "flexctl_docs.py")
flexctl_docs = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(flexctl_docs)
LABS = sorted((ROOT / "notebooks").glob(flexctl_docs.LAB_GLOB))
PUBLIC = [n for n in flexctl.__all__ if not n.startswith("__")]


def _build(out, *options):
    """``python -m sphinx [options] -W --keep-going -b html docs out`` in a subprocess: (out, log)."""
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "sphinx", *options, "-W", "--keep-going", "-b", "html",
                           str(DOCS), str(out)], cwd=ROOT, capture_output=True, text=True,
                          timeout=600)
    seconds = time.perf_counter() - t0
    assert proc.returncode == 0, (f"docs build failed ({seconds:.0f} s):\n"
                                  + proc.stdout[-3000:] + proc.stderr[-6000:])
    return out, proc.stdout + proc.stderr


def _text(path):
    return path.read_text(encoding="utf-8")


def _student(path):
    return flexctl_docs.edition(nbformat.read(path, as_version=4))


#: Text that only the solutions hold: their heading, and the bold "Exercise k." of each answer.
SOLUTION_MARKS = ("Solutions (instructor version)", "<strong>Exercise 1.</strong>")


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    return _build(tmp_path_factory.mktemp("docs") / "html")


def test_the_build_has_no_warning_and_executes_no_notebook(site):
    out, log = site
    assert "build succeeded" in log and "warning" not in log.lower().split("build succeeded")[-1]
    # myst-nb states its configuration, and names every notebook it executes
    assert "execution_mode='off'" in log
    assert not re.search(r"\bExecuting\b|execution_mode='(?!off)", log), \
        "the docs build must render the committed outputs, not run the labs"


def test_every_public_name_has_an_api_page(site):
    out, _ = site
    api = _text(out / "_generated" / "api.html")
    missing = [n for n in PUBLIC if not (out / "_generated" / "api" / f"flexctl.{n}.html").exists()]
    assert not missing, missing
    for name in PUBLIC:
        assert f"flexctl.{name}.html" in api, name
    # the numpydoc sections are rendered (not shown as raw underlined text)
    page = _text(out / "_generated" / "api" / "flexctl.simulate_batch.html")
    assert "Parameters" in page and "----------" not in page
    # a constant shows its own documentation, not that of its type
    shapes = _text(out / "_generated" / "api" / "flexctl.SHAPES.html")
    assert "Built-in immutable sequence" not in shapes and "clamped-mass" in shapes


def test_the_labs_are_rendered_with_their_committed_figures(site):
    out, _ = site
    for path in LABS:
        page = out / "_generated" / "labs" / f"{path.stem}.html"
        assert page.exists(), path.name
        html = _text(page)
        nb = _student(path)
        n_png = sum("image/png" in o.get("data", {}) for c in nb.cells if c.cell_type == "code"
                    for o in c.outputs)
        assert html.count("<img") >= n_png, (path.name, html.count("<img"), n_png)
        assert nb.cells[0].source.splitlines()[0].lstrip("# ").split(" — ")[0] in html


def test_the_gallery_shows_every_figure(site):
    out, _ = site
    html = _text(out / "_generated" / "gallery.html")
    figures = sorted((ROOT / "notebooks" / "figures").glob("*.png"))
    n_lab = sum(len(flexctl_docs.lab_figures(_student(p))) for p in LABS)
    assert len(figures) >= 6 and n_lab >= 14
    assert html.count("<img") == len(figures) + n_lab
    for path in figures:
        assert path.name in html
    for path in LABS:
        assert f"labs/{path.stem}.html" in html


def test_the_public_site_is_the_student_edition(site):
    out, _ = site
    pages = {p: _text(p) for p in out.rglob("*.html")}
    leaks = [(p.name, m) for p, html in pages.items() for m in SOLUTION_MARKS if m in html]
    assert not leaks, f"solutions on the public site: {leaks}"
    for path in LABS:
        html = pages[out / "_generated" / "labs" / f"{path.stem}.html"]
        assert "Exercises" in html                      # the exercises stay, their answers go
    labs = pages[out / "_generated" / "labs.html"]
    assert "Student edition" in labs and '<span class="pre">instructor</span>' in labs   # -t instructor
    assert f"The {flexctl_docs.count_word(len(LABS))} labs" in labs


def test_the_editions_of_a_lab():
    for path in LABS:
        nb = nbformat.read(path, as_version=4)
        solutions = [c for c in nb.cells if "solution" in c.metadata.get("tags", [])]
        student = flexctl_docs.edition(nb)
        assert solutions and len(student.cells) == len(nb.cells) - len(solutions)
        assert not any("solution" in c.metadata.get("tags", []) for c in student.cells)
        assert student.metadata["flexctl"]["variant"] == "student"
        assert flexctl_docs.edition(nb, instructor=True) is nb
    assert [flexctl_docs.count_word(n) for n in (7, 8, 12, 13)] == ["seven", "eight", "twelve", "13"]


@pytest.mark.slow
def test_the_instructor_edition_has_the_solutions(tmp_path):
    out, log = _build(tmp_path / "instructor", "-t", flexctl_docs.INSTRUCTOR_TAG)
    assert "build succeeded" in log
    for path in LABS:
        html = _text(out / "_generated" / "labs" / f"{path.stem}.html")
        for mark in SOLUTION_MARKS:
            assert mark in html, (path.name, mark)
        nb = nbformat.read(path, as_version=4)
        n_png = sum("image/png" in o.get("data", {}) for c in nb.cells if c.cell_type == "code"
                    for o in c.outputs)
        assert html.count("<img") >= n_png
    labs = _text(out / "_generated" / "labs.html")
    assert "Instructor edition" in labs and "(instructor edition)" in labs      # the page and the title


def test_escape_bars_escapes_absolute_values_outside_math_and_code():
    e = flexctl_docs.escape_bars
    assert e(["peak |τ| and |σ| ≥ 1"]) == [r"peak \|τ\| and \|σ\| ≥ 1"]
    assert e(["max(|x|,|z|)"]) == [r"max(\|x\|,\|z\|)"]
    assert e([":math:`|x|` and ``|y|``"]) == [":math:`|x|` and ``|y|``"]
    assert e([".. math::", "", "    |x| + 1", "after |y|"]) == [".. math::", "", "    |x| + 1",
                                                                 r"after \|y\|"]
    assert e(["| a line block", "a | b"]) == ["| a line block", "a | b"]
    # a cell of a simple table keeps its column: two spaces less after it
    assert e(["|e(10 s)|   5e-6"]) == [r"\|e(10 s)\| 5e-6"]


def test_api_groups_follow_the_comments_of_all_and_miss_no_name():
    groups = flexctl_docs.api_groups(Path(flexctl.__file__), PUBLIC)
    names = [n for _, ns in groups for n in ns]
    assert sorted(names) == sorted(PUBLIC) and len(names) == len(set(names))
    titles = [t for t, _ in groups]
    assert titles[0] == "Model" and "Other" not in titles
    assert dict(groups)["Model"][:2] == ["LinkParams", "TABLE1"]
