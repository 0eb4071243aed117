"""Arrangements: no overlaps, exact contacts, congruence, connectivity; the search."""

import math

import networkx as nx
import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sgmo.arrangement import (
    TIP_OVERLAP,
    TIP_TO_TIP,
    _clear_of,
    _deep_points,
    _overlapping,
    _surely_overlapping,
    arrange,
    placements,
)
from sgmo.contacts import contact_graph, find_contacts, shared_length
from sgmo.evaluation import evaluate
from sgmo.geometry import Pose, apply_each, rotation
from sgmo.objectset import ObjectSet
from sgmo.planner import PlanOptions, plan_object_set
from sgmo.sets import builtin_set, builtin_set_names


def _check_arrangement(object_set: ObjectSet, poses) -> None:
    tol = object_set.tol
    parts = [p.polygon for p in object_set.parts]
    placed = [p.moved(q) for p, q in zip(parts, poses, strict=True)]
    for i in range(len(placed)):
        for j in range(i):
            assert _no_thicker_than_the_fit(placed[i], placed[j], tol), (i, j)
    for p, q, pose in zip(parts, placed, poses, strict=True):
        expected = p.vertices @ rotation(pose.theta).T + [pose.x, pose.y]
        assert np.allclose(q.vertices, expected)
        assert q.area == pytest.approx(p.area)  # a rigid move, never a mirror
    graph = contact_graph([str(k) for k in range(len(placed))], find_contacts(placed, tol))
    assert nx.is_connected(graph)


def _no_thicker_than_the_fit(a, b, tol) -> bool:
    """Whether ``a`` and ``b`` overlap nowhere by more than the fit: their intersection
    holds no disc of the fit's diameter (an inward offset of half the fit leaves nothing),
    the test of tests/verify.py."""
    return a.shape.intersection(b.shape).buffer(-0.5 * tol.fit).is_empty


@pytest.mark.parametrize("name", builtin_set_names())
def test_greedy_arrangement_of_every_builtin_set(name):
    s = builtin_set(name)
    _check_arrangement(s, arrange([p.polygon for p in s.parts], s.tol))


def test_fig5e_apexes_fill_the_notch():
    """Algorithms 1-2 put the three 30-degree apexes into the 90-degree notch, and that
    arrangement is held by 4 fingers."""
    s = builtin_set("fig5e-three-isosceles-and-concave")
    parts = [p.polygon for p in s.parts]
    poses = arrange(parts, s.tol)
    placed = [p.moved(q) for p, q in zip(parts, poses, strict=True)]
    notch = placed[0]
    corner = notch.vertices[int(np.flatnonzero(notch.reflex)[0])]
    apexes = [q for q in placed[1:]
              if np.min(np.linalg.norm(q.vertices - corner, axis=1)) < s.tol.distance]
    assert len(apexes) == 3
    ev = evaluate(parts, poses, s.tol, PlanOptions(max_play=math.inf))
    assert ev.solution is not None and len(ev.solution.picks) == 4 and ev.solution.proven


@st.composite
def object_sets(draw):
    """2-4 parts: random convex (triangles, quadrilaterals) and L-shaped concave parts."""
    n = draw(st.integers(2, 4))
    outlines = {}
    for k in range(n):
        kind = draw(st.sampled_from(["tri", "quad", "ell"]))
        a = draw(st.floats(15.0, 40.0))
        b = draw(st.floats(15.0, 40.0))
        if kind == "tri":
            c = draw(st.floats(0.2, 0.8))
            pts = [[0, 0], [a, 0], [c * a, b]]
        elif kind == "quad":
            c = draw(st.floats(0.0, 0.4))
            pts = [[0, 0], [a, 0], [a * (1 - c), b], [c * a, b]]
        else:
            pts = [[0, 0], [a, 0], [a, b / 2], [a / 2, b / 2], [a / 2, b], [0, b]]
        outlines[f"p{k}"] = np.array(pts)
    return ObjectSet.from_vertices("random", outlines)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(object_sets())
def test_random_sets_arrange_cleanly(object_set):
    _check_arrangement(object_set, arrange([p.polygon for p in object_set.parts],
                                           object_set.tol))


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(object_sets())
def test_every_move_places_without_overlap_and_touching(object_set):
    """Every placement of every move (the tip-to-tip ones too), not only those the greedy
    recipe takes, touches along an edge and overlaps nothing."""
    parts = [p.polygon for p in object_set.parts]
    tol = object_set.tol
    for cand in placements(parts[1], [parts[0]], tol, every_move=True):
        assert _no_thicker_than_the_fit(cand.polygon, parts[0], tol)
        assert shared_length(cand.polygon, parts[0], tol) > tol.distance
        assert cand.polygon.area == pytest.approx(parts[1].area)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(object_sets(), st.floats(-60.0, 60.0), st.floats(-60.0, 60.0), st.floats(-math.pi, math.pi))
