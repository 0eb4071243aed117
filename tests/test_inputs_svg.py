"""SVG reader: ``fill-rule`` within one path, and ``<use>`` of a ``<symbol>`` with a viewBox.

Everything is read through the public entry :func:`sgmo.inputs.load_object_set`. The
drawings are 100 mm square with a 100-unit viewBox, so one user unit is one mm and a point
``(x, y)`` as drawn lies at ``(x, 100 - y)`` once read (y up).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon as ShapelyPolygon

from sgmo.errors import InputError
from sgmo.inputs import load_object_set, read_file
from sgmo.inputs.svg import read_svg

DATA = Path(__file__).parent / "data" / "svg"

#: Straight outlines come back exact up to the 1 px = 1/96 in rounding (5e-7 relative).
REL = 1e-6

#: 40 mm squares as drawn (y down): ``CW`` runs clockwise on the screen (right, down,
#: left), ``CCW`` counter-clockwise (down, right, up).
OUTER = "M 10 10 H 50 V 50 H 10 Z"
INNER_CCW = "M 20 20 V 30 H 30 V 20 Z"
INNER_CW = "M 20 20 H 30 V 30 H 20 Z"


def svg_file(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "drawing.svg"
    path.write_text('<svg xmlns="http://www.w3.org/2000/svg" '
                    'xmlns:xlink="http://www.w3.org/1999/xlink" width="100mm" height="100mm" '
                    f'viewBox="0 0 100 100">{body}</svg>')
    return path


def parts(path: Path):
    return load_object_set([path], chord_error=0.01, up=None).parts


def shape(part) -> ShapelyPolygon:
    return ShapelyPolygon(part.polygon.vertices, part.holes)


def summary(path: Path) -> list[tuple[float, int]]:
    """``(area mm^2, hole count)`` of each part, largest first."""
    return sorted(((round(shape(p).area, 6), len(p.holes)) for p in parts(path)),
                  reverse=True)


def bounds(part) -> tuple[float, float, float, float]:
    """``(xmin, ymin, xmax, ymax)`` in mm, y up."""
    return tuple(float(v) for v in shape(part).bounds)


# --- fill-rule -------------------------------------------------------------------------------

@pytest.mark.parametrize("size", ['width="100mm"', 'height="50mm"', 'width="3.937in"',
                                  'width="100mm" height="50mm"'])
def test_a_root_sized_one_way_takes_the_viewboxs_proportions(tmp_path, size):
    """A root with a viewBox and only a width (or only a height) is as high (wide) as
    the viewBox's proportions make it, as a browser draws it: 100 mm over 200 units is
    half a mm a unit, a 60 x 40 rectangle 30 x 20 mm (svgelements took the missing side
    as 100 px and fitted the viewBox into that: 15.9 x 10.6 mm)."""
    path = tmp_path / "one-side.svg"
    path.write_text(f'<svg xmlns="http://www.w3.org/2000/svg" {size} viewBox="0 0 200 100">'
                    '<rect x="0" y="0" width="60" height="40"/></svg>')
    (part,) = parts(path)
    x0, y0, x1, y1 = bounds(part)
    assert (x1 - x0, y1 - y0) == pytest.approx((30.0, 20.0), rel=1e-3 if "in" in size else REL)


def test_nonzero_inner_ring_is_a_hole_only_when_wound_the_other_way(tmp_path):
    opposite = svg_file(tmp_path, f'<path fill-rule="nonzero" d="{OUTER} {INNER_CCW}"/>')
    assert summary(opposite) == [(1500.0, 1)]
    same = svg_file(tmp_path, f'<path fill-rule="nonzero" d="{OUTER} {INNER_CW}"/>')
    # The inner square is filled over again: the part is the whole outer square.
    assert summary(same) == [(1600.0, 0)]


def test_evenodd_inner_ring_is_a_hole_whichever_way_it_runs(tmp_path):
    for inner in (INNER_CCW, INNER_CW):
        path = svg_file(tmp_path, f'<path fill-rule="evenodd" d="{OUTER} {inner}"/>')
        assert summary(path) == [(1500.0, 1)]
    # ...which is the fill-rule's doing: without it the same-wound square is filled.
    path = svg_file(tmp_path, f'<path d="{OUTER} {INNER_CW}"/>')
    assert summary(path) == [(1600.0, 0)]


def test_no_fill_rule_is_nonzero_within_a_path_but_elements_still_nest(tmp_path):
    assert summary(svg_file(tmp_path, f'<path d="{OUTER} {INNER_CW}"/>')) == [(1600.0, 0)]
    assert summary(svg_file(tmp_path, f'<path d="{OUTER} {INNER_CCW}"/>')) == [(1500.0, 1)]
    # Separate elements nest as before, whatever their direction: a rect drawn inside a
    # path is a hole in it.
    apart = svg_file(tmp_path, f'<path d="{OUTER}"/><path d="{INNER_CW}"/>'
                     '<rect x="35" y="35" width="10" height="10"/>')
    assert summary(apart) == [(1400.0, 2)]


@pytest.mark.parametrize("template", [
    '<g fill-rule="{rule}"><path d="{d}"/></g>',
    '<g fill-rule="{rule}"><g><path d="{d}"/></g></g>',
    '<path style="fill:#000;fill-rule:{rule}" d="{d}"/>',
    '<g style="fill-rule:{rule}"><path d="{d}"/></g>',
    '<style>.r {{ fill-rule: {rule}; }}</style><path class="r" d="{d}"/>',
    # the nearer declaration wins
    '<g fill-rule="{other}"><path fill-rule="{rule}" d="{d}"/></g>',
    '<path fill-rule="{other}" style="fill-rule:{rule}" d="{d}"/>',
    '<g style="fill-rule:{other}"><path style="fill-rule:{rule}" d="{d}"/></g>',
])
def test_fill_rule_from_ancestors_and_styles(tmp_path, template):
    # The same-wound inner square tells the rules apart: a hole under evenodd only.
    for rule, other, expected in (("evenodd", "nonzero", [(1500.0, 1)]),
                                  ("nonzero", "evenodd", [(1600.0, 0)])):
        body = template.format(rule=rule, other=other, d=f"{OUTER} {INNER_CW}")
        assert summary(svg_file(tmp_path, body)) == expected, rule


def test_ring_in_hole_in_ring(tmp_path):
    # 80, 60 and 40 mm squares, centred, alternating directions: rules agree.
    rings = ("M 10 10 H 90 V 90 H 10 Z", "M 20 20 V 80 H 80 V 20 Z",
             "M 30 30 H 70 V 70 H 30 Z")
    for rule in ("nonzero", "evenodd"):
        path = svg_file(tmp_path, f'<path fill-rule="{rule}" d="{" ".join(rings)}"/>')
        assert summary(path) == [(2800.0, 1), (1600.0, 0)]  # outer with hole, island
    # A fourth, 20 mm square wound as the island: under nonzero it is filled, so the
    # island has no hole; under evenodd it is the island's hole.
    d = " ".join((*rings, "M 40 40 H 60 V 60 H 40 Z"))
    assert summary(svg_file(tmp_path, f'<path d="{d}"/>')) == [(2800.0, 1), (1600.0, 0)]
    evenodd = svg_file(tmp_path, f'<path fill-rule="evenodd" d="{d}"/>')
    assert summary(evenodd) == [(2800.0, 1), (1200.0, 1)]


def nested_squares(directions: list[bool]) -> str:
    """Concentric squares, 80 mm and 12 mm smaller each, clockwise as drawn where True."""
    d = []
    for k, cw in enumerate(directions):
        lo, hi = 10 + 6 * k, 90 - 6 * k
        d.append(f"M {lo} {lo} H {hi} V {hi} H {lo} Z" if cw
                 else f"M {lo} {lo} V {hi} H {hi} V {lo} Z")
    return " ".join(d)


@settings(max_examples=60, deadline=None)
@given(directions=st.lists(st.booleans(), min_size=1, max_size=6),
       rule=st.sampled_from([None, "nonzero", "evenodd"]), mirrored=st.booleans())
def test_nested_squares_fill_as_the_winding_number_says(tmp_path_factory, directions, rule,
                                                        mirrored):
    """Against the rule itself: the band inside square ``k`` and outside ``k + 1`` has
    winding number the sum of the signs of squares ``0..k``; a mirroring transform turns
    every ring round and changes nothing."""
    tmp_path = tmp_path_factory.mktemp("nested")
    winding = np.cumsum([1 if cw else -1 for cw in directions])
    filled = winding % 2 == 1 if rule == "evenodd" else winding != 0
    sides = 80.0 - 12.0 * np.arange(len(directions) + 1)
    sides[-1] = 0.0
    bands = sides[:-1] ** 2 - sides[1:] ** 2
    starts = filled & ~np.concatenate([[False], filled[:-1]])  # filled, the band around not
    holes = ~filled & np.concatenate([[False], filled[:-1]])
    fill = "" if rule is None else f'fill-rule="{rule}" '
    mirror = 'transform="matrix(-1 0 0 1 100 0)" ' if mirrored else ""
    path = svg_file(tmp_path, f'<path {fill}{mirror}d="{nested_squares(directions)}"/>')
    read = parts(path)
    assert sum(shape(p).area for p in read) == pytest.approx(bands[filled].sum(), rel=REL)
    assert len(read) == starts.sum()
    # the innermost band, when empty, is a hole too
    assert sum(len(p.holes) for p in read) == holes.sum()


def test_shared_windings_file():
    """An editor-style file without a fill-rule: the washer's hole runs the other way,
    the plate's inner square the same way (filled)."""
    read = {p.id: p for p in parts(DATA / "windings.svg")}
    assert set(read) == {"washer", "plate"}
    assert len(read["washer"].holes) == 1
    assert shape(read["washer"]).area == pytest.approx(1500, rel=REL)
    assert read["plate"].holes == ()
    assert shape(read["plate"]).area == pytest.approx(1600, rel=REL)


