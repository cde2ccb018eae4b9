r"""Robot models for the engines roboticists use: one URDF, loaded by Pinocchio and compiled by MuJoCo.

The package ships ``robots/data/franka_panda.urdf`` (its sources are named in
the file): the manufacturer's modified DH frames, so that its flange frame
``panda_link8`` is :func:`dqhybrid.robots.franka_panda`'s end effector, Gaz et
al. (2019)'s identified inertial parameters, Franka's joint position, velocity
and torque limits, and simple cylinders for shapes. :func:`urdf_path` finds a
shipped model by name; :func:`pinocchio_model` and :func:`mujoco_model` load
any URDF, with a one-line error for a path that does not exist or does not
parse. Pinocchio (``pin``) and MuJoCo (``mujoco``) are imported when these are
called.

The Comau SMART SiX of the paper has no published dynamics: it stays kinematic.

Conventions between the three (``tests/robots/test_engines.py`` checks them):

* poses: ``fkm`` as a 4x4 matrix is Pinocchio's ``data.oMf[frame]`` and MuJoCo's
  ``xmat``/``xpos`` of the flange body (quaternions: Pinocchio ``(x, y, z, w)``,
  MuJoCo ``(w, x, y, z)``, dqhybrid ``(w, x, y, z)``);
* twists: the DQ body twist ``2 x^* J theta_dot = [w, v]`` (angular first) is
  Pinocchio's ``LOCAL`` frame Jacobian, rows ``(linear, angular)`` swapped;
* torques: Pinocchio's ``rnea`` is MuJoCo's ``mj_inverse`` with constraints
  (contacts, joint limits) disabled; the model has no joint damping, friction
  or armature.

See ``docs/conventions.md``.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

__all__ = ["URDF_MODELS", "urdf_path", "pinocchio_model", "mujoco_model", "FLANGE_FRAME"]

#: Shipped URDF models by robot name (files under ``dqhybrid/robots/data``).
URDF_MODELS = {"franka_panda": "franka_panda.urdf"}
#: The frame (link) of the Panda's flange: :func:`dqhybrid.robots.franka_panda`'s end effector.
FLANGE_FRAME = "panda_link8"


def urdf_path(name: str = "franka_panda") -> Path:
    """The path of a shipped URDF model (``name`` in :data:`URDF_MODELS`)."""
    if name not in URDF_MODELS:
        raise ValueError(f"Expected a robot with a shipped URDF model, one of {list(URDF_MODELS)}, got {name!r}")
    return Path(str(resources.files("dqhybrid.robots") / "data" / URDF_MODELS[name]))


def _checked_path(path: str | Path) -> Path:
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"Expected a URDF file, got {str(p)!r}: {'not a file' if p.exists() else 'no such file'}")
    return p


def pinocchio_model(path: str | Path | None = None) -> Any:
    """``pinocchio.Model`` of a URDF (default: the shipped Panda), fixed base.

    Raises
    ------
    ValueError
        The file does not exist or Pinocchio cannot parse it (one line, naming the file).
    """
    import pinocchio as pin

    p = urdf_path() if path is None else _checked_path(path)
    try:
        return pin.buildModelFromUrdf(str(p))
    except (ValueError, RuntimeError) as exc:
        raise ValueError(f"{p}: not a URDF model Pinocchio can load: {' '.join(str(exc).split())[:200]}") from None


def mujoco_model(path: str | Path | None = None) -> Any:
    """``mujoco.MjModel`` compiled from a URDF (default: the shipped Panda).

    The shipped file's ``<mujoco><compiler>`` keeps fixed links as bodies (``fusestatic="false"``,
    so the flange is a body) and uses the inertial tags as given (``balanceinertia="false"``).

    Raises
    ------
    ValueError
        The file does not exist or MuJoCo cannot compile it (one line, naming the file).
    """
    import mujoco

    p = urdf_path() if path is None else _checked_path(path)
    try:
        return mujoco.MjModel.from_xml_path(str(p))
    except ValueError as exc:
        raise ValueError(f"{p}: not a URDF model MuJoCo can compile: {' '.join(str(exc).split())[:200]}") from None
