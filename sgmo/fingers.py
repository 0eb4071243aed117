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
from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import partial

import numpy as np

from .effort import SafetyClock
from .errors import InfeasibleError, SearchLimitError
from .immobility import holds
from .lanes import run_lanes
from .lp import INFEASIBLE, OPTIMAL, TIME_LIMIT, LPResult
from .milp import FingerMilp
from .placing import place_fingers, settle
from .problem import FingerProblem
from .quality import slides
from .tighten import (
    closest_reach,
    deepest_cuts,
    exchange,
    fewest_within,
    out_of_reach,
    tighten,
)
from .tolerance import LP_TOL

__all__ = ["FingerSolution", "closest_within", "minimum_fingers", "minimum_fingers_each",
           "reinforce", "tightest", "toward_looser"]

#: A MILP answer that fails a test is cut off and re-solved at most this often.
_MAX_CUTS = 25

#: Give up cutting after this many choices that let a contact slip, and reinforce the
#: first instead: each costs a MILP solve, a centring and the slip LPs, all growing with
#: the set. :data:`_SLIP_WORK` divided by the number of parts, at least 1, at most a
#: third of :data:`_MAX_CUTS` (6 triangles: 8 cuts, 50 parts: 2); with ``at_most`` (a
#: search asking to beat its best) at most :data:`_MAX_SLIP_CUTS`.
_MAX_SLIP_CUTS = 4
_SLIP_WORK = 100

#: Positions (fractions of a stretch) at which :func:`reinforce` tries a pin, and how many
#: of the pins that cut the worst slide deepest it compares by the slide they leave.
_REINFORCE_AT = (0.1, 0.3, 0.5, 0.7, 0.9)
_LOOK_AHEAD = 8

#: Pins that tightening to a play limit may add: this many a part, and
#: :data:`_TIGHTEN_EXTRA` more (a nut alone needs 4 more before deletion drops one; 20
#: parts seldom need 2 a part, and beyond 3 holding them in groups apart does better).
_TIGHTEN_PINS, _TIGHTEN_EXTRA = 3, 4

#: :func:`_fewer_within` runs the exact play MILP on sets of at most this many parts, each
#: solve within this many nodes: its LPs are large and degenerate (2 triangles: about 1500
#: simplex iterations a node), so it serves small sets only (3 squares at 1 mm: 7 pins,
#: against 13 from tightening). 150 nodes, not 40: Fig. 5e at 1 mm takes 5 pins, not 6, and
#: the 16 paper sets, their rounded twins and random-00..05 keep theirs, in about the same
#: time (most of a solve is its root).
_EXACT_PARTS, _EXACT_NODES = 4, 150


@dataclass(frozen=True)
class FingerSolution:
    """Chosen fingers as ``(candidate index, u)``, whether the count is a proven minimum, and
    the best lower bound on the count for this arrangement and these candidates; with a
    clearance, also how far the picks keep within the limits (mm,
    :meth:`FingerProblem.excess`). ``bound_is_optimum``: the bound is the first-order
    optimum itself, which no longer solve can raise (the answer has more fingers only
    because fewer let a contact slip). ``reinforced``: how many pins :func:`reinforce`
    added to a first-order answer. ``within``: the picks meet the play limit too (False:
    held, every contact in place, but some point moves farther than ``max_play``)."""

    picks: tuple[tuple[int, float], ...]
    proven: bool
    lower_bound: int
    excess: float | None = None
    bound_is_optimum: bool = False
    reinforced: int = 0
    within: bool = True

    def rank(self) -> tuple[bool, float, int]:
        """Better first: within the play limit, then the fewest pins; looser than it,
        the tightest first (the largest least margin), then the fewest pins."""
        if self.within:
            return (False, len(self.picks), 0)
        return (True, -round(self.excess or 0.0, 6), len(self.picks))

    def beatable(self) -> bool:
        """Another choice could rank better: this one is looser than the play limit, or
        has more pins than the first-order bound, which no held choice goes below."""
        return not self.within or len(self.picks) > self.lower_bound


#: What :func:`_placement` returns: the held picks, and their answer (``None``: skipped).
_Placed = tuple[tuple[tuple[int, float], ...] | None, FingerSolution | None]


