"""Planner stage timings: whole-set test, fewest fingers (proof), regions, play.

    python benchmarks/planner.py
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from sgmo.arrangement import arrange
from sgmo.evaluation import finger_problem
from sgmo.fingers import minimum_fingers
from sgmo.immobility import check_immobility
from sgmo.objectset import parse_object_set
from sgmo.placing import allowed_interval
from sgmo.planner import PlanOptions, plan_object_set
from sgmo.quality import play
from sgmo.sets import builtin_set

SETS = ["2-triangles", "3-squares", "5-triangles", "6-triangles", "6-squares",
        "three-hexagons", "fig5e-three-isosceles-and-concave", "10-triangles", "10-squares",
        "20-triangles", "20-squares"]


def _timed(fn, repeat: int = 1):
    t = time.perf_counter()
    for _ in range(repeat):
        out = fn()
    return out, (time.perf_counter() - t) / repeat


def main() -> None:
    opts = PlanOptions()
    head = (f"{'set':36s} {'N':>3s} {'fingers':>7s} {'bound':>5s} {'proven':>6s} "
            f"{'arrange ms':>10s} {'test ms':>8s} {'fingers s':>9s} {'regions s':>9s} "
            f"{'play s':>7s}")
    print(head)
    print("-" * len(head))
    for name in SETS:
        s = builtin_set(name)
        parts = [p.polygon for p in s.parts]
        poses, t_arr = _timed(lambda parts=parts, s=s: arrange(parts, s.tol), 3)
        polys = [p.moved(q) for p, q in zip(parts, poses, strict=True)]
        _, problem = finger_problem(polys, s.tol, opts)
        sol, t_fing = _timed(lambda problem=problem: minimum_fingers(
            problem, nodes=opts.proof_nodes, clearance=opts.clearance,
            corner=opts.corner_allowance))
        a = problem.matrix(sol.picks)
        _, t_test = _timed(lambda a=a: check_immobility(a), 20)
        _, t_reg = _timed(lambda problem=problem, sol=sol: [
            allowed_interval(problem, sol.picks, i) for i in range(len(sol.picks))])
        _, t_play = _timed(lambda problem=problem, sol=sol, s=s: play(
            problem.internal, problem.rows(sol.picks), clearance=0.2, length=s.tol.length))
        print(f"{name:36s} {len(parts):3d} {len(sol.picks):7d} {sol.lower_bound:5d} "
              f"{'yes' if sol.proven else 'no':>6s} {1e3 * t_arr:10.1f} {1e3 * t_test:8.2f} "
              f"{t_fing:9.3f} {t_reg:9.3f} {t_play:7.3f}")


def growth() -> None:
    """Plan time (default budget) against the number of parts: the growth from 5 to 20
    parts, against the quadratic that issue #4 allows."""
    print()
    print(f"{'parts':>5s} {'triangles s':>11s} {'squares s':>10s} {'greedy tri ms':>13s} "
          f"{'greedy sq ms':>12s}")
    base = None
    for n in (5, 10, 20):
        row = []
        for stem in ("triangles", "squares"):
            s = builtin_set(f"{n}-{stem}")
            t = time.perf_counter()
            plan_object_set(s)
            row.append(time.perf_counter() - t)
        for stem in ("triangles", "squares"):
            s = builtin_set(f"{n}-{stem}")
            parts = [p.polygon for p in s.parts]
            row.append(_timed(lambda parts=parts, s=s: arrange(parts, s.tol), 3)[1])
        base = base or row
        print(f"{n:5d} {row[0]:11.2f} {row[1]:10.2f} {1e3 * row[2]:13.1f} {1e3 * row[3]:12.1f}")
    print(f"greedy growth 5 -> 20 parts: x{row[2] / base[2]:.1f} (triangles), "
          f"x{row[3] / base[3]:.1f} (squares); quadratic would be x16")


def mixed() -> None:
    """The 10/20/30/50 mixed-parts sweep (issue 11): the first N parts of mixed-50, planned
    with the default budget and the bed of the CLI; planning against N squared."""
    path = Path(__file__).parent.parent / "tests" / "data" / "cases" / "robust" / "mixed-50.json"
    data = json.loads(path.read_text())
    print()
    print(f"{'parts':>5s} {'fingers':>7s} {'held':>5s} {'plan s':>7s} {'vs N^2':>7s} "
          f"{'work units':>10s} {'greedy s':>8s}")
    base = None
    for n in (10, 20, 30, 50):
        subset = parse_object_set({**data, "objects": data["objects"][:n]}, source=f"{n}")
        t = time.perf_counter()
        plan = plan_object_set(subset, options=PlanOptions(extent=(227.6, 187.6)))
        dt = time.perf_counter() - t
        base = base or dt / n**2
        parts = [p.polygon for p in subset.parts]
        _, greedy = _timed(lambda parts=parts, subset=subset: arrange(
            parts, subset.tol, extent=(227.6, 187.6)))
        print(f"{n:5d} {len(plan.fingers):7d} {'yes' if plan.held else 'NO':>5s} {dt:7.2f} "
              f"{dt / n**2 / base:7.2f} {plan.search.spent:10d} {greedy:8.2f}")


if __name__ == "__main__":
    main()
    growth()
    mixed()
