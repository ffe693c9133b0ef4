"""How flexctl writes numbers and results in words: no ``-0``, plurals, drift versus overshoot.

- :func:`num` formats a number the way every table and message does, never as ``-0`` (a
  negative zero, or a tiny negative value rounded to zero, prints as ``0``);
- :func:`plural` writes "1 sign change", "2 sign changes";
- :func:`drift` tells a response still moving at the final time (the paper's literal law
  creeping towards its offset) from one that has come to rest, so that a drift is reported as
  such and not as an overshoot (:func:`overshoot_text`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["num", "plural", "Drift", "drift", "overshoot_text", "DRIFT_WINDOW", "DRIFT_RULE",
           "repr_step_metrics", "repr_compare", "repr_sweep", "repr_batch", "repr_fuzzy_preset",
           "repr_fuzzy_gains"]

#: Fraction of the run, at its end, over which :func:`drift` measures the motion.
DRIFT_WINDOW = 0.2
#: The drift rule, in words (quoted in the claims table).
DRIFT_RULE = ("drifting: theta moves by more than the settling band (2 % of theta_d) over the "
              "last 20 % of the run; an 'overshoot' whose peak lies in that window is a drift")


def num(value, spec: str = ".3g") -> str:
    """``format(value, spec)`` without a negative zero (``-0``, ``-0.00``, ``-0e+00`` → ``0…``).

    Parameters
    ----------
    value : float or int
        The number (NaN and inf are formatted as ``format`` does).
    spec : str, optional
        A format spec (default 3 significant digits).

    Examples
    --------
    >>> num(-0.0), num(-1e-9, ".2f"), num(-0.25, ".2f")
    ('0', '0.00', '-0.25')
    """
    text = format(value, spec)
    if text.startswith("-"):
        try:
            if float(text) == 0.0:
                return ("+" if "+" in spec else "") + text[1:]
        except ValueError:
            pass
    return text


def plural(n: int, word: str, many: str | None = None) -> str:
    """``"1 sign change"``, ``"2 sign changes"`` (``many``: an irregular plural).

    Examples
    --------
    >>> plural(1, "sign change"), plural(3, "run"), plural(0, "mode")
    ('1 sign change', '3 runs', '0 modes')
    """
    n = int(n)
    return f"{n} {word if n == 1 else (many or word + 's')}"


@dataclass(frozen=True)
class Drift:
    """Whether a step response is still moving at its final time (:func:`drift`).

    Attributes
    ----------
    drifting : bool
        θ moved by more than ``band``·|θ_d| over the final window.
    final_value : float
        θ(t_f), rad.
    change : float
        θ(t_f) − θ(t_f − window), rad.
    window : float
        Length of the final window, s.
    peak_in_window : bool
        The largest excursion of θ·sgn(θ_d) lies in the final window (it was still rising to
        it: what ``overshoot`` measures is then a drift).
    """

    drifting: bool
    final_value: float
    change: float
    window: float
    peak_in_window: bool

    @property
    def drift_not_overshoot(self) -> bool:
        """True when the 'overshoot' of the response is a drift (drifting, peak at the end)."""
        return self.drifting and self.peak_in_window


def drift(t, theta, reference=1.0, band=0.02, window=DRIFT_WINDOW) -> Drift:
    """Is a step response still moving at t_f? (:data:`DRIFT_RULE`)

    Parameters
    ----------
    t : array_like, shape (T,)
        Times, s (increasing).
    theta : array_like, shape (T,)
        Hub angle θ, rad.
    reference : float, optional
        Step height θ_d, rad (non-zero).
    band : float, optional
        Settling band, a fraction of |θ_d| (default 2 %).
    window : float, optional
        Final window as a fraction of the run (default 20 %).

    Returns
    -------
    Drift
    """
    t = np.asarray(t, dtype=float).reshape(-1)
    th = np.asarray(theta, dtype=float).reshape(-1)
    span = float(t[-1] - t[0])
    start = t[-1] - window * span
    k0 = int(np.searchsorted(t, start, side="left"))
    k0 = min(k0, t.size - 2)
    change = float(th[-1] - th[k0])
    moving = abs(change) > band * abs(float(reference))
    y = th * (1.0 if reference > 0 else -1.0)
    peak_in = int(np.argmax(y)) >= k0
    return Drift(bool(moving), float(th[-1]), change, float(t[-1] - t[k0]), bool(peak_in))


def overshoot_text(overshoot: float, undershoot: float | None, d: Drift | None = None) -> str:
    """``"overshoot 2.08 %, undershoot 0 %"``, or the drift in words when it is one.

    Parameters
    ----------
    overshoot, undershoot : float
        Percent of |θ_d| (:class:`flexctl.StepMetrics`); undershoot None: not written.
    d : Drift, optional
        From :func:`drift`.

    Examples
    --------
    >>> overshoot_text(126.0, 0.0, Drift(True, 2.2557, 0.0857, 2.0, True))
    'drifts to 2.26 rad (not settled: +0.0857 rad over the last 2 s), undershoot 0 %'
    """
    def pct(v):
        return f"{num(max(v, 0.0))} %"

    tail = "" if undershoot is None else f", undershoot {pct(undershoot)}"
    if d is not None and d.drift_not_overshoot:
        return (f"drifts to {num(d.final_value)} rad (not settled: {d.change:+.3g} rad over the "
                f"last {num(d.window)} s){tail}")
    text = f"overshoot {pct(overshoot)}{tail}"
    if d is not None and d.drifting:
        text += f" (not settled: {d.change:+.3g} rad over the last {num(d.window)} s)"
    return text


# --------------------------------------------------------------------------
# Short representations of the result and spec objects (their __repr__)
# --------------------------------------------------------------------------
def _secs(v) -> str:
    return f"{num(v)} s" if np.isfinite(v) else "never"


def repr_step_metrics(m) -> str:
    """``StepMetrics(settling 3.18 s at 2 % (1.97 s at 5 %), overshoot 2.08 %, …)``."""
    parts = [f"settling {_secs(m.settling_time_2pct)} at 2 % ({_secs(m.settling_time_5pct)} at 5 %)",
             f"overshoot {num(max(m.overshoot, 0.0))} %",
             f"error {num(m.steady_state_error)} rad at {num(m.final_time)} s",
             f"IAE {num(m.iae)} rad s"]
    if np.isfinite(m.peak_torque):
        parts.append(f"peak/mean |tau| {num(m.peak_torque)}/{num(m.mean_torque)} N m")
    if np.isfinite(m.residual_vibration):
        parts.append(f"residual {num(1e3 * m.residual_vibration)} mm after {num(m.residual_after)} s")
    return "StepMetrics(" + ", ".join(parts) + ")"


def repr_compare(res) -> str:
    """``CompareResult(16 responses: 8 controllers on consistent, paper; 46 claims, 24 held; …)``."""
    plants = list(dict.fromkeys(p for p, _ in res.responses))
    ctrls = list(dict.fromkeys(c for _, c in res.responses))
    held = sum(bool(c["held"]) for c in res.claims)
    total = res.timings.get("total")
    return (f"CompareResult({plural(len(res.responses), 'response')}: "
            f"{plural(len(ctrls), 'controller')} on {', '.join(plants) or 'no plant'}; "
            f"{plural(len(res.claims), 'claim')}, {held} held; "
            f"{plural(len(res.figures), 'figure')}; {plural(len(res.files), 'file')}"
            + (f"; {num(total)} s" if total is not None else "") + ")")


def repr_sweep(res) -> str:
    """``SweepResult(12 runs: 4 points x 3 controllers (hybrid, fuzzy, pd), grid over …)``."""
    runs = int(len(res.table.get("controller", ())))
    points = next((int(np.size(v)) for v in res.points.values()), 0)
    design = "Monte Carlo" if res.info.get("monte_carlo") else "grid"
    div = int(np.sum(np.asarray(res.table.get("diverged", []), dtype=bool)))
    return (f"SweepResult({plural(runs, 'run')}: {plural(points, 'point')} x "
            f"{plural(len(res.controllers), 'controller')} ({', '.join(res.controllers)}), "
            f"{design} over {', '.join(res.points)}; {div} diverged; "
            f"{plural(len(res.files), 'file')}; {num(res.wall_time)} s)")


def repr_batch(res) -> str:
    """``BatchResult(hybrid, law zero-offset, nonlinear: 4 runs x 2001 samples to 10 s, …)``."""
    law = res.law if isinstance(res.law, (str, type(None))) else ", ".join(dict.fromkeys(res.law))
    t = np.asarray(res.time)
    return (f"BatchResult({res.loop}" + (f", law {law}" if law else "") + f", {res.plant}: "
            f"{plural(len(res), 'run')} x {plural(t.size, 'sample')} to {num(t[-1])} s, "
            f"{int(np.sum(res.diverged))} diverged; outputs {', '.join(res.outputs) or 'none'})")


def repr_fuzzy_gains(g) -> str:
    """``hub: K_p 4000, K_i 4000, K_d 800, K_uPI 2.5e-05, K_uD 0.06249, L 5e+05`` (4 digits)."""
    fields = [("K_p", g.kp), ("K_i", g.ki), ("K_d", g.kd), ("K_uPI", g.kupi), ("K_uD", g.kud),
              ("L", g.L), ("L_d", g.L_d)]
    text = ", ".join(f"{k} {num(v, '.4g')}" for k, v in fields)
    if getattr(g, "u_max", None) is not None:
        text += f", u_max {num(g.u_max)} N m"
    return text


def repr_fuzzy_preset(p) -> str:
    """``FuzzyPreset(hub: …; vib: …; T = 1 ms; tune_fuzzy() on …)`` without float noise."""
    dt = getattr(p.hub, "dt", None)
    note = f"; {p.note}" if getattr(p, "note", "") else ""
    return (f"FuzzyPreset(hub: {repr_fuzzy_gains(p.hub)}; vib: {repr_fuzzy_gains(p.vib)}"
            + (f"; T = {num(1e3 * dt)} ms" if dt else "") + f"{note})")
