"""Where a finger can go: the stretches of each edge at which a real pin fits.

A pin of radius ``r`` printed ``c`` (clearance) away from an edge has its centre at
``p - (r + c) n`` for contact point ``p`` and inward normal ``n``. The contact is valid where
that centre keeps at least ``r + c`` from every part (its own included, so a pin never
cuts into a reflex corner), outside every part, and ``p`` keeps ``end_margin`` from the
edge's ends. Stretches of an edge that touch another part are excluded by the same test.
All computations are exact in floating point: no buffered polygons, no sampling.

Where a stretch ends because its pin came within reach of another edge, and that edge's
stretch ends at the same pin centre, the pin sits in a notch tangent to both edges: one
pin, two contacts (:class:`Notch`). Point fingers have no notches.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely

from .geometry import Polygon, cross2
from .tolerance import ANGLE_TOL, Tolerances

__all__ = ["Notch", "Segment", "curve_pins", "notch_pins", "pin_segments"]

#: A vertex turning by less than this (rad, 12 degrees) between two short chords lies on
#: a smooth run: a sampled curve (CAD chords at 0.01 mm turn 3.6 degrees a vertex on a
#: 5 mm radius, 11.5 on 2 mm) rather than a designed corner.
SMOOTH_TURN = 0.21

#: Points on a curve are this many pin reaches apart along it (a 24 mm disc: 14 points):
#: finer costs the MILP a column each and gains a position a few mm away.
_CURVE_SPACING = 2.0


@dataclass(frozen=True, eq=False)
class Segment:
    """A stretch ``[s0, s1]`` of edge ``edge`` of body ``body`` where a pin fits.

    ``s`` is the edge parameter (0 at vertex ``edge``, 1 at vertex ``edge + 1``);
    ``p0``, ``p1`` (mm) are the stretch's ends and ``normal`` the edge's unit inward normal.
    A stretch with ``s0 == s1`` is a single point on a smooth run of the outline (a
    chord of a sampled curve, :func:`curve_pins`): its normal is the curve's there, and it
    has no corner to slip off.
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

    def to_end(self, u: float) -> tuple[np.ndarray, float]:
        """At fraction ``u``: the unit direction along the edge toward its nearer end, and
        the distance (mm) to that end."""
        if self.s1 == self.s0:
            return np.array([self.normal[1], -self.normal[0]]), np.inf
        s, _ = self.at(u)
        along = (self.p1 - self.p0) / (self.s1 - self.s0)  # the whole edge, vertex to vertex
        length = float(np.linalg.norm(along))
        if s < 0.5:
            return -along / length, s * length
        return along / length, (1.0 - s) * length


@dataclass(frozen=True, eq=False)
class Notch:
    """A pin tangent to two edges at once: the end ``ends[0][1]`` (0: ``p0``, 1: ``p1``) of
    stretch ``ends[0][0]`` and that of stretch ``ends[1][0]`` put its centre at the same
    point. The pin cannot slide (either way it would cut into one of the edges) and pushes
    on both: one finger, two rows, on one body or on two.

    ``centre`` (mm) is the pin's centre, the mean of the two ends' centres.
    """

    ends: tuple[tuple[int, int], tuple[int, int]]
    centre: np.ndarray


