"""The controller registry (issue 22): every controller by name, read by compare, sweep, the CLI
and export_c; an unknown name is an error that lists the registered ones."""

import subprocess
import sys

import numpy as np
import pytest

import flexctl
from flexctl.controllers import registry
from flexctl.vocabulary import COMPARE_CONTROLLERS, SWEEP_CONTROLLERS

TABLE1_PAYLOAD = flexctl.TABLE1.payload_mass


@pytest.fixture
def scratch_registry(monkeypatch):
    """A copy of the registry that a test may add to (restored after)."""
    monkeypatch.setattr(registry, "_REGISTRY", dict(registry._REGISTRY))
    monkeypatch.setattr(registry, "_ALIASES", dict(registry._ALIASES))


def test_every_public_spelling_names_one_registered_controller():
    for name, key in COMPARE_CONTROLLERS.items():
        c = registry.get(name)
        assert c.key == key and c.compared and c.batch is not None
    assert registry.compared() == tuple(COMPARE_CONTROLLERS)
    for name, (loop, law) in SWEEP_CONTROLLERS.items():      # the sweep's names are aliases
        run = registry.get(name).batch
        assert (run.loop, run.law, run.actuation) == (loop, law, "hub")
    assert {"LQR", "LQG"} <= set(registry.names())
    assert registry.get("lqg") is registry.get("LQG") and registry.get("LQG").batch is None


def test_an_unknown_name_raises_listing_the_registered_ones():
    with pytest.raises(ValueError, match="unknown controller name 'nope'") as exc:
        registry.get("nope")
    for name in registry.names():
        assert repr(name) in str(exc.value)
    with pytest.raises(ValueError, match="registered controllers: .*'LQG'"):
        flexctl.compare(None, plant="paper", tf=1.0, controllers=["nope"], figures=False)
    with pytest.raises(ValueError, match="registered controllers: .*'LQG'"):
        flexctl.sweep({"reference": [1.0]}, "nope", tf=0.5, workers=0, progress=False, figure=False)


def test_cli_refuses_an_unknown_controller_in_one_line_listing_them():
    for args in (["compare", "--controllers", "nope"], ["sweep", "--controller", "nope"]):
        r = subprocess.run([sys.executable, "-m", "flexctl.cli", *args], capture_output=True, text=True,
                           timeout=60)
        assert r.returncode == 2
        last = r.stderr.strip().splitlines()[-1]
        assert "invalid choice: 'nope'" in last and "'LQG'" in last and "'hybrid (paper law)'" in last


def test_a_name_is_registered_once(scratch_registry):
    pd = registry.get("PD only")
    with pytest.raises(ValueError, match="already registered"):
        registry.register(registry.Controller("pd", "again", "pd", pd.loop, pd.spec))
    with pytest.raises(ValueError, match="family"):
        registry.Controller("x", "x", "pid", pd.loop, pd.spec)


def test_a_registered_controller_runs_in_compare_without_other_edits(scratch_registry):
    """The adding-a-controller story: one Controller, one register call, then compare runs it
    (on the python-control path: it has no batch run) and draws it (the unlisted style)."""
    from flexctl.controllers.hybrid import PdSpec

    pd = registry.get("PD only")
    registry.register(registry.Controller(
        "PD kp=3", "a softer PD", "pd", pd.loop, lambda: (PdSpec(kp=3.0, kd=3.0), None)))
    res = flexctl.compare(None, plant="paper", tf=2.0, controllers=["PD kp=3", "PD only"],
                          figures=False, workers=0)
    assert ("paper", "PD kp=3") in res.timings                 # simulated one by one
    m_soft, m_pd = res.metrics[("paper", "PD kp=3")], res.metrics[("paper", "PD only")]
    # PD on the rigid hub: u_r(0) = M_r K_P θ_d, so the softer PD starts with 3/5 of the torque
    assert m_soft.peak_torque == pytest.approx(0.6 * m_pd.peak_torque, rel=1e-3)
    assert flexctl.studies.plots.style("PD kp=3") == flexctl.studies.plots.style(("pd", None, "hub"))


def test_lqg_runs_in_compare_on_the_python_control_path():
    res = flexctl.compare(None, plant="consistent", tf=3.0, controllers=["LQG", "hybrid (no-integral)"],
                          figures=False, workers=0)
    assert [r["controller"] for r in res.rows] == ["LQG", "hybrid (no-integral)"]
    assert ("consistent", "LQG") in res.timings and ("batch", "hybrid") in res.timings
    lqg = res.metrics[("consistent", "LQG")]
    assert lqg.peak_torque == pytest.approx(10.0, rel=1e-6)    # K_θ θ_d = √(1/R) · 1 rad
    assert abs(lqg.steady_state_error) < 0.02
    assert flexctl.studies.comparison.reading("LQG").startswith("hub motor, LQR on a Kalman estimate")
    assert res.rows[0]["law"] == "" and res.rows[0]["actuation"] == "hub"


def test_flexctl_compare_controllers_lqg(tmp_path):
    from flexctl.cli import main

    out = tmp_path / "cmp"
    assert main(["compare", "--controllers", "LQG", "PD only", "--plant", "consistent", "--tf", "2",
                 "--out", str(out), "--quiet"]) == 0
    text = (out / "metrics.csv").read_text()
    assert "\nconsistent,LQG," in text and "\nconsistent,PD only," in text


def test_lqg_runs_in_a_sweep_and_scales_with_the_step_on_the_linear_link():
    res = flexctl.sweep({"reference": [0.5, 1.0]}, ["lqg", "pd"], tf=2.0, plant="linear", workers=0,
                        progress=False, figure=False)
    assert res.controllers == ["lqg", "pd"]
    e = res.column("lqg", "steady_state_error")
    tau = res.column("lqg", "peak_torque")
    assert np.all(np.isfinite(e)) and not res.column("lqg", "diverged").any()
    # a linear loop: the response is proportional to the step height
    assert e[0] == pytest.approx(0.5 * e[1], rel=1e-6)
    assert tau == pytest.approx([5.0, 10.0], rel=1e-6)


def test_lqg_sweeps_a_link_parameter_with_the_nominal_or_the_plant_design():
    grid = {"link_payload_mass": [TABLE1_PAYLOAD, 0.3]}
    kw = dict(tf=0.2, plant="linear", workers=0, progress=False, figure=False)
    nominal = flexctl.sweep(grid, "lqg", **kw)
    plant = flexctl.sweep(grid, "lqg", controller_model="plant", **kw)
    # the nominal point is the same loop either way; the heavier payload is not
    for name in ("iae", "peak_tip_deflection"):
        a, b = nominal.column("lqg", name), plant.column("lqg", name)
        assert a[0] == pytest.approx(b[0], rel=1e-9) and a[1] != pytest.approx(b[1], rel=1e-6)
    # at t = 0 the torque is K_θ θ_d whatever the design: K_θ = √(Q_θθ/R) does not depend on the link
    assert nominal.column("lqg", "peak_torque") == pytest.approx([10.0, 10.0], rel=1e-6)


def test_export_c_names_the_controllers_it_transcribes():
    link = flexctl.FlexibleLink(flexctl.TABLE1, 1)
    with pytest.raises(ValueError, match="no C transcription.*'PD only'"):
        flexctl.export_c(registry.get("LQG").build(link), dt=1e-3)
    from flexctl.cli import build_parser

    with pytest.raises(SystemExit):
        build_parser().parse_args(["export", "--controller", "LQG"])
