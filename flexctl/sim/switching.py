r"""The switching-aware RK4 of the PI sliding-mode laws (``solver="switching"``).

The PI laws (``"zero-offset"``, ``"paper"``, ``"paper-saturated"``,
``"no-integral"``) switch per mode i between two branches at the edge of the
boundary layer |σ_i| = 1 (:func:`flexctl.controllers.hybrid.pi_smc_torque`,
:func:`~flexctl.controllers.hybrid.pi_smc_rate`):

* inside (|σ_i| ≤ 1): ρ_i = σ_i + K_I I_i (clipped to [−1, 1] for
  ``"paper-saturated"``), İ_i = σ_i − I_i/T_w;
* outside: ρ_i = sgn σ_i, İ_i = −I_i/ε (ε = ``reset_time``, 1 ms).

The right-hand side jumps where σ_i crosses ±1 (by K_s K_I I_i in τ), so a
plain RK4 step across a crossing is first-order accurate, and the reset
decay −I/ε asks for h ≤ ε to stay stable. This integrator removes both limits.

The step
--------
One step of h from (t, X), per run of the batch:

1. **Branches frozen.** Each mode's branch b_i ∈ {−1, 0, +1} (0 inside, ±1
   outside on that side; :func:`~flexctl.controllers.hybrid.smc_branch`) is
   the one at the step start and is held through the four RK4 stages
   (``pi_smc_torque(..., branch=b)``, ``pi_smc_rate(..., branch=b)``): each
   stage sees one smooth vector field.
2. **Exact decay outside.** For a mode outside the layer, I_i does not enter τ
   (ρ_i = ±1), so its RK4 value is discarded and replaced by the exact
   I_i(t + h) = I_i(t)·exp(−h/ε)
   (:func:`~flexctl.controllers.hybrid.reset_decay`): ε does not limit h.
3. **Crossing test.** At the end, σ_i(t + h) is computed from the state;
   if its branch differs from the frozen b_i for some mode, the run crossed.
4. **Crossing located** on the Hermite cubic of σ_i over the step, built from
   σ_i and σ̇_i at both ends (σ̇ from the frozen-branch right-hand side at the
   start and at the end): the first root θ* ∈ (0, 1] of p(θ) = ℓ, with the
   crossed level ℓ = b_i for a mode that started outside (it enters the layer
   at sgn σ = b_i) and ℓ = sgn σ_i(t + h) for one that started inside; 12
   bisections of the bracket [0, 1] then 3 Newton steps (the cubic's root to
   rounding). With several crossing modes the earliest θ* counts. If the
   cubic does not bracket the level (σ starts on the level, e.g. right after
   a split) θ* = 0.
5. **Split.** That run's step is redone as a sub-step of θ*·h with the old
   branches to the crossing, the crossing mode's branch is switched there
   (inside → sgn side, outside → 0) and the remaining (1 − θ*)·h is taken by
   the same procedure from 1. At most ``max_splits`` splits per step (then
   the rest is taken with frozen branches as in 1–2: a chattering/Zeno
   guard; ``stats["capped"]`` counts them).

Runs that do not cross keep their full step (a mask: only the crossing runs
are recomputed). Between steps the branch is carried along and re-read from
σ only when |σ_i| is more than ``1e-9`` away from 1 (a run that was just
split sits on the level, where σ's rounding must not flip it back).

After the split the crossing time is corrected by ``REFINE`` Newton steps
on the sub-step's own end value (σ(t*) = ℓ to RK4 accuracy, 4 more
right-hand sides each).

Cost: 4 right-hand sides per step (the end derivative is the next step's k₁
when no run crossed), plus ~13 for a step with a crossing. With the default
step of :func:`flexctl.simulate_batch` (h = min(2.5 ms, 0.25/max|λ|)) a 10 s
run takes ~16 000 right-hand sides (8 000 at h = 5 ms) instead of 40 000 for
RK4 at h ≤ ε = 1 ms, and agrees with python-control's solve_ivp (tight rtol)
far more closely (tests/test_switching.py: θ ≤ 1e-6 rad, τ ≤ 1e-3 N·m on
random gains; the remaining error is RK4's smooth h⁴ term).

Limits: the ``"paper-saturated"`` clip of ρ inside the layer is a kink
(continuous τ, a jump in its slope), not located; a crossing entered and
left within one step (σ back on its side at the end) is not seen.
"""

from __future__ import annotations

import numpy as np

__all__ = ["hermite_crossing", "switching_rk4_step", "HYSTERESIS"]

#: Newton corrections of a located crossing time on the sub-step's end value (see the module notes).
REFINE = 1
#: Distance of |σ| from 1 within which the carried branch is kept at a step start.
HYSTERESIS = 1e-9


