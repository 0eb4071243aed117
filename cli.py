"""make-gripper: plan, prove and print a static-finger gripper for a set of flat parts.

Exit codes: 0 a held plan (immobilised by the whole-set LP, every contact in its place
within the play, no point moving farther than --max-play) and all files written; 3 the best
plan found is not held (files still written, the summary and plan.json say why); 4 held,
but looser than --max-play (files written); 2 bad input or an option the plate cannot meet
(one line, nothing on disk touched); 1 a real fault inside the tool; 130 and 143 stopped by
Ctrl-C or SIGTERM (one line, nothing written, no process left running).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import errno
import importlib.util
import json
import math
import multiprocessing
import os
import re
import shutil
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

import sgmo.lanes
from fixtures.errors import NO_MUJOCO, FixtureError
from fixtures.names import file_name
from fixtures.options import plate_border
from fixtures.summary import count_of, summary
from sgmo.errors import InputError, SgmoError
from sgmo.inputs import DEFAULT_CHORD_MM, load_object_set
from sgmo.lanes import LANES, Beside, default_jobs
from sgmo.objectset import UNITS_TO_MM, ObjectSet, Part
from sgmo.options import VERTEX_WORK, PlanOptions
from sgmo.sets import DEFAULT_SET, builtin_set, builtin_set_names
from sgmo.stops import (
    Stopped,
    forking,
    ignore_stops,
    raise_if_stopped,
    signals_held,
    stopped_by_signals,
    worker_signals,
)
from sgmo.tolerance import (
    DEFAULT_FIT_MM,
    DEFAULT_MAX_PLAY_MM,
    MIN_HEIGHT_MM,
    MIN_PIN_DIAMETER_MM,
)

if TYPE_CHECKING:
    from fixtures import FixtureOptions

EXIT_OK, EXIT_FAILURE, EXIT_USAGE, EXIT_NOT_IMMOBILIZED, EXIT_LOOSE = 0, 1, 2, 3, 4


def _bed(text: str) -> tuple[float, ...]:
    """``WxH`` or ``WxHxZ`` (Z: the build height), mm."""
    try:
        sides = tuple(float(v) for v in text.lower().split("x"))
    except ValueError:
        sides = ()
    if len(sides) not in (2, 3):
        raise argparse.ArgumentTypeError(
            f"--bed takes WxH or WxHxZ in mm, e.g. 250x210x210, not {text!r}")
    if not all(0 < v < 10_000 for v in sides):
        raise argparse.ArgumentTypeError(f"--bed {text!r} is not a printer bed")
    return sides


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None


def _positive(text: str) -> float:
    value = _number(text)
    if not (0 < value < 10_000):
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive size in mm")
    return value


def _pin_diameter(text: str) -> float:
    value = _positive(text)
    if value < MIN_PIN_DIAMETER_MM:
        raise argparse.ArgumentTypeError(f"{text!r} mm cannot be printed as a pin: give "
                                         f"{MIN_PIN_DIAMETER_MM:g} mm or more")
    return value


def _height(text: str) -> float:
    value = _positive(text)
    if value < MIN_HEIGHT_MM:
        raise argparse.ArgumentTypeError(f"{text!r} mm is below the {MIN_HEIGHT_MM:g} mm of "
                                         "one printed layer, which a pin needs to stand on")
    return value


def _seconds(text: str) -> float:
    value = _number(text)
    if not (0 < value <= _MOST_SECONDS):
        raise argparse.ArgumentTypeError(
            f"{text!r} must be a time in seconds, above 0 and at most {_MOST_SECONDS:g}")
    return value


def _non_negative(text: str) -> float:
    value = _positive(text) if text.strip() not in ("0", "0.0") else 0.0
    return value


def _play_limit(text: str) -> float:
    return math.inf if text.strip().lower() in ("inf", "none") else _positive(text)


def _count(text: str, *, least: int = 1, most: int = 999_999) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if not least <= value <= most:
        raise argparse.ArgumentTypeError(
            f"{text!r} must be a whole number from {least} to {most}")
    return value


def _seed(text: str) -> int:
    # numpy's generators take seeds from 0 (a negative one raised inside the planner)
    return _count(text, least=0, most=2**32 - 1)


#: Largest --time-cap, s (a day): a safety stop, not a schedule.
_MOST_SECONDS = 86_400.0


class _Parser(argparse.ArgumentParser):
    """An option the tool cannot take is one line, like every other bad input (exit 2),
    not argparse's usage block before it."""

    _given: tuple[str, ...] = ()

    def parse_known_args(self, args: Sequence[str] | None = None,  # type: ignore[override]
                         namespace: argparse.Namespace | None = None
                         ) -> tuple[argparse.Namespace, list[str]]:
        # what was given, for error(): parse_args and parse_intermixed_args both come here
        # (the second pass of the intermixed parse, with the positionals left, can raise
        # no error about an option's value)
        self._given = tuple(sys.argv[1:] if args is None else args)
        return super().parse_known_args(args, namespace)

    def error(self, message: str) -> NoReturn:
        missing = re.fullmatch(r"argument (--[\w-]+): expected one argument", message)
        if missing and missing[1] in self._given[:-1]:
            value = self._given[self._given.index(missing[1]) + 1]
            if value.startswith("-") and value not in self._option_string_actions:
                # argparse takes a value such as -1x5 for an option of its own
                message += f"; a value starting with '-' is given as {missing[1]}={value}"
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see --help)\n")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="make-gripper",
        description="Lay flat parts together, find the fewest static pins that hold them "
                    "all (proved by an exact whole-set LP), and write printable STL/3MF "
                    "files and a plan report.",
        epilog="Exit codes: 0 held; 3 not held (files written, the reason named); 4 held, "
               "but looser than --max-play (files written); 2 bad input or an option the "
               "plate cannot meet (nothing written); 1 an internal fault; 130 stopped by "
               "Ctrl-C (nothing written).")
    p.add_argument("input", nargs="*", default=[DEFAULT_SET], metavar="INPUT",
                   help="an object-set JSON file, a built-in set (--list-sets), or CAD "
                        "files as FILE[:COUNT] (DXF, SVG, STL, 3MF, OBJ, PLY; STEP with "
                        "pip install '.[step]'); default: " + DEFAULT_SET)
    p.add_argument("--chord-error", type=_positive, default=DEFAULT_CHORD_MM, metavar="MM",
                   help="curves in CAD files are sampled to within this, in mm "
                        f"(default: {DEFAULT_CHORD_MM:g})")
    p.add_argument("--up", choices=["x", "y", "z"], default=None,
                   help="for meshes: the axis pointing up (default: the part lies on its "
                        "largest flat face)")
    p.add_argument("--units", choices=list(UNITS_TO_MM), default="mm",
                   help="unit of CAD files that state none: STL, OBJ, PLY, a DXF without "
                        "$INSUNITS (default: mm; 3MF, STEP, SVG and a JSON set state theirs)")
    p.add_argument("--out", type=Path, default=None,
                   help="output folder (default: out/<set name>/)")
    p.add_argument("--list-sets", action="store_true", help="print the built-in sets and exit")
    p.add_argument("--height", type=_height, default=None, metavar="MM",
                   help="part height in mm for every part (default: from the input, 10 mm)")
    p.add_argument("--pin-diameter", type=_pin_diameter, default=5.0, metavar="MM",
                   help=f"pin diameter in mm, {MIN_PIN_DIAMETER_MM:g} or more (default: 5)")
    p.add_argument("--clearance", type=_non_negative, default=0.2, metavar="MM",
                   help="gap between a printed pin and its part in mm (default: 0.2)")
    p.add_argument("--fit-tolerance", type=_positive, default=DEFAULT_FIT_MM, metavar="MM",
                   help="outlines this close touch, in mm; the gap they leave stays in the "
                        f"play (default: {DEFAULT_FIT_MM:g})")
    p.add_argument("--max-play", type=_play_limit, default=DEFAULT_MAX_PLAY_MM, metavar="MM",
                   help="no point of any part may move more than this within the "
                        "clearance's play, in mm; inf for the fewest pins however loose "
                        f"(default: {DEFAULT_MAX_PLAY_MM:g}). Held but looser exits 4")
    p.add_argument("--plate-thickness", type=_positive, default=4.0, metavar="MM",
                   help="plate thickness in mm (default: 4)")
    p.add_argument("--margin", type=_positive, default=6.0, metavar="MM",
                   help="plate border in mm (default: 6)")
    p.add_argument("--mount", choices=["iso9409-50"], default=None,
                   help="screw the plate onto an ISO 9409-1-50-4-M6 robot flange: 4 x "
                        "ISO 4762 M6 from the top in counterbores (parts may lie over "
                        "them), a 6 mm dowel from below, a hub under the plate; placed "
                        "clear of every pin (the report lists the screws)")
    p.add_argument("--bed", type=_bed, default=(250.0, 210.0, 210.0), metavar="WxH[xZ]",
                   help="printer bed in mm, and the height it builds (Z); a plate that "
                        "does not fit, or stands higher, is refused; Z unchecked where "
                        "not given (default: 250x210x210)")
    p.add_argument("--no-engrave", action="store_true",
                   help="do not engrave part outlines and ids into the plate")
    p.add_argument("--simulate", action="store_true",
                   help="check the printed gripper in MuJoCo (pip install '.[sim]'): shake "
                        "the parts and move the plate, frictionless and with PLA friction")
    p.add_argument("--budget", type=_count, default=PlanOptions().budget, metavar="N",
                   help="work of the arrangement search in work units: one a simplex "
                        f"iteration, {VERTEX_WORK} a vertex of a part laid; counted, not "
                        "timed, so the "
                        "plan is the same on any machine and under any load (default: "
                        f"{PlanOptions().budget})")
    p.add_argument("--time-cap", type=_seconds, default=PlanOptions().time_cap, metavar="S",
                   help="safety stop in seconds: planning still running then ends, and "
                        f"plan.json says so (default: {PlanOptions().time_cap:g})")
    p.add_argument("--seed", type=_seed, default=0,
                   help="seed of the arrangement search (default: 0)")
    p.add_argument("--jobs", type=_count, default=None, metavar="N",
                   help=f"processes for the search's {LANES} lanes and the tightening's "
                        "runs; any number gives the same plan (default: every core this "
                        "process may use)")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    return p


