"""The HTML report of a diagnosis: the gap map, spectra overlaid, the ranking, a before/after waterfall.

:func:`write_report` ``(diagnosis, directory)`` writes ``gap_report.html`` (self-contained, figures
embedded) and the figures as PNG files beside it, and returns ``{name: path}``. Figures:

- ``gap_map``: z of every feature x sensor (rows) at every condition (columns), the baseline against
  the data; a dot marks a row beyond the Bonferroni threshold, held-out conditions are labelled;
- ``spectra``: the caliper z acceleration (a1z) amplitude spectra per condition, measured, the
  baseline and the winner (or best candidate) through the same sensor chain and window (thesis
  Fig. 6.7 with like compared to like);
- ``ranking``: ``2 ln B`` of every candidate, refitted ones solid, screened ones hatched, with the
  "strong" threshold;
- ``waterfall``: the baseline's excess chi-square (chi2 - n) per feature family, and what is left of
  each after the best candidate, on the training rows (and held out).
"""
from __future__ import annotations

import base64
import html
import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from calib.gap import stats as ST  # noqa: E402
from calib.gap.compare import family  # noqa: E402

_STYLE = ("body{font-family:sans-serif;max-width:1250px;margin:auto;color:#222}table{border-collapse:collapse;"
          "font-size:12px;margin:6px 0}td,th{border:1px solid #ccc;padding:2px 6px;text-align:left}"
          "img{max-width:100%}.verdict{font-size:20px;padding:8px;border:2px solid #444;display:inline-block}"
          ".sig{background:#fde0dc}")


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


def _short(key: str) -> str:
    name, _, where = key.partition("@")
    name = name.replace("stick_slip_", "ss_").replace("stick_mode_", "stick mode ").replace("resonance_", "FRF ")
    name = name.replace("band_level_", "level ").replace("_rod_force", " F").replace("frequency", "f")
    return f"{name} @{where}"


def _row_labels(rows) -> tuple[list, dict]:
    """(labels in order, {(condition, key): label}) of the gap map: a key, or for a mode (numbered per
    dataset, ERA#i / FRF#i) its feature and measured frequency, so the same mode at every condition is
    one row and a row says which mode it is."""
    freq = {}
    for r in rows:
        if r.feature in ("stick_mode_frequency", "resonance_frequency") and r.measured is not None:
            freq[(r.condition, r.key.split("@")[1])] = r.measured
    labels, of = [], {}
    for r in rows:
        where = r.key.split("@")[1] if "@" in r.key else r.sensor
        if "#" in where:
            f = freq.get((r.condition, where))
            kind = "stick mode" if where.startswith("ERA") else "FRF"
            what = r.feature.replace("stick_mode_", "").replace("resonance_", "")
            lab = f"{kind} {f:.1f} Hz {what}" if f is not None else f"{kind} {where} {what}"
            # the same mode at another condition: within 1.5 % of a label already made
            for other in labels:
                if other.startswith(kind) and other.endswith(what) and f is not None:
                    try:
                        g = float(other.split(" ")[-3 if kind == "stick mode" else -3])
                    except ValueError:
                        continue
                    if abs(g / f - 1) < 0.015:
                        lab = other
                        break
        else:
            lab = _short(r.key)
        if lab not in labels:
            labels.append(lab)
        of[(r.condition, r.key)] = lab
    return labels, of


def gap_map_figure(d) -> bytes:
    rows = d.rows_train + d.rows_holdout
    conds = list(dict.fromkeys(r.condition + (" (held out)" if r.holdout else "") for r in rows))
    keys, of = _row_labels(rows)
    Z = np.full((len(keys), len(conds)), np.nan)
    for r in rows:
        Z[keys.index(of[(r.condition, r.key)]), conds.index(r.condition + (" (held out)" if r.holdout else ""))] = r.z
    h = max(4.0, 0.2 * len(keys) + 1.5)
    fig, ax = plt.subplots(figsize=(4.0 + 1.3 * len(conds), h))
    lim = 10.0
    im = ax.imshow(np.clip(Z, -lim, lim), aspect="auto", cmap="RdBu_r", vmin=-lim, vmax=lim, interpolation="nearest")
    crit = d.gap_train.z_crit
    ii, jj = np.nonzero(np.abs(np.nan_to_num(Z)) > crit)
    ax.scatter(jj, ii, s=8, c="k", marker="o")
    ax.set_yticks(range(len(keys)), keys, fontsize=8)
    ax.set_xticks(range(len(conds)), conds, rotation=30, ha="right", fontsize=9)
    fig.colorbar(im, ax=ax, label=f"z = (measured - baseline) / sigma, clipped at +-{lim:g}; dot: |z| > {crit:.2f}")
    ax.set_title(f"Where the gap lies: baseline vs data ({d.gap_train.n_significant} of {d.gap_train.n} training "
                 f"rows beyond the threshold)", fontsize=10)
    return _png(fig)


