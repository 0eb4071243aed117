"""The mesh reader: round trips through trimesh-made files, the shared nut case, bad files."""

from __future__ import annotations

import json
import math
import re
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
import shapely
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st

from sgmo.errors import InputError
from sgmo.inputs import load_object_set
from sgmo.inputs.mesh import read_mesh

DATA = Path(__file__).parent / "data" / "cad"
CHORD = 0.01


def write(mesh: trimesh.Trimesh, path: Path) -> Path:
    mesh.export(path)
    return path


def area_and_perimeter(exterior, holes=()) -> tuple[float, float]:
    polygon = shapely.Polygon(exterior, list(holes))
    return polygon.area, polygon.length


def box(extents=(30.0, 20.0, 10.0)) -> trimesh.Trimesh:
    return trimesh.creation.box(extents=extents)


def assert_conventions(outline) -> None:
    """Exterior counter-clockwise, holes clockwise, solid resting on z = 0."""
    assert shapely.LinearRing(outline.exterior).is_ccw
    assert all(not shapely.LinearRing(h).is_ccw for h in outline.holes)
    assert len(outline.smooth) == len(outline.exterior)
    vertices, faces = outline.solid
    assert vertices[:, 2].min() == pytest.approx(0.0, abs=1e-9)
    assert vertices[:, 2].max() == pytest.approx(outline.height)
    assert faces.shape[1] == 3


@pytest.mark.parametrize("suffix", [".stl", ".3mf", ".obj", ".ply"])
def test_box_round_trip(tmp_path, suffix):
    result = read_mesh(write(box(), tmp_path / f"box{suffix}"))
    (outline,) = result.outlines
    area, perimeter = area_and_perimeter(outline.exterior)
    assert area == pytest.approx(600.0, rel=1e-9)
    assert perimeter == pytest.approx(100.0, rel=1e-9)
    assert outline.height == pytest.approx(10.0)
    assert sorted(np.ptp(outline.exterior, axis=0)) == pytest.approx([20.0, 30.0])
    assert outline.holes == () and outline.circle is None and not outline.smooth.any()
    assert result.healed == ()
    assert_conventions(outline)


def test_cylinder_is_a_circle(tmp_path):
    # 128 sections: the mesh's own sag, 10 (1 - cos(pi / 128)) = 0.003 mm, is under the chord
    cylinder = trimesh.creation.cylinder(radius=10.0, height=5.0, sections=128)
    (outline,) = read_mesh(write(cylinder, tmp_path / "cyl.stl"), chord_error=CHORD).outlines
    cx, cy, r = outline.circle
    assert math.hypot(cx, cy) < CHORD and abs(r - 10.0) < CHORD
    area, _ = area_and_perimeter(outline.exterior)
    assert area == pytest.approx(math.pi * 100.0, rel=1e-3)
    assert outline.smooth.all() and outline.height == pytest.approx(5.0)


def test_through_hole_is_a_hole(tmp_path):
    plate = box().difference(trimesh.creation.cylinder(radius=4.0, height=20.0, sections=64))
    (outline,) = read_mesh(write(plate, tmp_path / "plate.stl")).outlines
    (hole,) = outline.holes
    assert outline.circle is None and not outline.smooth.any()
    assert len(hole) == 64
    area, _ = area_and_perimeter(outline.exterior, outline.holes)
    hole_area = 0.5 * 64 * 16.0 * math.sin(2 * math.pi / 64)
    assert area == pytest.approx(600.0 - hole_area, rel=1e-6)  # manifold3d works in float32
    assert_conventions(outline)


def test_box_on_its_side_is_laid_flat(tmp_path):
    path = write(box((30.0, 10.0, 20.0)), tmp_path / "side.stl")
    (outline,) = read_mesh(path).outlines
    assert area_and_perimeter(outline.exterior) == pytest.approx((600.0, 100.0))
    assert outline.height == pytest.approx(10.0)
    assert_conventions(outline)


@pytest.mark.parametrize(("up", "area", "height"), [("z", 300.0, 20.0), ("y", 600.0, 10.0),
                                                    ("x", 200.0, 30.0)])
