import re
import shutil
import subprocess
import xml.etree.ElementTree as ET

import pytest

from fixtures.report import RunInfo, write_report

INFO = RunInfo({"pin diameter": "5 mm"}, ("plan.json", "plate.stl"), {"plan": 0.5})


@pytest.fixture(scope="module")
def report(default_plan, default_fixture, tmp_path_factory):
    folder = tmp_path_factory.mktemp("report")
    write_report(default_plan, default_fixture, INFO, svg=folder / "r.svg", pdf=folder / "r.pdf")
    return folder


def test_svg_has_one_mark_per_finger(report, default_plan):
    root = ET.parse(report / "r.svg").getroot()
    ids = [e.get("id") for e in root.iter() if (e.get("id") or "").startswith("finger-")]
    assert sorted(ids) == sorted(f"finger-{k}" for k in range(len(default_plan.fingers)))


def test_pdf_has_three_pages(report):
    pages = re.findall(rb"/Type\s*/Page(?!s)", (report / "r.pdf").read_bytes())
    assert len(pages) == 3


@pytest.mark.skipif(shutil.which("pdftoppm") is None,
                    reason="poppler-utils is not installed (.ci/run installs it)")
def test_pdftoppm_renders_every_page(report):
    run = subprocess.run(["pdftoppm", "-png", "-r", "30", str(report / "r.pdf"),
                          str(report / "page")], capture_output=True, timeout=120)
    assert run.returncode == 0
    assert len(list(report.glob("page-*.png"))) == 3


def test_same_plan_gives_identical_bytes(report, default_plan, default_fixture, tmp_path):
    write_report(default_plan, default_fixture, INFO, svg=tmp_path / "r.svg",
                 pdf=tmp_path / "r.pdf")
    assert (tmp_path / "r.svg").read_bytes() == (report / "r.svg").read_bytes()
    assert (tmp_path / "r.pdf").read_bytes() == (report / "r.pdf").read_bytes()
