"""The output path's triangle meshes and binary STL (fixtures.mesh): closed forms for the
volume and normals, the closedness test on meshes broken on purpose, and STL files read
both by our reader and by trimesh's."""

import math

import numpy as np
import pytest
import shapely
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st
from manifold3d import Manifold

from fixtures.mesh import TriangleMesh, read_stl, stl_bytes
from fixtures.solids import cross_section, to_mesh

#: The unit cube's 12 triangles, counter-clockwise from outside.
CUBE = TriangleMesh(
    [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]],
    [[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
     [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]])


def _box(a: float, b: float, c: float) -> TriangleMesh:
    return TriangleMesh(CUBE.vertices * [a, b, c], CUBE.faces)


def test_box_closed_forms():
    box = _box(2.0, 3.0, 5.0)
    assert box.volume == pytest.approx(30.0, rel=1e-15)
    assert box.is_watertight
    assert np.array_equal(box.bounds, [[0, 0, 0], [2, 3, 5]])
    # each normal points out of the box: along the axis of its face, away from the centre
    centres = box.triangles.mean(axis=1) - [1.0, 1.5, 2.5]
    assert np.allclose(np.abs(box.face_normals).sum(axis=1), 1.0)
    assert (np.einsum("ij,ij->i", box.face_normals, centres) > 0).all()


def test_tetrahedron_volume_is_a_sixth_of_the_triple_product():
    v = np.array([[0.3, -1.0, 2.0], [4.0, 0.5, 2.2], [1.0, 3.0, 1.5], [1.5, 1.0, 6.0]])
    tet = TriangleMesh(v, [[0, 2, 1], [0, 1, 3], [1, 2, 3], [2, 0, 3]])
    expected = abs(np.linalg.det(v[1:] - v[0])) / 6.0
    assert tet.is_watertight
    assert tet.volume == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("broken", ["hole", "flipped", "fin", "repeated vertex", "empty"])
def test_broken_meshes_are_not_closed(broken):
    faces = CUBE.faces.copy()
    vertices = CUBE.vertices
    if broken == "hole":
        faces = faces[1:]
    elif broken == "flipped":
        faces[0] = faces[0][::-1]
    elif broken == "fin":  # a third face on the edge 0-2: one edge of three faces
        vertices = np.vstack([vertices, [0.5, 0.5, -1.0]])
        faces = np.vstack([faces, [[0, 2, 8], [2, 0, 8]]])
    elif broken == "repeated vertex":
        faces = np.vstack([faces, [[0, 0, 1], [1, 0, 0]]])
    else:
        faces = faces[:0]
    assert not TriangleMesh(vertices, faces).is_watertight
    # trimesh agrees where its test (each edge of two faces) sees the fault
    if broken in ("hole", "fin"):
        assert not trimesh.Trimesh(vertices, faces, process=False).is_watertight


def test_a_degenerate_face_has_a_zero_normal():
    mesh = TriangleMesh([[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 1, 2]])
    assert np.array_equal(mesh.face_normals, [[0.0, 0.0, 0.0]])


def test_arrays_are_read_only():
    with pytest.raises(ValueError):
        CUBE.vertices[0, 0] = 5.0


def _rigid(theta: float, axis: np.ndarray, shift: np.ndarray) -> np.ndarray:
    k = axis / np.linalg.norm(axis)
    cross = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    m = np.eye(4)
    m[:3, :3] = np.eye(3) + math.sin(theta) * cross + (1 - math.cos(theta)) * cross @ cross
    m[:3, 3] = shift
    return m


_coord = st.floats(-1e3, 1e3, allow_nan=False)


@settings(max_examples=40, deadline=None)
@given(theta=st.floats(-math.pi, math.pi), axis=st.tuples(_coord, _coord, _coord).filter(
    lambda a: np.linalg.norm(a) > 1e-3), shift=st.tuples(_coord, _coord, _coord),
    size=st.tuples(*[st.floats(0.1, 200.0)] * 3))
def test_a_moved_box_keeps_its_volume_and_closedness(theta, axis, shift, size):
    box = _box(*size)
    moved = box.moved(_rigid(theta, np.array(axis), np.array(shift)))
    assert moved.is_watertight
    assert moved.volume == pytest.approx(box.volume, rel=1e-9)
    reference = trimesh.Trimesh(moved.vertices, moved.faces, process=False)
    assert np.allclose(moved.face_normals, reference.face_normals, atol=1e-12)
    assert moved.volume == pytest.approx(reference.volume, rel=1e-9)


@settings(max_examples=25, deadline=None)
@given(size=st.tuples(*[st.floats(0.5, 250.0)] * 3), shift=st.tuples(_coord, _coord, _coord),
       segments=st.integers(2, 16))
def test_stl_round_trip_by_both_readers(tmp_path_factory, size, shift, segments):
    """A manifold3d solid written as STL: our reader and trimesh's find the same closed
    mesh, its volume the solid's to float32 round-off (anywhere within a metre)."""
    disc = cross_section(shapely.Point(0.0, 0.0).buffer(0.5 * size[0], quad_segs=segments))
    solid = (disc.extrude(size[2])
             + Manifold.cube(size).translate((0.2 * size[0], 0.0, 0.0))).translate(shift)
    mesh = to_mesh(solid)
    path = tmp_path_factory.mktemp("stl") / "solid.stl"
    path.write_bytes(stl_bytes(mesh))
    ours, theirs = read_stl(path), trimesh.load_mesh(path, file_type="stl")
    assert ours.is_watertight and theirs.is_watertight
    assert len(ours.vertices) == len(theirs.vertices) == len(mesh.vertices)
    # float32 moves each corner by half a unit in the last place, the volume by at most
    # the area times that
    moved = solid.surface_area() * np.abs(mesh.bounds).max() * 2.0**-24
    assert ours.volume == pytest.approx(solid.volume(), abs=3.0 * moved)
    assert ours.volume == pytest.approx(theirs.volume, rel=1e-9)
    assert np.allclose(ours.bounds, theirs.bounds)


def test_negative_zero_is_one_vertex(tmp_path):
    """-0.0 and 0.0 are one point: the reader merges them (np.unique compares bytes)."""
    flipped = TriangleMesh(CUBE.vertices * [-1.0, 1.0, 1.0], CUBE.faces[:, ::-1])
    assert (np.signbit(flipped.vertices[:, 0]) & (flipped.vertices[:, 0] == 0)).any()
    path = tmp_path / "cube.stl"
    path.write_bytes(stl_bytes(flipped))
    back = read_stl(path)
    assert len(back.vertices) == 8 and back.is_watertight
    assert back.volume == pytest.approx(1.0)


@pytest.mark.parametrize("cut", [1, 50, 84 + 49])
def test_a_truncated_stl_is_refused(tmp_path, cut):
    path = tmp_path / "cube.stl"
    path.write_bytes(stl_bytes(CUBE)[:-cut])
    with pytest.raises(ValueError, match=r"cube\.stl"):
        read_stl(path)
