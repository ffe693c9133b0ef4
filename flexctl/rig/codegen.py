r"""Export the sampled controllers as portable C99 for a real controller board.

:func:`export_c` writes the digital controller that :func:`flexctl.sampled_hybrid_loop` (each
sliding-mode law, or PD only) or :func:`flexctl.fuzzy_loop` (fuzzy (PI+D)²) runs in Python as
one header and one source file:

- a measurement struct (what the board reads each period), a state struct, ``init`` and
  ``step(state, measurements) -> torque`` (N m, to hold until the next call);
- no dynamic memory, no libm beyond ``fabs`` (``fabsf`` in the float build), no globals but
  ``static const`` gains;
- doubles, or floats with ``-D<PREFIX>_USE_FLOAT=1`` (or ``precision="float"``), for small boards;
- the gains baked in, with a comment naming the design they came from.

The C code is a transcription of the Python law functions, operation for operation and in
the same order — :func:`flexctl.controllers.hybrid.augmented_pd_torque`,
:func:`~flexctl.controllers.hybrid.smc_surface`, :func:`~flexctl.controllers.hybrid.pi_smc_torque`,
:func:`~flexctl.controllers.hybrid.pi_smc_rate`, the model's
:func:`~flexctl.plant.model.rigid_inertia` and :func:`~flexctl.plant.model.hub_coriolis`, the RK4 step of
:func:`flexctl.sampling.rk4_step` that the sampled sliding mode integrates its integral with,
and :func:`flexctl.controllers.fuzzy_pid.fuzzy_pid_step` with the closed form
:func:`flexctl.controllers.fuzzy.fuzzy_block` — so that in double precision the exported controller
reproduces the Python sampled controller to rounding (the tests require 1e-12 N m over a 10 s
closed-loop step). The sliding-mode laws are dispatched through one table, :data:`C_LAWS`.

:class:`CController` compiles the files with the system C compiler and loads them with
``ctypes``; :func:`run_closed_loop` runs any sampled controller — the loop's own Python blocks or
a :class:`CController` — step by step against the loop's sampled plant.
"""

from __future__ import annotations

import ctypes
import dataclasses
import math
import os
import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import control as ct
import numpy as np

from .._validate import check_choice, check_positive, check_real
from ..controllers.fuzzy_pid import FuzzyPidSpec
from ..controllers.hybrid import PdSpec, SmcSpec
from ..controllers.presets import FuzzyBlockGains
from ..loops import _controller_substeps, spec_of
from ..vocabulary import PRECISIONS

__all__ = [
    "export_c",
    "ExportedC",
    "HybridSpec",
    "FuzzySpec",
    "controller_spec",
    "C_LAWS",
    "PRECISIONS",
    "CFLAGS",
    "find_c_compiler",
    "CController",
    "run_closed_loop",
    "ClosedLoopRun",
]

#: Flags the tests compile the exported files with (plus -O2 -fPIC -shared for ctypes).
CFLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic")


class _CLaw(NamedTuple):
    """How one sliding-mode law is written in C (one row of :data:`C_LAWS`)."""

    rho: str         #: C expression of ρ from sigma and integral ({R} is the literal macro)
    integral: bool   #: the law keeps an integral state I_i
    leak: str        #: "washout" (1/T_w) or "none" (0) in İ = σ − leak·I inside the layer
    note: str        #: one line for the header comment


#: The sliding-mode laws the exporter knows: law → (ρ in C, integral state, leak, note).
#: ``"zero-offset"``, ``"paper"``, ``"sign"`` mirror :func:`flexctl.controllers.hybrid.pi_smc_torque`;
#: ``"paper-saturated"`` is the paper law with ρ clipped to [−1, 1] and ``"no-integral"`` the
#: PI law with K_I = 0 (ρ = sat σ), ready for the laws of the same names in ``pi_smc``.
C_LAWS = {
    "zero-offset": _CLaw("fabs_(sigma) > {R}(1.0) ? sign_(sigma) : sigma + KI * integral", True,
                         "washout", "PI sliding mode with a washout (leaky) integral"),
    "paper": _CLaw("fabs_(sigma) > {R}(1.0) ? sign_(sigma) : sigma + KI * integral", True, "none",
                   "the paper's literal PI sliding mode (eq. 30, integral reset outside the layer)"),
    "sign": _CLaw("sign_(sigma)", False, "none", "the ideal discontinuous law -Ks sgn(S) (eq. 28)"),
    "paper-saturated": _CLaw("clip_(fabs_(sigma) > {R}(1.0) ? sign_(sigma) : sigma + KI * integral, "
                             "-{R}(1.0), {R}(1.0))", True, "none",
                             "the paper's PI sliding mode with rho clipped to [-1, 1]"),
    "no-integral": _CLaw("fabs_(sigma) > {R}(1.0) ? sign_(sigma) : sigma", False, "none",
                         "the saturated proportional law (PI law with K_I = 0)"),
}

_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_C_KEYWORDS = {"auto", "break", "case", "char", "const", "continue", "default", "do", "double",
               "else", "enum", "extern", "float", "for", "goto", "if", "inline", "int", "long",
               "register", "restrict", "return", "short", "signed", "sizeof", "static", "struct",
               "switch", "typedef", "union", "unsigned", "void", "volatile", "while", "_Bool",
               "_Complex", "_Imaginary"}


# ==========================================================================
# Controller specifications (what the C code needs, read from the Python blocks)
# ==========================================================================
@dataclass(frozen=True)
class HybridSpec:
    """Everything the C hybrid controller needs, as the Python sampled blocks use it.

    Attributes
    ----------
    dt : float
        Sample period T, s.
    n_modes : int
        Modes n the controller reads (δ_i, δ̇_i).
    kp, kd : float
        Augmented PD gains K_P [1/s²], K_D [1/s].
    nonlinear : bool
        M_r(δ) = m00 + δᵀGδ and the Coriolis term 2θ̇δᵀGδ̇ (True) or the constant m00.
    reference_derivatives : bool
        The PD reads θ̇_d, θ̈_d too.
    m00 : float
        M_θθ(0), kg m².
    G : tuple of tuple of float
        The n×n centrifugal matrix of the controller's model.
    law : str or None
        Sliding-mode law (a key of :data:`C_LAWS`); None: PD only.
    lam, phi, ki, ks : float
        λ [1/s], Φ, K_I [1/s], K_s [N m] (unused ones are 0).
    leak : float
        1/T_w of the integral, 1/s (0 without washout).
    reset_time : float
        ε, s, of the integral reset (0 without integral).
    coupling_sign : tuple of float
        s_i = ±1 per mode.
    substeps : int
        RK4 substeps of the integral per period (as :func:`flexctl.sampled_hybrid_loop`).
    design : str
        Where the gains come from (written into the files).
    """

    dt: float
    n_modes: int
    kp: float
    kd: float
    nonlinear: bool
    reference_derivatives: bool
    m00: float
    G: tuple
    law: str | None
    lam: float = 0.0
    phi: float = 1.0
    ki: float = 0.0
    ks: float = 0.0
    leak: float = 0.0
    reset_time: float = 0.0
    coupling_sign: tuple = ()
    substeps: int = 1
    design: str = ""

    kind = "hybrid"

    def __post_init__(self):
        check_positive("dt", self.dt)
        if self.law is not None:
            check_choice("law", self.law, tuple(C_LAWS))


