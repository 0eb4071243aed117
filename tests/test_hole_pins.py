"""Locating pins inside holes (issue 13): a hole wide enough for a pin gets candidates on
its edges, the pin inside the hole pushing the part outward; a narrower hole gets none and
is never covered; plan.json, the checker and the printed plate treat them as any pin."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon as ShapelyPolygon

from cli import EXIT_LOOSE, EXIT_NOT_IMMOBILIZED, EXIT_OK, main
from sgmo.candidates import curve_pins, pin_segments
from sgmo.geometry import Polygon, clean_vertices, cross2
from sgmo.planner import PlanOptions
from sgmo.tolerance import RADIAL_NORMAL_TOL, Tolerances

from .cad import plan_files, write_dxf
from .verify import verify_plan

REACH = PlanOptions().reach  # 2.7 mm: a 5 mm pin and 0.2 mm clearance


def circle(r: float, centre=(0.0, 0.0), n: int = 96, *, clockwise: bool = False) -> np.ndarray:
    a = 2 * math.pi * np.arange(n) / n
    ring = np.column_stack([centre[0] + r * np.cos(a), centre[1] + r * np.sin(a)])
    return ring[::-1].copy() if clockwise else ring


def candidates(outline: np.ndarray, holes: list[np.ndarray]):
    poly = Polygon(clean_vertices(outline, distance_tol=1e-9))
    tol = Tolerances.for_polygons([poly.vertices])
    kwargs = {"reach": REACH, "end_margin": 1.0, "tol": tol, "holes": [tuple(holes)]}
    return poly, pin_segments([poly], **kwargs) + curve_pins([poly], **kwargs)


def test_a_pin_in_a_hole_stands_inside_it_pushing_the_part_outward():
    """A 40 mm square with a square hole (10 mm, straight stretches) and a round hole
    (r 6 mm, points on the curve): every hole candidate's pin centre ``p - reach n`` lies
    in its hole, a pin's reach from the material, and its normal points into the
    material (away from the hole's centre)."""
    square = np.array([[0, 0], [40, 0], [40, 40], [0, 40]], float)
    box = np.array([[5, 5], [5, 15], [15, 15], [15, 5]], float)  # clockwise
    round_hole = circle(6.0, (27.0, 27.0), clockwise=True)
    _, segs = candidates(square, [box, round_hole])
    material = ShapelyPolygon(square, [box, round_hole])
    by_hole = {k: [s for s in segs if s.hole == k] for k in (None, 0, 1)}
    assert all(by_hole.values())
    assert all(s.s0 < s.s1 for s in by_hole[0])  # stretches on straight edges
    assert all(s.s0 == s.s1 for s in by_hole[1])  # points on the curve
    for k, centre in ((0, (10, 10)), (1, (27, 27))):
        hole = ShapelyPolygon([box, round_hole][k])
        for s in by_hole[k]:
            for p in (s.p0, s.p1):
                pin = p - REACH * s.normal
                assert hole.contains(shapely.Point(pin))
                assert material.distance(shapely.Point(pin)) >= REACH - 0.01
                assert (p - np.asarray(centre)) @ s.normal > 0  # outward, into the part
    # the round hole's pins push exactly through its centre (no torque about it)
    for s in by_hole[1]:
        assert abs(float(cross2(s.p0 - [27, 27], s.normal))) < 1e-9


def test_a_hole_too_small_for_the_pin_gets_none():
    """A hole 0.05 mm narrower than a pin's reach: no candidate, and none without holes
    changes the outline's."""
    square = np.array([[0, 0], [40, 0], [40, 40], [0, 40]], float)
    small = circle(REACH - 0.05, (20, 20), clockwise=True)
    _, with_hole = candidates(square, [small])
    _, without = candidates(square, [])
    assert not any(s.hole is not None for s in with_hole)
    assert len(with_hole) == len(without)


def hole_pins(plan: dict) -> list[tuple[dict, dict]]:
    """(contact, printed pin) of every pin contact on a hole's edge, checked to stand in
    that hole."""
    objects = {o["id"]: o for o in plan["objects"]}
    out = []
    for f, pin in zip(plan["fingers"], plan["fixture"]["pins"], strict=True):
        for c in [f] + ([f["notch"]] if f["notch"] else []):
            if c["hole"] is None:
                continue
            hole = ShapelyPolygon(objects[c["object"]]["holes"][c["hole"]])
            assert hole.contains(shapely.Point(pin["center"]))
            out.append((c, pin))
    return out


def test_a_disc_with_an_off_centre_hole_is_held_by_a_pin_in_the_hole(tmp_path):
    """A disc's outline gives only forces through its centre: no pin outside can stop its
    turn, and the hole, off the centre, moves as it turns, so the part is not round. A
    pin in the hole stops it: held, not up to rotation (loosely: a pin 6 mm from the
    centre stops the turn, and the rim 20 mm out moves farther than the default 1 mm)."""
    path = write_dxf(tmp_path / "cam.dxf", lambda msp: (msp.add_circle((0, 0), 20.0),
                                             msp.add_circle((8, 0), 6.0)))
    plan = plan_files(tmp_path, path, options=("--max-play", "inf"))
    assert plan["objects"][0]["held_up_to"] is None
    assert hole_pins(plan)


def test_a_disc_held_up_to_its_turn_keeps_its_chords():
    """A 48-gon of 20 mm without holes is held up to its turn, which no pin is asked to
    stop: its 2.6 mm chords keep their stretches and normals (its rim's lever arms are
    moot, and radial normals only made the planning of the CAD mix's disc degenerate)."""
    _, segs = candidates(circle(20.0, n=48), [])
    assert segs and all(s.s0 < s.s1 for s in segs)


def test_a_round_outlines_chords_are_points_through_its_centre():
    """A 48-gon of radius 20 mm (2.6 mm chords, long enough for a stretch) with a 32-gon
    hole off its centre: no stretch on either ring, only points at chords' middles, each
    pushing along the line through its ring's centre, into the material; on the outline
    rounded to 0.01 mm (round within the fit, the chord normals 1e-2 off the radial) the
    point's normal is its chord's. A stretch on such a chord gave a pin a lever arm the
    clearance does not leave: held to first order, it turned a full circle."""
    hole = circle(4.0, (10.0, 0.0), n=32, clockwise=True)
    for outline, radial in ((circle(20.0, n=48), True), (circle(20.0, n=48).round(2), False)):
        poly, segs = candidates(outline, [hole])
        assert segs and all(s.s0 == s.s1 for s in segs)
        for s in segs:
            centre = np.zeros(2) if s.hole is None else np.array([10.0, 0.0])
            inward = (centre - s.p0) @ s.normal > 0
            assert inward == (s.hole is None)
            ring = poly.vertices if s.hole is None else hole
            a, b = ring[s.edge], ring[(s.edge + 1) % len(ring)]
            chord = np.array([a[1] - b[1], b[0] - a[0]]) / np.linalg.norm(b - a)
            chord *= 1.0 if s.hole is None else -1.0  # a hole's material is outside it
            if radial or s.hole is not None:
                assert abs(float(cross2(s.p0 - centre, s.normal))) < 1e-9
            else:
                assert np.allclose(s.normal, chord, atol=1e-12)
                assert abs(float(cross2(s.p0 - centre, s.normal))) > 1e-4


@settings(max_examples=40, deadline=None)
@given(n=st.integers(16, 96), r=st.floats(6.0, 40.0), turn=st.floats(0.0, 2 * math.pi),
       x=st.floats(-500.0, 500.0), y=st.floats(-500.0, 500.0), digits=st.integers(2, 9))
def test_a_circle_turned_moved_and_rounded_gets_points_only(n, r, turn, x, y, digits):
    """A regular polygon of 16 to 96 vertices with a hole off its centre (so the pins
    must stop its turn), turned, moved up to 500 mm and rounded to 2-9 decimals (a circle
    within the fit): its outline's pins are points at chords' middles, on the chord, each
    pushing along its chord's normal or through the centre (where the two agree to
    round-off), never a stretch."""
    frame = np.array([[math.cos(turn), math.sin(turn)], [-math.sin(turn), math.cos(turn)]])
    outline = (circle(r, n=n) @ frame + [x, y]).round(digits)
    hole = (circle(r / 5, (r / 2, 0.0), n=24, clockwise=True) @ frame + [x, y]).round(digits)
    poly, segs = candidates(outline, [hole])
    segs = [s for s in segs if s.hole is None]
    assert segs and all(s.s0 == s.s1 == 0.5 for s in segs)
    for s in segs:
        a, b = poly.vertices[s.edge], poly.vertices[(s.edge + 1) % len(poly)]
        chord = np.array([a[1] - b[1], b[0] - a[0]]) / np.linalg.norm(b - a)
        assert np.allclose(s.p0, 0.5 * (a + b))
        through = abs(float(cross2(s.p0 - poly.centroid, s.normal))) < 1e-9 * (1 + abs(x) + abs(y))
        assert np.allclose(s.normal, chord, atol=1e-12) or (
            through and np.linalg.norm(s.normal - chord) <= RADIAL_NORMAL_TOL)


def test_a_coarse_pulley_is_held_by_pins_in_its_hole(tmp_path):
    """The 48-gon of 20 mm with an 8 mm hole 10 mm off its centre, as JSON: pins on the
    rim cannot stop its turn, a pin in the hole does; it exited 3, "turns a full circle
    between its pins", with six pins on the rim's chords."""
    (tmp_path / "pulley.json").write_text(json.dumps({"objects": [{
        "id": "pulley", "vertices": circle(20.0, n=48).tolist(),
        "holes": [circle(4.0, (10.0, 0.0), n=32, clockwise=True).tolist()]}]}))
    plan = plan_files(tmp_path, tmp_path / "pulley.json", options=("--max-play", "inf"))
    assert plan["objects"][0]["held_up_to"] is None
    assert hole_pins(plan)


def test_a_pulley_whose_keyway_no_pin_fits_is_named_and_held_by_thinner_pins(tmp_path):
    """A 48-gon pulley of 25 mm with a 6 mm bore and a 3 mm keyway: the rim's pins push
    through the centre and so do the bore's, and a 5 mm pin fits no keyway, so no pin
    stops its turn (exit 3), and plan.json says why and what to try; with 2.5 mm pins,
    one stands in the keyway and the pulley is held."""
    bore = shapely.Polygon(circle(6.0, n=32)).union(shapely.box(-1.5, 0.0, 1.5, 8.5))
    shape = shapely.geometry.polygon.orient(shapely.Polygon(circle(25.0, n=48)).difference(bore))
    (tmp_path / "keyed.json").write_text(json.dumps({"objects": [{
        "id": "pulley", "vertices": np.asarray(shape.exterior.coords)[:-1].round(4).tolist(),
        "holes": [np.asarray(r.coords)[:-1].round(4).tolist() for r in shape.interiors]}]}))
    out = tmp_path / "o"
    assert main([str(tmp_path / "keyed.json"), "--out", str(out), "--quiet"]) == \
        EXIT_NOT_IMMOBILIZED
    why = json.loads((out / "plan.json").read_text())["unheld_parts"]
    assert why == {"pulley": "its outline is a circle, which pins around it cannot stop "
                             "turning, and no 5 mm pin in its holes does: a thinner pin "
                             "(--pin-diameter) may fit where one would"}
    thin = tmp_path / "thin"
    code = main([str(tmp_path / "keyed.json"), "--out", str(thin), "--quiet",
                 "--pin-diameter", "2.5"])
    plan = json.loads((thin / "plan.json").read_text())
    assert code in (EXIT_OK, EXIT_LOOSE) and plan["held"]  # 1.75 mm: looser than 1 mm
    assert verify_plan(plan).immobilized and hole_pins(plan)


def test_a_plate_with_two_holes_is_held(tmp_path):
    """A rounded plate whose straight edges are short, two round holes: held, every
    hole pin standing in its hole."""
    def draw(msp):
        msp.add_lwpolyline([(0, 0, 0), (30, 0, 1), (30, 24, 0), (0, 24, 1)], format="xyb",
                           close=True)
        msp.add_circle((0, 12), 7.0)
        msp.add_circle((30, 12), 7.0)

    plan = plan_files(tmp_path, write_dxf(tmp_path / "link.dxf", draw))
    assert hole_pins(plan)


def test_a_washer_is_held_up_to_its_rotation(tmp_path):
    """A washer (r 20 mm, a concentric 8 mm hole): round with its hole, held up to its
    rotation, by pins inside or outside."""
    path = write_dxf(tmp_path / "washer.dxf", lambda msp: (msp.add_circle((0, 0), 20.0),
                                                msp.add_circle((0, 0), 8.0)))
    plan = plan_files(tmp_path, path)
    assert plan["objects"][0]["held_up_to"] == "rotation"
    assert plan["verification"]["rank"] == 3
    hole_pins(plan)


def test_a_hole_too_small_is_never_used_nor_covered(tmp_path):
    """A 40 x 30 plate with a 2.6 mm hole (a 5 mm pin needs 2.7): no pin in it; every pin
    clear of the part's material (the checker tests the part with its hole)."""
    def draw(msp):
        msp.add_lwpolyline([(0, 0), (40, 0), (40, 30), (0, 30)], close=True)
        msp.add_circle((20, 15), REACH - 0.1)

    plan = plan_files(tmp_path, write_dxf(tmp_path / "plate.dxf", draw))
    assert not hole_pins(plan)
    outline = ShapelyPolygon(plan["objects"][0]["vertices"])
    assert all(not outline.contains(shapely.Point(p["center"]))
               for p in plan["fixture"]["pins"])


@pytest.mark.parametrize("hole", [
    np.array([[21.5, 8.5], [21.5, 11.5], [24.0, 11.5], [24.0, 8.5]]),  # narrower than a pin
    np.array([[21.0, 1.0], [21.0, 19.0], [39.0, 19.0], [39.0, 1.0]]),  # a frame's opening
], ids=["narrow hole", "wide hole"])
def test_no_pin_stands_over_a_neighbours_hole_where_it_lies_flush(hole):
    """A square and a neighbour flush along its right edge, with a hole (clockwise) under
    the line where a pin on that edge would stand: the edge is a contact, not a place for
    a pin. The neighbour's outline is only a pin's reach from that line, so no edge of it
    blocks the pin, and its material there is the hole: a pin 'outside every part' stood
    there, its disc in the neighbour's wall (a washer tangent to a star's edge, one pin
    2.4 mm into it, planned and printed)."""
    square = np.array([[0, 0], [20, 0], [20, 20], [0, 20]], float)
    neighbour = np.array([[20, 0], [40, 0], [40, 20], [20, 20]], float)
    polygons = [Polygon(square), Polygon(neighbour)]
    tol = Tolerances.for_polygons([p.vertices for p in polygons])
    kwargs = {"reach": REACH, "end_margin": 1.0, "tol": tol, "holes": [(), (hole,)]}
    segs = pin_segments(polygons, **kwargs) + curve_pins(polygons, **kwargs)
    outline = ShapelyPolygon(neighbour)
    for s in segs:
        for p in (s.p0, 0.5 * (s.p0 + s.p1), s.p1):
            assert not outline.contains(shapely.Point(p - REACH * s.normal)) or \
                s.body == 1, (s.body, s.edge, s.hole)
    assert not [s for s in segs if s.body == 0 and s.edge == 1]
