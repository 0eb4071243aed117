"""Planar helpers shared by the 2D readers: curve sampling, chain joining and nesting.

A reader turns each drawing element into :class:`Piece` objects, open polylines in mm with
one ``smooth`` flag per edge, and hands them to :func:`assemble`, which joins pieces whose
ends meet into closed rings, orients them and nests them even-odd into
:class:`~sgmo.inputs.outline.Outline` objects (exterior counter-clockwise, holes clockwise,
no closing vertex). A closed element is a piece whose last point equals its first.

Curves are sampled so that the true curve is nowhere farther than the chord error from
its chord. Two tolerances are kept apart: the chord error and the join tolerance are
physical (what the print can tell apart); :data:`REL_ROUNDOFF` is numerical (gaps below it
are not reported as healed), and so is :data:`~sgmo.tolerance.REL_DISTANCE_TOL` (an area
below it squared is zero).

Unusable geometry raises :class:`~sgmo.errors.InputError` with a one-line problem.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import shapely
from scipy.spatial import cKDTree
from shapely.geometry import LinearRing
from shapely.geometry import Polygon as ShapelyPolygon

from ..errors import InputError
from ..geometry import cross2, crossing, norm2, segment_distances
from ..tolerance import REL_DISTANCE_TOL
from .outline import Outline

__all__ = [
    "JOIN_TOL_MM",
    "REL_JOIN_TOL",
    "Piece",
    "arc_points",
    "arc_segments",
    "assemble",
    "check_chord_error",
    "common_circle",
    "ignored_note",
    "sample_curve",
]

#: Chain ends closer than this (mm) are one point. CAD exports round coordinates and
#: recompute arc ends from angles: to 1e-6 mm in most, but a drawing in inches written to
#: 4 decimals (0.0001 in) leaves ends up to 2.5e-3 mm apart. This is the planner's default
#: fit tolerance (:data:`sgmo.tolerance.DEFAULT_FIT_MM`: outlines this close touch), far
#: below a gap a designer leaves or a 0.4 mm nozzle can print.
JOIN_TOL_MM = 1e-2

#: ...but never more than this fraction of the drawing's size, so that a tiny drawing
#: (a 0.5 mm part, or a drawing in the wrong units) does not have its features welded.
REL_JOIN_TOL = 1e-4

#: Ends this close, relative to the drawing's size, are the same point computed twice in
#: double precision (an ARC's end from its angles, a block's transform: ~1e-15); joining
#: them heals nothing. A gap above it is in the file (e.g. coordinates rounded on export).
REL_ROUNDOFF = 1e-12

#: The coarsest step (radians) of a sampled arc whatever the chord error: a circle stays a
#: recognisable octagon even when the chord error is as large as its radius.
MAX_ARC_STEP = math.pi / 4

#: Fewest chords per curve piece in :func:`sample_curve` before refining, so that an
#: S-shaped Bézier whose midpoint lies on its chord is still split.
MIN_CURVE_SEGMENTS = 4

#: Refinement rounds of :func:`sample_curve`; each halves the chords that miss, so 30
#: rounds reach 2**-30 of the curve, far below any chord error.
MAX_REFINEMENTS = 30


@dataclass(frozen=True, eq=False)
class Piece:
    """An open polyline from one drawing element (closed when ``points[-1] == points[0]``).

    Attributes
    ----------
    points : (m, 2) float, mm, ``m >= 2``
    smooth : (m - 1,) bool
        Edge ``k`` (point ``k`` to ``k + 1``) is a chord of a sampled curve.
    circle : (cx, cy, r) or None, mm
        Every point lies on this circle (an arc or a full circle).
    name : str or None
        The element's id, carried to the outline when the ring is this piece alone.
    """

    points: np.ndarray
    smooth: np.ndarray
    circle: tuple[float, float, float] | None = None
    name: str | None = None

    @property
    def length(self) -> float:
        """Length along the polyline, mm."""
        return float(np.linalg.norm(np.diff(self.points, axis=0), axis=1).sum())

    def reversed(self) -> Piece:
        """The same piece run backwards."""
        return Piece(self.points[::-1], self.smooth[::-1], self.circle, self.name)


@dataclass(frozen=True, eq=False)
class _Ring:
    """A closed ring without its closing vertex; ``smooth[k]`` flags edge ``k``."""

    points: np.ndarray
    smooth: np.ndarray
    circle: tuple[float, float, float] | None
    name: str | None

    @property
    def area(self) -> float:
        """Signed area, mm^2 (positive counter-clockwise)."""
        return 0.5 * float(np.sum(cross2(self.points, np.roll(self.points, -1, axis=0))))

    def oriented(self, *, ccw: bool) -> _Ring:
        """This ring run counter-clockwise (``ccw``) or clockwise."""
        if (self.area > 0) == ccw:
            return self
        # Reversed, vertex j is old vertex n-1-j, so edge j is old edge n-2-j.
        smooth = np.roll(self.smooth[::-1], -1)
        return _Ring(self.points[::-1].copy(), smooth, self.circle, self.name)


def check_chord_error(chord_error: float) -> None:
    """Raise :class:`InputError` unless ``chord_error`` (mm) is positive and finite."""
    if not (math.isfinite(chord_error) and chord_error > 0):
        raise InputError(f"the chord error must be a positive length in mm, not {chord_error}")


def arc_segments(radius: float, sweep: float, *, chord_error: float) -> int:
    """Chords needed for a circular arc of ``radius`` and ``sweep`` radians: a chord of angle
    ``a`` misses the arc by ``r (1 - cos(a / 2))``, so the step is ``2 acos(1 - e / r)``.
    An arc of no positive radius is one chord (SVG draws a zero-radius arc as a line)."""
    if not radius > 0:
        return 1
    step = 2.0 * math.acos(max(1.0 - chord_error / radius, -1.0))
    return max(1, math.ceil(abs(sweep) / min(step, MAX_ARC_STEP)))


def arc_points(center: Sequence[float], radius: float, start: float, sweep: float, *,
               chord_error: float) -> np.ndarray:
    """Points along a circular arc, ends included, chords within ``chord_error``.

    Parameters
    ----------
    center : (2,) float
    radius : float
    start : float, radians
        Angle of the first point.
    sweep : float, radians
        Signed: positive runs counter-clockwise.
    chord_error : float
        Same unit as ``radius``.

    Returns
    -------
    (n + 1, 2) float array: :func:`arc_segments` chords of equal angle.
    """
    count = arc_segments(radius, sweep, chord_error=chord_error)
    angles = start + sweep * np.linspace(0.0, 1.0, count + 1)
    return np.asarray(center, dtype=float) + radius * np.column_stack(
        [np.cos(angles), np.sin(angles)])


def sample_curve(point_at: Callable[[np.ndarray], np.ndarray], *, chord_error: float
                 ) -> np.ndarray:
    """Points along a parametric curve, ends included, chords within ``chord_error``.

    Parameters
    ----------
    point_at : callable
        ``(k,)`` parameters in ``[0, 1]`` to ``(k, 2)`` points.
    chord_error : float
        Same unit as the points. Each chord is split until the curve at a quarter, half
        and three quarters of its parameter span lies within this distance of it.

    Returns
    -------
    (n + 1, 2) float array.
    """
    ts = np.linspace(0.0, 1.0, MIN_CURVE_SEGMENTS + 1)
    for _ in range(MAX_REFINEMENTS):
        pts = point_at(ts)
        a, b = pts[:-1], pts[1:]
        span = np.diff(ts)
        worst = np.zeros(len(span))
        for f in (0.25, 0.5, 0.75):
            worst = np.maximum(worst, segment_distances(point_at(ts[:-1] + f * span), a, b))
        miss = worst > chord_error
        if not miss.any():
            return pts
        ts = np.sort(np.concatenate([ts, ts[:-1][miss] + 0.5 * span[miss]]))
    return point_at(ts)


def common_circle(circles: Sequence[tuple[float, float, float] | None]
                  ) -> tuple[float, float, float] | None:
    """The circle all ``circles`` agree on, or ``None``. Centres and radii may differ by
    :data:`REL_JOIN_TOL` of the radius: the join tolerance's bound, as the radius is at
    most the drawing's size."""
    if not circles or any(c is None for c in circles):
        return None
    first = np.asarray(circles[0], dtype=float)
    if all(np.abs(np.asarray(c) - first).max() <= REL_JOIN_TOL * first[2] for c in circles):
        return (float(first[0]), float(first[1]), float(first[2]))
    return None


