"""flexctl.rig.identify: free vibration, frequency inversion, rig records, fit_link.

Truths are independent of the code under test: synthetic decays with known ω, ζ; the closed
form EI = ρω²/β⁴ (β from the boundary-value problem, which does not involve EI); links with
known parameters simulated by the batch engine and measured through noisy, quantized sensors.
"""

import math

import numpy as np
import pytest
import scipy.linalg

import flexctl
from flexctl import TABLE1, identify
from flexctl.rig import fit as rig_fit
from flexctl.rig.identify import RigRecord, fit_link, free_vibration, invert_frequency

#: A 4096-line encoder read in quadrature, rad.
ENCODER_STEP = 2 * math.pi / (4 * 4096)


def _decay(t, modes, offset=0.0):
    x = np.full(t.size, offset)
    for amp, w, z, ph in modes:
        x += amp * np.exp(-z * w * t) * np.cos(w * math.sqrt(1 - z * z) * t - ph)
    return x


def _noisy(x, snr_db, seed):
    rng = np.random.default_rng(seed)
    sigma = math.sqrt(np.mean(x**2) / 10 ** (snr_db / 10))
    return x + sigma * rng.standard_normal(x.size), sigma


# ------------------------------------------------------------------ free vibration
@pytest.mark.parametrize("omega, zeta, tf, seed", [
    (14.0, 0.02, 12.0, 0),      # the first mode of Table 1, lightly damped
    (60.0, 0.005, 12.0, 1),     # a stiffer, very lightly damped beam
    (30.0, 0.05, 4.0, 2),       # short record, more damping
    (9.0, 0.10, 5.0, 3),        # heavy payload, strong damping, few cycles
])
def test_free_vibration_recovers_omega_and_zeta_at_20_db(omega, zeta, tf, seed):
    t = np.arange(0.0, tf, 1e-3)
    clean = _decay(t, [(0.03, omega, zeta, 0.7)], offset=0.001)
    x, sigma = _noisy(clean, 20.0, seed)
    fv = free_vibration(t, x)
    assert abs(fv.snr_db - 20.0) < 0.5
    assert abs(fv.omega[0] / omega - 1) < 0.005
    assert abs(fv.zeta[0] / zeta - 1) < 0.10
    # standard errors: they cover the truth and are not vacuous
    assert abs(fv.omega[0] - omega) < 3 * fv.omega_se[0] and fv.omega_se[0] < 1e-3 * omega
    assert abs(fv.zeta[0] - zeta) < 3 * fv.zeta_se[0] and fv.zeta_se[0] < 0.05 * zeta
    assert abs(fv.residual_rms / sigma - 1) < 0.05
    assert abs(fv.offset - 0.001) < 3 * fv.offset_se
    # the classical log decrement agrees
    ld = fv.log_decrement
    assert ld.n_peaks >= 8
    assert abs(ld.omega / omega - 1) < 0.005
    assert abs(ld.zeta / zeta - 1) < 0.10
    assert abs(ld.zeta - fv.zeta[0]) < 0.05 * zeta + 3 * math.hypot(ld.zeta_se, fv.zeta_se[0])
    assert math.isclose(ld.delta, 2 * math.pi * ld.zeta / math.sqrt(1 - ld.zeta**2), rel_tol=1e-9)


def test_free_vibration_two_modes():
    t = np.arange(0.0, 8.0, 1e-3)
    clean = _decay(t, [(0.03, 14.0, 0.02, 0.3), (0.008, 90.0, 0.01, -1.0)])
    x, _ = _noisy(clean, 20.0, 5)
    fv = free_vibration(t, x, n_modes=2)
    np.testing.assert_allclose(fv.omega, [14.0, 90.0], rtol=0.005)
    np.testing.assert_allclose(fv.zeta, [0.02, 0.01], rtol=0.10)
    assert fv.dominant == 0
    # the weaker mode (a quarter of the amplitude, decaying 3x faster) is seen through more noise
    assert abs(fv.amplitude[0] / 0.03 - 1) < 0.02 and abs(fv.amplitude[1] / 0.008 - 1) < 0.05
    assert abs(fv.log_decrement.zeta / 0.02 - 1) < 0.10
    # the model reproduces the clean signal to the noise level
    assert np.sqrt(np.mean((fv.model(t) - clean) ** 2)) < 0.2 * fv.residual_rms


