"""Linear analysis of the link: pole–zero maps, Bode, root locus, tables.

Everything here uses python-control's own linear tools and plotting
functions on :meth:`flexctl.FlexibleLink.linear`.
"""

from __future__ import annotations

import control as ct
import numpy as np

from .._guards import check_finite_result
from .._validate import check_int, check_real, show
from ..analysis.zeros import is_minimum_phase, siso, transmission_zeros
from ..plant.model import FlexibleLink
from ..plant.params import TABLE1, LinkParams
from ..readout import num
from ..vocabulary import MAX_MODES, ZERO_OUTPUTS

__all__ = ["channel_tf", "pole_zero_table", "parse_modes", "OUTPUTS"]

OUTPUTS = ZERO_OUTPUTS        # the one list (flexctl.vocabulary.ZERO_OUTPUTS)


def channel_tf(link: FlexibleLink, output: str = "y_tip", scale: float = 1.0) -> ct.TransferFunction:
    """Transfer function τ → ``output`` (times ``scale``) in zero–pole–gain form.

    Built from :func:`flexctl.transmission_zeros`, the poles of the linear
    model and the first non-zero Markov parameter C A^{r−1} B, so no spurious
    near-zero leading coefficients appear (``ss2tf`` leaves some at ~1e−15,
    which break ``root_locus``).
    """
    if not isinstance(link, FlexibleLink):
        raise TypeError(f"link must be a flexctl.FlexibleLink, got {type(link).__name__}.")
    scale = check_real("scale", scale)
    if scale == 0.0:
        raise ValueError("scale must be non-zero (a zero gain has no zeros or poles to speak of).")
    g = siso(link, output)
    A, B, C = np.asarray(g.A), np.asarray(g.B), np.asarray(g.C)
    z = transmission_zeros(link, output)
    p = np.linalg.eigvals(A)
    r = len(p) - len(z)
    with np.errstate(all="ignore"):
        gain = float((C @ np.linalg.matrix_power(A, r - 1) @ B)[0, 0]) * scale
        num = np.real(np.poly(z)) * gain if len(z) else np.array([gain])
        den = np.real(np.poly(p))
    check_finite_result(np.concatenate([num, den]), "The transfer-function coefficients",
                        "scale (or the link's scales: its frequencies)")
    return ct.tf(num, den, inputs=["tau"], outputs=[output], name=f"{link.name}_{output}")


def parse_modes(text) -> list[int]:
    """Mode counts from ``"N"`` (1..N), ``"a..b"`` or an int / list of ints."""
    if isinstance(text, (list, tuple, range)):
        modes = [check_int("modes", m, 1, MAX_MODES) for m in text]
    elif isinstance(text, (int, np.integer)) and not isinstance(text, bool):
        modes = list(range(1, check_int("modes", text, 1, MAX_MODES) + 1))
    else:
        if not isinstance(text, str):
            raise TypeError(f"modes must be an int, a list of ints or a string 'N' or 'a..b', got "
                            f"{show(text)} of type {type(text).__name__}.")
        s = text.strip()
        try:
            if ".." in s:
                a, b = (int(v) for v in s.split("..", 1))
            else:
                a, b = 1, int(s)
        except ValueError:
            raise ValueError(f"modes must be 'N' or 'a..b' with integers in 1..{MAX_MODES}; "
                             f"got {text!r}.") from None
        if not 1 <= a <= b <= MAX_MODES:
            raise ValueError(f"modes must satisfy 1 <= a <= b <= {MAX_MODES}; got {text!r}.")
        modes = list(range(a, b + 1))
    if not modes:
        raise ValueError("modes must name at least one mode count.")
    return modes


def _fmt(z):
    return "; ".join(f"{num(c.real, '.5g')}{num(c.imag, '+.5g')}j" if abs(c.imag) > 1e-9 * max(1, abs(c))
                     else num(c.real, ".5g") for c in z)


def pole_zero_table(modes=(1, 2, 3), payload: str = "consistent", params: LinkParams = TABLE1,
                    shapes: str = "clamped-mass") -> list[dict]:
    """Poles, zeros and minimum-phase flags of τ → θ and τ → y_tip for each n.

    Returns a list of rows (dicts) with keys ``n_modes``, ``output``,
    ``minimum_phase``, ``rhp_zeros`` (count), ``max_rhp_zero`` (largest real
    part of an RHP zero, rad/s, NaN if none), ``poles`` and ``zeros``
    (strings, rad/s).
    """
    if not isinstance(params, LinkParams):
        raise TypeError(f"params must be a LinkParams, got {type(params).__name__}.")
    rows = []
    for n in parse_modes(modes):
        link = FlexibleLink(params, n, shapes, payload)
        poles = np.sort_complex(link.linear().poles())
        for out in OUTPUTS:
            z = transmission_zeros(link, out)
            rhp = z[z.real > 1e-9 * np.maximum(1.0, np.abs(z))]
            rows.append({
                "n_modes": n, "output": out,
                "minimum_phase": is_minimum_phase(link, out),
                "rhp_zeros": int(rhp.size),
                "max_rhp_zero": float(rhp.real.max()) if rhp.size else float("nan"),
                "poles": _fmt(poles), "zeros": _fmt(z),
            })
    return rows