@dataclass(frozen=True)
class _Chains:
    """What :func:`_join` made of the pieces: closed rings, the gap (mm) at each junction of
    a ring, and how many piece ends found no mate."""

    rings: list[_Ring]
    gaps: np.ndarray
    open_ends: int
    #: ``(k, 2)`` the ends that found no mate, and each one's distance to the nearest
    #: other of them (mm): where a user looks to close the outline (or, for a stray
    #: line, its length)
    loose: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    nearest: np.ndarray = field(default_factory=lambda: np.zeros(0))


def _join(pieces: list[Piece], *, tol: float) -> _Chains:
    """Join pieces end to end into closed rings, nearest ends first."""
    # Endpoint 2i is piece i's start, 2i + 1 its end.
    ends = np.array([[p.points[0], p.points[-1]] for p in pieces]).reshape(-1, 2)
    pairs = cKDTree(ends).query_pairs(tol, output_type="ndarray")
    pair_gaps = np.linalg.norm(ends[pairs[:, 0]] - ends[pairs[:, 1]], axis=1)
    mate = np.full(len(ends), -1)
    for a, b in pairs[np.argsort(pair_gaps, kind="stable")].tolist():
        if mate[a] < 0 and mate[b] < 0:
            mate[a], mate[b] = b, a
    rings: list[_Ring] = []
    gaps: list[float] = []
    used = np.zeros(len(pieces), dtype=bool)
    for first in range(len(pieces)):
        chain = None if used[first] else _follow(first, mate)
        if chain is None:
            continue
        used[[k >> 1 for k in chain]] = True
        gaps.extend(float(norm2(ends[k ^ 1] - ends[mate[k ^ 1]])) for k in chain)
        parts = [pieces[k >> 1] if k % 2 == 0 else pieces[k >> 1].reversed() for k in chain]
        rings.append(_Ring(
            np.concatenate([p.points[:-1] for p in parts]),
            np.concatenate([p.smooth for p in parts]),
            common_circle([p.circle for p in parts]),
            parts[0].name if all(p.name == parts[0].name for p in parts) else None))
    alone = np.flatnonzero(mate < 0)
    nearest = (cKDTree(ends[alone]).query(ends[alone], k=2)[0][:, 1] if len(alone) > 1
               else np.full(len(alone), np.inf))
    return _Chains(rings, np.array(gaps), open_ends=len(alone), loose=ends[alone],
                   nearest=nearest)


