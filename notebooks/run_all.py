"""Regenerate, or check, the committed outputs of the teaching notebooks.

Usage (from the repository root)::

    python notebooks/run_all.py              # run every notebook in full mode, write it with outputs
    python notebooks/run_all.py 03 07        # only the notebooks whose names start with 03, 07
    python notebooks/run_all.py --check      # FLEXCTL_FAST=1 run, check the committed notebooks and
                                             # the labs' key numbers (what tests/test_notebooks.py
                                             # does), write nothing

The committed notebooks are the source: edit them in Jupyter (``jupyter lab notebooks/``), then run
this script so that the stored outputs come from one top-to-bottom run of the current code. It
executes each notebook with nbclient in a fresh ``python3`` kernel, in the ``notebooks/`` folder,
and stores in the notebook's metadata ``flexctl.code_sha256`` (a hash of its code cells) and
``flexctl.mode`` ("full").

Fast mode. With the environment variable ``FLEXCTL_FAST=1`` every notebook shortens its
simulations (its parameter cell reads the flag). A code cell whose *outputs* depend on the flag
(numbers from a shortened simulation, tables with fewer rows) carries the cell tag
``varies-with-fast``, for the reader: no check compares printed text.

What the check compares (committed = full-mode outputs, fresh = a fast run,
:func:`check_outputs`):

1. The committed notebook was produced by this script from its current code: ``code_sha256``
   equals the hash of the code cells, the mode is "full", the execution counts are 1, 2, 3, ...
   in order (one top-to-bottom run), and no cell has an error output (nor in the fresh run).
2. For every code cell, the structure of the outputs is the same in both: the sequence of stdout
   streams and rich outputs with their MIME types (figures as ``image/png``, widgets by their
   view MIME type), consecutive stdout streams merged, stderr (warnings) ignored.
3. The key physical numbers of each lab (``notebooks/key_numbers.py``: a few per lab — a mass
   matrix entry, an exact frequency, a right-half-plane zero, a settling time from a closed form,
   identified parameters against the synthetic rig) are evaluated in the fresh run's kernel
   (:func:`measure`) and must lie within their physical tolerance of an independent truth.

The printed text is never compared, digit by digit or otherwise: it moves with the versions of
numpy, scipy, matplotlib or a C compiler (a C file two bytes shorter, an optimizer that needs three
more evaluations, another float formatting) while the physics does not. A library change that
moves the physics fails item 3; a code edit without a rerun fails item 1.
"""

from __future__ import annotations

import argparse
import hashlib
import importlib.util
import json
import math
import os
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import nbformat

HERE = Path(__file__).resolve().parent
_spec = importlib.util.spec_from_file_location("flexctl_lab_key_numbers", HERE / "key_numbers.py")
key_numbers = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = key_numbers          # (its dataclass looks its module up)
_spec.loader.exec_module(key_numbers)
#: The key numbers of each lab, by notebook stem (``notebooks/key_numbers.py``).
KEYS = key_numbers.KEYS
#: Tag of the code cells whose outputs depend on FLEXCTL_FAST.
FAST_TAG = "varies-with-fast"
KERNEL = "python3"
#: Seconds a single cell may run.
CELL_TIMEOUT = 900


def notebook_paths(selection=None) -> list[Path]:
    """The lab notebooks ``NN_*.ipynb`` in order; ``selection``: name prefixes to keep."""
    paths = sorted(HERE.glob("[0-9][0-9]_*.ipynb"))
    if selection:
        paths = [p for p in paths if any(p.name.startswith(s) for s in selection)]
    return paths


def code_hash(nb) -> str:
    """SHA-256 of the notebook's code cells (sources joined with a separator)."""
    h = hashlib.sha256()
    for cell in nb.cells:
        if cell.cell_type == "code":
            h.update(cell.source.encode("utf-8"))
            h.update(b"\n\x00cell\x00\n")
    return h.hexdigest()


@contextmanager
def _env(**values):
    old = {k: os.environ.get(k) for k in values}
    try:
        for k, v in values.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def execute(nb, fast: bool, timeout: int = CELL_TIMEOUT):
    """Execute ``nb`` (in place) top to bottom in a fresh kernel in ``notebooks/``; return seconds.

    The kernel inherits ``FLEXCTL_FAST`` ("1" or "0"), single-threaded BLAS (the model's matrices
    are tiny) and no ``MPLBACKEND`` (the notebooks select the inline backend themselves).
    """
    from nbclient import NotebookClient

    env = {"FLEXCTL_FAST": "1" if fast else "0", "MPLBACKEND": None,
           "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
           "PYDEVD_DISABLE_FILE_VALIDATION": "1"}
    t0 = time.perf_counter()
    with _env(**env):
        client = NotebookClient(nb, timeout=timeout, kernel_name=KERNEL, record_timing=False,
                                resources={"metadata": {"path": str(HERE)}})
        client.execute()
    return time.perf_counter() - t0