def load_input(sources: list[str], args: argparse.Namespace) -> ObjectSet:
    """The object set the command line names: a built-in set, one JSON file or CAD files,
    every part made as tall as ``--height`` where it is given.

    Raises
    ------
    InputError
        An unknown name, or a file that cannot be read (one line naming it)."""
    name = sources[0]
    # a folder is never an input: one named as a built-in set is most often that set's
    # output (make-gripper run again in out/), not a file to read
    builtin = [s for s in sources if s in builtin_set_names() and not Path(s).is_file()]
    if builtin and len(sources) > 1:
        raise InputError("is a built-in set, which is planned alone; give it on its own, or "
                         "only files", source=builtin[0])
    if builtin or (len(sources) == 1 and not Path(name).exists() and not Path(name).suffix):
        if name not in builtin_set_names():
            known = ", ".join(builtin_set_names())
            raise InputError(f"no such file or built-in set (built-in: {known})", source=name)
        objects = builtin_set(name)
    else:
        objects = load_object_set(sources, chord_error=args.chord_error, up=args.up,
                                  units=args.units)
    if args.height is None:
        return objects
    # a height asked for makes every part a prism of that height, a mesh's too
    parts = tuple(Part(p.id, p.polygon, args.height, p.holes) for p in objects.parts)
    return dataclasses.replace(objects, parts=parts)


