"""Tests of sampled(): exact ZOH for StateSpace, RK4 for nonlinear systems."""

import control as ct
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flexctl.sampling import rk4_substeps, sampled, zoh_matrices


def random_stable_ss(rng, n=4, m=2, p=3, name="plant"):
    A = rng.normal(size=(n, n))
    A -= (np.max(np.linalg.eigvals(A).real) + 0.3) * np.eye(n)
    return ct.ss(A, rng.normal(size=(n, m)), rng.normal(size=(p, n)), np.zeros((p, m)),
                 inputs=[f"u{i}" for i in range(m)], outputs=[f"y{i}" for i in range(p)],
                 states=[f"s{i}" for i in range(n)], name=name)


def test_zoh_matches_c2d_random_stable_system():
    rng = np.random.default_rng(7)
    sys = random_stable_ss(rng)
    dt = 0.05
    sd, cd = sampled(sys, dt), ct.c2d(sys, dt, "zoh")
    t = np.arange(300) * dt
    U = rng.normal(size=(2, t.size))
    X0 = rng.normal(size=4)
    r1 = ct.input_output_response(sd, t, U, X0, return_states=True)
    r2 = ct.input_output_response(cd, t, U, X0, return_states=True)
    np.testing.assert_allclose(r1.outputs, r2.outputs, rtol=0, atol=1e-9)
    np.testing.assert_allclose(r1.states, r2.states, rtol=0, atol=1e-9)
    Ad, Bd = zoh_matrices(sys.A, sys.B, dt)
    np.testing.assert_allclose(Ad, cd.A, atol=1e-12)
    np.testing.assert_allclose(Bd, cd.B, atol=1e-12)
    # names and timebase
    assert sd.dt == dt and sd.name == "plant$sampled"
    assert (sd.input_labels, sd.output_labels, sd.state_labels) == \
        (sys.input_labels, sys.output_labels, sys.state_labels)


@pytest.mark.parametrize("zeta", [0.002, 0.05])
def test_zoh_lightly_damped_oscillator_against_analytic_step(zeta):
    # x'' + 2 zeta w x' + w^2 x = u; a held unit step is exact under ZOH, so the
    # samples must equal the analytic continuous step response.
    w, dt = 30.0, 0.013
    osc = ct.ss([[0, 1], [-w**2, -2 * zeta * w]], [[0], [1]], [[1, 0], [0, 1]], 0,
                inputs="f", outputs=["q", "qd"], states=["q", "qd"], name="osc")
    sd = sampled(osc, dt)
    t = np.arange(800) * dt
    y = ct.input_output_response(sd, t, np.ones_like(t)).outputs
    s, wd = zeta * w, w * np.sqrt(1 - zeta**2)
    q = (1 - np.exp(-s * t) * (np.cos(wd * t) + s / wd * np.sin(wd * t))) / w**2
    qd = np.exp(-s * t) * np.sin(wd * t) / wd
    np.testing.assert_allclose(y[0], q, rtol=0, atol=1e-9 / w**2)
    np.testing.assert_allclose(y[1], qd, rtol=0, atol=1e-9 / w)
    # the same against c2d with random input
    rng = np.random.default_rng(0)
    U = rng.normal(size=t.size)
    r1 = ct.input_output_response(sd, t, U, [0.01, -0.2]).outputs
    r2 = ct.input_output_response(ct.c2d(osc, dt, "zoh"), t, U, [0.01, -0.2]).outputs
    np.testing.assert_allclose(r1, r2, rtol=0, atol=1e-9)
    # RK4 on the same StateSpace converges to the exact ZOH (O(h^4))
    err = []
    for n_sub in (2, 4):
        r = ct.input_output_response(sampled(osc, dt, method="rk4", substeps=n_sub), t, U,
                                     [0.01, -0.2]).outputs
        err.append(np.max(np.abs(r - r2)))
    assert err[1] < err[0] / 12      # ~16x per halving of h


def duffing(k=4.0, beta=2.0, c=0.1, name="duffing"):
    def f(t, x, u, p):
        return np.array([x[1], -p["duf_k"] * x[0] - p["duf_beta"] * x[0] ** 3
                         - p["duf_c"] * x[1] + u[0]])

    def h(t, x, u, p):
        return np.array([x[0], p["duf_k"] * x[0] + p["duf_beta"] * x[0] ** 3])

    return ct.nlsys(f, h, inputs="force", outputs=["pos", "spring"], states=["pos", "vel"],
                    params={"duf_k": k, "duf_beta": beta, "duf_c": c}, name=name)


