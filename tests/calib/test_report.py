"""The report leads with the answer (issue 13 item 4): summary card first, free parameters before the
collapsed fixed ones, unbounded intervals explained in words, and a real browser renders it."""
from __future__ import annotations

import json
import shutil
import subprocess

import pytest

from tests.calib.conftest import ROOT, small_study

MODES = ["stick_mode_1_frequency", "stick_mode_2_frequency", "slip_drivetrain_frequency", "slip_brake_frequency"]


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """A 3-DOF study freeing k1, k3, m1, m2, m3 against the four modal targets: frequencies see only
    k/m, so scaling all five together changes no target (the null direction of
    tests/calib/sensitivity): undetermined intervals to explain."""
    from calib.cli import main

    tmp = tmp_path_factory.mktemp("report")
    url = f"sqlite:///{tmp / 'r.db'}"
    extra = ('[[parameters]]\npath = "m1"\nbounds = ["100 kg", "400 kg"]\n'
             '[[parameters]]\npath = "m2"\nbounds = ["6.5 kg", "26 kg"]\n')
    path = small_study(tmp, name="rep_study", n_trials=30, parameters=("k1", "k3", "m3"), use=MODES, extra=extra)
    assert main(["study", "run", str(path), "--storage", url, "--no-progress"]) == 0
    assert main(["report", "rep_study", "--storage", url, "--out", str(tmp / "out")]) == 0
    return tmp / "out"


def test_the_answer_comes_first(report):
    html = (report / "rep_study.html").read_text()
    card, free, fixed, figures = (html.index(s) for s in ("class=\"card\"", "Free parameters", "<details>", "Figures"))
    assert card < free < fixed < figures
    assert "What to try next" in html and "met?" in html and "what limits it" in html
    md = (report / "rep_study.md").read_text()
    assert md.index("| target |") < md.index("## Free parameters") < md.index("## Figures")


def test_summary_and_intervals_in_the_json(report):
    doc = json.loads((report / "rep_study.json").read_text())
    assert [r["name"] for r in doc["summary"]] == MODES
    assert all(set(r) >= {"target", "calibrated", "met", "limit"} for r in doc["summary"])
    assert doc["next_steps"][-1].startswith("Use the calibrated set: calib study export rep_study")
    assert set(doc["intervals_si"]) == {"k1", "k3", "m3", "m1", "m2"}
    assert all(v["note"].startswith("not determined") for v in doc["intervals_si"].values())


def test_undetermined_interval_is_explained_not_printed_as_inf(report):
    html = (report / "rep_study.html").read_text()
    assert "inf]" not in html and "[0, inf" not in html and "not determined *" in html
    assert "* Not determined: the fitted targets do not change when the parameter moves" in html
    assert "5 free parameters" in html          # the next step names the count


@pytest.mark.skipif(shutil.which("chromium") is None, reason="no chromium (apt-get install -y chromium)")
def test_report_renders_in_headless_chromium(report, tmp_path):
    png = tmp_path / "report.png"
    out = subprocess.run(["bash", str(ROOT / "tools" / "screenshot_report.sh"), str(report / "rep_study.html"),
                          str(png), "1200,1600"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    from PIL import Image

    with Image.open(png) as im:
        assert im.size == (1200, 1600)
        colours = im.convert("RGB").getcolors(maxcolors=1 << 20)
    assert colours is not None and len(colours) > 50        # a rendered page, not a blank one
