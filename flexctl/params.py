"""Physical parameters of a single flexible link (SI units)."""

from __future__ import annotations

import dataclasses
import tomllib
import warnings
from dataclasses import dataclass, fields

from ._validate import check_nonnegative, check_path, check_positive, show

__all__ = ["LinkParams", "TABLE1", "load_params", "SCALE_RANGE", "MAX_PAYLOAD_RATIO",
           "check_payload"]

#: Accepted range (SI units) of length, rho, EI and hub_inertia, and the upper
#: bound of hub_mass, payload_mass, payload_inertia and damping: within it every
#: quantity the model forms (ρL³, EI/(ρL⁴), m_p L², ...) stays a finite, normal
#: floating-point number.
SCALE_RANGE = (1e-30, 1e30)
#: Largest payload relative to the beam: m_p ≤ 1e9 ρL and J_p ≤ 1e9 ρL³. Beyond
#: it the consistent mass matrix is numerically singular (its condition number
#: grows as the ratio, 1e9 already costs 9 of the 16 digits) and the first
#: clamped-mass root βL < 1e-2 leaves the root search's grid.
MAX_PAYLOAD_RATIO = 1e9
#: Lengths above this (m) draw a warning: they look like millimetres.
PLAUSIBLE_LENGTH = 100.0


def check_payload(mass_name, mass, inertia_name, inertia, rho, length):
    """Raise ``ValueError`` unless m ≤ MAX_PAYLOAD_RATIO·ρL and J ≤ MAX_PAYLOAD_RATIO·ρL³."""
    r = MAX_PAYLOAD_RATIO
    if mass > r * rho * length:
        raise ValueError(f"{mass_name} = {mass:g} kg is more than {r:g} times the beam's mass rho*length "
                         f"= {rho * length:g} kg: the mass matrix is then numerically singular; "
                         f"accepted range [0, {r * rho * length:g}] kg.")
    if inertia > r * rho * length ** 3:
        raise ValueError(f"{inertia_name} = {inertia:g} kg m^2 is more than {r:g} times rho*length^3 = "
                         f"{rho * length ** 3:g} kg m^2: the mass matrix is then numerically singular; "
                         f"accepted range [0, {r * rho * length ** 3:g}] kg m^2.")


