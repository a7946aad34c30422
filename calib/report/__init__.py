"""Study reports: a self-contained HTML file (PNG figures embedded as base64), a Markdown summary with
the PNGs next to it, and the evidence as JSON.

:func:`write_report` computes the report's data once (:func:`calib.report.data.report_data`), draws
the figures from it (:mod:`calib.report.figures`) and renders it (:mod:`calib.report.render`).
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from calib.present.jsonout import to_json_ready
from calib.report.data import ReportData, report_data
from calib.report.figures import report_figures
from calib.report.render import render_html, render_markdown

__all__ = ["ReportData", "ReportFiles", "report_data", "write_report", "write_stored_report"]


@dataclass(frozen=True)
class ReportFiles:
    """Paths of the files :func:`write_report` wrote."""

    html: str
    markdown: str
    figures: tuple
    data: str = ""


def write_report(study, spec, out_dir, *, progress=None, measured=None) -> ReportFiles:
    """Write ``<out_dir>/<study>.html``, ``.md``, ``.json`` and ``<study>_<figure>.png`` for a stored
    study and its spec; ``progress`` and ``measured`` (a dataset whose spectra are overlaid) go to
    :func:`calib.report.data.report_data`."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    data = report_data(study, spec, progress=progress, measured=measured)
    if progress is not None:
        progress.stage("figures and pages")
    figures = report_figures(data)
    files = {}
    for name, png in figures.items():
        path = out / f"{data.study}_{name}.png"
        path.write_bytes(png)
        files[name] = str(path)
    md = out / f"{data.study}.md"
    md.write_text(render_markdown(data, files), encoding="utf-8")
    page = out / f"{data.study}.html"
    page.write_text(render_html(data, figures), encoding="utf-8")
    js = out / f"{data.study}.json"
    js.write_text(json.dumps(to_json_ready(data.to_dict()), indent=1), encoding="utf-8")
    if progress is not None:
        progress.close()
    return ReportFiles(str(page), str(md), tuple(files.values()), str(js))


def write_stored_report(name: str, url: str | None, out_dir, *, progress=None, measured: str | None = None,
                        partial: bool = True):
    """:func:`write_report` of the stored study ``name`` into ``out_dir``; returns its
    :class:`~calib.report.ReportFiles`. ``measured``: a dataset directory whose spectra are overlaid."""
    from calib.study.stored import stored_optimum

    opt = stored_optimum(name, url)
    dataset = None
    if measured is not None:
        from calib.data.dataset import load_dataset

        dataset = load_dataset(measured, require_all_channels=not partial)
    return write_report(opt.study, opt.spec, out_dir, progress=progress, measured=dataset)
