"""The two-input fuzzy PI+D block of Sooraksa & Chen / Carvajal, Chen & Ogmen.

One fuzzy block is used four times in the fuzzy (PI+D)^2 controller (once in
each PI part and once in each D part).  It is given here twice:

* :func:`fuzzy_increment` -- the exact closed form, vectorised with numpy.
  This is the implementation every simulation uses.
* :func:`fuzzy_rule_base` / :func:`skfuzzy_increment` -- the same rule base
  written once with scikit-fuzzy (``skfuzzy.control``), to inspect, plot or
  modify it.  It costs about a millisecond per evaluation and is meant for
  checking and teaching, not for simulation loops.

Rule base (both inputs on the universe [-L, L])::

    mu_P(v) = clip((v + L) / (2 L), 0, 1)      mu_N(v) = 1 - mu_P(v)

    R1: x is N and z is N  ->  N   (singleton -L)
    R2: x is N and z is P  ->  Z   (singleton  0)   } joined by the Lukasiewicz
    R3: x is P and z is N  ->  Z   (singleton  0)   } OR  min(1, a + b)
    R4: x is P and z is P  ->  P   (singleton +L)

AND is ``min``, defuzzification the centre of gravity of the singletons.
"""

from __future__ import annotations

import functools
import warnings

import numpy as np

from .._ops import clip, maximum
from .._validate import check_choice, check_finite_array, check_int, check_positive, show
from ..vocabulary import CONSEQUENTS

#: Accepted range of the universe half-width L: L(x̄ + z̄) stays a normal float.
L_RANGE = (1e-150, 1e150)
#: Most evaluations of one :func:`skfuzzy_increment` call (~1 ms each), and most
#: universe points of :func:`fuzzy_rule_base`.
MAX_SKFUZZY_EVALUATIONS = 100_000
MAX_UNIVERSE_POINTS = 100_001


def check_universe(name, L):
    """Return the universe half-width ``L`` as a float in :data:`L_RANGE`, or raise naming ``name``."""
    return check_positive(name, L, lo=L_RANGE[0], hi=L_RANGE[1])

__all__ = [
    "fuzzy_increment",
    "fuzzy_block",
    "fuzzy_rule_base",
    "skfuzzy_increment",
    "lukasiewicz_or",
]


def _as_float_array(name: str, value) -> np.ndarray:
    """Return ``value`` as a float array; reject NaN (``+-inf`` saturates)."""
    try:
        if isinstance(value, (str, bytes, dict)) or value is None or np.iscomplexobj(value):
            raise TypeError
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:
        raise TypeError(f"{name} must be a real number or an array of real numbers, "
                        f"got {show(value)}.") from exc
    if np.isnan(arr).any():
        raise ValueError(f"{name} must not contain NaN.")
    return arr


