"""Progress bars of flexctl's long loops (``tqdm``), off with ``progress=False`` / ``--quiet``.

Used by :func:`flexctl.sweep` (chunks), :func:`flexctl.simulate_batch` (chunks of runs),
:func:`flexctl.tune_fuzzy` (candidates) and :func:`flexctl.compare` (batches). The
bars go to stderr, so the tables a command prints on stdout stay clean.
"""

from __future__ import annotations

import sys

__all__ = ["bar"]


class _Null:
    """A disabled bar: the tqdm methods flexctl calls, doing nothing."""

    n = 0

    def update(self, n=1):
        self.n += n

    def set_postfix_str(self, *args, **kwargs):  # noqa: D401
        pass

    def close(self):
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def bar(total: int, desc: str, enabled: bool = True, *, unit: str = "it", bar_format=None):
    """A ``tqdm`` progress bar on stderr, or a do-nothing stand-in when ``enabled`` is false.

    Parameters
    ----------
    total : int
        Number of steps.
    desc : str
        Label in front of the bar.
    enabled : bool, optional
        False: no output at all (``progress=False``, ``--quiet``).
    unit : str, optional
        Name of a step.
    bar_format : str, optional
        tqdm's ``bar_format``.
    """
    if not enabled:
        return _Null()
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, unit=unit, file=sys.stderr, leave=True, dynamic_ncols=True,
                bar_format=bar_format)
