"""Sampled-data (zero-order-hold) versions of continuous python-control systems.

python-control refuses to interconnect continuous and discrete blocks
("incompatible timebases").  :func:`sampled` turns a continuous plant into a
discrete-time system with the same signals -- a ``StateSpace`` (exact ZOH) for a
``StateSpace``, a ``NonlinearIOSystem`` (RK4 over the period) for a nonlinear
system -- so it can be wired to a digital controller such as
:func:`flexctl.fuzzy_pid`::

    ref --> [ digital controller, dt ] --u[n]--> [ sampled(plant, dt) ] --y[n]--+
       ^                                         (u held over [nT, nT+T))       |
       +------------------------------------------------------------------------+
"""

from __future__ import annotations

import math

import numpy as np

from ._guards import MAX_SUBSTEPS, check_finite_result
from ._lazy import control as ct
from ._ops import mv
from ._pickling import callback, picklable
from ._validate import check_choice, check_finite_array, check_int, check_name, check_positive
from .vocabulary import SAMPLING_METHODS

__all__ = ["sampled", "rk4_substeps", "zoh_matrices", "rk4_step", "zoh_step"]



def _check_continuous(system):
    if isinstance(system, ct.TransferFunction):
        raise TypeError("system must be a control.StateSpace or control.NonlinearIOSystem; "
                        "convert the transfer function first with control.ss(system).")
    if not isinstance(system, (ct.StateSpace, ct.NonlinearIOSystem)):
        raise TypeError("system must be a control.StateSpace or control.NonlinearIOSystem, "
                        f"got {type(system).__name__}.")
    if system.dt is None or system.dt is True or system.dt != 0:
        raise ValueError(f"system must be continuous-time (dt = 0), got dt = {system.dt!r}; "
                         "it is sampled already or has an unspecified timebase.")
    if system.nstates is None or system.ninputs is None or system.noutputs is None:
        raise ValueError("system must define its numbers of states, inputs and outputs.")


def zoh_matrices(A, B, dt):
    r"""Exact zero-order-hold discretization of :math:`\dot x = A x + B u`.

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix, 1/s.
    B : array_like, shape (n, m)
        Input matrix.
    dt : float
        Sample period, s, > 0.

    Returns
    -------
    Ad, Bd : ndarray
        :math:`A_d = e^{A T}`, :math:`B_d = \int_0^T e^{A s}\,ds\,B`.

    Notes
    -----
    ``scipy.signal.cont2discrete(..., method="zoh")``: both come from one matrix exponential,
    :math:`\exp\bigl(\begin{smallmatrix} A & B \\ 0 & 0 \end{smallmatrix} T\bigr)
    = \bigl(\begin{smallmatrix} A_d & B_d \\ 0 & I \end{smallmatrix}\bigr)`,
    which is valid for singular A (rigid-body modes) too.

    Examples
    --------
    >>> from flexctl.sampling import zoh_matrices
    >>> Ad, Bd = zoh_matrices([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], 0.1)
    >>> Bd.ravel().round(6)       # double integrator: (T^2/2, T)
    array([0.005, 0.1  ])
    """
    A = np.atleast_2d(check_finite_array("A", A))
    if A.ndim != 2 or A.shape[0] != A.shape[1] or A.size == 0:
        raise ValueError(f"A must be a non-empty square matrix, got shape {A.shape}.")
    B = check_finite_array("B", B)
    if B.size % A.shape[0] or B.size == 0 or B.ndim > 2 or (B.ndim == 2 and B.shape[0] != A.shape[0]):
        raise ValueError(f"B must have {A.shape[0]} rows (the states of A), got shape {B.shape}.")
    B = B.reshape(A.shape[0], -1)
    dt = check_positive("dt", dt)
    n, m = B.shape
    big = np.zeros((n + m, n + m))
    with np.errstate(all="ignore"):
        big[:n, :n] = A * dt
        big[:n, n:] = B * dt
    if not np.all(np.isfinite(big)) or np.abs(big).max() > 1e100:
        raise ValueError(f"dt = {dt:g} s times the entries of A, B is too large ({np.abs(big).max():.3g}) "
                         "for the matrix exponential e^(A dt): shorten dt.")
    import scipy.signal  # here: scipy.signal costs ~0.4 s to import (flexctl compare needs no ZOH)

    with np.errstate(all="ignore"):
        Ad, Bd, _, _, _ = scipy.signal.cont2discrete((A, B, np.zeros((1, n)), np.zeros((1, m))), dt,
                                                     method="zoh")
    check_finite_result(Ad, f"The zero-order-hold matrix e^(A dt) for dt = {dt:g} s", "dt (or A)")
    check_finite_result(Bd, f"The zero-order-hold input matrix for dt = {dt:g} s", "dt (or A, B)")
    return Ad, Bd


