"""The planner: arrangement search, fewest fingers, proof, regions, quality and play.

``plan_object_set`` is the package's entry point: input set in, :class:`Plan` out.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import networkx as nx
import numpy as np

from .arrangement import apart, footprint
from .candidates import notch_pins, pin_segments
from .complement import complementing_fingers
from .contacts import Contact, contact_graph, find_contacts
from .errors import InfeasibleError, InputError, SearchLimitError
from .fingers import (
    FingerProblem,
    FingerSolution,
    allowed_interval,
    counting_bound,
    minimum_fingers,
)
from .geometry import Polygon, Pose
from .immobility import check_immobility
from .objectset import ObjectSet
from .plan import ContactRecord, FingerRecord, PinContact, PlacedObject, Plan, SearchStats
from .quality import body_qualities, play
from .search import ArrangementSearch, signature
from .tolerance import Tolerances

__all__ = ["Evaluation", "PlanOptions", "evaluate", "finger_problem", "plan_object_set"]


@dataclass(frozen=True, kw_only=True)
class PlanOptions:
    """Options of the planner, mm and seconds.

    finger_radius : pin radius (2.5 mm: a 5 mm pin prints solidly on FDM).
    clearance : gap between a printed pin and its edge (0.2 mm: typical FDM fit).
    end_margin : least distance of a contact from its edge's ends (1 mm: printed corners
        round off by about a nozzle width).
    corner_allowance : least distance a contact must keep from its edge's ends when the
        parts shift within the clearance's play (0.4 mm, one nozzle width: closer, the pin
        meets the printed corner's rounding and can roll off it).
    budget : seconds for the arrangement search (the greedy arrangement always counts).
    proof_time : seconds the final finger MILP may take to prove its count minimal.
    seed : seeds the search and the finger placement.
    """

    finger_radius: float = 2.5
    clearance: float = 0.2
    end_margin: float = 1.0
    corner_allowance: float = 0.4
    budget: float = 0.3
    proof_time: float = 5.0
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("finger_radius", "clearance", "end_margin", "corner_allowance", "budget",
                     "proof_time"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise InputError(f"{name} must be a finite number >= 0, got {value!r}")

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

    def key(self) -> tuple[float, float, float]:
        """Search order: fewest fingers, then best quality, then smallest footprint."""
        return (self.fingers, -round(self.quality, 9), round(self.footprint, 6))


def finger_problem(polygons: list[Polygon], tol: Tolerances, options: PlanOptions
                   ) -> tuple[list[Contact], FingerProblem]:
    """Contacts of placed polygons and the finger problem they pose (rows, candidates)."""
    contacts = find_contacts(polygons, tol)
    centroids = np.array([p.centroid for p in polygons])
    graph = contact_graph([str(k) for k in range(len(polygons))], contacts)
    components = [sorted(c) for c in nx.connected_components(graph)]
    segments = pin_segments(polygons, reach=options.reach, end_margin=options.end_margin,
                            tol=tol)
    notches = notch_pins(segments, reach=options.reach, tol=tol)
    return contacts, FingerProblem.build(contacts, segments, notches, centroids, tol.length,
                                         components)


def evaluate(parts: list[Polygon], poses: list[Pose], tol: Tolerances, options: PlanOptions,
             *, time_limit: float, label: str = "", at_most: int | None = None
             ) -> Evaluation:
    """Contacts, candidates and the fewest fingers for one arrangement.

    ``at_most``: look only for plans of at most this many fingers (the search asks for
    fewer than its best so far); with none, the evaluation has no solution. The counting
    bound decides that without a MILP where it can.
    """
    polygons = [p.moved(q) for p, q in zip(parts, poses, strict=True)]
    contacts, problem = finger_problem(polygons, tol, options)
    solution = None
    bound = problem.finger_floor(counting_bound(problem.internal, list(range(len(parts)))))
    if at_most is None or bound <= at_most:
        try:
            solution = minimum_fingers(problem, time_limit=time_limit, seed=options.seed,
                                       at_most=at_most, clearance=options.clearance,
                                       corner=options.corner_allowance)
        except (InfeasibleError, SearchLimitError):
            solution = None
    quality = 0.0
    if solution is not None:
        quality = float(body_qualities(problem.matrix(solution.picks)).min())
    return Evaluation(label, poses, polygons, contacts, problem, solution,
                      footprint(polygons), quality)


def _search(parts: list[Polygon], tol: Tolerances, options: PlanOptions,
            progress: Callable[[int, float], None] | None) -> tuple[Evaluation, SearchStats]:
    """Score the candidates of :class:`sgmo.search.ArrangementSearch` until the budget is
    spent, telling it of every improvement so that it searches around it.

    The greedy arrangement is always scored in full; later candidates stop when the
    budget does (one being laid out when it runs out is dropped). A later candidate
    replaces the best only with fewer fingers, so equal counts keep the earlier plan.
    """
    start = time.monotonic()
    deadline = start + options.budget
    seen: set[tuple[float, ...]] = set()
    best: Evaluation | None = None
    generated = evaluated = 0
    search = ArrangementSearch(parts, tol, seed=options.seed, deadline=deadline)
    exhausted = True
    for _ in range(_MAX_CANDIDATES):
        if best is not None and time.monotonic() >= deadline:
            exhausted = False
            break
        try:
            recipe, poses = search.next()
        except SearchLimitError:
            exhausted = False
            break
        generated += 1
        key = signature([p.moved(q) for p, q in zip(parts, poses, strict=True)])
        if key in seen:
            continue
        seen.add(key)
        remaining = deadline - time.monotonic()
        limit = max(remaining, _FIRST_MILP_S) if best is None else max(remaining, 0.0)
        # after the first, only a strictly better count can win: ask HiGHS for just that
        cap = None if best is None or best.solution is None else int(best.fingers) - 1
        ev = evaluate(parts, poses, tol, options, time_limit=limit, label=recipe.label,
                      at_most=cap)
        evaluated += 1
        if best is None or ev.key() < best.key():
            if best is not None:
                search.improved(recipe)
            best = ev
        if progress is not None:
            progress(evaluated, best.fingers)
    if best.solution is None:
        # nothing that touches could be held: hold every part on its own instead
        gap = 4.0 * options.reach + 2.0 * options.end_margin
        spread = evaluate(parts, apart(parts, gap), tol, options, time_limit=_FIRST_MILP_S,
                          label="apart (no contacts: nothing touching could be held)")
        evaluated += 1
        if spread.key() < best.key():
            best = spread
    used = time.monotonic() - start
    return best, SearchStats(generated, evaluated, options.budget, used, exhausted, best.label)


#: The search stops after this many candidates (all sets here converge well before).
_MAX_CANDIDATES = 400

#: The first (greedy) candidate gets at least this long for its MILP, whatever the budget.
_FIRST_MILP_S = 2.0


def plan_object_set(object_set: ObjectSet, *, options: PlanOptions | None = None,
                    progress: Callable[[int, float], None] | None = None) -> Plan:
    """Arrange, grasp, prove and measure one object set.

    Parameters
    ----------
    object_set : ObjectSet
    options : PlanOptions, optional
    progress : callable, optional
        ``progress(evaluated, best_fingers)`` after each scored arrangement.

    Returns
    -------
    Plan
        ``immobilized`` from the whole-set test on the final contacts and fingers.

    Raises
    ------
    SolverError
        When HiGHS fails.
    """
    options = options or PlanOptions()
    start = time.monotonic()
    tol = object_set.tol
    parts = [p.polygon for p in object_set.parts]
    best, stats = _search(parts, tol, options, progress)
    solution = _proved(best, options)
    paper = complementing_fingers(best.problem)
    # the fingers come centred in their regions; _assemble redoes the proof anyway
    picks = solution.picks if solution is not None else paper
    return _assemble(object_set, best, solution, picks, paper, options, tol, stats,
                     time.monotonic() - start)


def _proved(best: Evaluation, options: PlanOptions) -> FingerSolution | None:
    """The best arrangement's fingers, proven minimal if :attr:`PlanOptions.proof_time`
    allows; a longer solve never replaces them with more fingers."""
    found = best.solution
    if found is None or found.proven or found.bound_is_optimum:
        return found
    try:
        again = minimum_fingers(best.problem, time_limit=options.proof_time, seed=options.seed,
                                clearance=options.clearance,
                                corner=options.corner_allowance)
    except (InfeasibleError, SearchLimitError):
        return found
    if len(again.picks) <= len(found.picks):
        return again
    return FingerSolution(found.picks, False, max(found.lower_bound, again.lower_bound),
                          found.slip_margin)


def _assemble(object_set: ObjectSet, best: Evaluation, solution: FingerSolution | None,
              picks: tuple[tuple[int, float], ...], paper: tuple[tuple[int, float], ...],
              options: PlanOptions, tol: Tolerances, stats: SearchStats, elapsed: float
              ) -> Plan:
    ids = [p.id for p in object_set.parts]
    problem = best.problem
    matrix = problem.matrix(picks)
    verdict = check_immobility(matrix)
    fingers = tuple(_finger_record(problem, picks, i, ids, verdict.immobilized)
                    for i in range(len(picks)))
    quality = body_qualities(matrix)
    slack = play(problem.internal, problem.rows(picks), clearance=options.clearance,
                 length=tol.length)
    if solution is not None and picks is solution.picks and solution.slip_margin is not None:
        slip = solution.slip_margin
    else:
        margins, _ = problem.slip_margins(picks, clearance=options.clearance)
        slip = float(margins.min()) if len(margins) else math.inf
    lower = solution.lower_bound if solution is not None else \
        problem.finger_floor(counting_bound(problem.internal, list(range(len(ids)))))
    graph = contact_graph(ids, best.contacts)
    motion = None if verdict.free_motion is None else {
        pid: tuple(float(v) for v in verdict.free_motion[k]) for k, pid in enumerate(ids)}
    return Plan(
        name=object_set.name,
        objects=tuple(_placed(part, pose, poly) for part, pose, poly in
                      zip(object_set.parts, best.poses, best.polygons, strict=True)),
        contacts=tuple(_contact_record(c, ids) for c in best.contacts),
        fingers=fingers,
        finger_radius=options.finger_radius,
        clearance=options.clearance,
        immobilized=verdict.immobilized,
        proven_minimal=bool(solution is not None and solution.proven and verdict.immobilized),
        lower_bound=int(lower),
        paper_fingers=len(paper),
        paper_immobilized=check_immobility(problem.matrix(paper)).immobilized,
        rank=verdict.rank,
        dof=verdict.dof,
        margin=verdict.margin,
        torque_length=tol.length,
        quality={pid: float(q) for pid, q in zip(ids, quality, strict=True)},
        play={pid: (float(t), float(r)) for pid, (t, r) in zip(ids, slack, strict=True)},
        slip_margin=slip,
        corner_allowance=options.corner_allowance,
        free_motion=motion,
        search=stats,
        plan_s=elapsed,
        graph_edges=tuple((ids[a], ids[b], tuple(d["types"]))
                          for a, b, d in sorted(graph.edges(data=True))),
    )


def _placed(part, pose: Pose, poly: Polygon) -> PlacedObject:
    return PlacedObject(part.id, pose.x, pose.y, pose.theta, part.height,
                        tuple(map(tuple, poly.vertices.tolist())),
                        tuple(map(tuple, part.polygon.vertices.tolist())))


def _contact_record(c: Contact, ids: list[str]) -> ContactRecord:
    return ContactRecord(c.type, ids[c.a], ids[c.b], tuple(map(tuple, c.points.tolist())),
                         tuple(map(tuple, c.normals.tolist())))


def _finger_record(problem: FingerProblem, picks: tuple[tuple[int, float], ...], i: int,
                   ids: list[str], immobilized: bool) -> FingerRecord:
    k, u = picks[i]
    if problem.is_notch(k):
        first, second = (_stretch_end(problem, *end, ids)
                         for end in problem.notches[k - len(problem.segments)].ends)
        return FingerRecord(first.object, first.edge, first.s, first.point, first.normal,
                            None, second)
    seg = problem.segments[k]
    s, point = seg.at(u)
    region = None
    if immobilized:
        interval = allowed_interval(problem, picks, i)
        if interval is not None:
            region = tuple(tuple(seg.at(u)[1].tolist()) for u in interval)
    return FingerRecord(ids[seg.body], seg.edge, float(s), tuple(point.tolist()),
                        tuple(seg.normal.tolist()), region)


def _stretch_end(problem: FingerProblem, k: int, end: int, ids: list[str]) -> PinContact:
    seg = problem.segments[k]
    s, point = seg.at(float(end))
    return PinContact(ids[seg.body], seg.edge, float(s), tuple(point.tolist()),
                      tuple(seg.normal.tolist()))
