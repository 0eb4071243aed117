"""Run the search's lanes on every core, with the same plan whatever the core count.

The arrangement search is split into :data:`LANES` lanes, a number fixed here and not by
the machine: each lane is its own seeded stream of candidates (:class:`sgmo.search.
ArrangementSearch` with ``lane=k``) with its own budget of counted work, so what a lane
finds depends on the input, the options and the seed only. The lanes run one after the
other in this process (``jobs=1``) or in a pool of forked processes; either way their
results are taken in lane order and merged by a total order (:func:`merge`), so the plan
is the same for any ``jobs``, on any machine and under any load.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from multiprocessing.connection import Connection
from typing import TypeVar

from threadpoolctl import threadpool_limits

from .effort import add_iterations, iterations
from .stops import forking, processes, worker_signals

__all__ = ["FAIR_SHARE", "LANES", "POOL_VERTICES", "Beside", "default_jobs", "forks", "merge",
           "run_lanes"]

T = TypeVar("T")
R = TypeVar("R")

#: Lanes of the search: one for each way :class:`sgmo.search.ArrangementSearch` starts
#: (:data:`sgmo.search.LANE_STARTS`: the greedy, its compact twin, every move, restarts
#: alone). Four keep two cores busy with lanes of unequal length, and more would mostly
#: repeat the restarts lane with another seed; the number is fixed so that the plan never
#: depends on the core count. A number here, not the length of that tuple, so that the
#: CLI can name it without importing the search (tests/test_lanes.py checks they agree).
LANES = 4

#: Lanes run in a pool only for sets of at least this many vertices in all: starting a
#: forked worker and sending it three lanes costs 40-60 ms (2 busy cores; the parts and
#: the greedy's evaluation pickle in about 1 ms), a good part of what the other lanes of
#: two or three triangles take at small budgets. A count, not a timing, so the choice is
#: the same everywhere (and it only decides where the lanes run, never what they find).
POOL_VERTICES = 12


def forks() -> bool:
    """Whether work may go to forked processes: on Linux only (fork is unsafe on macOS
    and absent on Windows); elsewhere everything runs in this process, in turn."""
    return sys.platform.startswith("linux")


def default_jobs() -> int:
    """The processors this process may use (``os.sched_getaffinity`` where it exists)."""
    if hasattr(os, "sched_getaffinity"):
        return max(len(os.sched_getaffinity(0)), 1)
    return max(os.cpu_count() or 1, 1)


def run_lanes(job: Callable[[T], R], tasks: Sequence[T], *, jobs: int,
              done: Callable[[R], None] | None = None) -> list[R]:
    """``job(task)`` for every task (one lane each); the results in the tasks' order.

    With ``jobs > 1`` on Linux the tasks go to a pool of ``min(jobs, len(tasks))`` forked
    processes (fork: the imports are there already; one BLAS thread each, as in this
    process), each taking the next task as it finishes one, so lanes of unequal length
    still share the cores. Otherwise all run here, in order. ``done(result)`` is called
    for each result in that order as it is in (for progress only). An exception in a lane
    is raised here, once the pool is shut down; on an interrupt (Ctrl-C), which the
    workers leave to this process (:func:`worker_signals`), they are stopped at once. The
    workers' simplex iterations are added to this process's
    (:func:`sgmo.effort.iterations`), as if they had run here.
    """
    tell = done or (lambda result: None)
    out: list[R] = []
    workers = min(jobs, len(tasks))
    if workers < 2 or not forks():
        for task in tasks:
            out.append(job(task))
            tell(out[-1])
        return out
    with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("fork"),
                             initializer=worker_signals) as pool:
        with forking():  # the workers start at the first task
            futures: list[Future] = [pool.submit(_one_thread, job, task) for task in tasks]
        try:
            for future in futures:
                result, work = future.result()
                add_iterations(work)
                out.append(result)
                tell(out[-1])
        except BaseException as exc:
            if not isinstance(exc, Exception):
                # an interrupt: the workers, which ignore it, would run every lane left
                _stop_workers(pool)
            raise
    return out


def _stop_workers(pool: ProcessPoolExecutor) -> None:
    """End a pool's workers now, and only them (a caller's own processes are its own):
    Python 3.14's ``terminate_workers``, before it the pool's own table of its processes,
    read before the shutdown that clears it."""
    stop = getattr(pool, "terminate_workers", None)
    if stop is not None:
        stop()
        return
    workers = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in workers:
        process.terminate()


class Beside:
    """``call()`` started in a forked process beside this one (Linux; elsewhere, and once
    cancelled, it runs here at :meth:`result`), for work that may turn out not to be
    needed, or that this process would otherwise do after its own (the report's PDF
    beside its SVG): :meth:`result` waits for it, :meth:`cancel` stops it; ``nice``: at the
    lowest priority, so that it takes only a core the others leave idle. Its simplex
    iterations are not added to this process's (:func:`sgmo.effort.iterations`): work beside
    the search is not the search's. An exception in ``call`` is raised by
    :meth:`result`. Use it as a context manager, so that a process not waited for is
    stopped."""

    def __init__(self, call: Callable[[], R], *, nice: bool = False):
        self._call, self._process = call, None
        if forks():
            fork = multiprocessing.get_context("fork")
            self._pipe, child = fork.Pipe(duplex=False)
            # not a daemon, so that it may start processes of its own (the report's PDF
            # beside its SVG, both beside the solids; the groups held apart beside the
            # search, with their pool); it is stopped on leaving the `with`
            self._process = fork.Process(target=_send, args=(child, call, nice))
            with forking():
                self._process.start()
            child.close()
            # the first Beside of a process tree leads a process group of its own, which
            # every process it starts joins (its pools' workers, a Beside within it), so
            # that stopping it stops them all: stopping the process alone left a pool's
            # workers running on as orphans. Set here and in the child (_send), so that
            # whichever runs first, the group exists before it can be stopped.
            self._group = not _in_beside
            if self._group:
                with contextlib.suppress(ProcessLookupError):  # it has ended already
                    os.setpgid(self._process.pid, self._process.pid)

    def result(self) -> R:
        if self._process is None:
            return self._call()
        try:
            ok, value = self._pipe.recv()
        except EOFError:
            raise ChildProcessError("a process beside the search ended without an "
                                    f"answer (exit code {self._process.exitcode})") from None
        finally:
            self.cancel()
        if not ok:
            raise value
        return value

    def result_or(self, here: Callable[[], R]) -> R:
        """The answer, waited for while the processes beside get at least
        :data:`FAIR_SHARE` of a core between them; where they get less (a loaded machine
        gives a process at the lowest priority next to no time, and the wait would be
        minutes) they are stopped and ``here()`` answers instead, at this process's
        priority: the same answer, where ``here`` is the same call. Where, and so how
        soon, an answer is found never changes which answer it is."""
        if self._process is None:
            return self._call()
        try:
            spent = _group_cpu_s(self._process.pid)
            while not self._pipe.poll(_PATIENCE_S):
                before, spent = spent, _group_cpu_s(self._process.pid)
                if spent - before < FAIR_SHARE * _PATIENCE_S:
                    self.cancel()
                    return here()
        except BaseException:
            # stopped while waiting (Ctrl-C): its caller may hold it in no `with`
            # (sgmo.planner._Ahead.grouped), and an answer it sent later to no reader
            # held the interpreter's exit for ever
            self.cancel()
            raise
        return self.result()

    def cancel(self) -> None:
        if self._process is not None:
            if self._group:
                with contextlib.suppress(ProcessLookupError):  # all ended already
                    os.killpg(self._process.pid, signal.SIGTERM)
            else:
                self._process.terminate()
            self._process.join()
            self._pipe.close()
            self._process = None

    def __enter__(self) -> Beside:
        return self

    def __exit__(self, *exc) -> None:
        self.cancel()


#: Whether this process is a :class:`Beside` process or one started within one (fork
#: copies it): it is then in the process group of the first.
_in_beside = False

#: :meth:`Beside.result_or` waits on processes beside that get at least this share of a
#: core (checked every :data:`_PATIENCE_S` seconds): on an idle machine, once this
#: process waits, they get whole cores; a loaded one leaves a process at the lowest
#: priority about 1.5 % of one.
FAIR_SHARE, _PATIENCE_S = 0.5, 0.25


def _group_cpu_s(leader: int) -> float:
    """CPU seconds the process group of ``leader`` has used: its live members' own, and
    what their ended children used (a pool's workers, once reaped, count in their
    parent's; ``/proc``, Linux: where Beside forks)."""
    ticks = 0
    for _, fields in processes():
        if int(fields[2]) == leader:
            ticks += sum(int(f) for f in fields[11:15])  # utime stime cutime cstime
    return ticks / os.sysconf("SC_CLK_TCK")


def _send(pipe: Connection, call: Callable[[], R], nice: bool) -> None:
    """A :class:`Beside` process: ``call()`` on one BLAS thread, sent back."""
    global _in_beside
    worker_signals()
    if not _in_beside:
        os.setpgid(0, 0)
        _in_beside = True
        # out of the terminal's foreground group: a terminal set to `stty tostop` would
        # stop the group at its first warning written, and the run would wait on it
        signal.signal(signal.SIGTTOU, signal.SIG_IGN)
    if nice:
        os.nice(19)  # the lowest priority: only what the other processes leave idle
    with threadpool_limits(limits=1, user_api="blas"):
        try:
            answer = (True, call())
        except Exception as err:  # not handled here: the parent raises it
            answer = (False, err)
    pipe.send(answer)
    pipe.close()


def _one_thread(job: Callable[[T], R], task: T) -> tuple[R, int]:
    """``job(task)`` and the simplex iterations it took."""
    # fork copies the parent's BLAS thread setting, but a pool worker may outlive the
    # parent's `with`: say it again here
    before = iterations()
    with threadpool_limits(limits=1, user_api="blas"):
        result = job(task)
    return result, iterations() - before


def merge(results: Sequence[tuple[int, tuple, R]]) -> tuple[int, R]:
    """The winner of ``(lane, key, value)`` triples, in any order: the least ``key`` (the
    planner's :meth:`sgmo.evaluation.Evaluation.key`: within the play limit, pins, quality,
    footprint), then the lowest lane, a total order. Returns ``(lane, value)``.

    Raises
    ------
    ValueError
        If ``results`` is empty.
    """
    if not results:
        raise ValueError("no lane to merge")
    lane, _, value = min(results, key=lambda r: (r[1], r[0]))
    return lane, value