def notch_pins(segments: list[Segment], *, reach: float, tol: Tolerances) -> list[Notch]:
    """Every pair of stretch ends of different edges whose pins share a centre.

    A stretch stops where its pin comes within ``reach - tol.distance`` of another edge, so
    the two ends of one notch miss by up to ``tol.distance / sin(angle of the notch)``:
    :attr:`Tolerances.notch` accepts notches down to about one degree. Parallel edges (a
    slot exactly one pin wide) give no notch.

    Returns
    -------
    list of Notch, in order of the first stretch end; none when ``reach`` is 0.
    """
    if reach <= 0 or len(segments) < 2:
        return []
    normals = np.repeat(np.array([s.normal for s in segments]), 2, axis=0)
    points = np.vstack([np.array([s.p0, s.p1]) for s in segments])
    centres = points - reach * normals
    body = np.repeat([s.body for s in segments], 2)
    edge = np.repeat([s.edge for s in segments], 2)
    d = np.linalg.norm(centres[:, None, :] - centres[None, :, :], axis=2)
    apart = np.abs(cross2(normals[:, None, :], normals[None, :, :])) > np.sin(ANGLE_TOL)
    other = (body[:, None] != body[None, :]) | (edge[:, None] != edge[None, :])
    close = (d <= tol.notch) & other & apart
    out = []
    for i, j in zip(*np.nonzero(np.triu(close, 1)), strict=True):
        out.append(Notch(((int(i // 2), int(i % 2)), (int(j // 2), int(j % 2))),
                         0.5 * (centres[i] + centres[j])))
    return out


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
    normals = np.vstack([p.inward_normals for p in polygons])
    owner = np.concatenate([np.full(len(p), b) for b, p in enumerate(polygons)])
    index = np.concatenate([np.arange(len(p)) for p in polygons])
    c0, c1 = starts - reach * normals, ends - reach * normals
    lo, hi = _near_intervals(c0, c1, starts, ends, max(reach - tol.distance, tol.distance))
    np.fill_diagonal(hi, -np.inf)  # an edge never blocks its own pin
    lengths = np.linalg.norm(ends - starts, axis=1)
    union = shapely.union_all([p.shape for p in polygons]) if reach > 0 else None
    out = []
    for e in range(len(starts)):
        margin = end_margin / lengths[e]
        keep = hi[e] > lo[e]
        for s0, s1 in _complement(list(zip(lo[e, keep], hi[e, keep], strict=True)),
                                  margin, 1.0 - margin):
            if (s1 - s0) * lengths[e] <= tol.distance:
                continue
            # no boundary comes within reach inside the stretch, so one point tells
            # whether the whole pin line lies inside a part (a neighbour flush on this edge)
            mid = c0[e] + 0.5 * (s0 + s1) * (c1[e] - c0[e])
            if union is not None and shapely.contains_xy(union, mid[0], mid[1]):
                continue
            d = ends[e] - starts[e]
            out.append(Segment(int(owner[e]), int(index[e]), float(s0), float(s1),
                               starts[e] + s0 * d, starts[e] + s1 * d, normals[e]))
    return out


def curve_pins(polygons: list[Polygon], *, reach: float, end_margin: float, tol: Tolerances
               ) -> list[Segment]:
    """Points on the smooth runs of every outline where a pin fits, though no edge there is
    long enough for a stretch (:func:`pin_segments`): the middle of each chord shorter
    than ``2 * end_margin`` whose neighbours are short too (three chords at least: a
    sampled curve, not one bevel) and whose both ends turn less than :data:`SMOOTH_TURN`,
    :data:`_CURVE_SPACING` reaches apart along the run. The pin there touches the chord at
    its middle, which is within the chord error of the true curve, with the curve's
    normal; its centre must keep ``reach`` (less the fit tolerance) from every outline and
    lie outside every part.

    Returns
    -------
    list of Segment, each a single point (``s0 == s1 == 0.5``), body then edge order.
    """
    if reach <= 0:
        return []
    shapes = [p.shape for p in polygons]
    union = shapely.union_all(shapes)
    rings = shapely.boundary(np.array(shapes, dtype=object))
    out = []
    for b, poly in enumerate(polygons):
        turn = np.pi - poly.interior_angles
        smooth = np.abs(turn) < SMOOTH_TURN
        short = poly.edge_lengths < 2.0 * end_margin
        last = -np.inf
        run = 0.0
        for e in range(len(poly)):
            run += float(poly.edge_lengths[e])
            n = len(poly)
            if not (short[e] and short[e - 1] and short[(e + 1) % n] and smooth[e]
                    and smooth[(e + 1) % n]):
                continue
            if run - last < _CURVE_SPACING * reach:
                continue
            a, c = poly.edge(e)
            mid = 0.5 * (a + c)
            centre = mid - reach * poly.inward_normals[e]
            if shapely.contains_xy(union, centre[0], centre[1]) or float(
                    shapely.distance(rings, shapely.Point(centre)).min()) < reach - tol.fit:
                continue
            last = run
            out.append(Segment(b, e, 0.5, 0.5, mid, mid, poly.inward_normals[e]))
    return out


def _near_intervals(c0: np.ndarray, c1: np.ndarray, g0: np.ndarray, g1: np.ndarray,
                    radius: float) -> tuple[np.ndarray, np.ndarray]:
    """``(E, G)`` open intervals ``(lo, hi)`` of ``s`` in [0, 1] at which
    ``c0[e] + s (c1[e] - c0[e])`` is closer than ``radius`` to segment ``g0[g] g1[g]``
    (empty where ``lo >= hi``). The set within ``radius`` of a segment is a stadium,
    convex: a line meets it in one interval, the hull of its meetings with the stadium's
    two disks and its rectangle."""
    c0, d = c0[:, None, :], (c1 - c0)[:, None, :]
    intervals = [_disk_interval(c0, d, g0[None], radius), _disk_interval(c0, d, g1[None], radius)]
    g = g1 - g0
    glen = np.linalg.norm(g, axis=1)
    u = (g / glen[:, None])[None]
    rel = c0 - g0[None]
    along = _linear_interval((rel * u).sum(-1), (d * u).sum(-1), 0.0, glen[None])
    across = _linear_interval(cross2(u, rel), cross2(u, d), -radius, radius)
    intervals.append((np.maximum(along[0], across[0]), np.minimum(along[1], across[1])))
    lo = np.stack([iv[0] for iv in intervals])
    hi = np.stack([iv[1] for iv in intervals])
    valid = hi > lo
    lo = np.where(valid, lo, np.inf).min(axis=0)
    hi = np.where(valid, hi, -np.inf).max(axis=0)
    return np.maximum(lo, 0.0), np.minimum(hi, 1.0)


def _disk_interval(c0: np.ndarray, d: np.ndarray, centres: np.ndarray, radius: float
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Open interval of ``s`` with ``|c0 + s d - centre| < radius`` (empty: lo >= hi)."""
    rel = c0 - centres
    a = (d * d).sum(-1)
    b = 2.0 * (rel * d).sum(-1)
    c = (rel * rel).sum(-1) - radius**2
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
