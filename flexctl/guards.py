"""First-contact guards: unit mistakes, unknown parameters and runaway simulations.

Each guard turns a silent mistake into a message that names the value and what was probably meant:

- :func:`warn_reference` — a reference beyond one turn (|θ_d| > 2π rad) is most likely in
  degrees;
- :func:`check_loop_params` — ``simulate(..., params={"EI": 20})`` names the accepted keys
  (``link_EI``, …) instead of being ignored;
- :func:`check_plausible` — :class:`flexctl.LinkParams` values far outside the range of a
  laboratory link (a 1,220 m beam: millimetres typed as metres).
"""

from __future__ import annotations

import difflib
import math
import warnings

import numpy as np

__all__ = ["UnitsWarning", "warn_reference", "check_loop_params", "check_param_keys",
           "check_plausible",
           "PLAUSIBLE", "PAYLOAD_RATIO", "TWO_PI"]

TWO_PI = 2.0 * math.pi


class UnitsWarning(UserWarning):
    """A value that looks like it was given in the wrong unit (degrees, mm, g)."""


def warn_reference(reference, *, stacklevel: int = 3) -> None:
    """Warn (:class:`UnitsWarning`) when a step reference exceeds one turn, |θ_d| > 2π rad.

    Parameters
    ----------
    reference : float or array_like
        Step height(s) θ_d, rad.
    stacklevel : int, optional
        Passed to :func:`warnings.warn` (3: the caller of the function that calls this).
    """
    r = np.abs(np.asarray(reference, dtype=float))
    if r.size == 0 or not np.any(r > TWO_PI):
        return
    big = float(np.max(r))
    warnings.warn(
        f"reference = {big:g} rad is more than one turn (2π = {TWO_PI:.4g} rad). flexctl's angles "
        f"are radians: is {big:g} in degrees? {big:g}° is {math.radians(big):.4g} rad "
        f"(numpy.deg2rad({big:g})).", UnitsWarning, stacklevel=stacklevel)


def check_loop_params(loop, params) -> dict | None:
    """Return ``params`` unchanged, or raise ``ValueError`` for a key the loop does not have.

    python-control ignores unknown keys silently (``params={"EI": 20}`` would run the nominal
    link); flexctl's loops name their plant parameters ``link_<field>``.

    Raises
    ------
    TypeError
        If ``params`` is not a mapping.
    ValueError
        Naming the unknown key, the accepted keys and the closest one (``EI`` → ``link_EI``).
    """
    if params is None:
        return None
    if not hasattr(params, "keys"):
        raise TypeError(f"params must be a dict of parameter name to value, got "
                        f"{type(params).__name__}.")
    accepted = list(getattr(loop, "params", None) or {})
    check_param_keys(params, accepted, f"the loop {getattr(loop, 'name', 'the loop')!r}",
                     "a linear loop's matrices are fixed when it is built: rebuild it from a "
                     "FlexibleLink with the changed LinkParams")
    return params


def check_param_keys(params, accepted, what: str, fixed_reason: str) -> None:
    """Raise ``ValueError`` for the first key of ``params`` not in ``accepted`` (the one check).

    Used by :func:`check_loop_params` and :meth:`flexctl.FlexibleLink.nonlinear`.

    Parameters
    ----------
    params : mapping
        The keys given.
    accepted : sequence of str
        The keys the system has.
    what : str
        The system, for the message (``"the loop 'hybrid'"``).
    fixed_reason : str
        Why a system without parameters has none (said when ``accepted`` is empty).

    Raises
    ------
    ValueError
        Naming the unknown key, the accepted keys and the closest one (``EI`` → ``link_EI``).
    """
    accepted = list(accepted)
    unknown = [k for k in params if k not in accepted]
    if not unknown:
        return
    key = unknown[0]
    if not accepted:
        raise ValueError(f"params has key {key!r}, but {what} has no parameters ({fixed_reason}).")
    guess = [a for a in accepted if a == f"link_{key}" or a.lower() == f"link_{key}".lower()]
    guess = guess or difflib.get_close_matches(str(key), accepted, n=1, cutoff=0.6)
    hint = f" Did you mean {guess[0]!r}?" if guess else ""
    raise ValueError(f"params has unknown key {key!r} for {what}; accepted keys are "
                     f"{', '.join(accepted)}.{hint}")


#: Plausible range of each :class:`flexctl.LinkParams` field for a laboratory-to-industrial
#: flexible link, SI units: (low, high, what a value beyond ``high`` (or below ``low``) most
#: likely is). A value outside gives a :class:`UnitsWarning`, not an error (a 1e12 kg·m² hub is
#: a legitimate way to clamp the beam).
PLAUSIBLE = {
    "length": (1e-3, 100.0, "m", "a length in millimetres"),
    "rho": (1e-4, 1e3, "kg/m", "a mass per length in g/m"),
    "EI": (1e-6, 1e10, "N m^2", "a rigidity in N mm^2"),
    "hub_mass": (0.0, 1e4, "kg", "a mass in grams"),
    "payload_mass": (0.0, 1e4, "kg", "a mass in grams"),
}


#: A payload heavier than this many times the beam (ρL) gets a :class:`UnitsWarning` (grams?).
PAYLOAD_RATIO = 100.0


def check_plausible(params, *, stacklevel: int | None = None) -> list[str]:
    """Warn (:class:`UnitsWarning`) for each field of ``params`` outside :data:`PLAUSIBLE`.

    Parameters
    ----------
    params : LinkParams
        Validated parameters (SI units).
    stacklevel : int, optional
        Passed to :func:`warnings.warn`; default: the first frame outside flexctl (the user's
        line that made the parameters).

    Returns
    -------
    list of str
        The warning messages (empty when every value is plausible).
    """
    messages = []
    for field, (lo, hi, unit, likely) in PLAUSIBLE.items():
        v = float(getattr(params, field))
        if v > hi or (lo > 0 and v < lo):
            messages.append(f"LinkParams.{field} = {v:g} {unit} is outside the plausible range "
                            f"[{lo:g}, {hi:g}] {unit} of a flexible link: is it {likely}? "
                            "LinkParams takes SI units (m, kg, N m^2).")
    beam = float(params.rho) * float(params.length)
    ratio = float(params.payload_mass) / beam if beam > 0 else 0.0
    if ratio > PAYLOAD_RATIO and not any(m.startswith("LinkParams.payload_mass") for m in messages):
        messages.append(f"LinkParams.payload_mass = {float(params.payload_mass):g} kg is "
                        f"{ratio:.0f} times the beam's mass rho*L = {beam:.4g} kg (a flexible link's "
                        f"payload is at most ~{PAYLOAD_RATIO:g} times it): is it a mass in grams? "
                        "LinkParams takes SI units (kg).")
    for msg in messages:
        warnings.warn(msg, UnitsWarning, stacklevel=_user_stacklevel() if stacklevel is None
                      else stacklevel)
    return messages


def _user_stacklevel() -> int:
    """Stack level of the first frame outside flexctl and the dataclasses machinery."""
    import inspect
    import os

    here = os.path.dirname(os.path.abspath(__file__))
    level = 1
    frame = inspect.currentframe()
    try:
        f = frame.f_back          # the caller of _user_stacklevel (check_plausible)
        while f is not None:
            raw = f.f_code.co_filename
            name = raw if raw.startswith("<") else os.path.abspath(raw)
            if not (name.startswith(here) or name.endswith("dataclasses.py") or raw == "<string>"):
                return level
            f = f.f_back
            level += 1
    finally:
        del frame
    return level