# --- <use> of a <symbol> with a viewBox --------------------------------------------------------

def symbol(body: str = '<rect width="10" height="10"/>', attrs: str = "") -> str:
    return f'<defs><symbol id="sq" viewBox="0 0 10 10" {attrs}>{body}</symbol></defs>'


@pytest.mark.parametrize(("body", "note"), [
    # a mask's white rectangle was a part, and the real part its hole
    ('<mask id="m"><rect width="70" height="70" fill="white"/></mask>', "1 <mask> outside"),
    ('<marker id="k" markerWidth="10" markerHeight="10"><path d="M50,50 L60,55 L50,60 z"/>'
     '</marker>', "1 <marker> outside <defs>"),
    ('<clipPath id="c"><rect x="50" y="50" width="9" height="9"/></clipPath>', "<clipPath>"),
    ('<pattern id="p" width="5" height="5"><rect width="60" height="60"/></pattern>',
     "<pattern>"),
    ('<symbol id="s"><rect x="50" y="50" width="30" height="20"/></symbol>', None),
    # a browser draws the first child of a <switch> it can render
    ('<switch><rect x="50" y="50" width="20" height="20"/><rect x="50" y="75" width="20" '
     'height="20"/></switch>', "1 <switch> alternatives"),
    ('<rect style="display:none !important" x="50" y="50" width="30" height="20"/>', None),
    ('<circle cx="70" cy="70" r="-5"/>', "1 shapes of negative size"),
    ('<rect x="50" y="50" width="-30" height="20"/>', "1 shapes of negative size"),
    # no size: 0 to a browser; svgelements drew radius 1, or the root's height
    ('<circle cx="70" cy="70"/>', "1 shapes of no size"),
    ('<ellipse cx="70" cy="70" style="fill: black"/>', "1 shapes of no size"),
    ('<rect x="50" y="50" width="30"/>', "1 shapes of no size"),
    ('<circle cx="70" cy="70" style="r: 5px"/><circle cx="70" cy="70"/>', None),
    # svgelements failed on it (TypeError, exit 1)
    ('<path id="empty"/>', "1 paths without d"),
])
def test_only_what_a_browser_draws_is_read(tmp_path, body, note):
    """Beside one 30 x 20 rect ``r``: what a browser does not draw is no part."""
    path = svg_file(tmp_path, body + '<rect id="r" x="10" y="10" width="30" height="20"/>')
    kept = 1 + ("<switch>" in body) + ("r: 5px" in body)
    result = read_svg(path)
    assert len(result.outlines) == kept and result.outlines[-1].name == "r"
    assert ShapelyPolygon(result.outlines[-1].exterior).area == pytest.approx(600, rel=REL)
    assert note is None or any(note in h for h in result.healed), result.healed


