"""``to_json_ready``: the one JSON sanitiser of ``--json`` output and of the JSON files written."""
import json
from dataclasses import dataclass

import numpy as np

from calib.present.jsonout import to_json_ready


@dataclass(frozen=True)
class _Record:
    name: str
    values: tuple


def test_numpy_nan_and_dataclasses_become_plain_json():
    doc = {"a": np.float64(1.5), "n": np.int64(3), "flag": np.bool_(True), "x": np.array([1.0, np.nan]),
           "inf": float("inf"), "nested": [(_Record("r", (np.float32(0.5), None)),)], 7: "int key"}
    ready = to_json_ready(doc)
    assert ready == {"a": 1.5, "n": 3, "flag": True, "x": [1.0, None], "inf": None,
                     "nested": [[{"name": "r", "values": [0.5, None]}]], "7": "int key"}
    # standard JSON: no NaN/Infinity tokens, no default= hook needed
    assert json.loads(json.dumps(ready, allow_nan=False)) == ready
    assert type(ready["a"]) is float and type(ready["n"]) is int and type(ready["flag"]) is bool


# ---- the one convention of every command's JSON (README, "--json") -----------------------------------
import re  # noqa: E402


from tests.calib.conftest import small_study  # noqa: E402

# a whole string that is a number and a unit: "25.19 Hz", "600 N/mm" (sentences do not match)
QUANTITY_TEXT = re.compile(r"^\s*[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?\s+[A-Za-z%][A-Za-z0-9*/^ ]*$")


def convention_breaches(doc, path="") -> list[str]:
    """Where ``doc`` breaks the JSON convention: a number written as text with its unit outside a ``_text``
    key; a map of SI numbers (key ``*_si``) without a ``*units_si`` map beside it; a row holding ``*_si``
    numbers without its ``unit_si``."""
    out = []
    if isinstance(doc, dict):
        numeric_si = [k for k, v in doc.items() if k.endswith("_si") and not k.endswith("unit_si")
                      and not k.endswith("units_si") and isinstance(v, (int, float)) and not isinstance(v, bool)]
        if numeric_si and "unit_si" not in doc:
            out.append(f"{path}: {numeric_si} without unit_si")
        for k, v in doc.items():
            here = f"{path}/{k}"
            if isinstance(v, str) and QUANTITY_TEXT.match(v) and not k.endswith("_text"):
                out.append(f"{here}: {v!r} (a number with its unit as text)")
            if (k.endswith("_si") and not k.endswith("units_si") and isinstance(v, dict) and v
                    and all(isinstance(x, (int, float)) for x in v.values())
                    and not any(s.endswith("units_si") for s in doc)):
                out.append(f"{here}: a map of SI numbers without a units_si map beside it")
            out += convention_breaches(v, here)
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out += convention_breaches(v, f"{path}[{i}]")
    return out


def test_the_convention_check_finds_what_it_looks_for():
    assert convention_breaches({"targets": [{"value": "25.19 Hz"}]}) == [
        "/targets[0]/value: '25.19 Hz' (a number with its unit as text)"]
    assert convention_breaches({"best_params_si": {"k": 1.0}}) == [
        "/best_params_si: a map of SI numbers without a units_si map beside it"]
    assert convention_breaches({"rows": [{"value_si": 1.0}]}) == ["/rows[0]: ['value_si'] without unit_si"]
    assert convention_breaches({"value_text": "600 N/mm", "values_si": {"k": 1.0}, "units_si": {"k": "N/m"},
                                "note": "k at 600 N/mm moves mode A"}) == []


def test_every_commands_json_follows_the_one_convention(tmp_path, cli, monkeypatch):
    """issue 20: best_params_si without units, bare SI 'overrides', targets[].value as "25.19 Hz" strings."""
    from calib.data.synthetic import write_synthetic_dataset

    monkeypatch.chdir(tmp_path)
    url = f"sqlite:///{tmp_path / 'j.db'}"
    study = small_study(tmp_path, name="js", n_trials=30, parameters=("k1", "k3"))
    write_synthetic_dataset(tmp_path / "ds", duration=3.0)
    commands = {
        "study run": ["study", "run", str(study), "--storage", url, "--no-progress"],
        "study status": ["study", "status", "js", "--storage", url],
        "study list": ["study", "list", "--storage", url],
        "study export": ["study", "export", "js", "--storage", url, "--out", "js_calibrated.toml"],
        "compare": ["compare", "js", "--storage", url],
        "modes": ["modes", "thesis", "--set", "bushing.B4.k.y=600 N/mm", "--max-frequency", "45"],
        "reference": ["reference", "sdof", "--duration", "0.5 s"],
        "stability": ["stability", "sdof"],
        "data frf": ["data", "frf", "ds", "--targets", "t.toml"],
        "ods": ["ods", "ds", "--freq", "25"],
        "wire-id": ["wire-id"],
    }
    breaches = {}
    for name, argv in commands.items():
        code, out, err = cli(*argv, "--json")
        assert code == 0, (name, err)
        found = convention_breaches(json.loads(out))
        if found:
            breaches[name] = found
    assert breaches == {}
