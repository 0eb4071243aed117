"""End to end: the CLI writes the files of its contract, and refuses bad input cleanly."""

import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import PIL.Image
import pytest
import trimesh

from cli import EXIT_NOT_IMMOBILIZED, EXIT_OK, EXIT_USAGE, main
from sgmo.contacts import CONTACT_TYPES
from sgmo.geometry import Polygon, cross2, rotation
from sgmo.sets import builtin_set
from sgmo.stops import processes
from tests.verify import without_timings

FILES = ["plan.json", "plate.stl", "gripper.3mf", "report.svg", "report.pdf"]


#: Three squares: the plan has a notch pin, so the contract covers one.
SET = "3-squares"


@pytest.fixture
def no_planning(monkeypatch):
    """The planner patched to fail: a refusal said before planning passes, one said once
    the plan is made fails the test. ``monkeypatch.undo()`` plans again."""
    import sgmo.planner

    def planned(*args, **kwargs):
        raise AssertionError("planned before the refusal")

    monkeypatch.setattr(sgmo.planner, "plan_object_set", planned)


@pytest.fixture(scope="module")
def run_cli(tmp_path_factory):
    out = tmp_path_factory.mktemp("cli") / "three"
    code = main([SET, "--out", str(out), "--quiet", "--budget", "30"])
    return code, out


def test_files_are_written(run_cli):
    code, out = run_cli
    assert code == EXIT_OK
    for name in FILES:
        assert (out / name).stat().st_size > 0
    plan = json.loads((out / "plan.json").read_text())
    for obj in plan["objects"]:
        mesh = trimesh.load_mesh(out / "objects" / f"{obj['id']}.stl")
        assert mesh.is_watertight and mesh.volume > 0
    plate = trimesh.load_mesh(out / "plate.stl")
    assert plate.is_watertight and len(plate.split(only_watertight=False)) == 1


def test_plan_json_contract(run_cli):
    _, out = run_cli
    plan = json.loads((out / "plan.json").read_text())
    assert (plan["format"], plan["version"], plan["units"]) == ("sgmo-plan", 1, "mm")
    inputs = {p.id: p.polygon.vertices for p in builtin_set(SET).parts}
    placed = {}
    for obj in plan["objects"]:
        pose = obj["pose"]
        v = np.asarray(obj["vertices"])
        expected = inputs[obj["id"]] @ rotation(np.radians(pose["theta_deg"])).T + [
            pose["x"], pose["y"]]
        assert np.allclose(v, expected, atol=1e-9)
        assert Polygon(v).area > 0  # counter-clockwise
        placed[obj["id"]] = Polygon(v)
    for c in plan["contacts"]:
        assert c["type"] in CONTACT_TYPES and c["a"] in placed and c["b"] in placed
        assert np.allclose(np.linalg.norm(c["normals"], axis=1), 1.0)
    r, clearance = plan["finger_radius"], plan["fixture"]["clearance_mm"]
    assert len(plan["fixture"]["pins"]) == len(plan["fingers"])
    for f, pin in zip(plan["fingers"], plan["fixture"]["pins"], strict=True):
        # a notch pin touches a second edge, at the same pin centre
        for c in [f] + ([f["notch"]] if f["notch"] else []):
            poly = placed[c["object"]]
            a, b = poly.edge(c["edge"])
            p = np.asarray(c["point"])
            assert abs(cross2(b - a, p - a)) < 1e-6
            assert 0 <= (p - a) @ (b - a) <= (b - a) @ (b - a)
            assert np.allclose(c["normal"], poly.inward_normals[c["edge"]])
            assert np.allclose(pin["center"], p - (r + clearance) * np.asarray(c["normal"]),
                               atol=1e-3)
        assert (f["region"] is None) == (f["notch"] is not None)
        for q in f["region"] or ():
            a, b = placed[f["object"]].edge(f["edge"])
            assert abs(cross2(b - a, np.asarray(q) - a)) < 1e-6
        assert pin["radius"] == r
    assert any(f["notch"] for f in plan["fingers"])
    assert plan["play"]["slip_margin_mm"] > plan["play"]["corner_allowance_mm"] > 0
    assert plan["immobilized"] is True
    assert plan["lower_bound"] <= len(plan["fingers"])
    assert set(plan["quality"]) >= {"per_object", "min"}
    assert set(plan["play"]["per_object"]) == set(placed)
    assert set(plan["timings"]) == {"plan_s", "fixture_s", "report_s"}
    assert "simulation" not in plan  # only with --simulate


