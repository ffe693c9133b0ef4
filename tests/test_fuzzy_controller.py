"""Tests of the discrete fuzzy PI+D controller against hand-written recursions."""

import control as ct
import numpy as np
import pytest

from flexctl.controllers.fuzzy_pid import FUZZY_PID_STATES, equivalent_pid, fuzzy_pid


def F_ref(x, z, L):
    """The fuzzy block evaluated literally from its rule base (independent truth)."""
    px = min(max((x + L) / (2 * L), 0.0), 1.0)
    pz = min(max((z + L) / (2 * L), 0.0), 1.0)
    nx, nz = 1 - px, 1 - pz
    a, b = min(nx, nz), min(px, pz)
    c = min(1.0, min(nx, pz) + min(px, nz))
    return L * (b - a) / (a + b + c)


def simulate(ctrl, ref, y, dt, X0=0.0):
    t = np.arange(len(y)) * dt
    res = ct.input_output_response(ctrl, t, [ref, y], X0, return_states=True)
    return res.outputs.reshape(-1), res.states


KP, KI, KD, KUPI, KUD, L, DT = 2.0, 3.0, 0.5, 1.5, 0.8, 5.0, 0.1


def test_hand_computed_recursion_after_a_step():
    ref = np.ones(6)                                   # unit step at t = 0
    y = np.array([0.0, 0.05, 0.2, 0.3, 0.35, 0.33])
    u, states = simulate(fuzzy_pid(KP, KI, KD, KUPI, KUD, L, DT), ref, y, DT)

    # n = 0: e(0) = 1, e(-T) = 0 -> x = K_i e = 3, z = K_p (1 - 0)/T = 20 -> clipped to 5.
    #   p_x = (3 + 5)/10 = 0.8, n_x = 0.2, p_z = 1, n_z = 0
    #   a = min(0.2, 0) = 0, b = min(0.8, 1) = 0.8, c = min(0.2, 1) + min(0.8, 0) = 0.2
    #   F = 5 (0.8 - 0) / (0 + 0.8 + 0.2) = 4  ->  u_PI(0) = 1.5 * 4 = 6
    #   D part at rest: y(-T) = y(0) -> v = 0 -> u_D(0) = -0 + 0.8 F(0, 0) = 0
    assert u[0] == pytest.approx(6.0, abs=1e-12)
    # n = 1: e = 0.95 -> x = 2.85, z = 2 (0.95 - 1)/0.1 = -1
    #   p_x = 0.785, n_x = 0.215, p_z = 0.4, n_z = 0.6
    #   a = 0.215, b = 0.4, c = 0.215 + 0.6 = 0.815 -> F = 5 * 0.185 / 1.43
    u_pi1 = 6.0 + 1.5 * 5 * 0.185 / 1.43
    #   D: v(1) = 0.05/0.1 = 0.5 -> x_D = K_d v(1) = 0.25, z_D = K_d v(0) = 0
    #   p = 0.525, n = 0.475; p_z = n_z = 0.5: a = 0.475, b = 0.5, c = 0.475 + 0.5
    #   F = 5 * 0.025 / 1.95
    u_d1 = -0.0 + 0.8 * 5 * 0.025 / 1.95
    assert u[1] == pytest.approx(u_pi1 - u_d1, abs=1e-12)

    # n >= 2: eq. 33 written out with the literal rule base
    e_prev, u_pi, u_d = 1.0 - y[1], u_pi1, u_d1
    v_prev = (y[1] - y[0]) / DT
    for n in range(2, len(y)):
        prev_pi, prev_d = u_pi, u_d
        e = ref[n] - y[n]
        u_pi = u_pi + KUPI * F_ref(KI * e, KP * (e - e_prev) / DT, L)
        v = (y[n] - y[n - 1]) / DT
        u_d = -u_d + KUD * F_ref(KD * v, KD * v_prev, L)
        assert u[n] == pytest.approx(u_pi - u_d, abs=1e-12), n
        e_prev, v_prev = e, v
    # the state at sample n holds u_PI and u_D of sample n-1
    assert states[FUZZY_PID_STATES.index("u_pi"), -1] == pytest.approx(prev_pi, abs=1e-12)
    assert states[FUZZY_PID_STATES.index("u_d"), -1] == pytest.approx(prev_d, abs=1e-12)
    assert states[FUZZY_PID_STATES.index("e_prev"), -1] == pytest.approx(ref[-2] - y[-2])


