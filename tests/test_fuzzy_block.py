"""Tests of the fuzzy PI+D block: closed form vs. rule base vs. scikit-fuzzy."""

import numpy as np
import pytest

from flexctl.controllers.fuzzy import (
    _fuzzy_increment_scalar,
    fuzzy_increment,
    fuzzy_rule_base,
    lukasiewicz_or,
    skfuzzy_increment,
)


# --------------------------------------------------------------------------
# Independent reference: the rule base evaluated literally, one point at a time
# (memberships -> min -> Lukasiewicz OR -> centre of gravity of singletons).
# --------------------------------------------------------------------------
def rule_strengths(x, z, L):
    px = min(max((x + L) / (2 * L), 0.0), 1.0)
    pz = min(max((z + L) / (2 * L), 0.0), 1.0)
    nx, nz = 1 - px, 1 - pz
    a = min(nx, nz)                              # N and N -> N
    b = min(px, pz)                              # P and P -> P
    c = min(1.0, min(nx, pz) + min(px, nz))      # (N and P) or (P and N) -> Z
    return a, c, b


def rule_base_cog(x, z, L):
    a, c, b = rule_strengths(x, z, L)
    return (-L * a + 0.0 * c + L * b) / (a + b + c)


def region(x, z, L):
    """Carvajal-Chen-Ogmen input region id (0..19) of the point (x, z)."""
    inside_x, inside_z = abs(x) <= L, abs(z) <= L
    if inside_x and inside_z:            # 8 triangles: signs and |x| vs |z|
        return (x >= 0) * 4 + (z >= 0) * 2 + (abs(x) >= abs(z))
    if not inside_x and not inside_z:    # 4 corners
        return 8 + (x > 0) * 2 + (z > 0)
    if not inside_x:                     # left/right strips, split at z = 0
        return 12 + (x > 0) * 2 + (z >= 0)
    return 16 + (z > 0) * 2 + (x >= 0)   # bottom/top strips, split at x = 0


L0 = 2.0
# A grid reaching 1.6 L (all twenty regions) that avoids the region edges,
# plus points chosen exactly on the edges (diagonals, axes, square).
_g = np.linspace(-1.6 * L0, 1.6 * L0, 13) + 0.0137 * L0
GRID_X, GRID_Z = (a.ravel() for a in np.meshgrid(_g, _g))
_e = np.array([-1.0, -0.5, 0.0, 0.5, 1.0]) * L0
EDGE_X = np.concatenate([_e, _e, np.full(5, L0), np.full(5, -L0), _e])
EDGE_Z = np.concatenate([_e, -_e, _e * 0.7, _e * 0.3, np.zeros(5)])


def test_grid_covers_all_twenty_regions():
    ids = {region(x, z, L0) for x, z in zip(GRID_X, GRID_Z, strict=True)}
    assert ids == set(range(20))


# --------------------------------------------------------------------------
# Values worked by hand from the rule base
# --------------------------------------------------------------------------
@pytest.mark.parametrize(
    "x, z, L, expected",
    [
        # x = L/2, z = 0 (L = 2): p_x = 3/4, n_x = 1/4, p_z = n_z = 1/2
        # a = min(1/4, 1/2) = 1/4, b = min(3/4, 1/2) = 1/2,
        # c = min(1, min(1/4, 1/2) + min(3/4, 1/2)) = 3/4
        # F = L (b - a) / (a + b + c) = 2 * (1/4) / (3/2) = 1/3
        (1.0, 0.0, 2.0, 1.0 / 3.0),
        # x = L, z = -L/2 (L = 2): p_x = 1, n_x = 0, p_z = 1/4, n_z = 3/4
        # a = 0, b = 1/4, c = min(0, 1/4) + min(1, 3/4) = 3/4 -> F = 2*(1/4)/1
        (2.0, -1.0, 2.0, 0.5),
        # x = -L/4, z = L/2 (L = 4): p_x = 3/8, n_x = 5/8, p_z = 6/8, n_z = 2/8
        # a = 2/8, b = 3/8, c = 5/8 + 2/8 = 7/8 -> F = 4 * (1/8) / (12/8)
        (-1.0, 2.0, 4.0, 1.0 / 3.0),
        # far outside, both saturated positive: a = 0, b = 1, c = 0 -> F = L
        (30.0, 7.0, 2.0, 2.0),
        # saturated with opposite signs: a = 0, b = 0, c = min(1, 0 + 1) = 1 -> 0
        (9.0, -5.0, 2.0, 0.0),
        # origin: a = b = 1/2, c = min(1, 1/2 + 1/2) = 1 -> 0
        (0.0, 0.0, 1.0, 0.0),
    ],
)
def test_hand_worked_values(x, z, L, expected):
    assert rule_base_cog(x, z, L) == pytest.approx(expected, abs=1e-15)   # the hand arithmetic
    assert float(fuzzy_increment(x, z, L)) == pytest.approx(expected, abs=1e-15)
    assert _fuzzy_increment_scalar(x, z, L) == pytest.approx(expected, abs=1e-15)