def rk4_step(f, t, x, h, k1=None, *, work=None):
    r"""One classical Runge–Kutta step of :math:`\dot x = f(t, x)` from (t, x) over h.

    Parameters
    ----------
    f : callable
        ``f(t, x)`` → ẋ, same shape as ``x``; with ``work``, ``f(t, x, out)``
        writing ẋ into ``out`` (and returning it).
    t : float
        Time, s.
    x : ndarray or list of float
        State (any shape: one system, or a batch; a list: one run in plain
        floats, ``f`` then returning a list too).
    h : float
        Step, s.
    k1 : ndarray, optional
        f(t, x) when the caller has it already (it is not evaluated again).
    work : tuple of 5 ndarrays, optional
        Preallocated buffers shaped like ``x`` (float, C-contiguous, distinct
        from ``x`` and ``k1``): the step then allocates nothing and advances
        ``x`` in place (a caller stepping many times, e.g. a batch engine).

    Returns
    -------
    ndarray
        x(t + h): :math:`x + \tfrac{h}{6}(k_1 + 2k_2 + 2k_3 + k_4)` with
        :math:`k_1 = f(t, x)`, :math:`k_2 = f(t + h/2, x + h k_1/2)`,
        :math:`k_3 = f(t + h/2, x + h k_2/2)`, :math:`k_4 = f(t + h, x + h k_3)`
        (``x`` itself with ``work``).

    Notes
    -----
    The one RK4 of flexctl: :func:`sampled` (the sampled plants),
    :func:`flexctl.simulate` (``solver="fixed-step"``) and
    :func:`flexctl.simulate_batch` step with it. With ``work`` the same
    operations run in the same order (equal values), into the buffers.
    """
    if work is not None:
        return _rk4_step_into(f, t, x, h, k1, work)
    axpy, combine = (_axpy_list, _combine_list) if type(x) is list else (_axpy, _combine)
    if k1 is None:
        k1 = f(t, x)
    k2 = f(t + 0.5 * h, axpy(x, 0.5 * h, k1))
    k3 = f(t + 0.5 * h, axpy(x, 0.5 * h, k2))
    k4 = f(t + h, axpy(x, h, k3))
    return combine(x, h / 6.0, k1, k2, k3, k4)


# the two operations of rk4_step: on arrays, and on lists of floats (one run of the plain-float
# engine, flexctl.sim.engine_scalar: no numpy per operation); the same arithmetic, in the same order
def _axpy(x, a, k):
    return x + a * k


def _combine(x, c, k1, k2, k3, k4):
    return x + c * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def _axpy_list(x, a, k):
    return [xi + a * ki for xi, ki in zip(x, k, strict=True)]


def _combine_list(x, c, k1, k2, k3, k4):
    return [a + c * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
            for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4, strict=True)]


def _rk4_step_into(f, t, x, h, k1, work):
    """:func:`rk4_step` into the buffers ``work`` = (k1, k2, k3, k4, xs); x advanced in place."""
    w1, k2, k3, k4, xs = work
    if k1 is None:
        k1 = f(t, x, w1)
    np.multiply(0.5 * h, k1, out=xs)
    xs += x
    f(t + 0.5 * h, xs, k2)
    np.multiply(0.5 * h, k2, out=xs)
    xs += x
    f(t + 0.5 * h, xs, k3)
    np.multiply(h, k3, out=xs)
    xs += x
    f(t + h, xs, k4)
    np.multiply(2.0, k2, out=xs)               # k1 + 2 k2 + 2 k3 + k4, in this order
    np.add(k1, xs, out=xs)
    np.multiply(2.0, k3, out=k2)
    xs += k2
    xs += k4
    xs *= h / 6.0
    x += xs
    return x


def zoh_step(Ad, Bd, x, u):
    """One zero-order-hold sample of a linear system, x⁺ = A_d x + B_d u.

    ``Ad`` (n, n[, *batch]), ``Bd`` (n, m[, *batch]) from :func:`zoh_matrices`;
    ``x`` (n[, *batch]), ``u`` (m[, *batch]) in the state-first convention of
    :mod:`flexctl._ops` (used by :func:`flexctl.simulate_batch` and :func:`flexctl.fit_link`;
    :func:`sampled` returns a discrete ``StateSpace`` with these matrices).
    """
    return mv(Ad, x) + mv(Bd, u)


