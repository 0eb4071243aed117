"""The planner: arrangement search, fewest fingers, proof, regions, quality and play.

``plan_object_set`` is the package's entry point: input set in, :class:`Plan` out. Every
limit that decides the plan is counted work (:mod:`sgmo.effort`), so the same input and
options give the same plan on any machine and under any load.

Here: the search's lanes (:mod:`sgmo.search`, :mod:`sgmo.lanes`), its fallbacks of groups
laid apart (:mod:`sgmo.groups`), the proof and the tightening of the best arrangement, and
where some part no pin holds, the others held without it (:mod:`sgmo.unheld` says why).
Each arrangement is scored by :func:`sgmo.evaluation.evaluate`; the options are
:class:`sgmo.options.PlanOptions`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import partial

from threadpoolctl import threadpool_limits

from .arrangement import footprint
from .candidates import Holes
from .effort import SafetyClock, iterations
from .errors import InfeasibleError, InvalidPolygonError, SearchLimitError, SolverError
from .evaluation import (
    Evaluation,
    evaluate,
    finger_problem,
    moved_holes,
    other_placement,
    places_again,
)
from .fingers import FingerSolution, closest_within, minimum_fingers, toward_looser
from .geometry import Polygon, Pose, clean_vertices
from .groups import grouped, laid_apart, lift
from .lanes import LANES, POOL_VERTICES, Beside, forks, merge, run_lanes
from .objectset import ObjectSet
from .options import PLACED_PARTS, VERTEX_WORK, PlanOptions
from .plan import Plan, SearchStats
from .problem import FingerProblem
from .quality import body_qualities
from .record import assemble
from .search import ArrangementSearch, signature
from .tighten import out_of_reach
from .tolerance import Tolerances
from .unheld import unheld_reasons

__all__ = ["VERTEX_WORK", "PlanOptions", "plan_object_set"]


def _search(parts: list[Polygon], holes: Holes, tol: Tolerances, options: PlanOptions,
            clock: SafetyClock, progress: Callable[[int, float, int, int], None] | None,
            jobs: int) -> tuple[Evaluation, SearchStats]:
    """Score the candidates of the search's lanes (:mod:`sgmo.lanes`) until each has spent
    the budget (work units), and take the best by :func:`sgmo.lanes.merge`.

    Lane 0 scores the greedy arrangement first, always; the other lanes start from it (its
    count to beat, its cost already spent from their budgets), and run wherever the greedy
    has left budget, as lane 0 goes on (:func:`_lanes_worth_running`). Where the greedy's
    arrangement does not fit the extent (a plate no bed takes prints nothing), every lane
    gets the whole budget after it: four 110 x 90 mm plates, laid by the greedy 200 x 220
    mm, were refused for a 250 x 210 mm bed, where a lane lays them 220 x 180 mm.
    Where lane 0 lays no candidate within its budget, each part is laid apart
    (:func:`sgmo.groups.grouped` of 1). ``jobs`` decides only where the lanes run, and
    :data:`sgmo.lanes.POOL_VERTICES` whether a pool is worth its start.
    """
    start = time.monotonic()
    vertices = sum(len(p) for p in parts)
    scored: _Scored = {}
    first = _Lane(parts, holes, tol, options, clock, lane=0, scored=scored)
    with _Ahead(parts, holes, tol, options, clock, jobs=jobs) as ahead, \
            _Again(options, clock, jobs=jobs) as again:
        first.run(progress=progress, until_scored=True, jobs=jobs, posed=again.start)
        shared = first.result()
        if shared.best is None:
            # no candidate could be laid in contact (stars of forty spikes meet nowhere:
            # no edge of theirs lies on their hull, sgmo.arrangement.arrange): each part
            # is laid apart, as the last resort of the fallbacks below
            best = ahead.grouped(1)
            return best, SearchStats(shared.generated, 1, options.budget, shared.spent,
                                     time.monotonic() - start, shared.exhausted, best.label,
                                     clock.hit)
        ahead.greedy_scored(shared.best)
        # the greedy's cost is the lanes' own where its arrangement fits, else spent on top
        budget = options.budget + (0 if shared.best.fits else shared.spent)
        first.budget = budget
        lanes = [first]
        if not first.stopped() and _lanes_worth_running(shared.best, options):
            lanes += [_Lane(parts, holes, tol, options, clock, lane=k, shared=shared,
                            budget=budget, scored=scored) for k in range(1, LANES)]
        totals = _Totals(progress, budget * len(lanes), shared)
        if len(lanes) == 1:
            # lane 0 alone: shown as it goes
            results = [first.run(progress=totals.live, jobs=jobs)]
            totals.add(results[0])
        else:
            results = run_lanes(_run_lane, lanes, done=totals.add,
                                jobs=jobs if vertices >= POOL_VERTICES else 1)
        won, best = merge([(r.lane, r.best.key(), r.best) for r in results
                           if r.best is not None])
        best = _placed_again(best, options, clock, jobs, again=again)
        evaluated = totals.evaluated
        for size in _fallback_sizes(best, shared.best, len(parts), options):
            try:
                spread = ahead.grouped(size)
            except InfeasibleError:
                continue
            evaluated += 1
            if spread.key() < best.key():
                best = spread
            if best.fits and best.solution is not None and best.solution.within:
                break  # smaller groups need more pins
    stats = SearchStats(totals.generated, evaluated, options.budget, totals.spent,
                        time.monotonic() - start, all(r.exhausted for r in results),
                        best.label, clock.hit or any(r.capped for r in results),
                        lanes=len(results), lane=won)
    return best, stats


@dataclass(frozen=True)
class _LaneResult:
    """What one lane did: its best (``None``: nothing beat the start it was given),
    candidates ``generated`` (laid or not; at most :data:`_MAX_CANDIDATES`) and
    ``evaluated``, work ``spent``, the shapes it scored (``seen``), whether it ran through
    its stream, and whether the safety clock stopped it."""

    lane: int
    best: Evaluation | None
    generated: int
    evaluated: int
    spent: int
    seen: frozenset[tuple[float, ...]]
    exhausted: bool
    capped: bool


#: The arrangements the lanes run in one process have scored: by their exact poses and
#: the count asked to beat (:meth:`_Lane.score`), the evaluation and its simplex iterations.
_Scored = dict[tuple[tuple[tuple[float, float, float], ...], int | None],
               tuple[Evaluation, int]]


class _Lane:
    """One lane's loop: lay the next candidate of its :class:`ArrangementSearch`, score a
    new shape, tell the search of every improvement. A lane past 0 starts from lane 0's
    :class:`_LaneResult` after the greedy (``shared``): its best to beat, its counts.
    ``scored``: the evaluations it shares with the lanes run in the same process."""

    def __init__(self, parts: list[Polygon], holes: Holes, tol: Tolerances,
                 options: PlanOptions, clock: SafetyClock, *, lane: int,
                 shared: _LaneResult | None = None, budget: int | None = None,
                 scored: _Scored | None = None):
        self.parts, self.holes, self.tol, self.options, self.clock, self.lane = \
            parts, holes, tol, options, clock, lane
        self.scored: _Scored = {} if scored is None else scored
        #: work units after which the lane stops (:attr:`PlanOptions.budget` unless given)
        self.budget = options.budget if budget is None else budget
        self.search = ArrangementSearch(parts, tol, seed=options.seed, clock=clock,
                                        extent=options.extent, lane=lane)
        self.best = None if shared is None else shared.best
        self.start = self.best
        self.seen = set() if shared is None else set(shared.seen)
        self.generated, self.evaluated, self.spent = (0, 0, 0) if shared is None else (
            shared.generated, shared.evaluated, shared.spent)
        self.exhausted = True

    def stopped(self) -> bool:
        """The lane has spent its budget, or the clock has run out, once its first
        candidate (the greedy, for lane 0) has been tried: with a best or not (candidates
        that cannot be laid cost their work, and stars that meet nowhere tried 400 of them
        for 3 minutes, past the clock)."""
        return self.generated > 0 and (self.spent >= self.budget or self.clock.expired())

    def run(self, *, progress: Callable[[int, float, int, int], None] | None = None,
            until_scored: bool = False, jobs: int = 1,
            posed: Callable[[list[Polygon], FingerProblem], None] | None = None
            ) -> _LaneResult:
        """Go on to the end of the budget (or of the stream, :data:`_MAX_CANDIDATES`), or
        until one candidate is scored; a later candidate replaces the best only with a
        better key, so equal counts keep the earlier one. A candidate whose parts cannot
        all be laid (round-off, or shapes that meet nowhere, left no place) costs its work
        and is passed over; a lane that lays none has no best (``None``).
        ``jobs``: processes each evaluation's tightening may use (1 in a lane's worker);
        ``posed``: :func:`~sgmo.evaluation.evaluate`'s, for each candidate scored."""
        parts = self.parts
        while self.generated < _MAX_CANDIDATES:
            if self.stopped():
                self.exhausted = False
                break
            self.generated += 1
            before = self.search.laid
            try:
                recipe, poses = self.search.next()
            except (InfeasibleError, SearchLimitError):
                continue
            finally:
                # every part laid costs its vertices, scored or not (a repeat is not
                # scored); the steps an earlier candidate took cost nothing again
                self.spent += VERTEX_WORK * (self.search.laid - before)
            key = signature([p.moved(q) for p, q in zip(parts, poses, strict=True)])
            if key in self.seen:
                self.search.laid_again(recipe)
                continue
            self.seen.add(key)
            best = self.best
            # after the first, only a strictly better count can win: ask HiGHS for just
            # that (a plan looser than the play limit, or too big for the bed, is beaten by
            # a tight one that fits, of any count)
            cap = None if best is None or best.solution is None or not best.solution.within \
                or not best.fits else int(best.fingers) - 1
            ev, work = self.score(poses, recipe.label, cap, jobs=jobs, posed=posed)
            self.evaluated, self.spent = self.evaluated + 1, self.spent + work
            if best is None or ev.key() < best.key():
                if best is not None:
                    self.search.improved(recipe)
                self.best = ev
            if progress is not None:
                progress(self.evaluated, self.best.fingers, self.spent, self.budget)
            if until_scored:
                break
        return self.result()

    def score(self, poses: list[Pose], label: str, cap: int | None, *, jobs: int,
              posed: Callable[[list[Polygon], FingerProblem], None] | None
              ) -> tuple[Evaluation, int]:
        """The arrangement ``poses`` scored with at most ``cap`` fingers
        (:func:`~sgmo.evaluation.evaluate`; ``posed`` is called where it is evaluated
        here), and the simplex iterations that took: from :attr:`scored` where a lane run
        in this process laid the very same poses with the same cap (the lanes' streams
        meet: three hexagons at ``inf`` scored 2 of 8 twice, 4.1 s against 2.2 s), else
        evaluated.
        Taken or made, it costs the lane the same work, and an evaluation depends on the
        poses and the cap alone, so the plan is the same wherever the lanes run."""
        key = (tuple((q.x, q.y, q.theta) for q in poses), cap)
        known = self.scored.get(key)
        if known is None:
            before = iterations()
            ev = evaluate(self.parts, poses, self.tol, self.options, label=label,
                          at_most=cap, clock=self.clock, holes=self.holes, jobs=jobs,
                          posed=posed)
            known = self.scored[key] = (ev, iterations() - before)
        ev, work = known
        return replace(ev, label=label), work

    def result(self) -> _LaneResult:
        best = None if self.best is self.start else self.best
        return _LaneResult(self.lane, best, self.generated, self.evaluated, self.spent,
                           frozenset(self.seen), self.exhausted, self.clock.hit)