def fuzzy_increment(x, z, L):
    r"""Output of the fuzzy PI+D block, exact closed form (vectorised).

    Parameters
    ----------
    x, z : float or array_like
        The two block inputs (already scaled, e.g. :math:`x = K_i e`,
        :math:`z = K_p \Delta e / T`), in the units of ``L``.  They broadcast
        against each other.  Values outside [-L, L] saturate; ``+-inf`` is
        allowed, NaN is rejected.
    L : float
        Half-width of the input universes and the output singleton magnitude,
        in [1e-150, 1e150] (:data:`L_RANGE`; same units as ``x`` and ``z``).

    Returns
    -------
    F : ndarray
        Block output with the broadcast shape of ``x`` and ``z`` (a 0-d array
        for scalar inputs), ``|F| <= L``.

    Notes
    -----
    With :math:`\bar x, \bar z` the inputs clipped to [-L, L],

    .. math::

        F(x, z) = \frac{L(\bar x + \bar z)}{2\,(2L - \max(|\bar x|, |\bar z|))}.

    Derivation from the rule base: with :math:`p_v = \mu_P(v)` and
    :math:`n_v = 1 - p_v` the rule strengths are
    :math:`a = \min(n_x, n_z)` (N), :math:`b = \min(p_x, p_z)` (P) and
    :math:`c = \min(1, \min(n_x, p_z) + \min(p_x, n_z))` (Z), and the centre of
    gravity is :math:`F = L(b - a)/(a + b + c)`.  For :math:`\bar x \ge \bar z`
    one has :math:`a = n_x`, :math:`b = p_z`, hence
    :math:`b - a = (\bar x + \bar z)/(2L)` in every region.  If moreover
    :math:`|\bar x| \ge |\bar z|` then :math:`c = n_x + n_z` and
    :math:`a + b + c = (2L - |\bar x|)/L`; if :math:`|\bar z| \ge |\bar x|`
    then :math:`c = p_x + p_z` and :math:`a + b + c = (2L - |\bar z|)/L`.
    The case :math:`\bar x \le \bar z` follows by symmetry.  This covers the
    eight triangles of the square (Carvajal-Chen-Ogmen IC1-IC8, the square
    split by the axes and the diagonals); outside the square (IC9-IC20, the
    strips and corners) the clipping reduces the input to a point on the edge
    of the square.  Note that :math:`c = 1 - |\bar x + \bar z|/(2L) \le 1`:
    the Lukasiewicz OR never saturates here, it acts as a plain sum (a
    ``max`` OR would give a different, non-linear-at-zero block).

    Properties: odd, symmetric in (x, z), :math:`|F| \le L`, continuous,
    :math:`F(x, -x) = 0`, and :math:`F \approx (x + z)/4` near the origin
    (relative deviation :math:`\max(|x|,|z|)/(2L)`).

    Examples
    --------
    >>> from flexctl import fuzzy_increment
    >>> float(fuzzy_increment(0.5, 0.0, 1.0))        # L*0.5 / (2*(2 - 0.5))
    0.16666666666666666
    >>> fuzzy_increment([0.0, 5.0], [0.0, 5.0], 1.0)   # saturates at +L
    array([0., 1.])
    """
    L = check_universe("L", L)
    xa, za = _as_float_array("x", x), _as_float_array("z", z)
    try:
        np.broadcast_shapes(xa.shape, za.shape)
    except ValueError:
        raise ValueError(f"x and z must broadcast against each other, got shapes {xa.shape} and "
                         f"{za.shape}.") from None
    F = fuzzy_block(xa, za, L)
    if np.isnan(F).any():           # NaN propagates through max/min: one check
        _as_float_array("x", x)
        _as_float_array("z", z)
    return F


def fuzzy_block(x, z, L):
    """The closed form F(x, z) of :func:`fuzzy_increment`, unvalidated: floats or arrays.

    The one formula of the block, used by :func:`fuzzy_increment` (after
    validation), by the controller callbacks of
    :func:`flexctl.fuzzy_pid` on plain floats (numpy's
    per-call overhead on 0-d arrays would dominate there) and by
    :func:`flexctl.simulate_batch` on (B,) arrays.  ``L`` > 0 may be an array
    (one universe per element).
    """
    xb = clip(x, -L, L)
    zb = clip(z, -L, L)
    return L * (xb + zb) / (2.0 * (2.0 * L - maximum(abs(xb), abs(zb))))


#: Scalar path of :func:`fuzzy_increment` (no validation; L > 0): :func:`fuzzy_block`.
_fuzzy_increment_scalar = fuzzy_block


def lukasiewicz_or(a, b):
    """Lukasiewicz OR (bounded sum) ``min(1, a + b)``, elementwise.

    ``a`` and ``b`` are membership degrees: real numbers or arrays in [0, 1]
    (broadcasting); anything else is a ``TypeError``/``ValueError`` naming them.
    """
    aa = check_finite_array("a", a)
    bb = check_finite_array("b", b)
    for nm, v in (("a", aa), ("b", bb)):
        if v.size and not (v.min() >= 0.0 and v.max() <= 1.0):
            raise ValueError(f"{nm} must hold membership degrees in [0, 1], got values in "
                             f"[{v.min():.3g}, {v.max():.3g}].")
    try:
        return np.fmin(1.0, np.add(aa, bb))
    except ValueError:
        raise ValueError(f"a and b must broadcast against each other, got shapes {aa.shape} and "
                         f"{bb.shape}.") from None