def test_part_ids_that_are_paths_write_inside_the_output_folder(tmp_path):
    """An id is a name: ``../../x``, ``/abs/x``, ``a/b`` and ``CON`` must not write outside
    ``--out`` or where Windows cannot; two ids that meet as file names (``x`` and ``X``
    on a file system that ignores case) get two files. plan.json maps each id to its file,
    and nothing is written beside the output folder."""
    square = [[0, 0], [20, 0], [20, 20], [0, 20]]
    ids = ["../../escaped", str(tmp_path / "absolute"), "a/b", "CON", "x", "X"]
    objects = [{"id": pid, "vertices": [[x + 30 * k, y] for x, y in square]}
               for k, pid in enumerate(ids)]
    (tmp_path / "set.json").write_text(json.dumps({"units": "mm", "objects": objects}))
    out = tmp_path / "deep" / "o"
    assert main([str(tmp_path / "set.json"), "--out", str(out), "--quiet",
                 "--max-play", "inf"]) in (EXIT_OK, EXIT_NOT_IMMOBILIZED)
    plan = json.loads((out / "plan.json").read_text())
    files = plan["part_files"]
    assert set(files) == set(ids) and len({f.casefold() for f in files.values()}) == len(ids)
    for name in files.values():
        path = (out / name).resolve()
        assert path.parent == (out / "objects").resolve() and path.is_file(), name
        assert path.stem.split(".")[0].upper() != "CON"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["deep", "set.json"]
    assert [p.name for p in (tmp_path / "deep").iterdir()] == ["o"]


@pytest.mark.parametrize("name", ["../../escaped", "/tmp/absolute", "a/b", ".."])
def test_a_set_name_that_is_a_path_names_a_folder_inside_out(name, tmp_path, monkeypatch):
    """Without --out the set's name names the folder under out/: ``../../escaped`` wrote
    two levels above out/ (and ``/tmp/absolute`` at that path)."""
    triangle = [[0, 0], [30, 0], [15, 20]]
    (tmp_path / "in").mkdir()
    (tmp_path / "in" / "set.json").write_text(json.dumps(
        {"name": name, "objects": [{"id": "a", "vertices": triangle}]}))
    monkeypatch.chdir(tmp_path / "in")
    assert main(["set.json", "--quiet", "--max-play", "inf", "--budget", "4"]) == EXIT_OK
    (made,) = (tmp_path / "in" / "out").iterdir()
    assert (made / "plan.json").is_file() and "/" not in made.name
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in"]
    assert sorted(p.name for p in (tmp_path / "in").iterdir()) == ["out", "set.json"]


def test_ids_in_scripts_the_fonts_lack_print_no_warning_under_quiet(tmp_path, capsys,
                                                                  monkeypatch):
    """Ids such as 部品 are drawn as boxes in the report (plan.json names them in full):
    --quiet prints nothing, where matplotlib warned once for each missing glyph. The
    report is drawn in this process (as off Linux, where nothing forks), where the
    warnings can be seen. The plate and the part are engraved with the part's number in
    the report's table instead (#1), which plan.json records."""
    import sgmo.lanes

    monkeypatch.setattr(sgmo.lanes, "forks", lambda: False)
    triangle = [[0, 0], [30, 0], [15, 26]]
    objects = [{"id": pid, "vertices": [[x + 40 * k, y] for x, y in triangle]}
               for k, pid in enumerate(["部品🙂", "Größe"])]
    (tmp_path / "set.json").write_text(json.dumps({"units": "mm", "objects": objects}))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert main([str(tmp_path / "set.json"), "--out", str(tmp_path / "o"), "--quiet",
                     "--max-play", "inf"]) == EXIT_OK
    assert not [w for w in caught if "Glyph" in str(w.message)]
    assert capsys.readouterr().err == ""
    plan = json.loads((tmp_path / "o" / "plan.json").read_text())
    assert [o["id"] for o in plan["objects"]] == ["部品🙂", "Größe"]
    assert plan["fixture"]["labels"] == {"部品🙂": "#1", "Größe": "Größe"}


def test_rerun_replaces_files(run_cli):
    _, out = run_cli
    (out / "stale.txt").write_text("old")
    assert main(["2-squares", "--out", str(out), "--quiet", "--budget", "4"]) == EXIT_OK
    assert not (out / "stale.txt").exists()
    assert (out / "plan.json").exists()


