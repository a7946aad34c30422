"""Markdown and HTML renderings of a :class:`~calib.report.data.ReportData`: formatting only.

Both come from Jinja2 templates (``calib/report/templates/``) filled with one view
(:func:`report_view`: every number already a string in the display units of :mod:`calib.present.display`).
The report leads with the answer: a summary card (each target measured vs simulated, met?, what
limits the unmet ones, what to try next), then the free parameters (fixed ones collapsed), the
figures, identifiability, why targets are not met, the claims checked and the run's details.
"""
from __future__ import annotations

import base64
import math
from pathlib import Path

import jinja2

from calib.present.display import DisplayUnits, display_units
from calib.report.data import NOT_DETERMINED, NOT_DETERMINED_TEXT, ReportData
from model.rig.mode_labels import AMBIGUITY_MARGIN, LOCAL_ENERGY_LIMIT

_ENV = jinja2.Environment(loader=jinja2.PackageLoader("calib.report", "templates"),
                          autoescape=jinja2.select_autoescape(["html.j2"]), trim_blocks=False,
                          keep_trailing_newline=True, undefined=jinja2.StrictUndefined)

FIGURE_TEXT = {
    "residuals": ("Targets", "Distance of the model from each target in standard deviations of the target, before "
                  "and after the calibration; inside the green band the target is met."),
    "convergence": ("Convergence", "Chi-square cost of every evaluation and the best so far; red lines mark failed "
                    "or interrupted evaluations."),
    "sensitivity": ("Sensitivity", "How many percent each target moves for one percent of each parameter (the "
                    "numbers), at nominal and at the optimum; parameters sorted by influence, blank cells are below "
                    "0.005. The colour is scaled per target (column) to its largest value, so a target that only the "
                    "friction coefficients move strongly does not wash out the bushing cells of the others."),
    "mode_shapes": ("Mode shapes", "Modes A and B at the sensor channels, nominal and calibrated (the labels carry "
                    "the frequencies)."),
    "spectra": ("Spectra", "Spectrum of a driven stick-slip run of the model, nominal and calibrated, with the mode "
                "targets marked (and the measured spectrum when the report was given one). The study fits "
                "frequencies, not levels: a measured level far from the model's (the panel says by how much) "
                "follows the excitation, modal participation and mounting, which no target constrains."),
    "pareto_front": ("Pareto front", "Every evaluation and the front in the plane of the first two group costs."),
}


def _g(v, digits: int = 5) -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{digits}g}"


def _shown(display: DisplayUnits, v, unit, digits: int = 5) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if isinstance(v, float) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return _g(display.value(v, unit), digits)


def report_view(data: ReportData, display: DisplayUnits | None = None) -> dict:
    """Everything the templates show, as strings (display units)."""
    display = display or display_units()
    info, last = data.progress, data.last_result
    card = []
    for r in data.card:
        met = {True: "yes", False: "NO", None: "-"}[r["met"]]
        card.append({"name": r["name"], "unit": display.unit(r["unit"]) or "-",
                     "target": _shown(display, r["target"], r["unit"]),
                     "sigma": _shown(display, r["sigma"], r["unit"], 3),
                     "nominal": _shown(display, r["nominal"], r["unit"]),
                     "calibrated": _shown(display, r["calibrated"], r["unit"]),
                     "residual": "-" if r["residual"] is None else f"{r['residual']:+.2f} sd",
                     "met": met, "met_class": {"yes": "met", "NO": "unmet"}.get(met, "na"),
                     "limit": r["limit"]})
    intervals = data.intervals or {}
    free, tied, fixed = [], [], []
    for r in data.comparison.parameters:
        unit = display.unit(r["unit"]) or "-"
        change = "placeholder" if r["placeholder"] else (
            "-" if math.isnan(r["change_percent"]) else f"{r['change_percent']:+.1f} %")
        row = {"path": r["path"], "unit": unit, "nominal": _shown(display, r["nominal"], r["unit"]),
               "calibrated": _shown(display, r["calibrated"], r["unit"]), "change": change,
               "note": r["placeholder"] or ""}
        if r["free"]:
            lo, hi, note = intervals.get(r["path"], (None, None, ""))
            undetermined = note.startswith(NOT_DETERMINED)
            row["interval"] = ("not determined *" if undetermined else "-" if lo is None else
                               f"{_shown(display, lo, r['unit'], 4)} .. {_shown(display, hi, r['unit'], 4)}")
            row["note"] = note.removeprefix(NOT_DETERMINED).lstrip("; ")
            lo_hi = (data.bounds or {}).get(r["path"])
            row["bounds"] = "-" if lo_hi is None else \
                f"{_shown(display, lo_hi[0], r['unit'], 6)} .. {_shown(display, lo_hi[1], r['unit'], 6)}"
            free.append(row)
        elif r["tied"]:
            row["note"] = "tied to its leader (study file [ties])"
            tied.append(row)
        else:
            fixed.append(row)
    return {"study": data.study, "description": data.description,
            "overview": (f"Model {data.model_name}, method {info['method']}, {info['n_evaluations']} of "
                         f"{info['budget_n_trials']} evaluations ({info['n_failed_evaluations']} failed), best "
                         f"chi-square cost {_g(info['best_cost'])}."),
            "verdict": data.verdict, "all_met": not data.unmet_names, "card": card,
            "next_steps": list(data.next_steps), "free": free, "tied": tied, "fixed": fixed,
            "not_determined": NOT_DETERMINED_TEXT if any(r["interval"].startswith(NOT_DETERMINED) for r in free) else "",
            "identifiability": _identifiability(data), "mode_labels": mode_label_statements(data.mode_labels),
            "mode_labels_rule": _MODE_LABEL_RULE,
            "why": [u.statement for u in data.unmet],
            "claims": list(data.claims),
            "run": [f"Status: {last.get('status', '?')} ({last.get('message', '')}).",
                    f"Regularization: {last.get('regularization', '')}.",
                    f"{info['n_interrupted']} interrupted and retried evaluations."]}


