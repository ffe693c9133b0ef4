"""The verdict of :func:`flexctl.compare`: the paper's claims summed up in plain words.

:func:`verdict` (``CompareResult.verdict``) is the verdict a student reads first: what was
compared, then the physically realizable result (one hub motor), then — marked "Paper's own
figures" — the reading under which the paper's hybrid numbers appear and why it is not
physically realizable. :func:`short_verdict` wraps it for ``flexctl compare`` and adds the
files line; :func:`verdict_by_reading` (``CompareResult.verdict_by_reading``, printed by
``--verbose``) keeps the counts of every reading; :func:`claims_by_reading` is the table of
those counts. Every sentence is built from the claims table and every number is read from the
metrics rows, so the text follows the results (a claim that flips changes the sentence).
:data:`TABLE_LEGENDS` are the short glossaries at the top of the Markdown tables.
"""

from __future__ import annotations

import math
import textwrap

from .._validate import show
from ..readout import num
from ..vocabulary import CLAIM_HYBRIDS, COMPARE_CONTROLLERS, PLANT_CHOICES

__all__ = ["verdict", "short_verdict", "verdict_by_reading", "claims_by_reading",
           "OWN_HYBRID_CLAIMS", "TABLE_LEGENDS", "VERDICT_WIDTH"]

#: The hybrid claims that concern the hybrid alone (the rest compare it with the fuzzy loop).
OWN_HYBRID_CLAIMS = ("settles in 2.5 s", "almost no overshoot or undershoot",
                     "zero steady-state error after about 3 s", "virtually no ripple")
#: Columns of the printed verdict (:func:`short_verdict`).
VERDICT_WIDTH = 100

_MODAL = "hybrid (paper law, modal force)"
_FUZZY = "fuzzy (PI+D)^2"
_PD = "PD only"
_PLANT_ORDER = tuple(p for p in PLANT_CHOICES if p != "both")     # consistent, paper
#: How each model of the link is named in the verdict (its plant name in the tables).
_MODEL = {"consistent": "the consistent model", "paper": "the printed model"}
#: The sliding-mode laws in plain words.
_LAW_WORDS = {
    "paper": "the paper's law taken literally",
    "paper-saturated": "the paper's law with its output clipped to ±1",
    "no-integral": "the paper's, without its integral term",
    "zero-offset": "flexctl's own leaky-integral law, not in the paper",
    "sign": "the ideal switching law",
}
#: The comparisons with the fuzzy controller in plain words.
_VERSUS_WORDS = {
    "better tracking than fuzzy (PI+D)^2": "better tracking (smaller ∫|error| dt)",
    "higher initial torque than fuzzy": "the higher initial torque",
    "lower mean torque than fuzzy": "the lower mean torque",
}

#: The glossary at the top of each Markdown table of :func:`flexctl.compare` (file name → text).
TABLE_LEGENDS = {
    "metrics": (
        "Legend. One row per plant and controller, on a step of the hub angle θ to θ_d (1 rad by\n"
        "default). plant: the model of the flexible link simulated — `consistent`, the physically\n"
        "consistent model of Table 1; `paper`, the matrices printed in the paper. actuation: `hub`,\n"
        "the link's one hub motor applies τ = u_r + u_f (physically realizable); `modal`, u_f is\n"
        "applied directly on the modal equation (the equation of the bending mode), an actuator the\n"
        "link does not have: the reading under which the paper's hybrid figures appear, NOT\n"
        "physically realizable. settling_2pct_s / settling_5pct_s: time after which θ stays within\n"
        "±2 % / ±5 % of θ_d (the settling band; — = never); settling_final_2pct_s: the same about\n"
        "θ(t_f). overshoot_pct: peak beyond θ_d, % of θ_d. steady_state_error_rad: θ_d − θ at t_f.\n"
        "iae, itae: ∫|e| dt, ∫t|e| dt of e = θ_d − θ. Torques are those of the hub motor.\n"
        "residual_vibration_mm: RMS tip deflection after residual_after_s. paper_*: the paper's value.\n"
        "band, settling_time_s: the band asked for and the settling time in it. final_angle_rad:\n"
        "θ(t_f); drifting: θ still moving at t_f (then overshoot_or_drift names the drift).\n"),
    "claims": (
        "Legend. claim: a result the paper states for its simulations (section 5, conclusions),\n"
        "checked against the simulation by the rule beside it (held: True/False). plant: the model\n"
        "of the link — `consistent`, the physically consistent model of Table 1; `paper`, the\n"
        "matrices printed in the paper. reading: how the controller is applied — `hub motor` (the\n"
        "physical link: one motor, τ = u_r + u_f) or `modal force` (u_f applied directly on the\n"
        "modal equation, the equation of the bending mode: how the paper's hybrid figures appear,\n"
        "NOT physically realizable) — and which sliding-mode law. The fuzzy stand-in is the fuzzy\n"
        "(PI+D)² controller with flexctl's scalings (T, L, K_i, K_uPI, K_uD: the paper gives none).\n"
        "band: the settling band the claim is judged at (θ within ±2 % or ±5 % of θ_d).\n"),
    "claims_by_reading": (
        "Legend. One row per plant (the model of the link: `consistent`, the physically consistent\n"
        "model of Table 1; `paper`, the matrices printed in the paper) and controller with its\n"
        "reading (`hub motor`: physically realizable, τ = u_r + u_f; `modal force`: u_f applied\n"
        "directly on the modal equation, NOT physically realizable; and the sliding-mode law).\n"
        "held / checked: the paper's claims held, of those checked. own_held / own_checked: of the\n"
        "hybrid's own claims, the four about the hybrid alone (settles in 2.5 s, almost no\n"
        "overshoot or undershoot, zero steady-state error after about 3 s, virtually no ripple; the\n"
        "others compare it with the fuzzy controller). holds / fails: the claims by name.\n"),
}


