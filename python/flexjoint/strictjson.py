"""JSON as the package writes it: strict (RFC 8259), so that any parser reads it.

Python's ``json`` writes ``NaN`` and ``Infinity`` by default, which JSON does not have; a metric
that does not exist (the RMS error of a run that diverged before its metrics window) is written
as ``null`` instead. numpy scalars and arrays become plain numbers and lists.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np


def finite_or_none(value: Any) -> Any:
    """``value`` with every NaN or infinite float replaced by None, recursively through dicts,
    lists and tuples; numpy scalars and arrays as Python numbers and lists."""
    if isinstance(value, (np.ndarray, np.generic)):
        value = value.tolist()  # a numpy scalar's tolist() is its Python value
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {key: finite_or_none(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_or_none(item) for item in value]
    return value


def dumps(value: Any) -> str:
    """Strict JSON text of ``value``, indented, with a final newline."""
    return json.dumps(finite_or_none(value), indent=2, allow_nan=False) + "\n"


def write(path: str | Path, value: Any) -> Path:
    """Writes ``value`` to ``path`` as strict JSON; returns the path."""
    path = Path(path)
    path.write_text(dumps(value))
    return path
