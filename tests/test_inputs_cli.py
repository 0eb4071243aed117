"""CAD files through the CLI: FILE[:COUNT] on the command line and ``file`` entries in a
set JSON give the same parts, and what is read comes back in plan.json and the STLs."""

import json
import shutil
from pathlib import Path

import ezdxf
import numpy as np
import pytest
import trimesh

from cli import EXIT_NOT_IMMOBILIZED, EXIT_OK, EXIT_USAGE, build_parser, load_input, main
from sgmo.errors import InputError
from sgmo.inputs import load_object_set, read_file

from .verify import verify_plan

CAD = Path(__file__).parent / "data" / "cad"


def test_files_and_counts_on_the_command_line(tmp_path):
    """Two-parts.svg (ids from the file) and two nuts: every part held, the nut's hole
    cut through its STL and listed in plan.json."""
    out = tmp_path / "o"
    code = main([str(CAD / "two-parts.svg"), f"{CAD / 'nut.stl'}:2", "--out", str(out),
                 "--quiet", "--max-play", "inf"])
    assert code == EXIT_OK
    plan = json.loads((out / "plan.json").read_text())
    ids = [o["id"] for o in plan["objects"]]
    assert ids == ["rounded-triangle", "tab", "nut-1", "nut-2"]
    nut = next(o for o in plan["objects"] if o["id"] == "nut-1")
    assert len(nut["holes"]) == 1 and nut["height"] == 6.0
    mesh = trimesh.load_mesh(out / "objects" / "nut-1.stl")
    assert mesh.is_watertight
    # a hexagon of side 10 with a 63-gon hole, 6 mm tall: the hole is cut through
    assert mesh.volume < 0.95 * 6.0 * 1.5 * 3**0.5 * 100


def test_a_set_json_names_files_relative_to_itself(tmp_path):
    for name in ("nut.stl", "two-parts.svg"):
        shutil.copy(CAD / name, tmp_path / name)
    (tmp_path / "set.json").write_text(json.dumps({"units": "mm", "height": 8, "objects": [
        {"id": "nut", "file": "nut.stl", "count": 2},
        {"id": "plate", "file": "two-parts.svg"}]}))
    out = tmp_path / "o"
    # names and paths only: the paper's objective, quicker than tightening 4 parts
    assert main([str(tmp_path / "set.json"), "--out", str(out), "--quiet",
                 "--max-play", "inf"]) == EXIT_OK
    ids = [o["id"] for o in json.loads((out / "plan.json").read_text())["objects"]]
    # the entry's id is never dropped: a file of several parts prefixes their own names
    assert ids == ["nut-1", "nut-2", "plate-rounded-triangle", "plate-tab"]


def test_a_set_entry_id_names_its_parts_whatever_the_file_names(tmp_path):
    """A file entry's id names its parts: an SVG whose one shape has ``id="r"`` given with
    ``count: 2`` is ``bracket-1``, ``bracket-2`` (it was ``r-1``, ``r-2``), and two
    entries of one two-part file (at two heights) do not clash (``duplicate id``)."""
    shutil.copy(CAD / "two-parts.svg", tmp_path / "two-parts.svg")
    (tmp_path / "one.svg").write_text(
        '<svg xmlns="http://www.w3.org/2000/svg" width="60mm" height="40mm" '
        'viewBox="0 0 60 40"><rect id="r" x="5" y="5" width="30" height="20"/></svg>')
    (tmp_path / "set.json").write_text(json.dumps({"objects": [
        {"id": "bracket", "file": "one.svg", "count": 2},
        {"id": "low", "file": "two-parts.svg", "height": 3},
        {"id": "high", "file": "two-parts.svg", "height": 6}]}))
    parts = load_object_set([tmp_path / "set.json"]).parts
    assert [p.id for p in parts] == ["bracket-1", "bracket-2", "low-rounded-triangle",
                                     "low-tab", "high-rounded-triangle", "high-tab"]
    assert [p.height for p in parts[2:]] == [3, 3, 6, 6]


