"""The planner: arrangement search, fewest fingers, proof, regions, quality and play.

``plan_object_set`` is the package's entry point: input set in, :class:`Plan` out. Every
limit that decides the plan is counted work (:mod:`sgmo.effort`), so the same input and
options give the same plan on any machine and under any load.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import networkx as nx
import numpy as np
import shapely
from threadpoolctl import threadpool_limits

from .arrangement import apart, arrange, footprint
from .candidates import Holes, curve_pins, notch_pins, pin_segments, round_centre
from .contacts import Contact, contact_graph, find_contacts
from .effort import SafetyClock
from .errors import (
    InfeasibleError,
    InputError,
    InvalidPolygonError,
    SearchLimitError,
    SolverError,
)
from .fingers import FingerSolution, minimum_fingers, tightest
from .geometry import ROUND_VERTICES, Polygon, Pose, clean_vertices
from .immobility import check_immobility
from .lanes import LANES, POOL_VERTICES, merge, run_lanes
from .lp import iterations
from .objectset import ObjectSet
from .plan import Plan, SearchStats
from .problem import FingerProblem
from .quality import body_qualities
from .record import assemble
from .search import ArrangementSearch, signature
from .tighten import out_of_reach
from .tolerance import DEFAULT_FIT_MM, DEFAULT_MAX_PLAY_MM, Tolerances

__all__ = ["VERTEX_WORK", "Evaluation", "PlanOptions", "evaluate", "finger_problem",
           "plan_object_set"]


@dataclass(frozen=True, kw_only=True)
class PlanOptions:
    """Options of the planner; mm, counts and seconds.

    finger_radius : pin radius (2.5 mm: a 5 mm pin prints solidly on FDM).
    clearance : gap between a printed pin and its edge (0.2 mm: typical FDM fit).
    end_margin : least distance of a contact from its edge's ends (1 mm: printed corners
        round off by about a nozzle width).
    corner_allowance : least distance a contact must keep from its edge's ends when the
        parts shift within the clearance's play (0.4 mm, one nozzle width: closer, the pin
        meets the printed corner's rounding and can roll off it).
    fit : the fit tolerance (:data:`sgmo.tolerance.DEFAULT_FIT_MM`): outlines this close
        touch; the gap they leave stays in the play.
    budget : work of each lane of the arrangement search (:mod:`sgmo.lanes`), in work
        units: one for each simplex iteration of its LPs and MILPs
        (:func:`sgmo.lp.iterations`), and :data:`VERTEX_WORK` for each vertex of each part
        laid, new arrangement or repeat. A lane stops once it has spent the budget (the
        greedy arrangement, which every lane starts from, is always scored).
        Counted, not timed, so the plan is the same on any machine and under any load.
    nodes : branch-and-bound nodes of each finger MILP solve in the search.
    proof_nodes : nodes of the final solve that tries to prove the count minimal.
    time_cap : a safety stop, s: work still running this long after the start ends, and
        the plan says so (``search.time_capped``). The one clock in the planner.
    extent : (width, height) mm or None: arrangements keep their bounding box within it
        where they can (the printer's bed less the plate's border and the pins), and
        parts held apart are laid in rows no wider.
    max_play : mm (:data:`sgmo.tolerance.DEFAULT_MAX_PLAY_MM`), ``inf`` for none: no point
        of any part may move more than this within the clearance's play (the paper's
        objective, the fewest pins however loose, is ``inf``). Where no choice of pins the
        planner reaches meets it, the plan is the tightest held one, marked as not within
        the limit.
    seed : seeds the search and the finger placement.
    """

    finger_radius: float = 2.5
    clearance: float = 0.2
    end_margin: float = 1.0
    corner_allowance: float = 0.4
    fit: float = DEFAULT_FIT_MM
    budget: int = 8000
    nodes: int = 400
    proof_nodes: int = 4000
    time_cap: float = 120.0
    extent: tuple[float, float] | None = None
    max_play: float = DEFAULT_MAX_PLAY_MM
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("finger_radius", "clearance", "end_margin", "corner_allowance", "fit",
                     "budget", "nodes", "proof_nodes", "time_cap"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise InputError(f"{name} must be a finite number >= 0, got {value!r}")
        if not (isinstance(self.max_play, int | float) and self.max_play > 0):
            raise InputError(f"max_play must be a positive number of mm or inf, got "
                             f"{self.max_play!r}")
        if self.max_play < self.clearance:
            # the whole set can translate by the clearance in any direction
            raise InputError(f"--max-play {self.max_play:g} mm is below the clearance: with "
                             f"pins {self.clearance:g} mm off their edges every part can move "
                             f"{self.clearance:g} mm; ask for {self.clearance:g} mm or more")

    @property
    def reach(self) -> float:
        return self.finger_radius + self.clearance


@dataclass(frozen=True, eq=False)
class Evaluation:
    """One arrangement, scored: its contacts, finger problem and best finger choice
    (``solution`` is ``None`` when no finger choice immobilises it)."""

    label: str
    poses: list[Pose]
    polygons: list[Polygon]
    contacts: list[Contact]
    problem: FingerProblem
    solution: FingerSolution | None
    footprint: float
    quality: float

    @property
    def fingers(self) -> float:
        return math.inf if self.solution is None else len(self.solution.picks)

    def key(self) -> tuple:
        """Search order: the solution's :meth:`~sgmo.fingers.FingerSolution.rank` (no
        solution last), then best quality, then smallest footprint."""
        rank = (True, math.inf, 0) if self.solution is None else self.solution.rank()
        return (*rank, -round(self.quality, 6), round(self.footprint, 3))


def finger_problem(polygons: list[Polygon], tol: Tolerances, options: PlanOptions, *,
                   holes: Holes | None = None) -> tuple[list[Contact], FingerProblem]:
    """Contacts of placed polygons and the finger problem they pose (rows, candidates:
    straight stretches, points on curves, notches, on the outlines and inside the
    ``holes`` a pin fits in (placed, clockwise, one tuple per polygon); round parts held
    up to rotation).

    A contact between parts that a slide of less than ``end_margin + corner_allowance``
    would lose (a vertex that near its edge's end, an overlap that short) is left out:
    pins keep that far from corners, and no grip keeps so short a contact in place
    within the play; the proof then does not lean on it (it can only help the parts).
    """
    short = options.end_margin + options.corner_allowance
    contacts = [c for c in find_contacts(polygons, tol) if min(c.room) >= short]
    centroids = np.array([p.centroid for p in polygons])
    graph = contact_graph([str(k) for k in range(len(polygons))], contacts)
    components = [sorted(c) for c in nx.connected_components(graph)]
    segments = pin_segments(polygons, reach=options.reach, end_margin=options.end_margin,
                            tol=tol, holes=holes)
    curves = curve_pins(polygons, reach=options.reach, end_margin=options.end_margin, tol=tol,
                        holes=holes)
    segments = sorted(segments + curves, key=lambda s: (s.body, s.ring, s.edge, s.s0))
    notches = notch_pins(segments, reach=options.reach, tol=tol)
    hulls = [np.asarray(p.shape.convex_hull.exterior.coords)[:-1] for p in polygons]
    rings = holes if holes is not None else [()] * len(polygons)
    round_bodies = tuple(b for b, (p, h) in enumerate(zip(polygons, rings, strict=True))
                         if _turns_freely(p, h, tol.fit))
    return contacts, FingerProblem.build(contacts, segments, notches, centroids, tol.length,
                                         components, hulls, round_bodies)


def _turns_freely(outline: Polygon, holes: tuple[np.ndarray, ...], fit: float) -> bool:
    """The part's turn about its centre moves none of its material: its outline is a
    circle and so is every hole, about the same centre (a washer; an off-centre hole
    moves as it turns, and a pin in it can stop the turn)."""
    if not outline.is_round(fit):
        return False
    centres = [round_centre(ring, fit) for ring in holes]
    return all(c is not None and np.linalg.norm(c - outline.centroid) <= 2 * fit
               for c in centres)


def evaluate(parts: list[Polygon], poses: list[Pose], tol: Tolerances, options: PlanOptions,
             *, label: str = "", at_most: int | None = None,
             clock: SafetyClock | None = None, holes: Holes | None = None,
             jobs: int = 1) -> Evaluation:
    """Contacts, candidates and the fewest fingers for one arrangement (``holes``: the
    parts' holes in their own frames, clockwise, moved with them; ``jobs``: processes
    the tightening may use, :func:`sgmo.tighten.tighten`, the same answer for any).

    ``at_most``: look only for plans of at most this many fingers (the search asks for
    fewer than its best so far); with none, the evaluation has no solution. The counting
    bound decides that without a MILP where it can. A solver that fails every way it is
    asked costs this arrangement its solution, not the search its run.
    """
    polygons = [p.moved(q) for p, q in zip(parts, poses, strict=True)]
    contacts, problem = finger_problem(polygons, tol, options, holes=_moved(holes, poses))
    solution = None
    if _may_hold(problem, at_most):
        try:
            solution = minimum_fingers(problem, nodes=options.nodes, seed=options.seed,
                                       at_most=at_most, clearance=options.clearance,
                                       corner=options.corner_allowance,
                                       max_play=options.max_play, clock=clock, quick=True,
                                       jobs=jobs)
        except (InfeasibleError, SearchLimitError, SolverError):
            solution = None
    quality = 0.0
    if solution is not None:
        quality = float(body_qualities(problem.matrix(solution.picks)).min())
    return Evaluation(label, poses, polygons, contacts, problem, solution,
                      footprint(polygons), quality)


def _moved(holes: Holes | None, poses: list[Pose]) -> Holes | None:
    """Each part's holes moved by its pose."""
    if holes is None:
        return None
    return [tuple(q.apply(h) for h in rings) for rings, q in zip(holes, poses, strict=True)]


def _may_hold(problem: FingerProblem, at_most: int | None) -> bool:
    """Whether some choice of at most ``at_most`` fingers may hold the arrangement: the
    rejection before any MILP. The counting bound (:meth:`FingerProblem.least_fingers`) is
    the one used: the LP relaxation of the finger MILP was measured and rejects too little
    (on 6 triangles, three hexagons, 5 squares and fig5e at 16000 units: 38 of the 231
    capped MILPs that end infeasible, those HiGHS settles in 4 ms each anyway)."""
    return at_most is None or problem.least_fingers() <= at_most


def _search(parts: list[Polygon], holes: Holes, tol: Tolerances, options: PlanOptions,
            clock: SafetyClock, progress: Callable[[int, float, int, int], None] | None,
            jobs: int) -> tuple[Evaluation, SearchStats]:
    """Score the candidates of the search's lanes (:mod:`sgmo.lanes`) until each has spent
    the budget (work units), and take the best by :func:`sgmo.lanes.merge`.

    Lane 0 scores the greedy arrangement first, always; the other lanes start from it (its
    count to beat, its cost already spent from their budgets), and run only where the
    greedy has left them room (:data:`_LANE_ROOM`). ``jobs`` decides only where the lanes
    run, and :data:`sgmo.lanes.POOL_VERTICES` whether a pool is worth its start.
    """
    start = time.monotonic()
    vertices = sum(len(p) for p in parts)
    first = _Lane(parts, holes, tol, options, clock, lane=0)
    first.run(progress=progress, until_scored=True, jobs=jobs)
    shared = first.result()
    lanes = [first]
    if not first.stopped() and _LANE_ROOM * shared.spent <= options.budget:
        lanes += [_Lane(parts, holes, tol, options, clock, lane=k, shared=shared)
                  for k in range(1, LANES)]
    totals = _Totals(progress, options.budget * len(lanes), shared)
    if len(lanes) == 1:
        # lane 0 alone: shown as it goes
        results = [first.run(progress=totals.live, jobs=jobs)]
        totals.add(results[0])
    else:
        results = run_lanes(_run_lane, lanes, done=totals.add,
                            jobs=jobs if vertices >= POOL_VERTICES else 1)
    won, best = merge([(r.lane, r.best.key(), r.best) for r in results if r.best is not None])
    evaluated = totals.evaluated
    for size in _fallback_sizes(best, len(parts), options):
        try:
            spread = _grouped(parts, holes, tol, options, clock, size, jobs=jobs)
        except InfeasibleError:
            continue
        evaluated += 1
        if spread.key() < best.key():
            best = spread
        if best.solution is not None and best.solution.within:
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


class _Lane:
    """One lane's loop: lay the next candidate of its :class:`ArrangementSearch`, score a
    new shape, tell the search of every improvement. A lane past 0 starts from lane 0's
    :class:`_LaneResult` after the greedy (``shared``): its best to beat, its counts."""

    def __init__(self, parts: list[Polygon], holes: Holes, tol: Tolerances,
                 options: PlanOptions, clock: SafetyClock, *, lane: int,
                 shared: _LaneResult | None = None):
        self.parts, self.holes, self.tol, self.options, self.clock, self.lane = \
            parts, holes, tol, options, clock, lane
        self.search = ArrangementSearch(parts, tol, seed=options.seed, clock=clock,
                                        extent=options.extent, lane=lane)
        self.best = None if shared is None else shared.best
        self.start = self.best
        self.seen = set() if shared is None else set(shared.seen)
        self.generated, self.evaluated, self.spent = (0, 0, 0) if shared is None else (
            shared.generated, shared.evaluated, shared.spent)
        self.exhausted = True

    def stopped(self) -> bool:
        """The lane has spent its budget, or the clock has run out."""
        return self.best is not None and (self.spent >= self.options.budget
                                          or self.clock.expired())

    def run(self, *, progress: Callable[[int, float, int, int], None] | None = None,
            until_scored: bool = False, jobs: int = 1) -> _LaneResult:
        """Go on to the end of the budget (or of the stream, :data:`_MAX_CANDIDATES`), or
        until one candidate is scored; a later candidate replaces the best only with a
        better key, so equal counts keep the earlier one. A candidate whose parts cannot
        all be laid (round-off left no place) costs its work and is passed over.
        ``jobs``: processes each evaluation's tightening may use (1 in a lane's worker)."""
        parts, options = self.parts, self.options
        work = VERTEX_WORK * sum(len(p) for p in parts)
        while self.generated < _MAX_CANDIDATES:
            if self.stopped():
                self.exhausted = False
                break
            # every arrangement laid costs its parts, scored or not (a repeat is not scored)
            self.generated, self.spent = self.generated + 1, self.spent + work
            try:
                recipe, poses = self.search.next()
            except (InfeasibleError, SearchLimitError):
                continue
            key = signature([p.moved(q) for p, q in zip(parts, poses, strict=True)])
            if key in self.seen:
                continue
            self.seen.add(key)
            best = self.best
            # after the first, only a strictly better count can win: ask HiGHS for just
            # that (a plan looser than the play limit is beaten by a tight one of any count)
            cap = None if best is None or best.solution is None or not best.solution.within \
                else int(best.fingers) - 1
            before = iterations()
            ev = evaluate(parts, poses, self.tol, options, label=recipe.label, at_most=cap,
                          clock=self.clock, holes=self.holes, jobs=jobs)
            self.evaluated, self.spent = self.evaluated + 1, self.spent + iterations() - before
            if best is None or ev.key() < best.key():
                if best is not None:
                    self.search.improved(recipe)
                self.best = ev
            if progress is not None:
                progress(self.evaluated, self.best.fingers, self.spent, options.budget)
            if until_scored:
                break
        if self.best is None:
            raise SearchLimitError("no arrangement of the parts could be laid")
        return self.result()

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


def _grouped(parts: list[Polygon], holes: Holes, tol: Tolerances,
             options: PlanOptions, clock: SafetyClock, size: int, *, jobs: int = 1
             ) -> Evaluation:
    """The parts in groups of ``size`` consecutive ones, each group laid by the paper's
    greedy (Algorithms 1-2) and held by its own fewest pins, the groups in rows, none
    touching another (:func:`sgmo.arrangement.apart`); ``size`` 1 holds every part on its
    own. Each group is solved alone (a small problem each, whose slip cuts never cut
    another's choice), then the picks are joined: with a play limit, a dense cluster can
    leave an inner part out of every pin's reach, where small groups are held tightly.

    Raises
    ------
    InfeasibleError
        Round-off left some part of a group no place.
    """
    groups = [list(range(i, min(i + size, len(parts)))) for i in range(0, len(parts), size)]
    local = [[Pose()] if len(g) == 1 else arrange([parts[i] for i in g], tol) for g in groups]
    poses = _laid_apart(parts, groups, local, options)
    polygons = [p.moved(q) for p, q in zip(parts, poses, strict=True)]
    placed_holes = _moved(holes, poses)
    contacts, problem = finger_problem(polygons, tol, options, holes=placed_holes)
    label = ("apart (each part held on its own)" if size == 1 else
             f"groups of {size} apart (each group held on its own)")
    solutions, solved = [], {}
    for g in groups:
        shape = _shape_key([polygons[i] for i in g], [placed_holes[i] for i in g])
        if shape in solved:
            # the same parts laid the same way (copies of a part): the same pins, moved
            alone, sol = solved[shape]
            if (picks := _lift(alone, sol.picks, problem, g)) is not None:
                solutions.append((picks, sol))
                continue
        _, alone = finger_problem([polygons[i] for i in g], tol, options,
                                  holes=[placed_holes[i] for i in g])
        try:
            sol = minimum_fingers(alone, nodes=options.nodes, seed=options.seed,
                                  clearance=options.clearance,
                                  corner=options.corner_allowance,
                                  max_play=options.max_play, clock=clock, quick=True,
                                  jobs=jobs)
        except (InfeasibleError, SearchLimitError, SolverError):
            return Evaluation(label, poses, polygons, contacts, problem, None,
                              footprint(polygons), 0.0)
        solved.setdefault(shape, (alone, sol))
        solutions.append((_lift(alone, sol.picks, problem, g), sol))
    if any(lifted is None for lifted, _ in solutions):
        # a group's stretches are not the whole set's (round-off at a group's edge): no plan
        return Evaluation(label, poses, polygons, contacts, problem, None,
                          footprint(polygons), 0.0)
    picks = tuple(pick for lifted, _ in solutions for pick in lifted)
    if not check_immobility(problem.matrix(picks)).immobilized:
        # a group's grip that rests on round-off: no plan
        return Evaluation(label, poses, polygons, contacts, problem, None,
                          footprint(polygons), 0.0)
    sols = [sol for _, sol in solutions]
    joined = FingerSolution(
        picks, all(sol.proven for sol in sols), sum(sol.lower_bound for sol in sols),
        min(sol.excess for sol in sols), all(sol.bound_is_optimum for sol in sols),
        sum(sol.reinforced for sol in sols), all(sol.within for sol in sols))
    quality = float(body_qualities(problem.matrix(picks)).min())
    return Evaluation(label, poses, polygons, contacts, problem, joined,
                      footprint(polygons), quality)


def _laid_apart(parts: list[Polygon], groups: list[list[int]], local: list[list[Pose]],
                options: PlanOptions) -> list[Pose]:
    """Poses of every part with each group (part indices, laid at its ``local`` poses)
    moved into rows, none touching another (:func:`sgmo.arrangement.apart`, the hulls
    two pins and two end margins apart: no pin of one group reaches another)."""
    placed = [[parts[i].moved(q) for i, q in zip(g, qs, strict=True)]
              for g, qs in zip(groups, local, strict=True)]
    hulls = [Polygon(np.asarray(shapely.MultiPoint(np.vstack([p.vertices for p in ps]))
                                .convex_hull.exterior.coords)[:-1]) for ps in placed]
    gap = 4.0 * options.reach + 2.0 * options.end_margin
    shifts = apart(hulls, gap, width=None if options.extent is None else options.extent[0])
    poses = [Pose(0.0, 0.0)] * len(parts)
    for g, qs, shift in zip(groups, local, shifts, strict=True):
        for i, q in zip(g, qs, strict=True):
            poses[i] = Pose(q.x + shift.x, q.y + shift.y, q.theta)
    return poses


def _held_apart(parts: list[Polygon], holes: Holes, tol: Tolerances, options: PlanOptions,
                clock: SafetyClock, unheld: list[int], jobs: int
                ) -> tuple[Evaluation, SearchStats] | None:
    """Where some parts no pin can hold (``unheld``, indices), the others planned on their
    own (the search, the proof and the tightening, as for a set) and those laid apart
    beside them, with no pins: a gripper that holds all it can, instead of none. Returns
    that arrangement and the others' search statistics; ``None`` where the others are not
    held either (or none are left, or a pick of theirs does not carry over,
    :func:`_lift`)."""
    keep = [k for k in range(len(parts)) if k not in set(unheld)]
    if not keep or not unheld:
        return None
    some = [parts[k] for k in keep]
    best, stats = _search(some, [holes[k] for k in keep], tol, options, clock, None, jobs)
    found = _as_tight(best.problem, _proved(best, options, clock, jobs), options, jobs)
    if found is None:
        return None
    groups = [keep, *([k] for k in unheld)]
    poses = _laid_apart(parts, groups, [best.poses, *([Pose()] for _ in unheld)], options)
    polygons = [p.moved(q) for p, q in zip(parts, poses, strict=True)]
    contacts, problem = finger_problem(polygons, tol, options, holes=_moved(holes, poses))
    picks = _lift(best.problem, found.picks, problem, keep)
    if picks is None:
        return None
    label = f"{best.label}; {len(unheld)} part{'s' if len(unheld) > 1 else ''} no pin holds " \
            "laid apart"
    quality = float(body_qualities(problem.matrix(tuple(picks)))[keep].min())
    laid = Evaluation(label, poses, polygons, contacts, problem,
                      replace(found, picks=tuple(picks)), footprint(polygons), quality)
    return laid, stats


def _lift(alone: FingerProblem, picks: tuple[tuple[int, float], ...], whole: FingerProblem,
          bodies: list[int]) -> list[tuple[int, float]] | None:
    """Picks of a group's own problem (its body ``k`` is ``bodies[k]`` of the whole set)
    as candidates of the whole set's, or ``None`` where some pick has no match: a group
    far from the others has the same stretches and notches in both, matched by body, ring
    and edge and by their ends along the edge within :data:`_SAME_SPAN` (a copy of the
    group laid elsewhere differs from it by round-off only)."""
    spans: dict[tuple[int, int, int], list[tuple[int, float, float]]] = {}
    for k, s in enumerate(whole.segments):
        spans.setdefault((s.body, s.ring, s.edge), []).append((k, s.s0, s.s1))

    def match(seg) -> int | None:
        for k, s0, s1 in spans.get((bodies[seg.body], seg.ring, seg.edge), ()):
            if abs(s0 - seg.s0) <= _SAME_SPAN and abs(s1 - seg.s1) <= _SAME_SPAN:
                return k
        return None

    stretch = [match(s) for s in alone.segments]
    notches = {tuple((stretch[j], end) for j, end in n.ends): k
               for k, n in enumerate(alone.notches)}
    lifted = {k: len(whole.segments) + j for j, n in enumerate(whole.notches)
              if (k := notches.get(tuple(n.ends))) is not None}
    out = [lifted.get(k - len(alone.segments)) if alone.is_notch(k) else stretch[k]
           for k, _ in picks]
    if any(k is None for k in out):
        return None
    return [(k, u) for k, (_, u) in zip(out, picks, strict=True)]


#: Ends of a stretch along its edge (fractions of the edge) that :func:`_lift` takes as the
#: same: round-off of a copy laid elsewhere, far below any stretch a pin can tell apart.
_SAME_SPAN = 1e-9


def _shape_key(polygons: list[Polygon], holes: Holes) -> tuple[bytes, ...]:
    """The shape of a laid group up to a translation, rounded to 1e-9 mm: two groups with
    the same key are copies (:func:`_grouped` solves one and lifts its pins to the other,
    where :func:`_lift` finds them all)."""
    origin = np.vstack([p.vertices for p in polygons]).min(axis=0)
    rings = [p.vertices for p in polygons] + [h for hs in holes for h in hs]
    return tuple(np.round(r - origin, 9).tobytes() for r in rings)


def _fallback_sizes(best: Evaluation, n: int, options: PlanOptions) -> list[int]:
    """Group sizes for :func:`_grouped` worth trying after the search. Held apart, each part
    needs 4 pins or more: only where the search needs more, or found nothing, can apart
    be better. Where the best is looser than the play limit, smaller groups are tried,
    :data:`_GROUPS` and then each part on its own."""
    if best.solution is None or best.fingers > 4 * n:
        return [1]
    if best.solution.within or not math.isfinite(options.max_play):
        return []
    return [g for g in _GROUPS if g < n] + [1]


#: Group sizes tried where the best arrangement is looser than the play limit
#: (:func:`_fallback_sizes`): six triangles around a corner hold each other within 1 mm
#: with 11 pins, where ten leave two inner ones out of the pins' reach.
_GROUPS = (6, 3)


#: The lanes past 0 run only where the greedy spent at most 1 / this of the budget: each
#: can then afford at least one more arrangement as costly as the greedy. Where the greedy
#: takes more (20 triangles on a bed: 5360 of 8000 units; 10 triangles: 4629), each other
#: lane would score one or two arrangements, none better on the paper's sets, for a CPU
#: second or more (three lanes of 20 triangles: 1.6 s on top of the 0.4 s search).
_LANE_ROOM = 2

#: The search stops after this many candidates (all sets here converge well before).
_MAX_CANDIDATES = 400

#: Work units of laying one vertex of a part (:attr:`PlanOptions.budget`): placing a
#: triangle costs about as much time as 100 simplex iterations (0.1 ms each), and the cost
#: grows with the part's vertices (a 96-gon: 30 times a triangle's).
VERTEX_WORK = 30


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
    solution = _as_tight(best.problem, _proved(best, options, clock, jobs), options, jobs)
    unheld = {} if solution is not None else _unheld(object_set, parts, holes, tol, options,
                                                     clock)
    ids = [p.id for p in object_set.parts]
    rest = None if solution is not None else _held_apart(
        parts, holes, tol, options, clock, [ids.index(pid) for pid in unheld], jobs)
    if rest is not None:
        best, again = rest
        solution = best.solution
        stats = replace(stats, candidates=stats.candidates + again.candidates,
                        evaluated=stats.evaluated + again.evaluated,
                        spent=stats.spent + again.spent, used_s=stats.used_s + again.used_s,
                        exhausted=stats.exhausted and again.exhausted, best=best.label,
                        time_capped=stats.time_capped or again.time_capped,
                        lane=again.lane)
    return assemble(object_set, parts, best, solution, options, tol, stats, unheld,
                    time.monotonic() - clock.start)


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
                                clearance=options.clearance,
                                corner=options.corner_allowance, max_play=options.max_play,
                                clock=clock, quick=True, jobs=jobs)
    except (InfeasibleError, SearchLimitError, SolverError):
        return found
    if again.rank() <= found.rank():
        return again
    return FingerSolution(found.picks, False, max(found.lower_bound, again.lower_bound),
                          found.excess, reinforced=found.reinforced, within=found.within)