def test_up_overrides_the_resting_face(tmp_path, up, area, height):
    path = write(box((30.0, 10.0, 20.0)), tmp_path / "side.stl")
    (outline,) = read_mesh(path, up=up).outlines
    assert area_and_perimeter(outline.exterior)[0] == pytest.approx(area)
    assert outline.height == pytest.approx(height)
    assert_conventions(outline)


def test_two_bodies_are_two_parts(tmp_path):
    pair = trimesh.util.concatenate([box(), box((10.0, 10.0, 10.0)).apply_translation((50, 0, 0))])
    outlines = read_mesh(write(pair, tmp_path / "two.stl")).outlines
    assert sorted(area_and_perimeter(o.exterior)[0] for o in outlines) == pytest.approx([100, 600])


@pytest.mark.parametrize(("extents", "centre", "parts", "area"), [
    # a plus of two 30 x 6 bars crossing at their middles (no vertex of one inside the
    # other): one part of 2 * 180 - 36 mm2, as a slicer prints it
    ((6.0, 30.0), (0.0, 0.0), 1, 324.0),
    ((6.0, 30.0), (12.0, 12.0), 1, 324.0),  # an L: they share 6 x 6 mm at one end
    # along the first bar's long face, touching it: two parts; and apart: two
    ((30.0, 6.0), (0.0, 6.0), 2, 360.0),
    ((6.0, 30.0), (40.0, 0.0), 2, 360.0),
])
def test_overlapping_bodies_of_one_mesh_are_one_part(tmp_path, extents, centre, parts, area):
    """Tinkercad writes a part grouped of overlapping shapes as overlapping shells: they are
    one part (their union), said so; bodies that only touch or lie apart stay two."""
    bar = box((30.0, 6.0, 5.0))
    other = box((*extents, 5.0)).apply_translation((*centre, 0.0))
    result = read_mesh(write(trimesh.util.concatenate([bar, other]), tmp_path / "two.stl"))
    assert len(result.outlines) == parts
    assert sum(area_and_perimeter(o.exterior, o.holes)[0] for o in result.outlines) == \
        pytest.approx(area, rel=1e-6)
    assert any("fused 2 overlapping bodies" in h for h in result.healed) == (parts == 1)
    assert all(o.height == pytest.approx(5.0) for o in result.outlines)


