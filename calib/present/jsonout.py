"""One way to turn results into standard JSON: for ``--json`` output and every JSON file written.

JSON has no NaN or infinity and knows no numpy types or dataclasses; :func:`to_json_ready` makes a
copy that :func:`json.dumps` writes without a ``default=`` hook and without ``NaN`` tokens.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

__all__ = ["to_json_ready"]


def to_json_ready(obj):
    """A copy of ``obj`` made of dict, list, str, int, float, bool and None only.

    numpy arrays become lists and numpy scalars Python numbers; non-finite floats become ``None``
    (``null``); dataclass instances become dicts of their fields (in field order); tuples become
    lists; dict keys that are not strings become ``str(key)``. Anything else is returned as is.

    Parameters
    ----------
    obj : any nesting of dicts, lists, tuples, dataclasses, numbers, numpy values and strings

    Returns
    -------
    the JSON-ready copy
    """
    if isinstance(obj, dict):
        return {k if isinstance(k, str) else str(k): to_json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_json_ready(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_json_ready(obj.tolist())
    if isinstance(obj, np.generic):
        return to_json_ready(obj.item())
    if isinstance(obj, float):
        return float(obj) if math.isfinite(obj) else None
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_json_ready(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    return obj
