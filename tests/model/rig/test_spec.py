"""The rig file against the thesis's tables, and the loader's error messages."""
import numpy as np
import pytest

from core.errors import InputError, UnitError
from model.rig.spec.load import load_rig, packaged_rig

# Table 5.1 (ADAMS names -> rig names; PART_10/11 are the ghost connectors)
TABLE_5_1 = ["caliper", "outer_back_plate", "inner_back_plate", "pad_outer", "pad_inner", "disc", "con1", "con2",
             "con3", "uca", "tierod", "knuckle", "lca", "bjb", "fork", "piston", "ghost_1", "ghost_2"]
TABLE_5_2_JOINTS = ["JOINT_FIX_PO_OBP", "JOINT_FIX_PI_IBP", "JOINT_TRANS_CALI_PIST", "JOINT_FIX_PIST_IBP",
                    "JOINT_FIX_CALI_OBP", "JOINT_9", "JOINT_10", "JOINT_11", "JOINT_12", "JOINT_13", "JOINT_14",
                    "JOINT_17", "JOINT_23", "JOINT_24", "JOINT_25", "JOINT_26", "JOINT_27", "JOINT_28", "JOINT_29",
                    "JOINT_30"]


def _write(tmp_path, old, new):
    text = packaged_rig().read_text()
    assert old in text
    p = tmp_path / "rig.toml"
    p.write_text(text.replace(old, new, 1))
    return p, text.replace(old, new, 1).splitlines()


def test_every_component_and_connection_of_tables_5_1_and_5_2(spec_nominal):
    bodies = set(spec_nominal.rigid) | set(spec_nominal.flex)
    assert set(TABLE_5_1) <= bodies
    assert set(TABLE_5_2_JOINTS) == set(spec_nominal.joints)
    assert sorted(b.label for b in spec_nominal.bushings.values()) == [f"BUSHING_{i}" for i in range(1, 6)]
    assert sorted(c.label for c in spec_nominal.contacts.values()) == ["CONTACT_FRIC_INNER", "CONTACT_FRIC_OUTER"]
    assert spec_nominal.wire.name == "SPRING_2" and "SPRING_1" in spec_nominal.springs
    assert spec_nominal.chamber.name == "SFORCE_CHAMBER"
    # Table 3.1: nine triaxial accelerometers
    assert sorted(spec_nominal.sensors) == [f"a{i}" for i in range(1, 10)]


def test_values_the_thesis_gives(spec_nominal):
    s = spec_nominal
    assert s.springs["SPRING_1"].k == pytest.approx(63.8e3)      # 63.8 N/mm, sec. 5.2.2
    assert s.springs["SPRING_1"].c == pytest.approx(11.2e3)      # 11.2 Ns/mm, sec. 5.2.2
    assert s.wire.k == pytest.approx(2.02e5 / 0.57)              # eq. (4.5) at L = 0.57 m
    assert s.wire.c == pytest.approx(25.08 / np.sqrt(0.57))      # eq. (4.9) as printed
    assert s.chamber.force == pytest.approx(2200.0)              # sec. 5.2.2
    assert s.drive.speed == pytest.approx(4e-3)                  # 4 mm/s, sec. 5.2.4
    assert s.contact_law.k == pytest.approx(1e5 * 1e6)           # 1e5 N/mm^2 in N/m^2 (see rig file)
    assert (s.friction.mu_s, s.friction.mu_d) == (0.34, 0.26)    # sec. 5.2.3
    assert (s.friction.v_s, s.friction.v_d) == pytest.approx((0.06e-3, 1.8e-3))
    assert s.bushing_values("B4").k[:3] == pytest.approx((4.4e6, 1.08e6, 0.5e6))   # Table 5.4


def test_table_5_4_and_6_2_rotational_stiffness_are_the_same_numbers(spec_nominal, spec_calibrated):
    # Evidence for the unit reading: Table 5.4 (N*mm/rad) = Table 6.2 (N*mm/deg) within the 4 printed digits
    for b in spec_nominal.bushings:
        nom = np.array(spec_nominal.bushing_values(b).k[3:])
        cal = np.array(spec_calibrated.bushing_values(b).k[3:])
        assert nom == pytest.approx(cal, rel=1e-3)


