"""The statistics of a sweep: :func:`summarize` per cell, with Student-t and Wilson intervals.

Part of :mod:`dqhybrid.montecarlo.sweep` (the sweep file, its cells and its statistics are
described there). See ``docs/conventions.md``.
"""

from __future__ import annotations

import functools
import math
from typing import TYPE_CHECKING, Any

import numpy as np
import pyarrow as pa
from numpy.typing import NDArray

from dqhybrid.montecarlo.sweep.plan import cell_parameters
from dqhybrid.montecarlo.sweep.spec import SweepSpec

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["summarize"]


#: Columns of the chunk tables that :func:`summarize` reads.
_SUMMARY_COLUMNS = ("cell", "n_switches", "convergence_time", "reached_nearer", "v_increases")


@functools.cache
def _normal_quantile(p: float) -> float:
    """``scipy.stats.norm.ppf(p)`` (the same number: it is ``scipy.special.ndtri``), without importing scipy.stats."""
    from scipy.special import ndtri

    return float(ndtri(p))


def _t_quantiles(p: float, df: NDArray[np.int64]) -> NDArray[np.float64]:
    """``scipy.stats.t.ppf(p, df)`` (the same numbers: it is ``scipy.special.stdtrit``), for every ``df >= 1``."""
    from scipy.special import stdtrit

    return np.asarray(stdtrit(df.astype(np.float64), p), dtype=np.float64)


def summarize(table: pa.Table, spec: SweepSpec) -> pd.DataFrame:
    """Per-cell summary as a pandas DataFrame (one row per cell; see the module docstring).

    Only the columns ``cell``, ``n_switches``, ``convergence_time``,
    ``reached_nearer`` and ``v_increases`` of ``table`` are read. The
    intervals are the Student-t (switches) and Wilson (chattering) 95 %
    intervals, their quantiles from ``scipy.special`` (the functions behind
    ``scipy.stats.t.ppf`` and ``scipy.stats.norm.ppf``, whose import alone
    costs most of a second).
    """
    cols = {k: table.column(k).to_numpy() for k in _SUMMARY_COLUMNS}
    order = np.argsort(cols["cell"], kind="stable")
    if np.any(order != np.arange(order.size)):
        cols = {k: v[order] for k, v in cols.items()}
    cells, starts, counts = np.unique(cols["cell"], return_index=True, return_counts=True)
    sw_all = cols["n_switches"].astype(np.float64)
    ct_all = cols["convergence_time"].astype(np.float64)
    nearer_all = cols["reached_nearer"]
    vinc_all = cols["v_increases"]
    z = _normal_quantile(0.975)
    tq = _t_quantiles(0.975, np.maximum(counts - 1, 1))
    out: dict[str, list[Any]] = {}
    for j, (cell, start, n) in enumerate(zip(cells.tolist(), starts.tolist(), counts.tolist())):
        sl = slice(start, start + n)
        sw = sw_all[sl]
        mean = sw.mean()
        half = tq[j] * sw.std(ddof=1) / math.sqrt(n) if n > 1 else math.nan
        pc = float(np.mean(sw >= spec.chattering_threshold))
        den = 1 + z * z / n
        centre = (pc + z * z / (2 * n)) / den
        w = z * math.sqrt(pc * (1 - pc) / n + z * z / (4 * n * n)) / den
        ct = ct_all[sl]
        ct = ct[~np.isnan(ct)]
        q = np.quantile(ct, [0.5, 0.9]) if ct.size else [math.nan, math.nan]
        row = {"cell": int(cell), **cell_parameters(spec, int(cell))}
        n_conv = int(ct.size)
        row.update(
            {
                "trials": n,
                "switches_mean": mean,
                # a count is >= 0: the t interval's lower bound clipped to the support (NaN stays NaN)
                "switches_ci_low": mean - half if not mean - half < 0.0 else 0.0,
                "switches_ci_high": mean + half,
                "p_chattering": pc,
                "p_chattering_ci_low": max(0.0, centre - w),
                "p_chattering_ci_high": min(1.0, centre + w),
                "fraction_converged": n_conv / n,
                "n_converged": n_conv,
                "convergence_time_q50": q[0],
                "convergence_time_q90": q[1],
                # undefined (NaN) when no trial converged: 0 would read as "always the wrong way"
                "fraction_nearer": float(nearer_all[sl].mean()) if n_conv else math.nan,
                "v_increases_mean": float(vinc_all[sl].mean()),
            }
        )
        for k, v in row.items():
            out.setdefault(k, []).append(v)
    import pandas as pd

    return pd.DataFrame(out)
