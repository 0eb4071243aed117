"""Linear and mixed-integer programs solved with HiGHS through its own interface.

The planner solves many LPs that differ only in their objective or right-hand side (play in
10 directions per body, the two ends of each allowed region, random placements, cone
tests). ``scipy.optimize.linprog`` rebuilds and re-validates the model each call (~2.5 ms);
HiGHS re-solves from the last basis in ~0.2 ms. The finger MILP goes through the same
model with integer columns and rows added as cuts. (Importing ``scipy.optimize`` alone
also costs the CLI 0.4 s.)
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator
from dataclasses import dataclass

import highspy
import numpy as np
from scipy.sparse import csr_matrix

from .errors import SolverError

__all__ = ["INFEASIBLE", "OPTIMAL", "TIME_LIMIT", "UNBOUNDED", "LPResult", "LinearProgram"]

OPTIMAL, INFEASIBLE, UNBOUNDED, TIME_LIMIT = "optimal", "infeasible", "unbounded", "time limit"

_STATUS = {
    highspy.HighsModelStatus.kOptimal: OPTIMAL,
    highspy.HighsModelStatus.kInfeasible: INFEASIBLE,
    highspy.HighsModelStatus.kUnbounded: UNBOUNDED,
    highspy.HighsModelStatus.kTimeLimit: TIME_LIMIT,
}

_banner_done = False


@contextlib.contextmanager
def _stdout_closed_once() -> Iterator[None]:
    """HiGHS prints a copyright banner on standard output when the first solver of a
    process is made, before any option can turn it off; it would corrupt our CLI's
    output and any piped plan. Point file descriptor 1 at /dev/null for that moment."""
    global _banner_done
    if _banner_done:
        yield
        return
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        _banner_done = True


@dataclass(frozen=True)
class LPResult:
    """``status`` is one of OPTIMAL, INFEASIBLE, UNBOUNDED, TIME_LIMIT; ``x`` and ``value``
    are set when optimal, or when the time ran out with a feasible point in hand; ``bound``
    is the proven lower bound of a MILP's value (``-inf`` when none)."""

    status: str
    x: np.ndarray | None
    value: float | None
    bound: float = -np.inf


class LinearProgram:
    """``min c . x`` s.t. ``row_lo <= A x <= row_hi`` and ``col_lo <= x <= col_hi``.

    Parameters
    ----------
    a : (m, n) array or sparse matrix
    row_lo, row_hi : (m,) float, use ``-inf``/``inf`` for open sides
    col_lo, col_hi : (n,) float
    integer : (n,) bool, optional
        Integer columns (a MILP).
    """

    def __init__(self, a, row_lo, row_hi, col_lo, col_hi, *, integer: np.ndarray | None = None):
        with _stdout_closed_once():
            self._h = highspy.Highs()
        self._h.setOptionValue("output_flag", False)
        a = csr_matrix(a)
        self.n = a.shape[1]
        self._h.addVars(self.n, _clip(col_lo), _clip(col_hi))
        self._cols = np.arange(self.n, dtype=np.int32)
        if integer is not None and np.any(integer):
            which = np.flatnonzero(integer).astype(np.int32)
            kinds = np.array([highspy.HighsVarType.kInteger] * len(which))
            self._h.changeColsIntegrality(len(which), which, kinds)
        self.add_rows(a, row_lo, row_hi)

    def add_rows(self, a, row_lo, row_hi) -> None:
        """Append constraints ``row_lo <= a x <= row_hi``."""
        a = csr_matrix(a)
        if a.shape[0]:
            self._h.addRows(a.shape[0], _clip(row_lo), _clip(row_hi), a.nnz,
                            a.indptr[:-1].astype(np.int32), a.indices.astype(np.int32),
                            a.data.astype(float))

    def set_rows(self, first: int, row_lo, row_hi) -> None:
        """New bounds for rows ``first .. first + len(row_lo) - 1``."""
        lo, hi = _clip(row_lo), _clip(row_hi)
        which = np.arange(first, first + len(lo), dtype=np.int32)
        self._h.changeRowsBounds(len(which), which, lo, hi)

    def minimize(self, cost: np.ndarray, *, time_limit: float | None = None,
                 point: bool = True) -> LPResult:
        """Solve for ``cost``, starting from the previous basis; ``point=False`` returns
        the optimal value only (copying the solution out costs more than a warm re-solve).

        Raises
        ------
        SolverError
            When HiGHS ends in any state but optimal, infeasible, unbounded or timed out.
        """
        self._h.changeColsCost(self.n, self._cols, np.asarray(cost, dtype=float))
        if time_limit is not None:
            self._h.setOptionValue("time_limit", float(max(time_limit, 0.0)))
        self._h.run()
        model_status = self._h.getModelStatus()
        if model_status == highspy.HighsModelStatus.kUnboundedOrInfeasible:
            # presolve could not tell; without it the simplex can
            self._h.setOptionValue("presolve", "off")
            self._h.run()
            model_status = self._h.getModelStatus()
        status = _STATUS.get(model_status)
        if status is None:
            raise SolverError(f"HiGHS: {self._h.modelStatusToString(model_status)}")
        info = self._h.getInfo()
        bound = float(info.mip_dual_bound) if np.isfinite(info.mip_dual_bound) else -np.inf
        found = info.primal_solution_status == highspy.SolutionStatus.kSolutionStatusFeasible
        feasible = status == OPTIMAL or (status == TIME_LIMIT and found)
        if not feasible:
            return LPResult(status, None, None, bound)
        if not point:
            return LPResult(status, None, float(info.objective_function_value), bound)
        x = np.array(self._h.getSolution().col_value)
        return LPResult(status, x, float(np.asarray(cost) @ x), bound)


def _clip(values) -> np.ndarray:
    """HiGHS's own infinity for unbounded sides."""
    return np.clip(np.asarray(values, dtype=float), -highspy.kHighsInf, highspy.kHighsInf)
