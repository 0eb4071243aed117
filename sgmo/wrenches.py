"""Wrench rows of contacts and fingers (grasp-math.md, "Notation" and "Contacts, linearised").

Twist of body i: ``t_i = (vx, vy, w * L)``, mm per unit time, where ``L`` is the
characteristic length (:attr:`Tolerances.length`); so the third column of a row is the
torque ``(p - c_i) x n`` divided by ``L`` and every entry is O(1). A row ``r`` of the
``(m, 3N)`` matrix says ``r @ t >= 0``.
"""

from __future__ import annotations

import numpy as np

from .contacts import Contact
from .geometry import cross2

__all__ = ["contact_rows", "finger_rows", "wrenches"]


def wrenches(points: np.ndarray, normals: np.ndarray, centroid: np.ndarray, length: float
             ) -> np.ndarray:
    """``(k, 3)`` wrenches ``[n_x, n_y, (p - c) x n / L]`` of forces ``n`` at ``points``.

    Parameters
    ----------
    points, normals : (k, 2) float; mm and unit vectors
    centroid : (2,) float, mm; the body's reference point
    length : float, mm; torque scale L
    """
    torque = cross2(points - centroid, normals) / length
    return np.column_stack([normals, torque])


def contact_rows(contacts: list[Contact], centroids: np.ndarray, length: float) -> np.ndarray:
    """``(m, 3N)`` rows of inter-object contacts: ``+W(p, n; b)`` and ``-W(p, n; a)``.

    ``centroids`` is ``(N, 2)``, mm. One row per (point, normal) of each contact.
    """
    n_cols = 3 * len(centroids)
    rows = []
    for c in contacts:
        block = np.zeros((len(c.points), n_cols))
        block[:, 3 * c.b:3 * c.b + 3] = wrenches(c.points, c.normals, centroids[c.b], length)
        block[:, 3 * c.a:3 * c.a + 3] = -wrenches(c.points, c.normals, centroids[c.a], length)
        rows.append(block)
    return np.vstack(rows) if rows else np.zeros((0, n_cols))


def finger_rows(bodies: np.ndarray, points: np.ndarray, normals: np.ndarray,
                centroids: np.ndarray, length: float) -> np.ndarray:
    """``(k, 3N)`` rows of fixed fingers: ``+W(p, n; body)`` only (the pin does not move).

    ``bodies`` is ``(k,)`` int; ``points`` and ``normals`` ``(k, 2)`` with normals the unit
    inward normals of the touched edges.
    """
    rows = np.zeros((len(bodies), 3 * len(centroids)))
    for r, (b, p, n) in enumerate(zip(bodies, points, normals, strict=True)):
        rows[r, 3 * b:3 * b + 3] = wrenches(p[None], n[None], centroids[b], length)[0]
    return rows