def test_free_vibration_of_the_beam_model_matches_its_modal_damping():
    # A plucked linear link with the hub locked (huge J_h): mode 1 decays at the model's own
    # eigenvalue; the truth is the eigenvalue of the linear model, computed apart.
    p = TABLE1.replace(hub_inertia=1e9, damping=0.2)
    link = flexctl.FlexibleLink(p, 1)
    A = np.asarray(link.linear().A)
    lam = np.linalg.eigvals(A)
    lam = lam[np.argmax(lam.imag)]
    t = np.arange(0.0, 10.0, 1e-3)
    E = scipy.linalg.expm(A * 1e-3)
    X = np.empty((t.size, 4))
    X[0] = [0.0, 0.05, 0.0, 0.0]                     # tip plucked, released at rest
    for k in range(1, t.size):
        X[k] = E @ X[k - 1]
    w = X @ np.asarray(link.linear().C)[list(link.output_labels).index("w_tip")]
    fv = free_vibration(t, w)
    assert math.isclose(fv.omega[0], abs(lam), rel_tol=1e-6)
    assert math.isclose(fv.zeta[0], -lam.real / abs(lam), rel_tol=1e-5)


@pytest.mark.parametrize("t, x, match", [
    (np.r_[0.0, 0.2, 0.1, np.arange(3, 40) * 0.1], np.zeros(40), "strictly increasing"),
    (np.arange(40) * 0.1, np.r_[np.zeros(39), np.nan], "finite"),
    (np.arange(40) * 0.1, np.zeros(39), "39 samples but t has 40"),
    (np.arange(10) * 0.1, np.zeros(10), "at least 16"),
    (np.cumsum(np.r_[0.0, np.full(39, 0.1)] * np.r_[1.0, 1.0, 1.5, np.ones(37)]), np.zeros(40),
     "uniformly sampled"),
])
def test_free_vibration_rejects_bad_records(t, x, match):
    with pytest.raises(ValueError, match=match):
        free_vibration(t, x)


def test_free_vibration_rejects_too_many_modes():
    t = np.arange(0.0, 4.0, 1e-3)
    with pytest.raises(ValueError, match="n_modes = 1 needs as many"):
        free_vibration(t, np.full(t.size, 0.2))         # a constant: no spectral peak
    with pytest.raises(ValueError, match="n_modes"):
        free_vibration(t, _decay(t, [(1.0, 20.0, 0.01, 0.0)]), n_modes=0)


# ------------------------------------------------------------------ frequency inversion
@pytest.mark.parametrize("mode", [1, 2])
def test_invert_frequency_gives_EI_of_the_closed_form(mode):
    # β_k does not depend on EI (the boundary conditions hold EI only in ω²ρ/EI = β⁴), so the
    # EI that makes ω_k the measured ω is ρ ω² / β_k⁴: an independent truth.
    omega = 1.07 * flexctl.exact_frequencies(TABLE1, mode)[mode - 1]
    beta = flexctl.exact_betas(TABLE1, mode)[mode - 1]
    res = invert_frequency(omega, TABLE1, mode=mode, omega_se=0.01)
    assert math.isclose(res.value, TABLE1.rho * omega**2 / beta**4, rel_tol=1e-10)
    assert math.isclose(res.se, 2 * res.value * 0.01 / omega, rel_tol=1e-5)   # ω ∝ √EI
    assert math.isclose(flexctl.exact_frequencies(res.params, mode)[mode - 1], omega, rel_tol=1e-12)


def test_invert_frequency_for_the_payload_mass():
    truth = TABLE1.replace(payload_mass=0.3)
    omega = flexctl.exact_frequencies(truth, 1)[0]
    res = invert_frequency(omega, TABLE1, "payload_mass")
    assert math.isclose(res.value, 0.3, rel_tol=1e-9)
    # above the massless-payload frequency: no payload mass gives it
    w_max = flexctl.exact_frequencies(TABLE1.replace(payload_mass=0.0), 1)[0]
    with pytest.raises(ValueError, match="No payload_mass"):
        invert_frequency(1.1 * w_max, TABLE1, "payload_mass")
    with pytest.raises(ValueError, match="parameter must be one of"):
        invert_frequency(omega, TABLE1, "damping")
    with pytest.raises(ValueError, match="omega must be positive"):
        invert_frequency(-1.0, TABLE1)


