"""The one linearization: central_jacobian of the one right-hand side.

Checked against closed forms (a linear map; the link closed by the PD, A + B K) and against
python-control's own ``linearize`` of the interconnected loops (hybrid_loop with each PI law,
hub and modal actuation, linear and nonlinear plant).
"""

import numpy as np
import pytest

from flexctl import TABLE1, FlexibleLink, augmented_pd, coupling_signs, hybrid_loop, pi_smc
from flexctl.loops import STEP_FACTOR, fixed_step_bound
from flexctl.sampling import central_jacobian
from flexctl.sim.engine_continuous import rest_jacobian
from flexctl.sim.engines import EngineInput

ct = pytest.importorskip("control")

GAINS = {"kp": 7.0, "kd": 4.0, "lam": 12.0, "phi": 0.05, "ks": 3.0, "ki": 20.0, "washout": 0.5,
         "reset_time": 1e-3}
LEAK = {"zero-offset": 1.0 / GAINS["washout"], "paper": 0.0, "paper-saturated": 0.0, "no-integral": 0.0}


def _ctx(link, law, nonlinear, actuation="hub", nb=3):
    """An EngineInput of ``nb`` equal runs of hybrid_loop(link, pd(GAINS), pi_smc(law, GAINS))."""
    a = link.arrays.with_batch_axes(1)
    p = {k: np.full(nb, v) for k, v in GAINS.items()}
    p["reference"] = np.ones(nb)
    kw = {}
    if law in LEAK:
        kw = dict(leak=np.full(nb, LEAK[law]), ki=np.full(nb, 0.0 if law == "no-integral" else GAINS["ki"]),
                  sat=np.full(nb, law == "paper-saturated"))
    structure = {"none": "none", "sign": "sign"}.get(law, "pi")
    sg = coupling_signs(link).astype(float)
    return EngineInput(n=link.n_modes, nb=nb, plant=a, ctrl=a, p=p, nonlinear=nonlinear, T=np.zeros(2),
                       max_state=np.inf, law=structure, modal=actuation == "modal",
                       signs=tuple(np.full(nb, s) for s in sg), **kw)


def _loop(link, law, nonlinear, actuation="hub"):
    pd = augmented_pd(link, kp=GAINS["kp"], kd=GAINS["kd"], nonlinear=nonlinear)
    smc = None if law == "none" else pi_smc(
        link, law=law, actuation=actuation,
        **{k: GAINS[k] for k in ("lam", "phi", "ks")},
        **({} if law == "sign" else {k: GAINS[k] for k in ("ki", "washout", "reset_time")}))
    return hybrid_loop(link, pd=pd, smc=smc, plant="nonlinear" if nonlinear else "linear",
                       actuation=actuation)


def test_central_jacobian_batched_is_exact_on_linear_maps():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(5, 4, 4)) * 10.0 ** rng.integers(-3, 4, size=(5, 1, 1))
    X0 = rng.normal(size=(4, 5)) * 100.0
    J = central_jacobian(lambda X: np.einsum("bij,jb->ib", A, X), X0)
    assert J.shape == (5, 4, 4)
    np.testing.assert_allclose(J, A, rtol=1e-8, atol=1e-8 * np.abs(A).max())
    one = central_jacobian(lambda x: A[2] @ x, X0[:, 2])
    np.testing.assert_allclose(one, A[2], rtol=1e-8, atol=1e-8 * np.abs(A[2]).max())


@pytest.mark.parametrize("n", [1, 2])
def test_rest_jacobian_of_the_pd_loop_is_a_plus_bk(n):
    """Linear plant, PD only: A + B K with A, B python-control's StateSpace of the link and
    K = M_θθ(0) (−K_P, 0, …, −K_D, 0, …) by hand."""
    link = FlexibleLink(TABLE1, n)
    sys = link.linear()
    A, B = np.asarray(sys.A), np.asarray(sys.B)[:, 0]
    nq = n + 1
    K = np.zeros(2 * nq)
    K[0], K[nq] = -link.rigid_inertia(None) * GAINS["kp"], -link.rigid_inertia(None) * GAINS["kd"]
    for nonlinear in (False, True):      # equal at rest: the nonlinear terms are quadratic
        J = rest_jacobian(_ctx(link, "none", nonlinear))
        assert J.shape == (3, 2 * nq, 2 * nq)
        np.testing.assert_allclose(J[1], A + np.outer(B, K), rtol=1e-7, atol=1e-7 * np.abs(A).max())


@pytest.mark.parametrize("law", ["zero-offset", "paper", "paper-saturated", "no-integral", "sign"])
@pytest.mark.parametrize("actuation", ["hub", "modal"])
def test_rest_jacobian_equals_python_control_linearize(law, actuation):
    """Eigenvalues of the engine's Jacobian at rest = those of control.linearize(hybrid_loop)
    (the sign law: of the PD loop, smc=None, as documented; the no-integral law: the block has
    no integral states, the engine's are decoupled integrators with λ = 0)."""
    link = FlexibleLink(TABLE1, 2)
    for nonlinear in (False, True):
        # the sign law's reference: the PD loop (with the hub input alone: no u_f to place)
        loop = _loop(link, "none", nonlinear) if law == "sign" else _loop(link, law, nonlinear, actuation)
        lin = ct.linearize(loop, np.zeros(loop.nstates), np.zeros(loop.ninputs))
        ref = np.linalg.eigvals(np.asarray(lin.A))
        if law == "no-integral":      # the engine keeps the PI structure: İ = σ, K_I = 0 (λ = 0)
            ref = np.concatenate([ref, np.zeros(link.n_modes)])
        ref = np.sort_complex(ref)
        J = rest_jacobian(_ctx(link, law, nonlinear, actuation))
        got = np.sort_complex(np.linalg.eigvals(J[0]))
        assert got.size == ref.size
        np.testing.assert_allclose(got, ref, rtol=1e-6, atol=1e-6 * np.abs(ref).max())


def test_fixed_step_bound_is_the_pd_loops_fastest_eigenvalue():
    link = FlexibleLink(TABLE1, 2)
    pd = augmented_pd(link, kp=1e4, kd=1e3)
    loop = hybrid_loop(link, pd=pd, smc=None, plant="linear")
    lin = ct.linearize(loop, np.zeros(loop.nstates), np.zeros(loop.ninputs))
    rate = np.max(np.abs(np.linalg.eigvals(np.asarray(lin.A))))
    assert rate > np.max(link.frequencies())
    assert fixed_step_bound(link, pd) == pytest.approx(STEP_FACTOR / rate, rel=1e-9)
