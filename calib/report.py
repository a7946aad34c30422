"""Study reports: a self-contained HTML file (PNG figures embedded as base64) and a Markdown summary.

Figures: convergence history (cost per evaluation and best so far), normalized residuals at nominal
and at the optimum, local sensitivity heatmaps (nominal and optimum), mode shapes before and after
(models with ``mode_shapes(values)``), the Pareto front of NSGA-II studies. Tables: parameters (nominal, calibrated, ratio, change, 95 % linearized interval), targets,
identifiability (rank, condition number, undetermined parameters, most collinear subsets).
"""
from __future__ import annotations

import base64
import html
import io
import json
import math
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from optuna.trial import TrialState  # noqa: E402

from calib.compare import compare  # noqa: E402
from calib.jsonout import to_json_ready  # noqa: E402
from calib.sensitivity import local  # noqa: E402
from calib.sensitivity.statements import check_claim, unmet_targets  # noqa: E402
from calib.storage import best_trial, summary  # noqa: E402
from core.errors import CalibError, EvaluationFailure  # noqa: E402


@dataclass(frozen=True)
class ReportFiles:
    html: str
    markdown: str
    figures: tuple
    data: str = ""


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


def _convergence(study) -> bytes:
    trials = study.get_trials(deepcopy=False)
    fig, ax = plt.subplots(figsize=(7, 3.5))
    done = [t for t in trials if t.state == TrialState.COMPLETE]
    if done:
        n = np.array([t.number for t in done])
        c = np.array([float(np.sum(t.values)) for t in done])
        ax.semilogy(n, np.maximum(c, 1e-30), ".", ms=3, alpha=0.5, label="evaluation")
        ax.semilogy(n, np.maximum(np.minimum.accumulate(c), 1e-30), "-", label="best so far")
    failed = [t.number for t in trials if t.state == TrialState.FAIL]
    for k, number in enumerate(failed):
        ax.axvline(number, color="tab:red", lw=0.5, alpha=0.4, label="failed / interrupted" if k == 0 else None)
    ax.set_xlabel("trial number")
    ax.set_ylabel("chi-square cost (sum of groups)")
    ax.set_title(f"Convergence of {study.study_name}")
    ax.legend(loc="upper right", fontsize=8)
    return _png(fig)


def _residuals(comparison) -> bytes:
    rows = comparison.targets
    names = [r["name"] for r in rows]
    y = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(7, 0.4 * len(names) + 1.2))
    for k, label in enumerate(("nominal", "calibrated")):
        vals = [r.get(f"residual_{label}") for r in rows]
        vals = [np.nan if v is None else v for v in vals]
        ax.barh(y + (k - 0.5) * 0.38, vals, height=0.38, label=label)
    ax.axvline(-1, color="k", lw=0.5, ls="--")
    ax.axvline(1, color="k", lw=0.5, ls="--")
    ax.set_yticks(y, names, fontsize=8)
    ax.set_xscale("symlog", linthresh=1)
    ax.set_xlabel("(model - target) / uncertainty")
    ax.legend(fontsize=8)
    return _png(fig)


def _heatmaps(results) -> bytes:
    fig, axes = plt.subplots(1, len(results), figsize=(7 * len(results), 0.45 * len(results[0].targets) + 2.5),
                             layout="constrained")
    axes = np.atleast_1d(axes)
    for ax, res in zip(axes, results):
        S = np.nan_to_num(res.sensitivity)
        lim = max(1e-12, float(np.max(np.abs(S))))
        im = ax.imshow(S, cmap="RdBu_r", vmin=-lim, vmax=lim, aspect="auto")
        ax.set_xticks(range(len(res.paths)), res.paths, rotation=60, ha="right", fontsize=8)
        ax.set_yticks(range(len(res.targets)), res.targets, fontsize=8)
        for i in range(S.shape[0]):
            for j in range(S.shape[1]):
                ax.text(j, i, f"{S[i, j]:.2f}", ha="center", va="center", fontsize=6)
        ax.set_title(f"p/f df/dp at {res.at}")
        fig.colorbar(im, ax=ax, shrink=0.8)
    return _png(fig)


