"""Input shapers: textbook closed forms, residual vibration by superposition and by simulation."""

import math

import control as ct
import numpy as np
import pytest

from flexctl import TABLE1, FlexibleLink, step_metrics
from flexctl.controllers.hybrid import augmented_pd
from flexctl.controllers.shaping import (
    Shaper,
    convolve,
    design_shaper,
    mode_parameters,
    residual_vibration,
    shape_reference,
    shaped_step,
    zv_shaper,
    zvd_shaper,
)
from flexctl.loops import hybrid_loop
from flexctl.sim.shaped import shaped_response

ZETAS = [0.0, 0.02, 0.045, 0.2, 0.6]


def k_factor(zeta):
    return math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))


def superposed_vibration(shaper, omega, zeta, t):
    """Free vibration x − 1 of ẍ + 2ζωẋ + ω²x = ω²u after a shaped unit step, by superposition.

    Unit-step response of the oscillator: 1 − e^{−ζωτ}(cos ω_dτ + ζω/ω_d sin ω_dτ), τ ≥ 0.
    """
    wd = omega * math.sqrt(1 - zeta**2)
    x = np.zeros_like(t)
    for ti, ai in zip(shaper.times, shaper.amplitudes, strict=True):
        tau = t - ti
        x += ai * np.where(tau >= 0, 1 - np.exp(-zeta * omega * tau) * (
            np.cos(wd * tau) + zeta * omega / wd * np.sin(wd * tau)), 0.0)
    return x - 1.0


def free_amplitude(x, t, omega, zeta):
    """a, b of x = e^{−ζωt}(a cos ω_d t + b sin ω_d t) by least squares; returns √(a² + b²)."""
    wd = omega * math.sqrt(1 - zeta**2)
    basis = np.column_stack([np.cos(wd * t), np.sin(wd * t)])
    (a, b), *_ = np.linalg.lstsq(basis, x * np.exp(zeta * omega * t), rcond=None)
    return math.hypot(a, b)


def oscillator(omega, zeta):
    return ct.ss([[0, 1], [-omega**2, -2 * zeta * omega]], [[0], [omega**2]], [[1, 0]], [[0]])


# ------------------------------------------------------------ closed forms
@pytest.mark.parametrize("zeta", ZETAS)
@pytest.mark.parametrize("omega", [1.0, 9.87, 130.0])
def test_zv_textbook_closed_form(omega, zeta):
    K = k_factor(zeta)
    wd = omega * math.sqrt(1 - zeta**2)
    s = zv_shaper(omega, zeta)
    np.testing.assert_allclose(s.times, [0.0, math.pi / wd], rtol=1e-14)
    np.testing.assert_allclose(s.amplitudes, [1 / (1 + K), K / (1 + K)], rtol=1e-14)
    assert s.duration == pytest.approx(math.pi / wd)
    assert s.omega == (omega,) and s.zeta == (zeta,)


@pytest.mark.parametrize("zeta", ZETAS)
@pytest.mark.parametrize("omega", [1.0, 9.87, 130.0])
def test_zvd_textbook_closed_form(omega, zeta):
    K = k_factor(zeta)
    wd = omega * math.sqrt(1 - zeta**2)
    s = zvd_shaper(omega, zeta)
    np.testing.assert_allclose(s.times, [0.0, math.pi / wd, 2 * math.pi / wd], rtol=1e-14)
    np.testing.assert_allclose(s.amplitudes, np.array([1, 2 * K, K**2]) / (1 + K) ** 2, rtol=1e-14)
    # ZVD is ZV convolved with itself
    zz = convolve(zv_shaper(omega, zeta), zv_shaper(omega, zeta))
    np.testing.assert_allclose(zz.times, s.times, rtol=1e-14)
    np.testing.assert_allclose(zz.amplitudes, s.amplitudes, rtol=1e-14)


def test_undamped_values():
    assert zv_shaper(2.0).amplitudes.tolist() == [0.5, 0.5]
    assert zvd_shaper(2.0).amplitudes.tolist() == [0.25, 0.5, 0.25]
    assert zvd_shaper(2.0).times[-1] == pytest.approx(math.pi)


