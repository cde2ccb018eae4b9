r"""How the report writes a number: :func:`fmt`, :func:`fmt_seconds` (the experiments' tables use them too).

See ``docs/reproduction.md``.

See ``docs/conventions.md``.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["fmt", "fmt_seconds"]


def fmt(v: object, nd: int = 3) -> str:
    """A measured value as the report writes it: ``–`` for None, ``nd`` significant digits, ``nan``."""
    if v is None:
        return "–"
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        return f"{v:.{nd}g}" if abs(v) < 1e4 else f"{v:.3e}"
    return str(v)


def fmt_seconds(v: object) -> str:
    """A time in seconds with one decimal (``?`` if not a number)."""
    return f"{v:.1f}" if isinstance(v, (int, float)) and not isinstance(v, bool) else "?"
