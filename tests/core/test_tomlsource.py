"""``SourceMap``: the one ``file:line`` locator of study, target, rig and dataset files."""
import tomllib

import pytest

from core.errors import InputError
from core.tomlsource import SourceMap, at_source

TEXT = '''top = 1
[bushing_set.nominal]
B3 = { k = "(1, 2, 3) N/mm", c = "1 N*s/mm" }   # inline table: its keys are on its line
[flex.knuckle]
note = """a multi-line string
fake = "not a key"
"""
members = [
  { from = "a", to = "b" },
  { from = "b", sektion = "box" },
]
mass = "1 kg"
[[targets]]
name = "x"
[[targets]]
value = "3 Hz"
'''


def test_keys_resolve_to_the_line_that_writes_them():
    smap = SourceMap.from_text(TEXT, "f.toml")
    assert tomllib.loads(TEXT)["flex"]["knuckle"]["members"][1]["sektion"] == "box"   # the text is valid TOML
    assert smap.where("top") == "f.toml:1"
    assert smap.where("bushing_set", "nominal", "B3", "c") == "f.toml:3"
    assert smap.where("flex", "knuckle", "members", 1, "sektion") == "f.toml:10"
    assert smap.where("flex", "knuckle", "mass") == "f.toml:12"       # after the array and the string
    assert smap.where("targets", 1, "value") == "f.toml:16"           # [[targets]] counted per occurrence
    assert smap.where("flex", "knuckle", "fake") == "f.toml:4"        # inside the string: not a key; the table


def test_unknown_keys_fall_back_to_the_table_then_the_file_or_a_given_line():
    assert SourceMap.from_text(TEXT, "f.toml").where("bushing_set", "nominal", "B9", "k") == "f.toml:2"
    assert SourceMap.from_text(TEXT, "f.toml").where("nothing") == "f.toml"
    assert SourceMap.from_text(TEXT, "f.toml", unknown_line=1).where("nothing") == "f.toml:1"
    assert SourceMap.from_text(TEXT, "f.toml", unknown_line=1).where() == "f.toml:1"


def test_at_source_adds_a_source_only_to_an_error_without_one():
    with pytest.raises(InputError) as err:
        with at_source("s.toml:7"):
            raise InputError("x", "must be > 0", -1, "give 1")
    assert str(err.value) == "x (s.toml:7): must be > 0, got -1; give 1"
    with pytest.raises(InputError) as err:
        with at_source("s.toml:7"):
            raise InputError("x", "must be > 0", -1, "give 1", "rig.toml:3")
    assert err.value.source == "rig.toml:3"