def ivp_samples(sys, t, U, x0, params):
    """Tightly integrated continuous run with the input held on each period."""
    x = np.asarray(x0, float)
    xs = [x]
    for n in range(t.size - 1):
        sol = solve_ivp(lambda tt, xx, un=U[n]: sys.updfcn(tt, xx, [un], params), (t[n], t[n + 1]), x,
                        method="DOP853", rtol=1e-10, atol=1e-12)
        x = sol.y[:, -1]
        xs.append(x)
    return np.array(xs).T


def test_rk4_duffing_matches_solve_ivp_with_held_input():
    sys = duffing()
    dt = 0.02
    t = np.arange(250) * dt                           # 5 s
    rng = np.random.default_rng(5)
    U = rng.uniform(-3, 3, t.size)
    x0 = [0.8, 0.0]
    sd = sampled(sys, dt)
    # default substeps: |lambda| = sqrt(k) = 2 rad/s at the origin -> 1 substep
    assert sd.substeps == 1
    res = ct.input_output_response(sd, t, U, x0, return_states=True)
    ref = ivp_samples(sys, t, U, x0, sys.params)
    err_default = np.max(np.abs(res.states - ref))
    # |x| <= 0.8, so the local stiffness k + 3 beta x^2 <= 7.9 (|lambda| <= 2.8 rad/s,
    # |lambda| h <= 0.056).  Bound of rk4_substeps' Notes: rho t theta^4 / 120 ~ 1e-6
    # (measured 5.7e-7).
    assert np.max(np.abs(ref[0])) <= 0.8 + 1e-12
    assert err_default < 2e-6
    res8 = ct.input_output_response(sampled(sys, dt, substeps=8), t, U, x0, return_states=True)
    err8 = np.max(np.abs(res8.states - ref))
    assert err8 < 1e-8
    assert err8 < err_default / 500                   # O(h^4): 8^4 = 4096
    # output = continuous output function at the samples
    spring = sys.params["duf_k"] * ref[0] + sys.params["duf_beta"] * ref[0] ** 3
    np.testing.assert_allclose(res8.outputs[1], spring, atol=1e-7)


def test_params_are_passed_through():
    sys = duffing()
    sd = sampled(sys, 0.02, substeps=8)
    assert sd.params == sys.params
    t = np.arange(100) * 0.02
    U = np.sin(t)
    new = {"duf_beta": 0.5}
    res = ct.input_output_response(sd, t, U, [0.3, 0.0], params=new, return_states=True)
    ref = ivp_samples(sys, t, U, [0.3, 0.0], sys.params | new)
    np.testing.assert_allclose(res.states, ref, atol=1e-8)
    ref_old = ivp_samples(sys, t, U, [0.3, 0.0], sys.params)
    assert np.max(np.abs(res.states - ref_old)) > 1e-3        # the change did matter


def test_time_varying_system_sees_the_right_times():
    # x' = cos(t) (independent of x and u): exact x(t) = sin(t); RK4 integrates
    # cos exactly to O(h^4), so this checks the substep times t + i h (+ h/2).
    sys = ct.nlsys(lambda t, x, u, p: [np.cos(t)], None, inputs=1, states=["x"], outputs=["x"])
    sd = sampled(sys, 0.1, substeps=4)
    t = np.arange(60) * 0.1
    y = ct.input_output_response(sd, t, 0.0).outputs
    np.testing.assert_allclose(y, np.sin(t), atol=1e-8)


def test_strictly_proper_output_and_loop_with_feedthrough_controller():
    sys = duffing()
    sd = sampled(sys, 0.01)
    x = np.array([0.3, -0.1])
    assert np.array_equal(sd.output(0.0, x, [5.0]), sd.output(0.0, x, [-2.0]))
    # a direct-feedthrough discrete controller u = -2 (pos - ref): no algebraic loop
    k = ct.nlsys(None, lambda t, x, u, p: [-2.0 * (u[1] - u[0])], inputs=["ref", "pos"],
                 outputs=["force"], dt=0.01, name="k")
    loop = ct.interconnect([k, sd], inputs="ref", outputs=["pos", "force"], check_unused=False)
    t = np.arange(200) * 0.01
    res = ct.input_output_response(loop, t, np.ones_like(t))
    pos, force = res.outputs
    np.testing.assert_allclose(force, -2.0 * (pos - 1.0), atol=1e-14)   # same-sample feedback
    assert pos[0] == 0.0 and pos[1] > 0.0          # the plant responds one sample later


