"""A robustness sweep: seeded random object sets that no test was written for, each run
through the whole ``make-gripper`` and its plan.json checked by the independent verifier
(tests/verify.py: overlaps, pins clear of every part, poses, the whole-set test again).

Each set mixes a few of: convex and star polygons, rectangles, L, T and U shapes, thin
bars, gears, slots (round ends of 20 degree chords), discs of 24-96 vertices, washers,
pulleys and flanges (holes) and parts smaller than a pin; turned, moved up to 500 mm,
rounded to 2-6 decimals, some clockwise, some with a repeated vertex, some in inches.
Exit 3 (not held, the part named) is an answer here: slots of coarse chords and parts
smaller than a pin are meant to be unholdable; a verifier problem, exit 1 or a timeout is
a defect.

    python benchmarks/random_sets.py [--seeds 0:20] [--max-play MM]

Four defects were found so (and fixed): two gear teeth crossed 0.04 mm at their corners,
a pin stood in a washer tangent to a star, the verifier itself called a 2 mm^2 part
changed by a vertex dropped within the fit, and a pulley (a 48-gon with an off-centre
hole) was held by pins on its chords' lever arms and turned a full circle (the pulley and
flange kinds came with it).
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).parents[1]
sys.path.insert(0, str(ROOT))  # the verifier lives with the tests, which are not installed

from tests.verify import verify_plan  # noqa: E402

KINDS = ("convex", "star", "rect", "ell", "tee", "u", "disc", "gear", "slot", "thin", "tiny",
         "washer", "pulley", "flange")


def _ring(radii: np.ndarray, angles: np.ndarray) -> np.ndarray:
    return np.column_stack([radii * np.cos(angles), radii * np.sin(angles)])


def _shape(kind: str, s: float, rng: np.random.Generator) -> tuple[np.ndarray, list]:
    """An outline (and holes) of ``kind``, about ``s`` mm across, centred near 0."""
    if kind == "convex":
        n = int(rng.integers(3, 10))
        return _ring(s / 2 * rng.uniform(0.6, 1.0, n), np.sort(rng.uniform(0, 2 * math.pi, n))), []
    if kind == "star":
        n = int(rng.integers(3, 7))
        radii = np.where(np.arange(2 * n) % 2 == 0, s / 2, s / 2 * rng.uniform(0.35, 0.7))
        return _ring(radii, np.linspace(0, 2 * math.pi, 2 * n, endpoint=False)), []
    if kind in ("rect", "thin"):
        w, h = (s, s * rng.uniform(0.2, 1)) if kind == "rect" else (2 * s, rng.uniform(2, 5))
        return np.array([[0, 0], [w, 0], [w, h], [0, h]], float), []
    if kind in ("ell", "tee", "u"):
        w, h, t = s, s * rng.uniform(0.5, 1.2), s * rng.uniform(0.15, 0.35)
        return np.array({"ell": [[0, 0], [w, 0], [w, t], [t, t], [t, h], [0, h]],
                "tee": [[0, h - t], [(w - t) / 2, h - t], [(w - t) / 2, 0], [(w + t) / 2, 0],
                        [(w + t) / 2, h - t], [w, h - t], [w, h], [0, h]],
                "u": [[0, 0], [w, 0], [w, h], [w - t, h], [w - t, t], [t, t], [t, h],
                      [0, h]]}[kind], float), []
    if kind == "disc":
        n = int(rng.integers(24, 97))
        return _ring(np.full(n, s / 2), np.linspace(0, 2 * math.pi, n, endpoint=False)), []
    if kind == "washer":
        outer = _ring(np.full(48, s / 2), np.linspace(0, 2 * math.pi, 48, endpoint=False))
        hole = _ring(np.full(32, s / 4), np.linspace(0, 2 * math.pi, 32, endpoint=False))
        return outer, [hole[::-1]]
    if kind == "pulley":  # a coarse circle turned only by the pin in its off-centre hole
        outer = _ring(np.full(48, s / 2), np.linspace(0, 2 * math.pi, 48, endpoint=False))
        hole = _ring(np.full(32, s / 8), np.linspace(0, 2 * math.pi, 32, endpoint=False))
        return outer, [(hole + np.array([s / 4, 0.0]))[::-1]]
    if kind == "flange":  # a bore and four bolt holes on a pitch circle
        outer = _ring(np.full(64, s / 2), np.linspace(0, 2 * math.pi, 64, endpoint=False))
        bore = _ring(np.full(32, s / 6), np.linspace(0, 2 * math.pi, 32, endpoint=False))
        bolt = _ring(np.full(16, s / 14), np.linspace(0, 2 * math.pi, 16, endpoint=False))
        pitch = _ring(np.full(4, s / 3), np.linspace(0, 2 * math.pi, 4, endpoint=False))
        return outer, [bore[::-1], *[(bolt + c)[::-1] for c in pitch]]
    if kind == "gear":
        teeth, r = int(rng.integers(6, 16)), s / 2
        f = np.array([0, 0.25, 0.3, 0.7, 0.75])
        rad = np.array([r, r, 1.15 * r, 1.15 * r, r])
        angles = (np.arange(teeth)[:, None] + f[None]) * 2 * math.pi / teeth
        return _ring(np.tile(rad, teeth), angles.ravel()), []
    if kind == "slot":
        w, h = s, s * rng.uniform(0.2, 0.5)
        a = np.linspace(-math.pi / 2, math.pi / 2, 10)
        right = np.column_stack([w / 2 + h / 2 * np.cos(a), h / 2 * np.sin(a)])
        return np.vstack([right, -right]), []
    n = int(rng.integers(3, 7))  # tiny: smaller than a pin
    return _ring(rng.uniform(1.5, 4) * rng.uniform(0.6, 1.0, n),
                 np.sort(rng.uniform(0, 2 * math.pi, n))), []


def random_set(seed: int) -> dict:
    """The object-set JSON document of ``seed``: 1-8 parts, a third of them copies."""
    rng = np.random.default_rng(seed)
    n, same, first = int(rng.integers(1, 9)), rng.random() < 0.3, rng.choice(KINDS)
    objects = []
    for i in range(n):
        kind = first if same else rng.choice(KINDS)
        outline, holes = _shape(str(kind), rng.uniform(8, 50), rng)
        t = rng.uniform(0, 2 * math.pi)
        turn = np.array([[math.cos(t), math.sin(t)], [-math.sin(t), math.cos(t)]])
        shift = rng.uniform(-500, 500, 2)
        outline, holes = outline @ turn + shift, [h @ turn + shift for h in holes]
        if rng.random() < 0.3:
            outline = outline[::-1]
        if rng.random() < 0.2:
            outline = np.insert(outline, 1, outline[1], axis=0)
        digits = int(rng.integers(2, 7))
        obj = {"id": f"{kind}-{i}", "vertices": np.round(outline, digits).tolist()}
        if holes:
            obj["holes"] = [np.round(h, 4).tolist() for h in holes]
        objects.append(obj)
    doc = {"name": f"random-sweep-{seed}", "objects": objects}
    if rng.random() < 0.15:
        doc["units"] = "in"
        for obj in objects:
            obj["vertices"] = (np.array(obj["vertices"]) / 25.4).round(5).tolist()
            if "holes" in obj:
                obj["holes"] = [(np.array(h) / 25.4).round(5).tolist() for h in obj["holes"]]
    return doc


def _run(doc: dict, folder: Path, max_play: str) -> tuple[int | str, float, str]:
    path = folder / "set.json"
    path.write_text(json.dumps(doc))
    exe = shutil.which("make-gripper")
    command = [exe] if exe else [sys.executable, str(ROOT / "cli.py")]
    start = time.monotonic()
    try:
        done = subprocess.run([*command, str(path), "--out", str(folder / "out"), "--quiet",
                               "--max-play", max_play], capture_output=True, text=True,
                              timeout=600)
    except subprocess.TimeoutExpired:
        return "timeout", time.monotonic() - start, ""
    return done.returncode, time.monotonic() - start, done.stderr.strip()


def _verdict(doc: dict, code: int | str, err: str, out: Path) -> tuple[str, str]:
    """(pins, what the verifier or the exit code says)."""
    if code not in (0, 3, 4):
        return "-", err.splitlines()[-1][:70] if err else str(code)
    plan = json.loads((out / "plan.json").read_text())
    verdict = verify_plan(plan, input_set=doc)
    problems = list(verdict.problems)
    if verdict.immobilized != plan["immobilized"]:
        problems.append("verifier and plan disagree on held")
    capped = " (time cap)" if plan["search"]["time_capped"] else ""
    return str(len(plan["fingers"])), ("; ".join(problems)[:70] or "sound") + capped


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0:20", help="first:last (last not included)")
    ap.add_argument("--max-play", default="1")
    args = ap.parse_args()
    first, last = (int(v) for v in args.seeds.split(":"))
    print(f"{'seed':>4s} {'parts':>5s} {'kinds':34s} {'exit':>4s} {'pins':>4s} {'s':>6s}  "
          "verifier")
    for seed in range(first, last):
        doc = random_set(seed)
        kinds = ",".join(sorted({o["id"].rsplit("-", 1)[0] for o in doc["objects"]}))
        with tempfile.TemporaryDirectory() as tmp:
            code, seconds, err = _run(doc, Path(tmp), args.max_play)
            pins, said = _verdict(doc, code, err, Path(tmp) / "out")
        print(f"{seed:4d} {len(doc['objects']):5d} {kinds:34s} {code!s:>4s} {pins:>4s} "
              f"{seconds:6.1f}  {said}", flush=True)


if __name__ == "__main__":
    main()
