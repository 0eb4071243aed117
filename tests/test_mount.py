"""The ISO 9409-1-50 mount: screws from the top through counterbored holes into the robot
flange, a dowel from below; it fits every built-in plan and never cuts a pin."""

import json
import math
from pathlib import Path

import pytest
import shapely
import trimesh

from cli import EXIT_OK, EXIT_USAGE, build_parser, main, plan_options
from fixtures import FixtureError, FixtureOptions, build_fixture
from fixtures.export import write_stl
from fixtures.mount import (
    HEAD_SINK_MM,
    MOUNT_CLAMP_MM,
    MOUNT_SKIN_MM,
    MOUNT_THREAD_MARGIN_MM,
    MOUNT_WALL_MM,
    MOUNTS,
    mount_hardware,
    mount_stack,
)
from fixtures.plate import STL_WELD_MM
from sgmo.planner import plan_object_set
from sgmo.sets import builtin_set

from . import slicer
from .slicer import needs_slicer

MOUNT = "iso9409-50"
PATTERN = MOUNTS[MOUNT]
BED = FixtureOptions().bed
CAD = Path(__file__).parent / "data" / "cad"
#: One xdist worker runs this module: its fixtures plan the :data:`SETS` and the CAD mix
#: once, which two workers would each do.
pytestmark = pytest.mark.xdist_group("mount")

#: The CAD mix of tests/test_inputs_cli.py: two links, two nuts and a disc.
CAD_SET = [f"{CAD / 'link.dxf'}:2", f"{CAD / 'nut.stl'}:2", str(CAD / "disc.dxf")]


def _plan(objects):
    """A small-budget plan kept to the bed as the CLI keeps it (:func:`cli.plan_options`),
    for the fewest pins however loose: the mount takes the pins as they come, and
    tests/test_corpus.py mounts every built-in set's plan at the default play limit."""
    return plan_object_set(objects, options=plan_options(build_parser().parse_args(
        ["--budget", "30", "--max-play", "inf"])))


#: The sets whose mounted plates are taken apart here: the smallest (a pad), the default,
#: the most pins. tests/test_corpus.py mounts every built-in set through the CLI.
SETS = ("2-triangles", "6-triangles", "20-squares", "20-triangles")


@pytest.fixture(scope="module")
def builtin_plans():
    """The :data:`SETS` planned once for this module."""
    return {name: _plan(builtin_set(name)) for name in SETS}


@pytest.fixture(scope="module")
def cad_plan():
    from sgmo.inputs import load_object_set

    return _plan(load_object_set(CAD_SET))


@pytest.fixture(scope="module", params=["default", "20-squares", "cad"])
def mounted(request, builtin_plans):
    """(plan, mounted fixture) of the default set (its real plan), 20 squares, the CAD mix."""
    if request.param == "default":
        plan = request.getfixturevalue("default_plan")
    elif request.param == "cad":
        plan = request.getfixturevalue("cad_plan")
    else:
        plan = builtin_plans[request.param]
    return plan, build_fixture(plan, options=FixtureOptions(mount=MOUNT))


def _pin_checks(fx) -> int:
    """Asserts that every hole and counterbore clears every pin by the wall; the number of
    (hole, pin) pairs checked."""
    checked = 0
    for hole in fx.holes:
        for pin in fx.pins:
            gap = math.dist(hole.center, pin.center)
            assert gap >= 0.5 * hole.footprint + pin.radius + MOUNT_WALL_MM - 1e-9, (hole, pin)
            checked += 1
    return checked


def _hole_diameter(region: shapely.Geometry, centre) -> float:
    """Diameter of the circle of the same area as the hole of ``region`` around ``centre``
    (0 where the region is solid there)."""
    point = shapely.Point(centre)
    for poly in getattr(region, "geoms", [region]):
        for ring in poly.interiors:
            hole = shapely.Polygon(ring)
            if hole.contains(point):
                return 2.0 * math.sqrt(hole.area / math.pi)
    assert region.contains(point), "the centre is neither in a hole nor in material"
    return 0.0


# ------------------------------------------------------------------ the screw stack

def test_the_default_stack_is_m6x10_with_5_mm_in_the_flange():
    """Closed form: engagement min(1.5 d, 6 - 1) = 5; the shortest ISO 4762 length with
    5 mm of clamp is 10; plate 6.4 + 5 = 11.4 mm thick, 7.4 mm of it under a 4 mm plate."""
    s = mount_stack(PATTERN, plate_thickness=4.0, engraving=0.4)
    assert (s.screw_length, s.engagement, s.clamp) == (10.0, 5.0, 5.0)
    assert s.counterbore_depth == pytest.approx(6.4)
    assert (s.thickness, s.hub) == (pytest.approx(11.4), pytest.approx(7.4))