# ------------------------------------------------------------------ records
def _write(path, text):
    path.write_text(text, encoding="utf-8")
    return path


def test_record_csv_round_trip_and_unit_conversion(tmp_path):
    f = _write(tmp_path / "rig.csv",
               "# a rig record\n# gauge_distance = 1.5 mm\n"
               "time [ms],tau [N m],theta [deg],w_tip [mm],strain@0.05 [ustrain],tip_acc [g]\n"
               "0,0.5,0,0,0,0\n1,0.5,90,2,100,1\n2,0.25,180,-3,-50,-2\n")
    rec = RigRecord.from_csv(f)
    np.testing.assert_allclose(rec.time, [0.0, 1e-3, 2e-3])
    np.testing.assert_allclose(rec["theta"], [0.0, math.pi / 2, math.pi])
    np.testing.assert_allclose(rec["w_tip"], [0.0, 2e-3, -3e-3])
    np.testing.assert_allclose(rec["strain@0.05"], [0.0, 1e-4, -5e-5])
    np.testing.assert_allclose(rec["tip_acc"], [0.0, 9.80665, -2 * 9.80665])
    assert rec.gauge_distance == pytest.approx(1.5e-3)
    assert rec.names == ("tau", "theta", "w_tip", "strain@0.05", "tip_acc")
    back = RigRecord.from_csv(rec.to_csv(tmp_path / "si.csv"))
    for k in rec.names:
        np.testing.assert_allclose(back[k], rec[k], rtol=1e-11)
    assert back.gauge_distance == pytest.approx(rec.gauge_distance)


@pytest.mark.parametrize("text, match", [
    ("time [s],tau [N m],theta [rad]\n0,0,0\n0.002,0,0\n0.001,0,0\n",
     r"line 4, column 'time': time must be strictly increasing"),
    ("time [s],tau [N m],theta [rad]\n0,0,0\n0.001,nan,0\n", r"line 3, column 'tau'.*NaN"),
    ("time [s],tau [N m],theta [rad]\n0,0,0\n0.001,0\n", r"line 3: 2 values, but the header has 3"),
    ("time [s],tau [N m],theta [rad]\n0,0,0\n0.001,0,x\n", r"column 'theta': 'x' is not a number"),
    ("time [s],tau [N m],thetta [rad]\n0,0,0\n", r"unknown column 'thetta'; accepted channels"),
    ("time [s],tau [N m],theta\n0,0,0\n", r"column 'theta' has no unit"),
    ("time [s],tau [N m],theta [rpm]\n0,0,0\n", r"column 'theta' has unit 'rpm'; accepted units"),
    ("time [s],tau [N m],strain [1]\n0,0,0\n", r"'strain' needs a position"),
    ("time [s],tau [N m],strain@0.1 [1]\n0,0,0\n0.001,0,0\n0.002,0,0\n", r"needs gauge_distance"),
    ("tau [N m],time [s]\n0,0\n", r"first column must be 'time \[s\]'"),
    ("time [s],tau [N m],tau [N m]\n0,0,0\n", r"column 'tau' appears twice"),
])
def test_record_csv_errors_name_the_column(tmp_path, text, match):
    with pytest.raises(ValueError, match=match):
        RigRecord.from_csv(_write(tmp_path / "bad.csv", text))


def test_record_constructor_errors():
    t = np.arange(5) * 1e-3
    with pytest.raises(ValueError, match=r"channel 'w_tip' has a non-finite value \(nan\) at row 2"):
        RigRecord(t, {"tau": np.zeros(5), "w_tip": [0, 0, np.nan, 0, 0]})
    with pytest.raises(ValueError, match="channel 'theta' has 4 samples but time has 5"):
        RigRecord(t, {"tau": np.zeros(5), "theta": np.zeros(4)})
    with pytest.raises(ValueError, match="unknown channel 'speed'"):
        RigRecord(t, {"speed": np.zeros(5)})
    with pytest.raises(ValueError, match="strictly increasing"):
        RigRecord(t[::-1], {"tau": np.zeros(5)})
    with pytest.raises(ValueError, match="Cannot read record file"):
        RigRecord.from_csv("/nonexistent/rig.csv")


