"""Scale keys ``link_<field>_scale``: a factor on the nominal link's field, one parser.

``{"link_EI_scale": [0.5, 1, 2]}`` means ``link_EI`` = 0.5, 1 and 2 times the nominal link's
EI. :func:`flexctl.simulate_batch` (its ``params``) and :func:`flexctl.sweep` (its ``grid``)
both read such keys through :func:`resolve_scales`; nothing else turns a scale into a value.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from .._validate import show
from ..plant.model import PARAM_PREFIX
from ..plant.params import LinkParams

__all__ = ["SCALE_SUFFIX", "SCALE_KEYS", "scale_base", "resolve_scales"]

#: A key ``link_<field>_scale`` multiplies the nominal link's ``<field>`` (e.g. ``link_EI_scale``).
SCALE_SUFFIX = "_scale"
_FIELDS = tuple(LinkParams.__dataclass_fields__)
#: Every scale key: ``link_length_scale``, ``link_rho_scale``, ``link_EI_scale``, ...
SCALE_KEYS = tuple(PARAM_PREFIX + f + SCALE_SUFFIX for f in _FIELDS)
_RANGE = "a finite number in (0, inf)"


def scale_base(key) -> str | None:
    """The key a scale key scales (``"link_EI"`` for ``"link_EI_scale"``), else None.

    Any ``link_..._scale`` string counts as a scale key, an unknown field included
    (``"link_nope_scale"`` → ``"link_nope"``): :func:`resolve_scales` then names it.
    """
    if isinstance(key, str) and key.startswith(PARAM_PREFIX) and key.endswith(SCALE_SUFFIX) \
            and len(key) > len(PARAM_PREFIX) + len(SCALE_SUFFIX):
        return key[:-len(SCALE_SUFFIX)]
    return None


def resolve_scales(params: Mapping, links, what: str = "params") -> dict:
    """``params`` with each ``link_<field>_scale`` replaced by ``link_<field>`` = scale × nominal.

    Parameters
    ----------
    params : mapping
        Key → a number or a 1-D array (one value per run). Keys that are not scale keys
        (:func:`scale_base`) pass through unchanged, in their place.
    links : FlexibleLink or sequence of FlexibleLink
        The nominal link, or one per run (the field then multiplies run by run).
    what : str, optional
        How messages name the mapping: ``params['link_EI_scale']``, ``grid['link_EI_scale']``.

    Returns
    -------
    dict
        The same keys in the same order, each scale key replaced by its field's key, whose
        values (float ndarray) are the scale times the nominal field (SI units).

    Raises
    ------
    ValueError
        Naming the key: an unknown field (the accepted scale keys are listed), a scale that
        is not a finite number > 0 (0, negative, NaN, inf), a key given both as
        ``link_<field>`` and as ``link_<field>_scale`` (ambiguous: give one), or a scale of
        ``paper_link()`` (its printed matrices have no fields to scale).

    Examples
    --------
    >>> from flexctl import TABLE1, FlexibleLink
    >>> from flexctl.sim.scales import resolve_scales
    >>> resolve_scales({"kp": 5.0, "link_EI_scale": [0.5, 2.0]}, FlexibleLink(TABLE1))
    {'kp': 5.0, 'link_EI': array([ 5.91, 23.64])}
    """
    links = list(links) if isinstance(links, (list, tuple)) else [links]
    out = {}
    for key, value in params.items():
        base = scale_base(key)
        if base is None:
            out[key] = value
            continue
        field = base[len(PARAM_PREFIX):]
        if field not in _FIELDS:
            raise ValueError(f"{what}[{key!r}]: {field!r} is not a link parameter; the scale keys are "
                             f"{', '.join(SCALE_KEYS)}.")
        if base in params:
            raise ValueError(f"{what} gives both {base!r} and {key!r}: give the value or the scale "
                             "of the nominal link's value, not both.")
        if any(lk.is_printed for lk in links):
            raise ValueError(f"{what}[{key!r}]: the link is paper_link() (the printed matrices), "
                             "whose fields cannot be scaled.")
        try:
            if isinstance(value, (str, bytes)) or value is None or np.iscomplexobj(value):
                raise TypeError
            scale = np.asarray(value, dtype=float)
        except (TypeError, ValueError, OverflowError):
            raise ValueError(f"{what}[{key!r}] must be {_RANGE} or a 1-D array of them, got "
                             f"{show(value)}.") from None
        ok = np.isfinite(scale) & (scale > 0.0)
        if not np.all(ok):
            bad = float(scale[~ok].reshape(-1)[0]) if scale.ndim else float(scale)
            raise ValueError(f"{what}[{key!r}] must be {_RANGE} (a factor on the nominal link's "
                             f"{field}), got {bad!r}.")
        nominal = np.array([float(getattr(lk.params, field)) for lk in links])
        if np.any(nominal == 0.0):
            raise ValueError(f"{what}[{key!r}]: the nominal link's {field} is 0, which no scale "
                             f"changes; give {base!r} instead.")
        out[base] = scale * (nominal[0] if nominal.size == 1 else nominal)
    return out
