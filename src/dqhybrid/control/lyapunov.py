r"""The paper's Lyapunov function and a monitor of its behaviour along solutions.

Eq. ``Lyapunov_Definition``::

    V(q, h) = 2 (1 - h eta) + eta'^2 + |mu'|^2

Along flows of the hybrid closed loop (eq. ``closed_loop_with_hybrid_control_law``)::

    dV/dt = -k1 |mu|^2 - k2 eta^2 (eta'^2 + |mu'|^2)  <= 0

and at a jump ``V(q, h+) - V(q, h) = 4 h eta < 0``. At the wrench level,
:func:`wrench_lyapunov` and :func:`wrench_lyapunov_monitor` check the candidate
function of :class:`~dqhybrid.control.HybridPoseWrench` (``docs/dynamics.md``).
See ``docs/conventions.md``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dqhybrid.algebra._typing import RealArrayLike
from dqhybrid.algebra._validation import as_dq

__all__ = [
    "lyapunov",
    "lyapunov_rate",
    "LyapunovReport",
    "lyapunov_monitor",
    "wrench_lyapunov",
    "wrench_lyapunov_rate",
    "WrenchLyapunovReport",
    "wrench_lyapunov_monitor",
]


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


def lyapunov_monitor(
    x: RealArrayLike, h: RealArrayLike, *, jump_indices: RealArrayLike | None = None, tol: float = 1e-10
) -> LyapunovReport:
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


# ---------------------------------------------------------------------------
# The wrench level (dqhybrid.control.wrench): a synthesis, checked numerically
# ---------------------------------------------------------------------------


def wrench_lyapunov(
    e: RealArrayLike, h: RealArrayLike, *, c: float, k_p: float, mass: float, inertia: RealArrayLike
) -> NDArray[np.float64]:
    r"""``V = 2c(1 - h eta) + k_p/4 |p_b|^2 + 1/2 w^T J w + 1/2 m |v|^2`` of the true output ``e (..., 14)``.

    The candidate Lyapunov function of :class:`~dqhybrid.control.HybridPoseWrench`
    (``k_p = 0`` for :class:`~dqhybrid.control.MayhewSanfeliceTeel`, whose force is zero),
    with the plant's ``mass`` and ``inertia``. A synthesis, not a published theorem
    (``docs/dynamics.md``).

    Examples
    --------
    >>> e = np.r_[-1.0, np.zeros(7), 1.0, 0, 0, 0, 0, 0]  # at -1, spinning at 1 rad/s about x
    >>> wrench_lyapunov(e, [1.0, -1.0], c=1.0, k_p=1.0, mass=1.0, inertia=np.diag([2.0, 1, 1]))
    array([5., 1.])
    """
    e = np.asarray(e, dtype=np.float64)
    if e.ndim == 0 or e.shape[-1] < 14:
        raise ValueError(f"Expected e of shape (..., 14) (pose error and twist), got {e.shape}")
    h = np.asarray(h, dtype=np.float64)
    J = np.asarray(inertia, dtype=np.float64)
    r, d = e[..., :4], e[..., 4:8]
    p2 = 4.0 * np.sum(d * d, axis=-1) / np.maximum(np.sum(r * r, axis=-1), 1e-300)  # |p_b|^2 = 4 |x'|^2 / |r|^2
    w, v = e[..., 8:11], e[..., 11:14]
    kinetic = 0.5 * np.einsum("...i,ij,...j->...", w, J, w) + 0.5 * mass * np.sum(v * v, axis=-1)
    return 2.0 * c * (1.0 - h * e[..., 0]) + 0.25 * k_p * p2 + kinetic


def wrench_lyapunov_rate(e: RealArrayLike, *, k_omega: float, k_v: float) -> NDArray[np.float64]:
    """The claimed flow rate ``dV/dt = -k_omega |w|^2 - k_v |v|^2`` (noise-free, no saturation)."""
    e = np.asarray(e, dtype=np.float64)
    return -k_omega * np.sum(e[..., 8:11] ** 2, axis=-1) - k_v * np.sum(e[..., 11:14] ** 2, axis=-1)


@dataclass(frozen=True)
class WrenchLyapunovReport:
    """What :func:`wrench_lyapunov_monitor` found along a continuous-time solution.

    Attributes
    ----------
    V : ndarray (N,)
        ``V`` at every sample of the arc.
    rate_error : float
        The largest ``|dV/dt - claimed rate|`` over the flow samples, ``dV/dt`` by central
        differences of ``V`` along the closed-loop flow, relative to ``max(1, |claimed|)``.
    flow_increases : int
        Flow steps of the solver on which ``V`` rose by more than ``tol``.
    max_flow_increase : float
    jump_deltas, jump_predicted : ndarray (n_jumps,)
        ``V+ - V`` at each jump, and the claimed ``4 c h eta`` (``h`` before the jump).
    """

    V: NDArray[np.float64]
    rate_error: float
    flow_increases: int
    max_flow_increase: float
    jump_deltas: NDArray[np.float64]
    jump_predicted: NDArray[np.float64]


def wrench_lyapunov_monitor(
    sol: Any, *, c: float, k_p: float, k_omega: float, k_v: float, tol: float = 1e-9, fd_step: float = 1e-6
) -> WrenchLyapunovReport:
    """Check the wrench-level Lyapunov claims along a continuous-time :class:`~dqhybrid.systems.Solution`.

    ``sol`` is a noise-free run of a torque-driven plant (``sol.plant``: ``mass``, ``inertia``,
    ``flow``, ``output``) under a wrench law (``sol.controller``), at a set point or tracking a
    moving reference (``sol.reference``): ``V`` is evaluated on the error ``[x_e, xi_e]``
    (``sol.error``). On flows ``dV/dt`` (central differences along the closed-loop flow and the
    reference's motion) is compared with :func:`wrench_lyapunov_rate` at every sample; at every jump
    ``V+ - V`` with ``4 c h eta``.
    """
    plant, law = sol.plant, sol.controller
    ref = getattr(sol, "reference", None)
    J = np.asarray(plant.inertia, dtype=np.float64)
    x = np.asarray(sol.x, dtype=np.float64)
    e = np.asarray(sol.error, dtype=np.float64)
    h = np.asarray(sol.memory, dtype=np.float64)[:, 0]
    jj = np.asarray(sol.j)

    def V(xx: NDArray[np.float64], hh: RealArrayLike) -> NDArray[np.float64]:
        return wrench_lyapunov(xx, hh, c=c, k_p=k_p, mass=plant.mass, inertia=J)

    def sample(t: float) -> Any:
        return None if ref is None else ref.sample(t)

    def error(xx: NDArray[np.float64], t: float) -> NDArray[np.float64]:
        r = sample(t)
        return np.asarray(plant.output(xx, r) if r is not None else xx, dtype=np.float64)

    t_first, t_last = (-np.inf, np.inf) if ref is None else ref.span
    breaks = () if ref is None else tuple(ref.breakpoints)
    values = V(e, h)
    errs = []
    for k in range(len(x)):
        t = float(sol.t[k])
        u = law.output(t, e[k], h[k : k + 1], sample(t))
        f = plant.flow(t, x[k], u)

        def along(s: float) -> float:
            return float(V(error(x[k] + s * f, t + s), h[k]))

        near = [b for b in breaks if abs(b - t) < 2.0 * fd_step]
        if t - 2.0 * fd_step < t_first:
            near.append(-np.inf)  # forward
        if t + 2.0 * fd_step > t_last:
            near.append(np.inf)  # backward
        if not near:
            dv = (along(fd_step) - along(-fd_step)) / (2.0 * fd_step)
        else:  # by an end or a joint of the reference: one-sided (on the side of t's sample), second order
            s = -fd_step if near[0] > t else fd_step
            dv = (-3.0 * along(0.0) + 4.0 * along(s) - along(2.0 * s)) / (2.0 * s)
        claim = float(wrench_lyapunov_rate(e[k], k_omega=k_omega, k_v=k_v))
        errs.append(abs(float(dv) - claim) / max(1.0, abs(claim)))
    is_jump = jj[1:] != jj[:-1]
    dV = np.diff(values)
    flow_dV = dV[~is_jump]
    idx = np.nonzero(is_jump)[0]
    return WrenchLyapunovReport(
        V=values,
        rate_error=float(max(errs)) if errs else 0.0,
        flow_increases=int(np.sum(flow_dV > tol)),
        max_flow_increase=float(np.max(flow_dV)) if flow_dV.size else 0.0,
        jump_deltas=values[idx + 1] - values[idx],
        jump_predicted=4.0 * c * h[idx] * e[idx, 0],
    )