#: Progress shows once the search has run this long (s): shorter runs print nothing.
_PROGRESS_AFTER_S = 1.0


class _Progress:
    """One self-overwriting line on a terminal's stderr while the search runs longer than
    :data:`_PROGRESS_AFTER_S`: arrangements scored, best pins so far, budget used. The
    clock here only decides what is shown, never the plan."""

    def __init__(self) -> None:
        self.start, self.shown = time.monotonic(), False

    def __call__(self, evaluated: int, best: float, spent: int, budget: int) -> None:
        if time.monotonic() - self.start < _PROGRESS_AFTER_S:
            return
        pins = "none yet" if best == math.inf else f"{int(best)} pins"
        used = min(100, round(100 * spent / max(budget, 1)))
        print(f"\rsearching: {evaluated} arrangements scored, best {pins}, budget {used} % "
              "used", end="", file=sys.stderr, flush=True)
        self.shown = True

    def done(self) -> None:
        if self.shown:
            print(file=sys.stderr)


def _progress(enabled: bool) -> _Progress | None:
    return _Progress() if enabled else None


def plan_options(args: argparse.Namespace) -> PlanOptions:
    """The planner's options for parsed command-line ``args`` (:func:`build_parser`)."""
    # the arrangement keeps to what the bed leaves for the parts
    border = plate_border(margin=args.margin, pin_diameter=args.pin_diameter,
                          clearance=args.clearance)
    return PlanOptions(finger_radius=args.pin_diameter / 2, clearance=args.clearance,
                       fit=args.fit_tolerance, budget=args.budget, time_cap=args.time_cap,
                       extent=(args.bed[0] - border, args.bed[1] - border),
                       max_play=args.max_play, seed=args.seed)


