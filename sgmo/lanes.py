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
import threading
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from multiprocessing.connection import Connection
from typing import TypeVar

from threadpoolctl import threadpool_limits

from .effort import add_iterations, iterations

__all__ = ["FAIR_SHARE", "LANES", "POOL_VERTICES", "Beside", "Stopped", "default_jobs", "forks",
           "ignore_stops", "merge", "run_lanes", "signals_held", "stop_descendants",
           "stopped_by_signals", "worker_signals"]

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
                stop_descendants()
            raise
    return out


def worker_signals() -> None:
    """In a forked worker: Ctrl-C left to the process that started it, which stops every
    worker at once (:func:`stop_descendants`; each one's own traceback, and its next task
    started, said nothing and delayed the stop), and SIGTERM, the stop, ending it at once
    whatever handler the fork copied from its parent (the CLI's)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def stop_descendants() -> None:
    """Stop every process this one started, and theirs (the lanes' pools, the processes
    beside and their pools), at once: on an interrupt, none of their work is wanted, and
    a process beside that ended its work and waited to send it held the interpreter's
    exit for ever. The process group that each first :class:`Beside` leads is stopped
    whole, so that a process it forks meanwhile goes too (Linux, ``/proc``: where work
    forks)."""
    if not forks():
        return
    children: dict[int, list[int]] = {}
    group: dict[int, int] = {}
    for pid, fields in _processes():
        children.setdefault(int(fields[1]), []).append(pid)
        group[pid] = int(fields[2])
    found, stack = [], [os.getpid()]
    while stack:
        kids = children.get(stack.pop(), [])
        found += kids
        stack += kids
    for pid in found:
        with contextlib.suppress(ProcessLookupError):  # ended meanwhile
            if group[pid] == pid:
                os.killpg(pid, signal.SIGTERM)
            else:
                os.kill(pid, signal.SIGTERM)


#: The signals that stop a run (:func:`stopped_by_signals`).
STOPS = (signal.SIGINT, signal.SIGTERM)


class Stopped(BaseException):
    """Ctrl-C or SIGTERM while :func:`stopped_by_signals` ran: unwinds as
    KeyboardInterrupt does; ``code`` is the shell's exit code, 128 + the signal."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.code = 128 + signum


@contextlib.contextmanager
def stopped_by_signals() -> Iterator[None]:
    """While the body runs, Ctrl-C (SIGINT) and SIGTERM stop every process it started at
    once (:func:`stop_descendants`; the workers leave Ctrl-C to this process,
    :func:`worker_signals`) and raise :class:`Stopped` here, a second one ignored while
    that unwinds (one that comes in :func:`signals_held` waits for its end); the handlers
    before are restored at the end. In the main thread only, where Python runs handlers
    (elsewhere the body runs as it is)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def stop(signum: int, frame) -> None:
        if _held is not None:
            _held.append(signum)
            return
        _stop(signum)

    before = {s: signal.signal(s, stop) for s in STOPS}
    try:
        yield
    finally:
        for s, handler in before.items():
            signal.signal(s, handler)


#: The stops that came while :func:`signals_held` ran (``None``: not holding). Python runs
#: handlers in the main thread, whichever thread a signal reaches: blocking it there alone
#: held nothing back once the output worker's pool had started its threads.
_held: list[int] | None = None


@contextlib.contextmanager
def signals_held() -> Iterator[None]:
    """A stop of :func:`stopped_by_signals` that comes while the body runs waits until it
    has ended (an exception from the body goes first); :func:`ignore_stops` drops it."""
    global _held
    outer, _held = _held, []
    try:
        yield
    finally:
        held, _held = _held, outer
    if held:
        _stop(held[0])


def ignore_stops() -> None:
    """From here on (until :func:`stopped_by_signals` ends), Ctrl-C and SIGTERM are not
    obeyed, and one held back (:func:`signals_held`) is dropped: the work they would stop
    is done (the CLI's files in place), and a stop now would only say it was not. In the
    main thread (elsewhere there is nothing to ignore)."""
    if threading.current_thread() is threading.main_thread():
        for s in STOPS:
            signal.signal(s, signal.SIG_IGN)
    if _held is not None:
        _held.clear()


def _stop(signum: int) -> None:
    """The stop of :func:`stopped_by_signals`: no second one, every process started
    stopped, :class:`Stopped` raised."""
    for s in STOPS:
        signal.signal(s, signal.SIG_IGN)
    stop_descendants()
    raise Stopped(signum)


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
    for _, fields in _processes():
        if int(fields[2]) == leader:
            ticks += sum(int(f) for f in fields[11:15])  # utime stime cutime cstime
    return ticks / os.sysconf("SC_CLK_TCK")


def _processes() -> Iterator[tuple[int, list[bytes]]]:
    """Each live process's pid and the fields of its ``/proc/<pid>/stat`` after the
    command name (in parentheses, which may hold spaces): state, ppid, pgrp, ... utime
    and stime at 11 and 12, cutime and cstime after."""
    for entry in os.scandir("/proc"):
        if not entry.name.isdigit():
            continue
        try:
            with open(os.path.join(entry.path, "stat"), "rb") as stat:
                text = stat.read()
        except OSError:  # ended while listed
            continue
        yield int(entry.name), text.rsplit(b")", 1)[1].split()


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
