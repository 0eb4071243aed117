"""Read 3D meshes (STL, 3MF, OBJ, PLY; STEP through the ``step`` extra) as flat parts.

Contract
--------
Every body of the file is one part (of a 3MF, every body its build makes of objects of type
``model``: support structures and ``other`` objects are none, :mod:`.threemf`). A body is a
connected shell with the voids it encloses: a closed shell inside another and wound the
other way (a hollow solid's void faces point into the void: negative volume inside positive)
is a void of the innermost shell around it, kept in ``solid`` and unseen from above; a shell
in a void, a shell beside another or one wound the same way is a body of its own. Closed
bodies of one mesh whose solids overlap are one part, their union, as a slicer prints them
(Tinkercad and SketchUp export a part built of overlapping shapes so); bodies that only
touch stay apart. A part is laid on its largest resting face: coplanar faces are grouped by
plane, and of the planes that support the convex hull where the part rests steadily (its
centre of mass over the support, a tilt of :data:`TIP_ANGLE` short of toppling it) the one
touched by the largest mesh area wins, ties (a ring's flat sides, touched along a circle
only) going to the plane the file rests on; a part steady on no plane (a ball, a finely
faceted rod) rolls to where its centre of mass is lowest. ``up='x'|'y'|'z'`` instead turns
that axis of the file upwards. The part is then moved so that it rests on z = 0.

Its outline is the silhouette seen from above, the union of the projected triangles, so a
through-hole is a hole of the outline and a blind hole is not. Gaps narrower than the chord
error (round-off between triangles) are closed and the rings simplified so that the outline
stays within the chord error of the silhouette. Coordinates are mm (3MF units converted; STL,
OBJ and PLY carry none and are taken as mm), the exterior counter-clockwise and holes
clockwise, as :mod:`sgmo.inputs.outline` states. ``height`` is the z extent and ``solid`` the
healed triangles in the outline's frame.

``smooth[k]`` marks outline edges that are chords of a curve. Rule: the outline turns by less
than :data:`SOFT_TURN` at both ends of the edge, and the edge is at most
:data:`CHORD_LENGTH_RATIO` times as long as its shorter neighbour (a tessellated curve is a
run of similar short chords; a straight edge tangent to a fillet is far longer than the
fillet's chords). ``circle`` is set when the exterior is a uniformly sampled circle within the
chord error (:func:`fit_circle`).

Messy files are healed as a CAD program would (vertices merged, degenerate and duplicate
faces dropped, winding made consistent, small holes filled); each repair is one phrase of
``ReadResult.healed``. An open mesh is read through its silhouette.

Raises
------
InputError
    One line: unsupported extension, unreadable or empty file, a NaN coordinate, a part with
    no volume or no area seen from above, a bad option, or STEP without the extra.
"""

from __future__ import annotations

import itertools
import math
import struct
from collections.abc import Iterable
from pathlib import Path

import networkx as nx
import numpy as np
import shapely
import trimesh
from manifold3d import Error, Manifold, ManifoldError, Mesh, OpType
from shapely.geometry import MultiPolygon
from shapely.geometry import Polygon as ShapelyPolygon
from shapely.geometry.polygon import orient

from ..errors import InputError
from ..geometry import atan2, cross2, dot2, matvec
from ..objectset import unit_mm
from .outline import Outline, ReadResult
from .threemf import READ_ERRORS, parts_package

__all__ = [
    "CHORD_LENGTH_RATIO",
    "MESH_SUFFIXES",
    "MIN_CIRCLE_VERTICES",
    "REL_ROUNDOFF",
    "SOFT_TURN",
    "TIP_ANGLE",
    "fit_circle",
    "read_mesh",
]

#: File name endings read here; STEP needs the optional extra.
MESH_SUFFIXES = (".stl", ".3mf", ".obj", ".ply", ".step", ".stp")

#: Formats that store shared vertices: duplicates there are a defect worth reporting. STL
#: (a triangle soup) and a STEP tessellation (one patch per face) always repeat vertices;
#: an OBJ's are counted in the file (:func:`_obj_lines`), as trimesh makes one vertex
#: of each texture coordinate and normal a ``v`` is used with.
_INDEXED_SUFFIXES = (".3mf", ".ply")

#: Round-off relative to the part size. STL and 3MF store float32 (2**-24 ~ 6e-8 relative);
#: 1e-6 also covers our rotation, and stays far below any designed feature (1 µm on 1 m).
#: Numerical only: the physical tolerance is the caller's chord error.
REL_ROUNDOFF = 1e-6