def test_as_a_subprocess(tmp_path):
    exe = shutil.which("make-gripper")
    cmd = [exe] if exe else [sys.executable, "-m", "cli"]
    run = subprocess.run([*cmd, "3-squares", "--out", str(tmp_path / "o"), "--budget", "30"],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == EXIT_OK, run.stderr
    assert "fingers" in run.stdout and "held          yes" in run.stdout
    assert "Running HiGHS" not in run.stdout
    # nothing on stderr when it is no terminal (no progress): matplotlib's note on the
    # standard fonts, said once the output worker loaded them early, had been
    assert run.stderr == ""
    assert (tmp_path / "o" / "plate.stl").exists()


def _session(leader: int) -> list[int]:
    """The live processes (not zombies) of the session ``leader`` started: its id is the
    stat field after the process group."""
    return [pid for pid, fields in processes() if int(fields[3]) == leader
            and fields[0] != b"Z"]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="forks on Linux only")
@pytest.mark.parametrize(("signum", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_run_stopped_while_it_plans_stops_every_process_and_writes_nothing(
        tmp_path, signum, code):
    """Ctrl-C to the terminal's whole group (or SIGTERM to the tool) while 20 triangles
    plan: one line, the shell's exit code, no process of the run left, nothing written.
    Ctrl-C gave a traceback from every process, and at times the tool never ended: a
    process beside the search, out of the terminal's group and never stopped, waited to
    send its answer while the interpreter waited for it to end."""
    out = tmp_path / "o"
    # two jobs, so that a process beside the search starts on any machine
    run = subprocess.Popen([sys.executable, "-m", "cli", "20-triangles", "--out", str(out),
                            "--jobs", "2"],
                           cwd=Path(__file__).parent.parent, stdout=subprocess.DEVNULL,
                           stderr=subprocess.PIPE, text=True, start_new_session=True)
    # planning: the output worker and at least one process beside the search or a pool
    while len(_session(run.pid)) < 3 and run.poll() is None:
        time.sleep(0.05)
    if signum == signal.SIGINT:
        os.killpg(run.pid, signum)
    else:
        run.send_signal(signum)
    _, err = run.communicate(timeout=60)
    assert run.returncode == code, err
    assert err.strip().splitlines() == [
        f"make-gripper: stopped by {signal.Signals(signum).name}: nothing written"]
    assert _session(run.pid) == []
    assert list(tmp_path.iterdir()) == []


def _passes(script: str) -> None:
    """``script`` runs to its end in a fresh interpreter at the repository's root (its
    asserts on what the process has imported mean nothing in this one)."""
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         timeout=120, cwd=Path(__file__).parent.parent)
    assert run.returncode == 0, run.stderr


def test_the_planner_is_imported_only_to_plan():
    """Reading the input and refusing it need numpy and shapely only: the planner and
    HiGHS are imported once the output worker has been started
    (cli._write_all), so that both import at once; and every name of sgmo's contract is
    there, imported on first use."""
    script = ("import sys, cli, sgmo\n"
              "assert cli.main(['2-squares', '--bed', '10x10']) == cli.EXIT_USAGE\n"
              "heavy = {'sgmo.planner', 'scipy', 'networkx', 'highspy'} & set(sys.modules)\n"
              "assert not heavy, heavy\n"
              "assert set(sgmo.__all__) == set(sgmo._HOME)\n"
              "assert all(getattr(sgmo, name) is not None for name in sgmo.__all__)\n"
              "assert 'sgmo.planner' in sys.modules\n")
    _passes(script)


#: The start of a script for :func:`_passes`: ``plan``, from the command line ``{args}``.
_PLANNED = ("import sys, cli\n"
            "from sgmo import plan_object_set\n"
            "args = cli.build_parser().parse_intermixed_args({args})\n"
            "plan = plan_object_set(cli.load_input(args.input, args),\n"
            "                       options=cli.plan_options(args))\n")


def test_planning_imports_neither_networkx_nor_scipy():
    """The planner finds the contact graph's components and edges, the hulls of a body's
    wrenches and its MILPs' sparse rows itself: networkx and scipy (two thirds of the
    planner's imports, which every run waits for) are imported by the readers of DXF,
    SVG and mesh inputs only."""
    script = (_PLANNED.format(args="['2-squares', '--max-play', 'inf']") +
              "assert plan.held and plan.graph_edges\n"
              "assert not {'networkx', 'scipy'} & set(sys.modules), sys.modules.keys()\n")
    _passes(script)


def test_writing_the_files_imports_neither_trimesh_nor_scipy_nor_networkx():
    """The output worker's meshes, STL and 3MF are numpy (fixtures.mesh), the preview's
    nearest pins and drawing order and the report's contact graph are shapely, heapq and
    matplotlib: trimesh, with the scipy and networkx it imports (over a second of CPU
    beside the planner), is for mesh inputs only. Run here in one process, so that what
    the writers import is seen."""
    script = (_PLANNED.format(args="['2-squares']") +
              "import tempfile, pathlib\n"
              "with tempfile.TemporaryDirectory() as d:\n"
              "    doc, held = cli._outputs(plan, args, pathlib.Path(d))\n"
              "    assert held and (pathlib.Path(d) / 'gripper.3mf').stat().st_size > 0\n"
              "    assert (pathlib.Path(d) / 'preview.png').stat().st_size > 0\n"
              "heavy = {'trimesh', 'scipy', 'networkx'} & set(sys.modules)\n"
              "assert not heavy, heavy\n")
    _passes(script)


def test_a_reader_that_closes_the_pipe_early_ends_the_run_quietly():
    """``make-gripper --list-sets | head -1``: the reader is gone before the list is
    written (closed here before the command has even imported its modules): exit 141,
    as the shell reports a tool that SIGPIPE ended, and no traceback."""
    exe = shutil.which("make-gripper")
    cmd = [exe] if exe else [sys.executable, "-m", "cli"]
    run = subprocess.Popen([*cmd, "--list-sets"], stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE)
    run.stdout.close()
    assert run.wait(timeout=60) == 141
    assert run.stderr.read() == b""
    run.stderr.close()


def test_list_sets(capsys):
    assert main(["--list-sets"]) == EXIT_OK
    listed = capsys.readouterr().out
    assert "6-triangles" in listed and "fig5e-three-isosceles-and-concave" in listed


def test_a_set_that_cannot_be_held_exits_3_with_files(tmp_path):
    crumb = tmp_path / "crumb.json"
    crumb.write_text(json.dumps({"objects": [
        {"id": "crumb", "vertices": [[0, 0], [1.5, 0], [0.75, 1.2]]}]}))
    out = tmp_path / "o"
    assert main([str(crumb), "--out", str(out), "--quiet"]) == EXIT_NOT_IMMOBILIZED
    plan = json.loads((out / "plan.json").read_text())
    assert plan["immobilized"] is False and plan["free_motion"] is not None
    assert "NOT IMMOBILISED" in (out / "report.svg").read_text()


def test_pins_that_fuse_into_one_body_are_drawn_in_the_preview(tmp_path):
    """A disc 1.4 mm across (a 32-gon, found by a random mesh sweep: a part drawn in
    inches): no pin holds it, and the paper's Algorithm 3 pins, shown to say why, overlap
    into one body on the plate, so some pin owns none of the plate's triangles; the
    preview drew such a pin as an empty mesh and the run ended in a traceback (exit 1).
    Now: exit 3, every file written, the preview not blank."""
    a = np.linspace(0.0, 2.0 * math.pi, 32, endpoint=False)
    disc = np.column_stack([0.68 * np.cos(a), 0.68 * np.sin(a)]).round(3)
    (tmp_path / "speck.json").write_text(json.dumps({"objects": [
        {"id": "speck", "vertices": disc.tolist(), "height": 0.24}]}))
    out = tmp_path / "o"
    assert main([str(tmp_path / "speck.json"), "--out", str(out), "--quiet",
                 "--max-play", "inf"]) == EXIT_NOT_IMMOBILIZED
    plan = json.loads((out / "plan.json").read_text())
    assert all((out / name).stat().st_size > 0 for name in plan["files"])
    pixels = np.asarray(PIL.Image.open(out / "preview.png"))
    assert pixels.std() > 0


def test_a_part_no_pin_holds_is_not_held_though_the_papers_points_hold_it(tmp_path):
    """A thin C (R 20 mm, 2 mm wall, 300 degrees): no pin fits its 2 mm end caps, so no
    choice of pins stops its turn, and plan.json names it; the paper's Algorithm 3,
    drawn to show why, puts points on the end caps that do immobilise it, and the plan
    said held, exit 0, with 5.9 m of play (found by fuzzing). Not held: exit 3."""
    a = np.radians(np.linspace(30, 330, 61))
    outer = np.column_stack([20 * np.cos(a), 20 * np.sin(a)])
    inner = np.column_stack([18 * np.cos(a), 18 * np.sin(a)])[::-1]
    c = {"id": "c", "vertices": np.vstack([outer, inner]).round(4).tolist()}
    (tmp_path / "c.json").write_text(json.dumps({"objects": [c]}))
    out = tmp_path / "o"
    assert main([str(tmp_path / "c.json"), "--out", str(out), "--quiet", "--max-play",
                 "inf"]) == EXIT_NOT_IMMOBILIZED
    plan = json.loads((out / "plan.json").read_text())
    assert not plan["held"] and "c" in plan["unheld_parts"]
    assert plan["not_held_because"].startswith("c: ")


def _obj(pid="a", vertices=((0, 0), (30, 0), (15, 26))):
    return {"id": pid, "vertices": [list(v) for v in vertices]}


BAD = {
    "broken-json": ('{"objects": [', "broken JSON"),
    "wrong-type": (json.dumps({"objects": "square"}), "'objects' must be"),
    "vertex-type": (json.dumps({"objects": [{"id": "a", "vertices": [[0, 0], [1, "x"], [0, 1]]}]}),
                    "'a'"),
    "nan": ('{"objects": [{"id": "a", "vertices": [[0, 0], [NaN, 0], [0, 1]]}]}', "NaN"),
    "two-vertices": (json.dumps({"objects": [_obj(vertices=((0, 0), (1, 0)))]}), "at least 3"),
    "self-intersecting": (json.dumps({"objects": [_obj(
        "bow", ((0, 0), (20, 20), (20, 0), (0, 20)))]}),
        "object 'bow': crosses itself at (10, 10) mm"),
    "zero-area": (json.dumps({"objects": [_obj("flat", ((0, 0), (10, 0), (20, 0)))]}),
                  "'flat'"),
    "duplicate-ids": (json.dumps({"objects": [_obj(), _obj()]}), "duplicate id"),
    # JSON readers keep the last of two equal keys: a part read with no word of the other
    "duplicate-key": ('{"objects": [{"id": "a", "vertices": [[0, 0], [30, 0], [15, 26]], '
                      '"vertices": [[0, 0], [9, 0], [0, 9]]}]}',
                      "key 'vertices' is given twice in one object"),
    # the 3MF's XML holds no NUL (it was exit 1 there); a tab breaks a one-line name
    "nul-in-id": (json.dumps({"objects": [_obj("a\u0000b")]}),
                  "object 'a\\x00b': id has a control character (U+0000)"),
    "tab-in-id": (json.dumps({"objects": [_obj("a\tb")]}), "control character (U+0009)"),
    # a lone surrogate: the report's fonts raised on it (exit 1); no UTF-8 file holds it
    "surrogate-in-id": ('{"objects": [{"id": "a\\ud800b", "vertices": [[0, 0], [30, 0], '
                        '[15, 26]]}]}', "(U+D800)"),
    # the set's name names the output folder: "embedded null byte" (exit 1)
    "nul-in-name": (json.dumps({"name": "a\u0000b", "objects": [_obj()]}),
                    "'name' has a control character"),
    # 100 parts of 40 x 40 mm on a 250 x 210 mm bed: refused before planning them
    "more-than-the-bed": (json.dumps({"objects": [
        _obj(f"p{k}", ((0, 0), (40, 0), (40, 40), (0, 40))) for k in range(100)]}),
        "100 parts covering 160000 mm2: the plate does not fit"),
    "empty": (json.dumps({"objects": []}), "non-empty"),
    # came out of the STL's float32 as no solid (exit 1)
    "nanometre-height": (json.dumps({"height": 1e-9, "objects": [_obj()]}),
                         "height 1e-09 mm is below the 0.1 mm of one printed layer"),

    # JSON's integers have no bound: float() of one raised OverflowError (exit 1), and a
    # count of a billion filled the memory
    "huge-integer": (json.dumps({"objects": [_obj(vertices=((0, 0), (10**400, 0), (0, 9)))]}),
                     "vertex 1 (401 digits) is beyond 10 m"),
    "huge-count": (json.dumps({"objects": [dict(_obj(), count=10**400)]}),
                   "a count of 401 digits is more than the 1000 parts one set may hold"),
    "billion-copies": (json.dumps({"objects": [dict(_obj(), count=10**9)]}),
                       "1000000000 parts are more than the 1000 parts"),
    "many-copies": (json.dumps({"objects": [dict(_obj(f"p{k}"), count=300) for k in range(4)]}),
                    "1200 parts are more than the 1000 parts"),
    "huge": (json.dumps({"objects": [_obj(vertices=((0, 0), (2e4, 0), (0, 10)))]}), "10 m"),
    "units": (json.dumps({"units": "furlong", "objects": [_obj()]}), "units"),
    # valid as a polygon, but its solid would be pinched to a point at (0, 20)
    "hole-touching-outline": (json.dumps({"objects": [{
        "id": "ht", "vertices": [[0, 0], [40, 0], [40, 40], [0, 40]],
        "holes": [[[0, 20], [15, 10], [15, 30]]]}]}), "touches its outline or another hole"),
    # each hole out of place named, and how (all four were "its holes are not inside it,
    # or cross each other", wrong for a hole inside a hole)
    **{name: (json.dumps({"objects": [{
        "id": "h", "vertices": [[0, 0], [40, 0], [40, 30], [0, 30]], "holes": holes}]}), said)
       for name, holes, said in [
           ("hole-outside", [[[50, 5], [60, 5], [60, 15]]], "hole 0 is not inside its outline"),
           ("hole-along-outline", [[[0, 5], [10, 5], [10, 15], [0, 15]]],
            "hole 0 runs along its outline"),
           ("hole-in-a-hole", [[[5, 5], [35, 5], [35, 25], [5, 25]],
                               [[10, 10], [20, 10], [20, 20], [10, 20]]],
            "hole 1 lies inside hole 0"),
           ("holes-crossing", [[[5, 5], [20, 5], [20, 20], [5, 20]],
                               [[15, 10], [30, 10], [30, 25], [15, 25]]],
            "holes 0 and 1 cross each other")]},
}

def test_an_outline_the_fit_tolerance_collapses_is_named_by_its_file(tmp_path, capsys):
    """Found while planning, at the fit tolerance (a 1 um square): one line that names the
    file, as every other input error does, and no output folder."""
    src = tmp_path / "micron.json"
    src.write_text(json.dumps({"objects": [_obj(vertices=(
        (0, 0), (0.001, 0), (0.001, 0.001), (0, 0.001)))]}))
    assert main([str(src), "--out", str(tmp_path / "out")]) == EXIT_USAGE
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"make-gripper: error: {src}: object 'a': has fewer than 3 distinct, "
                   "non-collinear vertices at a fit tolerance of 0.01 mm"]
    assert not (tmp_path / "out").exists()