def test_lukasiewicz_or_matters():
    # With a max-OR the zero rule at (L/2, 0) would fire at 1/2 instead of 3/4,
    # giving 2*(1/4)/(1/4 + 1/2 + 1/2) = 0.4 instead of 1/3.
    assert float(fuzzy_increment(1.0, 0.0, 2.0)) != pytest.approx(0.4, abs=1e-3)
    assert lukasiewicz_or(0.7, 0.6) == 1.0
    assert lukasiewicz_or(0.25, 0.5) == 0.75


# --------------------------------------------------------------------------
# Closed form vs. the literal rule base (dense, all regions) and vs. skfuzzy
# --------------------------------------------------------------------------
def test_closed_form_equals_rule_base_everywhere():
    rng = np.random.default_rng(1)
    xs = np.concatenate([GRID_X, EDGE_X, rng.uniform(-3 * L0, 3 * L0, 3000)])
    zs = np.concatenate([GRID_Z, EDGE_Z, rng.uniform(-3 * L0, 3 * L0, 3000)])
    ref = np.array([rule_base_cog(x, z, L0) for x, z in zip(xs, zs, strict=True)])
    np.testing.assert_allclose(fuzzy_increment(xs, zs, L0), ref, rtol=0, atol=1e-14)
    scal = np.array([_fuzzy_increment_scalar(x, z, L0) for x, z in zip(xs, zs, strict=True)])
    np.testing.assert_allclose(scal, ref, rtol=0, atol=1e-14)


# Tolerance of the scikit-fuzzy evaluation.  The input ramps are linear and
# their breakpoints are universe points, so skfuzzy's interpolation of the
# antecedents is exact.  The output "singletons" are boxes whose edges ramp
# over a fraction `ramp` (default 1e-9) of their width; their clipped area is
# h (w - h eps), so the centroid is the singleton COG up to 2 L ramp.
SKF_ATOL = 2 * L0 * 1e-9 + 1e-12 * L0


def test_skfuzzy_rule_base_matches_closed_form_in_all_regions():
    xs = np.concatenate([GRID_X, EDGE_X])
    zs = np.concatenate([GRID_Z, EDGE_Z])
    skf = skfuzzy_increment(xs, zs, L0)
    np.testing.assert_allclose(skf, fuzzy_increment(xs, zs, L0), rtol=0, atol=SKF_ATOL)


def test_skfuzzy_resolution_does_not_matter_for_inputs():
    # n_points = 2 (just -L and L) is exact too: the ramps are linear.
    xs, zs = np.array([0.3, -1.7, 3.0]), np.array([-0.9, 0.4, 1.1])
    np.testing.assert_allclose(skfuzzy_increment(xs, zs, L0, n_points=2),
                               fuzzy_increment(xs, zs, L0), atol=SKF_ATOL)


def test_skfuzzy_triangle_consequent_has_the_predicted_bias():
    # With min-implication a clipped triangle of base w has area (w/2) h (2 - h):
    # the centroid weights are h (2 - h), not h.  Independent prediction:
    for x, z in [(1.0, 0.0), (-0.4, 1.3), (1.9, -0.2)]:
        a, c, b = rule_strengths(x, z, L0)
        wa, wb, wc = (h * (2 - h) for h in (a, b, c))
        predicted = L0 * (wb - wa) / (wa + wb + wc)
        got = float(skfuzzy_increment(x, z, L0, consequent="triangle"))
        assert got == pytest.approx(predicted, abs=1e-12)
        assert abs(got - rule_base_cog(x, z, L0)) > 1e-3   # a real, visible bias


def test_rule_base_structure():
    system = fuzzy_rule_base(1.5, n_points=11)
    labels = sorted(str(r.label) for r in system.rules)
    assert labels == ["NN->N", "NP|PN->Z", "PP->P"]
    names = sorted(v.label for v in system.fuzzy_variables)
    assert names == ["out", "x", "z"]
    zero_rule = [r for r in system.rules if r.label == "NP|PN->Z"][0]
    assert zero_rule.or_func is lukasiewicz_or
    x = [v for v in system.fuzzy_variables if v.label == "x"][0]
    assert x.universe.min() == -1.5 and x.universe.max() == 1.5 and len(x.universe) == 11


