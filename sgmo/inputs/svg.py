"""Read flat parts from an SVG drawing with svgelements.

Contract: every rendered shape (path, rect, circle, ellipse, polygon, polyline, line), with
its transforms and the root's ``width``/``height``/``viewBox`` applied, is converted to mm
(1 px = 1/96 in, as CSS and svgelements have it) with y flipped to point up. Each closed
outline not inside another is a part's exterior and the outlines directly inside it are
its holes (even-odd nesting, also across elements: a path with an inner subpath is a part
with a hole). Subpaths that end where others start are joined; strokes that stay open,
raster images and text are ignored and counted in ``healed``.

A part's name is its element's ``id`` (``id-1``, ``id-2``, ... when one element draws
several parts), else ``None``. Curves (arcs, Béziers) are sampled so that the true curve is
within the chord error (mm) of each chord; ``circle`` is set for a circle, or an ellipse
whose radii the transforms leave equal.

Raises :class:`~sgmo.errors.InputError` (one line) for an unreadable, empty or non-SVG file,
a file without a closed outline, and outlines without area or crossing themselves or each
other.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import replace
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import svgelements as se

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

__all__ = ["read_svg"]

#: Pixels per mm as svgelements resolves ``mm`` lengths (96 px per inch, its rounding:
#: 3.7795296), so that a drawing sized in mm reads back exactly; px and inch sizes are off
#: by that rounding, 5e-7 relative.
PX_PER_MM = se.Length("1mm").value(ppi=se.DEFAULT_PPI)

#: Elements that draw something but never an outline, by the name ``healed`` gives them.
IGNORED = {se.Image: "images", se.Text: "texts"}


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
    svg = _parse(path)
    error_px = chord_error * PX_PER_MM
    pieces: list[Piece] = []
    ignored: Counter[str] = Counter()
    for element in svg.elements():
        kind = next((name for cls, name in IGNORED.items() if isinstance(element, cls)), None)
        if kind:
            ignored[kind] += 1
        elif isinstance(element, se.Shape) and element.values.get("visibility") in (
                "hidden", "collapse"):
            # drawn nowhere, as display: none (which svgelements leaves out itself)
            ignored["hidden shapes"] += 1
        elif isinstance(element, se.Shape):
            pieces.extend(_pieces(element, error_px=error_px, height_px=float(svg.height)))
    healed = ignored_note(ignored)
    outlines, joined = assemble(pieces, source=source, open_chains="ignore")
    return ReadResult(_unique_names(outlines), tuple(healed) + joined)


def _parse(path: Path) -> se.SVG:
    """The parsed document, or an InputError saying why the file cannot be one."""
    source = str(path)
    try:
        if path.stat().st_size == 0:
            raise InputError("the file is empty", source=source)
        tree = ElementTree.parse(source)
        # The root must be <svg>: svgelements reads any XML and fails obscurely otherwise.
        if _name(tree.getroot()) != "svg":
            raise InputError(f"not an SVG file (its root element is <{tree.getroot().tag}>)",
                             source=source)
        _check_symbols(tree, source=source)
        return se.SVG.parse(source, reify=True, ppi=se.DEFAULT_PPI)
    except OSError as exc:
        raise InputError(f"cannot read the file ({exc.strerror})", source=source) from None
    except ElementTree.ParseError as exc:
        raise InputError(f"not an SVG file (XML error: {exc})", source=source) from None


def _name(element: ElementTree.Element) -> str:
    """An element's tag without its namespace."""
    return element.tag.rpartition("}")[2]


def _check_symbols(tree: ElementTree.ElementTree, *, source: str) -> None:
    """Refuse a ``<use>`` of a ``<symbol>`` with a ``viewBox``: svgelements places the
    symbol's content unscaled, so its parts would come out the wrong size, silently (a
    20 mm symbol drawn in a 10-unit box read as 10 mm).

    Raises
    ------
    InputError
        Naming the symbol."""
    boxed = {el.get("id") for el in tree.iter()
             if _name(el) == "symbol" and el.get("viewBox") is not None}
    for el in tree.iter():
        if _name(el) != "use":
            continue
        ref = next((v for k, v in el.attrib.items() if k.rpartition("}")[2] == "href"), "")
        if ref.removeprefix("#") in boxed:
            raise InputError(f"a <use> of <symbol id={ref.removeprefix('#')!r}> with a "
                             "viewBox, which this reader would place unscaled; unlink the "
                             "symbol in the editor (Inkscape: Edit > Clone > Unlink Clone)",
                             source=source)


def _pieces(shape: se.Shape, *, error_px: float, height_px: float) -> list[Piece]:
    """One piece per subpath of the shape, in mm with y up."""
    path = se.Path(shape)
    path.reify()  # apply the transforms svgelements could not fold into the shape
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
        pts = np.concatenate(chunks) / PX_PER_MM
        pts[:, 1] = height_px / PX_PER_MM - pts[:, 1]
        circle = common_circle(circles)
        if circle is not None:
            cx, cy, r = (v / PX_PER_MM for v in circle)
            circle = (cx, height_px / PX_PER_MM - cy, r)
        pieces.append(Piece(pts, np.concatenate(flags), circle, shape.id))
    return pieces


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
