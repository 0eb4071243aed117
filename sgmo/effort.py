"""How much work the planner may do: counted work, and a safety clock.

Every limit that decides a plan is a count (arrangements, parts laid, MILP nodes, cuts), so
the same input and options give the same plan on any machine and under any load. The
:class:`SafetyClock` is the one exception: a cap on wall-clock time that stops work that has
run far past what its counts should cost; when it fires, the plan says so.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

__all__ = ["SafetyClock", "add_iterations", "iterations"]


@dataclass
class SafetyClock:
    """A wall-clock cap of ``seconds`` from its creation; ``hit`` records that it fired."""

    seconds: float
    start: float = field(default_factory=time.monotonic)
    hit: bool = False

    def left(self) -> float:
        """Seconds left, at least 0."""
        return max(self.seconds - (time.monotonic() - self.start), 0.0)

    def expired(self) -> bool:
        """Whether the cap has run out (and, if so, remember that it fired)."""
        if self.left() <= 0.0:
            self.hit = True
        return self.hit


#: Simplex iterations of every solve in this process so far (:func:`iterations`).
_iterations = 0


def iterations() -> int:
    """Simplex iterations (LPs, and the LPs inside MILPs) this process has done: the
    planner's measure of work, the same on every machine and under any load (HiGHS is
    deterministic on one thread), unlike seconds."""
    return _iterations


def add_iterations(count: int) -> None:
    """Count ``count`` simplex iterations: a solve's in this process (:mod:`sgmo.lp`), or
    those a forked worker did for it (:func:`sgmo.lanes.run_lanes`), so that
    :func:`iterations` is the same whether work ran here or there."""
    global _iterations
    _iterations += count
