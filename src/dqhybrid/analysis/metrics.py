r"""Metrics of a closed-loop run, with their definitions.

All take time-first arrays of one trajectory: ``t (K+1,)``, the true error
``x (K+1, 8)``, the controller memory ``memory (K+1,)`` (``memory[0]`` initial,
``memory[k+1]`` after the update at sample ``k``) and the applied twist
``twist (K, 6)`` held over ``[t_k, t_{k+1})``.

Definitions
-----------
switch
    A change of the controller's memory (the hybrid law's ``h``, the
    discontinuous law's branch) at a sample ``t_k``.
chattering window
    A maximal run of switches in which consecutive switches are at most
    ``max_gap`` seconds apart; its *duration* is last minus first switch time.
convergence time
    The first instant after which the rotation-angle error (to the nearer of
    ``±1``, in ``[0, pi]`` rad) stays ``<= angle_tol`` and the translation error
    ``|p|`` stays ``<= translation_tol``; NaN if that never happens before the
    horizon.
equilibrium reached
    ``sign(eta)`` at the end if converged, else 0; the *nearer* equilibrium is
    ``sgn(eta_0)``, so reaching ``-sgn(eta_0)`` is unwinding.
rotation travelled
    ``int |w_r| dt`` (rad), against the initial geodesic angle
    ``2 acos(|eta_0|)`` (the shortest rotation to the goal pose);
    their ratio is the unwinding ratio (about 1 without unwinding, about
    ``(2 pi - a)/a`` with it).
effort
    ``int |w| dt`` with ``|w|`` the Euclidean norm of the twist's vec6.

See ``docs/conventions.md``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from dqhybrid.algebra import geodesic_angle, translation_norm
from dqhybrid.algebra._typing import RealArrayLike
from dqhybrid.algebra._validation import as_dq
from dqhybrid.control.lyapunov import lyapunov_monitor

__all__ = [
    "rotation_angle_error",
    "translation_error",
    "convergence_time",
    "chattering_windows",
    "equilibrium_reached",
    "metrics",
]


def rotation_angle_error(x: RealArrayLike) -> NDArray[np.float64]:
    """Rotation angle ``(...)`` in ``[0, pi]`` between the error's rotation and the identity.

    :func:`dqhybrid.algebra.geodesic_angle` under the name used by the metrics.
    """
    return geodesic_angle(x)


def translation_error(x: RealArrayLike) -> NDArray[np.float64]:
    """``|p|`` of the error ``(...)``: :func:`dqhybrid.algebra.translation_norm`."""
    return translation_norm(x)


def convergence_time(
    t: RealArrayLike, x: RealArrayLike, *, angle_tol: float = 1e-2, translation_tol: float = 1e-2
) -> float:
    """See the module docstring; ``t (K+1,)``, ``x (K+1, 8)``; returns a float (NaN if never)."""
    t = np.asarray(t, dtype=np.float64)
    bad = (rotation_angle_error(x) > angle_tol) | (translation_error(x) > translation_tol)
    if bad[-1]:
        return float("nan")
    idx = np.nonzero(bad)[0]
    return float(t[0] if idx.size == 0 else t[idx[-1] + 1])


def _switch_times(t: RealArrayLike, memory: RealArrayLike) -> NDArray[np.float64]:
    memory = np.asarray(memory)
    idx = np.nonzero(memory[1:] != memory[:-1])[0]
    return np.asarray(t, dtype=np.float64)[idx]


def chattering_windows(switch_times: RealArrayLike, *, max_gap: float = 0.5) -> list[tuple[float, float, int]]:
    """Maximal runs of switches at most ``max_gap`` s apart: list of ``(start, end, n_switches)``."""
    s = np.asarray(switch_times, dtype=np.float64)
    if s.size == 0:
        return []
    breaks = np.nonzero(np.diff(s) > max_gap)[0]
    starts = np.concatenate([[0], breaks + 1])
    ends = np.concatenate([breaks, [s.size - 1]])
    return [(float(s[a]), float(s[b]), int(b - a + 1)) for a, b in zip(starts, ends)]


def equilibrium_reached(x_final: RealArrayLike, converged: bool = True) -> int:
    """``+1`` or ``-1`` (the sign of the final ``eta``) if converged, else ``0``."""
    if not converged:
        return 0
    return 1 if as_dq(x_final)[..., 0] >= 0.0 else -1


def metrics(
    t: RealArrayLike,
    x: RealArrayLike,
    memory: RealArrayLike,
    twist: RealArrayLike,
    *,
    angle_tol: float = 1e-2,
    translation_tol: float = 1e-2,
    max_gap: float = 0.5,
) -> dict[str, Any]:
    """All the metrics of the module docstring for one trajectory, as a JSON-ready dict.

    Parameters
    ----------
    t : array_like (K + 1,)
        Sample instants.
    x : array_like (K + 1, 8)
        True pose error.
    memory : array_like (K + 1,)
        The controller's memory (``memory[k + 1]`` after the update at sample ``k``).
    twist : array_like (K, 6)
        Applied body twist over each period.

    Examples
    --------
    >>> import numpy as np
    >>> from dqhybrid.control import HybridHysteresis
    >>> from dqhybrid.systems import RigidBodyKinematics, simulate
    >>> x0 = np.array([-0.6, 0.8, 0, 0, 0, 0, 0, 0])
    >>> sol = simulate(RigidBodyKinematics(), HybridHysteresis(3.0, 3.0, 0.3), x0, 6.0, period=0.01,
    ...                backend="numpy")
    >>> m = metrics(sol.t, sol.x, sol.memory[:, 0], sol.u)
    >>> m["equilibrium"], m["n_switches"], m["converged"]  # the nearer of +-1, no switch
    (-1, 0, True)
    """
    t = np.asarray(t, dtype=np.float64)
    x = as_dq(x, "x")
    twist = np.asarray(twist, dtype=np.float64)
    memory = np.asarray(memory, dtype=np.float64)
    dt = np.diff(t)
    sw = _switch_times(t[:-1] if memory.shape[0] == t.shape[0] else t, memory)
    windows = chattering_windows(sw, max_gap=max_gap)
    longest = max(windows, key=lambda w: (w[1] - w[0], w[2])) if windows else None
    conv = convergence_time(t, x, angle_tol=angle_tol, translation_tol=translation_tol)
    converged = bool(np.isfinite(conv))
    eq = equilibrium_reached(x[-1], converged)
    eta0 = float(x[0, 0])
    nearer = 1 if eta0 >= 0.0 else -1
    travelled = float(np.sum(dt * np.linalg.norm(twist[:, :3], axis=-1)))
    geodesic = float(rotation_angle_error(x[0]))
    lyap = lyapunov_monitor(x, memory)
    return {
        "n_switches": int(sw.size),
        "first_switch_time": float(sw[0]) if sw.size else None,
        "last_switch_time": float(sw[-1]) if sw.size else None,
        "longest_chattering_window": (
            {"start": longest[0], "end": longest[1], "duration": longest[1] - longest[0], "n_switches": longest[2]}
            if longest
            else None
        ),
        "convergence_time": conv if converged else None,
        "converged": converged,
        "equilibrium": eq,
        "nearer_equilibrium": nearer,
        "reached_nearer": bool(eq == nearer),
        "rotation_travelled": travelled,
        "initial_geodesic_angle": geodesic,
        "unwinding_ratio": travelled / geodesic if geodesic > 0 else None,
        "effort": float(np.sum(dt * np.linalg.norm(twist, axis=-1))),
        "lyapunov_flow_increases": lyap.flow_increases,
        "final_rotation_error": float(rotation_angle_error(x[-1])),
        "final_translation_error": float(translation_error(x[-1])),
    }
