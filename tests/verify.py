"""An independent checker of a written plan: rebuilt from plan.json alone.

Nothing here imports ``sgmo``: the wrench rows, the whole-set test and the geometry checks
are written again from ``/work/shared/design/grasp-math.md`` with numpy, scipy, shapely and
highspy (the HiGHS that scipy's ``linprog`` runs, called directly where one LP is solved
again for many objectives), so a planner bug is not hidden by the same bug in its own check.

Rows (grasp-math.md, "Contacts, linearised"): bodies are the placed ``objects`` (mm), each
with its area centroid as reference point; ``L = quality.torque_length_mm``;
``W(p, n; i) = [n_x, n_y, (p - c_i) x n / L]``. A contact gives ``+W(p, n; b) - W(p, n; a)``
per (point, normal); a finger ``+W(point, normal; object)``, and a notch pin its second
contact as well; a pin may stand in a part's hole (``hole``: the edge is of that ring), its
normal pointing into the material. The set is immobilised iff ``rank(A) = 3N`` (SVD,
relative threshold 1e-9) and the Stiemke LP (maximise ``s``: ``A^T lam = 0``,
``sum lam = 1``, ``lam >= s``) has ``s > 1e-7``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import highspy
import numpy as np
import shapely
from scipy.optimize import linprog
from shapely.geometry import LinearRing, Point
from shapely.geometry import Polygon as ShapelyPolygon

__all__ = ["UNITS_MM", "Verdict", "immobility", "point_play", "turn_rows", "verify_plan",
           "without_timings", "wrench_rows"]

#: A part marked round must have every vertex this close (mm) to one circle.
ROUND_MM = 0.05

#: Relative singular-value threshold of the rank test.
RANK_TOL = 1e-9
#: The Stiemke LP margin above which the set is immobilised.
MARGIN_TOL = 1e-7
#: Two parts overlap when their intersection is thicker than the plan's fit tolerance
#: (``fit_tolerance_mm``: it survives an inward offset of half of it), or larger than a
#: sliver that thick along the smaller perimeter. Outlines within the fit are a fit, not
#: an overlap: real coordinates never meet exactly. Without the field, this fit (mm):
DEFAULT_FIT_MM = 0.01
#: A pin may come this much (mm) closer to a part than the clearance.
PIN_SLACK = 0.01
#: A contact point or finger point lies on its edge to within this (mm): two parts may
#: stand open by the planner's fit tolerance (0.01 mm, ``gaps_mm``), and this is the
#: thickness of overlap allowed below.
ON_EDGE = 0.02
#: Placed outlines match the input to this relative area ...
AREA_REL = 1e-3
#: ... and every placed vertex lies this close (mm) to a transformed input vertex.
VERTEX_MM = 0.02
#: A notch pin's two contacts give the same pin centre to within this (mm).
NOTCH_CENTRE_MM = 1e-3
#: Normals are unit vectors to within this ...
NORMAL_TOL = 1e-6
#: ... and the touched edge's unit inward normal to within this (the vertices in plan.json
#: are rounded to no more than float precision, so this is loose).
NORMAL_MATCH = 1e-3

UNITS_MM = {"mm": 1.0, "cm": 10.0, "in": 25.4}


@dataclass(frozen=True)
class Verdict:
    """What the checker finds in a plan.

    ``immobilized``, ``rank``, ``dof``, ``margin`` and ``rows`` are the whole-set test on
    the rebuilt matrix. ``overlaps`` names pairs of parts that overlap, ``pins_inside_parts``
    pins closer to a part than the clearance allows, ``pose_mismatches`` parts whose pose
    does not map the input outline onto the placed one; ``problems`` holds all of these
    and any other inconsistency (a point off its edge, a normal that is not the edge's).
    """

    immobilized: bool
    rank: int
    dof: int
    margin: float
    rows: int
    overlaps: list[str] = field(default_factory=list)
    pins_inside_parts: list[str] = field(default_factory=list)
    pose_mismatches: list[str] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)

    @property
    def sound(self) -> bool:
        """True when the geometry and bookkeeping of the plan have no problem."""
        return not self.problems


# --- the whole-set test -------------------------------------------------------------------


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _centroid(vertices: np.ndarray) -> np.ndarray:
    c = ShapelyPolygon(vertices).centroid
    return np.array([c.x, c.y])


def wrench_rows(plan: dict) -> np.ndarray:
    """The ``(m, 3N)`` row matrix of the plan's contacts and fingers (module docstring)."""
    objects = plan["objects"]
    index = {o["id"]: i for i, o in enumerate(objects)}
    centroids = np.array([_centroid(np.asarray(o["vertices"], float)) for o in objects])
    length = float(plan["quality"]["torque_length_mm"])
    n_cols = 3 * len(objects)

    def w(p, n, body: str) -> tuple[int, np.ndarray]:
        i = index[body]
        p, n = np.asarray(p, float), np.asarray(n, float)
        return i, np.array([n[0], n[1], float(_cross(p - centroids[i], n)) / length])

    rows = []
    for c in plan["contacts"]:
        for p, n in zip(c["points"], c["normals"], strict=True):
            row = np.zeros(n_cols)
            ib, wb = w(p, n, c["b"])
            ia, wa = w(p, n, c["a"])
            row[3 * ib:3 * ib + 3] += wb
            row[3 * ia:3 * ia + 3] -= wa
            rows.append(row)
    for f in plan["fingers"]:
        for touch in [f] + ([f["notch"]] if f.get("notch") else []):
            row = np.zeros(n_cols)
            i, wi = w(touch["point"], touch["normal"], touch["object"])
            row[3 * i:3 * i + 3] = wi
            rows.append(row)
    return np.vstack(rows) if rows else np.zeros((0, n_cols))


def turn_rows(plan: dict) -> np.ndarray:
    """A round part (``held_up_to: "rotation"``) is held up to its rotation, which moves
    none of its material: checked here only if its outline and each of its holes is a
    circle about the outline's centroid (every vertex within 0.05 mm of one), then the
    rotation is stopped both ways (rows +e_w, -e_w), so that the whole-set test leaves
    it out."""
    objects = plan["objects"]
    rows = []
    for i, o in enumerate(objects):
        if o.get("held_up_to") != "rotation":
            continue
        v = np.asarray(o["vertices"], float)
        centre = _centroid(v)
        if any(np.ptp(np.linalg.norm(np.asarray(ring, float) - centre, axis=1)) > ROUND_MM
               for ring in [v, *(o.get("holes") or [])]):
            continue
        for sign in (1.0, -1.0):
            row = np.zeros(3 * len(objects))
            row[3 * i + 2] = sign
            rows.append(row)
    return np.vstack(rows) if rows else np.zeros((0, 3 * len(objects)))


def point_play(plan: dict, *, directions: int = 36) -> dict[str, float]:
    """How far any hull vertex of each part can move within the play, mm, from plan.json
    alone: contact rows may open by their ``gaps_mm``, finger rows by the clearance
    (grasp-math.md, "Play under clearance"); for each of ``directions`` directions, one LP
    for each of the two hull vertices with the largest and the least lever about the
    centroid (the farthest vertex is one of them). A lower bound on the truth, within
    ``1 - cos(pi / directions)`` of it (0.4 % with 36)."""
    a, turns = wrench_rows(plan), turn_rows(plan)
    gaps = [g for c in plan["contacts"] for g in (c.get("gaps_mm") or [0.0] * len(c["points"]))]
    lower = np.concatenate([-np.asarray(gaps, float),
                            np.full(len(a) - len(gaps), -float(plan["play"]["clearance_mm"])),
                            np.zeros(len(turns))])
    lp = _PlayLP(np.vstack([a, turns]), lower)
    objects = plan["objects"]
    length = float(plan["quality"]["torque_length_mm"])
    out = {}
    for i, o in enumerate(objects):
        v = np.asarray(o["vertices"], float)
        c = _centroid(v)
        hull = np.asarray(ShapelyPolygon(v).convex_hull.exterior.coords)[:-1]
        best = 0.0
        for angle in np.arange(directions) * 2 * np.pi / directions:
            d = np.array([np.cos(angle), np.sin(angle)])
            # a vertex's motion along d is d . (vx, vy) + w * cross(p - c, d): linear in
            # that lever, so the farthest vertex has the largest or the least of it
            levers = np.array([float(_cross(p - c, d)) for p in hull])
            for lever in {levers.max(), levers.min()}:
                q = np.zeros(lp.n)
                q[3 * i:3 * i + 3] = [d[0], d[1], lever / length]
                best = max(best, lp.largest(q))
        out[o["id"]] = best
    return out


class _PlayLP:
    """``max q . t`` over ``{t : a t >= lower}`` for many ``q``: one HiGHS model whose
    cost alone changes, so each solve starts from the last basis, still feasible (20
    squares' 1440 queries: 0.56 s, against 5.5 s of fresh ``linprog`` solves).
    A solve that ends neither optimal nor unbounded is asked again of ``linprog``'s three
    ways (:func:`_largest`)."""

    def __init__(self, a: np.ndarray, lower: np.ndarray):
        self.a, self.lower, self.n = a, lower, a.shape[1]
        self._h = highspy.Highs()
        self._h.setOptionValue("output_flag", False)
        self._h.setOptionValue("simplex_strategy", 4)  # primal: the basis stays feasible
        inf = highspy.kHighsInf
        self._h.addVars(self.n, np.full(self.n, -inf), np.full(self.n, inf))
        rows, cols = np.nonzero(a)
        starts = np.searchsorted(rows, np.arange(len(a))).astype(np.int32)
        self._h.addRows(len(a), lower.astype(float), np.full(len(a), inf), len(rows), starts,
                        cols.astype(np.int32), a[rows, cols].astype(float))
        self._cols = np.arange(self.n, dtype=np.int32)

    def largest(self, q: np.ndarray) -> float:
        self._h.changeColsCost(self.n, self._cols, -q)
        self._h.run()
        status = self._h.getModelStatus()
        if status == highspy.HighsModelStatus.kOptimal:
            return -float(self._h.getInfo().objective_function_value)
        if status == highspy.HighsModelStatus.kUnbounded:
            return np.inf
        self._h.clearSolver()
        res = _largest(-q, -self.a, -self.lower)
        return np.inf if res.status == 3 else -res.fun


def _largest(c: np.ndarray, a_ub: np.ndarray, b_ub: np.ndarray):
    """``linprog`` solved to optimal or unbounded: HiGHS now and then ends a tiny LP
    "Not Set"; the dual simplex or the interior point then answers it."""
    for method in ("highs", "highs-ds", "highs-ipm"):
        res = linprog(c, A_ub=a_ub, b_ub=b_ub, bounds=[(None, None)] * len(c), method=method)
        if res.status in (0, 3):
            return res
    raise AssertionError(f"the checker's LP failed every way: {res.message}")


def immobility(a: np.ndarray) -> tuple[bool, int, float]:
    """(immobilised, rank, Stiemke margin s*) of rows ``a`` (grasp-math.md, Stiemke).

    The LP: variables ``lam`` (m) and ``s``; maximise ``s`` subject to ``A^T lam = 0``,
    ``sum lam = 1``, ``s - lam_j <= 0``, ``lam >= 0``. Infeasible (no non-negative
    combination of the rows is zero) means not immobilised: margin 0.
    """
    m, n_cols = a.shape
    if m == 0:
        return False, 0, 0.0
    sv = np.linalg.svd(a, compute_uv=False)
    rank = int(np.sum(sv > RANK_TOL * sv.max())) if sv.max() > 0 else 0
    cost = np.zeros(m + 1)
    cost[-1] = -1.0
    a_eq = np.zeros((n_cols + 1, m + 1))
    a_eq[:n_cols, :m] = a.T
    a_eq[n_cols, :m] = 1.0
    b_eq = np.zeros(n_cols + 1)
    b_eq[n_cols] = 1.0
    a_ub = np.hstack([-np.eye(m), np.ones((m, 1))])
    res = linprog(cost, A_ub=a_ub, b_ub=np.zeros(m), A_eq=a_eq, b_eq=b_eq,
                  bounds=[(0, None)] * m + [(None, 1.0)], method="highs")
    margin = float(-res.fun) if res.status == 0 else 0.0
    return rank == n_cols and margin > MARGIN_TOL, rank, margin


# --- geometry -----------------------------------------------------------------------------


def _polygons(plan: dict) -> dict[str, ShapelyPolygon]:
    """The parts' material: outlines with their holes open (a pin may stand in a hole)."""
    return {o["id"]: ShapelyPolygon(o["vertices"], o.get("holes") or None)
            for o in plan["objects"]}


def _overlaps(polys: dict[str, ShapelyPolygon], fit: float) -> list[str]:
    ids = list(polys)
    geoms = [polys[k] for k in ids]
    tree = shapely.STRtree(geoms)
    found = []
    for i, j in tree.query(geoms, predicate="intersects").T:
        if i >= j:
            continue
        a, b = geoms[i], geoms[j]
        inter = a.intersection(b)
        limit = fit * min(a.length, b.length)
        if inter.area >= limit or not inter.buffer(-0.5 * fit).is_empty:
            found.append(f"{ids[i]} and {ids[j]} overlap by {inter.area:.4g} mm^2")
    return found


def _edge(vertices: list, k: int) -> tuple[np.ndarray, np.ndarray]:
    v = np.asarray(vertices, float)
    return v[k % len(v)], v[(k + 1) % len(v)]


def _inward(a: np.ndarray, b: np.ndarray, ccw: bool) -> np.ndarray:
    d = (b - a) / np.linalg.norm(b - a)
    left = np.array([-d[1], d[0]])
    return left if ccw else -left


def _off_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Distance (mm) of ``p`` from segment ``ab``."""
    d = b - a
    t = float(np.clip((p - a) @ d / (d @ d), 0.0, 1.0))
    return float(np.linalg.norm(p - (a + t * d)))


def _touch_problems(plan: dict, polys: dict[str, ShapelyPolygon]) -> list[str]:
    """Each finger contact lies on its edge (of the outline, or of hole ``hole``) with the
    edge's unit normal into the material: a hole's material lies outside its ring."""
    found = []
    objects = {o["id"]: o for o in plan["objects"]}
    for k, f in enumerate(plan["fingers"]):
        for touch in [f] + ([f["notch"]] if f.get("notch") else []):
            obj, hole = touch["object"], touch.get("hole")
            if obj not in objects:
                found.append(f"finger {k} touches unknown part {obj!r}")
                continue
            rings = objects[obj].get("holes") or []
            if hole is not None and not 0 <= hole < len(rings):
                found.append(f"finger {k} touches hole {hole} of {obj}, which has "
                             f"{len(rings)}")
                continue
            ring = objects[obj]["vertices"] if hole is None else rings[hole]
            where = f"edge {touch['edge']}" + ("" if hole is None else f" of hole {hole}")
            a, b = _edge(ring, touch["edge"])
            p, n = np.asarray(touch["point"], float), np.asarray(touch["normal"], float)
            if _off_segment(p, a, b) > ON_EDGE:
                found.append(f"finger {k}: point {p.tolist()} is off {where} of {obj}")
            ccw = LinearRing(ring).is_ccw
            inward = _inward(a, b, ccw if hole is None else not ccw)
            if np.linalg.norm(n - inward) > NORMAL_MATCH:
                found.append(f"finger {k}: normal {n.tolist()} is not the inward normal "
                             f"{inward.round(6).tolist()} of {where} of {obj}")
    return found


def _contact_problems(plan: dict, polys: dict[str, ShapelyPolygon]) -> list[str]:
    """Each contact point lies on both parts' outlines, and each normal is the unit inward
    normal of an edge of ``b`` through the point."""
    found = []
    vertices = {o["id"]: o["vertices"] for o in plan["objects"]}
    for c in plan["contacts"]:
        a, b = c["a"], c["b"]
        if a not in polys or b not in polys:
            found.append(f"contact between unknown parts {a!r}, {b!r}")
            continue
        ccw = polys[b].exterior.is_ccw
        for p, n in zip(c["points"], c["normals"], strict=True):
            q, p, n = Point(p), np.asarray(p, float), np.asarray(n, float)
            far = max(polys[a].exterior.distance(q), polys[b].exterior.distance(q))
            if far > ON_EDGE:
                found.append(f"{c['type']} contact {a}-{b} at {p.tolist()} is {far:.3g} mm "
                             f"off an outline")
            if abs(np.linalg.norm(n) - 1) > NORMAL_TOL:
                found.append(f"{c['type']} contact {a}-{b}: normal {n.tolist()} is not unit")
            edges = [_edge(vertices[b], k) for k in range(len(vertices[b]))]
            normals = [_inward(e1, e2, ccw) for e1, e2 in edges
                       if _off_segment(p, e1, e2) <= ON_EDGE]
            if not any(np.linalg.norm(n - m) <= NORMAL_MATCH for m in normals):
                found.append(f"{c['type']} contact {a}-{b} at {p.tolist()}: normal "
                             f"{n.tolist()} is no inward normal of an edge of {b} there")
    return found


def _pin_problems(plan: dict, polys: dict[str, ShapelyPolygon]) -> tuple[list[str], list[str]]:
    """(pins inside parts, notch pins whose two contacts disagree on the centre)."""
    r = float(plan["finger_radius"])
    c = float(plan["play"]["clearance_mm"])
    inside, notches = [], []
    tree_ids = list(polys)
    tree = shapely.STRtree([polys[k] for k in tree_ids])
    for k, f in enumerate(plan["fingers"]):
        centre = np.asarray(f["point"], float) - (r + c) * np.asarray(f["normal"], float)
        if f.get("notch"):
            other = (np.asarray(f["notch"]["point"], float)
                     - (r + c) * np.asarray(f["notch"]["normal"], float))
            if np.linalg.norm(other - centre) > NOTCH_CENTRE_MM:
                notches.append(f"notch pin {k}: its two contacts put the centre "
                               f"{np.linalg.norm(other - centre):.3g} mm apart")
        disc = Point(centre).buffer(r + c - PIN_SLACK, quad_segs=64)
        for j in tree.query(disc):
            part = polys[tree_ids[j]]
            gap = part.distance(Point(centre)) - r
            if part.contains(Point(centre)) or gap < c - PIN_SLACK:
                inside.append(f"pin {k} at {centre.round(3).tolist()} is {gap:.3f} mm from "
                              f"{tree_ids[j]} (clearance {c:g} mm)")
    return inside, notches


def _pose_problems(plan: dict, input_set: dict) -> list[str]:
    """The poses map the input outlines (converted to mm) onto the placed vertices."""
    scale = UNITS_MM[input_set.get("units", "mm")]
    fit = float(plan.get("fit_tolerance_mm") or DEFAULT_FIT_MM)
    given = {o["id"]: np.asarray(o["vertices"], float) * scale for o in input_set["objects"]}
    placed = {o["id"]: o for o in plan["objects"]}
    found = []
    if sorted(given) != sorted(placed):
        found.append(f"placed parts {sorted(placed)} are not the input's {sorted(given)}")
    for pid in sorted(set(given) & set(placed)):
        pose = placed[pid]["pose"]
        t = math.radians(pose["theta_deg"])
        rot = np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])
        moved = given[pid] @ rot.T + [pose["x"], pose["y"]]
        out = np.asarray(placed[pid]["vertices"], float)
        shape_in = ShapelyPolygon(moved)
        a_in, a_out = shape_in.area, ShapelyPolygon(out).area
        # a vertex within the fit of the line through its neighbours is dropped (round-
        # off): each changes the area by at most half its base times the fit, so a 2 mm^2
        # part may change by more than AREA_REL and stay within the fit all round
        if abs(a_out - a_in) > max(AREA_REL * a_in, 0.5 * fit * shape_in.length):
            found.append(f"{pid}: placed area {a_out:.4f} mm^2, input {a_in:.4f} mm^2")
        gaps = np.linalg.norm(out[:, None, :] - moved[None, :, :], axis=2).min(axis=1)
        if gaps.max() > VERTEX_MM:
            found.append(f"{pid}: placed vertex {int(gaps.argmax())} is {gaps.max():.4f} mm "
                         f"from every posed input vertex")
    return found


# --- the verdict --------------------------------------------------------------------------


def verify_plan(plan: dict, *, input_set: dict | None = None) -> Verdict:
    """Check a plan.json document; ``input_set`` (the input JSON) adds the pose check."""
    polys = _polygons(plan)
    problems = [f"{pid} is not a valid polygon" for pid, p in polys.items() if not p.is_valid]
    held, rank, margin = immobility(a := np.vstack([wrench_rows(plan), turn_rows(plan)]))
    overlaps = _overlaps(polys, float(plan.get("fit_tolerance_mm") or DEFAULT_FIT_MM))
    inside, notches = _pin_problems(plan, polys)
    poses = _pose_problems(plan, input_set) if input_set is not None else []
    problems += [*overlaps, *inside, *notches, *poses, *_touch_problems(plan, polys),
                 *_contact_problems(plan, polys)]
    return Verdict(immobilized=held, rank=rank, dof=3 * len(polys), margin=margin,
                   rows=len(a), overlaps=overlaps, pins_inside_parts=inside,
                   pose_mismatches=poses, problems=problems)


def without_timings(doc):
    """plan.json less its timings: the ``timings`` section and every ``*_s`` field (the
    one part of a plan that may differ between runs)."""
    if isinstance(doc, dict):
        return {k: without_timings(v) for k, v in doc.items()
                if k != "timings" and not k.endswith("_s")}
    if isinstance(doc, list):
        return [without_timings(v) for v in doc]
    return doc
