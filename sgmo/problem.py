"""One arrangement's finger problem: its contact rows and the candidate fingers.

grasp-math.md, "Contacts, linearised" and "Fingers along an edge": the inter-object rows of
an arrangement, and for every candidate (a stretch of an edge where a pin fits, or a notch
where one pin touches two edges) the two rows between which its own row lies. Also the
counting bound of "Lower bound", and the slip margins of "Play under clearance".
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .candidates import Notch, Segment
from .contacts import Contact
from .geometry import cross2
from .immobility import distinct_rows, matrix_rank
from .quality import PLAY_COS, PLAY_DIRECTIONS, slides
from .wrenches import contact_rows, finger_rows

__all__ = ["FingerProblem", "counting_bound", "kept", "own_rows", "point_play_of"]


@dataclass(frozen=True, eq=False)
class FingerProblem:
    """The rows of one arrangement and its candidate fingers.

    Candidate ``k`` is stretch ``segments[k]`` for ``k < K`` (a finger at ``u`` on it has
    the row ``(1 - u) ends[k, 0] + u ends[k, 1]``) and notch ``notches[k - K]`` after them
    (a pin with both rows ``ends[k, 0]`` and ``ends[k, 1]``, each with its own weight).

    Attributes
    ----------
    internal : (m, 3N) float
        Inter-object contact rows.
    segments : list of Segment
        Where pins fit along an edge (``K`` of them).
    notches : list of Notch
        Where one pin touches two edges.
    ends : (K + J, 2, 3N) float
        The two rows of each candidate.
    end_bodies : (K + J, 2) int
        The body each of those rows acts on.
    components : list of list of int
        Bodies of each connected part of the contact graph.
    centroids : (N, 2) float, mm
        The bodies' reference points.
    length : float, mm
        The torque scale of the rows.
    contacts : list of Contact
        The inter-object contacts that ``internal`` writes as rows.
    extremes : (N, D, 2, 2) float, mm
        For each body and each of the :data:`sgmo.quality.PLAY_DIRECTIONS` ``d``, the two
        points of its convex hull farthest along ``d`` turned a quarter: for a twist
        ``t``, the motion of a point ``p`` along ``d`` is ``W(p, d) . t``, linear in ``p``,
        so its largest over the part is at one of these two (grasp-math.md, "Play").
        Empty (``D = 0``) where the hulls were not given.
    round_bodies : tuple of int
        Bodies whose outline is a circle: held up to their rotation, which moves none of
        their material. Each gets two rows more in ``internal``, ``+e_w`` and ``-e_w`` on
        its rotation (as if two contacts stopped it both ways), so that every test of the
        set (immobility, MILP, play) leaves that rotation out exactly.
    gaps : (m,) float, mm
        How far each inter-object row's contact stands open (:attr:`Contact.gaps`: a fit
        within the fit tolerance counts as touching); the play keeps it (a row may go
        down to ``-gap``), so the parts' real freedom is never understated.
    """

    internal: np.ndarray
    segments: list[Segment]
    notches: list[Notch]
    ends: np.ndarray
    end_bodies: np.ndarray
    components: list[list[int]]
    centroids: np.ndarray
    length: float
    contacts: list[Contact]
    gaps: np.ndarray
    extremes: np.ndarray
    round_bodies: tuple[int, ...] = ()

    @classmethod
    def build(cls, contacts: list[Contact], segments: list[Segment], notches: list[Notch],
              centroids: np.ndarray, length: float, components: list[list[int]],
              hulls: list[np.ndarray] | None = None, round_bodies: tuple[int, ...] = ()
              ) -> FingerProblem:
        """Rows of the contacts and of every candidate; ``centroids`` ``(N, 2)`` mm,
        ``length`` the torque scale; ``hulls`` the bodies' convex hull vertices (mm), for
        the point play (:meth:`point_play`); ``round_bodies`` those held up to rotation."""
        n_cols = 3 * len(centroids)
        internal = contact_rows(contacts, centroids, length)
        turns = np.zeros((2 * len(round_bodies), n_cols))
        for k, b in enumerate(round_bodies):
            turns[2 * k, 3 * b + 2], turns[2 * k + 1, 3 * b + 2] = 1.0, -1.0
        internal = np.vstack([internal, turns])
        if segments:
            bodies = np.repeat([s.body for s in segments], 2)
            points = np.vstack([np.array([s.p0, s.p1]) for s in segments])
            normals = np.repeat(np.array([s.normal for s in segments]), 2, axis=0)
            ends = finger_rows(bodies, points, normals, centroids, length)
            ends = ends.reshape(len(segments), 2, n_cols)
            end_bodies = bodies.reshape(-1, 2)
        else:
            ends, end_bodies = np.zeros((0, 2, n_cols)), np.zeros((0, 2), dtype=int)
        if notches:
            pairs = np.array([n.ends for n in notches])  # (J, 2, [stretch, end])
            ends = np.concatenate([ends, ends[pairs[..., 0], pairs[..., 1]]])
            end_bodies = np.concatenate([end_bodies, end_bodies[pairs[..., 0], pairs[..., 1]]])
        gaps = np.concatenate([*(c.gaps for c in contacts), np.zeros(len(turns))])
        centroids = np.asarray(centroids, dtype=float)
        return cls(internal, segments, notches, ends, end_bodies, components, centroids,
                   length, contacts, gaps, _extremes(hulls, centroids), tuple(round_bodies))

    @property
    def n_bodies(self) -> int:
        return self.internal.shape[1] // 3

    def is_notch(self, k: int) -> bool:
        return k >= len(self.segments)

    def rows(self, picks: tuple[tuple[int, float], ...]) -> np.ndarray:
        """Rows of fingers ``(candidate index, u)``: one per finger on a stretch (W is
        linear along it), two per notch pin (``u`` unused)."""
        out = [self.ends[k] if self.is_notch(k) else
               ((1.0 - u) * self.ends[k, 0] + u * self.ends[k, 1])[None] for k, u in picks]
        return np.vstack(out) if out else np.zeros((0, self.internal.shape[1]))

    def matrix(self, picks: tuple[tuple[int, float], ...]) -> np.ndarray:
        """The whole-set matrix: inter-object rows, then finger rows."""
        return np.vstack([self.internal, self.rows(picks)])

    def touches(self, picks: tuple[tuple[int, float], ...]
                ) -> list[tuple[int, Segment, float]]:
        """``(pick index, stretch, u)`` of every contact of the picks: a notch pin's two
        are the ends of two stretches."""
        out = []
        for i, (k, u) in enumerate(picks):
            if self.is_notch(k):
                out += [(i, self.segments[j], float(end))
                        for j, end in self.notches[k - len(self.segments)].ends]
            else:
                out.append((i, self.segments[k], u))
        return out

    def slip_margins(self, picks: tuple[tuple[int, float], ...], *, clearance: float
                     ) -> tuple[np.ndarray, np.ndarray]:
        """How far every contact keeps its place when the parts shift within the play that
        ``clearance`` leaves (grasp-math.md, "Play"), mm: for each pin contact, its
        distance to the nearer end of its edge minus the largest slide of the part toward
        that end; for each inter-object contact, its :attr:`Contact.room` either way minus
        the largest slide of ``a`` along ``b`` that way (:func:`sgmo.quality.slides`).
        Also the index of each margin's pick, ``-1`` for an inter-object contact.

        A contact at or below 0 can slip off a corner, or two parts off each other, a
        change of contact that the first-order test cannot see; a notch pin, tangent to
        two edges near their common corner, and two parts touching along a short overlap,
        are the cases that need it.
        """
        margins, owners, _ = self.excess(picks, clearance=clearance, corner=0.0,
                                         max_play=math.inf)
        return margins, owners

    def least_slip(self, picks: tuple[tuple[int, float], ...], *, clearance: float) -> float:
        """The least of :meth:`slip_margins` (mm; ``inf`` with no contact to slip)."""
        return self.least_excess(picks, clearance=clearance, corner=0.0, max_play=math.inf)

    def least_excess(self, picks: tuple[tuple[int, float], ...], *, clearance: float,
                     corner: float, max_play: float) -> float:
        """The least of :meth:`excess` (mm; ``inf`` with no limit)."""
        margins, _, _ = self.excess(picks, clearance=clearance, corner=corner,
                                    max_play=max_play)
        return float(margins.min()) if len(margins) else math.inf

    def excess(self, picks: tuple[tuple[int, float], ...], *, clearance: float,
               corner: float, max_play: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """How far every limit is kept within the play, mm, with the owners and query rows
        of :meth:`limits`. The picks meet every limit where all are above 0."""
        rooms, owners, queries = self.limits(picks, corner=corner, max_play=max_play)
        if not len(rooms):
            return rooms, owners, queries
        slide = slides(self.internal, self.rows(picks), queries, clearance=clearance,
                       gaps=self.gaps)
        return kept(rooms, slide), owners, queries

    def limits(self, picks: tuple[tuple[int, float], ...], *, corner: float,
               max_play: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The rooms (mm), owners and query rows of :meth:`excess`: a limit is kept where
        its room exceeds the largest ``query . t`` over the play. Each slip margin's
        (:meth:`slip_queries`) room less ``corner``; where ``max_play`` is finite,
        ``max_play`` for each point play query (scaled by
        :data:`~sgmo.quality.PLAY_COS`, so that meeting it bounds the true farthest
        motion), owner ``-2``. The pins' own limits (owner >= 0) come first; the rest
        (the parts' contacts, the points) are the same for every choice of pins."""
        rooms, owners, queries = self.slip_queries(picks)
        rooms = rooms - corner
        if math.isfinite(max_play) and self.extremes.shape[1]:
            point = self.point_queries()
            rooms = np.concatenate([rooms, np.full(len(point), max_play * PLAY_COS)])
            owners = np.concatenate([owners, np.full(len(point), -2)])
            queries = np.vstack([queries, point])
        return rooms, owners, queries

    def point_queries(self) -> np.ndarray:
        """``(N * D * 2, 3N)`` rows whose product with a twist is the motion of each
        body's extreme hull points along each play direction (:attr:`extremes`);
        read-only, made once (every trial of the tightening asks for them)."""
        return self._point_queries

    @cached_property
    def _point_queries(self) -> np.ndarray:
        n, d = self.extremes.shape[:2]
        if not d:
            return _frozen(np.zeros((0, self.internal.shape[1])))
        units = np.column_stack([np.cos(PLAY_DIRECTIONS), np.sin(PLAY_DIRECTIONS)])
        return _frozen(finger_rows(np.repeat(np.arange(n), 2 * d),
                                   self.extremes.reshape(-1, 2),
                                   np.tile(np.repeat(units, 2, axis=0), (n, 1)),
                                   self.centroids, self.length))

    def point_play(self, picks: tuple[tuple[int, float], ...], *, clearance: float
                   ) -> np.ndarray:
        """``(N,)`` how far any point of each body can move within the play, mm: an upper
        bound, at most 8 % above the truth (:data:`~sgmo.quality.PLAY_COS`); ``inf``
        where unbounded, ``nan`` where the hulls were not given."""
        return point_play_of(self.point_slides(picks, clearance=clearance))

    def point_slides(self, picks: tuple[tuple[int, float], ...], *, clearance: float
                     ) -> np.ndarray:
        """``(N, 2D)`` the largest value within the play of each body's point queries
        (:meth:`point_queries`, mm; ``(N, 0)`` where the hulls were not given)."""
        n, d = self.extremes.shape[:2]
        if not d:
            return np.zeros((n, 0))
        slide = slides(self.internal, self.rows(picks), self.point_queries(),
                       clearance=clearance, gaps=self.gaps)
        return slide.reshape(n, 2 * d)

    def slip_queries(self, picks: tuple[tuple[int, float], ...]
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The rooms (mm), owners and query rows of :meth:`slip_margins`: a margin is its
        room less the largest ``query . t`` over the play."""
        own = [self._pin_slips(pick) for pick in picks]
        part_rooms, part_queries = self._part_slips
        return (np.concatenate([*(rooms for rooms, _ in own), part_rooms]),
                np.concatenate([*(np.full(len(rooms), i) for i, (rooms, _) in enumerate(own)),
                                np.full(len(part_rooms), -1)]).astype(int),
                np.vstack([*(queries for _, queries in own), part_queries]))

    def _pin_slips(self, pick: tuple[int, float]) -> tuple[np.ndarray, np.ndarray]:
        """The rooms and queries of one pin's contacts in :meth:`slip_queries`, made once
        per pin (the tightening asks for the same pins' thousands of times)."""
        cache = self._pin_slip_cache
        if pick not in cache:
            # the part's point at the contact moving away from ``toward`` brings the end in
            bodies, points, directions, rooms = [], [], [], []
            for _, seg, u in self.touches((pick,)):
                toward, gap = seg.to_end(u)
                bodies.append(seg.body)
                points.append(seg.at(u)[1])
                directions.append(-toward)
                rooms.append(gap)
            cache[pick] = (_frozen(np.array(rooms, dtype=float)),
                           _frozen(self._velocities(bodies, points, directions)))
        return cache[pick]

    @cached_property
    def _pin_slip_cache(self) -> dict:
        return {}

    @cached_property
    def _part_slips(self) -> tuple[np.ndarray, np.ndarray]:
        """The rooms and queries of the parts' own contacts in :meth:`slip_queries`, the
        same for every choice of pins: a's point relative to b's, along b's edge,
        forward and back."""
        sliding = [c for c in self.contacts if np.isfinite(c.room).all()]
        if not sliding:
            return _frozen(np.zeros(0)), _frozen(np.zeros((0, self.internal.shape[1])))
        rooms = np.array([r for c in sliding for r in c.room], dtype=float)
        mid = [c.points.mean(axis=0) for c in sliding]
        along = [c.tangent for c in sliding]
        forward = (self._velocities([c.a for c in sliding], mid, along)
                   - self._velocities([c.b for c in sliding], mid, along))
        return _frozen(rooms), _frozen(np.stack([forward, -forward], axis=1)
                                       .reshape(-1, forward.shape[1]))

    def _velocities(self, bodies: list[int], points: list, directions: list) -> np.ndarray:
        """Rows whose product with a twist is the velocity of each body's material point
        at ``points`` along the unit ``directions``: the finger rows of those points."""
        if not bodies:
            return np.zeros((0, self.internal.shape[1]))
        return finger_rows(np.asarray(bodies), np.asarray(points), np.asarray(directions),
                           self.centroids, self.length)

    def least_fingers(self) -> int:
        """The counting bound of the whole set, in fingers: no choice has fewer."""
        return self.finger_floor(self.counting_bound(list(range(self.n_bodies))))

    def counting_bound(self, bodies: list[int]) -> int:
        """:func:`counting_bound` of ``bodies``; a round part alone needs 3 rows, not 4
        (its rotation is no freedom: only its two translations are left for the pins).
        Found once for each choice of bodies: the whole set's is asked three times an
        evaluation (the rejection before the MILP, its floor and its rows)."""
        key = tuple(bodies)
        if key not in self._bounds:
            floor = 3 if len(bodies) == 1 and bodies[0] in self.round_bodies else 4
            self._bounds[key] = counting_bound(self.internal, bodies, floor=floor)
        return self._bounds[key]

    @cached_property
    def _bounds(self) -> dict[tuple[int, ...], int]:
        return {}

    def finger_floor(self, rows: int) -> int:
        """The fewest fingers that can give ``rows`` rows: a notch pin gives two."""
        return max(-(-rows // 2), rows - len(self.notches))


def _frozen(a: np.ndarray) -> np.ndarray:
    """``a`` made read-only: a cached array that no caller may change."""
    a.setflags(write=False)
    return a


def kept(rooms: np.ndarray, slide: np.ndarray) -> np.ndarray:
    """Margins ``rooms - slide``; an endless room (a point on a curve: no corner to slip
    off) is kept whatever the slide, even an unbounded one."""
    with np.errstate(invalid="ignore"):
        return np.where(np.isposinf(rooms), np.inf, rooms - slide)


def point_play_of(point_slides: np.ndarray) -> np.ndarray:
    """:meth:`FingerProblem.point_play` from :meth:`FingerProblem.point_slides`."""
    if not point_slides.shape[1]:
        return np.full(len(point_slides), np.nan)
    return point_slides.max(axis=1) / PLAY_COS


def _extremes(hulls: list[np.ndarray] | None, centroids: np.ndarray) -> np.ndarray:
    """:attr:`FingerProblem.extremes` of the hulls (``(N, 0, 2, 2)`` without them)."""
    if hulls is None:
        return np.zeros((len(centroids), 0, 2, 2))
    units = np.column_stack([np.cos(PLAY_DIRECTIONS), np.sin(PLAY_DIRECTIONS)])
    out = np.zeros((len(hulls), len(units), 2, 2))
    for b, (hull, c) in enumerate(zip(hulls, centroids, strict=True)):
        lever = cross2((hull - c)[None, :, :], units[:, None, :])  # (D, V)
        out[b, :, 0] = hull[lever.argmax(axis=1)]
        out[b, :, 1] = hull[lever.argmin(axis=1)]
    return out


def counting_bound(internal: np.ndarray, bodies: list[int], *, floor: int = 4) -> int:
    """``max(floor, 3n - rank, 3n + 1 - rows)`` for the bodies' own rows (grasp-math.md,
    "Lower bound"): finger rows that any placement needs, whatever the candidates (as many
    fingers without notch pins; see :meth:`FingerProblem.finger_floor`). ``floor``: 4, the
    rows that hold the bodies as one rigid body in the plane."""
    cols = np.concatenate([np.arange(3 * b, 3 * b + 3) for b in bodies])
    rest = np.setdiff1d(np.arange(internal.shape[1]), cols)
    own = internal[np.all(internal[:, rest] == 0, axis=1)][:, cols] if len(internal) else \
        np.zeros((0, len(cols)))
    n = 3 * len(bodies)
    return max(floor, n - matrix_rank(own), n + 1 - distinct_rows(own))


def own_rows(internal: np.ndarray, body: int) -> np.ndarray:
    """Distinct rows of inter-object contacts on ``body``, restricted to its 3 columns:
    what its neighbours, held fixed, do to it."""
    block = internal[:, 3 * body:3 * body + 3]
    block = block[np.abs(block).sum(axis=1) > 0]
    return np.unique(block, axis=0) if len(block) else np.zeros((0, 3))
