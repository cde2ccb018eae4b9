r"""Manipulator pose control: DQ Robotics' pseudoinverse law and the metrics of a manipulator run.

The end effector of a manipulator is the rigid body: the plant
:class:`~dqhybrid.robots.plant.ManipulatorKinematics` has the pose error
``x_e = x_d^* x_m`` as its output, so every rigid-body law of
:mod:`dqhybrid.control` drives it unchanged (its body twist is resolved into
joint rates by the damped pseudoinverse). The paper writes ``x_m^* x_d = x_e^*``,
the conjugate: it has the same ``eta`` (so the same switching) and its body
twist is ``-w`` expressed in the desired frame.

The continuous comparison law is DQ Robotics' pseudoinverse controller
``theta_dot = J^+ K vec8(x_d - x_m)`` (:class:`PseudoinverseControl`), a
task-space velocity (output kind ``"pose_rate"``) blind to the double cover.
A run is ``simulate(ManipulatorKinematics(robot), law, theta0, horizon,
period=T, reference=ConstantPose(x_d))``; :func:`manipulator_metrics`
measures it. See ``docs/conventions.md``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from dqhybrid.algebra import conj, mul
from dqhybrid.algebra._typing import RealArrayLike
from dqhybrid.analysis.metrics import rotation_angle_error, translation_error
from dqhybrid.control.controllers import CONTROLLERS, Controller
from dqhybrid.params import param
from dqhybrid.robots.plant import damped_pseudoinverse

if TYPE_CHECKING:
    from dqhybrid.systems import Solution

__all__ = ["PseudoinverseControl", "damped_pseudoinverse", "manipulator_metrics"]


@CONTROLLERS.register
@dataclass(frozen=True)
class PseudoinverseControl(Controller):
    """DQ Robotics' task-space law ``theta_dot = J^+ K vec8(x_d - x_m)`` with scalar gain ``k``.

    Its output is the task-space velocity ``k vec8(x_d - x_m)`` (kind
    ``"pose_rate"``), with ``x_m = x_d y`` the pose the measured error ``y``
    gives; the manipulator plant maps it to joint rates with its damped
    pseudoinverse. Continuous in ``x_m`` and blind to the double cover: asked
    to reach ``x_d = -x_m`` (the same pose) it turns the end effector through
    ``2 pi``. Its memory is a constant 1 (it never switches).

    Examples
    --------
    >>> import numpy as np
    >>> from dqhybrid.robots import ManipulatorKinematics
    >>> from dqhybrid.systems import ConstantPose, simulate
    >>> arm = ManipulatorKinematics("comau_smart_six")
    >>> theta0 = np.array([0.1, -0.3, -1.2, 0.4, 0.5, -0.2])  # within the SMART SiX's limits
    >>> x_d = arm.model.fkm(theta0 + 0.1)
    >>> sol = simulate(arm, PseudoinverseControl(5.0), theta0, 3.0, period=0.01, reference=ConstantPose(tuple(x_d)))
    >>> sol.plant.input_kind, bool(np.abs(np.abs(sol.error[-1, 0]) - 1.0) < 1e-6)
    ('pose_rate', True)
    """

    k: float = param(gt=0, unit="1/s", noun="a gain", doc="gain K = k I of the task-space law")

    kind: ClassVar[str] = "pseudoinverse"
    output_kind: ClassVar[str] = "pose_rate"
    n_output: ClassVar[int] = 8

    def output(self, t: float, y: RealArrayLike, m: RealArrayLike, ref: Any = None) -> NDArray[np.float64]:
        x_d = np.eye(8)[0] if ref is None else ref.x_d
        x_meas = mul(x_d, np.asarray(y, dtype=np.float64)[..., :8])
        u = self.k * (x_d - x_meas)
        xi_d = None if ref is None else np.asarray(ref.xi_d, dtype=np.float64)
        if xi_d is not None and np.any(xi_d):  # tracking: plus the reference's own rate vec8(x_d') = 1/2 x_d xi_d
            u = u + 0.5 * mul(x_d, np.array([0.0, *xi_d[:3], 0.0, *xi_d[3:]]))
        return u


def manipulator_metrics(
    solution: Solution, *, angle_tol: float = 1e-2, translation_tol: float = 1e-2
) -> dict[str, Any]:
    """Joint-space path length and excursion, end-effector rotation travelled, final error, switches.

    ``solution`` is a :class:`~dqhybrid.systems.Solution` of one trajectory of a
    :class:`~dqhybrid.robots.plant.ManipulatorKinematics` plant.
    ``ee_rotation_travelled`` sums the rotation angle between consecutive
    end-effector poses (rad): about ``2 pi`` for a full needless turn.
    """
    theta = np.asarray(solution.x)
    if theta.ndim != 2:
        raise ValueError(f"Expected the solution of one trajectory, got states of shape {theta.shape}")
    x_m = solution.pose
    x_e = np.asarray(solution.error)[..., :8]
    dtheta = np.diff(theta, axis=0)
    rel = mul(conj(x_m[:-1]), x_m[1:])
    step_angle = rotation_angle_error(rel)
    return {
        "joint_path_length": float(np.sum(np.linalg.norm(dtheta, axis=-1))),
        "joint_total_motion": float(np.sum(np.abs(dtheta))),
        "max_joint_excursion": float(np.max(np.abs(theta - theta[0]))),
        "ee_rotation_travelled": float(np.sum(step_angle)),
        "ee_translation_travelled": float(np.sum(translation_error(rel))),
        "final_rotation_error": float(rotation_angle_error(x_e[-1])),
        "final_translation_error": float(translation_error(x_e[-1])),
        "final_eta": float(x_e[-1, 0]),
        "n_switches": int(solution.n_switches),
        "converged": bool(rotation_angle_error(x_e[-1]) <= angle_tol and translation_error(x_e[-1]) <= translation_tol),
    }
