"""Parts that turn a full circle between their pins: held to first order, free in truth.

The whole-set test (grasp-math.md, "Immobility") is first order: with a clearance the parts
move within the play, and where the pins stand close round a centre the linear model can
bound a turn that nothing stops. Two pins in the corners of a 6 mm square hole fuse into a
blob that fits the hole's inscribed circle: the square turns round it, while the play LP
says 38 degrees. This is an exact test of the sufficient condition: a rigid turn about a
centre ``C`` keeps every point of the part at its distance from ``C``, so the part sweeps
the annulus between its nearest and farthest material from ``C``; where every pin's disc
and every other part lies wholly inside the nearest distance or beyond the farthest, the
part turns all the way round. Centres tried: each hole's pole of inaccessibility (the
centre of its largest inscribed circle) and the centre of the part's smallest enclosing
circle. A round part (held up to its turn by design) is not asked.
"""

from __future__ import annotations

import math

import shapely
from shapely.geometry import Point
from shapely.geometry import Polygon as ShapelyPolygon
from shapely.ops import polylabel

__all__ = ["free_turns"]

#: Numerical, mm: a pin or part this close to the swept annulus counts as touching it
#: (round-off of placed coordinates; far below a clearance).
_TOUCH_MM = 1e-6


def free_turns(parts: dict[str, ShapelyPolygon], pins: list[tuple[tuple[float, float], float]],
               *, skip: set[str]) -> dict[str, str]:
    """``{id: why}`` for the parts of ``parts`` (placed, holes included, mm) that turn a
    full circle about some centre without meeting a pin (``pins``: centre and radius, mm)
    or another part; the ids in ``skip`` (round parts) are not asked."""
    out = {}
    for pid, shape in parts.items():
        if pid in skip:
            continue
        others = [p for k, p in parts.items() if k != pid]
        for centre in _centres(shape):
            if _turns_about(shape, centre, pins, others):
                out[pid] = (f"turns a full circle about ({centre[0]:.3g}, {centre[1]:.3g}) mm "
                            "between its pins (the first-order test misses it): pins further "
                            "from its centre are needed")
                break
    return out


def _centres(shape: ShapelyPolygon) -> list[tuple[float, float]]:
    """Where a free turn is looked for: each hole's inscribed centre, the enclosing one."""
    out = [polylabel(ShapelyPolygon(ring), tolerance=1e-3).coords[0]
           for ring in shape.interiors]
    circle = shapely.minimum_bounding_circle(shape)
    out.append(circle.centroid.coords[0])
    return out


def _turns_about(shape: ShapelyPolygon, centre: tuple[float, float],
                 pins: list[tuple[tuple[float, float], float]],
                 others: list[ShapelyPolygon]) -> bool:
    """Whether ``shape`` turns all the way round ``centre`` clear of ``pins`` and
    ``others`` (the module docstring's annulus test)."""
    c = Point(centre)
    near = shape.distance(c)  # 0 where the centre is in the material
    far = max(math.dist(centre, v) for v in shape.exterior.coords)
    for (x, y), r in pins:
        d = math.hypot(x - centre[0], y - centre[1])
        if not (d - r >= far - _TOUCH_MM or d + r <= near + _TOUCH_MM):
            return False
    for other in others:
        reach = max(math.dist(centre, v) for v in other.exterior.coords)
        if not (other.distance(c) >= far - _TOUCH_MM or reach <= near + _TOUCH_MM):
            return False
    return True
