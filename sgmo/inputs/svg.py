"""Read flat parts from an SVG drawing with svgelements.

Contract: every rendered shape (path, rect, circle, ellipse, polygon, polyline, line), with
its transforms and the root's ``width``/``height``/``viewBox`` applied, is converted to mm
(1 px = 1/96 in, as CSS and svgelements have it) with y flipped to point up.

Within one shape the ``fill-rule`` it has (its own, from a ``style``, a CSS class or an
ancestor, as svgelements resolves it; ``nonzero`` when none is given, as in SVG) decides
which closed subpaths bound material, as a browser fills them: under ``nonzero`` an inner
subpath wound the other way round from the one around it is a hole, one wound the same way
is filled over and dropped; under ``evenodd`` every inner subpath is a hole. Across shapes,
outlines nest even-odd whatever their direction: each closed outline not inside another is
a part's exterior and the outlines directly inside it are its holes (a circle drawn inside
a rectangle is a hole in it; a part inside a hole is a part again). Subpaths that end where
others start are joined (they take no part in the fill rule, which needs closed subpaths);
strokes that stay open, raster images and text are ignored and counted in ``healed``.

A ``<use>`` of a ``<symbol>`` with a ``viewBox`` is placed as a browser places it: the
viewBox is mapped into the box the ``<use>``'s ``width``/``height`` give (else the
symbol's own), by its ``preserveAspectRatio`` (``meet`` with any alignment, or ``none``),
at the ``<use>``'s ``x``/``y`` and under its transform. Content outside the box is not
clipped away.

A part's name is its element's ``id``, or that of the ``<use>`` that draws it (``id-1``,
``id-2``, ... when one element draws several parts), else ``None``. Curves (arcs, Béziers)
are sampled so that the true curve is within the chord error (mm) of each chord, under any
transform: one that shears (a ``skewX``, most ``matrix``) is applied to points sampled
where the curve is drawn, at a chord error shrunk by its largest stretch. ``circle`` is set
for a circle, or an ellipse whose radii the transforms leave equal, under no shear.

Raises :class:`~sgmo.errors.InputError` (one line) for an unreadable, empty or non-SVG file,
a file without a closed outline, outlines without area or crossing themselves or each
other or coinciding so that no part is left, a shape placed or sized in font units, and a
symbol that cannot be placed so (no size, a size in ``%`` or font units, a ``slice`` that
would crop it, a malformed ``viewBox`` or ``preserveAspectRatio``). A ``<use>`` that draws
itself is not drawn (:mod:`.svgtree`).
"""
from __future__ import annotations

import copy
import io
import math
import re
from collections import Counter
from dataclasses import replace
from pathlib import Path
from typing import Literal
from xml.etree import ElementTree

import numpy as np
import shapely
import svgelements as se
from shapely.geometry import Polygon as ShapelyPolygon

from ..errors import InputError
from .outline import Outline, ReadResult
from .rings import (
    Piece,
    arc_segments,
    assemble,
    check_chord_error,
    common_circle,
    ignored_note,
    sample_curve,
)
from .svgtree import as_browsers_draw, href, tag_name

__all__ = ["read_svg"]

#: Pixels per mm as svgelements resolves ``mm`` lengths (96 px per inch, its rounding:
#: 3.7795296), so that a drawing sized in mm reads back exactly; px and inch sizes are off
#: by that rounding, 5e-7 relative.
PX_PER_MM = se.Length("1mm").value(ppi=se.DEFAULT_PPI)

#: A transform whose linear part's columns have a dot product below this share of its
#: squared norm keeps right angles: svgelements folds it into the arcs exactly (round-off
#: of a rotation in degrees is ~1e-16).
_ORTHOGONAL = 1e-12

#: Elements that draw something but never an outline, by the name ``healed`` gives them.
IGNORED = {se.Image: "images", se.Text: "texts"}

#: ``preserveAspectRatio`` alignments and where each puts the scaled viewBox in the box,
#: along x and y: 0 at the low edge (min), 1/2 centred (mid), 1 at the high edge (max).
ALIGNMENTS = {f"x{xn}Y{yn}": (xf, yf) for xn, xf in (("Min", 0.0), ("Mid", 0.5), ("Max", 1.0))
              for yn, yf in (("Min", 0.0), ("Mid", 0.5), ("Max", 1.0))}