def fixture_options(args: argparse.Namespace) -> FixtureOptions:
    """The fixture's options (:class:`fixtures.FixtureOptions`) for parsed ``args``.

    Raises
    ------
    FixtureError
        For an option the plate cannot meet (a plate thinner than its engraving).
    """
    from fixtures.options import FixtureOptions

    width, depth, *height = args.bed
    return FixtureOptions(plate_thickness=args.plate_thickness, margin=args.margin,
                          mount=args.mount, bed=(width, depth),
                          build_height=height[0] if height else math.inf,
                          engrave=not args.no_engrave)


def _check_room(objects: ObjectSet, args: argparse.Namespace) -> None:
    """Refuse at once a set whose outlines alone cover more than the bed leaves for the
    parts (:func:`plan_options`' extent), before any planning: 100 boxes of 30 x 20 mm
    planned for 46 s to be refused by the plate, 1000 for longer than anyone waits.

    Raises
    ------
    FixtureError
        Naming the area and the bed.
    """
    width, depth = (max(side, 0.0) for side in plan_options(args).extent)
    bed = f"the {args.bed[0]:g} x {args.bed[1]:g} mm bed (--bed)"
    if min(width, depth) <= 0.0:
        raise FixtureError(
            f"the plate's border (--margin {args.margin:g}, --pin-diameter "
            f"{args.pin_diameter:g}, --clearance {args.clearance:g} mm, each side) leaves no "
            f"room for parts on {bed}")
    largest = max(objects.parts, key=lambda p: p.polygon.area)
    if largest.polygon.area > width * depth:
        vertices = largest.polygon.vertices
        sides = vertices.max(axis=0) - vertices.min(axis=0)
        raise FixtureError(
            f"part {largest.id!r} alone ({sides[0]:.0f} x {sides[1]:.0f} mm, "
            f"{largest.polygon.area:.0f} mm2) is larger than the {width:.0f} x {depth:.0f} "
            f"mm that {bed} leaves for parts")
    area = sum(p.polygon.area for p in objects.parts)
    if area > width * depth:
        raise FixtureError(
            f"{count_of(len(objects.parts), 'part')} covering {area:.0f} mm2: the plate "
            f"does not fit "
            f"the {args.bed[0]:g} x {args.bed[1]:g} mm bed (--bed), which leaves "
            f"{width:.0f} x {depth:.0f} mm for parts; plan fewer parts at a time")