def _run_lane(lane: _Lane) -> _LaneResult:
    """One lane to its end (:func:`sgmo.lanes.run_lanes` runs it, here or in a worker)."""
    result = lane.run()
    # the shapes it scored stay with the lane: only lane 0's greedy ones are shared
    return replace(result, seen=frozenset())


class _Totals:
    """The lanes' work added up as they finish (the greedy they share counted once), and
    the progress callback across lanes: after each lane (lane 0 alone: as it goes),
    against every lane's budget."""

    def __init__(self, progress: Callable[[int, float, int, int], None] | None,
                 budget: int, shared: _LaneResult):
        self.progress, self.budget, self.shared = progress, budget, shared
        self.generated = self.evaluated = self.spent = 0
        self.fingers = math.inf

    def live(self, evaluated: int, fingers: float, spent: int, budget: int) -> None:
        if self.progress is not None:
            self.progress(evaluated, fingers, spent, self.budget)

    def add(self, result: _LaneResult) -> None:
        base = self.shared if result.lane else replace(self.shared, generated=0,
                                                         evaluated=0, spent=0)
        self.generated += result.generated - base.generated
        self.evaluated += result.evaluated - base.evaluated
        self.spent += result.spent - base.spent
        if result.best is not None:
            self.fingers = min(self.fingers, result.best.fingers)
        if self.progress is not None:
            self.progress(self.evaluated, self.fingers, self.spent, self.budget)