#: Attributes of a ``<use>`` that place the symbol (read here); the rest (style, class,
#: fill-rule, id, ...) go on the group that replaces it, for its content to inherit.
USE_PLACEMENT = frozenset({"href", "x", "y", "width", "height", "transform"})

#: Attributes of a ``<symbol>`` that define its viewport; the rest go on its content's group.
#: Of these only ``viewBox``, ``preserveAspectRatio``, ``width`` and ``height`` are followed:
#: ``x``, ``y``, ``refX`` and ``refY`` are SVG 2 additions that editors do not write, and a
#: ``transform`` is not one a symbol takes.
SYMBOL_VIEWPORT = frozenset({"id", "viewBox", "preserveAspectRatio", "width", "height", "x",
                             "y", "refX", "refY", "transform"})

#: Symbol instances one file may place: symbols that each use another several times grow
#: exponentially with depth, and a file past this is a bomb, not a drawing of parts.
MAX_SYMBOL_INSTANCES = 100_000


def read_svg(path: Path, *, chord_error: float = 0.01) -> ReadResult:
    """Read every part drawn in an SVG file.

    Parameters
    ----------
    path : Path
    chord_error : float, mm
        The most a sampled curve may deviate from its chords.

    Returns
    -------
    ReadResult
        Outlines in mm named by element id; ``healed`` notes ignored images, text and
        open strokes.

    Raises
    ------
    InputError
        See the module docstring.
    """
    check_chord_error(chord_error)
    source = str(path)
    svg, undrawn = _parse(path)
    error_px = chord_error * PX_PER_MM
    pieces: list[Piece] = []
    ignored: Counter[str] = Counter()
    names = _instance_names(svg)
    for element in svg.elements():
        kind = next((name for cls, name in IGNORED.items() if isinstance(element, cls)), None)
        if kind:
            ignored[kind] += 1
        elif isinstance(element, se.Shape) and _unseen(element):
            ignored["hidden shapes"] += 1
        elif isinstance(element, se.Shape):
            drawn = _pieces(element, error_px=error_px, height_px=float(svg.height),
                            name=names.get(id(element), element.id))
            pieces.extend(_filled(drawn, rule=_fill_rule(element)))
    healed = ignored_note(ignored + undrawn)
    if not pieces:
        passed = ignored + undrawn
        what = f" (only {', '.join(sorted(passed))})" if passed else ""
        raise InputError(f"no shape to read as a part{what}", source=source)
    outlines, joined = assemble(pieces, source=source, open_chains="ignore")
    return ReadResult(_unique_names(outlines), tuple(healed) + joined)


def _unseen(shape: se.Shape) -> bool:
    """Whether a browser shows nothing of ``shape`` (display: none svgelements leaves out
    itself): hidden, or wholly transparent, or neither filled nor stroked. A shape drawn
    as an outline only (``fill="none"`` with a stroke) is seen, and read."""
    values = shape.values
    if values.get("visibility") in ("hidden", "collapse"):
        return True
    try:
        if float(values.get("opacity", 1.0)) <= 0.0:
            return True
    except (TypeError, ValueError):
        pass  # an opacity that is no number: a browser ignores it
    return (shape.fill is None or shape.fill.value is None) and \
        (shape.stroke is None or shape.stroke.value is None)


#: Marks the group that stands for a ``<use>`` of a symbol (:func:`_instance`), which
#: :func:`_instance_names` takes as the ``<use>`` it was.
_INSTANCE = "data-sgmo-use"


def _instance_names(svg: se.SVG) -> dict[int, str]:
    """``{id(shape): name}`` for the shapes a ``<use>`` with an ``id`` draws: each
    instance is named by its own ``<use>`` (the outermost, where uses nest), not by the
    definition every instance shares (three ``<use id="u1">``... of one path were "tri-1",
    "tri-2", "tri-3")."""
    names: dict[int, str] = {}
    for element in svg.elements():
        used = isinstance(element, se.Use) or (isinstance(element, se.Group)
                                               and _INSTANCE in element.values)
        if used and element.id:
            for shape in element.select(lambda e: isinstance(e, se.Shape)):
                names.setdefault(id(shape), element.id)
    return names


