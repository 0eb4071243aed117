"""Helpers the CAD tests share: a DXF drawn with ezdxf, and a plan made through the CLI
and checked as every CAD test checks it."""

from __future__ import annotations

import json
from pathlib import Path

import ezdxf
import trimesh

from cli import EXIT_OK, main

from .verify import verify_plan

__all__ = ["plan_files", "write_dxf"]


def write_dxf(path: Path, draw, *, units: int | None = 4, version: str = "R2010") -> Path:
    """``draw(modelspace)`` saved as a DXF of ``version`` at ``path``; ``units`` the
    ``$INSUNITS`` code (4: mm; ``None``: no units header)."""
    doc = ezdxf.new(version)
    if units is not None:
        doc.header["$INSUNITS"] = units
    draw(doc.modelspace())
    doc.saveas(path)
    return path


def plan_files(tmp_path: Path, *sources: str | Path, options: tuple[str, ...] = ()) -> dict:
    """Plan ``sources`` end to end (budget 30, then ``options``); the plan.json, checked
    held, sound and printable (the plate a closed solid)."""
    out = tmp_path / "out"
    code = main([*map(str, sources), "--out", str(out), "--budget", "30", "--quiet",
                 *options])
    plan = json.loads((out / "plan.json").read_text())
    assert code == EXIT_OK, plan["not_held_because"]
    assert plan["held"] and plan["immobilized"]
    verdict = verify_plan(plan)
    assert verdict.immobilized and verdict.sound, verdict.problems
    plate = trimesh.load_mesh(out / "plate.stl")
    assert plate.is_watertight and plate.is_volume and plate.volume > 0
    return plan