def _as_tight(problem: FingerProblem, found: FingerSolution | None, options: PlanOptions,
              jobs: int) -> FingerSolution | None:
    """``found`` tightened as far as it goes where it is looser than the play limit: the
    search scores such arrangements untightened where no choice meets the limit
    (:func:`sgmo.fingers.minimum_fingers`, ``quick``), and only the kept one is worth it.
    Where some choice could meet the limit, the search tightened ``found`` already."""
    if found is None or found.within or not math.isfinite(options.max_play):
        return found
    limits = {"clearance": options.clearance, "corner": options.corner_allowance,
              "max_play": options.max_play}
    try:
        if not out_of_reach(problem, found.picks, **limits):
            return found
        tight = tightest(problem, found, **limits, jobs=jobs)
    except SolverError:
        return found
    return tight if tight.rank() <= found.rank() else found


def _off_round(outline: Polygon) -> float | None:
    """How far (mm) a many-vertex outline strays from the circle about its centroid, where
    it is nearly round (within :data:`_NEARLY_ROUND` of its radius) but not within the
    fit tolerance (:meth:`Polygon.is_round`): a disc written with coarsely rounded
    coordinates. ``None`` for any other outline."""
    if len(outline) < ROUND_VERTICES:
        return None
    r = np.linalg.norm(outline.vertices - outline.centroid, axis=1)
    off = 0.5 * float(r.max() - r.min())
    return off if off <= _NEARLY_ROUND * float(r.mean()) else None


