"""step_metrics(): against closed-form step responses and control.step_info.

Independent truths: the first-order lag 1 − e^{−at} (rise ln 9/a, 2 %
settling ln 50/a, IAE 1/a, ISE 1/2a, ITAE 1/a²), the underdamped
second-order step (overshoot 100 e^{−πζ/√(1−ζ²)}, crossings found here by
root finding on the analytic function), the non-minimum-phase step of
(1 − s)/(s + 1)² (undershoot 2e^{−1/2} − 1), and python-control's own
``step_info`` on the same samples.
"""

import dataclasses
import math

import control as ct
import numpy as np
import pytest
from scipy.optimize import brentq

from flexctl.controllers.hybrid import augmented_pd
from flexctl.loops import hybrid_loop
from flexctl.plant.model import FlexibleLink
from flexctl.plant.params import TABLE1
from flexctl.sim.metrics import StepMetrics, step_metrics
from flexctl.sim.simulation import simulate


def _resp(t, **signals):
    names = list(signals)
    y = np.vstack([np.asarray(signals[k], dtype=float) for k in names])
    return ct.TimeResponseData(t, y, output_labels=names, issiso=False)


def _second_order(zeta, wn):
    wd = wn * math.sqrt(1 - zeta**2)
    phi = math.acos(zeta)
    return lambda t: 1 - np.exp(-zeta * wn * t) * np.sin(wd * t + phi) / math.sqrt(1 - zeta**2)


T = np.linspace(0.0, 10.0, 10001)  # 1 ms


# ----------------------------------------------------------- closed forms
def test_first_order_lag():
    a = 2.0
    m = step_metrics(_resp(T, theta=1 - np.exp(-a * T)))
    assert m.rise_time == pytest.approx(math.log(9) / a, abs=1e-6)
    assert m.settling_time == pytest.approx(math.log(50) / a, abs=1e-6)
    assert m.overshoot == 0.0 and m.undershoot == 0.0
    assert m.steady_state_error == pytest.approx(math.exp(-20.0), abs=1e-12)
    assert m.iae == pytest.approx(1 / a, rel=1e-5)  # trapezoidal rule, 1 ms
    assert m.ise == pytest.approx(1 / (2 * a), rel=1e-5)
    assert m.itae == pytest.approx(1 / a**2, rel=1e-5)
    assert (m.band, m.residual_after, m.final_time) == (0.02, 3.0, 10.0)
    assert math.isnan(m.peak_torque) and math.isnan(m.residual_vibration)


def test_underdamped_second_order():
    zeta, wn = 0.5, 2.0
    y = _second_order(zeta, wn)
    m = step_metrics(_resp(T, theta=y(T)))
    tp = math.pi / (wn * math.sqrt(1 - zeta**2))
    t10 = brentq(lambda t: y(t) - 0.1, 1e-9, tp)
    t90 = brentq(lambda t: y(t) - 0.9, 1e-9, tp)
    # last exit from the 2 % band: scan the analytic curve finely, refine the root
    tt = np.linspace(0, 10, 200001)
    g = np.abs(y(tt) - 1) - 0.02
    k = np.nonzero(g >= 0)[0][-1]
    ts = brentq(lambda t: abs(y(t) - 1) - 0.02, tt[k], tt[k + 1])
    assert m.overshoot == pytest.approx(100 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2)),
                                        abs=1e-4)  # 16.303 %
    assert m.overshoot == pytest.approx(16.303, abs=1e-3)
    assert m.rise_time == pytest.approx(t90 - t10, abs=1e-6)
    assert m.settling_time == pytest.approx(ts, abs=1e-5)
    assert m.undershoot == pytest.approx(0.0, abs=1e-9)  # y(0) = 0 up to rounding


def test_non_minimum_phase_undershoot():
    y = 1 - np.exp(-T) - 2 * T * np.exp(-T)  # step of (1 − s)/(s + 1)²
    m = step_metrics(_resp(T, theta=y))
    assert m.undershoot == pytest.approx(100 * (2 * math.exp(-0.5) - 1), abs=1e-4)  # 21.306 %


def test_negative_reference_is_mirrored():
    a = 2.0
    pos = step_metrics(_resp(T, theta=1 - np.exp(-a * T)), reference=1.0)
    neg = step_metrics(_resp(T, theta=-(1 - np.exp(-a * T))), reference=-1.0)
    for f in ("rise_time", "settling_time", "overshoot", "undershoot", "iae", "ise", "itae"):
        assert getattr(neg, f) == pytest.approx(getattr(pos, f), rel=1e-12)
    assert neg.steady_state_error == pytest.approx(-pos.steady_state_error)


def test_torque_and_vibration_fields():
    w = 0.01 * np.sin(2 * np.pi * T)  # whole periods after 3 s: RMS = A/√2
    tau = 2 * np.exp(-T)
    m = step_metrics(_resp(T, theta=1 - np.exp(-T), tau=tau, w_tip=w))
    assert m.peak_torque == pytest.approx(2.0)
    assert m.mean_torque == pytest.approx(2 * (1 - math.exp(-10)) / 10, rel=1e-6)
    assert m.peak_tip_deflection == pytest.approx(0.01, rel=1e-6)
    assert m.residual_vibration == pytest.approx(0.01 / math.sqrt(2), rel=1e-6)
    later = step_metrics(_resp(T, theta=1 - np.exp(-T), w_tip=w * (T < 5)), residual_after=5.0)
    assert later.residual_vibration == pytest.approx(0.0, abs=1e-12)


