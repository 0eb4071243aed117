"""DXF and SVG readers: round trips against closed forms, the shared cases, bad files."""

from __future__ import annotations

import json
import math
from pathlib import Path

import ezdxf
import numpy as np
import pytest
import shapely
from ezdxf.math import Vec3
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon as ShapelyPolygon

from sgmo.errors import InputError
from sgmo.inputs import read_file
from sgmo.inputs.dxf import read_dxf
from sgmo.inputs.rings import arc_points, sample_curve
from sgmo.inputs.svg import read_svg

from .cad import write_dxf

DATA = Path(__file__).parent / "data" / "cad"

#: Closed forms hold to 0.1 %; a 0.001 mm chord error keeps sampling ~100x below that.
FINE = 1e-3
REL = 1e-3


def area(outline) -> float:
    return ShapelyPolygon(outline.exterior, outline.holes).area


def perimeter(ring: np.ndarray) -> float:
    return ShapelyPolygon(ring).length


def ccw(ring: np.ndarray) -> bool:
    return ShapelyPolygon(ring).exterior.is_ccw


def check_outline(outline, *, area_mm2: float, perimeter_mm: float) -> None:
    """Closed-form area (with holes) and exterior perimeter, orientation, flags aligned."""
    assert area(outline) == pytest.approx(area_mm2, rel=REL)
    assert perimeter(outline.exterior) == pytest.approx(perimeter_mm, rel=REL)
    assert ccw(outline.exterior)
    assert all(not ccw(h) for h in outline.holes)
    assert outline.smooth.shape == (len(outline.exterior),)
    assert outline.height is None
    assert not np.allclose(outline.exterior[0], outline.exterior[-1])


# --- DXF -------------------------------------------------------------------------------------

STADIUM_L, STADIUM_R = 30.0, 6.0
STADIUM_AREA = 2 * STADIUM_R * STADIUM_L + math.pi * STADIUM_R**2
STADIUM_PERIMETER = 2 * STADIUM_L + 2 * math.pi * STADIUM_R
#: A stadium as (x, y, bulge): two straight edges, two half circles (bulge 1 = 180 deg).
STADIUM_XYB = [(0, 0, 0), (STADIUM_L, 0, 1), (STADIUM_L, 2 * STADIUM_R, 0),
               (0, 2 * STADIUM_R, 1)]


def dxf_file(tmp_path: Path, draw, *, version: str = "R2010", units: int | None = 4) -> Path:
    return write_dxf(tmp_path / "part.dxf", draw, units=units, version=version)


def test_lwpolyline_with_bulges_and_a_circle_hole(tmp_path):
    def draw(msp):
        msp.add_lwpolyline(STADIUM_XYB, format="xyb", close=True)
        msp.add_circle((STADIUM_L / 2, STADIUM_R), 2.0)

    result = read_dxf(dxf_file(tmp_path, draw), chord_error=FINE)
    (part,) = result.outlines
    check_outline(part, area_mm2=STADIUM_AREA - math.pi * 4.0,
                  perimeter_mm=STADIUM_PERIMETER)
    assert len(part.holes) == 1 and part.circle is None and part.name is None
    assert np.count_nonzero(~part.smooth) == 2  # the two straight edges
    assert result.healed == ()


@pytest.mark.parametrize("save", ["binary", "bom"])
def test_a_binary_dxf_and_one_with_a_byte_order_mark_read_as_the_ascii_one(tmp_path, save):
    """AutoCAD's "Save As DXF, binary", and an ASCII DXF a Windows editor saved with a
    UTF-8 byte-order mark: the same part as the plain file (both were "not a DXF
    file")."""
    doc = ezdxf.new("R2010")
    doc.header["$INSUNITS"] = 4
    doc.modelspace().add_lwpolyline(STADIUM_XYB, format="xyb", close=True)
    doc.modelspace().add_circle((STADIUM_L / 2, STADIUM_R), 2.0)
    plain, other = tmp_path / "plain.dxf", tmp_path / f"{save}.dxf"
    doc.saveas(plain)
    if save == "binary":
        doc.saveas(other, fmt="bin")
    else:
        other.write_bytes(b"\xef\xbb\xbf" + plain.read_bytes())
    (a,), (b,) = read_dxf(plain).outlines, read_dxf(other).outlines
    assert np.array_equal(a.exterior, b.exterior) and len(b.holes) == 1
    assert np.array_equal(a.holes[0], b.holes[0])


@pytest.mark.parametrize("version", ["R12", "R2000"])
def test_a_polyline_smoothed_by_pedit_spline_is_its_fitted_curve(tmp_path, version):
    """PEDIT Spline keeps the frame's control points in the POLYLINE (vertex flag 16)
    beside the fitted ones (flag 8): a CAD program draws the fitted curve only. The
    square frame was read too and crossed the curve ("crosses itself at (20, 40)")."""
    from ezdxf.math import Vec3, closed_uniform_bspline

    frame = [(0, 0), (40, 0), (40, 40), (0, 40)]
    fitted = [(p.x, p.y) for p in closed_uniform_bspline(
        [Vec3(x, y, 0) for x, y in frame], order=3).approximate(32)][:-1]

    def draw(msp):
        line = msp.add_polyline2d([], close=True)
        line.dxf.flags |= 4  # spline-fit vertices added
        line.dxf.smooth_type = 5
        line.append_vertices(frame, dxfattribs={"flags": 16})
        line.append_vertices(fitted, dxfattribs={"flags": 8})

    (part,) = read_dxf(dxf_file(tmp_path, draw, version=version)).outlines
    read, drawn = shapely.Polygon(part.exterior), shapely.Polygon(fitted)
    assert len(part.exterior) == len(fitted)
    assert read.symmetric_difference(drawn).area < 1e-9 * drawn.area
    assert part.smooth.all() and part.holes == ()