def _held_apart(parts: list[Polygon], holes: Holes, tol: Tolerances, options: PlanOptions,
                clock: SafetyClock, unheld: list[int], jobs: int
                ) -> tuple[Evaluation, SearchStats] | None:
    """Where some parts no pin can hold (``unheld``, indices), the others planned on their
    own (the search, the proof and the tightening, as for a set) and those laid apart
    beside them, with no pins: a gripper that holds all it can, instead of none. Returns
    that arrangement and the others' search statistics; ``None`` where the others are not
    held either (or none are left, or a pick of theirs does not carry over,
    :func:`sgmo.groups.lift`)."""
    keep = sorted(set(range(len(parts))) - set(unheld))
    if not keep or not unheld:
        return None
    some = [parts[k] for k in keep]
    best, stats = _search(some, [holes[k] for k in keep], tol, options, clock, None, jobs)
    found = _as_tight(best.problem, _proved(best, options, clock, jobs), options, clock, jobs)
    if found is None:
        return None
    groups = [keep, *([k] for k in unheld)]
    poses = laid_apart(parts, groups, [best.poses, *([Pose()] for _ in unheld)], options)
    polygons = [p.moved(q) for p, q in zip(parts, poses, strict=True)]
    contacts, problem = finger_problem(polygons, tol, options, holes=moved_holes(holes, poses))
    picks = lift(best.problem, found.picks, problem, keep)
    if picks is None:
        return None
    label = f"{best.label}; {len(unheld)} part{'s' if len(unheld) > 1 else ''} no pin holds " \
            "laid apart"
    quality = float(body_qualities(problem.matrix(tuple(picks)))[keep].min())
    laid = Evaluation(label, poses, polygons, contacts, problem,
                      replace(found, picks=tuple(picks)), footprint(polygons), quality,
                      options.extent)
    return laid, stats