# ------------------------------------------------------------------ fit_link
def _truth_a():
    return TABLE1.replace(EI=0.9 * TABLE1.EI, payload_mass=0.25, damping=1.5 * TABLE1.damping)


def _step_record(truth, tf, seed, w_noise=1e-4, loop="fuzzy"):
    """A 1 rad step of the digital fuzzy controller (designed on Table 1) on the true link, measured
    by a quantized encoder and a noisy tip sensor; the torque is the board's command."""
    plant = {f"link_{k}": getattr(truth, k) for k in ("EI", "payload_mass", "damping",
                                                      "payload_inertia", "hub_inertia")}
    res = flexctl.simulate_batch(loop, plant, tf=tf, outputs="all")
    rec = RigRecord.from_response(res.response(0), ("tau", "theta", "w_tip"))
    return rec.with_noise({"w_tip": w_noise}, quantization={"theta": ENCODER_STEP}, seed=seed)


@pytest.fixture(scope="module")
def fit_a():
    truth = _truth_a()
    rec = _step_record(truth, tf=3.0, seed=11)
    return truth, rec, fit_link(rec, TABLE1, free=("EI", "damping", "payload_mass"))


def test_fit_link_recovers_EI_damping_and_payload_mass(fit_a):
    truth, rec, fit = fit_a
    for k, tol in (("EI", 0.02), ("payload_mass", 0.02), ("damping", 0.10)):
        est, se, true = fit.estimate[k], fit.se[k], getattr(truth, k)
        assert abs(est / true - 1) < tol, (k, est, true)
        assert abs(est - true) < 3 * se, (k, est, true, se)          # the standard error covers it
        assert se < 0.25 * tol * true, (k, se)                       # ... and is informative
    assert fit.success
    # the noise levels are found from the residuals: the w_tip sensor's 0.1 mm, and the
    # encoder's quantization q/sqrt(12)
    assert fit.sigma["w_tip"] == pytest.approx(1e-4, rel=0.05)
    assert fit.sigma["theta"] == pytest.approx(ENCODER_STEP / math.sqrt(12), rel=0.1)
    assert fit.info["s2"] == pytest.approx(1.0, rel=0.05)
    assert fit.params.payload_inertia == TABLE1.payload_inertia     # fixed fields untouched
    assert fit.link.params == fit.params
    np.testing.assert_allclose(np.diag(fit.correlation), 1.0)
    assert np.all(np.abs(fit.correlation) <= 1.0 + 1e-12)


def test_fit_link_report_figure_and_toml(fit_a, tmp_path):
    truth, _, fit = fit_a
    path = fit.to_toml(tmp_path / "rig.toml")            # with a path: written, the path returned
    assert path == tmp_path / "rig.toml" and flexctl.load_params(path) == fit.params
    text = fit.to_toml()                                  # without: the text (the README's call)
    assert isinstance(text, str) and text == path.read_text(encoding="utf-8")
    assert flexctl.parse_params(text) == fit.params != TABLE1   # the estimates, not Table 1's defaults
    assert [ln.split(" = ")[0] for ln in text.splitlines() if " = " in ln] == list(fit.params.as_dict())
    assert sorted(tmp_path.iterdir()) == [path]           # no file written without a path
    rows = fit.table(truth)
    assert [r["parameter"] for r in rows] == ["EI", "damping", "payload_mass"]
    assert all(abs(r["z"]) < 3 for r in rows)
    text = fit.report(truth)
    assert "payload_mass" in text and "residual RMS" in text and "correlation" in text
    fig = fit.figure()
    assert len(fig.axes) == 2 * len(fit.channels)
    import matplotlib.pyplot as plt
    plt.close(fig)


