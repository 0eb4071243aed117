"""Object sets: the planner's input, read from JSON and validated.

Input format (units converted to mm here, the only place they are)::

    {"units": "mm", "name": "optional", "note": "optional", "height": 10,
     "objects": [{"id": "tri-1", "vertices": [[0, 0], [30, 0], [15, 26]], "height": 10}]}
"""

from __future__ import annotations

import difflib
import itertools
import json
import math
import unicodedata
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import shapely
import shapely.ops
from shapely.geometry import Polygon as ShapelyPolygon

from .errors import InputError, InvalidPolygonError
from .geometry import Polygon, clean_vertices
from .tolerance import MIN_HEIGHT_MM, Tolerances

__all__ = [
    "DEFAULT_HEIGHT_MM",
    "MAX_COORDINATE_MM",
    "MAX_PARTS",
    "OBJECT_KEYS",
    "SET_KEYS",
    "UNITS_TO_MM",
    "ObjectSet",
    "Part",
    "check_keys",
    "check_part_count",
    "load_object_set",
    "object_count",
    "parse_object_set",
    "read_json",
    "unit_mm",
]

#: Unit names accepted in the input and their size in mm.
UNITS_TO_MM = {"mm": 1.0, "cm": 10.0, "in": 25.4}


def unit_mm(units: object, *, source: str | None) -> float:
    """The size in mm of a unit of :data:`UNITS_TO_MM`.

    Raises
    ------
    InputError
        Another unit, named with ``source``.
    """
    if units not in UNITS_TO_MM:
        raise InputError(f"units {units!r} unknown (use one of {', '.join(UNITS_TO_MM)})",
                         source=source)
    return UNITS_TO_MM[units]

#: Part height when neither the object nor the set gives one, mm.
DEFAULT_HEIGHT_MM = 10.0

#: Coordinates and heights beyond 10 m are a unit mistake, not a part for a printed gripper.
MAX_COORDINATE_MM = 10_000.0

#: Parts one set may hold: 50 mixed parts plan in about half a minute, and a count of a
#: billion copies (or of 400 digits) would fill the memory before any other check.
MAX_PARTS = 1000


@dataclass(frozen=True)
class Part:
    """One prism to be held.

    Attributes
    ----------
    id : str
        Unique, non-empty.
    polygon : Polygon
        Its outline in its own frame, mm, counter-clockwise, cleaned.
    height : float, mm
    holes : tuple of (k, 2) float arrays, mm
        Through-holes in the same frame, clockwise: cut through the part's file; a pin
        may stand in one wide enough for it (:mod:`sgmo.candidates`).
    solid : (vertices (V, 3) float mm, faces (F, 3) int) or None
        The real part, for a mesh input, in the same frame resting on z = 0: the output
        carries it instead of a prism of the outline.
    """

    id: str
    polygon: Polygon
    height: float
    holes: tuple[np.ndarray, ...] = ()
    solid: tuple[np.ndarray, np.ndarray] | None = None


@dataclass(frozen=True)
class ObjectSet:
    """A validated set of parts; ``tol`` are its size-relative tolerances. ``healed``: what
    the readers healed, one phrase each; ``unitless``: the files that state no unit of
    length, read in the one assumed (``--units``)."""

    name: str
    parts: tuple[Part, ...]
    note: str = ""
    healed: tuple[str, ...] = ()
    unitless: tuple[str, ...] = ()

    @cached_property
    def tol(self) -> Tolerances:
        return Tolerances.for_polygons([p.polygon.vertices for p in self.parts])

    @classmethod
    def from_vertices(
        cls, name: str, outlines: dict[str, Any], *, height: float = DEFAULT_HEIGHT_MM,
        source: str | None = None
    ) -> ObjectSet:
        """A set from ``{id: (n, 2) vertices in mm}``, cleaned and checked; ``source``: the
        file the outlines came from, for messages (default: ``name``).

        Raises
        ------
        InvalidPolygonError
            Naming the source and the object whose outline is unusable.
        """
        source = source or name
        arrays = {k: np.asarray(v, dtype=float) for k, v in outlines.items()}
        if not arrays:
            raise InputError("the set has no objects", source=source)
        tol = Tolerances.for_polygons(list(arrays.values()))
        parts = []
        for pid, pts in arrays.items():
            try:
                verts = clean_vertices(pts, distance_tol=tol.distance)
            except InvalidPolygonError as err:
                raise InvalidPolygonError(err.problem, source=source, object_id=pid) from None
            parts.append(Part(pid, Polygon(verts), height))
        return cls(name=name, parts=tuple(parts))


