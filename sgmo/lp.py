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
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import highspy
import numpy as np

from .effort import add_iterations
from .errors import SolverError

__all__ = ["INFEASIBLE", "LIMIT", "OPTIMAL", "TIME_LIMIT", "UNBOUNDED", "LPResult",
           "LinearProgram", "SparseRows"]

OPTIMAL, INFEASIBLE, UNBOUNDED = "optimal", "infeasible", "unbounded"
#: A MILP stopped at its work limit (nodes): deterministic, the same on any machine.
LIMIT = "work limit"
#: A MILP stopped at the safety time cap: the only status that depends on the clock.
TIME_LIMIT = "time limit"

_STATUS = {
    highspy.HighsModelStatus.kOptimal: OPTIMAL,
    highspy.HighsModelStatus.kInfeasible: INFEASIBLE,
    highspy.HighsModelStatus.kUnbounded: UNBOUNDED,
    highspy.HighsModelStatus.kSolutionLimit: LIMIT,
    highspy.HighsModelStatus.kIterationLimit: LIMIT,
    highspy.HighsModelStatus.kTimeLimit: TIME_LIMIT,
}

#: Ways to solve again when HiGHS ends in a state that is neither an answer nor a proof
#: (``Unknown``, ``Solve error``, ``Not Set``): nearly parallel rows from rounded inputs
#: (entries of 1e-9 beside 1) can stall the default dual simplex. Each retry starts from
#: no basis; the options are restored afterwards, so the next solve is warm again.
_RETRIES = (
    {"presolve": "off"},
    {"presolve": "off", "simplex_strategy": "other"},  # the other simplex
    {"solver": "ipm", "run_crossover": "on"},
    {"presolve": "off", "simplex_scale_strategy": 0, "simplex_strategy": "other"},
)

#: HiGHS's dual and primal simplex strategies.
_DUAL, _PRIMAL = 1, 4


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
    """``status`` is one of OPTIMAL, INFEASIBLE, UNBOUNDED, LIMIT, TIME_LIMIT; ``x`` and
    ``value`` are set when optimal, or when a limit stopped a MILP with a feasible point in
    hand; ``bound`` is the proven lower bound of a MILP's value (``-inf`` when none);
    ``row_duals`` the rows' dual values of an optimal LP, where asked for."""

    status: str
    x: np.ndarray | None
    value: float | None
    bound: float = -np.inf
    row_duals: np.ndarray | None = None