def spectra_figure(d) -> bytes | None:
    conds = [c["condition"] for c in d.conditions]
    best = d.best()
    fig, axes = plt.subplots(len(conds), 1, figsize=(10, 2.3 * len(conds)), squeeze=False, sharex=True)
    any_ = False
    for ax, c in zip(axes[:, 0], conds):
        m = d.measured.get(c)
        if m is not None and m.spectrum:
            ax.semilogy(m.spectrum["frequency_hz"], m.spectrum["a1z"], "k", lw=0.8, label="measured")
            any_ = True
        base = d.simulated.get("baseline", {}).get(c)
        if base is not None and base.spectrum:
            ax.semilogy(base.spectrum["frequency_hz"], base.spectrum["a1z"], "C0", lw=0.7, alpha=0.8, label="baseline")
        if best is not None and best.ensembles.get(c) is not None and best.ensembles[c].spectrum:
            s = best.ensembles[c].spectrum
            ax.semilogy(s["frequency_hz"], s["a1z"], "C1", lw=0.7, alpha=0.8, label=f"with {best.candidate.name}")
        ax.set_xlim(0, 200)
        ax.set_ylabel("a1z (m/s^2)", fontsize=8)
        ax.set_title(c, fontsize=9)
        ax.legend(fontsize=7, loc="upper right")
    axes[-1, 0].set_xlabel("frequency (Hz)")
    fig.suptitle("Caliper z acceleration spectra, measured and simulated through the same chain (cf. thesis Fig. 6.7)",
                 fontsize=10)
    fig.tight_layout()
    return _png(fig) if any_ else None


def ranking_figure(d) -> bytes | None:
    rk = d.ranking[:20]
    if not rk:
        return None
    fig, ax = plt.subplots(figsize=(9, 0.35 * len(rk) + 1.5))
    cats = sorted({r.candidate.category for r in rk})
    colors = {c: f"C{i}" for i, c in enumerate(cats)}
    ev = np.array([r.evidence for r in rk])
    y = np.arange(len(rk))[::-1]
    for yi, r, e in zip(y, rk, ev):
        done = r.stage == "confirmed"
        ax.barh(yi, e, color=colors[r.candidate.category], hatch=None if done else "//", alpha=1.0 if done else 0.5,
                edgecolor="k", lw=0.4)
    ax.set_yticks(y, [f"{r.candidate.name} ({r.candidate.category})" for r in rk], fontsize=8)
    if d.log_evidence_catch_all is not None and d.log_evidence_baseline is not None:
        ax.axvline(2 * (d.log_evidence_catch_all - d.log_evidence_baseline), color="k", ls="--", lw=0.8)
    ax.set_xscale("symlog", linthresh=10)
    ax.set_xlabel("2 ln B against the baseline (marginal likelihoods; dashed: the catch-all); hatched: not run at "
                  "its optimum")
    ax.set_title(f"Which effect: verdict {d.verdict}", fontsize=10)
    return _png(fig)


def waterfall_figure(d) -> bytes | None:
    best = d.best()
    if best is None or not best.rows_train:
        return None
    fams = {}
    after = {(r.condition, r.key): r.z for r in best.rows_train}
    for r in d.rows_train:
        f = family(r.feature)
        b, a = fams.get(f, (0.0, 0.0))
        fams[f] = (b + r.z ** 2 - 1.0, a + after.get((r.condition, r.key), r.z) ** 2 - 1.0)
    names = sorted(fams, key=lambda f: -fams[f][0])
    before = np.array([max(fams[f][0], 0.0) for f in names])
    left = np.array([max(fams[f][1], 0.0) for f in names])
    fig, ax = plt.subplots(figsize=(10, 4))
    x = np.arange(len(names) + 2)
    total_b, total_a = before.sum(), left.sum()
    ax.bar(0, total_b, color="C3", label="baseline")
    level = total_b
    for i, (b, a) in enumerate(zip(before, left)):
        drop = b - a
        ax.bar(i + 1, -drop, bottom=level, color="C2" if drop >= 0 else "C3", edgecolor="k", lw=0.3)
        level -= drop
    ax.bar(len(names) + 1, total_a, color="C1", label=f"with {best.candidate.name}")
    ax.set_xticks(x, ["baseline"] + names + ["after"], rotation=30, ha="right", fontsize=8)
    ax.set_ylabel("excess chi-square (sum z^2 - n), training rows")
    ax.set_yscale("symlog", linthresh=10)
    sh = "" if best.shrink_train is None else f"; shrink {best.shrink_train:.0%}"
    sh += "" if best.shrink_holdout is None else f", held out {best.shrink_holdout:.0%}"
    ax.set_title(f"How far: the gap per feature family before and after {best.candidate.name}{sh}", fontsize=10)
    ax.legend(fontsize=8)
    return _png(fig)


def _table(header, rows, sig=None) -> str:
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in header)
    body = ""
    for i, r in enumerate(rows):
        cls = " class='sig'" if sig and sig[i] else ""
        body += f"<tr{cls}>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>"
    return f"<table><tr>{head}</tr>{body}</table>"


def _g(v, f="{:.4g}"):
    return "-" if v is None else f.format(v)