def test_a_set_json_with_a_byte_order_mark_is_read(tmp_path):
    """Windows editors start a UTF-8 file with a byte-order mark, which JSON itself
    forbids: the set is read as without it."""
    square = [[0, 0], [20, 0], [20, 20], [0, 20]]
    text = json.dumps({"units": "mm", "objects": [{"id": "a", "vertices": square}]})
    (tmp_path / "set.json").write_bytes(b"\xef\xbb\xbf" + text.encode())
    objects = load_input([str(tmp_path / "set.json")], build_parser().parse_args([]))
    assert [p.id for p in objects.parts] == ["a"]
    assert objects.parts[0].polygon.area == pytest.approx(400.0)


def test_a_box_with_a_round_hole_in_its_middle_is_held(tmp_path):
    """A 40 x 30 mm box with a 48-gon hole of radius 6 at its centre, from an STL (float32
    vertices). Pins in the hole push through its centre and cannot stop the box turning;
    an outer pin that equilibrium places where it has no torque about the hole keeps the
    LP's round-off of one (6e-7 of a unit row), which must not count as a grip (it was
    planned as one, exit 3: not held)."""
    from shapely.geometry import Polygon as ShapelyPolygon

    hole = [(20 + 6 * np.cos(a), 15 + 6 * np.sin(a)) for a in np.arange(48) * np.pi / 24]
    box = ShapelyPolygon([(0, 0), (40, 0), (40, 30), (0, 30)], [hole])
    trimesh.creation.extrude_polygon(box, 6.0).export(tmp_path / "box.stl")
    out = tmp_path / "o"
    assert main([str(tmp_path / "box.stl"), "--out", str(out), "--quiet"]) == EXIT_OK
    plan = json.loads((out / "plan.json").read_text())
    assert plan["held"] and plan["verification"]["margin"] > 1e-3
    verdict = verify_plan(plan)
    assert verdict.immobilized and verdict.sound, verdict.problems


def test_a_crescent_sampled_at_a_tenth_of_a_mm_is_held(tmp_path):
    """A crescent (a 20 mm disc less a 14 mm one 9 mm off its centre) as a JSON polygon of
    about 1400 vertices, chords of 0.1 mm. Its near-collinear vertices were dropped one
    at a time against their current neighbours, so the arcs came out as 3.3 mm chords
    0.07 mm off them, too long for points on a curve and too short for stretches: not
    held (exit 3, "its edges are too short for the pins"). Now the arcs keep chords
    within the fit tolerance of every vertex given, and pins hold it on its curves."""
    import shapely

    crescent = shapely.Point(0, 0).buffer(20, quad_segs=314).difference(
        shapely.Point(9, 0).buffer(14, quad_segs=220))
    vertices = np.round(np.asarray(crescent.exterior.coords)[:-1], 4).tolist()
    (tmp_path / "crescent.json").write_text(json.dumps(
        {"units": "mm", "objects": [{"id": "crescent", "vertices": vertices}]}))
    out = tmp_path / "o"
    assert main([str(tmp_path / "crescent.json"), "--out", str(out), "--quiet",
                 "--max-play", "inf"]) == EXIT_OK
    plan = json.loads((out / "plan.json").read_text())
    assert plan["held"] and len(vertices) > 1000
    verdict = verify_plan(plan)
    assert verdict.immobilized and verdict.sound, verdict.problems


def test_an_unsupported_file_is_one_line_and_touches_nothing(tmp_path, capsys):
    bad = tmp_path / "part.xyz"
    bad.write_text("0 0 0\n")
    out = tmp_path / "o"
    assert main([str(bad), "--out", str(out)]) == EXIT_USAGE
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unsupported format" in err[0] and not out.exists()


@pytest.mark.parametrize("tail", ["-1", "abc", "", "2.5", "\u00b2"])
def test_a_count_that_is_no_whole_number_is_named(tail, tmp_path, capsys):
    """``nut.stl:-1`` and ``nut.stl:abc`` said "no such file" of a file that is there (and
    ``:\u00b2``, a digit to str.isdigit, crashed in int()): the count is named, as for
    ``:0``."""
    spec = f"{CAD / 'nut.stl'}:{tail}"
    out = tmp_path / "o"
    assert main([spec, "--out", str(out)]) == EXIT_USAGE
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and not out.exists()
    assert err[0].endswith(f"{spec}: the count after ':' must be a whole number, 1 or more, "
                           f"not {tail!r}")


