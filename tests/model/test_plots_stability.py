"""The stability plots draw the analysed numbers (not just some PNG)."""
from __future__ import annotations

import numpy as np

from model.stability.plots import plot_complex_plane, plot_eigenvalue_map, plot_modes_complex_plane
from model.reference import THESIS_3DOF_FRICTION, ThreeDofParameters, three_dof_system, with_overrides
from model.stability import bifurcation_map, sliding_eigenvalues

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _k3_map():
    build = lambda k: three_dof_system(with_overrides(ThreeDofParameters(), {"k3": k}))  # noqa: E731
    return bifurcation_map(build, THESIS_3DOF_FRICTION, np.geomspace(1e6, 1e7, 25), 1e-3, parameter_name="k3 (N/m)")


def test_eigenvalue_map_draws_the_real_parts_and_marks_the_crossing(tmp_path):
    bmap = _k3_map()
    assert len(bmap.crossings) == 1  # the 71 Hz brake mode loses stability near the printed k3 = 3e6 N/m
    fig = plot_eigenvalue_map(bmap, tmp_path / "map.png")
    assert (tmp_path / "map.png").read_bytes()[:8] == PNG_MAGIC
    ax_re = fig.axes[0]
    curves = [line.get_ydata() for line in ax_re.get_lines() if len(line.get_xdata()) == len(bmap.parameter_values)]
    drawn = np.array(curves)
    for b in range(bmap.eigenvalues.shape[1]):
        column = np.where(bmap.rigid_body[:, b], np.nan, bmap.real_part[:, b])
        if bmap.eigenvalues[:, b].imag.max() >= 0 and not bmap.rigid_body[:, b].all():
            assert any(np.allclose(column, row, equal_nan=True) for row in drawn), b
    markers = [line.get_xdata()[0] for line in ax_re.get_lines() if len(line.get_xdata()) == 1]
    np.testing.assert_allclose(markers, [c.parameter for c in bmap.crossings])


def test_complex_plane_plots_write_png(tmp_path):
    bmap = _k3_map()
    fig = plot_complex_plane(bmap, tmp_path / "plane.png")
    offsets = fig.axes[0].collections[0].get_offsets()
    assert len(offsets) == int((np.isfinite(bmap.eigenvalues) & ~bmap.rigid_body).sum())
    modes = sliding_eigenvalues(three_dof_system(), THESIS_3DOF_FRICTION, 1e-3)
    plot_modes_complex_plane(modes, tmp_path / "modes.png")
    for name in ("plane.png", "modes.png"):
        assert (tmp_path / name).read_bytes()[:8] == PNG_MAGIC


def test_parametric_study_plot_has_one_panel_per_factor_with_its_verdict(tmp_path):
    from model.stability.plots import plot_parametric_study
    from model.reference import SDOF_CASE_A_SWITCH, SdofParameters
    from model.stability.study import parametric_study

    study = parametric_study(SdofParameters(), "k", [1, 2], SDOF_CASE_A_SWITCH, 1.0)
    fig = plot_parametric_study(study, tmp_path / "study.png")
    panels = [ax for ax in fig.axes if ax.get_visible()]
    assert len(panels) == 2
    for ax, case in zip(panels, study.cases):
        assert case.verdict in ax.get_title()
        xs = np.concatenate([line.get_xdata() for line in ax.get_lines()])
        np.testing.assert_allclose(np.sort(xs), np.sort(case.v_rel))
    assert (tmp_path / "study.png").read_bytes()[:8] == PNG_MAGIC