@pytest.mark.parametrize("backwards", [False, True])
def test_a_line_drawn_twice_is_drawn_once(tmp_path, backwards):
    """A rectangle of four LINEs, one of them copied onto itself (the same way or
    reversed): the rectangle, and ``healed`` says so. It was refused as open ("2 open
    ends remain ... the outline is not closed")."""
    corners = [(0, 0), (30, 0), (30, 20), (0, 20)]

    def draw(msp):
        for a, b in zip(corners, corners[1:] + corners[:1], strict=True):
            msp.add_line(a, b)
        msp.add_line(*((corners[1], corners[0]) if backwards else (corners[0], corners[1])))

    result = read_dxf(dxf_file(tmp_path, draw))
    (part,) = result.outlines
    check_outline(part, area_mm2=600.0, perimeter_mm=100.0)
    assert result.healed == ("dropped 1 open piece drawn twice",)


def test_line_arc_chain_with_round_off_gaps_is_joined(tmp_path):
    gap = 1e-6

    def draw(msp):
        msp.add_line((0, gap), (STADIUM_L, -gap))
        msp.add_arc((STADIUM_L, STADIUM_R), STADIUM_R, -90, 90)
        msp.add_line((STADIUM_L + gap, 2 * STADIUM_R), (0, 2 * STADIUM_R + gap))
        msp.add_arc((0, STADIUM_R), STADIUM_R, 90, 270)

    result = read_dxf(dxf_file(tmp_path, draw), chord_error=FINE)
    (part,) = result.outlines
    check_outline(part, area_mm2=STADIUM_AREA, perimeter_mm=STADIUM_PERIMETER)
    assert np.count_nonzero(~part.smooth) == 2
    (note,) = result.healed
    assert note.startswith("joined 4 chain ends") and "1e-06" in note


def test_an_inch_drawing_written_to_four_decimals_closes(tmp_path):
    """A part drawn in inches and written to 4 decimals: the line that starts where the
    arc ends has its end rounded to 0.0001 in, while the reader recomputes the arc's end
    from its centre and angles, 1.6 um away. They join (the gap is reported), and the part
    is its true size in mm."""
    length, radius, turn = 2.0, 0.75, 42.0  # in, in, degrees
    end = (length + radius * math.sin(math.radians(turn)),
           radius - radius * math.cos(math.radians(turn)))
    written = (round(end[0], 4), round(end[1], 4))
    assert math.dist(end, written) * 25.4 > 1.5e-3  # the premise: more than 1 um apart

    def draw(msp):
        msp.add_line((0.0, 0.0), (length, 0.0))
        msp.add_arc((length, radius), radius, 270, 270 + turn)
        msp.add_line(written, (0.0, 1.25))
        msp.add_line((0.0, 1.25), (0.0, 0.0))

    result = read_dxf(dxf_file(tmp_path, draw, units=1), chord_error=FINE)
    (part,) = result.outlines
    sector = math.radians(turn) / 2 * radius**2 - 0.5 * radius * radius * math.sin(
        math.radians(turn))  # the arc's cap beyond its chord
    chord = shapely.Polygon([(0, 0), (length, 0), end, (0, 1.25)]).area
    assert shapely.Polygon(part.exterior).area == pytest.approx(
        (chord + sector) * 25.4**2, rel=1e-4)
    (note,) = result.healed
    assert note == "joined 1 chain end with gaps up to 0.0016 mm"


def test_circle_is_reported_as_circle(tmp_path):
    result = read_dxf(dxf_file(tmp_path, lambda msp: msp.add_circle((5, -3), 10.0)),
                      chord_error=FINE)
    (part,) = result.outlines
    check_outline(part, area_mm2=math.pi * 100, perimeter_mm=2 * math.pi * 10)
    assert part.circle == pytest.approx((5, -3, 10))
    assert part.smooth.all()
    # Every vertex on the circle; the chord midpoints within the chord error of it.
    r = np.linalg.norm(part.exterior - [5, -3], axis=1)
    mid = 0.5 * (part.exterior + np.roll(part.exterior, -1, axis=0))
    assert np.allclose(r, 10) and (10 - np.linalg.norm(mid - [5, -3], axis=1)).max() <= FINE


def test_two_half_arcs_make_a_circle(tmp_path):
    def draw(msp):
        msp.add_arc((0, 0), 4.0, 0, 180)
        msp.add_arc((0, 0), 4.0, 180, 360)

    (part,) = read_dxf(dxf_file(tmp_path, draw)).outlines
    assert part.circle == pytest.approx((0, 0, 4))


def test_ellipse(tmp_path):
    def draw(msp):
        msp.add_ellipse((1, 2), major_axis=(0, 8), ratio=0.5)

    (part,) = read_dxf(dxf_file(tmp_path, draw), chord_error=FINE).outlines
    a, b = 8.0, 4.0
    h = ((a - b) / (a + b)) ** 2  # Ramanujan's perimeter, exact to ~1e-7 here
    check_outline(part, area_mm2=math.pi * a * b,
                  perimeter_mm=math.pi * (a + b) * (1 + 3 * h / (10 + math.sqrt(4 - 3 * h))))
    assert part.smooth.all() and part.circle is None


@pytest.mark.parametrize(("start", "end"), [(-math.pi, math.pi), (math.pi / 2, 2.5 * math.pi)])
def test_a_full_ellipse_whose_parameters_do_not_start_at_0(tmp_path, start, end):
    """A full ELLIPSE written from -pi to pi (or any start, once round): ezdxf samples no
    point of it, which failed (exit 1); it is the whole ellipse, here with a round hole."""
    def draw(msp):
        msp.add_ellipse((1, 2), major_axis=(8, 0), ratio=0.5, start_param=start, end_param=end)
        msp.add_ellipse((1, 2), major_axis=(0, 2), ratio=1.0, start_param=start, end_param=end)

    (part,) = read_dxf(dxf_file(tmp_path, draw), chord_error=FINE).outlines
    h = (4 / 12) ** 2
    check_outline(part, area_mm2=math.pi * (8 * 4 - 2 * 2),
                  perimeter_mm=math.pi * 12 * (1 + 3 * h / (10 + math.sqrt(4 - 3 * h))))
    assert len(part.holes) == 1


