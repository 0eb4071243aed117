"""Tessellate STEP files through OpenCASCADE, the optional ``step`` extra (``cadquery-ocp``).

The contract is that of :func:`sgmo.inputs.mesh.read_mesh`, which calls
:func:`tessellate_step` and treats the triangles like any mesh file. OpenCASCADE converts the
file's length unit to mm on reading. Faces are tessellated so that no point of the true
surface is farther than the chord error from its triangles.

Raises :class:`sgmo.errors.InputError` when the extra is not installed (the message says
``pip install '.[step]'``), when the file is not readable STEP, and when it holds no faces.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

from ..errors import InputError

__all__ = ["STEP_INSTALL_HINT", "tessellate_step"]

#: What a user without the extra is told to run.
STEP_INSTALL_HINT = "reading STEP needs the optional step extra: pip install '.[step]'"

#: Largest angle (rad) between the normals of neighbouring triangles on a curved face.
#: OpenCASCADE's default; the chord error (the linear deflection) is the binding limit on
#: every radius above chord_error / (1 - cos 0.25), i.e. above 0.3 mm at 0.01 mm.
ANGULAR_DEFLECTION = 0.5


def tessellate_step(path: Path, *, chord_error: float) -> list[tuple[str | None, trimesh.Trimesh]]:
    """Triangulate every solid of a STEP file (every shell when it has no solid).

    Parameters
    ----------
    path : Path
        A ``.step`` / ``.stp`` file.
    chord_error : float, mm
        Largest distance from the true surface to its triangles.

    Returns
    -------
    list of (None, trimesh.Trimesh)
        One unprocessed triangle soup per solid, in mm; STEP solids carry no name we use.
    """
    try:
        from OCP.BRep import BRep_Tool
        from OCP.BRepMesh import BRepMesh_IncrementalMesh
        from OCP.IFSelect import IFSelect_RetDone
        from OCP.STEPControl import STEPControl_Reader
        from OCP.TopAbs import TopAbs_FACE, TopAbs_REVERSED, TopAbs_SHELL, TopAbs_SOLID
        from OCP.TopExp import TopExp_Explorer
        from OCP.TopLoc import TopLoc_Location
        from OCP.TopoDS import TopoDS
    except ImportError as exc:
        raise InputError(STEP_INSTALL_HINT, source=str(path)) from exc

    reader = STEPControl_Reader()
    if reader.ReadFile(str(path)) != IFSelect_RetDone or reader.TransferRoots() == 0:
        raise InputError("is not a readable STEP file", source=str(path))
    shape = reader.OneShape()
    BRepMesh_IncrementalMesh(shape, chord_error, False, ANGULAR_DEFLECTION, True)

    def shapes(of, kind):
        explorer = TopExp_Explorer(of, kind)
        while explorer.More():
            yield explorer.Current()
            explorer.Next()

    # OCP before 7.8 suffixes static methods with _s; OCP 8 dropped it for TopoDS casts
    as_face = getattr(TopoDS, "Face_s", None) or TopoDS.Face

    def triangles(body) -> trimesh.Trimesh:
        vertices, faces, offset = [], [], 0
        for item in shapes(body, TopAbs_FACE):
            face = as_face(item)
            location = TopLoc_Location()
            mesh = BRep_Tool.Triangulation_s(face, location)
            if mesh is None:
                continue
            trsf = location.Transformation()
            nodes = [mesh.Node(i).Transformed(trsf).Coord() for i in range(1, mesh.NbNodes() + 1)]
            tris = np.array([mesh.Triangle(i).Get() for i in range(1, mesh.NbTriangles() + 1)],
                            dtype=np.int64).reshape(-1, 3) - 1
            if face.Orientation() == TopAbs_REVERSED:  # the face's normal opposes its surface's
                tris = tris[:, ::-1]
            vertices.append(np.array(nodes, dtype=float).reshape(-1, 3))
            faces.append(tris + offset)
            offset += len(nodes)
        if not faces:
            return trimesh.Trimesh()
        return trimesh.Trimesh(np.vstack(vertices), np.vstack(faces), process=False)

    bodies = list(shapes(shape, TopAbs_SOLID)) or list(shapes(shape, TopAbs_SHELL))
    meshes = [(None, m) for m in map(triangles, bodies) if len(m.faces)]
    if not meshes:
        raise InputError("has no faces to tessellate", source=str(path))
    return meshes
