"""The report leads with the answer (issue 13 item 4): summary card first, free parameters before the
collapsed fixed ones, unbounded intervals explained in words, and a real browser renders it."""
from __future__ import annotations

import json
import re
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


def test_next_steps_carry_the_storage_and_name_only_targets_not_fitted(report):
    """issue 20: the next steps said "add the stick-slip frequency" when it was fitted, and dropped --storage."""
    doc = json.loads((report / "rep_study.json").read_text())
    add = next(s for s in doc["next_steps"] if "cannot determine" in s)
    named = add.split("does not fit yet (")[1].split(";")[0].split(", ")
    assert named and not set(named) & set(MODES) and "stick-slip" not in add
    use = doc["next_steps"][-1]
    assert use.startswith("Use the calibrated set: calib study export rep_study --storage sqlite:///")
    assert "--out rep_study_calibrated.toml" in use


def test_identifiability_speaks_percent_not_internal_units(report):
    md = (report / "rep_study.md").read_text()
    ident = md.split("## Identifiability")[1].split("##")[0]
    assert "internal units" not in md and "ln p" not in ident
    # the k/m scaling of the fixture: all five move by the same percentage (tests/calib/sensitivity)
    assert re.search(r"(k1|k3|m1|m2|m3) [+-]10 %.* together change no fitted target", ident)


def _figure_of(draw, *args):
    """The matplotlib figure a report figure function draws (before it becomes PNG bytes)."""
    from calib.report import figures

    kept = {}
    real = figures._png
    figures._png = lambda fig: kept.setdefault("fig", fig) and b""
    try:
        draw(*args)
    finally:
        figures._png = real
    return kept["fig"]


def test_mode_shape_panels_are_titled_by_the_models_mode_names():
    """issue 20: the rig's panels read "mode 1 of 2"; a model that names its modes (A, B) is titled by name."""
    import numpy as np

    from calib.report.figures import mode_shapes_figure

    shape = (np.array([25.0, 41.0]), np.eye(3)[:, :2], ("a1.x", "a1.y", "a1.z"), ("A (translational)", "B (rotational)"))
    fig = _figure_of(mode_shapes_figure, {"nominal": {"stick": shape}, "calibrated": {"stick": shape}})
    assert [ax.get_title() for ax in fig.axes] == ["stick state: mode A (translational)", "stick state: mode B (rotational)"]
    plain = _figure_of(mode_shapes_figure, {"nominal": {"stick": shape[:3]}})
    assert [ax.get_title() for ax in plain.axes] == ["stick: mode 1 of 2", "stick: mode 2 of 2"]


def test_sensitivity_colours_are_scaled_per_target():
    """issue 20: mu (S ~ 4) set one colour scale for all cells and the bushing cells (S ~ 0.05) were white;
    the colour of a cell is S over the largest |S| of its target, the numbers stay S."""
    import numpy as np

    from calib.report.figures import sensitivity_figure
    from calib.sensitivity.local import LocalResult

    S = np.array([[-4.25, 3.25, 0.06, 0.02], [0.0, 0.0, 0.15, 0.09]])    # targets x parameters
    res = LocalResult("optimum", ("mu_s", "mu_d", "B3.k.z", "B4.k.y"), {}, ("f_ss", "mode_a"), {}, S,
                      S, np.ones(2), 1.0, 2, [], (), [], np.zeros(4), np.zeros(4))
    fig = _figure_of(sensitivity_figure, [res])
    colours = np.asarray(fig.axes[0].images[0].get_array())      # (parameters, targets), ranked rows
    assert np.max(np.abs(colours), axis=0) == pytest.approx([1.0, 1.0])
    shown = {t.get_text() for t in fig.axes[0].texts}
    assert {"-4.25", "3.25", "0.15", "0.09", "0.06"} <= shown
    assert "relative to the largest |S| of each target" in fig._suptitle.get_text()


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


def test_a_measured_spectrum_far_below_the_model_is_explained_on_the_plot():
    """issue 20: the walkthrough's model spectrum sat ~100x above the measured one without a word. Not a
    unit or scaling bug (both are Hann amplitude spectra in m/s^2 of the same band-pass): the stand-in
    lab run is the synthetic generator's smooth sawtooth; the panel now gives the ratio and the reason."""
    import numpy as np

    from calib.report.figures import level_ratio, spectra_figure

    f = np.linspace(0, 400, 2001)
    base = 1e-3 * (1 + 0.1 * np.sin(f))
    model = {"nominal": {"a1z": (f, 300 * base)}, "calibrated": {"a1z": (f, 340 * base)}}
    assert level_ratio(model["calibrated"]["a1z"], (f, base)) == pytest.approx(340, rel=1e-9)
    texts = [t.get_text() for t in _figure_of(spectra_figure, model, {}, {"a1z": (f, base)}).axes[0].texts]
    assert any(t.startswith("levels: the model sits 340x above the measurement (median, 20-200 Hz)") for t in texts)
    close = [t.get_text() for t in _figure_of(spectra_figure, model, {}, {"a1z": (f, 300 * base)}).axes[0].texts]
    assert not any(t.startswith("levels:") for t in close)      # within 10x: nothing to explain