def inside_out(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """``mesh`` with every face turned inward: a void's shell, or an inside-out export."""
    mesh.invert()
    return mesh


@pytest.mark.parametrize("voids", [
    [box((20.0, 20.0, 6.0))],
    [box((10.0, 8.0, 4.0)).apply_translation((9.0, -10.0, 1.0))],
    [box((10.0, 10.0, 6.0)).apply_translation((x, 0.0, 0.0)) for x in (-10.0, 10.0)],
], ids=["centred", "off-centre", "two"])
def test_a_void_is_part_of_its_body(tmp_path, voids):
    """A box with closed voids inside, their faces pointing into them as a hollow solid's
    do: one part, the outer box seen from above, nothing flipped (they were split off,
    turned outward and planned as parts of their own)."""
    hollow = trimesh.util.concatenate([box((40.0, 40.0, 10.0)), *map(inside_out, voids)])
    result = read_mesh(write(hollow, tmp_path / "hollow.stl"))
    (outline,) = result.outlines
    assert area_and_perimeter(outline.exterior) == pytest.approx((1600.0, 160.0))
    assert outline.holes == () and outline.height == pytest.approx(10.0)
    assert len(outline.solid[1]) == 12 * (1 + len(voids)) and result.healed == ()
    assert_conventions(outline)


@pytest.mark.parametrize("inner_inside_out", [False, True])
def test_a_body_in_a_void_is_a_part_of_its_own(tmp_path, inner_inside_out):
    """A box in the void of a hollow box, beside another box: three parts; an inside-out
    inner box is turned (it is no void: it lies in one, not in a solid)."""
    inner = box((10.0, 10.0, 4.0))
    mesh = trimesh.util.concatenate([
        box((40.0, 40.0, 10.0)), inside_out(box((30.0, 30.0, 8.0))),
        inside_out(inner) if inner_inside_out else inner,
        box((20.0, 10.0, 10.0)).apply_translation((60.0, 0.0, 0.0))])
    result = read_mesh(write(mesh, tmp_path / "nested.stl"))
    areas = [area_and_perimeter(o.exterior)[0] for o in result.outlines]
    assert areas == pytest.approx([1600.0, 100.0, 200.0])
    assert result.healed == (("flipped 12 inward-facing faces",) if inner_inside_out else ())


@pytest.mark.parametrize(("shells", "area", "flipped"), [
    ([box()], 600.0, 12),
    ([box((40.0, 40.0, 10.0)), inside_out(box((20.0, 20.0, 6.0)))], 1600.0, 24),
], ids=["box", "hollow box"])
def test_an_inside_out_mesh_is_turned(tmp_path, shells, area, flipped):
    """Every face pointing into the material (an export that turned the mesh over): healed
    by turning it, a hollow one as one part, its void turned with it."""
    mesh = inside_out(trimesh.util.concatenate(shells))
    result = read_mesh(write(mesh, tmp_path / "inside-out.stl"))
    (outline,) = result.outlines
    assert area_and_perimeter(outline.exterior)[0] == pytest.approx(area)
    assert result.healed == (f"flipped {flipped} inward-facing faces",)
    assert_conventions(outline)


@pytest.mark.parametrize(("extra", "healed"), [
    ("duplicate", ("removed 1 duplicate faces",)),
    ("degenerate", ("removed 1 degenerate faces",)),
    ("both", ("removed 1 degenerate faces", "removed 1 duplicate faces"))])
def test_duplicate_and_degenerate_faces_are_dropped(tmp_path, extra, healed):
    """A face given twice, one of no area, or both in one file (which raised an
    IndexError: the second mask was made for the faces before the first was applied):
    the box, as a CAD import heals it, and ``healed`` says what went."""
    b = box()
    faces = [b.faces] + ([b.faces[:1]] if extra != "degenerate" else []) + \
        ([[[0, 0, 1]]] if extra != "duplicate" else [])
    mesh = trimesh.Trimesh(b.vertices, np.vstack(faces), process=False)
    result = read_mesh(write(mesh, tmp_path / "messy.stl"))
    (outline,) = result.outlines
    assert area_and_perimeter(outline.exterior)[0] == pytest.approx(600.0, rel=1e-9)
    assert outline.height == pytest.approx(10.0)
    assert result.healed == healed


def test_open_box_is_healed(tmp_path):
    mesh = box()
    mesh.update_faces(np.arange(2, 12))  # one side (two triangles) removed
    result = read_mesh(write(mesh, tmp_path / "open.stl"))
    assert area_and_perimeter(result.outlines[0].exterior) == pytest.approx((600.0, 100.0))
    assert any("filled" in phrase for phrase in result.healed)


def test_open_tube_is_read_from_its_silhouette(tmp_path):
    cup = trimesh.creation.cylinder(radius=10.0, height=5.0, sections=128)
    cup.update_faces(cup.face_normals[:, 2] < 0.5)  # no lid: a hole too large to fill
    result = read_mesh(write(cup, tmp_path / "cup.stl"))
    assert any("open" in phrase for phrase in result.healed)
    assert result.outlines[0].circle is not None


def test_messy_indexed_mesh_is_healed(tmp_path):
    mesh = box()
    faces = mesh.faces.copy()
    faces[:3] = faces[:3, ::-1]  # three inward-facing faces
    vertices = mesh.vertices[faces.ravel()]  # every vertex repeated
    path = tmp_path / "messy.obj"
    path.write_text("".join(f"v {x} {y} {z}\n" for x, y, z in vertices)
                    + "".join(f"f {3 * k + 1} {3 * k + 2} {3 * k + 3}\n" for k in range(12)))
    result = read_mesh(path)
    assert area_and_perimeter(result.outlines[0].exterior) == pytest.approx((600.0, 100.0))
    # 36 v lines on the 8 corners of the box
    assert "merged 28 duplicate vertices" in result.healed
    assert any("flipped" in p for p in result.healed)


def test_an_obj_with_texture_coordinates_and_normals_has_no_duplicates(tmp_path):
    """Blender's default OBJ: each face corner ``v/vt/vn``, each corner of the box a ``v``
    once. trimesh makes one vertex of each texture coordinate and normal a corner is used
    with, and the file was said to have 'merged 28 duplicate vertices'."""
    mesh = box()
    lines = [*(f"v {x} {y} {z}" for x, y, z in mesh.vertices), "vt 0 0", "vt 1 0", "vt 1 1",
             *(f"vn {x} {y} {z}" for x, y, z in mesh.face_normals)]
    lines += [" ".join(["f", *(f"{v + 1}/{j + 1}/{k + 1}" for j, v in enumerate(face))])
              for k, face in enumerate(mesh.faces)]
    path = tmp_path / "blender.obj"
    path.write_text("\n".join(lines) + "\n")
    result = read_mesh(path)
    assert area_and_perimeter(result.outlines[0].exterior) == pytest.approx((600.0, 100.0))
    assert not any("duplicate" in note for note in result.healed), result.healed


def test_nut_matches_its_twin():
    (outline,) = read_mesh(DATA / "nut.stl").outlines
    twin = json.loads((DATA / "nut.twin.json").read_text())["objects"][0]
    expected = area_and_perimeter(twin["vertices"], twin["holes"])
    assert area_and_perimeter(outline.exterior, outline.holes) == pytest.approx(expected, rel=1e-3)
    assert len(outline.holes) == 1 and len(outline.exterior) == 6
    assert outline.height == pytest.approx(6.0)
    assert_conventions(outline)


@settings(max_examples=20, deadline=None)
@given(extents=st.tuples(*[st.floats(1.0, 100.0)] * 3),
       quaternion=st.tuples(*[st.floats(-1.0, 1.0)] * 4).filter(lambda q: np.linalg.norm(q) > 0.1))
def test_any_turned_box_lies_on_its_largest_face(tmp_path_factory, extents, quaternion):
    mesh = box(extents)
    mesh.apply_transform(trimesh.transformations.quaternion_matrix(quaternion))
    path = write(mesh, tmp_path_factory.mktemp("turned") / "box.stl")
    (outline,) = read_mesh(path).outlines
    small, middle, large = sorted(extents)
    # STL stores float32: the turned corners move by ~1e-7 relative
    assert area_and_perimeter(outline.exterior)[0] == pytest.approx(middle * large, rel=1e-5)
    assert outline.height == pytest.approx(small, rel=1e-5)


@settings(max_examples=6, deadline=None)
@given(quaternion=st.tuples(*[st.floats(-1.0, 1.0)] * 4).filter(lambda q: np.linalg.norm(q) > 0.1))
def test_a_ring_lies_on_its_side_however_turned(tmp_path_factory, quaternion):
    """A torus (48 mm across, 8 mm tube) touches a table along a circle only, and each flat
    facet round its tube is a face it could stand on (1.4 degrees from toppling): turned
    any way in the file, it is laid on its side, an annulus 8 mm tall."""
    ring = trimesh.creation.torus(major_radius=20.0, minor_radius=4.0)
    ring.apply_transform(trimesh.transformations.quaternion_matrix(quaternion))
    (outline,) = read_mesh(write(ring, tmp_path_factory.mktemp("ring") / "ring.stl")).outlines
    assert outline.height == pytest.approx(8.0, rel=1e-4)
    assert len(outline.holes) == 1
    area = area_and_perimeter(outline.exterior, outline.holes)[0]
    assert area == pytest.approx(math.pi * (24.0**2 - 16.0**2), rel=0.01)


def test_a_bar_lies_on_its_side_and_a_rod_and_a_ball_roll_to_rest(tmp_path):
    """A bar 100 mm long could stand on its 10 x 10 mm end (5.7 degrees from toppling); of
    the faces it rests on, its largest is taken, so it lies on its side. A 4 mm rod of 128
    facets round it rests steadily on none (its end: 2.3 degrees; a facet: 2.8) and its
    end is its largest face: it rolls to where its centre of mass is lowest, onto its side.
    A ball, steady on no facet, is a circle."""
    (bar,) = read_mesh(write(box((10.0, 10.0, 100.0)), tmp_path / "bar.stl")).outlines
    assert bar.height == pytest.approx(10.0)
    rod = trimesh.creation.cylinder(radius=2.0, height=100.0, sections=128)
    (lying,) = read_mesh(write(rod, tmp_path / "rod.stl")).outlines
    assert lying.height == pytest.approx(4.0, rel=1e-3)
    ball = trimesh.creation.icosphere(subdivisions=3, radius=10.0)
    (round_,) = read_mesh(write(ball, tmp_path / "ball.stl")).outlines
    assert round_.circle is not None and round_.height == pytest.approx(20.0, rel=0.02)


@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 2**16),
       quaternion=st.tuples(*[st.floats(-1.0, 1.0)] * 4).filter(lambda q: np.linalg.norm(q) > 0.1),
       shift=st.tuples(*[st.floats(-800.0, 800.0)] * 3))
