r"""What a manipulator is to the rest of dqhybrid, and the registry of robots by name.

:class:`Manipulator` is the interface every robot model follows: the pose
plant (:class:`~dqhybrid.robots.plant.ManipulatorKinematics`), inverse
kinematics (:func:`~dqhybrid.robots.ik.inverse_kinematics`), the plots and the
experiments use nothing else. :class:`~dqhybrid.robots.serial.SerialManipulator`
satisfies it; so can any class with these attributes (no base class to inherit:
a :class:`typing.Protocol`, checkable with ``isinstance``).

:data:`ROBOTS` maps a robot's name (the one scenario files use,
``"comau_smart_six"``) to a factory that builds it; each model registers
itself where it is defined (:mod:`dqhybrid.robots.models`). A factory's
parameters, if it has any, are declared once with :func:`declare_parameters`
(each a :class:`~dqhybrid.params.Param` with a default, so that
``ROBOTS[name]()`` always builds the robot); the declaration checks every
call's arguments and is what ``ROBOTS.schema(name)``, ``ROBOTS.markdown()``
and ``ROBOTS.check_table`` read.

Conventions (``docs/conventions.md``): poses are unit dual quaternions
``[w, x, y, z, w', x', y', z']`` with the reference-frame translation
``x = r + e 1/2 p r``; joint values are radians (revolute) or metres
(prismatic); batch axes come first, components last.
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable
from typing import Any, Protocol, TypeVar, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from dqhybrid.algebra._typing import RealArrayLike
from dqhybrid.params import Param, Registry

_T = TypeVar("_T")

__all__ = ["Manipulator", "ROBOTS", "MANIPULATOR_ATTRIBUTES", "declare_parameters"]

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
    def lower_joint_limits(self) -> NDArray[np.float64]: ...

    @property
    def upper_joint_limits(self) -> NDArray[np.float64]: ...

    def check_joints(self, theta: RealArrayLike, name: str = "theta") -> NDArray[np.float64]: ...

    def fkm(self, theta: RealArrayLike) -> NDArray[np.float64]: ...

    def pose_jacobian(self, theta: RealArrayLike) -> NDArray[np.float64]: ...

    def fkm_and_pose_jacobian(self, theta: RealArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]: ...

    def chain_poses(self, theta: RealArrayLike) -> NDArray[np.float64]: ...


#: The robots by name: ``ROBOTS["comau_smart_six"]()`` builds the Comau SMART
#: SiX. Values are factories returning a :class:`Manipulator`; register a new one
#: with ``@ROBOTS.register(name="my_arm")`` above its factory.
ROBOTS = Registry("robot")


def declare_parameters(*params: Param) -> Callable[[Callable[..., _T]], Callable[..., _T]]:
    """Declare a robot factory's keyword parameters once (a decorator).

    The factory is called with keyword arguments only; each is converted and
    checked by its :meth:`Param.coerce <dqhybrid.params.Param.coerce>`
    (``Expected l1 > 0 and finite, got -1.0``), missing ones take their
    default, unknown ones raise ``TypeError``. The declaration is kept as
    ``factory.__params__``, which :func:`dqhybrid.params.schema` (and so
    :meth:`Registry.schema <dqhybrid.params.Registry.schema>`,
    :meth:`~dqhybrid.params.Registry.markdown` and
    :meth:`~dqhybrid.params.Registry.check_table`) reads.

    Parameters
    ----------
    *params : Param
        One per keyword parameter of the factory, each with its ``name`` and
        a default (``ROBOTS[name]()`` must build the robot).

    Examples
    --------
    >>> from dqhybrid.params import Param
    >>> from dqhybrid.robots import SerialManipulator
    >>> @declare_parameters(Param(name="length", gt=0, unit="m", default=1.0, doc="link length"))
    ... def one_link(length=1.0):
    ...     return SerialManipulator.from_dh([0.0], [0.0], [length], [0.0], name="one link")
    >>> one_link(length=0.5).a
    array([0.5])
    >>> one_link(length=-1)
    Traceback (most recent call last):
    ...
    ValueError: Expected length > 0 and finite, got -1
    """
    for p in params:
        if not isinstance(p, Param):
            raise TypeError(f"Expected dqhybrid.params.Param declarations, got {type(p).__name__}")
        if not p.name or p.required:
            raise ValueError(f"Expected a robot parameter with a name and a default, got {p!r}")
    names = [p.name for p in params]

    def deco(factory: Callable[..., _T]) -> Callable[..., _T]:
        accepted = inspect.signature(factory).parameters
        missing = [n for n in names if n not in accepted]
        if missing:
            raise TypeError(f"{factory.__name__}() declares {missing} but takes no such parameter")

        @functools.wraps(factory)
        def build(**kwargs: Any) -> _T:
            unknown = sorted(set(kwargs) - set(names))
            if unknown:
                raise TypeError(f"{factory.__name__}() got unknown parameter(s) {unknown}; expected some of {names}")
            return factory(**{p.name: p.coerce(kwargs.get(p.name, p.default)) for p in params})

        setattr(build, "__params__", tuple(params))  # read by dqhybrid.params.schema
        return build

    return deco
