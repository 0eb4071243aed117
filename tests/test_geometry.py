import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from sgmo.errors import InvalidPolygonError
from sgmo.geometry import Pose, clean_vertices

from .conftest import polygon


def test_clockwise_input_becomes_counter_clockwise():
    p = polygon([[0, 0], [0, 1], [2, 1], [2, 0]])
    assert p.area == pytest.approx(2.0)
    assert np.allclose(p.interior_angles, np.pi / 2)


def test_repeated_and_collinear_vertices_are_cleaned():
    p = polygon([[0, 0], [1, 0], [1, 0], [2, 0], [2, 2], [0, 2]])
    assert len(p) == 4


def test_inward_normals_point_inside():
    p = polygon([[0, 0], [4, 0], [4, 3], [0, 3]])
    mid = 0.5 * (p.vertices + np.roll(p.vertices, -1, axis=0))
    inside = mid + 1e-3 * p.inward_normals
    assert all(p.shape.contains(__import__("shapely").Point(q)) for q in inside)


def test_reflex_vertex_found():
    notch = polygon([[0, 0], [30, 30], [25, -5], [-25, -10], [-30, 30]])
    assert notch.reflex.sum() == 1
    k = int(np.flatnonzero(notch.reflex)[0])
    assert np.allclose(notch.vertices[k], [0, 0])
    assert notch.interior_angles[k] == pytest.approx(1.5 * np.pi)


@pytest.mark.parametrize("points, problem", [
    ([[0, 0], [1, 1], [1, 0], [0, 1]], r"crosses itself at \(0.5, 0.5\) mm"),
    ([[0, 0], [1, 0], [2, 0]], "fewer than 3"),
    ([[0, 0], [1, 0]], "at least 3"),
    ([[0, 0], [1, np.nan], [1, 1]], "NaN"),
])
def test_bad_polygons_are_rejected(points, problem):
    with pytest.raises(InvalidPolygonError, match=problem):
        clean_vertices(np.array(points, dtype=float), distance_tol=1e-9)


@st.composite
def star_polygons(draw):
    """Simple polygons: vertices at increasing angles with random radii (star-shaped)."""
    n = draw(st.integers(3, 9))
    radii = draw(st.lists(st.floats(0.3, 1.0), min_size=n, max_size=n))
    jitter = draw(st.lists(st.floats(-0.3, 0.3), min_size=n, max_size=n))
    angles = (np.arange(n) + np.array(jitter)) * 2 * np.pi / n
    scale = draw(st.floats(1.0, 200.0))
    return scale * np.column_stack([np.array(radii) * np.cos(angles),
                                    np.array(radii) * np.sin(angles)])


@settings(max_examples=60, deadline=None)
@given(star_polygons(), st.floats(-100, 100), st.floats(-100, 100), st.floats(-7, 7))
def test_rigid_motion_preserves_shape(points, x, y, theta):
    p = polygon(points)
    q = p.moved(Pose(x, y, theta))
    assert p.area > 0 and q.area == pytest.approx(p.area, rel=1e-9)
    assert np.allclose(q.edge_lengths, p.edge_lengths)
    assert np.allclose(q.interior_angles, p.interior_angles)
    assert np.allclose(q.centroid, Pose(x, y, theta).apply(p.centroid[None])[0], atol=1e-9 * 300)
    assert abs(np.sum(np.pi - p.interior_angles) - 2 * np.pi) < 1e-9



@settings(max_examples=40, deadline=None)
@given(st.floats(3.0, 200.0), st.floats(0.002, 0.5), st.floats(0.0, 0.8),
       st.integers(2, 6), st.floats(-500, 500), st.floats(-500, 500))
def test_every_vertex_dropped_stays_within_the_tolerance(radius, step, bite, decimals, x, y):
    """A disc, or a crescent (a disc less a bite centred on its rim), sampled at any step,
    moved and rounded: every vertex dropped lies within the tolerance of the outline kept
    (twice it where the sampling is finer than it), however fine the sampling. Dropped
    one at a time against their current neighbours, they let the deviations add up."""
    tol = 0.01
    quarter = max(4, int(np.pi * radius / (2 * step)))
    shape = shapely.Point(0, 0).buffer(radius, quad_segs=quarter)
    if bite > 0:
        shape = shape.difference(shapely.Point(radius, 0).buffer(bite * radius,
                                                                  quad_segs=quarter))
    ring = np.round(np.asarray(shape.exterior.coords)[:-1] + np.array([x, y]), decimals)
    kept = clean_vertices(ring, distance_tol=tol)
    assert 3 <= len(kept) <= len(ring)
    off = shapely.distance(shapely.LinearRing(kept), shapely.points(ring))
    # with no two vertices closer than the tolerance, every vertex dropped is within it
    # of a chord; repeats merge first, each within it of the vertex it merged into
    spacing = np.linalg.norm(np.roll(ring, -1, axis=0) - ring, axis=1).min()
    assert off.max() <= (1 if spacing > tol else 2) * tol * (1 + 1e-9)


def test_a_fine_arc_keeps_chords_its_tolerance_allows():
    """A 20 mm circle at 0.1 mm chords keeps chords of at most sqrt(8 R tol), 1.26 mm
    (they came out 3.3 mm long, 0.07 mm off the arc); one of 20000 vertices is read (it
    was refused: "fewer than 3 distinct vertices")."""
    for n in (1257, 20000):
        t = np.linspace(0, 2 * np.pi, n, endpoint=False)
        kept = clean_vertices(np.c_[20 * np.cos(t), 20 * np.sin(t)], distance_tol=0.01)
        chords = np.linalg.norm(np.roll(kept, -1, axis=0) - kept, axis=1)
        assert chords.max() <= np.sqrt(8 * 20 * 0.01) * 1.01


@pytest.mark.parametrize("tol", [50.0, 1e3])
def test_a_tolerance_wider_than_the_outline_is_an_invalid_polygon(tol):
    """A fit tolerance wider than the part merges its vertices into fewer than a ring:
    the polygon's own error (exit 2 at the CLI), never shapely's ValueError (exit 1 at
    50 mm and more: the repeats left two vertices, which no ring takes)."""
    with pytest.raises(InvalidPolygonError, match="fewer than 3"):
        clean_vertices(np.array([[0.0, 0.0], [40.0, 0.0], [40.0, 40.0], [0.0, 40.0]]),
                       distance_tol=tol)


def test_a_subnormal_coordinate_is_zero_and_the_part_is_laid():
    """A quadrilateral with a corner at x = 1e-322 (hypothesis drew it, as 0.0 times a
    float can give): read as 0, and a triangle is laid against it; GEOS's simplify never
    returned on it (the arrangement test ran for an hour)."""
    from sgmo.arrangement import placements
    from sgmo.objectset import ObjectSet

    quad = np.array([[0, 0], [20, 0], [20, 16.6552482], [9.88131292e-323, 16.6552482]])
    assert clean_vertices(quad, distance_tol=1e-6)[3].tolist() == [0.0, 16.6552482]
    s = ObjectSet.from_vertices("two", {"quad": quad, "tri": np.array(
        [[0, 0], [25.65658026, 0], [8.199419, 32.81215601]])})
    quad_part, tri = (p.polygon for p in s.parts)
    assert placements(tri, [quad_part], s.tol, every_move=True)
