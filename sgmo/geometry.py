"""Planar polygons and rigid poses.

Conventions: vertices are ``(n, 2)`` float arrays in mm, counter-clockwise, with no repeated
or collinear consecutive vertices. Edge ``k`` runs from vertex ``k`` to vertex ``k + 1``
(cyclically). Inward normals point into the polygon. Angles are radians.

Arithmetic a plan depends on is done the same on every machine: elementwise numpy (each
operation rounded once, as IEEE 754 says) and the C library's functions of :mod:`math`,
never a BLAS product (``@``, ``dot``, the norm of a flat vector: the kernel, chosen by
the processor, fuses and orders its sums its own way) nor numpy's SIMD transcendentals
(``np.arctan2`` picks an AVX-512 version here that differs in the last bit in 8 % of
values). The last bits decide where the simplex goes, so how much work a search counts,
so which arrangement it keeps: with them the same set gave 12 pins on one processor and
13 on another. Use :func:`dot2`, :func:`norm2`, :func:`matvec`, :func:`atan2` and
:meth:`Pose.apply`.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import shapely
from shapely.geometry import LinearRing
from shapely.geometry import Polygon as ShapelyPolygon

from .errors import InvalidPolygonError
from .tolerance import ANGLE_TOL, REL_DISTANCE_TOL

__all__ = ["ROUND_VERTICES", "Polygon", "Pose", "apply_each", "atan2", "clean_vertices",
           "cross2", "crossing", "dot2", "matvec", "norm2", "rotation", "segment_distances"]


#: Fewest vertices of an outline read as a circle (a hexadecagon turns 22.5 degrees a
#: vertex; fewer is a polygon a pin can hold by its edges).
ROUND_VERTICES = 16


def cross2(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """z of the cross product of 2-vectors (broadcasts over leading axes)."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def dot2(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dot product of 2-vectors (broadcasts over leading axes), elementwise."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]


def matvec(a, x: np.ndarray) -> np.ndarray:
    """``a @ x`` for ``(..., m, k)`` matrices and a ``(k,)`` vector: products summed by
    numpy's own (pairwise) order, not a BLAS kernel's."""
    return (np.asarray(a, dtype=float) * np.asarray(x, dtype=float)).sum(axis=-1)


def norm2(v: np.ndarray) -> np.ndarray:
    """Length of 2-vectors (broadcasts over leading axes): a 0-d array for one vector."""
    return np.sqrt(dot2(v, v))


def atan2(y, x) -> np.ndarray:
    """Elementwise ``atan2(y, x)``, radians, by the C library (:func:`math.atan2`); a
    float array of the broadcast shape."""
    return np.asarray(_ATAN2(y, x), dtype=float)


_ATAN2 = np.frompyfunc(math.atan2, 2, 1)


def rotation(theta: float) -> np.ndarray:
    """The ``(2, 2)`` counter-clockwise rotation by ``theta`` radians."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


@dataclass(frozen=True)
class Pose:
    """A rigid planar motion: rotate by ``theta`` (rad) about the origin, then translate.

    ``placed = R(theta) @ p + (x, y)``, in mm.
    """

    x: float = 0.0
    y: float = 0.0
    theta: float = 0.0

    def apply(self, points: np.ndarray) -> np.ndarray:
        """Move ``(n, 2)`` points (mm) by this pose."""
        return _rigid(np.asarray(points, dtype=float), math.cos(self.theta),
                      math.sin(self.theta), self.x, self.y)


def apply_each(poses: list[Pose], points: np.ndarray) -> np.ndarray:
    """``(k, n, 2)``: the ``(n, 2)`` points (mm) moved by each of ``poses``, to the bit
    as :meth:`Pose.apply` moves them (the same arithmetic, on all at once)."""
    c, s, x, y = (np.array(v)[:, None] for v in zip(*(
        (math.cos(q.theta), math.sin(q.theta), q.x, q.y) for q in poses), strict=True))
    return _rigid(np.asarray(points, dtype=float)[None], c, s, x, y)


def _rigid(p: np.ndarray, c, s, x, y) -> np.ndarray:
    """``p`` (``(..., 2)``) turned by the angle of cosine ``c`` and sine ``s`` and moved
    by ``(x, y)``; ``c, s, x, y`` broadcast over ``p``'s leading axes."""
    return np.stack([c * p[..., 0] - s * p[..., 1] + x,
                     s * p[..., 0] + c * p[..., 1] + y], axis=-1)