def test_fit_link_other_channels_strain_and_tip_acceleration():
    # EI alone from a strain gauge near the root and a tip accelerometer (no deflection sensor)
    truth = TABLE1.replace(EI=1.1 * TABLE1.EI)
    rec0 = _step_record(truth, tf=1.5, seed=3)
    link = flexctl.FlexibleLink(truth, 1)
    sim = rig_fit._Simulator(rec0, ("strain@0.05", "tip_acc", "y_tip"), 1, "clamped-mass",
                              "consistent", "nonlinear", "zoh", 1e-3, 0.0)
    sim.set_substeps(link)
    out = {k: v[0] for k, v in sim.run([truth]).items()}
    # tip acceleration: d²(y_tip)/dt² of the same run (central differences, an independent path)
    t = rec0.time
    acc_fd = np.gradient(np.gradient(out["y_tip"], t), t)
    mid = slice(50, -50)
    assert np.max(np.abs(acc_fd[mid] - out["tip_acc"][mid])) < 0.02 * np.max(np.abs(out["tip_acc"]))
    rng = np.random.default_rng(4)
    rec = RigRecord(t, {"tau": rec0["tau"],
                        "strain@0.05": out["strain@0.05"] + 2e-6 * rng.standard_normal(t.size),
                        "tip_acc": out["tip_acc"] + 0.01 * rng.standard_normal(t.size)},
                    gauge_distance=1e-3)
    fit = fit_link(rec, TABLE1, free="EI")
    assert abs(fit.estimate["EI"] / truth.EI - 1) < 0.02
    assert abs(fit.estimate["EI"] - truth.EI) < 3 * fit.se["EI"]


def test_fit_link_bad_input_names_the_problem(fit_a):
    _, rec, _ = fit_a
    no_tau = RigRecord(rec.time, {"theta": rec["theta"], "w_tip": rec["w_tip"]})
    with pytest.raises(ValueError, match="record has no 'tau' channel"):
        fit_link(no_tau, TABLE1)
    with pytest.raises(ValueError, match="record has no channel 'y_tip' to fit"):
        fit_link(rec, TABLE1, channels=("theta", "y_tip"))
    with pytest.raises(ValueError, match="'hub_mass' has no effect"):
        fit_link(rec, TABLE1, free=("hub_mass",))
    with pytest.raises(ValueError, match="free must be one of"):
        fit_link(rec, TABLE1, free=("stiffness",))
    with pytest.raises(ValueError, match=r"initial EI = 11.82 is outside bounds\['EI'\]"):
        fit_link(rec, TABLE1, free=("EI",), bounds={"EI": (1.0, 5.0)})
    with pytest.raises(ValueError, match="bounds names 'rho', which is not a free parameter"):
        fit_link(rec, TABLE1, free=("EI",), bounds={"rho": (0.1, 1.0)})
    with pytest.raises(ValueError, match="sigma names 'y_tip'"):
        fit_link(rec, TABLE1, free=("EI",), sigma={"y_tip": 1e-3})
    with pytest.raises(TypeError, match="record must be a flexctl.RigRecord"):
        fit_link({"tau": [0.0]}, TABLE1)
    with pytest.raises(TypeError, match="initial must be a LinkParams"):
        fit_link(rec, {"EI": 1.0})
    with pytest.raises(ValueError, match="beyond the beam"):
        fit_link(RigRecord(rec.time, {"tau": rec["tau"], "curvature@2.0": rec["w_tip"]}), TABLE1)


def test_from_response_and_with_noise():
    res = flexctl.simulate_batch("pd", {}, tf=0.5, outputs="all")
    rec = RigRecord.from_response(res.response(0), ("tau", "theta"))
    np.testing.assert_array_equal(rec["theta"], res.outputs["theta"][0])
    q = rec.with_noise(quantization={"theta": 0.01}, seed=0)
    assert np.all(np.abs(q["theta"] / 0.01 - np.round(q["theta"] / 0.01)) < 1e-9)
    with pytest.raises(ValueError, match="noise names channel 'w_tip'"):
        rec.with_noise({"w_tip": 1e-3})
    with pytest.raises(ValueError, match="response has no output 'tip_acc'"):
        RigRecord.from_response(res.response(0), ("tau", "tip_acc"))