#: Hull triangles whose normals differ by less than this angle (rad) lie in one plane. qhull
#: splits a flat face into triangles whose normals differ by round-off (~1e-6 rad for thin
#: float32 triangles); a designed draft angle is above 0.1 degree (1.7e-3 rad).
_PLANE_ANGLE = 1e-4

#: A part rests on a plane only where a tilt of this angle (rad, 5 degrees) does not topple
#: it: its centre of mass projects that far inside the support, at its height. Physical, not
#: numerical: a table or a print bed is not level to better, nor is a part set down more
#: gently. A ring of 64 flat facets round its tube stands on one (1.4 degrees for a 48 mm
#: ring of 8 mm tube) and lies on its side; a box stands on its smallest face (a 100 x 10 x
#: 10 mm bar: 5.7 degrees).
TIP_ANGLE = math.radians(5.0)

#: A point is inside a closed shell that winds around it more often than this (the winding
#: number is 0 outside and +-1 inside; round-off moves it by far less).
_INSIDE = 0.5

#: The outline turning less than this (rad) at a vertex is no designed corner. 30 degrees is
#: the usual CAD "auto smooth" angle: a 12-gon turns by 30 degrees, a tessellated curve less.
SOFT_TURN = math.radians(30.0)

#: A chord of a curve is at most this many times as long as its shorter neighbour.
CHORD_LENGTH_RATIO = 2.0

#: Fewer exterior vertices than this are a polygon, not a circle (a 24-gon sampled to 0.01 mm
#: has a radius under 1.2 mm).
MIN_CIRCLE_VERTICES = 24

#: The edges of a sampled circle subtend 2 pi / n each, within this fraction (a flat or a
#: notch on a round part spans far more than one sample).
_CIRCLE_SPACING_SPREAD = 0.5

#: Closed bodies overlap when the solid they share is more than this fraction of the smaller
#: one: far above the round-off of bodies that touch face to face (float32 coordinates),
#: far below any designed overlap.
_OVERLAP_REL = 1e-6

#: The part's axis that ``up`` turns to +z, as a rotation of the file's frame.
_UP_ROTATIONS = {
    "z": np.eye(3),
    "x": np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]),
    "y": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),
}

#: What the mesh libraries raise on a malformed file (trimesh lets its parsers' errors out).
_READ_ERRORS = (*READ_ERRORS, struct.error)


def read_mesh(path: Path, *, up: str | None = None, chord_error: float = 0.01,
              units: str = "mm") -> ReadResult:
    """Read every body of a mesh or STEP file as a part lying flat.

    Parameters
    ----------
    path : Path
        ``.stl``, ``.3mf``, ``.obj``, ``.ply``, or ``.step`` / ``.stp`` (with the extra).
    up : {'x', 'y', 'z'} or None
        The file's axis that points up; ``None`` lays each part on its largest resting face.
    chord_error : float, mm
        Largest distance from the outline to the silhouette, and the STEP tessellation error.
    units : {'mm', 'cm', 'in'}
        The unit of a file that states none (STL, OBJ, PLY; a 3MF and STEP state theirs).

    Returns
    -------
    ReadResult
        One :class:`Outline` per body, in file order, and the repairs made.
    """
    path = Path(path)
    source = str(path)
    suffix = path.suffix.lower()
    if suffix not in MESH_SUFFIXES:
        raise InputError(f"unsupported extension {path.suffix!r} (use one of "
                         f"{', '.join(MESH_SUFFIXES)})", source=source)
    unit_mm(units, source=source)
    if up is not None and up not in _UP_ROTATIONS:
        raise InputError(f"up must be one of x, y, z, not {up!r}", source=source)
    if not (chord_error > 0 and math.isfinite(chord_error)):
        raise InputError(f"chord error must be a positive length, not {chord_error!r}",
                         source=source)

    healed: list[str] = []
    if suffix in (".step", ".stp"):
        from .step import tessellate_step  # imports OpenCASCADE only when STEP is read

        geometries, stated = tessellate_step(path, chord_error=chord_error), True
    else:
        geometries, stated = _load_meshes(path, units=units, healed=healed)
    if not stated and units != "mm":
        healed.insert(0, f"no units in the file: read as {units}")
    outlines: list[Outline] = []
    flat_bodies = 0
    for name, mesh in geometries:
        bodies = _fused(_heal(mesh, report_merges=suffix in _INDEXED_SUFFIXES,
                              healed=healed), healed=healed)
        for k, body in enumerate(bodies):
            if _is_flat(body):
                flat_bodies += 1
                continue
            body_name = f"{name}-{k + 1}" if name and len(bodies) > 1 else name
            outlines.append(_outline(body, name=body_name, up=up, chord_error=chord_error,
                                     healed=healed, source=source))
    if not outlines:
        raise InputError("has no volume (every body is flat)", source=source)
    if flat_bodies:
        healed.append(f"dropped {flat_bodies} flat bod{'y' if flat_bodies == 1 else 'ies'} "
                      "with no volume")
    return ReadResult(outlines=tuple(outlines), healed=tuple(healed), unitless=not stated)


