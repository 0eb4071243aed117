import dataclasses
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET

import pytest

from fixtures.report import RunInfo, write_report

INFO = RunInfo({"pin diameter": "5 mm"}, {"plan": 0.5})


@pytest.fixture(scope="module")
def report(default_plan, default_fixture, tmp_path_factory):
    folder = tmp_path_factory.mktemp("report")
    write_report(default_plan, default_fixture, INFO, svg=folder / "r.svg", pdf=folder / "r.pdf",
                 png=folder / "preview.png")
    return folder


@pytest.fixture(scope="module")
def squares():
    from fixtures import FixtureOptions, build_fixture
    from sgmo.planner import plan_object_set
    from sgmo.sets import builtin_set

    plan = plan_object_set(builtin_set("20-squares"))
    return plan, build_fixture(plan, options=FixtureOptions(mount="iso9409-50"))


def _pages(path) -> int:
    return len(re.findall(rb"/Type\s*/Page(?!s)", path.read_bytes()))


def test_svg_has_one_mark_per_finger(report, default_plan):
    root = ET.parse(report / "r.svg").getroot()
    ids = [e.get("id") for e in root.iter() if (e.get("id") or "").startswith("finger-")]
    assert sorted(ids) == sorted(f"finger-{k}" for k in range(len(default_plan.fingers)))


def test_each_part_is_drawn_at_its_farthest_play(report, default_plan):
    """The legend states the magnification; each part's worst point is labelled with its
    point play."""
    svg = (report / "r.svg").read_text()
    scale = re.search(r"farthest play drawn x([0-9.]+)", svg)
    assert scale and float(scale.group(1)) >= 1
    for o in default_plan.objects:
        assert f">{default_plan.point_play[o.id]:.2f}<" in svg, o.id


def test_pdf_has_two_pages(report):
    assert _pages(report / "r.pdf") == 2


def test_twenty_parts_with_a_mount_take_two_identical_pages(squares, tmp_path):
    plan, fixture = squares
    for run in ("a", "b"):
        write_report(plan, fixture, INFO, svg=tmp_path / f"{run}.svg", pdf=tmp_path / f"{run}.pdf")
    assert _pages(tmp_path / "a.pdf") <= 2
    assert (tmp_path / "a.pdf").read_bytes() == (tmp_path / "b.pdf").read_bytes()


def test_twenty_triangles_at_the_most_pins_take_two_pages_and_list_every_pin(tmp_path):
    """Issue 15: sets of up to 20 parts report on two pages. 20 triangles at the 1 mm play
    limit is the built-in set with the most pins (37, 7 of them in notches: 44 finger
    rows); with the mount its settings table has the hardware lines too. Every pin's row
    is on page 2, and no table was dropped to get there."""
    from cli import build_parser, fixture_options, plan_options, print_settings
    from fixtures import build_fixture
    from sgmo.planner import plan_object_set
    from sgmo.sets import builtin_set

    args = build_parser().parse_args(["20-triangles", "--mount", "iso9409-50"])
    plan = plan_object_set(builtin_set("20-triangles"), options=plan_options(args))
    assert len(plan.fingers) >= 37
    fixture = build_fixture(plan, options=fixture_options(args))
    info = RunInfo(print_settings(args), {"plan": 4.5, "fixture (solids)": 0.6})
    write_report(plan, fixture, info, svg=tmp_path / "r.svg", pdf=tmp_path / "r.pdf")
    assert _pages(tmp_path / "r.pdf") == 2
    if shutil.which("pdftotext") is None:
        return
    text = subprocess.run(["pdftotext", "-f", "2", "-l", "2", "-layout", str(tmp_path / "r.pdf"),
                           "-"], capture_output=True, text=True, timeout=60, check=True).stdout
    for title in ("Fingers", "Parts", "Proof", "Search and run", "Print settings"):
        assert title in text, title
    rows = {int(m) for m in re.findall(r"^\s*(\d+)\s+triangle-\d+\s+\d+\s", text, re.M)}
    assert set(range(len(plan.fingers))) <= rows


def test_a_set_left_free_is_reported(default_plan, tmp_path):
    """Two fingers fewer: the report says so and draws the free motion."""
    from fixtures import build_fixture

    free = dataclasses.replace(
        default_plan, fingers=default_plan.fingers[:-2], immobilized=False,
        proven_minimal=False, play={k: (float("inf"),) * 2 for k in default_plan.play},
        point_play=dict.fromkeys(default_plan.play, float("inf")),
        reach=dict.fromkeys(default_plan.play),
        free_motion={o.id: (1.0, 0.0, 0.0) for o in default_plan.objects})
    write_report(free, build_fixture(free), INFO, svg=tmp_path / "r.svg",
                 pdf=tmp_path / "r.pdf")
    svg = (tmp_path / "r.svg").read_text()
    assert "NOT IMMOBILISED" in svg and "farthest play" not in svg
    assert _pages(tmp_path / "r.pdf") == 2


def test_preview_png_is_written(report):
    assert (report / "preview.png").read_bytes().startswith(b"\x89PNG")


@pytest.mark.skipif(shutil.which("pdftoppm") is None,
                    reason="poppler-utils is not installed (.ci/run installs it)")
def test_pdftoppm_renders_every_page(report):
    run = subprocess.run(["pdftoppm", "-png", "-r", "30", str(report / "r.pdf"),
                          str(report / "page")], capture_output=True, timeout=120)
    assert run.returncode == 0
    assert len(list(report.glob("page-*.png"))) == 2


def test_same_plan_gives_identical_bytes(report, default_plan, default_fixture, tmp_path):
    write_report(default_plan, default_fixture, INFO, svg=tmp_path / "r.svg",
                 pdf=tmp_path / "r.pdf", png=tmp_path / "preview.png")
    for name in ("r.svg", "r.pdf", "preview.png"):
        assert (tmp_path / name).read_bytes() == (report / name).read_bytes(), name