def test_a_candidate_surely_overlapping_does_overlap(object_set, x, y, theta):
    """The cheap test that skips most overlap tests is sound: a part it calls surely
    overlapping, anywhere it is put, the exact test calls overlapping too; and it is not
    idle: a part laid over itself is caught."""
    parts = [p.polygon for p in object_set.parts]
    tol = object_set.tol
    placed = [p.moved(Pose(70.0 * k, 0.0)) for k, p in enumerate(parts[1:])]
    tree = shapely.STRtree([p.shape for p in placed])
    inner, clear = _deep_points(parts[0], tol)
    for pose in (Pose(x, y, theta), Pose(x + 70.0, y, -theta)):
        sure = _surely_overlapping(apply_each([pose], inner), clear, tree, tol)[0]
        shape = parts[0].moved(pose).shape
        exact = _overlapping(shapely.intersection(tree.geometries, shape), tol).any()
        assert exact or not sure
    assert len(inner) and _surely_overlapping(apply_each([Pose()], inner), clear,
                                              shapely.STRtree([parts[0].shape]), tol)[0]


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(object_sets(), st.lists(st.tuples(st.floats(-60.0, 60.0), st.floats(-60.0, 60.0),
                                         st.floats(-math.pi, math.pi)), min_size=1, max_size=12))
def test_placements_tested_at_once_are_judged_as_one_at_a_time(object_set, moves):
    """The laying's batched tests give each candidate the verdict and the search's key
    it gets alone: the exact overlap test (:func:`_clear_of`, one GEOS call for all) and
    the shape key (:func:`signatures`, one array for all, the same bits)."""
    from sgmo.search import signature, signatures

    parts = [p.polygon for p in object_set.parts]
    placed = [p.moved(Pose(70.0 * k, 0.0)) for k, p in enumerate(parts[1:])]
    tree = shapely.STRtree([p.shape for p in placed])
    moved = [parts[0].moved(Pose(*m)) for m in moves]
    together = _clear_of(np.stack([m.vertices for m in moved]), tree, object_set.tol)
    alone = [_clear_of(m.vertices[None], tree, object_set.tol)[0] for m in moved]
    exact = [not _overlapping(shapely.intersection(tree.geometries, m.shape),
                              object_set.tol).any() for m in moved]
    assert together.tolist() == alone == exact
    assert signatures(placed, moved) == [signature([*placed, m]) for m in moved]


@pytest.mark.parametrize(("push", "sure", "exact"), [
    (0.5, False, False), (0.99, False, False), (3.0, False, True), (300.0, True, True)])
def test_a_square_pushed_into_another_surely_overlaps_only_when_deep(push, sure, exact):
    """``push`` in fits: a square pushed less than the fit into another is a fit, a few
    fits an overlap the exact test finds, 3 mm one the cheap test is sure of."""
    s = ObjectSet.from_vertices("two", {"a": np.array([[0, 0], [20, 0], [20, 20], [0, 20]]),
                                        "b": np.array([[0, 0], [20, 0], [20, 20], [0, 20]])})
    tol = s.tol
    a, b = (p.polygon for p in s.parts)
    pose = Pose(20.0 - push * tol.fit, 3.0)
    inner, clear = _deep_points(b, tol)
    found = _surely_overlapping(apply_each([pose], inner), clear, shapely.STRtree([a.shape]),
                                tol)
    assert found[0] == sure
    assert _overlapping(shapely.intersection(np.array([a.shape]), b.moved(pose).shape),
                        tol)[0] == exact


@pytest.mark.parametrize(("depth", "overlaps"), [(0.04, True), (0.004, False)])
def test_a_blunt_tip_in_a_large_set_overlaps_by_its_depth_not_its_area(depth, overlaps):
    """A tip ``depth`` mm into a 100 mm square, 3 ``depth`` wide where it enters: at 0.04
    mm the region is 0.0024 mm^2 and 0.036 mm thick (the inscribed circle's diameter), an
    overlap of more than the 0.01 mm fit, however small beside a round-off sliver along a
    part of the set (0.0034 mm^2 here), which let two gear teeth cross so; at 0.004 mm it
    is a fit."""
    s = ObjectSet.from_vertices("tip", {
        "a": np.array([[0, 0], [100, 0], [100, 100], [0, 100]]),
        "b": np.array([[100 - depth, 50], [100, 50 - 1.5 * depth], [150, 30], [150, 70],
                       [100, 50 + 1.5 * depth]])})
    a, b = (p.polygon for p in s.parts)
    region = shapely.intersection(np.array([a.shape]), b.shape)
    assert shapely.area(region)[0] == pytest.approx(1.5 * depth ** 2)
    assert _overlapping(region, s.tol)[0] == overlaps


