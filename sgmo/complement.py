"""The paper's Algorithm 3: complementing fingers, one body at a time.

For each body, with its neighbours held fixed, fingers are added until its wrenches
positively span R^3. A candidate whose wrench lies in the inverted cone of the body's
current wrenches (Proposition 5; the edge generalised wrench of its edge meets the cone)
completes closure and is preferred; among those, and otherwise, the position with the
largest inscribed-ball quality wins. This is the paper's constructive planner: it does not
look at the set as a whole, so it can leave the set free to move together (grasp-math.md).
The planner uses it where no finger choice immobilises the whole set, to still place a
sensible grasp whose failure the whole-set test then explains.
"""

from __future__ import annotations

import numpy as np

from .fingers import FingerProblem
from .geometry import matvec
from .immobility import check_immobility
from .lp import OPTIMAL, LinearProgram
from .quality import inscribed_radius

__all__ = ["complementing_fingers"]

#: Positions tried along each candidate stretch (fractions of it).
_SAMPLES = np.linspace(0.1, 0.9, 5)

#: More fingers than this on one body means its free edges cannot hold it.
_MAX_PER_BODY = 8


def complementing_fingers(problem: FingerProblem) -> tuple[tuple[int, float], ...]:
    """Fingers ``(stretch index, u)`` that hold each body with its neighbours fixed, where
    its free edges allow; bodies they cannot hold get the best try."""
    picks: list[tuple[int, float]] = []
    for body in range(problem.n_bodies):
        picks += _body_fingers(problem, body)
    return tuple(picks)


def _body_fingers(problem: FingerProblem, body: int) -> list[tuple[int, float]]:
    cols = slice(3 * body, 3 * body + 3)
    own = problem.internal[:, cols]
    wrenches = own[np.abs(own).sum(axis=1) > 0]
    options = [(k, u) for k, s in enumerate(problem.segments) if s.body == body
               for u in _SAMPLES]
    if not options:
        return []
    rows = problem.rows(tuple(options))[:, cols]
    picks: list[tuple[int, float]] = []
    free = list(range(len(options)))
    for _ in range(_MAX_PER_BODY):
        if not free or (len(wrenches) and check_immobility(wrenches).immobilized):
            break
        best = _best(wrenches, rows, free)
        free.remove(best)
        picks.append(options[best])
        wrenches = np.vstack([wrenches, rows[best]])
    return picks


class _InvertedCone:
    """Proposition 5's test: is ``w`` in ``-cone(wrenches)``, i.e. is there ``a >= 0`` with
    ``wrenches^T a = -w``? One LP, its right-hand side changed per question."""

    def __init__(self, wrenches: np.ndarray):
        self.lp = None
        if len(wrenches):
            self.lp = LinearProgram(wrenches.T, np.zeros(3), np.zeros(3),
                                    np.zeros(len(wrenches)), np.full(len(wrenches), np.inf))

    def __contains__(self, w: np.ndarray) -> bool:
        if self.lp is None:
            return False
        self.lp.set_rows(0, -w, -w)
        return self.lp.minimize(np.zeros(self.lp.n)).status == OPTIMAL


def _best(wrenches: np.ndarray, rows: np.ndarray, free: list[int]) -> int:
    """The candidate to add: one whose wrench lies in the inverted cone if any (Proposition
    5), then the largest inscribed-ball quality after adding it, then the one that most
    opposes the current mean wrench (which decides while the hull is still flat)."""
    if len(wrenches) == 0:
        return free[0]
    cone = _InvertedCone(wrenches)
    completing = [j for j in free if rows[j] in cone]
    pool = completing or free
    mean = wrenches.mean(axis=0)
    return max(pool, key=lambda j: (max(inscribed_radius(np.vstack([wrenches, rows[j]])), 0.0),
                                    -float(matvec(rows[j], mean))))