@pytest.mark.parametrize("plate", [2.0, 4.0, 9.0, 12.0, 20.0])
def test_the_stack_clamps_engages_and_never_bottoms_out(plate):
    s = mount_stack(PATTERN, plate_thickness=plate, engraving=0.4)
    assert s.screw_length in PATTERN.lengths
    assert s.screw_length == pytest.approx(s.clamp + s.engagement)
    assert s.clamp >= MOUNT_CLAMP_MM
    assert s.engagement <= PATTERN.flange_thread_depth - MOUNT_THREAD_MARGIN_MM
    assert s.counterbore_depth >= PATTERN.head_height + HEAD_SINK_MM - 1e-9
    assert s.thickness == pytest.approx(s.counterbore_depth + s.clamp)
    assert s.thickness == pytest.approx(plate + s.hub) and s.hub >= 0
    # the dowel hole's ceiling stays a skin below the engraving
    assert s.dowel_depth + MOUNT_SKIN_MM + 0.4 <= s.thickness + 1e-9
    # the shortest such screw: one length shorter clamps too little
    shorter = [n for n in PATTERN.lengths if n < s.screw_length]
    assert not shorter or shorter[-1] - s.engagement < MOUNT_CLAMP_MM


def test_a_thick_plate_needs_no_hub_and_sinks_the_heads_deeper():
    s = mount_stack(PATTERN, plate_thickness=12.0, engraving=0.4)
    assert s.hub == 0.0 and s.screw_length == 10.0 and s.counterbore_depth == pytest.approx(7.0)


# ------------------------------------------------------------------ every built-in set

@pytest.mark.parametrize("name", SETS)
def test_a_builtin_set_that_fits_the_bed_takes_the_mount(name, builtin_plans, tmp_path):
    """Refused only where the plate without a mount does not fit the bed either; otherwise
    one closed body on the bed, five holes, and no pin over a hole: by the numbers and in
    the mesh, just under the top and at the underside, solid under every pin."""
    plan = builtin_plans[name]
    try:
        plain = build_fixture(plan)
    except FixtureError as err:
        assert "does not fit" in str(err)
        with pytest.raises(FixtureError, match="does not fit"):
            build_fixture(plan, options=FixtureOptions(mount=MOUNT))
        return
    fx = build_fixture(plan, options=FixtureOptions(mount=MOUNT))
    assert [h.kind for h in fx.holes] == ["screw"] * PATTERN.count + ["dowel"]
    # the weld (manifold3d's simplify) may move a vertex by up to its tolerance (4.0 does)
    assert fx.plate.bounds[0, 2] == pytest.approx(-fx.hub, abs=STL_WELD_MM)
    write_stl(fx.plate, tmp_path / "plate.stl")  # reads it back: closed, same volume
    assert _pin_checks(fx) == len(fx.holes) * len(fx.pins) >= 5 * 3
    o = fx.options
    under_top = slicer.section(fx.plate, o.plate_thickness - o.engrave_depth - 0.1)
    bottom = slicer.section(fx.plate, -fx.hub + 0.1)
    solid_under = [p for p in fx.pins
                   if under_top.contains(shapely.Point(p.center).buffer(p.radius + 0.9))
                   and bottom.contains(shapely.Point(p.center).buffer(p.radius + 0.9))]
    assert len(solid_under) == len(fx.pins) == len(plan.fingers)
    # the plate only grows, and only by a pad
    assert fx.outline.buffer(1e-3).contains(plain.outline)  # the grown plate's grid
    assert (fx.mount.pad > 0) == (fx.outline.area > plain.outline.area + 1e-3)
    x0, y0, x1, y1 = fx.outline.bounds
    w, h = x1 - x0, y1 - y0
    assert (w <= BED[0] and h <= BED[1]) or (w <= BED[1] and h <= BED[0])


# ------------------------------------------------------------------ the solid

def test_the_stl_reads_back_closed(mounted, tmp_path):
    _, fx = mounted
    mesh = trimesh.load_mesh(write_stl(fx.plate, tmp_path / "plate.stl"))
    assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0
    assert len(mesh.split(only_watertight=False)) == 1
    assert mesh.volume == pytest.approx(fx.plate.volume, rel=1e-6)


def test_sections_show_the_holes_at_their_heights(mounted):
    """Counterbore 11 mm down to its floor, the 6.6 mm through hole below it to the
    underside, the 6 mm dowel hole from below to its ceiling, solid above it."""
    _, fx = mounted
    o, s = fx.options, fx.mount.stack
    top, bottom = o.plate_thickness, -s.hub
    floor = top - s.counterbore_depth
    heights = {"counterbore": floor + 0.1, "under floor": floor - 0.1,
               "underside": bottom + 0.1, "dowel": bottom + s.dowel_depth - 0.1,
               "over dowel": bottom + s.dowel_depth + 0.1}
    cut = {k: slicer.section(fx.plate, z) for k, z in heights.items()}
    tol = 0.02  # a 64-gon's equal-area circle is 0.08 % narrower
    screws = [h for h in fx.holes if h.kind == "screw"]
    (dowel,) = [h for h in fx.holes if h.kind == "dowel"]
    for h in screws:
        assert _hole_diameter(cut["counterbore"], h.center) == pytest.approx(11.0, abs=tol)
        assert _hole_diameter(cut["under floor"], h.center) == pytest.approx(6.6, abs=tol)
        assert _hole_diameter(cut["underside"], h.center) == pytest.approx(6.6, abs=tol)
    assert _hole_diameter(cut["underside"], dowel.center) == pytest.approx(6.0, abs=tol)
    assert _hole_diameter(cut["dowel"], dowel.center) == pytest.approx(6.0, abs=tol)
    assert _hole_diameter(cut["over dowel"], dowel.center) == 0.0
    assert len(screws) == PATTERN.count