def _hermite(theta, y0, y1, d0, d1, h):
    t2 = theta * theta
    t3 = t2 * theta
    return ((2 * t3 - 3 * t2 + 1) * y0 + (t3 - 2 * t2 + theta) * (h * d0)
            + (3 * t2 - 2 * t3) * y1 + (t3 - t2) * (h * d1))


def _hermite_slope(theta, y0, y1, d0, d1, h):
    t2 = theta * theta
    return ((6 * t2 - 6 * theta) * y0 + (3 * t2 - 4 * theta + 1) * (h * d0)
            + (6 * theta - 6 * t2) * y1 + (3 * t2 - 2 * theta) * (h * d1))


def hermite_crossing(y0, y1, d0, d1, h, level):
    """First θ ∈ [0, 1] where the cubic Hermite interpolant of y over a step reaches ``level``.

    Parameters
    ----------
    y0, y1 : float or ndarray
        y at the step's start and end.
    d0, d1 : float or ndarray
        ẏ at the start and end [1/s].
    h : float or ndarray
        Step, s.
    level : float or ndarray
        The level crossed.

    Returns
    -------
    float or ndarray
        θ* (fraction of the step, crossing time t + θ*·h): the root of
        p(θ) = level in the bracket [0, 1] (12 bisections, then 3 Newton
        steps kept in the bracket); 0 where y0 − level and y1 − level do not
        have opposite signs (no bracket: the curve starts on the level).
    """
    y0, y1, d0, d1, h, level = np.broadcast_arrays(*(np.asarray(v, dtype=float)
                                                     for v in (y0, y1, d0, d1, h, level)))
    g0 = y0 - level
    g1 = y1 - level
    bracket = g0 * g1 < 0.0
    lo = np.zeros(g0.shape)
    hi = np.ones(g0.shape)
    up = g1 > 0.0                     # g rises through the level
    for _ in range(12):
        mid = 0.5 * (lo + hi)
        gm = _hermite(mid, y0, y1, d0, d1, h) - level
        right = (gm > 0.0) == up      # the root is left of mid
        hi = np.where(right, mid, hi)
        lo = np.where(right, lo, mid)
    th = 0.5 * (lo + hi)
    with np.errstate(all="ignore"):
        for _ in range(3):
            g = _hermite(th, y0, y1, d0, d1, h) - level
            s = _hermite_slope(th, y0, y1, d0, d1, h)
            new = th - g / s
            ok = np.isfinite(new) & (new >= lo) & (new <= hi)
            th = np.where(ok, new, th)
    th = np.where(bracket, th, 0.0)
    return th if th.ndim else float(th)


