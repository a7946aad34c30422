"""The plain-text summary of a diagnosis (``calib diagnose`` without ``--json``), and the one-line
description of a fitted candidate that the summary and the HTML report lead with."""
from __future__ import annotations

from calib.present.display import display_units


def _fmt(v, unit=""):
    if v is None:
        return "-"
    return f"{v:.4g}" + (f" {unit}" if unit and unit != "dimensionless" else "")


def amounts(r) -> str:
    """``mass 1.24 kg [1.18, 1.31] kg (at its bound)`` for every fitted parameter of ranked ``r``, in the
    engineer's units; parameters the fit does not move (a mount's damping) are left out. A pair
    (:class:`calib.gap.pairs.RankedPair`): each member's, with its share of what the pair closes."""
    if getattr(r, "members", None):
        return "; ".join(f"{m.candidate.name}: {amounts(m)}" + ("" if m.share is None else f" (share {m.share:.0%})")
                         for m in r.members)
    du = display_units()
    units = {f"effect.{r.candidate.name}.{p.name}": p.unit for p in r.candidate.effect.parameters()}
    moved = {a.parameter for axes in r.candidate.directions for a in axes}
    hit = set(r.bounds_hit())
    out = []
    for k, (lo, hi) in r.intervals().items():
        name = k.rsplit(".", 1)[-1]
        if name not in moved:
            continue
        u = units.get(k, "")
        v = r.parameters()[k]
        iv = f"[{du.text(lo, u, 3).split(' ')[0]}, {du.text(hi, u, 3)}]"
        out.append(f"{name} {du.text(v, u, 4)} (95 % {iv})" + (" AT ITS BOUND" if name in hit else ""))
    return ", ".join(out)


def headline(d) -> str:
    """The verdict with what it claims: the effect, its amount with the 95 % interval, the category's
    probability and the shrink (training, held out)."""
    if d.verdict == "no_significant_gap":
        return "verdict: no_significant_gap (the diagnosis stopped after the gap test)"
    if d.winner is None:
        top = [(k, p) for k, p in d.category_posterior.items() if k != "catch_all"][:2]
        return ("verdict: unexplained (no library effect beats the catch-all: "
                + ", ".join(f"P({k}) {p:.0%}" for k, p in top) + f", P(catch-all) "
                f"{d.category_posterior.get('catch_all', 0):.0%})")
    w = d.winner
    sh = "" if w.shrink_train is None else f"; gap closed {w.shrink_train:.0%} (training)"
    sh += "" if w.shrink_holdout is None else f", {w.shrink_holdout:.0%} (held out)"
    amb = ""
    if d.ambiguous and len(d.ambiguous) > 1:
        amb = f"; not separable from {', '.join(n for n in d.ambiguous if n != w.candidate.name)}"
    return (f"verdict: effect {w.candidate.name} ({w.candidate.category}, P = {w.probability or 0:.0%}): "
            f"{amounts(w)}{sh}{amb}")


def summary_text(d) -> str:
    g = d.gap_train
    lines = [headline(d),
             f"baseline: {d.baseline['rig']} ({d.baseline['parameters']}, friction {d.baseline['friction']})",
             f"gap (training): {g.n_significant} of {g.n} rows beyond |z| = {g.z_crit:.2f}, max |z| {g.max_abs_z:.2f}, "
             f"chi2 {g.chi2:.1f} (p = {g.p_value:.2g})"]
    if d.gap_holdout is not None:
        h = d.gap_holdout
        lines.append(f"gap (held out): {h.n_significant} of {h.n} rows beyond |z| = {h.z_crit:.2f}, chi2 {h.chi2:.1f}")
    bad = sorted((r for r in d.rows_train + d.rows_holdout if abs(r.z_normal) > g.z_crit), key=lambda r: -abs(r.z))
    if bad:
        lines.append("where (rows beyond the threshold, largest first):")
        for r in bad[:12]:
            lines.append(f"  {r.feature:22s} {r.sensor:4s} {r.condition:18s} measured {_fmt(r.measured, r.unit):>14s}  "
                         f"model {_fmt(r.simulated, r.unit):>14s}  +- {_fmt(r.uncertainty, r.unit)}  z {r.z:+.1f}"
                         + ("  (held out)" if r.holdout else ""))
    else:
        lines.append("where: no row beyond the threshold")
    if d.category_posterior:
        lines.append("category posterior: " + ", ".join(f"{k} {p:.1%}" for k, p in list(d.category_posterior.items())[:6]))
    if d.ranking:
        lines.append("ranking (2 ln B against the baseline; shrink = fraction of the gap closed):")
        for r in d.ranking[:8]:
            st = "" if r.stage == "confirmed" else f" [{r.stage}]"
            shrink = "" if r.shrink_train is None else f", shrink {r.shrink_train:.0%}"
            shrink += "" if r.shrink_holdout is None else f" / held out {r.shrink_holdout:.0%}"
            lines.append(f"  {r.evidence:8.1f}  {r.candidate.name:24s} {r.candidate.category:22s} {amounts(r)}"
                         f"{shrink}{st}")
    if d.ambiguous:
        lines.append(f"not separable by these data: {' vs '.join(d.ambiguous)}"
                     + ("; they differ most at:" if d.separating else ""))
        for s in d.separating[:3]:
            lines.append(f"  {s['condition']}: {s['feature']} ({s['sensor']}), {s['difference_sigma']:.1f} sigma")
    lines.append(f"residual: {d.residual}")
    lines += [f"note: {n}" for n in d.notes]
    t = d.timing
    lines.append(f"{t['simulations']} simulations in {t['simulation_wall_s']:.0f} s on {t['workers']} processes, "
                 f"{t['wall_s']:.0f} s in all")
    lines += [f"{k}: {v}" for k, v in d.files.items()]
    return "\n".join(lines)