def _parse(path: Path) -> tuple[se.SVG, Counter[str]]:
    """The parsed document, put as a browser draws it (:func:`~sgmo.inputs.svgtree.
    as_browsers_draw`; what that leaves undrawn comes with it) and with symbols placed
    (:func:`_inline_symbols`), or an InputError saying why the file cannot be one."""
    source = str(path)
    try:
        if path.stat().st_size == 0:
            raise InputError("the file is empty", source=source)
        tree = ElementTree.parse(source)
        # The root must be <svg>: svgelements reads any XML and fails obscurely otherwise.
        if tag_name(tree.getroot()) != "svg":
            raise InputError(f"not an SVG file (its root element is <{tree.getroot().tag}>)",
                             source=source)
        changed, undrawn = as_browsers_draw(tree.getroot(), source=source)
        if _inline_symbols(tree, source=source) or changed:
            rewritten = io.BytesIO(ElementTree.tostring(tree.getroot()))
            return se.SVG.parse(rewritten, reify=False, ppi=se.DEFAULT_PPI), undrawn
        # shapes keep their transforms, which :func:`_pieces` applies
        return se.SVG.parse(source, reify=False, ppi=se.DEFAULT_PPI), undrawn
    except OSError as exc:
        raise InputError(f"cannot read the file ({exc.strerror})", source=source) from None
    except ElementTree.ParseError as exc:
        raise InputError(f"not an SVG file (XML error: {exc})", source=source) from None


def _inline_symbols(tree: ElementTree.ElementTree, *, source: str) -> bool:
    """Replace, in place, every ``<use>`` of a ``<symbol>`` with a ``viewBox`` by a group
    holding a copy of the symbol's content, placed as :func:`_symbol_transform` says:
    svgelements places such a symbol's content unscaled, so its parts would come out the
    wrong size, silently (a 20 mm symbol drawn in a 10-unit box read as 10 mm). Uses
    inside symbols are replaced too, in the copies as in the definitions. Every symbol
    is in a ``<defs>`` already (:func:`~sgmo.inputs.svgtree.as_browsers_draw`:
    svgelements draws a ``<symbol>`` itself, which a browser never does).

    Returns
    -------
    bool
        Whether anything changed (the tree must then be handed on, not the file).

    Raises
    ------
    InputError
        Naming the symbol: one that cannot be placed (:func:`_symbol_transform`), or more
        than :data:`MAX_SYMBOL_INSTANCES` instances. (A symbol that uses itself is no
        more: :func:`~sgmo.inputs.svgtree.as_browsers_draw` took out the use.)
    """
    root = tree.getroot()
    boxed = {el.get("id"): el for el in root.iter()
             if tag_name(el) == "symbol" and el.get("viewBox") is not None and el.get("id")}
    placed: set[str] = set()
    instances = 0
    # a stack, not recursion, for deep trees
    stack = [root]
    while stack:
        element = stack.pop()
        for index, child in enumerate(list(element)):
            ref = href(child) if tag_name(child) == "use" else ""
            if ref not in boxed:
                stack.append(child)
                continue
            placed.add(ref)
            instances += 1
            if instances > MAX_SYMBOL_INSTANCES:
                raise InputError(f"more than {MAX_SYMBOL_INSTANCES} symbol instances, the "
                                 f"last of <symbol id={ref!r}>", source=source)
            group = _instance(child, boxed[ref], ref=ref, source=source)
            element[index] = group
            stack.append(group)
    return bool(placed)


def _instance(use: ElementTree.Element, symbol: ElementTree.Element, *, ref: str,
              source: str) -> ElementTree.Element:
    """The group a ``<use>`` of ``symbol`` draws: the use's own attributes but its
    placement, under the use's transform and the placement; inside it the symbol's
    presentation attributes on a group of a copy of its content."""
    ns = use.tag[:-len(tag_name(use))]  # "{namespace}" or ""
    outer = ElementTree.Element(ns + "g", {k: v for k, v in use.attrib.items()
                                           if k.rpartition("}")[2] not in USE_PLACEMENT})
    placement = _symbol_transform(use, symbol, ref=ref, source=source)
    outer.set("transform", f"{use.get('transform', '')} {placement}".strip())
    outer.set(_INSTANCE, ref)
    inner = ElementTree.SubElement(outer, ns + "g", {k: v for k, v in symbol.attrib.items()
                                                     if k not in SYMBOL_VIEWPORT})
    inner.extend(copy.deepcopy(child) for child in symbol)
    outer.tail = use.tail
    return outer


