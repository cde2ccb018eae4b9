r"""The torque-driven rigid body: pose and body twist, driven by a body wrench.

:class:`RigidBodyDynamics` is the plant of the dynamic level (the paper's
"future work"). State ``(..., 14)``: the unit dual quaternion pose ``x``
(the paper's convention, ``x = r + e 1/2 r p_b``) followed by the body twist
``xi = [w, v]`` (angular velocity, velocity of the body origin, both in body
axes; the origin is the centre of mass). Input: the body wrench ``[f, tau]``
(force, torque about the centre of mass, body axes), the components of the
dual force ``f + e tau`` of Filipe and Tsiotras (2015), force first. The
dynamics are Newton-Euler::

    x' = 1/2 x xi,     m (v' + w x v) = f,     J w' + w x J w = tau

:func:`dual_inertia_acceleration` computes the same accelerations in the
dual-inertia form of Filipe and Tsiotras (2015, eq. 17),
``(xi')^s = M^-1 * (f^ - xi x (M * xi^s))``, written independently with
dual-vector operations: the tests check that the two agree.

The sampled step (:meth:`RigidBodyDynamics.step`) holds the wrench in body
axes and integrates ``substeps`` steps of the commutator-free Lie group method
of order 4 (CF4, :mod:`dqhybrid.systems._dynamics`): RK4 on the twist, two
exact exponentials on the pose; the pose stays unit to round-off (``<= 1e-12``
after millions of steps). The flow (:meth:`RigidBodyDynamics.flow`) is the
right-hand side for the continuous-time hybrid solver. See
``docs/conventions.md`` and ``docs/dynamics.md``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from dqhybrid.algebra import mul, normalize
from dqhybrid.algebra._typing import RealArrayLike
from dqhybrid.algebra._validation import check_unit_dq
from dqhybrid.mechanics import check_inertia, check_radius_of_gyration
from dqhybrid.params import FileFail, param
from dqhybrid.systems import _dynamics as _D
from dqhybrid.systems import _kernels as _SK
from dqhybrid.systems.plant import DQ_NAMES, PLANTS, POSE_START_KEYS, Plant, start_vector
from dqhybrid.systems.reference import Reference, ReferenceSample, pose_error

if TYPE_CHECKING:
    from dqhybrid.systems.solution import Solution

__all__ = ["RigidBodyDynamics", "TWIST_NAMES", "WRENCH_NAMES", "dual_inertia_acceleration", "check_inertia"]

#: Names of the twist components of the state (body axes).
TWIST_NAMES = ("w_x", "w_y", "w_z", "v_x", "v_y", "v_z")
#: Names of the wrench components (body axes, about the centre of mass): force first.
WRENCH_NAMES = ("f_x", "f_y", "f_z", "tau_x", "tau_y", "tau_z")

_IDENTITY3 = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


def _pure8(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """The dual vector ``a + e b`` as a pure dual quaternion ``(..., 8)``."""
    a, b = np.broadcast_arrays(a, b)
    z = np.zeros(a.shape[:-1] + (1,))
    return np.concatenate([z, a, z, b], axis=-1)


def _swap(q: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(a + e b)^s = b + e a`` (Filipe-Tsiotras's swap)."""
    return np.concatenate([q[..., 4:], q[..., :4]], axis=-1)


def _dual_cross(p: NDArray[np.float64], q: NDArray[np.float64]) -> NDArray[np.float64]:
    """``p x q = a_r x b_r + e (a_d x b_r + a_r x b_d)`` of two pure dual quaternions."""
    ar, ad, br, bd = p[..., 1:4], p[..., 5:8], q[..., 1:4], q[..., 5:8]
    return _pure8(np.cross(ar, br), np.cross(ad, br) + np.cross(ar, bd))


def _dual_inertia(q: NDArray[np.float64], mass: float, J: NDArray[np.float64]) -> NDArray[np.float64]:
    """``M * (a + e b) = m a + e J b`` (the dual inertia of Filipe-Tsiotras eq. 18 on pure dual vectors)."""
    return _pure8(mass * q[..., 1:4], q[..., 5:8] @ J.T)