#: An outline whose radius varies by at most this share is a circle drawn coarsely (a
#: 48-gon of 23 mm radius rounded to 0.1 mm: 0.06 mm, 0.25 %), not a polygon.
_NEARLY_ROUND = 0.02


def _nice_up(x: float) -> float:
    """``x`` rounded up to 1, 2 or 5 times a power of ten."""
    step = 10.0 ** math.floor(math.log10(x))
    return next(m * step for m in (1, 2, 5, 10) if m * step >= x)


def _holds_to_first_order(problem: FingerProblem, options: PlanOptions) -> bool:
    """Whether some choice of pins immobilises the problem's set when slipping off a
    corner within the play is not asked about (the reason :func:`_unheld` gives)."""
    try:
        minimum_fingers(problem, nodes=options.nodes, seed=options.seed)
    except (InfeasibleError, SearchLimitError, SolverError):
        return False
    return True


def _unheld(object_set: ObjectSet, parts: list[Polygon], holes: Holes, tol: Tolerances,
            options: PlanOptions, clock: SafetyClock) -> dict[str, str]:
    """Why each part that no choice of pins holds on its own cannot be held."""
    out = {}
    for part, poly, rings in zip(object_set.parts, parts, holes, strict=True):
        alone = evaluate([poly], [Pose()], tol, options, clock=clock, holes=[rings])
        if alone.solution is not None:
            continue
        stretches = len(alone.problem.segments)
        if stretches == 0:
            out[part.id] = (f"no edge is long enough for a {2 * options.finger_radius:g} mm "
                            f"pin ({options.end_margin:g} mm from each corner)")
        elif (off := _off_round(poly)) is not None:
            out[part.id] = (f"its outline is a circle only within {off:.2g} mm, more than "
                            f"the fit tolerance ({options.fit:g} mm), and its short edges "
                            "cannot stop it turning: at a fit tolerance of "
                            f"{_nice_up(off):g} mm it is held as a circle, up to its turn")
        elif _holds_to_first_order(alone.problem, options):
            out[part.id] = (f"pins on its {stretches} free stretches hold it only with some "
                            f"contact closer than {options.corner_allowance:g} mm to its "
                            "corner within the play: its edges are too short for the pins")
        else:
            out[part.id] = (f"no choice of pins on its {stretches} free stretches stops "
                            "every motion: too few edges long enough for a pin")
    return out