def test_a_switch_draws_its_first_child_of_no_required_extension(tmp_path):
    """Adobe Illustrator's export ("Preserve Illustrator Editing Capabilities"): a
    <switch> of its own data, which names an extension no browser has, then the drawing,
    which a browser draws; it was dropped ('no shape to read as a part')."""
    path = svg_file(tmp_path, '<switch><foreignObject requiredExtensions="http://ns.adobe.'
                              'com/AdobeIllustrator/10.0/" width="1" height="1"/><g><rect '
                              'id="r" x="10" y="10" width="30" height="20"/></g><rect x="50" '
                              'y="50" width="9" height="9"/></switch>')
    (part,) = parts(path)
    assert part.id == "r" and shape(part).area == pytest.approx(600, rel=REL)
    assert "ignored 2 <switch> alternatives" in read_svg(path).healed


@pytest.mark.parametrize(("body", "explicit"), [
    ('<rect width="50" height="30" rx="5" ry="auto"/>', '<rect width="50" height="30" rx="5" '
     'ry="5"/>'),
    ('<rect width="50" height="30" rx="-3" ry="5"/>', '<rect width="50" height="30" rx="5" '
     'ry="5"/>'),
    ('<rect width="50" height="30" rx="" ry="4"/>', '<rect width="50" height="30" rx="4" '
     'ry="4"/>'),
    # a radius more than half the side is half the side, whatever the units
    ('<rect width="50" height="30" ry="4mm"/>', '<rect width="50" height="30" rx="15.1181" '
     'ry="15"/>'),
    ('<rect width="50mm" height="30mm" rx="400"/>', '<rect width="50mm" height="30mm" '
     'rx="25mm" ry="15mm"/>'),
    ('<ellipse cx="50" cy="50" ry="5"/>', '<circle cx="50" cy="50" r="5"/>'),
    ('<ellipse cx="50" cy="50" rx="auto" ry="5"/>', '<circle cx="50" cy="50" r="5"/>'),
    ('<ellipse cx="50" cy="50" rx="7" ry="auto"/>', '<circle cx="50" cy="50" r="7"/>'),
])
def test_a_radius_auto_or_negative_is_the_other(tmp_path, body, explicit):
    """SVG 2: a rect's or ellipse's ``rx`` or ``ry`` that is ``auto`` (or negative, or
    empty) is the other one; svgelements drew the rect sharp and the ellipse 1 unit wide.
    A rect's radius is at most half its side (svgelements clamped it only where radius and
    side had one unit: ``ry="4mm"`` here crossed itself)."""
    (auto,) = parts(svg_file(tmp_path, body))
    (given,) = parts(svg_file(tmp_path, explicit))
    assert shape(auto).symmetric_difference(shape(given)).area < 1e-6 * shape(given).area