def claims_by_reading(claims: list[dict]) -> list[dict]:
    """One row per (plant, controller): how many of its claims hold, and which.

    Columns: ``plant``, ``controller``, ``reading``, ``held`` (count),
    ``checked`` (count), ``own_held`` (of the hybrid's own four claims,
    :data:`OWN_HYBRID_CLAIMS`), ``holds`` and ``fails`` (claim names, ``; ``-joined).
    """
    rows = {}
    for c in claims:
        key = (c["plant"], c["controller"])
        r = rows.setdefault(key, {"plant": c["plant"], "controller": c["controller"],
                                  "reading": c["reading"], "held": 0, "checked": 0,
                                  "own_held": 0, "own_checked": 0, "holds": [], "fails": []})
        r["checked"] += 1
        r["held"] += c["held"]
        if c["claim"] in OWN_HYBRID_CLAIMS:
            r["own_checked"] += 1
            r["own_held"] += c["held"]
        (r["holds"] if c["held"] else r["fails"]).append(c["claim"])
    for r in rows.values():
        r["holds"], r["fails"] = "; ".join(r["holds"]), "; ".join(r["fails"])
    return list(rows.values())


# --------------------------------------------------------------------------- helpers

_CLAIM_KEYS = ("plant", "controller", "reading", "claim", "held")
_ROW_KEYS = ("plant", "controller", "settling_5pct_s", "settling_2pct_s", "overshoot_pct",
             "steady_state_error_rad")


def _check_table(name: str, table, keys, what: str):
    """``table`` must be a list of dicts with ``keys``: TypeError / ValueError naming ``name``."""
    if not isinstance(table, (list, tuple)) or not all(isinstance(r, dict) for r in table):
        raise TypeError(f"{name} must be a list of dicts ({what}), got {show(table)}.")
    for r in table:
        missing = [k for k in keys if k not in r]
        if missing:
            raise ValueError(f"{name} rows need the columns {', '.join(keys)} ({what}); a row "
                             f"lacks {', '.join(missing)}: {show(r)}.")


#: Short names of the claims in the verdict (the files keep the full ones).
_SHORT = {
    "settles in 2.5 s": "2.5 s settling",
    "almost no overshoot or undershoot": "no overshoot",
    "zero steady-state error after about 3 s": "zero error by 3 s",
    "virtually no ripple": "no ripple",
    "small oscillations in the transient": "small oscillations",
    "settles in 4.7 s (also quoted 3.5 s)": "4.7 s settling",
    "0.1 steady-state error": "0.1 rad error",
}


def _short(name: str) -> str:
    return _SHORT.get(name, name)


def _ordered(plants) -> list[str]:
    plants = list(dict.fromkeys(plants))
    return sorted(plants, key=lambda p: _PLANT_ORDER.index(p) if p in _PLANT_ORDER else len(_PLANT_ORDER))


