import numpy as np
import pytest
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
    ([[0, 0], [1, 1], [1, 0], [0, 1]], "self-intersecting"),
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