def _check_out(out: Path, sources: list[str]) -> None:
    """Refuse, before planning, an output folder that cannot be written (a file where a
    folder would have to be, a folder this user may not write in), or whose replacing
    would lose what is not ours: a file, a folder holding an input, or a non-empty folder
    that no run wrote (``--out .`` or ``--out ~/parts`` would delete the user's files).

    Raises
    ------
    OSError
        Where the folder it is written beside cannot be made or written in.
    InputError
        Naming the folder and what it holds."""
    _check_writable(out.parent)
    if not out.exists():
        return
    if not out.is_dir():
        raise InputError("is a file, not a folder; give --out a folder", source=str(out))
    inside = [Path(p) for src in sources for p in (src, src.rpartition(":")[0])
              if p and Path(p).is_file() and Path(p).resolve().is_relative_to(out.resolve())]
    if inside:
        raise InputError(f"holds the input {inside[0].name}, which writing there would "
                         "delete; give --out another folder", source=str(out))
    held = sorted(p.name for p in out.iterdir())
    if held and not _ours(out):
        shown = ", ".join(held[:3]) + (", ..." if len(held) > 3 else "")
        raise InputError(f"holds files that no make-gripper run wrote ({shown}), which "
                         "writing there would delete; give a new or empty folder",
                         source=str(out))


def _check_writable(folder: Path) -> None:
    """Raise the error that making ``folder`` and writing in it would meet, found from its
    nearest existing ancestor without touching the disk (the output is staged there)."""
    while not folder.exists():  # "." and "/" exist
        folder = folder.parent
    if not folder.is_dir():
        raise NotADirectoryError(errno.ENOTDIR, os.strerror(errno.ENOTDIR), str(folder))
    if not os.access(folder, os.W_OK | os.X_OK):
        raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(folder))