def _on(plants) -> str:
    """'on both models' / 'on the consistent model'."""
    if len(plants) == 1:
        return f"on the {plants[0]} model"
    return "on both models" if len(plants) == 2 else "on every model"


def _joined(values: list[str], unit: str) -> str:
    """One value when all are equal, else 'a / b' (models in the verdict's order), unit once."""
    if len(set(values)) == 1:
        values = values[:1]
    if all(v != "never" for v in values):
        return " / ".join(values) + unit
    return " / ".join(v if v == "never" else v + unit for v in values)


def _secs(t) -> str:
    return f"{t:.3g}" if isinstance(t, (int, float)) and math.isfinite(t) else "never"


def _motion(rows: list[dict], two_percent: bool = True) -> str:
    """How θ moved, from metrics rows (one per model): settling times, overshoot, final error."""
    if any(r.get("drifting") for r in rows):
        if all(r.get("drifting") for r in rows):
            ends = _joined([num(r["final_angle_rad"]) for r in rows], " rad")
            return f"θ drifts to {ends} and never settles"
        return "; ".join(f"{r['plant']}: {_motion([r], two_percent)}" for r in rows)
    s5 = [_secs(r["settling_5pct_s"]) for r in rows]
    s2 = [_secs(r["settling_2pct_s"]) for r in rows]
    ov = [num(max(r["overshoot_pct"], 0.0)) for r in rows]
    err = [num(r["steady_state_error_rad"], ".2g") for r in rows]
    if all(v == "never" for v in s5):
        settle = "never settles within ±5 %"
    else:
        settle = f"settles in {_joined(s5, ' s')} at ±5 %"
        if two_percent:
            settle += f" ({_joined(s2, ' s')} at ±2 %)"
    return f"{settle}, overshoot {_joined(ov, ' %')}, final error {_joined(err, ' rad')}"


def _outcome(by: dict, plants: list[str], ctrl: str, own: bool, noun: str | None = None) -> str:
    """'3 of <noun> hold (consistent; not held: no overshoot), 2 of 4 (paper; not held: …)'.

    Or '4 of <noun> hold on both models' when the models agree; ``noun`` (default the count
    checked) names what was checked, e.g. "the hybrid's 4 claims about itself".
    """
    texts = {}
    for p in plants:
        r = by[(p, ctrl)]
        k, n = (r["own_held"], r["own_checked"]) if own else (r["held"], r["checked"])
        fails = [_short(c) for c in r["fails"].split("; ")
                 if c and (not own or c in OWN_HYBRID_CLAIMS)]
        texts[p] = (k, n, f"not held: {', '.join(fails)}" if 0 < k < n else "")
    first = True

    def count(k, n):
        nonlocal first
        text = f"{k} of {noun if first and noun else n}"
        first = False
        return text

    def hold(k):
        return " holds" if k == 1 else " hold"

    if len(set(texts.values())) == 1:
        (k, n, fails), = set(texts.values())
        return f"{count(k, n)}{hold(k)} {_on(plants)}" + (f" ({fails})" if fails else "")
    parts = [f"{count(k, n)}{hold(k) if i == 0 else ''} ({'; '.join(x for x in (p, fails) if x)})"
             for i, (p, (k, n, fails)) in enumerate(texts.items())]
    return ", ".join(parts)


def _rows_of(rows, plants, ctrl) -> list[dict]:
    found = {(r["plant"], r["controller"]): r for r in rows or ()}
    return [found[(p, ctrl)] for p in plants if (p, ctrl) in found]


def _with_numbers(rows, plants, ctrl, lead: str = "; ", two_percent: bool = True) -> str:
    got = _rows_of(rows, plants, ctrl)
    return lead + _motion(got, two_percent) if got and len(got) == len(plants) else ""


