"""Wall time of whole ``make-gripper`` runs, as a user starts them (a fresh process each).

Issue #4's figure: the 20-triangle run stays under 3 s with the default budget; issue 11's:
30 mixed parts under 10 s, 50 under 20 s (planned, built and written). Each set is then
planned once more with ``--jobs 1``: the last column says whether that plan.json is the
same, timings aside (work beside the search, and the lanes, must change nothing).

    python benchmarks/cli.py [--repeat N]
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CASES = Path(__file__).parents[1] / "tests" / "data" / "cases" / "robust"

#: The targets (s), by input; the others are shown for scale.
TARGETS = {"6-triangles": None, "20-triangles": 3.0, "20-squares": None,
           str(CASES / "mixed-30.json"): 10.0, str(CASES / "mixed-50.json"): 20.0}


def _command() -> list[str]:
    exe = shutil.which("make-gripper")
    return [exe] if exe else [sys.executable, str(Path(__file__).parents[1] / "cli.py")]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    print(f"{'set':16s} {'best s':>7s} {'median s':>9s} {'target s':>9s}  verdict  "
          "--jobs 1")
    print("-" * 62)
    with tempfile.TemporaryDirectory() as tmp:
        for name, target in TARGETS.items():
            times = []
            out = Path(tmp) / Path(name).stem
            for _ in range(args.repeat):
                t = time.perf_counter()
                subprocess.run([*_command(), name, "--out", str(out), "--quiet"], check=True)
                times.append(time.perf_counter() - t)
            subprocess.run([*_command(), name, "--out", str(out.with_name("one")), "--quiet",
                            "--jobs", "1"], check=True)
            same = _plan(out) == _plan(out.with_name("one"))
            median = statistics.median(times)
            verdict = "-" if target is None else "under" if median < target else "OVER"
            shown = "-" if target is None else f"{target:.1f}"
            print(f"{Path(name).stem:16s} {min(times):7.2f} {median:9.2f} {shown:>9s}  "
                  f"{verdict:7s}  {'same' if same else 'DIFFERS'}")


def _plan(out: Path) -> dict:
    """plan.json of the run into ``out``, without what the clock measured."""
    doc = json.loads((out / "plan.json").read_text(encoding="utf-8"))
    doc.pop("timings")
    doc["search"].pop("used_s")
    return doc


if __name__ == "__main__":
    main()
