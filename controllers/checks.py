"""The value checks the controller settings share: a finite number in an interval, a flag, a number sequence.

Each raises ``ValueError`` naming the setting and what it must be.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["check_number"]


def check_number(name: str, v: Any, lo: float, hi: float, *, lo_open: bool = False, hi_open: bool = False) -> float:
    """``float(v)`` for a finite real number in the interval, else ``ValueError`` naming ``name``."""
    ok = not isinstance(v, bool) and isinstance(v, (int, float, np.integer, np.floating)) and math.isfinite(v)
    if ok:
        ok = (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    if not ok:
        lb, rb = "(" if lo_open else "[", ")" if hi_open else "]"
        raise ValueError(f"{name} = {v!r} is invalid: it must be a finite number in {lb}{lo:g}, {hi:g}{rb}")
    return float(v)


def _numbers(v: Any) -> bool:
    """Whether ``v`` is a sequence of real numbers (not a string, not bools)."""
    if isinstance(v, (str, bytes)) or not isinstance(v, (Sequence, np.ndarray)):
        return False
    return all(isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool) for x in v)


def _flag(name: str, v: Any) -> bool:
    if not isinstance(v, (bool, np.bool_)):
        raise ValueError(f"{name} = {v!r} is invalid: it must be True or False")
    return bool(v)
