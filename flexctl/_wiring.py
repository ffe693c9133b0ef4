"""The wiring helpers of the closed loops: the error junction and the connection table.

Every loop output is a block output. python-control 0.10.2 prints an interconnect
(``print(loop)``) by walking its output map over the blocks' *outputs*; an output taken from a
block *input* (``link.tau``, ``pd.theta_ref``) makes ``__str__`` raise ``IndexError``. The loop
factories therefore take ``tau`` as the sum of the controller blocks' outputs (u_r + u_f, the
same sum that drives the link's input) and form θ_d − θ in a summing junction,
:func:`error_junction`, whose output ``theta_error`` any controller block may also read.

The junction is a static ``nlsys`` rather than ``control.summing_junction`` (a ``StateSpace``):
the same sum, at 2.4 µs per output evaluation instead of 6.1 µs — it is evaluated three times per
right-hand side of an interconnect.

The loops are wired with explicit connections (``link.tau <- pd.u_r + smc.u_f``): the name-based
alternative needs a junction block forming ``tau`` in front of the link, one more pass of
python-control's output propagation per right-hand side (1.33x the run time of a hybrid
loop, measured). python-control's ``connection_table`` reads signal *names* only and warns on
explicit connections, so each loop gets :class:`ConnectionTable` as its ``connection_table``:
the same table (signal | source | destination), read from the interconnect's connection,
input and output maps, with the blocks named.
"""

from __future__ import annotations

from ._lazy import control as ct
from ._pickling import picklable

__all__ = ["ERROR_SUM", "error_junction", "connection_table", "ConnectionTable",
           "name_connections"]

#: Name of the block forming θ_d − θ.
ERROR_SUM = "error_sum"


def _difference(t, x, u, params):
    return u[0:1] - u[1:2]


def error_junction(dt=0, name=ERROR_SUM, *, linear=False) -> ct.NonlinearIOSystem:
    """Summing junction θ_d − θ, rad: inputs ``theta_ref``, ``theta``; output ``theta_error``.

    Parameters
    ----------
    dt : float, optional
        Timebase (0: continuous; the sample period of a discrete loop, s).
    name : str, optional
        Block name.
    linear : bool, optional
        Return ``control.summing_junction`` (a ``StateSpace``), so that a loop of ``StateSpace``
        blocks stays a ``StateSpace`` (poles, zeros, Bode).

    Returns
    -------
    control.NonlinearIOSystem or control.StateSpace
        Static (no states), linear: ``control.linearize`` gives D = [1, −1].
    """
    if linear:
        return picklable(ct.summing_junction(inputs=["theta_ref", "-theta"], output="theta_error",
                                             dt=dt, name=name))
    return picklable(ct.nlsys(None, _difference, inputs=["theta_ref", "theta"],
                              outputs=["theta_error"], params={}, dt=dt, name=name))


def _gain_prefix(gain):
    return "" if gain == 1 else "-" if gain == -1 else f"{gain:g}*"


def _table_rows(sys, show_names):
    """(signal, source, [destinations]) of an interconnect, from its connect/input/output maps."""
    blocks = sys.syslist
    label = [b.name if show_names else f"system {i}" for i, b in enumerate(blocks)]
    ins = [(i, s) for i, b in enumerate(blocks) for s in b.input_labels]     # block inputs, in order
    outs = [(i, s) for i, b in enumerate(blocks) for s in b.output_labels]
    n_out = len(outs)

    def dests(signal, column_in, column_out):
        found = []
        for k, (i, s) in enumerate(ins):
            gain = column_in[k] if column_in is not None else 0.0
            if gain:
                found.append(_gain_prefix(gain) + (label[i] if s == signal else f"{label[i]}.{s}"))
        for j, name in enumerate(sys.output_labels):
            gain = column_out[j] if column_out is not None else 0.0
            if gain:
                found.append(_gain_prefix(gain) + ("output" if name == signal else f"output.{name}"))
        return found

    rows = []
    for j, name in enumerate(sys.input_labels):
        rows.append((name, "input", dests(name, sys.input_map[:, j], None)))
    for g, (i, s) in enumerate(outs):
        rows.append((s, label[i], dests(s, sys.connect_map[:, g], sys.output_map[:, g])))
    for k, (i, s) in enumerate(ins):
        fed = sys.connect_map[k].any() or sys.input_map[k].any()
        read = sys.output_map[:, n_out + k]
        if not fed:
            rows.append((s, "none (0)", [label[i]] + dests(s, None, read)))
        elif read.any():
            rows.append((s, f"{label[i]} input", dests(s, None, read)))
    return rows


def connection_table(sys, show_names=True, column_width=32):
    """Print the table of connections of an interconnected system, explicit or implicit.

    python-control's ``InterconnectedSystem.connection_table`` lists signals by *name*, which
    is right only for implicitly (name-) connected systems; this one reads the connection
    maps, so it is right for explicit connections too (``link.tau <- pd.u_r + smc.u_f``).

    Parameters
    ----------
    sys : control.InterconnectedSystem
        Any interconnect (e.g. a loop of :mod:`flexctl.loops`).
    show_names : bool, optional
        Name the blocks (default True); False prints ``system i`` as python-control does.
    column_width : int, optional
        Least width of the source column, characters (longer entries are not cut).

    Notes
    -----
    One row per signal source: each loop input (source ``input``), then each block output
    (source: the block), then any block input left unconnected (source ``none (0)``). The
    destinations are the blocks whose input it feeds, written ``block`` when the input has the
    signal's name, ``block.input`` when not, with its gain when not 1 (``-error_sum.theta``
    for a junction's minus sign), and ``output`` / ``output.name`` for the loop's outputs.
    """
    rows = _table_rows(sys, bool(show_names))
    w0 = max([10] + [len(r[0]) + 1 for r in rows])
    w1 = max([int(column_width)] + [len(r[1]) + 3 for r in rows])
    print("signal".ljust(w0) + "| source".ljust(w1) + "| destination")
    print("-" * (w0 + 2 * w1))
    for signal, source, to in rows:
        print(signal.ljust(w0) + ("| " + source).ljust(w1) + "| " + ", ".join(to))


class ConnectionTable:
    """``loop.connection_table``: :func:`connection_table` of the loop, blocks named.

    Called as python-control's method, ``loop.connection_table(show_names=True,
    column_width=32)``; ``control.connection_table(loop)`` calls it too (with python-control's
    default ``show_names=False``: ``system i``).
    """

    def __init__(self, sys):
        self.sys = sys

    def __call__(self, show_names=True, column_width=32):
        connection_table(self.sys, show_names, column_width)

    def __repr__(self):
        return f"<connection_table of {self.sys.name!r}>"


def name_connections(loop):
    """Install :class:`ConnectionTable` as ``loop.connection_table``; returns ``loop``."""
    loop.connection_table = ConnectionTable(loop)
    return loop