def _symbol_transform(use: ElementTree.Element, symbol: ElementTree.Element, *, ref: str,
                      source: str) -> str:
    """The transform (SVG syntax, in the ``<use>``'s user units) that maps the symbol's
    viewBox into the box of the ``<use>``: at its ``x``/``y`` (default 0), of its
    ``width``/``height``, else the symbol's, scaled as the symbol's
    ``preserveAspectRatio`` says (default ``xMidYMid meet``).

    Raises
    ------
    InputError
        Naming the symbol: no width or height on either, a length in ``%`` or font units,
        a size not positive, a malformed viewBox or ``preserveAspectRatio``, or ``slice``
        where it would crop the symbol.
    """
    vx, vy, vw, vh = _view_box(symbol, ref=ref, source=source)
    width, height = (_user_length(use, name, ref=ref, source=source)
                     for name in ("width", "height"))
    # The use's size overrides the symbol's, each dimension apart (SVG 2).
    width = _user_length(symbol, "width", ref=ref, source=source) if width is None else width
    height = (_user_length(symbol, "height", ref=ref, source=source) if height is None
              else height)
    if width is None or height is None:
        raise InputError(f"a <use> of <symbol id={ref!r}> with a viewBox has no width or "
                         "height (nor has the symbol): give the <use> its size, or unlink "
                         "the symbol in the editor (Inkscape: Edit > Clone > Unlink Clone)",
                         source=source)
    if width <= 0 or height <= 0:
        raise InputError(f"a <use> of <symbol id={ref!r}> is {width:g} x {height:g} user "
                         "units: it draws nothing", source=source)
    sx, sy = width / vw, height / vh
    raw = symbol.get("preserveAspectRatio")
    align, mode = _aspect(raw, ref=ref, source=source)
    fx = fy = 0.0
    if align != "none":
        if mode == "slice" and not math.isclose(sx, sy, rel_tol=1e-12):
            # slice fills the box and crops what overflows: a clip this reader cannot make
            raise InputError(f"<symbol id={ref!r}> has preserveAspectRatio {raw!r}: slice "
                             "crops it to the box of its <use>, which this reader cannot do; "
                             "unlink the symbol in the editor", source=source)
        sx = sy = min(sx, sy)
        fx, fy = ALIGNMENTS[align]
    x = _user_length(use, "x", ref=ref, source=source) or 0.0
    y = _user_length(use, "y", ref=ref, source=source) or 0.0
    tx = x - vx * sx + fx * (width - vw * sx)
    ty = y - vy * sy + fy * (height - vh * sy)
    return f"translate({tx!r} {ty!r}) scale({sx!r} {sy!r})"


def _view_box(symbol: ElementTree.Element, *, ref: str, source: str
              ) -> tuple[float, float, float, float]:
    """A symbol's viewBox ``(min-x, min-y, width, height)``, user units.

    Raises
    ------
    InputError
        Not four numbers, or a width or height not positive."""
    raw = symbol.get("viewBox", "")
    try:
        box = [float(v) for v in re.split(r"[\s,]+", raw.strip())]
    except ValueError:
        box = []
    if len(box) != 4 or not all(math.isfinite(v) for v in box) or min(box[2:]) <= 0:
        raise InputError(f"<symbol id={ref!r}> has viewBox {raw!r}, not four numbers with a "
                         "positive width and height", source=source)
    return box[0], box[1], box[2], box[3]


def _aspect(raw: str | None, *, ref: str, source: str) -> tuple[str, str]:
    """``preserveAspectRatio`` as ``(align, meet-or-slice)``; ``("xMidYMid", "meet")``
    when not given.

    Raises
    ------
    InputError
        A value SVG does not define."""
    words = (raw or "").split()
    if words[:1] == ["defer"]:  # only for images: ignored elsewhere
        words = words[1:]
    align = words[0] if words else "xMidYMid"
    mode = words[1] if len(words) > 1 else "meet"
    if (len(words) > 2 or (align != "none" and align not in ALIGNMENTS)
            or mode not in ("meet", "slice")):
        raise InputError(f"<symbol id={ref!r}> has preserveAspectRatio {raw!r}, not 'none' or "
                         "an alignment such as 'xMidYMid' with 'meet'", source=source)
    return align, mode