def test_contact_stiffness_unit_follows_the_exponent(tmp_path):
    p, lines = _write(tmp_path, 'k = "1e5 N/mm^2"', 'k = "1e5 N/mm"')
    line = next(i for i, ln in enumerate(lines, 1) if ln.startswith('k = "1e5 N/mm"'))
    with pytest.raises(UnitError) as err:
        load_rig(p)
    assert str(err.value) == (f"contact_law.k ({p}:{line}): unit must be compatible with N/m^2, got '1e5 N/mm'; "
                              "give it in N/m^2 or an equivalent unit")


def test_negative_bushing_stiffness_names_the_bushing_and_line(tmp_path):
    p, lines = _write(tmp_path, 'B3 = { k = "(45000, 45000, 1500) N/mm"', 'B3 = { k = "(45000, -45000, 1500) N/mm"')
    line = next(i for i, ln in enumerate(lines, 1) if "-45000" in ln)
    with pytest.raises(InputError) as err:
        load_rig(p)
    assert str(err.value).startswith(f"bushing 'B3' (nominal) ({p}:{line}): k.y must be >= 0 N/m")


def test_unknown_endpoint_is_reported_with_its_line(tmp_path):
    p, lines = _write(tmp_path, 'b = "knuckle.steer"', 'b = "knuckle.stear"')
    line = next(i for i, ln in enumerate(lines, 1) if "knuckle.stear" in ln)
    with pytest.raises(InputError) as err:
        load_rig(p)
    assert f"joint.JOINT_11.b ({p}:{line}): node must be one of" in str(err.value)


def test_unknown_bushing_set_is_an_input_error():
    with pytest.raises(InputError, match="bushings"):
        load_rig("thesis", "calibrated-by-me")


def test_a_misspelt_key_is_not_silently_ignored(tmp_path):
    p, lines = _write(tmp_path, 'stiffness_scale = 0.2717', 'stifness_scale = 0.2717')
    line = next(i for i, ln in enumerate(lines, 1) if ln.startswith("stifness_scale"))
    with pytest.raises(InputError) as err:
        load_rig(p)
    assert str(err.value) == (f"[flex.knuckle] ({p}:{line}): unknown key, got 'stifness_scale'; "
                              "did you mean 'stiffness_scale'?")


def test_pad_stick_stiffness_rules(tmp_path):
    # the rig file's estimate: G/E * 2 k delta = 0.385 * 2.97e7 N/m (see the file's comment)
    spec = load_rig("thesis")
    assert spec.contact_law.tangential_stiffness == pytest.approx(1.14e7)
    assert spec.contact_law.tangential_damping == pytest.approx(250.0)
    both = 'tangential_stiffness = "1.14e4 N/mm"\ntangential_damping = "250 N*s/m"'
    p, _ = _write(tmp_path, both, 'tangential_stiffness = "rigid"')
    rigid = load_rig(p).contact_law
    assert not rigid.compliant_stick and rigid.tangential_stiffness == float("inf")
    p, _ = _write(tmp_path, 'tangential_stiffness = "1.14e4 N/mm"', 'tangential_stiffness = "rigid"')
    with pytest.raises(InputError, match="a rigid lock has no damper"):
        load_rig(p)
    p, lines = _write(tmp_path, 'tangential_stiffness = "1.14e4 N/mm"', 'tangential_stiffness = "-1.14e4 N/mm"')
    line = next(i for i, ln in enumerate(lines, 1) if "-1.14e4" in ln)
    with pytest.raises(InputError) as err:
        load_rig(p)
    assert f"({p}:{line})" in str(err.value) and "tangential_stiffness" in str(err.value) and "> 0" in str(err.value)
    p, _ = _write(tmp_path, 'tangential_stiffness = "1.14e4 N/mm"', 'tangential_stiffness = "1.14e4 N*s/mm"')
    with pytest.raises(UnitError, match="N/m"):
        load_rig(p)
    p, _ = _write(tmp_path, 'tangential_stiffness = "1.14e4 N/mm"\n', '')
    with pytest.raises(InputError, match="needs a finite tangential_stiffness"):
        load_rig(p)
    p, _ = _write(tmp_path, 'tangential_stiffness = "1.14e4 N/mm"', 'tangential_stiffness = "inf N/m"')
    with pytest.raises(InputError, match='must be finite.*write "rigid"'):
        load_rig(p)
    # parameter paths: "rigid" drops the damper; a damper on a rigid lock is refused
    from model.rig.spec.params import with_values
    r = with_values(spec, {"contact_law.tangential_stiffness": "rigid"}).contact_law
    assert not r.compliant_stick and r.tangential_damping == 0.0
    with pytest.raises(InputError, match="needs a finite contact_law.tangential_stiffness"):
        with_values(with_values(spec, {"contact_law.tangential_stiffness": "rigid"}), {"contact_law.tangential_damping": 100.0})


