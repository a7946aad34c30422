"""Derivatives of the rig adapter's features along parameter directions (its ``feature_jacobian`` hook).

A direction is ``{path: d value / d t}`` (SI per unit t): a free parameter together with the paths
tied to it, per unit of ``ln p`` on a log scale. For each direction the rig is compiled twice, at
``t = +-h`` (``h`` moves the paths by JACOBIAN_STEP relative; through the adapter's cached structure,
:meth:`calib.models.rig.RigCalibrationModel.compiled`), and those two compiles serve every feature:

- ``mode_a_frequency``, ``mode_b_frequency`` and their damping ratios: exact first-order eigenvalue
  perturbation of the tracked stick-state modes (:class:`TrackedEigen`) with the stick state's M, C,
  K differenced between the two compiles (one eigen-solve per Jacobian instead of two per direction;
  checked against central differences of the modes in tests);
- ``static_friction_coefficient``: central difference of the friction law's peak (the law is linear
  in mu_s, so exact to round-off);
- ``stick_slip_frequency`` (limit-cycle features), a stable orbit: exact, the implicit function
  theorem on the orbit (:func:`calib.models.rig_orbit.orbit_frequency_gradient`) with the reduced
  system's fields differenced on the orbit's fixed basis;
- ``stick_slip_frequency`` of an irregular run: a model, labelled as such. The run's mean rate has no
  derivative; what steers an optimizer is the trend of the rate across the band of irregular runs
  between two stable orbits. Measured at the main study's modal fit: the stable orbits' own slope
  d f / d mu_d is 4.2 Hz (a stair tread: f_ss is piecewise smooth, each piece one pattern of
  break-away against the ringing; 3.47 .. 3.49 Hz over mu_d 0.2875 .. 0.2925), the unstable orbits'
  2.5 .. 2.8 Hz, the irregular runs' rates rise 2.98 -> 3.39 Hz over mu_d 0.2725 .. 0.285 (33 Hz)
  and the stable orbits across the band 2.49 -> 3.47 Hz over 0.27 .. 0.2875 (56 Hz). The friction
  columns take the energy-balance trend instead: the rod force drops by a friction drop ~ (mu_s -
  mu_d) N and is rebuilt at k_eff v, so f ~ k_eff v / (mu_s - mu_d) (sec. 6.1, eq. 6.1's
  idealisation), ``d f / d mu_d = -d f / d mu_s = f / (mu_s - mu_d)`` (70 Hz at f = 3.5 Hz, mu_s -
  mu_d = 0.05); the other columns the unstable orbit's derivative; zeros where the search found no
  orbit at all.

The modal features and f_ss are those of the adapter's modal and limit-cycle groups
(:mod:`calib.models.rig_groups`, ``shared_jacobian``), computed here together because they share the
two compiles. Every group's own hook adds the rest: ``stick_mode_frequency`` of a simulated dataset
(the dataset group, targets measured at a condition): the stuck rig's eigenfrequency at that
condition, differenced (:func:`calib.models.rig_dataset.stick_mode_derivatives`); the other dataset
features are left to the caller.

A direction that moves a structural path (masses, stiffness scales, effects: anything
:func:`model.rig.compile.structure_paths` does not list) recompiles the rig in new coordinates, where
the two compiles' matrices cannot be differenced: the modes are then central differences of the
features and f_ss is left out for that direction. The other stick-slip features (ratio, peak rod
force) are left out altogether. What is left out the caller differences
(:func:`calib.problem.objective.residual_jacobian`).
"""
from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from calib.problem.model import FeatureJacobian
from calib.models.rig_orbit import counted, orbit_frequency_gradient, orbit_point, point_difference
from core.errors import EvaluationFailure, InputError
from model.rig.compile import structure_paths

# relative step of the differenced compiles: the compile step's fields are smooth; 1e-4 leaves a
# truncation error ~1e-8 and a round-off error ~1e-12 / 1e-4 = 1e-8 relative (the limit-cycle
# sensitivities use the same step, model/rig/orbit/sensitivity.py)
JACOBIAN_STEP = 1e-4
MODAL = ("mode_a_frequency", "mode_b_frequency", "mode_a_damping_ratio", "mode_b_damping_ratio")