#: The cases whose message is about the bed, not about something in the file.
BED_NOT_FILE = {"more-than-the-bed"}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_one_line_exit_2_nothing_touched(case, tmp_path, capsys):
    text, expected = BAD[case]
    src = tmp_path / f"{case}.json"
    src.write_text(text)
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("precious")
    assert main([str(src), "--out", str(out)]) == EXIT_USAGE
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and expected in err and "Traceback" not in err
    if case not in BED_NOT_FILE:
        assert f"error: {src}: " in err  # the file first, as a compiler names it
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]
    assert (out / "keep.txt").read_text() == "precious"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([src.name, "out"])


def test_missing_file(tmp_path, capsys):
    assert main([str(tmp_path / "nope.json")]) == EXIT_USAGE
    assert "no such file" in capsys.readouterr().err


def test_out_that_is_a_file_is_refused_and_kept(tmp_path, capsys):
    target = tmp_path / "plan.json"
    target.write_text("mine")
    assert main(["2-triangles", "--out", str(target), "--budget", "4"]) == EXIT_USAGE
    assert "not a folder" in capsys.readouterr().err
    assert target.read_text() == "mine"


def test_out_that_cannot_be_made_is_one_line(tmp_path, capsys, no_planning):
    """A file where a folder would have to be: one line naming the folder asked for,
    said before planning (it came after six seconds of it), the file untouched."""
    blocker = tmp_path / "blocker"
    blocker.write_text("a file where a folder would have to be")
    code = main(["2-triangles", "--out", str(blocker / "deeper" / "o"), "--budget", "4"])
    assert code == EXIT_USAGE
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    # the folder asked for, not a staging one
    assert f"cannot write {blocker / 'deeper' / 'o'}: Not a directory" in err
    assert blocker.read_text().startswith("a file")


