"""One physical parameter from one measured natural frequency (:func:`invert_frequency`).

One root find on :func:`flexctl.exact_frequencies`. Part of :mod:`flexctl.rig.identify`.
"""

from __future__ import annotations

from dataclasses import dataclass

import scipy.optimize
import scipy.signal

from .._validate import check_choice, check_int, check_positive, check_real
from ..plant.beam import exact_frequencies
from ..plant.params import LinkParams
from ..vocabulary import INVERTIBLE, MAX_MODES

__all__ = ["invert_frequency", "FrequencyInversion"]


@dataclass(frozen=True)
class FrequencyInversion:
    """Result of :func:`invert_frequency`.

    Attributes
    ----------
    parameter : str
        The LinkParams field solved for.
    value, se : float
        Its value and standard error (SI units; se NaN when ``omega_se`` was not given).
    params : LinkParams
        ``initial`` with the value put in.
    mode : int
        The mode whose frequency was matched (1 = first flexible mode).
    omega : float
        The matched frequency, rad/s.
    """

    parameter: str
    value: float
    se: float
    params: LinkParams
    mode: int
    omega: float


def invert_frequency(omega, initial, parameter="EI", *, mode=1, omega_se=None,
                     bracket=None) -> FrequencyInversion:
    r"""The value of one link parameter that gives a measured natural frequency.

    Parameters
    ----------
    omega : float
        Measured natural frequency of mode ``mode``, rad/s (> 0), e.g. ``free_vibration(...).omega[0]``
        of a record taken with the hub free (motor off) — the boundary conditions of
        :func:`flexctl.exact_frequencies`.
    initial : LinkParams
        The other parameters (and the start of the search).
    parameter : str, optional
        Field of :class:`~flexctl.LinkParams` to solve for (default ``"EI"``); one of
        ``"EI"``, ``"rho"``, ``"length"``, ``"hub_inertia"``, ``"payload_mass"``,
        ``"payload_inertia"``.
    mode : int, optional
        Which flexible mode ``omega`` belongs to (1 to ``MAX_MODES``).
    omega_se : float, optional
        Standard error of ``omega``, rad/s; propagated to ``se`` through the derivative
        dω/dp.
    bracket : (float, float), optional
        Search interval of the parameter (SI units); default initial/1000 … initial·1000
        (0 … a mass/inertia 1000 times the beam's for the payload).

    Returns
    -------
    FrequencyInversion

    Raises
    ------
    ValueError
        Bad ``omega``, unknown ``parameter``, or no value in the bracket gives ``omega``.

    Notes
    -----
    One root find (:func:`scipy.optimize.brentq` on ln p) of
    ``exact_frequencies(initial.replace(parameter=p), mode)[mode - 1] - omega``: the continuum
    boundary-value problem, no assumed modes. For EI the root has a closed form — the
    boundary conditions involve EI only through ω²ρ/EI = β⁴, so β_k does not depend on EI and
    ω_k ∝ √EI, EI = ρω²/β_k⁴ — which the tests use as the independent truth.

    Examples
    --------
    >>> from flexctl import TABLE1, exact_frequencies
    >>> from flexctl import invert_frequency
    >>> w = exact_frequencies(TABLE1.replace(EI=10.0), 1)[0]
    >>> round(invert_frequency(w, TABLE1).value, 9)
    10.0
    """
    omega = check_positive("omega", omega)
    if not isinstance(initial, LinkParams):
        raise TypeError(f"initial must be a LinkParams, got {type(initial).__name__}.")
    parameter = check_choice("parameter", parameter, INVERTIBLE)
    mode = check_int("mode", mode, 1, MAX_MODES)
    p0 = float(getattr(initial, parameter))
    if bracket is None:
        ref = p0 if p0 > 0 else (initial.beam_mass if parameter == "payload_mass"
                                 else initial.rho * initial.length**3 / 3.0)
        lo, hi = (0.0 if parameter.startswith("payload") else ref / 1e3), ref * 1e3
    else:
        lo, hi = (check_real("bracket[0]", bracket[0]), check_real("bracket[1]", bracket[1]))
        if not 0 <= lo < hi:
            raise ValueError(f"bracket must be (lo, hi) with 0 <= lo < hi, got {bracket!r}.")

    def w_of(p):
        return float(exact_frequencies(initial.replace(**{parameter: p}), mode)[mode - 1])

    def g(p):
        return w_of(p) - omega

    if lo <= 0 and parameter in ("EI", "rho", "length", "hub_inertia"):
        raise ValueError(f"bracket for {parameter} must start above 0, got {bracket!r}.")
    glo, ghi = g(lo), g(hi)
    if glo * ghi > 0:
        raise ValueError(f"No {parameter} in [{lo:.6g}, {hi:.6g}] gives mode {mode} at omega = "
                         f"{omega!r} rad/s (the bracket spans [{glo + omega:.6g}, {ghi + omega:.6g}] "
                         "rad/s); pass a wider bracket.")
    value = float(scipy.optimize.brentq(g, lo, hi, xtol=1e-14 * max(hi, 1e-300), rtol=1e-13,
                                        maxiter=200))
    se = float("nan")
    if omega_se is not None:
        omega_se = check_real("omega_se", omega_se)
        h = 1e-6 * max(value, 1e-6 * hi)
        dw = (w_of(value + h) - w_of(max(value - h, 0.0))) / (value + h - max(value - h, 0.0))
        se = abs(omega_se / dw) if dw != 0 else float("inf")
    return FrequencyInversion(parameter, value, se, initial.replace(**{parameter: value}), mode, omega)
