"""The fewest fingers that immobilise the whole set, and that keep every contact in place.

grasp-math.md, "Fingers along an edge": choosing candidate fingers is a MILP
(:class:`sgmo.milp.FingerMilp`); where each chosen finger sits is an LP
(:func:`sgmo.placing.place_fingers`). Every answer is re-checked by the exact whole-set test
(:func:`sgmo.immobility.check_immobility`); a choice that fails it is cut off, with a cut for
the free motion it left, and the MILP solved again. With a clearance, an answer must also
keep every contact more than a corner allowance from its edge's ends within the play
("Play under clearance"); where no choice the cuts reach does, the first answer that holds
is reinforced with pins until it does (:func:`reinforce`).

All limits are counts (MILP nodes, cuts, added pins): the same problem gets the same answer
on every machine and under any load. The only clock is an optional safety cap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .effort import SafetyClock
from .errors import InfeasibleError, SearchLimitError
from .lp import INFEASIBLE, OPTIMAL, TIME_LIMIT
from .milp import FingerMilp
from .placing import place_fingers, settle
from .problem import FingerProblem
from .quality import farthest, slides
from .tolerance import LP_TOL

__all__ = ["FingerSolution", "minimum_fingers", "reinforce"]

#: A MILP answer that fails a test is cut off and re-solved at most this often.
_MAX_CUTS = 25

#: Give up cutting after this many choices that let a contact slip, and reinforce the
#: first instead: each costs a MILP solve, a centring and the slip LPs, all growing with
#: the set. :data:`_SLIP_WORK` divided by the number of parts, at least 1 (6 triangles:
#: 16 cuts, 50 parts: 2); with ``at_most`` (a search asking to beat its best) at most 4.
_MAX_SLIP_CUTS = 4
_SLIP_WORK = 100

#: Positions (fractions of a stretch) at which :func:`reinforce` tries a pin, and how many
#: of the pins that cut the worst slide deepest it compares by the slide they leave.
_REINFORCE_AT = (0.25, 0.5, 0.75)
_LOOK_AHEAD = 6


@dataclass(frozen=True)
class FingerSolution:
    """Chosen fingers as ``(candidate index, u)``, whether the count is a proven minimum, and
    the best lower bound on the count for this arrangement and these candidates; with a
    clearance, also the picks' least slip margin (mm, :meth:`FingerProblem.slip_margins`).
    ``bound_is_optimum``: the bound is the first-order optimum itself, which no longer
    solve can raise (the answer has more fingers only because fewer let a contact slip).
    ``reinforced``: how many pins :func:`reinforce` added to a first-order answer."""

    picks: tuple[tuple[int, float], ...]
    proven: bool
    lower_bound: int
    slip_margin: float | None = None
    bound_is_optimum: bool = False
    reinforced: int = 0


def minimum_fingers(problem: FingerProblem, *, nodes: int, seed: int = 0,
                    at_most: int | None = None, clearance: float | None = None,
                    corner: float = 0.0, clock: SafetyClock | None = None) -> FingerSolution:
    """The fewest fingers on the candidate stretches that immobilise the whole set.

    With ``clearance``, every answer has its sliding fingers centred in their allowed
    regions and must keep every contact (pins and the parts' own) more than ``corner``
    (mm) from its edge's ends within the play (:meth:`FingerProblem.slip_margins`). A choice
    that does not is cut off, or, when one of its notch pins slips, that notch is dropped
    from the candidates (and if the drops leave no answer, the MILP starts again and cuts
    choices one by one: a notch that slips beside some fingers may hold beside others).
    The MILP's bound from before any such cut still holds for every choice, so an answer
    that meets it is still proven minimal. When the cuts run out, the first choice that
    held to first order is reinforced with pins until its contacts keep their places.

    Parameters
    ----------
    problem : FingerProblem
    nodes : int
        Branch-and-bound nodes for each MILP solve: the work limit.
    seed : int
        Seeds the random LP objectives that place fingers at generic (full-rank) positions.
    at_most : int, optional
        Look only for choices of at most this many fingers (a search that needs to beat
        its best so far lets HiGHS prune at once).
    clock : SafetyClock, optional
        The safety cap; each solve stops when it runs out (and the clock says so).

    Raises
    ------
    InfeasibleError
        No choice of candidate fingers (of at most ``at_most``) immobilises the set.
    SearchLimitError
        The work limits ran out before a verified answer.
    SolverError
        HiGHS failed every way it was asked.
    """
    if not problem.segments:
        raise InfeasibleError("no pin fits on any free edge")
    hunt = _Hunt(problem, at_most=at_most, nodes=nodes, seed=seed, clock=clock)
    found = hunt.run(clearance=clearance, corner=corner)
    if found is not None:
        return found
    room = None if at_most is None or hunt.slipped is None else at_most - len(hunt.slipped)
    if hunt.slipped is not None and clearance is not None and (room is None or room > 0):
        picks, slip = reinforce(problem, hunt.slipped, clearance=clearance, corner=corner,
                                most=room)
        if slip > corner:
            return FingerSolution(picks, False, hunt.bound, slip, hunt.optimum,
                                  len(picks) - len(hunt.slipped))
    if hunt.infeasible:
        limit = "" if at_most is None else f" with at most {at_most} fingers"
        raise InfeasibleError(f"no choice of fingers on the free edges{limit} "
                              "immobilises the set")
    raise SearchLimitError(hunt.why or "no finger choice passed the exact test "
                           "within the work limits")


class _Hunt:
    """The loop of :func:`minimum_fingers`: solve, place, test, cut.

    ``exact`` stays true while every cut so far is valid for every placement (motion cuts
    only): the MILP's bound is then a proof. ``dropping``: a notch pin that slips is
    forbidden outright (phase one); once that leaves nothing, the model starts again and
    cuts choices one by one (phase two).
    """

    def __init__(self, problem: FingerProblem, *, at_most: int | None, nodes: int, seed: int,
                 clock: SafetyClock | None):
        self.problem, self.at_most, self.nodes, self.clock = problem, at_most, nodes, clock
        self.rng = np.random.default_rng(seed)
        self.model = FingerMilp(problem, at_most)
        self.bound, self.optimum, self.exact = self.model.floor, False, True
        self.dropping, self.dropped, self.slips = True, False, 0
        self.slip_cuts = max(1, _SLIP_WORK // problem.n_bodies)
        if at_most is not None:
            self.slip_cuts = min(self.slip_cuts, _MAX_SLIP_CUTS)
        self.slipped: tuple[tuple[int, float], ...] | None = None
        self.infeasible = False
        self.why = ""

    def run(self, *, clearance: float | None, corner: float) -> FingerSolution | None:
        for _ in range(_MAX_CUTS):
            res = self.model.solve(nodes=self.nodes,
                                   time_cap=None if self.clock is None else self.clock.left())
            if res.status == TIME_LIMIT and self.clock is not None:
                self.clock.hit = True
            if res.status == INFEASIBLE and self.dropped:
                # dropping notch pins was too hasty: look again, cutting choices one by one
                self.model, self.dropping, self.dropped = FingerMilp(self.problem,
                                                                     self.at_most), False, False
                continue
            if res.status == INFEASIBLE:
                self.infeasible = self.exact
                self.why = "no placement found for the finger choices left"
                return None
            if res.x is None:
                self.why = "the finger MILP found no answer within its work limit"
                return None
            if self.exact:
                self.bound = max(self.bound, math.ceil(res.bound - LP_TOL))
                self.optimum = res.status == OPTIMAL
            found = self._try(self.model.chosen(res.x), res.x, clearance, corner)
            if found is not None:
                return found
            if self.slips > self.slip_cuts:
                self.why = f"{self.slips} finger choices each let a contact slip"
                return None
        self.why = f"no finger choice passed the exact test within {_MAX_CUTS} cuts"
        return None

    def _try(self, chosen: np.ndarray, milp_x: np.ndarray, clearance: float | None,
             corner: float) -> FingerSolution | None:
        """Place and test one choice: the answer, or ``None`` after cutting it off."""
        picks, motions = place_fingers(self.problem, chosen, self.rng, milp_x)
        if picks is None:
            blocked = [self.model.block(motion) for motion in motions]
            if not any(mask is not None and not mask[chosen].any() for mask in blocked):
                self.model.cut(chosen)
                self.exact = False
            return None
        slip = None
        if clearance is not None:
            picks, slip, notches = settle(self.problem, picks, clearance, corner)
            if slip <= corner:
                self._slipped(picks, chosen, notches)
                return None
        # the bound came from exact solves only: it holds for every choice
        return FingerSolution(picks, self.bound >= len(picks), self.bound, slip, self.optimum)

    def _slipped(self, picks: tuple[tuple[int, float], ...], chosen: np.ndarray,
                 notches: list[int]) -> None:
        if self.slipped is None:
            self.slipped = picks
        self.exact, self.slips = False, self.slips + 1
        # first drop a notch pin that slips, though other fingers might hold it better:
        # one cut instead of one for each choice it is in
        if notches and self.dropping:
            self.model.forbid(notches)
            self.dropped = True
        else:
            self.model.cut(chosen)


def reinforce(problem: FingerProblem, picks: tuple[tuple[int, float], ...], *,
              clearance: float, corner: float, most: int | None = None
              ) -> tuple[tuple[tuple[int, float], ...], float]:
    """Add pins to immobilising ``picks`` until every contact keeps more than ``corner``
    (mm) from its edge's end within the play, or ``most`` pins (default: one per body, at
    least 4) have been added. Returns the picks and their least slip margin.

    Each step finds the worst margin's slide and the twist ``t`` of the play polytope that
    realises it (:func:`sgmo.quality.farthest`). With a pin, ``row . t >= -clearance`` must
    hold, so a pin with ``row . t`` far below ``-clearance`` cuts that twist off; of the
    :data:`_LOOK_AHEAD` pins that cut it deepest, the one that leaves the smallest slide
    is added (the polytope is degenerate: another twist often slides as far). Adding rows
    only shrinks the play, so no margin gets worse and the set stays immobilised.
    """
    most = max(4, problem.n_bodies) if most is None else most
    options = [(k, u) for k in range(len(problem.segments)) for u in _REINFORCE_AT]
    option_rows = problem.rows(tuple(options))
    picks = tuple(picks)
    for _ in range(most):
        _, _, queries = problem.slip_queries(picks)
        margins, _ = problem.slip_margins(picks, clearance=clearance)
        if not len(margins) or margins.min() > corner:
            break
        pick = _reinforcement(problem, picks, queries[int(np.argmin(margins))], options,
                              option_rows, clearance)
        if pick is None:
            break
        picks = (*picks, pick)
    margins, _ = problem.slip_margins(picks, clearance=clearance)
    return picks, float(margins.min()) if len(margins) else math.inf


def _reinforcement(problem: FingerProblem, picks: tuple[tuple[int, float], ...],
                   query: np.ndarray, options: list[tuple[int, float]],
                   option_rows: np.ndarray, clearance: float) -> tuple[int, float] | None:
    """The pin of :func:`reinforce`'s step, or ``None`` when no pin cuts the worst slide."""
    rows = problem.rows(picks)
    t = farthest(problem.internal, rows, query, clearance=clearance, gaps=problem.gaps)
    if t is None:
        return None
    used = {k for k, _ in picks}
    score = option_rows @ t
    score[[j for j, (k, _) in enumerate(options) if k in used]] = np.inf
    deepest = [int(j) for j in np.argsort(score, kind="stable")[:_LOOK_AHEAD]
               if score[j] < -clearance]
    if not deepest:
        return None
    left = [slides(problem.internal, np.vstack([rows, option_rows[j]]), query[None],
                   clearance=clearance, gaps=problem.gaps)[0] for j in deepest]
    return options[deepest[int(np.argmin(left))]]
