"""Play LPs reused between choices of pins that differ in a few pins, by their certificates.

grasp-math.md, "Play": a limit is kept where ``max q . t`` over the play polytope
``P(S) = {t : A t >= -g, r . t >= -clearance for the rows r of the pins S}`` is below its
room. The tightening asks this of hundreds of limits for choices ``S`` one pin apart, and
most answers do not change: by LP duality, an optimum ``t*`` for ``S`` with dual ``lam*``
stays the optimum for ``S'`` when

- every pin of ``S'`` not in ``S`` has ``r . t* >= -clearance`` (``t*`` is still in the
  polytope, so the maximum cannot fall below ``q . t*``), and
- ``lam*`` is zero on the rows of every pin of ``S`` not in ``S'`` (``lam*`` is still dual
  feasible with the same objective, so the maximum cannot rise above it).

Both are exact tests, so a reused value is the LP's optimum for ``S'``, not an estimate; only
the limits they fail are solved again: on 30 mixed parts at the default 1 mm, four in five
of the tightening's LPs are reused, and its planning takes 8 s instead of 14 s. Where only
the first holds, ``q . t*`` is a lower bound of the maximum, and a caller that asks only
whether a margin is above a floor (:meth:`PlayCache.margins_until`) has its answer where
that bound already breaks the limit, as a trial of the tightening that fails often does.
The last :data:`_KEPT` certificates of each limit are tried, not the last one only, since
the tightening goes back and forth between neighbouring choices: at 1 mm, 25-30% fewer LPs
on 6 and 20 triangles, 7-28% less planning on 10 and 20 triangles, Fig. 5e, the CAD mix
and 30 mixed parts (none on 20 squares), the same plans.

Where only the second holds, ``q . t*`` is an upper bound of the maximum (weak duality),
so ``room - q . t*`` bounds the margin from below. A trial of the tightening wants only the
least margin of its choice and the limit behind it, and a limit whose margin that bound
puts at or above the least found so far cannot be it: it is left unsolved (at 1 mm, 6-8%
fewer LPs on 6 and 20 triangles, the same pins on the 16 built-in sets).
"""

from __future__ import annotations

import numpy as np

from .errors import SolverError
from .geometry import matvec
from .lp import OPTIMAL, UNBOUNDED, LinearProgram
from .problem import FingerProblem
from .quality import play_lp
from .tolerance import LP_TOL

__all__ = ["PlayCache"]

Pick = tuple[int, float]


class _Certificate:
    """An optimum ``value`` of one query, its twist ``t`` and the pins whose rows carry
    its dual (``support``), valid for the choice ``picks``; choices of pins as bit sets
    over :attr:`PlayCache._bit` (a certificate is tested against every choice asked, and
    a set of a dozen pins is one integer operation). ``known`` and ``keeps``: the pins
    not in ``picks`` whose rows ``t`` has been tested against, and those it keeps."""

    __slots__ = ("keeps", "known", "picks", "support", "t", "value")

    def __init__(self, picks: int, value: float, t: np.ndarray, support: int):
        self.picks, self.value, self.t, self.support = picks, value, t, support
        self.known = self.keeps = 0


