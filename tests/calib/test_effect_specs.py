"""Effects written by a person: the --effect option and [[effect]] files, units checked."""
from __future__ import annotations

import pytest

from calib.common.effect_specs import load_effects_file, parse_effect_option
from core.errors import InputError


def test_option_with_units_and_a_point():
    e = parse_effect_option("kind=added_mass, name=m, body=knuckle.hub, mass=800 g, at=(0, -40, 0) mm")
    assert e.kind == "added_mass" and e.mass == pytest.approx(0.8) and e.at == pytest.approx((0.0, -0.04, 0.0))
    t = parse_effect_option("kind=bearing_body, name=hb, node=knuckle.hub, mass=1.2 kg, radius=40 mm, stiffness=2e8 N/m")
    assert t.answer == "added_mass" and t.radius == pytest.approx(0.04)


def test_file_of_effects(tmp_path):
    p = tmp_path / "e.toml"
    p.write_text('[[effect]]\nkind = "rig_frame"\nname = "frame"\nmass = "40 kg"\nclamp_stiffness = "5e4 N/mm"\n'
                 '[[effect]]\nkind = "pressure_calibration"\nname = "cal"\nscale = 1.05\n')
    frame, cal = load_effects_file(p)
    assert frame.clamp_stiffness == pytest.approx(5e7) and cal.scale == pytest.approx(1.05)


@pytest.mark.parametrize("text, message", [
    ("kind=added_mass, name=m, body=disc, mass=5 m", "--effect 'kind=added_mass, name=m, body=disc, mass=5 m' mass: "
                                                     "unit must be compatible with kg"),
    ("kind=added_mass, name=m, body=disc, weight=5 kg", "fields must be among ['body', 'mass', 'at'], got 'weight'"),
    ("name=m, mass=5 kg", "kind must be one of"),
    ("kind=added_mass, body=disc, mass=1 kg", "needs a name"),
    ("kind=added_mass, name=m, body=disc, mass=50 kg", "mass must be a number in [0.001, 20] kg, got 50.0"),
    ("kind added_mass", "--effect: must be comma-separated field=value items"),
])
def test_bad_effects_say_what_and_how_to_fix(text, message):
    with pytest.raises(InputError) as err:
        parse_effect_option(text)
    assert message in str(err.value)
