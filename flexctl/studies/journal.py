"""The durable journal of a sweep folder: the manifest, the metrics CSV, atomic writes (issue 14).

:func:`flexctl.sweep` with ``out`` records each finished chunk here before it counts as done:
its rows are appended to ``sweep_metrics.csv`` as whole lines with fsync (:func:`append_lines`,
truncated back on failure), then ``sweep_manifest.json`` (the study's parameters, seed, chunks
done, CSV length, NPZ index) is rewritten through a temporary file and a rename
(:func:`atomic_write`), Ctrl-C held meanwhile (:class:`Deferred`). :class:`SweepFiles` keeps the
three consistent and reads back the rows of the chunks done for :func:`flexctl.resume_sweep`.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
import signal
import threading
import time
import uuid
from pathlib import Path

import numpy as np

from ..plant.model import FlexibleLink, paper_link
from ..plant.params import LinkParams

__all__ = ["CSV_NAME", "MANIFEST_NAME", "FIGURE_NAME", "FORMAT", "SweepFiles", "atomic_write",
           "append_lines", "Deferred", "read_manifest", "link_spec", "link_from_spec", "points_hash"]

#: Files of a sweep folder.
CSV_NAME = "sweep_metrics.csv"
MANIFEST_NAME = "sweep_manifest.json"
FIGURE_NAME = "sweep.png"
#: The manifest's format tag.
FORMAT = "flexctl-sweep/1"

_os_write = os.write      # indirection: the tests simulate a full disk here




def fsync_dir(path: Path):
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def atomic_write(path: Path, write):
    """Write ``path`` by ``write(binary file)`` into a temporary file, fsync, rename."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        try:
            tmp.unlink()
        except OSError:
            pass
        raise OSError(f"cannot write {str(path)!r}: {exc.strerror or exc}") from exc
    fsync_dir(path.parent)


def append_lines(path: Path, data: bytes, size: int):
    """Append ``data`` (whole lines) to ``path`` with fsync; on failure truncate back to ``size``."""
    fd = os.open(path, os.O_WRONLY | os.O_APPEND)
    try:
        view = memoryview(data)
        while view:
            k = _os_write(fd, view)
            view = view[k:]
        os.fsync(fd)
    except OSError as exc:
        try:
            os.ftruncate(fd, size)
            os.fsync(fd)
        except OSError:
            pass
        raise OSError(f"cannot append to {str(path)!r}: {exc.strerror or exc}; it keeps the chunks "
                      "finished before this one") from exc
    finally:
        os.close(fd)


def csv_text(rows, columns, header=True):
    from ..studies.reporting import table_text

    text = table_text(rows, "csv", columns)
    return text if header else text.split("\n", 1)[1]


def parse_cell(column, text):
    if column in ("controller", "error"):
        return text
    if column == "point":
        return int(text)
    if column == "diverged":
        return text == "True"
    return float(text) if text != "" else math.nan


class Deferred:
    """Hold Ctrl-C while a chunk is committed (CSV lines + manifest), then deliver it."""

    def __enter__(self):
        self.hit = False
        self.old = None
        if threading.current_thread() is threading.main_thread():
            self.old = signal.signal(signal.SIGINT, self._handler)
        return self

    def _handler(self, signum, frame):
        self.hit = True

    def __exit__(self, *exc):
        if self.old is not None:
            signal.signal(signal.SIGINT, self.old)
            if self.hit and callable(self.old):
                self.old(signal.SIGINT, None)
        return False


def link_spec(link):
    if link.is_printed:
        return {"printed": True, "name": link.name}
    return {"printed": False, "params": link.params.as_dict(), "n_modes": link.n_modes,
            "shapes": link.shapes, "payload": link.payload, "name": link.name}


def link_from_spec(spec):
    if spec.get("printed"):
        return paper_link(spec.get("name", "link"))
    return FlexibleLink(LinkParams(**spec["params"]), spec["n_modes"], spec["shapes"], spec["payload"],
                        spec.get("name", "link"))


def points_hash(points):
    h = hashlib.sha256()
    for k, v in points.items():
        h.update(k.encode())
        h.update(np.ascontiguousarray(v, dtype=float).tobytes())
    return h.hexdigest()


def read_manifest(path: Path):
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ValueError(f"cannot read the sweep manifest {str(path)!r}: {exc.strerror or exc}.") from exc
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"the sweep manifest {str(path)!r} is not valid JSON ({exc}).") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ValueError(f"{str(path)!r} is not a flexctl sweep manifest (format {FORMAT!r}).")
    return data


