"""Kinematic models of three arms, with the source of every number.

All three are DQ Robotics' published models (https://github.com/dqrobotics),
re-expressed as :class:`~dqhybrid.robots.serial.SerialManipulator` tables, and
registered in :data:`~dqhybrid.robots.protocol.ROBOTS` under the name of their
factory (``ROBOTS["kuka_lwr4"]()``):

- :func:`comau_smart_six` — the Comau SMART SiX of Kussaba et al. (2017)'s
  manipulator experiments, modified DH, from DQ Robotics' MATLAB
  ``robots/ComauSmartSixRobot.m``.
- :func:`kuka_lwr4` — KUKA LWR 4, standard DH, from DQ Robotics'
  ``KukaLw4Robot`` (C++ ``src/robots/KukaLw4Robot.cpp``, MATLAB
  ``KukaLwr4Robot.kinematics``).
- :func:`franka_panda` — Franka Emika Panda, modified DH, from DQ Robotics'
  ``FrankaEmikaPandaRobot`` (C++ ``src/robots/FrankaEmikaPandaRobot.cpp``),
  whose numbers come from Franka's documentation
  (https://frankaemika.github.io/docs/control_parameters.html).

Lengths in metres, angles in radians. Poses use the reference-frame
translation; see ``docs/conventions.md``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from dqhybrid.algebra._typing import RealArrayLike
from dqhybrid.robots.protocol import ROBOTS
from dqhybrid.robots.serial import SerialManipulator

__all__ = [
    "comau_smart_six",
    "kuka_lwr4",
    "franka_panda",
    "COMAU_SMART_SIX_MDH",
    "COMAU_SMART_SIX_EFFECTOR",
    "KUKA_LWR4_DH",
    "FRANKA_PANDA_MDH",
    "FRANKA_PANDA_BASE",
    "FRANKA_PANDA_FLANGE",
    "FRANKA_PANDA_JOINT_LIMITS",
    "COMAU_SMART_SIX_JOINT_LIMITS",
    "KUKA_LWR4_JOINT_LIMITS",
]

_PI = np.pi
_PI2 = np.pi / 2


def _frozen(rows: RealArrayLike) -> NDArray[np.float64]:
    arr = np.array(rows, dtype=np.float64)
    arr.setflags(write=False)
    return arr


#: Comau SMART SiX, modified (Craig) DH, rows ``theta_offset, d, a, alpha``
#: (all joints revolute). Source: DQ Robotics MATLAB
#: ``robots/ComauSmartSixRobot.m`` (current version). Older releases
#: (2015–2019) wrote the same robot with a dummy 7th column
#: ``(pi, 0, 0, pi)`` in place of the effector below; both give the same pose.
COMAU_SMART_SIX_MDH = _frozen(
    [
        [0.0, -_PI2, _PI2, 0.0, 0.0, 0.0],
        [-0.45, 0.0, 0.0, -0.64707, 0.0, -0.095],
        [0.0, 0.150, 0.590, 0.13, 0.0, 0.0],
        [_PI, _PI2, _PI, -_PI2, -_PI2, _PI2],
    ]
)
#: Comau SMART SiX end effector ``i k`` = ``-j``: a rotation of pi about x then pi about z.
COMAU_SMART_SIX_EFFECTOR = _frozen([0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0])

#: Comau SMART SiX joint limits ``[lower; upper]`` (rad), axes 1-6: ``±170°``, ``-85° .. +155°``,
#: ``-170° .. 0°``, ``±210°``, ``±130°``, ``±2700°``. Source: the Comau SMART SiX datasheet (the
#: robot's technical specification of its axis strokes) for all six axes; axes 1, 2, 3 and 5 are as
#: lar-lab-unibo/lar_comau ``urdf/comau_smart_six.urdf.xacro`` writes them (its ``<limit>`` tags, in
#: radians with the degrees in comments), axes 4 and 6 (continuous joints there) from the datasheet.
#: DQ Robotics gives none; its joint angles follow Comau's axes: its example's start
#: ``[0, 0, -pi/2, 0, pi/2, 0]`` is Comau's home position, the forearm horizontal, and ``theta3 -> 0``
#: raises the forearm to vertical (the upper end of axis 3's stroke).
COMAU_SMART_SIX_JOINT_LIMITS = _frozen(
    np.deg2rad(
        [
            [-170.0, -85.0, -170.0, -210.0, -130.0, -2700.0],
            [170.0, 155.0, 0.0, 210.0, 130.0, 2700.0],
        ]
    )
)

#: KUKA LWR 4 joint limits ``[lower; upper]`` (rad): ``±170°, ±120°, ±170°, ±120°, ±170°, ±120°, ±170°``,
#: the published range of the KUKA LWR 4+ (KUKA's specification of the LWR 4+ axis ranges), as the
#: kuka-isir/rtt_lwr ``lwr_description/urdf/lwr.urdf.xacro`` model writes them
#: (``lower="${-170 * M_PI / 180}"`` ... on ``joint_0`` .. ``joint_6``). DQ Robotics' table has no
#: joint offsets (``theta_offset = 0``), so its angles are the arm's axis angles.
KUKA_LWR4_JOINT_LIMITS = _frozen(np.deg2rad([[-170.0, -120.0] * 3 + [-170.0], [170.0, 120.0] * 3 + [170.0]]))

#: KUKA LWR 4, standard DH, rows ``theta_offset, d, a, alpha`` (all revolute).
#: Source: DQ Robotics ``KukaLw4Robot::kinematics`` (no base offset, no
#: effector, no joint limits: :data:`KUKA_LWR4_JOINT_LIMITS` are KUKA's).
KUKA_LWR4_DH = _frozen(
    [
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.310, 0.0, 0.4, 0.0, 0.39, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [_PI2, -_PI2, -_PI2, _PI2, _PI2, -_PI2, 0.0],
    ]
)

#: Franka Emika Panda, modified DH, rows ``theta_offset, d, a, alpha`` (all
#: revolute). Source: DQ Robotics ``FrankaEmikaPandaRobot::kinematics``, after
#: Franka's published parameters.
FRANKA_PANDA_MDH = _frozen(
    [
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088],
        [0.0, -_PI2, _PI2, _PI2, -_PI2, _PI2, _PI2],
    ]
)
#: Panda base offset ``1 + e 1/2 (0.0413 i)`` (DQ Robotics' reference and base frame).
FRANKA_PANDA_BASE = _frozen([1.0, 0.0, 0.0, 0.0, 0.0, 0.5 * 0.0413, 0.0, 0.0])
#: Panda flange ``1 + e 1/2 (0.107 k)``: part of Craig's model, not a tool.
FRANKA_PANDA_FLANGE = _frozen([1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.5 * 0.107])
#: Panda joint limits ``[lower; upper]`` (rad) as DQ Robotics sets them.
FRANKA_PANDA_JOINT_LIMITS = _frozen(
    [
        [-2.3093, -1.5133, -2.4937, -2.7478, -2.4800, 0.8521, -2.6895],
        [2.3093, 1.5133, 2.4937, -0.4461, 2.4800, 4.2094, 2.6895],
    ]
)


@ROBOTS.register(name="comau_smart_six")
def comau_smart_six() -> SerialManipulator:
    """The Comau SMART SiX (6 revolute joints, modified DH) of the paper's manipulator experiments.

    Table :data:`COMAU_SMART_SIX_MDH`, effector ``i k = [0, 0, -1, 0, 0, 0, 0, 0]``,
    no base offset, the datasheet's joint limits :data:`COMAU_SMART_SIX_JOINT_LIMITS` (DQ Robotics
    gives none; ``ManipulatorKinematics(..., joint_limits="none")`` runs the model without them, as
    the paper's experiments do).

    Examples
    --------
    >>> from dqhybrid.algebra import translation
    >>> translation(comau_smart_six().fkm([0.0] * 6)).round(5)
    array([0.02   , 0.     , 1.78207])
    """
    return SerialManipulator.from_dh_table(
        COMAU_SMART_SIX_MDH,
        convention="modified",
        effector=COMAU_SMART_SIX_EFFECTOR,
        joint_limits=COMAU_SMART_SIX_JOINT_LIMITS,
        name="Comau SMART SiX",
    )


@ROBOTS.register(name="kuka_lwr4")
def kuka_lwr4() -> SerialManipulator:
    """The KUKA LWR 4 (7 revolute joints, standard DH) as DQ Robotics models it.

    Table :data:`KUKA_LWR4_DH`; identity base and effector, the LWR 4+'s joint limits
    :data:`KUKA_LWR4_JOINT_LIMITS` (DQ Robotics gives none).
    """
    return SerialManipulator.from_dh_table(
        KUKA_LWR4_DH, convention="standard", joint_limits=KUKA_LWR4_JOINT_LIMITS, name="KUKA LWR 4"
    )


@ROBOTS.register(name="franka_panda")
def franka_panda() -> SerialManipulator:
    """The Franka Emika Panda (7 revolute joints, modified DH) as DQ Robotics models it.

    Table :data:`FRANKA_PANDA_MDH`, base :data:`FRANKA_PANDA_BASE`, effector the
    flange :data:`FRANKA_PANDA_FLANGE` (0.107 m along z), joint limits
    :data:`FRANKA_PANDA_JOINT_LIMITS` (DQ Robotics' values; Franka's datasheet
    gives wider ones, e.g. ``±2.8973`` for joint 1).
    """
    return SerialManipulator.from_dh_table(
        FRANKA_PANDA_MDH,
        convention="modified",
        base=FRANKA_PANDA_BASE,
        effector=FRANKA_PANDA_FLANGE,
        joint_limits=FRANKA_PANDA_JOINT_LIMITS,
        name="Franka Emika Panda",
    )