def test_never_settles_or_rises():
    offset = step_metrics(_resp(T, theta=0.9 * (1 - np.exp(-2 * T))))  # 10 % short
    assert math.isnan(offset.settling_time)
    assert offset.steady_state_error == pytest.approx(0.1, abs=1e-6)
    assert math.isnan(step_metrics(_resp(T, theta=0.5 * (1 - np.exp(-T)))).rise_time)
    # about its own final value, the offset response does settle (as step_info's default)
    final = step_metrics(_resp(T, theta=0.9 * (1 - np.exp(-2 * T))), settle_about="final")
    assert final.settling_time == pytest.approx(math.log(50) / 2, abs=1e-4)


def test_frozen_dataclass_and_dict():
    m = step_metrics(_resp(T, theta=1 - np.exp(-T)))
    assert isinstance(m, StepMetrics)
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.overshoot = 1.0
    d = m.as_dict()
    assert d["band"] == 0.02 and set(d) == {f.name for f in dataclasses.fields(StepMetrics)}


# ---------------------------------------------------------- vs step_info
def _check_vs_step_info(t, y, reference, band):
    m = step_metrics(_resp(t, theta=y), reference=reference, band=band)
    si = ct.step_info(y, t, yfinal=reference, SettlingTimeThreshold=band,
                      RiseTimeLimits=(0.1, 0.9))
    dt = t[1] - t[0]
    # step_info takes the first sample past each level; this module interpolates.
    assert abs(m.rise_time - si["RiseTime"]) <= dt + 1e-12
    assert 0.0 <= si["SettlingTime"] - m.settling_time <= dt + 1e-12
    assert m.overshoot == pytest.approx(si["Overshoot"], abs=1e-9)
    assert m.undershoot == pytest.approx(si["Undershoot"], abs=1e-9)


@pytest.mark.parametrize("zeta, band", [(0.3, 0.02), (0.5, 0.05), (0.7, 0.02), (1.2, 0.02)])
def test_vs_step_info_on_second_order(zeta, band):
    t = np.linspace(0, 12, 1201)  # coarse: 10 ms
    if zeta < 1:
        y = _second_order(zeta, 2.0)(t)
    else:
        s1 = -2.0 * (zeta - math.sqrt(zeta**2 - 1))
        s2 = -2.0 * (zeta + math.sqrt(zeta**2 - 1))
        y = 1 - (s2 * np.exp(s1 * t) - s1 * np.exp(s2 * t)) / (s2 - s1)
    _check_vs_step_info(t, y, 1.0, band)


def test_vs_step_info_on_undershoot():
    t = np.linspace(0, 12, 1201)
    _check_vs_step_info(t, 1 - np.exp(-t) - 2 * t * np.exp(-t), 1.0, 0.02)


def test_vs_step_info_on_flexible_link_response():
    """A real loop response: the rigid-design PD on the linear Table 1 link (exact LTI)."""
    link = FlexibleLink(TABLE1, 1)
    pd = ct.linearize(augmented_pd(link, nonlinear=False), [], [0.0, 0.0, 0.0],
                      copy_names=True)
    resp = simulate(hybrid_loop(link, pd=pd, smc=None, plant="linear"), tf=10.0, reference=0.5)
    y = resp.outputs["theta"]
    _check_vs_step_info(resp.time, np.asarray(y), 0.5, 0.02)
    m = step_metrics(resp, reference=0.5)
    assert m.peak_torque == pytest.approx(0.5 * 5 * link.rigid_inertia())  # K_P θ_d M_r at t=0
    assert m.residual_vibration > 0.0


# -------------------------------------------------------------- bad input
@pytest.mark.parametrize("kw, name", [
    ({"reference": 0.0}, "reference"), ({"reference": math.nan}, "reference"),
    ({"reference": math.inf}, "reference"), ({"band": 0.0}, "band"), ({"band": 1.5}, "band"),
    ({"residual_after": 20.0}, "residual_after"), ({"residual_after": -1.0}, "residual_after"),
    ({"settle_about": "peak"}, "settle_about"), ({"output": "phi"}, "phi"),
])
def test_bad_input(kw, name):
    with pytest.raises(ValueError, match=name):
        step_metrics(_resp(T, theta=1 - np.exp(-T)), **kw)


def test_non_finite_data():
    y = 1 - np.exp(-T)
    y[5] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        step_metrics(_resp(T, theta=y))


def test_trapezoid_weights_are_the_trapezoidal_rule():
    """Σ c_k y_k is numpy.trapezoid to rounding, on an uneven grid and from an index k0 on."""
    from flexctl.sim.metrics import trapezoid_weights

    rng = np.random.default_rng(5)
    t = np.cumsum(rng.uniform(0.001, 0.01, 300))
    y = rng.normal(size=(4, 300))
    np.testing.assert_allclose(y @ trapezoid_weights(t), np.trapezoid(y, t, axis=-1), rtol=1e-13, atol=1e-15)
    for k0 in (0, 1, 150, 298, 299):
        np.testing.assert_allclose(y @ trapezoid_weights(t, k0), np.trapezoid(y[:, k0:], t[k0:], axis=-1),
                                   rtol=1e-13, atol=1e-15)
    assert np.all(trapezoid_weights(t, 150)[:150] == 0.0)
    assert trapezoid_weights(np.array([0.0]), 0).tolist() == [0.0]
