"""Write the student version of the teaching labs: every cell tagged ``solution`` removed.

Usage (from the repository root)::

    python notebooks/make_student.py                   # all labs -> notebooks/student/NN_*.ipynb
    python notebooks/make_student.py 04 05             # only the labs whose names start with 04, 05
    python notebooks/make_student.py --out DIR         # somewhere else
    python notebooks/make_student.py --clear-outputs   # also drop the outputs (students run it all)

The committed labs in ``notebooks/`` are the instructor version: one source, with the solutions
in cells tagged ``solution`` after the exercises. The student copies keep every other cell as it
is (sources, and the outputs of the committed full run unless ``--clear-outputs``); their metadata
``flexctl.variant`` is "student" and ``flexctl.code_sha256`` is the hash of their own code cells.
``notebooks/student/`` is not committed: run this command to hand the labs out. The labs need no
file beside them (they import flexctl only), so the copies run from any folder.
"""

from __future__ import annotations

import argparse
import copy
import importlib.util
import sys
from pathlib import Path

import nbformat

HERE = Path(__file__).resolve().parent
#: Tag of the cells that the student version leaves out.
SOLUTION_TAG = "solution"
DEFAULT_OUT = HERE / "student"

_spec = importlib.util.spec_from_file_location("run_all", HERE / "run_all.py")
run_all = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(run_all)


def is_solution(cell) -> bool:
    """True for a cell tagged ``solution``."""
    return SOLUTION_TAG in cell.get("metadata", {}).get("tags", [])


def student_version(nb, clear_outputs: bool = False):
    """A copy of ``nb`` without its solution cells (and, optionally, without outputs)."""
    out = copy.deepcopy(nb)
    out.cells = [c for c in out.cells if not is_solution(c)]
    if clear_outputs:
        for cell in out.cells:
            if cell.cell_type == "code":
                cell.outputs = []
                cell.execution_count = None
        out.metadata.pop("widgets", None)
    meta = dict(out.metadata.get("flexctl", {}))
    meta.update(variant="student", code_sha256=run_all.code_hash(out),
                generator="python notebooks/make_student.py")
    if clear_outputs:
        meta["mode"] = "no outputs"
    out.metadata["flexctl"] = meta
    nbformat.validate(out)
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("names", nargs="*", help="lab name prefixes (default: all)")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output folder (default: %(default)s)")
    parser.add_argument("--clear-outputs", action="store_true", help="drop every output")
    args = parser.parse_args(argv)
    paths = run_all.notebook_paths(args.names)
    if not paths:
        print("no notebook matches", args.names, file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    for path in paths:
        nb = nbformat.read(path, as_version=4)
        student = student_version(nb, clear_outputs=args.clear_outputs)
        target = args.out / path.name
        nbformat.write(student, target)
        removed = len(nb.cells) - len(student.cells)
        print(f"{path.name}: {removed} solution cells removed -> {target}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