def test_a_file_name_with_a_colon_is_a_file_like_any_other(tmp_path):
    """``v2:nut.stl`` is a file even where ``v2`` is one too, and takes a count."""
    (tmp_path / "v2").write_text("not the part")
    shutil.copy(CAD / "nut.stl", tmp_path / "v2:nut.stl")
    for spec, ids in ((tmp_path / "v2:nut.stl", ["v2:nut"]),
                      (f"{tmp_path / 'v2:nut.stl'}:2", ["v2:nut-1", "v2:nut-2"])):
        assert [p.id for p in load_object_set([spec]).parts] == ids


@pytest.mark.parametrize(("entry", "problem"), [
    ({"id": "x", "file": "other.json"},
     "object 'x': 'file' 'other.json' names a JSON file: a set's 'file' must be a DXF, SVG or "
     "mesh file, not another JSON set"),
    ({"id": "d", "file": str(CAD / "disc.dxf"), "vertices": [[0, 0], [1, 0], [0, 1]]},
     "object 'd': gives both 'file' and 'vertices'"),
    ({"id": "d", "file": str(CAD / "disc.dxf"), "holes": []},
     "object 'd': gives both 'file' and 'holes'"),
], ids=["json-in-json", "file-and-vertices", "file-and-holes"])
def test_a_set_object_naming_a_file_is_checked(entry, problem, tmp_path, capsys):
    """A set's ``file`` naming another set said "unsupported format '.json' (use JSON
    ...)"; ``vertices`` or ``holes`` beside a ``file`` were silently dropped."""
    (tmp_path / "other.json").write_text(json.dumps({"objects": [
        {"id": "a", "vertices": [[0, 0], [20, 0], [0, 20]]}]}))
    (tmp_path / "set.json").write_text(json.dumps({"objects": [entry]}))
    out = tmp_path / "o"
    assert main([str(tmp_path / "set.json"), "--out", str(out), "--quiet"]) == EXIT_USAGE
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and problem in err[0] and not out.exists()


def test_a_json_set_beside_cad_files_is_refused_in_its_own_words(tmp_path, capsys):
    """``make-gripper set.json part.dxf`` said "unsupported format '.json' (use JSON ...)"."""
    (tmp_path / "set.json").write_text(json.dumps({"objects": [
        {"id": "a", "vertices": [[0, 0], [20, 0], [0, 20]]}]}))
    out = tmp_path / "o"
    assert main([str(tmp_path / "set.json"), str(CAD / "disc.dxf"), "--out", str(out),
                 "--quiet"]) == EXIT_USAGE
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "a JSON set is read alone" in err[0] and not out.exists()


def test_read_file_of_a_json_set_points_at_load_object_set(tmp_path):
    """``read_file(set.json)`` said "unsupported format '.json' (use JSON or ...)"."""
    (tmp_path / "set.json").write_text(json.dumps({"objects": []}))
    with pytest.raises(InputError, match="is an object-set JSON, which load_object_set reads"):
        read_file(tmp_path / "set.json")


def test_a_disc_alone_is_held_by_three_pins_up_to_its_rotation(tmp_path):
    """A CIRCLE entity: no straight edge at all; three pins on the curve hold it, its
    rotation (which moves no material) left out, and plan.json says so."""
    out = tmp_path / "o"
    assert main([str(CAD / "disc.dxf"), "--out", str(out), "--quiet"]) == EXIT_OK
    plan = json.loads((out / "plan.json").read_text())
    assert len(plan["fingers"]) == 3 and plan["held"]
    assert plan["objects"][0]["held_up_to"] == "rotation"
    assert plan["verification"]["rank"] == 3


