"""Read flat parts from a DXF drawing (R12 and later) with ezdxf.

Contract: the modelspace, seen from above (+z; z is dropped), becomes one
:class:`~sgmo.inputs.outline.Outline` per closed loop that is not inside another loop, with
the loops directly inside it as holes (even-odd nesting: a loop inside a hole is a part
again). Coordinates are converted to mm by ``$INSUNITS`` (:data:`INSUNITS_TO_MM`; unset,
0 or no HEADER is read as mm and said so in ``healed``). Curves are sampled so that the
true curve is within the chord error (mm) of each chord.

Outline entities: LINE, ARC, CIRCLE, ELLIPSE, SPLINE, LWPOLYLINE and 2D/3D POLYLINE (with
bulges; one smoothed by PEDIT Spline as its fitted curve, without its frame), also inside
block references (INSERT, exploded). Open LINE/ARC/SPLINE/polyline chains are joined end
to end where their ends meet within
:data:`~sgmo.inputs.rings.JOIN_TOL_MM`. A drawing of filled regions only has its HATCH
boundaries read as the outlines. Other entities (TEXT, DIMENSION, HATCH beside outlines,
POINT, meshes, ...) are ignored and counted in ``healed``.

ASCII and binary DXF are read, an ASCII one with a UTF-8 byte-order mark too.

Raises :class:`~sgmo.errors.InputError` (one line) for an unreadable, empty or non-DXF file,
unsupported units, an entity with a NaN or infinite number, an arc or circle of no
positive radius, an ellipse of no size or no sweep or an INSERT of a block the file does
not define (named by its handle), arcs outside planes parallel to XY, open chains, outlines
without area or crossing themselves or each other, and loops that coincide so that no part
is left.
"""

from __future__ import annotations

import io
import itertools
import math
from collections import Counter
from collections.abc import Iterable, Iterator
from dataclasses import replace
from pathlib import Path

import ezdxf
import ezdxf.path
import numpy as np
from ezdxf.entities import DXFGraphic
from ezdxf.entities.boundary_paths import EdgeType
from ezdxf.lldxf.const import POLYLINE_SPLINE_FIT_VERTICES_ADDED, VTX_SPLINE_FRAME_CONTROL_POINT
from ezdxf.math import (
    OCS,
    BSpline,
    Vec2,
    Vec3,
    bulge_center,
    closed_uniform_bspline,
    fit_points_to_cad_cv,
)
from ezdxf.units import unit_name

from ..errors import InputError
from ..objectset import unit_mm
from .outline import ReadResult
from .rings import (
    Piece,
    arc_points,
    assemble,
    check_chord_error,
    common_circle,
    ignored_note,
)

__all__ = ["read_dxf"]

#: ``$INSUNITS`` codes accepted, and the size of one drawing unit in mm: inch, foot, mm,
#: cm, m, and the units a part is drawn in too, mil, yard, micron, decimetre and US survey
#: foot (1200/3937 m). Miles, kilometres and the astronomical ones are no part's unit.
INSUNITS_TO_MM = {1: 25.4, 2: 304.8, 4: 1.0, 5: 10.0, 6: 1000.0, 9: 0.0254, 10: 914.4,
                  13: 0.001, 14: 100.0, 21: 1.2e6 / 3937}

#: An OCS whose normal has a z component within this of +-1 is parallel to XY. ezdxf
#: normalises extrusion vectors, so only round-off (~1e-16) separates them from (0, 0, 1).
PLANAR_TOL = 1e-9

#: Minimum chords between two knots of a SPLINE (ezdxf's default) before refining to the
#: chord error.
SPLINE_MIN_SEGMENTS = 4


