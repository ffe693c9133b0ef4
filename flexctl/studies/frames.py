"""Results as tables: pandas DataFrames (and xarray Datasets for grids), and the files written from them.

:meth:`flexctl.CompareResult.to_frame` and :meth:`flexctl.SweepResult.to_frame` return
``pandas.DataFrame`` objects; the CSV, Markdown and JSON files of :func:`flexctl.sweep` are
written from those frames by :func:`write_frame`, those of :func:`flexctl.compare` from the same
rows by :func:`write_compare_tables` (byte for byte what :func:`write_frame` writes, without
importing pandas), so that ``pandas.read_csv(path)`` gives back the frame (floats written with
``repr``: they round-trip exactly; a missing value is an empty cell, read back as NaN).
:meth:`flexctl.SweepResult.to_xarray` gives an ``xarray.Dataset`` with one dimension per swept
key — xarray is optional (``pip install xarray``); without it the method raises ``ImportError``
saying so.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..vocabulary import COMPARE_TABLES

__all__ = ["compare_frame", "sweep_frame", "sweep_xarray", "write_frame",
           "write_compare_tables", "COMPARE_TABLES"]



def _pd():
    import pandas as pd

    return pd


def _missing_to_none(rows):
    """Empty strings (no law, for PD and fuzzy) become missing values: the CSV cell is empty."""
    return [{k: (None if v == "" else v) for k, v in r.items()} for r in rows]


def compare_frame(result, table: str = "metrics"):
    """A :class:`flexctl.CompareResult` table as a ``pandas.DataFrame``.

    Parameters
    ----------
    result : CompareResult
    table : {"metrics", "claims", "by_reading"}, optional
        ``"metrics"``: one row per plant and controller (``result.rows``: settling times [s],
        overshoot [%], errors [rad], torques [N m], vibration [mm], …); ``"claims"``: one row per
        claim, reading and plant (``result.claims``); ``"by_reading"``: claims held per plant and
        controller (``result.by_reading``).

    Returns
    -------
    pandas.DataFrame
        Columns in the order of the rows' keys; missing values (no law) as None/NaN.
    """
    from .._validate import check_choice

    table = check_choice("table", table, COMPARE_TABLES)
    return _pd().DataFrame(_missing_to_none(_compare_rows(result, table)))


#: The file name of each comparison table.
COMPARE_FILES = {"metrics": "metrics", "claims": "claims", "by_reading": "claims_by_reading"}


def _compare_rows(result, table):
    return {"metrics": result.rows, "claims": result.claims, "by_reading": result.by_reading}[table]


def write_compare_tables(result, out, formats=("md", "csv")) -> list[Path]:
    """Write the tables of a :class:`flexctl.CompareResult` (``metrics``, ``claims``,
    ``claims_by_reading`` in each format) from its rows, without pandas; return the paths.
    Each Markdown table starts with its legend
    (:data:`flexctl.studies.verdict.TABLE_LEGENDS`: what the columns and words mean).

    The files are byte for byte those :func:`write_frame` writes from
    :func:`compare_frame` (tests/test_frames.py): ``pandas.read_csv`` reads them back equal to
    :meth:`~flexctl.CompareResult.to_frame`. Rows are plain Python values, so
    :func:`flexctl.studies.reporting.write_table` gives the same text as ``DataFrame.to_csv``
    (``repr`` floats, missing values empty) and skips pandas' import (~0.3 s).
    """
    from ..studies.reporting import write_table
    from ..studies.verdict import TABLE_LEGENDS

    paths = []
    for table, name in COMPARE_FILES.items():
        paths += write_table(_missing_to_none(_compare_rows(result, table)), out, name, formats,
                             legend=TABLE_LEGENDS.get(name))
    return paths


def sweep_frame(result):
    """A :class:`flexctl.SweepResult` as a ``pandas.DataFrame``: one row per run.

    Columns: ``controller``, ``point`` (design-point index), the swept keys, the parameters given
    to the batch, ``diverged`` and the metrics of :class:`flexctl.StepMetrics` (units as there).
    """
    pd = _pd()
    cols = {}
    for k, v in result.table.items():
        a = np.asarray(v)
        cols[k] = a.astype(str) if a.dtype == object and k == "controller" else a
    return pd.DataFrame(cols)


def sweep_xarray(result):
    """A :class:`flexctl.SweepResult` as an ``xarray.Dataset``.

    A grid design has the dimensions ``controller`` and one per swept key (coordinates: the grid
    values), a Monte Carlo design ``controller`` and ``point`` (the swept keys are then data
    variables along ``point``). Every metric and parameter is a data variable.

    Raises
    ------
    ImportError
        When xarray is not installed (it is optional: ``pip install xarray``).
    """
    try:
        import xarray  # noqa: F401
    except ImportError as exc:
        raise ImportError("SweepResult.to_xarray needs xarray, an optional dependency of flexctl: "
                          "pip install xarray (or use SweepResult.to_frame(), a pandas DataFrame)."
                          ) from exc
    df = sweep_frame(result)
    keys = list(result.points)
    if result.info.get("monte_carlo"):
        index = ["controller", "point"]
    else:
        index = ["controller", *keys]
        df = df.drop(columns=["point"])
    return df.set_index(index).to_xarray()


def write_frame(df, out, name: str, formats=("md", "csv"), columns=None,
                legend: str | None = None) -> list[Path]:
    """Write a DataFrame to ``out/name.<fmt>`` (md, csv, json); return the paths.

    CSV: ``DataFrame.to_csv`` with full float precision (``repr``), missing values empty, no
    index (``pandas.read_csv`` reads it back equal). Markdown and JSON: as
    :func:`flexctl.studies.reporting.table_text` writes rows (4 significant digits, em dash for a
    missing value; JSON null). ``legend``: a short glossary written above the Markdown table.
    """
    from ..studies.reporting import md_legend, table_text
    from ..vocabulary import FORMATS

    if columns is not None:
        df = df[list(columns)]
    paths = []
    for fmt in formats:
        if fmt not in FORMATS:
            raise ValueError(f"format must be one of {FORMATS}; got {fmt!r}.")
        p = Path(out) / f"{name}.{fmt}"
        if fmt == "csv":
            df.to_csv(p, index=False, lineterminator="\n")
        else:
            rows = [{k: _clean(v) for k, v in r.items()} for r in df.to_dict("records")]
            p.write_text((md_legend(legend) if fmt == "md" else "") + table_text(rows, fmt, list(df.columns)),
                         encoding="utf-8")
        paths.append(p)
    return paths


def _clean(v):
    """numpy scalars → Python; pandas' missing values → NaN (floats) or None."""
    if isinstance(v, np.generic):
        v = v.item()
    if v is None:
        return None
    try:
        if v is _pd().NA or (isinstance(v, float) and math.isnan(v)):
            return float("nan")
    except TypeError:
        pass
    return v