def test_chamber_force_from_pressure_uses_the_files_piston_and_reads_its_pressure(spec_nominal, tmp_path):
    ch = spec_nominal.chamber
    # thesis sec. 4.3.2 / 5.2.2: r_p = 30 mm, so 8 bar acts with pi (0.03 m)^2 8e5 Pa = 2261.9 N
    assert ch.force_at(8e5) == pytest.approx(np.pi * 0.03 ** 2 * 8e5, rel=1e-12)
    assert ch.reading() == pytest.approx(8e5)          # the file's 2200 N is its 8 bar (rounded, sec. 5.2.2)
    # a rig copy with a 29 mm piston (force and pressure consistent within the loader's 5 %)
    p, _ = _write(tmp_path, 'piston_radius = "30 mm"', 'piston_radius = "29 mm"')
    assert load_rig(p).chamber.force_at(8e5) == pytest.approx(np.pi * 0.029 ** 2 * 8e5, rel=1e-12)


def test_setting_the_force_scales_the_reading_and_a_calibration_effect_does_not(spec_nominal):
    from model.rig.effects import PressureCalibration
    from model.rig.spec.params import with_values

    s = with_values(spec_nominal, {"chamber.force": 4400.0})
    assert s.chamber.reading() == pytest.approx(16e5)   # twice the force: twice the 8 bar
    t = PressureCalibration("cal", 1.1).transform_spec(spec_nominal)
    assert t.chamber.force == pytest.approx(2420.0) and t.chamber.reading() == pytest.approx(8e5)


def test_a_bushing_with_its_own_values_fills_every_set(tmp_path):
    extra = ('[bushing.B6]\na = "lca.b5"\nb = "ground"\nz_axis = "(1, 0, 0)"\nx_axis = "(0, 0, 1)"\n'
             'k = "(100, 100, 100) N/mm"\nkr = "(1, 1, 1) N*m/rad"\nc = "(0, 0, 0) N*s/mm"\ncr = "(0, 0, 0) N*m*s/rad"\n\n'
             '[bushing_set.nominal]')
    p, _ = _write(tmp_path, "[bushing_set.nominal]", extra)
    for set_name in ("nominal", "thesis-calibrated"):
        v = load_rig(p, set_name).bushing_values("B6")
        assert v.k[:3] == pytest.approx((1e5, 1e5, 1e5))
    q, lines = _write(tmp_path, "[bushing_set.nominal]", extra.replace('k = "(100, 100, 100) N/mm"\nkr = "(1, 1, 1) N*m/rad"\n'
                                                                        'c = "(0, 0, 0) N*s/mm"\ncr = "(0, 0, 0) N*m*s/rad"\n', ""))
    with pytest.raises(InputError, match=r"bushing_set 'nominal' .*: must give values for every bushing, got \['B6'\]; "
                                         r"add B6 = .* or give the bushing its own k, kr, c, cr in \[bushing.B6\]"):
        load_rig(q)


def test_inertia_triangle_inequality_and_the_declared_effective_spin_inertia():
    # a real body's principal moments obey I1 + I2 >= I3; the packaged disc's fitted spin inertia
    # (0.2374 > 0.10 + 0.10 kg*m^2) is declared effective in the rig file and passes
    from core.errors import InputError
    from model.rig.spec import load_rig
    from model.rig.spec.params import with_values

    spec = load_rig("thesis", bushings="thesis-calibrated")
    assert spec.rigid["disc"].effective_inertia and not spec.rigid["caliper"].effective_inertia
    assert with_values(spec, {"body.disc.inertia.yy": 0.30}).rigid["disc"].inertia[4] == 0.30
    # caliper (5.0e3, 4.0e3, 3.0e3) kg*mm^2: Ixx = 20000 kg*mm^2 exceeds 4000 + 3000
    with pytest.raises(InputError, match=r"parameter 'body.caliper.inertia.xx' \(.*thesis_rig.toml:\d+\): principal "
                                         r"moments must satisfy the triangle inequality"):
        with_values(spec, {"body.caliper.inertia.xx": "20000 kg*mm^2"})
    # the boundary (a thin plate: I3 = I1 + I2) is a body: 3000 + 4000 = 7000
    assert with_values(spec, {"body.caliper.inertia.xx": "7000 kg*mm^2"}).rigid["caliper"].inertia[0] == \
        pytest.approx(7e-3)
