"""Work in forked processes: figures saved or drawn side by side, and the drawer process.

:func:`flexctl.compare` saves Figs. 4–7 in several processes (:func:`run_pulled`: each takes the
next figure when free) and, when the caller does not keep the figures (``keep_figures=False``,
the CLI), draws them there too, in a :class:`Drawer`: a process forked early that imports
matplotlib and the plotting modules while the caller imports and simulates, then draws and saves
the figures with a child of its own (:func:`save_compare_figures`). A child's exception is
raised in the caller.

This module imports nothing heavy at import time (``flexctl compare`` forks the drawer before it
imports the simulation's modules).
"""

from __future__ import annotations

import contextlib
import os
import sys

__all__ = ["can_fork", "run_shares", "run_pulled", "Drawer", "early_drawer", "claim_drawer",
           "save_compare_figures", "import_plots"]

#: The drawer started by :func:`early_drawer`, waiting for the next comparison of this process.
_pending = None


def can_fork() -> bool:
    """Whether work can go to forked children of this process.

    Only with the fork start method (not on Windows), no other thread in this process (a fork
    copies only the calling one) and matplotlib not imported or on the Agg backend (the CLI's; no
    GUI state to inherit).
    """
    import multiprocessing as mp
    import threading

    mpl = sys.modules.get("matplotlib")
    return ("fork" in mp.get_all_start_methods() and threading.active_count() == 1
            and (mpl is None or mpl.get_backend().lower() == "agg"))


def _send_outcome(conn, task) -> None:
    """Send ``task()`` or the exception it raised through ``conn``; never raise (a forked child's end)."""
    try:
        try:
            out = task()
        except BaseException as exc:  # noqa: BLE001 - handed to the parent, which raises it
            out = exc
        try:
            conn.send(out)
        except (BrokenPipeError, ConnectionResetError):   # the parent is gone (it raised)
            pass
        except Exception as exc:  # noqa: BLE001 - a result or an exception that does not pickle
            bad = out if isinstance(out, BaseException) else exc
            conn.send(RuntimeError(f"{type(bad).__name__}: {bad}"))
    except BaseException:  # noqa: BLE001 - interrupted, or the parent is gone: exit quietly
        pass
    finally:
        conn.close()


def _received(conn, proc, what: str):
    """The outcome a forked child sent (its exception raised), or RuntimeError if it died."""
    try:
        got = conn.recv()
    except EOFError:
        proc.join()
        got = RuntimeError(f"the process {what} exited with status {proc.exitcode}")
    if isinstance(got, BaseException):
        raise got
    return got


def run_shares(tasks: list, side_task=None, what: str = "saving figures"):
    """Run ``tasks[1:]`` in forked children and ``side_task`` then ``tasks[0]`` here.

    Returns (the tasks' results in order, ``side_task()``'s result or None). A child's exception
    is raised here (``what`` names the work in the message of a child that died), after every
    child has ended. The caller checks :func:`can_fork` first.
    """
    import multiprocessing as mp

    ctx = mp.get_context("fork")
    children = []
    for task in tasks[1:]:
        recv, send = ctx.Pipe(duplex=False)
        proc = ctx.Process(target=_send_outcome, args=(send, task), daemon=True)
        proc.start()
        send.close()
        children.append((proc, recv))
    try:
        side = side_task() if side_task else None
        results = [tasks[0]()] + [_received(recv, proc, what) for proc, recv in children]
    finally:
        for proc, recv in children:
            recv.close()
            proc.join()
    return results, side


def run_pulled(items: list, work, processes: int, side_task=None, what: str = "saving figures"):
    """``work(item)`` for every item, in ``processes`` processes that each take the next item when free.

    This process and ``processes - 1`` forked children (:func:`run_shares`; this one runs
    ``side_task`` first) share a counter: the items go in order to whichever process is free,
    so a process slowed down (a busy machine) takes fewer. A process whose ``work`` raises takes
    the rest away (the others stop after their current item). Returns ({item: result}, side).
    """
    import multiprocessing as mp

    taken = mp.get_context("fork").Value("i", 0)

    def take_and_work():
        done = {}
        while True:
            with taken.get_lock():
                i = taken.value
                taken.value = i + 1
            if i >= len(items):
                return done
            try:
                done[items[i]] = work(items[i])
            except BaseException:
                with taken.get_lock():
                    taken.value = len(items)
                raise

    results, side = run_shares([take_and_work] * processes, side_task, what)
    return {item: r for part in results for item, r in part.items()}, side


def import_plots() -> None:
    """Import what drawing Figs. 4–7 takes (matplotlib.pyplot, the plotting modules: ~0.4 s)."""
    import matplotlib.pyplot  # noqa: F401

    from ..sim import metrics  # noqa: F401 - Fig. 4's settling marks
    from . import plots, reporting  # noqa: F401


