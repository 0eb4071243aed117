"""The printed solids: closed, one body, the volume predicted, pins exactly where planned."""

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import shapely
import trimesh

from fixtures import FixtureError, FixtureOptions, build_fixture, export
from fixtures.errors import SolidCheckError
from fixtures.export import write_3mf, write_stl
from fixtures.mesh import TriangleMesh, read_stl
from fixtures.solids import PINCH_WELD_MM, _pinches, _unpinched, cross_section
from fixtures.text import engraved_labels, text_size
from sgmo.objectset import ObjectSet

from . import slicer
from .slicer import needs_slicer


def _planned(name: str):
    from sgmo.planner import plan_object_set
    from sgmo.sets import builtin_set

    plan = plan_object_set(builtin_set(name))
    return plan, build_fixture(plan)


@pytest.fixture(scope="module")
def notched():
    """3 squares: one of the seven pins sits in a notch, touching two parts."""
    plan, fx = _planned("3-squares")
    assert plan.notch_pins == 1
    return plan, fx


def test_stl_files_read_back_closed_one_body_predicted_volume(default_fixture, tmp_path):
    _check_written(default_fixture, tmp_path)


def test_grooves_meeting_at_a_corner_still_write_a_closed_stl(tmp_path):
    """5 squares as planned touch only at some corners: the engraved grooves meet in a
    point there, which float32 STL used to merge into a non-manifold vertex."""
    _check_written(_planned("5-squares")[1], tmp_path)


def test_rings_touching_at_a_point_are_welded_there():
    """Two squares meeting at a corner, and a hole whose corner lies on another's edge:
    valid regions whose solids would have two vertices at one place. The cross-section
    welds each touch with a disc of PINCH_WELD_MM and loses no other area."""
    corner = shapely.union_all([shapely.box(0, 0, 10, 10), shapely.box(10, 10, 20, 20)])
    holes = shapely.Polygon([(0, 0), (30, 0), (30, 30), (0, 30)],
                            [[(5, 5), (5, 25), (15, 15)], [(15, 15), (25, 25), (25, 5)]])
    for region in (corner, holes):
        assert region.is_valid and _pinches(region)
        assert not _pinches(_unpinched(region))
        assert 0 < cross_section(region).area() - region.area < math.pi * PINCH_WELD_MM**2


def test_an_l_beside_a_hexagon_writes_a_closed_plate(tmp_path):
    """Their grooves snap onto one grid point, a touch that STL's float32 merged into a
    non-manifold edge: exit 1, "plate.stl: the STL read back is not the solid written"
    (found by fuzzing the CLI)."""
    from cli import EXIT_OK, main

    hexagon = [[60 + 20 * math.cos(a), 20 * math.sin(a)] for a in np.arange(6) * math.pi / 3]
    (tmp_path / "lhex.json").write_text(json.dumps({"objects": [
        {"id": "L", "vertices": [[0, 0], [40, 0], [40, 10], [10, 10], [10, 30], [0, 30]]},
        {"id": "hex", "vertices": hexagon}]}))
    out = tmp_path / "o"
    assert main([str(tmp_path / "lhex.json"), "--out", str(out), "--quiet",
                 "--max-play", "inf"]) == EXIT_OK
    plate = trimesh.load_mesh(out / "plate.stl")
    assert plate.is_watertight and len(plate.split(only_watertight=False)) == 1


def _check_written(fixture, tmp_path) -> None:
    for name, mesh in [("plate", fixture.plate), *fixture.parts.items()]:
        path = write_stl(mesh, tmp_path / f"{name}.stl")
        back = trimesh.load_mesh(path)  # another reader than ours
        assert back.is_watertight and back.is_winding_consistent
        assert len(back.split(only_watertight=False)) == 1
        assert back.volume == pytest.approx(mesh.volume, rel=1e-5)
        ours = read_stl(path)
        assert ours.is_watertight and len(ours.vertices) == len(back.vertices)
        assert ours.volume == pytest.approx(back.volume, rel=1e-9)