@pytest.mark.parametrize("degree", [2, 3])
def test_spline_closed_by_a_line(tmp_path, degree):
    """A clamped quadratic B-spline on 3 points is the parabola y = 2x - x^2/10, 0 <= x <=
    20. Degree 3 on the same 3 control points is what some exporters write for a short
    curve, and ezdxf refuses: CAD programs draw it as that quadratic."""
    def draw(msp):
        msp.add_open_spline([(0, 0), (10, 20), (20, 0)], degree=degree)
        msp.add_line((20, 0), (0, 0))

    (part,) = read_dxf(dxf_file(tmp_path, draw), chord_error=FINE).outlines
    arc_length = 5 * (2 * math.sqrt(5) + math.asinh(2))
    check_outline(part, area_mm2=400 / 3, perimeter_mm=arc_length + 20)
    assert np.count_nonzero(~part.smooth) == 1


def test_a_closed_spline_through_fit_points_closes_through_the_first(tmp_path):
    """12 fit points on a circle of radius 20, the closed flag set and no control points:
    one closed outline through every fit point, the circle's area and length."""
    fit = [(20 * math.cos(a), 20 * math.sin(a)) for a in np.arange(12) * math.pi / 6]

    def draw(msp):
        msp.add_spline(fit).closed = True

    (part,) = read_dxf(dxf_file(tmp_path, draw), chord_error=FINE).outlines
    check_outline(part, area_mm2=400 * math.pi, perimeter_mm=40 * math.pi)
    ring = shapely.LinearRing(part.exterior)
    assert max(ring.distance(shapely.Point(p)) for p in fit) < FINE


def test_a_fit_point_repeated_in_a_row_is_one(tmp_path):
    """Fit points (10, 0) twice in a row: ezdxf's fit failed on them (a singular matrix)
    and the SPLINE was called no curve; it is the curve through each point once."""
    def drawn(fit):
        def draw(msp):
            msp.add_spline(fit)
            msp.add_line(fit[-1], fit[0])
        return draw

    once = [(0, 0), (10, 0), (10, 10), (0, 10)]
    (twice,) = read_dxf(write_dxf(tmp_path / "twice.dxf", drawn([*once[:2], *once[1:]])),
                        chord_error=FINE).outlines
    (part,) = read_dxf(write_dxf(tmp_path / "once.dxf", drawn(once)),
                       chord_error=FINE).outlines
    assert np.array_equal(twice.exterior, part.exterior)


@pytest.mark.parametrize(("fit", "closed", "problem"), [
    # an IndexError inside ezdxf (exit 1)
    ([(5, 5)] * 3, False, "a SPLINE with 0 control points and 3 fit points (1 distinct) "
     "is no curve"),
    # a seam tangent of no length (ZeroDivisionError, exit 1)
    ([(0, 0), (10, 0)], True, "is closed through 2 fit points only, which enclose no area"),
])
def test_a_spline_through_too_few_distinct_fit_points_is_named(tmp_path, fit, closed,
                                                               problem):
    def draw(msp):
        msp.add_spline(fit).closed = closed
        msp.add_circle((50, 0), 5)

    with pytest.raises(InputError) as info:
        read_dxf(dxf_file(tmp_path, draw))
    assert problem in info.value.problem


def test_a_spline_of_one_control_point_is_no_curve(tmp_path):
    def draw(msp):
        msp.add_open_spline([(0, 0)], degree=3)

    with pytest.raises(InputError, match="SPLINE with 1 control points"):
        read_dxf(dxf_file(tmp_path, draw))


def _periodic(msp, *, knots_off_by: int = 0):
    """A closed periodic cubic spline on a 20 mm square's corners, as LibreCAD writes it:
    control points wrapped, uniform knots 0..10 (``knots_off_by`` one more or fewer, as
    some exporters write them)."""
    from ezdxf.math import closed_uniform_bspline

    spline = msp.add_spline()
    spline.apply_construction_tool(closed_uniform_bspline([(0, 0), (20, 0), (20, 20),
                                                           (0, 20)], order=4))
    spline.closed = True
    if knots_off_by:
        spline.knots = list(spline.knots)[:knots_off_by] if knots_off_by < 0 else [
            *spline.knots, spline.knots[-1] + 1.0]


def _periodic_area() -> float:
    """The area of that spline, sampled finely over its valid knots (3 to 7)."""
    from ezdxf.math import closed_uniform_bspline

    curve = closed_uniform_bspline([(0, 0), (20, 0), (20, 20), (0, 20)], order=4)
    return shapely.Polygon([curve.point(t).vec2 for t in np.linspace(3, 7, 4001)]).area


@pytest.mark.parametrize("knots_off_by", [0, -1, 1])
def test_a_closed_periodic_spline_closes(tmp_path, knots_off_by):
    """Sampled over its valid knots, not its whole knot vector, whose ends lie off the
    curve (it came out open: exit 2); with a knot too few or too many it is the closed
    uniform spline on its control points (a traceback: exit 1)."""
    (part,) = read_dxf(dxf_file(tmp_path, lambda msp: _periodic(msp, knots_off_by=knots_off_by)),
                       chord_error=FINE).outlines
    assert area(part) == pytest.approx(_periodic_area(), rel=1e-4)
    assert part.smooth.all()


def test_a_drawing_with_no_header_is_read_as_mm(tmp_path):
    """ENTITIES alone, as small exporters write: ezdxf makes up a header whose units are
    metres, and the part came out 1000 times too large."""
    path = tmp_path / "bare.dxf"
    lines = "".join(f"  0\nLINE\n  8\n0\n 10\n{a[0]}\n 20\n{a[1]}\n 11\n{b[0]}\n 21\n{b[1]}\n"
                    for a, b in [((0, 0), (9, 0)), ((9, 0), (9, 6)), ((9, 6), (0, 6)),
                                 ((0, 6), (0, 0))])
    path.write_text(f"  0\nSECTION\n  2\nENTITIES\n{lines}  0\nENDSEC\n  0\nEOF\n")
    result = read_dxf(path)
    (part,) = result.outlines
    assert area(part) == pytest.approx(54.0)
    assert any("no drawing units" in note for note in result.healed)