def dual_inertia_acceleration(
    twist: RealArrayLike, wrench: RealArrayLike, mass: float, inertia: RealArrayLike
) -> NDArray[np.float64]:
    r"""``xi' = [w', v']`` ``(..., 6)`` from the dual-inertia form ``(xi')^s = M^-1 * (f^ - xi x (M * xi^s))``.

    Filipe and Tsiotras (2015), eq. 17 with the frame ``D`` inertial, on the
    dual vectors ``xi = w + e v`` and ``f^ = f + e tau`` (``twist`` is
    ``[w, v]``, ``wrench`` is ``[f, tau]``). Independent of the Newton-Euler
    code of the plant, which it checks.
    """
    J = check_inertia(inertia)
    xi: NDArray[np.float64] = np.asarray(twist, dtype=np.float64)
    f: NDArray[np.float64] = np.asarray(wrench, dtype=np.float64)
    xi8 = _pure8(xi[..., :3], xi[..., 3:])
    f8 = _pure8(f[..., :3], f[..., 3:])
    rhs: NDArray[np.float64] = f8 - _dual_cross(xi8, _dual_inertia(_swap(xi8), mass, J))
    ang = np.asarray(np.linalg.solve(J, rhs[..., 5:8][..., None])[..., 0], dtype=np.float64)
    acc_s = _pure8(rhs[..., 1:4] / mass, ang)  # M^-1 *
    acc = _swap(acc_s)
    return np.concatenate([acc[..., 1:4], acc[..., 5:8]], axis=-1)