def _pareto(study) -> bytes | None:
    if len(study.directions) < 2:
        return None
    groups = study.user_attrs.get("groups", ["objective 0", "objective 1"])
    done = [t for t in study.get_trials(deepcopy=False) if t.state == TrialState.COMPLETE]
    if not done:
        return None
    pts = np.array([t.values[:2] for t in done])
    front = np.array([t.values[:2] for t in study.best_trials])
    fig, ax = plt.subplots(figsize=(5, 4))
    ax.loglog(np.maximum(pts[:, 0], 1e-30), np.maximum(pts[:, 1], 1e-30), ".", ms=3, alpha=0.4, label="evaluations")
    order = np.argsort(front[:, 0])
    ax.loglog(np.maximum(front[order, 0], 1e-30), np.maximum(front[order, 1], 1e-30), "o-", color="tab:red", label="Pareto front")
    ax.set_xlabel(f"chi-square of group '{groups[0]}'")
    ax.set_ylabel(f"chi-square of group '{groups[1]}'")
    ax.legend(fontsize=8)
    return _png(fig)


def _mode_shapes(model, sets: dict) -> bytes | None:
    """Mode shapes per state for each parameter set, if the model offers ``mode_shapes(values)``."""
    if not hasattr(model, "mode_shapes"):
        return None
    shapes = {label: model.mode_shapes(values) for label, values in sets.items()}
    states = list(next(iter(shapes.values())))
    n_cols = max(len(shapes[next(iter(shapes))][s][0]) for s in states)
    fig, axes = plt.subplots(len(states), n_cols, figsize=(3.2 * n_cols, 2.6 * len(states)), squeeze=False,
                             layout="constrained")
    for r, state in enumerate(states):
        for c in range(n_cols):
            ax = axes[r, c]
            freqs0, _, dofs = shapes[next(iter(shapes))][state]
            if c >= len(freqs0):
                ax.axis("off")
                continue
            width = 0.8 / len(shapes)
            for k, (label, sh) in enumerate(shapes.items()):
                f, phi, dofs = sh[state]
                ax.bar(np.arange(len(dofs)) + (k - (len(shapes) - 1) / 2) * width, phi[:, c], width,
                       label=f"{label}: {f[c]:.2f} Hz")
            ax.set_xticks(range(len(dofs)), dofs, fontsize=8)
            ax.axhline(0, color="k", lw=0.5)
            ax.set_title(f"{state} mode {c + 1}", fontsize=9)
            ax.legend(fontsize=7)
    return _png(fig)


def _spectra(model, sets: dict) -> tuple[bytes | None, str | None]:
    """Spectra before and after (models with ``spectra(values)``); (png, None) or (None, reason)."""
    if not hasattr(model, "spectra"):
        return None, None
    try:
        spectra = {label: model.spectra(values) for label, values in sets.items()}
    except (EvaluationFailure, CalibError) as exc:
        return None, f"spectra not computed: {exc}"
    channels = list(next(iter(spectra.values())))
    fig, axes = plt.subplots(len(channels), 1, figsize=(8, 3 * len(channels)), squeeze=False, layout="constrained")
    for ax, channel in zip(axes[:, 0], channels):
        for label, sp in spectra.items():
            f, amp = sp[channel]
            keep = f <= 200.0
            ax.semilogy(f[keep], np.maximum(amp[keep], 1e-12), lw=0.9, label=label)
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel(f"{channel} amplitude (m/s^2)")
        ax.set_title(f"{channel} spectrum of a driven run (cf. thesis Fig. 6.5)", fontsize=9)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    return _png(fig), None


def _table_md(header, rows) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(out)


def _table_html(header, rows) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>" for row in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _g(v) -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.5g}"