def minimum_fingers(problem: FingerProblem, *, nodes: int, seed: int = 0,
                    at_most: int | None = None, clearance: float | None = None,
                    corner: float = 0.0, max_play: float = math.inf,
                    clock: SafetyClock | None = None, quick: bool = False,
                    jobs: int = 1, placements: int = 1) -> FingerSolution:
    """The fewest fingers on the candidate stretches that immobilise the whole set.

    With ``clearance``, every answer has its sliding fingers centred in their allowed
    regions and must keep every contact (pins and the parts' own) more than ``corner``
    (mm) from its edge's ends within the play (:meth:`FingerProblem.slip_margins`). A
    choice that does not is cut off, or, when one of its pins slips, that pin's candidate
    (its stretch, or its notch) is dropped (and if the drops leave no answer, the MILP
    starts again and cuts choices one by one: a pin that slips beside some fingers may
    hold beside others). The MILP's bound from before any such cut still holds for every
    choice, so an answer that meets it is still proven minimal. When the cuts run out,
    the choice that held to first order and slipped least is reinforced with pins until
    its contacts keep their places (:func:`reinforce`).

    With a finite ``max_play`` (mm) the held answer is then tightened until no point of
    any part moves farther (:func:`sgmo.tighten.tighten`); its count stays the lower
    bound. Where that fails, or needs more than ``at_most`` pins, the held answer comes
    back with ``within=False`` (held, but looser than asked), tightened as far as it went
    (:func:`tightest`). With ``placements`` > 1 the held answers placed from ``seed``,
    ``seed + 1``, ... are each tightened, the best by :meth:`FingerSolution.rank` kept
    (the earliest of equals): the tightening adds pins greedily over a degenerate play
    polytope, so where it ends depends on where the held pins sit.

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
    quick : bool
        Where no choice can meet ``max_play`` (:func:`sgmo.tighten.out_of_reach`), return
        the held answer as it is (``within=False``), not tightened as far as it goes: what
        a search needs that scores many arrangements and tightens only the one it keeps.
    jobs : int
        Processes the tightening, and the placements, may use (:func:`sgmo.tighten.tighten`,
        :func:`sgmo.lanes.run_lanes`); any number gives the same answer.
    placements : int
        Held answers tightened, each placed from its own seed (with a finite ``max_play``).

    Raises
    ------
    InfeasibleError
        No choice of candidate fingers (of at most ``at_most``) immobilises the set.
    SearchLimitError
        The work limits ran out before a verified answer.
    SolverError
        HiGHS failed every way it was asked.
    """
    return minimum_fingers_each([problem], nodes=nodes, seed=seed, at_most=at_most,
                                clearance=clearance, corner=corner, max_play=max_play,
                                clock=clock, quick=quick, jobs=jobs,
                                placements=[placements])[0]


def minimum_fingers_each(problems: list[FingerProblem], *, nodes: int, seed: int,
                         at_most: int | None, clearance: float | None, corner: float,
                         max_play: float, clock: SafetyClock | None, quick: bool, jobs: int,
                         placements: list[int], closest: bool = False
                         ) -> list[FingerSolution]:
    """:func:`minimum_fingers` of each of ``problems``, problem ``i`` from
    ``placements[i]`` placements (with a finite ``max_play``): with ``jobs`` > 1, every
    placement of every problem at once (:func:`sgmo.lanes.run_lanes`; the groups held
    apart, :mod:`sgmo.groups`, are several problems), the same answers as one by one.
    ``closest`` (with ``quick``): a problem that no choice brings within ``max_play`` is
    tightened toward the closest limit in reach (:func:`sgmo.tighten.closest_reach`), not
    returned as held: small problems (a group's), whose tightening is cheap.

    Raises
    ------
    InfeasibleError, SearchLimitError, SolverError
        As :func:`minimum_fingers`, for the first problem that raises.
    """
    if clearance is None or not math.isfinite(max_play):
        return [_held_fingers(problem, nodes=nodes, seed=seed, at_most=at_most,
                              clearance=clearance, corner=corner, clock=clock)
                for problem in problems]
    each = partial(_placement, nodes=nodes, seed=seed, at_most=at_most, clearance=clearance,
                   corner=corner, max_play=max_play, clock=clock, quick=quick,
                   closest=closest)
    tasks = [(i, k) for i, count in enumerate(placements) for k in range(count)]
    if jobs > 1 and len(tasks) > 1:
        done = run_lanes(partial(_placement_of, problems, each,
                                 _inner_jobs(problems, tasks, jobs)), tasks, jobs=jobs)
        answers: list[list[_Placed]] = [[] for _ in problems]
        for (i, _), answer in zip(tasks, done, strict=True):
            answers[i].append(answer)
    else:
        answers = [_one_by_one(partial(each, problem, jobs=jobs), count)
                   for problem, count in zip(problems, placements, strict=True)]
    return [min((a for _, a in found if a is not None), key=FingerSolution.rank)
            for found in answers]


