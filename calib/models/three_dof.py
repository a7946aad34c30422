"""The 3-DOF reference drivetrain (eq. 2.8) as a calibration model.

Features are cheap, deterministic and respond to the parameters (the printed 3-DOF has no sustained
stick-slip: the disc runs away after 0.18 s, see the Octave reference README, so a stick-slip
frequency would not be a feature of this model):

- ``stick_mode_{1,2}_frequency`` Hz, ``stick_mode_{1,2}_damping_ratio`` -: undamped natural
  frequencies and modal damping ratios (``phi' C phi / (2 omega)``, mass-normalized ``phi``) of the
  stick state, where disc m2 and brake m3 move as one body of mass ``m2 + m3`` held by k1 (to m1)
  and k3 (to ground). This is what ADAMS's Table 6.1 lists for the rig (undamped frequency, ratio).
- ``slip_drivetrain_frequency`` Hz: the m1-m2 mode of the slip state, ``sqrt(k1 (1/m1 + 1/m2))``.
- ``slip_brake_frequency`` Hz: the m3 mode of the slip state, ``sqrt(k3/m3)`` (the 88 Hz the Octave
  run shows m3 ringing at after run-away).
- ``slip_brake_damping_ratio`` -: damping ratio of the brake mode of the slip state linearized at
  the sliding speed ``reference_sliding_speed`` (eq. 2.9: ``C + N dmu/dv w w'``), from the quadratic
  eigenproblem. Default 2 mm/s, where the thesis's law gives about -0.0106 (the negative slope
  that drives stick-slip). The value is not monotonic in the speed (measured: +0.0099 at 0.1 mm/s,
  -0.11 at 1.6 mm/s, +0.0046 above 3 mm/s): very steep slopes lock x2 and x3 together through the
  negative dashpot, so the reference speed is part of the feature's definition. A brake mode that is
  not oscillatory is reported as a failed evaluation.
- ``peak_friction_force`` N: ``N * max_v mu(v)``, the break-away force (the 3-DOF's counterpart of
  the rig's static friction, eq. 4.10).
- with ``options = { time_domain = true }`` also ``breakaway_time`` s: the first slip onset
  (``|v_rel|`` above 1 mm/s, the Octave reference's definition) of the Appendix B run integrated by
  ``model.solve.regularized.simulate_regularized`` up to ``simulation_end`` (default 0.2 s); the
  Octave reference gives 0.138521 s (this gives 0.1386 s, measured with the lead's solver, ~65 ms per
  evaluation instead of ~1 ms).

Parameters: m1, m2, m3 kg; k1, k3 N/m; c1, c3 N s/m; N N; friction.mag, friction.fr (the exponential
law of Appendix B). Default bounds: nominal /10 .. x10 on a log scale; mag 0.1..1, fr 1..2 (linear).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np
from scipy.linalg import eig, eigh

from calib.problem.parameters import Parameter, ParameterSpace, Physical
from core.errors import EvaluationFailure, InputError
from model.reference import THESIS_3DOF_FRICTION, ThreeDofParameters, with_overrides

UNITS = {"m1": "kg", "m2": "kg", "m3": "kg", "k1": "N/m", "k3": "N/m", "c1": "N*s/m", "c3": "N*s/m",
         "N": "N", "friction.mag": "dimensionless", "friction.fr": "dimensionless"}

FEATURES = {
    "stick_mode_1_frequency": "Hz", "stick_mode_2_frequency": "Hz",
    "stick_mode_1_damping_ratio": "dimensionless", "stick_mode_2_damping_ratio": "dimensionless",
    "slip_drivetrain_frequency": "Hz", "slip_brake_frequency": "Hz",
    "slip_brake_damping_ratio": "dimensionless", "peak_friction_force": "N",
}
SYMBOLIC_FEATURES = ("stick_mode_1_frequency", "stick_mode_2_frequency", "stick_mode_1_damping_ratio",
                     "stick_mode_2_damping_ratio", "slip_drivetrain_frequency", "slip_brake_frequency")
OPTIONS = {"reference_sliding_speed": "m/s", "time_domain": bool, "simulation_end": "s"}
TIME_DOMAIN_FEATURES = {"breakaway_time": "s"}
PARAMETER_SETS = ("thesis",)


# what each parameter can physically be: masses and the normal force > 0, stiffness and damping >= 0,
# the friction coefficient in [0, 2], the static/dynamic ratio >= 0
PHYSICAL = {"m1": Physical(0.0, math.inf, True, "a mass: > 0"), "m2": Physical(0.0, math.inf, True, "a mass: > 0"),
            "m3": Physical(0.0, math.inf, True, "a mass: > 0"), "k1": Physical(0.0, math.inf, False, "a stiffness: >= 0"),
            "k3": Physical(0.0, math.inf, False, "a stiffness: >= 0"), "c1": Physical(0.0, math.inf, False, "a damping: >= 0"),
            "c3": Physical(0.0, math.inf, False, "a damping: >= 0"), "N": Physical(0.0, math.inf, True, "a normal force: > 0"),
            "friction.mag": Physical(0.0, 2.0, False, "a friction coefficient in [0, 2]"),
            "friction.fr": Physical(0.0, math.inf, False, "a ratio of friction coefficients: >= 0")}


def _default_space(base: ThreeDofParameters, law) -> ParameterSpace:
    params = []
    for name in ("m1", "m2", "m3", "k1", "k3", "c1", "c3", "N"):
        v = getattr(base, name)
        params.append(Parameter(name, UNITS[name], v, v / 10, v * 10, "log", PHYSICAL[name]))
    params.append(Parameter("friction.mag", "dimensionless", law.mag, 0.1, 1.0, "lin", PHYSICAL["friction.mag"]))
    params.append(Parameter("friction.fr", "dimensionless", law.fr, 1.0, 2.0, "lin", PHYSICAL["friction.fr"]))
    return ParameterSpace(tuple(params))


def quadratic_eigenvalues(M, C, K):
    """Eigenvalues (2n,) 1/s and right eigenvectors (n, 2n) of ``(M s^2 + C s + K) x = 0``.

    Companion (first-order) form ``A z = s B z`` with ``z = [x, s x]``, after scaling time by
    ``w0 = sqrt(|K|/|M|)`` (``s = w0 * sigma``) so that all blocks are of order one: unscaled, the
    round-off of ``eig`` (eps * |K|/|M|, here ~1e-9 1/s) shows up in finite-difference derivatives of a
    damping ratio. Kept private and small so the shared ``model.stability.quadratic_eigenvalues``
    can replace it.
    """
    n = M.shape[0]
    w0 = math.sqrt(np.linalg.norm(K) / np.linalg.norm(M))
    Ks, Cs = K / w0 ** 2, C / w0
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Ks, -Cs]])
    B = np.block([[np.eye(n), np.zeros((n, n))], [np.zeros((n, n)), M]])
    sigma, z = eig(A, B)
    return w0 * sigma, z[:n]


def stick_closed_form(m1, m23, k1, k3, c1, c3, sqrt):
    """Closed-form undamped frequencies (Hz) and modal damping ratios of the 2-DOF stick state.

    ``det(K - lam M) = m1 m23 lam^2 - (k1 m23 + (k1 + k3) m1) lam + k1 k3``; mode shape
    ``phi = [k1, k1 - lam m1]``. Works for floats (``sqrt=math.sqrt``) and casadi (``sqrt=casadi.sqrt``).
    Returns ((f1, f2), (zeta1, zeta2)), mode 1 the lower.
    """
    A = m1 * m23
    B = k1 * m23 + (k1 + k3) * m1
    disc = sqrt(B * B - 4 * A * k1 * k3)
    freqs, zetas = [], []
    for lam in ((B - disc) / (2 * A), (B + disc) / (2 * A)):
        omega = sqrt(lam)
        p1, p2 = k1, k1 - lam * m1
        modal_mass = m1 * p1 * p1 + m23 * p2 * p2
        modal_damping = c1 * (p1 - p2) * (p1 - p2) + c3 * p2 * p2
        freqs.append(omega / (2 * math.pi))
        zetas.append(modal_damping / (2 * omega * modal_mass))
    return tuple(freqs), tuple(zetas)


@dataclass(frozen=True)
class ThreeDofModel:
    """Adapter of :func:`model.reference.three_dof_system` to :class:`calib.models.CalibrationModel`."""

    base: ThreeDofParameters
    law: object
    reference_sliding_speed: float = 2e-3
    time_domain: bool = False
    simulation_end: float = 0.2
    name: str = "3dof"

    @classmethod
    def from_parameter_set(cls, parameter_set: str, options: dict) -> "ThreeDofModel":
        if parameter_set not in PARAMETER_SETS:
            raise InputError("model.parameter_set", f"the 3dof model has {PARAMETER_SETS}", parameter_set,
                             'use parameter_set = "thesis"')
        from calib.problem.model import parse_options

        kwargs = parse_options("3dof", options, OPTIONS)
        if kwargs.get("time_domain"):
            try:
                import model.solve.regularized  # noqa: F401
            except ImportError:
                raise InputError("model.options.time_domain", "needs model.solve.regularized, which is not "
                                 "installed here", True, "set time_domain = false") from None
        if kwargs.get("reference_sliding_speed", 1.0) <= 0:
            raise InputError("model.options.reference_sliding_speed", "must be > 0 m/s",
                             options["reference_sliding_speed"], "give a positive sliding speed")
        return cls(ThreeDofParameters(), THESIS_3DOF_FRICTION, **kwargs)

    @property
    def parameters(self) -> ParameterSpace:
        return _default_space(self.base, self.law)

    @property
    def features(self) -> dict[str, str]:
        return {**FEATURES, **(TIME_DOMAIN_FEATURES if self.time_domain else {})}

    def _resolve(self, values: dict[str, float]):
        unknown = sorted(set(values) - set(UNITS))
        if unknown:
            raise InputError("3dof parameters", f"must be among {sorted(UNITS)}", unknown, "use a known path")
        mech = {k: v for k, v in values.items() if not k.startswith("friction.")}
        fric = {k.split(".", 1)[1]: v for k, v in values.items() if k.startswith("friction.")}
        try:
            params = with_overrides(self.base, mech)
            law = replace(self.law, **fric)
            for f in fields(params):
                if not math.isfinite(getattr(params, f.name)):
                    raise EvaluationFailure(f"parameter {f.name} is not finite")
        except InputError as exc:  # an optimizer stepped outside the physical range
            raise EvaluationFailure(f"invalid parameters: {exc}") from None
        return params, law

    def evaluate(self, values: dict[str, float]) -> dict[str, float]:
        p, law = self._resolve(values)
        if min(p.m1, p.m2, p.m3, p.k1, p.k3) <= 0:
            raise EvaluationFailure("masses and stiffnesses must be > 0")
        out = {}
        Ms = np.diag([p.m1, p.m2 + p.m3])
        Ks = np.array([[p.k1, -p.k1], [-p.k1, p.k1 + p.k3]])
        Cs = np.array([[p.c1, -p.c1], [-p.c1, p.c1 + p.c3]])
        lam, phi = eigh(Ks, Ms)  # mass-normalized modes, ascending
        for i in range(2):
            omega = math.sqrt(lam[i])
            out[f"stick_mode_{i + 1}_frequency"] = omega / (2 * math.pi)
            out[f"stick_mode_{i + 1}_damping_ratio"] = float(phi[:, i] @ Cs @ phi[:, i]) / (2 * omega)
        lam_d = eigh(np.array([[p.k1, -p.k1], [-p.k1, p.k1]]), np.diag([p.m1, p.m2]), eigvals_only=True)
        out["slip_drivetrain_frequency"] = math.sqrt(lam_d[-1]) / (2 * math.pi)
        out["slip_brake_frequency"] = math.sqrt(p.k3 / p.m3) / (2 * math.pi)
        out["slip_brake_damping_ratio"] = self._slip_brake_damping(p, law)
        out["peak_friction_force"] = p.N * law.peak()[1]
        if self.time_domain:
            out["breakaway_time"] = self._breakaway_time(p, law)
        return out

    def _breakaway_time(self, p: ThreeDofParameters, law) -> float:
        from model.reference import three_dof_system
        from model.solve.regularized import simulate_regularized

        t_eval = np.linspace(0.0, self.simulation_end, int(self.simulation_end * 1e4) + 1)  # 0.1 ms grid
        traj = simulate_regularized(three_dof_system(p), law, self.simulation_end, t_eval=t_eval, stick_tolerance=1e-3)
        slips = [t for t, kind in traj.events if kind == "slip"]
        if not slips:
            raise EvaluationFailure(f"no break-away before {self.simulation_end:g} s")
        return float(slips[0])

    def mode_shapes(self, values: dict[str, float]) -> dict:
        """Undamped modes per state: ``{state: (frequencies (n_modes,) Hz, shapes (n_dof, n_modes) -, dof names)}``.

        Stick: the 2-DOF (m1; m2+m3 locked). Slip: the full 3-DOF without friction stiffness, rigid
        drivetrain mode dropped. Shapes are scaled to unit maximum magnitude.
        """
        p, _ = self._resolve(values)
        Ms = np.diag([p.m1, p.m2 + p.m3])
        Ks = np.array([[p.k1, -p.k1], [-p.k1, p.k1 + p.k3]])
        lam_s, phi_s = eigh(Ks, Ms)
        M = np.diag([p.m1, p.m2, p.m3])
        K = np.array([[p.k1, -p.k1, 0.0], [-p.k1, p.k1, 0.0], [0.0, 0.0, p.k3]])
        lam, phi = eigh(K, M)
        keep = lam > 1e-9 * lam.max()
        norm = lambda v: v / v[np.argmax(np.abs(v), axis=0), np.arange(v.shape[1])]  # noqa: E731
        return {"stick": (np.sqrt(lam_s) / (2 * math.pi), norm(phi_s), ("x1", "x2 = x3")),
                "slip": (np.sqrt(lam[keep]) / (2 * math.pi), norm(phi[:, keep]), ("x1", "x2", "x3"))}

    def _slip_brake_damping(self, p: ThreeDofParameters, law) -> float:
        w = np.array([0.0, 1.0, -1.0])
        M = np.diag([p.m1, p.m2, p.m3])
        K = np.array([[p.k1, -p.k1, 0.0], [-p.k1, p.k1, 0.0], [0.0, 0.0, p.k3]])
        C = np.array([[p.c1, -p.c1, 0.0], [-p.c1, p.c1, 0.0], [0.0, 0.0, p.c3]])
        C = C + p.N * float(law.dmu_dv(self.reference_sliding_speed)) * np.outer(w, w)
        s, x = quadratic_eigenvalues(M, C, K)
        share = np.abs(x[2]) / np.maximum(np.linalg.norm(x, axis=0), 1e-300)
        candidates = [i for i in range(len(s)) if s[i].imag > 0 and share[i] > 0.5]
        if not candidates:
            raise EvaluationFailure(
                f"slip brake mode not found: no oscillatory eigenvalue dominated by x3 at "
                f"{self.reference_sliding_speed * 1e3:g} mm/s (overdamped by the friction slope)")
        i = max(candidates, key=lambda j: share[j])
        return float(-s[i].real / abs(s[i]))

    def symbolic_features(self, values: dict) -> dict:
        """Casadi expressions of :data:`SYMBOLIC_FEATURES` for symbolic ``values`` (others nominal)."""
        import casadi

        get = lambda name: values.get(name, getattr(self.base, name))  # noqa: E731
        (f1, f2), (z1, z2) = stick_closed_form(get("m1"), get("m2") + get("m3"), get("k1"), get("k3"),
                                               get("c1"), get("c3"), casadi.sqrt)
        return {
            "stick_mode_1_frequency": f1, "stick_mode_2_frequency": f2,
            "stick_mode_1_damping_ratio": z1, "stick_mode_2_damping_ratio": z2,
            "slip_drivetrain_frequency": casadi.sqrt(get("k1") * (1 / get("m1") + 1 / get("m2"))) / (2 * math.pi),
            "slip_brake_frequency": casadi.sqrt(get("k3") / get("m3")) / (2 * math.pi),
        }