# --------------------------------------------------------------------------
# Properties on dense grids
# --------------------------------------------------------------------------
DENSE = np.linspace(-2.5 * L0, 2.5 * L0, 401)
DX, DZ = np.meshgrid(DENSE, DENSE)


def test_odd_symmetric_bounded():
    F = fuzzy_increment(DX, DZ, L0)
    np.testing.assert_allclose(fuzzy_increment(-DX, -DZ, L0), -F, atol=1e-15)
    np.testing.assert_allclose(fuzzy_increment(DZ, DX, L0), F, atol=1e-15)
    assert np.all(np.abs(F) <= L0 * (1 + 1e-15))
    assert np.max(F) == pytest.approx(L0)          # reached at the corner
    assert np.all(fuzzy_increment(DENSE, -DENSE, L0) == 0.0)


def test_continuous_across_region_edges():
    # Inside the square |dF/dx| <= L(2L + |z|)/(2 (2L - |x|)^2) <= 3/2 and
    # likewise for z; outside F is constant along the clipped direction.
    # A jump at any edge would break this Lipschitz bound on a fine grid.
    h = DENSE[1] - DENSE[0]
    F = fuzzy_increment(DX, DZ, L0)
    assert np.max(np.abs(np.diff(F, axis=0))) <= 1.5 * h * (1 + 1e-9)
    assert np.max(np.abs(np.diff(F, axis=1))) <= 1.5 * h * (1 + 1e-9)
    # and straddling each kind of edge by +-eta
    eta = 1e-9
    for x, z in [(0.7, 0.7), (-1.1, 1.1), (0.0, 0.9), (0.8, 0.0), (L0, 0.5), (-0.3, -L0),
                 (L0, L0), (-L0, L0)]:
        vals = fuzzy_increment(x + eta * np.array([-1, 1, 0, 0]),
                               z + eta * np.array([0, 0, -1, 1]), L0)
        assert np.ptp(vals) <= 3 * 1.5 * eta


def test_small_signal_slope_one_quarter():
    for h in (1e-4, 1e-6):
        slope_x = (fuzzy_increment(h * L0, 0, L0) - fuzzy_increment(-h * L0, 0, L0)) / (2 * h * L0)
        slope_z = (fuzzy_increment(0, h * L0, L0) - fuzzy_increment(0, -h * L0, L0)) / (2 * h * L0)
        # exact: F(hL, 0) = hL / (4 (1 - h/2))  ->  slope = 1/(4 (1 - h/2))
        assert float(slope_x) == pytest.approx(0.25 / (1 - h / 2), rel=1e-9)
        assert float(slope_z) == pytest.approx(0.25 / (1 - h / 2), rel=1e-9)
    # relative deviation from (x + z)/4 is max(|x|,|z|)/(2L) to first order
    x, z = 1e-3 * L0, 0.4e-3 * L0
    assert float(fuzzy_increment(x, z, L0)) == pytest.approx((x + z) / 4, rel=1e-3)


def test_broadcasting_and_scalars():
    out = fuzzy_increment(np.ones((3, 1)), np.linspace(-1, 1, 4), 1.0)
    assert out.shape == (3, 4)
    assert np.ndim(fuzzy_increment(0.2, 0.1, 1.0)) == 0
    # +-inf saturates like any large value
    assert float(fuzzy_increment(np.inf, -np.inf, 1.0)) == 0.0
    assert float(fuzzy_increment(np.inf, np.inf, 1.0)) == 1.0


@pytest.mark.parametrize("L, exc", [(0.0, ValueError), (-1.0, ValueError),
                                    (np.nan, ValueError), (np.inf, ValueError),
                                    ("1", TypeError), (None, TypeError)])
def test_bad_L(L, exc):
    with pytest.raises(exc, match="L"):
        fuzzy_increment(0.1, 0.2, L)
    with pytest.raises(exc, match="L"):
        fuzzy_rule_base(L)


def test_bad_inputs():
    with pytest.raises(ValueError, match="x must not contain NaN"):
        fuzzy_increment([0.0, np.nan], 0.0, 1.0)
    with pytest.raises(TypeError, match="z must be"):
        fuzzy_increment(0.0, "abc", 1.0)
    with pytest.raises(ValueError, match="consequent"):
        fuzzy_rule_base(1.0, consequent="gauss")
    with pytest.raises(ValueError, match="n_points"):
        fuzzy_rule_base(1.0, n_points=1)
    with pytest.raises(ValueError, match="width"):
        fuzzy_rule_base(1.0, width=1.5)
    with pytest.raises(ValueError, match="ramp"):
        fuzzy_rule_base(1.0, ramp=0.7)
