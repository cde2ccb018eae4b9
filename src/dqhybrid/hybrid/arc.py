r"""Hybrid arcs: solutions of hybrid systems sampled on their hybrid time domain.

A hybrid arc is a function :math:`x(t, j)` on a hybrid time domain
:math:`E = \bigcup_j [t_j, t_{j+1}] \times \{j\}`. It is stored as ``N``
samples ``(t[k], j[k], x[k])`` in hybrid-time order (HyEQ's ``t, j, x``
outputs): consecutive samples with the same ``j`` belong to one flow, and a
step ``k -> k + 1`` with ``j[k + 1] = j[k] + 1`` (and ``t[k + 1] = t[k]``) is a
jump. Time first, components last. See ``docs/conventions.md``.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dqhybrid.hybrid.system import Priority

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["HybridArc", "TerminationCause"]


class TerminationCause(enum.Enum):
    """Why :func:`~dqhybrid.hybrid.simulate` stopped (the solution's result code).

    Attributes
    ----------
    T_END
        The ordinary time reached the end of ``t_span``.
    J_END
        The jump count reached the end of ``j_span``.
    LEFT_DOMAIN
        The state can neither flow (it is not in ``C``, or the flow leaves
        ``C`` at once) nor jump (it is not in ``D``): the solution cannot be
        extended.
    TRIVIAL
        As ``LEFT_DOMAIN``, already at the initial state: the solution is the
        single point ``(t0, j0, x0)``.
    NONFINITE
        A callback returned NaN or inf (flow map, jump map or a margin); the arc
        ends at the last finite state.
    ZENO
        The Zeno guard tripped: too many jumps within too little ordinary time.
    SOLVER_FAILED
        The ODE solver failed (e.g. step size underflow near a finite escape
        time); ``message`` has scipy's reason.
    MAX_POINTS
        The arc reached the ``max_points`` sample limit.
    """

    T_END = "t_end"
    J_END = "j_end"
    LEFT_DOMAIN = "left_domain"
    TRIVIAL = "trivial"
    NONFINITE = "nonfinite"
    ZENO = "zeno"
    SOLVER_FAILED = "solver_failed"
    MAX_POINTS = "max_points"


def _readonly(arr: ArrayLike) -> NDArray[Any]:
    arr = np.array(arr, copy=True)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class HybridArc:
    """A sampled hybrid arc ``(t, j, x)`` and how its simulation ended.

    Parameters
    ----------
    t : array_like, shape (N,)
        Ordinary time of each sample, nondecreasing.
    j : array_like of int, shape (N,)
        Jump count of each sample, nondecreasing.
    x : array_like, shape (N, n)
        State of each sample, components last.
    termination : TerminationCause
        Why the simulation stopped.
    message : str, optional
        A human-readable account of the termination.
    priority : Priority, optional
        The priority rule the arc was computed with; used by
        :func:`~dqhybrid.hybrid.check_hybrid_arc`. Default ``Priority.JUMP``.

    Attributes
    ----------
    jump_indices : ndarray of int, shape (M,)
        The ``k`` such that the step ``k -> k + 1`` is a jump
        (``j[k + 1] > j[k]``). Read-only.
    flow_intervals : tuple of (int, int)
        For each value of ``j`` in the arc, in order, the ``(start, stop)``
        index range (Python slice semantics, ``x[start:stop]``) of its samples:
        the flow :math:`[t_j, t_{j+1}] \\times \\{j\\}` of the hybrid time domain.
        A range of length one is a degenerate interval (the state jumped again
        at once, or the arc ended there).

    Raises
    ------
    ValueError
        If the arrays have inconsistent or wrong shapes, are not real/integer,
        or ``termination`` / ``priority`` are not the enums.

    Notes
    -----
    All arrays are read-only copies. Slicing (:meth:`at_j`, :meth:`slice_t`)
    returns new arcs that keep ``termination``, ``message`` and ``priority``
    of the parent.

    Examples
    --------
    >>> arc = HybridArc(t=[0.0, 1.0, 1.0], j=[0, 0, 1], x=[[1.0], [0.0], [2.0]],
    ...                 termination=TerminationCause.T_END)
    >>> arc.jump_indices, arc.flow_intervals, arc.n_jumps
    (array([1]), ((0, 2), (2, 3)), 1)
    """

    t: NDArray[np.float64]
    j: NDArray[np.int64]
    x: NDArray[np.float64]
    termination: TerminationCause
    message: str = ""
    priority: Priority = Priority.JUMP
    jump_indices: NDArray[np.intp] = field(init=False, repr=False)
    flow_intervals: tuple[tuple[int, int], ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        try:
            t = np.asarray(self.t, dtype=np.float64)
            x = np.asarray(self.x, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ValueError("Expected t and x of a HybridArc to be arrays of reals") from exc
        j_in = np.asarray(self.j)
        if t.ndim != 1 or t.size == 0:
            raise ValueError(f"Expected t to have shape (N,) with N >= 1, got {t.shape}")
        n_samples = t.shape[0]
        if j_in.shape != (n_samples,):
            raise ValueError(f"Expected j to have shape ({n_samples},), got {j_in.shape}")
        if j_in.dtype.kind not in "iub":
            if j_in.dtype.kind != "f" or not np.all(np.isfinite(j_in)) or np.any(j_in != np.round(j_in)):
                raise ValueError(f"Expected j to hold integers, got dtype {j_in.dtype}")
        j = j_in.astype(np.int64)
        if x.ndim != 2 or x.shape[0] != n_samples:
            raise ValueError(f"Expected x to have shape ({n_samples}, n), got {x.shape}")
        if not isinstance(self.termination, TerminationCause):
            raise ValueError(f"Expected termination to be a TerminationCause, got {type(self.termination).__name__}")
        if not isinstance(self.priority, Priority):
            raise ValueError(f"Expected priority to be a Priority, got {type(self.priority).__name__}")
        object.__setattr__(self, "t", _readonly(t))
        object.__setattr__(self, "j", _readonly(j))
        object.__setattr__(self, "x", _readonly(x))
        object.__setattr__(self, "message", str(self.message))
        jumps = np.nonzero(np.diff(j) != 0)[0]
        object.__setattr__(self, "jump_indices", _readonly(jumps))
        bounds = [0, *(jumps + 1).tolist(), n_samples]
        object.__setattr__(self, "flow_intervals", tuple((a, b) for a, b in zip(bounds[:-1], bounds[1:])))

    def __len__(self) -> int:
        return self.t.shape[0]

    @property
    def state_size(self) -> int:
        """``n``, the length of each state."""
        return self.x.shape[1]

    @property
    def n_jumps(self) -> int:
        """Number of jumps in the arc (``len(jump_indices)``)."""
        return int(self.jump_indices.size)

    @property
    def final_state(self) -> NDArray[np.float64]:
        """The last sample's state, ``(n,)`` (read-only)."""
        return self.x[-1]

    @property
    def final_time(self) -> tuple[float, int]:
        """The last sample's hybrid time ``(t, j)`` as ``(float, int)``."""
        return float(self.t[-1]), int(self.j[-1])

    def _subset(self, index: Any) -> HybridArc:
        return HybridArc(
            t=self.t[index],
            j=self.j[index],
            x=self.x[index],
            termination=self.termination,
            message=self.message,
            priority=self.priority,
        )

    def at_j(self, j: int) -> HybridArc:
        """The samples of the flow with jump count ``j``, as a new arc.

        Parameters
        ----------
        j : int
            A jump count present in the arc.

        Returns
        -------
        HybridArc
            The samples ``k`` with ``self.j[k] == j`` (one flow interval).

        Raises
        ------
        ValueError
            If no sample has jump count ``j``.
        """
        mask = self.j == j
        if not np.any(mask):
            raise ValueError(
                f"Expected j to be a jump count of the arc (from {int(self.j[0])} to {int(self.j[-1])}), got {j!r}"
            )
        return self._subset(mask)

    def slice_t(self, t_start: float, t_stop: float) -> HybridArc:
        """The samples with ``t_start <= t <= t_stop``, as a new arc.

        Both ends of any jump at a time inside the window are kept, so jumps
        stay jumps.

        Parameters
        ----------
        t_start, t_stop : float
            The closed window of ordinary time, ``t_start <= t_stop``.

        Returns
        -------
        HybridArc

        Raises
        ------
        ValueError
            If ``t_start > t_stop`` or no sample lies in the window.
        """
        t_start, t_stop = float(t_start), float(t_stop)
        if not t_start <= t_stop:
            raise ValueError(f"Expected t_start <= t_stop, got t_start={t_start!r}, t_stop={t_stop!r}")
        mask = (self.t >= t_start) & (self.t <= t_stop)
        if not np.any(mask):
            raise ValueError(
                f"Expected the window [{t_start}, {t_stop}] to contain samples; the arc "
                f"spans [{float(self.t[0])}, {float(self.t[-1])}]"
            )
        return self._subset(mask)

    def to_pandas(self, state_names: Sequence[str] | None = None) -> pd.DataFrame:
        """The arc as a ``pandas.DataFrame`` with columns ``t``, ``j`` and the states.

        Parameters
        ----------
        state_names : sequence of str, optional
            Column names of the ``n`` state components; default ``x0 ... x{n-1}``.

        Returns
        -------
        pandas.DataFrame
            ``N`` rows in hybrid-time order; ``t`` float64, ``j`` int64.

        Raises
        ------
        ValueError
            If ``state_names`` does not have ``n`` entries.
        """
        import pandas as pd  # imported here: pandas is heavy and only needed for export

        n = self.state_size
        if state_names is None:
            names = [f"x{i}" for i in range(n)]
        else:
            names = [str(s) for s in state_names]
            if len(names) != n:
                raise ValueError(f"Expected state_names to have {n} entries, got {len(names)}")
        frame = pd.DataFrame(np.array(self.x), columns=names)
        frame.insert(0, "j", np.array(self.j))
        frame.insert(0, "t", np.array(self.t))
        return frame