def test_a_noisy_plate_with_a_round_hole_lies_on_its_face(tmp_path_factory, seed, quaternion,
                                                          shift):
    """A 60 x 40 x 8 plate with a 96-gon hole, every vertex moved by 1e-4 mm of noise (a
    scan, a mesh from another exporter), turned and moved anywhere: it lies on its 60 x 40
    face with its hole, 8 mm tall. At a round-off flatness its faces were not flat, and it
    lay on an 8 mm side with no hole (found by fuzzing)."""
    ring = [(30 + 6 * math.cos(a), 20 + 6 * math.sin(a)) for a in np.arange(96) * math.pi / 48]
    mesh = trimesh.creation.extrude_polygon(
        shapely.Polygon([(0, 0), (60, 0), (60, 40), (0, 40)], [ring]), 8.0)
    mesh.vertices += np.random.default_rng(seed).normal(0.0, 1e-4, mesh.vertices.shape)
    mesh.apply_transform(trimesh.transformations.quaternion_matrix(quaternion))
    mesh.apply_translation(shift)
    (outline,) = read_mesh(write(mesh, tmp_path_factory.mktemp("noisy") / "plate.stl"),
                           chord_error=CHORD).outlines
    assert len(outline.holes) == 1
    area, _ = area_and_perimeter(outline.exterior, outline.holes)
    assert area == pytest.approx(2400.0 - math.pi * 36.0, rel=2e-3)
    assert outline.height == pytest.approx(8.0, abs=1e-3)