def test_volume_is_the_thick_plate_less_the_holes_plus_the_pins(mounted):
    """Predicted apart from the plate's own bookkeeping (no engraving, so nothing else is
    cut): the pins' volume from the plain plate, the holes as 64-gons."""
    plan, _ = mounted
    options = FixtureOptions(mount=MOUNT, engrave=False)
    plain = build_fixture(plan, options=FixtureOptions(engrave=False))
    fx = build_fixture(plan, options=options)
    s, t = fx.mount.stack, options.plate_thickness
    pins = plain.plate.volume - plain.outline.area * t

    def area(d):
        return shapely.Point(0, 0).buffer(0.5 * d, quad_segs=16).area

    holes = PATTERN.count * (area(6.6) * s.clamp + area(11.0) * s.counterbore_depth)
    holes += area(6.0) * s.dowel_depth
    expected = fx.outline.area * s.thickness - holes + pins
    assert fx.plate.volume == pytest.approx(expected, rel=1e-4)


def test_report_names_screws_length_and_dowel(mounted):
    lines = "\n".join(mount_hardware(mounted[1]))
    assert "4 x ISO 4762 M6 x 10 socket head cap screw" in lines
    assert "from the top, into the robot flange" in lines
    assert "5 mm of thread in the flange" in lines and ">= 6 mm" in lines
    assert "ISO 8734 6 x 12 dowel pin" in lines


# ------------------------------------------------------------------ the command

def test_the_cli_writes_a_mounted_cad_set(tmp_path):
    out = tmp_path / "o"
    cad = [str(CAD / "two-parts.svg"), f"{CAD / 'nut.stl'}:2"]
    code = main([*cad, "--mount", MOUNT, "--budget", "30", "--max-play", "inf", "--out", str(out),
                 "--quiet"])
    assert code == EXIT_OK
    doc = json.loads((out / "plan.json").read_text())
    mount = doc["fixture"]["mount"]
    assert mount["screws"] == {"count": 4, "spec": "ISO 4762 M6", "length_mm": 10.0,
                               "engagement_mm": 5.0, "assumed_flange_thread_depth_mm": 6.0}
    assert len(mount["holes"]) == 5
    plate = trimesh.load_mesh(out / "plate.stl")
    assert plate.is_watertight and plate.volume > 0
    assert plate.bounds[0, 2] == pytest.approx(doc["fixture"]["plate"]["z"][0], abs=1e-4)


def test_no_place_on_the_bed_is_refused_in_one_line(tmp_path, capsys):
    """Two triangles make a 67 x 64 mm plate, too small for the pattern; on a 70 x 70 bed
    the pad it would need does not fit either: exit 2, one line, nothing written."""
    out = tmp_path / "o"
    code = main(["2-triangles", "--mount", MOUNT, "--bed", "70x70", "--budget", "30",
                 "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == EXIT_USAGE and not out.exists()
    assert len(err) == 1 and "fits nowhere" in err[0]


def test_a_plate_too_small_for_the_pattern_grows_a_pad(builtin_plans):
    plan = builtin_plans["2-triangles"]
    plain = build_fixture(plan)
    fx = build_fixture(plan, options=FixtureOptions(mount=MOUNT))
    assert fx.mount.pad == pytest.approx(PATTERN.circle + PATTERN.counterbore + 2 * 6.0)
    # the pad is a polygon of chords (its sagitta well under 0.05 mm) on a 1 um grid
    pad = shapely.Point(fx.mount.center).buffer(0.5 * fx.mount.pad - 0.05, quad_segs=16)
    assert fx.outline.contains(pad) and not plain.outline.contains(pad)


@needs_slicer
def test_real_slicer_prints_the_mounted_plate_without_supports(default_plan, tmp_path):
    fx = build_fixture(default_plan, options=FixtureOptions(mount=MOUNT))
    # the slicer puts the lowest point on the bed: the hub's underside
    stl = write_stl(fx.plate, tmp_path / "plate.stl")
    assert "manifold = yes" in slicer.info(stl)
    text = slicer.gcode(stl, tmp_path)
    layers = slicer.extrusion_by_layer(text)
    top = max(p.z[1] for p in fx.pins) + fx.hub
    assert max(z for z, n in layers.items() if n) == pytest.approx(top, abs=0.21)
    assert "; support_material = 0" in text, "the plate needs no supports"
    assert layers.get(0.2, 0) > 0, "the hub's underside lies on the bed"
