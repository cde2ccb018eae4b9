"""Batched, sign-preserving quaternion and dual-quaternion algebra (layer 0).

Arrays of float64 with components last: quaternions ``(..., 4)`` as
``[w, x, y, z]``, dual quaternions ``(..., 8)`` as primary then dual part
(DQ Robotics' ``vec8``). See ``docs/conventions.md`` for every convention.
"""

from dqhybrid.algebra._validation import UNIT_ATOL, check_unit_dq
from dqhybrid.algebra.dualquat import (
    IDENTITY,
    as_matrix,
    conj,
    dual,
    exp,
    exp_decoupled,
    from_matrix,
    from_rotation_translation,
    from_vec6,
    geodesic_angle,
    hamiplus4,
    hamiplus8,
    haminus4,
    haminus8,
    inv,
    is_unit,
    log,
    log_decoupled,
    log_shortest,
    mul,
    norm,
    normalize,
    pow,
    primary,
    rotation,
    sclerp,
    squared_norm,
    translation,
    translation_norm,
    vec6,
)
from dqhybrid.algebra.interop import (
    from_dqrobotics,
    from_rigid_transform,
    to_dqrobotics,
    to_rigid_transform,
)
from dqhybrid.algebra.quaternion import (
    quat_as_axis_angle,
    quat_as_matrix,
    quat_conj,
    quat_exp,
    quat_from_axis_angle,
    quat_from_matrix,
    quat_inv,
    quat_log,
    quat_mul,
    quat_norm,
    quat_rotate,
    quat_squared_norm,
)
from dqhybrid.algebra.value import DualQuaternion

__all__ = [name for name in dir() if not name.startswith("_")]
