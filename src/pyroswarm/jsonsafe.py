"""Strict JSON for every file pyroswarm writes: no NaN or Infinity, which Python's json module writes
by default although JSON has no such values (browsers' JSON.parse, jq and GIS software reject the
file). A number that is not finite means "not available" here (a gap with no bound, a cost of an
episode that never ran) and is written as null.
"""

from __future__ import annotations

import json
import math
from typing import Any


def finite(obj: Any) -> Any:
    """obj with every float that is NaN or infinite replaced by None, through dicts, lists, tuples
    and numpy arrays and scalars (arrays become lists). Other objects are returned as they are."""
    if isinstance(obj, float):  # numpy's float64 is a float too
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [finite(v) for v in obj]
    tolist = getattr(obj, "tolist", None)  # numpy arrays and scalars, without importing numpy here
    if tolist is not None and type(obj).__module__ == "numpy":
        return finite(tolist())
    return obj


def dumps(obj: Any, **kw) -> str:
    """json.dumps of `finite(obj)` that refuses any non-finite number left (allow_nan=False): the text
    is strict JSON. Keyword arguments as json.dumps's."""
    kw.pop("allow_nan", None)
    return json.dumps(finite(obj), allow_nan=False, **kw)
