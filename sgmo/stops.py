"""Stopping a run: Ctrl-C and SIGTERM stop every process it started, at once.

The work of a plan runs in forked processes (:mod:`sgmo.lanes`: the lanes' pools, the
processes beside the search and the report's), some in process groups of their own, out
of reach of the terminal's Ctrl-C. Within :func:`stopped_by_signals`, the process that
started them takes the stop for them all: it stops every process it started
(:func:`stop_descendants`) and raises :class:`Stopped`, which unwinds as
KeyboardInterrupt does; the workers leave Ctrl-C to it (:func:`worker_signals`). A stop
that comes while a step must not be cut short waits for its end (:func:`signals_held`),
and once the work is done none is obeyed (:func:`ignore_stops`). A stop whose exception
Python dropped (raised in an at-fork hook) is raised again (:func:`raise_if_stopped`).
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
from collections.abc import Iterator

__all__ = ["STOPS", "Stopped", "forking", "ignore_stops", "processes", "raise_if_stopped",
           "signals_held", "stop_descendants", "stopped_by_signals", "worker_signals"]


def worker_signals() -> None:
    """In a forked worker: Ctrl-C left to the process that started it, which stops every
    worker at once (:func:`stop_descendants`; each one's own traceback, and its next task
    started, said nothing and delayed the stop), and SIGTERM, the stop, ending it at once
    whatever handler the fork copied from its parent (the CLI's)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    # blocked where it was forked (forking): a stop sent meanwhile is delivered now
    signal.pthread_sigmask(signal.SIG_UNBLOCK, STOPS)


@contextlib.contextmanager
def forking() -> Iterator[None]:
    """Around the fork of a worker (whose first step is :func:`worker_signals`): Ctrl-C and
    SIGTERM blocked in this thread, so that a stop sent as the worker starts reaches it
    only once its own handlers are set, never the parent's that the fork copied. A
    process beside the search stopped the moment it started ran the CLI's handler, whose
    exception carried it out of its work into the parent's copied stack: a second test
    worker, and the parent waiting for it for ever. A stop this process is sent meanwhile
    comes at the end."""
    before = signal.pthread_sigmask(signal.SIG_BLOCK, STOPS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, before)


def stop_descendants() -> None:
    """Stop every process this one started, and theirs (the lanes' pools, the processes
    beside and their pools), at once: on an interrupt, none of their work is wanted, and
    a process beside that ended its work and waited to send it held the interpreter's
    exit for ever. The process group that each first :class:`sgmo.lanes.Beside` leads is
    stopped whole, so that a process it forks meanwhile goes too (Linux, ``/proc``: where
    work forks)."""
    if not sys.platform.startswith("linux"):
        return
    children: dict[int, list[int]] = {}
    group: dict[int, int] = {}
    for pid, fields in processes():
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

    global _requested
    _requested = None
    before = {s: signal.signal(s, stop) for s in STOPS}
    try:
        yield
        raise_if_stopped()
    finally:
        _requested = None
        for s, handler in before.items():
            signal.signal(s, handler)


#: The stop that :func:`_stop` raised (``None``: none), for :func:`raise_if_stopped`.
_requested: int | None = None


def raise_if_stopped() -> None:
    """Raise :class:`Stopped` again for a stop whose exception was lost: Python drops one
    raised in an at-fork hook, as when SIGTERM came while logging released its lock in a
    fork ("Exception ignored in"), and the work ran on without the processes the stop
    had ended, to fail on them ("cannot write ...", exit 2). A failure after a stop, and
    the end of :func:`stopped_by_signals`, are the stop's."""
    if _requested is not None:
        raise Stopped(_requested)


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
    global _requested
    _requested = None


def _stop(signum: int) -> None:
    """The stop of :func:`stopped_by_signals`: no second one, every process started
    stopped, :class:`Stopped` raised (and kept, :func:`raise_if_stopped`)."""
    global _requested
    for s in STOPS:
        signal.signal(s, signal.SIG_IGN)
    _requested = signum
    stop_descendants()
    raise Stopped(signum)


def processes() -> Iterator[tuple[int, list[bytes]]]:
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
