"""Each CAD format round-trips through the whole tool (issue 13): a test writes a file (with
ezdxf, trimesh or as SVG text), the CLI plans it, and the outline in plan.json matches the
shape drawn, by closed form, within 0.1 %: its area (holes taken out) and its exterior
perimeter (what pins and neighbours touch), and the holes' perimeters, each exact shape's
against its own. The plan must be held (exit 0, ``held``, the independent checker agrees)
and the plate STL must read back closed.

The default chord error (0.01 mm) bounds sampling far below 0.1 % here: a chord of a
circle of radius ``r`` loses ``4 e / (3 r)`` of its area and ``e / (3 r)`` of its length
(``e`` the chord error), 0.07 % and 0.02 % at ``r`` = 20 mm; a hole's perimeter is held to
0.1 % only from ``r`` = 3.3 mm up (the holes drawn here are 4 and 5 mm), and holes are small
against their parts' areas. ``--budget 30`` scores the greedy arrangement only: a second a case.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh
from ezdxf.math import rational_bspline_from_arc
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon as ShapelyPolygon

from sgmo.inputs.dxf import read_dxf

from .cad import plan_files, write_dxf

REL = 1e-3
INCH = 25.4


class Shape:
    """What a part should read back as: area (holes out), exterior and hole perimeters."""

    def __init__(self, area: float, perimeter: float, holes: tuple[float, ...] = ()):
        self.area, self.perimeter, self.holes = area, perimeter, holes


def stadium(length: float, radius: float) -> tuple[float, float]:
    """Area and perimeter of a slot: a rectangle ``length`` by ``2 radius`` with half
    circles on its short sides."""
    return 2 * radius * length + math.pi * radius**2, 2 * length + 2 * math.pi * radius


def rounded_rectangle(w: float, h: float, r: float) -> tuple[float, float]:
    return w * h - (4 - math.pi) * r**2, 2 * (w + h) - 8 * r + 2 * math.pi * r


def check_shapes(plan: dict, expected: dict[str, Shape]) -> None:
    objects = {o["id"]: o for o in plan["objects"]}
    assert sorted(objects) == sorted(expected)
    for pid, shape in expected.items():
        o = objects[pid]
        placed = ShapelyPolygon(o["vertices"], o["holes"])
        assert placed.is_valid
        assert placed.area == pytest.approx(shape.area, rel=REL), pid
        assert placed.exterior.length == pytest.approx(shape.perimeter, rel=REL), pid
        holes = sorted(ShapelyPolygon(h).length for h in o["holes"])
        assert holes == pytest.approx(sorted(shape.holes), rel=REL), pid


# --- DXF ------------------------------------------------------------------------------------


SLOT_L, SLOT_R, SLOT_HOLE = 30.0, 8.0, 4.0


def draw_slot(scale: float):
    """A slot of LWPOLYLINE bulges (two half circles) with a CIRCLE hole, in drawing units
    of ``scale`` mm."""
    def draw(msp):
        xyb = [(0, 0, 0), (SLOT_L, 0, 1), (SLOT_L, 2 * SLOT_R, 0), (0, 2 * SLOT_R, 1)]
        msp.add_lwpolyline([(x / scale, y / scale, b) for x, y, b in xyb], format="xyb",
                           close=True)
        msp.add_circle((SLOT_L / 2 / scale, SLOT_R / scale), SLOT_HOLE / scale)
    return draw


@pytest.mark.parametrize(("units", "scale"), [(4, 1.0), (1, INCH)], ids=["mm", "inch"])
def test_dxf_lwpolyline_with_bulges_and_a_hole(tmp_path, units, scale):
    path = write_dxf(tmp_path / "slot.dxf", draw_slot(scale), units=units)
    area, perimeter = stadium(SLOT_L, SLOT_R)
    hole = math.pi * SLOT_HOLE**2
    check_shapes(plan_files(tmp_path, path),
                 {"slot": Shape(area - hole, perimeter, (2 * math.pi * SLOT_HOLE,))})


def test_dxf_line_arc_chain_in_inches(tmp_path):
    """A rounded rectangle 1.6 x 1.0 in, corners 0.25 in, of four LINEs and four ARCs."""
    w, h, r = 1.6, 1.0, 0.25

    def draw(msp):
        msp.add_line((r, 0), (w - r, 0))
        msp.add_arc((w - r, r), r, 270, 360)
        msp.add_line((w, r), (w, h - r))
        msp.add_arc((w - r, h - r), r, 0, 90)
        msp.add_line((w - r, h), (r, h))
        msp.add_arc((r, h - r), r, 90, 180)
        msp.add_line((0, h - r), (0, r))
        msp.add_arc((r, r), r, 180, 270)

    path = write_dxf(tmp_path / "plate.dxf", draw, units=1)
    area, perimeter = rounded_rectangle(w * INCH, h * INCH, r * INCH)
    check_shapes(plan_files(tmp_path, path), {"plate": Shape(area, perimeter)})


def test_dxf_circle_is_held_up_to_its_rotation(tmp_path):
    r = 20.0
    path = write_dxf(tmp_path / "disc.dxf", lambda msp: msp.add_circle((3, -4), r), units=4)
    plan = plan_files(tmp_path, path)
    check_shapes(plan, {"disc": Shape(math.pi * r**2, 2 * math.pi * r)})
    assert plan["objects"][0]["held_up_to"] == "rotation"


def test_dxf_spline_half_disc(tmp_path):
    """A half disc: a rational SPLINE that is exactly a half circle, closed by a LINE."""
    r = 15.0

    def draw(msp):
        arc = rational_bspline_from_arc(center=(0, 0), radius=r, start_angle=0,
                                        end_angle=180)
        msp.add_spline().apply_construction_tool(arc)
        msp.add_line((-r, 0), (r, 0))

    path = write_dxf(tmp_path / "half.dxf", draw, units=4)
    check_shapes(plan_files(tmp_path, path),
                 {"half": Shape(0.5 * math.pi * r**2, math.pi * r + 2 * r)})


@settings(max_examples=12, deadline=None)
@given(w=st.floats(5.0, 80.0), h=st.floats(5.0, 80.0), turn=st.floats(0.0, 360.0),
       inch=st.booleans())
def test_dxf_rectangles_read_back_at_any_size_and_turn(tmp_path_factory, w, h, turn, inch):
    """Any rectangle, turned any way, in mm or inches, reads back as itself (no planning:
    the reader alone)."""
    scale = INCH if inch else 1.0
    a = math.radians(turn)
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    corners = np.array([[0, 0], [w, 0], [w, h], [0, h]]) @ rot.T + [7.0, -3.0]
    path = tmp_path_factory.mktemp("rect") / "rect.dxf"
    write_dxf(path, lambda msp: msp.add_lwpolyline((corners / scale).tolist(), close=True),
              units=1 if inch else 4)
    (part,) = read_dxf(path).outlines
    assert ShapelyPolygon(part.exterior).area == pytest.approx(w * h, rel=1e-9)
    assert ShapelyPolygon(part.exterior).length == pytest.approx(2 * (w + h), rel=1e-9)
    assert np.abs(np.sort(part.exterior, axis=0) - np.sort(corners, axis=0)).max() < 1e-9


# --- SVG ------------------------------------------------------------------------------------

#: 160 x 100 mm drawn on a 320 x 200 viewBox: a user unit is 0.5 mm, and y points down.
SVG = """<svg xmlns="http://www.w3.org/2000/svg" width="160mm" height="100mm"
     viewBox="0 0 320 200">
  <path id="slot" transform="translate(40 30) rotate(20)"
        d="M 0 0 L 60 0 A 20 20 0 0 1 60 40 L 0 40 A 20 20 0 0 1 0 0 Z
           M 20 20 A 10 10 0 1 0 40 20 A 10 10 0 1 0 20 20 Z"/>
  <rect id="plate" x="220" y="10" width="80" height="50" rx="10"/>
  <circle id="disc" cx="250" cy="140" r="40"/>