def _merge_streams(outputs):
    """Consecutive stream outputs of the same name joined (the kernel splits them at random)."""
    merged = []
    for o in outputs:
        if (o.output_type == "stream" and merged and merged[-1].output_type == "stream"
                and merged[-1].name == o.name):
            merged[-1].text += o.text
        else:
            merged.append(o)
    return merged


def finalize(nb, mode: str = "full"):
    """Store the code hash and mode in the metadata; merge split streams; drop volatile metadata."""
    for cell in nb.cells:
        cell.metadata.pop("execution", None)
        if cell.cell_type == "code":
            cell.outputs = _merge_streams(cell.outputs)
    nb.metadata["flexctl"] = {"code_sha256": code_hash(nb), "mode": mode,
                              "generator": "python notebooks/run_all.py"}
    nbformat.validate(nb)
    return nb


# ------------------------------------------------------------------ key numbers
#: Marker of the line a probe cell prints (JSON of the measured key numbers).
_PROBE_MARK = "<flexctl-key-numbers>"
#: Metadata flag of the probe cells inserted by :func:`measure` (removed after the run).
_PROBE_META = "flexctl_probe"


def _probe_source(keys) -> str:
    """Source of a code cell that evaluates each key's expression in the lab's namespace and prints
    the values as one JSON line (None stays None, a value is converted with float(), an exception
    becomes its text); it leaves no name behind."""
    exprs = {k.name: k.expr for k in keys}
    return ("def __flexctl_probe(exprs):\n"
            "    import json\n"
            "    out = {}\n"
            "    for name, expr in exprs.items():\n"
            "        try:\n"
            "            value = eval(expr, globals())\n"
            "            out[name] = None if value is None else float(value)\n"
            "        except Exception as exc:  # reported as a problem of that key\n"
            "            out[name] = f'{type(exc).__name__}: {exc}'\n"
            f"    print({_PROBE_MARK!r} + json.dumps(out))\n"
            f"__flexctl_probe({exprs!r})\n"
            "del __flexctl_probe\n")


def _insert_probes(nb, keys) -> list[str]:
    """Insert the probe cells of ``keys`` into ``nb`` (in place); return the problems (a key whose
    ``after`` text is in no code cell)."""
    from nbformat.v4 import new_code_cell

    problems, groups = [], {}
    for key in keys:
        at = len(nb.cells) - 1
        if key.after is not None:
            hits = [i for i, c in enumerate(nb.cells) if c.cell_type == "code" and key.after in c.source]
            if not hits:
                problems.append(f"key number {key.name!r}: no code cell contains {key.after!r}")
                continue
            at = hits[0]
        groups.setdefault(at, []).append(key)
    for at in sorted(groups, reverse=True):
        cell = new_code_cell(_probe_source(groups[at]))
        cell.metadata[_PROBE_META] = True
        nb.cells.insert(at + 1, cell)
    return problems


def _take_probes(nb) -> dict:
    """Remove the probe cells from ``nb`` (in place); return the values they printed."""
    values = {}
    for cell in nb.cells:
        if cell.get("metadata", {}).get(_PROBE_META):
            for o in cell.get("outputs", []):
                if o.output_type == "stream" and o.name == "stdout":
                    for line in o.text.splitlines():
                        if line.startswith(_PROBE_MARK):
                            values.update(json.loads(line[len(_PROBE_MARK):]))
    nb.cells = [c for c in nb.cells if not c.get("metadata", {}).get(_PROBE_META)]
    return values


def measure(nb, keys, fast: bool = True, timeout: int = CELL_TIMEOUT):
    """Execute ``nb`` (in place, as :func:`execute`) and measure its key numbers on the way.

    Each key's expression is evaluated in the lab's kernel right after the first code cell whose
    source contains ``key.after`` (after the last cell if None), by a probe cell inserted for the
    run and removed afterwards: ``nb`` ends with exactly its own cells and their fresh outputs.
    Returns ``(seconds, values, problems)``: values by key name (a float, None, or the text of the
    exception the expression raised).
    """
    problems = _insert_probes(nb, keys)
    try:
        seconds = execute(nb, fast=fast, timeout=timeout)
    finally:
        values = _take_probes(nb)
    return seconds, values, problems