def switching_rk4_step(f, X, h, br, k1, sigma, decay, branch_of, max_splits=8, stats=None, t=0.0,
                       refine=REFINE):
    """One switching-aware RK4 step of h for a batch of runs (the scheme of this module).

    Parameters
    ----------
    f : callable
        ``f(X, br, runs, t)`` → Ẋ with the branches ``br`` (n, nb_sub) frozen, for
        the runs ``runs`` (None: all; else an index array, X and br being theirs)
        at time ``t`` (s: a float, or one per run once a split has put the runs at
        different times; for a time-varying input). The same ``runs`` object is passed
        for all calls on one set of runs (a cache key for per-run parameters).
    X : ndarray, shape (N, nb)
        State at the step start.
    h : float
        Step, s.
    br : ndarray, shape (m, nb)
        Branches at the step start (0 inside, ±1 outside), carried from the last step.
    k1 : ndarray, shape (N, nb)
        ``f(X, br, None)``.
    sigma : callable
        ``sigma(X, dX, runs, br)`` → (g, ġ), each (m, nb_sub): the switching functions
        (σ_i, and for a clipped law σ_i + K_I I_i) and their rates, with ``br`` frozen.
    decay : callable
        ``decay(X_new, X_old, br, dt, runs)``: in place, the integral rows of the
        modes outside (br ≠ 0) set to the exact decay over dt (s, float or (nb_sub,)).
    branch_of : callable
        σ → branches (:func:`flexctl.controllers.hybrid.smc_branch`).
    max_splits : int, optional
        Splits per step before the rest is taken with frozen branches.
    stats : dict, optional
        Counters updated in place: ``"rhs"`` (right-hand sides, summed over
        the runs), ``"splits"``, ``"capped"``; if it holds a list under
        ``"crossings"``, each located crossing is appended as
        (time [s], run, switching-function row) arrays.
    t : float, optional
        Time at the step start, s (passed to ``f``, and for ``stats["crossings"]``).

    Returns
    -------
    X, br, k : ndarray
        State, branches and ``f(X, br)`` at t + h (k is the next step's k₁).
    """
    from ..sampling import rk4_step

    nb = X.shape[1]
    copied = False
    runs = None                                    # the runs still stepping (None: all)
    idx = np.arange(nb)
    rem = h                                        # their remaining time (float or (na,))
    st = stats if stats is not None else {}
    for it in range(max_splits + 1):
        if runs is None:
            Xa, ba, ka = X, br, k1
        else:
            Xa, ba, ka = X[:, runs], br[:, runs], k1[:, runs]
        ta = t if runs is None else t + (h - rem)          # the runs' times
        X1 = rk4_step(lambda tt, x, ba=ba, runs=runs: f(x, ba, runs, tt), ta, Xa, rem, k1=ka)
        decay(X1, Xa, ba, rem, runs)
        kend = f(X1, ba, runs, t + h)
        st["rhs"] = st.get("rhs", 0) + 4 * Xa.shape[1]
        s1, ds1 = sigma(X1, kend, runs, ba)
        changed = carried_branch(s1, ba, branch_of) != ba        # (n, na)
        cross = changed.any(axis=0)
        any_cross = bool(cross.any())
        if it == max_splits and any_cross:
            st["capped"] = st.get("capped", 0) + int(cross.sum())
            cross[:] = False
            any_cross = False
        if runs is None and not any_cross:          # the common case: no run crossed
            return X1, br, kend
        if not copied:
            X, br, k1 = X.copy(), br.copy(), k1.copy()
            copied = True
        keep = ~cross
        done = idx[keep]
        X[:, done] = X1[:, keep]
        k1[:, done] = kend[:, keep]                # br of these runs: unchanged
        if not any_cross:
            break
        # crossing runs: the first crossing on sigma's Hermite cubic over the step
        sub = idx[cross]
        s0, ds0 = sigma(Xa[:, cross], ka[:, cross], sub, ba[:, cross])
        hc = rem if np.ndim(rem) == 0 else rem[cross]
        bc = ba[:, cross]
        s1c = s1[:, cross]
        level = np.where(bc == 0.0, np.sign(s1c), bc)
        theta = hermite_crossing(s0, s1c, ds0, ds1[:, cross], hc, level)
        theta = np.where(changed[:, cross], theta, np.inf)
        first = np.min(theta, axis=0)              # (nc,)
        which = theta == first[None, :]            # the mode(s) crossing first
        dt1 = first * hc                           # (nc,)
        Xc, kc = Xa[:, cross], ka[:, cross]
        tc = t + (h - hc)                                  # their times at the step start
        X2 = rk4_step(lambda tt, x, bc=bc, sub=sub: f(x, bc, sub, tt), tc, Xc, dt1, k1=kc)
        decay(X2, Xc, bc, dt1, sub)
        for _ in range(refine):
            # one Newton step on the sub-step's own end value: g(t*) = level to RK4 accuracy
            k2 = f(X2, bc, sub, tc + dt1)
            g2, dg2 = sigma(X2, k2, sub, bc)
            rows = np.argmax(which, axis=0)
            cols = np.arange(sub.size)
            with np.errstate(all="ignore"):
                corr = (g2[rows, cols] - level[rows, cols]) / dg2[rows, cols]
            new = dt1 - np.where(np.isfinite(corr), corr, 0.0)
            dt1 = np.clip(new, 0.0, hc)
            X2 = rk4_step(lambda tt, x, bc=bc, sub=sub: f(x, bc, sub, tt), tc, Xc, dt1, k1=kc)
            decay(X2, Xc, bc, dt1, sub)
            st["rhs"] = st.get("rhs", 0) + 4 * sub.size
        bnew = np.where(which, np.where(bc == 0.0, level, 0.0), bc)
        X[:, sub] = X2
        br[:, sub] = bnew
        k1[:, sub] = f(X2, bnew, sub, tc + dt1)
        st["rhs"] = st.get("rhs", 0) + 4 * sub.size
        st["splits"] = st.get("splits", 0) + int(sub.size)
        if "crossings" in st:
            row = np.argmax(which, axis=0)
            st["crossings"].append((t + (h - hc) + dt1, sub.copy(), row))
        runs, idx, rem = sub, sub, hc - dt1
    return X, br, k1


def carried_branch(sigma, br, branch_of):
    """Branches from σ, except within :data:`HYSTERESIS` of |σ| = 1 where ``br`` is kept."""
    fresh = branch_of(sigma)
    near = np.abs(np.abs(sigma) - 1.0) <= HYSTERESIS
    return np.where(near, br, fresh)