def load_object_set(path: str | Path) -> ObjectSet:
    """Read and validate an object-set JSON file.

    Raises
    ------
    InputError
        Missing or unreadable file, broken JSON, or anything :func:`parse_object_set` rejects.
    """
    path = Path(path)
    return parse_object_set(read_json(path), source=str(path), default_name=path.stem)


def read_json(path: Path) -> Any:
    """The decoded JSON of ``path`` (NaN and infinities refused, and a key given twice in
    one object: JSON readers keep the last silently, and which was meant is the user's to
    say).

    Raises
    ------
    InputError
        Missing or unreadable file, broken JSON, or a key given twice.
    """
    try:
        # utf-8-sig: Windows editors (Notepad, Excel's exports) open the file with a
        # byte-order mark, which JSON forbids and every JSON reader of a CAD tool skips
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise InputError("no such file", source=str(path)) from None
    except UnicodeDecodeError as err:
        byte = err.object[err.start]
        raise InputError(f"is not UTF-8 text (byte {err.start + 1} is 0x{byte:02x}): a JSON "
                         "file is UTF-8; save it so from the editor", source=str(path)
                         ) from None
    except OSError as err:
        raise InputError(f"cannot read the file ({err.__class__.__name__})",
                         source=str(path)) from None
    try:
        data = json.loads(text, parse_constant=_reject_constant,
                          object_pairs_hook=_once_each)
    except json.JSONDecodeError as err:
        raise InputError(f"broken JSON: {err.msg} at line {err.lineno} column {err.colno}",
                         source=str(path)) from None
    except ValueError as err:
        raise InputError(str(err), source=str(path)) from None
    return data


