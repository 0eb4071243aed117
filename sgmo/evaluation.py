"""One arrangement scored: its contacts, its finger problem and its fewest fingers.

:func:`finger_problem` poses the problem of placed parts (grasp-math.md, "Contacts,
linearised" and "Fingers along an edge"); :func:`evaluate` solves it
(:func:`sgmo.fingers.minimum_fingers`) into an :class:`Evaluation`, what the search
(:mod:`sgmo.planner`) compares arrangements by.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .arrangement import footprint
from .candidates import Holes, curve_pins, notch_pins, pin_segments, turns_freely
from .contacts import Contact, connected_bodies, find_contacts
from .effort import SafetyClock
from .errors import InfeasibleError, SearchLimitError, SolverError
from .fingers import FingerSolution, minimum_fingers
from .geometry import Polygon, Pose
from .options import PLACED_PARTS, PLACEMENTS, PlanOptions
from .problem import FingerProblem
from .quality import body_qualities
from .tolerance import Tolerances

__all__ = ["Evaluation", "evaluate", "finger_problem", "moved_holes", "other_placement",
           "places_again"]


@dataclass(frozen=True, eq=False)
class Evaluation:
    """One arrangement, scored: its contacts, finger problem and best finger choice
    (``solution`` is ``None`` when no finger choice immobilises it); ``extent``, the
    (width, height) mm its bounding box should keep within, either way round
    (:attr:`PlanOptions.extent`: what the printer's bed leaves for the parts)."""

    label: str
    poses: list[Pose]
    polygons: list[Polygon]
    contacts: list[Contact]
    problem: FingerProblem
    solution: FingerSolution | None
    footprint: float
    quality: float
    extent: tuple[float, float] | None = None

    @property
    def fingers(self) -> float:
        return math.inf if self.solution is None else len(self.solution.picks)

    @cached_property
    def fits(self) -> bool:
        """The bounding box keeps within :attr:`extent` either way round (the plate can be
        printed), or there is no extent."""
        if self.extent is None:
            return True
        pts = np.vstack([p.vertices for p in self.polygons])
        w, h = np.ptp(pts, axis=0)
        ex, ey = self.extent
        return bool((w <= ex and h <= ey) or (w <= ey and h <= ex))

    def key(self) -> tuple:
        """Search order: held first (a solution), then one that fits the extent (a plate
        that fits no bed prints nothing), then the solution's
        :meth:`~sgmo.fingers.FingerSolution.rank`, then best quality, then smallest
        footprint."""
        rank = (True, math.inf, 0) if self.solution is None else self.solution.rank()
        return (self.solution is None, not self.fits, *rank, -round(self.quality, 6),
                round(self.footprint, 3))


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
    components = connected_bodies(len(polygons), contacts)
    segments = pin_segments(polygons, reach=options.reach, end_margin=options.end_margin,
                            tol=tol, holes=holes)
    curves = curve_pins(polygons, reach=options.reach, end_margin=options.end_margin, tol=tol,
                        holes=holes)
    segments = sorted(segments + curves, key=lambda s: (s.body, s.ring, s.edge, s.s0))
    notches = notch_pins(segments, reach=options.reach, tol=tol)
    hulls = [np.asarray(p.shape.convex_hull.exterior.coords)[:-1] for p in polygons]
    rings = holes if holes is not None else [()] * len(polygons)
    round_bodies = tuple(b for b, (p, h) in enumerate(zip(polygons, rings, strict=True))
                         if turns_freely(p, h, tol.fit))
    return contacts, FingerProblem.build(contacts, segments, notches, centroids, tol.length,
                                         components, hulls, round_bodies)


def evaluate(parts: list[Polygon], poses: list[Pose], tol: Tolerances, options: PlanOptions,
             *, label: str = "", at_most: int | None = None,
             clock: SafetyClock | None = None, holes: Holes | None = None,
             jobs: int = 1,
             posed: Callable[[list[Polygon], FingerProblem], None] | None = None
             ) -> Evaluation:
    """Contacts, candidates and the fewest fingers for one arrangement (``holes``: the
    parts' holes in their own frames, clockwise, moved with them; ``jobs``: processes
    the tightening may use, :func:`sgmo.tighten.tighten`, the same answer for any).

    ``at_most``: look only for plans of at most this many fingers (the search asks for
    fewer than its best so far); with none, the evaluation has no solution. The counting
    bound decides that without a MILP where it can. A solver that fails every way it is
    asked costs this arrangement its solution, not the search its run.

    ``posed``, where given, is called with the placed polygons and their finger problem
    before it is solved (the search starts the greedy's :func:`other_placement` beside).
    """
    polygons = [p.moved(q) for p, q in zip(parts, poses, strict=True)]
    contacts, problem = finger_problem(polygons, tol, options, holes=moved_holes(holes, poses))
    if posed is not None:
        posed(polygons, problem)
    solution = None
    if _may_hold(problem, at_most):
        try:
            solution = minimum_fingers(problem, nodes=options.nodes, seed=options.seed,
                                       at_most=at_most, **options.limits, clock=clock,
                                       quick=True, jobs=jobs)
        except (InfeasibleError, SearchLimitError, SolverError):
            solution = None
    quality = 0.0
    if solution is not None:
        quality = float(body_qualities(problem.matrix(solution.picks)).min())
    return Evaluation(label, poses, polygons, contacts, problem, solution,
                      footprint(polygons), quality, options.extent)


def places_again(problem: FingerProblem, options: PlanOptions,
                 answer: FingerSolution | None = None) -> bool:
    """Whether an arrangement kept is tightened from :data:`~sgmo.options.PLACEMENTS`
    placements (:func:`other_placement`): with a finite play limit, on sets of at most
    :data:`~sgmo.options.PLACED_PARTS` parts, and, where its first ``answer`` is given,
    where that is within the limit with more pins than its first-order bound (which no
    choice within the limit can beat; a looser one has the groups held apart tried
    instead, :func:`sgmo.planner._fallback_sizes`)."""
    return math.isfinite(options.max_play) and problem.n_bodies <= PLACED_PARTS and (
        answer is None or (answer.within and answer.beatable()))


def other_placement(problem: FingerProblem, options: PlanOptions, *,
                    clock: SafetyClock | None, jobs: int) -> FingerSolution | None:
    """The fewest fingers placed from the other seeds of
    :data:`~sgmo.options.PLACEMENTS` (the option's seed + 1, ...) and tightened; ``None``
    where that fails (the first placement's answer stands then)."""
    try:
        return minimum_fingers(problem, nodes=options.nodes, seed=options.seed + 1,
                               **options.limits, clock=clock, jobs=jobs,
                               placements=PLACEMENTS - 1)
    except (InfeasibleError, SearchLimitError, SolverError):
        return None


def moved_holes(holes: Holes | None, poses: list[Pose]) -> Holes | None:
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