@pytest.mark.parametrize("body", [
    '<defs><g id="a"><use href="#b"/></g><g id="b"><use href="#a"/></g></defs><use href="#a"/>',
    '<g id="g1"><use href="#g1"/></g>',
    '<g id="g2"><g><use xlink:href="#g2"/></g></g>',
])
def test_a_use_that_draws_itself_is_not_drawn(tmp_path, body):
    """A circular reference (SVG 2, 5.6), which a browser does not draw: svgelements
    recursed to Python's limit (RecursionError, exit 1). The 30 x 20 rect ``r`` beside
    it is read, and the note counts what was dropped."""
    result = read_svg(svg_file(tmp_path, body + '<rect id="r" x="10" y="10" width="30" '
                                              'height="20"/>'))
    assert [o.name for o in result.outlines] == ["r"]
    assert any("<use> drawing itself" in h for h in result.healed), result.healed


def test_a_symbol_that_uses_itself_is_drawn_without_that_use(tmp_path):
    """The use inside the symbol is circular and not drawn; the symbol's square, placed
    by the use outside it at 20 x 20, is (it was refused: "uses itself")."""
    result = read_svg(svg_file(tmp_path, symbol('<rect width="10" height="10"/><use href="#sq" '
                                                'width="5" height="5"/>')
                               + '<use href="#sq" width="20" height="20"/>'))
    (square,) = result.outlines
    assert ShapelyPolygon(square.exterior).area == pytest.approx(400.0, rel=REL)
    assert any("<use> drawing itself" in h for h in result.healed), result.healed


