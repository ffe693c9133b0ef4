"""The Plant protocol (flexctl.plant.base): both plants implement it, their batch forms, the registry."""

import numpy as np
import pytest

import flexctl
from flexctl import (
    PLANT_KINDS,
    TABLE1,
    FlexibleLink,
    LumpedFlexLink,
    LumpedParams,
    Plant,
    PlantStack,
    paper_link,
    plant_class,
    stack_plants,
)
from flexctl.plant.model import link_state_derivative
from flexctl.vocabulary import PLANTS

LUMPED = LumpedParams(J_hub=2e-3, J_link=4e-3, K_s=1.3, B_hub=4e-3, B_link=1e-3, L=0.42)
#: Every member the protocol names (base.py's table).
MEMBERS = ("kind", "name", "state_labels", "input_labels", "output_labels", "n_states", "rhs", "output",
           "linear", "nonlinear", "system_params", "with_params", "stack")


@pytest.fixture(scope="module")
def link():
    return FlexibleLink(TABLE1, 2)


def plants(link):
    return [link, paper_link(), LumpedFlexLink(LUMPED), LumpedFlexLink(LUMPED.replace(L=None))]


def test_both_plants_implement_the_protocol(link):
    for p in plants(link):
        assert isinstance(p, Plant), p
        for m in MEMBERS:
            assert hasattr(p, m), (p, m)
        assert p.n_states == len(p.state_labels)
        assert all(isinstance(s, str) for s in [*p.state_labels, *p.input_labels, *p.output_labels])
        assert list(p.input_labels) == ["tau"]
        sys = p.linear()
        assert sys.state_labels == p.state_labels and sys.input_labels == ["tau"]
        assert sys.output_labels == p.output_labels and sys.name == p.name
        nl = p.nonlinear(name="plant")
        assert nl.state_labels == p.state_labels and nl.output_labels == p.output_labels
        assert nl.name == "plant"
    assert not isinstance(TABLE1, Plant) and not isinstance(link.linear(), Plant)
    declared = set(Plant.__annotations__) | {k for k in vars(Plant) if not k.startswith("_")}
    assert declared == set(MEMBERS)


def test_flexible_link_input_labels_list_and_old_call(link):
    assert link.input_labels == ["tau"]
    assert link.input_labels("hub") == ["tau"]
    assert link.input_labels("modal") == ["tau", "f_delta_1", "f_delta_2"]
    assert link.linear(actuation="modal").input_labels == link.input_labels("modal")
    with pytest.raises(ValueError, match="actuation must be one of"):
        link.input_labels("motor")


def test_flexible_link_rhs_is_link_state_derivative(link):
    rng = np.random.default_rng(3)
    x = rng.normal(scale=0.3, size=(16, link.n_states))
    u = rng.normal(size=(16, 1))
    ref = link_state_derivative(x.T, u[:, 0], link.arrays.with_batch_axes(1)).T   # state-first call
    np.testing.assert_allclose(link.rhs(x, u), ref, rtol=1e-13, atol=1e-13)
    for b in (0, 7):
        np.testing.assert_array_equal(link.rhs(x[b], u[b]), link_state_derivative(x[b], u[b, 0],
                                                                                  link.arrays))
    out = np.empty_like(x)
    assert link.rhs(x, u, out=out) is out
    np.testing.assert_array_equal(out, link.rhs(x, u))
    with pytest.raises(ValueError, match=r"u must have shape \(\.\.\., 1\)"):
        link.rhs(x[0], [0.0, 1.0])


def test_flexible_link_rhs_is_the_linear_model_near_rest(link):
    """Independent of the formula: for small x, f(x, u) = A x + B u up to O(|x|²) (linear())."""
    sys = link.linear()
    A, B = np.asarray(sys.A), np.asarray(sys.B)
    rng = np.random.default_rng(4)
    for eps in (1e-3, 1e-5):
        x = eps * rng.normal(size=link.n_states)
        u = eps * rng.normal(size=1)
        lin = A @ x + B @ u
        err = np.max(np.abs(link.rhs(x, u) - lin)) / np.max(np.abs(lin))
        assert err < 10 * eps        # the nonlinear terms are quadratic and cubic in x
    # and exactly linear when the nonlinear terms vanish (δ = 0, θ̇ = 0)
    x = rng.normal(size=link.n_states)
    x[1:3] = 0.0
    x[3] = 0.0
    np.testing.assert_allclose(link.rhs(x, [0.2]), A @ x + B @ [0.2], rtol=1e-12, atol=1e-12)


