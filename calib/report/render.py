"""Markdown and HTML renderings of a :class:`~calib.report.data.ReportData`: formatting only.

Both show the same sections: overview (model, method, evaluations, status, regularization,
verdict, best cost), parameters (nominal, calibrated, ratio, change, 95 % linearized interval),
targets, identifiability (rank, condition number, undetermined parameters, most collinear subsets),
why targets are not met, claims checked, figures.
"""
from __future__ import annotations

import base64
import html
import math
from pathlib import Path

from calib.report.data import ReportData

PARAMETER_HEADER = ("parameter", "unit (SI)", "free", "nominal", "calibrated", "ratio", "change %", "95 % interval")
TARGET_HEADER = ("target", "feature", "unit", "target value", "uncertainty", "weight", "nominal", "calibrated",
                 "residual (sigma)")
_STYLE = ("body{font-family:sans-serif;max-width:1100px;margin:auto}table{border-collapse:collapse;font-size:12px}"
          "td,th{border:1px solid #ccc;padding:2px 6px}img{max-width:100%}")


def render_markdown(data: ReportData, figure_files: dict[str, str]) -> str:
    """The Markdown report; ``figure_files`` {figure name: PNG path} are linked by file name."""
    lines = [f"# Calibration report: {data.study}", "", data.description, ""]
    for sentence in _overview(data):
        lines += [sentence, ""]
    lines += ["## Parameters", "", _table_md(PARAMETER_HEADER, _parameter_rows(data)), "",
              "## Targets", "", _table_md(TARGET_HEADER, _target_rows(data)), "", "## Identifiability", ""]
    lines += [f"- {s}" for s in _identifiability(data)]
    why = [u.statement for u in data.unmet]
    if why:
        lines += ["", "## Why targets are not met", ""] + [f"- {s}" for s in why]
    if data.claims:
        lines += ["", "## Claims checked", ""] + [f"- at {c['at']}: {c['statement']}" for c in data.claims]
    lines += ["", "## Figures", ""] + [f"![{n}]({Path(p).name})" for n, p in figure_files.items()]
    return "\n".join(lines) + "\n"


def render_html(data: ReportData, figures: dict[str, bytes]) -> str:
    """The self-contained HTML report; ``figures`` {figure name: PNG} are embedded as base64."""
    why = [u.statement for u in data.unmet]
    imgs = "".join(f"<h3>{html.escape(n)}</h3><img alt='{n}' src='data:image/png;base64,"
                   f"{base64.b64encode(d).decode()}'/>" for n, d in figures.items())
    body = (f"<h1>Calibration report: {html.escape(data.study)}</h1><p>{html.escape(data.description)}</p>"
            + "".join(f"<p>{html.escape(s)}</p>" for s in _overview(data))
            + "<h2>Parameters</h2>" + _table_html(PARAMETER_HEADER, _parameter_rows(data))
            + "<h2>Targets</h2>" + _table_html(TARGET_HEADER, _target_rows(data))
            + "<h2>Identifiability</h2><ul>" + "".join(f"<li>{html.escape(s)}</li>" for s in _identifiability(data))
            + "</ul>"
            + ("<h2>Why targets are not met</h2><ul>" + "".join(f"<li>{html.escape(s)}</li>" for s in why) + "</ul>"
               if why else "")
            + ("<h2>Claims checked</h2><ul>" + "".join(f"<li>at {html.escape(c['at'])}: {html.escape(c['statement'])}</li>"
                                                     for c in data.claims) + "</ul>" if data.claims else "")
            + "<h2>Figures</h2>" + imgs)
    return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(data.study)}</title>"
            f"<style>{_STYLE}</style></head><body>{body}</body></html>")


def _g(v) -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.5g}"


def _overview(data: ReportData) -> list[str]:
    info, last = data.progress, data.last_result
    return [f"Model `{data.model_name}`, method `{info['method']}`, {info['n_evaluations']} evaluations "
            f"(budget {info['budget_n_trials']}), {info['n_failed_evaluations']} failed, "
            f"{info['n_interrupted']} interrupted and retried. Status: {last.get('status', '?')} "
            f"({last.get('message', '')}).",
            f"Regularization: {last.get('regularization', '')}.", data.verdict,
            f"Best chi-square cost: {_g(info['best_cost'])}."]


def _parameter_rows(data: ReportData) -> list[tuple]:
    opt = data.optimum
    ci = {} if opt is None else {p: (lo, hi) for p, lo, hi in zip(opt.paths, opt.ci_low, opt.ci_high)}
    return [(r["path"], r["unit"], "yes" if r["free"] else "no", _g(r["nominal"]), _g(r["calibrated"]), _g(r["ratio"]),
             _g(r["change_percent"]), f"[{_g(ci[r['path']][0])}, {_g(ci[r['path']][1])}]" if r["path"] in ci else "-")
            for r in data.comparison.parameters]


def _target_rows(data: ReportData) -> list[tuple]:
    return [(r["name"], r["feature"], r["unit"], _g(r["target"]), _g(r["uncertainty"]), _g(r["weight"]),
             _g(r.get("value_nominal")), _g(r.get("value_calibrated")), _g(r.get("residual_calibrated")))
            for r in data.comparison.targets]


def _identifiability(data: ReportData) -> list[str]:
    opt, failures = data.optimum, data.sensitivity_failures
    if opt is not None:
        out = [f"Rank of the weighted Jacobian at the optimum: {opt.rank} of {len(opt.paths)} parameters; "
               f"condition number {opt.condition_number:.3g}.",
               "Parameters the targets cannot determine: " + (", ".join(opt.undetermined) or "none") + ".",
               "Most collinear subsets (gamma > 20 is practically unidentifiable): " +
               "; ".join(f"{'+'.join(k)}: {g:.3g}" for k, g in opt.collinearity[:3]) + "."]
    else:
        out = [f"Sensitivity at the optimum could not be computed: {failures['optimum']}"]
    if "nominal" in failures:
        out.append(f"Sensitivity at nominal could not be computed: {failures['nominal']}")
    if data.spectra_note:
        out.append(data.spectra_note.capitalize())
    return out


def _table_md(header, rows) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(out)


def _table_html(header, rows) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>" for row in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"