class SweepFiles:
    """The sweep folder: manifest, CSV and NPZ index, kept consistent chunk by chunk."""

    def __init__(self, outdir: Path):
        self.dir = outdir
        self.csv = outdir / CSV_NAME
        self.manifest_path = outdir / MANIFEST_NAME
        self.figure = outdir / FIGURE_NAME
        self.manifest = None

    def check_paths(self):
        for p in (self.csv, self.manifest_path, self.figure):
            if p.is_dir():
                raise ValueError(f"output path {str(p)!r} is a directory; the sweep writes a file there.")

    def start(self, study, link, points, columns, tasks, overwrite):
        self.check_paths()
        if self.manifest_path.exists() and not overwrite:
            try:
                old = read_manifest(self.manifest_path)
            except ValueError as exc:
                raise ValueError(f"{exc} Remove it or pass overwrite=True (--overwrite).") from None
            if old.get("status") != "complete":
                raise ValueError(
                    f"{str(self.dir)!r} holds an unfinished sweep ({len(old.get('done', []))} of "
                    f"{len(old.get('tasks', []))} chunks done): finish it with flexctl sweep --resume "
                    f"{self.dir} (flexctl.resume_sweep), or pass overwrite=True (--overwrite) to replace "
                    "it.")
        for p in [self.csv, self.figure, self.manifest_path, *self.dir.glob("series_*_*.npz")]:
            try:
                p.unlink()
            except FileNotFoundError:
                pass
            except OSError as exc:
                raise ValueError(f"cannot replace the older sweep file {str(p)!r}: "
                                 f"{exc.strerror or exc}.") from exc
        header = csv_text([], columns).encode()
        atomic_write(self.csv, lambda fh: fh.write(header))
        self.manifest = {
            "format": FORMAT, "run_id": uuid.uuid4().hex, "status": "running",
            "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "study": study,
            "link": link_spec(link), "points_hash": points_hash(points), "columns": columns,
            "tasks": [{"controller": t["controller"], "start": t["rows"].start, "stop": t["rows"].stop}
                      for t in tasks],
            "done": [], "csv_bytes": len(header), "series": {},
        }
        self.write_manifest()

    def write_manifest(self):
        data = (json.dumps(self.manifest, indent=1) + "\n").encode()
        atomic_write(self.manifest_path, lambda fh: fh.write(data))

    def commit(self, i, rows, columns, npz):
        """Append chunk ``i``'s rows to the CSV, then record it in the manifest."""
        data = csv_text(rows, columns, header=False).encode()
        size = self.manifest["csv_bytes"]
        append_lines(self.csv, data, size)
        self.manifest["done"].append(i)
        self.manifest["csv_bytes"] = size + len(data)
        if npz:
            t = self.manifest["tasks"][i]
            self.manifest["series"][Path(npz).name] = {"controller": t["controller"],
                                                       "points": [t["start"], t["stop"]]}
        self.write_manifest()

    def finish(self, rows, columns):
        data = csv_text(rows, columns).encode()
        atomic_write(self.csv, lambda fh: fh.write(data))
        self.manifest["status"] = "complete"
        self.manifest["csv_bytes"] = len(data)
        self.write_manifest()

    def read_done_rows(self, columns):
        """Rows of the chunks the manifest says are done (the CSV cut to its recorded length)."""
        try:
            size = self.csv.stat().st_size
        except OSError as exc:
            raise ValueError(f"cannot read the sweep table {str(self.csv)!r}: "
                             f"{exc.strerror or exc}.") from exc
        want = self.manifest["csv_bytes"]
        if size < want:
            raise ValueError(f"the sweep table {str(self.csv)!r} is shorter ({size} bytes) than its "
                             f"manifest records ({want} bytes): it was changed; cannot resume.")
        if size > want:              # a chunk appended but not recorded: drop it, it runs again
            with open(self.csv, "r+b") as fh:
                fh.truncate(want)
                fh.flush()
                os.fsync(fh.fileno())
        text = self.csv.read_bytes().decode("utf-8")
        reader = csv.reader(io.StringIO(text))
        header = next(reader, None)
        if header != columns:
            raise ValueError(f"the columns of {str(self.csv)!r} differ from its manifest's; cannot "
                             "resume.")
        return [{c: parse_cell(c, v) for c, v in zip(columns, rec, strict=True)} for rec in reader]