def _identifiability(data: ReportData) -> list[str]:
    opt, failures = data.optimum, data.sensitivity_failures
    if opt is not None:
        out = [f"The targets determine {opt.rank} of {len(opt.paths)} free parameters at the optimum (rank of the "
               f"weighted Jacobian; condition number {opt.condition_number:.3g}).",
               "Not determined by the targets: " + (", ".join(opt.undetermined) or "none") + "."]
        out += opt.null_statements()
        out.append("Most collinear parameter groups (above 20: practically not identifiable): " +
                   "; ".join(f"{'+'.join(k)}: {g:.3g}" for k, g in opt.collinearity[:3]) + ".")
    else:
        out = [f"Sensitivity at the optimum could not be computed: {failures['optimum']}"]
    if "nominal" in failures:
        out.append(f"Sensitivity at nominal could not be computed: {failures['nominal']}")
    if data.spectra_note:
        out.append(data.spectra_note.capitalize())
    return out


_MODE_LABEL_RULE = (f"Which stick mode carries label A and which B, by MAC against the nominal modes A and B. A mode "
                    f"with more than {LOCAL_ENERGY_LIMIT:g} of its kinetic energy in bodies the labels do not know (a "
                    f"body an effect added; without effects, a body hanging on one other body) never takes a label; two "
                    f"candidates within {AMBIGUITY_MARGIN:g} of each other make a label ambiguous, and an evaluation "
                    f"with a lost or ambiguous label fails with that reason (docs/mode_labels.md).")


def mode_label_statements(labels: dict | None) -> list[str]:
    """One sentence per parameter set: which mode carries each label, against what, and every lost or
    ambiguous label with its reason (:mod:`model.rig.mode_labels`)."""
    out = []
    for at, doc in (labels or {}).items():
        if "failure" in doc:
            out.append(f"{at}: the modes could not be labelled: {doc['failure']}")
            continue
        parts, problems = [], []
        for lab, d in doc["labels"].items():
            if d["mode"] is None:
                problems.append(f"no mode {lab}: {d['note']}")
                continue
            what = "MAC" if d["criterion"] == "mac" else "share"
            parts.append(f"{lab} = mode {d['mode']} at {d['frequency_hz']:.2f} Hz ({what} {d['score']:.2f}"
                         + (", AMBIGUOUS" if d["ambiguous"] else "") + ")")
            if d["ambiguous"]:
                problems.append(f"mode {lab} is ambiguous: {d['note']}")
        out.append(f"{at}: " + ("; ".join(parts) or "no labelled mode") + f", against {doc['reference']}."
                   + "".join(f" {p[0].upper()}{p[1:]}." for p in problems))
    return out


def _figures(figures: dict, files: dict | None = None) -> list[dict]:
    out = []
    for name, png in figures.items():
        title, caption = FIGURE_TEXT.get(name, (name, ""))
        out.append({"name": name, "title": title, "caption": caption,
                    "data": base64.b64encode(png).decode() if png is not None else "",
                    "file": Path(files[name]).name if files and name in files else ""})
    return out


def render_markdown(data: ReportData, figure_files: dict[str, str], display: DisplayUnits | None = None) -> str:
    """The Markdown report; ``figure_files`` {figure name: PNG path} are linked by file name."""
    view = report_view(data, display)
    view["figures"] = _figures({n: None for n in figure_files}, figure_files)
    return _ENV.get_template("report.md.j2").render(v=view)


def render_html(data: ReportData, figures: dict[str, bytes], display: DisplayUnits | None = None) -> str:
    """The self-contained HTML report; ``figures`` {figure name: PNG} are embedded as base64."""
    view = report_view(data, display)
    view["figures"] = _figures(figures)
    return _ENV.get_template("report.html.j2").render(v=view)