def _load_meshes(path: Path, *, units: str, healed: list[str]
                 ) -> tuple[list[tuple[str | None, trimesh.Trimesh]], bool]:
    """Every triangle mesh of the file placed in the file's frame, mm, unprocessed, and
    whether the file states its unit (else it is ``units``); a 3MF's objects that are no
    part (:mod:`.threemf`) are left out, and ``healed`` says so."""
    source = str(path)
    suffix = path.suffix.lower()
    package, left_out = parts_package(path) if suffix == ".3mf" else (None, {})
    healed.extend(f"left out {count} object{'s' * (count > 1)} of 3MF type {kind!r} (no "
                  "part)" for kind, count in sorted(left_out.items()))
    try:
        # an OBJ's `o` objects are parts of their own (trimesh merges them by material),
        # each whole whatever its materials (trimesh splits it by them: a box with red
        # sides was "Plate_red" and a flat "Plate_grey", or raised)
        options = ({"split_objects": True, "group_material": False}
                   if suffix == ".obj" else {})
        if package is not None:  # a file object: trimesh needs its type
            options["file_type"] = "3mf"
        scene = trimesh.load(path if package is None else package, force="scene",
                             process=False, **options)
        # 3MF states its unit; STL, OBJ and PLY state none and are read in ``units``
        scale = unit_mm(units, source=source) if scene.units is None else \
            trimesh.units.unit_conversion(scene.units, "mm")
    except _READ_ERRORS as exc:
        detail = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        kind = suffix.lstrip(".").upper()
        raise InputError(f"is not a readable {kind} file ({detail})", source=source) from exc
    meshes = []
    for node in scene.graph.nodes_geometry:
        transform, key = scene.graph[node]
        geometry = scene.geometry[key]
        if not isinstance(geometry, trimesh.Trimesh) or len(geometry.faces) == 0:
            continue  # points and lines of an OBJ are no part
        mesh = geometry.copy()
        mesh.apply_transform(transform)
        mesh.apply_scale(scale)
        if not np.all(np.isfinite(mesh.vertices)):
            raise InputError("has a NaN or infinite coordinate", source=source)
        # trimesh names a single nameless mesh after the file: that is no name the file gives
        meshes.append((None if key == path.name else str(key), mesh))
    if path.suffix.lower() == ".obj":
        names, repeated = _obj_lines(path)
        meshes = _in_file_order(names, meshes)
        if repeated:
            healed.append(f"merged {repeated} duplicate vertices")
    if path.suffix.lower() == ".stl":
        meshes = _stl_names(path, meshes)
    if not meshes:
        raise InputError(_why_no_triangles(path), source=source)
    return meshes, scene.units is not None


def _stl_names(path: Path, meshes: list[tuple[str | None, trimesh.Trimesh]]
               ) -> list[tuple[str | None, trimesh.Trimesh]]:
    """An ASCII STL's ``solid NAME`` names a part only where the file holds several solids:
    one solid's name is the exporter's ("OpenSCAD_Model", "Exported from Blender"), and
    two files of it clashed as "duplicate id"; the part takes the file's stem. A name
    trimesh makes up for a nameless solid ("geometry_1") is no name either."""
    if len(meshes) == 1:
        return [(None, meshes[0][1])]
    data = path.read_bytes()
    return [(name if name and f"solid {name}".encode() in data else None, mesh)
            for name, mesh in meshes]


def _obj_lines(path: Path) -> tuple[list[str], int]:
    """An OBJ's ``o`` names in file order, and how many of its ``v`` lines repeat an
    earlier one's point, from one read of the file. The count is the file's own: a
    Blender export with texture coordinates and normals has none, though trimesh's mesh
    of it repeats each corner of a box three times ("merged 28 duplicate vertices" of a
    clean file)."""
    names, points = [], []
    with open(path, encoding="utf-8", errors="replace") as text:
        for line in text:
            if line.startswith("o "):
                names.append(line[2:].strip())
            elif line.startswith("v "):
                try:
                    points.append(tuple(float(v) for v in line.split()[1:4]))
                except ValueError:
                    continue  # trimesh reads or refuses the line; it is no duplicate
    return names, len(points) - len(set(points))