@dataclass(frozen=True)
class FuzzySpec:
    """Everything the C fuzzy (PI+D)² controller needs.

    Attributes
    ----------
    dt : float
        Sample period T, s.
    hub : FuzzyBlockGains
        Block on the hub angle (reference θ_d, measured θ), at ``dt``.
    vib : FuzzyBlockGains or None
        Block on the tip deflection (reference 0, measured w_tip), at ``dt``; None: hub only.
    vib_sign : float
        s in τ = u_r + s·u_vib (:func:`flexctl.vibration_sign`).
    design : str
        Where the gains come from.
    """

    dt: float
    hub: FuzzyBlockGains
    vib: FuzzyBlockGains | None
    vib_sign: float
    design: str = ""

    kind = "fuzzy"

    def __post_init__(self):
        check_positive("dt", self.dt)
        if self.vib_sign not in (1.0, -1.0):
            raise ValueError(f"vib_sign must be +1 or -1, got {self.vib_sign!r}.")


def _describe_link(link) -> str:
    if link.is_printed:
        return "paper_link() (the paper's printed matrices)"
    p = link.params
    vals = ", ".join(f"{k}={v:.6g}" for k, v in p.as_dict().items())
    return (f"FlexibleLink(LinkParams({vals}), n_modes={link.n_modes}, shapes={link.shapes!r}, "
            f"payload={link.payload!r})")


def _hybrid_from_blocks(pd, smc, dt, substeps=None, design=None) -> HybridSpec:
    pds = getattr(pd, "spec", None)
    if not isinstance(pds, PdSpec):
        raise TypeError("the rigid controller must be made by flexctl.augmented_pd (it carries no "
                        "PdSpec as .spec).")
    link = pds.link
    refd = "theta_ref_dot" in pd.input_labels
    G = tuple(tuple(float(v) for v in row) for row in np.asarray(link.centrifugal_matrix()))
    common = dict(dt=float(dt), n_modes=int(link.n_modes), kp=float(pds.kp), kd=float(pds.kd),
                  nonlinear=bool(pds.nonlinear), reference_derivatives=refd,
                  m00=float(link.rigid_inertia(None)), G=G)
    what = (f"augmented_pd(kp={pds.kp:g}, kd={pds.kd:g}, nonlinear={bool(pds.nonlinear)}) on "
            f"{_describe_link(link)}")
    if smc is None:
        return HybridSpec(law=None, design=design or f"PD only: {what}", **common)
    ss = getattr(smc, "spec", None)
    if not isinstance(ss, SmcSpec):
        raise TypeError("the flexible controller must be made by flexctl.pi_smc (it carries no "
                        "SmcSpec as .spec).")
    law = ss.law
    if law not in C_LAWS:
        raise ValueError(f"law {law!r} has no C transcription; export_c knows {tuple(C_LAWS)}.")
    row = C_LAWS[law]
    n = int(link.n_modes)
    signs = tuple(float(s) for s in ss.coupling_sign)
    if len(smc.input_labels) != 2 * n:
        raise ValueError(f"smc reads {len(smc.input_labels)} signals, pd's link has {n} modes.")
    leak = ss.leak if row.leak == "washout" else 0.0
    if substeps is None:
        substeps = _controller_substeps(smc, dt) if row.integral else 1
    gains = (f"pi_smc(lam={ss.lam:g}, phi={ss.phi:g}, ki={ss.ki:g}, ks={ss.ks:g}, law={law!r}"
             + (f", washout={ss.washout:g}" if leak else "")
             + (f", reset_time={ss.reset_time:g}" if ss.has_integral else "")
             + f", coupling_sign={list(int(s) for s in signs)})")
    return HybridSpec(law=law, lam=float(ss.lam), phi=float(ss.phi), ki=float(ss.effective_ki),
                      ks=float(ss.ks), leak=float(leak),
                      reset_time=float(ss.reset_time) if row.integral else 0.0,
                      coupling_sign=signs, substeps=int(substeps),
                      design=design or f"hybrid: {what} + {gains}", **common)


def _gains_of_block(block, dt, role) -> FuzzyBlockGains:
    g = getattr(block, "spec", None)
    if not isinstance(g, FuzzyPidSpec):
        raise TypeError(f"{role} must be made by flexctl.fuzzy_pid (it carries no FuzzyPidSpec as "
                        ".spec).")
    return FuzzyBlockGains(kp=g.kp, ki=g.ki, kd=g.kd, kupi=g.kupi, kud=g.kud, L=g.L, L_d=g.L_d,
                           u_max=g.u_max, dt=float(dt))


