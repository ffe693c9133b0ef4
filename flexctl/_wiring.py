"""The error junction of the closed loops: every loop output is a block output.

python-control 0.10.2 prints an interconnect (``print(loop)``) by walking its output map over the
blocks' *outputs*; an output taken from a block *input* (``link.tau``, ``pd.theta_ref``) makes
``__str__`` raise ``IndexError``. The loop factories therefore take ``tau`` as the sum of the
controller blocks' outputs (u_r + u_f, the same sum that drives the link's input) and form
θ_d − θ in a summing junction, :func:`error_junction`.

The junction is a static ``nlsys`` rather than ``control.summing_junction`` (a ``StateSpace``):
the same sum, at 2.4 µs per output evaluation instead of 6.1 µs — it is evaluated three times per
right-hand side of an interconnect.
"""

from __future__ import annotations

from ._lazy import control as ct
from ._pickling import picklable

__all__ = ["ERROR_SUM", "error_junction"]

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