def _placed_again(best: Evaluation, options: PlanOptions, clock: SafetyClock, jobs: int, *,
                  again: _Again) -> Evaluation:
    """``best`` with its pins tightened from the other :data:`~sgmo.options.PLACEMENTS`
    (:func:`~sgmo.evaluation.other_placement`; taken from ``again`` where it is the
    greedy) where one of them ranks better. ``best`` itself where it is not placed again
    (:func:`~sgmo.evaluation.places_again`: at ``--max-play inf``, on large sets, where it
    is looser than the limit, the groups held apart, :func:`_fallback_sizes`, being tried
    then, or where it has no more pins than its first-order bound)."""
    found = best.solution
    if found is None or not places_again(best.problem, options, found):
        return best
    here = partial(other_placement, best.problem, options, clock=clock, jobs=jobs)
    other = again.result_or(here) if again.started_for(best.polygons) else here()
    if other is None or other.rank() >= found.rank():
        return best
    return replace(best, solution=other,
                   quality=float(body_qualities(best.problem.matrix(other.picks)).min()))


class _Ahead:
    """The groups held apart (:func:`sgmo.groups.grouped`) of the first size
    :func:`_fallback_sizes` gives where the greedy is looser than the play limit, started
    with the search in a process beside it at the lowest priority
    (:class:`sgmo.lanes.Beside`), on sets of more than
    :data:`~sgmo.options.PLACED_PARTS` parts, which are not placed again (:class:`_Again`
    takes the idle core on the others). There the greedy's evaluation, and lane 0 after
    it where no other lane runs, keep one core (50 mixed parts: 13 s), and the groups are
    most often tried after (at 1 mm: 10 and 20 triangles, the mixed sets). Stopped once
    the greedy is held within the limit and fits (no groups are tried then). Its answer is the one
    :func:`grouped` gives there, so the plan is the same for any ``jobs``; with ``jobs``
    1, off Linux, or with no play limit, nothing starts. A context manager: what is not
    taken is stopped at its end."""

    def __init__(self, parts: list[Polygon], holes: Holes, tol: Tolerances,
                 options: PlanOptions, clock: SafetyClock, *, jobs: int):
        self.parts, self.options = parts, options
        self._grouped = partial(grouped, parts, holes, tol, options, clock, jobs=jobs)
        self.size = _group_sizes(len(parts))[0]
        worth = jobs > 1 and forks() and math.isfinite(options.max_play) \
            and len(parts) > PLACED_PARTS
        self.beside = Beside(partial(self._solve, self.size),
                             nice=True) if worth else None

    def greedy_scored(self, greedy: Evaluation) -> None:
        """Stop where the ``greedy`` (lane 0's first) shows that no groups will be tried:
        it is held within the limit and fits, and so is the search's best
        (:func:`_fallback_sizes`). A greedy no pin holds goes on: lane 0 may yet find
        one held, and then the groups are tried (50 mixed parts)."""
        if self.beside is not None and not _fallback_sizes(greedy, greedy, len(self.parts),
                                                           self.options):
            self.beside.cancel()
            self.beside = None

    def grouped(self, size: int) -> Evaluation:
        """:func:`sgmo.groups.grouped` for groups of ``size``: from beside where it was
        started for them (while it gets its share of the cores,
        :meth:`sgmo.lanes.Beside.result_or`), else solved here (each part alone, the last
        resort, is tightened as close to the limit as its pins can make it)."""
        here = partial(self._solve, size)
        beside, self.beside = self.beside, None
        if beside is not None and size == self.size:
            return beside.result_or(here)
        if beside is not None:
            beside.cancel()
        return here()

    def _solve(self, size: int) -> Evaluation:
        # each part alone, the last resort, as tight as its pins can make it
        return self._grouped(size, closest=size == 1)

    def __enter__(self) -> _Ahead:
        return self

    def __exit__(self, *exc) -> None:
        if self.beside is not None:
            self.beside.cancel()