def central_jacobian(f, x0):
    r"""Central-difference Jacobian ∂f/∂x at ``x0``: the one linearization of flexctl.

    Parameters
    ----------
    f : callable
        ``f(x)`` → ẋ, same shape as ``x``.
    x0 : array_like, shape (n,) or (n, B)
        The point; with a second axis, B points at once (state-first, as the
        batch engines' states: ``f`` is then evaluated 2n times on (n, B)
        arrays, every run perturbed together).

    Returns
    -------
    ndarray, shape (n, n) or (B, n, n)
        :math:`J_{ij} = (f_i(x + h_j e_j) - f_i(x - h_j e_j)) / (2 h_j)` with
        :math:`h_j = 10^{-6} \max(1, |x_j|)` (per run).

    Notes
    -----
    Used for every closed-loop linearization: the step bounds of
    :func:`flexctl.loops.fixed_step_bound`, :func:`flexctl.simulate`'s
    stiffness pre-check, :func:`flexctl.sampling.rk4_substeps` and
    :func:`flexctl.sim.batch.stable_step` (the batch engine's own right-hand
    side, all runs at once). Exact to rounding on a linear ``f``; on a smooth
    ``f`` the error is O(h²) of its third derivative.
    """
    x0 = np.asarray(x0, dtype=float)
    if x0.ndim == 2:
        n, nb = x0.shape
        J = np.empty((nb, n, n))
        for j in range(n):
            h = 1e-6 * np.maximum(1.0, np.abs(x0[j]))
            xp, xm = x0.copy(), x0.copy()
            xp[j] += h
            xm[j] -= h
            J[:, :, j] = ((np.asarray(f(xp), dtype=float) - np.asarray(f(xm), dtype=float))
                          / (2 * h)).T
        return J
    n = x0.size
    J = np.empty((n, n))
    for j in range(n):
        h = 1e-6 * max(1.0, abs(x0[j]))
        xp, xm = x0.copy(), x0.copy()
        xp[j] += h
        xm[j] -= h
        J[:, j] = (np.asarray(f(xp), dtype=float).reshape(-1)
                   - np.asarray(f(xm), dtype=float).reshape(-1)) / (2 * h)
    return J


def _jacobian(system, x0, u0):
    """Central-difference state Jacobian of ``system.updfcn`` at (x0, u0)."""
    params = system.params
    return central_jacobian(lambda x: system.updfcn(0.0, x, u0, params), x0)


def rk4_substeps(system, dt, *, max_phase: float = 0.1, x0=None, u0=None) -> int:
    r"""Number of RK4 substeps per sample chosen by :func:`sampled`.

    Parameters
    ----------
    system : control.StateSpace or control.NonlinearIOSystem
        Continuous-time system.
    dt : float
        Sample period, s, > 0.
    max_phase : float, optional
        Largest :math:`|\lambda| h` allowed per substep (rad), in (0, 2].
    x0, u0 : array_like, optional
        Point at which a nonlinear system is linearized (default zero).

    Returns
    -------
    int
        :math:`\max(1, \lceil \rho\,dt / \theta \rceil)` with :math:`\rho` the
        largest eigenvalue magnitude of the Jacobian :math:`\partial f/\partial x`
        at (x0, u0) and :math:`\theta` = ``max_phase``.

    Raises
    ------
    ValueError
        If that number exceeds :data:`flexctl._guards.MAX_SUBSTEPS` (10 000
        substeps per sample; the message names ``dt``), or the linearization
        is not finite.

    Notes
    -----
    The RK4 amplification factor differs from :math:`e^{\lambda h}` by about
    :math:`|\lambda h|^5/120`, i.e. at most 8.4e-8 per substep for
    :math:`\theta = 0.1`; over a simulated time :math:`t_f` the error of the
    fastest mode accumulates to at most about
    :math:`\rho\,t_f\,\theta^4/120 \approx 8\cdot 10^{-7}\,\rho\,t_f`
    (relative to its amplitude); slower modes are far more accurate.  The
    Jacobian is that of the linearization: strongly state-dependent stiffness
    may need an explicit ``substeps``.

    Examples
    --------
    >>> import control as ct
    >>> from flexctl.sampling import rk4_substeps
    >>> osc = ct.ss([[0, 1], [-400.0, -0.2]], [[0], [1]], [[1, 0]], 0)   # 20 rad/s
    >>> rk4_substeps(osc, 0.01)                                          # 20*0.01/0.1
    2
    """
    _check_continuous(system)
    dt = check_positive("dt", dt)
    max_phase = check_positive("max_phase", max_phase)
    if max_phase > 2.0:
        raise ValueError(f"max_phase must be in (0, 2] rad (RK4 stability), got {max_phase!r}.")
    if system.nstates == 0:
        return 1
    if isinstance(system, ct.StateSpace):
        A = np.asarray(system.A, dtype=float)
    else:
        xp = np.zeros(system.nstates) if x0 is None else check_finite_array("x0", x0).reshape(-1).copy()
        up = np.zeros(system.ninputs) if u0 is None else check_finite_array("u0", u0).reshape(-1)
        if xp.size != system.nstates:
            raise ValueError(f"x0 must have {system.nstates} entries (the system's states), got "
                             f"{xp.size}.")
        if up.size != system.ninputs:
            raise ValueError(f"u0 must have {system.ninputs} entries (the system's inputs), got "
                             f"{up.size}.")
        with np.errstate(all="ignore"):
            A = _jacobian(system, xp, up)
    return _substeps_for(A, dt, max_phase)


