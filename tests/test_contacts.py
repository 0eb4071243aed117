import numpy as np
import pytest
import shapely
from hypothesis import assume, given
from hypothesis import strategies as st

from sgmo.contacts import (
    EDGE_EDGE,
    VERTEX_EDGE,
    VERTEX_INNER_VERTEX,
    Contact,
    connected_bodies,
    contact_edges,
    contact_graph,
    find_contacts,
    shared_length,
)
from sgmo.geometry import Pose
from sgmo.tolerance import Tolerances

from .conftest import polygon, square


def _contacts(polys):
    return find_contacts(polys, Tolerances.for_polygons([p.vertices for p in polys]))


def test_edge_edge_gives_two_end_rows_with_normal_into_b():
    cs = _contacts([square(), square(x=10.0, y=4.0)])
    assert [c.type for c in cs] == [EDGE_EDGE]
    c = cs[0]
    assert sorted(c.points[:, 1].tolist()) == pytest.approx([4.0, 10.0])
    b = [square(), square(x=10.0, y=4.0)][c.b]
    assert b.shape.contains(shapely.Point(c.points.mean(axis=0) + 1e-3 * c.normals[0]))


def test_vertex_on_edge():
    tri = polygon([[0, 3], [4, 3], [2, 0]]).moved(Pose(-1.0, 10.0))
    cs = _contacts([square(), tri])
    assert [c.type for c in cs] == [VERTEX_EDGE]
    assert cs[0].points[0] == pytest.approx([1.0, 10.0])
    assert cs[0].normals[0] == pytest.approx([0.0, -1.0])


def test_vertex_in_reflex_vertex_gives_two_normals():
    notch = polygon([[0, 0], [30, 30], [25, -5], [-25, -10], [-30, 30]])
    apex = polygon([[0, 0], [10, 20], [-10, 20]])  # 53 degrees, fits the 90-degree notch
    cs = _contacts([notch, apex])
    viv = [c for c in cs if c.type == VERTEX_INNER_VERTEX]
    assert len(viv) == 1
    assert np.allclose(viv[0].points, 0.0)
    k = int(np.flatnonzero(notch.reflex)[0])
    sides = notch.inward_normals[[(k - 1) % len(notch), k]]
    assert {tuple(np.round(n, 6)) for n in viv[0].normals} == {
        tuple(np.round(n, 6)) for n in sides}
    assert viv[0].b == 0  # the normals point into the notched part


def test_convex_vertex_on_convex_vertex_is_dropped():
    assert _contacts([square(), square(x=10.0, y=10.0)]) == []


def test_contact_graph_has_types():
    g = contact_graph(["a", "b", "c"], _contacts([square(), square(x=10.0), square(x=40.0)]))
    assert g.number_of_edges() == 1
    assert g.edges[0, 1]["types"] == [EDGE_EDGE]


@given(st.integers(1, 12), st.lists(st.tuples(st.integers(0, 11), st.integers(0, 11),
                                             st.sampled_from([EDGE_EDGE, VERTEX_EDGE])),
                                   max_size=20))
def test_the_planner_s_contact_graph_is_networkx_s(n, pairs):
    """The components and edges the planner takes without networkx are those of the
    networkx contact graph: components ordered by their first body, members sorted;
    edges by pair, each pair's types sorted."""
    import networkx as nx

    contacts = [Contact(t, a, b, np.zeros((2, 2)), np.zeros((2, 2)))
                for a, b, t in pairs if a < n and b < n and a != b]
    graph = contact_graph([str(k) for k in range(n)], contacts)
    assert connected_bodies(n, contacts) == [sorted(c) for c in nx.connected_components(graph)]
    assert contact_edges(contacts) == [(a, b, tuple(d["types"]))
                                       for a, b, d in sorted(graph.edges(data=True))]


def test_room_is_the_slide_that_keeps_each_contact():
    """A's right edge (y 0..10) against B's left edge (y 7..17): sliding A down along B's
    edge closes the 3 mm overlap after 3 mm, sliding it up after 17 mm."""
    cs = _contacts([square(), square(x=10.0, y=7.0)])
    (c,) = cs
    assert c.type == EDGE_EDGE
    forward, back = c.room
    moved_down = c.tangent @ [0.0, -1.0] > 0  # b's edge runs down: forward is down
    assert (forward, back) == pytest.approx((3.0, 17.0) if moved_down else (17.0, 3.0))


def test_room_of_a_vertex_on_an_edge_reaches_the_edge_ends():
    tri = polygon([[0, 3], [4, 3], [2, 0]]).moved(Pose(-1.0, 10.0))
    (c,) = _contacts([square(), tri])
    assert sorted(c.room) == pytest.approx([1.0, 9.0])


@given(side=st.floats(5.0, 50.0), shifts=st.lists(st.floats(-60.0, 60.0), min_size=1,
                                                   max_size=8),
       fits=st.floats(-4.0, 4.0), turn=st.floats(-0.01, 0.01))
def test_shared_length_of_a_square_on_another_is_their_overlap(side, shifts, fits, turn):
    """A 10 mm square on top of a ``side`` square, slid ``shift`` along it, lifted
    ``fits`` times the fit and turned ``turn`` (rad) about its first corner: flush where
    both ends of its bottom edge are within the fit (0.01 mm) of the base's top edge,
    along ``min(side, shift + 10 cos) - max(0, shift)`` where that is longer than the
    fit; else 0. A stack of the slid squares gives each one's own length."""
    tol = Tolerances.for_polygons([square(side).vertices], fit=0.01)
    lift = fits * tol.fit
    base = square(side)
    c, s = np.cos(turn), np.sin(turn)
    turned = [(square(10.0).vertices @ np.array([[c, s], [-s, c]])) + [x, side + lift]
              for x in shifts]
    heights = np.array([lift, lift + 10.0 * s])
    # off the thresholds by more than round-off: there either answer is right
    assume(abs(np.abs(heights).max() - tol.fit) > 1e-9)
    flush = np.abs(heights).max() <= tol.fit
    stack = shared_length(np.array(turned), base, tol)
    for x, outline, got in zip(shifts, turned, stack, strict=True):
        overlap = min(side, x + 10.0 * c) - max(0.0, x)
        assume(abs(overlap - tol.fit) > 1e-9)
        assert got == pytest.approx(overlap if flush and overlap > tol.fit else 0.0,
                                    abs=1e-9)
        assert shared_length(polygon(outline), base, tol) == got