def write_report(d, directory) -> dict:
    """Write the report of diagnosis ``d`` into ``directory`` (module docstring); {name: path}."""
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    figs = {"gap_map": gap_map_figure(d), "spectra": spectra_figure(d), "ranking": ranking_figure(d),
            "waterfall": waterfall_figure(d)}
    figs = {k: v for k, v in figs.items() if v is not None}
    files = {}
    for name, png in figs.items():
        p = out / f"{name}.png"
        p.write_bytes(png)
        files[name] = str(p)
    doc = d.to_dict()
    crit = d.gap_train.z_crit
    bad = sorted((r for r in d.rows_train + d.rows_holdout if abs(r.z_normal) > crit), key=lambda r: -abs(r.z))
    from calib.gap.text import amounts, headline

    if bad:
        where = _table(("feature", "sensor", "condition", "measured", "baseline", "uncertainty", "unit", "z", "held out"),
                       [(r.feature, r.sensor, r.condition, _g(r.measured), _g(r.simulated), _g(r.uncertainty),
                         "" if r.unit == "dimensionless" else r.unit, f"{r.z:+.1f}", "yes" if r.holdout else "")
                        for r in bad[:60]])
    else:
        where = "<p>No row is beyond the threshold: the baseline agrees with the data within their uncertainty.</p>"
    if d.ranking:
        ranking = _table(("effect", "category", "location", "stage", "2 ln B", "parameters (95 % interval)",
                          "discrepancy tau", "shrink train", "shrink held out"),
                         [(r.candidate.name, r.candidate.category, r.candidate.location, r.stage, f"{r.evidence:.1f}",
                           amounts(r), ", ".join(f"{k} {v:.2g}" for k, v in (r.tau or {}).items()) or "-",
                           _g(r.shrink_train, "{:.0%}"),
                           _g(r.shrink_holdout, "{:.0%}")) for r in d.ranking])
        post = _table(("category", "probability"), [(k, f"{p:.1%}") for k, p in d.category_posterior.items()])
        which = ("<h2>Which effect</h2><p>Category posterior (the catch-all: some mixture of the candidates' "
                 "changes, what <i>unexplained</i> means):</p>" + post + ranking)
    else:
        which = ("<h2>Which effect</h2><p>No candidate was fitted: there is no significant gap, so the diagnosis "
                 "stopped after the gap test.</p>")
    amb = ""
    if d.ambiguous:
        amb = (f"<h2>Not separable by these data</h2><p>{html.escape(', '.join(d.ambiguous))} (categories "
               f"{html.escape(', '.join(d.ambiguous_categories))}) share the posterior the claim needs.</p>"
               + ("" if not d.separating else "<p>Where their fits differ most (one run each):</p>"
                  + _table(("condition", "feature", "sensor", "difference (sigma)"),
                           [(s["condition"], s["feature"], s["sensor"], f"{s['difference_sigma']:.1f}")
                            for s in d.separating])))
    imgs = "".join(f"<h3>{html.escape(n)}</h3><img alt='{n}' src='data:image/png;base64,"
                   f"{base64.b64encode(p).decode()}'/>" for n, p in figs.items())
    g = d.gap_train
    residual_label = "Residual" if d.verdict == "no_significant_gap" else "After the fit"
    body = (f"<h1>Sim-to-real gap diagnosis</h1><div class='verdict'>{html.escape(headline(d))}</div>"
            f"<p>Baseline: {html.escape(str(d.baseline['rig']))} ({html.escape(str(d.baseline['parameters']))}, "
            f"friction {html.escape(d.baseline['friction'])}). Conditions: "
            + ", ".join(html.escape(c["condition"] + (" (held out)" if c["holdout"] else "")) for c in d.conditions)
            + f".</p><p>Gap test of the baseline (training): {g.n_significant} of {g.n} rows beyond |z| = "
            f"{g.z_crit:.2f} (Bonferroni at {ST.ALPHA / 2:g}), chi-square {g.chi2:.1f} (p = {g.p_value:.3g}).</p>"
            f"<p>{residual_label}: {html.escape(d.residual)}</p>"
            + "".join(f"<p>Note: {html.escape(n)}</p>" for n in d.notes)
            + which + amb
            + "<h2>Where (rows beyond the threshold, largest first)</h2>" + where
            + "<h2>Figures</h2>" + imgs
            + "<h2>Floors and thresholds</h2>"
            + _table(("feature family", "model-form floor", "why"),
                     [(k, f"{v['value']:g} ({v['kind']})", v["why"]) for k, v in doc["floors"].items()])
            + _table(("threshold", "value"), [(k, str(v)) for k, v in d.thresholds.items()])
            + f"<p>Timing: {d.timing['simulations']} runs asked, {d.timing.get('simulated', '-')} simulated, "
              f"{d.timing['wall_s']:.0f} s on {d.timing['workers']} processes.</p>")
    page = (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>gap diagnosis</title><style>{_STYLE}</style>"
            f"</head><body>{body}</body></html>")
    p = out / "gap_report.html"
    p.write_text(page)
    files["html"] = str(p)
    return files
