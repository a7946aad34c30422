"""``to_json_ready``: the one JSON sanitiser of ``--json`` output and of the JSON files written."""
import json
from dataclasses import dataclass

import numpy as np

from calib.jsonout import to_json_ready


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
