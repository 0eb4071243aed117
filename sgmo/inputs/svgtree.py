"""An SVG document's tree put as a browser draws it, before svgelements reads it.

svgelements draws some elements a browser never draws, and misses rules a browser keeps:

- the content of ``<symbol>``, ``<mask>``, ``<marker>``, ``<pattern>`` and ``<clipPath>``
  outside a ``<defs>`` (a mask's white rectangle became a part, and the real part its hole);
  they move into a ``<defs>``, where a ``<use>`` still finds a symbol;
- every child of a ``<switch>`` (a browser draws the first it can render: here the first
  that names no ``requiredExtensions``, an extension no browser has: Adobe Illustrator
  writes its own data so, first, and the drawing after it, which was dropped);
- ``!important`` in a style (``display: none !important`` was drawn);
- a ``<circle>``, ``<ellipse>`` or ``<rect>`` of negative size, an error that a browser
  does not render (svgelements drew it at the size's magnitude), or given no size (a
  ``<circle>`` without ``r``, a ``<rect>`` without ``width`` or ``height``, an ``<ellipse>``
  with neither radius: not as an attribute, nor in a style), which a browser takes as 0
  and does not render either (svgelements drew a circle of radius 1, and a rect as wide
  or high as the root's ``width`` or ``height``); a ``<path>`` given no ``d`` draws
  nothing either (svgelements failed on it: a TypeError, exit 1);
- a ``<use>`` that draws itself, through what it refers to (SVG 2, 5.6: a circular
  reference, which a browser does not draw; svgelements recursed to Python's limit);
- a root with a ``viewBox`` and only a ``width`` (or only a ``height``): a browser makes
  the other as the viewBox's proportions have it (``width="100mm" viewBox="0 0 200 100"``
  is 50 mm high), where svgelements took 100 px and fitted the viewBox into that, a part
  read at half its size with no word;
- a corner radius ``auto``, negative or empty on a ``<rect>`` or ``<ellipse>`` (SVG 2,
  10.4-10.5: it is the other radius; svgelements drew a rect with ``ry="auto"`` with sharp
  corners, and an ellipse given only ``ry`` 1 unit wide).

Each change is counted, for the reader's ``healed`` notes.
"""

from __future__ import annotations

import re
from collections import Counter
from xml.etree import ElementTree

import svgelements as se

from ..errors import InputError

__all__ = ["as_browsers_draw", "href", "tag_name"]

#: Elements whose content is drawn only where something refers to it.
_NEVER_DRAWN = frozenset({"symbol", "mask", "marker", "pattern", "clipPath"})

#: The sizes of each basic shape that must not be negative (SVG 1.1, 9.2-9.4).
_SIZES = {"circle": ("r",), "ellipse": ("rx", "ry"), "rect": ("width", "height")}

#: The shapes whose two radii stand in for each other (SVG 2, 10.4-10.5: ``auto``).
_RADII = frozenset({"rect", "ellipse"})

_IMPORTANT = re.compile(r"\s*!\s*important", re.IGNORECASE)


def tag_name(element: ElementTree.Element) -> str:
    """An element's tag without its namespace."""
    return element.tag.rpartition("}")[2]


def href(element: ElementTree.Element) -> str:
    """The id a ``<use>`` refers to in this file (``href`` before ``xlink:href``, as in
    SVG 2), or ``""``."""
    ref = element.get("href")
    if ref is None:
        ref = next((v for k, v in element.attrib.items() if k.rpartition("}")[2] == "href"), "")
    return ref.strip().removeprefix("#")


