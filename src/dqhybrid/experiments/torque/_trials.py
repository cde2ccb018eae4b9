r"""The torque-level experiments' Monte Carlo trial: :func:`torque_trials` (and :func:`torque_reversals`).

:func:`torque_trials` is the trial function (for
:func:`dqhybrid.montecarlo.map_trials`) of a closed loop of a torque-level
arm: switches, convergence time, final ``eta``, the joint torques' total
variation, L2 norm and sign reversals, the saturated samples, the tracking
error's RMS and the hand's rotation, per trial. It moved here from
:mod:`dqhybrid.montecarlo.trials`, which still answers to the old names.
See ``docs/conventions.md``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["torque_trials", "torque_reversals", "REVERSAL_BAND"]


def torque_trials(
    trial_ids: ArrayLike,
    *,
    plant: Any,
    controller: Any,
    measurement: Any,
    x0: ArrayLike,
    reference: Any,
    horizon: float,
    period: float,
    seed: int,
) -> dict[str, NDArray[Any]]:
    r"""The trial function of a closed loop of a torque-level arm (use it with :func:`functools.partial` and
    :func:`dqhybrid.montecarlo.map_trials`).

    Runs ``simulate(plant, controller, x0 (broadcast to the chunk), horizon, period=period,
    measurement=measurement, reference=reference, seed=seed, trial_ids=trial_ids)``
    and returns, per trial (first axis):

    ========================= ======= ===================================================================
    key                       dtype   value
    ========================= ======= ===================================================================
    ``trial``                 int64   the trial id
    ``n_switches``            int64   the controller's switches over the horizon
    ``convergence_time``      float64 :attr:`~dqhybrid.systems.Summary.convergence_time` (NaN: not converged)
    ``final_eta``             float64 the scalar part ``eta`` of the final pose error ``x_d^* x``
    ``torque_tv``             float64 ``sum_k sum_j |tau_{k+1,j} - tau_{k,j}|`` of the applied torques
    ``torque_l2``             float64 ``sqrt(sum_k dt_k |tau_k|^2)`` (N m s^0.5; the torques are held)
    ``saturations``           int64   samples at which some commanded ``|tau_j|`` exceeds its limit
    ``torque_reversals``      int64   sign reversals of the dynamic torques ``tau - g(q)`` (:func:`torque_reversals`)
    ``rotation_rms``          float64 RMS over the samples of the error's rotation angle ``2 acos |eta|`` (rad)
    ``translation_rms``       float64 RMS over the samples of the error's translation ``|p_e|`` (m)
    ``ee_rotation_travelled`` float64 the hand's rotation summed over the samples (rad)
    ========================= ======= ===================================================================

    The torques are :meth:`plant.joint_torques(sol.x[:-1], sol.u)
    <dqhybrid.robots.ManipulatorDynamics.joint_torques>` (commanded, applied) and the limits
    ``plant.torque_limits``.

    Examples
    --------
    >>> import functools
    >>> import numpy as np
    >>> from dqhybrid.control import EtaGaussian, HybridHysteresis
    >>> from dqhybrid.robots import NEUTRAL_POSTURES, ManipulatorDynamics, franka_panda
    >>> from dqhybrid.systems import ConstantPose
    >>> arm = ManipulatorDynamics()
    >>> q0 = np.array(NEUTRAL_POSTURES["franka_panda"])
    >>> fn = functools.partial(torque_trials, plant=arm, controller=HybridHysteresis(k1=2, k2=2, delta=0.4),
    ...     measurement=EtaGaussian(0.1), x0=arm.from_joints(q0),
    ...     reference=ConstantPose(tuple(franka_panda().fkm(q0 + 0.3))), horizon=0.01, period=0.001, seed=7)
    >>> from dqhybrid.montecarlo import map_trials
    >>> out = map_trials(fn, [0, 1, 2], chunk_trials=2)
    >>> sorted(out)
    ['convergence_time', 'ee_rotation_travelled', 'final_eta', 'n_switches', 'rotation_rms', 'saturations', 'torque_l2', 'torque_reversals', 'torque_tv', 'translation_rms', 'trial']
    """
    from dqhybrid.algebra import conj, mul, translation
    from dqhybrid.analysis.metrics import rotation_angle_error
    from dqhybrid.systems import simulate

    ids = np.asarray(trial_ids, dtype=np.int64).reshape(-1)
    x0a = np.asarray(x0, dtype=np.float64)
    sol = simulate(
        plant,
        controller,
        np.broadcast_to(x0a, (ids.size, x0a.shape[-1])),
        horizon,
        period=period,
        measurement=measurement,
        reference=reference,
        seed=seed,
        trial_ids=ids,
    )
    commanded, applied = plant.joint_torques(sol.x[:-1], sol.u)  # (K, N, n)
    k = applied.shape[0]
    dt = np.diff(sol.t)[:k]
    n = plant.n_joints
    limits = np.asarray(plant.torque_limits, dtype=np.float64)
    summary = sol.summary
    assert summary is not None  # (a sampled run)
    out: dict[str, Any] = {
        name: np.empty(ids.size, dtype=np.int64 if name in ("saturations", "torque_reversals") else np.float64)
        for name in ("torque_tv", "torque_l2", "saturations", "torque_reversals", "rotation_rms", "translation_rms")
    }
    out["ee_rotation_travelled"] = np.empty(ids.size)
    for i in range(ids.size):  # one trial at a time, each from its own contiguous copy: sums in an
        tau = np.ascontiguousarray(applied[:, i])  # order that does not depend on the chunk's size
        x = np.ascontiguousarray(sol.x[:, i])
        e = np.ascontiguousarray(sol.error[:, i, :8])
        out["torque_tv"][i] = np.abs(np.diff(tau, axis=0)).sum(axis=1).sum()
        out["torque_l2"][i] = math.sqrt(float((dt * (tau * tau).sum(axis=1)).sum()))
        out["saturations"][i] = int(np.count_nonzero(np.any(np.abs(commanded[:, i]) > limits, axis=-1)))
        out["torque_reversals"][i] = torque_reversals(tau - plant.gravity_torques(x[:-1, :n]), limits)
        angle = 2.0 * np.arccos(np.clip(np.abs(e[:, 0]), 0.0, 1.0))
        out["rotation_rms"][i] = math.sqrt(float(np.mean(angle * angle)))
        p = translation(e, frame="body")
        out["translation_rms"][i] = math.sqrt(float(np.mean(np.sum(p * p, axis=-1))))
        x_m = np.asarray(plant.pose(x))
        out["ee_rotation_travelled"][i] = float(np.sum(rotation_angle_error(mul(conj(x_m[:-1]), x_m[1:]))))
    return {
        "trial": ids.copy(),
        "n_switches": np.asarray(sol.n_switches, dtype=np.int64).reshape(-1),
        "convergence_time": np.asarray(summary.convergence_time, dtype=np.float64).reshape(-1),
        "final_eta": np.array(sol.error[-1, ..., 0], dtype=np.float64).reshape(-1),
        **out,
    }


#: A joint torque's sign reversal counts only between values at least this fraction of the joint's
#: limit away from zero (of its dynamic part, the torque less gravity): round-off near 0 is not one.
REVERSAL_BAND = 0.01


def torque_reversals(tau_dynamic: ArrayLike, limits: ArrayLike) -> int:
    """Sign changes of each joint's dynamic torque ``(K, n)`` outside the band ``REVERSAL_BAND * limit``,
    summed over the joints (a value inside the band keeps the last sign outside it)."""
    t = np.asarray(tau_dynamic, dtype=np.float64)
    band = REVERSAL_BAND * np.asarray(limits, dtype=np.float64)
    s = np.where(t > band, 1, np.where(t < -band, -1, 0))
    total = 0
    for j in range(s.shape[1]):
        col = s[:, j][s[:, j] != 0]
        total += int(np.sum(col[1:] != col[:-1]))
    return total