def step_along(values: dict, direction: dict) -> float:
    """Step h along ``direction`` changing the paths it moves by at most JACOBIAN_STEP relative."""
    ratios = [abs(values[p] / d) for p, d in direction.items() if d != 0 and values[p] != 0]
    if ratios:
        return JACOBIAN_STEP * min(ratios)
    size = max((abs(d) for d in direction.values()), default=0.0)
    if size == 0:
        raise InputError("Jacobian direction", "must move at least one path", direction, "give a nonzero direction")
    return JACOBIAN_STEP / size


def state_matrix(state) -> np.ndarray:
    """A (2n, 2n) of M x'' + C x' + K x = 0 (as :func:`model.rig.modes.complex_modes` builds it)."""
    n = state.n
    Minv = np.linalg.inv(state.M)
    return np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ state.K, -Minv @ state.C]])


class TrackedEigen:
    """Right/left eigenvectors of the tracked modes A and B of the stick state at one point.

    With the state-space right vector ``[phi; lambda phi]`` and left vector ``[psi1; psi2]`` of A, the
    quadratic problem's left vector is ``w = M^-H psi2`` and ``d lambda = -w^H (dK + lambda dC +
    lambda^2 dM) phi / ([psi1; psi2]^H [phi; lambda phi])``: only dM, dC, dK enter, differenced on the
    compiled matrices themselves (differencing M^-1 K instead leaves its round-off, ~1e-16 of entries
    up to 2e14 1/s^2, divided by the step: measured up to 3x the true derivative of a weak bushing)."""

    def __init__(self, compiled, found: dict):
        st = compiled.stick
        n = st.n
        lam, vl, vr = sla.eig(state_matrix(st), left=True, right=True)
        Minv_h = np.linalg.inv(st.M).conj().T
        self.vectors = {}
        for label, tr in found.items():
            i = int(np.argmin(np.abs(lam - tr.mode.eigenvalue)))
            if abs(lam[i] - tr.mode.eigenvalue) > 1e-6 * abs(tr.mode.eigenvalue):
                raise EvaluationFailure(f"mode {label}: eigenvalue {tr.mode.eigenvalue} not found again")
            self.vectors[label] = (complex(lam[i]), vr[:n, i], Minv_h @ vl[n:, i], complex(np.vdot(vl[:, i], vr[:, i])))

    def derivatives(self, dM: np.ndarray, dC: np.ndarray, dK: np.ndarray) -> dict:
        """{feature: d feature} for changes dM, dC, dK (n, n) of the stick state."""
        out = {}
        for label, (lam, phi, w, denom) in self.vectors.items():
            dlam = complex(-np.vdot(w, (dK + lam * dC + lam * lam * dM) @ phi) / denom)
            a = abs(lam)
            da = (lam.conjugate() * dlam).real / a
            key = label.lower()
            out[f"mode_{key}_frequency"] = da / (2 * np.pi)
            out[f"mode_{key}_damping_ratio"] = -(dlam.real * a - lam.real * da) / a ** 2
        return out