class _Again:
    """The greedy's :func:`~sgmo.evaluation.other_placement`, started as soon as its
    finger problem is posed (:meth:`start`, :func:`~sgmo.evaluation.evaluate`'s
    ``posed``) in a process beside the search at the lowest priority
    (:class:`sgmo.lanes.Beside`): it takes only a core that the search leaves idle, and
    the greedy is most often the arrangement kept, which :func:`_placed_again` then
    takes it for. With ``jobs`` 1 nothing starts. Its work is not counted and its answer
    is the one found later, so the plan is the same for any ``jobs``; on two cores the 5
    mixed CAD parts at 1 mm take about 2 s less. A context manager: what is not waited
    for is stopped at its end."""

    def __init__(self, options: PlanOptions, clock: SafetyClock, *, jobs: int):
        self.options, self.clock, self.jobs = options, clock, jobs
        self.shape: tuple[float, ...] | None = None
        self.beside: Beside | None = None

    def start(self, polygons: list[Polygon], problem: FingerProblem) -> None:
        if self.jobs > 1 and self.beside is None and places_again(problem, self.options):
            self.shape = signature(polygons)
            self.beside = Beside(partial(other_placement, problem, self.options,
                                         clock=self.clock, jobs=1), nice=True)

    def started_for(self, polygons: list[Polygon]) -> bool:
        """Whether it was started for the arrangement of ``polygons``."""
        return self.beside is not None and signature(polygons) == self.shape

    def result_or(self, here: Callable[[], FingerSolution | None]) -> FingerSolution | None:
        """Its answer, or ``here()``'s where it is starved
        (:meth:`sgmo.lanes.Beside.result_or`)."""
        return self.beside.result_or(here)

    def __enter__(self) -> _Again:
        return self

    def __exit__(self, *exc) -> None:
        if self.beside is not None:
            self.beside.cancel()