def test_tip_to_tip_overlaps_a_tenth_of_the_edge():
    s = builtin_set("2-triangles")
    parts = [p.polygon for p in s.parts]
    tips = [c for c in placements(parts[1], [parts[0]], s.tol, every_move=True)
            if c.move == TIP_TO_TIP]
    assert tips
    side = float(parts[0].edge_lengths[0])
    for c in tips:
        assert shared_length(c.polygon, parts[0], s.tol) == pytest.approx(TIP_OVERLAP * side)


def test_two_triangles_tip_to_tip_need_four_pins():
    """The hourglass: two pins in its waist's notches, one at each end; the reference
    code's own arrangement needs 5."""
    plan = plan_object_set(builtin_set("2-triangles"),
                           options=PlanOptions(budget=10**6, max_play=math.inf))
    assert plan.search.exhausted  # every candidate of the stream scored
    assert len(plan.fingers) == 4 and plan.proven_minimal and plan.notch_pins == 2
    assert plan.slip_margin > plan.corner_allowance


def _fingerprint(plan):
    return [(o.id, round(o.x, 6), round(o.y, 6), round(o.theta, 6)) for o in plan.objects], [
        (f.object, f.edge, round(f.s, 6)) for f in plan.fingers]


@pytest.mark.parametrize("name", ["2-triangles", "10-triangles"])
def test_same_seed_same_plan(name):
    """The budget is counted work: the same plan whether or not the search finished (10
    triangles stop on the budget, long before the stream ends)."""
    s = builtin_set(name)
    opts = PlanOptions(seed=3, max_play=math.inf)
    a, b = plan_object_set(s, options=opts), plan_object_set(s, options=opts)
    assert not a.search.time_capped
    assert a.search.spent == b.search.spent and a.search.evaluated == b.search.evaluated
    assert _fingerprint(a) == _fingerprint(b)


@pytest.mark.parametrize("name", ["3-squares", "5-triangles"])
def test_larger_budget_never_more_fingers(name):
    s = builtin_set(name)
    small = plan_object_set(s, options=PlanOptions(budget=1, max_play=math.inf))
    large = plan_object_set(s, options=PlanOptions(budget=200, max_play=math.inf))
    assert large.immobilized and len(large.fingers) <= len(small.fingers)


def test_a_candidate_is_charged_for_the_parts_it_lays_anew_only():
    """The search's work counts each part laid by its vertices, but a step that an earlier
    candidate took (same parts down, same part next) comes from the memo for nothing: the
    greedy of 4 squares lays 16 vertices; its neighbour that changes the last step lays
    the root pair (8) again and no step; the one that changes step 2 also the last
    square (12)."""
    from sgmo.search import ArrangementSearch
    from sgmo.tolerance import Tolerances

    parts = [p.polygon for p in builtin_set("4-squares").parts]
    search = ArrangementSearch(parts, Tolerances.for_polygons([p.vertices for p in parts]),
                               seed=0)
    laid = {}
    for _ in range(4):
        before = search.laid
        recipe, _ = search.next()
        laid[recipe.label] = search.laid - before
    assert laid == {"greedy (Algorithms 1-2)": 16,
                    "greedy (Algorithms 1-2); step 1 takes 1": 8,
                    "greedy (Algorithms 1-2); step 2 takes 1": 12,
                    "greedy (Algorithms 1-2); step 3 takes 1": 8}


def test_a_neighbour_that_lays_a_shape_made_before_drops_its_siblings():
    """Ten alike triangles: the greedy's neighbour that changes step 1 closes up into the
    greedy's own shape; told so, the search drops the greedy's other neighbours (each would
    lay the same shape again) and goes on with the compact greedy. Ten triangles then find
    8 pins at the default budget, where the greedy has 9 (the reference code's minimum
    for its own arrangement is 9)."""
    from sgmo.search import ArrangementSearch, signature
    from sgmo.tolerance import Tolerances

    parts = [p.polygon for p in builtin_set("10-triangles").parts]
    search = ArrangementSearch(parts, Tolerances.for_polygons([p.vertices for p in parts]),
                               seed=0)
    shape = [signature([p.moved(q) for p, q in zip(parts, search.next()[1], strict=True)])]
    neighbour, poses = search.next()
    assert neighbour.label.endswith("step 1 takes 1")
    assert signature([p.moved(q) for p, q in zip(parts, poses, strict=True)]) in shape
    assert any(r.parent == neighbour.parent for r in search.queue)
    search.laid_again(neighbour)
    assert not any(r.parent == neighbour.parent for r in search.queue)
    assert search.next()[0].label == "greedy, compact"
    plan = plan_object_set(builtin_set("10-triangles"), options=PlanOptions(max_play=math.inf))
    assert plan.immobilized and len(plan.fingers) == 8