def test_the_cad_mix_plans_from_its_json_and_from_the_command_line(tmp_path):
    """The shared cad-mix.json names link.dxf x2, nut.stl x2 and disc.dxf (paths relative
    to itself); the same files on the command line give the same parts, by id, outline
    and holes (not height: the nuts are as tall as their mesh in the JSON, which sets the
    height of the parts without their own, and as ``--height``, which sets every part's,
    on the command line). The JSON's plan is held within the default play limit, and
    verified from plan.json alone."""
    mix = json.loads((CAD / "cad-mix.json").read_text())
    out = tmp_path / "a"
    assert main([str(CAD / "cad-mix.json"), "--out", str(out), "--quiet"]) == EXIT_OK
    plan = json.loads((out / "plan.json").read_text())
    assert plan["held"] and plan["play"]["within_limit"]
    verdict = verify_plan(plan)
    assert verdict.immobilized and verdict.sound, verdict.problems
    files = [f"{CAD / o['file']}:{o.get('count', 1)}" for o in mix["objects"]]
    height = ["--height", str(mix["height"])] if "height" in mix else []
    parser = build_parser()
    from_json = load_input([str(CAD / "cad-mix.json")],
                           parser.parse_args([str(CAD / "cad-mix.json")]))
    from_files = load_input(files, parser.parse_args([*files, *height]))
    assert [p.id for p in from_json.parts] == [p.id for p in from_files.parts] \
        == [o["id"] for o in plan["objects"]]
    for a, b in zip(from_json.parts, from_files.parts, strict=True):
        assert np.array_equal(a.polygon.vertices, b.polygon.vertices)
        assert len(a.holes) == len(b.holes)
        assert all(np.array_equal(h, k) for h, k in zip(a.holes, b.holes, strict=True))


@pytest.mark.parametrize("twin", sorted(CAD.glob("*.twin.json")), ids=lambda p: p.stem)
def test_each_finely_sampled_twin_plans_and_verifies(twin, tmp_path):
    """The shared twins (the CAD outlines sampled finely, as polygon JSON): held and
    verified, on the paper's objective (the CAD files themselves plan at the default)."""
    out = tmp_path / "o"
    assert main([str(twin), "--out", str(out), "--quiet", "--max-play", "inf"]) == EXIT_OK
    verdict = verify_plan(json.loads((out / "plan.json").read_text()))
    assert verdict.immobilized and verdict.sound, verdict.problems


def test_a_height_a_set_gives_a_mesh_makes_it_a_prism_of_that_height(tmp_path):
    """A set's object ``height`` on a mesh file is ``--height`` for that object: a prism
    of the outline that tall, the plan's part and its file alike (the file kept the
    mesh's 10 mm while the plan and the pins took 5); without one, the real part."""
    from sgmo.inputs import load_object_set

    trimesh.creation.box(extents=(30, 20, 10)).export(tmp_path / "box.stl")
    (tmp_path / "set.json").write_text(json.dumps({"objects": [
        {"id": "low", "file": "box.stl", "height": 5}, {"id": "own", "file": "box.stl"}]}))
    low, own = load_object_set([tmp_path / "set.json"]).parts
    assert (low.height, low.solid) == (5, None)
    assert own.height == pytest.approx(10.0) and own.solid is not None


def test_a_mesh_part_comes_out_as_the_real_part_not_a_prism(tmp_path):
    """A 30x20x10 box with a 4 mm knob on top: the part's STL and the 3MF carry the knob
    (the real volume, 14 mm tall), the plan holds it by its silhouette."""
    box = trimesh.creation.box(extents=(30, 20, 10))
    knob = trimesh.creation.cylinder(radius=5, height=4)
    knob.apply_translation([0, 0, 7])
    part = trimesh.boolean.union([box, knob], engine="manifold")
    part.export(tmp_path / "knob.stl")
    out = tmp_path / "o"
    assert main([str(tmp_path / "knob.stl"), "--out", str(out), "--quiet"]) == EXIT_OK
    written = trimesh.load_mesh(out / "objects" / "knob.stl")
    assert written.is_watertight
    assert abs(written.volume - part.volume) < 1e-3 * part.volume
    assert abs(written.extents[2] - 14.0) < 1e-6  # a prism would be 6000 mm^3 x 14 mm
    scene = trimesh.load(out / "gripper.3mf")
    assert any(abs(g.volume - part.volume) < 1e-3 * part.volume
               for g in scene.geometry.values())


