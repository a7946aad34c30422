"""The plain-text summary of a diagnosis (``calib diagnose`` without ``--json``)."""
from __future__ import annotations

from calib.display import display_units


def _fmt(v, unit=""):
    if v is None:
        return "-"
    return f"{v:.4g}" + (f" {unit}" if unit and unit != "dimensionless" else "")


def summary_text(d) -> str:
    g = d.gap_train
    lines = [f"verdict: {d.verdict}" + (f" ({d.winner.candidate.name}, {d.winner.candidate.category})"
                                        if d.winner else ""),
             f"baseline: {d.baseline['rig']} ({d.baseline['parameters']}, friction {d.baseline['friction']})",
             f"gap (training): {g.n_significant} of {g.n} rows beyond |z| = {g.z_crit:.2f}, max |z| {g.max_abs_z:.2f}, "
             f"chi2 {g.chi2:.1f} (p = {g.p_value:.2g})"]
    if d.gap_holdout is not None:
        h = d.gap_holdout
        lines.append(f"gap (held out): {h.n_significant} of {h.n} rows beyond |z| = {h.z_crit:.2f}, chi2 {h.chi2:.1f}")
    lines.append("where (rows beyond the threshold, largest first):")
    bad = sorted((r for r in d.rows_train + d.rows_holdout if abs(r.z) > g.z_crit), key=lambda r: -abs(r.z))
    for r in bad[:12]:
        lines.append(f"  {r.feature:22s} {r.sensor:4s} {r.condition:18s} measured {_fmt(r.measured, r.unit):>14s}  "
                     f"model {_fmt(r.simulated, r.unit):>14s}  +- {_fmt(r.uncertainty, r.unit)}  z {r.z:+.1f}"
                     + ("  (held out)" if r.holdout else ""))
    if not bad:
        lines.append("  none")
    lines.append("ranking (2 ln B against the baseline; shrink = fraction of the gap closed):")
    du = display_units()
    for r in d.ranking[:8]:
        units = {f"effect.{r.candidate.name}.{p.name}": p.unit for p in r.candidate.effect.parameters()}
        st = "" if r.stage == "refit" else " [screening]"
        params = ", ".join(f"{k.rsplit('.', 1)[-1]} {du.text(v, units.get(k, ''), 4)}" for k, v in r.parameters().items())
        shrink = "" if r.shrink_train is None else f", shrink {r.shrink_train:.0%}"
        shrink += "" if r.shrink_holdout is None else f" / held out {r.shrink_holdout:.0%}"
        lines.append(f"  {r.evidence:8.1f}  {r.candidate.name:22s} {r.candidate.category:22s} {params}{shrink}{st}")
    if d.ambiguous:
        lines.append(f"not separable by these data: {' vs '.join(d.ambiguous)}; they differ most at:")
        for s in d.separating[:3]:
            lines.append(f"  {s['condition']}: {s['feature']} ({s['sensor']}), {s['difference_sigma']:.1f} sigma")
    lines.append(f"residual: {d.residual}")
    lines += [f"note: {n}" for n in d.notes]
    t = d.timing
    lines.append(f"{t['simulations']} simulations in {t['simulation_wall_s']:.0f} s on {t['workers']} processes, "
                 f"{t['wall_s']:.0f} s in all")
    lines += [f"{k}: {v}" for k, v in d.files.items()]
    return "\n".join(lines)
