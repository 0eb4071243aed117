"""What every input reader returns: planar outlines in mm, before validation.

A reader (DXF, SVG, mesh) turns one file into a :class:`ReadResult`. The object-set
builder (:func:`sgmo.inputs.load_object_set`) validates each :class:`Outline`, names it and
turns it into a :class:`sgmo.objectset.Part`; the planner never learns which file or format
a part came from.

Conventions: coordinates in mm, y up, the exterior counter-clockwise and each hole
clockwise, rings without their closing vertex. Curves are sampled so that no point of the
true curve is farther than the chord error from the polygon.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Outline", "ReadResult"]


@dataclass(frozen=True, eq=False)
class Outline:
    """One part's outline as read from a file.

    Attributes
    ----------
    name : str or None
        An id the file gives the part (an SVG element's ``id``), else ``None``.
    exterior : (n, 2) float, mm
        The outer boundary, counter-clockwise, curves sampled to the chord error.
    holes : tuple of (k, 2) float arrays, mm
        Inner boundaries (through-holes), clockwise.
    smooth : (n,) bool
        ``smooth[k]``: edge ``k`` (vertex ``k`` to ``k + 1``) is a chord of a sampled curve,
        not a straight edge of the part.
    circle : (cx, cy, r) or None, mm
        The exterior is a full circle (a CIRCLE, a closed arc, a circular mesh).
    height : float or None, mm
        The part's height where the file gives one (a mesh's extent); ``None`` for 2D files.
    solid : (vertices (V, 3) float mm, faces (F, 3) int) or None
        The real part for a mesh input, in the outline's frame (x, y as ``exterior``, resting
        on z = 0), so that the output part files carry it instead of a prism.
    """

    name: str | None
    exterior: np.ndarray
    holes: tuple[np.ndarray, ...] = ()
    smooth: np.ndarray | None = None
    circle: tuple[float, float, float] | None = None
    height: float | None = None
    solid: tuple[np.ndarray, np.ndarray] | None = None


@dataclass(frozen=True)
class ReadResult:
    """Every part found in one file, and what was healed on the way (one short phrase each,
    e.g. ``"joined 3 chain ends with gaps up to 0.0016 mm"``, for the CLI summary);
    ``unitless``: the file states no unit of length and was read in the one assumed (an
    STL, OBJ or PLY, a DXF without ``$INSUNITS``); ``stated``: where the file states its
    unit in a header that is often wrong, how, in the file's own terms (a DXF's
    ``"$INSUNITS = 6 (Meters)"``), for a unit mistake to name."""

    outlines: tuple[Outline, ...]
    healed: tuple[str, ...] = field(default=())
    unitless: bool = False
    stated: str | None = None