def _inner_jobs(problems: list[FingerProblem], tasks: list[tuple[int, int]], jobs: int
                ) -> dict[tuple[int, int], int]:
    """Processes each task's tightening may use: ``jobs`` shared in proportion to the
    task's parts, rounded up. Equal tasks share the pool's processes and tighten alone
    (placements of one problem; groups of one size), while a group that outweighs the
    rest (20 triangles: a group of 6 beside a group of 2) tightens on the cores the small
    ones leave: 3.5 s alone against 1.0 s on two (its runs, :func:`sgmo.tighten.tighten`).
    Where the work runs never changes the answers."""
    total = sum(problems[i].n_bodies for i, _ in tasks)
    return {(i, k): max(1, math.ceil(jobs * problems[i].n_bodies / total)) for i, k in tasks}


def _placement_of(problems: list[FingerProblem], each: Callable[..., _Placed],
                  inner: dict[tuple[int, int], int], task: tuple[int, int]) -> _Placed:
    """Placement ``task[1]`` of problem ``task[0]`` on ``inner[task]`` processes (a pool's
    job: picklable)."""
    return each(problems[task[0]], task[1], jobs=inner[task])


def _one_by_one(each: Callable[..., _Placed], placements: int) -> list[_Placed]:
    """The placements of one problem in turn, after the first only where it is beatable
    and not with the first's held picks (the same held pins tighten the same way)."""
    answers = [each(0)]
    if answers[0][1].beatable():
        answers += [each(k, unless=answers[0][0]) for k in range(1, placements)]
    return answers


def _placement(problem: FingerProblem, k: int, *, nodes: int, seed: int,
               at_most: int | None, clearance: float, corner: float, max_play: float,
               clock: SafetyClock | None, quick: bool, jobs: int, closest: bool = False,
               unless: tuple[tuple[int, float], ...] | None = None) -> _Placed:
    """Placement ``k`` of :func:`minimum_fingers` with a finite ``max_play``: the held
    answer placed from ``seed + k``, tightened (or, ``quick`` and out of reach, marked
    loose). Returns its held picks and that answer; ``(None, None)`` where placement
    ``k`` > 0 finds no held answer, or holds with the picks ``unless`` (whose answer is
    known). Placement 0 raises as :func:`minimum_fingers` does."""
    try:
        found = _held_fingers(problem, nodes=nodes, seed=seed + k, at_most=at_most,
                              clearance=clearance, corner=corner, clock=clock)
    except (InfeasibleError, SearchLimitError):
        if k == 0:
            raise
        return None, None
    if found.picks == unless:
        return None, None
    if clock is not None and clock.expired():
        # the safety cap: held and measured, not tightened (the plan says it was capped)
        return found.picks, _loose(problem, found, clearance=clearance, corner=corner,
                                   max_play=max_play)
    if quick and out_of_reach(problem, found.picks, clearance=clearance, corner=corner,
                              max_play=max_play):
        loose = _loose(problem, found, clearance=clearance, corner=corner, max_play=max_play)
        if closest:
            loose = closest_within(problem, found, loose, clearance=clearance,
                                   corner=corner, max_play=max_play, at_most=at_most,
                                   jobs=jobs, clock=clock)
        return found.picks, loose
    return found.picks, tightest(problem, found, clearance=clearance, corner=corner,
                                 max_play=max_play, at_most=at_most, jobs=jobs, clock=clock)


def _held_fingers(problem: FingerProblem, *, nodes: int, seed: int, at_most: int | None,
                  clearance: float | None, corner: float, clock: SafetyClock | None
                  ) -> FingerSolution:
    """:func:`minimum_fingers` without a play limit."""
    if not problem.segments:
        raise InfeasibleError("no pin fits on any free edge")
    hunt = _Hunt(problem, at_most=at_most, nodes=nodes, seed=seed, clock=clock)
    found = hunt.run(clearance=clearance, corner=corner)
    if found is not None:
        return found
    room = None if at_most is None or hunt.slipped is None else at_most - len(hunt.slipped)
    if hunt.slipped is not None and clearance is not None and (room is None or room > 0):
        picks, excess, added = reinforce(problem, hunt.slipped, clearance=clearance,
                                         corner=corner, most=room)
        if excess > 0 and (at_most is None or len(picks) <= at_most):
            return FingerSolution(picks, False, hunt.bound, excess, hunt.optimum, added)
    if hunt.infeasible:
        limit = "" if at_most is None else f" with at most {at_most} fingers"
        raise InfeasibleError(f"no choice of fingers on the free edges{limit} "
                              "immobilises the set")
    raise SearchLimitError(hunt.why or "no finger choice passed the exact test "
                           "within the work limits")


