"""Beam elements and Craig-Bampton against closed forms and the unreduced FE model."""
import numpy as np
import pytest
import scipy.linalg as sla

from core.errors import InputError
from model.rig.compile.craig_bampton import reduce
from model.rig.compile.fe import build_fe
from model.rig.spec.types import FlexBody, Material, Member

STEEL = Material("steel", 210e9, 0.3, 7850.0)


def _beam(n_el=20, section="rect", dims=(("b", 0.04), ("h", 0.02)), L=0.5, mass=None):
    from model.rig.compile.fe import section_properties
    mem = Member("a", "b", section, dims, n_el, (0.0, 0.0, 1.0))
    A = section_properties(mem).A
    m = 7850 * A * L if mass is None else mass
    return FlexBody("beam", "steel", m, 0, 0.0, (("a", (0.0, 0.0, 0.0)), ("b", (L, 0.0, 0.0))), (mem,))


def _clamped_frequencies(fe, node="a", k=4):
    free = np.setdiff1d(np.arange(fe.K.shape[0]), fe.dofs(node))
    w2 = sla.eigh(fe.K[np.ix_(free, free)], fe.M[np.ix_(free, free)], eigvals_only=True)[:k]
    return np.sqrt(w2) / (2 * np.pi)


def test_cantilever_matches_euler_bernoulli():
    fe = build_fe(_beam(), STEEL)
    f = _clamped_frequencies(fe)
    # closed form: f1 = (1.87510407^2 / 2 pi) sqrt(E I / (rho A L^4)); bending in the soft plane
    # (I = b h^3/12 with h = 0.02 m) and in the stiff plane (2x), 20 elements converge to < 1e-5
    I_soft, A, L = 0.04 * 0.02 ** 3 / 12, 0.04 * 0.02, 0.5
    f1 = 1.87510407 ** 2 / (2 * np.pi) * np.sqrt(210e9 * I_soft / (7850 * A * L ** 4))
    assert f[0] == pytest.approx(f1, rel=1e-5)
    assert f[1] == pytest.approx(2 * f1, rel=1e-5)    # stiff plane: b/h = 2
    # the 66.8 Hz that exudyn-facts.md quotes for this beam from beam theory
    assert f[0] == pytest.approx(66.8, abs=0.1)


def test_free_beam_has_six_rigid_modes_and_the_requested_mass():
    fe = build_fe(_beam(mass=3.0), STEEL)
    w2 = sla.eigh(fe.K, fe.M, eigvals_only=True)
    # six rigid-body roots, numerically zero next to the first elastic one (round-off ~1e-17 of the largest)
    assert np.max(np.abs(w2[:6])) < 1e-8 * w2[6]
    assert fe.mass == pytest.approx(3.0, rel=1e-12)


def test_torsion_of_a_tube_matches_closed_form():
    # clamped-free shaft: f = (1/4L) sqrt(G/rho) for the first torsion mode (J = Ip for a tube)
    fe = build_fe(_beam(n_el=40, section="tube", dims=(("d", 0.05), ("t", 0.004)), L=1.0), STEEL)
    f = _clamped_frequencies(fe, k=12)
    G = 210e9 / 2.6
    f_t = np.sqrt(G / 7850) / 4.0
    assert np.min(np.abs(f - f_t)) / f_t < 2e-3   # 40 linear torsion elements: error ~ (pi/80)^2/... < 0.2 %


def test_craig_bampton_converges_to_the_full_model(spec_nominal):
    body = spec_nominal.flex["knuckle"]
    fe = build_fe(body, spec_nominal.materials[body.material])
    interface = ["hub", "top", "steer", "pin_top", "pin_bot", "g1", "g2"]
    # reference: the full FE model, clamped at the interface's hub node
    full = np.sort(np.sqrt(np.abs(sla.eigh(fe.K, fe.M, eigvals_only=True)[6:14])) / (2 * np.pi))
    errors = []
    for n in (0, 2, 4, 8, 16, 32):
        cb = reduce(fe, interface, n)
        f = np.sqrt(np.abs(sla.eigh(cb.K, cb.M, eigvals_only=True)[6:14])) / (2 * np.pi)
        assert np.all(f >= full * (1 - 1e-9))     # Rayleigh-Ritz: a reduced model is never softer
        errors.append(np.max(f / full - 1))
    assert all(b <= a + 1e-12 for a, b in zip(errors, errors[1:]))   # monotone convergence
    assert errors[0] > 0.3 and errors[-1] < 1e-3                      # Guyan alone is poor; 32 modes converge
    exact = reduce(fe, interface, "all")
    f = np.sqrt(np.abs(sla.eigh(exact.K, exact.M, eigvals_only=True)[6:14])) / (2 * np.pi)
    assert f == pytest.approx(full, rel=1e-8)                         # all modes: a change of basis


def test_too_many_modes_is_an_input_error(spec_nominal):
    body = spec_nominal.flex["tierod"]
    fe = build_fe(body, spec_nominal.materials[body.material])
    with pytest.raises(InputError, match="modes"):
        reduce(fe, ["inner", "outer"], 10_000)
