"""Inter-object contacts (the paper's section III-D) and the contact graph (III-E).

A contact is "body ``a`` acting on body ``b``": at each of its points a point of ``a`` may not
cross ``b``'s boundary, whose inward normal there (into ``b``) is the matching entry of
``normals``. grasp-math.md ("Contacts, linearised") turns each (point, normal) into one row.

Types
-----
vertex-edge
    A vertex of ``a`` strictly inside an edge of ``b``: one point.
edge-edge
    Antiparallel collinear edges that overlap: two points, the ends of the overlap.
vertex-inner-vertex
    A convex vertex of ``a`` at a reflex vertex of ``b``: the same point twice, with the
    inward normals of ``b``'s two edges there.

Convex vertex on convex vertex is unstable (paper, III-D) and gives no contact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import combinations
from typing import TYPE_CHECKING

import numpy as np

from .geometry import Polygon, cross2, dot2
from .tolerance import Tolerances

if TYPE_CHECKING:
    import networkx as nx

__all__ = [
    "CONTACT_TYPES",
    "EDGE_EDGE",
    "VERTEX_EDGE",
    "VERTEX_INNER_VERTEX",
    "Contact",
    "connected_bodies",
    "contact_edges",
    "contact_graph",
    "find_contacts",
    "shared_length",
]

VERTEX_EDGE = "vertex-edge"
EDGE_EDGE = "edge-edge"
VERTEX_INNER_VERTEX = "vertex-inner-vertex"
CONTACT_TYPES = (VERTEX_EDGE, EDGE_EDGE, VERTEX_INNER_VERTEX)


@dataclass(frozen=True, eq=False)
class Contact:
    """One classified contact between two placed bodies.

    Attributes
    ----------
    type : str
        One of :data:`CONTACT_TYPES`.
    a, b : int
        Body indices; the normals point into ``b``.
    points : (k, 2) float, mm
    normals : (k, 2) float, unit, into ``b``
    room : (2,) float, mm
        How far ``a`` may slide relative to ``b`` along ``b``'s edge, forward (the edge's
        direction) and back, before the contact is lost: to the edge's ends for a vertex
        on an edge, until the overlap closes for two edges; ``inf`` for a vertex seated in
        a reflex corner (it leaves the corner only by opening the contact).
    gaps : (k,) float, mm
        How far ``a`` stands off ``b`` at each point (0 where they touch or overlap):
        contacts count within the fit tolerance (:attr:`Tolerances.fit`), and what is left
        open goes into the play.
    """

    type: str
    a: int
    b: int
    points: np.ndarray
    normals: np.ndarray
    room: tuple[float, float] = (np.inf, np.inf)
    gaps: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.gaps is None:
            object.__setattr__(self, "gaps", np.zeros(len(self.points)))

    @property
    def tangent(self) -> np.ndarray:
        """Unit direction of ``b``'s edge, the forward sense of :attr:`room`."""
        n = self.normals[0]
        return np.array([n[1], -n[0]])


def find_contacts(polygons: list[Polygon], tol: Tolerances) -> list[Contact]:
    """All contacts between placed polygons (which must not overlap).

    Parameters
    ----------
    polygons : list of Polygon
        Placed outlines in the plate frame, mm.
    tol : Tolerances
        ``tol.fit`` decides touching.

    Returns
    -------
    list of Contact, ordered by body pair, then edge-edge, vertex-edge, vertex-inner-vertex.
    """
    boxes = np.array([[*p.vertices.min(axis=0), *p.vertices.max(axis=0)] for p in polygons])
    eps = tol.fit
    contacts: list[Contact] = []
    for i, j in combinations(range(len(polygons)), 2):
        if (boxes[i, :2] > boxes[j, 2:] + eps).any() or (boxes[j, :2] > boxes[i, 2:] + eps).any():
            continue
        contacts.extend(_pair_contacts(polygons[i], polygons[j], i, j, eps))
    return contacts


def _pair_contacts(p: Polygon, q: Polygon, i: int, j: int, eps: float) -> list[Contact]:
    along = _collinear_overlaps(p, q, eps)
    out = [
        Contact(EDGE_EDGE, i, j, pts, np.repeat(q.inward_normals[eq][None], 2, axis=0),
                _overlap_room(p, ep, q, eq), _edge_gaps(p, ep, pts))
        for (ep, eq), pts in along.items()
    ]
    out += _vertex_on_edges(p, q, i, j, eps, set(along))
    out += _vertex_on_edges(q, p, j, i, eps, {(eq, ep) for ep, eq in along})
    out += _vertex_in_reflex(p, q, i, j, eps) + _vertex_in_reflex(q, p, j, i, eps)
    return out