def test_a_drawing_of_mm_whose_header_says_metres_is_refused_as_a_unit_mistake(tmp_path):
    """A 40 x 30 plate drawn in mm in a file whose $INSUNITS says metres (ezdxf's default
    header) reads as 40 m: refused naming the file's own header and how to mend it (it
    named a JSON set's 'units'), and read as it was drawn once the header says mm."""
    def draw(msp):
        msp.add_lwpolyline([(0, 0), (40, 0), (40, 30), (0, 30)], close=True)

    with pytest.raises(InputError) as err:
        read_file(dxf_file(tmp_path, draw, units=6))
    assert err.value.problem == ("its outlines reach 40 m from its origin, beyond the 10 m "
                                 "of any part: its header says $INSUNITS = 6 (Meters): if "
                                 "it was drawn in mm, set $INSUNITS to 4 (mm) or 0 (none) "
                                 "(--units is for files that state none)")
    (part,) = read_file(dxf_file(tmp_path, draw, units=4)).outlines
    assert area(part) == pytest.approx(1200.0)


def test_hidden_entities_are_not_parts(tmp_path):
    """What a CAD program does not show is no part: an entity flagged invisible, or on a
    layer that is off or frozen (and a block placed on one); the healed note counts them."""
    def draw(msp):
        doc = msp.doc
        doc.layers.add("OFF").off()
        doc.layers.add("FROZEN").freeze()
        msp.add_lwpolyline([(0, 0), (30, 0), (30, 20), (0, 20)], close=True)
        msp.add_lwpolyline([(40, 0), (50, 0), (50, 10)], close=True,
                           dxfattribs={"layer": "OFF"})
        msp.add_lwpolyline([(60, 0), (70, 0), (70, 10)], close=True,
                           dxfattribs={"layer": "FROZEN"})
        msp.add_lwpolyline([(80, 0), (90, 0), (90, 10)], close=True,
                           dxfattribs={"invisible": 1})
        block = doc.blocks.new("TAB")
        block.add_lwpolyline([(0, 0), (5, 0), (5, 5)], close=True)
        msp.add_blockref("TAB", (100, 0), dxfattribs={"layer": "FROZEN"})

    result = read_dxf(dxf_file(tmp_path, draw))
    assert [area(o) for o in result.outlines] == [pytest.approx(600.0)]
    assert "ignored 4 hidden entities (invisible, or on layers that are off or frozen)" \
        in result.healed


def test_a_drawing_of_filled_regions_only_is_read_from_their_boundaries(tmp_path):
    """HATCH entities alone (a sign or laser-cutting export): each boundary an outline, an
    inner one a hole, an arc edge sampled (it was refused: 'only HATCH'); beside outline
    entities a HATCH stays ignored (the nesting test above)."""
    def draw(msp):
        frame = msp.add_hatch()
        frame.paths.add_polyline_path([(0, 0), (30, 0), (30, 30), (0, 30)], is_closed=True)
        frame.paths.add_polyline_path([(10, 10), (20, 10), (20, 20), (10, 20)],
                                      is_closed=True)
        tab = msp.add_hatch()
        edges = tab.paths.add_edge_path()
        edges.add_line((40, 0), (60, 0))
        edges.add_arc((50, 0), radius=10, start_angle=0, end_angle=180)

    result = read_dxf(dxf_file(tmp_path, draw), chord_error=FINE)
    frame, tab = sorted(result.outlines, key=lambda o: o.exterior[:, 0].min())
    assert area(frame) == pytest.approx(800.0) and len(frame.holes) == 1
    assert area(tab) == pytest.approx(50 * math.pi, rel=REL)
    assert any("boundaries of 2 HATCH" in note for note in result.healed)


def test_a_hatch_boundary_flagged_open_is_closed_by_an_edge(tmp_path):
    """A HATCH's polyline boundary whose flag says open still bounds the region filled:
    its last vertex was moved onto its first, and the 40 x 20 rectangle read as a
    triangle of half its area with no word, the three-vertex triangle as nothing."""
    def draw(msp):
        msp.add_hatch().paths.add_polyline_path([(0, 0), (40, 0), (40, 20), (0, 20)],
                                                is_closed=False)
        msp.add_hatch().paths.add_polyline_path([(50, 0), (60, 0), (55, 8)], is_closed=False)

    rectangle, triangle = sorted(read_dxf(dxf_file(tmp_path, draw)).outlines,
                                 key=lambda o: o.exterior[:, 0].min())
    assert area(rectangle) == pytest.approx(800.0) and len(rectangle.exterior) == 4
    assert area(triangle) == pytest.approx(40.0)


def test_a_hatch_with_an_elliptic_edge_of_no_size_is_named(tmp_path):
    """ezdxf divided by the edge's axis ratio 0 (ZeroDivisionError, exit 1)."""
    def draw(msp):
        edges = msp.add_hatch().paths.add_edge_path()
        edges.add_ellipse((0, 0), major_axis=(10, 0), ratio=0.0)

    with pytest.raises(InputError, match=r"a HATCH \(handle \w+\) has an elliptic boundary "
                                         r"edge of axis ratio 0"):
        read_dxf(dxf_file(tmp_path, draw))


def test_r12_polyline_is_read_unitless_as_mm(tmp_path):
    def draw(msp):
        msp.add_polyline2d(STADIUM_XYB, format="xyb", close=True)

    result = read_dxf(dxf_file(tmp_path, draw, version="R12", units=None), chord_error=FINE)
    (part,) = result.outlines
    check_outline(part, area_mm2=STADIUM_AREA, perimeter_mm=STADIUM_PERIMETER)
    assert any("$INSUNITS" in note and "mm" in note for note in result.healed)