def _in_file_order(names: list[str], meshes: list[tuple[str | None, trimesh.Trimesh]]
                   ) -> list[tuple[str | None, trimesh.Trimesh]]:
    """An OBJ's objects in the order of their ``o`` lines, ``names`` (trimesh gives them
    last first); meshes no line names keep their order, after the others."""
    first = {name: k for k, name in reversed(list(enumerate(names)))}
    return sorted(meshes, key=lambda named: first.get(named[0], len(names)))


def _why_no_triangles(path: Path) -> str:
    """Why a file gave no triangle; one that may be a binary STL cut short (its header
    counts more triangles than it holds, and trimesh then reads none) says so too."""
    if path.suffix.lower() == ".stl":
        with path.open("rb") as fh:
            head = fh.read(_STL_HEADER)
        size = path.stat().st_size
        count = int.from_bytes(head[80:84], "little") if len(head) == _STL_HEADER else 0
        if count and size < _STL_HEADER + _STL_TRIANGLE * count:
            held = (size - _STL_HEADER) // _STL_TRIANGLE
            return (f"has no triangles: not a mesh file, or a binary STL cut short (its "
                    f"header counts {count} triangles, the file holds {held})")
    return "has no triangles (empty or not a mesh file)"


#: A binary STL's header (80 bytes, then the triangle count) and each triangle's bytes.
_STL_HEADER, _STL_TRIANGLE = 84, 50


def _heal(mesh: trimesh.Trimesh, *, report_merges: bool, healed: list[str]
          ) -> list[trimesh.Trimesh]:
    """Repair ``mesh`` in place as a CAD import would and split it into bodies (:func:`_bodies`):
    an inside-out body is turned over, a void stays wound inward."""
    n_vertices = len(mesh.vertices)
    mesh.merge_vertices(merge_tex=True, merge_norm=True)
    if report_merges and len(mesh.vertices) < n_vertices:
        healed.append(f"merged {n_vertices - len(mesh.vertices)} duplicate vertices")
    # each mask made of the faces the one before left: a file with both kinds had the
    # second mask sized for faces no longer there (IndexError)
    for mask, what in ((trimesh.Trimesh.nondegenerate_faces, "degenerate"),
                       (_unique_mask, "duplicate")):
        keep = mask(mesh)
        if not keep.all():
            healed.append(f"removed {int((~keep).sum())} {what} faces")
            mesh.update_faces(keep)
    mesh.remove_unreferenced_vertices()

    n_faces = len(mesh.faces)
    winding = mesh.faces.copy()
    trimesh.repair.fix_winding(mesh)  # consistent within each shell; turns no shell over
    filled: list[str] = []
    if not mesh.is_watertight:
        watertight = trimesh.repair.fill_holes(mesh)
        if len(mesh.faces) > n_faces:
            filled.append(f"filled holes in the surface with {len(mesh.faces) - n_faces} faces")
        if not watertight:
            filled.append("the surface stays open: outline taken from its silhouette")

    bodies = _bodies(mesh)
    inverted = np.zeros(len(mesh.faces), dtype=bool)
    for faces, inside_out in bodies:
        inverted[faces] = inside_out
    if inverted.any():
        mesh.faces = np.where(inverted[:, None], mesh.faces[:, ::-1], mesh.faces)
    # a void's inward faces are right, so not counted; faces filled in are new, so not either
    flipped = int((winding != mesh.faces[:n_faces]).any(axis=1).sum())
    if flipped:
        healed.append(f"flipped {flipped} inward-facing faces")
    healed.extend(filled)
    if not bodies:
        return []
    return mesh.submesh([faces for faces, _ in bodies], append=False, only_watertight=False)


