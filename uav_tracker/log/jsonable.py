"""Plain JSON values for the flight log's JSON channels (JSON has no NaN, bytes or numpy types)."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

import numpy as np


def jsonable(v: Any) -> Any:
    """Plain JSON values: NaN/inf -> None, bytes -> list of ints, numpy -> Python, anything else -> str."""
    if isinstance(v, bool) or v is None or isinstance(v, str | int):
        return v
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, np.generic):
        return jsonable(v.item())
    if isinstance(v, bytes | bytearray | memoryview):
        return list(bytes(v))
    if isinstance(v, Mapping):
        return {str(k): jsonable(x) for k, x in v.items()}
    if isinstance(v, list | tuple | set | frozenset | np.ndarray):
        return [jsonable(x) for x in v]
    return str(v)


def dumps(obj: Any) -> bytes:
    """Compact JSON bytes of :func:`jsonable` ``(obj)``."""
    return json.dumps(jsonable(obj), separators=(",", ":"), allow_nan=False).encode()