@pytest.mark.parametrize(("units", "mm"), [("in", 25.4), ("cm", 10.0), ("mm", 1.0)])
def test_a_unitless_drawing_is_read_in_the_units_asked_and_a_stated_unit_wins(
        tmp_path, units, mm):
    """``units``: the unit of a drawing with no ``$INSUNITS`` (R12 has none), said in
    ``healed``; a drawing that states mm stays mm whatever is asked."""
    def draw(msp):
        msp.add_polyline2d(STADIUM_XYB, format="xyb", close=True)

    result = read_dxf(dxf_file(tmp_path, draw, version="R12", units=None), chord_error=FINE,
                      units=units)
    (part,) = result.outlines
    check_outline(part, area_mm2=STADIUM_AREA * mm**2, perimeter_mm=STADIUM_PERIMETER * mm)
    assert f"no drawing units ($INSUNITS): read as {units}" in result.healed
    (stated,) = read_dxf(dxf_file(tmp_path, draw, units=4), chord_error=FINE,
                         units=units).outlines
    check_outline(stated, area_mm2=STADIUM_AREA, perimeter_mm=STADIUM_PERIMETER)
    with pytest.raises(InputError, match=r"part\.dxf: units 'ft' unknown"):
        read_dxf(dxf_file(tmp_path, draw, units=4), units="ft")


@pytest.mark.parametrize(("code", "mm"), [
    (1, 25.4), (2, 304.8), (5, 10.0), (6, 1000.0), (9, 0.0254), (10, 914.4), (13, 0.001),
    (14, 100.0), (21, 1200.0 / 3.937)])
def test_insunits_scale_to_mm(tmp_path, code, mm):
    """A 10 x 20 mm rectangle drawn in each unit (microns, mils, decimetres and US survey
    feet were refused as unsupported)."""
    side = 10.0 / mm

    def draw(msp):
        msp.add_lwpolyline([(0, 0), (side, 0), (side, 2 * side), (0, 2 * side)], close=True)

    (part,) = read_dxf(dxf_file(tmp_path, draw, units=code)).outlines
    check_outline(part, area_mm2=200.0, perimeter_mm=60.0)
    assert not part.smooth.any()


def test_even_odd_nesting_and_ignored_entities(tmp_path):
    def draw(msp):
        for side in (40, 30, 20, 10):  # nested squares: part, hole, part, hole
            o = (40 - side) / 2
            msp.add_lwpolyline([(o, o), (o + side, o), (o + side, o + side), (o, o + side)],
                               close=True)
        msp.add_text("label")
        msp.add_point((100, 100))

    result = read_dxf(dxf_file(tmp_path, draw))
    assert sorted(area(o) for o in result.outlines) == pytest.approx([400 - 100, 1600 - 900])
    assert all(len(o.holes) == 1 for o in result.outlines)
    assert result.healed == ("ignored 1 POINT, 1 TEXT",)


def test_block_references_are_exploded(tmp_path):
    def draw(msp):
        block = msp.doc.blocks.new("PART")
        block.add_lwpolyline([(0, 0), (10, 0), (10, 5), (0, 5)], close=True)
        msp.add_blockref("PART", (0, 0))
        msp.add_blockref("PART", (20, 0), dxfattribs={"xscale": 2, "yscale": 2})

    result = read_dxf(dxf_file(tmp_path, draw))
    assert sorted(area(o) for o in result.outlines) == pytest.approx([50, 200])


def test_a_block_entity_is_named_by_its_handle_in_the_block(tmp_path):
    """An entity a block reference places is ezdxf's copy, with no handle: named by the
    block's own entity and the block ("an ARC (handle None)" named nothing to find), as
    deep as references nest."""
    def draw(msp):
        msp.doc.blocks.new("HOLE").add_arc((0, 0), 0.0, 0, 90)
        msp.doc.blocks.new("PLATE").add_blockref("HOLE", (5, 5))
        msp.add_blockref("PLATE", (0, 0))

    path = dxf_file(tmp_path, draw)
    arc = ezdxf.readfile(path).blocks.get("HOLE")[0]
    with pytest.raises(InputError) as info:
        read_dxf(path)
    assert info.value.problem.startswith(f"an ARC (handle {arc.dxf.handle} in block 'HOLE') "
                                         "has radius 0")


def test_mirrored_arc_keeps_its_place(tmp_path):
    # Extrusion (0, 0, -1) mirrors x: the OCS centre (-5, 0) is (5, 0) in the world.
    def draw(msp):
        msp.add_circle((-5, 0), 2.0, dxfattribs={"extrusion": (0, 0, -1)})

    (part,) = read_dxf(dxf_file(tmp_path, draw)).outlines
    assert part.circle == pytest.approx((5, 0, 2))
    assert ccw(part.exterior)


@pytest.mark.parametrize(("name", "expected_area"), [("link", None), ("disc", math.pi * 144)])
def test_shared_cases_match_their_twins(name, expected_area):
    result = read_dxf(DATA / f"{name}.dxf")
    (twin,) = json.loads((DATA / f"{name}.twin.json").read_text())["objects"]
    (part,) = result.outlines
    twin_shape = ShapelyPolygon(twin["vertices"], twin.get("holes", []))
    assert area(part) == pytest.approx(twin_shape.area, rel=REL)
    assert perimeter(part.exterior) == pytest.approx(twin_shape.exterior.length, rel=REL)
    assert len(part.holes) == len(twin.get("holes", []))
    if expected_area is not None:
        assert part.circle == pytest.approx((0, 0, 12))


# --- DXF bad files ---------------------------------------------------------------------------

def _bowtie(msp):
    msp.add_lwpolyline([(0, 0), (10, 10), (10, 0), (0, 10)], close=True)


def _open_polylines(msp):
    msp.add_lwpolyline([(0, 0), (10, 0), (10, 10)])
    msp.add_lwpolyline([(0, 10), (0, 1)])