def tightest(problem: FingerProblem, held: FingerSolution, *, clearance: float,
             corner: float, max_play: float, at_most: int | None = None,
             jobs: int = 1, clock: SafetyClock | None = None) -> FingerSolution:
    """``held`` (immobilising, every contact in place) tightened to the finite
    ``max_play`` (mm; :func:`sgmo.tighten.tighten`, then on small sets the exact play
    MILP, :func:`_fewer_within`), with at most ``at_most`` pins; where that falls short,
    the tightest choice that still keeps every contact in place, marked as not within the
    limit (``held`` itself where the added pins do not help). ``jobs``: processes the
    tightening may use, with the same answer for any number; ``clock``: the safety cap,
    which stops the tightening where it is.

    Raises
    ------
    SolverError
        When HiGHS fails on a bounded LP.
    """
    picks, excess, added = tighten(problem, held.picks, clearance=clearance, corner=corner,
                                   max_play=max_play,
                                   most=_TIGHTEN_PINS * problem.n_bodies + _TIGHTEN_EXTRA,
                                   jobs=jobs, clock=clock)
    fits = at_most is None or len(picks) <= at_most
    if excess > 0:
        found = FingerSolution(picks, held.proven and not added, held.lower_bound, excess,
                               held.bound_is_optimum, held.reinforced + added)
        found = _fewer_within(problem, found, clearance=clearance, corner=corner,
                              max_play=max_play)
        if at_most is None or len(found.picks) <= at_most:
            return found
    loose = _loose(problem, held, clearance=clearance, corner=corner, max_play=max_play)
    if fits and excess > loose.excess and problem.least_slip(picks, clearance=clearance) > corner:
        return replace(loose, picks=picks, proven=False, excess=excess,
                       reinforced=held.reinforced + added)
    return loose


#: Limits, as multiples of the one asked, that :func:`toward_looser` tightens toward where
#: the one asked is in reach but not met: the greedy tightening is not monotone in its
#: limit (one L at 0.5 mm stalled and came back untightened, 1.17 mm, while at 0.55 mm it
#: meets it with 0.51 mm).
_LOOSER = (1.1, 1.25, 1.5)


def toward_looser(problem: FingerProblem, held: FingerSolution, loose: FingerSolution, *,
                   clearance: float, corner: float, max_play: float, at_most: int | None,
                   jobs: int, clock: SafetyClock | None) -> FingerSolution:
    """The best by :meth:`FingerSolution.rank` of ``loose`` (looser than ``max_play``,
    marked so) and ``held`` tightened to the first of the :data:`_LOOSER` limits it
    meets, judged against ``max_play``; limits at or above the play ``held`` leaves are
    not tried. For the plan kept, not for each arrangement scored: a search's failures
    would each cost up to three more tightenings."""
    limits = {"clearance": clearance, "corner": corner}
    ceiling = float(problem.point_play(held.picks, clearance=clearance).max(initial=0.0))
    for factor in _LOOSER:
        limit = factor * max_play
        if limit >= ceiling or (clock is not None and clock.expired()):
            break
        near = tightest(problem, held, **limits, max_play=limit, at_most=at_most, jobs=jobs,
                        clock=clock)
        if near.within:
            return _tighter(problem, loose, near, **limits, max_play=max_play)
    return loose


def closest_within(problem: FingerProblem, held: FingerSolution, loose: FingerSolution, *,
                   clearance: float, corner: float, max_play: float, at_most: int | None,
                   jobs: int, clock: SafetyClock | None) -> FingerSolution:
    """The better by :meth:`FingerSolution.rank` of ``loose`` (``held``, out of reach of
    ``max_play``, marked so) and ``held`` tightened toward the closest limit in reach
    (:func:`sgmo.tighten.closest_reach`), judged against ``max_play`` (:func:`_loose`)."""
    limits = {"clearance": clearance, "corner": corner}
    reach = closest_reach(problem, held.picks, **limits, max_play=max_play, clock=clock)
    if reach is None:
        return loose
    near = tightest(problem, held, **limits, max_play=reach, at_most=at_most, jobs=jobs,
                    clock=clock)
    return _tighter(problem, loose, near, **limits, max_play=max_play)