# ------------------------------------------------------------ residual vibration
@pytest.mark.parametrize("zeta", ZETAS)
def test_residual_vibration_zero_at_design_by_superposition(zeta):
    omega = 9.87
    unshaped = Shaper([0.0], [1.0])
    t = np.linspace(0, 10, 4001)
    x0 = superposed_vibration(unshaped, omega, zeta, t)
    for make in (zv_shaper, zvd_shaper):
        s = make(omega, zeta)
        after = t >= s.duration
        x = superposed_vibration(s, omega, zeta, t)
        assert np.max(np.abs(x[after])) < 1e-12
        assert residual_vibration(s, omega, zeta) == pytest.approx(0.0, abs=1e-14)
    # V = 1 without a shaper, and V is the amplitude ratio of the free vibration
    assert residual_vibration(unshaped, omega, zeta) == pytest.approx(1.0, rel=1e-14)
    # off design, V is the ratio of the two free-vibration amplitudes e^{ζωt}|x| (fitted)
    s = zv_shaper(1.2 * omega, zeta)
    x = superposed_vibration(s, omega, zeta, t)
    after = (t >= s.duration) & (t <= s.duration + 2 * 2 * math.pi / omega)   # 2 periods
    ratio = free_amplitude(x[after], t[after], omega, zeta) / free_amplitude(
        x0[after], t[after], omega, zeta)
    assert ratio == pytest.approx(float(residual_vibration(s, omega, zeta)), rel=1e-9)


def test_zvd_flat_at_design_zv_not():
    omega, zeta, h = 10.0, 0.05, 1e-4
    for make, flat in ((zv_shaper, False), (zvd_shaper, True)):
        s = make(omega, zeta)
        v = residual_vibration(s, omega * np.array([1 - h, 1 + h]), zeta)
        slope = np.max(v) / (h * omega)
        assert (slope < 1e-3) == flat
    # undamped, by hand: ZV gives |½ + ½e^{jθ}| = |cos(θ/2)|, ZVD |¼ + ½e^{jθ} + ¼e^{2jθ}| = cos²(θ/2),
    # θ = π ω/ω_design: at 5 % frequency error 7.8 % and 0.62 % of the unshaped vibration
    half = math.pi * 1.05 / 2
    assert float(residual_vibration(zv_shaper(omega), 1.05 * omega)) == pytest.approx(
        abs(math.cos(half)), rel=1e-10)
    assert float(residual_vibration(zvd_shaper(omega), 1.05 * omega)) == pytest.approx(
        math.cos(half) ** 2, rel=1e-10)


def test_convolve_cancels_both_modes():
    s = convolve(zv_shaper(10.0, 0.05), zvd_shaper(29.0, 0.02))
    assert len(s) == 6 and s.amplitudes.sum() == pytest.approx(1.0)
    assert s.duration == pytest.approx(zv_shaper(10.0, 0.05).duration + zvd_shaper(29.0, 0.02).duration)
    assert residual_vibration(s, 10.0, 0.05) == pytest.approx(0.0, abs=1e-13)
    assert residual_vibration(s, 29.0, 0.02) == pytest.approx(0.0, abs=1e-13)
    # coincident impulses merge: ZV(ω) * ZV(ω) has 3 impulses, not 4
    assert len(convolve(zv_shaper(3.0), zv_shaper(3.0))) == 3


# ------------------------------------------------------------ sampled references
@pytest.mark.parametrize("dt", [1e-3, 5e-3, 0.01])
@pytest.mark.parametrize("make", [zv_shaper, zvd_shaper])
def test_shaped_step_on_undamped_oscillator_leaves_no_vibration(make, dt):
    """Simulated with python-control: the residual is the stated O((ωΔ)²) bound, vs 1 unshaped."""
    omega = 10.0
    s = make(omega)
    T = np.arange(0.0, 4.0 + dt / 2, dt)
    osc = oscillator(omega, 0.0)
    y = ct.forced_response(osc, T, shaped_step(s, T)).outputs
    y0 = ct.forced_response(osc, T, np.ones_like(T)).outputs
    after = T > s.duration + dt
    resid = np.max(np.abs(y[after] - 1))
    assert np.max(np.abs(y0[after] - 1)) > 0.99
    assert resid <= (omega * dt) ** 2 / 6 + 1e-9
    if dt == 1e-3:
        assert resid < 2e-5


