"""Every system flexctl builds pickles (issue 21, point 7): blocks, the link, every loop.

The callbacks are module-level functions with their constants bound (flexctl._pickling), and
python-control's own closures (StateSpace, InterconnectedSystem, static nlsys) are replaced by
module-level equivalents; a pickled copy must simulate bit-identically to the original, keep its
``spec`` and signal names, and run in a process pool.
"""

import concurrent.futures as cf
import dataclasses
import multiprocessing as mp
import pickle

import control as ct
import numpy as np
import pytest

import flexctl
from flexctl import TABLE1, FlexibleLink
from flexctl.loops import LoopSpec
from flexctl.vocabulary import SMC_LAWS

LINK = FlexibleLink(TABLE1, 1)
LINK2 = FlexibleLink(TABLE1, 2)


def _static_linear_pd(link):
    """The linear augmented PD as a StateSpace (a pure D matrix): makes all-StateSpace loops."""
    pd = flexctl.augmented_pd(link, nonlinear=False)
    return ct.linearize(pd, [], np.zeros(pd.ninputs), name="pd", inputs=pd.input_labels,
                        outputs=pd.output_labels)


LOOPS = {
    **{f"hybrid {law}": (lambda law=law: flexctl.hybrid_loop(LINK, smc=flexctl.pi_smc(LINK, law=law)))
       for law in SMC_LAWS},
    "hybrid modal": lambda: flexctl.hybrid_loop(LINK2, actuation="modal"),
    "hybrid linear": lambda: flexctl.hybrid_loop(LINK, plant="linear"),
    "pd": lambda: flexctl.hybrid_loop(LINK, smc=None),
    "pd linear StateSpace": lambda: flexctl.hybrid_loop(LINK, pd=_static_linear_pd(LINK), smc=None,
                                                        plant="linear"),
    "sampled hybrid": lambda: flexctl.sampled_hybrid_loop(LINK),
    "sampled hybrid linear": lambda: flexctl.sampled_hybrid_loop(LINK, plant="linear"),
    "sampled pd StateSpace": lambda: flexctl.sampled_hybrid_loop(LINK, pd=_static_linear_pd(LINK),
                                                                 smc=None, plant="linear"),
    "fuzzy": lambda: flexctl.fuzzy_loop(LINK),
    "fuzzy linear": lambda: flexctl.fuzzy_loop(LINK, plant="linear"),
    "fuzzy hub only": lambda: flexctl.fuzzy_loop(LINK, vib=None),
    "lqr": lambda: flexctl.lqr_loop(LINK, R=0.01),
    "lqr linear": lambda: flexctl.lqr_loop(LINK, R=0.01, plant="linear"),
    "paper link": lambda: flexctl.hybrid_loop(flexctl.paper_link()),
}


def _spec_fields(spec):
    """A LoopSpec (or block spec) as comparable values: the link by its parameters, blocks by name."""
    out = {}
    for f in dataclasses.fields(spec):
        v = getattr(spec, f.name)
        if f.name == "link":
            v = (repr(v), v.n_modes)
        elif f.name == "blocks":
            v = tuple(None if b is None else (type(b).__name__, b.name, b.input_labels, b.output_labels)
                      for b in v)
        elif dataclasses.is_dataclass(v):
            v = _spec_fields(v)
        out[f.name] = v
    return out


@pytest.mark.parametrize("name", list(LOOPS))
def test_pickled_loop_simulates_identically_and_keeps_its_spec(name):
    loop = LOOPS[name]()
    copy = pickle.loads(pickle.dumps(loop))
    assert type(copy) is type(loop) and copy.name == loop.name and copy.dt == loop.dt
    assert (copy.input_labels, copy.output_labels, copy.state_labels) == \
        (loop.input_labels, loop.output_labels, loop.state_labels)
    assert isinstance(copy.spec, LoopSpec)
    assert _spec_fields(copy.spec) == _spec_fields(loop.spec)
    assert (copy.law, copy.plant, copy.params) == (loop.law, loop.plant, loop.params)
    # the copy's controllers use the copy's link, not a second model
    if loop.dt == 0 and loop.spec.plant == "nonlinear":
        link_sys = next(s for s in copy.syslist if s.name == "link")
        assert link_sys.updfcn.args[0] is copy.spec.link
    tf = 0.3
    a, b = flexctl.simulate(loop, tf=tf), flexctl.simulate(copy, tf=tf)
    assert a.outputs.shape == b.outputs.shape and a.outputs.shape[1] > 10
    assert np.array_equal(a.outputs, b.outputs)          # bit-identical
    assert np.array_equal(a.time, b.time)
    assert np.max(np.abs(a.outputs[0])) > 1e-3           # the loop moved (a real response)
    if isinstance(loop, ct.StateSpace):                  # a linear loop stays one, same matrices
        for m in "ABCD":
            assert np.array_equal(getattr(copy, m), getattr(loop, m))


