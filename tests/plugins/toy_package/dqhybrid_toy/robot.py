"""A robot from a DH table: a three-joint arm (standard DH; lengths in m, angles in rad)."""

from dqhybrid.params import Param
from dqhybrid.robots import ROBOTS, SerialManipulator, declare_parameters

#: The arm's DH table: rows theta offset, d, a, alpha (made up for the example).
DH = ((0.0, 0.0, 0.0), (0.3, 0.0, 0.0), (0.0, 0.4, 0.3), (1.5707963267948966, 0.0, 0.0))


@ROBOTS.register(name="toy_arm")
@declare_parameters(Param(name="reach", gt=0, unit="m", default=1.0, doc="scale of every length"))
def toy_arm(reach=1.0):
    """A three-joint toy arm (its DH table scaled by ``reach``)."""
    theta, d, a, alpha = DH
    return SerialManipulator.from_dh(theta, [reach * v for v in d], [reach * v for v in a], alpha, name="toy arm")