@PLANTS.register
@dataclass(frozen=True)
class RigidBodyDynamics(Plant):
    r"""A rigid body driven by a body wrench: state ``[x (8), w (3), v (3)]``, input ``[f, tau]``.

    See the module docstring for the conventions and the equations. The
    output is ``[x_e, xi_e]`` ``(..., 14)``: the pose error ``x_d^* x`` and
    the twist relative to the reference's, ``xi - x_e^* xi_d x_e`` (Filipe and
    Tsiotras 2015, eq. 15); ``xi`` itself for a constant reference.

    Examples
    --------
    >>> import numpy as np
    >>> body = RigidBodyDynamics(mass=2.0, inertia=np.diag([1.0, 2.0, 2.5]))
    >>> x0 = body.initial_state(np.eye(8)[0], twist=[0.0, 0.0, 1.0, 0.0, 0.0, 0.0])  # spin about z
    >>> x1 = body.step(x0, np.zeros(6), np.pi)  # torque-free: half a turn in pi seconds
    >>> x1[:4].round(9) + 0.0
    array([0., 0., 0., 1.])
    >>> body.acceleration(x0, [2.0, 0, 0, 0, 0, 0])  # f = m a along x
    array([0., 0., 0., 1., 0., 0.])
    """

    mass: float = param(1.0, gt=0, unit="kg", doc="mass m")
    inertia: tuple[tuple[float, ...], ...] = param(
        _IDENTITY3,
        kind="matrix",
        size=3,
        unit="kg m^2",
        doc="inertia J about the centre of mass, body axes (symmetric, positive definite, I1 + I2 >= I3)",
    )
    substeps: int = param(1, kind="int", ge=1, doc="CF4 steps per sample period (the sampled step)")
    # the inertia and its inverse as row-major 9-tuples (set by check, from the inertia)
    _J: tuple[float, ...] = field(init=False, repr=False, compare=False, default=())
    _Ji: tuple[float, ...] = field(init=False, repr=False, compare=False, default=())

    kind: ClassVar[str] = "rigid_body_dynamics"
    input_kind: ClassVar[str] = "wrench"
    n_input: ClassVar[int] = 6
    n_output: ClassVar[int] = 14
    state_kind: ClassVar[str] = "pose_twist"
    kernels: ClassVar[dict] = {
        "output": _SK.rigid_body_dynamics_output_kernel,
        "step": _SK.rigid_body_dynamics_step_kernel,
    }
    # what a run of it is (see dqhybrid.systems.plant): a file starts it at a pose and a twist; its files
    # save its wrench; its metrics add the efforts of the wrench; the paper's kinematic V is not a
    # Lyapunov function at the wrench level (metrics.json says null)
    scenario_keys: ClassVar[tuple[str, ...]] = POSE_START_KEYS + ("initial_twist",)
    series: ClassVar[Mapping[str, Mapping[str, Any]]] = {
        "wrench": {
            "names": list(WRENCH_NAMES),
            "units": ["N"] * 3 + ["N·m"] * 3,
            "doc": "a torque-driven body's body wrench [f, tau] over [t_k, t_{k+1}) (K, 6)",
        },
    }
    null_metrics: ClassVar[tuple[str, ...]] = ("lyapunov_flow_increases",)

    def check(self) -> None:
        J = check_inertia(self.inertia)
        # __post_init__ -> check -> here: the warning points at the user's constructor call
        check_radius_of_gyration(J, self.mass, stacklevel=4)
        object.__setattr__(self, "_J", tuple(float(v) for v in J.ravel()))
        object.__setattr__(self, "_Ji", tuple(float(v) for v in np.linalg.inv(J).ravel()))

    @property
    def inertia_matrix(self) -> NDArray[np.float64]:
        """The inertia as a ``(3, 3)`` array."""
        return np.array(self.inertia)

    @property
    def n_state(self) -> int:
        return 14

    @property
    def state_names(self) -> tuple[str, ...]:
        return DQ_NAMES + TWIST_NAMES

    def initial_state(self, pose: RealArrayLike, twist: RealArrayLike | None = None) -> NDArray[np.float64]:
        """The state ``[pose, twist]`` ``(..., 14)`` (checked); ``twist`` ``[w, v]`` defaults to rest."""
        pose = np.asarray(pose, dtype=np.float64)
        tw = np.zeros(pose.shape[:-1] + (6,)) if twist is None else np.asarray(twist, dtype=np.float64)
        shape = np.broadcast_shapes(pose.shape[:-1], tw.shape[:-1])
        x = np.concatenate(
            [np.broadcast_to(pose, shape + pose.shape[-1:]), np.broadcast_to(tw, shape + tw.shape[-1:])], axis=-1
        )
        return self.check_state(x)

    def check_state(self, x0: RealArrayLike, name: str = "x0") -> NDArray[np.float64]:
        x0 = np.asarray(x0, dtype=np.float64)
        if x0.ndim == 0 or x0.shape[-1] != 14:
            raise ValueError(f"Expected {name} to have shape (..., 14) ([pose (8), w (3), v (3)]), got {x0.shape}")
        if not np.all(np.isfinite(x0)):
            raise ValueError(f"Expected {name} to be finite")
        check_unit_dq(x0[..., :8], f"{name} (its pose)")
        return x0

    def pose(self, x: RealArrayLike) -> NDArray[np.float64]:
        return np.asarray(x, dtype=np.float64)[..., :8]

    def twist(self, x: RealArrayLike) -> NDArray[np.float64]:
        """The body twist ``[w, v]`` ``(..., 6)`` of state ``x``."""
        return np.asarray(x, dtype=np.float64)[..., 8:14]

    def output(self, x: RealArrayLike, ref: ReferenceSample) -> NDArray[np.float64]:
        x = np.asarray(x, dtype=np.float64)
        xe = x[..., :8] if ref.is_identity else pose_error(ref.x_d, x[..., :8])
        xi_d = np.asarray(ref.xi_d, dtype=np.float64)
        if not np.any(xi_d):
            xi = x[..., 8:14]
        else:
            xi = np.stack(
                np.broadcast_arrays(
                    *_D.twist_error(
                        *(xe[..., i] for i in range(8)),
                        *(x[..., 8 + i] for i in range(6)),
                        *(xi_d[i] for i in range(6)),
                    )
                ),
                axis=-1,
            )
        shape = np.broadcast_shapes(xe.shape[:-1], xi.shape[:-1])
        return np.concatenate([np.broadcast_to(xe, shape + (8,)), np.broadcast_to(xi, shape + (6,))], axis=-1)

    def _wrench(self, x: NDArray[np.float64], u: RealArrayLike) -> NDArray[np.float64]:
        u = np.asarray(u, dtype=np.float64)
        if u.ndim == 0 or u.shape[-1] != 6:
            raise ValueError(f"Expected the wrench u to have shape (..., 6) ([f, tau]), got {u.shape}")
        bad = ~np.all(np.isfinite(u), axis=-1)
        if np.any(bad & np.all(np.isfinite(x), axis=-1)):
            raise ValueError("Expected a finite wrench [f, tau]; got a non-finite one at a finite state")
        return u

    def acceleration(self, x: RealArrayLike, u: RealArrayLike) -> NDArray[np.float64]:
        """``xi' = [w', v']`` ``(..., 6)`` of Newton-Euler at state ``x`` under the wrench ``u``."""
        x = np.asarray(x, dtype=np.float64)
        u = self._wrench(x, u)
        args: list[Any] = [x[..., 8 + i] for i in range(6)] + [u[..., i] for i in range(6)]
        acc = _D.body_acceleration(*(args + [1.0 / self.mass, self._J, self._Ji]))
        return np.stack(np.broadcast_arrays(*acc), axis=-1)

    def step(self, x: RealArrayLike, u: RealArrayLike, period: float) -> NDArray[np.float64]:
        x = np.asarray(x, dtype=np.float64)
        u = self._wrench(x, u)
        h = period / self.substeps
        s: list[Any] = [x[..., i] for i in range(14)]
        us: list[Any] = [u[..., i] for i in range(6)]
        for _ in range(self.substeps):
            s = list(_D.cf4_step(*(s + us + [h, 1.0 / self.mass, self._J, self._Ji])))
        return np.stack(np.broadcast_arrays(*s), axis=-1)

    def flow(self, t: float, x: NDArray[np.float64], u: RealArrayLike) -> NDArray[np.float64]:
        u = self._wrench(x, u)
        xi = x[..., 8:14]
        w8 = _pure8(xi[..., :3], xi[..., 3:])
        dx = 0.5 * mul(x[..., :8], w8)
        return np.concatenate([dx, self.acceleration(x, u)], axis=-1)

    def project(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.concatenate([normalize(x[..., :8]), x[..., 8:]], axis=-1)

    # ------------------------------------------------------------ a run of it
    def check_start(self, start: Mapping[str, Any], fail: FileFail, *, reference: bool) -> dict[str, Any]:
        """A pose (required) and ``initial_twist`` (6 numbers ``[w, v]``, body axes; default at rest)."""
        out = super().check_start(start, fail, reference=reference)
        out["initial_twist"] = start_vector(fail, "plant.initial_twist", start.get("initial_twist", [0.0] * 6), 6)
        return out

    def start_state(
        self, start: Mapping[str, Any], rng: np.random.Generator
    ) -> tuple[NDArray[np.float64], dict[str, Any]]:
        """``[initial_pose, initial_twist]`` (:meth:`initial_state`; a batch of poses broadcasts)."""
        return self.initial_state(start["initial_pose"], start.get("initial_twist")), {}

    def applied_twist(self, x: NDArray[np.float64], u: NDArray[np.float64]) -> NDArray[np.float64]:
        """The body's own twist at each sample (the state's; the wrench drives it)."""
        return np.asarray(x, dtype=np.float64)[..., 8:14]

    def run_series(self, solution: Solution, reference: Reference) -> dict[str, NDArray[Any]]:
        """``state`` (the Solution's ``x``) and ``wrench``, the input held over each interval ``(K, 6)``."""
        n = len(solution.t) - 1
        return {"state": np.asarray(solution.x), "wrench": np.asarray(solution.u)[:n]}

    def run_metrics(self, solution: Solution, series: Mapping[str, NDArray[Any]]) -> dict[str, Any]:
        """``force_effort`` ``sqrt(int |f|^2 dt)`` and ``torque_effort`` ``sqrt(int |tau|^2 dt)`` of the wrench."""
        u = np.asarray(series["wrench"])
        dt = np.diff(np.asarray(solution.t))[: len(u)]
        return {
            "force_effort": float(np.sqrt(np.sum(dt * np.sum(u[:, :3] ** 2, axis=-1)))),
            "torque_effort": float(np.sqrt(np.sum(dt * np.sum(u[:, 3:] ** 2, axis=-1)))),
        }

    # ------------------------------------------------------------ physics
    def kinetic_energy(self, x: RealArrayLike) -> NDArray[np.float64]:
        """``1/2 w^T J w + 1/2 m |v|^2`` ``(...)``."""
        xi = self.twist(x)
        w, v = xi[..., :3], xi[..., 3:]
        return 0.5 * np.einsum("...i,ij,...j->...", w, self.inertia_matrix, w) + 0.5 * self.mass * np.sum(v * v, -1)

    def angular_momentum(self, x: RealArrayLike) -> NDArray[np.float64]:
        """The body angular momentum ``J w`` ``(..., 3)`` (about the centre of mass, body axes)."""
        return self.twist(x)[..., :3] @ self.inertia_matrix.T
