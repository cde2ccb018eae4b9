"""A plant: the kinematic rigid body behind a first-order actuator lag, ``tau xi' = u - xi``.

State ``[x (8), xi (6)]``: the pose and the body twist the actuator delivers; input: the
commanded body twist ``u``. Over a period with ``u`` held the twist is exactly
``u + (xi - u) e^{-t/tau}``; the pose takes the exact rigid-body step of that twist's mean.
numpy only (no kernels): ``simulate`` runs it on its numpy backend.
"""

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from dqhybrid.algebra import normalize
from dqhybrid.params import param
from dqhybrid.systems import PLANTS, Plant, RigidBodyKinematics

BODY = RigidBodyKinematics()


@PLANTS.register
@dataclass(frozen=True)
class LaggedBody(Plant):
    """The kinematic rigid body behind a first-order actuator lag (time constant tau)."""

    tau: float = param(0.1, gt=0, unit="s", doc="actuator time constant")

    kind: ClassVar[str] = "lagged_body"
    input_kind: ClassVar[str] = "body_twist"
    n_input: ClassVar[int] = 6
    state_kind: ClassVar[str] = "pose_twist"  # files give initial_pose and initial_twist

    @property
    def n_state(self):
        return 14

    @property
    def state_names(self):
        return BODY.state_names + ("w_x", "w_y", "w_z", "v_x", "v_y", "v_z")

    def check_state(self, x0, name="x0"):
        x0 = np.asarray(x0, dtype=np.float64)
        if x0.shape[-1:] != (14,):
            raise ValueError(f"Expected {name} to have shape (..., 14) (pose, twist), got {x0.shape}")
        BODY.check_state(x0[..., :8], name)
        return x0

    def pose(self, x):
        return np.asarray(x, dtype=np.float64)[..., :8]

    def step(self, x, u, period):
        x, u = np.asarray(x, dtype=np.float64), np.asarray(u, dtype=np.float64)
        decay = np.exp(-period / self.tau)
        mean = u + (x[..., 8:] - u) * (self.tau / period) * (1.0 - decay)
        pose = BODY.step(x[..., :8], mean, period)
        return np.concatenate([pose, u + (x[..., 8:] - u) * decay], axis=-1)

    def flow(self, t, x, u):
        x = np.asarray(x, dtype=np.float64)
        return np.concatenate([BODY.flow(t, x[..., :8], x[..., 8:]), (u - x[..., 8:]) / self.tau], axis=-1)

    def project(self, x):
        return np.concatenate([normalize(x[..., :8]), x[..., 8:]], axis=-1)