def _bare(entity, name, value):
    """``entity`` with attribute ``name`` set to ``value``, which ezdxf's setters refuse
    (files hold such values all the same)."""
    entity.dxf.unprotected_set(name, value)


@pytest.mark.parametrize(("draw", "units", "problem"), [
    (_bowtie, 4, "crosses itself"),
    (_open_polylines, 4, "4 open ends remain"),
    (lambda msp: msp.add_lwpolyline([(0, 0), (10, 0), (5, 0)], close=True), 4,
     "encloses no area"),
    (lambda msp: msp.add_circle((0, 0), 1), 3, "$INSUNITS = 3 (Miles)"),
    (lambda msp: msp.add_text("only a label"), 4, "no outline entities"),
    (lambda msp: None, 4, "no outline entities"),
    # numbers ezdxf reads as written, which failed deep in the sampling (exit 1)
    (lambda msp: msp.add_line((0, 0), (math.inf, 0)), 4, "a LINE (handle"),
    (lambda msp: msp.add_lwpolyline([(0, 0), (10, math.nan), (0, 10)], close=True), 4,
     "has a NaN or infinite number"),
    (lambda msp: msp.add_circle((0, 0), math.nan), 4, "a CIRCLE (handle"),
    (lambda msp: msp.add_circle((0, 0), 0.0), 4, "has radius 0, which no CAD program draws"),
    (lambda msp: msp.add_arc((0, 0), -3.0, 0, 90), 4, "an ARC (handle"),
    # ellipses ezdxf samples no curve of, which failed inside it or on no points (exit 1)
    (lambda msp: _bare(msp.add_ellipse((0, 0), (8, 0), 0.5), "major_axis", Vec3()), 4,
     "has a major axis 0 long and axis ratio 0.5, which no CAD program draws"),
    (lambda msp: msp.add_ellipse((0, 0), (8, 0), 0.5, start_param=1, end_param=1), 4,
     "starts and ends at parameter 1, so it draws no curve"),
    # ezdxf's DXFStructureError came out of the reader (exit 1)
    (lambda msp: msp.add_blockref("GONE", (0, 0)), 4,
     "places block 'GONE', which the file does not define"),
])
def test_bad_dxf_drawings(tmp_path, draw, units, problem):
    path = dxf_file(tmp_path, draw, units=units)
    with pytest.raises(InputError) as info:
        read_dxf(path)
    assert problem in info.value.problem and info.value.source == str(path)
    assert "\n" not in str(info.value)


def test_an_ellipse_of_axis_ratio_0_is_named(tmp_path):
    """Axis ratio 0 (ezdxf writes none, but reads it): the flat ellipse failed inside
    ezdxf's sampling (exit 1)."""
    path = dxf_file(tmp_path, lambda msp: msp.add_ellipse((0, 0), (8, 0), 0.5))
    text = path.read_text()
    assert text.count("\n 40\n0.5\n") == 1
    path.write_text(text.replace("\n 40\n0.5\n", "\n 40\n0.0\n"))
    with pytest.raises(InputError) as info:
        read_dxf(path)
    assert "has a major axis 8 long and axis ratio 0, which no CAD program draws" in \
        info.value.problem


@pytest.mark.parametrize("beside", [False, True])
def test_a_loop_drawn_twice_is_named_not_an_empty_set(tmp_path, beside):
    """Two identical closed LWPOLYLINEs nest even-odd as each other's hole and leave no
    part: said in the drawing's terms (it was "'objects' must be a non-empty list", a
    JSON key); beside a third shape the pair vanished without a word."""
    def draw(msp):
        for _ in range(2):
            msp.add_lwpolyline([(0, 0), (40, 0), (40, 10), (0, 10)], close=True)
        if beside:
            msp.add_lwpolyline([(60, 0), (90, 0), (90, 30)], close=True)

    with pytest.raises(InputError) as info:
        read_dxf(dxf_file(tmp_path, draw))
    assert info.value.problem.startswith("outlines 1 and 2 coincide")
    assert "\n" not in str(info.value)


def test_open_ends_are_named_where_they_are(tmp_path):
    """A stray LINE beside a closed part: refused, as a broken outline would be (a part
    with a gap must not vanish from the plan), with the loose ends and how far each is
    from the next end, so that the drawing can be mended."""
    def draw(msp):
        msp.add_lwpolyline([(0, 0), (40, 0), (40, 10), (0, 10)], close=True)
        msp.add_line((0, -10), (40, -10))

    with pytest.raises(InputError) as info:
        read_dxf(dxf_file(tmp_path, draw))
    assert "2 open ends remain" in info.value.problem
    assert ("at (0, -10) 40 mm from the next loose end, (40, -10) 40 mm from the next "
            "loose end") in info.value.problem


@pytest.mark.parametrize(("content", "problem"), [
    (b"", "the file is empty"),
    (b"hello\nthis is not a drawing\n", "not a DXF file"),
    (b"  0\nSECTION\n  2\nENTITIES\n  0\nLINE\n 10\nnot-a-number\n", "broken DXF"),
])
def test_unreadable_dxf_files(tmp_path, content, problem):
    path = tmp_path / "bad.dxf"
    path.write_bytes(content)
    with pytest.raises(InputError) as info:
        read_dxf(path)
    assert problem in info.value.problem


def test_missing_files_and_bad_chord_error(tmp_path):
    with pytest.raises(InputError, match="cannot read the file"):
        read_dxf(tmp_path / "missing.dxf")
    (tmp_path / "folder.dxf").mkdir()  # there, but not readable as a file
    with pytest.raises(InputError, match="cannot read the file"):
        read_dxf(tmp_path / "folder.dxf")
    with pytest.raises(InputError, match="cannot read the file"):
        read_svg(tmp_path / "missing.svg")
    with pytest.raises(InputError, match="chord error"):
        read_dxf(DATA / "disc.dxf", chord_error=0.0)