def test_step_without_the_extra_says_how_to_install(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "OCP", None)  # makes every `import OCP...` fail
    path = tmp_path / "part.step"
    path.write_text("ISO-10303-21;\n")
    with pytest.raises(InputError, match=r"pip install '\.\[step\]'") as info:
        read_mesh(path)
    assert "\n" not in str(info.value)


def test_step_round_trip(tmp_path):
    pytest.importorskip("OCP", reason="the optional step extra (cadquery-ocp) is not installed")
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Cut
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox, BRepPrimAPI_MakeCylinder
    from OCP.gp import gp_Ax2, gp_Dir, gp_Pnt
    from OCP.IFSelect import IFSelect_RetDone
    from OCP.STEPControl import STEPControl_AsIs, STEPControl_Writer

    plate = BRepPrimAPI_MakeBox(30.0, 20.0, 10.0).Shape()
    pin = BRepPrimAPI_MakeCylinder(gp_Ax2(gp_Pnt(15, 10, -1), gp_Dir(0, 0, 1)), 5.0, 12.0).Shape()
    writer = STEPControl_Writer()
    writer.Transfer(BRepAlgoAPI_Cut(plate, pin).Shape(), STEPControl_AsIs)
    path = tmp_path / "plate.step"
    assert writer.Write(str(path)) == IFSelect_RetDone

    (outline,) = read_mesh(path, chord_error=CHORD).outlines
    (hole,) = outline.holes
    area, _ = area_and_perimeter(outline.exterior, outline.holes)
    assert area == pytest.approx(600.0 - 25.0 * math.pi, rel=1e-3)
    assert outline.height == pytest.approx(10.0)
    radii = np.hypot(*(hole - [15.0, 10.0]).T)
    assert np.all(np.abs(radii - 5.0) <= CHORD)


