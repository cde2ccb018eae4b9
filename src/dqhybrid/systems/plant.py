r"""Plants: what the controller drives, and the kinematic rigid body.

A :class:`Plant` has a state ``x (..., n_state)`` (components last; its
layout named by :attr:`Plant.state_names`), a pose ``pose(x) (..., 8)``, an
input of one kind (:data:`dqhybrid.control.OUTPUT_KINDS`: body twist,
pose rate, wrench, joint velocities, joint torques) and

* ``output(x, ref) (..., n_output)``: what a sensor would give the
  controller before any noise; its first 8 components are the pose error
  ``x_d^* pose(x)`` (:func:`~dqhybrid.systems.reference.pose_error`);
* ``step(x, u, T)``: the state after a period ``T`` with ``u`` held
  (zero-order hold), exact where the plant allows;
* ``flow(t, x, u)``: ``dx/dt`` for the continuous-time solver, and
  ``project(x)``, which puts an integrated state back on its manifold.

A plant also declares what it is to the files and figures of a run (``dqhybrid run``,
sweeps), so that they branch on no plant kind; every declaration has a default that
fits a body whose state is its pose, driven by a body twist:

* its scenario schema: :attr:`Plant.scenario_keys`, the keys of a scenario's
  ``[plant]`` table beyond its declared parameters (how a file gives its start),
  :meth:`Plant.check_start` (their checks) and :meth:`Plant.start_state` (the
  state they give); :attr:`Plant.pose_start` and :meth:`Plant.start_varies` (how
  a sweep draws the start of each trial);
* its saved series: :attr:`Plant.series` (names, units, meaning of the arrays it adds
  to ``trajectory.npz`` / ``.parquet``) and :meth:`Plant.run_series` (their values);
  :meth:`Plant.applied_twist`, the body twist it moved with (the run's ``twist``);
* the run metrics that apply to it: :attr:`Plant.lyapunov_monitor`,
  :attr:`Plant.null_metrics`, :meth:`Plant.run_metrics` (e.g. the effort of
  its own input) and :attr:`Plant.metric_units`;
* how it is drawn: :attr:`Plant.figures`, the figure families of a run.

:class:`RigidBodyKinematics` is the paper's plant: the state is the pose
``x``, the input a body twist ``w = [w_r, w_d]`` and ``x' = 1/2 x w``
(eq. ``DQ_kinematics``); its step ``x exp(1/2 w T)`` is exact. See
``docs/conventions.md``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from dqhybrid.algebra import _kernels as K
from dqhybrid.algebra import normalize
from dqhybrid.algebra._typing import RealArrayLike
from dqhybrid.algebra._validation import as_dq, check_unit_dq
from dqhybrid.params import Component, FileFail, Registry
from dqhybrid.systems import _kernels as _SK
from dqhybrid.systems.reference import Reference, ReferenceSample, pose_error

if TYPE_CHECKING:
    from dqhybrid.systems.solution import Solution

__all__ = [
    "Plant",
    "RigidBodyKinematics",
    "PLANTS",
    "rigid_body_step",
    "pure_from_vec6",
    "DQ_NAMES",
    "POSE_START_KEYS",
    "LYAPUNOV_MONITORS",
    "FIGURE_FAMILIES",
    "RunWarning",
    "start_vector",
]

#: Plants by their ``kind`` (the name in scenario files).
PLANTS = Registry("plant")

#: Names of the eight components of a dual quaternion ``eta + mu + e (eta' + mu')``.
DQ_NAMES = ("eta", "mu_x", "mu_y", "mu_z", "eta'", "mu'_x", "mu'_y", "mu'_z")


#: The ``[plant]`` keys with which a scenario file gives a pose: the pose, whether to project a rounded
#: one onto the unit dual quaternions, and the tolerance of the unit check (parsed by
#: :mod:`dqhybrid.experiments.scenario` for every plant that declares them).
POSE_START_KEYS = ("initial_pose", "project_initial_pose", "unit_tolerance")

#: :attr:`Plant.lyapunov_monitor`: ``"pose_error"`` is the paper's hybrid Lyapunov function of the
#: pose error and the controller memory (:func:`dqhybrid.analysis.lyapunov_monitor`, and the
#: controller's own ``lyapunov`` kernel in a summary).
LYAPUNOV_MONITORS = ("pose_error",)

#: :attr:`Plant.figures`: ``"pose"``, the pose-error panels (eta, mu, switching, translation);
#: ``"snapshots"``, an arm drawn at instants of its run (its series ``theta``, ``x_d``).
FIGURE_FAMILIES = ("pose", "snapshots")


class RunWarning(UserWarning):
    """Something about a run its user should know (the CLI prints it as one line).

    Defined with the plants, which may warn from :meth:`Plant.run_metrics`;
    :mod:`dqhybrid.experiments.run` re-exports it.
    """


def start_vector(fail: FileFail, key: str, value: object, size: int) -> tuple[float, ...]:
    """``value`` as ``size`` finite numbers, else ``fail(key, value, "a list of SIZE numbers")``.

    For a plant's :meth:`Plant.check_start` (``key`` as the file shows it, e.g. ``plant.initial_twist``).
    """
    if not isinstance(value, list) or len(value) != size:
        fail(key, value, f"a list of {size} numbers")
    out = []
    for i, v in enumerate(value):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            fail(f"{key}[{i}]", v, "a number")
        if not np.isfinite(v):
            fail(f"{key}[{i}]", v, "a finite number")
        out.append(float(v))
    return tuple(out)


def pure_from_vec6(v: RealArrayLike) -> NDArray[np.float64]:
    """The pure dual quaternion ``(..., 8)`` of a vec6 ``[a, b]`` ``(..., 6)`` (zeros as ``+0.0``)."""
    v = np.asarray(v, dtype=np.float64)
    out = np.zeros(v.shape[:-1] + (8,))
    out[..., 1:4] = v[..., :3]
    out[..., 5:8] = v[..., 3:]
    return out


def rigid_body_step(q: NDArray[np.float64], twist6: NDArray[np.float64], period: float) -> NDArray[np.float64]:
    """Exact rigid-body step ``q exp(1/2 w T)`` for a held body twist ``w`` (vec6 ``(..., 6)``).

    The product is followed by :func:`dqhybrid.algebra._kernels.dq_renormalize`
    (a Newton step of the projection, ``O(e^2)`` for a round-off deviation
    ``e``) so that the unit constraints do not drift over millions of steps.
    """
    h = 0.5 * period
    e = K.dq_exp_pure(*(h * twist6[..., i] for i in range(6)))
    out = K.dq_renormalize(*K.dqmul(*(q[..., i] for i in range(8)), *e))
    return np.stack(np.broadcast_arrays(*out), axis=-1)


class Plant(Component, ABC):
    """A plant (the protocol every plant follows; see the module docstring).

    Subclasses are frozen dataclasses with declared parameters
    (:mod:`dqhybrid.params`), registered in :data:`PLANTS`. A plant that can
    run in the compiled backend names its per-element kernels in
    :attr:`kernels`: ``{"output": fn(x, r, prm, e), "step": fn(x, u, T, prm, x_next)}``
    (see :mod:`dqhybrid.systems.compiled`).
    """

    kind: ClassVar[str]
    #: The input kind the plant takes (a controller's ``output_kind`` must match).
    input_kind: ClassVar[str]
    #: Components of the input.
    n_input: ClassVar[int]
    #: Components of :meth:`output` (the first 8 are the pose error).
    n_output: ClassVar[int] = 8
    #: Per-element kernels for the compiled backend, or None.
    kernels: ClassVar[dict[str, Callable[..., Any]] | None] = None
    #: A one-word description of the state (``"pose"``, ``"pose_twist"``, ``"joints"``), for readers and
    #: tests; nothing in the library branches on it: the declarations below say what a run needs.
    state_kind: ClassVar[str] = "pose"

    # ---------------------------------------------------------------- what the plant declares
    #: Keys of a scenario's ``[plant]`` table beyond the declared parameters: how a file gives the start.
    #: The pose keys (:data:`POSE_START_KEYS`, and ``desired_pose``) are parsed by the scenario parser;
    #: every other key's value reaches :meth:`check_start` as written.
    scenario_keys: ClassVar[tuple[str, ...]] = POSE_START_KEYS
    #: Whether the start is a pose (``initial_pose``) with the other start keys fixed, so that a sweep
    #: may draw the pose of each trial (its ``base.initial``); False: the start comes from the
    #: ``[plant]`` table alone (an arm's joints).
    pose_start: ClassVar[bool] = True
    #: The arrays the plant adds to a run's files (``trajectory.npz`` / ``.parquet`` extras), by key:
    #: ``{"names": [...]`` or ``"prefix": "tau"`` (``tau1, tau2, ...``), ``"units": [...]`` or
    #: ``"unit": "N·m"``, ``"doc": "..."}``; :meth:`run_series` gives their values.
    series: ClassVar[Mapping[str, Mapping[str, Any]]] = {}
    #: The Lyapunov monitor that applies to the plant's runs (one of :data:`LYAPUNOV_MONITORS`), whose
    #: count ``metrics.json`` reports as ``lyapunov_flow_increases``; None: no such metric.
    lyapunov_monitor: ClassVar[str | None] = None
    #: The units of the metrics :meth:`run_metrics` adds that ``dqhybrid.experiments.run.METRIC_UNITS``
    #: does not know (``metrics.json``'s ``units``), by name.
    metric_units: ClassVar[Mapping[str, str | None]] = {}
    #: Metrics that do not apply to the plant but that its ``metrics.json`` carries as null.
    null_metrics: ClassVar[tuple[str, ...]] = ()
    #: The figure families that draw its runs (:data:`FIGURE_FAMILIES`).
    figures: ClassVar[tuple[str, ...]] = ("pose",)

    @property
    @abstractmethod
    def n_state(self) -> int:
        """Components of the state."""

    @property
    @abstractmethod
    def state_names(self) -> tuple[str, ...]:
        """Names of the state's components (for tables)."""

    @property
    def output_names(self) -> tuple[str, ...]:
        """Names of :meth:`output`'s components (for tables and results files).

        Default: the pose error's :data:`DQ_NAMES`, then for a 14-component output the twist
        error's ``w_x, w_y, w_z, v_x, v_y, v_z``; generic ``e0, e1, ...`` for any other size.
        """
        if self.n_output == 8:
            return DQ_NAMES
        if self.n_output == 14:
            return DQ_NAMES + ("w_x", "w_y", "w_z", "v_x", "v_y", "v_z")
        return tuple(f"e{i}" for i in range(self.n_output))

    @abstractmethod
    def check_state(self, x0: RealArrayLike, name: str = "x0") -> NDArray[np.float64]:
        """``x0 (..., n_state)`` as float64 if it is a valid state, else ``ValueError``."""

    @abstractmethod
    def pose(self, x: RealArrayLike) -> NDArray[np.float64]:
        """The pose ``(..., 8)`` of state ``x``."""

    def output(self, x: RealArrayLike, ref: ReferenceSample) -> NDArray[np.float64]:
        """``(..., n_output)``: the pose error ``x_d^* pose(x)`` (and, for richer plants, more)."""
        pose = self.pose(x)
        return np.asarray(pose, dtype=np.float64) if ref.is_identity else pose_error(ref.x_d, pose)

    @abstractmethod
    def step(self, x: RealArrayLike, u: RealArrayLike, period: float) -> NDArray[np.float64]:
        """The state after ``period`` with input ``u`` held (zero-order hold)."""

    @abstractmethod
    def flow(self, t: float, x: NDArray[np.float64], u: RealArrayLike) -> NDArray[np.float64]:
        """``dx/dt`` at ``(t, x)`` under input ``u``."""

    def project(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """``x`` put back on the state manifold (after an integrator step). Default: unchanged."""
        return x

    def check_period(self, period: float) -> None:
        """``ValueError`` if the plant cannot be sampled at ``period`` (e.g. an inner loop too stiff
        for it); :func:`~dqhybrid.systems.simulate` asks before it runs. Default: any period."""

    def with_input(self, kind: str) -> Plant:
        """This plant driven by inputs of ``kind`` (itself if it takes them), else ``ValueError``."""
        if kind == self.input_kind:
            return self
        raise ValueError(f"the {self.kind} plant takes {self.input_kind} inputs, not {kind}")

    # ---------------------------------------------------------------- a scenario's start
    def check_start(self, start: Mapping[str, Any], fail: FileFail, *, reference: bool) -> dict[str, Any]:
        """The start keys of a scenario's ``[plant]`` table, checked: ``{key: value}``.

        ``start`` holds the :attr:`scenario_keys` the file gives, the pose keys already parsed
        (``initial_pose`` a tuple of 8 unit-checked numbers); ``reference`` says whether the file has
        a ``[reference]`` table. A mistake calls ``fail("plant.KEY", value, expected)``.
        Default: ``initial_pose`` is required.
        """
        if "initial_pose" not in start:
            fail("plant.initial_pose", None, "8 numbers (missing)")
        return dict(start)

    def start_state(
        self, start: Mapping[str, Any], rng: np.random.Generator
    ) -> tuple[NDArray[np.float64], dict[str, Any]]:
        """The initial state of the checked start keys (:meth:`check_start`), and facts about how it was found.

        ``start["initial_pose"]`` may be one pose ``(8,)`` or a batch ``(B, 8)`` (a sweep's draws) where
        :attr:`pose_start`; ``rng`` is the run's setup stream (apart from the noise), for a start drawn
        at random. ``ValueError`` for a start the plant refuses. Default: the state is the pose.
        """
        return self.check_state(np.array(start["initial_pose"], dtype=np.float64), "plant.initial_pose"), {}

    def start_varies(self, start: Mapping[str, Any]) -> bool:
        """Whether :meth:`start_state` draws from ``rng`` (each trial of a sweep then starts apart). Default: no."""
        return False

    # ---------------------------------------------------------------- a run's series and metrics
    def applied_twist(self, x: NDArray[np.float64], u: NDArray[np.float64]) -> NDArray[np.float64]:
        """The body twist ``[w, v] (K, 6)`` the plant moved with over each held sample.

        ``x (K, n_state)`` the states at the samples' starts, ``u (K, n_input)`` the inputs held.
        A run's ``twist`` series and its ``effort`` and ``rotation_travelled`` come from it. Default:
        the input if it is a body twist, else NaN (unknown: override it).
        """
        if self.input_kind == "body_twist":
            return np.asarray(u, dtype=np.float64)
        return np.full((len(x), 6), np.nan)

    def run_series(self, solution: Solution, reference: Reference) -> dict[str, NDArray[Any]]:
        """The arrays the plant adds to a run (keys of :attr:`series`, or one of the Solution's own
        arrays under another name: ``state``, ``u``), from its :class:`~dqhybrid.systems.Solution`
        with samples (sampled or continuous; ``u`` has a row per sample or per instant). Default: none."""
        return {}

    def run_metrics(self, solution: Solution, series: Mapping[str, NDArray[Any]]) -> dict[str, Any]:
        """The metrics that apply to this plant beyond the pose error's (``metrics.json``), from a run with
        samples and its :meth:`run_series`; it may warn (a :class:`RunWarning`). Default: none."""
        return {}


@PLANTS.register
@dataclass(frozen=True)
class RigidBodyKinematics(Plant):
    r"""The kinematic rigid body of the paper: state = pose ``x``, input = body twist, ``x' = 1/2 x w``.

    With the default reference (the identity) the state *is* the pose error.
    ``step`` is the exact Lie-group step :func:`rigid_body_step`; ``project``
    is :func:`dqhybrid.algebra.normalize`.

    Examples
    --------
    >>> import numpy as np
    >>> body = RigidBodyKinematics()
    >>> x = body.step(np.eye(8)[0], np.array([0.0, 0.0, np.pi, 0.0, 0.0, 0.0]), 1.0)
    >>> x.round(12) + 0.0  # a half turn about z
    array([0., 0., 0., 1., 0., 0., 0., 0.])
    """

    kind: ClassVar[str] = "rigid_body"
    input_kind: ClassVar[str] = "body_twist"
    n_input: ClassVar[int] = 6
    kernels: ClassVar[dict] = {"output": _SK.rigid_body_output_kernel, "step": _SK.rigid_body_step_kernel}
    #: the paper's plant: its hybrid Lyapunov function is that of the pose error (the state here)
    lyapunov_monitor: ClassVar[str | None] = "pose_error"

    @property
    def n_state(self) -> int:
        return 8

    @property
    def state_names(self) -> tuple[str, ...]:
        return DQ_NAMES

    def check_state(self, x0: RealArrayLike, name: str = "x0") -> NDArray[np.float64]:
        x0 = as_dq(x0, name)
        check_unit_dq(x0, name)
        return x0

    def pose(self, x: RealArrayLike) -> NDArray[np.float64]:
        return np.asarray(x, dtype=np.float64)

    def step(self, x: RealArrayLike, u: RealArrayLike, period: float) -> NDArray[np.float64]:
        return rigid_body_step(np.asarray(x, dtype=np.float64), np.asarray(u, dtype=np.float64), period)

    def flow(self, t: float, x: NDArray[np.float64], u: RealArrayLike) -> NDArray[np.float64]:
        # x' = 1/2 x w, with the unvalidated kernel: this runs at every stage of every ODE step
        u = np.asarray(u, dtype=np.float64)
        if x.ndim == 1:  # one state (the continuous-time solver): scalars, no broadcasting
            out = np.array(
                K.dqmul(x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], 0.0, u[0], u[1], u[2], 0.0, u[3], u[4], u[5])
            )
        else:
            w = pure_from_vec6(u)
            out = np.stack(
                np.broadcast_arrays(*K.dqmul(*(x[..., i] for i in range(8)), *(w[..., i] for i in range(8)))), axis=-1
            )
        out *= 0.5
        return out

    def project(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        return normalize(x)