# --- SVG -------------------------------------------------------------------------------------

def svg_file(tmp_path: Path, body: str, *, size: str = 'width="100mm" height="50mm"',
             view_box: str = "0 0 100 50") -> Path:
    path = tmp_path / "part.svg"
    path.write_text(f'<svg xmlns="http://www.w3.org/2000/svg" '
                    f'xmlns:xlink="http://www.w3.org/1999/xlink" {size} viewBox="{view_box}">'
                    f"{body}</svg>")
    return path


def test_svg_rect_is_flipped_to_y_up(tmp_path):
    (part,) = read_svg(svg_file(tmp_path, '<rect id="r" x="10" y="5" width="30" height="20"/>')
                       ).outlines
    check_outline(part, area_mm2=600, perimeter_mm=100)
    assert part.name == "r" and not part.smooth.any() and part.circle is None
    # The top edge y = 5 (down) lies 5 mm below the top of the 50 mm page.
    assert part.exterior[:, 1].max() == pytest.approx(45)


def test_svg_circle_ids_and_image_ignored(tmp_path):
    body = ('<circle id="c" cx="20" cy="20" r="10"/><ellipse cx="60" cy="20" rx="8" ry="4"/>'
            '<image x="0" y="0" width="10" height="10" xlink:href="photo.png"/>'
            '<text x="1" y="1">label</text>')
    result = read_svg(svg_file(tmp_path, body), chord_error=FINE)
    circle, ellipse = sorted(result.outlines, key=lambda o: o.exterior[:, 0].min())
    check_outline(circle, area_mm2=math.pi * 100, perimeter_mm=2 * math.pi * 10)
    assert circle.name == "c" and circle.circle == pytest.approx((20, 30, 10), abs=1e-6)
    assert ellipse.name is None and ellipse.circle is None and ellipse.smooth.all()
    assert area(ellipse) == pytest.approx(math.pi * 32, rel=REL)
    assert result.healed == ("ignored 1 images, 1 texts",)


@pytest.mark.parametrize("body", [
    # ``visibility: hidden`` (in a style, an attribute or a CSS class) draws nothing, as
    # ``display: none`` does
    ('<style>.ghost { visibility: hidden; }</style>'
     '<rect id="seen" x="0" y="0" width="20" height="10"/>'
     '<rect x="30" y="0" width="10" height="10" class="ghost"/>'
     '<rect x="50" y="0" width="10" height="10" style="visibility:hidden"/>'
     '<rect x="70" y="0" width="10" height="10" visibility="collapse"/>'
     '<rect x="90" y="0" width="10" height="10" style="display:none"/>'),
    # neither filled nor stroked, or wholly transparent (they were read as parts); a shape
    # drawn as its outline only (no fill, a stroke) is seen
    ('<rect id="seen" x="0" y="0" width="20" height="10" fill="none" stroke="black"/>'
     '<rect x="30" y="0" width="10" height="10" fill="none" stroke="none"/>'
     '<rect x="50" y="0" width="10" height="10" style="fill:none"/>'
     '<rect x="70" y="0" width="10" height="10" opacity="0"/>'),
], ids=["hidden", "unpainted"])
def test_svg_shapes_a_browser_shows_nothing_of_are_not_parts(tmp_path, body):
    """What a browser shows nothing of is no part, and the note counts it."""
    result = read_svg(svg_file(tmp_path, body), chord_error=FINE)
    assert [o.name for o in result.outlines] == ["seen"]
    assert result.healed == ("ignored 3 hidden shapes",)


def test_svg_path_with_arcs_and_a_hole(tmp_path):
    r, length = STADIUM_R, STADIUM_L
    d = (f"M 10 10 L {10 + length} 10 A {r} {r} 0 0 1 {10 + length} {10 + 2 * r} "
         f"L 10 {10 + 2 * r} A {r} {r} 0 0 1 10 10 Z "
         f"M 20 14 v 4 h 4 v -4 Z")  # wound against the outline: a hole under nonzero
    (part,) = read_svg(svg_file(tmp_path, f'<path id="slot" d="{d}"/>'), chord_error=FINE
                       ).outlines
    check_outline(part, area_mm2=STADIUM_AREA - 16, perimeter_mm=STADIUM_PERIMETER)
    assert len(part.holes) == 1 and np.count_nonzero(~part.smooth) == 2


@pytest.mark.parametrize(("size", "mm_per_unit"), [
    ('width="100mm" height="50mm"', 1.0), ('width="10cm" height="5cm"', 1.0),
    ('width="200mm" height="100mm"', 2.0), ('width="4in" height="2in"', 1.016),
    ('width="288pt" height="144pt"', 1.016), ('width="384px" height="192px"', 1.016),
    ("", 25.4 / 96),
])
def test_svg_size_and_view_box_scale(tmp_path, size, mm_per_unit):
    path = svg_file(tmp_path, '<rect x="10" y="10" width="20" height="10"/>', size=size)
    (part,) = read_svg(path).outlines
    check_outline(part, area_mm2=200 * mm_per_unit**2, perimeter_mm=60 * mm_per_unit)


def test_svg_transforms(tmp_path):
    body = ('<g transform="translate(50 25) rotate(30)"><rect x="-5" y="-5" width="10" '
            'height="10"/></g><circle id="big" cx="10" cy="10" r="2" '
            'transform="scale(2) rotate(10)"/>')
    result = read_svg(svg_file(tmp_path, body), chord_error=FINE)
    square, circle = sorted(result.outlines, key=lambda o: o.circle is not None)
    check_outline(square, area_mm2=100, perimeter_mm=40)
    centre = 2 * np.array([[math.cos(0.1745329), -math.sin(0.1745329)],
                           [math.sin(0.1745329), math.cos(0.1745329)]]) @ [10, 10]
    assert circle.circle == pytest.approx((centre[0], 50 - centre[1], 4), abs=1e-5)
    assert area(circle) == pytest.approx(math.pi * 16, rel=REL)


