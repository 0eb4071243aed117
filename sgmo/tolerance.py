"""Numerical tolerances, named and justified in one place.

All lengths are in mm. Distances are relative to the size of the object set so that the
same set in mm or scaled by 1000 behaves identically (grasp-math.md asks for scale-free
tests). Angles and LP quantities are dimensionless and therefore absolute.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "ANGLE_TOL",
    "DEFAULT_FIT_MM",
    "DEFAULT_MAX_PLAY_MM",
    "FACET_TOL",
    "FINGER_BIG_M",
    "FIT_ANGLE",
    "HOLD_MARGIN",
    "LP_TOL",
    "MARGIN_TIE",
    "MIN_HEIGHT_MM",
    "MIN_PIN_DIAMETER_MM",
    "RANK_TOL",
    "REGION_WEIGHT",
    "REL_DISTANCE_TOL",
    "Tolerances",
]

#: Two points closer than this fraction of the set size are the same point. Rigid moves in
#: double precision leave ~1e-13 relative error, but the paper's inputs are rounded to 1e-6
#: (e.g. 17.320508 for 10*sqrt(3)), which leaves ~1e-8 relative misfit when parts are stacked;
#: 1e-7 sits safely between the two.
REL_DISTANCE_TOL = 1e-7

#: Two directions within this angle (radians) are parallel. Rounded inputs give angle errors
#: near 1e-8 rad; a real design difference is far above 1e-6 rad (0.035 mm over 35 m).
ANGLE_TOL = 1e-6

#: Numerical, radians: a pin at a chord's middle on a round ring pushes along the line
#: through the ring's centre where that line is within this of the chord's own normal: the
#: round-off of a sampled circle's vertices (a mesh's float32 section: 1e-7 to 1e-5), which
#: would give the pin a lever arm about the centre that is noise. Farther off (a circle's
#: coordinates rounded to 0.01 mm: 1e-2), the chord is what the pin touches, and the
#: chord's normal is the contact's.
RADIAL_NORMAL_TOL = 1e-4

#: LP optimum below this is zero. Rows are unit normals with torque scaled by 1/L, so LP
#: values are O(1); HiGHS works to a 1e-7 feasibility tolerance, so a margin must clear it.
LP_TOL = 1e-7

#: Numerical: a plane through three of a body's wrenches bounds their hull where no wrench
#: is farther than this (times the largest entry, at least 1) on its outer side, and three
#: wrenches span a plane where their normal's length is above it (times the entry
#: squared) (:func:`sgmo.quality.inscribed_radius`). Wrenches are unit forces and torques
#: over a length, O(1), so this is round-off with room: a facet of four wrenches coplanar
#: to round-off is found whichever three span it, and a radius is off by at most this.
FACET_TOL = 1e-9

#: A choice of pins made by dropping or moving pins must hold with a Stiemke margin at
#: least this (numerical): a margin within a few ``LP_TOL`` of zero passes with the rows in
#: one order and fails in another (a nut in a 63-gon hole: 1e-7, then 7.6e-9), and a grip
#: that thin is no grip. Ten times :data:`LP_TOL`.
HOLD_MARGIN = 1e-6

#: Numerical, mm: margins of the play LPs (:mod:`sgmo.tighten`) this close are equal, and the
#: caller's order of the candidates decides the tie. LP values carry HiGHS's feasibility
#: tolerance (:data:`LP_TOL`), and copies of a part give exact ties that round-off breaks
#: one way for one order of solves and the other way for another. Ten times :data:`LP_TOL`.
MARGIN_TIE = 1e-6

#: Singular values below this fraction of the largest are zero in rank tests. Ten times
#: :data:`LP_TOL`: a pin that equilibrium places where it has no torque (the finger LP's
#: weights are exact to HiGHS's tolerance) keeps one of the LP's round-off, 6e-7 of a unit
#: row (a box turning about the round hole in its middle), which adds no rank; a real
#: lever arm is far above it (0.01 mm in a 50 mm set: 2e-4). At 1e-9 such a turn passed
#: the rank test, and the play LPs then let the box turn 9e8 degrees.
RANK_TOL = 1e-6


#: Physical, mm: outlines that come within this of each other touch (the fit tolerance,
#: ``--fit-tolerance``). Real coordinates never fit exactly: a CAD export or a JSON rounded
#: to 3 decimals leaves gaps and overlaps of ~1e-3 mm where parts are stacked; a printer
#: resolves ~0.05 mm. 0.01 mm sits between: every round-off misfit closes, no designed gap
#: does. A gap that closes is kept in the play (:attr:`sgmo.contacts.Contact.gaps`).
DEFAULT_FIT_MM = 0.01

#: Physical, mm: by default no point of any part may move farther than this within the
#: play that the printing clearance leaves (``--max-play``). The fewest pins let parts turn
#: 20 degrees (2 triangles: 12.8 mm); 1 mm is what a kitting or assembly gripper tolerates,
#: five times the default 0.2 mm clearance, which every part can always move.
DEFAULT_MAX_PLAY_MM = 1.0

#: Physical, mm: the thinnest pin that prints as a pin and bears a part (``--pin-diameter``):
#: 1 mm is two and a half widths of a 0.4 mm nozzle's line; thinner, a slicer lays a
#: single thread or nothing, and it snaps at the first part pushed against it.
MIN_PIN_DIAMETER_MM = 1.0

#: Physical, mm: the lowest part (``height``, ``--height``): a pin rises to its part's top,
#: and no pin or part is printed lower than one fine FDM layer (1e-9 mm came out of the STL's
#: float32 as no solid, exit 1).
MIN_HEIGHT_MM = 0.1

#: Physical, rad: vertex angles and edge directions this close are equal when parts are
#: fitted together (1 mrad turns a 10 mm edge by the fit tolerance); also the resolution
#: of angles in the stacking order, so a rounded copy of a set stacks like its exact twin.
FIT_ANGLE = 1e-3


@dataclass(frozen=True)
class Tolerances:
    """Tolerances for one object set.

    Parameters
    ----------
    length : float, mm
        Characteristic length L: the largest bounding-box diagonal of a part. Torque
        entries of wrench rows are divided by it (grasp-math.md, "Notation"). It does not
        depend on the arrangement, so qualities of different arrangements compare.
    size : float, mm
        The sum of the parts' bounding-box diagonals: bounds any arrangement's extent.
    fit : float, mm
        The physical fit tolerance (:data:`DEFAULT_FIT_MM`); never below :attr:`distance`.
    """

    length: float
    size: float
    fit: float = DEFAULT_FIT_MM

    @classmethod
    def for_polygons(cls, polygons: list[np.ndarray], *, fit: float = DEFAULT_FIT_MM
                     ) -> Tolerances:
        """Tolerances for polygons given as ``(n, 2)`` vertex arrays in mm."""
        # not np.linalg.norm: a flat vector's is a BLAS product (see sgmo.geometry)
        diameters = [math.hypot(*np.ptp(p, axis=0)) for p in polygons]
        size = float(sum(diameters))
        return cls(length=max(diameters), size=size, fit=max(fit, REL_DISTANCE_TOL * size))

    @property
    def distance(self) -> float:
        """Points closer than this (mm) coincide; a gap below it is a contact."""
        return REL_DISTANCE_TOL * self.size

    @property
    def notch(self) -> float:
        """Two pin centres closer than this (mm) are one pin tangent to two edges: each
        edge's free stretch stops ``distance`` short of tangency to the other, which puts
        the two centres up to ``distance / sin(notch angle)`` apart, under ``100 distance``
        for notches above one degree (:func:`sgmo.candidates.notch_pins`)."""
        return 100.0 * self.distance

    @property
    def area(self) -> float:
        """Overlap areas below this (mm^2) are touching, not overlapping: a region no
        thicker than the fit anywhere (no disc of the fit's diameter inside) may be
        larger, a region thicker somewhere is not smaller. Two gear teeth crossed by
        0.04 mm at their corners overlap 0.0027 mm^2, under the 0.003 mm^2 of a sliver of
        round-off along a whole part (``distance * length``), which this once was."""
        return math.pi * (0.5 * self.fit) ** 2

#: Least weight of a fixed row in the allowed-region LPs, relative to the moving finger's
#: unit weight. The exact region asks for weights > 0; 1e-6 shrinks it by ~1e-6 of an edge.
REGION_WEIGHT = 1e-6

#: Largest weight of a finger relative to the least weight (1) of an inter-object row in the
#: finger MILP (grasp-math.md big-M). Balanced grasps of O(1) rows need ratios near 1-10.
FINGER_BIG_M = 1e3