def _compared(ctrls: list[str], plants: list[str], reference, tf, n_modes, params) -> str:
    """The first paragraph: what was compared, on which models, and the words the rest uses."""
    from ..controllers import registry

    fam = {c: registry.get(c).family for c in ctrls if c in registry.names()}
    names = []
    if any(f == "hybrid" for f in fam.values()):
        names.append("the paper's hybrid (a PD on the hub angle θ plus a sliding-mode vibration "
                     "damper)")
    if _FUZZY in ctrls:
        names.append("its fuzzy (PI+D)² controller")
    if _PD in ctrls:
        names.append("a PD-only baseline")
    names += [f"{c} ({registry.get(c).description})" for c, f in fam.items()
              if f not in ("hybrid", "fuzzy", "pd")]          # LQR, LQG, a user's own
    what = (", ".join(names[:-1]) + " and " + names[-1]) if len(names) > 1 else (names or ["nothing"])[0]
    modes = "one bending mode" if n_modes == 1 else f"{n_modes} bending modes"
    link = "Table 1's flexible link" if params is None else f"the flexible link of {params}"
    run = f", t_f = {tf:g} s" if tf is not None else ""
    models = {"consistent": "consistent (physically consistent)",
              "paper": "paper (the paper's printed matrices)"}
    which = [models[p] for p in plants if p in models]
    if len(which) == 2:
        on = f"two models (\"plants\"): {which[0]} and {which[1]}; a / b = consistent / paper"
    elif which:
        on = f"one model (\"plant\"): {which[0]}"
    else:
        on = "no model"
    return (f"Compared: {what}; a {num(reference)} rad step of θ{run}; {link}, {modes}, in "
            f"{on}. Claim: a result the paper states, checked by a rule (claims table); settling: θ "
            f"stays within "
            f"±5 % (or ±2 %) of {num(reference)} rad.")


# --------------------------------------------------------------------------- the verdicts