def _tighter(problem: FingerProblem, loose: FingerSolution, near: FingerSolution, *,
             clearance: float, corner: float, max_play: float) -> FingerSolution:
    """The better by :meth:`FingerSolution.rank` of ``loose`` and ``near`` (tightened to a
    looser limit than ``max_play``), ``near`` judged against ``max_play``."""
    near = _loose(problem, replace(near, proven=False), clearance=clearance, corner=corner,
                  max_play=max_play)
    return min(loose, near, key=FingerSolution.rank)


def _loose(problem: FingerProblem, held: FingerSolution, *, clearance: float, corner: float,
           max_play: float) -> FingerSolution:
    """``held`` marked as looser than ``max_play``, with its least margin."""
    return replace(held, within=False, excess=problem.least_excess(
        held.picks, clearance=clearance, corner=corner, max_play=max_play))


def _fewer_within(problem: FingerProblem, found: FingerSolution, *, clearance: float,
                  corner: float, max_play: float) -> FingerSolution:
    """``found`` (within the finite ``max_play``) with fewer pins where the play MILP
    (:func:`sgmo.tighten.fewest_within`) finds them, on sets of at most
    :data:`_EXACT_PARTS` parts; then with pairs of pins exchanged for one
    (:func:`sgmo.tighten.exchange`; after the MILP, whose lazy limits come from the pins
    it starts from: fig5e at 1 mm finds 5 from tightening's 7, none from 6)."""
    limits = {"clearance": clearance, "corner": corner, "max_play": max_play}
    if problem.n_bodies <= _EXACT_PARTS:
        picks = fewest_within(problem, found.picks, **limits, nodes=_EXACT_NODES)
        if picks is not None:
            found = _repicked(problem, found, picks, limits)
    picks = exchange(problem, found.picks, **limits)
    return found if picks == found.picks else _repicked(problem, found, picks, limits)


def _repicked(problem: FingerProblem, found: FingerSolution, picks, limits: dict
              ) -> FingerSolution:
    """``found`` with the fewer ``picks``, which keep every limit: its least margin and
    reinforcement counted again."""
    first_order = len(found.picks) - found.reinforced
    return replace(found, picks=picks, proven=False,
                   excess=problem.least_excess(picks, **limits),
                   reinforced=max(0, len(picks) - first_order))