def controller_spec(loop_or_spec, dt=None, *, design=None):
    """The :class:`HybridSpec` or :class:`FuzzySpec` of a loop (or a spec, checked).

    Parameters
    ----------
    loop_or_spec : loop or spec
        :func:`flexctl.sampled_hybrid_loop` (its period is the C period),
        :func:`flexctl.hybrid_loop` (continuous: the controller is sampled at ``dt`` as
        ``sampled_hybrid_loop`` would), :func:`flexctl.fuzzy_loop`, or a spec.
    dt : float, optional
        Sample period, s; required for a continuous loop, else it must equal the loop's.
    design : str, optional
        Replaces the generated description of the design.
    """
    if isinstance(loop_or_spec, (HybridSpec, FuzzySpec)):
        spec = loop_or_spec
        if dt is not None and not math.isclose(check_positive("dt", dt), spec.dt, rel_tol=1e-12):
            raise ValueError(f"dt = {dt!r} s differs from the spec's dt = {spec.dt!r} s.")
        if design is not None:
            spec = dataclasses.replace(spec, design=str(design))
        return spec
    if not isinstance(loop_or_spec, ct.InputOutputSystem):
        raise TypeError("loop_or_spec must be a loop made by flexctl.sampled_hybrid_loop, "
                        "flexctl.hybrid_loop or flexctl.fuzzy_loop, or a HybridSpec/FuzzySpec; got "
                        f"{type(loop_or_spec).__name__}.")
    loop = loop_or_spec
    if dt is not None:
        dt = check_positive("dt", dt)
    discrete = loop.dt not in (0, None) and loop.dt is not True
    if discrete and dt is not None and not math.isclose(dt, float(loop.dt), rel_tol=1e-12):
        raise ValueError(f"dt = {dt!r} s differs from the loop's sample period {loop.dt!r} s; build "
                         "the loop at the period you want to export.")
    spec = spec_of(loop)
    if spec is not None and spec.kind == "fuzzy":
        _, hub, vib = spec.blocks
        T = float(loop.dt)
        preset = spec.preset
        note = (f"fuzzy (PI+D)^2: preset {preset.note}" if preset is not None and preset.note
                else "fuzzy (PI+D)^2 with the blocks of the loop")
        return FuzzySpec(dt=T, hub=_gains_of_block(hub, T, "hub"),
                         vib=None if vib is None else _gains_of_block(vib, T, "vib"),
                         vib_sign=float(spec.vib_sign), design=design or note)
    if spec is not None and spec.kind == "sampled-hybrid":
        pd, smc = spec.blocks
        T = float(loop.dt)
        sub = None if smc is None else spec.substeps.get(smc.name)
        return _hybrid_from_blocks(pd, smc, T, sub, design)
    if not discrete and spec is not None and spec.kind in ("hybrid", "pd"):
        if dt is None:
            raise ValueError("dt is required to export a continuous hybrid_loop: the C controller "
                             "is sampled (give the board's period, s).")
        pd = next((s for s in loop.syslist if "u_r" in s.output_labels), None)
        smc = next((s for s in loop.syslist if "u_f" in s.output_labels), None)
        if pd is None or smc is None:
            raise TypeError("loop has no pd (u_r) / smc (u_f) blocks; make it with flexctl.hybrid_loop.")
        if smc.name == "no_smc":
            smc = None
        return _hybrid_from_blocks(pd, smc, dt, None, design)
    if spec is not None:           # a loop of flexctl without a C transcription (LQR, LQG, ...)
        from ..controllers import registry

        can = [c.name for c in registry.controllers() if c.c_export]
        raise ValueError(f"a {spec.kind!r} loop has no C transcription; export_c transcribes the "
                         f"registered controllers {', '.join(map(repr, can))} (registry c_export).")
    raise TypeError("loop_or_spec must be made by flexctl.sampled_hybrid_loop, flexctl.hybrid_loop "
                    "or flexctl.fuzzy_loop (it carries none of their attributes).")


# ==========================================================================
# C generation
# ==========================================================================
@dataclass(frozen=True)
class ExportedC:
    """The generated C: texts, names, the struct layouts (for ctypes) and the spec.

    Attributes
    ----------
    prefix : str
        Prefix of every C name (``<prefix>_init``, ``<prefix>_step``, ...).
    header, source : str
        Contents of ``<prefix>.h`` and ``<prefix>.c``.
    header_name, source_name : str
        The file names.
    spec : HybridSpec or FuzzySpec
        What was exported.
    precision : str
        Default precision of the files (``"double"`` or ``"float"``); the other is selected with
        ``-D<PREFIX>_USE_FLOAT=0/1``.
    measurements : tuple of (str, int)
        Fields of ``<prefix>_measurements`` (name, array length; 0: a scalar) in order.
    state : tuple of (str, str or tuple, int)
        Fields of ``<prefix>_state``: (name, "real" or a sub-struct's field list, array length
        or 0).
    paths : tuple of Path
        Where the files were written (empty unless ``out_dir`` was given).
    """

    prefix: str
    header: str
    source: str
    header_name: str
    source_name: str
    spec: object = field(repr=False)
    precision: str = "double"
    measurements: tuple = ()
    state: tuple = field(default=(), repr=False)
    paths: tuple = ()

    @property
    def sizes(self) -> dict[str, int]:
        """File name → size in bytes (UTF-8)."""
        return {self.header_name: len(self.header.encode("utf-8")),
                self.source_name: len(self.source.encode("utf-8"))}

    def write(self, out_dir) -> tuple[Path, Path]:
        """Write the header and source into ``out_dir`` (created); return their paths."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        h, c = out / self.header_name, out / self.source_name
        h.write_text(self.header, encoding="utf-8")
        c.write_text(self.source, encoding="utf-8")
        return h, c


def _lit(v) -> str:
    """A C literal of the float ``v`` through the precision macro (exact decimal round trip)."""
    v = float(v)
    if not math.isfinite(v):
        raise ValueError(f"cannot write the non-finite gain {v!r} into C.")
    text = repr(abs(v))
    if "e" not in text and "." not in text:
        text += ".0"
    return f"(-R_({text}))" if (v < 0 or (v == 0 and math.copysign(1, v) < 0)) else f"R_({text})"


def _comment(text) -> str:
    """``text`` on one line, safe inside a C comment, without a final period."""
    return " ".join(str(text).replace("*/", "* /").split()).rstrip(".")


def _wrap(text, width=92, lead=" * "):
    words, lines, cur = text.split(), [], ""
    for w in words:
        if cur and len(cur) + 1 + len(w) > width:
            lines.append(cur)
            cur = w
        else:
            cur = f"{cur} {w}" if cur else w
    if cur:
        lines.append(cur)
    return "\n".join(lead + ln for ln in lines)


def _gains_comment(spec):
    return "/*\n" + _wrap(f"Gains of {_comment(spec.design)}.") + "\n */"


def _check_prefix(prefix):
    if not isinstance(prefix, str) or not _IDENT.match(prefix) or prefix in _C_KEYWORDS:
        raise ValueError(f"prefix must be a C identifier (letters, digits, '_', not starting with a "
                         f"digit, not a keyword), got {prefix!r}.")
    return prefix


def _preamble(P, p, precision):
    use = "1" if precision == "float" else "0"
    return f"""#ifndef {P}_USE_FLOAT
#define {P}_USE_FLOAT {use}   /* 1: float arithmetic (small boards), 0: double */
#endif

#if {P}_USE_FLOAT
typedef float {p}_real;
#else
typedef double {p}_real;
#endif
"""


_HELPERS = {
    "sign_": ("static real sign_(real v) { return v > R_(0.0) ? R_(1.0) : "
              "(v < R_(0.0) ? R_(-1.0) : R_(0.0)); }"),
    "clip_": "static real clip_(real v, real lo, real hi) { return v < lo ? lo : (v > hi ? hi : v); }",
    "max_": "static real max_(real a, real b) { return a > b ? a : b; }",
}


def _source_preamble(P, p, helpers=()):
    text = f"""#include "{p}.h"
