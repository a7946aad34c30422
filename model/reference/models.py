"""The thesis's reference models with every parameter as the thesis prints it.

SDOF mass on belt (section 2.2.1, Fig. 2.2): v = 1 m/s, m = 2 kg, k = 10 kN/m, N = 10 kN; Case A
the velocity-dependent law (mag 0.4, fr 1.25, i.e. mu 0.5 -> 0.4 as the text says), Case B constant
friction 0.5. Initial state eq. (2.7): x = 0, x' = v (the mass rides on the belt).

3-DOF drivetrain (Fig. 2.5, eq. (2.8), Appendices A and B): values exactly as Appendix B's listing
computes them, OCR repaired as in ``tests/data/octave_3dof/README.md``. Kept as printed: ``k1``
divides by 0.017 but ``c1`` by 0.0174, and the ``[Nm]`` comments on a translational model (the
rotational drive shaft turned translational with ``M = J/r^2``, footnote 3). The text's Fig. 2.5
names the suspension ``k2, c2``; the code names it ``k3, c3``: both names are accepted here.
Drive force ``F_e(t) = 4310 N * (sin(2 pi t / 1 s) for t < 0.25 s, else 1)``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np

from core.errors import InputError
from model.friction import ExponentialLaw, SwitchLaw
from model.friction._ops import ops_for
from model.reference.system import LinearFrictionSystem


@dataclass(frozen=True)
class SdofParameters:
    """SI values: v m/s, m kg, k N/m, N N."""

    v: float = 1.0
    m: float = 2.0
    k: float = 1.0e4
    N: float = 1.0e4


@dataclass(frozen=True)
class ThreeDofParameters:
    """SI values (kg, N/m, N s/m, N, s). ``F_e`` is the drive force after the ramp."""

    m1: float = 200.0
    m2: float = 2.56615e5 / 140.1540 ** 2
    m3: float = 9.7898
    k1: float = 5e5 / 1000 / 0.017 / 0.14 ** 2
    k3: float = 3000.0 * 1000
    c1: float = 50.0 / 1000 / 0.0174 / 0.14 ** 2
    c3: float = 5.0e-2 * 1000
    N: float = 7200.0
    F_e: float = 4310.0
    ramp_time: float = 0.25
    ramp_period: float = 1.0


ALIASES = {"k2": "k3", "c2": "c3"}

# Appendix B regularization (alfa, beta, fr, mag, epsi) for the 3-DOF; the SDOF Case A uses mag 0.4.
THESIS_3DOF_FRICTION = ExponentialLaw(mag=0.402, fr=1.25, alfa=50.0, beta=1000.0, epsi=100.0)
SDOF_CASE_A_FRICTION = ExponentialLaw(mag=0.4, fr=1.25, alfa=50.0, beta=1000.0, epsi=100.0)
SDOF_CASE_B_FRICTION = ExponentialLaw(mag=0.5, fr=1.0, alfa=50.0, beta=1000.0, epsi=100.0)
SDOF_CASE_A_SWITCH = SwitchLaw(mu_s=0.5, mu_k=0.4)


def with_overrides(params, overrides: dict[str, float] | None):
    """Return ``params`` with ``overrides`` applied (names as printed; unknown names are an error)."""
    if not overrides:
        return params
    known = {f.name for f in fields(params)}
    clean = {}
    for name, value in overrides.items():
        key = ALIASES.get(name, name)
        if key not in known:
            raise InputError(f"parameter '{name}'", f"must be one of {sorted(known | set(ALIASES))}", name,
                             "use a parameter name of the model")
        clean[key] = float(value)
    return replace(params, **clean)


def _check_positive(params, names):
    for name in names:
        value = getattr(params, name)
        if not (value > 0 and math.isfinite(value)):
            raise InputError(f"parameter '{name}'", "must be a finite value > 0", value,
                             "give a positive SI value")


def sdof_system(params: SdofParameters = SdofParameters()) -> LinearFrictionSystem:
    """Mass on belt, eq. (2.6): ``m x'' + k x = mu(v - x') N``."""
    _check_positive(params, ("m", "k", "N"))
    v = params.v
    return LinearFrictionSystem(
        M=np.array([[params.m]]), C=np.zeros((1, 1)), K=np.array([[params.k]]), w=np.array([-1.0]),
        normal_force=params.N, force=lambda t: np.zeros(1),
        surface_velocity=lambda t: v, surface_acceleration=lambda t: 0.0,
        x0=np.zeros(1), v0=np.array([v]), dof_names=("x",), name="sdof")


def drive_force(t, params: ThreeDofParameters = ThreeDofParameters()):
    """Appendix B: ``F_e * (sin(2 pi t / T) * (t < t_ramp) + (t >= t_ramp))`` in N.

    ``t`` in s: a float, a numpy array (vectorised) or a casadi symbol (for the CVODES path)."""
    op = ops_for(t)
    t = op.asarray(t)
    ramp = op.sin(2 * np.pi * t / params.ramp_period)
    return params.F_e * op.where(t < params.ramp_time, ramp, 1.0)


def _drive_vector(t, params: ThreeDofParameters):
    """``[F_e(t), 0, 0]`` N: the drive acts on the transmission m1 (numpy or casadi, like ``t``)."""
    return ops_for(t).stack((drive_force(t, params), 0.0, 0.0))


def three_dof_system(params: ThreeDofParameters = ThreeDofParameters()) -> LinearFrictionSystem:
    """Eq. (2.8) in the form ``M x'' + C x' + K x = f(t) - w F``, ``w = [0, 1, -1]``."""
    _check_positive(params, ("m1", "m2", "m3", "k1", "k3", "N"))
    p = params
    K = np.array([[p.k1, -p.k1, 0.0], [-p.k1, p.k1, 0.0], [0.0, 0.0, p.k3]])
    C = np.array([[p.c1, -p.c1, 0.0], [-p.c1, p.c1, 0.0], [0.0, 0.0, p.c3]])
    M = np.diag([p.m1, p.m2, p.m3])
    return LinearFrictionSystem(
        M=M, C=C, K=K, w=np.array([0.0, 1.0, -1.0]), normal_force=p.N,
        force=lambda t: _drive_vector(t, p),
        surface_velocity=lambda t: 0.0, surface_acceleration=lambda t: 0.0,
        x0=np.zeros(3), v0=np.zeros(3), dof_names=("x1", "x2", "x3"), name="3dof")
