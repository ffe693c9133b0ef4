"""A time response as plain arrays, turned into a ``control.TimeResponseData`` on demand.

:meth:`flexctl.BatchResult.trace` returns a :class:`Trace`; :func:`flexctl.compare` measures,
checks and draws its batch runs from traces, so that ``flexctl compare`` never imports
python-control (~1 s), and hands them out through a :class:`ResponseMap`, which builds each
``control.TimeResponseData`` the first time it is read. A trace has the attributes of a
``TimeResponseData`` that flexctl reads (``time``, ``outputs``/``y``, ``output_labels``), so
:func:`flexctl.step_metrics` and the figures take either.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ._lazy import control as ct

__all__ = ["Trace", "ResponseMap"]


class Trace:
    """One response on one time grid: outputs (n, T) and their names, and the input.

    Parameters
    ----------
    time : ndarray, shape (T,)
        Times, s.
    outputs : ndarray, shape (n, T)
        One row per output, in the order of ``output_labels``.
    output_labels : list of str
        Output names.
    inputs : ndarray, shape (m, T)
        One row per input.
    input_labels : list of str
        Input names.
    sysname, title : str, optional
        Passed to ``control.TimeResponseData`` by :meth:`to_response`.
    """

    __slots__ = ("time", "outputs", "output_labels", "inputs", "input_labels", "sysname", "title")

    def __init__(self, time, outputs, output_labels, inputs, input_labels, sysname=None, title=None):
        self.time = np.asarray(time)
        self.outputs = np.asarray(outputs)
        self.output_labels = list(output_labels)
        self.inputs = np.asarray(inputs)
        self.input_labels = list(input_labels)
        self.sysname = sysname
        self.title = title

    @property
    def y(self) -> np.ndarray:
        """The outputs, shape (n, T) (as ``TimeResponseData.y``)."""
        return self.outputs

    def to_response(self):
        """The same data as a ``control.TimeResponseData`` (imports python-control).

        Returns
        -------
        control.TimeResponseData
            Multi-output (``issiso=False``), no states.
        """
        return ct.TimeResponseData(self.time, self.outputs, None, self.inputs, issiso=False,
                                   output_labels=self.output_labels, input_labels=self.input_labels,
                                   sysname=self.sysname, title=self.title)

    def __repr__(self) -> str:
        return (f"Trace({self.sysname or 'response'}: {len(self.output_labels)} outputs, "
                f"{self.time.size} samples)")


class ResponseMap(Mapping):
    """A read-only mapping whose :class:`Trace` values are read as ``control.TimeResponseData``.

    Each trace is converted (:meth:`Trace.to_response`, which imports python-control) the
    first time its key is read, and the response is kept: reading a key twice gives the same
    object. Other values are returned as they are.

    Parameters
    ----------
    items : dict
        Key → :class:`Trace` or ``control.TimeResponseData``.
    """

    def __init__(self, items: dict):
        self._items = dict(items)
        self._built: dict = {}

    def __getitem__(self, key):
        if key in self._built:
            return self._built[key]
        value = self._items[key]
        if isinstance(value, Trace):
            value = self._built[key] = value.to_response()
        return value

    def __iter__(self):
        return iter(self._items)

    def __len__(self) -> int:
        return len(self._items)

    def __repr__(self) -> str:
        return f"ResponseMap({len(self)} responses: {list(self._items)!r})"

    def traces(self) -> dict:
        """The stored values, without converting them (key → :class:`Trace` or response)."""
        return dict(self._items)