def _substeps_for(A, dt, max_phase=0.1):
    """:func:`rk4_substeps` from the Jacobian ``A`` (checked ``dt`` and ``max_phase``)."""
    if not np.all(np.isfinite(A)):
        raise ValueError("the linearization of system is not finite; pass substeps explicitly.")
    rho = float(np.max(np.abs(np.linalg.eigvals(A))))
    n = rho * dt / max_phase * (1 - 1e-12)
    if not n <= MAX_SUBSTEPS:
        raise ValueError(f"dt = {dt:g} s needs {n:.3g} RK4 substeps per sample (fastest eigenvalue "
                         f"|lambda| = {rho:.3g} 1/s, max_phase = {max_phase:g}), more than the limit of "
                         f"{MAX_SUBSTEPS:,}; shorten dt (at most {MAX_SUBSTEPS * max_phase / rho:.3g} s).")
    return max(1, math.ceil(n))


def sampled(system, dt, *, method=None, substeps=None, max_phase: float = 0.1, name=None):
    r"""Zero-order-hold sampled version of a continuous-time system.

    Parameters
    ----------
    system : control.StateSpace or control.NonlinearIOSystem
        Continuous-time (``dt == 0``) system, e.g. ``FlexibleLink.linear()`` or
        ``.nonlinear()``.
    dt : float
        Sample period T, s, > 0.
    method : {'zoh', 'rk4'}, optional
        ``'zoh'``: exact matrix-exponential discretization (StateSpace only,
        the default for it).  ``'rk4'``: fixed-step classical Runge-Kutta over
        the period with the input held (default for nonlinear systems; allowed
        for a StateSpace, e.g. to check the integrator).
    substeps : int, optional
        RK4 substeps per period, 1 to 10 000.  Default :func:`rk4_substeps`, i.e.
        enough that :math:`|\lambda|_{max} h \le` ``max_phase`` (a ``ValueError``
        naming ``dt`` if that needs more than 10 000).
    max_phase : float, optional
        See :func:`rk4_substeps` (default 0.1 rad per substep).
    name : str, optional
        Name of the new system (default ``system.name + '$sampled'``, as
        ``control.c2d`` does).

    Returns
    -------
    control.StateSpace or control.NonlinearIOSystem
        Discrete-time system (``dt``) with the same input, output and state
        names.  ``'zoh'``: a ``StateSpace`` (an all-``StateSpace`` loop built
        on it stays a ``StateSpace``).  ``'rk4'``: a ``NonlinearIOSystem``
        with the same ``params`` (passed through to the continuous callbacks
        at run time).  Its update maps x(nT) to x(nT+T) with u held at u(nT);
        its output is the continuous output function at the sample instant,
        :math:`y(nT) = h(nT, x(nT), u(nT))`, so a plant without feedthrough
        stays strictly proper (no algebraic loop with a direct-feedthrough
        controller).  Attributes ``sampling_method`` (``method``) and
        ``substeps`` (None for ``'zoh'``).  Picklable when ``system``'s
        callbacks are (every system flexctl builds).

    Notes
    -----
    *StateSpace, 'zoh':* :math:`x^+ = A_d x + B_d u` with
    :func:`zoh_matrices`, :math:`y = C x + D u` -- the same matrices as
    ``control.sample_system(system, dt, 'zoh')`` (both from
    ``scipy.signal.cont2discrete``), with the signal names kept.

    *NonlinearIOSystem, 'rk4':* N substeps :math:`h = T/N` of
    :math:`k_1 = f(t, x)`, :math:`k_2 = f(t + h/2, x + h k_1/2)`,
    :math:`k_3 = f(t + h/2, x + h k_2/2)`, :math:`k_4 = f(t + h, x + h k_3)`,
    :math:`x \leftarrow x + h(k_1 + 2k_2 + 2k_3 + k_4)/6`, calling the
    continuous ``system.updfcn(t, x, u, params)``: there is one
    implementation of the dynamics.  Local error :math:`O(h^5)`, global
    :math:`O(h^4)`; see :func:`rk4_substeps` for the default accuracy.

    Examples
    --------
    >>> import numpy as np, control as ct
    >>> from flexctl.sampling import sampled
    >>> pend = ct.nlsys(lambda t, x, u, p: [x[1], -p["g"] * np.sin(x[0]) + u[0]],
    ...                 lambda t, x, u, p: x[:1], inputs="tau", outputs="phi",
    ...                 states=["phi", "omega"], params={"g": 9.81}, name="pend")
    >>> pd = sampled(pend, 0.01)
    >>> pd.dt, pd.input_labels, pd.state_labels, pd.params
    (0.01, ['tau'], ['phi', 'omega'], {'g': 9.81})
    """
    _check_continuous(system)
    dt = check_positive("dt", dt)
    check_name("name", name, allow_none=True)
    is_ss = isinstance(system, ct.StateSpace)
    method = ("zoh" if is_ss else "rk4") if method is None else method
    check_choice("method", method, SAMPLING_METHODS)
    if method == "zoh" and not is_ss:
        raise ValueError("method 'zoh' (matrix exponential) needs a control.StateSpace; "
                         "use method='rk4' for a NonlinearIOSystem.")
    if substeps is not None:
        if method == "zoh":
            raise ValueError("substeps applies to method='rk4' only ('zoh' is exact).")
        substeps = check_int("substeps", substeps, lo=1, hi=MAX_SUBSTEPS)
    if name is None:
        name = (ct.config.defaults["iosys.sampled_system_name_prefix"] + system.name
                + ct.config.defaults["iosys.sampled_system_name_suffix"])

    if method == "zoh":
        # exact ZOH of a StateSpace: a discrete StateSpace (control.sample_system's, names kept)
        n, m = system.nstates, system.ninputs
        if n:
            Ad, Bd = zoh_matrices(system.A, system.B, dt)
        else:
            Ad, Bd = np.zeros((0, 0)), np.zeros((0, m))
        out = ct.ss(Ad, Bd, np.asarray(system.C, float), np.asarray(system.D, float), dt,
                    inputs=system.input_labels, outputs=system.output_labels,
                    states=system.state_labels, name=name)
    else:
        if is_ss:
            A, B = np.asarray(system.A, float), np.asarray(system.B, float)
            C, D = np.asarray(system.C, float), np.asarray(system.D, float)
            deriv = callback(_linear_rate, A, B)
            # strictly proper unless D is nonzero: no u dependence then
            outfcn = callback(_linear_output, C, D if np.any(D != 0) else None)
        else:
            picklable(system)        # python-control's own closures (an interconnection's)
            deriv = system.updfcn
            outfcn = system.outfcn
            if outfcn is None:
                outfcn = callback(_first_states, system.noutputs)
        n_sub = rk4_substeps(system, dt, max_phase=max_phase) if substeps is None else substeps
        out = ct.nlsys(callback(_rk4_update, deriv, n_sub, dt / n_sub), outfcn,
                       inputs=system.input_labels, outputs=system.output_labels,
                       states=system.state_labels, params=dict(getattr(system, "params", {}) or {}),
                       dt=dt, name=name)
    out.sampling_method = method
    out.substeps = None if method == "zoh" else n_sub
    return picklable(out)


def _linear_rate(A, B, t, x, u, params):
    """ẋ = A x + B u (a StateSpace sampled by RK4)."""
    return A @ x + B @ u


def _linear_output(C, D, t, x, u, params):
    """y = C x (+ D u when D is not None)."""
    return C @ x if D is None else C @ x + D @ u


def _first_states(noutputs, t, x, u, params):
    """The output of a system without ``outfcn``: its first states."""
    return x[:noutputs]


def _rk4_update(deriv, n_sub, h, t, x, u, params):
    """x(nT + T) from x(nT): ``n_sub`` RK4 substeps h of ``deriv`` with the input u held."""
    asarray = np.asarray

    def f(ti, xi):
        return asarray(deriv(ti, xi, u, params), dtype=float)

    x = asarray(x, dtype=float)
    for i in range(n_sub):
        x = rk4_step(f, t + i * h, x, h)
    return x