def verdict(claims: list[dict], rows: list[dict] | None = None, *, reference: float = 1.0,
            tf: float | None = None, n_modes: int = 1, params=None) -> list[str]:
    """The verdict in plain words, one paragraph per entry (``CompareResult.verdict``).

    In this order: what was compared (controllers, step, models of the link); the physically
    realizable result (one hub motor, τ = u_r + u_f): the hybrid's claims about itself under
    the best sliding-mode law and under the paper's literal law, with their settling times,
    overshoot and final error, then the fuzzy controller's claims and the comparisons with it;
    last, marked ``"Paper's own figures"``, the modal-force reading under which the paper's
    hybrid numbers appear and why it is not physically realizable.

    Parameters
    ----------
    claims : list of dict
        The claims table (:func:`flexctl.studies.comparison.check_claims`); every count and
        which claim held or not comes from it.
    rows : list of dict, optional
        The metrics table (:func:`flexctl.studies.comparison.metrics_rows`); the numbers
        (settling times [s], overshoot [%], final error and angle [rad]) come from it. Without
        it the verdict gives the counts only.
    reference : float, optional
        Step height [rad].
    tf : float, optional
        Final time [s] (not named when None).
    n_modes : int, optional
        Modes of the consistent model.
    params : str, optional
        Where the consistent model's parameters come from (None: Table 1).

    Returns
    -------
    list of str
        Paragraphs, unwrapped (:func:`short_verdict` wraps them).
    """
    _check_table("claims", claims, _CLAIM_KEYS, "the claims table, CompareResult.claims")
    if rows is not None:
        _check_table("rows", rows, _ROW_KEYS, "the metrics table, CompareResult.rows")
    summary = claims_by_reading(claims)
    by = {(r["plant"], r["controller"]): r for r in summary}
    plants = _ordered([r["plant"] for r in summary] + [r["plant"] for r in rows or ()])
    ctrls = list(dict.fromkeys([r["controller"] for r in rows or ()] + [c["controller"] for c in claims]))
    none = "No claim of the paper was checked: neither the hybrid nor the fuzzy controller was run."
    if not ctrls:
        return [none]
    out = [_compared(ctrls, plants, reference, tf, n_modes, params)]
    if not claims:
        return out + [none]

    def where(ctrl):
        return [p for p in plants if (p, ctrl) in by]

    # 1. physically realizable: the hub motor
    real = []
    hub = [c for c in CLAIM_HYBRIDS if COMPARE_CONTROLLERS[c][2] == "hub" and where(c)]
    if hub:
        best = max(hub, key=lambda c: sum(by[(p, c)]["own_held"] for p in where(c)))
        law = COMPARE_CONTROLLERS[best][1]
        n = by[(where(best)[0], best)]["own_checked"]
        real.append("Physically realizable (one hub motor: τ = u_r + u_f, PD + sliding-mode "
                    f"torque), best law {law} ({_LAW_WORDS.get(law, law)}): "
                    + _outcome(by, where(best), best, True, f"the hybrid's {n} claims about itself ("
                               + ", ".join(_short(c) for c in OWN_HYBRID_CLAIMS) + ")")
                    + f"{_with_numbers(rows, where(best), best)}.")
        literal = "hybrid (paper law)"
        if literal in hub and literal != best:
            real.append(f"The paper's literal law: {_outcome(by, where(literal), literal, own=True)}"
                        f"{_with_numbers(rows, where(literal), literal)}.")
    pd = _rows_of(rows, plants, _PD)
    if real and pd and len(pd) == len(plants) and hub:
        best_rows = _rows_of(rows, plants, best)
        if all("residual_vibration_mm" in r for r in pd + best_rows) and len(best_rows) == len(pd):
            mm = _joined([num(r["residual_vibration_mm"]) for r in pd], " mm")
            bmm = _joined([num(r["residual_vibration_mm"]) for r in best_rows], " mm")
            s5 = _joined([_secs(r["settling_5pct_s"]) for r in pd], " s")
            ov = _joined([num(max(r["overshoot_pct"], 0.0)) for r in pd], " %")
            real.append(f"PD only (no vibration damper) settles in {s5} at ±5 %, overshoot {ov}, "
                        f"but leaves {mm} of tip vibration (RMS after "
                        f"{_secs(pd[0].get('residual_after_s', math.nan))} s; {law}: {bmm}).")
    if real:
        out.append(" ".join(real))
    real = []
    if where(_FUZZY):
        fp = where(_FUZZY)
        names = [_short(c["claim"]) for c in claims if c["controller"] == _FUZZY and c["plant"] == fp[0]]
        real.append("Fuzzy (PI+D)² (hub motor; scalings chosen by flexctl, the paper gives none): "
                    + _outcome(by, fp, _FUZZY, False, f"its {len(names)} claims ({', '.join(names)})")
                    + f"{_with_numbers(rows, fp, _FUZZY, two_percent=False)}.")
        vs = [c for c in claims if c["controller"] in hub and c["claim"] in _VERSUS_WORDS]
        if vs:
            every, some, none = [], [], []
            for name in dict.fromkeys(c["claim"] for c in vs):
                got = [c["held"] for c in vs if c["claim"] == name]
                words = _VERSUS_WORDS[name]
                if all(got):
                    every.append(words)
                elif not any(got):
                    none.append(words)
                else:
                    some.append(f"{sum(got)} of {len(got)} runs {'has' if sum(got) == 1 else 'have'} "
                                f"{words}")
            laws = [COMPARE_CONTROLLERS[c][1] for c in hub if any(v["controller"] == c for v in vs)]
            each = f"each hub-motor hybrid law checked ({', '.join(laws)})"
            bits = ([f"{each} has {' and '.join(every)}"] if every else []) + some \
                + ([f"{'none of them' if every else 'none of ' + each[5:]} has {' or '.join(none)}"]
                   if none else [])
            real.append("Versus fuzzy: " + ", ".join(bits) + ".")
    if real:
        out.append(" ".join(real))
    # 2. the paper's own figures: the modal reading, marked
    mp = where(_MODAL)
    if mp:
        n = by[(mp[0], _MODAL)]["own_checked"]
        out.append("Paper's own figures (NOT physically realizable): they need u_f to act as a "
                   "force directly on the bending mode's (\"modal\") equation, an actuator the "
                   "link lacks (its only input is the hub torque). So applied, "
                   f"{_outcome(by, mp, _MODAL, True, f'the {n} claims about the hybrid itself')}"
                   f"{_with_numbers(rows, mp, _MODAL)}.")
    return out