def fuzzy_rule_base(L, n_points: int = 201, *, consequent: str = "box",
                    width: float = 0.5, ramp: float = 1e-9):
    r"""The fuzzy PI+D block as a scikit-fuzzy ``ControlSystem``.

    Parameters
    ----------
    L : float
        Half-width of the input universes and singleton magnitude, in
        [1e-150, 1e150].
    n_points : int, optional
        Number of points of each input universe ``linspace(-L, L, n_points)``
        (2 to 100 001).  The input ramps are linear between -L and L, so skfuzzy's
        linear interpolation is exact for any ``n_points``; it only matters
        for plots.
    consequent : {'box', 'triangle'}, optional
        Shape used for the output "singletons" at -L, 0, +L.  ``'box'``
        (default): crisp intervals of width ``width*L`` with edges ramped over
        ``ramp*width*L``, which makes skfuzzy's centroid equal to the singleton
        centre of gravity up to a relative ``ramp``.  ``'triangle'``:
        symmetric triangles of base ``width*L`` -- shown for comparison; with
        min-implication their centroid is *not* the singleton COG (see Notes).
    width : float, optional
        Base width of each output set as a fraction of ``L``, in (0, 1].
    ramp : float, optional
        Edge ramp of the boxes as a fraction of the box width, in (0, 0.5).

    Returns
    -------
    skfuzzy.control.ControlSystem
        With antecedents ``'x'``, ``'z'`` (terms ``'negative'``,
        ``'positive'``), consequent ``'out'`` (terms ``'negative'``,
        ``'zero'``, ``'positive'``) and three rules labelled ``'NN->N'``,
        ``'NP|PN->Z'`` (the two zero rules joined by :func:`lukasiewicz_or`),
        ``'PP->P'``; AND is ``numpy.fmin``.

    Notes
    -----
    scikit-fuzzy uses Mamdani min-implication: each output set is *clipped*
    at its rule strength :math:`h`, the clipped sets are joined by ``max`` and
    the centroid is taken exactly over the piecewise-linear result.  The
    weight of a symmetric output set is the area of the clipped set:

    * triangle of base :math:`w`: :math:`A = \tfrac{w}{2} h(2 - h)`, not
      proportional to :math:`h` whatever :math:`w` -- narrow triangles do not
      converge to singletons (at x = L/2, z = 0 the centroid is 5L/34 instead
      of L/6, 12 % low);
    * box of width :math:`w` with ramps :math:`\varepsilon`:
      :math:`A = h(w - h\varepsilon)`, proportional to :math:`h` up to a
      relative :math:`\varepsilon/w` = ``ramp``.  The resulting centroid
      differs from the singleton COG by at most :math:`2L\,` ``ramp`` (plus
      rounding), about 2e-9 L with the defaults.

    The output sets do not overlap (``width <= 1``), so the ``max`` join is
    exact.  Inputs outside [-L, L] are clipped by the simulation
    (``clip_to_bounds=True``), like the closed form.

    Examples
    --------
    >>> from flexctl import fuzzy_rule_base
    >>> import skfuzzy.control as ctrl
    >>> sim = ctrl.ControlSystemSimulation(fuzzy_rule_base(1.0))
    >>> sim.input['x'], sim.input['z'] = 0.5, 0.0
    >>> sim.compute()
    >>> round(float(sim.output['out']), 6)
    0.166667
    """
    import skfuzzy.control as ctrl

    L = check_universe("L", L)
    n_points = check_int("n_points", n_points, lo=2, hi=MAX_UNIVERSE_POINTS)
    check_choice("consequent", consequent, CONSEQUENTS)
    width = check_positive("width", width)
    if width > 1.0:
        raise ValueError(f"width must be in (0, 1] (fraction of L), got {width!r}.")
    ramp = check_positive("ramp", ramp)
    if ramp >= 0.5:
        raise ValueError(f"ramp must be in (0, 0.5) (fraction of the box width), got {ramp!r}.")

    # Inputs: two complementary ramps over [-L, L] (breakpoints on the grid).
    universe = np.linspace(-L, L, n_points)
    x = ctrl.Antecedent(universe, "x")
    z = ctrl.Antecedent(universe, "z")
    for var in (x, z):
        pos = np.clip((universe + L) / (2.0 * L), 0.0, 1.0)
        var["positive"] = pos
        var["negative"] = 1.0 - pos

    # Output: three non-overlapping symmetric sets centred at -L, 0, +L.
    w = width * L
    centres = {"negative": -L, "zero": 0.0, "positive": L}
    if consequent == "box":
        eps = ramp * w
        offsets = (-w / 2, -w / 2 + eps, w / 2 - eps, w / 2)
        shape_y = (0.0, 1.0, 1.0, 0.0)
    else:
        offsets = (-w / 2, 0.0, w / 2)
        shape_y = (0.0, 1.0, 0.0)
    pts = np.unique(np.concatenate([[c + o for o in offsets] for c in centres.values()]))
    out = ctrl.Consequent(pts, "out", defuzzify_method="centroid")
    for label, c in centres.items():
        # Exact breakpoints are grid points, so the membership is exact there.
        out[label] = np.interp(pts, [c + o for o in offsets], shape_y, left=0.0, right=0.0)

    rules = [
        ctrl.Rule(x["negative"] & z["negative"], out["negative"], label="NN->N",
                  and_func=np.fmin),
        ctrl.Rule((x["negative"] & z["positive"]) | (x["positive"] & z["negative"]),
                  out["zero"], label="NP|PN->Z", and_func=np.fmin, or_func=lukasiewicz_or),
        ctrl.Rule(x["positive"] & z["positive"], out["positive"], label="PP->P",
                  and_func=np.fmin),
    ]
    return ctrl.ControlSystem(rules)


