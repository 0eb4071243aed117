"""Planar polygons and rigid poses.

Conventions: vertices are ``(n, 2)`` float arrays in mm, counter-clockwise, with no repeated
or collinear consecutive vertices. Edge ``k`` runs from vertex ``k`` to vertex ``k + 1``
(cyclically). Inward normals point into the polygon. Angles are radians.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import shapely
from shapely.geometry import LinearRing
from shapely.geometry import Polygon as ShapelyPolygon

from .errors import InvalidPolygonError
from .tolerance import ANGLE_TOL, REL_DISTANCE_TOL

__all__ = ["ROUND_VERTICES", "Polygon", "Pose", "clean_vertices", "cross2", "rotation"]


#: Fewest vertices of an outline read as a circle (a hexadecagon turns 22.5 degrees a
#: vertex; fewer is a polygon a pin can hold by its edges).
ROUND_VERTICES = 16


def cross2(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """z of the cross product of 2-vectors (broadcasts over leading axes)."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def rotation(theta: float) -> np.ndarray:
    """The ``(2, 2)`` counter-clockwise rotation by ``theta`` radians."""
    c, s = np.cos(theta), np.sin(theta)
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
        return points @ rotation(self.theta).T + np.array([self.x, self.y])


def clean_vertices(points: np.ndarray, *, distance_tol: float, simple: bool = True
                   ) -> np.ndarray:
    """Drop repeated and collinear consecutive vertices and orient counter-clockwise.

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
    changed = True
    while changed and len(pts) >= 3:
        changed = False
        nxt = np.roll(pts, -1, axis=0)
        keep = np.linalg.norm(nxt - pts, axis=1) > distance_tol
        if not keep.all():
            pts, changed = pts[keep], True
            continue
        prv = np.roll(pts, 1, axis=0)
        nxt = np.roll(pts, -1, axis=0)
        base = np.linalg.norm(nxt - prv, axis=1)
        height = np.abs(cross2(pts - prv, nxt - prv)) / np.maximum(base, distance_tol)
        straight = (height <= distance_tol) & (np.einsum("ij,ij->i", pts - prv, nxt - pts) > 0)
        if straight.any():
            pts = np.delete(pts, int(np.flatnonzero(straight)[0]), axis=0)
            changed = True
    if len(pts) < 3:
        raise InvalidPolygonError("has fewer than 3 distinct, non-collinear vertices")
    if simple and not LinearRing(pts).is_simple:
        reason = shapely.is_valid_reason(ShapelyPolygon(pts))
        raise InvalidPolygonError(f"is self-intersecting ({reason})")
    area = 0.5 * float(np.sum(cross2(pts, np.roll(pts, -1, axis=0))))
    if abs(area) <= distance_tol * float(np.ptp(pts, axis=0).max()):
        raise InvalidPolygonError("has zero area")
    return pts if area > 0 else pts[::-1].copy()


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
        turn = np.arctan2(cross2(incoming, outgoing), np.einsum("ij,ij->i", incoming, outgoing))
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
