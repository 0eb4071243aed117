"""Parts held in groups laid apart: each group laid and held on its own, the pins of a
group's own problem lifted onto the whole set's (:func:`grouped`, :func:`laid_apart`,
:func:`lift`). The planner's fallbacks where one dense cluster leaves parts out of every
pin's reach (with a play limit), and where some part no pin holds.
"""

from __future__ import annotations

import numpy as np
import shapely

from .arrangement import apart, arrange, footprint
from .candidates import Holes
from .effort import SafetyClock
from .errors import InfeasibleError, SearchLimitError, SolverError
from .evaluation import Evaluation, finger_problem, moved_holes
from .fingers import FingerSolution, minimum_fingers_each
from .geometry import Polygon, Pose
from .immobility import check_immobility
from .options import PLACED_PARTS, PLACEMENTS, PlanOptions
from .problem import FingerProblem
from .quality import body_qualities
from .tolerance import Tolerances

__all__ = ["grouped", "laid_apart", "lift", "shape_key"]


def grouped(parts: list[Polygon], holes: Holes, tol: Tolerances,
            options: PlanOptions, clock: SafetyClock, size: int, *, jobs: int = 1,
            closest: bool = False) -> Evaluation:
    """The parts in groups of ``size`` consecutive ones, each group laid by the paper's
    greedy (Algorithms 1-2) and held by its own fewest pins, the groups in rows, none
    touching another (:func:`sgmo.arrangement.apart`); ``size`` 1 holds every part on its
    own. Each group is solved alone (a small problem each, whose slip cuts never cut
    another's choice), then the picks are joined: with a play limit, a dense cluster can
    leave an inner part out of every pin's reach, where small groups are held tightly.
    ``closest``: a group no choice brings within the play limit is tightened toward the
    closest limit in reach (:func:`sgmo.fingers.minimum_fingers_each`), not left as held:
    the last resort, each part alone, is then as tight as its pins can make it.

    Raises
    ------
    InfeasibleError
        Round-off left some part of a group no place.
    """
    groups = [list(range(i, min(i + size, len(parts)))) for i in range(0, len(parts), size)]
    local = [[Pose()] if len(g) == 1 else arrange([parts[i] for i in g], tol) for g in groups]
    poses = laid_apart(parts, groups, local, options)
    polygons = [p.moved(q) for p, q in zip(parts, poses, strict=True)]
    placed_holes = moved_holes(holes, poses)
    contacts, problem = finger_problem(polygons, tol, options, holes=placed_holes)
    label = ("apart (each part held on its own)" if size == 1 else
             f"groups of {size} apart (each group held on its own)")
    unplanned = Evaluation(label, poses, polygons, contacts, problem, None,
                           footprint(polygons), 0.0, options.extent)

    def own(g: list[int]) -> FingerProblem:
        return finger_problem([polygons[i] for i in g], tol, options,
                              holes=[placed_holes[i] for i in g])[1]

    shapes = [shape_key([polygons[i] for i in g], [placed_holes[i] for i in g])
              for g in groups]
    # one solve for each shape, all at once: copies of a part laid the same way get the
    # same pins, moved (a copy whose pins do not lift is solved on its own after)
    first = {shape: k for k, shape in reversed(list(enumerate(shapes)))}
    alone = {k: own(groups[k]) for k in sorted(first.values())}
    try:
        solved = dict(zip(alone, _solved(list(alone.values()), options, clock, jobs,
                                         parts=len(parts), closest=closest), strict=True))
        solutions = []
        for j, (g, shape) in enumerate(zip(groups, shapes, strict=True)):
            k = first[shape]
            problem_k, sol = alone[k], solved[k]
            if (picks := lift(problem_k, sol.picks, problem, g)) is None and k != j:
                problem_k = own(g)
                sol = _solved([problem_k], options, clock, jobs, parts=len(parts),
                              closest=closest)[0]
                picks = lift(problem_k, sol.picks, problem, g)
            solutions.append((picks, sol))
    except (InfeasibleError, SearchLimitError, SolverError):
        return unplanned
    if any(lifted is None for lifted, _ in solutions):
        # a group's stretches are not the whole set's (round-off at a group's edge): no plan
        return unplanned
    picks = tuple(pick for lifted, _ in solutions for pick in lifted)
    if not check_immobility(problem.matrix(picks)).immobilized:
        # a group's grip that rests on round-off: no plan
        return unplanned
    sols = [sol for _, sol in solutions]
    joined = FingerSolution(
        picks, all(sol.proven for sol in sols), sum(sol.lower_bound for sol in sols),
        min(sol.excess for sol in sols), all(sol.bound_is_optimum for sol in sols),
        sum(sol.reinforced for sol in sols), all(sol.within for sol in sols))
    quality = float(body_qualities(problem.matrix(picks)).min())
    return Evaluation(label, poses, polygons, contacts, problem, joined,
                      footprint(polygons), quality, options.extent)


def _solved(problems: list[FingerProblem], options: PlanOptions, clock: SafetyClock,
            jobs: int, *, parts: int, closest: bool) -> list[FingerSolution]:
    """The fewest pins of each group's own problem, all at once on ``jobs`` processes,
    from :data:`~sgmo.options.PLACEMENTS` placements (:func:`_placements`) in a set of
    ``parts`` parts; ``closest`` as :func:`grouped`'s."""
    return minimum_fingers_each(
        problems, nodes=options.nodes, seed=options.seed, at_most=None, **options.limits,
        clock=clock, quick=True, jobs=jobs,
        placements=[_placements(p, parts) for p in problems], closest=closest)


def _placements(problem: FingerProblem, parts: int) -> int:
    """Placements of a group's pins tightened (the best kept): two for a group of at
    most :data:`~sgmo.options.PLACED_PARTS` parts in a set of at most
    :data:`_PLACED_SETS`, and for a part alone in any set; one otherwise. Each is a
    tightening of its own, and a large set has many groups: at 1 mm, two cost 20
    triangles 9.0 s against 5.8 s and 50 mixed parts 61 s against 38 s (two cores) for
    the same pins (37, 104), while on 10 triangles they give 19 against 20. A part alone
    has a few pins and is cheap to tighten twice (random-02: 21 pins, not 22)."""
    if problem.n_bodies == 1 or (problem.n_bodies <= PLACED_PARTS and parts <= _PLACED_SETS):
        return PLACEMENTS
    return 1


#: Sets of up to this many parts have each group held apart tightened from two
#: placements (:func:`_placements`).
_PLACED_SETS = 10


def laid_apart(parts: list[Polygon], groups: list[list[int]], local: list[list[Pose]],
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


def lift(alone: FingerProblem, picks: tuple[tuple[int, float], ...], whole: FingerProblem,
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


#: Ends of a stretch along its edge (fractions of the edge) that :func:`lift` takes as the
#: same: round-off of a copy laid elsewhere, far below any stretch a pin can tell apart.
_SAME_SPAN = 1e-9


def shape_key(polygons: list[Polygon], holes: Holes) -> tuple[bytes, ...]:
    """The shape of a laid group up to a translation, rounded to 1e-9 mm: two groups with
    the same key are copies (:func:`grouped` solves one and lifts its pins to the other,
    where :func:`lift` finds them all)."""
    origin = np.vstack([p.vertices for p in polygons]).min(axis=0)
    rings = [p.vertices for p in polygons] + [h for hs in holes for h in hs]
    return tuple(np.round(r - origin, 9).tobytes() for r in rings)
