"""Physical parameters of a single flexible link (SI units)."""

from __future__ import annotations

import dataclasses
import tomllib
from dataclasses import dataclass, fields

from .._validate import check_nonnegative, check_path, check_positive, show
from ..guards import check_plausible

__all__ = ["LinkParams", "TABLE1", "TABLE1_CENTROIDAL_JP", "DE_LUCA_SICILIANO_1989",
           "DE_LUCA_SICILIANO_1989_IMPERIAL", "from_imperial", "load_params", "parse_params",
           "SCALE_RANGE", "MAX_PAYLOAD_RATIO", "check_payload"]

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
        Tip payload's own (centroidal) moment of inertia J_p about an axis
        through its centre parallel to the hub axis, kg·m², in [0, 1e9 ρL³]. Its
        inertia about the hub axis, m_p L², is counted through
        ``payload_mass``: do not add it here (see :data:`TABLE1`).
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
        check_plausible(self)   # SI mistakes (a 1,220 m link): UnitsWarning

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
        """Load parameters from a TOML file (:func:`load_params`).

        The file holds some or all of the field names of :class:`LinkParams`
        (SI units) either at top level or under a ``[link]`` table; **a field
        the file does not give takes its Table 1 value** (:data:`TABLE1`), so a
        file with only ``EI = 9.5`` is ``TABLE1.replace(EI=9.5)``, e.g.::

            [link]
            length = 1.22
            rho = 0.24
            EI = 11.82
            hub_inertia = 1.35
            payload_mass = 0.045

        is Table 1 (``hub_mass``, ``payload_inertia`` and ``damping`` from it).

        Raises
        ------
        ValueError
            Naming the file (and the field) when the file is missing, is not
            valid TOML, gives no field, has an unknown field (the message
            lists the accepted ones), a field that is not a number, or a value
            out of range.
        """
        return load_params(path)


#: Names of the fields a parameter file may give.
_FIELD_NAMES = tuple(f.name for f in fields(LinkParams))


def load_params(path) -> LinkParams:
    """Load :class:`LinkParams` from a TOML file; missing fields take Table 1's values.

    Parameters
    ----------
    path : str or os.PathLike
        A UTF-8 TOML file giving some or all :class:`LinkParams` fields (SI
        units), at top level or under ``[link]``; see
        :meth:`LinkParams.from_toml`.

    Returns
    -------
    LinkParams
        ``TABLE1.replace(**fields_of_the_file)``.

    Raises
    ------
    TypeError
        ``path`` is not a str or os.PathLike.
    ValueError
        Naming the file: it cannot be read, is not valid TOML, gives no field,
        an unknown field (the accepted ones are listed), a value that is not a
        number or out of range.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from flexctl import TABLE1, load_params
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "stiff.toml"
    >>> _ = f.write_text("EI = 20.0  # N m^2; the other fields: Table 1")
    >>> load_params(f) == TABLE1.replace(EI=20.0)
    True
    """
    return _read_params(path)[0]


def parse_params(text) -> LinkParams:
    """:class:`LinkParams` from TOML text, as :func:`load_params` reads a file.

    ``text`` (str) gives some or all fields at top level or under ``[link]``;
    the fields it does not give take Table 1's values. The text of
    ``fit.to_toml()`` (:meth:`flexctl.rig.identify.LinkFit.to_toml`) reads back
    to ``fit.params``.

    Examples
    --------
    >>> from flexctl import TABLE1, parse_params
    >>> parse_params("payload_mass = 0.2") == TABLE1.replace(payload_mass=0.2)
    True
    """
    if not isinstance(text, str):
        raise TypeError(f"text must be TOML text (str), got {show(text)} of type "
                        f"{type(text).__name__}; use load_params for a file.")
    return _params_from_text(text, "TOML text")[0]


