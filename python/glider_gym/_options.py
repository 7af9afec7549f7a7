"""Turning Python options into the JSON the Rust core reads (one place, used everywhere)."""

from __future__ import annotations

import json
import math
import os
from typing import Any


def _jsonable(x: Any, where: str) -> Any:
    if isinstance(x, bool) or x is None or isinstance(x, str):
        return x
    if isinstance(x, (int,)):
        return x
    if isinstance(x, float):
        # JSON has no NaN/inf: pass them as strings so the core names the field it refuses.
        return x if math.isfinite(x) else repr(x)
    if isinstance(x, os.PathLike):
        return os.fspath(x)
    if isinstance(x, dict):
        out = {}
        for k, v in x.items():
            if not isinstance(k, str):
                raise TypeError(f"{where}: keys must be strings, got {k!r}")
            out[k] = _jsonable(v, f"{where}.{k}")
        return out
    if isinstance(x, (list, tuple)):
        return [_jsonable(v, f"{where}[{i}]") for i, v in enumerate(x)]
    try:  # numpy scalars and 0-d arrays
        import numpy as np

        if isinstance(x, np.generic):
            return _jsonable(x.item(), where)
        if isinstance(x, np.ndarray):
            return _jsonable(x.tolist(), where)
    except ImportError:  # pragma: no cover
        pass
    raise TypeError(f"{where}: cannot use a {type(x).__name__} here")


def to_json(obj: Any, where: str = "options") -> str:
    return json.dumps(_jsonable(obj, where))


def options_json(**options: Any) -> str:
    """JSON for `GliderCore`: only the options that were given (None = default)."""
    return to_json({k: v for k, v in options.items() if v is not None})