@functools.lru_cache(maxsize=16)
def _cached_simulation(L: float, n_points: int, consequent: str):
    import skfuzzy.control as ctrl

    system = fuzzy_rule_base(L, n_points, consequent=consequent)
    return ctrl.ControlSystemSimulation(system, clip_to_bounds=True, cache=False)


def skfuzzy_increment(x, z, L, *, n_points: int = 201, consequent: str = "box",
                      simulation=None):
    """Evaluate the fuzzy PI+D block with scikit-fuzzy (slow reference).

    Parameters
    ----------
    x, z : float or array_like
        Block inputs (broadcast against each other); clipped to [-L, L].
    L : float
        Universe half-width, ``L > 0``.
    n_points : int, optional
        Input-universe resolution passed to :func:`fuzzy_rule_base`.
    consequent : {'box', 'triangle'}, optional
        Output-set shape passed to :func:`fuzzy_rule_base`.
    simulation : skfuzzy.control.ControlSystemSimulation, optional
        Use this simulation (e.g. built from a modified rule base) instead of
        the cached default one; its universes must span [-L, L].

    Returns
    -------
    ndarray
        Block output, same shape as the broadcast inputs.

    Notes
    -----
    Each element runs one ``ControlSystemSimulation.compute()`` (about a
    millisecond); use :func:`fuzzy_increment` in simulations.  With the default
    ``'box'`` consequent the result equals :func:`fuzzy_increment` to about
    ``2e-9 * L``.

    Examples
    --------
    >>> from flexctl import skfuzzy_increment
    >>> round(float(skfuzzy_increment(0.5, 0.0, 1.0)), 6)
    0.166667
    """
    L = check_universe("L", L)
    n_points = check_int("n_points", n_points, lo=2, hi=MAX_UNIVERSE_POINTS)
    check_choice("consequent", consequent, CONSEQUENTS)
    try:
        xa, za = np.broadcast_arrays(_as_float_array("x", x), _as_float_array("z", z))
    except ValueError:
        raise ValueError(f"x and z must broadcast against each other, got shapes {np.shape(x)} and "
                         f"{np.shape(z)}.") from None
    if xa.size > MAX_SKFUZZY_EVALUATIONS:
        raise ValueError(f"x and z hold {xa.size:,} evaluations, more than the limit of "
                         f"{MAX_SKFUZZY_EVALUATIONS:,} for the scikit-fuzzy reference (~1 ms each); use "
                         "fuzzy_increment.")
    if simulation is not None and not hasattr(simulation, "compute"):
        raise TypeError(f"simulation must be a skfuzzy.control.ControlSystemSimulation, got "
                        f"{type(simulation).__name__}.")
    sim = simulation if simulation is not None else _cached_simulation(L, n_points, consequent)
    result = np.empty(xa.shape)
    with warnings.catch_warnings():
        # skfuzzy 0.5 calls np.maximum(a, b, out) positionally (numpy deprecation).
        warnings.filterwarnings("ignore", category=DeprecationWarning, module="skfuzzy")
        for idx in np.ndindex(xa.shape):
            sim.input["x"] = min(max(float(xa[idx]), -L), L)
            sim.input["z"] = min(max(float(za[idx]), -L), L)
            sim.compute()
            result[idx] = sim.output["out"]
    return result

