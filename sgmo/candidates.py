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

Holes: a pin may stand inside a through-hole wide enough for it (a disk of ``reach`` fits
in it), touching the hole's edge and pushing the part outward from the hole's side: how
fixtures locate parts. A hole's ring is clockwise, so the left normal of its edges points
into the material, as the outline's does: one convention, ``normal`` into the part, and the
pin's centre at ``p - reach n`` inside the hole. A pin's centre inside a hole is walled off
from every other edge by that hole's ring (no part lies in another's hole: the arrangement
keeps outlines apart), so the ring's own edges are the only ones that can block it; the
"outside every part" test of a hole's pin uses the parts with their holes, that of an
outline's pin their outlines filled: a pin on one part's edge can stand a reach from a
neighbour's outline, the two flush or tangent, with its centre over the neighbour's hole
and its disc in the neighbour's wall. A hole too narrow for a pin gets none, and no pin
ever covers it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cache, cached_property, partial

import numpy as np
import shapely

from .geometry import Polygon, atan2, cross2, dot2, norm2
from .tolerance import ANGLE_TOL, RADIAL_NORMAL_TOL, Tolerances

__all__ = ["Notch", "Segment", "curve_pins", "notch_pins", "pin_segments", "round_centre",
           "turns_freely"]

#: Holes of each body, placed: per body a tuple of clockwise ``(k, 2)`` rings, mm.
Holes = list[tuple[np.ndarray, ...]]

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
    ``p0``, ``p1`` (mm) are the stretch's ends and ``normal`` the edge's unit normal into
    the part's material. A stretch with ``s0 == s1`` is a single point on a smooth run of
    the outline (a chord of a sampled curve, :func:`curve_pins`): its normal is the
    curve's there, and it has no corner to slip off. ``hole`` is ``None`` for an edge of
    the outline, else the index of the body's hole whose (clockwise) ring the edge is of.
    """

    body: int
    edge: int
    s0: float
    s1: float
    p0: np.ndarray
    p1: np.ndarray
    normal: np.ndarray
    hole: int | None = None

    @property
    def ring(self) -> int:
        """0 for the outline, ``k + 1`` for hole ``k``: an order and a key of rings."""
        return 0 if self.hole is None else self.hole + 1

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
        length = float(norm2(along))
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
    edge = np.repeat([(s.body, s.ring, s.edge) for s in segments], 2, axis=0)
    d = np.linalg.norm(centres[:, None, :] - centres[None, :, :], axis=2)
    apart = np.abs(cross2(normals[:, None, :], normals[None, :, :])) > np.sin(ANGLE_TOL)
    other = (edge[:, None, :] != edge[None, :, :]).any(axis=2)
    close = (d <= tol.notch) & other & apart
    out = []
    for i, j in zip(*np.nonzero(np.triu(close, 1)), strict=True):
        out.append(Notch(((int(i // 2), int(i % 2)), (int(j // 2), int(j % 2))),
                         0.5 * (centres[i] + centres[j])))
    return out


def pin_segments(polygons: list[Polygon], *, reach: float, end_margin: float,
                 tol: Tolerances, holes: Holes | None = None) -> list[Segment]:
    """Every stretch of every edge where a pin fits: of the outlines, and of the holes a
    pin fits in.

    Parameters
    ----------
    polygons : list of Polygon
        Placed parts, mm.
    reach : float, mm
        Pin radius plus clearance; 0 for point fingers.
    end_margin : float, mm
        Least distance of a contact point from its edge's ends.
    tol : Tolerances
    holes : list of tuples of (k, 2) arrays, optional
        The placed parts' holes (clockwise rings, mm), one tuple per part.

    Returns
    -------
    list of Segment, in body then edge order (a body's holes after the outlines of all);
    stretches shorter than ``tol.distance`` dropped.
    """
    rings = _outline_rings(polygons, holes, tol=tol)
    out = _stretches(rings, reach=reach, end_margin=end_margin, tol=tol,
                     union=_material(polygons, None) if reach > 0 else None)
    hole_rings = _hole_rings(holes, reach=reach, tol=tol)
    material = _material(polygons, holes) if hole_rings else None
    for ring in hole_rings:
        out += _stretches([ring], reach=reach, end_margin=end_margin, tol=tol, union=material)
    return out


def _outline_rings(polygons: list[Polygon], holes: Holes | None, *, tol: Tolerances
                   ) -> list[_Ring]:
    """The parts' outlines as rings; a round one (:meth:`Polygon.is_round`) whose turn the
    pins must stop (its holes off its centre: not :func:`turns_freely`) with its centre.
    A part held up to its turn (a disc, a washer) keeps its chords as they are: the
    turn's lever arms on them are not asked of any pin, and radial normals there only
    made its MILP degenerate (the CAD mix's disc: 1.5 times the planning)."""
    rings = holes if holes is not None else [()] * len(polygons)
    return [_Ring(b, None, p.vertices,
                  p.centroid if p.is_round(tol.fit) and not turns_freely(p, h, tol.fit)
                  else None)
            for b, (p, h) in enumerate(zip(polygons, rings, strict=True))]


@dataclass(frozen=True, eq=False)
class _Ring:
    """A closed ring of body ``body`` (``hole`` ``None``: its outline, counter-clockwise;
    else that hole, clockwise), with its edges: on either, the left normal points into
    the material. ``centre``: the centre (mm) of a ring that is a circle within the fit
    tolerance (a hole; an outline only where pins must stop the part's turn,
    :func:`_outline_rings`), else ``None``. A round ring's chords are no flats: a pin stands at a
    chord's middle and pushes through the centre (:func:`curve_pins`), never on a
    stretch beside it (:func:`pin_segments`), whose lever arm about the centre no
    clearance wider than the chord's sagitta leaves (a 48-gon of 20 mm turned a full
    circle between pins on its 2.6 mm chords, held to first order by those arms)."""

    body: int
    hole: int | None
    vertices: np.ndarray
    centre: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.vertices)

    @cached_property
    def ends(self) -> np.ndarray:
        return np.roll(self.vertices, -1, axis=0)

    @cached_property
    def lengths(self) -> np.ndarray:
        return np.linalg.norm(self.ends - self.vertices, axis=1)

    @cached_property
    def normals(self) -> np.ndarray:
        d = (self.ends - self.vertices) / self.lengths[:, None]
        return np.column_stack([-d[:, 1], d[:, 0]])

    def curve_normal(self, e: int) -> np.ndarray:
        """The normal of a pin at the middle of chord ``e`` on a smooth run: the chord's,
        or, on a round ring where the two agree to round-off
        (:data:`~sgmo.tolerance.RADIAL_NORMAL_TOL`), exactly along the line through its
        centre (into the material: away from a hole's centre, toward an outline's). Pins
        on a round ring then push through its centre to round-off (1e-16), not to the
        noise of its vertices (a mesh's float32 section, 1e-7 mm), which would make a
        hole's pins seem to stop the part's turn about the hole, which no pin there can
        (its margin 1e-6 passed the whole-set LP's 1e-7)."""
        chord = self.normals[e]
        if self.centre is None:
            return chord
        out = 0.5 * (self.vertices[e] + self.ends[e]) - self.centre
        radial = out / (norm2(out) if self.hole is not None else -norm2(out))
        return radial if norm2(radial - chord) <= RADIAL_NORMAL_TOL else chord

    @cached_property
    def turns(self) -> np.ndarray:
        """How far the ring turns at each vertex, radians in (-pi, pi)."""
        out = self.ends - self.vertices
        incoming = np.roll(out, 1, axis=0)
        return atan2(cross2(incoming, out), dot2(incoming, out))


def _material(polygons: list[Polygon], holes: Holes | None) -> shapely.Geometry:
    """The parts' material: their union with their holes open (``None``: the outlines
    filled, where a pin on an outline must not stand: it is in no part's hole, which only
    a pin on that hole's own ring may be, however wide the hole)."""
    return shapely.union_all(_shapes(polygons, holes))


def _shapes(polygons: list[Polygon], holes: Holes | None) -> list[shapely.Geometry]:
    if holes is None:
        return [p.shape for p in polygons]
    return [shapely.Polygon(p.vertices, list(h)) for p, h in zip(polygons, holes, strict=True)]


def _hole_rings(holes: Holes | None, *, reach: float, tol: Tolerances) -> list[_Ring]:
    """The holes in which a disk of radius ``reach`` (less the distance tolerance) fits."""
    if holes is None or reach <= 0:
        return []
    out = []
    for b, rings in enumerate(holes):
        for k, ring in enumerate(rings):
            if shapely.Polygon(ring).buffer(tol.distance - reach).is_empty:
                continue
            out.append(_Ring(b, k, ring, round_centre(ring, tol.fit)))
    return out


def turns_freely(outline: Polygon, holes: tuple[np.ndarray, ...], fit: float) -> bool:
    """The part's turn about its centre moves none of its material: its outline is a
    circle and so is every hole, about the same centre (a washer; an off-centre hole
    moves as it turns, and a pin in it can stop the turn)."""
    if not outline.is_round(fit):
        return False
    centres = [round_centre(ring, fit) for ring in holes]
    return all(c is not None and norm2(c - outline.centroid) <= 2 * fit
               for c in centres)


def round_centre(hole: np.ndarray, fit: float) -> np.ndarray | None:
    """The centre (mm) of a clockwise hole ring that is a circle within ``fit``
    (:meth:`Polygon.is_round`), else ``None``."""
    disc = Polygon(hole[::-1])  # the hole as a counter-clockwise polygon
    return disc.centroid if disc.is_round(fit) else None


def _stretches(rings: list[_Ring], *, reach: float, end_margin: float, tol: Tolerances,
               union: shapely.Geometry | None) -> list[Segment]:
    """The free stretches of the edges of ``rings``, each ring's pins blocked by the edges
    of all of them (:func:`pin_segments`)."""
    starts = np.vstack([r.vertices for r in rings])
    ends = np.vstack([r.ends for r in rings])
    normals = np.vstack([r.normals for r in rings])
    owner = np.concatenate([np.full(len(r), k) for k, r in enumerate(rings)])
    index = np.concatenate([np.arange(len(r)) for r in rings])
    c0, c1 = starts - reach * normals, ends - reach * normals
    lo, hi = _near_intervals(c0, c1, starts, ends, max(reach - tol.distance, tol.distance))
    np.fill_diagonal(hi, -np.inf)  # an edge never blocks its own pin
    lengths = np.linalg.norm(ends - starts, axis=1)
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
            ring = rings[owner[e]]
            if ring.centre is not None:
                continue  # a circle's chord: its pins are curve points
            out.append(Segment(ring.body, int(index[e]), float(s0), float(s1),
                               starts[e] + s0 * d, starts[e] + s1 * d, normals[e], ring.hole))
    return out


def curve_pins(polygons: list[Polygon], *, reach: float, end_margin: float, tol: Tolerances,
               holes: Holes | None = None) -> list[Segment]:
    """Points on the smooth runs of every outline, and of every hole a pin fits in, where
    a pin fits, though no edge there is long enough for a stretch (:func:`pin_segments`):
    the middle of each chord shorter than ``2 * end_margin`` whose neighbours are short
    too (three chords at least: a sampled curve, not one bevel) and whose both ends turn
    less than :data:`SMOOTH_TURN`, :data:`_CURVE_SPACING` reaches apart along the run. The
    pin there touches the chord at its middle, which is within the chord error of the true
    curve, with the curve's normal; its centre must keep ``reach`` (less the fit
    tolerance) from every outline and hole and lie outside every part's material.

    Returns
    -------
    list of Segment, each a single point (``s0 == s1 == 0.5``), body then edge order (the
    holes after the outlines).
    """
    if reach <= 0:
        return []
    rings = _outline_rings(polygons, holes, tol=tol)

    # each made where some ring has a smooth run only: most sets have none
    @cache
    def inside(outlines: bool) -> shapely.Geometry:
        # an outline's pin in no part's outline, a hole's in no part's material
        # (pin_segments)
        return _material(polygons, None if outlines else holes)

    @cache
    def boundaries() -> np.ndarray:
        return shapely.boundary(np.array(_shapes(polygons, holes), dtype=object))

    def free(centre: np.ndarray, *, outlines: bool) -> bool:
        return not shapely.contains_xy(inside(outlines), centre[0], centre[1]) and float(
            shapely.distance(boundaries(), shapely.Point(centre)).min()) >= reach - tol.fit

    out = []
    for ring in rings + _hole_rings(holes, reach=reach, tol=tol):
        for e in _curve_points(ring, reach=reach, end_margin=end_margin,
                               free=partial(free, outlines=ring.hole is None)):
            mid = 0.5 * (ring.vertices[e] + ring.ends[e])
            out.append(Segment(ring.body, e, 0.5, 0.5, mid, mid, ring.curve_normal(e),
                               ring.hole))
    return out


def _curve_points(ring: _Ring, *, reach: float, end_margin: float,
                  free: Callable[[np.ndarray], bool]) -> list[int]:
    """Edges of ``ring`` on smooth runs whose pin centre is ``free``, each
    :data:`_CURVE_SPACING` reaches along the run from the last (:func:`curve_pins`)."""
    # every chord of a round ring is on its one smooth run, however long
    smooth = (np.abs(ring.turns) < SMOOTH_TURN) | (ring.centre is not None)
    short = (ring.lengths < 2.0 * end_margin) | (ring.centre is not None)
    n = len(ring)
    out, last, run = [], -np.inf, 0.0
    for e in range(n):
        run += float(ring.lengths[e])
        if not (short[e] and short[e - 1] and short[(e + 1) % n] and smooth[e]
                and smooth[(e + 1) % n]):
            continue
        if run - last < _CURVE_SPACING * reach:
            continue
        mid = 0.5 * (ring.vertices[e] + ring.ends[e])
        if not free(mid - reach * ring.curve_normal(e)):
            continue
        last = run
        out.append(e)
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
