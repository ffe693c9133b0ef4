"""Writing results: output folders, figures and tables (Markdown, CSV, JSON).

Shared by :func:`flexctl.analyze`, :func:`flexctl.compare` and the CLI so
every file is written one way.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from pathlib import Path

from .._validate import check_path
from ..readout import num
from ..vocabulary import FIG_FORMATS, FORMATS

__all__ = ["prepare_out", "save_figure", "table_text", "write_table", "md_legend", "FORMATS", "FIG_FORMATS"]




def prepare_out(out) -> Path:
    """Create (if needed) and return the output folder, or raise ``ValueError``.

    The folder must be writable: a clear one-line error is raised otherwise
    (not a traceback from deep inside matplotlib).
    """
    path = check_path("out", out)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"cannot create output directory {str(path)!r}: "
                         f"{exc.strerror or exc}") from exc
    if not path.is_dir():
        raise ValueError(f"output path {str(path)!r} exists and is not a directory.")
    if not os.access(path, os.W_OK | os.X_OK):
        raise ValueError(f"output directory {str(path)!r} is not writable.")
    return path


def save_figure(fig, out: Path, name: str, formats=("png",), dpi: int = 150) -> list[Path]:
    """Save a Figure (or ``control.ControlPlot``) as ``out/name.<fmt>`` (png, svg, pdf); return the paths.

    Raster figures are written at ``dpi`` but never below 150 (:func:`flexctl.studies.plots.save`).
    A file that cannot be written raises ``OSError`` naming it.
    """
    from ..studies.plots import save

    try:
        return save(fig, out, name, formats, dpi)
    except OSError as exc:
        raise OSError(f"cannot write the figure {name!r} in {str(out)!r}: {exc.strerror or exc}") from exc


def _cell(v, digits):
    if isinstance(v, float):
        if math.isnan(v):
            return "—"
        return num(v, f".{digits}g")      # never "-0"
    return "—" if v is None else str(v)


def table_text(rows: list[dict], fmt: str = "md", columns=None, digits: int = 4) -> str:
    """Render ``rows`` (list of dicts) as Markdown, CSV or JSON text.

    CSV and JSON keep full float precision (``repr``); Markdown rounds to
    ``digits`` significant digits. Missing values are ``None``/NaN and show as
    an em dash in Markdown and an empty cell in CSV.
    """
    if fmt not in FORMATS:
        raise ValueError(f"format must be one of {FORMATS}; got {fmt!r}.")
    columns = list(columns or (rows[0].keys() if rows else []))
    if fmt == "json":
        def clean(v):
            return None if isinstance(v, float) and math.isnan(v) else v
        return json.dumps([{c: clean(r.get(c)) for c in columns} for r in rows], indent=2) + "\n"
    if fmt == "csv":
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(columns)
        for r in rows:
            w.writerow(["" if (v := r.get(c)) is None or (isinstance(v, float) and math.isnan(v))
                        else (repr(v) if isinstance(v, float) else v) for c in columns])
        return buf.getvalue()
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for r in rows:
        lines.append("| " + " | ".join(_cell(r.get(c), digits) for c in columns) + " |")
    return "\n".join(lines) + "\n"


def md_legend(legend: str | None) -> str:
    """The text written above a Markdown table: ``legend`` and a blank line ("" without one)."""
    return "" if not legend else legend.rstrip("\n") + "\n\n"


def write_table(rows, out: Path, name: str, formats=("md", "csv"), columns=None,
                legend: str | None = None) -> list[Path]:
    """Write ``rows`` to ``out/name.<fmt>`` for each format; return the paths.

    ``legend`` (a short glossary of the columns) is written above the Markdown table only.
    """
    paths = []
    for fmt in formats:
        p = Path(out) / f"{name}.{fmt}"
        try:
            p.write_text((md_legend(legend) if fmt == "md" else "") + table_text(rows, fmt, columns),
                         encoding="utf-8")
        except OSError as exc:
            raise OSError(f"cannot write the table {str(p)!r}: {exc.strerror or exc}") from exc
        paths.append(p)
    return paths