def rig_feature_jacobian(model, values: dict, directions: dict, features=None) -> FeatureJacobian:
    """The hook's work for the rig adapter ``model`` (module docstring)."""
    wanted = set(model.features if features is None else features)
    shared = {g.shared_jacobian for g in model.groups}   # what the shared compiled pair serves (rig_groups)
    modal = [f for f in MODAL if f in wanted] if "modal" in shared else []
    with_mu = "static_friction_coefficient" in wanted and "modal" in shared
    with_fss = "stick_slip_frequency" in wanted and "limit_cycle" in shared
    derivs = {f: {} for f in modal + (["static_friction_coefficient"] if with_mu else [])
              + (["stick_slip_frequency"] if with_fss else [])}
    compiled0 = model.compiled(values)
    eigen = TrackedEigen(compiled0, model.tracked_modes(values, compiled0)) if modal else None
    orbit = model.orbit(values, compiled0) if with_fss else None
    trend = with_fss and not counted(orbit)
    fields, friction_part, recompiled = {}, {}, []
    for name, direction in (directions.items() if derivs else ()):
        h = step_along(values, direction)
        if any(not p.startswith(structure_paths()) for p in direction):
            # a structural path recompiles the rig in new coordinates (Craig-Bampton bases, constraint null
            # spaces): matrices of the two compiles are not comparable, so the modes are differenced as
            # features and f_ss is left to the caller
            recompiled.append(name)
            sides = [model.tracked_modes({**values, **{p: values[p] + sign * h * d for p, d in direction.items()}})
                     for sign in (1.0, -1.0)]
            for f in modal:
                lab, what = f.split("_")[1].upper(), f.split("_", 2)[2]
                attr = "frequency_hz" if what == "frequency" else "damping_ratio"
                derivs[f][name] = (getattr(sides[0][lab].mode, attr) - getattr(sides[1][lab].mode, attr)) / (2 * h)
            if with_mu:
                derivs["static_friction_coefficient"][name] = 0.0 if "friction.mu_s" not in direction else None
            continue
        sides = []
        for sign in (1.0, -1.0):
            moved = {**values, **{p: values[p] + sign * h * d for p, d in direction.items()}}
            compiled = model.compiled(moved)
            point = None
            if with_fss:
                # an irregular run: the friction columns come from the trend, the fields move without them
                field_values = {**moved, **{p: values[p] for p in TREND if p in direction}} if trend else moved
                c = compiled if field_values == moved else model.compiled(field_values)
                point, _ = orbit_point(c, model.law(c, "switch"), model.orbit_search, orbit.basis)
            sides.append((compiled, point))
        (c_plus, p_plus), (c_minus, p_minus) = sides
        if trend:
            friction_part[name] = sum(TREND[p] * d for p, d in direction.items() if p in TREND)
        if modal:
            sp, sm = c_plus.stick, c_minus.stick
            d = eigen.derivatives(*((getattr(sp, k) - getattr(sm, k)) / (2 * h) for k in ("M", "C", "K")))
            for f in modal:
                derivs[f][name] = d[f]
        if with_mu:
            derivs["static_friction_coefficient"][name] = (
                float(model.law(c_plus).peak()[1]) - float(model.law(c_minus).peak()[1])) / (2 * h)
        if with_fss:
            fields[name] = point_difference(p_plus, p_minus, h)
    step = f"relative step {JACOBIAN_STEP:g}"
    methods = {f: f"exact: eigenvalue perturbation of the tracked stick-state mode (M, C, K differenced, {step})"
               for f in modal}
    if recompiled:
        for f in modal:
            methods[f] = (f"exact for the directions that keep the compiled structure; central differences of the "
                          f"feature for {recompiled} (recompiled, {step})" if len(recompiled) < len(directions)
                          else f"central differences of the feature (recompiled rig, {step})")
    if with_mu:
        methods["static_friction_coefficient"] = f"central difference of the friction law's peak ({step})"
    if with_mu:
        derivs["static_friction_coefficient"] = {k: v for k, v in derivs["static_friction_coefficient"].items()
                                                 if v is not None}
    if with_fss and not fields:
        derivs.pop("stick_slip_frequency")
    elif with_fss:
        try:
            derivs["stick_slip_frequency"], how = orbit_frequency_gradient(orbit, fields)
            methods["stick_slip_frequency"] = f"{how} (system fields differenced on the orbit's basis, {step})"
        except EvaluationFailure as exc:
            derivs["stick_slip_frequency"] = {name: 0.0 for name in directions}
            methods["stick_slip_frequency"] = f"none: the search found no orbit, row left 0 ({exc.reason})"
        if trend:
            f = orbit.cycle.run_frequency_hz
            drop = values["friction.mu_s"] - values["friction.mu_d"]
            for name, part in friction_part.items():
                derivs["stick_slip_frequency"][name] += part * f / drop
            methods["stick_slip_frequency"] += ("; friction columns: energy-balance trend f ~ 1 / (mu_s - mu_d) of an "
                                                "irregular run's rate (a model)")
        if recompiled:
            methods["stick_slip_frequency"] += f"; {recompiled} left to the caller (recompiled rig)"
    for g in model.groups:   # the groups' own derivatives (the dataset group's stick modes)
        got, how = g.jacobian(model, values, directions, wanted)
        derivs.update(got)
        methods.update(how)
    return FeatureJacobian(derivs, methods)


# d ln f / d path per unit (mu_s - mu_d) of the energy-balance trend (module docstring); used as
# TREND[p] * f / (mu_s - mu_d)
TREND = {"friction.mu_d": 1.0, "friction.mu_s": -1.0}