def _warm_up() -> None:
    """A drawer's imports: matplotlib on Agg (it only writes files), then :func:`import_plots`.

    Then ``gc.freeze()``: the garbage collector no longer scans the modules' objects while the
    figures are drawn (measured: 0.06 → 0.02 s of collections per plant's four figures).
    """
    import gc

    import matplotlib

    if matplotlib.get_backend().lower() != "agg":
        matplotlib.use("Agg")
    import_plots()
    gc.freeze()


def _serve(jobs, results, parent_ends) -> None:
    """A drawer's life: import, wait for one job ``(function, args)``, send its outcome, exit.

    ``parent_ends`` (the caller's ends of the two pipes, inherited by the fork) are closed first.
    A ``None`` message or EOF instead of a job: the caller stopped before the figures; exit.
    """
    for conn in parent_ends:
        conn.close()
    try:
        _warm_up()
        failed = None
    except BaseException as exc:  # noqa: BLE001 - raised in the caller with the job's outcome
        failed = exc
    try:
        job = jobs.recv()
    except BaseException:  # noqa: BLE001 - EOF or interrupted: no job
        job = None
    finally:
        jobs.close()
    if job is None:
        results.close()
        return
    func, args = job

    def task():
        if failed is not None:
            raise failed
        return func(*args)

    _send_outcome(results, task)


class Drawer:
    """A forked process that imports the plotting modules now and runs one job later.

    Start it early (:func:`early_drawer`), while this process imports and simulates; :meth:`run`
    sends it the job and returns its result. Single use; :meth:`close` ends it.
    """

    def __init__(self):
        import multiprocessing as mp

        ctx = mp.get_context("fork")
        jobs_recv, self._jobs = ctx.Pipe(duplex=False)
        self._results, results_send = ctx.Pipe(duplex=False)
        self._sent = False
        # not a daemon: it forks children of its own (save_compare_figures)
        self._proc = ctx.Process(target=_serve, args=(jobs_recv, results_send, (self._jobs, self._results)),
                                 daemon=False)
        self._proc.start()
        jobs_recv.close()
        results_send.close()

    def run(self, func, args: tuple, side_task=None):
        """``func(*args)`` in the drawer and ``side_task()`` here meanwhile: (both results).

        ``func`` must be importable by name (it is pickled with its arguments). The drawer's
        exception is raised here; a drawer that died raises RuntimeError.
        """
        self._sent = True
        try:
            self._jobs.send((func, args))
        except OSError:                        # it died before the job (BrokenPipeError)
            pass
        side = side_task() if side_task else None
        return _received(self._results, self._proc, "drawing figures"), side

    def close(self) -> None:
        """End the drawer: without a job it exits at once; with one, when the job is done."""
        if not self._sent and not self._jobs.closed:
            # "no job": not only EOF, since processes forked later (a pool) share the pipe's end
            with contextlib.suppress(OSError):
                self._jobs.send(None)
        self._jobs.close()
        self._results.close()
        self._proc.join()


@contextlib.contextmanager
def early_drawer():
    """Start a :class:`Drawer` now, for the next ``compare(keep_figures=False)`` of this process.

    The CLI enters this first thing (numpy imported, not the simulation's modules): the drawer's
    imports run beside this process's. Yields the drawer, or None (no fork, fewer than two
    cores: the figures are drawn in this process). The drawer is closed on exit.
    """
    global _pending
    drawer = Drawer() if (os.cpu_count() or 1) >= 2 and can_fork() else None
    _pending = drawer
    try:
        yield drawer
    finally:
        _pending = None
        if drawer is not None:
            drawer.close()


def claim_drawer(processes: int):
    """The drawer for a comparison, and whether the caller owns it: ``(drawer or None, owned)``.

    :func:`early_drawer`'s if one waits (taken; ``early_drawer`` closes it), else a new one when
    ``processes`` >= 2 and :func:`can_fork` (owned: the caller closes it), else ``(None, False)``.
    """
    global _pending
    if _pending is not None:
        drawer, _pending = _pending, None
        return drawer, False
    if processes >= 2 and can_fork():
        return Drawer(), True
    return None, False


def save_compare_figures(responses: dict, plants, controllers, reference, band, lengths, out,
                         fig_formats, processes: int) -> list:
    """Draw and save Figs. 4–7 in ``processes`` processes (this one and forked children).

    Parameters as :func:`flexctl.studies.plots.compare_figures`, plus the folder ``out``, the
    figure formats and the number of processes, each drawing and saving the next figure when
    free (:func:`run_pulled`). Returns the paths, in the order of ``compare_figures``.
    """
    from .plots import _compare_figure_makers
    from .reporting import save_figure

    makers = _compare_figure_makers(responses, plants, controllers, reference, band, lengths)
    names = list(makers)

    def draw_and_save(name):                 # not closed: the process exits when its figures are saved
        return save_figure(makers[name](), out, name, fig_formats)

    done, _ = run_pulled(names, draw_and_save, max(1, min(processes, len(names))), what="drawing figures")
    return [p for name in names for p in done[name]]