def test_a_folder_holding_an_input_or_foreign_files_is_refused_and_kept(tmp_path, capsys):
    """Writing replaces the folder as a whole: ``--out`` the input's own folder, or one of
    the user's (``--out .``), would delete what it holds. Refused, one line, untouched;
    a folder a run wrote is replaced (test above), an empty one written."""
    src = tmp_path / "mine"
    src.mkdir()
    (src / "set.json").write_text(json.dumps({"objects": [_obj()]}))
    (src / "notes.txt").write_text("precious")
    assert main([str(src / "set.json"), "--out", str(src), "--quiet"]) == EXIT_USAGE
    assert "holds the input set.json" in capsys.readouterr().err
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("precious")
    assert main([str(src / "set.json"), "--out", str(other), "--quiet"]) == EXIT_USAGE
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no make-gripper run wrote (notes.txt)" in err[0]
    assert sorted(p.name for p in src.iterdir()) == ["notes.txt", "set.json"]
    assert [p.name for p in other.iterdir()] == ["notes.txt"]
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main([str(src / "set.json"), "--out", str(empty), "--quiet", "--max-play",
                 "inf"]) == EXIT_OK
    assert (empty / "plan.json").exists()


def test_a_built_in_set_is_planned_beside_a_folder_of_its_name(tmp_path, monkeypatch):
    """Run again inside ``out/``, where a folder is named as the set (its earlier output),
    the name is the built-in set: it said "2-squares: is a folder, not a file"."""
    monkeypatch.chdir(tmp_path)
    assert main(["2-squares", "--out", "2-squares", "--quiet", "--max-play", "inf"]) == EXIT_OK
    assert main(["2-squares", "--quiet", "--max-play", "inf"]) == EXIT_OK
    plan = json.loads((tmp_path / "out" / "2-squares" / "plan.json").read_text())
    assert plan["name"] == "2-squares" and plan["immobilized"]