def clean_vertices(points: np.ndarray, *, distance_tol: float, simple: bool = True
                   ) -> np.ndarray:
    """Drop repeated and collinear consecutive vertices and orient counter-clockwise.

    Every vertex dropped lies within ``distance_tol`` of the outline kept, however finely
    the ring was sampled (:func:`_straightened`); a repeat merged into the next vertex
    (:func:`_without_repeats`, rings sampled finer than ``distance_tol``) within twice it.
    A subnormal coordinate is 0.

    Parameters
    ----------
    points : (n, 2) float, mm
        A closed ring without the closing vertex, either orientation.
    distance_tol : float, mm
        Vertices closer than this merge; a vertex closer than this to the line through
        its neighbours is collinear.
    simple : bool
        Require a simple ring. The outline of a union may touch itself at a point where
        two parts meet vertex to vertex; such outlines pass ``simple=False``.

    Returns
    -------
    (m, 2) float array, counter-clockwise, ``m >= 3``.

    Raises
    ------
    InvalidPolygonError
        Fewer than three distinct non-collinear vertices, zero area or self-intersection.
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 3:
        raise InvalidPolygonError("needs at least 3 vertices [x, y]")
    if not np.all(np.isfinite(pts)):
        raise InvalidPolygonError("has a NaN or infinite coordinate")
    # a subnormal coordinate (under 2.2e-308 mm) is 0: GEOS's simplify did not return on
    # a quadrilateral with a corner at x = 1e-322, and no outline has a feature that small
    pts = np.where(np.abs(pts) < np.finfo(float).tiny, 0.0, pts)
    pts = _straightened(_without_repeats(pts, distance_tol), distance_tol)
    if len(pts) < 3:
        raise InvalidPolygonError("has fewer than 3 distinct, non-collinear vertices")
    if simple and not LinearRing(pts).is_simple:
        raise InvalidPolygonError(crossing(pts))
    area = 0.5 * float(np.sum(cross2(pts, np.roll(pts, -1, axis=0))))
    if abs(area) <= distance_tol * float(np.ptp(pts, axis=0).max()):
        raise InvalidPolygonError("has zero area")
    return pts if area > 0 else pts[::-1].copy()


def crossing(points: np.ndarray) -> str:
    """What is wrong with the ``(n, 2)`` ring ``points`` (mm) that is not simple, in words:
    "crosses itself at (x, y) mm", the point shapely's validity check names (GEOS's
    "Self-intersection[x y]", which no user should have to read)."""
    reason = shapely.is_valid_reason(ShapelyPolygon(points))
    found = re.search(r"\[(\S+) (\S+)\]", reason)
    if found is None:
        return f"crosses itself ({reason})"
    x, y = (float(v) for v in found.groups())
    return f"crosses itself at ({x:.6g}, {y:.6g}) mm"


def _without_repeats(pts: np.ndarray, tol: float) -> np.ndarray:
    """``(n, 2)`` ring ``pts`` less each vertex within ``tol`` (mm) of the next one kept,
    walking back from the last (whose next is the first, always kept): of a pair that
    close the later stays, as merging always kept it, and a run of vertices closer than
    ``tol`` apart (a curve sampled finer than that) keeps one every ``tol``, not none."""
    kept, (x, y) = [], pts[0]
    for k in range(len(pts) - 1, 0, -1):
        if math.hypot(pts[k, 0] - x, pts[k, 1] - y) > tol:
            kept.append(k)
            x, y = pts[k]
    return pts[[0, *reversed(kept)]]


def _straightened(pts: np.ndarray, tol: float) -> np.ndarray:
    """``(n, 2)`` ring ``pts`` with the vertices within ``tol`` (mm) of the chord that
    replaces them dropped, every dropped vertex within ``tol`` of the chord kept:
    Douglas-Peucker (shapely's topology-preserving simplify), then each vertex still
    within ``tol`` of its neighbours' line where the vertices that chord replaces all
    are. Dropping vertices one at a time against their current neighbours let the
    deviations add up: a 20 mm arc sampled at 0.1 mm chords came out as 3.3 mm chords,
    0.07 mm off it, and a circle of 20000 vertices as nothing at all."""
    if len(pts) < 3:  # the repeats merged into fewer than a ring: the caller says so
        return pts
    ring = shapely.simplify(LinearRing(pts), tol, preserve_topology=True)
    kept = np.asarray(ring.coords)[:-1]
    if len(kept) < 3:
        return kept
    at = _positions(kept, pts)
    # from the first vertex kept of those given, as the ring was given (GEOS may start it
    # elsewhere): the edges keep their order, and so do the plans made from them
    first = int(np.argmin(at))
    kept, at = np.roll(kept, -first, axis=0), np.roll(at, -first)
    while len(kept) >= 3 and (k := _first_straight(kept, at, pts, tol)) is not None:
        kept, at = np.delete(kept, k, axis=0), np.delete(at, k)
    # a vertex within tol of the next is a repeat (Douglas-Peucker keeps one where the
    # ring turns back on itself there)
    return kept[np.linalg.norm(np.roll(kept, -1, axis=0) - kept, axis=1) > tol]


def _positions(kept: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Index into ``pts`` of each of ``kept``, a subsequence of the ring ``pts`` (copies
    of its vertices, in its cyclic order from any start)."""
    n, at = len(pts), []
    j = int(np.flatnonzero((pts == kept[0]).all(axis=1))[0])
    for vertex in kept:
        while not (pts[j % n] == vertex).all():
            j += 1
        at.append(j % n)
    return np.asarray(at)


def _first_straight(kept: np.ndarray, at: np.ndarray, pts: np.ndarray, tol: float
                    ) -> int | None:
    """The first vertex of ``kept`` (at ``at`` in ``pts``) within ``tol`` of the line
    through its neighbours, ahead of the one before, whose chord keeps every vertex of
    ``pts`` it replaces within ``tol``; ``None`` where there is none."""
    prv, nxt = np.roll(kept, 1, axis=0), np.roll(kept, -1, axis=0)
    base = np.linalg.norm(nxt - prv, axis=1)
    height = np.abs(cross2(kept - prv, nxt - prv)) / np.maximum(base, tol)
    ahead = np.einsum("ij,ij->i", kept - prv, nxt - kept) > 0
    n, m = len(pts), len(kept)
    for k in np.flatnonzero((height <= tol) & ahead):
        first, last = at[k - 1], at[(k + 1) % m]
        span = pts[np.arange(first, last + (n if last <= first else 0)) % n]
        if segment_distances(span, prv[k], nxt[k]).max() <= tol:
            return int(k)
    return None


def segment_distances(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances (mm) of ``(k, 2)`` points from the segment ``a``-``b`` (``(2,)`` ends), or
    each from its own segment (``(k, 2)`` ends); a segment of no length is its point."""
    d = b - a
    length2 = np.einsum("...i,...i->...", d, d)
    t = np.clip(np.einsum("...i,...i->...", points - a, d)
                / np.where(length2 > 0, length2, 1.0), 0.0, 1.0)
    return np.linalg.norm(points - (a + t[..., None] * d), axis=-1)


@dataclass(frozen=True, eq=False)
class Polygon:
    """A simple polygon with counter-clockwise, cleaned vertices.

    Build it with :func:`clean_vertices` first; the constructor trusts its input.

    Attributes
    ----------
    vertices : (n, 2) float, mm, counter-clockwise
    """

    vertices: np.ndarray

    def __len__(self) -> int:
        return len(self.vertices)

    @cached_property
    def edge_vectors(self) -> np.ndarray:
        """``(n, 2)``: vertex ``k+1`` minus vertex ``k``."""
        return np.roll(self.vertices, -1, axis=0) - self.vertices

    @cached_property
    def edge_lengths(self) -> np.ndarray:
        """``(n,)`` edge lengths, mm."""
        return np.linalg.norm(self.edge_vectors, axis=1)

    @cached_property
    def inward_normals(self) -> np.ndarray:
        """``(n, 2)`` unit normals of the edges pointing into the polygon (left of a CCW edge)."""
        d = self.edge_vectors / self.edge_lengths[:, None]
        return np.column_stack([-d[:, 1], d[:, 0]])

    @cached_property
    def interior_angles(self) -> np.ndarray:
        """``(n,)`` interior angle at each vertex, radians in (0, 2*pi)."""
        incoming = np.roll(self.edge_vectors, 1, axis=0)
        outgoing = self.edge_vectors
        turn = atan2(cross2(incoming, outgoing), dot2(incoming, outgoing))
        return np.pi - turn

    @cached_property
    def reflex(self) -> np.ndarray:
        """``(n,)`` bool: the vertex is concave (interior angle above pi)."""
        return self.interior_angles > np.pi + ANGLE_TOL

    def symmetry_period(self, fit: float) -> int:
        """The smallest cyclic shift of the vertices that maps the polygon onto itself by a
        rotation (edge lengths equal within ``fit`` mm, angles within ``fit`` over the
        longest edge): vertices ``k`` and ``k + period`` are alike, so placements need try
        only the first ``period`` (a square: one, not four; a rounded square too).
        Cached per ``fit``: the arrangement asks for it at every placement."""
        cache = self._periods
        if fit not in cache:
            cache[fit] = self._period(fit)
        return cache[fit]

    @cached_property
    def _periods(self) -> dict[float, int]:
        return {}

    def _period(self, fit: float) -> int:
        n = len(self)
        lengths, angles = self.edge_lengths, self.interior_angles
        scale = float(lengths.max())
        atol = max(fit, REL_DISTANCE_TOL * scale)
        for shift in range(1, n):
            if n % shift == 0 and np.allclose(np.roll(lengths, shift), lengths,
                                              atol=atol, rtol=0) and np.allclose(
                    np.roll(angles, shift), angles, atol=max(atol / scale, ANGLE_TOL), rtol=0):
                return shift
        return n

    def is_round(self, fit: float) -> bool:
        """The outline is a circle within ``fit`` mm (at least :data:`ROUND_VERTICES`
        vertices, all that close to one circle about the centroid): the part's rotation
        about its centre moves none of its material."""
        if len(self) < ROUND_VERTICES:
            return False
        r = np.linalg.norm(self.vertices - self.centroid, axis=1)
        return float(r.max() - r.min()) <= 2.0 * fit

    @cached_property
    def area(self) -> float:
        """Area, mm^2 (positive)."""
        return 0.5 * float(np.sum(cross2(self.vertices, np.roll(self.vertices, -1, axis=0))))

    @cached_property
    def centroid(self) -> np.ndarray:
        """``(2,)`` area centroid, mm."""
        v, w = self.vertices, np.roll(self.vertices, -1, axis=0)
        c = cross2(v, w)
        return ((v + w) * c[:, None]).sum(axis=0) / (6.0 * self.area)

    @cached_property
    def shape(self) -> ShapelyPolygon:
        """The polygon as a shapely geometry."""
        return ShapelyPolygon(self.vertices)

    def moved(self, pose: Pose) -> Polygon:
        """This polygon moved rigidly by ``pose`` (orientation is preserved)."""
        return Polygon(pose.apply(self.vertices))

    def edge(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """End points of edge ``k``."""
        return self.vertices[k], self.vertices[(k + 1) % len(self)]
