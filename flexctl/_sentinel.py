"""Named sentinels with a clean ``repr`` (they show in ``help()`` and signatures)."""

from __future__ import annotations

__all__ = ["DEFAULT"]


class _Default:
    """The default of an optional block argument: "build the paper's default block".

    A plain ``object()`` shows as ``<object object at 0x…>`` in ``help(hybrid_loop)``; this one
    shows as ``DEFAULT``. There is one instance; compare with ``is``.
    """

    _instance = None

    def __new__(cls):
        if cls._instance is None:
            cls._instance = super().__new__(cls)
        return cls._instance

    def __repr__(self) -> str:
        return "DEFAULT"

    def __reduce__(self):          # pickles (process pools) to the same instance
        return (_Default, ())


#: Sentinel default of the ``pd`` / ``smc`` / ``hub`` / ``vib`` arguments of the loop factories.
DEFAULT = _Default()