def _collinear_overlaps(p: Polygon, q: Polygon, eps: float) -> dict[tuple[int, int], np.ndarray]:
    """``{(edge of p, edge of q): (2, 2) overlap ends}`` for antiparallel collinear edges."""
    lo, hi = _overlap_spans(p.vertices, q, eps)
    dq = q.edge_vectors / q.edge_lengths[:, None]
    return {(int(ep), int(eq)): q.vertices[eq] + np.outer([lo[ep, eq], hi[ep, eq]], dq[eq])
            for ep, eq in zip(*np.nonzero(hi - lo > eps), strict=True)}


def _edge_gaps(p: Polygon, ep: int, points: np.ndarray) -> np.ndarray:
    """How far ``points`` (on the other part's edge) lie outside ``p`` across its edge
    ``ep``: a counter-clockwise edge has its interior on the left, so outside is right."""
    d = p.edge_vectors[ep] / p.edge_lengths[ep]
    return np.maximum(-cross2(d, points - p.vertices[ep]), 0.0)


def _overlap_room(p: Polygon, ep: int, q: Polygon, eq: int) -> tuple[float, float]:
    """Slides of ``p``'s edge ``ep`` along ``q``'s edge ``eq`` (forward, back) that keep
    the two overlapping: ``p``'s edge runs backward from ``t1`` to ``t0`` along ``eq``."""
    u = q.edge_vectors[eq] / q.edge_lengths[eq]
    t = dot2(np.array(p.edge(ep)) - q.vertices[eq], u)
    t0, t1 = float(t.min()), float(t.max())
    return float(q.edge_lengths[eq]) - t0, t1


def _overlap_spans(vertices: np.ndarray, q: Polygon, eps: float
                   ) -> tuple[np.ndarray, np.ndarray]:
    """``(..., n, m)`` arrays for a ``(..., n, 2)`` stack of counter-clockwise outlines:
    where edge ``i`` of an outline lies flush on edge ``j`` of ``q`` (antiparallel, both
    ends within ``eps`` of its line), the overlap runs from ``lo`` to ``hi`` along edge
    ``j`` (mm from its start); elsewhere ``lo >= hi``."""
    dq = q.edge_vectors / q.edge_lengths[:, None]
    ends = np.concatenate([vertices[..., 1:, :], vertices[..., :1, :]], axis=-2)
    d = ends - vertices
    dp = d / np.linalg.norm(d, axis=-1, keepdims=True)
    # both ends within eps of the line already bound the angle; this only keeps short
    # edges at a clear slant out
    anti = dp[..., 0, None] * dq[:, 0] + dp[..., 1, None] * dq[:, 1] < -math.cos(_FLUSH_ANGLE)
    # the rest only where the edges are antiparallel, a few pairs in a hundred: a stack of
    # placements of a 48-gon beside another is ten arrays of 100 000s of entries otherwise
    *at, j = np.nonzero(anti)
    qx, qy, ux, uy = q.vertices[j, 0], q.vertices[j, 1], dq[j, 0], dq[j, 1]
    x0, y0 = vertices[(*at, 0)] - qx, vertices[(*at, 1)] - qy
    x1, y1 = ends[(*at, 0)] - qx, ends[(*at, 1)] - qy
    across = np.maximum(np.abs(ux * y0 - uy * x0), np.abs(ux * y1 - uy * x1))
    t0, t1 = x0 * ux + y0 * uy, x1 * ux + y1 * uy
    flush = across <= eps
    where = (*(a[flush] for a in at), j[flush])
    lo, hi = np.zeros(anti.shape), np.zeros(anti.shape)
    lo[where] = np.maximum(0.0, np.minimum(t0, t1))[flush]
    hi[where] = np.minimum(q.edge_lengths[j], np.maximum(t0, t1))[flush]
    return lo, hi