def test_statespace_with_feedthrough_keeps_it():
    sys = ct.ss([[-1.0]], [[1.0]], [[2.0]], [[0.5]], inputs="u", outputs="y", states="x")
    sd = sampled(sys, 0.1)
    assert sd.output(0, [1.0], [2.0])[0] == pytest.approx(2.0 + 1.0)


def test_rk4_substeps_rule():
    osc = ct.ss([[0, 1], [-400.0, -0.0]], [[0], [1]], [[1, 0]], 0)     # |lambda| = 20
    assert rk4_substeps(osc, 0.01) == 2
    assert rk4_substeps(osc, 0.01, max_phase=0.05) == 4
    assert rk4_substeps(osc, 1e-4) == 1
    # a nonlinear system is linearized at the origin (Duffing: sqrt(k) = 2 rad/s)
    assert rk4_substeps(duffing(k=400.0), 0.01) == 2
    assert sampled(duffing(k=400.0), 0.01).substeps == 2


def test_flexible_link_if_available():
    model = pytest.importorskip("flexctl.plant.model")
    params = pytest.importorskip("flexctl.plant.params")
    link = model.FlexibleLink(params.TABLE1, n_modes=2)
    dt = 1e-3
    lin, nl = link.linear(), link.nonlinear()
    t = np.arange(400) * dt
    U = np.where(t < 0.1, 1.0, -0.5)
    # linear: exact ZOH == c2d
    r1 = ct.input_output_response(sampled(lin, dt), t, U).outputs
    r2 = ct.input_output_response(ct.c2d(lin, dt, "zoh"), t, U).outputs
    np.testing.assert_allclose(r1, r2, atol=1e-9)
    # nonlinear: RK4 (default substeps) vs tightly integrated solve_ivp
    sd = sampled(nl, dt)
    assert sd.state_labels == nl.state_labels and sd.output_labels == nl.output_labels
    assert sd.params == nl.params
    n = 150
    res = ct.input_output_response(sd, t[:n], U[:n], return_states=True)
    ref = ivp_samples(nl, t[:n], U[:n], np.zeros(nl.nstates), nl.params)
    scale = np.max(np.abs(ref), axis=1, keepdims=True)
    err = np.max(np.abs(res.states - ref) / scale)
    # Since issue 10 Table 1's second mode is at 88.06 rad/s (28.90 before): the default
    # rule still takes one substep (rho dt / 0.1 = 0.88) but |lambda| h = 0.088, and the
    # error of the fastest mode (delta_2_dot) is 3.6e-6 (was 1.8e-8, under the old 1e-7).
    # Check it against the bound of rk4_substeps' Notes, rho t_f (rho h)^4 / 120 = 6.6e-6,
    # with rho from the eigenvalues of the linearization computed here ...
    rho = np.abs(np.linalg.eigvals(lin.A)).max()
    assert rho == pytest.approx(88.064, abs=1e-3)
    assert sd.substeps == 1
    assert err < rho * t[n - 1] * (rho * dt) ** 4 / 120
    # ... and the O(h^4) convergence: 4 substeps bring it under the old 1e-7 (1.4e-8).
    res4 = ct.input_output_response(sampled(nl, dt, substeps=4), t[:n], U[:n],
                                    return_states=True)
    err4 = np.max(np.abs(res4.states - ref) / scale)
    assert err4 < 1e-7
    assert err4 < err / 128          # 4^4 = 256 in the limit (measured 258)


@pytest.mark.parametrize(
    "args, kwargs, exc, match",
    [
        ((0.0,), {}, ValueError, "dt must be positive"),
        ((-0.1,), {}, ValueError, "dt must be positive"),
        ((np.nan,), {}, ValueError, "dt must be finite"),
        ((0.1,), {"substeps": 0}, ValueError, "substeps"),
        ((0.1,), {"substeps": 2.5}, TypeError, "substeps"),
        ((0.1,), {"method": "euler"}, ValueError, "method"),
        ((0.1,), {"method": "zoh"}, ValueError, "StateSpace"),
        ((0.1,), {"max_phase": 3.0}, ValueError, "max_phase"),
    ],
)
def test_bad_input(args, kwargs, exc, match):
    with pytest.raises(exc, match=match):
        sampled(duffing(), *args, **kwargs)


