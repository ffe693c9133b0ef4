"""The labs as a course kit: explorers (ipywidgets), specs, time estimates, solutions, student version.

The explorer of a lab is its code cell tagged ``explorer``; it uses only the lab's imports cell
and its parameter cell. Here it is run headless (Agg, no IPython): the test sets each control to
another value — which calls the callback through the widget's ``observe`` hook, as a slider
release does in Jupyter — and checks that the drawn data changed, that it equals an independent
``flexctl.simulate_batch`` run with those values, and that a redraw (simulation + PNG) stays
well under a second of CPU time.
"""

import contextlib
import importlib.util
import io
import statistics
import time
from pathlib import Path

import nbformat
import numpy as np
import pytest

import flexctl

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = ROOT / "notebooks"
_spec = importlib.util.spec_from_file_location("make_student", NOTEBOOKS / "make_student.py")
make_student = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(make_student)
run_all = make_student.run_all

LABS = {p.stem: p for p in run_all.notebook_paths()}
KIT = ["03_bode_rootlocus", "04_hybrid", "05_fuzzy", "07_beyond"]
REDRAWS = {}


def _tags(cell):
    return cell.metadata.get("tags", [])


def _explorer(stem, monkeypatch):
    """The namespace after the imports cell, the parameter cell and the explorer cell (fast mode)."""
    monkeypatch.setenv("FLEXCTL_FAST", "1")
    nb = nbformat.read(LABS[stem], as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    sources = ["\n".join(line for line in code[0].source.splitlines() if not line.startswith("%"))]
    sources += [c.source for c in code if "parameters" in _tags(c)]
    sources += [c.source for c in code if "explorer" in _tags(c)]
    assert len(sources) == 3, f"{stem}: one imports cell, one parameter cell, one explorer cell"
    ns = {}
    with contextlib.redirect_stdout(io.StringIO()) as out:
        for src in sources:
            exec(compile(src, f"<{stem}>", "exec"), ns)  # noqa: S102 - the lab's own code
    return ns, out.getvalue()


def _lines(fig):
    return {line.get_gid(): np.array(line.get_ydata(), dtype=float)
            for ax in fig.axes for line in ax.lines if line.get_gid()}


def _other(widget):
    """A different valid value of a control."""
    if hasattr(widget, "options"):
        values = [o[1] if isinstance(o, tuple) else o for o in widget.options]
        return next(v for v in values if v != widget.value)
    if type(widget).__name__ == "FloatLogSlider":
        exp = np.log(widget.value) / np.log(widget.base)
        target = exp + 0.3 * (widget.max - widget.min)
        if target > widget.max:
            target = exp - 0.3 * (widget.max - widget.min)
        return float(widget.base ** target)
    span = widget.max - widget.min
    target = widget.value + 0.25 * span
    return float(target if target <= widget.max else widget.value - 0.25 * span)


@pytest.mark.parametrize("stem", KIT)
def test_every_control_of_the_explorer_redraws_the_figure(stem, monkeypatch):
    ns, printed = _explorer(stem, monkeypatch)
    fig, controls, verdict = ns["fig"], ns["controls"], ns["verdict"]
    assert "ok" in printed or "NO" in printed, "the explorer prints its spec verdict"
    assert len(controls) >= 3
    seconds, wall = [], []
    for name, widget in controls.items():
        before = _lines(fig)
        title = fig.get_suptitle()
        t0, w0 = time.process_time(), time.perf_counter()
        widget.value = _other(widget)            # fires the observer: explore(...) + redraw
        fig.savefig(io.BytesIO(), format="png", dpi=fig.dpi)
        seconds.append(time.process_time() - t0)
        wall.append(time.perf_counter() - w0)
        after = _lines(fig)
        assert set(after) == set(before)
        changed = [g for g in before if before[g].shape != after[g].shape
                   or not np.allclose(before[g], after[g], equal_nan=True)]
        assert changed, f"{stem}: changing {name!r} left every line of the figure as it was"
        assert fig.get_suptitle() != title, f"{stem}: the title (specs) did not follow {name!r}"
    # the title states the spec verdict of the current values
    metrics = ns["update"](**{n: w.value for n, w in controls.items()})
    for part in verdict(metrics).split("; "):
        assert part in fig.get_suptitle(), part
    # CPU time of this process (the machine may be shared): simulation + PNG, single-threaded
    REDRAWS[stem] = (seconds, wall)
    assert statistics.median(seconds) < 1.0, f"{stem}: redraws took {seconds} s of CPU"
    assert max(seconds) < 2.0, f"{stem}: redraws took {seconds} s of CPU"


def _set(controls, **values):
    for name, value in values.items():
        controls[name].value = value


def test_lab3_explorer_draws_the_batch_engine_run_for_its_sliders(monkeypatch):
    ns, _ = _explorer("03_bode_rootlocus", monkeypatch)
    _set(ns["controls"], kp=6.5, kd=3.2, payload=0.12)
    ref = flexctl.simulate_batch("pd", {"kp": 6.5, "kd": 3.2, "link_payload_mass": 0.12},
                                 link=flexctl.FlexibleLink(ns["PARAMS"], ns["N_MODES"]), plant="linear",
                                 tf=ns["EXPLORER_TF"], outputs=("theta", "y_tip"))
    lines = _lines(ns["fig"])
    np.testing.assert_allclose(lines["theta"], ref.outputs["theta"][0], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(lines["tip"], ref.outputs["y_tip"][0] / ns["PARAMS"].length, rtol=1e-12,
                               atol=1e-14)
    # the poles are those of the loop with the plant's payload
    import control as ct

    plant = flexctl.FlexibleLink(ns["PARAMS"].replace(payload_mass=0.12), ns["N_MODES"])
    loop = flexctl.FlexibleLink(ns["PARAMS"], ns["N_MODES"]).rigid_inertia() * ct.tf([3.2, 6.5], [1.0]) \
        * flexctl.channel_tf(plant, "theta")
    poles = ct.feedback(loop, 1).poles()
    np.testing.assert_allclose(np.sort(lines["poles"]), np.sort(poles.imag), atol=1e-9)


def test_lab4_explorer_draws_the_batch_engine_run_for_its_controls(monkeypatch):
    ns, _ = _explorer("04_hybrid", monkeypatch)
    _set(ns["controls"], law="paper", kp=6.0, kd=4.0, lam=15.0, ks=3.0, payload=0.1)
    ns["controls"]["phi"].value = 0.2
    p = {"kp": 6.0, "kd": 4.0, "lam": 15.0, "phi": ns["controls"]["phi"].value, "ks": 3.0,
         "link_payload_mass": 0.1, "ki": ns["KI"], "reset_time": 5e-3}
    ref = flexctl.simulate_batch("hybrid", p, law="paper", link=ns["LINK"], tf=ns["EXPLORER_TF"],
                                 outputs=("theta", "w_tip", "u_f"))
    lines = _lines(ns["fig"])
    np.testing.assert_allclose(lines["theta"], ref.outputs["theta"][0], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(lines["w_tip"], 1e3 * ref.outputs["w_tip"][0], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(lines["u_f"], ref.outputs["u_f"][0], rtol=1e-12, atol=1e-12)
    # the 5 ms reset of the explorer against the 1 ms default, on the paper's gains (zero-offset)
    runs = flexctl.simulate_batch("hybrid", {"reset_time": [5e-3, 1e-3]}, link=ns["LINK"],
                                  tf=ns["EXPLORER_TF"], outputs=())
    ts, os_ = runs.metrics["settling_time"], runs.metrics["overshoot"]
    assert abs(ts[0] - ts[1]) < 1e-3 and abs(os_[0] - os_[1]) < 1e-2


def test_lab5_explorer_draws_the_batch_engine_run_for_its_design_numbers(monkeypatch):
    from dataclasses import replace

    from flexctl.controllers.presets import PAPER_FUZZY_DESIGN, design_preset

    ns, _ = _explorer("05_fuzzy", monkeypatch)
    _set(ns["controls"], omega_r=3.0, vib_kp=150.0, vib_kd=30.0, payload=0.08)
    ns["controls"]["integral_time"].value = 2.0
    ns["controls"]["L_ratio"].value = 0.25
    c = ns["controls"]
    design = replace(PAPER_FUZZY_DESIGN, omega_r=3.0, integral_time=c["integral_time"].value,
                     L_ratio=c["L_ratio"].value, vib_kp=150.0, vib_kd=30.0)
    ref = flexctl.simulate_batch("fuzzy", {"link_payload_mass": 0.08}, link=ns["LINK"], plant="linear",
                                 preset=design_preset(design, ns["LINK"]), tf=ns["EXPLORER_TF"],
                                 outputs=("theta", "tau"))
    lines = _lines(ns["fig"])
    np.testing.assert_allclose(lines["theta"], ref.outputs["theta"][0], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(lines["tau"], ref.outputs["tau"][0], rtol=1e-12, atol=1e-12)


def test_lab7_explorer_draws_the_shaped_pd_and_the_batch_engine_hybrid(monkeypatch):
    import control as ct

    from flexctl.controllers.hybrid import augmented_pd
    from flexctl.controllers.shaping import design_shaper
    from flexctl.loops import hybrid_loop
    from flexctl.sim.shaped import shaped_response

    ns, _ = _explorer("07_beyond", monkeypatch)
    _set(ns["controls"], shaper="ZV", kp=6.0, kd=4.5, payload=0.1)
    link = ns["LINK"]
    ref = flexctl.simulate_batch("hybrid", {"link_payload_mass": 0.1, "reset_time": 5e-3}, link=link,
                                 tf=ns["EXPLORER_TF"], outputs=("theta",))
    pd = ct.linearize(augmented_pd(link, 6.0, 4.5, nonlinear=False), [], np.zeros(3), name="pd",
                      copy_names=True)
    shaper = design_shaper(hybrid_loop(link, pd=pd, smc=None, plant="linear"), "zv")
    plant = flexctl.FlexibleLink(flexctl.TABLE1.replace(payload_mass=0.1), 1)
    shaped = shaped_response(hybrid_loop(plant, pd=pd, smc=None, plant="linear"), shaper,
                             tf=ns["EXPLORER_TF"])
    lines = _lines(ns["fig"])
    np.testing.assert_allclose(lines["hybrid_theta"], ref.outputs["theta"][0], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(lines["theta"], shaped.outputs[shaped.output_labels.index("theta")],
                               rtol=1e-9, atol=1e-12)


def test_redraw_times_are_reported():
    # printed with -s; the assertions are in the explorer tests
    for stem, (cpu, wall) in REDRAWS.items():
        print(f"{stem}: redraw (simulation + PNG) over {len(cpu)} controls: CPU median "
              f"{statistics.median(cpu):.3f} s, max {max(cpu):.3f} s; wall median "
              f"{statistics.median(wall):.3f} s, max {max(wall):.3f} s")


# ------------------------------------------------------------------ course-kit text
@pytest.mark.parametrize("stem", list(LABS))
def test_each_lab_states_its_time_and_its_specs_or_checks(stem):
    nb = nbformat.read(LABS[stem], as_version=4)
    first = nb.cells[0].source
    assert "**Course kit.**" in first and "*Time: about" in first, stem
    if stem in KIT:
        assert "*Specs to meet (design task):*" in first
        explorer = [c for c in nb.cells if "explorer" in _tags(c) and c.cell_type == "code"]
        assert len(explorer) == 1 and "simulate_batch" in explorer[0].source
        assert "varies-with-fast" not in _tags(explorer[0]), "its numbers must not depend on fast mode"
    else:
        assert "*Checks to reach:*" in first
        assert not any("explorer" in _tags(c) for c in nb.cells)


@pytest.mark.parametrize("stem", list(LABS))
def test_every_exercise_has_a_solution_after_the_exercises(stem):
    nb = nbformat.read(LABS[stem], as_version=4)
    tagged = [k for k, c in enumerate(nb.cells) if make_student.is_solution(c)]
    assert tagged, stem
    exercises_at = max(k for k, c in enumerate(nb.cells) if "## Exercises" in c.source)
    assert min(tagged) == exercises_at + 1 and tagged == list(range(min(tagged), len(nb.cells))), \
        "the solutions are the last cells, right after the exercises"
    n_ex = len([line for line in nb.cells[exercises_at].source.split("## Exercises", 1)[1].splitlines()
                if line[:1].isdigit() and ". " in line[:4]])
    solved = "\n".join(nb.cells[k].source for k in tagged if nb.cells[k].cell_type == "markdown")
    for k in range(1, n_ex + 1):
        assert f"**Exercise {k}.**" in solved, f"{stem}: no solution for exercise {k}"
    if stem in KIT:
        assert "**Design task.**" in solved
    assert any(nb.cells[k].cell_type == "code" for k in tagged)


def test_make_student_strips_the_solutions_and_keeps_everything_else(tmp_path):
    assert make_student.main(["--out", str(tmp_path)]) == 0
    for path in LABS.values():
        teacher = nbformat.read(path, as_version=4)
        student = nbformat.read(tmp_path / path.name, as_version=4)
        kept = [c for c in teacher.cells if not make_student.is_solution(c)]
        assert len(student.cells) < len(teacher.cells)
        assert not any(make_student.is_solution(c) for c in student.cells)
        assert "Solutions" not in "\n".join(c.source for c in student.cells if c.cell_type == "markdown")
        assert [c.source for c in student.cells] == [c.source for c in kept]
        assert [c.get("outputs") for c in student.cells] == [c.get("outputs") for c in kept]
        meta = student.metadata["flexctl"]
        assert meta["variant"] == "student" and meta["code_sha256"] == run_all.code_hash(student)
        assert student.cells[-1].cell_type == "markdown" and "## Exercises" in student.cells[-1].source


def test_make_student_can_clear_the_outputs_and_rejects_unknown_labs(tmp_path, capsys):
    assert make_student.main(["04", "--clear-outputs", "--out", str(tmp_path)]) == 0
    [path] = tmp_path.glob("*.ipynb")
    nb = nbformat.read(path, as_version=4)
    assert path.name == LABS["04_hybrid"].name
    assert all(not c.outputs and c.execution_count is None for c in nb.cells if c.cell_type == "code")
    assert "widgets" not in nb.metadata
    assert make_student.main(["99", "--out", str(tmp_path)]) == 2


def test_readme_documents_the_course_kit():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    text = readme.split("## Teaching labs", 1)[1].split("\n## ", 1)[0]
    assert "python notebooks/make_student.py" in text and "solution" in text
    for stem in LABS:
        assert stem in text