def as_browsers_draw(root: ElementTree.Element, *, source: str
                     ) -> tuple[bool, Counter[str]]:
    """Change the tree under ``root`` in place as the module docstring says; returns
    whether anything changed, and what is now not drawn, ``{kind: count}`` (a reader's
    "ignored" note).

    Raises
    ------
    InputError
        A shape's position or size given in ``em`` or ``ex``, lengths of a font that this
        reader does not follow (svgelements failed on them: exit 1)."""
    _refuse_font_lengths(root, source=source)
    changed: Counter[str] = Counter()
    for use, up in _cyclic_uses(root):
        up.remove(use)
        changed["<use> drawing itself"] += 1
    moved = _move_to_defs(root, [el for el in root.iter() if tag_name(el) in _NEVER_DRAWN])
    # a symbol is a template, drawn where a <use> places it: moving it drops nothing
    changed.update(f"<{tag_name(el)}> outside <defs>" for el in moved
                   if tag_name(el) != "symbol")
    parent = {child: el for el in root.iter() for child in el}
    sheets = " ".join(el.text or "" for el in root.iter() if tag_name(el) == "style")
    rewritten = False
    for element in list(root.iter()):
        name = tag_name(element)
        if name == "switch":
            children = [child for child in element if isinstance(child.tag, str)]
            drawn = next((child for child in children
                          if child.get("requiredExtensions") is None), None)
            for child in children:
                if child is not drawn:
                    element.remove(child)
            changed["<switch> alternatives"] += len(children) - (drawn is not None)
        elif name in _SIZES and element in parent and any(
                _negative(element.get(size)) for size in _SIZES[name]):
            parent[element].remove(element)
            changed["shapes of negative size"] += 1
        elif name in _SIZES and element in parent and _unsized(element, sheets):
            parent[element].remove(element)
            changed["shapes of no size"] += 1
        elif name == "path" and element in parent and not _given(element, "d", sheets):
            parent[element].remove(element)
            changed["paths without d"] += 1
        elif name in _RADII:
            rewritten = _radii(element) or rewritten
        style = element.get("style")
        if style is not None and _IMPORTANT.search(style):
            element.set("style", _IMPORTANT.sub("", style))
            rewritten = True
        if name == "style" and element.text and _IMPORTANT.search(element.text):
            element.text = _IMPORTANT.sub("", element.text)
            rewritten = True
    return _sized(root) or rewritten or bool(changed) or bool(moved), changed


def _sized(root: ElementTree.Element) -> bool:
    """Give a root with a ``viewBox`` and one of ``width`` and ``height`` the other, in
    the viewBox's proportions and the given one's unit (module docstring), the given one
    read as svgelements reads it; whether it did. A ``%`` size, or a viewBox or size that
    is no positive number, is left as it is (svgelements reads it as before)."""
    width, height = root.get("width"), root.get("height")
    box = (root.get("viewBox") or "").replace(",", " ").split()
    if (width is None) == (height is None) or len(box) != 4:
        return False
    given = se.Length(width if height is None else height)
    try:
        w, h = float(box[2]), float(box[3])
    except ValueError:
        return False
    if given.units == "%" or not (w > 0 and h > 0 and given.amount > 0):
        return False
    if height is None:
        root.set("height", f"{given.amount * h / w!r}{given.units}")
    else:
        root.set("width", f"{given.amount * w / h!r}{given.units}")
    return True


def _radii(element: ElementTree.Element) -> bool:
    """Put a ``<rect>``'s or ``<ellipse>``'s ``rx`` and ``ry`` as SVG 2 has them (module
    docstring): one that is ``auto``, empty, negative or no length is the other; whether
    anything changed. A rect with neither is sharp (svgelements reads it so); an ellipse
    with neither has no size, and keeps the attributes svgelements refuses it by."""
    given = {name: element.get(name) for name in ("rx", "ry")}
    valid = {name: raw for name, raw in given.items() if raw is not None and _length(raw)}
    if len(valid) == 2 or (not valid and tag_name(element) == "ellipse"):
        return False
    for name, raw in given.items():
        if raw is not None and name not in valid:
            del element.attrib[name]
    if tag_name(element) == "ellipse":
        (name, raw), = valid.items()
        element.set("ry" if name == "rx" else "rx", raw)
    return given != {name: element.get(name) for name in ("rx", "ry")}


def _move_to_defs(root: ElementTree.Element, elements: list[ElementTree.Element]
                  ) -> list[ElementTree.Element]:
    """Move those of ``elements`` not inside a ``<defs>`` into a new one at the end of
    ``root`` (ids stay resolvable; nothing there is drawn); returns those moved (one
    inside another moved goes with it, and is not counted)."""
    parent = {child: el for el in root.iter() for child in el}
    defs, moved = None, []
    for element in elements:
        up = parent[element]
        while up is not root and tag_name(up) != "defs":
            up = parent[up]
        if tag_name(up) == "defs":
            continue
        if defs is None:
            defs = ElementTree.SubElement(root, root.tag[:-len(tag_name(root))] + "defs")
        parent[element].remove(element)
        parent[element] = defs
        defs.append(element)
        moved.append(element)
    return moved


