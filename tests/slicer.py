"""Slicing checks shared by the plate tests: a mesh's section at a height, and the real
slicer (PrusaSlicer headless, cad-notes.md) with what its G-code says, read back rather
than trusted from its exit code."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest
import shapely
import trimesh

PROFILE = Path(__file__).parent / "data" / "fdm-0.4mm.ini"

#: Skips a test where PrusaSlicer is not installed (.ci/run installs it).
needs_slicer = pytest.mark.skipif(shutil.which("prusa-slicer") is None,
                                  reason="prusa-slicer is not installed (.ci/run installs it)")


def as_trimesh(mesh) -> trimesh.Trimesh:
    """Any mesh with ``vertices`` and ``faces`` as trimesh's, to be checked by trimesh rather
    than by the code under test."""
    return trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)


def section(mesh, z: float) -> shapely.Geometry:
    """The material at height ``z`` of ``mesh`` (cut by trimesh) as a shapely region
    (loops even-odd)."""
    cut = as_trimesh(mesh).section(plane_origin=[0, 0, z], plane_normal=[0, 0, 1])
    region = shapely.Polygon()
    for loop in cut.discrete:
        region = region.symmetric_difference(shapely.Polygon(loop[:, :2]).buffer(0))
    return region


def info(stl: Path) -> str:
    """``prusa-slicer --info`` of ``stl`` (manifold, number of parts)."""
    run = subprocess.run(["prusa-slicer", "--info", str(stl)], capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0, run.stderr[-500:]
    return run.stdout


def gcode(stl: Path, work: Path) -> str:
    """The G-code of ``stl`` sliced with the test profile (0.2 mm layers, 0.4 mm nozzle)."""
    out = work / f"{stl.stem}.gcode"
    run = subprocess.run(["prusa-slicer", "--loglevel", "1", "--datadir", str(work / "dd"),
                          "--load", str(PROFILE), "--export-gcode", str(stl),
                          "--output", str(out)], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-500:]
    return out.read_text()


def extrusion_by_layer(text: str) -> dict[float, int]:
    """Extruding moves per layer height of a PrusaSlicer G-code file."""
    layers: dict[float, int] = {}
    z = 0.0
    for line in text.splitlines():
        if line.startswith(("G1", "G0")):
            words = dict((w[0], w[1:]) for w in line.split()[1:] if w[0] in "XYZE")
            if "Z" in words:
                z = round(float(words["Z"]), 3)
            if "E" in words and "X" in words and float(words["E"]) > 0:
                layers[z] = layers.get(z, 0) + 1
    return layers
