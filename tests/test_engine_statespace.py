"""The generic numpy engine (any plant × a linear state-space controller) against python-control:
simulate() on the interconnected loop (solve_ivp), and forced_response on an all-linear loop."""

import numpy as np
import pytest

from flexctl import TABLE1, FlexibleLink, lqr_loop, simulate
from flexctl.controllers.lqr import lqr_controller
from flexctl.sim.engine_statespace import run_plant_controller

ct = pytest.importorskip("control")

TF = 3.0


@pytest.fixture(scope="module")
def link():
    return FlexibleLink(TABLE1, 1)


class _LinearPlant:
    """A duck-typed Plant from a StateSpace (rhs, output, labels), run-first."""

    def __init__(self, sys):
        self.A, self.B, self.C = (np.asarray(M, dtype=float) for M in (sys.A, sys.B, sys.C))
        self.state_labels, self.input_labels = list(sys.state_labels), list(sys.input_labels)
        self.output_labels = list(sys.output_labels)
        self.n_states = self.A.shape[0]

    def rhs(self, x, u, out=None):
        dx = x @ self.A.T + u @ self.B.T
        if out is None:
            return dx
        out[...] = dx
        return out

    def output(self, x, u=None):
        return x @ self.C.T


def test_lqr_on_the_nonlinear_link_equals_simulate(link):
    """Per-run step heights; RK4 at the engine's step against solve_ivp at rtol 1e-6: the PD
    loop's stated batch tolerance (tests/test_batch.py: 1e-6 rad, 1e-4 N m)."""
    loop = lqr_loop(link, R=0.01)
    res = run_plant_controller(link, lqr_controller(link, loop.K), tf=TF, reference=np.array([1.0, 0.5]))
    for i, h in enumerate((1.0, 0.5)):
        ref = simulate(loop, tf=TF, reference=h)
        np.testing.assert_array_equal(res["time"], ref.time)
        for s, tol in (("theta", 1e-6), ("tau", 1e-4), ("u_r", 1e-4), ("w_tip", 1e-6)):
            err = np.max(np.abs(res["outputs"][s][i] - np.asarray(ref.outputs[s])))
            assert err <= tol, (s, h, err)


def test_dynamic_controller_on_a_linear_plant_equals_forced_response(link):
    """A controller with a state (LQR plus an integral of θ_d − θ) on the linear link, with a
    ramp reference; the all-linear loop by control.interconnect and forced_response (exact)."""
    plant = link.linear(name="link")
    K = lqr_loop(link, R=0.01, plant="linear").K.reshape(-1)
    states = list(link.state_labels)
    ki = 2.0
    # xc' = θ_d − θ;  τ = −K x + K_θ θ_d + ki xc
    Bc = np.zeros((1, 1 + len(states)))
    Bc[0, 0], Bc[0, 1 + states.index("theta")] = 1.0, -1.0
    D = np.concatenate([[K[0]], -K]).reshape(1, -1)
    ctrl = ct.ss([[0.0]], Bc, [[ki]], D, inputs=["theta_ref"] + states, outputs=["tau"],
                 states=["xi"], name="ctrl")
    lin = ct.ss(plant.A, plant.B, np.eye(plant.nstates), 0, inputs=["tau"], outputs=states,
                states=states, name="link")
    loop = ct.interconnect([lin, ctrl], inputs=["theta_ref"], outputs=["theta", "tau"],
                           connections=[["link.tau", "ctrl.tau"]] + [[f"ctrl.{s}", f"link.{s}"]
                                                                     for s in states],
                           inplist=["ctrl.theta_ref"])
    res = run_plant_controller(_LinearPlant(lin), ctrl, tf=TF, reference=lambda t: np.minimum(t, 1.0))
    T = res["time"]
    y = np.asarray(ct.forced_response(loop, T, np.minimum(T, 1.0)).y)
    assert np.max(np.abs(res["outputs"]["theta"][0] - y[0])) <= 1e-7
    assert np.max(np.abs(res["outputs"]["tau"][0] - y[1])) <= 1e-5


def test_errors(link):
    loop = lqr_loop(link, R=0.01)
    with pytest.raises(TypeError, match="StateSpace"):
        run_plant_controller(link, loop, tf=1.0)
    bad = ct.ss([], [], [], [[1.0]], inputs=["nope"], outputs=["tau"])
    with pytest.raises(ValueError, match="'nope'"):
        run_plant_controller(link, bad, tf=1.0)