#: A number without its sign, as SVG writes one (``3``, ``2.5``, ``.5``, ``1e-3``).
_NUMBER = r"(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"

_LENGTH = re.compile(rf"\s*\+?{_NUMBER}\s*[a-zA-Z%]*\s*")


def _length(raw: str) -> bool:
    """Whether ``raw`` is a length of zero or more (a number and a unit, or ``%``)."""
    return _LENGTH.fullmatch(raw) is not None


#: The attributes that place or size a basic shape (SVG 2, 10.2-10.7).
_GEOMETRY = ("x", "y", "width", "height", "r", "rx", "ry", "cx", "cy", "x1", "y1", "x2", "y2")

_FONT_LENGTH = re.compile(rf"\s*[-+]?{_NUMBER}\s*(em|ex)\s*$")


def _refuse_font_lengths(root: ElementTree.Element, *, source: str) -> None:
    """Raise InputError, naming the element and attribute, at the first shape placed or
    sized in ``em`` or ``ex`` (:func:`as_browsers_draw`)."""
    for element in root.iter():
        if not isinstance(element.tag, str):
            continue
        for name in _GEOMETRY:
            raw = element.get(name)
            if raw is not None and _FONT_LENGTH.match(raw):
                where = f" id={element.get('id')!r}" if element.get("id") else ""
                raise InputError(f"<{tag_name(element)}{where}> has {name}={raw!r}, a length "
                                 "of a font this reader does not follow: give it in mm or "
                                 "user units", source=source)


def _cyclic_uses(root: ElementTree.Element
                 ) -> list[tuple[ElementTree.Element, ElementTree.Element]]:
    """The ``<use>`` elements that draw themselves, through the element they refer to or
    through further uses in it, with their parents: SVG 2 (5.6) calls such a reference
    circular, and a browser draws nothing for it (svgelements recursed until Python's
    limit: exit 1)."""
    ids = {el.get("id"): el for el in root.iter() if el.get("id")}
    parent = {child: el for el in root.iter() for child in el}
    uses = [el for el in root.iter() if isinstance(el.tag, str) and tag_name(el) == "use"]
    # each use leads to the uses in (or being) the element it refers to
    leads = {use: [u for u in ids[href(use)].iter() if u in parent and tag_name(u) == "use"]
             if href(use) in ids and isinstance(ids[href(use)].tag, str) else []
             for use in uses}
    cyclic = []
    for use in uses:
        seen, todo = set(), list(leads[use])
        while todo:
            nxt = todo.pop()
            if nxt is use:
                cyclic.append((use, parent[use]))
                break
            if nxt not in seen:
                seen.add(nxt)
                todo.extend(leads[nxt])
    return cyclic


def _unsized(element: ElementTree.Element, sheets: str) -> bool:
    """Whether a basic shape is given no size it needs (module docstring): an
    ``<ellipse>`` neither of its radii (one stands for the other), another shape not one
    of its sizes (:func:`_given`)."""
    given = [_given(element, size, sheets) for size in _SIZES[tag_name(element)]]
    return not any(given) if tag_name(element) == "ellipse" else not all(given)


def _given(element: ElementTree.Element, name: str, sheets: str) -> bool:
    """Whether ``element`` may be given the property ``name``: as an attribute, in its
    ``style``, or by a style sheet of the file (``sheets``, their text) that declares it
    (SVG 2 lets a style give a shape's geometry; which rules match is not worked out:
    one that names the property is taken to give it)."""
    return element.get(name) is not None or _declares(element.get("style", ""), name) \
        or _declares(sheets, name)


def _declares(css: str, name: str) -> bool:
    """Whether CSS text declares the property ``name`` (``r: 5px``, not ``stroke-width``)."""
    return re.search(rf"(?:^|[;{{\s]){re.escape(name)}\s*:", css) is not None


def _negative(value: str | None) -> bool:
    """Whether a length attribute is a negative number (units after it are allowed)."""
    found = None if value is None else re.match(rf"\s*(-{_NUMBER})", value)
    return found is not None and float(found[1]) < 0