@pytest.mark.parametrize(("name", "content", "message"), [
    ("garbage.stl", bytes(range(256)) * 3, "no triangles"),
    ("empty.stl", b"", "no triangles"),
    # a binary STL of a box cut 25 bytes short of its 12 triangles
    ("cut.stl", trimesh.exchange.stl.export_stl(box())[:-25],
     r"binary STL cut short \(its header counts 12 triangles, the file holds 11\)"),
    ("garbage.3mf", b"PK not really a zip", "not a readable 3MF"),
    ("broken.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "not a readable OBJ"),
    ("part.igs", b"", "unsupported extension"),
])
def test_bad_files_are_refused_in_one_line(tmp_path, name, content, message):
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(InputError, match=message) as info:
        read_mesh(path)
    assert "\n" not in str(info.value) and str(path) in str(info.value)


def test_flat_mesh_is_refused(tmp_path):
    sheet = trimesh.Trimesh([[0, 0, 0], [10, 0, 0], [10, 0, 5], [0, 0, 5]], [[0, 1, 2], [0, 2, 3]])
    with pytest.raises(InputError, match="no volume"):
        read_mesh(write(sheet, tmp_path / "sheet.stl"))


def test_all_vertical_faces_have_no_area_from_above(tmp_path):
    tube = trimesh.creation.cylinder(radius=10.0, height=5.0, sections=32)
    tube.update_faces(np.abs(tube.face_normals[:, 2]) < 0.5)  # side wall only
    with pytest.raises(InputError, match="no area seen from above"):
        read_mesh(write(tube, tmp_path / "tube.stl"), up="z")


def test_bad_options_are_refused(tmp_path):
    path = write(box(), tmp_path / "box.stl")
    with pytest.raises(InputError, match="up must be"):
        read_mesh(path, up="w")
    with pytest.raises(InputError, match="chord error"):
        read_mesh(path, chord_error=0.0)


def test_3mf_that_builds_nothing_says_so(tmp_path):
    # the package of a real 3MF with its build items taken out: trimesh fails on it with
    # KeyError('world'); the message says what the file lacks
    source = Path(__file__).parent / "data" / "3mf" / "xform.3mf"
    path = tmp_path / "nothing-built.3mf"
    with zipfile.ZipFile(source) as given_, zipfile.ZipFile(path, "w") as out:
        for name in given_.namelist():
            data = given_.read(name)
            if name.endswith(".model"):
                assert b"<item" in data
                data = re.sub(rb"<item[^>]*/>", b"", data)
            out.writestr(name, data)
    with pytest.raises(InputError, match="places no object: its <build> lists no <item>"):
        read_mesh(path)
    assert read_mesh(source).outlines  # the file it came from reads


def typed_3mf(path: Path, types: dict[str, str]) -> Path:
    """A 3MF of one 30 x 20 x 10 box per name of ``types``, side by side, each object of
    the 3MF type given (``model``, ``support``, ``other``...)."""
    scene = trimesh.Scene()
    for k, name in enumerate(types):
        scene.add_geometry(box().apply_translation((50.0 * k, 0.0, 0.0)), geom_name=name)
    scene.export(path)
    with zipfile.ZipFile(path) as package:
        items = {name: package.read(name) for name in package.namelist()}
    for name, kind in types.items():
        model = items["3D/3dmodel.model"]
        assert model.count(f'name="{name}"'.encode()) == 1
        items["3D/3dmodel.model"] = re.sub(rf'name="{name}"( type="\w+")?'.encode(),
                                           f'name="{name}" type="{kind}"'.encode(), model)
    with zipfile.ZipFile(path, "w") as package:
        for name, data in items.items():
            package.writestr(name, data)
    return path


def test_3mf_objects_that_are_no_part_are_left_out(tmp_path):
    """3MF core 4.1: ``support`` and ``solidsupport`` objects are removed after printing
    and ``other`` ones are not printed: no part to hold (trimesh placed them as parts)."""
    path = typed_3mf(tmp_path / "typed.3mf", {"arm": "model", "tower": "support",
                                              "raft": "solidsupport", "ref": "other",
                                              "foot": "model"})
    result = read_mesh(path)
    assert [o.name for o in result.outlines] == ["arm", "foot"]
    assert result.healed == ("left out 1 object of 3MF type 'other' (no part)",
                             "left out 1 object of 3MF type 'solidsupport' (no part)",
                             "left out 1 object of 3MF type 'support' (no part)")
    assert area_and_perimeter(result.outlines[1].exterior)[0] == pytest.approx(600.0)
    only = typed_3mf(tmp_path / "only.3mf", {"tower": "support"})
    with pytest.raises(InputError, match=r"only\.3mf: builds no part: every object its "
                                         r"<build> lists is of type support"):
        read_mesh(only)


def test_obj_objects_are_parts_named_in_file_order(tmp_path):
    """An OBJ's ``o`` objects are its parts: trimesh merged objects of one material into
    one mesh named after the first ('a-1', 'a-2', 'a-3'), and gives them last first."""
    lines, offset = [], 0
    for k, name in enumerate(["a", "b", "c"]):
        mesh = box((10.0, 10.0, 5.0))
        mesh.apply_translation((20.0 * k, 0.0, 2.5))
        lines += [f"o {name}", *(f"v {x} {y} {z}" for x, y, z in mesh.vertices),
                  *(f"f {a + offset + 1} {b + offset + 1} {c + offset + 1}"
                    for a, b, c in mesh.faces)]
        offset += len(mesh.vertices)
    path = tmp_path / "three.obj"
    path.write_text("\n".join(lines) + "\n")
    outlines = read_mesh(path).outlines
    assert [o.name for o in outlines] == ["a", "b", "c"]
    assert [round(float(np.min(o.exterior[:, 0])), 6) for o in outlines] == [-5.0, 15.0, 35.0]


def test_an_obj_object_of_two_materials_is_one_part(tmp_path):
    """A box whose sides use a second material (Blender writes ``usemtl`` per face group):
    one part named by its ``o`` line, the whole box (trimesh split it by material into
    'Plate_red', the box less its top, and a flat 'Plate_grey' that was dropped)."""
    mesh = box((40.0, 30.0, 5.0))
    lines = ["mtllib mats.mtl", "o Plate", *(f"v {x} {y} {z}" for x, y, z in mesh.vertices)]
    for k, (a, b, c) in enumerate(mesh.faces):
        if k in (0, 6):
            lines.append(f"usemtl {'grey' if k == 0 else 'red'}")
        lines.append(f"f {a + 1} {b + 1} {c + 1}")
    (tmp_path / "mats.mtl").write_text("newmtl grey\nKd 0.5 0.5 0.5\nnewmtl red\nKd 1 0 0\n")
    path = tmp_path / "plate.obj"
    path.write_text("\n".join(lines) + "\n")
    (outline,) = read_mesh(path).outlines
    assert outline.name == "Plate" and outline.height == pytest.approx(5.0)
    assert area_and_perimeter(outline.exterior)[0] == pytest.approx(1200.0)


def ascii_stl(solids: list[tuple[str, trimesh.Trimesh]]) -> str:
    """An ASCII STL of named solids, as OpenSCAD and CAD exporters write it."""
    out = []
    for name, mesh in solids:
        out.append(f"solid {name}")
        for tri, n in zip(mesh.triangles, mesh.face_normals, strict=True):
            out += [f"facet normal {n[0]} {n[1]} {n[2]}", "outer loop",
                    *(f"vertex {x} {y} {z}" for x, y, z in tri), "endloop", "endfacet"]
        out.append(f"endsolid {name}")
    return "\n".join(out) + "\n"


def test_an_ascii_stl_of_one_solid_is_named_by_its_file(tmp_path):
    """``solid OpenSCAD_Model`` is the exporter's name: two such files clashed as
    ``duplicate id``; a nameless ``solid`` gave trimesh's ``geometry_1``. Several named
    solids in one file name their parts."""
    for stem, header in (("bracket", "OpenSCAD_Model"), ("spacer", "OpenSCAD_Model"),
                         ("plain", "")):
        (tmp_path / f"{stem}.stl").write_text(ascii_stl([(header, box())]))
    paths = [str(tmp_path / f"{s}.stl") for s in ("bracket", "spacer", "plain")]
    assert [p.id for p in load_object_set(paths).parts] == ["bracket", "spacer", "plain"]
    two = tmp_path / "two.stl"
    two.write_text(ascii_stl([("arm", box()), ("foot", box((10.0, 10.0, 10.0))
                                                  .apply_translation((50, 0, 0)))]))
    assert sorted(o.name for o in read_mesh(two).outlines) == ["arm", "foot"]


def test_a_3mf_object_built_three_times_is_three_parts():
    """One object 'Clip' placed by three build items: Clip-1, Clip-2, Clip-3 (it was
    'duplicate id')."""
    parts = load_object_set([DATA.parent / "3mf" / "clip-thrice.3mf"]).parts
    assert [p.id for p in parts] == ["Clip-1", "Clip-2", "Clip-3"]


def test_two_flat_faces_are_no_part_and_say_so(tmp_path):
    """The top and bottom of a box without sides: each closes into a pillow of no volume,
    which manifold3d refused by raising (exit 1); the file has no volume (one line)."""
    mesh = box((40.0, 30.0, 5.0))
    flat = np.abs(mesh.face_normals[:, 2]) > 0.5
    path = write(trimesh.Trimesh(mesh.vertices, mesh.faces[flat]), tmp_path / "lids.stl")
    with pytest.raises(InputError, match="has no volume"):
        read_mesh(path)


@pytest.mark.parametrize("suffix", [".stl", ".obj", ".ply"])
def test_a_mesh_without_units_is_read_in_the_units_asked(tmp_path, suffix):
    """STL, OBJ and PLY state no unit: a box of 3 x 2 x 1 read with ``units='in'`` is
    76.2 x 50.8 mm and 25.4 mm tall, and ``healed`` says how it was read."""
    result = read_mesh(write(box((3.0, 2.0, 1.0)), tmp_path / f"box{suffix}"), units="in")
    (part,) = result.outlines
    lo, hi = np.min(part.exterior, axis=0), np.max(part.exterior, axis=0)
    assert hi - lo == pytest.approx([76.2, 50.8], abs=1e-6)
    assert part.height == pytest.approx(25.4)
    assert "no units in the file: read as in" in result.healed


def test_a_mesh_too_far_for_its_unit_names_the_unit_it_was_read_in(tmp_path):
    """A 1000 x 20 x 10 box about its origin reaches 12.7 m in inches, beyond any part: an
    STL (no unit) is named as read in the unit asked, a 3MF of metres as stating its
    own."""
    from sgmo.inputs import read_file

    stl = write(box((1000.0, 20.0, 10.0)), tmp_path / "bar.stl")
    with pytest.raises(InputError) as err:
        read_file(stl, units="in")
    assert err.value.problem.endswith("beyond the 10 m of any part: it states no unit of "
                                      "length and was read in in (--units)")
    assert read_file(stl, units="mm").outlines
    metres = write(box((24.0, 0.02, 0.01)), tmp_path / "bar.3mf")
    text = zipfile.ZipFile(metres).read("3D/3dmodel.model").decode()
    assert 'unit="millimeter"' in text
    with zipfile.ZipFile(metres) as old, zipfile.ZipFile(tmp_path / "m.3mf", "w") as new:
        for item in old.infolist():
            data = old.read(item)
            if item.filename == "3D/3dmodel.model":
                data = data.replace(b'unit="millimeter"', b'unit="meter"')
            new.writestr(item, data)
    with pytest.raises(InputError, match=r"m\.3mf: its outlines reach 12 m .*check the unit "
                                         r"of length the file states"):
        read_file(tmp_path / "m.3mf", units="mm")


def test_a_3mf_states_its_unit_whatever_is_asked(tmp_path):
    """A 3MF names its unit (millimetre here): ``units`` is not applied to it."""
    (part,) = read_mesh(write(box((30.0, 20.0, 10.0)), tmp_path / "box.3mf"),
                        units="in").outlines
    lo, hi = np.min(part.exterior, axis=0), np.max(part.exterior, axis=0)
    assert hi - lo == pytest.approx([30.0, 20.0], abs=1e-6)
    with pytest.raises(InputError, match=r"box\.3mf: units 'ft' unknown \(use one of mm, cm, in\)"):
        read_mesh(tmp_path / "box.3mf", units="ft")