def _blocks():
    yield "link nonlinear", LINK2.nonlinear()
    yield "link nonlinear modal", LINK2.nonlinear(actuation="modal")
    yield "link linear", LINK2.linear()
    yield "paper link nonlinear", flexctl.paper_link().nonlinear()
    yield "pd", flexctl.augmented_pd(LINK2)
    yield "pd linear, reference derivatives", flexctl.augmented_pd(LINK2, nonlinear=False,
                                                                   reference_derivatives=True)
    for law in SMC_LAWS:
        yield f"smc {law}", flexctl.pi_smc(LINK2, law=law)
    yield "smc modal", flexctl.pi_smc(LINK2, actuation="modal")
    yield "fuzzy_pid", flexctl.fuzzy_pid(kp=1.0, ki=2.0, kd=0.5, kupi=0.4, kud=0.2, L=10.0, dt=0.01,
                                         inputs=("r", "y"), outputs="u", name="c")
    yield "lqr controller", flexctl.lqr_controller(LINK2, flexctl.lqr_gain(LINK2, R=0.01))
    yield "sampled nonlinear link", flexctl.sampled(LINK2.nonlinear(), 1e-3)
    yield "sampled linear link", flexctl.sampled(LINK2.linear(), 1e-3)
    yield "sampled linear link, rk4", flexctl.sampled(LINK2.linear(), 1e-3, method="rk4")
    yield "sampled smc", flexctl.sampled(flexctl.pi_smc(LINK2), 1e-3)


@pytest.mark.parametrize("name, sys", list(_blocks()), ids=[n for n, _ in _blocks()])
def test_every_block_pickles_and_evaluates_identically(name, sys):
    copy = pickle.loads(pickle.dumps(sys))
    assert type(copy) is type(sys)
    assert (copy.input_labels, copy.output_labels, copy.state_labels, copy.dt, copy.params) == \
        (sys.input_labels, sys.output_labels, sys.state_labels, sys.dt, sys.params)
    spec = getattr(sys, "spec", None)
    if spec is not None:
        assert repr(copy.spec) == repr(spec)
    rng = np.random.default_rng(3)
    for _ in range(3):
        x = rng.normal(scale=0.1, size=sys.nstates)
        u = rng.normal(scale=0.1, size=sys.ninputs)
        assert np.array_equal(copy.output(0.1, x, u), sys.output(0.1, x, u))
        if sys.nstates:
            assert np.array_equal(copy.dynamics(0.1, x, u), sys.dynamics(0.1, x, u))


def test_python_control_closures_are_replaced_by_equal_module_functions():
    """picklable() computes what python-control's own lambdas computed (checked against A, B, C, D)."""
    from flexctl._pickling import picklable

    rng = np.random.default_rng(0)
    sys = ct.ss(rng.normal(size=(3, 3)), rng.normal(size=(3, 2)), rng.normal(size=(2, 3)),
                rng.normal(size=(2, 2)))
    picklable(sys)                           # python-control 0.10.2 alone stores lambdas over sys
    copy = pickle.loads(pickle.dumps(sys))
    x, u = rng.normal(size=3), rng.normal(size=2)
    for s in (sys, copy):
        np.testing.assert_allclose(s.dynamics(0, x, u), sys.A @ x + sys.B @ u, rtol=1e-14)
        np.testing.assert_allclose(s.output(0, x, u), sys.C @ x + sys.D @ u, rtol=1e-14)
    assert picklable(None) is None


def test_pickled_loop_runs_in_a_process_pool():
    # fork: the loop still travels pickled (the executor's call queue), without a fresh import
    loop = flexctl.hybrid_loop(LINK)
    with cf.ProcessPoolExecutor(1, mp_context=mp.get_context("fork")) as ex:
        res = ex.submit(flexctl.simulate, loop, tf=0.5).result()
    assert np.array_equal(res.outputs, flexctl.simulate(loop, tf=0.5).outputs)


@pytest.mark.slow
def test_pickled_loops_run_in_a_spawned_process_pool():
    # spawn: a fresh interpreter imports flexctl and unpickles the loops (~5 s)
    loops = [flexctl.fuzzy_loop(LINK), flexctl.lqr_loop(LINK, R=0.01, plant="linear")]
    with cf.ProcessPoolExecutor(1, mp_context=mp.get_context("spawn")) as ex:
        results = [ex.submit(flexctl.simulate, loop, tf=0.3).result() for loop in loops]
    for loop, res in zip(loops, results, strict=True):
        assert np.array_equal(res.outputs, flexctl.simulate(loop, tf=0.3).outputs)


def test_a_link_pickles_without_its_params_cache():
    link = FlexibleLink(TABLE1, 1)
    sys = link.nonlinear()
    x = np.array([0.1, 0.01, 0.2, -0.1])
    stiff = sys.dynamics(0, x, [0.5], {"link_EI": 4 * TABLE1.EI})     # fills the cache
    assert link._model_cache
    copy = pickle.loads(pickle.dumps(sys))
    assert copy.updfcn.args[0]._model_cache == {}
    assert np.array_equal(copy.dynamics(0, x, [0.5], {"link_EI": 4 * TABLE1.EI}), stiff)
    assert np.array_equal(copy.dynamics(0, x, [0.5]), sys.dynamics(0, x, [0.5]))
