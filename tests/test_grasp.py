"""Closed forms and properties of the whole-set test, the finger MILP and the regions."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sgmo.errors import InfeasibleError
from sgmo.fingers import minimum_fingers
from sgmo.geometry import Pose
from sgmo.immobility import check_immobility
from sgmo.placing import allowed_interval
from sgmo.planner import PlanOptions
from sgmo.problem import counting_bound

from .conftest import independently_immobilised, polygon, problem_of, square


def _fewest(polys, options=None):
    _, problem, _ = problem_of(polys, options)
    return problem, minimum_fingers(problem, nodes=4000)


def test_single_rectangle_needs_four():
    _, sol = _fewest([polygon([[0, 0], [30, 0], [30, 10], [0, 10]])])
    assert len(sol.picks) == 4 and sol.proven


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_row_of_k_squares_needs_2k_plus_2(k):
    problem, sol = _fewest([square(x=10.0 * i) for i in range(k)])
    assert len(sol.picks) == 2 * k + 2 and sol.proven
    assert check_immobility(problem.matrix(sol.picks)).immobilized


def test_two_by_two_block_needs_eight():
    _, sol = _fewest([square(x=10.0 * i, y=10.0 * j) for i in range(2) for j in range(2)])
    assert len(sol.picks) == 8 and sol.proven


def test_two_convex_parts_need_at_least_five():
    tri = polygon([[0, 0], [30, 0], [15, 26]])
    pair = [tri, tri.moved(Pose(45.0, 26.0, np.pi))]
    problem, sol = _fewest(pair)
    assert len(sol.picks) >= 5
    assert counting_bound(problem.internal, [0, 1]) == 5


def _hexagon_of_triangles():
    tri = polygon([[0, 0], [20, 0], [10, 10 * np.sqrt(3)]])
    return [tri.moved(Pose(0.0, 0.0, k * np.pi / 3)) for k in range(6)]


def test_closed_hexagon_of_triangles_cannot_be_held():
    _, problem, _ = problem_of(_hexagon_of_triangles())
    with pytest.raises(InfeasibleError):
        minimum_fingers(problem, nodes=4000)
    # every outer edge fingered at two points: the triangles still slide together
    picks = tuple((k, u) for k in range(len(problem.segments)) for u in (0.2, 0.8))
    verdict = check_immobility(problem.matrix(picks))
    assert not verdict.immobilized
    motion = verdict.free_motion
    assert np.all(problem.matrix(picks) @ motion.ravel() >= -1e-9)
    assert np.abs(motion).max() == pytest.approx(1.0)


@st.composite
def small_sets(draw):
    """Rows of 1-3 rectangles of random sizes, touching edge to edge with random offsets."""
    n = draw(st.integers(1, 3))
    polys, x = [], 0.0
    for _ in range(n):
        w = draw(st.floats(12.0, 40.0))
        h = draw(st.floats(12.0, 40.0))
        y = draw(st.floats(-6.0, 6.0))
        polys.append(polygon([[0, 0], [w, 0], [w, h], [0, h]]).moved(Pose(x, y)))
        x += w
    return polys


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(small_sets())
def test_minimal_plans_are_immobilised_and_every_finger_is_needed(polys):
    problem, sol = _fewest(polys)
    a = problem.matrix(sol.picks)
    assert independently_immobilised(a)
    if sol.proven:
        for i in range(len(sol.picks)):
            rest = sol.picks[:i] + sol.picks[i + 1:]
            assert not check_immobility(problem.matrix(rest)).immobilized


@pytest.mark.parametrize("polys", [
    [polygon([[0, 0], [30, 0], [30, 10], [0, 10]])],
    [polygon([[0, 0], [30, 0], [15, 26]])],
    [square(x=10.0 * i) for i in range(3)],
], ids=["rectangle", "triangle", "three-squares"])
def test_allowed_region_ends_hold_and_beyond_breaks(polys):
    problem, sol = _fewest(polys)
    checked = 0
    for i, (k, u) in enumerate(sol.picks):
        lo, hi = allowed_interval(problem, sol.picks, i)
        assert lo <= u + 1e-9 and u <= hi + 1e-9
        for end, step in ((lo, -0.02), (hi, 0.02)):
            moved = list(sol.picks)
            moved[i] = (k, end)
            assert check_immobility(problem.matrix(tuple(moved))).immobilized
            beyond = end + step
            if 0.0 <= beyond <= 1.0:  # still on the stretch where the pin fits
                moved[i] = (k, beyond)
                assert not check_immobility(problem.matrix(tuple(moved))).immobilized
                checked += 1
    # a region that ends inside its stretch is limited by immobility, and was tested
    assert checked > 0 or len(polys) == 3


@pytest.mark.parametrize("bad", [{"clearance": -0.1}, {"finger_radius": float("nan")},
                                 {"budget": float("inf")}])
def test_bad_plan_options_are_refused(bad):
    from sgmo.errors import InputError

    with pytest.raises(InputError, match=next(iter(bad))):
        PlanOptions(**bad)


def test_scaling_the_set_scales_the_fingers():
    polys = [square(x=10.0 * i) for i in range(2)]
    opts = PlanOptions(finger_radius=1.0, clearance=0.1, end_margin=0.5, max_play=math.inf)
    big = PlanOptions(finger_radius=1000.0, clearance=100.0, end_margin=500.0,
                      max_play=math.inf)
    p1, s1 = _fewest(polys, opts)
    p2, s2 = _fewest([p.moved(Pose()).__class__(p.vertices * 1000.0) for p in polys], big)
    assert len(s1.picks) == len(s2.picks)
    pts1 = sorted(tuple(np.round(p1.segments[k].at(u)[1], 6)) for k, u in s1.picks)
    pts2 = sorted(tuple(np.round(p2.segments[k].at(u)[1] / 1000.0, 6)) for k, u in s2.picks)
    assert pts1 == pts2


def test_rows_within_round_off_of_holding_are_not_held_and_show_a_motion():
    """The whole-set rows of a random set (10 parts, the paper's Algorithm 3 picks) whose
    Stiemke margin is 5e-10: HiGHS ends the free-motion LP unsure every way it is asked,
    which once ended the run with exit 1. Not held, and the motion shown is one the
    rows allow to within round-off."""
    from pathlib import Path

    a = np.load(Path(__file__).parent / "data" / "nearly-held-rows.npy")
    verdict = check_immobility(a)
    assert not verdict.immobilized and verdict.rank == verdict.dof
    t = verdict.free_motion.reshape(-1)
    assert np.abs(t).max() == pytest.approx(1.0)
    assert (a @ t).min() > -1e-3 * np.abs(a @ t).max()