def _fused(bodies: list[trimesh.Trimesh], *, healed: list[str]) -> list[trimesh.Trimesh]:
    """``bodies`` with each group of closed bodies whose solids overlap (by more than
    :data:`_OVERLAP_REL` of the smaller, pairwise, transitively) replaced by their union
    (manifold3d), in place of its first; open bodies and bodies that only touch are kept
    as they are. Solids are made only for bodies whose boxes overlap another's."""
    boxes = [b.bounds for b in bodies]
    solids: dict[int, Manifold | None] = {}

    def solid(k: int) -> Manifold | None:
        if k not in solids:
            solids[k] = _solid(bodies[k])
        return solids[k]

    overlaps = nx.Graph()
    overlaps.add_nodes_from(range(len(bodies)))
    for i, j in itertools.combinations(range(len(bodies)), 2):
        if np.any(boxes[i][1] <= boxes[j][0]) or np.any(boxes[j][1] <= boxes[i][0]):
            continue  # boxes apart or touching: no shared solid
        a, b = solid(i), solid(j)
        if a is not None and b is not None and \
                (a ^ b).volume() > _OVERLAP_REL * min(a.volume(), b.volume()):
            overlaps.add_edge(i, j)
    out = []
    for group in sorted((sorted(g) for g in nx.connected_components(overlaps)),
                        key=lambda g: g[0]):
        if len(group) == 1:
            out.append(bodies[group[0]])
            continue
        union = Manifold.batch_boolean([solids[k] for k in group], OpType.Add).to_mesh()
        out.append(trimesh.Trimesh(np.asarray(union.vert_properties)[:, :3],
                                   np.asarray(union.tri_verts), process=False))
        healed.append(f"fused {len(group)} overlapping bodies into one part, as a slicer "
                      "prints them")
    return out


def _solid(body: trimesh.Trimesh) -> Manifold | None:
    """``body`` as a manifold3d solid, or ``None`` where it is open or not manifold."""
    if not body.is_watertight:
        return None
    try:
        solid = Manifold(Mesh(vert_properties=np.asarray(body.vertices, dtype=np.float32),
                              tri_verts=np.asarray(body.faces, dtype=np.uint32)))
    except ManifoldError:
        # watertight to trimesh, not to manifold3d: a flat patch closed by fill_holes into
        # a pillow of no volume (it raises rather than set a status)
        return None
    return solid if solid.status() == Error.NoError and solid.volume() > 0 else None


def _bodies(mesh: trimesh.Trimesh) -> list[tuple[np.ndarray, bool]]:
    """The face indices of each body, in file order, and whether the body is inside out.

    The shells are the connected components of consistently wound faces. A closed shell is a
    void of the innermost closed shell enclosing it (:func:`_winding_number` of one of its
    vertices) when that shell is no void itself and their volumes have opposite signs; every
    other shell is a body. A body whose closed outer shell has negative volume is inside out,
    its voids with it (they then have positive volume).
    """
    shells = trimesh.graph.connected_components(mesh.face_adjacency,
                                                nodes=np.arange(len(mesh.faces)), min_len=1)
    triangles = [mesh.triangles[faces] for faces in shells]
    face_edges = mesh.edges.reshape((-1, 6))
    closed = [all(trimesh.graph.is_watertight(face_edges[faces].reshape((-1, 2))))
              for faces in shells]
    volume = [float(_triple(*t.transpose(1, 0, 2)).sum()) / 6.0 for t in triangles]
    low = [t.min(axis=(0, 1)) for t in triangles]
    high = [t.max(axis=(0, 1)) for t in triangles]
    # only a shell whose bounding box holds another's can enclose it: no winding number else
    enclosers = [[j for j in range(len(shells)) if j != i and closed[i] and closed[j]
                  and np.all(low[j] <= low[i]) and np.all(high[i] <= high[j])
                  and abs(_winding_number(triangles[j], triangles[i][0, 0])) > _INSIDE]
                 for i in range(len(shells))]
    outer = list(range(len(shells)))  # the outer shell of each shell's body
    for i in sorted(range(len(shells)), key=lambda i: len(enclosers[i])):  # outside in
        if enclosers[i]:
            around = min(enclosers[i], key=lambda j: abs(volume[j]))
            if outer[around] == around and volume[i] * volume[around] < 0:
                outer[i] = around
    return [(np.sort(np.concatenate([shells[j] for j in range(len(shells)) if outer[j] == i])),
             closed[i] and volume[i] < 0) for i in range(len(shells)) if outer[i] == i]