def short_verdict(claims: list[dict], out=None, fig_formats=("png",), formats=("md", "csv"),
                  verbose: bool = False, *, rows: list[dict] | None = None,
                  reference: float = 1.0, tf: float | None = None, n_modes: int = 1, params=None,
                  width: int = VERDICT_WIDTH) -> list[str]:
    """The lines ``flexctl compare`` prints first: :func:`verdict` wrapped, then the files.

    The paragraphs of :func:`verdict` (``rows``, ``reference``, ``tf``, ``n_modes`` and
    ``params`` are passed on) wrapped to ``width`` columns (a number stays with its unit),
    continuation lines indented by two spaces; then where the files are (``out``; tables in
    ``formats``, figures in ``fig_formats``) and, unless ``verbose`` (the detail follows), that
    ``--verbose`` prints the tables.
    """
    lines = []
    for par in verdict(claims, rows, reference=reference, tf=tf, n_modes=n_modes, params=params):
        glued = (par.replace(" %", "\u00a0%").replace(" rad", "\u00a0rad").replace(" s ", "\u00a0s ")
                 .replace(" mm", "\u00a0mm"))
        lines += [ln.replace("\u00a0", " ") for ln in
                  textwrap.wrap(glued, width, subsequent_indent="  ", break_long_words=False,
                                break_on_hyphens=False)]
    where = f"Files: {out}" if out is not None else "No files written (out=None)"
    figs = "/".join(dict.fromkeys(fig_formats))
    tables = "/".join(f".{f}" for f in dict.fromkeys(formats))
    lines.append(where + f" (tables {tables}, Figs. 4–7 .{figs})" + ("." if verbose else
                                                                    "; --verbose prints the tables."))
    return lines


def _per_plant(values: dict) -> str:
    """'3 of 4 on both plants' or '3 of 4 (consistent) / 2 of 4 (paper)' from {plant: text}."""
    vals = list(values.values())
    if len(set(vals)) == 1:
        return f"{vals[0]} on {'both plants' if len(vals) > 1 else f'the {next(iter(values))} plant'}"
    return " / ".join(f"{v} ({p})" for p, v in values.items())


def verdict_by_reading(claims: list[dict]) -> list[str]:
    """The counts of every reading, one line each (``--verbose``; ``CompareResult.verdict_by_reading``).

    The hybrid under the modal-force reading, under the hub motor (per law), the comparisons
    with the fuzzy loop, and the fuzzy controller's own claims; each with its counts per plant
    ("3 of 4 (consistent) / 2 of 4 (paper)").
    """
    _check_table("claims", claims, _CLAIM_KEYS, "the claims table, CompareResult.claims")
    summary = claims_by_reading(claims)
    plants = _ordered(r["plant"] for r in summary)
    by = {(r["plant"], r["controller"]): r for r in summary}
    lines = []
    if not claims:
        return ["No claim of the paper was checked."]
    if all((p, _MODAL) in by for p in plants):
        n = by[(plants[0], _MODAL)]["own_checked"]
        lines.append("Modal force, paper law (u_f applied directly on the modal equation; NOT "
                     "physically realizable with one hub motor): the hybrid's own claims (2.5 s at "
                     "the 5 % band, no overshoot, zero error by ~3 s, no ripple) hold "
                     + _per_plant({p: f"{by[(p, _MODAL)]['own_held']} of {n}" for p in plants}) + ".")
    hub = [c for c in CLAIM_HYBRIDS if COMPARE_CONTROLLERS[c][2] == "hub"
           and all((p, c) in by for p in plants)]
    if hub:
        each = "; ".join(f"{COMPARE_CONTROLLERS[c][1]} law "
                         + _per_plant({p: f"{by[(p, c)]['own_held']} of {by[(p, c)]['own_checked']}"
                                       for p in plants}) for c in hub)
        lines.append(f"Hub motor (tau = u_r + u_f), the hybrid's own claims held, per law: {each}.")
    comp = [c for c in claims if c["controller"] in CLAIM_HYBRIDS and c["claim"] in _VERSUS_WORDS]
    if comp:
        parts = []
        for name in dict.fromkeys(c["claim"] for c in comp):
            got = [c["held"] for c in comp if c["claim"] == name]
            k = sum(got)
            parts.append(f"{name}: held in {'all' if k == len(got) else ('none' if k == 0 else k)} "
                         f"of {len(got)}")
        lines.append("Against the fuzzy controller (every hybrid reading on every plant): "
                     + "; ".join(parts) + ".")
    if all((p, _FUZZY) in by for p in plants):
        n = by[(plants[0], _FUZZY)]["checked"]
        lines.append("Fuzzy (PI+D)^2 with flexctl's scalings (T, L, K_i, K_uPI, K_uD chosen at the "
                     "hybrid's peak torque; the paper gives none): its claims (small oscillations, "
                     "4.7 s, 0.1 rad error) hold "
                     + _per_plant({p: f"{by[(p, _FUZZY)]['held']} of {n}" for p in plants}) + ".")
    return lines