def _lanes_worth_running(greedy: Evaluation, options: PlanOptions) -> bool:
    """Whether the lanes past 0 run after the ``greedy`` (lane 0's first), which has left
    them budget: always with no play limit, and with one only where the greedy is held
    within it. Where it is not, the other lanes' arrangements, made by the same moves,
    rarely are either, and the groups held apart are tried instead
    (:func:`_fallback_sizes`): on 10 triangles at 1 mm (the greedy loose, its inner parts
    out of every pin's reach) a lane's best needed 27 pins against 20 in groups, and on 50
    mixed parts (the greedy not held) the lanes beat no group, for 32 s of a 62 s plan on
    two cores. Lane 0 searches on either way."""
    return not math.isfinite(options.max_play) or _within(greedy)


def _within(ev: Evaluation) -> bool:
    """The arrangement is held within the play limit."""
    return ev.solution is not None and ev.solution.within


def _fallback_sizes(best: Evaluation, greedy: Evaluation, n: int, options: PlanOptions
                    ) -> list[int]:
    """Group sizes for :func:`sgmo.groups.grouped` worth trying after the search. Held
    apart, each part needs 4 pins or more: only where the search needs more, or found
    nothing, can apart be better. Where the best is looser than the play limit, or its
    box does not fit the extent (the groups' rows keep within its width), smaller groups
    are tried, :data:`_GROUPS` and then each part on its own; so they are where the
    ``greedy`` (the paper's arrangement, lane 0's first) is looser than the limit, even if
    another arrangement is not: the parts then close up into a dense cluster whose inner
    ones no pin reaches, and the arrangements around it are held only by many pins (10
    triangles at 1 mm: 27 on one a lane finds, 20 in groups of 6). None for a single part:
    held apart, it is the arrangement already scored, and the kept one is tightened toward
    the closest limit in reach anyway (:func:`_as_tight`; a 400-vertex spiral planned the
    same in 12 s, not 30 s)."""
    if n == 1:
        return []
    if best.solution is None or best.fingers > 4 * n:
        return [1]
    tight = not math.isfinite(options.max_play) or (_within(best) and _within(greedy))
    return [] if best.fits and tight else _group_sizes(n)


def _group_sizes(n: int) -> list[int]:
    """The group sizes tried on ``n`` parts, largest first: :data:`_GROUPS` smaller than
    the set, then each part on its own."""
    return [g for g in _GROUPS if g < n] + [1]


#: Group sizes tried where the best arrangement is looser than the play limit
#: (:func:`_fallback_sizes`): six triangles around a corner hold each other within 1 mm
#: with 10 pins, where ten leave two inner ones out of the pins' reach.
_GROUPS = (6, 3)

#: The search stops after this many candidates (all sets here converge well before).
_MAX_CANDIDATES = 400


def plan_object_set(object_set: ObjectSet, *, options: PlanOptions | None = None,
                    progress: Callable[[int, float, int, int], None] | None = None,
                    jobs: int = 1) -> Plan:
    """Arrange, grasp, prove and measure one object set.

    Parameters
    ----------
    object_set : ObjectSet
    options : PlanOptions, optional
    progress : callable, optional
        ``progress(evaluated, best_fingers, spent, budget)`` after each scored arrangement
        (work units of :attr:`PlanOptions.budget`). It only watches: nothing it does or
        when it is called changes the plan. Lane 0 is shown as it goes, the other lanes
        (:mod:`sgmo.lanes`) as they finish.
    jobs : int
        Processes the search's lanes, and the tightening's runs from their starts
        (:func:`sgmo.tighten.tighten`), may run in (Linux: forked; elsewhere one). Not an
        option of the plan: any number gives the same plan (:mod:`sgmo.lanes`).

    Returns
    -------
    Plan
        ``immobilized`` from the whole-set test on the final contacts and fingers; ``held``
        only if, besides, every contact keeps its place within the play.

    Raises
    ------
    InputError
        A part smaller than the fit tolerance.
    SolverError
        When HiGHS fails the whole-set test on the final plan every way it is asked.
    """
    options = options or PlanOptions()
    # one BLAS thread: the SVDs here are small, where threads cost more than they give
    # (x7 on two loaded cores), and one thread gives the same round-off on every machine
    with threadpool_limits(limits=1, user_api="blas"):
        return _plan(object_set, options, progress, jobs)


