"""The full-turn test (sgmo.turns): closed forms, and a plan that the first-order test holds."""

from __future__ import annotations

import math

from shapely.geometry import Polygon as ShapelyPolygon

from sgmo.objectset import parse_object_set
from sgmo.planner import PlanOptions, plan_object_set
from sgmo.turns import free_turns

SQUARE = [[0, 0], [30, 0], [30, 30], [0, 30]]
HOLE = [[12, 12], [18, 12], [18, 18], [12, 18]]  # inscribed radius 3 about (15, 15)


def test_pins_inside_the_holes_inscribed_circle_let_the_part_turn():
    """Two 5 mm pins 0.3 mm apart about the hole's centre reach 2.65 mm from it, less than
    the inscribed 3 mm: the square turns round them."""
    part = {"p": ShapelyPolygon(SQUARE, [HOLE])}
    pins = [((14.85, 15.0), 2.5), ((15.15, 15.0), 2.5)]
    assert list(free_turns(part, pins, skip=set())) == ["p"]
    assert free_turns(part, pins, skip={"p"}) == {}


def test_a_pin_reaching_the_holes_corner_region_stops_the_turn():
    """One pin off centre by 0.6 mm reaches 3.1 mm from it, into the material the turn
    sweeps (the hole's corners are 4.24 mm out): no free turn."""
    part = {"p": ShapelyPolygon(SQUARE, [HOLE])}
    assert free_turns(part, [((15.6, 15.0), 2.5)], skip=set()) == {}


def test_pins_round_the_outside_stop_a_square_but_not_one_inside_their_circle():
    """Four pins on the edges' middles 0.2 mm off stop a 10 mm square (its corners reach
    7.07 mm, the pins start at 5.2 mm); moved out beyond the corners, they do not."""
    part = {"s": ShapelyPolygon([(0, 0), (10, 0), (10, 10), (0, 10)])}
    touching = [((5, -2.7), 2.5), ((12.7, 5), 2.5), ((5, 12.7), 2.5), ((-2.7, 5), 2.5)]
    assert free_turns(part, touching, skip=set()) == {}
    far = [((5 + 10 * math.cos(a), 5 + 10 * math.sin(a)), 2.5)
           for a in (0, math.pi / 2, math.pi, 1.5 * math.pi)]
    assert list(free_turns(part, far, skip=set())) == ["s"]


def test_another_part_in_the_way_stops_the_turn():
    part = ShapelyPolygon([(0, 0), (10, 0), (10, 10), (0, 10)])
    beside = ShapelyPolygon([(10, 0), (20, 0), (20, 10), (10, 10)])
    far = [((5 + 10 * math.cos(a), 5 + 10 * math.sin(a)), 2.5) for a in (0.3, 2.0, 4.0)]
    assert free_turns({"s": part, "t": beside}, far, skip={"t"}) == {}


def test_a_plan_held_to_first_order_that_turns_is_not_held():
    """A 30 mm square with a 6 mm square hole at --max-play inf: the fewest pins are two
    in the hole's corners, which the first-order test holds (38 degrees of play) and the
    square turns round (MuJoCo shook it out). Not held, and the reason says so."""
    objects = parse_object_set({"objects": [{"id": "p", "vertices": SQUARE, "holes": [HOLE]}]},
                               source="holed", default_name="holed")
    plan = plan_object_set(objects, options=PlanOptions(max_play=math.inf))
    assert plan.immobilized and not plan.held
    assert list(plan.turns) == ["p"] and "turns a full circle" in plan.reason
