"""Where a finger can go: the stretches of each edge at which a real pin fits.

A pin of radius ``r`` printed ``c`` (clearance) away from an edge has its centre at
``p - (r + c) n`` for contact point ``p`` and inward normal ``n``. The contact is valid where
that centre keeps at least ``r + c`` from every part (its own included, so a pin never
cuts into a reflex corner), outside every part, and ``p`` keeps ``end_margin`` from the
edge's ends. Stretches of an edge that touch another part are excluded by the same test.
All computations are exact in floating point: no buffered polygons, no sampling.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import LineString

from .geometry import Polygon, cross2
from .tolerance import Tolerances

__all__ = ["Segment", "pin_segments"]


@dataclass(frozen=True, eq=False)
class Segment:
    """A stretch ``[s0, s1]`` of edge ``edge`` of body ``body`` where a pin fits.

    ``s`` is the edge parameter (0 at vertex ``edge``, 1 at vertex ``edge + 1``);
    ``p0``, ``p1`` (mm) are the stretch's ends and ``normal`` the edge's unit inward normal.
    """

    body: int
    edge: int
    s0: float
    s1: float
    p0: np.ndarray
    p1: np.ndarray
    normal: np.ndarray

    def at(self, u: float) -> tuple[float, np.ndarray]:
        """Edge parameter and point at fraction ``u`` in [0, 1] of this stretch."""
        return self.s0 + u * (self.s1 - self.s0), self.p0 + u * (self.p1 - self.p0)

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.p1 - self.p0))


def pin_segments(polygons: list[Polygon], *, reach: float, end_margin: float,
                 tol: Tolerances) -> list[Segment]:
    """Every stretch of every edge where a pin fits.

    Parameters
    ----------
    polygons : list of Polygon
        Placed parts, mm.
    reach : float, mm
        Pin radius plus clearance; 0 for point fingers.
    end_margin : float, mm
        Least distance of a contact point from its edge's ends.
    tol : Tolerances

    Returns
    -------
    list of Segment, in body then edge order; stretches shorter than ``tol.distance`` dropped.
    """
    starts = np.vstack([p.vertices for p in polygons])
    ends = np.vstack([np.roll(p.vertices, -1, axis=0) for p in polygons])
    offsets = np.cumsum([0] + [len(p) for p in polygons])
    union = shapely.union_all([p.shape for p in polygons]) if reach > 0 else None
    limit = max(reach - tol.distance, tol.distance)
    out = []
    for body, poly in enumerate(polygons):
        for k in range(len(poly)):
            length = float(poly.edge_lengths[k])
            lo, hi = end_margin / length, 1.0 - end_margin / length
            if (hi - lo) * length <= tol.distance:
                continue
            e1, e2 = poly.edge(k)
            n = poly.inward_normals[k]
            c0, c1 = e1 - reach * n, e2 - reach * n
            others = np.ones(len(starts), dtype=bool)
            others[offsets[body] + k] = False
            blocked = _near_intervals(c0, c1, starts[others], ends[others], limit)
            if union is not None:
                blocked += _inside_intervals(c0, c1, union)
            for s0, s1 in _complement(blocked, lo, hi):
                if (s1 - s0) * length > tol.distance:
                    out.append(Segment(body, k, s0, s1, e1 + s0 * (e2 - e1),
                                       e1 + s1 * (e2 - e1), n))
    return out


def _near_intervals(c0: np.ndarray, c1: np.ndarray, g0: np.ndarray, g1: np.ndarray,
                    radius: float) -> list[tuple[float, float]]:
    """Parameters ``s`` in [0, 1] at which ``c0 + s (c1 - c0)`` is closer than ``radius`` to
    segment ``g0 g1`` (vectorised over segments). The set within ``radius`` of a segment is
    a stadium, convex: a line meets it in one interval, the hull of its meetings with the
    stadium's two disks and its rectangle."""
    d = c1 - c0
    intervals = [_disk_interval(c0, d, g0, radius), _disk_interval(c0, d, g1, radius)]
    g = g1 - g0
    glen = np.linalg.norm(g, axis=1)
    u = g / glen[:, None]
    rel = c0 - g0
    rel = np.broadcast_to(rel, g.shape)
    along = _linear_interval(np.einsum("ij,ij->i", rel, u), u @ d, 0.0, glen)
    across = _linear_interval(cross2(u, rel), cross2(u, d[None]), -radius, radius)
    intervals.append((np.maximum(along[0], across[0]), np.minimum(along[1], across[1])))
    lo = np.stack([iv[0] for iv in intervals])
    hi = np.stack([iv[1] for iv in intervals])
    valid = hi > lo
    lo = np.where(valid, lo, np.inf).min(axis=0)
    hi = np.where(valid, hi, -np.inf).max(axis=0)
    lo, hi = np.maximum(lo, 0.0), np.minimum(hi, 1.0)
    keep = hi > lo
    return list(zip(lo[keep].tolist(), hi[keep].tolist(), strict=True))


def _disk_interval(c0: np.ndarray, d: np.ndarray, centres: np.ndarray, radius: float
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Open interval of ``s`` with ``|c0 + s d - centre| < radius`` (empty: lo >= hi)."""
    rel = c0 - centres
    a = float(d @ d)
    b = 2.0 * rel @ d
    c = np.einsum("ij,ij->i", rel, rel) - radius**2
    disc = b * b - 4.0 * a * c
    root = np.sqrt(np.maximum(disc, 0.0))
    lo = np.where(disc > 0, (-b - root) / (2.0 * a), 1.0)
    hi = np.where(disc > 0, (-b + root) / (2.0 * a), 0.0)
    return lo, hi


def _linear_interval(f0: np.ndarray, f1: np.ndarray, lo: float | np.ndarray,
                     hi: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Interval of ``s`` with ``lo < f0 + s f1 < hi`` (all s, or none, where f1 = 0)."""
    lo = np.broadcast_to(lo, f0.shape)
    hi = np.broadcast_to(hi, f0.shape)
    flat = f1 == 0.0
    safe = np.where(flat, 1.0, f1)
    a, b = (lo - f0) / safe, (hi - f0) / safe
    start, stop = np.minimum(a, b), np.maximum(a, b)
    inside = (f0 > lo) & (f0 < hi)
    start = np.where(flat, np.where(inside, -np.inf, 1.0), start)
    stop = np.where(flat, np.where(inside, np.inf, 0.0), stop)
    return start, stop


def _inside_intervals(c0: np.ndarray, c1: np.ndarray, union: shapely.Geometry
                      ) -> list[tuple[float, float]]:
    """Parameters at which the line ``c0 c1`` lies inside the parts' union."""
    line = LineString([c0, c1])
    inside = line.intersection(union)
    d = c1 - c0
    out = []
    for part in getattr(inside, "geoms", [inside]):
        coords = shapely.get_coordinates(part)
        if len(coords) >= 2:
            s = (coords - c0) @ d / float(d @ d)
            out.append((float(s.min()), float(s.max())))
    return out


def _complement(blocked: list[tuple[float, float]], lo: float, hi: float
                ) -> list[tuple[float, float]]:
    """``[lo, hi]`` minus the union of the ``blocked`` intervals."""
    free, cursor = [], lo
    for a, b in sorted(blocked):
        if a > cursor:
            free.append((cursor, min(a, hi)))
        cursor = max(cursor, b)
        if cursor >= hi:
            break
    if cursor < hi:
        free.append((cursor, hi))
    return [(a, b) for a, b in free if b > a]