def test_svg_open_strokes_are_ignored_and_joined_subpaths_kept(tmp_path):
    body = ('<polyline points="0,0 10,0 10,10" fill="none" stroke="black"/>'
            '<line x1="50" y1="0" x2="60" y2="0"/>'
            '<path id="two-halves" d="M 20 20 L 40 20 L 40 30"/>'
            '<path id="two-halves" d="M 40 30 L 20 30 L 20 20"/>')
    result = read_svg(svg_file(tmp_path, body))
    (part,) = result.outlines
    assert area(part) == pytest.approx(200) and part.name == "two-halves"
    assert result.healed == ("ignored open strokes with 4 loose ends",)


def test_svg_element_with_several_parts_gets_numbered_names(tmp_path):
    d = "M 0 0 h 10 v 10 h -10 Z M 20 0 h 10 v 10 h -10 Z"
    result = read_svg(svg_file(tmp_path, f'<path id="pair" d="{d}"/>'))
    assert sorted(o.name for o in result.outlines) == ["pair-1", "pair-2"]


def test_shared_two_parts_svg():
    result = read_svg(DATA / "two-parts.svg", chord_error=FINE)
    parts = {o.name: o for o in result.outlines}
    assert set(parts) == {"rounded-triangle", "tab"}
    check_outline(parts["tab"], area_mm2=800, perimeter_mm=120)
    # The rounded triangle: the polygon through its arc ends plus the three circular
    # segments (r = 5, minor arcs bulging outwards).
    ends = np.array([[10, 50], [40, 50], [44, 43], [29, 15], [21, 15], [6, 43]], float)
    chords = [np.linalg.norm(ends[k] - ends[k - 1]) for k in (2, 4, 0)]
    angles = [2 * math.asin(c / 10) for c in chords]
    segments = sum(12.5 * (a - math.sin(a)) for a in angles)
    straight = sum(np.linalg.norm(ends[k + 1] - ends[k]) for k in (0, 2, 4))
    check_outline(parts["rounded-triangle"],
                  area_mm2=ShapelyPolygon(ends).area + segments,
                  perimeter_mm=straight + 5 * sum(angles))


def test_svg_arc_of_zero_radius_is_a_line(tmp_path):
    """SVG 1.1, F.6.2: an arc with rx or ry 0 is a straight line to its end (it raised
    ZeroDivisionError, exit 1)."""
    path = tmp_path / "arc0.svg"
    path.write_text('<svg xmlns="http://www.w3.org/2000/svg" width="100mm" height="100mm" '
                    'viewBox="0 0 100 100"><path d="M 50 50 L 80 50 A 0 0 0 0 1 80 70 '
                    'L 50 70 Z"/></svg>')
    (outline,) = read_svg(path).outlines
    assert ShapelyPolygon(outline.exterior).area == pytest.approx(600.0)
    assert len(outline.exterior) == 4


# --- SVG bad files ---------------------------------------------------------------------------

@pytest.mark.parametrize(("content", "problem"), [
    ("", "the file is empty"),
    ("<html><body>no drawing</body></html>", "not an SVG file"),
    ('<svg xmlns="http://www.w3.org/2000/svg"><rect width="1"', "not an SVG file"),
    ('<svg xmlns="http://www.w3.org/2000/svg"><line x1="0" y1="0" x2="9" y2="9"/></svg>',
     "no closed outline"),
    # what was passed over is named, as the DXF reader names it
    ('<svg xmlns="http://www.w3.org/2000/svg"><text x="0" y="9">part</text></svg>',
     "no shape to read as a part (only texts)"),
    ('<svg xmlns="http://www.w3.org/2000/svg"><path d="M 0 0 L 10 10 L 10 0 L 0 10 Z"/>'
     "</svg>", "crosses itself"),
    ('<svg xmlns="http://www.w3.org/2000/svg"><rect width="10" height="10"/>'
     '<rect x="5" y="5" width="10" height="10"/></svg>', "outlines 1 and 2 cross"),
    # a symbol's viewBox maps into a box that neither it nor its <use> sizes
    ('<svg xmlns="http://www.w3.org/2000/svg"><defs><symbol id="s" viewBox="0 0 10 10">'
     '<rect width="10" height="5"/></symbol></defs>'
     '<use href="#s" x="5" y="5"/></svg>', "<symbol id='s'> with a viewBox has no width"),
])
def test_bad_svg_files(tmp_path, content, problem):
    path = tmp_path / "bad.svg"
    path.write_text(content)
    with pytest.raises(InputError) as info:
        read_svg(path)
    assert problem in info.value.problem and "\n" not in str(info.value)


# --- sampling --------------------------------------------------------------------------------

@settings(max_examples=40, deadline=None)
@given(radius=st.floats(0.05, 5000), error=st.floats(1e-4, 1.0),
       sweep=st.floats(0.1, 2 * math.pi))
def test_arc_chords_stay_within_the_chord_error(radius, error, sweep):
    pts = arc_points((0, 0), radius, 0.3, sweep, chord_error=error)
    mid = 0.5 * (pts[1:] + pts[:-1])
    # 1e-6: the round-off of the sampled points themselves (seen: 1.1e-8 relative)
    assert (radius - np.linalg.norm(mid, axis=1)).max() <= error * (1 + 1e-6)
    assert np.allclose(np.linalg.norm(pts, axis=1), radius)


@settings(max_examples=20, deadline=None)
@given(a=st.floats(1, 100), ratio=st.floats(0.05, 1), error=st.floats(1e-3, 0.5))
def test_sampled_curve_stays_within_the_chord_error(a, ratio, error):
    def ellipse(t):
        return np.column_stack([a * np.cos(2 * np.pi * t), a * ratio * np.sin(2 * np.pi * t)])

    pts = sample_curve(ellipse, chord_error=error)
    dense = shapely.points(ellipse(np.linspace(0, 1, 4001)))
    assert shapely.distance(ShapelyPolygon(pts).exterior, dense).max() <= error
