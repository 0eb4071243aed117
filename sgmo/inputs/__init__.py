"""Every input format behind one function: :func:`load_object_set` returns the object set.

Sources are an object-set JSON (whose objects give ``vertices``, or name a CAD ``file``
relative to the JSON, with a ``count``), or CAD files given directly as ``FILE[:COUNT]``:
DXF and SVG outlines (:mod:`.dxf`, :mod:`.svg`) and meshes (:mod:`.mesh`: STL, 3MF, OBJ,
PLY, and STEP through the ``step`` extra). The planner never learns where a part came
from: every reader returns :class:`~sgmo.inputs.outline.Outline` objects in mm, and the
JSON parser (:func:`sgmo.objectset.parse_object_set`) validates them all alike.

Ids: a file given directly names its parts after its stem (``bracket``, several outlines
``bracket-1``, ``bracket-2``; an SVG element's ``id`` where it has one), and ``COUNT``
copies get ``-1``, ``-2``, ... after that; a JSON entry ``{"id": "bracket", "file": ...,
"count": 2}`` gives ``bracket-1`` and ``bracket-2``.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Collection, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..objectset import (
    MAX_COORDINATE_MM,
    OBJECT_KEYS,
    SOLID_KEY,
    UNITS_TO_MM,
    ObjectSet,
    check_keys,
    check_part_count,
    object_count,
    parse_object_set,
    read_json,
    unit_mm,
)
from .outline import Outline, ReadResult

__all__ = ["CAD_SUFFIXES", "DEFAULT_CHORD_MM", "load_object_set", "read_file"]

#: Physical, mm: curves are sampled so that no point of the true curve is farther than
#: this from the polygon (a tenth of a printer's resolution, far below the fit tolerance).
DEFAULT_CHORD_MM = 0.01

#: Suffixes of the CAD files read directly (lower case).
CAD_SUFFIXES = (".dxf", ".svg", ".stl", ".3mf", ".obj", ".ply", ".step", ".stp")


def load_object_set(sources: Sequence[str | Path], *, chord_error: float = DEFAULT_CHORD_MM,
                    up: str | None = None, units: str = "mm") -> ObjectSet:
    """The object set of ``sources``: one JSON file, or CAD files as ``FILE[:COUNT]``.

    Parameters
    ----------
    sources : sequence of str or Path
    chord_error : float, mm
        Curves are sampled to this.
    up : {'x', 'y', 'z'} or None
        For meshes: the axis that points up (default: the part lies on its largest face).
    units : {'mm', 'cm', 'in'}
        The unit of CAD files that state none: STL, OBJ and PLY, and a DXF without
        ``$INSUNITS``. A 3MF, STEP, a DXF with ``$INSUNITS`` and an SVG (CSS units) state
        theirs, and a JSON set its ``units``.

    Raises
    ------
    InputError
        One line naming the file (and the part) and what is wrong with it.
    """
    sources = [str(s) for s in sources]
    if not sources:
        raise InputError("no input given")
    if len(sources) == 1 and Path(sources[0]).suffix.lower() == ".json":
        return _from_json(Path(sources[0]), chord_error=chord_error, up=up, units=units)
    objects, healed, unitless = [], [], []
    seen: dict[Path, int] = {}  # each file given, and how many copies
    came: dict[str, str] = {}  # each part id, the file it came from (ids kept apart)
    for spec in sources:
        path, count = _spec(spec)
        if path.resolve() in seen:
            raise InputError(f"is given twice: for copies of its parts give "
                             f"{path}:{seen[path.resolve()] + count}", source=spec)
        seen[path.resolve()] = count
        if path.suffix.lower() == ".json":
            raise InputError("a JSON set is read alone: name the other files in its "
                             "objects' 'file' entries, or give only CAD files", source=spec)
        result = read_file(path, chord_error=chord_error, up=up, units=units)
        healed += [f"{path.name}: {h}" for h in result.healed]
        unitless += [path.name] if result.unitless else []
        entries = _entries(result.outlines, path.stem, count, scale=1.0)
        healed += _apart(entries, came, path.name)
        came.update((entry["id"], spec) for entry in entries)
        objects += entries
        check_part_count(len(objects), source=", ".join(sources))
    name = "+".join(dict.fromkeys(_spec(s)[0].stem for s in sources))
    doc = {"units": "mm", "name": name, "objects": objects}
    try:
        parsed = parse_object_set(doc, source=", ".join(sources), default_name=name)
    except InputError as err:
        file = came.get(err.object_id or "")
        if len(sources) == 1 or file is None:
            raise
        # a part's problem (too thin, too large) named by the one file it came from
        raise InputError(err.problem, source=file, object_id=err.object_id) from None
    return ObjectSet(name=parsed.name, parts=parsed.parts, note=parsed.note,
                     healed=tuple(healed), unitless=tuple(unitless))


def _apart(entries: list[dict[str, Any]], taken: Collection[str], name: str) -> list[str]:
    """Rename the ``entries`` of file ``name`` whose ids earlier files took (``taken``),
    ``id-2``, ``id-3``, ... (two exports of one tool name their objects alike, a 3MF's
    ``geometry_0``): parts of different files are different parts. Returns what was
    renamed, for ``healed``."""
    said = []
    for entry in entries:
        own = entry["id"]
        if own not in taken:
            continue
        k = 2
        while f"{own}-{k}" in taken or any(e["id"] == f"{own}-{k}" for e in entries):
            k += 1
        entry["id"] = f"{own}-{k}"
        said.append(f"{name}: its part {own!r} is {entry['id']!r}, as an earlier file "
                    "has one of that name")
    return said


def read_file(path: Path, *, chord_error: float = DEFAULT_CHORD_MM, up: str | None = None,
              units: str = "mm") -> ReadResult:
    """Every outline in one CAD file, by its suffix; ``units`` as :func:`load_object_set`'s.

    Raises
    ------
    InputError
        A missing file, a suffix no reader takes, an unknown unit, or what the reader
        refuses.
    """
    unit_mm(units, source=str(path))
    if path.is_dir():
        raise InputError("is a folder, not a file", source=str(path))
    if not path.is_file():
        raise InputError("no such file", source=str(path))
    suffix = path.suffix.lower()
    if suffix == ".json":
        raise InputError("is an object-set JSON, which load_object_set reads; read_file "
                         f"reads one CAD file ({', '.join(CAD_SUFFIXES)})", source=str(path))
    if suffix not in CAD_SUFFIXES:
        raise InputError(f"unsupported format {path.suffix or '(none)'!r} (use JSON or one of "
                         f"{', '.join(CAD_SUFFIXES)})", source=str(path))
    result = _reader(suffix)(path, chord_error=chord_error, up=up, units=units)
    _check_reach(result, units=units, source=str(path))
    return result


def _check_reach(result: ReadResult, *, units: str, source: str) -> None:
    """Refuse a file whose outlines reach beyond :data:`~sgmo.objectset.MAX_COORDINATE_MM`
    from its origin: a unit mistake (a DXF of mm whose header says metres, as ezdxf's
    default header does), named as one of the file's unit, not of a JSON set's ``units``,
    with the header that states it where the reader knows it (:attr:`ReadResult.stated`)."""
    reach = max((float(np.abs(ring).max()) for o in result.outlines
                 for ring in (o.exterior, *o.holes)), default=0.0)
    if reach > MAX_COORDINATE_MM:
        if result.unitless:
            fix = f"it states no unit of length and was read in {units} (--units)"
        elif result.stated is not None:
            fix = (f"its header says {result.stated}: if it was drawn in mm, set $INSUNITS "
                   "to 4 (mm) or 0 (none) (--units is for files that state none)")
        else:
            fix = ("check the unit of length the file states (--units is for files that "
                   "state none)")
        raise InputError(f"its outlines reach {reach / 1000:.4g} m from its origin, beyond "
                         f"the 10 m of any part: {fix}", source=source)


def _reader(suffix: str) -> Callable[..., ReadResult]:
    """The reader of ``suffix``, imported on first use (ezdxf, svgelements and trimesh
    cost the CLI's start when nothing needs them)."""
    if suffix == ".dxf":
        from .dxf import read_dxf

        return lambda path, *, chord_error, up, units: read_dxf(
            path, chord_error=chord_error, units=units)
    if suffix == ".svg":
        from .svg import read_svg

        # an SVG's lengths are CSS's, user units too (96 px an inch): none is unstated
        return lambda path, *, chord_error, up, units: read_svg(path, chord_error=chord_error)
    from .mesh import read_mesh

    return read_mesh


def _spec(spec: str) -> tuple[Path, int]:
    """``FILE[:COUNT]`` as a path and a count (a colon in a Windows drive stays put).

    Raises
    ------
    InputError
        A count below 1, or a count that is no whole number after a ``FILE`` that exists
        (``box.stl:-1``, ``box.stl:abc``) where ``spec`` itself names no file (a name
        with a colon in it is a file like any other).
    """
    head, sep, tail = spec.rpartition(":")
    if sep and tail.isdecimal() and head:
        count = int(tail)
        if count < 1:
            raise InputError("the count after ':' must be 1 or more", source=spec)
        check_part_count(count, source=spec)
        return Path(head), count
    if sep and head and Path(head).is_file() and not Path(spec).exists():
        raise InputError(f"the count after ':' must be a whole number, 1 or more, not "
                         f"{tail!r}", source=spec)
    return Path(spec), 1


def _named_after(outlines: tuple[Outline, ...], given: str) -> tuple[Outline, ...]:
    """The outlines of a set's file entry named by the entry's ``id``: one outline is the
    id itself, several are ``id-NAME`` (their own names, else their place in the file).
    The file's own names alone made ``{"id": "bracket", "file": "b.svg", "count": 2}``
    ``r-1`` and ``r-2``, and two entries of one file clash."""
    if len(outlines) == 1:
        return (replace(outlines[0], name=None),)
    own = [o.name if o.name and not o.name.isdecimal() else str(k + 1)
           for k, o in enumerate(outlines)]
    return tuple(replace(o, name=f"{given}-{name}") for o, name in zip(outlines, own,
                                                                       strict=True))


def _entries(outlines: tuple[Outline, ...], stem: str, count: int, *, scale: float
             ) -> list[dict[str, Any]]:
    """JSON object entries (in a unit ``scale`` mm long) for ``count`` copies of every
    outline of one file, named by the outline's own name, else by ``stem``. A name that
    is a bare number is a file's resource number, not a name (a 3MF's objects are "1",
    "2", ...: three copies of one in its build, or two files, clashed as "duplicate id");
    a name several outlines share (one object the build places three times) is numbered
    ``name-1``, ``name-2``, ... in file order."""
    out = []
    owns = [o.name if o.name and not o.name.isdecimal() else None for o in outlines]
    shared = Counter(owns)  # a 3MF object placed by several build items names each
    seen: Counter[str | None] = Counter()
    for k, (outline, own) in enumerate(zip(outlines, owns, strict=True)):
        seen[own] += 1
        if own is not None and shared[own] > 1:
            own = f"{own}-{seen[own]}"
        base = own or (stem if len(outlines) == 1 else f"{stem}-{k + 1}")
        for copy in range(count):
            entry: dict[str, Any] = {
                "id": base if count == 1 else f"{base}-{copy + 1}",
                "vertices": (np.asarray(outline.exterior) / scale).tolist(),
                "holes": [(np.asarray(h) / scale).tolist() for h in outline.holes]}
            if outline.height is not None:
                entry["height"] = outline.height / scale
            if outline.solid is not None:
                entry[SOLID_KEY] = outline.solid
            out.append(entry)
    return out


def _from_json(path: Path, *, chord_error: float, up: str | None, units: str) -> ObjectSet:
    """A JSON set; objects that name a ``file`` are read and put in as vertices."""
    data = read_json(path)
    objects = data.get("objects") if isinstance(data, dict) else None
    if not isinstance(objects, list) or not any(isinstance(o, dict) and "file" in o
                                                for o in objects):
        return parse_object_set(data, source=str(path), default_name=path.stem)
    scale = UNITS_TO_MM.get(data.get("units", "mm"), 1.0)  # unknown units: refused below
    expanded, healed, unitless = [], [], []
    for obj in objects:
        if not (isinstance(obj, dict) and "file" in obj):
            expanded.append(obj)
            continue
        target, count = _file_entry(obj, path)
        try:
            result = read_file(target, chord_error=chord_error, up=up, units=units)
        except InputError as err:
            # the set, its object, then the file: the line a user follows to the fix
            raise InputError(f"{err.source or target}: {err.problem}", source=str(path),
                             object_id=str(obj.get("id") or target.stem)) from None
        healed += [f"{target.name}: {h}" for h in result.healed]
        unitless += [target.name] if result.unitless and target.name not in unitless else []
        given = obj.get("id")
        outlines = result.outlines if given is None else _named_after(result.outlines,
                                                                      str(given))
        entries = _entries(outlines, target.stem if given is None else str(given), count,
                           scale=scale)
        if given is None:  # an id the set gives is the set's to keep apart
            healed += _apart(entries, {e.get("id") for e in expanded}, target.name)
        for entry in entries:
            if "height" in obj:
                # a height asked for makes a mesh's part a prism of it, as --height does:
                # the part's file kept the mesh's own height while the plan used this one
                entry["height"] = obj["height"]
                entry.pop(SOLID_KEY, None)
        expanded += entries
        check_part_count(len(expanded), source=str(path))
    parsed = parse_object_set({**data, "objects": expanded}, source=str(path),
                              default_name=path.stem)
    return ObjectSet(name=parsed.name, parts=parsed.parts, note=parsed.note,
                     healed=tuple(healed), unitless=tuple(unitless))


def _file_entry(obj: dict[str, Any], path: Path) -> tuple[Path, int]:
    """The CAD file (relative to the set ``path``) and the count a set's object names.

    Raises
    ------
    InputError
        Naming the object: a ``file`` that is no path or a ``count`` no whole number from
        1; ``vertices`` or ``holes`` beside the ``file`` (which gives both); a ``file``
        that is itself a JSON set.
    """
    label = str(obj.get("id"))
    file = obj.get("file")
    if not isinstance(file, str):
        raise InputError("'file' must be a path", source=str(path), object_id=label)
    count = object_count(obj, source=str(path), object_id=label)
    beside = [key for key in ("vertices", "holes") if key in obj]
    if beside:
        keys = " and ".join(repr(key) for key in beside)
        raise InputError(f"gives both 'file' and {keys}: the file gives the outline and its "
                         f"holes; keep 'file' or {keys}, not both", source=str(path),
                         object_id=label)
    check_keys(obj, OBJECT_KEYS, source=str(path), object_id=label)
    target = path.parent / file
    if target.suffix.lower() == ".json":
        raise InputError(f"'file' {file!r} names a JSON file: a set's 'file' must be a DXF, "
                         "SVG or mesh file, not another JSON set", source=str(path),
                         object_id=label)
    return target, count