def test_outputs_are_the_linear_models_outputs(link):
    rng = np.random.default_rng(5)
    for p in plants(link):
        x = rng.normal(size=(3, p.n_states))
        C = np.asarray(p.linear().C)
        np.testing.assert_allclose(p.output(x, np.zeros((3, 1))), x @ C.T, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(p.output(x[0]), C @ x[0], rtol=1e-13, atol=1e-13)
    # and the tip is y = Lθ + φ(L)·δ (the shape's tip values)
    x = rng.normal(size=link.n_states)
    y = dict(zip(link.output_labels, link.output(x), strict=True))
    assert y["y_tip"] == pytest.approx(TABLE1.length * x[0] + link.phi_tip @ x[1:3], rel=1e-13)


def test_nonlinear_updates_with_rhs(link):
    rng = np.random.default_rng(6)
    for p in plants(link):
        sys = p.nonlinear()
        x, u = rng.normal(scale=0.2, size=p.n_states), rng.normal(size=1)
        np.testing.assert_allclose(sys._rhs(0.0, x, u), p.rhs(x, u), rtol=1e-15, atol=0)
        np.testing.assert_allclose(sys._out(0.0, x, u), p.output(x, u), rtol=1e-15, atol=0)
    # nonlinear(params=) is the plant with_params gives
    for p, change in ((link, {"link_EI": 2 * TABLE1.EI}), (LumpedFlexLink(LUMPED), {"link_K_s": 2.6})):
        x, u = rng.normal(scale=0.2, size=p.n_states), rng.normal(size=1)
        np.testing.assert_allclose(p.nonlinear(params=change)._rhs(0.0, x, u),
                                   p.with_params(change).rhs(x, u), rtol=1e-15, atol=0)


def test_linear_outputs_states_names_the_states(link):
    for p in (LumpedFlexLink(LUMPED), link):
        sys = p.linear(outputs="states")
        assert sys.output_labels == p.state_labels
        np.testing.assert_array_equal(sys.C, np.eye(p.n_states))


def test_with_params_and_system_params(link):
    stiff = link.with_params({"link_EI": 2 * TABLE1.EI})
    ref = FlexibleLink(TABLE1.replace(EI=2 * TABLE1.EI), 2)
    np.testing.assert_allclose(stiff.frequencies(), ref.frequencies(), rtol=1e-12)
    assert stiff.system_params()["link_EI"] == 2 * TABLE1.EI
    assert link.with_params({}) is link
    assert link.with_params({"link_EI": TABLE1.EI}) is link
    other = FlexibleLink(TABLE1, 2, "clamped-free", "paper", name="arm").with_params({"link_rho": 1.5})
    assert (other.shapes, other.payload, other.name, other.params) == (
        "clamped-free", "paper", "arm", TABLE1.replace(rho=1.5))
    np.testing.assert_allclose(other.frequencies(), FlexibleLink(TABLE1.replace(rho=1.5), 2, "clamped-free",
                                                                 "paper").frequencies(), rtol=1e-12)
    lp = LumpedFlexLink(LUMPED)
    assert lp.with_params({"link_K_s": 2.6}).params == LUMPED.replace(K_s=2.6)
    assert set(lp.system_params()) == {"link_J_hub", "link_J_link", "link_K_s", "link_B_hub",
                                       "link_B_link", "link_L"}
    for p in (link, lp):
        with pytest.raises(ValueError, match=r"not parameters of the .*accepted keys are"):
            p.with_params({"EI": 1.0})
        with pytest.raises(TypeError, match="params must be a dict"):
            p.with_params([("link_EI", 1.0)])
    with pytest.raises(ValueError, match="EI"):
        link.with_params({"link_EI": -1.0})
    with pytest.raises(ValueError, match="K_s must be positive"):
        lp.with_params({"link_K_s": 0.0})
    with pytest.raises(ValueError, match="printed matrices are fixed"):
        paper_link().with_params({"link_EI": 1.0})


# ------------------------------------------------------------------ batches of plants
def test_flexible_link_stack_rows_are_the_plants(link):
    soft = FlexibleLink(TABLE1.replace(EI=0.5 * TABLE1.EI, payload_mass=0.1), 2)
    batch = [link, soft, link, link.with_params({"link_damping": 0.3})]
    st = stack_plants(batch)
    assert isinstance(st, PlantStack) and st.size == 4 and st.plants == tuple(batch)
    assert st.state_labels == link.state_labels and st.output_labels == link.output_labels
    rng = np.random.default_rng(8)
    x = rng.normal(scale=0.3, size=(4, link.n_states))
    u = rng.normal(size=(4, 1))
    xd = st.rhs(x, u)
    y = st.output(x)
    for b, p in enumerate(batch):
        np.testing.assert_allclose(xd[b], p.rhs(x[b], u[b]), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(y[b], p.output(x[b]), rtol=1e-12, atol=1e-12)
    out = np.empty_like(x)
    assert st.rhs(x, u, out=out) is out
    np.testing.assert_array_equal(out, xd)
    one = stack_plants([link, link])                  # one shared model
    np.testing.assert_allclose(one.rhs(x[:2], u[:2]), link.rhs(x[:2], u[:2]), rtol=1e-13, atol=1e-13)
    with pytest.raises(ValueError, match=r"x must have shape \(4, 6\)"):
        st.rhs(x[:3], u[:3])


def test_lumped_stack_rows_are_the_plants():
    base = LumpedFlexLink(LUMPED)
    batch = [base, base.with_params({"link_K_s": 2.6, "link_L": 0.3}), base,
             base.with_params({"link_J_hub": 1e-2, "link_B_link": 0.0})]
    st = LumpedFlexLink.stack(batch)
    assert isinstance(st, PlantStack) and st.size == 4
    rng = np.random.default_rng(9)
    x = rng.normal(size=(4, 4))
    u = rng.normal(size=(4, 1))
    xd, y = st.rhs(x, u), st.output(x)
    for b, p in enumerate(batch):
        np.testing.assert_array_equal(xd[b], p.rhs(x[b], u[b]))
        np.testing.assert_allclose(y[b], p.output(x[b]), rtol=1e-15)
    # shared parameters stay one float
    same = stack_plants([base, base])
    assert all(isinstance(a, float) for a in same._args)
    np.testing.assert_array_equal(same.rhs(x[:2], u[:2]), base.rhs(x[:2], u[:2]))


def test_stack_refuses_mixed_or_empty_batches(link):
    lp = LumpedFlexLink(LUMPED)
    with pytest.raises(ValueError, match="at least one plant"):
        stack_plants([])
    with pytest.raises(TypeError, match="must all be FlexibleLink"):
        stack_plants([link, lp])
    with pytest.raises(TypeError, match="sequence of plants"):
        stack_plants(link)
    with pytest.raises(ValueError, match="same state_labels"):
        stack_plants([link, FlexibleLink(TABLE1, 1)])
    with pytest.raises(ValueError, match="same output_labels"):
        stack_plants([lp, LumpedFlexLink(LUMPED.replace(L=None))])
    with pytest.raises(TypeError, match="does not implement flexctl.Plant"):
        stack_plants([object()])


# ------------------------------------------------------------------ registry
def test_registry_names_every_kind():
    assert PLANT_KINDS == ("flexible-link", "lumped")
    assert not set(PLANT_KINDS) & set(PLANTS)        # not the "nonlinear"/"linear" plant variants
    for kind in PLANT_KINDS:
        cls = plant_class(kind)
        assert cls.kind == kind
    assert plant_class("flexible-link") is FlexibleLink
    assert flexctl.plant.registry.PLANT_TYPES == {"flexible-link": FlexibleLink, "lumped": LumpedFlexLink}


def test_unknown_plant_name_lists_the_registered_ones():
    with pytest.raises(ValueError, match=r"unknown plant kind 'two-link'; the registered plants are "
                                         r"\['flexible-link', 'lumped'\]"):
        plant_class("two-link")
    with pytest.raises(TypeError, match="kind must be a plant name"):
        plant_class(FlexibleLink)