def test_bad_systems():
    with pytest.raises(ValueError, match="continuous-time"):
        sampled(ct.c2d(ct.ss([[-1.0]], [[1.0]], [[1.0]], 0), 0.1), 0.1)
    with pytest.raises(ValueError, match="continuous-time"):
        sampled(sampled(duffing(), 0.1), 0.1)
    with pytest.raises(TypeError, match="control.ss"):
        sampled(ct.tf([1], [1, 1]), 0.1)
    with pytest.raises(TypeError, match="StateSpace or control.NonlinearIOSystem"):
        sampled(np.eye(2), 0.1)
    with pytest.raises(ValueError, match="substeps applies"):
        sampled(ct.ss([[-1.0]], [[1.0]], [[1.0]], 0), 0.1, substeps=3)


def test_rk4_step_into_buffers_equals_the_allocating_step():
    """``work=`` (the batch engines' path): the same operations, so the same bits; x in place."""
    from flexctl.sampling import rk4_step

    rng = np.random.default_rng(7)
    A = rng.normal(size=(4, 4))
    x0 = rng.normal(size=(4, 9))

    def f(t, x, out=None):
        v = np.sin(t) + A @ x - 0.1 * x ** 3
        if out is None:
            return v
        out[...] = v
        return out

    want = rk4_step(f, 0.3, x0, 1e-2)
    x = x0.copy()
    work = tuple(np.empty_like(x) for _ in range(5))
    got = rk4_step(f, 0.3, x, 1e-2, work=work)
    assert got is x
    np.testing.assert_array_equal(got, want)
    k1 = f(0.3, x0)                          # a given k1 is not evaluated again
    x = x0.copy()
    np.testing.assert_array_equal(rk4_step(f, 0.3, x, 1e-2, k1=k1, work=work), want)


# ------------------------------------------------------------------ issue 21, point 2
@pytest.mark.parametrize("which", ["link", "feedthrough", "static"])
def test_sampled_statespace_is_control_sample_system_with_names(which):
    """sampled(StateSpace) is a discrete StateSpace: control.sample_system's matrices, names kept."""
    rng = np.random.default_rng(21)
    if which == "link":
        from flexctl import TABLE1, FlexibleLink

        sys = FlexibleLink(TABLE1, 2).linear(name="link")
    elif which == "feedthrough":
        sys = random_stable_ss(rng)
        sys = ct.ss(sys.A, sys.B, sys.C, rng.normal(size=(3, 2)), inputs=sys.input_labels,
                    outputs=sys.output_labels, states=sys.state_labels, name="plant")
    else:
        sys = ct.ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), [[2.0, -1.0]], 0,
                    inputs=["a", "b"], outputs="y", name="gain")
    dt = 2e-3
    sd, ref = sampled(sys, dt), ct.sample_system(sys, dt, method="zoh")
    assert isinstance(sd, ct.StateSpace) and sd.dt == dt == ref.dt
    for m in "ABCD":
        assert np.asarray(getattr(sd, m)).shape == np.asarray(getattr(ref, m)).shape
        np.testing.assert_allclose(getattr(sd, m), getattr(ref, m), rtol=0, atol=1e-12)
    assert (sd.input_labels, sd.output_labels, sd.state_labels) == \
        (sys.input_labels, sys.output_labels, sys.state_labels)
    assert sd.name == sys.name + "$sampled" and sampled(sys, dt, name="d").name == "d"
    assert (sd.sampling_method, sd.substeps) == ("zoh", None)


def test_sampled_link_step_equals_the_continuous_step_at_the_samples():
    """Independent truth: the continuous link integrated by solve_ivp under a held step."""
    from flexctl import TABLE1, FlexibleLink

    sys = FlexibleLink(TABLE1, 2).linear()
    dt = 5e-3
    t = np.arange(201) * dt
    res = ct.input_output_response(sampled(sys, dt), t, np.ones_like(t), return_states=True)
    A, B = np.asarray(sys.A), np.asarray(sys.B)[:, 0]
    sol = solve_ivp(lambda tt, x: A @ x + B, (0, t[-1]), np.zeros(sys.nstates), t_eval=t,
                    method="DOP853", rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(res.states, sol.y, rtol=0, atol=1e-9 * np.max(np.abs(sol.y)))