def _user_length(element: ElementTree.Element, name: str, *, ref: str, source: str
                 ) -> float | None:
    """An attribute as a length in user units (absolute units at 96 px per inch, as CSS
    has them), or ``None`` when absent or ``auto``.

    Raises
    ------
    InputError
        A length in ``%``, ``em`` or ``ex``: relative to a viewport or a font this reader
        does not follow."""
    raw = element.get(name)
    if raw is None or raw.strip() in ("", "auto"):
        return None
    value = se.Length(raw.strip()).value(ppi=se.DEFAULT_PPI)
    if isinstance(value, se.Length) or not math.isfinite(value):
        raise InputError(f"a <use> of <symbol id={ref!r}> has {name} {raw!r}, which this "
                         "reader cannot resolve: give it in user units or mm", source=source)
    return float(value)


def _pieces(shape: se.Shape, *, error_px: float, height_px: float, name: str | None
            ) -> list[Piece]:
    """One piece per subpath of the shape, in mm with y up, each called ``name``.

    The shape's transform (its own, its groups' and the viewBox's) is applied by
    svgelements where it keeps arcs arcs (its linear part has orthogonal columns: scales,
    turns, mirrors); a shear (``skewX``, most ``matrix``) it would fold into arcs of the
    wrong ellipse (a skewed circle crossed itself, a skewed arc was 13 % off in area), so
    then the curves are sampled where they are drawn and the points moved, at a chord
    error shrunk by the transform's largest stretch."""
    path = se.Path(_corners_clamped(shape))
    m = path.transform
    a, b, c, d, e, f = (float(v) for v in (m.a, m.b, m.c, m.d, m.e, m.f))
    squares = a * a + b * b + c * c + d * d
    sheared = abs(a * c + b * d) > _ORTHOGONAL * squares
    if sheared:
        # the largest singular value of [[a, c], [b, d]], in closed form
        det = a * d - b * c
        error_px /= math.sqrt(0.5 * (squares + math.sqrt(max(squares ** 2 - 4 * det ** 2,
                                                               0.0))))
    else:
        path.reify()
    pieces = []
    for subpath in path.as_subpaths():
        segments = [seg for seg in subpath
                    if not isinstance(seg, se.Move) and seg.start != seg.end]
        if not segments:
            continue
        chunks = [np.array([[segments[0].start.x, segments[0].start.y]])]
        flags, circles = [], []
        for seg in segments:
            pts, smooth, circle = _sample(seg, error_px=error_px)
            chunks.append(pts[1:])
            flags.append(np.full(len(pts) - 1, smooth))
            circles.append(circle)
        pts = np.concatenate(chunks)
        if sheared:
            # an affine image of a circle is no circle: none is kept
            x, y = pts[:, 0], pts[:, 1]
            pts, circles = np.column_stack([a * x + c * y + e, b * x + d * y + f]), [None]
        pts = pts / PX_PER_MM
        pts[:, 1] = height_px / PX_PER_MM - pts[:, 1]
        circle = common_circle(circles)
        if circle is not None:
            cx, cy, r = (v / PX_PER_MM for v in circle)
            circle = (cx, height_px / PX_PER_MM - cy, r)
        pieces.append(Piece(pts, np.concatenate(flags), circle, name))
    return pieces


def _corners_clamped(shape: se.Shape) -> se.Shape:
    """The shape, a ``<rect>``'s corner radii made at most half its width and height, in
    place (SVG 1.1, 9.2): svgelements clamps them only where they and the sides share a
    unit (``ry="4mm"`` on a rect 30 units high was drawn unclamped and crossed itself)."""
    if isinstance(shape, se.Rect) and shape.rx and shape.ry:
        shape.rx = min(shape.rx, abs(shape.width) / 2)
        shape.ry = min(shape.ry, abs(shape.height) / 2)
    return shape


def _fill_rule(shape: se.Shape) -> Literal["nonzero", "evenodd"]:
    """The shape's ``fill-rule`` as svgelements resolves it (its attribute, style or CSS
    class, else an ancestor's); ``nonzero``, SVG's default, when none is given."""
    value = shape.values.get("fill-rule")
    return "evenodd" if str(value).strip().lower() == "evenodd" else "nonzero"