def read_dxf(path: Path, *, chord_error: float = 0.01, units: str = "mm") -> ReadResult:
    """Read every part in a DXF file's modelspace.

    Parameters
    ----------
    path : Path
    chord_error : float, mm
        The most a sampled curve may deviate from its chords.
    units : {'mm', 'cm', 'in'}
        The drawing's unit where it names none (no ``$INSUNITS``, or 0).

    Returns
    -------
    ReadResult
        Outlines in mm without names or heights; ``healed`` notes unitless drawings,
        ignored entities and joined chain ends.

    Raises
    ------
    InputError
        See the module docstring.
    """
    check_chord_error(chord_error)
    source = str(path)
    assumed = unit_mm(units, source=source)
    doc, data = _open(path)
    code = _stated_unit(doc, declared=b"$INSUNITS" in data, source=source)
    unitless = code == 0
    scale = assumed if unitless else INSUNITS_TO_MM[code]
    healed = [f"no drawing units ($INSUNITS): read as {units}"] if unitless else []
    pieces: list[Piece] = []
    ignored: Counter[str] = Counter()
    hidden = _Hidden(doc)
    hatches: list[DXFGraphic] = []
    for entity in _flatten(doc.modelspace(), hidden, source=source):
        if hidden(entity):
            continue
        _check_numbers(entity, source=source)
        piece = _piece(entity, chord_error=chord_error / scale, source=source)
        if piece is None:
            ignored[entity.dxftype()] += 1
            if entity.dxftype() == "HATCH":
                hatches.append(entity)
        else:
            pieces.append(_scaled(piece, scale))
    if not pieces and hatches:
        # filled regions only (a laser-cutting or a sign export): their boundaries are the
        # outlines a CAD program shows
        pieces = [_scaled(piece, scale) for hatch in hatches
                  for piece in _hatch_pieces(hatch, chord_error=chord_error / scale,
                                             source=source)]
        del ignored["HATCH"]
        healed.append(f"read the boundaries of {len(hatches)} HATCH entities as outlines "
                      "(the drawing has no other outline entities)")
    healed += ignored_note(ignored)
    if hidden.count:
        healed.append(f"ignored {hidden.count} hidden entities (invisible, or on layers "
                      "that are off or frozen)")
    if not pieces:
        what = f" (only {', '.join(sorted(ignored))})" if ignored else ""
        raise InputError(f"no outline entities in the modelspace{what}", source=source)
    outlines, joined = assemble(pieces, source=source, open_chains="error")
    return ReadResult(outlines, tuple(healed) + joined, unitless=unitless,
                      stated=None if unitless else f"$INSUNITS = {code} ({unit_name(code)})")