def _once_each(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """A decoded JSON object whose keys each come once, else ValueError naming the key."""
    seen: dict[str, Any] = {}
    for key, value in pairs:
        if key in seen:
            raise ValueError(f"key {key!r} is given twice in one object; keep the one meant")
        seen[key] = value
    return seen


def _reject_constant(name: str) -> float:
    raise ValueError(f"{name} is not a number this tool accepts")


def parse_object_set(data: Any, *, source: str, default_name: str = "objects") -> ObjectSet:
    """Validate decoded JSON and convert it to an :class:`ObjectSet` in mm.

    Raises
    ------
    InputError, InvalidPolygonError
        With the source, the object id (or its index) and what is wrong.
    """
    if not isinstance(data, dict):
        raise InputError("the top level must be an object with an 'objects' list", source=source)
    check_keys(data, SET_KEYS, source=source, object_id=None)
    scale = unit_mm(data.get("units", "mm"), source=source)
    name = data.get("name", default_name)
    if not isinstance(name, str) or not name.strip():
        raise InputError("'name' must be a non-empty string", source=source)
    _check_text(name, what="'name'", source=source)
    set_height = _height(data.get("height", DEFAULT_HEIGHT_MM / scale), scale,
                         source=source, object_id=None)
    objects = data.get("objects")
    if not isinstance(objects, list) or not objects:
        raise InputError("'objects' must be a non-empty list", source=source)
    outlines: dict[str, np.ndarray] = {}
    heights: dict[str, float] = {}
    holes: dict[str, tuple[np.ndarray, ...]] = {}
    solids: dict[str, Any] = {}
    total = 0
    for index, obj in enumerate(objects):
        given, verts, height, inner, count = _parse_object(obj, index, scale, set_height,
                                                           source=source)
        total += count
        check_part_count(total, source=source)
        _check_text(given, what="id", source=source, object_id=given)
        for pid in [given] if count == 1 else [f"{given}-{k + 1}" for k in range(count)]:
            if pid in outlines:
                raise InputError("duplicate id", source=source, object_id=pid)
            outlines[pid], heights[pid], holes[pid] = verts, height, inner
            solids[pid] = obj.get(SOLID_KEY)
    parsed = ObjectSet.from_vertices(name, outlines, source=source)
    parts = tuple(Part(p.id, p.polygon, heights[p.id],
                       _holes(p.polygon, holes[p.id], source=source, object_id=p.id),
                       _solid(solids[p.id]))
                  for p in parsed.parts)
    note = data.get("note", "")
    return ObjectSet(name=name, parts=parts, note=note if isinstance(note, str) else "")


def _misplaced(outline: Polygon, holes: list[np.ndarray]) -> str:
    """Which hole (0-based, as in the JSON) is out of place, and how: outside the
    outline or across it, inside another hole, or across another."""
    shape = ShapelyPolygon(outline.vertices)
    rings = [ShapelyPolygon(h) for h in holes]
    for k, ring in enumerate(rings):
        if not shape.contains(ring):
            return f"hole {k} is not inside its outline (it lies outside it or crosses it)"
        if ring.exterior.intersection(shape.exterior).length > 0:
            return f"hole {k} runs along its outline: the wall between them has no width"
    for k, j in itertools.combinations(range(len(rings)), 2):
        if rings[k].contains(rings[j]) or rings[j].contains(rings[k]):
            inner, outer = (j, k) if rings[k].contains(rings[j]) else (k, j)
            return (f"hole {inner} lies inside hole {outer}: the material around it would "
                    "float free; a part inside a hole is a part of its own")
        if rings[k].intersection(rings[j]).area > 0 or \
                rings[k].exterior.intersection(rings[j].exterior).length > 0:
            return f"holes {k} and {j} cross each other or run along each other"
    return "its holes are not inside it, or cross each other"


#: The key under which :mod:`sgmo.inputs` hands a mesh part's solid to the parser, in
#: memory (not part of the file format: a file's value there is ignored).
SOLID_KEY = "_solid"


def _solid(value: Any) -> tuple[np.ndarray, np.ndarray] | None:
    """A ``(vertices, faces)`` pair of arrays, or ``None`` for anything else."""
    if (isinstance(value, tuple) and len(value) == 2
            and all(isinstance(a, np.ndarray) for a in value)):
        return value
    return None


def _holes(outline: Polygon, rings: tuple[np.ndarray, ...], *, source: str, object_id: str
           ) -> tuple[np.ndarray, ...]:
    """Holes cleaned, clockwise, and checked: inside the outline, apart from each other."""
    tol = Tolerances.for_polygons([outline.vertices])
    out = []
    for k, ring in enumerate(rings):
        try:
            out.append(clean_vertices(ring, distance_tol=tol.distance)[::-1].copy())
        except InvalidPolygonError as err:
            raise InvalidPolygonError(f"hole {k} {err.problem}", source=source,
                                      object_id=object_id) from None
    if out and not ShapelyPolygon(outline.vertices, out).is_valid:
        raise InvalidPolygonError(_misplaced(outline, out), source=source,
                                  object_id=object_id)
    pinch = _pinch(outline.vertices, out, tol.distance)
    if pinch is not None:
        raise InvalidPolygonError(
            f"a hole touches its outline or another hole at ({pinch[0]:.6g}, "
            f"{pinch[1]:.6g}): the part would be pinched to a point there (no solid can be "
            "printed or written so); move the hole off or open it out", source=source,
            object_id=object_id)
    return tuple(out)


def _pinch(exterior: np.ndarray, holes: list[np.ndarray], within: float
           ) -> tuple[float, float] | None:
    """A point (mm) where a hole comes within ``within`` of the outline or of another
    hole, or ``None``. A polygon may touch itself at a point and stay valid, but its
    solid is then two bodies sharing an edge, which no STL keeps closed."""
    rings = [shapely.LinearRing(exterior), *(shapely.LinearRing(h) for h in holes)]
    for i, j in itertools.combinations(range(len(rings)), 2):
        if rings[i].distance(rings[j]) <= within:
            near = shapely.ops.nearest_points(rings[i], rings[j])[0]
            return float(near.x), float(near.y)
    return None


def _check_text(text: str, *, what: str, source: str, object_id: str | None = None) -> None:
    """Refuse a name with a control character (Unicode category Cc: NUL, tab, newline,
    escape, DEL, ...) or a lone surrogate (Cs, which no UTF-8 file holds). An id is
    engraved on its part and written into the 3MF, whose XML holds no NUL or other C0
    control, a set's name names its output folder, and a tab or newline would break
    either's one-line name in the report and the summary. Every reader's ids pass here;
    other characters (``部品``, accents, ``/``) are kept: a file name is made safe where
    it is written.

    Raises
    ------
    InputError
        Naming ``what`` and the first such character, by its code point.
    """
    bad = next((k for k, c in enumerate(text) if unicodedata.category(c) in ("Cc", "Cs")),
               None)
    if bad is not None:
        raise InputError(f"{what} has a control character (U+{ord(text[bad]):04X}) at "
                         f"position {bad + 1}: a name is one printable line, engraved on "
                         "its part and written to the 3MF", source=source,
                         object_id=object_id)


def _parse_object(
    obj: Any, index: int, scale: float, set_height: float, *, source: str
) -> tuple[str, np.ndarray, float, tuple[np.ndarray, ...], int]:
    """An object's id, outline and height (mm), holes and ``count`` (copies, ``id-1``,
    ``id-2``, ... where more than one)."""
    label = f"#{index + 1}"
    if not isinstance(obj, dict):
        raise InputError("must be an object with 'id' and 'vertices'", source=source,
                         object_id=label)
    pid = obj.get("id")
    if not isinstance(pid, str) or not pid.strip():
        raise InputError("'id' must be a non-empty string", source=source, object_id=label)
    check_keys(obj, OBJECT_KEYS, source=source, object_id=pid)
    count = object_count(obj, source=source, object_id=pid)
    points = _ring(obj.get("vertices"), "'vertices'", scale, source=source, object_id=pid)
    holes = obj.get("holes", [])
    if not isinstance(holes, list):
        raise InputError("'holes' must be a list of rings", source=source, object_id=pid)
    inner = tuple(_ring(h, f"hole {k}", scale, source=source, object_id=pid)
                  for k, h in enumerate(holes))
    height = _height(obj.get("height", set_height / scale), scale, source=source,
                     object_id=pid)
    return pid, points, height, inner, count


def _height(value: Any, scale: float, *, source: str, object_id: str | None) -> float:
    """A part height (:func:`_length`, mm) of at least :data:`~sgmo.tolerance.MIN_HEIGHT_MM`."""
    height = _length(value, scale, "height", source=source, object_id=object_id)
    if height < MIN_HEIGHT_MM:
        raise InputError(f"height {height:.3g} mm is below the {MIN_HEIGHT_MM:g} mm of one "
                         "printed layer, which a pin needs to stand on", source=source,
                         object_id=object_id)
    return height


#: The keys of an object set, and of each of its objects (``file`` entries are read by
#: :func:`sgmo.inputs.load_object_set`). Any other key is refused, naming the closest of
#: these: a ``"unit"`` or ``"hole"`` ignored would plan a part 25 times too small, or
#: without its hole. Keys starting with ``_`` are comments, and ignored.
SET_KEYS = ("name", "units", "height", "objects", "note")
OBJECT_KEYS = ("id", "vertices", "holes", "height", "count", "file")


def object_count(obj: dict, *, source: str, object_id: str) -> int:
    """How many copies an object asks for (its ``count``, 1 where none is given).

    Raises
    ------
    InputError
        A ``count`` that is no whole number from 1 (``true`` is none).
    """
    count = obj.get("count", 1)
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise InputError(f"'count' must be a whole number from 1, not {count!r}",
                         source=source, object_id=object_id)
    check_part_count(count, source=source, object_id=object_id)
    return count


def check_part_count(count: int, *, source: str, object_id: str | None = None) -> None:
    """Refuse ``count`` parts (of one object, or a whole set) above :data:`MAX_PARTS`.

    Raises
    ------
    InputError
        Naming the count (its digits, if it is long) and the limit.
    """
    if count > MAX_PARTS:
        said = f"{count} parts are" if count < 10**12 else \
            f"a count of {len(str(count))} digits is"
        raise InputError(f"{said} more than the {MAX_PARTS} parts one set may hold; plan "
                         "fewer at a time", source=source, object_id=object_id)


def check_keys(entry: dict, known: tuple[str, ...], *, source: str,
               object_id: str | None) -> None:
    """Refuse a key of ``entry`` not in ``known`` (:data:`SET_KEYS`, :data:`OBJECT_KEYS`).

    Raises
    ------
    InputError
        Naming the key, the closest known one and every known one.
    """
    unknown = [k for k in entry if not (isinstance(k, str) and k.startswith("_"))
               and k not in known]
    if unknown:
        key = unknown[0]
        near = difflib.get_close_matches(str(key).lower(), known, n=1, cutoff=0.6)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        raise InputError(f"unknown key {key!r}{hint}; the keys are {', '.join(known)}",
                         source=source, object_id=object_id)


def _ring(raw: Any, what: str, scale: float, *, source: str, object_id: str) -> np.ndarray:
    """A list of ``[x, y]`` in the input's unit as an ``(n, 2)`` array in mm."""
    if not isinstance(raw, list) or len(raw) < 3:
        raise InvalidPolygonError(f"{what} must be a list of at least 3 [x, y] points",
                                  source=source, object_id=object_id)
    points = []
    for k, vertex in enumerate(raw):
        if (not isinstance(vertex, list) or len(vertex) != 2
                or not all(_is_number(c) for c in vertex)):
            raise InputError(f"{what}: vertex {k} must be [x, y] with two numbers",
                             source=source, object_id=object_id)
        points.append([_length(c, scale, f"vertex {k}", source=source, object_id=object_id,
                               signed=True) for c in vertex])
    return np.array(points)


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _length(value: Any, scale: float, what: str, *, source: str, object_id: str | None,
            signed: bool = False) -> float:
    """A finite length in the input's unit, converted to mm and bounded by 10 m."""
    try:
        number = float(value) if _is_number(value) else math.nan
    except OverflowError:  # an integer of hundreds of digits, which JSON allows
        raise InputError(f"{what} ({len(str(abs(value)))} digits) is beyond 10 m; check "
                         "'units'", source=source, object_id=object_id) from None
    if not math.isfinite(number):
        raise InputError(f"{what} must be a finite number, got {value!r}", source=source,
                         object_id=object_id)
    mm = number * scale
    if abs(mm) > MAX_COORDINATE_MM:
        raise InputError(f"{what} {value!r} is beyond 10 m; check 'units'", source=source,
                         object_id=object_id)
    if not signed and mm <= 0:
        raise InputError(f"{what} must be positive, got {value!r}", source=source,
                         object_id=object_id)
    return mm