def test_an_open_scan_comes_out_as_the_prism_of_its_outline(tmp_path):
    """A cup with no lid (an open mesh manifold3d will not close) beside a box: the plan
    holds both by their silhouettes, and the cup's file is the closed prism of its outline
    (the real part cannot be written as a closed solid), not a crash."""
    cup = trimesh.creation.cylinder(radius=10.0, height=5.0, sections=128)
    cup.update_faces(cup.face_normals[:, 2] < 0.5)
    assert not cup.is_watertight
    cup.export(tmp_path / "cup.stl")
    trimesh.creation.box(extents=(30, 20, 5)).export(tmp_path / "box.stl")
    out = tmp_path / "o"
    code = main([str(tmp_path / "cup.stl"), str(tmp_path / "box.stl"), "--out", str(out),
                 "--quiet", "--max-play", "inf"])
    assert code == EXIT_OK
    written = trimesh.load_mesh(out / "objects" / "cup.stl")
    assert written.is_watertight
    assert written.extents == pytest.approx((20.0, 20.0, 5.0), abs=1e-3)
    # the disc's prism, less its engraved id
    assert 0.95 < written.volume / (np.pi * 10.0**2 * 5.0) < 1.0
    verdict = verify_plan(json.loads((out / "plan.json").read_text()))
    assert verdict.immobilized and verdict.sound, verdict.problems


MF = Path(__file__).parent / "data" / "3mf"


@pytest.mark.parametrize(("sources", "ids"), [
    (["xform.3mf"], ["xform-1", "xform-2", "xform-3"]),  # one object, three build items
    (["inch.3mf", "cm.3mf"], ["inch", "cm"]),  # each file's one object is "1"
])
def test_3mf_objects_are_named_by_their_file_not_their_resource_number(sources, ids):
    """A 3MF numbers its objects ("1", "2", ...): copies of one in the build, or two files
    given together, were refused as "object '1': duplicate id"."""
    assert [p.id for p in load_object_set([str(MF / s) for s in sources]).parts] == ids


def test_a_set_names_the_copies_of_a_3mf_by_its_own_id(tmp_path):
    """``{"id": "box", "file": ..., "count": 2}`` gave "1-1" and "1-2"."""
    shutil.copy(MF / "cm.3mf", tmp_path)
    (tmp_path / "set.json").write_text(json.dumps({"objects": [
        {"id": "box", "file": "cm.3mf", "count": 2}]}))
    assert [p.id for p in load_object_set([str(tmp_path / "set.json")]).parts] == \
        ["box-1", "box-2"]


@pytest.mark.parametrize(("data", "problem"), [
    ({"unit": "in", "objects": [{"id": "a", "vertices": [[0, 0], [40, 0], [0, 40]]}]},
     "unknown key 'unit' (did you mean 'units'?)"),
    ({"objects": [{"id": "a", "vertices": [[0, 0], [40, 0], [0, 40]], "hole": []}]},
     "object 'a': unknown key 'hole' (did you mean 'holes'?)"),
    ({"objects": [{"id": "a", "vertices": [[0, 0], [40, 0], [0, 40]], "Height": 3}]},
     "object 'a': unknown key 'Height' (did you mean 'height'?)"),
    ({"objects": [{"id": "a", "vertices": [[0, 0], [40, 0], [0, 40]], "count": 0}]},
     "object 'a': 'count' must be a whole number from 1, not 0"),
], ids=["unit", "hole", "Height", "count-0"])
def test_a_key_the_format_does_not_have_is_named(data, problem, tmp_path, capsys):
    """A misspelt key was ignored: '"unit": "in"' planned a part 25.4 times too small,
    '"hole"' one without its hole, both held, exit 0."""
    (tmp_path / "set.json").write_text(json.dumps(data))
    out = tmp_path / "o"
    assert main([str(tmp_path / "set.json"), "--out", str(out), "--quiet"]) == EXIT_USAGE
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and problem in err[0] and not out.exists()


def test_count_copies_an_object_given_by_its_vertices(tmp_path):
    """'count' beside 'vertices' was ignored (one part for three); it copies the object
    as it copies a file's, ids 'a-1', 'a-2', 'a-3'; keys starting with '_' are comments."""
    (tmp_path / "set.json").write_text(json.dumps({"_note": "three of one", "objects": [
        {"id": "a", "vertices": [[0, 0], [30, 0], [30, 30], [0, 30]], "count": 3}]}))
    assert [p.id for p in load_object_set([tmp_path / "set.json"]).parts] == [
        "a-1", "a-2", "a-3"]