def _ours(out: Path) -> bool:
    """Whether ``out`` is a folder an earlier run wrote (its plan.json is a plan)."""
    try:
        doc = json.loads((out / "plan.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return isinstance(doc, dict) and doc.get("format") == "sgmo-plan"


def _write_all(objects: ObjectSet, args: argparse.Namespace, out: Path, say) -> int:
    progress = _progress(not args.quiet and sys.stderr.isatty())
    with _output_worker() as worker:
        # imported here, once the output worker has started importing its own beside it
        from sgmo.planner import plan_object_set

        plan = plan_object_set(objects, options=plan_options(args), progress=progress,
                               jobs=args.jobs or default_jobs())
        if progress is not None:
            progress.done()
        with _staged(out) as staging:
            doc, shaken_held = _run_on(worker, _outputs, plan, args, staging).result()
    say(summary(plan, doc["timings"], out, doc.get("simulation"), objects, args.units))
    if not (plan.held and shaken_held):
        return EXIT_NOT_IMMOBILIZED
    return EXIT_OK if plan.tight else EXIT_LOOSE


@contextlib.contextmanager
def _output_worker() -> Iterator[ProcessPoolExecutor | None]:
    """A forked process that imports the fixture builder, the solid writers and matplotlib
    while the planner runs, then builds the fixture and writes the files
    (:func:`_outputs`): this process never imports them, a second or so of imports that
    the planning's idle core takes instead. ``None`` (all done here, in turn) off Linux,
    where fork is unsafe or absent. Forked before the first solve, so no solver thread
    is copied."""
    if not sgmo.lanes.forks():
        yield None
        return
    pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("fork"),
                               initializer=worker_signals)
    try:
        with forking():  # the worker starts at the first task
            pool.submit(_import_outputs)
        yield pool
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _import_outputs() -> None:
    # the PDF backend alone takes 0.34 s to import, at the first savefig
    import matplotlib.backends.backend_pdf
    import matplotlib.backends.backend_svg  # noqa: F401

    import fixtures.export
    import fixtures.plate
    import fixtures.report

    fixtures.report.warm_up()


def _outputs(plan, args: argparse.Namespace, staging: Path) -> tuple[dict, bool]:
    """The fixture of ``plan`` built, shaken in MuJoCo where asked, and every file written
    into ``staging``; returns the plan.json document and whether the simulation (if any)
    held. Runs in the output worker (:func:`_output_worker`), or here."""
    from fixtures import build_fixture

    t0 = time.monotonic()
    fixture = build_fixture(plan, options=fixture_options(args))
    timings = {"plan_s": plan.plan_s, "fixture_s": time.monotonic() - t0}
    simulation = None
    if args.simulate:
        from fixtures.simulate import simulate

        t0 = time.monotonic()
        simulation = simulate(plan, fixture)
        timings["simulate_s"] = time.monotonic() - t0
    doc = _write_files(staging, plan, fixture, simulation, args, timings)
    return doc, simulation is None or simulation.held


def _run_on(worker: ProcessPoolExecutor | None, fn: Callable, *args) -> Future:
    if worker is not None:
        return worker.submit(fn, *args)
    done: Future = Future()
    done.set_result(fn(*args))
    return done


def print_settings(args: argparse.Namespace) -> dict[str, str]:
    """The report's print settings, from the parsed command line."""
    return {"pins": f"{args.pin_diameter:g} mm diameter, {args.clearance:g} mm clearance",
            "plate": f"{args.plate_thickness:g} mm thick, {args.margin:g} mm border; "
                     f"bed {args.bed[0]:g} x {args.bed[1]:g} mm",
            "mount": args.mount or "none",
            "print": "plate down, pins up, no supports; parts flat side down"}


def _write_files(staging: Path, plan, fixture, simulation, args: argparse.Namespace,
                 timings: dict[str, float]) -> dict:
    """Every output file into ``staging``; returns the plan.json document. The report is
    drawn in a forked process (:class:`sgmo.lanes.Beside`) while the solids are written."""
    from fixtures.export import part_files, write_3mf, write_stl
    from fixtures.report import RunInfo, write_report

    names = part_files(fixture.parts)
    files = ["plan.json", "plate.stl", *names.values(), "gripper.3mf", "report.svg",
             "report.pdf", "preview.png"]
    info = RunInfo(settings=print_settings(args),
                   timings={"plan": timings["plan_s"], "fixture (solids)": timings["fixture_s"]},
                   simulation=None if simulation is None else simulation.to_dict())
    t0 = time.monotonic()
    with Beside(partial(write_report, plan, fixture, info, svg=staging / "report.svg",
                        pdf=staging / "report.pdf", png=staging / "preview.png")) as report:
        t1 = time.monotonic()
        write_stl(fixture.plate, staging / "plate.stl")
        for pid, mesh in fixture.parts.items():
            write_stl(mesh, staging / names[pid])
        write_3mf(fixture, staging / "gripper.3mf")
        timings["fixture_s"] += time.monotonic() - t1
        report.result()
    timings["report_s"] = time.monotonic() - t0
    doc = plan.to_dict()
    doc["fixture"] = fixture.to_dict()
    if simulation is not None:
        doc["simulation"] = simulation.to_dict()
        if not simulation.held:
            # the static proof holds to first order; the printed parts came out: not held
            doc["not_held_because"] = simulation.escape()
    doc["files"] = files
    doc["part_files"] = names
    doc["timings"] = timings
    (staging / "plan.json").write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    return doc


@contextlib.contextmanager
def _staged(out: Path) -> Iterator[Path]:
    """A fresh folder beside ``out`` to write into; it replaces ``out`` only when the body
    finishes, and is removed if it fails, so ``out`` is never left half written."""
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    staging.chmod(0o777 & ~_umask())
    try:
        yield staging
        # a stop (Ctrl-C) between swapping the old folder out and the new one in would
        # leave neither in place: it waits, and once the new one is in place the run is
        # done, and is not stopped (nor said to have written nothing)
        with signals_held():
            _replace(staging, out)
            ignore_stops()
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _replace(staging: Path, out: Path) -> None:
    """Move the finished folder into place; an existing ``out`` is swapped out first and
    removed only once the new one stands."""
    if out.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old.", dir=out.parent))
        old.rmdir()
        os.replace(out, old)
        os.replace(staging, out)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(staging, out)


def main(argv: list[str] | None = None) -> int:
    """Run the tool; returns the exit code (see the module docstring)."""
    parser = build_parser()
    # files after options too (make-gripper a.stl --quiet b.dxf), as CAD tools take them
    args = parser.parse_intermixed_args(argv)
    say = (lambda text: None) if args.quiet else print
    if args.list_sets:
        for name in builtin_set_names():
            print(f"{name:36s} {builtin_set(name).note}")
        return EXIT_OK
    try:
        with stopped_by_signals():
            return _run(args, say)
    except Stopped as stop:
        print(f"make-gripper: stopped by {stop}: nothing written", file=sys.stderr)
        return stop.code


def _run(args: argparse.Namespace, say: Callable[[str], None]) -> int:
    """:func:`main` once the options are parsed: the exit code."""
    out = args.out
    try:
        try:
            # refuses an option the plate cannot meet before planning
            plate_options = fixture_options(args)
            if args.simulate and importlib.util.find_spec("mujoco") is None:
                raise FixtureError(NO_MUJOCO)  # not after the plan, as the simulation would
            objects = load_input(args.input, args)
            _check_room(objects, args)
            plate_options.check_build_height({p.id: p.height for p in objects.parts})
            # a set's name is a name, not a path: "../../x" must not write outside out/
            out = args.out if args.out is not None else Path("out") / file_name(
                objects.name, empty="set")
            _check_out(out, args.input)
            return _write_all(objects, args, out, say)
        except BaseException:
            # a failure that follows a stop whose exception was lost is the stop's
            raise_if_stopped()
            raise
    except (InputError, FixtureError) as err:
        # both are the user's to fix: the input, or an option the plate cannot meet; an
        # input error found while planning (an outline the fit tolerance collapses) is
        # named by the input, as every other is
        where = f"{', '.join(args.input)}: " if isinstance(err, InputError) and \
            err.source is None else ""
        print(f"make-gripper: error: {where}{err}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as err:
        # the output folder cannot be made or written: nothing was moved into place. Named
        # by the folder asked for (a full disk names no file, the rest a staging folder)
        print(f"make-gripper: error: cannot write {out}: {err.strerror}",
              file=sys.stderr)
        return EXIT_USAGE
    except SgmoError as err:
        print(f"make-gripper: error: {err}", file=sys.stderr)
        return EXIT_FAILURE


def run() -> NoReturn:
    """The console script: :func:`main`, then out without the interpreter's teardown,
    which spends a quarter of a second freeing every module's objects after every
    file is closed and in place (the pools and processes of the run are shut down
    inside :func:`main`). The output streams are flushed first. A reader that closes
    the pipe early (``make-gripper --list-sets | head -3``) ends it quietly, with the
    shell's code for that (141), as a C tool's SIGPIPE would."""
    try:
        code = main()
        sys.stdout.flush()
        sys.stderr.flush()
    except BrokenPipeError:
        code = _EXIT_PIPE
    os._exit(code)


#: Exit code of a run whose standard output was closed by its reader: 128 + SIGPIPE.
_EXIT_PIPE = 141


if __name__ == "__main__":
    run()