@dataclass(frozen=True)
class LinkParams:
    """Physical parameters of a hub + Euler–Bernoulli beam + tip payload.

    Immutable and validated on creation; make modified copies with
    :meth:`replace`.

    Parameters
    ----------
    length : float
        Beam length L, m. Must be in [1e-30, 1e30] (:data:`SCALE_RANGE`); above
        100 m a ``UserWarning`` says it looks like millimetres.
    rho : float
        Mass per unit length ρ, kg/m, in [1e-30, 1e30].
    EI : float
        Flexural rigidity, N·m², in [1e-30, 1e30].
    hub_inertia : float
        Hub moment of inertia J_h about the motor axis, kg·m², in
        [1e-30, 1e30]; a very large value (e.g. 1e12) approaches the clamped
        beam.
    hub_mass : float, optional
        Hub mass m_h, kg, in [0, 1e30]. It enters the kinetic energy as
        ½ m_h ẇ(0)², which is zero because w(0) = 0: it is kept for
        completeness and has no effect on the dynamics.
    payload_mass : float, optional
        Tip payload mass m_p, kg, in [0, 1e9 ρL] (:data:`MAX_PAYLOAD_RATIO`
        beam masses).
    payload_inertia : float, optional
        Tip payload moment of inertia J_p about its own centre, kg·m², in
        [0, 1e9 ρL³].
    damping : float, optional
        Modal viscous damping coefficient d, in [0, 1e30] (N·m·s per unit modal
        coordinate); the modal block of the damping matrix is D_ff = d·I and
        the hub is undamped.

    Notes
    -----
    The bounds are those of floating point, not of taste: within them every
    quantity of the model is finite and the mass matrix regular; a value
    outside is a ``ValueError`` naming the field and the range.

    Examples
    --------
    >>> from flexctl import TABLE1
    >>> heavy = TABLE1.replace(payload_mass=0.5)
    >>> heavy.payload_mass
    0.5
    """

    length: float
    rho: float
    EI: float
    hub_inertia: float
    hub_mass: float = 0.0
    payload_mass: float = 0.0
    payload_inertia: float = 0.0
    damping: float = 0.0

    def __post_init__(self):
        lo, hi = SCALE_RANGE
        units = {"length": "m", "rho": "kg/m", "EI": "N m^2", "hub_inertia": "kg m^2", "hub_mass": "kg",
                 "payload_mass": "kg", "payload_inertia": "kg m^2", "damping": "N m s"}
        checked = {}
        for key in ("length", "rho", "EI", "hub_inertia"):
            checked[key] = check_positive(key, getattr(self, key), lo=lo, hi=hi, unit=units[key])
        for key in ("hub_mass", "payload_mass", "payload_inertia", "damping"):
            checked[key] = check_nonnegative(key, getattr(self, key), hi=hi, unit=units[key])
        check_payload("payload_mass", checked["payload_mass"], "payload_inertia",
                      checked["payload_inertia"], checked["rho"], checked["length"])
        for key, value in checked.items():
            object.__setattr__(self, key, value)
        if checked["length"] > PLAUSIBLE_LENGTH:
            warnings.warn(f"length = {checked['length']:g} m: longer than {PLAUSIBLE_LENGTH:g} m, is it "
                          "in millimetres? LinkParams takes SI units (m).", UserWarning, stacklevel=3)

    def replace(self, **changes) -> LinkParams:
        """Return a validated copy with the given fields changed."""
        unknown = set(changes) - {f.name for f in fields(self)}
        if unknown:
            raise TypeError(
                f"LinkParams has no field(s) {sorted(unknown)}; fields are "
                f"{[f.name for f in fields(self)]}."
            )
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict[str, float]:
        """Return the parameters as a plain ``{field: value}`` dict."""
        return dataclasses.asdict(self)

    @property
    def beam_mass(self) -> float:
        """Mass of the beam ρL, kg."""
        return self.rho * self.length

    @property
    def rigid_inertia(self) -> float:
        """Rigid-body inertia about the hub axis, kg·m² (consistent payload).

        J_h + ρL³/3 + m_p L² + J_p.
        """
        return (
            self.hub_inertia
            + self.rho * self.length**3 / 3.0
            + self.payload_mass * self.length**2
            + self.payload_inertia
        )

    @classmethod
    def from_toml(cls, path) -> LinkParams:
        """Load parameters from a TOML file.

        The file holds the field names of :class:`LinkParams` either at top
        level or under a ``[link]`` table, e.g.::

            [link]
            length = 1.22
            rho = 0.24
            EI = 11.82
            hub_inertia = 1.35
            payload_mass = 0.045

        Raises
        ------
        ValueError
            Naming the file (and the field) when the file is missing, is not
            valid TOML, has an unknown or missing field, or a field value is
            out of range.
        """
        return load_params(path)


def load_params(path) -> LinkParams:
    """Load :class:`LinkParams` from a TOML file; see :meth:`LinkParams.from_toml`.

    ``path`` is a str or os.PathLike (``TypeError`` otherwise); every other
    error is a ``ValueError`` naming the file.
    """
    path = check_path("path", path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"Cannot read parameter file {str(path)!r}: {exc.strerror or exc}.") from exc
    except UnicodeDecodeError as exc:
        raise ValueError(f"Parameter file {str(path)!r} is not UTF-8 text (byte {exc.start}: "
                         f"{exc.object[exc.start:exc.start + 1]!r}); a TOML file is expected.") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"Parameter file {str(path)!r} is not valid TOML: {exc}.") from exc
    if "link" in data:
        if not isinstance(data["link"], dict):
            raise ValueError(f"Parameter file {str(path)!r}: 'link' must be a table.")
        data = data["link"]
    names = [f.name for f in fields(LinkParams)]
    unknown = sorted(set(data) - set(names))
    if unknown:
        raise ValueError(
            f"Parameter file {str(path)!r}: unknown field(s) {unknown}; accepted fields are {names}."
        )
    required = ["length", "rho", "EI", "hub_inertia"]
    missing = [k for k in required if k not in data]
    if missing:
        raise ValueError(f"Parameter file {str(path)!r}: missing required field(s) {missing}.")
    for key, value in data.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(
                f"Parameter file {str(path)!r}: field {key!r} must be a number, got {show(value)}."
            )
    try:
        return LinkParams(**data)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"Parameter file {str(path)!r}: {exc}") from exc


#: The paper's Table 1 (Azad, Tokhi & Anand 2003): a 1.22 m aluminium-like
#: beam on a 1.35 kg·m² hub with a 45 g payload of 0.067 kg·m² inertia and
#: modal damping 0.1.
TABLE1 = LinkParams(
    length=1.22,
    rho=0.24,
    EI=11.82,
    hub_inertia=1.35,
    hub_mass=2.0,
    payload_mass=0.045,
    payload_inertia=0.067,
    damping=0.1,
)