@pytest.mark.parametrize(("argv", "said"), [
    (["--bed", "huge"], "WxH"), (["--pin-diameter", "0"], "positive size in mm"),
    (["--height", "nan"], "positive size"), (["--clearance", "-0.1"], "size"),
    (["--no-such-option"], "unrecognized"),
    # a negative seed raised inside numpy (exit 1); the limits are said as they are
    (["--seed", "-1"], "from 0 to"), (["--budget", "1000000"], "from 1 to 999999"),
    (["--time-cap", "0"], "a time in seconds"),
    # argparse reads -1x5 as an option, not --bed's value: say how to give it
    (["--bed", "-1x5"], "is given as --bed=-1x5"), (["--out"], "expected one argument"),
    (["--height", "1e-9"], "below the 0.1 mm of one printed layer")])
def test_bad_option_is_one_line_exit_2(argv, said, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == EXIT_USAGE
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and argv[0] in err[0] and err[0].startswith("make-gripper: error:")
    assert said in err[0]


def test_plate_that_does_not_fit_the_bed_leaves_out_untouched(tmp_path, capsys):
    """An earlier run's folder (a plan.json of ours) is left as it was."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "plan.json").write_text(json.dumps({"format": "sgmo-plan"}))
    (out / "keep.txt").write_text("precious")
    code = main(["2-triangles", "--out", str(out), "--bed", "30x30", "--budget", "4"])
    assert code == EXIT_USAGE
    assert "mm that the 30 x 30 mm bed (--bed) leaves for parts" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt", "plan.json"]


@pytest.mark.parametrize(("argv", "said"), [
    (["--height", "300"], "the plate stands 304 mm high (4 mm of plate, and pins as tall as "
     "part 'triangle-1', 300 mm), above the 210 mm the printer builds (--bed 250x210x210); "
     "give the printer's --bed WxHxZ"),
    (["--height", "150", "--bed", "250x210x150"], "the plate stands 154 mm high"),
    (["--plate-thickness", "30", "--height", "200"], "stands 230 mm high (30 mm of plate,"),
    # the mount's hub thickens the plate below: 205 mm parts fit the plate, not the hub
    (["--height", "205", "--mount", "iso9409-50"], "mm of plate and hub, and pins"),
])
def test_a_plate_taller_than_the_printer_builds_is_refused_before_planning(
        argv, said, tmp_path, capsys, no_planning):
    """The pins rise as high as the parts: 300 mm parts make a plate no 210 mm printer
    builds (it was written, for the slicer to refuse)."""
    code = main(["2-triangles", "--out", str(tmp_path / "out"), *argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == EXIT_USAGE and len(err) == 1 and said in err[0], err
    assert not (tmp_path / "out").exists()


def test_a_bed_given_without_its_height_is_not_checked_for_it(tmp_path, no_planning):
    """``--bed WxH``: the printer's height is not known, so tall parts go on to planning;
    ``--height 205`` alone fits the default 210 mm."""
    for argv in (["--height", "300", "--bed", "250x210"], ["--height", "205"]):
        with pytest.raises(AssertionError, match="planned before the refusal"):
            main(["2-triangles", "--out", str(tmp_path / "out"), *argv])


def test_simulate_without_mujoco_is_refused_before_planning(tmp_path, capsys, monkeypatch,
                                                             no_planning):
    """``--simulate`` where MuJoCo is not installed: one line saying how to install it,
    before planning (it came once the plan was made), nothing written."""
    import importlib.util

    find_spec = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "mujoco" else find_spec(name, *a))
    code = main(["2-squares", "--out", str(tmp_path / "out"), "--simulate"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == EXIT_USAGE and len(err) == 1
    assert "the simulation needs MuJoCo: pip install '.[sim]'" in err[0]
    assert not (tmp_path / "out").exists()


def test_a_plate_thinner_than_its_engraving_is_refused_before_planning(tmp_path, capsys,
                                                                        monkeypatch,
                                                                        no_planning):
    """--plate-thickness 0.3 with the 0.4 mm engraving: one line saying how to fix it, and
    no planning (it was refused only once the plan was made)."""
    code = main(["2-squares", "--out", str(tmp_path / "out"), "--plate-thickness", "0.3"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == EXIT_USAGE and len(err) == 1
    assert "a 0.3 mm plate is too thin for its 0.4 mm deep engraving" in err[0]
    assert not (tmp_path / "out").exists()
    monkeypatch.undo()
    assert main(["2-squares", "--out", str(tmp_path / "out"), "--plate-thickness", "0.3",
                 "--no-engrave", "--max-play", "inf"]) == EXIT_OK


def test_readme_quick_start_is_two_commands():
    readme = (Path(__file__).parent.parent / "README.md").read_text()
    start = readme.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    block = start.split("```", 2)[1]
    commands = [ln for ln in block.splitlines()[1:] if ln.strip()]
    assert len(commands) == 2
    assert "make-gripper" in commands[0] and "pytest" in commands[1]


def test_report_drawn_in_turn_where_fork_is_not_used(tmp_path, monkeypatch):
    """Off Linux (where nothing forks: sgmo.lanes.forks) the fixture is built, the report
    drawn and the plan's side computations made in the main process; the same plan and
    the same solids and preview as forked."""
    import sgmo.lanes

    forked = tmp_path / "forked"
    assert main([SET, "--out", str(forked), "--quiet", "--budget", "4"]) == EXIT_OK
    monkeypatch.setattr(sgmo.lanes, "forks", lambda: False)
    out = tmp_path / "serial"
    assert main([SET, "--out", str(out), "--quiet", "--budget", "4"]) == EXIT_OK
    for name in FILES:
        assert (out / name).stat().st_size > 0
    plans = [json.loads((o / "plan.json").read_text()) for o in (out, forked)]
    assert without_timings(plans[0]) == without_timings(plans[1])
    for name in ("plate.stl", "gripper.3mf", "preview.png", "report.svg"):
        assert (out / name).read_bytes() == (forked / name).read_bytes(), name


def test_progress_shows_only_after_a_second_and_says_the_budget_used(capsys):
    from cli import _Progress

    progress = _Progress()
    progress(1, float("inf"), 10, 100)
    assert capsys.readouterr().err == ""  # a quick search prints nothing
    progress.start -= 2.0
    progress(3, 7, 50, 100)
    progress.done()
    line = capsys.readouterr().err
    assert "3 arrangements scored, best 7 pins, budget 50 % used" in line and line.endswith("\n")


def test_the_play_line_of_a_plan_not_held_claims_no_hold_and_no_negative_distance():
    """A plan not held (its 'held' line says why) was summarised as "HELD, LOOSER THAN
    --max-play", and a contact that slides off its edge as "-260.93 mm from" its corner."""
    from types import SimpleNamespace

    from fixtures import summary

    plan = SimpleNamespace(max_play_limit=1.0, tight=False, held=False, max_point=544.2,
                           slip_margin=-260.93, corner_allowance=0.4)
    assert summary._limit(plan) == " (LOOSER THAN --max-play: 544.20 mm against 1 mm)"
    assert summary._slip(plan) == ("A CONTACT CAN SLIDE OFF ITS EDGE within that play "
                                   "(260.93 mm past its corner)")
    held = SimpleNamespace(**{**vars(plan), "held": True, "slip_margin": 0.1})
    assert summary._limit(held).startswith(" (HELD, LOOSER THAN --max-play")
    assert "(0.10 mm from it)" in summary._slip(held)


def test_parts_the_greedy_lays_too_big_for_the_bed_are_searched_until_they_fit(tmp_path):
    """Four 110 x 90 mm plates: the paper's greedy lays them 200 x 220 mm, too deep for the
    250 x 210 mm bed, and its cost used the whole budget, so no other arrangement was
    tried and the run was refused (exit 2). Where the greedy does not fit, the lanes get
    the budget after it, and one lays the plates 2 x 2: held, written, the plate on the
    bed."""
    plate = [[0, 0], [110, 0], [110, 90], [0, 90]]
    (tmp_path / "plates.json").write_text(json.dumps(
        {"objects": [{"id": f"p{k}", "vertices": plate} for k in range(4)]}))
    out = tmp_path / "o"
    assert main([str(tmp_path / "plates.json"), "--out", str(out), "--quiet"]) == EXIT_OK
    size = np.ptp(trimesh.load_mesh(out / "plate.stl").bounds, axis=0)
    assert size[0] <= 250.0 and size[1] <= 210.0
    assert json.loads((out / "plan.json").read_text())["held"]