def test_part_volume_matches_geometry(default_plan, default_fixture):
    for obj in default_plan.objects:
        area = shapely.Polygon(obj.vertices).area
        assert default_fixture.parts[obj.id].volume == pytest.approx(area * obj.height, rel=0.01)


@pytest.mark.parametrize("which", ["default", "notched"])
def test_pins_stand_exactly_the_clearance_off_their_edges(which, request):
    plan, fx = (request.getfixturevalue("default_plan"), request.getfixturevalue(
        "default_fixture")) if which == "default" else request.getfixturevalue("notched")
    t = fx.options.plate_thickness
    footprints = {o.id: shapely.Polygon(o.vertices) for o in plan.objects}
    heights = {o.id: o.height for o in plan.objects}
    for finger in plan.fingers:
        for c in finger.contacts:  # a notch pin: both its edges
            material = slicer.section(fx.plate, t + 0.5 * heights[c.object])
            p, n = np.asarray(c.point), np.asarray(c.normal)
            outside = shapely.Point(p - (plan.clearance + 0.05) * n)
            assert material.contains(outside), "no pin material just outside the edge"
            for fp in footprints.values():
                assert material.intersection(fp).area < 1e-6, "pin material inside a part"
            own = next(g for g in getattr(material, "geoms", [material]) if g.contains(outside))
            gap = own.distance(footprints[c.object])
            assert gap == pytest.approx(plan.clearance, abs=0.01)


def test_3mf_holds_plate_and_parts_separately(default_fixture, tmp_path):
    """One object a solid, by name, mm, as another reader (trimesh) loads it: the same
    vertices and triangles; written twice, the same bytes."""
    path = write_3mf(default_fixture, tmp_path / "gripper.3mf")
    scene = trimesh.load(path, file_type="3mf", process=False)
    solids = {"plate": default_fixture.plate, **default_fixture.placed}
    assert sorted(scene.geometry) == sorted(solids)
    assert scene.units in (None, "millimeter", "millimeters", "mm")
    for name, mesh in solids.items():
        back = scene.geometry[name]
        assert np.array_equal(back.faces, mesh.faces)
        assert np.allclose(back.vertices, mesh.vertices, rtol=0.0, atol=1e-5)
    again = write_3mf(default_fixture, tmp_path / "again.3mf")
    assert again.read_bytes() == path.read_bytes()


@needs_slicer
def test_real_slicer_reads_the_3mf(default_fixture, tmp_path):
    """PrusaSlicer loads every object of the 3MF as one closed part of its volume."""
    info = slicer.info(write_3mf(default_fixture, tmp_path / "gripper.3mf"))
    solids = [default_fixture.plate, *default_fixture.placed.values()]
    assert info.count("manifold = yes") == len(solids)
    assert info.count("number_of_parts =  1") == len(solids)
    volumes = sorted(float(line.split("=")[1]) for line in info.splitlines()
                     if line.startswith("volume ="))
    assert volumes == pytest.approx(sorted(m.volume for m in solids), rel=1e-5)


def test_a_3mf_that_lost_a_triangle_is_refused(default_fixture, tmp_path, monkeypatch):
    """A writer that drops faces silently (here: the last triangle of the model) is
    caught by reading the file back: the object named, nothing claimed."""
    model = export._model

    def dropping(solids):
        body = model(solids)
        cut = body.rindex(b"<triangle ")
        return body[:cut] + body[body.index(b"/>", cut) + 2:]

    monkeypatch.setattr(export, "_model", dropping)
    last = list(default_fixture.placed)[-1]
    with pytest.raises(SolidCheckError, match=f"not as written: {last}"):
        write_3mf(default_fixture, tmp_path / "gripper.3mf")