def test_shaped_step_zoh_on_discrete_oscillator():
    omega, dt = 10.0, 0.01
    s = zv_shaper(omega)
    osc = ct.c2d(oscillator(omega, 0.0), dt, "zoh")
    T = np.arange(0.0, 4.0 + dt / 2, dt)
    y = ct.forced_response(osc, T, shaped_step(s, T, hold="zoh")).outputs
    after = T > s.duration + dt
    assert np.max(np.abs(y[after] - 1)) <= (omega * dt) ** 2 / 8 + 1e-9
    # the linear-hold sampling is the wrong one for a ZOH loop: much larger residual
    y_lin = ct.forced_response(osc, T, shaped_step(s, T, hold="linear")).outputs
    assert np.max(np.abs(y_lin[after] - 1)) > 5 * np.max(np.abs(y[after] - 1))


def test_shaped_step_values():
    t = np.linspace(0.0, 1.0, 11)
    s = zv_shaper(math.pi / 0.5)            # impulses 0.5 at 0 s and at 0.5 s (on the grid)
    np.testing.assert_allclose(shaped_step(s, t, 2.0),
                               [1, 1, 1, 1, 1, 1.5, 2, 2, 2, 2, 2], rtol=1e-12)
    s = zv_shaper(math.pi / 0.53)           # second impulse at 0.53 s, off the grid
    u = shaped_step(s, t)
    np.testing.assert_allclose(u[:5], 0.5)
    assert u[5] == pytest.approx(0.5 + 0.5 * 0.2)      # clip((0.5-0.53)/0.1 + 0.5)
    np.testing.assert_allclose(u[6:], 1.0)
    np.testing.assert_allclose(shaped_step(s, t, hold="zoh")[5], 0.5 + 0.5 * 0.7)  # (0.6-0.53)/0.1


def test_shape_reference_of_a_smooth_reference_is_the_delayed_sum():
    t = np.linspace(0.0, 3.0, 3001)
    r = 1 - np.cos(np.pi * np.clip(t, 0, 1)) / 1.0          # starts at rest: r(0) = 0
    r = 0.5 * r
    s = zvd_shaper(7.0, 0.1)
    expected = sum(a * np.interp(t - ti, t, r, left=0.0) for ti, a in zip(s.times, s.amplitudes,
                                                                          strict=True))
    np.testing.assert_allclose(shape_reference(s, t, r), expected, atol=1e-14)
    # a step given as samples equals shaped_step
    np.testing.assert_allclose(shape_reference(s, t, np.full(t.shape, 0.7)), shaped_step(s, t, 0.7),
                               atol=1e-14)
    # final value kept, initial value respected
    out = shape_reference(s, t, np.full(t.shape, 2.0), initial=1.0)
    assert out[-1] == pytest.approx(2.0) and out[0] == pytest.approx(1.0 + s.amplitudes[0])


# ------------------------------------------------------------ from the model's modes
def pd_only_linear_loop(n=1):
    link = FlexibleLink(TABLE1, n)
    pd = augmented_pd(link, nonlinear=False)
    pd = ct.linearize(pd, [], np.zeros(pd.ninputs), name="pd", copy_names=True)
    return link, hybrid_loop(link, pd=pd, smc=None, plant="linear")


def test_mode_parameters_of_link_and_loop():
    link = FlexibleLink(TABLE1, 2)
    m = mode_parameters(link)
    np.testing.assert_allclose(m.omega, link.frequencies(), rtol=1e-3)   # lightly damped
    p = link.linear().poles()
    p = p[p.imag > 0]
    np.testing.assert_allclose(np.sort(m.zeta), np.sort(-p.real / np.abs(p)), rtol=1e-12)
    _, loop = pd_only_linear_loop(1)
    m = mode_parameters(loop)
    assert m.omega.size == 1                                   # rigid poles are real
    assert 13.5 < m.omega[0] < 14.0 and 0.02 < m.zeta[0] < 0.08   # 13.87 rad/s, 0.036
    with pytest.raises(ValueError, match="no oscillatory pole"):
        mode_parameters(ct.tf([1], [1, 3, 2]))