def _triple(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """``a . (b x c)`` of ``(n, 3)`` rows, elementwise (:mod:`sgmo.geometry`)."""
    return (a[:, 0] * (b[:, 1] * c[:, 2] - b[:, 2] * c[:, 1])
            + a[:, 1] * (b[:, 2] * c[:, 0] - b[:, 0] * c[:, 2])
            + a[:, 2] * (b[:, 0] * c[:, 1] - b[:, 1] * c[:, 0]))


def _winding_number(triangles: np.ndarray, point: np.ndarray) -> float:
    """How often the closed surface of ``(n, 3, 3)`` ``triangles`` winds around ``point``.

    The triangles' solid angles seen from the point (Van Oosterom and Strackee) over 4 pi:
    1 inside a shell with outward normals, -1 inside one wound inward, 0 outside.
    """
    a, b, c = (triangles[:, k] - point for k in range(3))
    la, lb, lc = (np.sqrt((v * v).sum(axis=1)) for v in (a, b, c))
    den = (la * lb * lc + (a * b).sum(axis=1) * lc + (a * c).sum(axis=1) * lb
           + (b * c).sum(axis=1) * la)
    return float(2.0 * atan2(_triple(a, b, c), den).sum() / (4.0 * math.pi))


def _unique_mask(mesh: trimesh.Trimesh) -> np.ndarray:
    """``True`` for the first of each set of faces on the same three vertices."""
    keep = np.zeros(len(mesh.faces), dtype=bool)
    keep[mesh.unique_faces()] = True
    return keep


def _is_flat(body: trimesh.Trimesh) -> bool:
    """The body lies in one plane (no volume): its thinnest principal extent is round-off."""
    centred = body.vertices - body.vertices.mean(axis=0)
    axes = np.linalg.svd(centred, full_matrices=False)[2]
    extents = np.ptp(centred @ axes.T, axis=0)
    return bool(extents[-1] <= REL_ROUNDOFF * extents[0])


def _outline(body: trimesh.Trimesh, *, name: str | None, up: str | None, chord_error: float,
             healed: list[str], source: str) -> Outline:
    """Lay one body flat and take its outline from above."""
    size = math.hypot(*np.ptp(body.vertices, axis=0))
    rotation = _UP_ROTATIONS[up] if up else _lay_flat_rotation(body, size=size,
                                                               flat=chord_error)
    # rotation @ each vertex, summed elementwise (not BLAS's kernel: sgmo.geometry)
    vertices = (np.asarray(body.vertices)[:, None, :] * rotation).sum(axis=-1)
    vertices[:, 2] -= vertices[:, 2].min()
    height = float(vertices[:, 2].max())

    polygon = _silhouette(vertices, body.faces, closed=body.is_watertight,
                          chord_error=chord_error, size=size, healed=healed, source=source)
    exterior = np.asarray(polygon.exterior.coords)[:-1]
    holes = tuple(np.asarray(ring.coords)[:-1] for ring in polygon.interiors)
    circle = fit_circle(exterior, chord_error=chord_error)
    smooth = np.ones(len(exterior), dtype=bool) if circle else _smooth_edges(exterior)
    return Outline(name=name, exterior=exterior, holes=holes, smooth=smooth, circle=circle,
                   height=height, solid=(vertices, np.asarray(body.faces, dtype=np.int64)))


def _lay_flat_rotation(body: trimesh.Trimesh, *, size: float, flat: float) -> np.ndarray:
    """The rotation that turns the body's largest resting face down onto z = 0.

    Candidate planes are the convex hull's faces grouped by normal (a part can only rest on a
    supporting plane) on which it rests steadily (:data:`TIP_ANGLE`; where it rests steadily
    on none, the plane under which its centre of mass is lowest). A plane scores the area
    of the mesh faces lying in it, within ``flat`` mm (the chord error: a scan's or an
    export's face is flat to that, not to float32; at round-off, 1e-4 mm of noise on a
    plate's top let its 8 mm side win and the plan held a part that does not exist), ties
    going to the plane the file already rests on. A hull plane holds at most its own area
    of mesh faces, so planes are scored from the largest hull area down until none can win.
    """
    hull = body.convex_hull
    on_plane_tol = max(REL_ROUNDOFF * size, flat)
    normals, areas, labels = _hull_planes(hull)
    # an open mesh encloses no mass of its own: its hull's stands in for it
    centre = np.asarray(body.center_mass if body.is_volume else hull.center_mass)
    order = np.argsort(-areas)
    planes = [(normals[i], float(areas[i])) for i in order]
    # the exact test only where the bound lets a plane pass (a ball's 10000 facets: none)
    bound, height = _tip_bound(hull, normals, labels, centre)
    steady = (plane for plane, i in zip(planes, order, strict=True)
              if bound[i] >= TIP_ANGLE
              and _tip_angle(hull, plane[0], centre, tol=on_plane_tol) >= TIP_ANGLE)
    normal = _most_touched(body, steady, tol=on_plane_tol)
    if normal is None:
        # nothing rests steadily: it rolls to where its centre of mass is lowest (a ball
        # anywhere, a rod of 128 facets round it onto its side, not its 2 degree end);
        # heights within round-off tie, and go to the larger plane
        low = height[order] <= height.min() + on_plane_tol
        normal = planes[int(np.argmax(low))][0]
    return trimesh.geometry.align_vectors(normal, [0.0, 0.0, -1.0])[:3, :3]


def _most_touched(body: trimesh.Trimesh, planes: Iterable[tuple[np.ndarray, float]], *,
                  tol: float) -> np.ndarray | None:
    """The outward normal of the plane (of ``planes``, largest hull area first) that the
    most mesh area lies in, within ``tol`` mm; ``None`` where there are no planes."""
    vertices, faces = body.vertices, body.faces
    face_areas = body.area_faces
    best_contact, best_normal = -1.0, None
    for normal, hull_area in planes:
        if hull_area < best_contact * (1.0 - REL_ROUNDOFF):
            break
        heights = matvec(vertices, normal)
        on_plane = heights >= heights.max() - tol
        contact = float(face_areas[on_plane[faces].all(axis=1)].sum())
        # areas within round-off are a tie, which goes to the plane most like the file's bottom
        tie = abs(contact - best_contact) <= REL_ROUNDOFF * max(contact, best_contact)
        if (normal[2] < best_normal[2]) if tie else contact > best_contact:
            best_contact, best_normal = contact, normal
    return best_normal


def _tip_angle(hull: trimesh.Trimesh, normal: np.ndarray, centre: np.ndarray, *,
               tol: float) -> float:
    """The tilt (rad) that topples a part resting on the hull's plane of outward ``normal``
    with its centre of mass at ``centre``: atan of how far inside the support polygon (the
    hull's vertices within ``tol`` of the plane) the centre projects, over its height;
    negative where it projects outside."""
    heights = matvec(hull.vertices, normal)
    top = heights.max()
    u = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= math.hypot(*u)
    w = np.cross(normal, u)
    support = hull.vertices[heights >= top - tol]
    polygon = shapely.MultiPoint(np.column_stack([matvec(support, u), matvec(support, w)]))
    polygon = polygon.convex_hull
    if not isinstance(polygon, ShapelyPolygon):
        return -math.pi / 2  # an edge or a point: no support
    over = shapely.Point(float(matvec(centre, u)), float(matvec(centre, w)))
    inside = polygon.exterior.distance(over)
    return math.atan2(inside if polygon.contains(over) else -inside,
                      top - float(matvec(centre, normal)))


def _hull_planes(hull: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The hull's face planes: their outward unit normals ``(k, 3)``, areas ``(k,)`` and
    each hull triangle's plane ``(faces,)``.

    On a convex hull the triangles of one plane are edge-connected, so a plane is a connected
    component of the adjacency graph cut at edges that bend by :data:`_PLANE_ANGLE` or more.
    """
    flat = hull.face_adjacency[hull.face_adjacency_angles < _PLANE_ANGLE]
    labels = trimesh.graph.connected_component_labels(flat, node_count=len(hull.faces))
    areas = np.bincount(labels, weights=hull.area_faces)
    weighted = hull.face_normals * hull.area_faces[:, None]
    sums = np.column_stack([np.bincount(labels, weights=weighted[:, i]) for i in range(3)])
    normals = sums / np.linalg.norm(sums, axis=1, keepdims=True)
    return normals, areas, labels


def _tip_bound(hull: trimesh.Trimesh, normals: np.ndarray, labels: np.ndarray,
               centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each hull plane, an upper bound of :func:`_tip_angle` and the height (mm) of
    ``centre`` above it, from the plane's triangles: where the centre projects into none
    of them, the plane does not support it (-pi / 2); elsewhere its support reaches no
    farther than its farthest vertex."""
    corners = hull.vertices[hull.faces] - centre  # (faces, 3, 3)
    n = normals[labels]
    along = (corners * n[:, None, :]).sum(axis=-1)
    across = np.sqrt(np.maximum((corners * corners).sum(axis=-1) - along * along, 0.0))
    # the centre's projection is inside a triangle where it is on the inner side of each
    # edge: (b - a) x (p - a) . n >= 0 for p = 0 moved onto the plane, i.e. for 0 itself
    # (moving along n changes no such product); round-off lets it sit on an edge
    edges = np.roll(corners, -1, axis=1) - corners
    turns = (np.cross(edges, -corners) * n[:, None, :]).sum(axis=-1)
    scale = (edges * edges).sum(axis=-1).max(axis=1)
    inside = (turns >= -REL_ROUNDOFF * scale[:, None]).all(axis=1)
    reach, height = np.full(len(normals), -np.inf), np.zeros(len(normals))
    np.maximum.at(reach, labels, np.where(inside, across.max(axis=1), -np.inf))
    np.maximum.at(height, labels, along.max(axis=1))
    bound = np.where(np.isfinite(reach), np.arctan2(np.maximum(reach, 0.0), height), -np.pi / 2)
    return bound, height


def _silhouette(vertices: np.ndarray, faces: np.ndarray, *, closed: bool, chord_error: float,
                size: float, healed: list[str], source: str) -> ShapelyPolygon:
    """The union of the triangles seen from above, closed, simplified and oriented.

    ``closed``: the faces bound a solid with outward normals, so the upward-facing ones alone
    cover its silhouette (every vertical line through the solid leaves it upwards).
    """
    triangles = vertices[faces][:, :, :2]
    edges = vertices[faces[:, 1:]] - vertices[faces[:, :1]]
    normals = np.cross(edges[:, 0], edges[:, 1])
    # vertical triangles project to zero-area slivers, which only slow the union down
    seen = (normals[:, 2] if closed else np.abs(normals[:, 2])) > (
        REL_ROUNDOFF * np.linalg.norm(normals, axis=1))
    shape = shapely.union_all(shapely.polygons(triangles[seen]))
    # closing by half the chord error fills round-off gaps and slivers between triangles;
    # mitred joins keep the corners sharp
    gap = chord_error / 2
    shape = shape.buffer(gap, join_style="mitre").buffer(-gap, join_style="mitre")
    pieces = list(shape.geoms) if isinstance(shape, MultiPolygon) else [shape]
    pieces = [p for p in pieces if not p.is_empty and p.area > (REL_ROUNDOFF * size) ** 2]
    if not pieces:
        raise InputError("a part has no area seen from above (all faces vertical)",
                         source=source)
    if len(pieces) > 1:
        healed.append(f"kept the largest of {len(pieces)} pieces seen from above that join "
                      "only through vertical faces")
    polygon = max(pieces, key=lambda p: p.area)
    # the closing did at most half the chord error, the simplification does the other half
    polygon = polygon.simplify(chord_error / 2, preserve_topology=True)
    return orient(polygon, 1.0)


def fit_circle(ring: np.ndarray, *, chord_error: float) -> tuple[float, float, float] | None:
    """``(cx, cy, r)`` if ``ring`` is a sampled circle, else ``None``.

    A circle: at least :data:`MIN_CIRCLE_VERTICES` vertices, each within ``chord_error`` of
    the least-squares circle, around it once, with every edge subtending ``2 pi / n`` within
    :data:`_CIRCLE_SPACING_SPREAD`.
    """
    n = len(ring)
    if n < MIN_CIRCLE_VERTICES:
        return None
    x, y = ring[:, 0], ring[:, 1]
    # Kasa fit: x^2 + y^2 = 2 cx x + 2 cy y + c is linear in (cx, cy, c)
    lhs = np.column_stack([2 * x, 2 * y, np.ones(n)])
    (cx, cy, c), *_ = np.linalg.lstsq(lhs, x * x + y * y, rcond=None)
    r = math.sqrt(c + cx * cx + cy * cy)
    if np.abs(np.hypot(x - cx, y - cy) - r).max() > chord_error:
        return None
    angles = np.unwrap(atan2(y - cy, x - cx))
    steps = np.diff(np.append(angles, angles[0] + 2 * np.pi))
    if not np.allclose(steps, 2 * np.pi / n, rtol=_CIRCLE_SPACING_SPREAD, atol=0.0):
        return None
    return float(cx), float(cy), float(r)


def _smooth_edges(ring: np.ndarray) -> np.ndarray:
    """``smooth[k]`` for edge ``k`` of a counter-clockwise ring (rule in the module doc)."""
    edges = np.roll(ring, -1, axis=0) - ring
    lengths = np.linalg.norm(edges, axis=1)
    before = np.roll(edges, 1, axis=0)
    # turn[k]: the direction change at vertex k, from edge k - 1 to edge k
    turn = np.abs(atan2(cross2(before, edges), dot2(before, edges)))
    soft = turn < SOFT_TURN
    shorter_neighbour = np.minimum(np.roll(lengths, 1), np.roll(lengths, -1))
    return soft & np.roll(soft, -1) & (lengths <= CHORD_LENGTH_RATIO * shorter_neighbour)