@pytest.mark.parametrize("name", ['a"b', "c'd", "e\"f'g", "x&y<z>", "ü部品", " "])
def test_3mf_object_names_read_back_as_written(tmp_path, name):
    """Any part id (quotes of either kind, markup, any script) names its object: our
    read-back check and trimesh's reader both find it."""
    tet = TriangleMesh([[1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, 0]],
                       [[0, 1, 2], [0, 3, 1], [1, 3, 2], [2, 3, 0]])
    path = tmp_path / "n.3mf"
    path.write_bytes(export._package(export._model({"plate": tet, name: tet})))
    assert export._objects(path) == {"plate": (4, 4), name: (4, 4)}
    assert sorted(trimesh.load(path, file_type="3mf").geometry) == sorted(["plate", name])


def test_3mf_parts_stand_at_their_planned_poses(default_plan, default_fixture):
    t = default_fixture.options.plate_thickness
    for obj in default_plan.objects:
        mesh = default_fixture.placed[obj.id]
        v = np.asarray(obj.vertices)
        assert np.allclose(mesh.bounds[:, :2], [v.min(axis=0), v.max(axis=0)], atol=1e-4)
        assert np.allclose(mesh.bounds[:, 2], [t, t + obj.height], atol=1e-6)
        top = slicer.section(mesh, t + 0.5 * obj.height)
        assert top.symmetric_difference(shapely.Polygon(v)).area < 1e-3


def test_plate_larger_than_bed_is_refused_naming_the_largest_part(default_plan):
    with pytest.raises(FixtureError, match="does not fit") as info:
        build_fixture(default_plan, options=FixtureOptions(bed=(40.0, 40.0)))
    sizes = {o.id: np.ptp(np.asarray(o.vertices), axis=0).max() for o in default_plan.objects}
    named = str(info.value).split("the largest part, '")[1].split("'")[0]
    assert sizes[named] == max(sizes.values())


def test_a_plate_taller_than_the_printer_builds_is_refused(default_plan, default_fixture):
    """The plate and its pins stand ``plate_thickness`` + the tallest part high: refused
    on a printer that builds less, built on one that builds exactly as much."""
    tallest = max(o.height for o in default_plan.objects)
    z = default_fixture.plate.vertices[:, 2]
    assert (z.min(), z.max()) == pytest.approx((0.0, 4.0 + tallest))  # what is checked
    with pytest.raises(FixtureError, match=rf"stands {4.0 + tallest:g} mm high .* above the "
                                           rf"{tallest:g} mm the printer builds"):
        build_fixture(default_plan, options=FixtureOptions(build_height=tallest))
    assert build_fixture(default_plan, options=FixtureOptions(build_height=4.0 + tallest))
    with pytest.raises(FixtureError, match="build height must be above 0 mm"):
        FixtureOptions(build_height=0.0)


def test_a_plate_a_little_too_big_is_not_said_to_be_the_size_of_the_bed(default_plan,
                                                                        default_fixture):
    """The plate's size to 0.1 mm: a 97.4 x 80.9 mm plate on a 97 x 81 mm bed was "97 x
    81 mm and does not fit the 97 x 81 mm bed"."""
    x0, y0, x1, y1 = default_fixture.outline.bounds
    bed = (math.floor(x1 - x0), math.ceil(y1 - y0))
    with pytest.raises(FixtureError) as info:
        build_fixture(default_plan, options=FixtureOptions(bed=bed))
    assert f"the plate is {x1 - x0:.1f} x {y1 - y0:.1f} mm" in str(info.value)


@pytest.mark.parametrize("capped", [False, True])
def test_parts_that_fit_one_by_one_but_not_together_are_told_to_plan_fewer(
        default_plan, default_fixture, capped):
    """A bed a little smaller than the plate, where any one part would fit with its pins:
    the message is the number of parts laid together, not the largest part (an 80-part
    set was told its 36 x 70 mm bar was the problem), and says where the search stopped
    at its time cap before it found an arrangement that fits."""
    x0, y0, x1, y1 = default_fixture.outline.bounds
    plan = replace(default_plan, search=replace(default_plan.search, time_capped=capped))
    with pytest.raises(FixtureError) as info:
        build_fixture(plan, options=FixtureOptions(bed=(x1 - x0 - 1.0, y1 - y0 - 1.0)))
    said = str(info.value)
    assert f"its {len(plan.objects)} parts, laid together with their pins" in said
    assert "plan fewer parts at a time" in said and "the largest part" not in said
    assert ("time cap" in said) == capped