def check_keys(values: dict, keys) -> list[str]:
    """Problems of the measured key numbers: missing, an exception, NaN, or outside [lo, hi]."""
    problems = []
    for key in keys:
        v = values.get(key.name, "not measured")
        if v is None and key.optional:
            continue
        if not isinstance(v, float) or math.isnan(v):
            problems.append(f"key number {key.name!r} ({key.expr}): {v!r}")
        elif not key.lo <= v <= key.hi:
            problems.append(f"key number {key.name!r} = {v:.10g}, outside [{key.lo:.10g}, {key.hi:.10g}] "
                            f"({key.why})")
    return problems


# ------------------------------------------------------------------ comparison
def _outputs(cell):
    """The kinds of a cell's outputs: stdout streams merged, stderr dropped, rich outputs by MIME
    types (a figure is ``display_data:image/png,text/plain``), errors as ``error`` with their text."""
    out = []
    for o in cell.get("outputs", []):
        if o.output_type == "stream":
            if o.name != "stdout":
                continue
            if not out or out[-1][0] != "stream:stdout":
                out.append(("stream:stdout", ""))
        elif o.output_type == "error":
            out.append(("error", f"{o.ename}: {o.evalue}"))
        else:
            out.append((f"{o.output_type}:{','.join(sorted(o.data))}", ""))
    return out


def check_outputs(committed, fresh, values=None, keys=()) -> list[str]:
    """Problems of the committed notebook against a fresh (fast) run of it; empty if none.

    Compared: the code hash, mode and execution order of the committed notebook; the code cells of
    both; no error output in either; per code cell the same kinds of outputs (stdout, figures,
    rich outputs by MIME type). Never the printed text. With ``keys``, the key numbers ``values``
    measured in the fresh run (:func:`measure`) must lie within their tolerances.
    """
    problems = []
    meta = committed.metadata.get("flexctl", {})
    if meta.get("code_sha256") != code_hash(committed):
        problems.append("code cells changed since the outputs were generated: run "
                        "`python notebooks/run_all.py`")
    if meta.get("mode") != "full":
        problems.append(f"committed outputs are from mode {meta.get('mode')!r}, not 'full'")
    code = [c for c in committed.cells if c.cell_type == "code"]
    counts = [c.get("execution_count") for c in code]
    if counts != list(range(1, len(code) + 1)):
        problems.append(f"execution counts {counts} are not one top-to-bottom run")
    fresh_code = [c for c in fresh.cells if c.cell_type == "code"]
    if [c.source for c in code] != [c.source for c in fresh_code]:
        problems.append("the fresh run has different code cells")
        return problems
    for k, (c, f) in enumerate(zip(code, fresh_code, strict=True), 1):
        oc, of = _outputs(c), _outputs(f)
        where = f"code cell {k} ({c.source.splitlines()[0][:60] if c.source else ''!r})"
        for (kind, text), run in [(o, "committed") for o in oc] + [(o, "fresh run") for o in of]:
            if kind == "error":
                problems.append(f"{where}: error output in the {run}: {text}")
        kinds_c, kinds_f = [o[0] for o in oc], [o[0] for o in of]
        if kinds_c != kinds_f:
            problems.append(f"{where}: outputs {kinds_c} committed vs {kinds_f} in the fresh run")
    if keys:
        problems += check_keys(values or {}, keys)
    return problems


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("names", nargs="*", help="notebook name prefixes (default: all)")
    parser.add_argument("--check", action="store_true",
                        help="fast run: check the committed outputs and the key numbers, write nothing")
    parser.add_argument("--fast", action="store_true",
                        help="run in fast mode and write the outputs (for a quick look; not for commits)")
    args = parser.parse_args(argv)
    paths = notebook_paths(args.names)
    if not paths:
        print("no notebook matches", args.names, file=sys.stderr)
        return 2
    status = 0
    total = 0.0
    for path in paths:
        committed = nbformat.read(path, as_version=4)
        nb = nbformat.read(path, as_version=4)
        if args.check:
            keys = KEYS.get(path.stem, ())
            seconds, values, problems = measure(nb, keys, fast=True)
            problems += check_outputs(committed, nb, values, keys)
            total += seconds
            print(f"{path.name}: {seconds:6.1f} s (fast) "
                  f"{'OK' if not problems else 'STALE'}, {len(keys)} key numbers", flush=True)
            for p in problems:
                print("   -", p)
            status |= bool(problems)
        else:
            seconds = execute(nb, fast=args.fast)
            total += seconds
            finalize(nb, "fast" if args.fast else "full")
            nbformat.write(nb, path)
            size = path.stat().st_size / 1024
            print(f"{path.name}: {seconds:6.1f} s ({'fast' if args.fast else 'full'}), "
                  f"{size:.0f} KiB written", flush=True)
    print(f"total {total:.1f} s")
    return status


if __name__ == "__main__":
    sys.exit(main())
