"""Linear programs solved with HiGHS, built once and re-solved warm for new objectives.

The planner solves many LPs that differ only in their objective (play in 10 directions per
body, the two ends of each allowed region, random placements). ``scipy.optimize.linprog``
rebuilds and re-validates the model each call (~2.5 ms); HiGHS's own interface re-solves
from the last basis in ~0.2 ms.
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

__all__ = ["INFEASIBLE", "OPTIMAL", "UNBOUNDED", "LPResult", "LinearProgram"]

OPTIMAL, INFEASIBLE, UNBOUNDED = "optimal", "infeasible", "unbounded"

_STATUS = {
    highspy.HighsModelStatus.kOptimal: OPTIMAL,
    highspy.HighsModelStatus.kInfeasible: INFEASIBLE,
    highspy.HighsModelStatus.kUnbounded: UNBOUNDED,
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
    """``status`` is one of OPTIMAL, INFEASIBLE, UNBOUNDED; ``x`` and ``value`` are set
    when optimal."""

    status: str
    x: np.ndarray | None
    value: float | None


class LinearProgram:
    """``min c . x`` s.t. ``row_lo <= A x <= row_hi`` and ``col_lo <= x <= col_hi``.

    Parameters
    ----------
    a : (m, n) array or sparse matrix
    row_lo, row_hi : (m,) float, use ``-inf``/``inf`` for open sides
    col_lo, col_hi : (n,) float
    """

    def __init__(self, a, row_lo, row_hi, col_lo, col_hi):
        with _stdout_closed_once():
            self._h = highspy.Highs()
        self._h.setOptionValue("output_flag", False)
        a = csr_matrix(a)
        self.n = a.shape[1]
        inf = highspy.kHighsInf
        clip = lambda v: np.clip(np.asarray(v, dtype=float), -inf, inf)  # noqa: E731
        self._h.addVars(self.n, clip(col_lo), clip(col_hi))
        if a.shape[0]:
            self._h.addRows(a.shape[0], clip(row_lo), clip(row_hi), a.nnz,
                            a.indptr[:-1].astype(np.int32), a.indices.astype(np.int32),
                            a.data.astype(float))
        self._cols = np.arange(self.n, dtype=np.int32)

    def minimize(self, cost: np.ndarray) -> LPResult:
        """Solve for ``cost``, starting from the previous basis.

        Raises
        ------
        SolverError
            When HiGHS ends in any state but optimal, infeasible or unbounded.
        """
        self._h.changeColsCost(self.n, self._cols, np.asarray(cost, dtype=float))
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
        if status != OPTIMAL:
            return LPResult(status, None, None)
        x = np.array(self._h.getSolution().col_value)
        return LPResult(status, x, float(np.asarray(cost) @ x))