def _vertex_on_edges(
    p: Polygon, q: Polygon, i: int, j: int, eps: float, collinear: set[tuple[int, int]]
) -> list[Contact]:
    """Vertices of ``p`` strictly inside edges of ``q`` that no edge-edge contact explains.

    ``collinear`` holds ``(edge of p, edge of q)`` pairs in edge-edge contact: a vertex of
    ``p`` on one of their edges is an overlap end, already two rows of that contact.
    """
    rel = p.vertices[:, None, :] - q.vertices[None, :, :]
    u = q.edge_vectors / q.edge_lengths[:, None]
    t = np.einsum("vek,ek->ve", rel, u)
    h = cross2(u[None], rel)
    hits = (np.abs(h) <= eps) & (t > eps) & (t < q.edge_lengths[None] - eps)
    out = []
    n = len(p)
    for v, e in zip(*np.nonzero(hits), strict=True):
        if (v, e) in collinear or ((v - 1) % n, e) in collinear:
            continue
        out.append(Contact(VERTEX_EDGE, i, j, p.vertices[[v]], q.inward_normals[[e]],
                           (float(q.edge_lengths[e] - t[v, e]), float(t[v, e])),
                           np.array([max(-float(h[v, e]), 0.0)])))
    return out


def _vertex_in_reflex(p: Polygon, q: Polygon, i: int, j: int, eps: float) -> list[Contact]:
    """Convex vertices of ``p`` that sit at reflex vertices of ``q``."""
    out = []
    for u in np.flatnonzero(q.reflex):
        d = np.linalg.norm(p.vertices - q.vertices[u], axis=1)
        for v in np.flatnonzero(d <= eps):
            if p.reflex[v]:
                continue
            normals = q.inward_normals[[(u - 1) % len(q), u]]
            out.append(Contact(VERTEX_INNER_VERTEX, i, j, q.vertices[[u, u]], normals,
                               gaps=np.full(2, float(d[v]))))
    return out


#: Edges at a larger angle than this (rad, 3 degrees) are never flush, however short.
_FLUSH_ANGLE = 0.05


def contact_edges(contacts: list[Contact]) -> list[tuple[int, int, tuple[str, ...]]]:
    """The edges of the paper's contact graph (III-E): ``(a, b, types)`` for each pair of
    bodies in contact, ``a < b``, ``types`` the sorted names of their contacts' types;
    sorted by pair."""
    types: dict[tuple[int, int], set[str]] = {}
    for c in contacts:
        types.setdefault((min(c.a, c.b), max(c.a, c.b)), set()).add(c.type)
    return [(a, b, tuple(sorted(t))) for (a, b), t in sorted(types.items())]


def connected_bodies(n: int, contacts: list[Contact]) -> list[list[int]]:
    """The connected components of the contact graph of bodies ``0 .. n - 1``: each a
    sorted list of body indices, ordered by their first body (a body in no contact is
    one alone)."""
    root = list(range(n))

    def find(k: int) -> int:
        while root[k] != k:
            root[k] = root[root[k]]
            k = root[k]
        return k

    for c in contacts:
        a, b = find(c.a), find(c.b)
        root[max(a, b)] = min(a, b)
    groups: dict[int, list[int]] = {}
    for k in range(n):
        groups.setdefault(find(k), []).append(k)
    return list(groups.values())


def contact_graph(ids: list[str], contacts: list[Contact]) -> nx.Graph:
    """The paper's contact graph (III-E) as a networkx graph, for a reader who wants one
    (the planner uses :func:`contact_edges` and :func:`connected_bodies`, and does not
    import networkx: a tenth of a second of every run's start).

    Nodes are body indices with attribute ``id``; an edge joins two bodies in contact and
    carries ``contacts`` (list of :class:`Contact`) and ``types`` (sorted set of type names).
    """
    import networkx as nx

    graph = nx.Graph()
    graph.add_nodes_from((k, {"id": pid}) for k, pid in enumerate(ids))
    for c in contacts:
        if not graph.has_edge(c.a, c.b):
            graph.add_edge(c.a, c.b, contacts=[])
        graph.edges[c.a, c.b]["contacts"].append(c)
    for _, _, data in graph.edges(data=True):
        data["types"] = sorted({c.type for c in data["contacts"]})
    return graph


def shared_length(p: Polygon | np.ndarray, q: Polygon, tol: Tolerances) -> float | np.ndarray:
    """Total length (mm) along which edges of ``p`` and ``q`` lie flush against each other.

    ``p`` may also be a ``(k, n, 2)`` stack of outlines: then a ``(k,)`` array.
    """
    vertices = p.vertices if isinstance(p, Polygon) else p
    lo, hi = _overlap_spans(vertices, q, tol.fit)
    span = hi - lo
    total = np.where(span > tol.fit, span, 0.0).sum(axis=(-2, -1))
    return float(total) if isinstance(p, Polygon) else total