def test_only_open_strokes_say_where_they_stop(tmp_path):
    """A path without its ``Z`` is a mark, not a part: the one line says where it stops,
    for the drawing to be closed there (it said only 'no closed outline found')."""
    with pytest.raises(InputError, match=r"no closed outline found \(only open strokes, loose "
                                         r"ends at \(10, 90\) 30 mm from the next loose end"):
        read_svg(svg_file(tmp_path, '<path d="M10 10 H40 V40 H10"/>'))


def test_a_shape_sized_in_em_is_one_line(tmp_path):
    """``em`` and ``ex`` are lengths of a font, which this reader does not follow:
    svgelements failed on them deep in its arithmetic (ValueError, exit 1)."""
    path = svg_file(tmp_path, '<rect id="box" x="1em" y="0" width="20" height="10"/>')
    with pytest.raises(InputError, match=r"<rect id='box'> has x='1em', a length of a font "
                                         r"this reader does not follow: give it in mm"):
        read_svg(path)


def test_a_used_symbol_outside_defs_is_drawn_once(tmp_path):
    """A <symbol> without a viewBox outside <defs> was drawn itself and at its <use>."""
    path = svg_file(tmp_path, '<symbol id="s"><rect width="30" height="20"/></symbol>'
                    '<use id="u" href="#s" x="40" y="40"/>')
    assert [o.name for o in read_svg(path).outlines] == ["u"]


def test_an_infinite_shape_is_one_line(tmp_path):
    path = svg_file(tmp_path, '<rect id="b" width="1e400" height="5"/>')
    with pytest.raises(InputError, match="shape 'b' has a NaN or infinite coordinate"):
        read_svg(path)


def test_each_use_names_the_part_it_draws(tmp_path):
    """Three <use> of one path and two of a symbol (Inkscape's clones): each part is named
    by its <use> (they were tri-1, tri-2, tri-3 after the one path they share); a use with
    no id takes the definition's, and a group of two shapes under one use numbers them."""
    path = svg_file(tmp_path, symbol() + '<defs><path id="tri" d="M0 0 L20 0 L10 15 Z"/>'
                    '<g id="two"><rect width="5" height="5"/><rect x="10" width="5" '
                    'height="5"/></g></defs>'
                    '<use id="u1" href="#tri" x="0" y="0"/>'
                    '<use id="u2" xlink:href="#tri" transform="translate(30 0)"/>'
                    '<use href="#tri" x="60" y="0"/>'
                    '<use id="s1" href="#sq" x="0" y="50" width="10" height="10"/>'
                    '<use id="s2" href="#sq" x="20" y="50" width="10" height="10"/>'
                    '<use id="pair" href="#two" x="50" y="50"/>')
    assert sorted(p.id for p in parts(path)) == ["pair-1", "pair-2", "s1", "s2", "tri", "u1",
                                                 "u2"]


def test_symbol_is_scaled_into_the_use_box(tmp_path):
    path = svg_file(tmp_path, symbol() + '<use href="#sq" x="30" y="40" width="20" '
                    'height="20"/>')
    (part,) = parts(path)
    assert shape(part).area == pytest.approx(400, rel=REL)
    assert bounds(part) == pytest.approx((30, 40, 50, 60), rel=REL)  # y 40..60 drawn


def test_symbol_stretched_with_preserve_aspect_ratio_none(tmp_path):
    path = svg_file(tmp_path, symbol(attrs='preserveAspectRatio="none"')
                    + '<use href="#sq" x="30" y="40" width="40" height="20"/>')
    (part,) = parts(path)
    assert shape(part).area == pytest.approx(800, rel=REL)
    assert bounds(part) == pytest.approx((30, 40, 70, 60), rel=REL)