@needs_slicer
def test_real_slicer_accepts_the_plate(default_fixture, tmp_path):
    stl = write_stl(default_fixture.plate, tmp_path / "plate.stl")
    info = slicer.info(stl)
    assert "manifold = yes" in info
    assert "number_of_parts =  1" in info or "number_of_parts = 1" in info
    top = max(z for _, (z0, z1) in ((p, p.z) for p in default_fixture.pins) for z in [z1])
    layers = slicer.extrusion_by_layer(slicer.gcode(stl, tmp_path))
    reached = max(z for z, moves in layers.items() if moves > 0)
    assert reached == pytest.approx(top, abs=0.21), "the slicer dropped the pin tops"
    # every pin leaves material in the last layers, not just one
    assert layers[reached] >= len(default_fixture.pins)




def test_fixture_benchmark_plan_still_builds():
    """benchmarks/fixture.py makes its Plan by hand: it must keep up with the dataclass."""
    import importlib.util

    path = Path(__file__).parents[1] / "benchmarks" / "fixture.py"
    spec = importlib.util.spec_from_file_location("fixture_benchmark", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    plan = module._grid_plan(rows=1, cols=2, pins=4)
    assert len(plan.fingers) == 4 and len(plan.objects) == 2


@pytest.mark.parametrize(("height", "engrave", "marked"), [
    (0.3, True, False), (0.79, True, False), (0.8, True, True), (10.0, False, False)])
def test_a_part_gets_its_id_only_where_it_is_thick_enough_and_engraving_is_on(
        height, engrave, marked):
    """An id cut 0.4 mm deep into a 0.3 mm part cut it into four bodies (exit 1); a part
    thinner than twice the depth stays unmarked, as every part does with --no-engrave."""
    from sgmo.planner import PlanOptions, plan_object_set

    square = [[0, 0], [30, 0], [30, 30], [0, 30]]
    s = ObjectSet.from_vertices("thin", {"a": np.array(square)}, height=height)
    plan = plan_object_set(s, options=PlanOptions(max_play=math.inf))
    part = build_fixture(plan, options=FixtureOptions(engrave=engrave)).parts["a"]
    assert part.is_watertight
    assert len(slicer.as_trimesh(part).split(only_watertight=False)) == 1
    assert (part.volume < 900.0 * height - 1e-6) == marked
    assert part.volume == pytest.approx(900.0 * height, rel=0.05)


def test_pins_for_a_part_thinner_than_their_chamfer_build_the_plate_predicted():
    """A 3 mm L 0.25 mm thick: its pins' 0.6 mm chamfer reached into the plate, and the
    plate's volume was not the one predicted ("plate: volume 1398.5 mm^3, expected
    1412.4", exit 1). The chamfer now takes at most half the pin's height."""
    from sgmo.planner import PlanOptions, plan_object_set

    ell = [[1.5, 0.5], [-0.5, 0.5], [-0.5, 2.5], [-1.5, 2.5], [-1.5, -0.5], [1.5, -0.5]]
    s = ObjectSet.from_vertices("thin-l", {"L": np.array(ell)}, height=0.25)
    plan = plan_object_set(s, options=PlanOptions(max_play=math.inf))
    assert plan.fingers
    fixture = build_fixture(plan)
    assert fixture.plate.is_watertight


def test_an_id_the_engraving_font_cannot_draw_is_engraved_as_its_number():
    """DejaVu Sans draws Latin, Greek and Cyrillic; 部品 would be cut as boxes, so its
    part number in the report's table is cut instead."""
    ids = ["A-1", "部品", "Ж-2", "x y", "Größe", "θ", "🙂"]
    assert engraved_labels(ids) == {"A-1": "A-1", "部品": "#2", "Ж-2": "Ж-2", "x y": "x y",
                                    "Größe": "Größe", "θ": "θ", "🙂": "#7"}
    assert text_size("#2")[0] > 0