def test_closed_loop_with_strictly_proper_plant_matches_hand_loop():
    dt = 0.01
    plant = ct.c2d(ct.ss([[0, 1], [0, -1.0]], [[0], [1.0]], [[1.0, 0]], [[0.0]]), dt, "zoh")
    plant = ct.ss(plant.A, plant.B, plant.C, plant.D, dt, inputs="tau", outputs="theta",
                  name="plant")
    kp, ki, kd, kupi, kud, Lb = 0.5, 0.2, 0.3, 0.2, 0.4, 2.0
    ctrl = fuzzy_pid(kp, ki, kd, kupi, kud, Lb, dt, inputs=("theta_ref", "theta"),
                     outputs="tau", name="hub")
    loop = ct.interconnect([ctrl, plant], inputs="theta_ref", outputs=["theta", "tau"])
    n = 400
    t = np.arange(n) * dt
    res = ct.input_output_response(loop, t, np.ones(n))
    theta, tau = res.outputs

    # hand loop: y(n) = C x(n) (no feedthrough), u(n) from eq. 33, x(n+1) = A x + B u
    A, B, C = plant.A, plant.B.ravel(), plant.C.ravel()
    x = np.zeros(2)
    e_prev = u_pi = u_d = v_prev = 0.0
    y_prev = None
    for k in range(n):
        y = C @ x
        y_prev = y if y_prev is None else y_prev
        e = 1.0 - y
        u_pi += kupi * F_ref(ki * e, kp * (e - e_prev) / dt, Lb)
        v = (y - y_prev) / dt
        u_d = -u_d + kud * F_ref(kd * v, kd * v_prev, Lb)
        u = u_pi - u_d
        assert theta[k] == pytest.approx(y, abs=1e-10)
        assert tau[k] == pytest.approx(u, abs=1e-10)
        x = A @ x + B * u
        e_prev, y_prev, v_prev = e, y, v
    assert theta[-1] > 0.5           # the loop does track the step


def test_small_signal_equivalent_to_discrete_pi_plus_d():
    # For L much larger than the inputs, F = (x + z)/4 and the controller is the
    # PI+D of GUIDE sec. 2: u_PI = (K_uPI/4T)(K_p e + K_i T sum e), u_D = (K_uD/4) K_d dy/dt.
    dt, kp, ki, kd, kupi, kud = 1e-3, 4000.0, 50.0, 800.0, 0.01, 0.05
    big_L = 1e12
    rng = np.random.default_rng(3)
    n = 300
    y = np.cumsum(rng.normal(0, 1e-4, n))
    ref = np.where(np.arange(n) >= 50, 0.01, 0.0)        # a step inside the run
    u, _ = simulate(fuzzy_pid(kp, ki, kd, kupi, kud, big_L, dt), ref, y, dt)

    e = ref - y
    Kp, Ki, Kd = kupi * kp / (4 * dt), kupi * ki / (4 * dt), kud * kd / 4
    dy = np.diff(y, prepend=y[0])                     # y(-T) = y(0)
    u_lin = Kp * e + Ki * dt * np.cumsum(e) - Kd * dy / dt
    np.testing.assert_allclose(u, u_lin, rtol=1e-7, atol=1e-9 * np.max(np.abs(u_lin)))
    assert equivalent_pid(kp, ki, kd, kupi, kud, dt) == pytest.approx((Kp, Ki, Kd))


def test_d_part_constant_output_no_alternation():
    n = 40
    y = np.full(n, 0.7)
    # no PI action: u = -u_D
    ctrl = fuzzy_pid(KP, KI, KD, 0.0, KUD, L, DT)
    u, _ = simulate(ctrl, np.ones(n), y, DT)
    assert np.all(u == 0.0)
    # error zero and output constant: the whole controller stays at exactly zero
    u, _ = simulate(fuzzy_pid(KP, KI, KD, KUPI, KUD, L, DT), y, y, DT)
    assert np.all(u == 0.0)
    # whereas a start with y(-T) = 0 (state 'started' = 1) gives a derivative kick
    X0 = np.zeros(len(FUZZY_PID_STATES))
    X0[FUZZY_PID_STATES.index("started")] = 1.0
    u_naive, _ = simulate(ctrl, np.ones(n), y, DT, X0=X0)
    assert abs(u_naive[0]) > 0.1


