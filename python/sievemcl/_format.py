"""Numbers in messages: as a person reads them, whatever their size or type.

A numpy scalar's ``repr`` is ``np.float64(1.0)`` since numpy 2, and ``f"{t:.3f}"`` of a time of
1e300 s prints 300 digits: messages format numbers read from files with these instead.
"""

from __future__ import annotations

import math
from typing import Any

#: Times [s] at least this large are written in exponent form (1e+15 s is 30 million years).
_FIXED_BELOW = 1e15


def number(x: Any) -> str:
    """``x`` as Python writes a float or an int (``0.5``, ``1e+300``, ``nan``, ``7``), never
    as ``np.float64(...)``."""
    try:
        f = float(x)
    except (TypeError, ValueError, OverflowError):
        return repr(x)
    if isinstance(x, int) or (f.is_integer() and abs(f) < 2**53 and "int" in type(x).__name__):
        return str(int(x))
    return repr(f)


def seconds(t: Any) -> str:
    """A time [s] with millisecond decimals (``1700000000.125``), in exponent form when it is
    huge (``1e+300``), for spans in messages."""
    f = float(t)
    if not math.isfinite(f) or abs(f) >= _FIXED_BELOW:
        return f"{f:.6g}"
    return f"{f:.3f}"


__all__ = ["number", "seconds"]