def _read_params(path) -> tuple[LinkParams, tuple[str, ...]]:
    """The parameters of a file and the fields the file gave (the others are Table 1's)."""
    path = check_path("path", path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"Cannot read parameter file {str(path)!r}: {exc.strerror or exc}.") from exc
    except UnicodeDecodeError as exc:
        raise ValueError(f"Parameter file {str(path)!r} is not UTF-8 text (byte {exc.start}: "
                         f"{exc.object[exc.start:exc.start + 1]!r}); a TOML file is expected.") from None
    return _params_from_text(text, f"Parameter file {str(path)!r}")


def _params_from_text(text, where) -> tuple[LinkParams, tuple[str, ...]]:
    """The one parser of parameter files: ``TABLE1.replace(**given)``, and the given fields."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{where} is not valid TOML: {exc}.") from exc
    names = list(_FIELD_NAMES)
    if "link" in data:
        if not isinstance(data["link"], dict):
            raise ValueError(f"{where}: 'link' must be a table.")
        outside = sorted(k for k in data if k != "link")
        if outside:
            raise ValueError(f"{where}: key(s) {outside} outside the [link] table; give the fields "
                             f"either at top level or under [link], not both; accepted fields are "
                             f"{names}.")
        data = data["link"]
    unknown = sorted(set(data) - set(names))
    if unknown:
        raise ValueError(f"{where}: unknown field(s) {unknown}; accepted fields are {names}.")
    if not data:
        raise ValueError(f"{where} gives no field; accepted fields are {names} (a field the file "
                         f"does not give takes its Table 1 value; for Table 1 itself give no file).")
    for key, value in data.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{where}: field {key!r} must be a number, got {show(value)}.")
    given = tuple(k for k in names if k in data)
    try:
        return TABLE1.replace(**data), given
    except (TypeError, ValueError) as exc:
        rest = [k for k in names if k not in data]
        msg = f"{str(exc).rstrip('.')} (the fields not given are Table 1's: {', '.join(rest)})." \
            if rest else str(exc)
        raise ValueError(f"{where}: {msg}") from exc


#: Exact conversion factors of the imperial (US customary) units.
_FT = 0.3048                      # m per ft (exact)
_LBF = 4.4482216152605            # N per lbf (exact: 0.45359237 kg × 9.80665 m/s²)
_SLUG = _LBF / _FT                # kg per slug = 1 lbf·s²/ft = 14.593902937…
_IMPERIAL_TO_SI = {
    "length": _FT,                # ft → m
    "rho": _SLUG / _FT,           # slug/ft → kg/m
    "EI": _LBF * _FT**2,          # lbf·ft² → N·m²
    "hub_inertia": _SLUG * _FT**2,  # slug·ft² → kg·m²
    "hub_mass": _SLUG,            # slug → kg
    "payload_mass": _SLUG,        # slug → kg
    "payload_inertia": _SLUG * _FT**2,  # slug·ft² → kg·m²
    "damping": 1.0,               # modal damping, taken as given
}


def from_imperial(**values) -> LinkParams:
    """:class:`LinkParams` from imperial values (ft, slug/ft, lbf·ft², slug·ft², slug).

    Parameters
    ----------
    **values : float
        The :class:`LinkParams` fields in imperial units: ``length`` [ft],
        ``rho`` [slug/ft], ``EI`` [lbf·ft²], ``hub_inertia`` and
        ``payload_inertia`` [slug·ft²], ``hub_mass`` and ``payload_mass``
        [slug]; ``damping`` is passed through unchanged.

    Returns
    -------
    LinkParams
        In SI units. Factors: 1 ft = 0.3048 m, 1 lbf = 4.4482216152605 N,
        1 slug = 1 lbf·s²/ft = 14.5939029372 kg (all exact by definition).

    Examples
    --------
    >>> from flexctl import from_imperial
    >>> round(from_imperial(length=4.0, rho=0.005, EI=28.6, hub_inertia=1.0).length, 4)
    1.2192
    """
    unknown = sorted(set(values) - set(_IMPERIAL_TO_SI))
    if unknown:
        raise TypeError(f"from_imperial got unknown field(s) {unknown}; fields are "
                        f"{list(_IMPERIAL_TO_SI)}.")
    return LinkParams(**{k: check_nonnegative(k, v) * _IMPERIAL_TO_SI[k] for k, v in values.items()})


#: The paper's Table 1 (Azad, Tokhi & Anand 2003), read consistently: a 1.22 m
#: beam of 0.24 kg/m and EI = 11.82 N·m² on a 1.35 kg·m² hub, a 45 g tip payload
#: and modal damping 0.1.
#:
#: **The printed "payload inertia 0.067 kg·m²" is m_p L²** (0.045 × 1.22² =
#: 0.06698), the payload's inertia about the hub axis, not its own centroidal
#: inertia: a 45 g payload with its own 0.067 kg·m² would need a radius of
#: gyration of 1.22 m, the length of the link. The paper's printed
#: m₁₁ = 1.5623 = J_h + ρL³/3 + m_p L² confirms it (eq. 6, T_p = ½ m_p ẇ_L² +
#: ½ J_p θ̇², uses J_p for the payload's rigid inertia about the hub). Since
#: :class:`LinkParams` counts m_p L² through ``payload_mass`` and
#: ``payload_inertia`` is the centroidal part, Table 1 reads
#: ``payload_inertia = 0``: both payload models then give m₁₁ = 1.5622 and the
#: consistent first mode is 13.97 rad/s (exact continuum). The old reading, which
#: counted m_p L² twice (m₁₁ = 1.629, first mode 10.04 rad/s), is
#: :data:`TABLE1_CENTROIDAL_JP`. Table 1 matches the one-link arm of De Luca &
#: Siciliano (1989) in SI units to rounding (:data:`DE_LUCA_SICILIANO_1989`).
#: ``hub_mass`` (2 kg, Table 1) has no effect on the dynamics (w(0) = 0).
TABLE1 = LinkParams(
    length=1.22,
    rho=0.24,
    EI=11.82,
    hub_inertia=1.35,
    hub_mass=2.0,
    payload_mass=0.045,
    payload_inertia=0.0,
    damping=0.1,
)

#: Table 1 with the printed 0.067 kg·m² taken as the payload's *own* inertia —
#: the reading of flexctl before 2026-12-16, kept for comparison. It counts the
#: payload's m_p L² twice (m₁₁ = 1.629 kg·m² against the printed 1.5623).
TABLE1_CENTROIDAL_JP = TABLE1.replace(payload_inertia=0.067)

#: The one-link arm of De Luca & Siciliano, "Trajectory control of a non-linear
#: one-link flexible arm", Int. J. Control 50(5), 1989, in imperial units, with
#: its own payload inertia. The imperial values other than the payload inertia
#: (0.00852 slug·ft², as cited in flexctl issue 10) are Table 1 converted back
#: and rounded (4 ft, 1 slug·ft² hub); the source paper was not available to
#: check them here, which is why only the conversion, not the source, is tested.
DE_LUCA_SICILIANO_1989_IMPERIAL = {
    "length": 4.0,               # ft
    "rho": 0.005012,             # slug/ft
    "EI": 28.60,                 # lbf·ft²
    "hub_inertia": 0.9957,       # slug·ft²
    "payload_mass": 0.003083,    # slug
    "payload_inertia": 0.00852,  # slug·ft²
}

#: :data:`DE_LUCA_SICILIANO_1989_IMPERIAL` in SI (:func:`from_imperial`):
#: L = 1.2192 m, ρ = 0.2400 kg/m, EI = 11.819 N·m², J_h = 1.3500 kg·m²,
#: m_p = 0.04499 kg, J_p = 0.011551 kg·m² (the payload's own inertia), with
#: Table 1's modal damping 0.1 (the source's damping is not used here).
DE_LUCA_SICILIANO_1989 = from_imperial(**DE_LUCA_SICILIANO_1989_IMPERIAL, damping=0.1)