def test_public_names():
    assert flexctl.identify is identify and flexctl.rig.identify is identify
    for name in ("free_vibration", "fit_link", "RigRecord", "invert_frequency"):
        assert getattr(flexctl, name) is getattr(identify, name)
        assert name in flexctl.__all__
    assert "identify" in flexctl.__all__ and "export_c" in flexctl.__all__


def test_fit_link_holds_and_plants():
    # a continuous PD loop sampled every 1 ms: the torque is interpolated linearly between samples
    truth = TABLE1.replace(EI=0.95 * TABLE1.EI)
    res = flexctl.simulate_batch("pd", {"link_EI": truth.EI}, tf=1.5, output_step=1e-3, step=1e-3,
                                 outputs="all")
    rec = RigRecord.from_response(res.response(0), ("tau", "theta", "w_tip"))
    rec = rec.with_noise({"w_tip": 1e-4, "theta": 1e-4}, seed=5)
    fit = fit_link(rec, TABLE1, free="EI", hold="linear")
    assert abs(fit.estimate["EI"] / truth.EI - 1) < 0.02
    assert abs(fit.estimate["EI"] - truth.EI) < 3 * fit.se["EI"]
    # the linear sampled plant (exact zero-order hold) fitted by the linear model, exactly
    res = flexctl.simulate_batch("fuzzy", {"link_EI": truth.EI}, tf=1.5, plant="linear", outputs="all")
    rec = RigRecord.from_response(res.response(0), ("tau", "theta", "w_tip"))
    fit = fit_link(rec, TABLE1, free=("EI", "payload_mass"), plant="linear",
                   sigma={"theta": 1e-5, "w_tip": 1e-5})
    assert fit.estimate["EI"] == pytest.approx(truth.EI, rel=1e-6)
    assert fit.estimate["payload_mass"] == pytest.approx(truth.payload_mass, rel=1e-6)


def _three_links():
    return [  # (truth, n_modes, experiment, record length s, tip noise m)
        (TABLE1.replace(EI=0.9 * TABLE1.EI, payload_mass=0.25, damping=1.5 * TABLE1.damping), 1,
         "fuzzy", 3.0, 1e-4),
        (TABLE1.replace(EI=1.15 * TABLE1.EI, payload_mass=0.10, damping=0.5 * TABLE1.damping), 1,
         "hybrid", 3.0, 1e-4),
        (TABLE1.replace(EI=0.8 * TABLE1.EI, payload_mass=0.5, damping=2.0 * TABLE1.damping), 2,
         "pd", 4.0, 2e-4),
    ]


@pytest.mark.slow
@pytest.mark.parametrize("case", range(3))
def test_fit_link_on_three_synthetic_links(case):
    # The links of benchmarks/rig.py: a digital controller designed on Table 1 runs a 1 rad step
    # on the true link (sampled, 1 ms), measured by the encoder and a noisy tip sensor.
    from flexctl.controllers.hybrid import augmented_pd, pi_smc
    from flexctl.loops import fuzzy_loop, sampled_hybrid_loop
    from flexctl.rig.codegen import run_closed_loop

    truth, n, experiment, tf, noise = _three_links()[case]
    model, plant = flexctl.FlexibleLink(TABLE1, n), flexctl.FlexibleLink(truth, n)
    if experiment == "fuzzy":
        loop = fuzzy_loop(plant, *flexctl.PAPER_FUZZY.blocks())
    else:
        loop = sampled_hybrid_loop(plant, pd=augmented_pd(model),
                                   smc=pi_smc(model) if experiment == "hybrid" else None)
    run = run_closed_loop(loop, tf=tf)
    rec = RigRecord(run.time, {k: run.outputs[k] for k in ("tau", "theta", "w_tip")})
    rec = rec.with_noise({"w_tip": noise}, quantization={"theta": ENCODER_STEP}, seed=100 + case)
    fit = fit_link(rec, TABLE1, n_modes=n)
    for k, tol in (("EI", 0.02), ("payload_mass", 0.02), ("damping", 0.10)):
        true = getattr(truth, k)
        assert abs(fit.estimate[k] / true - 1) < tol
        assert abs(fit.estimate[k] - true) < 3 * fit.se[k]