@pytest.mark.parametrize(("aspect", "xmin"), [
    ("", 40.0), ('preserveAspectRatio="xMidYMid meet"', 40.0),
    ('preserveAspectRatio="xMinYMid"', 30.0), ('preserveAspectRatio="xMaxYMax meet"', 50.0),
])
def test_symbol_meets_its_box(tmp_path, aspect, xmin):
    """``meet`` (the default) scales the 10-unit box to fit 40 x 20: 20 x 20, aligned."""
    path = svg_file(tmp_path, symbol(attrs=aspect)
                    + '<use href="#sq" x="30" y="40" width="40" height="20"/>')
    (part,) = parts(path)
    assert shape(part).area == pytest.approx(400, rel=REL)
    assert bounds(part) == pytest.approx((xmin, 40, xmin + 20, 60), rel=REL)


def test_symbol_size_from_the_symbol_and_the_use_transform(tmp_path):
    # No size on the <use>: the symbol's own width and height (20) give the box; the
    # use's transform applies after its x/y.
    body = ('<defs><symbol id="s" viewBox="0 0 10 10" width="20" height="20">'
            '<rect width="10" height="5"/></symbol></defs>'
            '<use xlink:href="#s" x="5" y="5" transform="translate(10 20)"/>')
    (part,) = parts(svg_file(tmp_path, body))
    assert shape(part).area == pytest.approx(200, rel=REL)
    assert bounds(part) == pytest.approx((15, 65, 35, 75), rel=REL)  # y 25..35 drawn


def test_symbol_content_keeps_fill_rule_and_nested_symbols(tmp_path):
    # The use's fill-rule reaches the symbol's path; a symbol placed inside another is
    # scaled by both.
    body = ('<defs><symbol id="plate" viewBox="0 0 40 40">'
            f'<path d="{OUTER} {INNER_CW}" transform="translate(-10 -10)"/></symbol>'
            '<symbol id="pair" viewBox="0 0 4 2"><use href="#dot" width="1" height="1"/>'
            '<use href="#dot" x="2" width="1" height="1"/></symbol>'
            '<symbol id="dot" viewBox="-1 -1 2 2"><circle r="1"/></symbol></defs>'
            '<use href="#plate" fill-rule="evenodd" x="0" y="0" width="20" height="20"/>'
            '<use href="#pair" x="30" y="0" width="40" height="20"/>')
    read = sorted(parts(svg_file(tmp_path, body)), key=lambda p: bounds(p)[0])
    plate, left, right = read
    assert shape(plate).area == pytest.approx(375, rel=REL) and len(plate.holes) == 1
    # r = 5 at (35, 5) and (55, 5) as drawn, to the chord error
    assert bounds(left) == pytest.approx((30, 90, 40, 100), abs=0.02)
    assert bounds(right) == pytest.approx((50, 90, 60, 100), abs=0.02)


def test_shared_symbols_file():
    read = sorted(parts(DATA / "symbols.svg"), key=lambda p: (bounds(p)[0], bounds(p)[1]))
    # drawn y 5..35, 5..15 and 25..35 of a 50 mm page
    assert np.array([bounds(p) for p in read]) == pytest.approx(
        np.array([(5, 15, 35, 45), (45, 35, 85, 45), (50, 15, 60, 25)]), rel=REL)


@pytest.mark.parametrize(("body", "problem"), [
    (symbol() + '<use href="#sq" x="5" y="5"/>',
     r"<symbol id='sq'> with a viewBox has no width or height"),
    (symbol() + '<use href="#sq" width="20"/>',
     r"<symbol id='sq'> with a viewBox has no width or height"),
    (symbol() + '<use href="#sq" width="50%" height="20"/>', r"<symbol id='sq'>.*50%"),
    (symbol(attrs='preserveAspectRatio="xMidYMid slice"')
     + '<use href="#sq" width="40" height="20"/>', r"<symbol id='sq'>.*slice"),
    (symbol(attrs='preserveAspectRatio="middle"') + '<use href="#sq" width="4" height="2"/>',
     r"<symbol id='sq'>.*preserveAspectRatio 'middle'"),
    ('<defs><symbol id="sq" viewBox="0 0 10"><rect width="10" height="10"/></symbol></defs>'
     '<use href="#sq" width="20" height="20"/>', r"<symbol id='sq'>.*viewBox '0 0 10'"),
])
def test_symbols_that_cannot_be_placed_are_refused(tmp_path, body, problem):
    with pytest.raises(InputError, match=problem) as info:
        parts(svg_file(tmp_path, body))
    assert "\n" not in str(info.value)


