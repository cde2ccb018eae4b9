r"""Beyond the paper: the Franka Panda at the torque level (MuJoCo physics, Pinocchio dynamics).

A real arm takes joint torques; these experiments ask the paper's question of
such an arm, :class:`dqhybrid.robots.ManipulatorDynamics`, in two control
structures: the paper's kinematic laws through a computed-torque inner loop
(``input = "body_twist"``, and DQ Robotics' pseudoinverse law through
``"pose_rate"``), and the wrench-level pose laws through task-space inverse
dynamics (``"wrench"``: the hand moves as a unit rigid body). Control at 1 kHz
with a zero-order hold, MuJoCo at 1 ms (``implicitfast``), the model's torque
limits enforced and every saturation counted. A section of its own of the report
("Beyond the paper: torque-level manipulator"):

* :mod:`.hold`: experiment 5 at the torque level (``x_d = -x_m``);
* :mod:`.chatter`: experiment 6 at the torque level, under noise near ``eta = 0``;
* :mod:`.flip`: tracking a pose path that turns the hand through more than half a
  turn, from an error near ``eta = 0``, against the memoryless shortest-path law;
* :mod:`.disturbance`: a wrench pulse on the hand (MuJoCo's ``xfrc_applied``)
  that pushes it past ``eta = 0``.

See ``docs/dynamics.md``, ``docs/reproduction.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

from dqhybrid.experiments.core import discover, register_section
from dqhybrid.experiments.torque._trials import REVERSAL_BAND, torque_reversals, torque_trials  # noqa: F401

__all__: list[str] = []  # a section, not an API module (its names: SECTION, CONTROL_PERIOD, torque_trials, ...)

#: The torque section's own sample period (s): control at 1 kHz with a zero-order hold, MuJoCo at 1 ms.
#: Every torque scenario file gives it (``sampling.period``; a test checks), in the full run and the quick
#: one alike; it is not read from the paper's settings (``PaperSettings.exp5_period`` is experiment 5's).
CONTROL_PERIOD = 0.001

#: The report's section of these experiments.
SECTION = "Beyond the paper: torque-level manipulator"
register_section(
    "torque",
    SECTION,
    "The Franka Panda at the torque level: MuJoCo physics (implicitfast, 1 ms), Pinocchio dynamics, the "
    "identified inertial parameters of Gaz et al. (2019) and Franka's torque limits (87 N m for joints 1-4, "
    "12 N m for 5-7), control at 1 kHz with a zero-order hold. Two structures: the paper's kinematic laws "
    "through a computed-torque inner loop (tau = M K_v (q_dot_d - q_dot) + C q_dot + g, q_dot_d = J^+ xi_d), and "
    "the wrench-level pose laws through task-space inverse dynamics (the hand moves as a unit rigid body, "
    "with a null-space posture torque for the seventh joint). Torques above a limit are clipped and counted.",
    rank=3,
    package=__name__,
    short="torque-level manipulator",
)

discover(__name__, __path__)  # each module registers its experiments (their order: their `order`)
