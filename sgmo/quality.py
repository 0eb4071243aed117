"""Grasp quality (grasp-math.md, "Grasp quality") and play under clearance ("Play").

Quality of body i: the radius of the largest origin-centred ball inside the convex hull of
the wrenches acting on it (its block of the row matrix: unit forces, torque divided by the
characteristic length L). Positive: the body is held with its neighbours fixed, and the
radius is the smallest unit-force wrench it resists. 0: the origin is on the hull (a
direction is unresisted). Negative: the origin is outside (the body is not held).
"""

from __future__ import annotations

from itertools import combinations

import numpy as np

from .errors import SolverError
from .immobility import matrix_rank
from .lp import OPTIMAL, UNBOUNDED, LinearProgram
from .tolerance import FACET_TOL

__all__ = ["PLAY_COS", "PLAY_DIRECTIONS", "body_qualities", "farthest", "inscribed_radius",
           "play", "play_lp", "slides"]

#: In-plane directions (radians) along which a play is maximised; the largest of them is
#: at least ``PLAY_COS = cos(pi/8) = 0.92`` of the true largest motion, so dividing by it
#: gives a bound that is never below the truth (and at most 8 % above it).
PLAY_DIRECTIONS = np.arange(8) * np.pi / 4
PLAY_COS = float(np.cos(np.pi / 8))


def inscribed_radius(wrenches: np.ndarray) -> float:
    """Signed radius of the largest origin-centred ball in ``conv(wrenches)``: the least
    signed distance from the origin to a facet's plane (negative where the origin is
    outside the hull).

    ``wrenches`` is ``(k, 3)``. Fewer than four, or flat, wrenches give 0. Facets are
    found by enumerating the planes through three wrenches that have every wrench on one
    side (:data:`~sgmo.tolerance.FACET_TOL`): for the few a body has (6-9 on 20
    triangles, at most 22 on 50 mixed parts) quicker than building a hull, and with no
    scipy.spatial, whose import every run would wait for. More than :data:`_ENUMERATED`
    go to Qhull.
    """
    if len(wrenches) < 4 or matrix_rank(wrenches - wrenches.mean(axis=0)) < 3:
        return 0.0
    if len(wrenches) > _ENUMERATED:
        return _qhull_radius(wrenches)
    w = np.asarray(wrenches, dtype=float)
    i, j, k = np.array(list(combinations(range(len(w)), 3))).T
    normals = np.cross(w[j] - w[i], w[k] - w[i])
    length = np.sqrt((normals * normals).sum(axis=1))
    scale = float(np.abs(w).max())
    plane = length > FACET_TOL * scale * scale
    normals = normals[plane] / length[plane, None]
    offsets = (normals * w[i[plane]]).sum(axis=1)
    side = (normals[:, None, :] * w[None, :, :]).sum(axis=2) - offsets[:, None]
    tol = FACET_TOL * max(scale, 1.0)
    below, above = (side <= tol).all(axis=1), (side >= -tol).all(axis=1)
    radii = np.concatenate([offsets[below], -offsets[above]])
    # none: a sliver whose facets no three wrenches span well (Qhull merges them)
    return float(radii.min()) if len(radii) else _qhull_radius(w)


#: Wrenches of one body enumerated (:func:`inscribed_radius`): C(32, 3) = 4960 planes.
_ENUMERATED = 32


