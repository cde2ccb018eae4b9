r"""The paper's Lyapunov function and a monitor of its behaviour along solutions.

Eq. ``Lyapunov_Definition``::

    V(q, h) = 2 (1 - h eta) + eta'^2 + |mu'|^2

Along flows of the hybrid closed loop (eq. ``closed_loop_with_hybrid_control_law``)::

    dV/dt = -k1 |mu|^2 - k2 eta^2 (eta'^2 + |mu'|^2)  <= 0

and at a jump ``V(q, h+) - V(q, h) = 4 h eta < 0``. See ``docs/conventions.md``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dqhybrid.algebra._typing import RealArrayLike
from dqhybrid.algebra._validation import as_dq

__all__ = ["lyapunov", "lyapunov_rate", "LyapunovReport", "lyapunov_monitor"]


def lyapunov(x: RealArrayLike, h: RealArrayLike) -> NDArray[np.float64]:
    """``V(x, h)`` for unit dual quaternions ``x (..., 8)`` and memory ``h (...)``; shape ``(...)``.

    Examples
    --------
    >>> lyapunov([-1.0, 0, 0, 0, 0, 0, 0, 0], [1.0, -1.0])  # at -1: V = 4 under h = 1, 0 under h = -1
    array([4., 0.])
    """
    x = as_dq(x)
    h = np.asarray(h, dtype=np.float64)
    return 2.0 * (1.0 - h * x[..., 0]) + x[..., 4] ** 2 + np.sum(x[..., 5:8] ** 2, -1)


def lyapunov_rate(x: RealArrayLike, h: RealArrayLike, k1: float, k2: float) -> NDArray[np.float64]:
    """Closed-form ``dV/dt = -k1 |mu|^2 - k2 eta^2 (eta'^2 + |mu'|^2)`` (noise-free hybrid flow)."""
    x = as_dq(x)
    h = np.asarray(h, dtype=np.float64)
    mu2 = np.sum(x[..., 1:4] ** 2, -1)
    dual2 = x[..., 4] ** 2 + np.sum(x[..., 5:8] ** 2, -1)
    return -k1 * mu2 * h * h - k2 * x[..., 0] ** 2 * dual2


@dataclass(frozen=True)
class LyapunovReport:
    """What :func:`lyapunov_monitor` found along one arc.

    Attributes
    ----------
    V : ndarray (N,)
        ``V`` at every sample.
    flow_increases : int
        Flow steps on which ``V`` rose by more than ``tol``.
    max_flow_increase : float
        The largest rise of ``V`` over one flow step (``<= 0`` if none).
    jump_deltas : ndarray (n_jumps,)
        ``V(x, h+) - V(x, h)`` at each jump.
    jump_predicted : ndarray (n_jumps,)
        The paper's ``4 h eta`` at each jump (``h`` before the jump).
    """

    V: NDArray[np.float64]
    flow_increases: int
    max_flow_increase: float
    jump_deltas: NDArray[np.float64]
    jump_predicted: NDArray[np.float64]

    @property
    def nonincreasing(self) -> bool:
        return self.flow_increases == 0 and bool(np.all(self.jump_deltas <= 0.0))


def lyapunov_monitor(x: RealArrayLike, h: RealArrayLike, *, jump_indices: RealArrayLike | None = None,
                     tol: float = 1e-10) -> LyapunovReport:
    r"""Record how ``V`` behaves along a solution.

    Parameters
    ----------
    x : array_like (N, 8)
        True pose error along the arc.
    h : array_like (N,)
        Memory along the arc.
    jump_indices : array_like of int, optional
        Indices ``k`` where ``k -> k+1`` is a jump (``x`` unchanged, ``h`` jumps).
        By default every change of ``h`` is a jump (hybrid arcs with a repeated
        sample at each jump, or sampled-data runs whose memory update happens
        at the sample).
    tol : float
        Rises below ``tol`` are integration round-off.

    Examples
    --------
    >>> from dqhybrid.control import HybridHysteresis
    >>> from dqhybrid.systems import RigidBodyKinematics, simulate
    >>> x0 = np.array([-0.5, 0.8660254, 0, 0, 0, 0, 0, 0])
    >>> sol = simulate(RigidBodyKinematics(), HybridHysteresis(2.0, 2.0, 0.3, h0=1), x0, 3.0, period=0.01,
    ...                backend="numpy")
    >>> rep = lyapunov_monitor(sol.x, sol.memory[:, 0])
    >>> rep.flow_increases, bool(np.allclose(rep.jump_deltas, rep.jump_predicted))  # V+ - V = 4 h eta
    (0, True)
    """
    x = as_dq(x)
    h = np.asarray(h, dtype=np.float64)
    V = lyapunov(x, h)
    if jump_indices is None:
        jump_indices = np.nonzero(h[1:] != h[:-1])[0]
    jump_indices = np.asarray(jump_indices, dtype=np.int64)
    is_jump = np.zeros(max(len(V) - 1, 0), dtype=bool)
    is_jump[jump_indices] = True
    dV = np.diff(V)
    flow_dV = dV[~is_jump]
    # For a sampled run the jump and the following flow share a step: the jump
    # part is V(x_k, h_{k+1}) - V(x_k, h_k).
    jd = lyapunov(x[jump_indices], h[jump_indices + 1]) - V[jump_indices]
    flow_after_jump = V[jump_indices + 1] - lyapunov(x[jump_indices], h[jump_indices + 1])
    all_flow = np.concatenate([flow_dV, flow_after_jump])
    return LyapunovReport(
        V=V,
        flow_increases=int(np.sum(all_flow > tol)),
        max_flow_increase=float(np.max(all_flow)) if all_flow.size else 0.0,
        jump_deltas=jd,
        jump_predicted=4.0 * h[jump_indices] * x[jump_indices, 0],
    )