def test_design_shaper_cancels_the_closed_loop_mode_in_simulation():
    link, loop = pd_only_linear_loop(1)
    m = mode_parameters(loop)
    plain = step_metrics(ct.forced_response(loop, np.linspace(0, 8, 1601), np.ones(1601)),
                         residual_after=3.0)
    for kind in ("zv", "zvd"):
        s = design_shaper(loop, kind)
        assert residual_vibration(s, m.omega[0], m.zeta[0]) == pytest.approx(0.0, abs=1e-12)
        resp = shaped_response(loop, s, tf=8.0)
        assert resp.solver["solver"] == "lti-exact"
        shaped = step_metrics(resp, residual_after=3.0)
        assert shaped.residual_vibration < 0.06 * plain.residual_vibration
        assert abs(shaped.steady_state_error) < 1e-3
        # the PD's kick is split over the impulses; by superposition (the loop is
        # linear) the shaped torque is sum_i A_i tau(t - t_i) of the plain one, each
        # delayed jump sampled as the one-sample ramp centred on t_i that
        # shape_reference documents (a moving average of the plain response over
        # one output step). Measured: ZV 0.616, ZVD 0.570 of the plain peak (the
        # second ZV impulse, half a period = 0.23 s later, lands before the first
        # one's torque has decayed).
        t = np.linspace(0, 8, 16001)
        tau = np.asarray(ct.forced_response(loop, t, np.ones(t.size)).outputs[
            list(loop.output_labels).index("tau")])
        step = resp.time[1] - resp.time[0]
        offsets = np.linspace(-step / 2, step / 2, 101)
        sup = sum(a * (np.interp(t - ti, t, tau, left=0.0) if ti == 0 else
                       np.mean([np.interp(t - ti - u, t, tau, left=0.0) for u in offsets], axis=0))
                  for a, ti in zip(s.amplitudes, s.times, strict=True))
        sup = np.interp(resp.time, t, sup)          # on the response's own samples
        assert shaped.peak_torque == pytest.approx(np.max(np.abs(sup)), rel=2e-3)
        assert shaped.peak_torque < 0.62 * plain.peak_torque


def test_design_shaper_several_modes():
    link = FlexibleLink(TABLE1, 2)
    s = design_shaper(link, "zv", modes=2)
    m = mode_parameters(link)
    for w, z in zip(m.omega, m.zeta, strict=True):
        assert residual_vibration(s, w, z) == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(ValueError, match="only 2 vibration"):
        design_shaper(link, "zv", modes=3)


def test_shaped_response_on_nonlinear_and_discrete_loops():
    link = FlexibleLink(TABLE1, 1)
    loop = hybrid_loop(link)
    s = zv_shaper(10.0, 0.05)
    r = shaped_response(loop, s, tf=1.0)
    assert r.solver["solver"] == "adaptive"
    assert r.outputs.shape[1] == 201
    u = r.inputs[0] if r.inputs.ndim == 2 else r.inputs
    np.testing.assert_allclose(u, shaped_step(s, r.time))
    from flexctl.loops import sampled_hybrid_loop
    dl = sampled_hybrid_loop(link, dt=0.01, plant="linear")
    r = shaped_response(dl, s, tf=0.5)
    assert r.solver["solver"] == "discrete" and r.time[1] == pytest.approx(0.01)
    from flexctl.controllers.hybrid import pi_smc
    with pytest.raises(ValueError, match="fixed-step"):
        shaped_response(hybrid_loop(link, smc=pi_smc(link, law="sign")), s, tf=0.5)


# ------------------------------------------------------------ bad input
@pytest.mark.parametrize("kw, match", [
    ({"omega": 0.0}, "omega must be positive"),
    ({"omega": -1.0}, "omega must be positive"),
    ({"omega": float("nan")}, "omega must be finite"),
    ({"omega": 1.0, "zeta": 1.0}, r"zeta must be in \[0, 1\)"),
    ({"omega": 1.0, "zeta": -0.1}, "zeta must be non-negative"),
])
def test_bad_mode(kw, match):
    for make in (zv_shaper, zvd_shaper):
        with pytest.raises(ValueError, match=match):
            make(**kw)


def test_bad_shapers_and_grids():
    with pytest.raises(ValueError, match="sum to 1"):
        Shaper([0.0, 1.0], [0.5, 0.6])
    with pytest.raises(ValueError, match="ascending"):
        Shaper([0.0, 0.0], [0.5, 0.5])
    with pytest.raises(ValueError, match="equal length"):
        Shaper([0.0, 1.0], [1.0])
    s = zv_shaper(1.0)
    with pytest.raises(ValueError, match="uniform"):
        shaped_step(s, [0.0, 0.1, 0.3])
    with pytest.raises(ValueError, match="one value per time point"):
        shape_reference(s, [0.0, 0.1, 0.2], [1.0, 1.0])
    with pytest.raises(ValueError, match="hold must be one of"):
        shaped_step(s, [0.0, 0.1], hold="cubic")
    with pytest.raises(TypeError, match="Shaper"):
        convolve(s, "zv")
    with pytest.raises(ValueError, match="kind must be one of"):
        design_shaper(FlexibleLink(TABLE1, 1), "zvdd")
