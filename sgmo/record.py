"""The plan record: the best arrangement and its fingers, verified and measured.

The whole-set test (:func:`sgmo.immobility.check_immobility`) on the final contacts and
fingers is the plan's ``immobilized``; it is the one computation whose failure ends a run.
Everything else measured here (the paper's Algorithm 3 for comparison, allowed regions,
quality, play, slip margins, point play and its worst motion) is a side computation: when
the solver fails it every way it is asked, the plan records it as not computed
(``Plan.not_computed``) and goes on.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import partial
from typing import TYPE_CHECKING, TypeVar

from shapely.geometry import Polygon as ShapelyPolygon

from .complement import complementing_fingers
from .contacts import Contact, contact_edges
from .errors import SolverError
from .geometry import Polygon, Pose
from .immobility import check_immobility
from .lanes import Beside
from .objectset import ObjectSet, Part
from .placing import allowed_interval
from .plan import ContactRecord, FingerRecord, PinContact, PlacedObject, Plan, SearchStats
from .problem import FingerProblem
from .quality import body_qualities, play
from .reach import reaches
from .tolerance import Tolerances
from .turns import free_turns
from .unheld import circle_fit, off_round

if TYPE_CHECKING:
    from .evaluation import Evaluation
    from .fingers import FingerSolution
    from .options import PlanOptions

__all__ = ["assemble"]

T = TypeVar("T")

Picks = tuple[tuple[int, float], ...]


def assemble(object_set: ObjectSet, parts: list[Polygon], best: Evaluation,
             solution: FingerSolution | None, options: PlanOptions, tol: Tolerances,
             stats: SearchStats, unheld: dict[str, str], elapsed: float) -> Plan:
    """The :class:`Plan` of ``best`` with the fingers of ``solution`` (or, where nothing
    holds the set, the paper's Algorithm 3 picks, so that the report can show why). The
    paper's picks and the point play are computed beside the rest (:class:`Beside`, on
    the core the finished search leaves idle), but where they are the plan's picks."""
    record = partial(_record, object_set, parts, best, solution, options, tol, stats,
                     unheld, elapsed)
    if solution is None:
        side = _paper_and_reach(best.problem, None, options.clearance)
        return record(side[0] or (), lambda: side)
    with Beside(partial(_paper_and_reach, best.problem, solution.picks,
                        options.clearance)) as aside:
        return record(solution.picks, aside.result)


def _record(object_set: ObjectSet, parts: list[Polygon], best: Evaluation,
            solution: FingerSolution | None, options: PlanOptions, tol: Tolerances,
            stats: SearchStats, unheld: dict[str, str], elapsed: float, picks: Picks,
            side: Callable[[], tuple]) -> Plan:
    """:func:`assemble` with the fingers' ``picks``, ``side()`` the answer of
    :func:`_paper_and_reach`, asked for once the rest is computed."""
    ids = [p.id for p in object_set.parts]
    problem = best.problem
    missing: list[str] = []
    matrix = problem.matrix(picks)
    verdict = check_immobility(matrix)
    fingers = tuple(_finger_record(problem, picks, i, ids, verdict.immobilized, missing)
                    for i in range(len(picks)))
    quality = body_qualities(matrix)
    slack = _side(lambda: play(problem.internal, problem.rows(picks),
                               clearance=options.clearance, length=tol.length,
                               gaps=problem.gaps), "play", missing)
    slip = _side(lambda: problem.least_slip(picks, clearance=options.clearance),
                 "slip margins", missing)
    paper, paper_held, worst, theirs = side()
    missing += theirs
    point, reach = (None, None) if worst is None else worst
    lower = solution.lower_bound if solution is not None else problem.least_fingers()
    motion = None if verdict.free_motion is None else {
        pid: tuple(float(v) for v in verdict.free_motion[k]) for k, pid in enumerate(ids)}
    placed = tuple(_placed(part, pose, poly, own, k in problem.round_bodies)
                   for k, (part, pose, poly, own) in enumerate(
                       zip(object_set.parts, best.poses, best.polygons, parts, strict=True)))
    pins = [(f.centre(options.reach), options.finger_radius) for f in fingers]
    turning = free_turns({o.id: ShapelyPolygon(o.vertices, o.holes) for o in placed}, pins,
                         skip={o.id for o in placed if o.round}) if verdict.immobilized else {}
    per_part = {pid: (math.inf, math.inf) for pid in ids} if slack is None else {
        pid: (float(t), float(r)) for pid, (t, r) in zip(ids, slack, strict=True)}
    return Plan(
        name=object_set.name,
        objects=placed,
        contacts=tuple(_contact_record(c, ids) for c in best.contacts),
        fingers=fingers,
        finger_radius=options.finger_radius,
        clearance=options.clearance,
        immobilized=verdict.immobilized,
        proven_minimal=bool(solution is not None and solution.proven and verdict.immobilized),
        lower_bound=int(lower),
        paper_fingers=None if paper is None else len(paper),
        paper_immobilized=paper_held,
        rank=verdict.rank,
        dof=verdict.dof,
        margin=verdict.margin,
        torque_length=tol.length,
        quality={pid: float(q) for pid, q in zip(ids, quality, strict=True)},
        play=per_part,
        slip_margin=math.nan if slip is None else slip,
        corner_allowance=options.corner_allowance,
        free_motion=motion,
        search=stats,
        plan_s=elapsed,
        graph_edges=tuple((ids[a], ids[b], types)
                          for a, b, types in contact_edges(best.contacts)),
        fit_tolerance=tol.fit,
        largest_gap=max((float(c.gaps.max()) for c in best.contacts), default=0.0),
        reinforced=0 if solution is None else solution.reinforced,
        unheld=dict(unheld),
        not_computed=tuple(dict.fromkeys(missing)),
        point_play={pid: math.nan for pid in ids} if point is None else {
            pid: float(v) for pid, v in zip(ids, point, strict=True)},
        max_play_limit=options.max_play,
        reach=dict.fromkeys(ids) if reach is None else dict(zip(ids, reach, strict=True)),
        coarse={pid: (off, circle_fit(off)) for pid, part in zip(ids, parts, strict=True)
                if (off := off_round(part, options.fit)) is not None},
        turns=turning,
    )


