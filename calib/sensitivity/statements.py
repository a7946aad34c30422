"""Computed statements for reports: checks of a claim about one parameter, and why a target is not met.

:func:`check_claim` tests a claim of the form "parameter p moves features M but not features S"
(the thesis, sec. 6.3: "a stiffness change in Bushing_3's Z-direction wouldn't affect stick-slip
cycles or Mode 17 especially but will affect vibration frequency of Mode 19") with normalized
sensitivities ``S_i = d ln f_i / d ln p`` (central differences of +-``step`` in ``ln p``). Threshold,
per feature: a feature *moves* when the claim's reference change of p (``reference_change``, for
Bushing_3 k.z the thesis's own 1500 -> 900 N/mm, ``|ln(900/1500)| = 0.511``) shifts it by more than
its target's relative uncertainty: ``|S_i| * 0.511 > sigma_i / |y_i|``. Features without a target use
``default_relative_sigma`` (3 %). Features the model cannot compute are listed with the reason and
leave the claim *partly checked*.

:func:`unmet_targets` explains targets not met within one uncertainty at the optimum: per target,
the free parameters that would reduce its residual by moving further but sit at a bound (sign of
``df/du`` against the residual), and the size of the gradient left over the parameters inside their
bounds - evidence that the bounds (or the other targets), not the optimizer, stop the fit.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from calib.problem.objective import evaluate_point
from core.errors import EvaluationFailure

THESIS_B3_CHANGE = abs(math.log(900.0 / 1500.0))   # Table 5.4 -> Table 6.2, Bushing_3 k.z


@dataclass(frozen=True)
class ClaimCheck:
    """Result of :func:`check_claim`. sensitivities / thresholds : {feature: -} ; moves : {feature: bool};
    unavailable : {feature: reason}; confirmed : True / False, None when nothing could be checked."""

    claim: str
    path: str
    value: float
    reference_change: float
    sensitivities: dict
    thresholds: dict
    moves: dict
    expected_moves: dict
    unavailable: dict
    confirmed: bool | None
    statement: str

    def to_dict(self) -> dict:
        return {"claim": self.claim, "parameter": self.path, "value_si": self.value,
                "reference_change_ln": self.reference_change, "normalized_sensitivity": self.sensitivities,
                "threshold": self.thresholds, "moves": self.moves, "claim_says_moves": self.expected_moves,
                "not_computed": self.unavailable, "confirmed": self.confirmed, "statement": self.statement}


def check_claim(model, values: dict, path: str, moves: tuple, still: tuple, claim: str, targets=None,
                reference_change: float = THESIS_B3_CHANGE, step: float = 0.05,
                default_relative_sigma: float = 0.03) -> ClaimCheck:
    """Check "``path`` moves ``moves`` but not ``still``" at ``values`` ({path: SI}, others nominal)."""
    nominal = model.parameters.nominal()
    base = dict(values)
    p0 = float(base.get(path, nominal[path]))
    rel = {}
    if targets is not None:
        for f, y, s in zip(targets.features, targets.values, targets.sigmas):
            rel.setdefault(f, s / abs(y))
    features = tuple(moves) + tuple(still)
    unavailable = {f: f"the model does not compute {f}" for f in features if f not in model.features}
    wanted = [f for f in features if f not in unavailable]
    out = []
    for sign in (+1, -1):
        try:
            out.append(model.evaluate({**base, path: p0 * math.exp(sign * step)}))
        except EvaluationFailure as exc:
            raise EvaluationFailure(f"claim check of {path} at {p0:g} * exp({sign * step:+g}): {exc.reason}") from None
    sens, thr, mv, noise = {}, {}, {}, {}
    own = getattr(model, "feature_uncertainties", {}) or {}
    for f in wanted:
        hi, lo = out[0].get(f), out[1].get(f)
        if hi is None or lo is None or hi <= 0 or lo <= 0:
            unavailable[f] = "not positive or not computed at the perturbed points"
            continue
        sens[f] = (math.log(hi) - math.log(lo)) / (2 * step)
        thr[f] = rel.get(f, default_relative_sigma) / reference_change
        mv[f] = abs(sens[f]) > thr[f]
        if f in own:   # e.g. the rate of an irregular stick-slip run: S carries the two values' own uncertainty
            u = math.hypot(out[0].get(own[f], 0.0) / hi, out[1].get(own[f], 0.0) / lo) / (2 * step)
            if u > 0:
                noise[f] = u
    expected = {**{f: True for f in moves}, **{f: False for f in still}}
    checked = [f for f in features if f in mv]
    confirmed = None if not checked else all(mv[f] == expected[f] for f in checked)
    parts = [f"{f}: S = {sens[f]:+.4f}" + (f" +- {noise[f]:.2g} (own uncertainty of the values)" if f in noise else "")
             + f" ({'moves' if mv[f] else 'does not move'}; threshold {thr[f]:.4f}, "
             f"claim: {'moves' if expected[f] else 'does not move'})" for f in checked]
    verdict = {True: "confirms", False: "does not confirm", None: "cannot check"}[confirmed]
    from calib.present.display import display_units

    unit = model.parameters[path].unit if path in model.parameters.paths else ""
    text = f"This model {verdict} the claim '{claim}' at {path} = {display_units().text(p0, unit, 6)}: " + "; ".join(parts)
    if unavailable:
        text += ". Not checked: " + "; ".join(f"{f} ({r})" for f, r in unavailable.items())
    return ClaimCheck(claim, path, p0, reference_change, sens, thr, mv, expected, unavailable, confirmed, text + ".")


@dataclass(frozen=True)
class UnmetTarget:
    """A target missed by more than one uncertainty at the optimum. residual_sigma: (f - y)/sigma;
    blocked: [{path, bound, d_residual_per_ln}] parameters at a bound that would help;
    free_gradient_norm: how far the parameters not at a bound still move the residual, in sd per 10 % change of
    each (the norm over them; 0: nothing left to move);
    corner_value: the target's feature with every free parameter at the bound that helps this target
    (direction from the local gradient), other targets and the prior ignored: how far the box reaches."""

    name: str
    value: float
    target: float
    residual_sigma: float
    blocked: list
    free_gradient_norm: float
    corner_value: float | None
    corner_reason: str | None
    statement: str

    def to_dict(self) -> dict:
        return {"target": self.name, "value_si": self.value, "target_si": self.target,
                "residual_sigma": self.residual_sigma, "blocked_by_bounds": self.blocked,
                "free_gradient_sd_per_10_percent": self.free_gradient_norm, "helpful_corner_value_si": self.corner_value,
                "helpful_corner_failure": self.corner_reason, "statement": self.statement}


def check_claims(problem, values: dict) -> list[dict]:
    """Every claim of ``problem.model`` (``model.claims()``: ``(path, moves, still, text)``, e.g. the
    thesis's Bushing_3 remark on the rig) checked at ``values`` ({path: SI}) as JSON-ready dicts
    (:meth:`ClaimCheck.to_dict`); a check the model cannot evaluate is a dict with ``confirmed`` None
    and the reason in ``statement``. Models without claims give []."""
    out = []
    for path, moves, still, text in getattr(problem.model, "claims", lambda: ())():
        try:
            out.append(check_claim(problem.model, values, path, moves, still, text, problem.targets).to_dict())
        except EvaluationFailure as exc:
            out.append({"claim": text, "parameter": path, "confirmed": None,
                        "statement": f"claim check failed: {exc.reason}"})
    return out


def unmet_targets(problem, local_result, tol: float = 1e-3) -> list[UnmetTarget]:
    """Targets with |residual| > 1 at ``local_result``'s point (a :class:`~calib.sensitivity.local.LocalResult`).

    A parameter at a bound is named as one that would help only when it moves the target by at least
    :data:`~calib.sensitivity.local.NEGLIGIBLE_SD` over its range (the rule by which the identifiability
    statements say a parameter "does not change any fitted target"), so the two never contradict."""
    from calib.sensitivity.local import NEGLIGIBLE_SD

    space, t = problem.space, problem.targets
    x = space.as_vector(local_result.values)
    lo, hi = space.bounds()
    at_lo = x <= lo + tol * (hi - lo)
    at_hi = x >= hi - tol * (hi - lo)
    J = local_result.weighted_jacobian   # rows: fitted targets, d r / d u
    fitted = [i for i, w in enumerate(t.weights) if w > 0]
    out = []
    for row, i in enumerate(fitted):
        name = t.names[i]
        f = local_result.features[name]
        r = math.sqrt(t.weights[i]) * (f - t.values[i]) / t.sigmas[i]
        if abs(r) <= 1:
            continue
        g = J[row]
        # moving u_j by du changes r by g_j du; helpful direction: sign(du) = -sign(g_j r)
        blocked, free_grad = [], []
        for j, p in enumerate(space.parameters):
            helpful_up = g[j] * r < 0
            per_10_percent = g[j] * (math.log(1.1) if p.scale == "log" else 0.1 * abs(x[j]))
            if (abs(g[j]) * (hi[j] - lo[j]) >= NEGLIGIBLE_SD
                    and ((helpful_up and at_hi[j]) or (not helpful_up and at_lo[j]))):
                blocked.append({"path": p.path, "bound": "upper" if helpful_up else "lower",
                                "d_residual_per_internal_unit": float(g[j])})
            elif not (at_lo[j] or at_hi[j]):
                free_grad.append(per_10_percent)
        fg = float(np.linalg.norm(free_grad)) if free_grad else 0.0
        blocked.sort(key=lambda b: -abs(b["d_residual_per_internal_unit"]))
        names = ", ".join(f"{b['path']} ({b['bound']})" for b in blocked[:6]) or "none"
        unit = "" if t.units[i] in ("", "-", "dimensionless") else t.units[i]
        from calib.present.display import display_units

        shown = display_units()
        text = (f"{name}: model {shown.text(f, unit)} vs target {shown.text(t.values[i], unit)} ({r:+.2f} sd). "
                f"Parameters that would reduce the miss but sit at a bound: {names}. The free parameters inside "
                f"their bounds still move this residual by {fg:.2g} sd per 10 % change (all together)"
                + (": they trade this target against the others and the prior." if fg > 1e-6 else "."))
        corner = np.where(g * r < 0, hi, np.where(g * r > 0, lo, x))
        ev = evaluate_point(problem, corner)
        cv = ev.features.get(t.features[i]) if ev.ok else None
        if cv is not None:
            reach = (cv - t.values[i]) / t.sigmas[i]
            text += (f" With every free parameter at the bound that helps this target (the other targets ignored) "
                     f"the model gives {shown.text(cv, unit)} ({reach:+.2f} sd): "
                     + ("the bounds cannot meet it." if abs(reach) > 1 else "the box reaches it; the other targets "
                        "and the prior hold it back."))
        else:
            text += f" The model fails at that corner of the bounds: {ev.failure}."
        out.append(UnmetTarget(name, float(f), float(t.values[i]), float(r), blocked, fg, cv, ev.failure, text))
    return out