# --- what no part can be made of -------------------------------------------------------------

@pytest.mark.parametrize("body", [
    f'<path d="{OUTER}"/><path d="{OUTER}"/>',  # two shapes, one on the other
    f'<path d="{OUTER} {OUTER}"/>',  # a path's subpath repeated, nonzero
    f'<path fill-rule="evenodd" d="{OUTER} {OUTER}"/>',
], ids=["two-shapes", "nonzero-subpaths", "evenodd-subpaths"])
def test_shapes_drawn_twice_are_named_not_an_empty_set(tmp_path, body):
    """Outlines that coincide nest even-odd as each other's hole, and nothing is left:
    said in the drawing's terms (it was "'objects' must be a non-empty list", a JSON key)."""
    with pytest.raises(InputError, match=r"outlines 1 and \d coincide") as info:
        parts(svg_file(tmp_path, body))
    assert "'objects'" not in str(info.value) and "\n" not in str(info.value)


def test_an_element_id_with_a_control_character_is_refused(tmp_path):
    """An id is written into the 3MF's XML and engraved: a tab in it (``&#9;``) is refused
    as a JSON id's is, and an id of other characters, with a '/', is kept."""
    body = '<rect id="a&#9;b" width="20" height="20"/>'
    with pytest.raises(InputError, match=r"object 'a\\tb': id has a control character"):
        parts(svg_file(tmp_path, body))
    body = '<rect id="部品/é" width="20" height="20"/>'
    assert [p.id for p in parts(svg_file(tmp_path, body))] == ["部品/é"]


# --- sheared curves --------------------------------------------------------------------------

CIRCLE = '<circle cx="50" cy="50" r="15" transform="{t}"/>'
ARCS = ('<path d="M 35 50 A 15 15 0 0 1 65 50 A 15 15 0 0 1 35 50 Z" '
        'transform="{t}"/>')


def _sheared_circle(a: float, b: float, c: float, d: float) -> np.ndarray:
    """The exact outline, read (mm, y up), of the r = 15 circle at (50, 50) under the SVG
    matrix (a, b, c, d, 0, 0) about the origin, densely sampled."""
    t = np.linspace(0.0, 2.0 * np.pi, 20000, endpoint=False)
    x, y = 50.0 + 15.0 * np.cos(t), 50.0 + 15.0 * np.sin(t)
    return np.column_stack([a * x + c * y, 100.0 - (b * x + d * y)])


@settings(max_examples=25, deadline=None)
@given(st.floats(-0.6, 0.6), st.floats(-0.6, 0.6), st.floats(0.6, 1.2),
       st.sampled_from([CIRCLE, ARCS]))
def test_a_sheared_curve_stays_within_the_chord_error(tmp_path_factory, b, c, d, body):
    """A circle (as <circle>, and as two arcs of a path) under any shear: svgelements folds
    a shear into arcs of the wrong ellipse (a skewed circle crossed itself, a skewed arc
    was 13 % off in area); every point of the true ellipse lies within the chord error of
    the outline read, which is no circle."""
    a = 1.0
    path = svg_file(tmp_path_factory.mktemp("shear"),
                    body.format(t=f"matrix({a},{b},{c},{d},0,0)"))
    (part,) = parts(path)
    exact = ShapelyPolygon(_sheared_circle(a, b, c, d))
    outline = shape(part)
    assert float(outline.exterior.hausdorff_distance(exact.exterior)) <= 0.0101
    assert outline.area == pytest.approx(exact.area, rel=2e-3)
    assert read_file(path).outlines[0].circle is None


@pytest.mark.parametrize(("transform", "det"), [("skewX(30)", 1.0),
                                              ("scale(2,1) rotate(30)", 2.0)])
def test_an_ellipse_under_a_shear_keeps_its_area(tmp_path, transform, det):
    """An ellipse skewed, or turned then stretched (a shear of its axes; it crossed itself):
    the area an affine map gives, pi rx ry |det|, within the chord error's loss."""
    path = svg_file(tmp_path, f'<ellipse cx="30" cy="30" rx="12" ry="6" '
                              f'transform="{transform}"/>')
    (part,) = parts(path)
    assert shape(part).area == pytest.approx(np.pi * 12 * 6 * det, rel=1e-3)
