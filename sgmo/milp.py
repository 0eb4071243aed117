"""The finger MILP (grasp-math.md, "Fingers along an edge"), strengthened per body.

One binary per candidate finger; solved by HiGHS (:class:`sgmo.lp.LinearProgram`) within a
node limit, so that the same problem gets the same answer on any machine. The caller
(:func:`sgmo.fingers.minimum_fingers`) checks each answer with the exact whole-set test
and adds the cuts defined here.
"""

from __future__ import annotations

import numpy as np

from .geometry import matvec
from .lp import LinearProgram, LPResult, SparseRows
from .problem import FingerProblem, own_rows
from .tolerance import FINGER_BIG_M, LP_TOL

__all__ = ["FingerMilp"]


class FingerMilp:
    """The finger MILP of grasp-math.md, strengthened per body.

    Columns: ``lam`` (m, inter-object rows, >= 1), ``mu1, mu2`` (K, weights of each
    candidate's two rows), ``y1, y2`` (K each, binary, ``y2 <= y1``: the first and second
    finger on a stretch; two fingers at a stretch's ends give both its end rows, so a third
    adds nothing; a notch pin has both rows already and no ``y2``), then for every body
    and each direction ``d`` of ``{e1, e2, e3, -(e1 + e2 + e3)}`` weights that write ``d``
    as a non-negative sum of the body's own rows and the rows of its chosen candidates.
    Equilibrium alone lets a rank-deficient choice through (a middle square held only
    sideways); every body must be held with its neighbours fixed, and its block of rows
    must then positively span R^3. Both ends of a stretch span at least what one finger on
    it does, so the added rows cut off no true answer. Minimise ``sum y1 + y2``.
    """

    def __init__(self, problem: FingerProblem, at_most: int | None = None):
        self.problem = problem
        m, k = len(problem.internal), len(problem.ends)
        self.m, self.k = m, k
        self.z0 = m + 2 * k  # y1 at z0, y2 at z0 + k
        self.floor = problem.least_fingers()
        self.copies = [(b, own_rows(problem.internal, b)) for b in range(problem.n_bodies)]
        width = [len(own) + int(np.sum(problem.end_bodies == b)) for b, own in self.copies]
        self.n = self.z0 + 2 * k + 4 * int(sum(width))
        self.cost = np.zeros(self.n)
        self.cost[self.z0:self.z0 + 2 * k] = 1.0
        integer = np.zeros(self.n, dtype=bool)
        integer[self.z0:self.z0 + 2 * k] = True
        lb, ub = np.zeros(self.n), np.full(self.n, np.inf)
        lb[:m] = 1.0
        ub[m:self.z0] = 2.0 * FINGER_BIG_M
        ub[self.z0:self.z0 + 2 * k] = 1.0
        ub[self.z0 + k + len(problem.segments):self.z0 + 2 * k] = 0.0
        blocks = [*self._links(), *self._floors(), *self._per_body()]
        rows = SparseRows.stacked([b[0] for b in blocks])
        self.lp = LinearProgram(rows, np.concatenate([b[1] for b in blocks]),
                                np.concatenate([b[2] for b in blocks]), lb, ub,
                                integer=integer)
        if at_most is not None:
            self.cap(at_most)

    def solve(self, *, nodes: int, time_cap: float | None = None) -> LPResult:
        """The fewest fingers, within ``nodes`` branch-and-bound nodes (and the safety
        ``time_cap``, s, if any)."""
        return self.lp.minimize(self.cost, nodes=nodes, time_cap=time_cap)

    def _links(self) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """Equilibrium of the whole set, and each candidate's weights tied to its binaries."""
        p, m, k, z0 = self.problem, self.m, self.k, self.z0
        eq = np.zeros((p.internal.shape[1], self.n))
        eq[:, :m] = p.internal.T
        eq[:, m:m + k] = p.ends[:, 0].T
        eq[:, m + k:z0] = p.ends[:, 1].T
        eye, zero = np.eye(k), np.zeros((k, k))
        gaps = np.zeros((k, self.n - z0 - 2 * k))

        def rows(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> np.ndarray:
            """``[0 | a mu1 | b mu2 | c y1 | d y2 | 0]``, one row per candidate."""
            return np.hstack([np.zeros((k, m)), a, b, c, d, gaps])

        inf = np.full(k, np.inf)
        return [(eq, np.zeros(len(eq)), np.zeros(len(eq))),
                (rows(eye, eye, -FINGER_BIG_M * eye, -FINGER_BIG_M * eye), -inf, np.zeros(k)),
                (rows(eye, eye, -eye, -eye), np.zeros(k), inf),
                (rows(zero, zero, -eye, eye), -inf, np.zeros(k))]

    def _floors(self) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """Rows that each component (and the whole set) needs from fingers: a stretch
        finger gives one row, a notch pin one per end on the component."""
        p = self.problem
        notch = np.arange(self.k) >= len(p.segments)
        floors: dict[bytes, tuple[int, np.ndarray]] = {}
        for comp in [*p.components, list(range(p.n_bodies))]:
            on = np.isin(p.end_bodies, comp).sum(axis=1)
            weights = np.where(notch, on, on > 0).astype(float)
            key = weights.tobytes()
            lo = max(floors.get(key, (0, weights))[0], p.counting_bound(comp))
            floors[key] = (lo, weights)
        # identical rows are merged: HiGHS presolve has declared such MILPs infeasible
        return [(self._z(weights)[None], np.array([lo]), np.array([np.inf]))
                for lo, weights in floors.values()]

    def _per_body(self) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        p, z0 = self.problem, self.z0
        directions = np.vstack([np.eye(3), -np.ones((1, 3))])
        col = z0 + 2 * self.k
        eq_rows, eq_rhs, link_rows = [], [], []
        for b, own in self.copies:
            cand, end = np.nonzero(p.end_bodies == b)
            gens = np.vstack([own, p.ends[cand, end][:, 3 * b:3 * b + 3]])
            for d in directions:
                block = np.zeros((3, self.n))
                block[:, col:col + len(gens)] = gens.T
                eq_rows.append(block)
                eq_rhs.append(d)
                alpha = col + len(own)
                for c in np.unique(cand):
                    row = np.zeros(self.n)
                    row[alpha + np.flatnonzero(cand == c)] = 1.0
                    row[z0 + c] = -FINGER_BIG_M
                    link_rows.append(row)
                col += len(gens)
        rhs = np.concatenate(eq_rhs)
        out = [(np.vstack(eq_rows), rhs, rhs)]
        if link_rows:
            out.append((np.vstack(link_rows), np.full(len(link_rows), -np.inf),
                        np.zeros(len(link_rows))))
        return out

    def _z(self, weights: np.ndarray) -> np.ndarray:
        """A row over ``y1`` and ``y2`` alike: ``weights`` counts fingers per stretch."""
        row = np.zeros(self.n)
        row[self.z0:self.z0 + self.k] = weights
        row[self.z0 + self.k:self.z0 + 2 * self.k] = weights
        return row

    def _add(self, row: np.ndarray, lo: float, hi: float) -> None:
        self.lp.add_rows(row[None], [lo], [hi])

    def chosen(self, x: np.ndarray) -> np.ndarray:
        """Stretch indices of the chosen fingers, a stretch twice for two fingers."""
        y = x[self.z0:self.z0 + 2 * self.k] > 0.5
        return np.concatenate([np.flatnonzero(y[:self.k]), np.flatnonzero(y[self.k:])])

    def cap(self, count: int) -> None:
        """At most ``count`` fingers (``y2`` of a notch is 0, so counting it costs nothing)."""
        self._add(self._z(np.ones(self.k)), -np.inf, count)

    def block(self, motion: np.ndarray) -> np.ndarray | None:
        """Some finger must resist ``motion`` (a flat twist that every inter-object row
        allows): a stretch can only if one of its end rows has ``row . motion < 0``, the
        row being linear along it. Valid for every placement, so it cuts no true answer.
        Returns the stretches that can resist it (``None``: no cut, the motion breaks an
        inter-object row)."""
        if np.any(matvec(self.problem.internal, motion) < -LP_TOL):
            return None
        blocking = np.minimum(matvec(self.problem.ends[:, 0], motion),
                              matvec(self.problem.ends[:, 1], motion)) < -LP_TOL
        self._add(self._z(blocking.astype(float)), 1.0, np.inf)
        return blocking

    def forbid(self, candidates: list[int]) -> None:
        """No finger on these candidates."""
        weights = np.zeros(self.k)
        weights[candidates] = 1.0
        self._add(self._z(weights), -np.inf, 0.0)

    def cut(self, chosen: np.ndarray) -> None:
        """Exclude exactly this choice (a no-good cut on the binaries ``y1, y2``)."""
        y = np.zeros(2 * self.k)
        first = np.unique(chosen)
        y[first] = 1.0
        y[self.k + first[np.bincount(chosen)[first] > 1]] = 1.0
        row = np.zeros(self.n)
        row[self.z0:self.z0 + 2 * self.k] = np.where(y > 0, -1.0, 1.0)
        self._add(row, 1.0 - y.sum(), np.inf)
