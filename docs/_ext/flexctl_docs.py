"""Generate the parts of the flexctl docs that come from the code and the labs.

Run at Sphinx's ``config-inited`` (before the source files are collected), it writes into
``docs/_generated/`` (ignored by git):

* ``api.rst`` — one autosummary table per group of ``flexctl.__all__`` (the groups are the
  comments of the ``__all__`` list in ``flexctl/__init__.py``), documented by the top-level
  names ``flexctl.X``;
* ``labs/NN_*.ipynb`` — the labs (``notebooks/``) with their stored outputs, rendered by
  myst-nb: by default the **student edition** (every cell tagged ``solution`` removed, by
  ``notebooks/make_student.py``'s :func:`student_version`, the same copy students get); with the
  Sphinx tag ``instructor`` (``python -m sphinx -t instructor ...``) the **instructor edition**,
  the committed notebooks with their solutions;
* ``gallery.rst`` and ``gallery/*.png`` — the figures of ``notebooks/figures/`` and every
  PNG stored in a lab of that edition, each linked to its lab.

Files are rewritten only when their content changes, so an incremental build stays incremental.
"""

from __future__ import annotations

import base64
import hashlib
import re
from pathlib import Path

__all__ = ["setup", "api_groups", "lab_figures", "escape_bars", "edition", "count_word"]

#: Lab notebooks rendered in the docs (the pattern of ``notebooks/run_all.py``).
LAB_GLOB = "[0-9][0-9]_*.ipynb"
#: The Sphinx tag (``-t instructor``) of the instructor edition: the labs with their solutions.
INSTRUCTOR_TAG = "instructor"
_WORDS = ("no", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten",
          "eleven", "twelve")


def count_word(n: int) -> str:
    """``n`` in words up to twelve ("eight"), else digits."""
    return _WORDS[n] if 0 <= n < len(_WORDS) else str(n)


def edition(nb, instructor: bool = False):
    """The lab as the docs show it: the student version (solution cells removed) by default, the
    committed notebook itself for the instructor edition."""
    if instructor:
        return nb
    import importlib.util
    import sys

    name = "flexctl_make_student"
    module = sys.modules.get(name)
    if module is None:
        path = Path(__file__).resolve().parents[2] / "notebooks" / "make_student.py"
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return module.student_version(nb)


def _write(path: Path, data: bytes | str) -> None:
    """Write ``data`` to ``path`` unless the file already holds exactly that."""
    raw = data.encode("utf-8") if isinstance(data, str) else data
    if path.exists() and path.read_bytes() == raw:
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(raw)


def api_groups(init_file: Path, public: list[str]) -> list[tuple[str, list[str]]]:
    """(group title, names) in the order of ``__all__``; groups from its comment lines.

    Names of ``public`` missing from the parsed list (or all of them, if ``__all__`` cannot be
    parsed as one bracketed list) go to a last group "Other", so nothing public is left out.
    """
    text = init_file.read_text(encoding="utf-8")
    match = re.search(r"^__all__\s*=\s*\[(.*?)^\]", text, flags=re.S | re.M)
    groups: list[tuple[str, list[str]]] = []
    seen: set[str] = set()
    if match:
        title = "General"
        for line in match.group(1).splitlines():
            line = line.strip()
            if line.startswith("#"):
                title = line.lstrip("# ").strip()
                title = title[0].upper() + title[1:] if title else "General"
                continue
            for name in re.findall(r"[\"']([A-Za-z_][A-Za-z0-9_]*)[\"']", line):
                if name in public and name not in seen:
                    if not groups or groups[-1][0] != title:
                        groups.append((title, []))
                    groups[-1][1].append(name)
                    seen.add(name)
    rest = [n for n in public if n not in seen]
    if rest:
        groups.append(("Other", rest))
    return groups


#: ``|x|`` (an absolute value in a plain-text docstring), which reST would read as a
#: substitution reference.
_BARS = re.compile(r"(?<![\\\w|])\|(?=[^\s|])([^|`]*?[^\s|\\])\|(?![\w|])( *)")
_CODE = re.compile(r"(``.+?``|:\w+:`.+?`|`.+?`_?)")


def _escaped(m) -> str:
    # two backslashes more; in a column of a simple table, two of the spaces after it less
    spaces = m.group(2)
    return "\\|" + m.group(1) + "\\|" + (spaces[2:] if len(spaces) >= 3 else spaces)


def escape_bars(lines: list[str]) -> list[str]:
    """Escape the bars of ``|x|`` in docstring lines, outside math and code.

    flexctl's docstrings write absolute values as in plain text (``|τ|``, ``|σ| ≥ 1``) so that
    ``help()`` reads well; reST would take ``|τ|`` for an undefined substitution. Lines of a
    ``.. math::`` directive, inline ``:math:`` roles and literals are left as they are.
    """
    out = []
    math_indent = None
    for line in lines:
        stripped = line.lstrip()
        indent = len(line) - len(stripped)
        if math_indent is not None:
            if not stripped or indent > math_indent:
                out.append(line)
                continue
            math_indent = None
        if stripped.startswith(".. math::"):
            math_indent = indent
            out.append(line)
            continue
        parts = _CODE.split(line)
        out.append("".join(part if k % 2 else _BARS.sub(_escaped, part)
                           for k, part in enumerate(parts)))
    return out


