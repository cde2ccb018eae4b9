r"""Inverse kinematics of a :class:`~dqhybrid.robots.protocol.Manipulator`: joints for a pose.

Damped least squares on the dual-quaternion residual with the pose Jacobian,
from several random starts. Hand-written: a dozen lines, and scipy's generic
least squares would need the same Jacobian plumbing. The paper's experiment 6
starts its manipulator from the joints found here, so the iteration below is
kept exactly as it was first written (``dqhybrid reproduce`` checks its numbers
against a golden copy); see ``docs/conventions.md`` for the pose convention.
"""

from __future__ import annotations

import math
from typing import cast

import numpy as np
from numpy.typing import NDArray

from dqhybrid.algebra._typing import RealArrayLike
from dqhybrid.algebra._validation import UNIT_ATOL, as_dq, check_unit_dq
from dqhybrid.robots.protocol import Manipulator

__all__ = ["inverse_kinematics"]

#: A start whose residual falls below this ends the search (the pose is found).
FOUND_RESIDUAL = 1e-8


def _check_count(value: object, name: str) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"Expected {name} to be an int >= 1, got {type(value).__name__} {value!r}")
    if value < 1:
        raise ValueError(f"Expected {name} to be an int >= 1, got {value!r}")
    return int(value)


def _check_positive(value: object, name: str) -> float:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"Expected {name} to be a real number > 0, got {type(value).__name__} {value!r}")
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"Expected {name} > 0 and finite, got {value!r}")
    return float(value)


def inverse_kinematics(
    robot: Manipulator,
    pose: RealArrayLike,
    rng: np.random.Generator,
    *,
    starts: int = 20,
    iters: int = 200,
    tol: float = 1e-10,
    unit_atol: float = UNIT_ATOL,
) -> tuple[NDArray[np.float64], float]:
    r"""Joint angles whose forward kinematics is ``pose`` (or ``-pose``: the same pose).

    From each of up to ``starts`` joint vectors drawn uniformly in
    ``[-pi, pi)^n`` (``rng.uniform``), Levenberg-damped Gauss-Newton steps

    .. math:: \theta \leftarrow \theta + J^T (J J^T + \lambda I)^{-1} e,
              \qquad e = \mathrm{vec8}(x^\star - \mathrm{fkm}(\theta)),
              \qquad \lambda = 10^{-6} + 10^{-3} \min(1, \lVert e \rVert),

    with ``J`` the pose Jacobian and ``x*`` whichever of ``pose`` and
    ``-pose`` is nearer to the start's ``fkm`` (both are the same rigid
    pose), until ``|e| < tol`` or ``iters`` steps. The search stops at the
    first start whose residual is below ``1e-8`` (:data:`FOUND_RESIDUAL`);
    otherwise the best start is returned.

    Parameters
    ----------
    robot : Manipulator
        Any :class:`~dqhybrid.robots.protocol.Manipulator` (``n_joints``,
        ``fkm``, ``fkm_and_pose_jacobian`` are used).
    pose : array_like, shape (8,)
        The target: a unit dual quaternion ``[w, x, y, z, w', x', y', z']``
        (reference-frame translation, ``docs/conventions.md``), finite and
        unit within ``unit_atol``. It is used as given (not normalised).
    rng : numpy.random.Generator
        Draws the starts; the same seed gives the same result, bit for bit.
    starts : int >= 1, keyword-only
        Most random starts tried.
    iters : int >= 1, keyword-only
        Most damped least-squares steps per start.
    tol : float > 0, keyword-only
        A start's iteration stops when ``|e| < tol``.
    unit_atol : float > 0, keyword-only
        Tolerance of the unit check on ``pose`` (default the algebra's
        ``1e-6``; ``| |r|^2 - 1 |`` and ``2 |r . d|``).

    Returns
    -------
    theta : ndarray, shape (n,)
        The joints found (rad / m). Joint limits are not enforced: the starts
        and the steps ignore them.
    residual : float
        ``min(|fkm(theta) - pose|, |fkm(theta) + pose|)`` (Euclidean norm of
        the 8 components). Below ``1e-8`` when the pose was found; a pose out
        of reach gives a large residual (and the best ``theta`` tried), not an
        error.

    Raises
    ------
    TypeError
        ``robot`` is not a :class:`Manipulator`, ``rng`` not a
        ``numpy.random.Generator``, ``pose`` not real numbers, ``starts`` /
        ``iters`` not ints.
    ValueError
        ``pose`` not of shape ``(8,)``, not finite or not unit;
        ``starts`` / ``iters`` < 1; ``tol`` / ``unit_atol`` not > 0.

    Examples
    --------
    >>> import numpy as np
    >>> from dqhybrid.algebra import translation
    >>> from dqhybrid.robots import comau_smart_six, inverse_kinematics
    >>> robot = comau_smart_six()
    >>> pose = robot.fkm([0.1, -0.2, 0.3, 0.4, -0.5, 0.6])
    >>> theta, residual = inverse_kinematics(robot, -pose, np.random.default_rng(0))
    >>> bool(residual < 1e-8), bool(np.allclose(translation(robot.fkm(theta)), translation(pose)))
    (True, True)
    """
    if not isinstance(robot, Manipulator):
        raise TypeError(
            f"Expected robot to be a dqhybrid.robots.Manipulator (n_joints, fkm, pose_jacobian, ...), "
            f"got {type(robot).__name__}"
        )
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"Expected rng to be a numpy.random.Generator, got {type(rng).__name__}")
    starts = _check_count(starts, "starts")
    iters = _check_count(iters, "iters")
    tol = _check_positive(tol, "tol")
    unit_atol = _check_positive(unit_atol, "unit_atol")
    try:
        shape = np.shape(pose)
    except ValueError:  # ragged nested sequences
        raise TypeError(f"Expected pose to be 8 real numbers, got {pose!r}") from None
    if shape != (8,):
        raise ValueError(f"Expected pose to have shape (8,), got {shape}")
    pose = as_dq(pose, "pose")  # float64 and finite
    check_unit_dq(pose, "pose", atol=unit_atol)
    return _search(robot, pose, rng, starts, iters, tol)


def _search(
    robot: Manipulator, pose: NDArray[np.float64], rng: np.random.Generator, starts: int, iters: int, tol: float
) -> tuple[NDArray[np.float64], float]:
    # The algorithm as first written in dqhybrid.experiments.run (kept line for
    # line: experiment 6's initial joints, and so its numbers, come from it).
    best: tuple[NDArray[np.float64] | None, float] = (None, np.inf)
    n = robot.n_joints
    for _ in range(starts):
        theta = rng.uniform(-np.pi, np.pi, n)
        x = robot.fkm(theta)
        target = pose if np.dot(x, pose) >= 0 else -pose
        for _ in range(iters):
            x, J = robot.fkm_and_pose_jacobian(theta)
            e = target - x
            if np.linalg.norm(e) < tol:
                break
            lam = 1e-6 + 1e-3 * min(1.0, float(np.linalg.norm(e)))
            theta = theta + J.T @ np.linalg.solve(J @ J.T + lam * np.eye(8), e)
        res = min(np.linalg.norm(robot.fkm(theta) - pose), np.linalg.norm(robot.fkm(theta) + pose))
        if res < best[1]:
            best = (np.array(theta), float(res))
        if res < FOUND_RESIDUAL:
            break
    return cast("tuple[NDArray[np.float64], float]", best)  # set by the first start (finite residual, < inf)