class _Hunt:
    """The loop of :func:`minimum_fingers`: solve, place, test, cut.

    ``exact`` stays true while every cut so far is valid for every placement (motion cuts
    only): the MILP's bound is then a proof. ``dropping``: the candidate of a pin that
    slips is forbidden outright (phase one); once that leaves nothing, the model starts
    again and cuts choices one by one (phase two).
    """

    def __init__(self, problem: FingerProblem, *, at_most: int | None, nodes: int, seed: int,
                 clock: SafetyClock | None):
        self.problem, self.at_most, self.nodes, self.clock = problem, at_most, nodes, clock
        self.rng = np.random.default_rng(seed)
        self.model = FingerMilp(problem, at_most)
        self.bound, self.optimum, self.exact = self.model.floor, False, True
        self.dropping, self.dropped, self.slips = True, False, 0
        self.slip_cuts = max(1, min(_SLIP_WORK // problem.n_bodies,
                                    _MAX_SLIP_CUTS if at_most is not None else _MAX_CUTS // 3))
        self.slipped: tuple[tuple[int, float], ...] | None = None
        self.slipped_by = -math.inf
        self.infeasible = False
        self.why = ""
        # the answer of the model before any cut, and whether the model has none yet:
        # a model started again is that model, and HiGHS gives it the same answer
        self.uncut: LPResult | None = None
        self.fresh = True

    def run(self, *, clearance: float | None, corner: float) -> FingerSolution | None:
        for _ in range(_MAX_CUTS):
            res = self._solve()
            if res.status == INFEASIBLE and self.dropped:
                # dropping notch pins was too hasty: look again, cutting choices one by one
                self.model, self.dropping, self.dropped = FingerMilp(self.problem,
                                                                     self.at_most), False, False
                self.fresh = True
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

    def _solve(self) -> LPResult:
        """The MILP's answer as it stands (the uncut model's from the first time)."""
        if self.fresh and self.uncut is not None:
            res = self.uncut
        else:
            res = self.model.solve(nodes=self.nodes,
                                   time_cap=None if self.clock is None else self.clock.left())
            if res.status == TIME_LIMIT and self.clock is not None:
                self.clock.hit = True
            if self.fresh:
                self.uncut = res
        # every answer is cut off, or is the hunt's last
        self.fresh = False
        return res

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
            picks, slip, slipping = settle(self.problem, picks, clearance, corner)
            if slip <= 0:
                self._slipped(picks, slip, chosen, slipping)
                return None
        # the bound came from exact solves only: it holds for every choice
        return FingerSolution(picks, self.bound >= len(picks), self.bound, slip, self.optimum)

    def _slipped(self, picks: tuple[tuple[int, float], ...], slip: float,
                 chosen: np.ndarray, slipping: list[int]) -> None:
        # keep the choice that slips least: the best start for reinforce()
        if self.slipped is None or slip > self.slipped_by:
            self.slipped, self.slipped_by = picks, slip
        self.exact, self.slips = False, self.slips + 1
        # first drop the candidates of pins that slip, though other fingers might hold
        # them better: one cut instead of one for each choice they are in
        if slipping and self.dropping:
            self.model.forbid(slipping)
            self.dropped = True
        else:
            self.model.cut(chosen)


def reinforce(problem: FingerProblem, picks: tuple[tuple[int, float], ...], *,
              clearance: float, corner: float, most: int | None = None
              ) -> tuple[tuple[tuple[int, float], ...], float, int]:
    """Add pins to immobilising ``picks`` until every contact keeps more than ``corner``
    (mm) from its edge's end within the play, or ``most`` pins (default: one per body, at
    least 4) have been added. Returns the picks, how far they keep within the limits
    (:meth:`FingerProblem.excess`) and how many pins were added.

    Each step looks at the worst margin. Where it is a pin's own contact (a pin near the
    end of a short edge) and the others hold the set without it, that pin goes. Otherwise
    the step finds the twist ``t`` of the play polytope that realises the worst slide
    (:func:`sgmo.quality.farthest`): with a pin, ``row . t >= -clearance`` must hold, so a
    pin with ``row . t`` far below ``-clearance`` cuts that twist off; of the
    :data:`_LOOK_AHEAD` pins that cut it deepest, the one that leaves the smallest slide
    is added (the polytope is degenerate: another twist often slides as far). The set
    stays immobilised throughout.
    """
    most = max(4, problem.n_bodies) if most is None else most
    options = [(k, u) for k in range(len(problem.segments)) for u in _REINFORCE_AT]
    option_rows = problem.rows(tuple(options))
    picks, added, tried = tuple(picks), 0, set()
    while True:
        margins, owners, queries = problem.excess(picks, clearance=clearance, corner=corner,
                                                  max_play=math.inf)
        if not len(margins) or margins.min() > 0:
            break
        worst = int(np.argmin(margins))
        pin = int(owners[worst])
        if pin >= 0 and picks[pin] not in tried:
            tried.add(picks[pin])
            rest = picks[:pin] + picks[pin + 1:]
            if holds(problem.matrix(rest)):
                picks = rest
                continue
        if added >= most:
            break
        pick = _reinforcement(problem, picks, queries[worst], options, option_rows,
                              clearance)
        if pick is None:
            break
        picks, added = (*picks, pick), added + 1
    return picks, problem.least_excess(picks, clearance=clearance, corner=corner,
                                       max_play=math.inf), added


def _reinforcement(problem: FingerProblem, picks: tuple[tuple[int, float], ...],
                   query: np.ndarray, options: list[tuple[int, float]],
                   option_rows: np.ndarray, clearance: float) -> tuple[int, float] | None:
    """The pin of :func:`reinforce`'s step, or ``None`` when no pin cuts the worst slide."""
    # a second pin on a stretch is fine (two pins at once touch an edge at two points)
    deepest = deepest_cuts(problem, picks, query, options, clearance=clearance,
                           count=_LOOK_AHEAD)
    if not deepest:
        return None
    rows = problem.rows(picks)
    left = [slides(problem.internal, np.vstack([rows, option_rows[j]]), query[None],
                   clearance=clearance, gaps=problem.gaps)[0] for j in deepest]
    return options[deepest[int(np.argmin(left))]]
