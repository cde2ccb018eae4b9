r"""What a manipulator is to the rest of dqhybrid, and the registry of robots by name.

:class:`Manipulator` is the interface every robot model follows: the pose
controller (:func:`~dqhybrid.robots.control.simulate_manipulator`), inverse
kinematics (:func:`~dqhybrid.robots.ik.inverse_kinematics`), the plots and the
experiments use nothing else. :class:`~dqhybrid.robots.serial.SerialManipulator`
satisfies it; so can any class with these attributes (no base class to inherit:
a :class:`typing.Protocol`, checkable with ``isinstance``).

:data:`ROBOTS` maps a robot's name (the one scenario files use,
``"comau_smart_six"``) to a factory that builds it; each model registers
itself where it is defined (:mod:`dqhybrid.robots.models`). A factory's
parameters, if it has any, are declared once with :mod:`dqhybrid.params`
(``factory.__params__``, a tuple of :class:`~dqhybrid.params.Param`, each with
a default), so that ``ROBOTS[name]()`` always builds the robot.

Conventions (``docs/conventions.md``): poses are unit dual quaternions
``[w, x, y, z, w', x', y', z']`` with the reference-frame translation
``x = r + e 1/2 p r``; joint values are radians (revolute) or metres
(prismatic); batch axes come first, components last.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from dqhybrid.params import Registry

__all__ = ["Manipulator", "ROBOTS", "MANIPULATOR_ATTRIBUTES"]

#: The attributes :class:`Manipulator` requires, in the order it documents them.
MANIPULATOR_ATTRIBUTES = (
    "name",
    "n_joints",
    "lower_joint_limits",
    "upper_joint_limits",
    "check_joints",
    "fkm",
    "pose_jacobian",
    "fkm_and_pose_jacobian",
    "chain_poses",
)


@runtime_checkable
class Manipulator(Protocol):
    r"""A kinematic chain of ``n`` one-degree-of-freedom joints with an end effector.

    Every method takes joint values ``theta`` of shape ``(..., n)`` (any
    number of leading batch axes, ``()`` for one configuration) and returns
    arrays with the same leading axes; a batched call gives, row for row, the
    same bits as the calls on each row.

    Attributes
    ----------
    name : str
        A label for plots and reports (``"Comau SMART SiX"``).
    n_joints : int
        Number of joints ``n`` (``>= 1``).
    lower_joint_limits, upper_joint_limits : ndarray, shape (n,)
        Joint position limits (rad for revolute, m for prismatic joints),
        read-only, ``lower <= upper`` (equal: a locked joint; every registered
        robot has ``lower < upper``), ``-inf`` / ``+inf`` where a joint has none.
        Velocity limits are not part of the interface (no model has them).

    Methods
    -------
    check_joints(theta, name="theta") -> ndarray (..., n)
        ``theta`` as a float64 array, or ``TypeError`` (not real numbers) /
        ``ValueError`` (last axis not ``n``, NaN or inf) naming ``name``.
    fkm(theta) -> ndarray (..., 8)
        Forward kinematics: the end effector's pose in the world, a unit dual
        quaternion ``[w, x, y, z, w', x', y', z']`` (reference-frame translation).
    pose_jacobian(theta) -> ndarray (..., 8, n)
        DQ Robotics' pose Jacobian, ``vec8(x_dot) = J theta_dot``: column ``i``
        is ``d fkm / d theta_i``, rows in ``vec8`` order.
    fkm_and_pose_jacobian(theta) -> (ndarray (..., 8), ndarray (..., 8, n))
        Both at once, equal to the separate calls (a controller's step needs both).
    chain_poses(theta) -> ndarray (..., n + 2, 8)
        Every frame along the chain: index ``0`` the base, index ``k``
        (``1..n``) the frame after joint ``k``, index ``n + 1`` the end
        effector, ``fkm(theta)``. The translations are the polyline a plot draws.

    See Also
    --------
    dqhybrid.robots.SerialManipulator : the DH/MDH implementation.
    ROBOTS : the registered robots by name.

    Examples
    --------
    >>> from dqhybrid.robots import ROBOTS, Manipulator
    >>> robot = ROBOTS["comau_smart_six"]()
    >>> isinstance(robot, Manipulator), robot.n_joints, robot.fkm([0.0] * 6).shape
    (True, 6, (8,))
    """

    @property
    def name(self) -> str: ...

    @property
    def n_joints(self) -> int: ...

    @property
    def lower_joint_limits(self) -> np.ndarray: ...

    @property
    def upper_joint_limits(self) -> np.ndarray: ...

    def check_joints(self, theta, name: str = "theta") -> np.ndarray: ...

    def fkm(self, theta) -> np.ndarray: ...

    def pose_jacobian(self, theta) -> np.ndarray: ...

    def fkm_and_pose_jacobian(self, theta) -> tuple[np.ndarray, np.ndarray]: ...

    def chain_poses(self, theta) -> np.ndarray: ...


#: The robots by name: ``ROBOTS["comau_smart_six"]()`` builds the Comau SMART
#: SiX. Values are factories returning a :class:`Manipulator`; register a new one
#: with ``@ROBOTS.register(name="my_arm")`` above its factory.
ROBOTS = Registry("robot")