def _follow(first: int, mate: np.ndarray) -> list[int] | None:
    """The endpoints by which a closed chain from piece ``first``'s start enters each of its
    pieces (even: at the piece's start), or ``None`` when the chain is open."""
    chain, entry = [], 2 * first
    while True:
        chain.append(entry)
        entry = int(mate[entry ^ 1])
        if entry < 0:
            return None
        if entry == 2 * first:
            return chain


def assemble(pieces: list[Piece], *, source: str, open_chains: Literal["error", "ignore"]
             ) -> tuple[tuple[Outline, ...], tuple[str, ...]]:
    """Join, orient and nest pieces into outlines.

    Parameters
    ----------
    pieces : list of Piece, mm
    source : str
        The file, for error messages.
    open_chains : {"error", "ignore"}
        What to do with chains that do not close: a DXF's loose ends are a broken outline;
        an SVG's open strokes are drawing marks, not parts.

    Returns
    -------
    outlines, healed
        One outline per ring not inside another ring (or inside a hole); what was
        healed, one short phrase each.

    Raises
    ------
    InputError
        No closed outline, a NaN or infinite coordinate (a shape 1e400 wide), open chains
        (with ``"error"``), an outline with zero area or crossing itself or another
        outline, or two that coincide (nested even-odd, they would cancel).
    """
    if not pieces:
        raise InputError("no closed outline found", source=source)
    for piece in pieces:
        if not np.all(np.isfinite(piece.points)):
            what = f"shape {piece.name!r}" if piece.name else "a shape"
            raise InputError(f"{what} has a NaN or infinite coordinate", source=source)
    extent = _extent(pieces)
    tol = min(JOIN_TOL_MM, REL_JOIN_TOL * extent)
    kept = [p for p in pieces if p.length > tol]
    healed = []
    if len(kept) < len(pieces):
        healed.append(f"dropped {len(pieces) - len(kept)} pieces shorter than {tol:.2g} mm")
    once = _once(kept, tol=tol)
    if len(once) < len(kept):
        twice = len(kept) - len(once)
        healed.append(f"dropped {twice} open piece{'s' if twice > 1 else ''} drawn twice")
    chains = _join(once, tol=tol)
    if chains.open_ends:
        if open_chains == "error":
            raise InputError(f"{chains.open_ends} open ends remain after joining chains within "
                             f"{tol:.2g} mm, {_where(chains)}: the outline is not closed",
                             source=source)
        healed.append(f"ignored open strokes with {chains.open_ends} loose ends")
    healed_gaps = chains.gaps[chains.gaps > REL_ROUNDOFF * extent]
    if healed_gaps.size:
        ends = "chain end" if healed_gaps.size == 1 else "chain ends"
        healed.append(f"joined {healed_gaps.size} {ends} with gaps up to "
                      f"{healed_gaps.max():.2g} mm")
    if not chains.rings:
        # the open strokes were all there was: say where they stop, to be closed
        loose = f" (only open strokes, loose ends {_where(chains)})" if chains.open_ends else ""
        raise InputError(f"no closed outline found{loose}", source=source)
    return _nest(chains.rings, source=source, extent=extent), tuple(healed)


