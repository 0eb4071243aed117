"""Exact first-order immobility of the whole multi-body set (grasp-math.md, "Immobility").

The set is immobilised iff ``K = {t : A t >= 0} = {0}``; by Stiemke's theorem iff
``rank(A) = 3N`` and some ``lam > 0`` has ``A^T lam = 0``. One LP decides the second part.
This module is the only source of the plan's ``immobilized`` flag.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import SolverError
from .geometry import matvec
from .lp import OPTIMAL, LinearProgram
from .tolerance import HOLD_MARGIN, LP_TOL, RANK_TOL

__all__ = ["HoldTest", "ImmobilityResult", "check_immobility", "distinct_rows", "holds",
           "matrix_rank", "weakest_motion"]


@dataclass(frozen=True, eq=False)
class ImmobilityResult:
    """Outcome of the whole-set test.

    Attributes
    ----------
    immobilized : bool
        ``rank == dof`` and ``margin > 0``.
    rank, dof : int
        ``rank(A)`` and ``3N``.
    margin : float
        ``m * s*`` of the Stiemke LP: the smallest weight of a row in the best balanced
        combination, relative to the mean weight (1 when all rows can weigh the same,
        0 when some row cannot take part: the set can move).
    free_motion : (N, 3) float or None
        When not immobilised, a twist per body ``(vx, vy, w * L)`` allowed by every row,
        scaled so that its largest entry is 1.
    """

    immobilized: bool
    rank: int
    dof: int
    margin: float
    free_motion: np.ndarray | None

    @property
    def holds(self) -> bool:
        """Immobilised with a margin of at least :data:`~sgmo.tolerance.HOLD_MARGIN`
        (:func:`holds`)."""
        return self.immobilized and self.margin >= HOLD_MARGIN


def matrix_rank(a: np.ndarray) -> int:
    """Numerical rank with the relative threshold :data:`RANK_TOL`."""
    if a.size == 0:
        return 0
    try:
        sv = np.linalg.svd(a, compute_uv=False)
    except np.linalg.LinAlgError:
        # LAPACK's divide and conquer did not converge: the slower QR iteration does
        # (imported only then: the planner imports no scipy, which every run would wait for)
        import scipy.linalg

        sv = scipy.linalg.svd(a, compute_uv=False, lapack_driver="gesvd")
    return int(np.sum(sv > RANK_TOL * max(sv[0], 1.0)))


def distinct_rows(a: np.ndarray) -> int:
    """How many rows differ (a repeated row adds no constraint)."""
    if len(a) == 0:
        return 0
    return len(np.unique(np.round(a / RANK_TOL) * RANK_TOL, axis=0))


def check_immobility(a: np.ndarray) -> ImmobilityResult:
    """The whole-set test on the ``(m, 3N)`` row matrix ``a`` (rows say ``r @ t >= 0``).

    Never raises for a solve that ends unsure every way HiGHS is asked (rows within
    round-off of holding): a Stiemke LP that does not end proves nothing, so the set is
    not immobilised (margin 0), and the free motion is then the twist the rows resist
    least (:func:`_free_motion`).
    """
    dof = a.shape[1]
    rank = matrix_rank(a)
    margin = _stiemke_margin(a)
    immobilized = rank == dof and margin > LP_TOL
    motion = None if immobilized else _free_motion(a, rank)
    return ImmobilityResult(immobilized, rank, dof, margin, motion)


def holds(a: np.ndarray) -> bool:
    """Immobilised with a Stiemke margin of at least :data:`sgmo.tolerance.HOLD_MARGIN`:
    the test for a choice made by dropping or moving pins, which must not rest on
    round-off."""
    return check_immobility(a).holds


class HoldTest:
    """:func:`holds` for many choices of pins on one set, each solved warm from the last.

    ``internal`` are the ``(m, 3N)`` rows every choice has (the parts' contacts);
    ``rows_of(pick)`` the ``(k, 3N)`` rows of a pin. One Stiemke LP, ``max s`` s.t.
    ``A^T lam = 0, sum lam = 1, lam >= s``, has a column and a row ``lam_j >= s`` for every
    row ever asked for; a pin not chosen has its columns fixed at 0 and their rows free.
    A new choice changes bounds only, so the dual simplex goes on from the last basis:
    the tightening asks this of hundreds of choices a pin apart (6 triangles at 1 mm:
    921), which built afresh cost 1.5 ms each. The verdict is :func:`holds`'s, to the
    LP's own tolerance; which basis a solve starts from can change a margin's last bits,
    so a caller whose answers must not depend on the order of its work starts each
    piece with :meth:`reset`.
    """

    def __init__(self, internal: np.ndarray, rows_of) -> None:
        self._internal, self._rows_of = internal, rows_of
        self.reset()

    def reset(self) -> None:
        """A new LP, with no basis and no pin's rows."""
        self._lp: LinearProgram | None = None
        self._slots: dict = {}  # pick -> its columns
        self._on: frozenset = frozenset()

    def __getstate__(self) -> dict:
        """Pickled reset (HiGHS's models do not pickle): a worker makes its own LP."""
        return {"_internal": self._internal, "_rows_of": self._rows_of}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self.reset()

    def __call__(self, picks) -> bool:
        """Whether the internal rows and those of ``picks`` hold the set with a Stiemke
        margin of at least :data:`~sgmo.tolerance.HOLD_MARGIN` and full rank (a pick
        given twice counts once)."""
        picks = tuple(dict.fromkeys(picks))
        a = np.vstack([self._internal, *(self._rows_of(pick) for pick in picks)])
        if matrix_rank(a) < a.shape[1]:
            return False
        lp = self._switched(picks)
        cost = np.zeros(lp.n)
        cost[0] = -1.0
        x = _solved(lp, cost)
        return x is not None and max(float(x[0]), 0.0) * len(a) >= HOLD_MARGIN

    def _switched(self, picks) -> LinearProgram:
        """The LP with the columns and rows of ``picks`` on and every other pin's off."""
        dof = self._internal.shape[1]
        if self._lp is None:
            self._lp = _stiemke_lp(self._internal)
        for pick in picks:
            if pick not in self._slots:
                self._slots[pick] = self._add(self._rows_of(pick), dof)
        chosen = frozenset(picks)
        for which, on in ((chosen - self._on, True), (self._on - chosen, False)):
            cols = np.concatenate([self._slots[pick] for pick in sorted(which)] or [[]])
            self._lp.set_column_bounds(cols, np.zeros(len(cols)),
                                       np.full(len(cols), np.inf if on else 0.0))
            self._lp.set_bounds(cols + dof, np.full(len(cols), 0.0 if on else -np.inf),
                                np.full(len(cols), np.inf))
        self._on = chosen
        return self._lp

    def _add(self, rows: np.ndarray, dof: int) -> np.ndarray:
        """Columns for a pin's ``rows``, switched off, and their rows ``lam_j - s >= 0``,
        free: column ``c`` has its row at ``dof + c``."""
        k, first = len(rows), self._lp.n
        entries = np.zeros((dof + first, k))
        entries[:dof] = rows.T
        entries[dof] = 1.0
        self._lp.add_columns(entries, np.zeros(k), np.zeros(k))
        cols = np.arange(first, first + k)
        link = np.zeros((k, self._lp.n))
        link[:, 0] = -1.0
        link[np.arange(k), cols] = 1.0
        self._lp.add_rows(link, np.full(k, -np.inf), np.full(k, np.inf))
        return cols


def _stiemke_lp(internal: np.ndarray) -> LinearProgram:
    """:class:`HoldTest`'s LP with the ``internal`` rows only: column 0 is ``s``, column
    ``c`` >= 1 the weight of row ``c - 1``, with its row ``lam_c - s >= 0`` at ``dof + c``
    after the ``dof`` rows of ``A^T lam = 0`` and the row ``sum lam = 1``."""
    m, dof = internal.shape
    a = np.zeros((dof + 1 + m, 1 + m))
    a[:dof, 1:] = internal.T
    a[dof, 1:] = 1.0
    a[dof + 1:, 0] = -1.0
    a[dof + 1 + np.arange(m), 1 + np.arange(m)] = 1.0
    lo = np.concatenate([np.zeros(dof), [1.0], np.zeros(m)])
    hi = np.concatenate([np.zeros(dof), [1.0], np.full(m, np.inf)])
    return LinearProgram(a, lo, hi, np.zeros(1 + m), np.concatenate([[1.0], np.full(m, np.inf)]))


def _stiemke_margin(a: np.ndarray) -> float:
    """``m * max s`` s.t. ``A^T lam = 0, sum lam = 1, lam >= s``.

    Solved with ``lam = s + mu``, ``mu >= 0``, ``0 <= s <= 1``: ``A^T mu + s A^T 1 = 0``,
    ``sum mu + m s = 1``. The same optimum (``lam >= 0`` makes ``s = min lam >= 0``
    reachable), with ``3N + 1`` rows instead of ``3N + 1 + m``: 2.6 times faster on 50
    parts (331 rows)."""
    m, dof = a.shape
    if m == 0:
        return 0.0
    eq = np.zeros((dof + 1, m + 1))
    eq[:dof, :m] = a.T
    eq[:dof, m] = a.sum(axis=0)
    eq[dof, :m] = 1.0
    eq[dof, m] = m
    rhs = np.concatenate([np.zeros(dof), [1.0]])
    lp = LinearProgram(eq, rhs, rhs, np.zeros(m + 1), np.concatenate([np.full(m, np.inf), [1.0]]))
    cost = np.zeros(m + 1)
    cost[-1] = -1.0
    x = _solved(lp, cost)
    # a solve that does not end optimal (every way HiGHS was asked ended unsure: rows
    # within round-off of holding) proves nothing, so no margin: the set is not held
    return 0.0 if x is None else float(max(x[-1], 0.0) * m)


def _solved(lp: LinearProgram, cost: np.ndarray) -> np.ndarray | None:
    """The optimal point for ``cost``, or ``None`` where HiGHS ends otherwise."""
    try:
        res = lp.minimize(cost)
    except SolverError:
        return None
    return res.x if res.status == OPTIMAL else None


def _free_motion(a: np.ndarray, rank: int) -> np.ndarray:
    """A nonzero twist with ``A t >= 0``: a sliding motion if the rank is short, else one
    that breaks contact (maximise ``sum(A t)`` with ``0 <= A t <= 1``)."""
    dof = a.shape[1]
    if rank < dof:
        t = np.linalg.svd(a if len(a) else np.zeros((1, dof)))[2][-1]
    else:
        lp = LinearProgram(a, np.zeros(len(a)), np.ones(len(a)), np.full(dof, -np.inf),
                           np.full(dof, np.inf))
        t = _solved(lp, -a.sum(axis=0))
        if t is None:
            # HiGHS ended unsure every way (rows within round-off of holding, a Stiemke
            # margin of 1e-10, where it finds the optimum but cannot certify it): the
            # same motion as a point of {A t >= 0, sum(A t) = 1}, with nothing to optimise
            total = a.sum(axis=0)[None]
            lp = LinearProgram(np.vstack([a, total]), np.r_[np.zeros(len(a)), 1.0],
                               np.r_[np.full(len(a), np.inf), 1.0], np.full(dof, -np.inf),
                               np.full(dof, np.inf))
            t = _solved(lp, np.zeros(dof))
        if t is None:
            return weakest_motion(a)
    # a margin within round-off of zero can leave no motion to show: then the zero twist
    scale = float(np.abs(t).max())
    return (t / scale if scale > 0 else t).reshape(-1, 3)


def weakest_motion(a: np.ndarray) -> np.ndarray:
    """``(N, 3)`` the twist the rows of ``a`` resist least (its smallest singular
    vector), turned the way they allow more and scaled to a largest entry of 1: the
    motion of a grip that holds on round-off only, such as a box turning about the round
    hole in its middle, whose pins there push through its centre, with one outer pin whose
    lever arm is the finger LP's round-off of its place."""
    t = np.linalg.svd(a)[2][-1]
    t = t if matvec(a, t).sum() >= 0 else -t
    return (t / float(np.abs(t).max())).reshape(-1, 3)