def _qhull_radius(wrenches: np.ndarray) -> float:
    """:func:`inscribed_radius` by Qhull, for many wrenches (imported here, where it is
    needed)."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        hull = ConvexHull(wrenches)
    except QhullError:
        return 0.0
    # scipy's facets satisfy normal . x + offset <= 0 inside, with unit normals
    return float(np.min(-hull.equations[:, 3]))


def body_qualities(matrix: np.ndarray) -> np.ndarray:
    """``(N,)`` quality of each body from the ``(m, 3N)`` row matrix (contacts and fingers)."""
    n = matrix.shape[1] // 3
    out = np.zeros(n)
    for b in range(n):
        block = matrix[:, 3 * b:3 * b + 3]
        out[b] = inscribed_radius(block[np.abs(block).sum(axis=1) > 0])
    return out


def play(internal: np.ndarray, fingers: np.ndarray, *, clearance: float, length: float,
         gaps: np.ndarray | None = None) -> np.ndarray:
    """``(N, 2)`` linearised play of each body: largest translation (mm) and rotation (rad).

    Inter-object rows stay ``>= -gaps`` (0 where they touch; a fit left open within the
    fit tolerance keeps its gap); each finger row becomes ``>= -clearance`` (the pin is
    printed that far from its edge). Twists are ``(vx, vy, w * L)`` in mm.

    Returns ``inf`` entries when the set is not immobilised (the polytope is unbounded).

    Raises
    ------
    SolverError
        When HiGHS fails on a bounded LP.
    """
    n = internal.shape[1] // 3
    lp = play_lp(internal, fingers, clearance, gaps)
    out = np.zeros((n, 2))
    for b in range(n):
        out[b, 0] = max(_largest(lp, _in_block(b, n, [np.cos(a), np.sin(a), 0.0]))
                        for a in PLAY_DIRECTIONS)
        out[b, 1] = max(_largest(lp, _in_block(b, n, [0.0, 0.0, s]))
                        for s in (1.0, -1.0)) / length
    return out


def slides(internal: np.ndarray, fingers: np.ndarray, queries: np.ndarray, *,
           clearance: float, gaps: np.ndarray | None = None) -> np.ndarray:
    """``(q,)`` largest value of each query row ``q . t`` (mm) over the same polytope as
    :func:`play`: with ``q = W(p, d; body)``, how far the body's material point ``p`` can
    move along the unit direction ``d`` within the play. ``inf`` when unbounded.

    Raises
    ------
    SolverError
        When HiGHS fails on a bounded LP.
    """
    lp = play_lp(internal, fingers, clearance, gaps)
    return np.array([_largest(lp, q) for q in queries])


def farthest(internal: np.ndarray, fingers: np.ndarray, query: np.ndarray, *,
             clearance: float, gaps: np.ndarray | None = None) -> np.ndarray | None:
    """The ``(3N,)`` twist of the play polytope (:func:`play`) that maximises
    ``query . t``: the motion behind a slide of :func:`slides`; ``None`` when unbounded.

    Raises
    ------
    SolverError
        When HiGHS fails on a bounded LP.
    """
    res = play_lp(internal, fingers, clearance, gaps).minimize(-query)
    if res.status == UNBOUNDED:
        return None
    if res.status != OPTIMAL:
        raise SolverError(f"play LP ended {res.status}")
    return res.x


def play_lp(internal: np.ndarray, fingers: np.ndarray, clearance: float,
            gaps: np.ndarray | None) -> LinearProgram:
    """The play polytope of :func:`play` as an LP over twists ``(3N,)``: the inter-object
    rows first (``>= -gaps``), then the finger rows (``>= -clearance``); no objective yet."""
    rows = np.vstack([internal, fingers])
    inner = np.zeros(len(internal)) if gaps is None else -np.asarray(gaps, dtype=float)
    lo = np.concatenate([inner, np.full(len(fingers), -clearance)])
    n = internal.shape[1]
    return LinearProgram(rows, lo, np.full(len(rows), np.inf), np.full(n, -np.inf),
                         np.full(n, np.inf), primal=True)


def _in_block(body: int, n: int, direction: list[float]) -> np.ndarray:
    row = np.zeros(3 * n)
    row[3 * body:3 * body + 3] = direction
    return row


def _largest(lp: LinearProgram, objective: np.ndarray) -> float:
    """``max objective . t`` over the play polytope."""
    res = lp.minimize(-objective, point=False)
    if res.status == UNBOUNDED:
        return float("inf")
    if res.status != OPTIMAL:
        raise SolverError(f"play LP ended {res.status}")
    # the still twist is in the polytope, so the largest is at least 0: what is below
    # (-1e-12, or -0.0 with no clearance) is the LP's round-off
    value = float(-res.value)
    return value if value > 0.0 else 0.0