def write_report(study, spec, out_dir) -> ReportFiles:
    """Write ``<out_dir>/<study>.html`` and ``.md`` (+ PNGs) for a stored study and its spec."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    problem = spec.problem
    best = best_trial(study)
    if best is None:
        raise CalibError(f"study '{study.study_name}' has no completed trial to report on")
    calibrated = problem.space.expand({p: best.params[p] for p in problem.space.paths})
    comparison = compare(problem, calibrated)
    sens, sens_failures = [], {}
    for at, values in (("nominal", problem.space.nominal()), ("optimum", calibrated)):
        try:
            sens.append(local.analyze(problem, problem.space.as_vector(values), at=at))
        except EvaluationFailure as exc:   # e.g. an optimum on the edge where a tracked mode is lost
            sens.append(None)
            sens_failures[at] = exc.reason
    sens_ok = [s for s in sens if s is not None]
    if not sens_ok:
        raise CalibError(f"sensitivity failed at nominal and at the optimum: {sens_failures}")
    opt = sens[-1]
    figures = {"convergence": _convergence(study), "residuals": _residuals(comparison),
               "sensitivity": _heatmaps(sens_ok)}
    shapes = _mode_shapes(problem.model, {"nominal": {}, "calibrated": calibrated})
    if shapes:
        figures["mode_shapes"] = shapes
    spectra, spectra_note = _spectra(problem.model, {"nominal": {}, "calibrated": calibrated})
    if spectra:
        figures["spectra"] = spectra
    pareto = _pareto(study)
    if pareto:
        figures["pareto_front"] = pareto
    paths = []
    for name, data in figures.items():
        p = out / f"{study.study_name}_{name}.png"
        p.write_bytes(data)
        paths.append(str(p))
    info = summary(study)
    last = study.user_attrs.get("last_result", {})
    ci = {} if opt is None else {p: (lo, hi) for p, lo, hi in zip(opt.paths, opt.ci_low, opt.ci_high)}
    prow = [(r["path"], r["unit"], "yes" if r["free"] else "no", _g(r["nominal"]), _g(r["calibrated"]), _g(r["ratio"]),
             _g(r["change_percent"]), f"[{_g(ci[r['path']][0])}, {_g(ci[r['path']][1])}]" if r["path"] in ci else "-")
            for r in comparison.parameters]
    pheader = ["parameter", "unit (SI)", "free", "nominal", "calibrated", "ratio", "change %", "95 % interval"]
    trow = [(r["name"], r["feature"], r["unit"], _g(r["target"]), _g(r["uncertainty"]), _g(r["weight"]),
             _g(r.get("value_nominal")), _g(r.get("value_calibrated")), _g(r.get("residual_calibrated")))
            for r in comparison.targets]
    theader = ["target", "feature", "unit", "target value", "uncertainty", "weight", "nominal", "calibrated",
               "residual (sigma)"]
    if opt is not None:
        ident = [f"Rank of the weighted Jacobian at the optimum: {opt.rank} of {len(opt.paths)} parameters; "
                 f"condition number {opt.condition_number:.3g}.",
                 "Parameters the targets cannot determine: " + (", ".join(opt.undetermined) or "none") + ".",
                 "Most collinear subsets (gamma > 20 is practically unidentifiable): " +
                 "; ".join(f"{'+'.join(k)}: {g:.3g}" for k, g in opt.collinearity[:3]) + "."]
        unmet = unmet_targets(problem, opt)
        unmet_names = [u.name for u in unmet]
    else:
        ident = [f"Sensitivity at the optimum could not be computed: {sens_failures['optimum']}"]
        unmet = []
        unmet_names = [r["name"] for r in comparison.targets if r["weight"] > 0
                       and r.get("residual_calibrated") is not None and abs(r["residual_calibrated"]) > 1]
    if "nominal" in sens_failures:
        ident.append(f"Sensitivity at nominal could not be computed: {sens_failures['nominal']}")
    if spectra_note:
        ident.append(spectra_note.capitalize())
    verdict = ("All fitted targets are met within their uncertainties." if not unmet_names else
               "Targets not met within one uncertainty: " + ", ".join(unmet_names) +
               (" (see 'Why targets are not met')." if unmet else "."))
    lines = [f"# Calibration report: {study.study_name}", "", spec.description, "",
             f"Model `{spec.model_name}`, method `{info['method']}`, {info['n_evaluations']} evaluations "
             f"(budget {info['budget_n_trials']}), {info['n_failed_evaluations']} failed, "
             f"{info['n_interrupted']} interrupted and retried. Status: {last.get('status', '?')} "
             f"({last.get('message', '')}).", "",
             f"Regularization: {last.get('regularization', '')}.", "", verdict, "",
             f"Best chi-square cost: {_g(info['best_cost'])}.", "", "## Parameters", "", _table_md(pheader, prow), "",
             "## Targets", "", _table_md(theader, trow), "", "## Identifiability", ""] + [f"- {s}" for s in ident]
    why = [u.statement for u in unmet]
    claims = []
    for path, moves, still, text in getattr(problem.model, "claims", lambda: ())():
        for at, values in (("nominal", problem.space.nominal()), ("optimum", calibrated)):
            try:
                c = check_claim(problem.model, values, path, moves, still, text, problem.targets)
                claims.append({"at": at, **c.to_dict()})
            except EvaluationFailure as exc:
                claims.append({"at": at, "claim": text, "parameter": path, "confirmed": None,
                               "statement": f"claim check failed: {exc.reason}"})
    if why:
        lines += ["", "## Why targets are not met", ""] + [f"- {s}" for s in why]
    if claims:
        lines += ["", "## Claims checked", ""] + [f"- at {c['at']}: {c['statement']}" for c in claims]
    lines += ["", "## Figures", ""] + [f"![{n}]({Path(p).name})" for n, p in zip(figures, paths)]
    md = out / f"{study.study_name}.md"
    md.write_text("\n".join(lines) + "\n", encoding="utf-8")
    imgs = "".join(f"<h3>{html.escape(n)}</h3><img alt='{n}' src='data:image/png;base64,"
                   f"{base64.b64encode(d).decode()}'/>" for n, d in figures.items())
    body = (f"<h1>Calibration report: {html.escape(study.study_name)}</h1><p>{html.escape(spec.description)}</p>"
            + "".join(f"<p>{html.escape(s)}</p>" for s in lines[4:11] if s)
            + "<h2>Parameters</h2>" + _table_html(pheader, prow) + "<h2>Targets</h2>" + _table_html(theader, trow)
            + "<h2>Identifiability</h2><ul>" + "".join(f"<li>{html.escape(s)}</li>" for s in ident) + "</ul>"
            + ("<h2>Why targets are not met</h2><ul>" + "".join(f"<li>{html.escape(s)}</li>" for s in why) + "</ul>"
               if why else "")
            + ("<h2>Claims checked</h2><ul>" + "".join(f"<li>at {html.escape(c['at'])}: {html.escape(c['statement'])}</li>"
                                                     for c in claims) + "</ul>" if claims else "")
            + "<h2>Figures</h2>" + imgs)
    style = ("body{font-family:sans-serif;max-width:1100px;margin:auto}table{border-collapse:collapse;font-size:12px}"
             "td,th{border:1px solid #ccc;padding:2px 6px}img{max-width:100%}")
    page = f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(study.study_name)}</title>" \
           f"<style>{style}</style></head><body>{body}</body></html>"
    h = out / f"{study.study_name}.html"
    h.write_text(page, encoding="utf-8")
    doc = {"study": study.study_name, "verdict": verdict, "unmet_targets": [u.to_dict() for u in unmet],
           "claims": claims, "sensitivity": [r.to_dict() for r in sens_ok], "comparison": comparison.to_dict()}
    js = out / f"{study.study_name}.json"
    js.write_text(json.dumps(to_json_ready(doc), indent=1), encoding="utf-8")
    return ReportFiles(str(h), str(md), tuple(paths), str(js))