def _where(chains: _Chains, *, shown: int = 3) -> str:
    """Where the first ``shown`` loose ends are, and how far each is from the nearest other
    loose end: a gap to close, or a stray line to delete."""
    spots = [f"({x:.6g}, {y:.6g})" + (f" {gap:.2g} mm from the next loose end"
                                      if np.isfinite(gap) else "")
             for (x, y), gap in zip(chains.loose[:shown], chains.nearest[:shown], strict=True)]
    more = "" if chains.open_ends <= shown else f" and {chains.open_ends - shown} more"
    return "at " + ", ".join(spots) + more


def _extent(pieces: list[Piece]) -> float:
    """Bounding-box diagonal of all pieces, mm."""
    pts = np.concatenate([p.points for p in pieces])
    return math.hypot(*np.ptp(pts, axis=0))


def _nest(rings: list[_Ring], *, source: str, extent: float) -> tuple[Outline, ...]:
    """Even-odd nesting: a ring inside an even number of rings is an exterior, else a hole
    of the smallest ring around it."""
    for k, ring in enumerate(rings):
        # The hull, not the signed area: a symmetric bow tie has signed area zero too.
        if shapely.MultiPoint(ring.points).convex_hull.area <= REL_DISTANCE_TOL * extent**2:
            raise InputError(f"outline {k + 1} encloses no area", source=source)
        if not LinearRing(ring.points).is_simple:
            raise InputError(f"outline {k + 1} {crossing(ring.points)}", source=source)
    shapes = [ShapelyPolygon(r.points) for r in rings]
    tree = shapely.STRtree(shapes)
    inside: list[list[int]] = [[] for _ in rings]  # inside[k]: rings that contain ring k
    for a, b in zip(*tree.query(shapes, predicate="intersects"), strict=True):
        if a == b:
            continue
        if shapes[b].contains(shapes[a]):
            inside[a].append(int(b))
        elif not (shapes[a].contains(shapes[b]) or shapes[a].touches(shapes[b])):
            raise InputError(f"outlines {min(a, b) + 1} and {max(a, b) + 1} cross",
                             source=source)
    if any(k in inside[j] for k, around in enumerate(inside) for j in around):
        # beside other shapes the pair would vanish without a word (each the other's hole)
        raise InputError(_cancelled(inside), source=source)
    holes: list[list[_Ring]] = [[] for _ in rings]
    for k, around in enumerate(inside):
        if len(around) % 2:
            parent = min(around, key=lambda j: abs(rings[j].area))
            holes[parent].append(rings[k].oriented(ccw=False))
    return tuple(_outline(rings[k].oriented(ccw=True), holes[k])
                 for k in range(len(rings)) if len(inside[k]) % 2 == 0)


def _once(pieces: list[Piece], *, tol: float) -> list[Piece]:
    """``pieces`` without the open ones that repeat an earlier one, either way round, to
    ``tol`` (mm, on a grid of it): a LINE copied onto itself (what CAD's OVERKILL
    deletes) left two loose ends where the outline is closed. A closed one drawn twice
    stays: nested even-odd it cancels, which the caller names."""
    seen: set[bytes] = set()
    out = []
    for piece in pieces:
        if not np.array_equal(piece.points[0], piece.points[-1]):
            grid = np.round(piece.points / tol) + 0.0  # -0.0 is 0.0
            key = min(grid.tobytes(), grid[::-1].tobytes())
            if key in seen:
                continue
            seen.add(key)
        out.append(piece)
    return out


def _cancelled(inside: list[list[int]]) -> str:
    """Why rings that contain each other (they coincide) are refused: nested even-odd,
    each copy is a hole of the other and the shape vanishes. The problem names a pair."""
    a, b = next((k, j) for k, around in enumerate(inside) for j in around if k in inside[j])
    return (f"outlines {min(a, b) + 1} and {max(a, b) + 1} coincide (one shape drawn "
            "twice) and, nested even-odd, each is a hole of the other: the part would "
            "vanish; delete one of them")


def _outline(exterior: _Ring, holes: list[_Ring]) -> Outline:
    """The outline of one exterior ring and its holes."""
    return Outline(name=exterior.name, exterior=exterior.points,
                   holes=tuple(h.points for h in holes), smooth=exterior.smooth,
                   circle=exterior.circle)


def ignored_note(ignored: Mapping[str, int]) -> list[str]:
    """The ``healed`` note for what a reader passed over (``{kind: count}``): one phrase,
    or none when nothing was."""
    if not ignored:
        return []
    return ["ignored " + ", ".join(f"{n} {kind}" for kind, n in sorted(ignored.items()))]