@pytest.mark.parametrize(("argv", "problem"), [
    (["2-squares", str(CAD / "nut.stl")],
     "2-squares: is a built-in set, which is planned alone"),
    (["2-squares", "--pin-diameter", "200"],
     "the plate's border (--margin 6, --pin-diameter 200, --clearance 0.2 mm, each side) "
     "leaves no room for parts"),
], ids=["builtin-and-file", "border-fills-the-bed"])
def test_options_and_sources_that_cannot_be_met_are_named(argv, problem, tmp_path, capsys):
    out = tmp_path / "o"
    assert main([*argv, "--out", str(out), "--quiet"]) == EXIT_USAGE
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and problem in err[0] and not out.exists()


def test_a_pin_too_thin_to_print_is_refused(tmp_path, capsys):
    """--pin-diameter 0.001 planned 1 um pins and called the set held."""
    out = tmp_path / "o"
    with pytest.raises(SystemExit) as info:
        main(["2-squares", "--pin-diameter", "0.001", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert info.value.code == EXIT_USAGE and not out.exists()
    assert len(err) == 1 and "'0.001' mm cannot be printed as a pin: give 1 mm or more" in err[0]


def test_a_folder_named_as_a_set_file_is_called_a_folder(tmp_path, capsys):
    (tmp_path / "parts").mkdir()
    (tmp_path / "set.json").write_text(json.dumps({"objects": [{"id": "x", "file": "parts"}]}))
    out = tmp_path / "o"
    assert main([str(tmp_path / "set.json"), "--out", str(out), "--quiet"]) == EXIT_USAGE
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].endswith("parts: is a folder, not a file")


@pytest.mark.parametrize(("name", "content", "argv_of", "problem"), [
    ("latin1.json", b'{"objects": [{"id": "caf\xe9", "vertices": [[0,0],[30,0],[0,30]]}]}',
     lambda p: [str(p)], "is not UTF-8 text (byte 25 is 0xe9)"),
    ("nut.stl", (CAD / "nut.stl").read_bytes(), lambda p: [str(p), f"{p}:2"],
     "is given twice: for copies of its parts give "),
], ids=["not-utf8", "file-twice"])
def test_an_input_read_wrongly_says_how_to_read_it_right(name, content, argv_of, problem,
                                                           tmp_path, capsys):
    """A Latin-1 JSON said 'cannot read the file (UnicodeDecodeError)'; one file given
    twice said 'duplicate id' of a part."""
    path = tmp_path / name
    path.write_bytes(content)
    out = tmp_path / "o"
    assert main([*argv_of(path), "--out", str(out), "--quiet"]) == EXIT_USAGE
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and problem in err[0] and not out.exists()
    if name == "nut.stl":
        assert err[0].endswith(f"{path}:3")


def test_files_may_come_after_options(tmp_path):
    """``make-gripper nut.stl --quiet disc.dxf``: argparse took the second file for an
    unrecognised argument (exit 2)."""
    out = tmp_path / "o"
    assert main([str(CAD / "nut.stl"), "--quiet", "--max-play", "inf", str(CAD / "disc.dxf"),
                 "--out", str(out)]) == EXIT_OK
    plan = json.loads((out / "plan.json").read_text())
    assert [o["id"] for o in plan["objects"]] == ["nut", "disc"]


def test_units_apply_to_the_files_that_state_none(tmp_path, capsys):
    """``--units in``: an STL of a 3 x 2 box, in inches, is planned as 76.2 x 50.8 mm,
    and a unit no reader knows is refused by the command line in one line."""
    stl = tmp_path / "plate.stl"
    trimesh.creation.box(extents=(3.0, 2.0, 0.5)).export(stl)
    out = tmp_path / "o"
    assert main([str(stl), "--units", "in", "--out", str(out), "--quiet"]) == EXIT_OK
    plan = json.loads((out / "plan.json").read_text())
    (part,) = plan["objects"]
    xy = np.array(part["vertices"])
    # its area and perimeter: the pose may turn it
    nxt = np.roll(xy, -1, axis=0)
    edges = np.linalg.norm(nxt - xy, axis=1)
    area = 0.5 * abs(np.sum(xy[:, 0] * nxt[:, 1] - xy[:, 1] * nxt[:, 0]))
    assert (area, edges.sum()) == pytest.approx((76.2 * 50.8, 2 * (76.2 + 50.8)), rel=1e-9)
    assert verify_plan(plan).immobilized
    capsys.readouterr()
    with pytest.raises(SystemExit) as stop:
        build_parser().parse_args([str(stl), "--units", "ft"])
    assert stop.value.code == EXIT_USAGE
    said = capsys.readouterr().err.strip().splitlines()
    assert len(said) == 1 and "--units" in said[0] and "'ft'" in said[0], said


def test_parts_too_small_from_a_file_without_units_suggest_units(tmp_path, capsys):
    """An STL of a 3 x 2 box drawn in inches, read as mm: a 3 x 2 mm part that no pin
    holds (exit 3), which the summary says may be a unit the file did not state, and
    how to give it; a DXF stating mm, of a part as small, gets no such note."""
    stl = tmp_path / "plate.stl"
    trimesh.creation.box(extents=(3.0, 2.0, 0.5)).export(stl)
    assert main([str(stl), "--out", str(tmp_path / "o")]) == EXIT_NOT_IMMOBILIZED
    notes = [line for line in capsys.readouterr().out.splitlines() if "--units in" in line]
    assert notes == ["note          plate.stl states no unit of length and was read in mm: "
                     "if drawn in inches or cm, give --units in or --units cm"]
    doc = ezdxf.new("R2010")
    doc.header["$INSUNITS"] = 4
    doc.modelspace().add_lwpolyline([(0, 0), (3, 0), (3, 2), (0, 2)], close=True)
    doc.saveas(tmp_path / "small.dxf")
    assert main([str(tmp_path / "small.dxf"), "--out", str(tmp_path / "p")]) == \
        EXIT_NOT_IMMOBILIZED
    assert "--units" not in capsys.readouterr().out


def test_a_part_too_thin_is_named_by_the_one_file_it_came_from(tmp_path):
    """Of two files, the one whose part is too thin to print is the one named, with its
    height in mm as measured (it named every file given, and 0.04999999888241291)."""
    trimesh.creation.box(extents=(30.0, 20.0, 10.0)).export(tmp_path / "block.stl")
    trimesh.creation.box(extents=(30.0, 20.0, 0.05)).export(tmp_path / "foil.stl")
    with pytest.raises(InputError) as err:
        load_object_set([str(tmp_path / "block.stl"), str(tmp_path / "foil.stl")])
    assert str(err.value) == (f"{tmp_path / 'foil.stl'}: object 'foil': height 0.05 mm is "
                              "below the 0.1 mm of one printed layer, which a pin needs to "
                              "stand on")


def test_parts_of_two_files_that_share_a_name_are_both_planned(tmp_path):
    """Two 3MF exports of one tool name their objects alike (trimesh: ``geometry_0``):
    they were refused as "duplicate id"; the later file's part is ``geometry_0-2`` now,
    given on the command line or named by a set, the summary says so, and the set is
    planned and held."""
    for name, extents in (("lid", (30.0, 20.0, 10.0)), ("base", (25.0, 15.0, 8.0))):
        trimesh.creation.box(extents=extents).export(tmp_path / f"{name}.3mf")
    files = [str(tmp_path / "lid.3mf"), str(tmp_path / "base.3mf")]
    objects = load_object_set(files)
    assert [p.id for p in objects.parts] == ["geometry_0", "geometry_0-2"]
    assert objects.healed == ("base.3mf: its part 'geometry_0' is 'geometry_0-2', as an "
                              "earlier file has one of that name",)
    out = tmp_path / "o"
    assert main([*files, "--out", str(out), "--quiet", "--max-play", "inf"]) == EXIT_OK
    plan = json.loads((out / "plan.json").read_text())
    assert sorted(plan["part_files"]) == ["geometry_0", "geometry_0-2"]
    # the same from a set that names the files (the ids it gives itself are its own)
    (tmp_path / "set.json").write_text(json.dumps({"objects": [{"file": "lid.3mf"},
                                                               {"file": "base.3mf"}]}))
    assert [p.id for p in load_object_set([str(tmp_path / "set.json")]).parts] == \
        ["geometry_0", "geometry_0-2"]
