"""The ISO 9409-1-50 mount: fits every plan, enters only from below, never cuts a pin."""


import numpy as np
import pytest
import shapely

from fixtures import FixtureError, FixtureOptions, build_fixture
from fixtures.export import write_stl
from fixtures.plate import MOUNT_SKIN_MM, MOUNT_WALL_MM, MOUNTS, hub_depth, mount_hardware

from . import slicer
from .slicer import needs_slicer

MOUNT = "iso9409-50"




@pytest.fixture(scope="module", params=["default", "20-squares"])
def mounted(request):
    """(plan, plate without mount, plate with mount) of the default set and 20 squares."""
    if request.param == "default":
        plan = request.getfixturevalue("default_plan")
    else:
        from sgmo.planner import plan_object_set
        from sgmo.sets import builtin_set

        plan = plan_object_set(builtin_set(request.param))
    return plan, build_fixture(plan), build_fixture(plan, options=FixtureOptions(mount=MOUNT))


def test_mount_succeeds_closed_one_body(mounted):
    _, _, fx = mounted
    assert len(fx.holes) == MOUNTS[MOUNT].count + 1
    assert fx.plate.is_watertight
    assert len(fx.plate.split(only_watertight=False)) == 1
    assert fx.plate.bounds[0, 2] == pytest.approx(-hub_depth(fx.options), abs=1e-5)


def test_volume_is_the_plain_plate_plus_hub_minus_holes(mounted):
    """Predicted apart from plate.py's own bookkeeping: the plate without a mount, a hub
    of the outline's area, less each hole's 64-gon times its depth."""
    _, plain, fx = mounted
    holes = sum(shapely.Point(h.center).buffer(0.5 * h.diameter, quad_segs=16).area * h.depth
                for h in fx.holes)
    expected = plain.plate.volume + fx.outline.area * hub_depth(fx.options) - holes
    assert fx.plate.volume == pytest.approx(expected, rel=1e-3)


def test_holes_never_cut_a_pin(mounted):
    _, _, fx = mounted
    for hole in fx.holes:
        for pin in fx.pins:
            gap = np.hypot(hole.center[0] - pin.center[0], hole.center[1] - pin.center[1])
            assert gap >= 0.5 * hole.diameter + pin.radius + MOUNT_WALL_MM - 1e-9


def test_holes_open_below_and_never_reach_the_top(mounted):
    _, _, fx = mounted
    o = fx.options
    hub = hub_depth(o)
    below_engraving = o.plate_thickness - o.engrave_depth - 0.5 * MOUNT_SKIN_MM
    solid_skin = slicer.section(fx.plate, below_engraving)
    for hole in fx.holes:
        disk = shapely.Point(hole.center).buffer(0.5 * hole.diameter)
        inside = slicer.section(fx.plate, -hub + 0.5 * hole.depth)
        assert not inside.contains(shapely.Point(hole.center)), "the hole is not drilled"
        assert slicer.section(fx.plate, -hub + hole.depth + 0.2).contains(disk), "hole goes on"
        assert solid_skin.contains(disk), "a hole reaches the engraved top"
    # the top the parts sit on is whole where no groove is: every part's inside
    top = slicer.section(fx.plate, o.plate_thickness - 0.5 * o.engrave_depth)
    for obj in mounted[0].objects:
        inner = shapely.Polygon(obj.vertices).buffer(-2 * o.groove_width)
        assert top.intersection(inner).area >= 0.9 * inner.area


def test_report_names_screws_and_inserts(mounted):
    lines = " ".join(mount_hardware(mounted[2]))
    assert "ISO 4762 M6" in lines and "insert" in lines and "M6 x 20" in lines


def test_a_plate_too_small_for_the_pattern_is_refused_in_one_line():
    from sgmo.objectset import ObjectSet
    from sgmo.planner import PlanOptions, plan_object_set

    small = ObjectSet.from_vertices("small", {"a": [[0, 0], [20, 0], [20, 15], [0, 15]]})
    plan = plan_object_set(small, options=PlanOptions(budget=0.1))
    with pytest.raises(FixtureError, match="fits nowhere") as err:
        build_fixture(plan, options=FixtureOptions(mount=MOUNT))
    assert "\n" not in str(err.value)


@needs_slicer
def test_real_slicer_prints_the_mounted_plate_hub_down(default_plan, tmp_path):
    fx = build_fixture(default_plan, options=FixtureOptions(mount=MOUNT))
    # the slicer puts the lowest point on the bed: the hub's underside
    stl = write_stl(fx.plate, tmp_path / "plate.stl")
    assert "manifold = yes" in slicer.info(stl)
    text = slicer.gcode(stl, tmp_path)
    layers = slicer.extrusion_by_layer(text)
    top = max(p.z[1] for p in fx.pins) + hub_depth(fx.options)
    assert max(z for z, n in layers.items() if n) == pytest.approx(top, abs=0.21)
    assert "; support_material = 0" in text, "the plate needs no supports"
    assert layers.get(0.2, 0) > 0, "the hub's underside lies on the bed"