</svg>
"""


def test_svg_path_with_arcs_and_a_transform_a_rect_and_a_circle(tmp_path):
    """One drawing, three parts, sized in mm through width and viewBox: the slot (30 mm
    long, 10 mm radius, a 5 mm hole; arcs, turned and moved by its transform), a rounded
    rect 40 x 25 mm with 5 mm corners, a disc of radius 20 mm."""
    path = tmp_path / "parts.svg"
    path.write_text(SVG)
    slot_area, slot_perimeter = stadium(30.0, 10.0)
    plate_area, plate_perimeter = rounded_rectangle(40.0, 25.0, 5.0)
    # what is read is under test: the play limit's tightening of these curved parts (15 s
    # at 1 mm) is the CAD corpus's (test_corpus, test_inputs_cli)
    plan = plan_files(tmp_path, str(path), options=("--max-play", "inf"))
    check_shapes(plan, {
        "slot": Shape(slot_area - math.pi * 5.0**2, slot_perimeter, (2 * math.pi * 5.0,)),
        "plate": Shape(plate_area, plate_perimeter),
        "disc": Shape(math.pi * 20.0**2, 2 * math.pi * 20.0)})
    rounds = {o["id"]: o["held_up_to"] for o in plan["objects"]}
    assert rounds == {"slot": None, "plate": None, "disc": "rotation"}


# --- meshes ---------------------------------------------------------------------------------

#: A 40 x 30 mm plate, 6 mm thick, with a through hole: a regular hexagon of side 6 mm.
PLATE_W, PLATE_H, HEX, THICK = 40.0, 30.0, 6.0, 6.0


def plate_with_hole() -> trimesh.Trimesh:
    a = np.arange(6) * math.pi / 3
    hexagon = np.column_stack([20 + HEX * np.cos(a), 15 + HEX * np.sin(a)])
    outline = ShapelyPolygon([(0, 0), (PLATE_W, 0), (PLATE_W, PLATE_H), (0, PLATE_H)],
                             [hexagon])
    mesh = trimesh.creation.extrude_polygon(outline, THICK)
    assert mesh.is_watertight
    return mesh


@pytest.mark.parametrize("suffix", ["stl", "3mf", "obj", "ply"])
def test_mesh_extruded_plate_with_a_through_hole(tmp_path, suffix):
    """The four mesh formats. A 3MF names its objects (trimesh calls a nameless mesh
    ``geometry_0``): the scene written names it ``bracket``, as a CAD export would."""
    path = tmp_path / f"bracket.{suffix}"
    if suffix == "3mf":
        scene = trimesh.Scene()
        scene.add_geometry(plate_with_hole(), geom_name="bracket", node_name="bracket")
        scene.export(path)
    else:
        plate_with_hole().export(path)
    plan = plan_files(tmp_path, f"{path}:2", options=("--max-play", "inf"))  # as the SVG's
    hexagon = 1.5 * math.sqrt(3) * HEX**2
    shape = Shape(PLATE_W * PLATE_H - hexagon, 2 * (PLATE_W + PLATE_H), (6 * HEX,))
    check_shapes(plan, {"bracket-1": shape, "bracket-2": shape})
    assert all(o["height"] == pytest.approx(THICK) for o in plan["objects"])