class PlayCache:
    """The largest slides ``q . t`` over the play polytope of a choice of pins on
    ``problem``, with ``clearance`` (mm) between each pin and its edge: solved by LP, or
    taken from an earlier choice's certificate where that is exact (module docstring).

    Queries are known by their rows' bytes, so a limit is found again whatever its index
    in the caller's arrays. Every value is the LP's optimum for the choice asked (up to the
    LP's own tolerance, :data:`~sgmo.tolerance.LP_TOL`), so callers decide as they would
    on fresh solves; what may differ is the last bits of a value, which is why a caller
    that needs answers independent of the order of its work starts each piece from a
    :meth:`snapshot` (:meth:`restore`). ``solved`` and ``reused`` count the LPs solved
    and the values taken from certificates.
    """

    def __init__(self, problem: FingerProblem, *, clearance: float):
        self.problem, self.clearance = problem, clearance
        self._rows: dict[Pick, np.ndarray] = {}
        # each pin ever asked for, its bit in the choices' bit sets (never renumbered: the
        # certificates of a snapshot keep theirs)
        self._bit: dict[Pick, int] = {}
        self._pins: list[Pick] = []
        self.solved = self.reused = 0
        self.restore({})

    def __getstate__(self) -> dict:
        """Pickled without its LP (HiGHS's models do not pickle): a worker that gets the
        cache makes its own at its first solve (:meth:`__setstate__`)."""
        return {**self.__dict__, "_lp": None}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self.restore(self._known)

    def snapshot(self) -> dict[bytes, tuple[_Certificate, ...]]:
        """The certificates known now, for :meth:`restore`."""
        return dict(self._known)

    def restore(self, known: dict[bytes, tuple[_Certificate, ...]]) -> None:
        """Know just the certificates of a :meth:`snapshot`, with a new LP (no basis): the
        values to come, to their last bits, then depend on the snapshot and the calls
        alone, not on what was solved in between."""
        self._known: dict[bytes, tuple[_Certificate, ...]] = dict(known)
        # one LP for every choice: each pin ever asked for has its rows, switched on
        # (>= -clearance) or off (free), so each solve starts from the last basis
        self._lp: LinearProgram | None = None
        self._slots: dict[Pick, np.ndarray] = {}
        self._owner: list[Pick] = []
        self._on: frozenset[Pick] = frozenset()

    def margins_until(self, picks: tuple[Pick, ...], queries: np.ndarray, rooms: np.ndarray,
                      *, floor: float = -np.inf, least: bool = False) -> np.ndarray:
        """``(q,)`` margins ``rooms - max q . t`` over the play polytope of ``picks`` (an
        endless room, ``inf``: a point on a curve, is kept without an LP, margin ``inf``).
        Once one is at or below ``floor`` the call ends, and the margins not looked at are
        ``nan``: the least margin is then exact above ``floor`` and at most ``floor``
        otherwise, what a comparison with ``floor`` needs. Margins known from certificates
        are looked at first, and margins that a certificate's twist shows at or below
        ``floor`` (module docstring), so a call may end before any LP. With ``least``,
        only the least margin and a limit at it are wanted: a margin that a certificate's
        dual shows to be at or above the least found so far is left ``nan`` without an LP
        (module docstring; the least is then exact to the duals' tolerance,
        :data:`~sgmo.tolerance.LP_TOL`).

        Raises
        ------
        SolverError
            When HiGHS fails on a bounded LP.
        """
        out = np.full(len(queries), np.nan)
        chosen = frozenset(picks)
        bits = self._bits(picks)
        keys = [q.tobytes() for q in queries]
        endless = np.isposinf(rooms)
        certs = [() if endless[k] else self._known.get(key, ()) for k, key in enumerate(keys)]
        todo: list[tuple[int, float]] = []  # limits to solve, and the least each may be
        for k, room in enumerate(rooms):
            if endless[k]:
                out[k] = np.inf
                continue
            exact, known, upper = self._valid(certs[k], bits)
            if not exact and room - known > floor:  # a bound that keeps the limit: solve
                todo.append((k, room - upper))
                continue
            out[k] = room - known
            if out[k] <= floor:
                return out
        lp, lowest = None, np.nanmin(out, initial=np.inf)
        for k, low in todo:
            if least and low >= lowest:  # its dual: at or above the least, not below
                continue
            if lp is None:
                lp = self._switched(picks, chosen)
            out[k] = rooms[k] - self._solve(lp, bits, keys[k], queries[k])
            lowest = min(lowest, out[k])
            if out[k] <= floor:
                break
        return out

    def _valid(self, certs: tuple[_Certificate, ...], chosen: int
               ) -> tuple[bool, float, float]:
        """``(True, value, value)`` from the latest of ``certs`` that is valid for the
        choice ``chosen`` (bits), else ``(False, lower, upper)``: bounds of its maximum.
        ``lower``, the largest value among those whose twist is still in the polytope of
        ``chosen`` (:meth:`_inside`; ``-inf`` if none is); ``upper``, the least among
        those whose dual leans on pins of ``chosen`` only, which stays dual feasible
        (``inf`` if none does)."""
        lower, upper = -np.inf, np.inf
        for cert in certs:
            dual = not cert.support & ~chosen
            if dual:
                upper = min(upper, cert.value)
            if not self._inside(cert, chosen):
                continue
            if dual:
                self.reused += 1
                return True, cert.value, cert.value
            lower = max(lower, cert.value)
        return False, lower, upper

    def _inside(self, cert: _Certificate, chosen: int) -> bool:
        """Whether ``cert``'s twist is in the play polytope of ``chosen``: it keeps the
        rows of each pin of ``chosen`` not in its own choice (the rows of the others are
        gone or were kept), each pin's verdict found once."""
        new = chosen & ~cert.picks
        if new & cert.known & ~cert.keeps:
            return False
        unknown = new & ~cert.known
        while unknown:
            low = unknown & -unknown
            unknown ^= low
            cert.known |= low
            rows = self.pick_rows(self._pins[low.bit_length() - 1])
            if not (matvec(rows, cert.t) >= -self.clearance - LP_TOL).all():
                return False
            cert.keeps |= low
        return True

    def _bits(self, picks: tuple[Pick, ...]) -> int:
        """The bit set of ``picks``, each new pin given the next bit."""
        out = 0
        for pick in picks:
            bit = self._bit.get(pick)
            if bit is None:
                bit = self._bit[pick] = len(self._pins)
                self._pins.append(pick)
            out |= 1 << bit
        return out

    def _switched(self, picks: tuple[Pick, ...], chosen: frozenset[Pick]) -> LinearProgram:
        """The play LP with the rows of ``chosen`` on and every other pin's off."""
        p = self.problem
        if self._lp is None:
            self._lp = play_lp(p.internal, np.zeros((0, p.internal.shape[1])),
                               self.clearance, p.gaps)
        new = [pick for pick in dict.fromkeys(picks) if pick not in self._slots]
        if new:
            rows = [self.pick_rows(pick) for pick in new]
            first = len(p.internal) + len(self._owner)
            for pick, r in zip(new, rows, strict=True):
                self._slots[pick] = np.arange(first, first + len(r))
                self._owner += [pick] * len(r)
                first += len(r)
            stacked = np.vstack(rows)
            free = np.full(len(stacked), np.inf)
            self._lp.add_rows(stacked, -free, free)
        for which, lo in ((chosen - self._on, -self.clearance), (self._on - chosen, -np.inf)):
            index = np.concatenate([self._slots[pick] for pick in sorted(which)] or [[]])
            self._lp.set_bounds(index, np.full(len(index), lo), np.full(len(index), np.inf))
        self._on = chosen
        return self._lp

    def _solve(self, lp: LinearProgram, chosen: int, key: bytes,
               query: np.ndarray) -> float:
        res = lp.minimize(-query, duals=True)
        self.solved += 1
        if res.status == UNBOUNDED:
            return np.inf  # no certificate to keep: a pin added may bound it
        if res.status != OPTIMAL:
            raise SolverError(f"play LP ended {res.status}")
        on_fingers = res.row_duals[len(self.problem.internal):]
        support = self._bits(tuple(self._owner[i] for i in np.flatnonzero(on_fingers)))
        value = float(-res.value)
        kept = self._known.get(key, ())[:_KEPT - 1]
        self._known[key] = (_Certificate(chosen, value, res.x, support), *kept)
        return value

    def pick_rows(self, pick: Pick) -> np.ndarray:
        """The rows of one pin (:meth:`FingerProblem.rows`), made once."""
        rows = self._rows.get(pick)
        if rows is None:
            rows = self._rows[pick] = self.problem.rows((pick,))
        return rows


#: Certificates kept for each limit, the latest first (module docstring): 8 gave as many
#: fewer LPs as 16, and each one kept is a test more for every limit asked.
_KEPT = 8