@dataclass(frozen=True)
class SparseRows:
    """An ``(m, n)`` constraint matrix by its entries: ``values`` at ``(rows, cols)``
    (coordinate form; an entry given twice is their sum). The MILPs' matrices are mostly
    zeros; building them so needs no scipy.sparse, whose import (with scipy's own) every
    run of the command line would wait for before planning."""

    shape: tuple[int, int]
    rows: np.ndarray
    cols: np.ndarray
    values: np.ndarray

    @classmethod
    def of(cls, a: np.ndarray | SparseRows) -> SparseRows:
        """``a``'s nonzeros (a dense ``(m, n)`` array), or ``a`` itself."""
        if isinstance(a, SparseRows):
            return a
        rows, cols = np.nonzero(a)
        return cls(a.shape, rows, cols, a[rows, cols].astype(float))

    @classmethod
    def stacked(cls, blocks: Sequence[np.ndarray | SparseRows]) -> SparseRows:
        """The blocks (dense or not, of one width) one under another."""
        parts = [cls.of(b) for b in blocks]
        offsets = np.cumsum([0] + [p.shape[0] for p in parts])
        return cls((int(offsets[-1]), parts[0].shape[1]),
                   np.concatenate([p.rows + off
                                   for p, off in zip(parts, offsets[:-1], strict=True)]),
                   np.concatenate([p.cols for p in parts]),
                   np.concatenate([p.values for p in parts]).astype(float))

    def by_row(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Row starts, column indices and values, row by row and by column within a row,
        repeated entries summed (scipy's canonical CSR form: HiGHS is given the same
        arrays as from ``csr_matrix``)."""
        order = np.lexsort((self.cols, self.rows))
        rows, cols, values = self.rows[order], self.cols[order], self.values[order]
        first = np.ones(len(rows), dtype=bool)
        first[1:] = (rows[1:] != rows[:-1]) | (cols[1:] != cols[:-1])
        at = np.flatnonzero(first)
        summed = np.add.reduceat(values, at) if len(at) else values
        starts = np.searchsorted(rows[at], np.arange(self.shape[0]))
        return starts.astype(np.int32), cols[at].astype(np.int32), summed.astype(float)


class LinearProgram:
    """``min c . x`` s.t. ``row_lo <= A x <= row_hi`` and ``col_lo <= x <= col_hi``.

    Parameters
    ----------
    a : (m, n) array or :class:`SparseRows`
    row_lo, row_hi : (m,) float, use ``-inf``/``inf`` for open sides
    col_lo, col_hi : (n,) float
    integer : (n,) bool, optional
        Integer columns (a MILP).
    primal : bool
        The model is solved again and again for new objectives only (the play and slip
        queries): after such a change the last basis stays primal feasible, so the primal
        simplex goes on from it (twice as fast as HiGHS's default dual simplex here).
    """

    def __init__(self, a, row_lo, row_hi, col_lo, col_hi, *, integer: np.ndarray | None = None,
                 primal: bool = False):
        with _stdout_closed_once():
            self._h = highspy.Highs()
        self._h.setOptionValue("output_flag", False)
        # one thread: the same answers whatever the machine's core count or load
        self._h.setOptionValue("threads", 1)
        self._simplex = _PRIMAL if primal else _DUAL
        self._h.setOptionValue("simplex_strategy", self._simplex)
        self.n = a.shape[1]
        self._h.addVars(self.n, _clip(col_lo), _clip(col_hi))
        self._cols = np.arange(self.n, dtype=np.int32)
        if integer is not None and np.any(integer):
            which = np.flatnonzero(integer).astype(np.int32)
            kinds = np.array([highspy.HighsVarType.kInteger] * len(which))
            self._h.changeColsIntegrality(len(which), which, kinds)
        self.add_rows(a, row_lo, row_hi)

    def add_rows(self, a, row_lo, row_hi) -> None:
        """Append constraints ``row_lo <= a x <= row_hi`` (``a`` dense or
        :class:`SparseRows`)."""
        starts, index, value = _rows(a)
        if len(starts):
            self._h.addRows(len(starts), _clip(row_lo), _clip(row_hi), len(value), starts,
                            index, value)

    def add_columns(self, a, col_lo, col_hi) -> None:
        """Append columns (cost 0) with entries ``a`` (dense, ``(rows so far, k)``) and
        bounds ``col_lo <= x <= col_hi``."""
        a = np.asarray(a, dtype=float)
        col, row = np.nonzero(a.T)  # column by column
        starts = np.searchsorted(col, np.arange(a.shape[1])).astype(np.int32)
        self._h.addCols(a.shape[1], np.zeros(a.shape[1]), _clip(col_lo), _clip(col_hi),
                        len(col), starts, row.astype(np.int32), a.T[col, row])
        self.n += a.shape[1]
        self._cols = np.arange(self.n, dtype=np.int32)

    def set_column_bounds(self, which, col_lo, col_hi) -> None:
        """New bounds for the columns ``which`` (indices); the basis is kept."""
        which = np.asarray(which, dtype=np.int32)
        if len(which):
            self._h.changeColsBounds(len(which), which, _clip(col_lo), _clip(col_hi))

    def set_rows(self, first: int, row_lo, row_hi) -> None:
        """New bounds for rows ``first .. first + len(row_lo) - 1``."""
        self.set_bounds(np.arange(first, first + len(row_lo)), row_lo, row_hi)

    def set_bounds(self, which, row_lo, row_hi) -> None:
        """New bounds for the rows ``which`` (indices); the basis is kept."""
        which = np.asarray(which, dtype=np.int32)
        if len(which):
            self._h.changeRowsBounds(len(which), which, _clip(row_lo), _clip(row_hi))

    def minimize(self, cost: np.ndarray, *, nodes: int | None = None,
                 time_cap: float | None = None, point: bool = True,
                 duals: bool = False) -> LPResult:
        """Solve for ``cost``, starting from the previous basis; ``point=False`` returns
        the optimal value only (copying the solution out costs more than a warm re-solve);
        ``duals=True`` also the rows' dual values (an LP's optimality certificate).

        ``nodes`` bounds a MILP's branch-and-bound nodes (status LIMIT when reached): the
        work limit that makes answers the same on every machine. ``time_cap`` (s) is a
        safety stop only (status TIME_LIMIT), for the caller to report.

        A state that is neither an answer nor a proof is solved again another way
        (:data:`_RETRIES`) before it is an error.

        Raises
        ------
        SolverError
            When every way ends in a state but optimal, infeasible, unbounded or a limit.
        """
        self._h.changeColsCost(self.n, self._cols, np.asarray(cost, dtype=float))
        if nodes is not None:
            self._h.setOptionValue("mip_max_nodes", int(max(nodes, 1)))
        if time_cap is not None:
            self._h.setOptionValue("time_limit", float(max(time_cap, 0.0)))
        status = self._run()
        for retry in _RETRIES:
            if status is not None:
                break
            status = self._run_with(retry)
        if status is None:
            name = self._h.modelStatusToString(self._h.getModelStatus())
            raise SolverError(f"HiGHS: {name} (after {len(_RETRIES)} other ways)")
        info = self._info
        bound = float(info.mip_dual_bound) if np.isfinite(info.mip_dual_bound) else -np.inf
        found = info.primal_solution_status == highspy.SolutionStatus.kSolutionStatusFeasible
        feasible = status == OPTIMAL or (status in (LIMIT, TIME_LIMIT) and found)
        if not feasible:
            return LPResult(status, None, None, bound)
        if not point:
            return LPResult(status, None, float(info.objective_function_value), bound)
        solution = self._h.getSolution()
        x = np.array(solution.col_value)
        row_duals = np.array(solution.row_dual) if duals else None
        return LPResult(status, x, float(np.asarray(cost) @ x), bound, row_duals)

    def _run(self) -> str | None:
        """One solve; the status name, or ``None`` for a state that answers nothing."""
        self._solve()
        model_status = self._h.getModelStatus()
        if model_status == highspy.HighsModelStatus.kUnboundedOrInfeasible:
            # presolve could not tell; without it the simplex can
            return self._run_with({"presolve": "off"})
        return _STATUS.get(model_status)

    def _run_with(self, options: dict[str, object]) -> str | None:
        saved = {k: _option(self._h, k) for k in options}
        other = _DUAL if self._simplex == _PRIMAL else _PRIMAL
        for k, v in options.items():
            self._h.setOptionValue(k, other if v == "other" else v)
        self._h.clearSolver()
        try:
            self._solve()
            return _STATUS.get(self._h.getModelStatus())
        finally:
            for k, v in saved.items():
                self._h.setOptionValue(k, v)

    def _solve(self) -> None:
        self._h.run()
        info = self._info = self._h.getInfo()  # the last solve's, for minimize()
        add_iterations(max(int(info.simplex_iteration_count), 0)
                       + max(int(info.ipm_iteration_count), 0))


def _rows(a) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Row starts, column indices and values of ``a``'s nonzeros, row by row (a dense
    array's without a :class:`SparseRows` made of it: the play LPs are built anew for
    every trial of the tightening)."""
    if isinstance(a, SparseRows):
        return a.by_row()
    rows, cols = np.nonzero(a)
    starts = np.searchsorted(rows, np.arange(a.shape[0])).astype(np.int32)
    return starts, cols.astype(np.int32), a[rows, cols].astype(float)


def _option(h: highspy.Highs, name: str) -> object:
    """An option's value (highspy returns ``(status, value)`` in some versions)."""
    value = h.getOptionValue(name)
    return value[1] if isinstance(value, tuple) else value


def _clip(values) -> np.ndarray:
    """HiGHS's own infinity for unbounded sides."""
    return np.clip(np.asarray(values, dtype=float), -highspy.kHighsInf, highspy.kHighsInf)
