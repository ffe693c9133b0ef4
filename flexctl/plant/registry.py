"""The kinds of plant model by name: :data:`PLANT_TYPES` and :func:`plant_class`.

The names are :data:`flexctl.vocabulary.PLANT_KINDS` (the one list of them); each class says
its own name as ``cls.kind``. Any object implementing :class:`flexctl.Plant` works where a plant
is taken; the registry is for choosing a kind by name (a CLI flag, a study's table).
"""

from __future__ import annotations

from ..vocabulary import PLANT_KINDS
from .lumped import LumpedFlexLink
from .model import FlexibleLink

__all__ = ["PLANT_TYPES", "plant_class"]

#: Plant kind → class, in the order of :data:`flexctl.vocabulary.PLANT_KINDS`.
PLANT_TYPES = {cls.kind: cls for cls in (FlexibleLink, LumpedFlexLink)}
assert tuple(PLANT_TYPES) == PLANT_KINDS, (tuple(PLANT_TYPES), PLANT_KINDS)


def plant_class(kind: str) -> type:
    """The plant class registered under ``kind``.

    Parameters
    ----------
    kind : str
        One of :data:`flexctl.vocabulary.PLANT_KINDS`: ``"flexible-link"``
        (:class:`flexctl.FlexibleLink`) or ``"lumped"`` (:class:`flexctl.LumpedFlexLink`).

    Returns
    -------
    type

    Raises
    ------
    ValueError
        For an unknown name; the message lists the registered ones.
    TypeError
        If ``kind`` is not a string.

    Examples
    --------
    >>> from flexctl import plant_class
    >>> plant_class("lumped").__name__
    'LumpedFlexLink'
    """
    if not isinstance(kind, str):
        raise TypeError(f"kind must be a plant name (str), one of {list(PLANT_KINDS)}; got "
                        f"{type(kind).__name__}.")
    try:
        return PLANT_TYPES[kind]
    except KeyError:
        raise ValueError(f"unknown plant kind {kind!r}; the registered plants are "
                         f"{list(PLANT_KINDS)}.") from None