def _open(path: Path) -> tuple[ezdxf.document.Drawing, bytes]:
    """The document and the file's bytes (read once: the unit's test reads them too), or
    an InputError saying why the file cannot be one."""
    source = str(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(f"cannot read the file ({exc.strerror})", source=source) from None
    if not data:
        raise InputError("the file is empty", source=source)
    try:
        if data.startswith(_BOM):
            # a UTF-8 byte-order mark (a Windows editor's save), which ezdxf refuses
            text = io.StringIO(data[len(_BOM):].decode("utf-8", "replace"))
            if not ezdxf.is_dxf_stream(text):
                raise InputError("not a DXF file", source=source)
            text.seek(0)
            return ezdxf.read(text), data
        # AutoCAD's "Save As DXF, binary" (ezdxf reads it; its ASCII test says no)
        if not data.startswith(_BINARY) and not ezdxf.is_dxf_file(source):
            raise InputError("not a DXF file", source=source)
        return ezdxf.readfile(source), data
    except OSError as exc:
        raise InputError(f"cannot read the file ({exc.strerror})", source=source) from None
    except ezdxf.DXFError as exc:
        raise InputError(f"broken DXF structure ({exc})", source=source) from None


#: The first bytes of a binary DXF file, and a UTF-8 byte-order mark.
_BINARY, _BOM = b"AutoCAD Binary DXF\r\n\x1a\x00", b"\xef\xbb\xbf"


def _stated_unit(doc: ezdxf.document.Drawing, *, declared: bool, source: str) -> int:
    """The drawing's ``$INSUNITS`` code, a key of :data:`INSUNITS_TO_MM`, or 0 where it
    states none (an unsupported unit is refused). ``declared``: the file itself names
    ``$INSUNITS``; a file with no HEADER gets ezdxf's own default header, whose
    ``$INSUNITS`` is 6 (metres), and was read 1000 times too large."""
    code = int(doc.header.get("$INSUNITS", 0)) if declared else 0
    if code != 0 and code not in INSUNITS_TO_MM:
        raise InputError(f"unsupported drawing units $INSUNITS = {code} ({unit_name(code)}); "
                         "use mm, cm, m, inches or feet", source=source)
    return code


class _Hidden:
    """Whether an entity is one a CAD program does not show: flagged invisible, or on a
    layer that is off or frozen (a construction layer, an old revision). ``count`` says
    how many were asked about and hidden."""

    def __init__(self, doc: ezdxf.document.Drawing):
        self.off = {layer.dxf.name.casefold() for layer in doc.layers
                    if layer.is_off() or layer.is_frozen()}
        self.count = 0

    def __call__(self, entity: DXFGraphic) -> bool:
        hidden = bool(entity.dxf.get("invisible", 0)) or \
            entity.dxf.get("layer", "0").casefold() in self.off
        self.count += hidden
        return hidden


def _flatten(entities: Iterable[DXFGraphic], hidden: _Hidden, *, source: str
             ) -> Iterator[DXFGraphic]:
    """The entities with block references (INSERT, MINSERT) replaced by their content,
    but for references that are ``hidden`` (their content with them).

    Only INSERT is exploded: a DIMENSION or LEADER also has virtual LINEs, which are
    annotation, not outline.

    Raises
    ------
    InputError
        Naming the INSERT of a block the file does not define (ezdxf's DXFStructureError
        came out of the reader: exit 1).
    """
    for entity in entities:
        if entity.dxftype() != "INSERT":
            yield entity
            continue
        if hidden(entity):
            continue
        if entity.block() is None:
            raise InputError(f"{_named(entity)} places block {entity.dxf.name!r}, which the "
                             "file does not define", source=source)
        inserts = entity.multi_insert() if entity.mcount > 1 else [entity]
        for insert in inserts:
            yield from _flatten(insert.virtual_entities(), hidden, source=source)


def _check_numbers(entity: DXFGraphic, *, source: str) -> None:
    """Raise InputError naming ``entity`` when one of its numbers (attributes, polyline
    vertices and bulges, spline points, knots and weights) is NaN or infinite: ezdxf reads
    them as written, and a curve sampled from one fails deep inside the sampling."""
    numbers: list[float] = []
    for value in entity.dxf.all_existing_dxf_attribs().values():
        if isinstance(value, int | float) and not isinstance(value, bool):
            numbers.append(float(value))
        elif isinstance(value, Vec3 | Vec2):
            numbers.extend(value)
    kind = entity.dxftype()
    if kind == "LWPOLYLINE":
        numbers.extend(c for point in entity.get_points("xyb") for c in point)
    elif kind == "POLYLINE":
        numbers.extend(c for v in entity.vertices for c in (*v.dxf.location, v.dxf.bulge))
    elif kind == "SPLINE":
        numbers.extend(c for p in (*entity.control_points, *entity.fit_points) for c in p)
        numbers.extend((*entity.knots, *entity.weights))
    if not np.all(np.isfinite(numbers)):
        raise InputError(f"{_named(entity)} has a NaN or infinite number", source=source)


def _named(entity: DXFGraphic) -> str:
    """``an ARC (handle 3A)``: the entity as a CAD program's list names it; one a block
    reference places, by the block's entity it copies: ``an ARC (handle 32 in block
    'BOLT')`` (ezdxf's copies have no handle: it said "handle None")."""
    kind = entity.dxftype()
    article = "an" if kind[0] in "AEIOU" else "a"
    original, reference = entity.source_of_copy, entity.source_block_reference
    if entity.dxf.handle is None and original is not None and reference is not None:
        return (f"{article} {kind} (handle {original.dxf.handle} in block "
                f"{reference.dxf.name!r})")
    return f"{article} {kind} (handle {entity.dxf.handle})"


def _piece(entity: DXFGraphic, *, chord_error: float, source: str) -> Piece | None:
    """The entity as a piece in drawing units, or ``None`` if it is not outline."""
    kind = entity.dxftype()
    if kind == "LINE":
        pts = _xy([entity.dxf.start, entity.dxf.end])
        return Piece(pts, np.zeros(1, dtype=bool))
    if kind in ("ARC", "CIRCLE"):
        return _arc(entity, chord_error=chord_error, source=source)
    if kind == "ELLIPSE":
        return _ellipse(entity, chord_error=chord_error, source=source)
    if kind == "SPLINE":
        pts = _xy(_spline_points(_spline(entity, source=source), chord_error))
        return Piece(pts, np.ones(len(pts) - 1, dtype=bool))
    if kind == "LWPOLYLINE":
        xyb = np.array(list(entity.get_points("xyb")), dtype=float).reshape(-1, 3)
        return _polyline(xyb, closed=entity.closed, ocs=_ocs(entity, source=source),
                         elevation=entity.dxf.elevation, chord_error=chord_error)
    if kind == "POLYLINE" and (entity.is_2d_polyline or entity.is_3d_polyline):
        return _old_polyline(entity, chord_error=chord_error, source=source)
    return None


def _old_polyline(entity: DXFGraphic, *, chord_error: float, source: str) -> Piece:
    """A 2D or 3D POLYLINE as drawn: one smoothed by PEDIT Spline keeps its frame's
    control points as vertices too (flag 16), which a CAD program does not draw (they
    made a square frame cross the curve fitted in it); the curve is its fitted vertices,
    chords of a smooth curve, not straight edges a pin may stand on."""
    vertices = [v for v in entity.vertices if not v.dxf.flags & VTX_SPLINE_FRAME_CONTROL_POINT]
    xyb = np.array([(*v.dxf.location.vec2, v.dxf.bulge) for v in vertices]).reshape(-1, 3)
    if entity.is_3d_polyline:  # WCS vertices, no bulges
        piece = _polyline(xyb, closed=entity.is_closed, ocs=OCS(), elevation=0.0,
                          chord_error=chord_error)
    else:
        piece = _polyline(xyb, closed=entity.is_closed, ocs=_ocs(entity, source=source),
                          elevation=entity.dxf.elevation.z, chord_error=chord_error)
    if entity.dxf.flags & POLYLINE_SPLINE_FIT_VERTICES_ADDED:
        return replace(piece, smooth=np.ones_like(piece.smooth))
    return piece


def _spline(entity: DXFGraphic, *, source: str) -> BSpline:
    """The SPLINE's curve, as CAD programs draw it. One given by fit points passes
    through each once (one repeated in a row is one point) with the end tangents it
    gives (a tangent of no length is none); a closed one closes through its first fit
    point; a closed one whose knots do not fit its control points is the closed uniform
    spline on them. One with fewer control points than its degree needs (3 for a cubic,
    which some exporters write for a short arc) is read at the highest degree its
    control points allow; with fewer than two it is no curve.

    Raises
    ------
    InputError
        A SPLINE with neither two control points nor two distinct fit points, or closed
        through two fit points only (it encloses no area).
    """
    # ezdxf's fit through a point repeated in a row, or through one point only, or with
    # a tangent of no length, failed inside it (a singular matrix, an IndexError, a
    # ZeroDivisionError: exit 1)
    fit = [Vec3(p) for p in entity.fit_points]
    fit = [p for k, p in enumerate(fit) if k == 0 or not p.isclose(fit[k - 1])]
    if not len(entity.control_points) and len(fit) >= 2:
        if entity.closed and not fit[0].isclose(fit[-1]):
            if len(fit) < 3:
                raise InputError(f"{_named(entity)} is closed through 2 fit points only, "
                                 "which enclose no area", source=source)
            # a closed spline through fit points runs back to its first, smoothly, where
            # ezdxf would end it at the last: through them all and the first again, with
            # one tangent at the seam (that of its two neighbours' chord)
            seam = (fit[1] - fit[-1]).normalize()
            return fit_points_to_cad_cv([*fit, fit[0]], tangents=[seam, seam])
        ends = [Vec3(entity.dxf.get(name, (0, 0, 0))) for name in ("start_tangent",
                                                                    "end_tangent")]
        return fit_points_to_cad_cv(fit, tangents=None if any(t.is_null for t in ends)
                                    else ends)
    try:
        return entity.construction_tool()
    except (ValueError, IndexError):
        # ezdxf's DXFValueError too: too few control points, or knots; an IndexError for
        # fit points that are all one
        points = list(entity.control_points)
        if len(points) < 2:
            given = len(entity.fit_points)
            distinct = "" if len(fit) == given else f" ({len(fit)} distinct)"
            raise InputError(f"a SPLINE with {len(points)} control points and {given} fit "
                             f"points{distinct} is no curve", source=source) from None
        order = min(entity.dxf.degree + 1, len(points))
        if entity.closed and len(points) > order:
            # knots that do not fit the control points (a periodic spline's, written one
            # short or long): the closed uniform spline on them, wrapped once
            wrap = order - 1
            if all(Vec3(a).isclose(Vec3(b)) for a, b in zip(points[:wrap], points[-wrap:],
                                                             strict=True)):
                points = points[:-wrap]
            return closed_uniform_bspline(points, order=order)
        weights = list(entity.weights)
        return BSpline(points, order=order,
                       weights=weights if len(weights) == len(points) else None)


def _spline_points(curve: BSpline, chord_error: float) -> list[Vec3]:
    """Points along ``curve`` within ``chord_error`` of it, over its valid range: for a
    periodic (unclamped) knot vector the span from knot ``degree`` to knot ``count``,
    where the curve is defined (ezdxf samples the whole vector, whose ends lie off the
    curve: a closed periodic spline from LibreCAD came out open)."""
    if curve.is_clamped:
        return list(curve.flattening(chord_error, SPLINE_MIN_SEGMENTS))
    knots = curve.knots()
    edges = sorted(set(knots[curve.degree:curve.count + 1]))
    out = [curve.point(edges[0])]
    for t0, t1 in itertools.pairwise(edges):
        out += _refined(curve, t0, t1, out[-1], curve.point(t1), chord_error, depth=0)
    return out


def _refined(curve: BSpline, t0: float, t1: float, p0: Vec3, p1: Vec3, chord_error: float,
             *, depth: int) -> list[Vec3]:
    """Points after ``p0`` up to ``p1`` on ``curve`` between parameters ``t0`` and ``t1``,
    halved until the curve's middle is within ``chord_error`` of each chord (at least
    :data:`SPLINE_MIN_SEGMENTS` chords a knot span, at most 2**12)."""
    tm = 0.5 * (t0 + t1)
    pm = curve.point(tm)
    chord = p1 - p0
    off = (pm - p0).cross(chord).magnitude / chord.magnitude if chord.magnitude else \
        (pm - p0).magnitude
    if depth >= 12 or (2 ** depth >= SPLINE_MIN_SEGMENTS and off <= chord_error):
        return [p1]
    return (_refined(curve, t0, tm, p0, pm, chord_error, depth=depth + 1)
            + _refined(curve, tm, t1, pm, p1, chord_error, depth=depth + 1))


def _hatch_pieces(hatch: DXFGraphic, *, chord_error: float, source: str) -> list[Piece]:
    """A HATCH's boundary paths as closed pieces (WCS, sampled to ``chord_error``). A
    boundary bounds the region filled whether or not its flag says it is closed: one
    that ends elsewhere than its start is closed by a straight edge back to it.

    Raises
    ------
    InputError
        Naming the HATCH: an elliptic edge of no size (ezdxf divided by its axis ratio 0:
        ZeroDivisionError, exit 1), as :func:`_ellipse` refuses an ELLIPSE of none."""
    for path in hatch.paths:
        for edge in getattr(path, "edges", ()):
            if edge.type == EdgeType.ELLIPSE and _no_size(Vec3(edge.major_axis),
                                                          edge.ratio):
                raise InputError(f"{_named(hatch)} has an elliptic boundary edge of axis "
                                 f"ratio {edge.ratio:g} and a major axis "
                                 f"{Vec3(edge.major_axis).magnitude:g} long, which no CAD "
                                 "program draws", source=source)
    out = []
    for boundary in ezdxf.path.from_hatch(hatch):
        pts = _xy(boundary.flattening(chord_error, segments=SPLINE_MIN_SEGMENTS))
        if len(pts) < 3:
            continue
        if math.hypot(*(pts[-1] - pts[0])) <= chord_error:
            pts[-1] = pts[0]  # closed to within the sampling's own error
        else:
            # a polyline path flagged open: its last vertex was moved onto its first,
            # and a 40 x 20 rectangle read as a triangle of half its area, silently
            pts = np.vstack([pts, pts[:1]])
        if len(pts) > 3:
            out.append(Piece(pts, np.zeros(len(pts) - 1, dtype=bool)))
    return out


def _xy(points: Iterable[Vec3]) -> np.ndarray:
    """WCS points seen from above, ``(n, 2)``."""
    return np.array([(p.x, p.y) for p in points], dtype=float).reshape(-1, 2)


def _ocs(entity: DXFGraphic, *, source: str) -> OCS:
    """The entity's object coordinate system; its plane must be parallel to XY, where a
    projected arc stays an arc."""
    ocs = entity.ocs()
    if abs(abs(ocs.uz.z) - 1.0) > PLANAR_TOL:
        raise InputError(f"{_named(entity)} lies in a plane tilted out of XY",
                         source=source)
    return ocs


def _arc(entity: DXFGraphic, *, chord_error: float, source: str) -> Piece:
    """An ARC or a CIRCLE (a closed piece)."""
    ocs = _ocs(entity, source=source)
    center, radius = entity.dxf.center, float(entity.dxf.radius)
    if radius <= 0:
        raise InputError(f"{_named(entity)} has radius {radius:g}, which no CAD program "
                         "draws: give it a positive radius or delete it", source=source)
    if entity.dxftype() == "CIRCLE":
        start, sweep = 0.0, 2.0 * math.pi
    else:
        start = math.radians(entity.dxf.start_angle)
        # DXF arcs run counter-clockwise in their OCS; equal angles are a full circle.
        sweep = math.radians((entity.dxf.end_angle - entity.dxf.start_angle) % 360.0 or 360.0)
    local = arc_points(center.vec2, radius, start, sweep, chord_error=chord_error)
    pts = _xy(ocs.points_to_wcs(Vec3(x, y, center.z) for x, y in local))
    if sweep == 2.0 * math.pi:
        pts[-1] = pts[0]
    c = ocs.to_wcs(center)
    return Piece(pts, np.ones(len(pts) - 1, dtype=bool), circle=(c.x, c.y, radius))


def _no_size(major_axis: Vec3, ratio: float) -> bool:
    """Whether an ellipse (an ELLIPSE, a HATCH's elliptic edge) of this major axis and
    axis ratio has no size: ezdxf samples no curve of it."""
    return major_axis.is_null or ratio == 0


def _ellipse(entity: DXFGraphic, *, chord_error: float, source: str) -> Piece:
    """An ELLIPSE (WCS); a round one carries its circle. A full one is sampled from
    parameter 0 to 2 pi, wherever its parameters start.

    Raises
    ------
    InputError
        Naming the ellipse: a major axis of no length or an axis ratio of 0 (no size), or
        equal start and end parameters (no sweep), which ezdxf samples no curve of (they
        failed inside it, or in numpy on the piece of no points: exit 1).
    """
    major, ratio = Vec3(entity.dxf.major_axis), float(entity.dxf.ratio)
    if _no_size(major, ratio):
        raise InputError(f"{_named(entity)} has a major axis {major.magnitude:g} long and "
                         f"axis ratio {ratio:g}, which no CAD program draws: give it a "
                         "size or delete it", source=source)
    tool = entity.construction_tool()
    if tool.param_span == 0:
        raise InputError(f"{_named(entity)} starts and ends at parameter "
                         f"{entity.dxf.start_param:g}, so it draws no curve: a full ellipse "
                         "runs from 0 to 2 pi; delete it or give it its end", source=source)
    if math.isclose(tool.param_span, math.tau):
        # ezdxf's flattening gives no point for a full ellipse whose end parameter is not
        # 2 pi (-pi to pi, pi/2 to 5 pi/2), and the piece of none failed (exit 1)
        tool.start_param, tool.end_param = 0.0, math.tau
    pts = _xy(tool.flattening(chord_error))
    circle = None
    if math.isclose(abs(entity.dxf.ratio), 1.0) and abs(abs(tool.extrusion.z) - 1) <= PLANAR_TOL:
        circle = (tool.center.x, tool.center.y, tool.major_axis.magnitude)
    return Piece(pts, np.ones(len(pts) - 1, dtype=bool), circle=circle)


def _polyline(xyb: np.ndarray, *, closed: bool, ocs: OCS, elevation: float,
              chord_error: float) -> Piece:
    """A polyline's vertices ``(x, y, bulge)`` in its OCS as one piece; a bulge ``b`` on
    vertex ``k`` makes edge ``k`` an arc of ``4 atan(b)`` radians, counter-clockwise if
    ``b > 0``."""
    n = len(xyb)
    chunks, flags, circles = [xyb[:1, :2]], [], []
    for k in range(n if closed else n - 1):
        p, q, bulge = xyb[k, :2], xyb[(k + 1) % n, :2], xyb[k, 2]
        if np.array_equal(p, q):  # a repeated vertex, e.g. the closing one
            continue
        if bulge == 0:
            seg, circle = np.array([p, q]), None
        else:
            center = np.array(bulge_center(p, q, bulge))
            radius = math.hypot(*(p - center))
            start = math.atan2(p[1] - center[1], p[0] - center[0])
            seg = arc_points(center, radius, start, 4.0 * math.atan(bulge),
                             chord_error=chord_error)
            seg[-1] = q
            circle = (*center, radius)
        chunks.append(seg[1:])
        flags.append(np.full(len(seg) - 1, bulge != 0))
        circles.append(circle)
    local = np.concatenate(chunks)
    pts = _xy(ocs.points_to_wcs(Vec3(x, y, elevation) for x, y in local))
    smooth = np.concatenate(flags) if flags else np.zeros(0, dtype=bool)
    wcs_circles = [None if c is None else (*_xy([ocs.to_wcs(Vec3(c[0], c[1], 0))])[0], c[2])
                   for c in circles]
    return Piece(pts, smooth, circle=common_circle(wcs_circles))


def _scaled(piece: Piece, scale: float) -> Piece:
    """The piece in mm."""
    circle = None if piece.circle is None else tuple(scale * v for v in piece.circle)
    return Piece(scale * piece.points, piece.smooth, circle, piece.name)