@pytest.mark.parametrize("rate", [0.5, 3.0, 1e3])       # linear, mildly and fully saturated
def test_d_part_ramp_then_hold_returns_to_zero(rate):
    # y at rest, ramps for 6 samples, then holds.  From the rule base
    # F(a, a) = 2 F(a, 0) (both have max = a), so the recursion
    # u_D(n) = -u_D(n-1) + K_uD F(K_d v(n), K_d v(n-1)) stays at K_uD F(a, a)/2
    # during the ramp and returns to 0 exactly when it stops -- no (-1)^n mode.
    n = 30
    y = np.concatenate([np.zeros(3), rate * DT * np.arange(1, 7), np.full(n - 9, 6 * rate * DT)])
    u, _ = simulate(fuzzy_pid(KP, KI, KD, 0.0, KUD, L, DT), np.zeros(n), y, DT)
    u_d = -u
    a = KD * rate
    assert F_ref(a, a, L) == pytest.approx(2 * F_ref(a, 0.0, L), rel=1e-14)
    np.testing.assert_allclose(u_d[3:9], KUD * F_ref(a, a, L) / 2, rtol=1e-12)
    np.testing.assert_allclose(u_d[9:], 0.0, atol=1e-12)
    np.testing.assert_allclose(u_d[:3], 0.0, atol=0)


def test_anti_windup_bounds_and_recovery():
    n, flip = 60, 40
    e = np.where(np.arange(n) < flip, 1.0, -0.2)       # long positive error, then negative
    y = np.zeros(n)
    u_max, kp = 2.0, 0.1                               # small kp: no proportional kick clipping
    ctrl = fuzzy_pid(kp, KI, KD, KUPI, KUD, L, DT, u_max=u_max)
    u, states = simulate(ctrl, e, y, DT)
    assert np.all(np.abs(u) <= u_max)
    assert np.all(np.abs(states[FUZZY_PID_STATES.index("u_pi")]) <= u_max)
    assert np.all(u[1:flip] == u_max)                   # saturated while the error is positive
    assert u[flip] < u_max                              # ... and leaves saturation at once
    # Without anti-windup (limit applied afterwards) the integral winds up and the
    # saturated output persists long after the error has changed sign:
    u_free, _ = simulate(fuzzy_pid(kp, KI, KD, KUPI, KUD, L, DT), e, y, DT)
    assert np.all(np.clip(u_free[flip:flip + 10], -u_max, u_max) == u_max)
    # the first post-flip value is the clamped state plus one increment (eq. 33)
    e0, e1 = 1.0, -0.2
    expected = u_max + KUPI * F_ref(KI * e1, kp * (e1 - e0) / DT, L)
    assert -u_max < expected < u_max - 0.5
    assert u[flip] == pytest.approx(expected, abs=1e-12)


def test_signal_names_no_params_and_two_blocks_in_one_interconnect():
    hub = fuzzy_pid(KP, KI, KD, KUPI, KUD, L, DT, inputs=("theta_ref", "theta"), outputs="tau_r",
                    name="hub")
    vib = fuzzy_pid(KP, KI, 0.7, KUPI, KUD, L, DT, inputs=("zero", "delta_1"), outputs="tau_f",
                    name="vib")
    assert hub.input_labels == ["theta_ref", "theta"] and hub.output_labels == ["tau_r"]
    assert hub.state_labels == list(FUZZY_PID_STATES)
    assert hub.params == {} and hub.dt == DT and hub.nstates == 6
    both = ct.interconnect([hub, vib], inputs=["theta_ref", "theta", "zero", "delta_1"],
                           outputs=["tau_r", "tau_f"])
    assert both.params == {}
    t = np.arange(5) * DT
    res = ct.input_output_response(both, t, [np.ones(5), np.zeros(5), np.zeros(5), np.zeros(5)])
    r1, _ = simulate(hub, np.ones(5), np.zeros(5), DT)
    np.testing.assert_allclose(res.outputs[0], r1, atol=1e-14)
    np.testing.assert_allclose(res.outputs[1], 0.0, atol=0)


@pytest.mark.parametrize(
    "kwargs, exc, match",
    [
        (dict(L=0.0), ValueError, "L must be positive"),
        (dict(L=-2.0), ValueError, "L must be positive"),
        (dict(dt=0.0), ValueError, "dt must be positive"),
        (dict(dt=-1e-3), ValueError, "dt must be positive"),
        (dict(kp=np.nan), ValueError, "kp must be finite"),
        (dict(kud=np.inf), ValueError, "kud must be finite"),
        (dict(ki="3"), TypeError, "ki must be a real number"),
        (dict(u_max=0.0), ValueError, "u_max must be positive"),
        (dict(L_d=-1.0), ValueError, "L_d must be positive"),
        (dict(inputs=("ref",)), ValueError, "inputs must be 2"),
        (dict(outputs=["a", "b"]), ValueError, "outputs must be 1"),
    ],
)
def test_bad_input(kwargs, exc, match):
    args = dict(kp=KP, ki=KI, kd=KD, kupi=KUPI, kud=KUD, L=L, dt=DT)
    args.update(kwargs)
    with pytest.raises(exc, match=match):
        fuzzy_pid(**args)