def data_doc(name: str, obj) -> list[str] | None:
    """The ``#:`` comment lines documenting the constant ``flexctl.<name>`` in its own module.

    A constant re-exported by ``flexctl`` would otherwise show the docstring of its *type*
    (``tuple``'s for ``flexctl.SHAPES``). The defining module is found among the loaded
    ``flexctl.*`` modules (so it survives moving modules into subpackages); None if no module
    documents it.
    """
    import sys

    from sphinx.pycode import ModuleAnalyzer

    attr = name.rsplit(".", 1)[-1]
    for modname in sorted(m for m in list(sys.modules) if m.startswith("flexctl.")):
        module = sys.modules[modname]
        if getattr(module, attr, None) is not obj:
            continue
        try:
            docs = ModuleAnalyzer.for_module(modname).find_attr_docs()
        except Exception:  # noqa: BLE001 - a module without source: try the next one
            continue
        if ("", attr) in docs:
            return list(docs[("", attr)])
    return None


def _process_docstring(app, what, name, obj, options, lines):
    if what == "data" and name.startswith("flexctl."):
        doc = data_doc(name, obj)
        lines[:] = doc if doc is not None else []
    lines[:] = escape_bars(lines)


def _api_rst(groups) -> str:
    lines = ["API reference", "=============", "",
             "Every public name of flexctl, as ``flexctl.<name>`` (the list is ``flexctl.__all__``;",
             "``import flexctl`` loads the modules lazily, on first use of a name).", "",
             ".. currentmodule:: flexctl", ""]
    for title, names in groups:
        lines += [title, "-" * len(title), "", ".. autosummary::", "   :toctree: api", ""]
        lines += [f"   {n}" for n in names]
        lines.append("")
    return "\n".join(lines)


def lab_figures(nb) -> list[tuple[int, str, bytes]]:
    """(cell index, nearest heading above, PNG bytes) of every stored figure of a notebook."""
    out = []
    heading = ""
    for k, cell in enumerate(nb.cells):
        if cell.cell_type == "markdown":
            for line in cell.source.splitlines():
                if line.startswith("#"):
                    heading = line.lstrip("#").strip()
            continue
        if cell.cell_type != "code":
            continue
        for o in cell.get("outputs", []):
            png = o.get("data", {}).get("image/png")
            if png:
                out.append((k, heading, base64.b64decode(png)))
    return out


def _title(nb) -> str:
    first = nb.cells[0].source.splitlines()[0] if nb.cells else ""
    return first.lstrip("#").strip()


def generate(app, config=None) -> None:
    import nbformat

    import flexctl

    docs = Path(app.confdir)
    root = docs.parent
    gen = docs / "_generated"
    init_file = Path(flexctl.__file__)
    public = [n for n in flexctl.__all__ if not n.startswith("__")]
    _write(gen / "api.rst", _api_rst(api_groups(init_file, public)))
    for stale in (gen / "api").glob("flexctl.*.rst"):      # stubs of names no longer public
        if stale.stem[len("flexctl."):] not in public:
            stale.unlink()

    labs = sorted((root / "notebooks").glob(LAB_GLOB))
    figures = sorted((root / "notebooks" / "figures").glob("*.png"))
    g = ["Gallery", "=======", "",
         "The figures of the README (written by ``flexctl compare`` and ``flexctl analyze``, in",
         "``notebooks/figures/``), then every figure stored in the labs, each under its lab and the",
         "section it belongs to.", ""]
    sub = "Paper reproduction (``notebooks/figures/``)"
    g += [sub, "-" * len(sub), ""]
    for path in figures:
        _write(gen / "gallery" / path.name, path.read_bytes())
        g += [f".. figure:: gallery/{path.name}", "   :width: 48%", "",
              f"   ``{path.name}``", ""]
    instructor = app.tags.has(INSTRUCTOR_TAG)
    written = set()
    for path in labs:
        nb = edition(nbformat.read(path, as_version=4), instructor)
        _write(gen / "labs" / path.name, nbformat.writes(nb) + "\n")
        title = _title(nb)
        g += [title, "-" * len(title), "", f"From :doc:`labs/{path.stem}`.", ""]
        for i, (cell, heading, png) in enumerate(lab_figures(nb), 1):
            name = f"{path.stem}_{i:02d}.png"
            _write(gen / "gallery" / name, png)
            written.add(name)
            digest = hashlib.sha1(png).hexdigest()[:8]
            lab = title.split("—")[0].strip()
            g += [f".. figure:: gallery/{name}", "   :width: 48%", "",
                  f"   {lab}, *{heading or title}* (code cell {cell}, figure {i}, ``{digest}``)", ""]
    for stale in (gen / "gallery").glob("[0-9][0-9]_*.png"):   # figures of the other edition
        if stale.name not in written:
            stale.unlink()
    _write(gen / "gallery.rst", "\n".join(g))
    # the lab index: one toctree entry per committed lab
    which = (["**Instructor edition**: each lab ends with the solutions of its exercises and design",
              "task (the cells tagged ``solution``). The public site is the student edition, without them",
              "(``python -m sphinx -W --keep-going -b html docs docs/_build/html``)."] if instructor else
             ["**Student edition**: the labs without their solutions (the cells tagged ``solution`` are",
              "removed, as in ``python notebooks/make_student.py``). Instructors build the edition with",
              "the solutions with ``python -m sphinx -t instructor -W --keep-going -b html docs",
              "docs/_build/instructor``."])
    t = ["Teaching labs", "=============", "",
         f"The {count_word(len(labs))} labs, rendered from the committed notebooks with their stored outputs",
         "(one full run of ``python notebooks/run_all.py``; the docs build runs no notebook).",
         "Sliders (ipywidgets) need a live kernel: open the notebook in Jupyter to use them.", "",
         *which, "", ".. toctree::", "   :maxdepth: 1", ""]
    t += [f"   labs/{p.stem}" for p in labs]
    _write(gen / "labs.rst", "\n".join(t) + "\n")


def setup(app):
    app.connect("config-inited", generate)
    # after numpydoc (priority 500) has turned the sections into reST
    app.connect("autodoc-process-docstring", _process_docstring, priority=600)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