def _plan(object_set: ObjectSet, options: PlanOptions,
          progress: Callable[[int, float, int, int], None] | None, jobs: int) -> Plan:
    clock = SafetyClock(options.time_cap)
    parts = [_fitted(p, options.fit) for p in object_set.parts]
    # holes as read (cleaned): plan.json lists them so, and pins name their edges
    holes = [p.holes for p in object_set.parts]
    tol = Tolerances.for_polygons([p.vertices for p in parts], fit=options.fit)
    best, stats = _search(parts, holes, tol, options, clock, progress, jobs)
    solution = _as_tight(best.problem, _proved(best, options, clock, jobs), options, clock,
                         jobs)
    unheld = {} if solution is not None else unheld_reasons(object_set, parts, holes, tol,
                                                            options, clock)
    ids = [p.id for p in object_set.parts]
    rest = None if solution is not None else _held_apart(
        parts, holes, tol, options, clock, [ids.index(pid) for pid in unheld], jobs)
    if rest is not None:
        best, again = rest
        solution = best.solution
        stats = _both(stats, again, best.label)
    if clock.expired():  # some phase may have stopped on it, here or in a worker
        stats = replace(stats, time_capped=True)
    return assemble(object_set, parts, best, solution, options, tol, stats, unheld,
                    time.monotonic() - clock.start)


def _both(first: SearchStats, then: SearchStats, best: str) -> SearchStats:
    """The statistics of two searches run one after the other (the whole set's, then that
    of the parts some pin holds, :func:`_held_apart`), ``best`` the arrangement kept."""
    return replace(first, candidates=first.candidates + then.candidates,
                   evaluated=first.evaluated + then.evaluated, spent=first.spent + then.spent,
                   used_s=first.used_s + then.used_s,
                   exhausted=first.exhausted and then.exhausted, best=best,
                   time_capped=first.time_capped or then.time_capped, lane=then.lane)


def _fitted(part, fit: float) -> Polygon:
    """The part's outline with vertices closer than ``fit`` to the line through their
    neighbours dropped: a corner of less than the fit tolerance is round-off."""
    try:
        return Polygon(clean_vertices(part.polygon.vertices, distance_tol=fit))
    except InvalidPolygonError as err:
        raise InvalidPolygonError(f"{err.problem} at a fit tolerance of {fit:g} mm",
                                  object_id=part.id) from None


def _proved(best: Evaluation, options: PlanOptions, clock: SafetyClock, jobs: int
            ) -> FingerSolution | None:
    """The best arrangement's fingers, proven minimal if :attr:`PlanOptions.proof_nodes`
    allows; a longer solve never replaces them with more fingers."""
    found = best.solution
    if found is None or found.proven or found.bound_is_optimum:
        return found
    try:
        again = minimum_fingers(best.problem, nodes=options.proof_nodes, seed=options.seed,
                                **options.limits, clock=clock, quick=True, jobs=jobs)
    except (InfeasibleError, SearchLimitError, SolverError):
        return found
    if again.rank() <= found.rank():
        return again
    return FingerSolution(found.picks, False, max(found.lower_bound, again.lower_bound),
                          found.excess, reinforced=found.reinforced, within=found.within)


def _as_tight(problem: FingerProblem, found: FingerSolution | None, options: PlanOptions,
              clock: SafetyClock, jobs: int) -> FingerSolution | None:
    """``found`` tightened as far as it goes where it is looser than the play limit: the
    search scores such arrangements untightened where no choice meets the limit
    (:func:`sgmo.fingers.minimum_fingers`, ``quick``), and only the kept one is worth it:
    toward the closest limit in reach (:func:`sgmo.fingers.closest_within`). Where some
    choice could meet the limit the search's tightening stalled short of it, and the
    kept one is tightened toward a little looser limits
    (:func:`sgmo.fingers.toward_looser`)."""
    if found is None or found.within or not math.isfinite(options.max_play) or clock.expired():
        return found
    limits = options.limits
    try:
        # the limit in reach, the search's tightening stalled short of it: toward a looser
        # one (it is not monotone: one L at 0.5 mm came back untightened, 1.17 mm, where
        # 0.55 mm gives 0.51 mm); out of reach, toward the closest limit in reach
        again = toward_looser if not out_of_reach(problem, found.picks, **limits) \
            else closest_within
        tight = again(problem, found, found, **limits, at_most=None, jobs=jobs, clock=clock)
    except SolverError:
        return found
    return tight if tight.rank() <= found.rank() else found