#include <math.h>

#if {P}_USE_FLOAT
#define R_(x) x##f
#define fabs_(x) fabsf(x)
#else
#define R_(x) x
#define fabs_(x) fabs(x)
#endif

typedef {p}_real real;
"""
    if helpers:
        text += ("\n/* flexctl._ops.sign, clip, maximum: the branches of the Python laws */\n"
                 + "\n".join(_HELPERS[h] for h in _HELPERS if h in helpers) + "\n")
    return text


def _header_comment(spec, p, what, measured):
    import flexctl

    lines = [
        f"{p}: {what}, generated by flexctl {flexctl.__version__} (flexctl.export_c).",
        f"Design: {_comment(spec.design)}.",
        f"Sample period T = {spec.dt!r} s: call {p}_step once per period with the measurements of "
        "that instant; hold the torque it returns (N m) until the next call (zero-order hold).",
        f"Measurements ({p}_measurements): {measured}.",
        f"Start: {p}_init(&state) with the link at rest. No dynamic memory; libm: fabs only. "
        f"Build with -D{p.upper()}_USE_FLOAT=1 for float arithmetic.",
        "The arithmetic mirrors flexctl's Python laws operation by operation; regenerate rather "
        "than edit.",
    ]
    return "/*\n" + "\n *\n".join(_wrap(ln) for ln in lines) + "\n */\n"


def _emit_hybrid(spec: HybridSpec, p: str, precision: str):
    P = p.upper()
    n = spec.n_modes
    has_smc = spec.law is not None
    row = C_LAWS[spec.law] if has_smc else None
    uses_delta = has_smc or spec.nonlinear
    meas = [("theta_ref", 0)]
    if spec.reference_derivatives:
        meas += [("theta_ref_dot", 0), ("theta_ref_ddot", 0)]
    meas += [("theta", 0), ("theta_dot", 0)]
    if uses_delta:
        meas += [("delta", n), ("delta_dot", n)]
    state = [("u_r", "real", 0), ("u_f", "real", 0)]
    if has_smc and row.integral:
        state = [("integral", "real", n)] + state
    units = {"theta_ref": "rad", "theta_ref_dot": "rad/s", "theta_ref_ddot": "rad/s^2", "theta": "rad",
             "theta_dot": "rad/s", "delta": "modal coordinate", "delta_dot": "modal coordinate/s"}
    measured = "; ".join(f"{k}{f'[{m}]' if m else ''} [{units[k]}]" for k, m in meas)
    if has_smc:
        what = f"hybrid controller (augmented PD + sliding mode, law {spec.law!r}: {row.note})"
    else:
        what = "augmented PD controller (PD only, no sliding mode)"

    # ---------------------------------------------------------------- header
    mfields = "\n".join(f"    {p}_real {k}{f'[{m}]' if m else ''};   /* {units[k]} */" for k, m in meas)
    sfields = []
    if has_smc and row.integral:
        sfields.append(f"    {p}_real integral[{n}];   /* I_i of the PI sliding mode, s */")
    sfields.append(f"    {p}_real u_r;   /* last rigid torque u_r, N m (diagnostic) */")
    sfields.append(f"    {p}_real u_f;   /* last flexible torque u_f, N m (diagnostic) */")
    guard = f"{P}_H"
    header = (_header_comment(spec, p, what, measured)
              + f"#ifndef {guard}\n#define {guard}\n\n" + _preamble(P, p, precision)
              + f"\n#define {P}_DT {spec.dt!r}   /* s */\n#define {P}_N_MODES {n}\n"
              + f"#define {P}_LAW \"{spec.law or 'pd-only'}\"\n\n"
              + "#ifdef __cplusplus\nextern \"C\" {\n#endif\n\n"
              + f"typedef struct {{\n{mfields}\n}} {p}_measurements;\n\n"
              + "typedef struct {\n" + "\n".join(sfields) + f"\n}} {p}_state;\n\n"
              + f"/* Reset the controller (the link at rest). */\nvoid {p}_init({p}_state *state);\n\n"
              + "/* One sample: the hub torque tau = u_r + u_f, N m, from the measurements at this\n"
              + "   instant; advances the state by one period. */\n"
              + f"{p}_real {p}_step({p}_state *state, const {p}_measurements *m);\n\n"
              + "#ifdef __cplusplus\n}\n#endif\n\n" + f"#endif /* {guard} */\n")

    # ---------------------------------------------------------------- source
    helpers = ()
    if has_smc:
        helpers = ("sign_", "clip_") if "clip_" in row.rho else ("sign_",)
    c = [_source_preamble(P, p, helpers)]
    c.append(_gains_comment(spec))
    c.append(f"static const real KP = {_lit(spec.kp)};   /* 1/s^2 */")
    c.append(f"static const real KD = {_lit(spec.kd)};   /* 1/s */")
    c.append(f"static const real M00 = {_lit(spec.m00)};   /* M_thth(0), kg m^2 */")
    if spec.nonlinear:
        rows = ", ".join("{" + ", ".join(_lit(v) for v in r) + "}" for r in spec.G)
        c.append(f"static const real G[{n}][{n}] = {{{rows}}};   /* M_thth(d) = M00 + d'Gd */")
    if has_smc:
        c.append(f"static const real LAM = {_lit(spec.lam)};   /* 1/s */")
        c.append(f"static const real PHI = {_lit(spec.phi)};")
        c.append(f"static const real KS = {_lit(spec.ks)};   /* N m */")
        if "KI" in row.rho:
            c.append(f"static const real KI = {_lit(spec.ki)};   /* 1/s */")
        c.append(f"static const real SIGN[{n}] = {{{', '.join(_lit(s) for s in spec.coupling_sign)}}};")
        if row.integral:
            c.append(f"static const real LEAK = {_lit(spec.leak)};   /* 1/T_w, 1/s */")
            c.append(f"static const real RESET_TIME = {_lit(spec.reset_time)};   /* s */")
            c.append(f"static const real H = {_lit(spec.dt / spec.substeps)};   "
                     f"/* RK4 substep: T / {spec.substeps}, s */")
    c.append("")
    if spec.nonlinear:
        c.append("/* flexctl.plant.model.rigid_inertia and hub_coriolis: M00 + d'Gd, 2 theta_dot d'G dd */")
        c.append("static real quad_(const real *a, const real *b) {\n    real Gb, acc = R_(0.0);\n"
                 f"    int i, j;\n    for (i = 0; i < {n}; ++i) {{\n        Gb = G[i][0] * b[0];\n"
                 f"        for (j = 1; j < {n}; ++j) Gb = Gb + G[i][j] * b[j];\n"
                 "        acc = (i == 0) ? a[0] * Gb : acc + a[i] * Gb;\n    }\n    return acc;\n}\n")
    c.append("/* flexctl.controllers.hybrid.augmented_pd_torque */")
    args = "const " + p + "_measurements *m"
    if spec.reference_derivatives:
        v = "m->theta_ref_ddot + KD * (m->theta_ref_dot - m->theta_dot) + KP * (m->theta_ref - m->theta)"
    else:
        v = "KD * -m->theta_dot + KP * (m->theta_ref - m->theta)"
    if spec.nonlinear:
        body = (f"    real v = {v};\n    real inertia = M00 + quad_(m->delta, m->delta);\n"
                "    real coriolis = R_(2.0) * m->theta_dot * quad_(m->delta, m->delta_dot);\n"
                "    return inertia * v + coriolis;")
    else:
        body = f"    real v = {v};\n    return M00 * v;"
    c.append(f"static real augmented_pd_torque_({args}) {{\n{body}\n}}\n")
    if has_smc:
        c.append("/* flexctl.controllers.hybrid.smc_surface */")
        c.append("static real smc_surface_(real delta, real delta_dot) {\n"
                 "    return (LAM * delta + delta_dot) / PHI;\n}\n")
        integ = "real integral" if row.integral else "real integral_unused"
        c.append(f"/* flexctl.controllers.hybrid.pi_smc_torque, law {spec.law!r} (codegen.C_LAWS) */")
        rho = row.rho.replace("{R}", "R_")
        unused = "" if row.integral else "    (void)integral_unused;\n"
        c.append(f"static real pi_smc_torque_(real sigma, {integ}, real coupling_sign) {{\n{unused}"
                 f"    real rho = {rho};\n    return (-KS * coupling_sign) * rho;\n}}\n")
        if row.integral:
            c.append("/* flexctl.controllers.hybrid.pi_smc_rate */")
            c.append("static real pi_smc_rate_(real sigma, real integral) {\n"
                     "    return fabs_(sigma) < R_(1.0) ? sigma - LEAK * integral\n"
                     "                                  : -integral / RESET_TIME;\n}\n")
            c.append("/* flexctl.sampling.rk4_step on dI/dt = pi_smc_rate(sigma, I), sigma held */")
            c.append("static real integral_step_(real sigma, real x) {\n"
                     "    real k1, k2, k3, k4;\n    int i;\n"
                     f"    for (i = 0; i < {spec.substeps}; ++i) {{\n"
                     "        k1 = pi_smc_rate_(sigma, x);\n"
                     "        k2 = pi_smc_rate_(sigma, x + R_(0.5) * H * k1);\n"
                     "        k3 = pi_smc_rate_(sigma, x + R_(0.5) * H * k2);\n"
                     "        k4 = pi_smc_rate_(sigma, x + H * k3);\n"
                     "        x = x + (H / R_(6.0)) * (k1 + R_(2.0) * k2 + R_(2.0) * k3 + k4);\n"
                     "    }\n    return x;\n}\n")
    init = [f"void {p}_init({p}_state *state) {{"]
    if has_smc and row.integral:
        init.append(f"    int i;\n    for (i = 0; i < {n}; ++i) state->integral[i] = R_(0.0);")
    init.append("    state->u_r = R_(0.0);\n    state->u_f = R_(0.0);\n}\n")
    c.append("\n".join(init))
    step = [f"{p}_real {p}_step({p}_state *state, const {p}_measurements *m) {{",
            "    real u_r = augmented_pd_torque_(m);", "    real u_f = R_(0.0);"]
    if has_smc:
        step.append(f"    real sigma[{n}];\n    int i;")
        st = "state->integral[i]" if row.integral else "R_(0.0)"
        step.append(f"    for (i = 0; i < {n}; ++i) {{\n"
                    "        sigma[i] = smc_surface_(m->delta[i], m->delta_dot[i]);\n"
                    f"        u_f = u_f + pi_smc_torque_(sigma[i], {st}, SIGN[i]);\n    }}")
        if row.integral:
            step.append(f"    for (i = 0; i < {n}; ++i) state->integral[i] = "
                        "integral_step_(sigma[i], state->integral[i]);")
    step.append("    state->u_r = u_r;\n    state->u_f = u_f;\n    return u_r + u_f;\n}\n")
    c.append("\n".join(step))
    return header, "\n".join(c), tuple(meas), tuple(state)


_FPID_FIELDS = ("e_prev", "u_pi", "y_prev", "v_prev", "u_d", "started")


def _emit_fuzzy(spec: FuzzySpec, p: str, precision: str):
    P = p.upper()
    meas = [("theta_ref", 0), ("theta", 0)] + ([("w_tip", 0)] if spec.vib is not None else [])
    units = {"theta_ref": "rad", "theta": "rad", "w_tip": "m"}
    measured = "; ".join(f"{k} [{units[k]}]" for k, _ in meas)
    what = "fuzzy (PI+D)^2 controller (hub block on theta" + (
        ", vibration block on w_tip)" if spec.vib is not None else " only)")
    sub = tuple((f, "real", 0) for f in _FPID_FIELDS)
    state = [("hub", sub, 0)] + ([("vib", sub, 0)] if spec.vib is not None else [])
    state += [("u_r", "real", 0), ("u_f", "real", 0)]
    mfields = "\n".join(f"    {p}_real {k};   /* {units[k]} */" for k, _ in meas)
    guard = f"{P}_H"
    header = (_header_comment(spec, p, what, measured)
              + f"#ifndef {guard}\n#define {guard}\n\n" + _preamble(P, p, precision)
              + f"\n#define {P}_DT {spec.dt!r}   /* s */\n\n"
              + "#ifdef __cplusplus\nextern \"C\" {\n#endif\n\n"
              + f"typedef struct {{\n{mfields}\n}} {p}_measurements;\n\n"
              + "/* State of one fuzzy PI+D block (flexctl.controllers.fuzzy_pid.FUZZY_PID_STATES) */\n"
              + "typedef struct {\n" + "\n".join(f"    {p}_real {f};" for f in _FPID_FIELDS)
              + f"\n}} {p}_fuzzy_pid_state;\n\n"
              + "typedef struct {\n"
              + f"    {p}_fuzzy_pid_state hub;   /* block on the hub angle */\n"
              + (f"    {p}_fuzzy_pid_state vib;   /* block on the tip deflection */\n"
                 if spec.vib is not None else "")
              + f"    {p}_real u_r;   /* last hub-block torque, N m (diagnostic) */\n"
              + f"    {p}_real u_f;   /* last vibration torque s*u_vib, N m (diagnostic) */\n"
              + f"}} {p}_state;\n\n"
              + f"/* Reset the controller (the link at rest). */\nvoid {p}_init({p}_state *state);\n\n"
              + "/* One sample: the hub torque tau = u_r + s*u_vib, N m; advances the state. */\n"
              + f"{p}_real {p}_step({p}_state *state, const {p}_measurements *m);\n\n"
              + "#ifdef __cplusplus\n}\n#endif\n\n" + f"#endif /* {guard} */\n")

    def gains(name, g):
        limited = g.u_max is not None and math.isfinite(g.u_max)
        umax = _lit(g.u_max) if limited else "R_(0.0)"
        return (f"static const fpid_gains {name} = {{{_lit(g.kp)}, {_lit(g.ki)}, {_lit(g.kd)}, "
                f"{_lit(g.kupi)}, {_lit(g.kud)}, {_lit(g.L)}, {_lit(g.L_d)}, {umax}, "
                f"{1 if limited else 0}}};")

    c = [_source_preamble(P, p, ("clip_", "max_"))]
    c.append("typedef struct {\n    real kp, ki, kd, kupi, kud, L, L_d, u_max;\n    int limited;\n"
             "} fpid_gains;\n")
    c.append(_gains_comment(spec))
    c.append(f"static const real DT = {_lit(spec.dt)};   /* s */")
    c.append(gains("HUB", spec.hub))
    if spec.vib is not None:
        c.append(gains("VIB", spec.vib))
        c.append(f"static const real VIB_SIGN = {_lit(spec.vib_sign)};")
    c.append("")
    c.append("/* flexctl.controllers.fuzzy.fuzzy_block: F(x, z) = L (x+z) / (2 (2L - max(|x|, |z|))), "
             "inputs clipped */")
    c.append("static real fuzzy_block_(real x, real z, real L) {\n"
             "    real xb = clip_(x, -L, L);\n    real zb = clip_(z, -L, L);\n"
             "    return L * (xb + zb) / (R_(2.0) * (R_(2.0) * L - max_(fabs_(xb), fabs_(zb))));\n}\n")
    c.append("/* flexctl.controllers.fuzzy_pid.fuzzy_pid_step (paper eq. 33) */")
    c.append(f"static real fuzzy_pid_step_({p}_fuzzy_pid_state *s, const fpid_gains *g, real ref,\n"
             "                            real y) {\n"
             "    real e = ref - y;\n"
             "    real u_pi = s->u_pi\n"
             "                + g->kupi * fuzzy_block_(g->ki * e, g->kp * (e - s->e_prev) / DT, g->L);\n"
             "    int first = s->started < R_(0.5);\n"
             "    real y_prev = first ? y : s->y_prev;\n"
             "    real v_prev = first ? R_(0.0) : s->v_prev;\n"
             "    real u_d = first ? R_(0.0) : s->u_d;\n"
             "    real v = (y - y_prev) / DT;\n"
             "    real out;\n"
             "    u_d = -u_d + g->kud * fuzzy_block_(g->kd * v, g->kd * v_prev, g->L_d);\n"
             "    if (g->limited) u_pi = clip_(u_pi, -g->u_max, g->u_max);\n"
             "    out = u_pi - u_d;\n"
             "    if (g->limited) out = clip_(out, -g->u_max, g->u_max);\n"
             "    s->e_prev = e;\n    s->u_pi = u_pi;\n    s->y_prev = y;\n    s->v_prev = v;\n"
             "    s->u_d = u_d;\n    s->started = R_(1.0);\n    return out;\n}\n")
    c.append(f"static void fpid_init_({p}_fuzzy_pid_state *s) {{\n"
             + "".join(f"    s->{f} = R_(0.0);\n" for f in _FPID_FIELDS) + "}\n")
    init = f"void {p}_init({p}_state *state) {{\n    fpid_init_(&state->hub);\n"
    if spec.vib is not None:
        init += "    fpid_init_(&state->vib);\n"
    init += "    state->u_r = R_(0.0);\n    state->u_f = R_(0.0);\n}\n"
    c.append(init)
    step = (f"{p}_real {p}_step({p}_state *state, const {p}_measurements *m) {{\n"
            "    real u_r = fuzzy_pid_step_(&state->hub, &HUB, m->theta_ref, m->theta);\n")
    if spec.vib is not None:
        step += "    real u_f = VIB_SIGN * fuzzy_pid_step_(&state->vib, &VIB, R_(0.0), m->w_tip);\n"
    else:
        step += "    real u_f = R_(0.0);\n"
    step += "    state->u_r = u_r;\n    state->u_f = u_f;\n    return u_r + u_f;\n}\n"
    c.append(step)
    return header, "\n".join(c), tuple(meas), tuple(state)


def export_c(loop_or_spec, dt=None, prefix=None, *, out_dir=None, precision="double",
             design=None) -> ExportedC:
    """Write a sampled flexctl controller as portable C99: one header, one source.

    Parameters
    ----------
    loop_or_spec : loop or spec
        A :func:`flexctl.sampled_hybrid_loop` (each sliding-mode law of :data:`C_LAWS`, or
        ``smc=None`` for PD only), a continuous :func:`flexctl.hybrid_loop` (sampled at
        ``dt``), a :func:`flexctl.fuzzy_loop`, or a :class:`HybridSpec` / :class:`FuzzySpec`.
        The controller blocks must be flexctl's (their gains are read from them).
    dt : float, optional
        Sample period of the board, s. Default the loop's; required for a continuous loop.
    prefix : str, optional
        C identifier prefixed to every name and used as the file stem (default
        ``"flexctl_hybrid"``, ``"flexctl_pd"`` or ``"flexctl_fuzzy"``).
    out_dir : path, optional
        Write ``<prefix>.h`` and ``<prefix>.c`` there (created if missing).
    precision : {"double", "float"}, optional
        Default arithmetic of the files; ``-D<PREFIX>_USE_FLOAT=0/1`` overrides it at compile time.
    design : str, optional
        The design the gains came from, for the files' comments (default: a description of
        the blocks and of the model they were built on).

    Returns
    -------
    ExportedC
        Texts, file names, sizes, struct layouts and the spec.

    Raises
    ------
    TypeError
        Not a flexctl loop or spec, or blocks not made by flexctl's factories.
    ValueError
        Bad ``dt``, ``prefix`` or ``precision``, or a law without a C transcription.

    Notes
    -----
    The generated ``step`` does, per period, what the Python sampled controller does:

    - *hybrid*: u_r = augmented_pd_torque(...) with M_r(δ) and the Coriolis term of the
      controller's model; per mode σ_i = (λδ_i + δ̇_i)/Φ and u_f += (−K_s s_i)ρ_i(σ_i, I_i);
      then each integral advances by RK4 over the period in ``substeps`` steps with σ_i held
      (the sampled block of :func:`flexctl.sampled_hybrid_loop`); τ = u_r + u_f.
    - *fuzzy*: u_r = fuzzy_pid_step(hub; θ_d, θ), u_f = s · fuzzy_pid_step(vib; 0, w_tip),
      τ = u_r + u_f.

    The measurements are the signals the Python blocks read: θ_d (and θ̇_d, θ̈_d if the PD
    takes them), θ, θ̇ and the modal coordinates δ_i, δ̇_i for the hybrid (on a rig: from a
    strain gauge or tip sensor through φ and a differentiator or observer), θ_d, θ and w_tip
    for the fuzzy controller.

    Examples
    --------
    >>> import flexctl
    >>> link = flexctl.FlexibleLink(flexctl.TABLE1, 1)
    >>> code = flexctl.export_c(flexctl.sampled_hybrid_loop(link), prefix="arm")
    >>> code.header_name, code.source_name, [m for m, _ in code.measurements]
    ('arm.h', 'arm.c', ['theta_ref', 'theta', 'theta_dot', 'delta', 'delta_dot'])
    """
    spec = controller_spec(loop_or_spec, dt, design=design)
    precision = check_choice("precision", precision, PRECISIONS)
    if prefix is None:
        prefix = "flexctl_fuzzy" if spec.kind == "fuzzy" else (
            "flexctl_pd" if spec.law is None else "flexctl_hybrid")
    prefix = _check_prefix(prefix)
    if spec.kind == "fuzzy":
        header, source, meas, state = _emit_fuzzy(spec, prefix, precision)
    else:
        header, source, meas, state = _emit_hybrid(spec, prefix, precision)
    exported = ExportedC(prefix=prefix, header=header, source=source, header_name=f"{prefix}.h",
                         source_name=f"{prefix}.c", spec=spec, precision=precision,
                         measurements=meas, state=state)
    if out_dir is not None:
        paths = exported.write(out_dir)
        exported = dataclasses.replace(exported, paths=paths)
    return exported


# ==========================================================================
# Build and load (ctypes)
# ==========================================================================
def find_c_compiler():
    """The C compiler to use: ``$CC`` if set and found, else ``cc``, ``gcc`` or ``clang``; None if none."""
    for name in ([os.environ["CC"]] if os.environ.get("CC") else []) + ["cc", "gcc", "clang"]:
        path = shutil.which(name)
        if path:
            return path
    return None


class CController:
    """An exported controller compiled into a shared library and called through ``ctypes``.

    Parameters
    ----------
    exported : ExportedC
        From :func:`export_c`.
    build_dir : path, optional
        Where the files and the library go (default a new temporary folder).
    precision : {"double", "float"}, optional
        Build (default: the export's). ``"float"`` compiles with ``-D<PREFIX>_USE_FLOAT=1``.
    cc : str, optional
        Compiler (default :func:`find_c_compiler`).
    flags : sequence of str, optional
        Extra compiler flags (after :data:`CFLAGS` and ``-O2 -fPIC -shared``).

    Raises
    ------
    RuntimeError
        No C compiler, or the compilation failed (its output in the message).

    Examples
    --------
    >>> import flexctl
    >>> from flexctl.rig.codegen import CController, find_c_compiler
    >>> code = flexctl.export_c(flexctl.fuzzy_loop(flexctl.FlexibleLink(flexctl.TABLE1, 1)))
    >>> if find_c_compiler():
    ...     c = CController(code)
    ...     tau = c.step(theta_ref=1.0, theta=0.0, w_tip=0.0)
    """

    def __init__(self, exported, build_dir=None, *, precision=None, cc=None, flags=()):
        if not isinstance(exported, ExportedC):
            raise TypeError(f"exported must be an ExportedC (from export_c), got {type(exported).__name__}.")
        self.exported = exported
        self.precision = check_choice("precision", precision or exported.precision, PRECISIONS)
        cc = cc or find_c_compiler()
        if cc is None:
            raise RuntimeError("No C compiler found (set $CC or install cc/gcc/clang).")
        build = Path(build_dir) if build_dir is not None else Path(tempfile.mkdtemp(prefix="flexctl_c_"))
        h, c = exported.write(build)
        suffix = "f" if self.precision == "float" else "d"
        lib = build / f"lib{exported.prefix}_{suffix}.so"
        cmd = [cc, *CFLAGS, "-O2", "-fPIC", "-shared",
               f"-D{exported.prefix.upper()}_USE_FLOAT={1 if self.precision == 'float' else 0}",
               *flags, "-o", str(lib), str(c)]
        proc = subprocess.run(cmd, capture_output=True, text=True, cwd=build)
        if proc.returncode != 0:
            raise RuntimeError(f"compiling {c.name} failed ({' '.join(cmd)}):\n{proc.stderr}{proc.stdout}")
        self.command = cmd
        self.compiler_output = proc.stderr + proc.stdout
        self.library_path = lib
        self.build_dir = build
        real = ctypes.c_float if self.precision == "float" else ctypes.c_double
        self._real = real
        self.Measurements = type("Measurements", (ctypes.Structure,), {
            "_fields_": [(k, real * m if m else real) for k, m in exported.measurements]})
        fields = []
        for name, kind, m in exported.state:
            if kind == "real":
                fields.append((name, real * m if m else real))
            else:
                sub = type(f"State_{name}", (ctypes.Structure,),
                           {"_fields_": [(f, real) for f, _, _ in kind]})
                fields.append((name, sub))
        self.State = type("State", (ctypes.Structure,), {"_fields_": fields})
        self._lib = ctypes.CDLL(str(lib))
        self._init = getattr(self._lib, f"{exported.prefix}_init")
        self._init.argtypes = [ctypes.POINTER(self.State)]
        self._init.restype = None
        self._step = getattr(self._lib, f"{exported.prefix}_step")
        self._step.argtypes = [ctypes.POINTER(self.State), ctypes.POINTER(self.Measurements)]
        self._step.restype = real
        self.state = self.State()
        self.measurements = self.Measurements()
        self._sp, self._mp = ctypes.byref(self.state), ctypes.byref(self.measurements)
        self.names = tuple(k for k, _ in exported.measurements)
        self.reset()

    def reset(self):
        """Call ``<prefix>_init`` (the link at rest)."""
        self._init(self._sp)

    def step(self, values=None, **signals) -> float:
        """One period: set the measurements (a mapping and/or keywords), call ``<prefix>_step``.

        Array measurements (``delta``, ``delta_dot``) take sequences of n_modes values. Returns
        the torque, N m.
        """
        sig = dict(values or {}, **signals)
        missing = [k for k in self.names if k not in sig]
        if missing:
            raise ValueError(f"step needs the measurements {list(self.names)}; missing {missing}.")
        mm = self.measurements
        for k, m in self.exported.measurements:
            if m:
                arr = getattr(mm, k)
                vals = sig[k]
                for i in range(m):
                    arr[i] = vals[i]
            else:
                setattr(mm, k, sig[k])
        return float(self._step(self._sp, self._mp))

    @property
    def u_r(self) -> float:
        """u_r of the last step, N m."""
        return float(self.state.u_r)

    @property
    def u_f(self) -> float:
        """u_f of the last step, N m."""
        return float(self.state.u_f)


# ==========================================================================
# Closed loop against the sampled plant
# ==========================================================================
class ClosedLoopRun(NamedTuple):
    """Result of :func:`run_closed_loop` (arrays on the sample grid)."""

    time: np.ndarray       #: s
    outputs: dict          #: link outputs (theta, w_tip, delta_1, ...) and tau, u_r, u_f, theta_error
    controller: str        #: "python" or the C prefix and precision


class _PythonSampled:
    """The loop's own sampled controller blocks, stepped as python-control's interconnect does."""

    def __init__(self, loop, plant_names):
        spec = spec_of(loop)
        self.kind = "fuzzy" if spec.kind == "fuzzy" else "hybrid"
        if self.kind == "fuzzy":
            _, self.hub, self.vib = spec.blocks
            self.s = float(spec.vib_sign)
            self.blocks = [b for b in (self.hub, self.vib) if b is not None]
        else:
            names = {s.name: s for s in loop.syslist}
            pd, smc = spec.blocks
            self.pd = names[pd.name]
            self.smc = names["no_smc"] if smc is None else names[smc.name]
            self.blocks = [self.pd, self.smc]
        self.reset()

    def reset(self):
        self.x = [np.zeros(b.nstates) for b in self.blocks]

    def step(self, sig):
        if self.kind == "fuzzy":
            uh = np.array([sig["theta_ref"], sig["theta"]])
            u_r = float(self.hub.outfcn(0.0, self.x[0], uh, {})[0])
            self.x[0] = np.asarray(self.hub.updfcn(0.0, self.x[0], uh, {}), dtype=float)
            u_f = 0.0
            if self.vib is not None:
                uv = np.array([0.0, sig["w_tip"]])
                u_f = self.s * float(self.vib.outfcn(0.0, self.x[1], uv, {})[0])
                self.x[1] = np.asarray(self.vib.updfcn(0.0, self.x[1], uv, {}), dtype=float)
            return u_r + u_f, u_r, u_f
        out = []
        for i, b in enumerate(self.blocks):
            u = np.array([sig[s] for s in b.input_labels], dtype=float)
            out.append(float(np.asarray(b.outfcn(0.0, self.x[i], u, {}), dtype=float)[0]))
            if b.nstates:
                self.x[i] = np.asarray(b.updfcn(0.0, self.x[i], u, {}), dtype=float)
        u_r, u_f = out
        return u_r + u_f, u_r, u_f


def run_closed_loop(loop, controller=None, tf=10.0, reference=1.0) -> ClosedLoopRun:
    """Step response of a sampled loop, with its Python controller or an exported C one.

    Parameters
    ----------
    loop : control.InterconnectedSystem
        From :func:`flexctl.sampled_hybrid_loop` or :func:`flexctl.fuzzy_loop`: its sampled link
        is the plant (integrated as the loop integrates it, τ held over each period).
    controller : CController, optional
        The controller to close the loop with (default: the loop's own Python blocks, called as
        python-control's interconnect calls them: outputs at nT, then the state update).
    tf : float, optional
        Final time, s.
    reference : float, optional
        Step height θ_d, rad (θ̇_d = θ̈_d = 0).

    Returns
    -------
    ClosedLoopRun
        On ``arange(0, tf + dt/2, dt)``: the link's outputs and ``tau``, ``u_r``, ``u_f``,
        ``theta_error``.
    """
    spec = spec_of(loop)
    if spec is None or spec.kind not in ("fuzzy", "sampled-hybrid"):
        raise TypeError("loop must be made by flexctl.sampled_hybrid_loop or flexctl.fuzzy_loop.")
    tf = check_positive("tf", tf)
    reference = check_real("reference", reference)
    dt = float(loop.dt)
    link = spec.blocks[0] if spec.kind == "fuzzy" else next(s for s in loop.syslist if s.name == "link")
    labels = list(link.output_labels)
    n = sum(1 for s in labels if s.startswith("delta_") and not s.endswith("_dot"))
    if controller is None:
        ctrl = _PythonSampled(loop, labels)
        name = "python"
    else:
        if not isinstance(controller, CController):
            raise TypeError(f"controller must be a CController or None, got {type(controller).__name__}.")
        ctrl = controller
        ctrl.reset()
        name = f"C {controller.exported.prefix} ({controller.precision})"
    t = np.arange(0.0, tf + dt / 2, dt)
    N = t.size
    out = {s: np.empty(N) for s in labels + ["tau", "u_r", "u_f", "theta_error"]}
    x = np.zeros(link.nstates)
    p = link.params
    f, g = link.updfcn, link.outfcn
    zero = np.zeros(1)
    for k in range(N):
        y = np.asarray(g(t[k], x, zero, p), dtype=float)
        sig = dict(zip(labels, y.tolist(), strict=True))
        sig.update(theta_ref=reference, theta_ref_dot=0.0, theta_ref_ddot=0.0,
                   theta_error=reference - sig["theta"])     # what a block may read (loops)
        if isinstance(ctrl, CController):
            if "delta" in ctrl.names:
                sig["delta"] = [sig[f"delta_{i + 1}"] for i in range(n)]
                sig["delta_dot"] = [sig[f"delta_{i + 1}_dot"] for i in range(n)]
            tau = ctrl.step(sig)
            u_r, u_f = ctrl.u_r, ctrl.u_f
        else:
            tau, u_r, u_f = ctrl.step(sig)
        for i, s in enumerate(labels):
            out[s][k] = y[i]
        out["tau"][k], out["u_r"][k], out["u_f"][k] = tau, u_r, u_f
        out["theta_error"][k] = reference - y[0]
        x = np.asarray(f(t[k], x, np.array([tau]), p), dtype=float)
    return ClosedLoopRun(t, out, name)