def _filled(pieces: list[Piece], *, rule: Literal["nonzero", "evenodd"]) -> list[Piece]:
    """The pieces of one shape as rings that nest even-odd to what ``rule`` fills.

    Under ``evenodd`` they are unchanged (:func:`~.rings.assemble` nests even-odd). Under
    ``nonzero`` the closed subpaths that do not separate filled from unfilled are
    dropped: with them gone, material and holes alternate at each ring left, so even-odd
    nesting of the rest draws what ``nonzero`` fills. Open pieces are kept as they are."""
    if rule == "evenodd":
        return pieces
    closed = [k for k, p in enumerate(pieces)
              if len(p.points) >= 4 and np.array_equal(p.points[0], p.points[-1])]
    if len(closed) < 2:
        return pieces
    absorbed = {closed[k] for k in _absorbed([pieces[k].points for k in closed])}
    return [p for k, p in enumerate(pieces) if k not in absorbed]


def _absorbed(rings: list[np.ndarray]) -> list[int]:
    """The rings (closed ``(m, 2)`` points, y up) of one shape that the nonzero rule fills
    on both sides: the winding number just outside a ring is the sum of the orientations
    (+1 or -1) of the rings around it, just inside it adds its own, and the ring bounds
    material only where one of the two is zero.

    Rings that cross themselves or another, or repeat one, are not judged (none is
    returned): :func:`~.rings.assemble` refuses or nests them as it always has.
    """
    if not all(shapely.LinearRing(r).is_simple for r in rings):
        return []
    # The y flip turns every ring round at once, which leaves zero windings zero: the
    # signs as drawn (y down) or as read give the same answer; these are as drawn.
    signs = [-int(np.sign(np.sum(r[:-1, 0] * r[1:, 1] - r[1:, 0] * r[:-1, 1])))
             for r in rings]
    shapes = [ShapelyPolygon(r) for r in rings]
    around: list[list[int]] = [[] for _ in rings]  # around[k]: the rings that contain ring k
    for a, b in zip(*shapely.STRtree(shapes).query(shapes, predicate="intersects"),
                    strict=True):
        if a == b:
            continue
        if shapes[b].contains(shapes[a]):
            if shapes[a].contains(shapes[b]):
                return []
            around[a].append(int(b))
        elif not (shapes[a].contains(shapes[b]) or shapes[a].touches(shapes[b])):
            return []
    absorbed = []
    for k, sign in enumerate(signs):
        outside = sum(signs[j] for j in around[k])
        if sign and (outside != 0) == (outside + sign != 0):
            absorbed.append(k)
    return absorbed


def _sample(seg: se.PathSegment, *, error_px: float
            ) -> tuple[np.ndarray, bool, tuple[float, float, float] | None]:
    """A segment's points (px, ends included), whether it is a curve, and its circle."""
    if isinstance(seg, se.Line | se.Close):
        return np.array([[seg.start.x, seg.start.y], [seg.end.x, seg.end.y]]), False, None
    if isinstance(seg, se.Arc) and seg.is_circular():
        # An arc's parameter is linear in angle: sample it at the closed-form step.
        count = arc_segments(seg.rx, seg.sweep, chord_error=error_px)
        pts = seg.npoint(np.linspace(0.0, 1.0, count + 1))
        circle = (seg.center.x, seg.center.y, seg.rx)
    else:
        pts, circle = sample_curve(seg.npoint, chord_error=error_px), None
    pts[0], pts[-1] = (seg.start.x, seg.start.y), (seg.end.x, seg.end.y)
    return pts, True, circle


def _unique_names(outlines: tuple[Outline, ...]) -> tuple[Outline, ...]:
    """Outlines whose element drew several parts get ``id-1``, ``id-2``, ..."""
    counts = Counter(o.name for o in outlines if o.name is not None)
    seen: Counter[str] = Counter()
    renamed = []
    for o in outlines:
        if o.name is not None and counts[o.name] > 1:
            seen[o.name] += 1
            o = replace(o, name=f"{o.name}-{seen[o.name]}")
        renamed.append(o)
    return tuple(renamed)
