"""Exact first-order immobility of the whole multi-body set (grasp-math.md, "Immobility").

The set is immobilised iff ``K = {t : A t >= 0} = {0}``; by Stiemke's theorem iff
``rank(A) = 3N`` and some ``lam > 0`` has ``A^T lam = 0``. One LP decides the second part.
This module is the only source of the plan's ``immobilized`` flag.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .errors import SolverError
from .lp import OPTIMAL, LinearProgram
from .tolerance import HOLD_MARGIN, LP_TOL, RANK_TOL

__all__ = ["ImmobilityResult", "check_immobility", "distinct_rows", "holds", "matrix_rank"]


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


def matrix_rank(a: np.ndarray) -> int:
    """Numerical rank with the relative threshold :data:`RANK_TOL`."""
    if a.size == 0:
        return 0
    try:
        sv = np.linalg.svd(a, compute_uv=False)
    except np.linalg.LinAlgError:
        # LAPACK's divide and conquer did not converge: the slower QR iteration does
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
    verdict = check_immobility(a)
    return verdict.immobilized and verdict.margin >= HOLD_MARGIN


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
            # the twist the rows resist least, turned the way they allow more
            t = np.linalg.svd(a)[2][-1]
            t = t if (a @ t).sum() >= 0 else -t
    # a margin within round-off of zero can leave no motion to show: then the zero twist
    scale = float(np.abs(t).max())
    return (t / scale if scale > 0 else t).reshape(-1, 3)