def _paper_and_reach(problem: FingerProblem, picks: Picks | None, clearance: float
                     ) -> tuple[Picks | None, bool | None, tuple | None, list[str]]:
    """The paper's Algorithm 3 picks and whether they hold, the point play and worst
    motions of ``picks`` (the paper's where ``None``: nothing else holds the set), and
    what of them was not computed."""
    missing: list[str] = []
    paper = _side(lambda: complementing_fingers(problem), "paper's Algorithm 3", missing)
    chosen = (paper or ()) if picks is None else picks
    worst = _side(lambda: reaches(problem, chosen, clearance=clearance),
                  "point play and its worst motions", missing)
    held = None if paper is None else _side(
        lambda: check_immobility(problem.matrix(paper)).immobilized,
        "paper's Algorithm 3 verdict", missing)
    return paper, held, worst, missing


def _side(compute: Callable[[], T], what: str, missing: list[str]) -> T | None:
    """A side computation: its value, or ``None`` (and ``what`` noted) when the solver
    fails it every way it is asked."""
    try:
        return compute()
    except SolverError:
        missing.append(what)
        return None


def _placed(part: Part, pose: Pose, poly: Polygon, own: Polygon, rounded: bool
            ) -> PlacedObject:
    return PlacedObject(part.id, pose.x, pose.y, pose.theta, part.height,
                        tuple(map(tuple, poly.vertices.tolist())),
                        tuple(map(tuple, own.vertices.tolist())),
                        tuple(tuple(map(tuple, h.tolist())) for h in part.holes), rounded,
                        part.solid)


def _contact_record(c: Contact, ids: list[str]) -> ContactRecord:
    return ContactRecord(c.type, ids[c.a], ids[c.b], tuple(map(tuple, c.points.tolist())),
                         tuple(map(tuple, c.normals.tolist())),
                         tuple(float(g) for g in c.gaps))


def _finger_record(problem: FingerProblem, picks: Picks, i: int, ids: list[str],
                   immobilized: bool, missing: list[str]) -> FingerRecord:
    k, u = picks[i]
    if problem.is_notch(k):
        first, second = (_stretch_end(problem, *end, ids)
                         for end in problem.notches[k - len(problem.segments)].ends)
        return FingerRecord(first.object, first.edge, first.s, first.point, first.normal,
                            None, second, first.hole)
    seg = problem.segments[k]
    s, point = seg.at(u)
    region = None
    if immobilized:
        interval = _side(lambda: allowed_interval(problem, picks, i), "allowed regions",
                         missing)
        if interval is not None:
            region = tuple(tuple(seg.at(u)[1].tolist()) for u in interval)
    return FingerRecord(ids[seg.body], seg.edge, float(s), tuple(point.tolist()),
                        tuple(seg.normal.tolist()), region, hole=seg.hole)


def _stretch_end(problem: FingerProblem, k: int, end: int, ids: list[str]) -> PinContact:
    seg = problem.segments[k]
    s, point = seg.at(float(end))
    return PinContact(ids[seg.body], seg.edge, float(s), tuple(point.tolist()),
                      tuple(seg.normal.tolist()), seg.hole)
