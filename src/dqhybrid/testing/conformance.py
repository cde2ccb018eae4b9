"""The conformance checks: one per protocol, for any component, shipped or a plugin's.

:func:`check_plant`, :func:`check_controller`, :func:`check_measurement` and
:func:`check_reference` each take one component and assert that its paths agree: its compiled
per-element kernels equal its numpy methods to round-off on random valid inputs (and under a
*moving* reference), a plant's step is its flow over one period, a controller's numpy and
compiled (or hosted) closed loops are the same run. A disagreement raises ``AssertionError``
naming the component, the path and the largest difference. Each returns the checks it could
not run, with the reason (``"compiled kernels: none (numpy only)"``). The suites of ``tests/``
run them over every registered component, and ``tests/test_conformance_planted.py`` shows that
each fails on a component with a one-character bug in a kernel. :func:`random_states` and
:func:`example_component` give the valid states and the minimal instances the checks use.

The checks compile the kernels as the compiled backend does
(:func:`dqhybrid.systems.compiled.generic.compile_kernel`) and call them one element at a time
with the kernel ABI of ``docs/architecture.md``; they import ``dqhybrid.systems`` when called.
See ``docs/conventions.md`` (array layouts, the pose error ``x_d^* x``).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dqhybrid.algebra import IDENTITY, from_rotation_translation, from_vec6, is_unit, mul, normalize
from dqhybrid.algebra._typing import RealArrayLike
from dqhybrid.params import REQUIRED, kernel_parameters, schema
from dqhybrid.testing.dualquat import random_unit_dual_quaternions

__all__ = [
    "random_states",
    "example_component",
    "check_plant",
    "check_controller",
    "check_measurement",
    "check_reference",
    "SUMMARY_FIELDS",
]


# --------------------------------------------------------------------------- building blocks


def _rng(rng: np.random.Generator | None, component: Any) -> np.random.Generator:
    """``rng``, or a Generator seeded by the component's class name (the same draws on every run)."""
    if rng is None:
        return np.random.default_rng([ord(c) for c in type(component).__name__])
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"Expected rng to be a numpy.random.Generator or None, got {type(rng).__name__}")
    return rng


def _name(component: Any) -> str:
    return f"{type(component).__name__} ({getattr(component, 'kind', '?')!r})"


def example_component(cls: type) -> Any:
    """An instance of a component class built from its declaration (:mod:`dqhybrid.params`).

    Parameters with a default keep it; each required one gets a value inside its declared range
    (a real at 30 % of its interval, or ``lo + 0.6`` without an upper bound), the first of its
    choices, ``False``, a diagonal matrix ``diag(1 .. 1.5)``, a vector ``0.1 .. 0.6``, the times
    ``(-1, 1, 2.5, 10)``, four unit dual quaternions for a list of poses, or the example of the
    first registered component of its sort for a wrapped component (a block's).

    Raises
    ------
    ValueError
        If a required parameter is of a kind this cannot build (name and kind given): build the
        instance yourself and pass it to the check.

    Examples
    --------
    >>> from dqhybrid.control import HybridHysteresis
    >>> example_component(HybridHysteresis)
    HybridHysteresis(k1=0.6, k2=0.6, delta=0.3, h0=None)
    """
    kw: dict[str, Any] = {}
    for p in schema(cls):
        if p.default is not REQUIRED:
            continue
        if p.kind in ("real", "int"):
            lo = p.gt if p.gt is not None else p.ge if p.ge is not None else 0.0
            hi = p.lt if p.lt is not None else p.le if p.le is not None else lo + 2.0
            v = lo + 0.3 * (hi - lo)
            kw[p.name] = int(round(v)) if p.kind == "int" else v
        elif p.kind == "choice":
            kw[p.name] = next(iter(p.choices or ()))
        elif p.kind == "bool":
            kw[p.name] = False
        elif p.kind == "matrix":  # an inertia-like matrix: symmetric positive definite
            kw[p.name] = np.diag(np.linspace(1.0, 1.5, int(p.size or 3)))
        elif p.kind == "vector":
            kw[p.name] = tuple(np.linspace(0.1, 0.6, int(p.size or 1)))
        elif p.kind == "list":  # times
            kw[p.name] = (-1.0, 1.0, 2.5, 10.0)
        elif p.kind == "rows" and p.size == 8:  # unit dual quaternions, one per time
            kw[p.name] = tuple(tuple(normalize(np.arange(8.0) + k)) for k in range(4))
        elif p.kind == "component" and p.choices:  # a block (dqhybrid.systems.blocks): around the first registered
            kw[p.name] = example_component(p.choices[next(iter(p.choices))])
        else:
            raise ValueError(
                f"cannot build an example of {cls.__name__}: its required parameter {p.name!r} is of kind "
                f"{p.kind!r}; expected real, int, choice, bool, matrix, vector, list or rows of 8 "
                "(build the instance yourself)"
            )
    return cls(**kw)


def random_states(plant: Any, rng: np.random.Generator, shape: int | tuple[int, ...] = ()) -> NDArray[np.float64]:
    """Random valid states ``shape + (n_state,)`` of ``plant``, checked by its ``check_state``.

    By the plant's ``state_kind``: ``"pose"`` a random unit dual quaternion; ``"pose_twist"`` a
    pose, then ``n_state - 8`` components uniform in ``[-1, 1]``; ``"joints"`` joints inside the
    position limits (the plant's ``lower_joint_limits`` / ``upper_joint_limits``, else its
    ``model``'s; at most 1 rad either side of the middle), then uniform velocities in ``[-1, 1]``.

    Raises
    ------
    ValueError
        For another ``state_kind``: pass your own states to the check (``states=``).
    """
    shape = (shape,) if isinstance(shape, (int, np.integer)) else tuple(shape)
    n = plant.n_state
    kind = getattr(plant, "state_kind", "pose")
    if kind == "pose":
        x = random_unit_dual_quaternions(rng, shape)
    elif kind == "pose_twist":
        x = np.concatenate([random_unit_dual_quaternions(rng, shape), rng.uniform(-1.0, 1.0, shape + (n - 8,))], -1)
    elif kind == "joints":
        x = rng.uniform(-1.0, 1.0, shape + (n,))
        owner = plant if hasattr(plant, "lower_joint_limits") else getattr(plant, "model", None)
        lo, hi = (getattr(owner, f"{s}_joint_limits", None) for s in ("lower", "upper"))
        if lo is not None and hi is not None:  # the joints (the first k) inside the limits
            lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
            k = lo.size
            with np.errstate(invalid="ignore"):  # a joint without limits: inf - inf
                finite = np.isfinite(lo) & np.isfinite(hi)
                mid = np.where(finite, 0.5 * (lo + hi), 0.0)
                half = np.where(finite, np.minimum(0.4 * (hi - lo), 1.0), 1.0)
            x[..., :k] = mid + half * x[..., :k]
    else:
        raise ValueError(
            f"cannot draw random states of {_name(plant)}: state_kind {kind!r}; expected 'pose', 'pose_twist' "
            "or 'joints' (pass states= to the check)"
        )
    return np.asarray(plant.check_state(x), dtype=np.float64)


def _compiled(component: Any, what: str, role: str) -> Any:
    """The component's compiled ``role`` kernel as the compiled backend compiles it, or None."""
    from dqhybrid.systems.compiled.generic import chain_kernel, compile_kernel

    table = getattr(component, "kernels", None) or {}
    if what == "measurement" and "stages" in table:  # a chain of models (dqhybrid.control.Sensors)
        return chain_kernel(tuple(table["stages"]), tuple(component.stage_sizes()))
    fn = table.get(role)
    return None if fn is None else compile_kernel(fn, what, role)


def _close(actual: Any, desired: Any, atol: float, what: str) -> None:
    """``assert_allclose`` with the largest difference and ``what`` in the message."""
    a, d = np.asarray(actual, dtype=np.float64), np.asarray(desired, dtype=np.float64)
    if a.shape != d.shape:
        raise AssertionError(f"{what}: shapes differ, {a.shape} and {d.shape}")
    with np.errstate(invalid="ignore"):
        diff = np.abs(a - d)
    same_nan = np.isnan(a) & np.isnan(d)
    bad = ~same_nan & ~(diff <= atol)
    if np.any(bad):
        worst = float(np.nanmax(np.where(same_nan, 0.0, diff))) if np.any(~np.isnan(diff)) else float("nan")
        raise AssertionError(
            f"{what}: {int(bad.sum())} of {a.size} values differ by more than {atol:g} (largest {worst:.3g})"
        )


def _reference_samples(rng: np.random.Generator, n: int) -> list[Any]:
    """The identity and ``n`` random moving reference samples (unit ``x_d``, Gaussian twist and rate)."""
    from dqhybrid.systems import ConstantPose, ReferenceSample

    out = [ConstantPose().sample(0.0)]
    for _ in range(n):
        out.append(
            ReferenceSample(
                random_unit_dual_quaternions(rng, (), translation_scale=0.5),
                0.5 * rng.standard_normal(6),
                0.5 * rng.standard_normal(6),
            )
        )
    return out


# --------------------------------------------------------------------------- plants


def check_plant(
    plant: Any,
    *,
    rng: np.random.Generator | None = None,
    states: RealArrayLike | None = None,
    inputs: RealArrayLike | None = None,
    period: float = 1e-3,
    atol: float = 1e-12,
    flow_atol: float = 1e-9,
) -> list[str]:
    r"""Check a plant: its compiled (or hosted) ``output`` and ``step`` equal the numpy ones, and its step is its flow.

    * names: one distinct name per state and output component;
    * ``output(x, ref)`` on each of ``states``, at the identity and at random moving reference
      samples: ``(n, n_output)``, its first 8 components the pose error ``x_d^* pose(x)``; the
      compiled ``output`` kernel (or, for a plant an engine steps, ``hosted()["output"]``) equal
      element by element within ``atol``;
    * ``step(x, u, period)``: batched rows equal single calls, and the compiled ``step`` kernel (or
      ``hosted()["step"]``) equal within ``atol``;
    * the flow: ``step`` against scipy's ``solve_ivp`` (DOP853, ``rtol = 1e-12``) of ``flow`` over
      ``period`` with ``u`` held, on two states: equal within ``flow_atol (1 + |x|)`` (an exact or
      high-order step), else the difference over ``period / 2`` at most 0.35 of that over
      ``period`` (a step that is the flow to first order, such as a joint-rate hold, whose local
      error is ``O(T^2)``; a wrong step is ``O(T)`` or worse).

    Parameters
    ----------
    plant : Plant
        The plant, with its input kind chosen (``plant.with_input(kind)``).
    rng : numpy.random.Generator, optional
        The draws (default: seeded by the plant's class name).
    states, inputs : array_like, optional
        ``(n, n_state)`` valid states and ``(n, n_input)`` inputs; default :func:`random_states`
        (5) and ``0.3 N(0, 1)``.
    period : float
        The step's period ``T`` (s); a plant with an inner time step (MuJoCo) is checked best at
        a period of one inner step.

    Returns
    -------
    list of str
        What could not be checked, and why (empty: everything ran).

    Raises
    ------
    AssertionError
        Where two paths disagree (the message names the plant, the path and the largest difference).
    """
    from scipy.integrate import solve_ivp

    from dqhybrid.systems.reference import pose_error

    rng = _rng(rng, plant)
    name = _name(plant)
    skipped: list[str] = []
    n_x, n_e = plant.n_state, plant.n_output
    for names, size, what in ((plant.state_names, n_x, "state_names"), (plant.output_names, n_e, "output_names")):
        if not (len(names) == len(set(names)) == size):
            raise AssertionError(f"{name}: {what} must be {size} distinct names, got {tuple(names)}")
    x = random_states(plant, rng, (5,)) if states is None else np.asarray(plant.check_state(states), np.float64)
    x = np.ascontiguousarray(x.reshape(-1, n_x))
    u = 0.3 * rng.standard_normal((x.shape[0], plant.n_input)) if inputs is None else np.asarray(inputs, np.float64)
    u = np.array(np.broadcast_to(u, (x.shape[0], plant.n_input)), dtype=np.float64)  # writable, C order
    prm = np.ascontiguousarray(kernel_parameters(plant))
    k_out, k_step = _compiled(plant, "plant", "output"), _compiled(plant, "plant", "step")
    hosted = plant.hosted() if k_out is None and callable(getattr(plant, "hosted", None)) else None
    if k_out is None and k_step is None and hosted is None:
        skipped.append("compiled kernels: none (numpy only)")
    elif hosted is not None:
        skipped.append("compiled kernels: none (engine-stepped: the hosted functions are checked instead)")

    def one_output(xi: NDArray[np.float64], r: NDArray[np.float64], out: NDArray[np.float64]) -> None:
        if k_out is not None:
            k_out(xi, r, prm, out)
        elif hosted is not None:
            hosted["output"](xi, r, out)

    def one_step(xi: NDArray[np.float64], ui: NDArray[np.float64], out: NDArray[np.float64]) -> None:
        if k_step is not None:
            k_step(xi, ui, period, prm, out)
        elif hosted is not None:
            hosted["step"](xi, ui, period, out)

    kernels_run = k_out is not None or hosted is not None
    path = "compiled" if hosted is None else "hosted"
    for j, ref in enumerate(_reference_samples(rng, 2)):
        where = "the identity reference" if j == 0 else f"moving reference sample {j}"
        e = np.asarray(plant.output(x, ref), dtype=np.float64)
        if e.shape != (x.shape[0], n_e):
            raise AssertionError(
                f"{name}: output of {x.shape} states has shape {e.shape}, expected {(x.shape[0], n_e)}"
            )
        _close(e[:, :8], pose_error(ref.x_d, plant.pose(x)), 1e-13, f"{name}: output[:8] vs the pose error at {where}")
        if kernels_run:
            r = np.ascontiguousarray(ref.as_vector(), dtype=np.float64)
            got = np.empty_like(e)
            for i in range(x.shape[0]):
                one_output(x[i], r, got[i])
            _close(got, e, atol, f"{name}: {path} output vs numpy output at {where}")
    xn = np.asarray(plant.step(x, u, period), dtype=np.float64)
    if xn.shape != x.shape:
        raise AssertionError(f"{name}: step of {x.shape} states has shape {xn.shape}")
    singles = np.stack([np.asarray(plant.step(x[i], u[i], period)) for i in range(x.shape[0])])
    _close(singles, xn, atol, f"{name}: numpy step, one state at a time vs batched")
    if k_step is not None or hosted is not None:
        got = np.empty_like(xn)
        for i in range(x.shape[0]):
            one_step(x[i], u[i], got[i])
        _close(got, xn, atol, f"{name}: {path} step vs numpy step (period {period:g})")

    def flow_gap(xi: NDArray[np.float64], ui: NDArray[np.float64], T: float) -> float:
        sol = solve_ivp(lambda t, s: plant.flow(t, s, ui), (0.0, T), xi, method="DOP853", rtol=1e-12, atol=1e-14)
        if not sol.success:
            raise AssertionError(f"{name}: solve_ivp of the flow failed: {sol.message}")
        return float(np.max(np.abs(np.asarray(plant.step(xi, ui, T)) - sol.y[:, -1])))

    for i in range(min(2, x.shape[0])):
        gap = flow_gap(x[i], u[i], period)
        if gap <= flow_atol * (1.0 + float(np.max(np.abs(x[i])))):
            continue
        half = flow_gap(x[i], u[i], 0.5 * period)
        if not half <= 0.35 * gap:
            raise AssertionError(
                f"{name}: step is not its flow: |step - solve_ivp(flow)| = {gap:.3g} over {period:g} s and "
                f"{half:.3g} over {0.5 * period:g} s (expected <= {flow_atol:g} or a ratio <= 0.35, first order)"
            )
    return skipped


# --------------------------------------------------------------------------- controllers


#: The fields of :class:`~dqhybrid.systems.Summary` :func:`check_controller` compares by default.
SUMMARY_FIELDS = (
    "n_switches",
    "first_switch_time",
    "last_switch_time",
    "final_x",
    "final_memory",
    "convergence_time",
    "effort",
    "rotation_travelled",
    "v_increases",
)


def _closed_loop_references(horizon: float) -> list[Any]:
    """The identity, a screw motion and waypoints covering ``[0, horizon]``."""
    from dqhybrid.systems import ConstantPose, ScrewMotion, Waypoints

    def pose(q: list[float], p: list[float]) -> tuple[float, ...]:
        return tuple(float(v) for v in from_rotation_translation(np.array(q) / np.linalg.norm(q), p))

    p1, p2 = pose([0.9, 0.3, -0.2, 0.25], [0.2, -0.1, 0.3]), pose([0.7, -0.4, 0.5, 0.3], [0.4, 0.2, 0.1])
    return [
        ConstantPose(),
        ScrewMotion(twist=(0.4, -0.3, 0.8, 0.3, 0.2, -0.4)),
        Waypoints(times=(0.0, 0.45 * horizon, 1.2 * horizon), poses=(tuple(float(v) for v in IDENTITY), p1, p2)),
    ]


def check_controller(
    controller: Any,
    plant: Any,
    *,
    rng: np.random.Generator | None = None,
    references: Sequence[Any] | None = None,
    measurements: Sequence[Any] | None = None,
    x0: RealArrayLike | None = None,
    horizon: float = 0.2,
    period: float = 0.01,
    seed: int = 11,
    atol: float = 1e-12,
    loop_atol: float = 1e-12,
    summary_fields: Sequence[str] | None = None,
) -> list[str]:
    r"""Check a controller: its compiled kernels equal its numpy methods, element by element and in a closed loop.

    * element by element, on outputs ``y`` of ``plant`` at random states and random *moving*
      reference samples (nonzero twist and twist rate): the ``init`` kernel against
      ``initial_memory``, ``update`` against ``update`` (from that memory and from its negative),
      ``output`` against ``output``, within ``atol`` (a kernel that drops the reference's
      feed-forward fails here);
    * in a closed loop with ``plant``: ``simulate(..., backend="numpy")`` against
      ``backend="compiled"`` (``"hosted"`` for an engine-stepped plant), same seed, under each of
      ``references`` (default: the identity, a :class:`~dqhybrid.systems.ScrewMotion` and
      :class:`~dqhybrid.systems.Waypoints`) and each of
      ``measurements`` (default: none and :class:`~dqhybrid.control.EtaGaussian` ``0.2``): the
      saved ``x``, ``error``, ``y``, ``u`` and ``memory`` within ``loop_atol``, and the summaries'
      ``summary_fields`` (default :data:`SUMMARY_FIELDS`: switches, times, effort, Lyapunov
      increases, ...) as well.

    Parameters
    ----------
    controller : Controller
    plant : Plant
        A plant that takes (``with_input``) the controller's output kind, with compiled kernels
        (the closed loop runs ``backend="compiled"``) or ``hosted()`` functions (``"hosted"``).
    x0 : array_like, optional
        ``(n, n_state)`` initial states (default: 3 of :func:`random_states`).
    horizon, period : float
        The closed loop's length and sample period (s).

    Returns
    -------
    list of str
        What could not be checked, and why (empty: everything ran).
    """
    from dqhybrid.control import EtaGaussian, NoNoise
    from dqhybrid.systems import MissingFeedforwardWarning, simulate

    rng = _rng(rng, controller)
    name = _name(controller)
    plant = plant.with_input(controller.output_kind)
    skipped: list[str] = []
    kernels = {role: _compiled(controller, "controller", role) for role in ("init", "update", "output")}
    if not any(k is not None for k in kernels.values()):
        return ["compiled kernels: none (numpy only)"]
    missing = [role for role, k in kernels.items() if k is None]
    if missing:
        raise AssertionError(f"{name}: kernels {missing} missing; a compiled controller needs init, update and output")
    prm = np.ascontiguousarray(kernel_parameters(controller))
    n_m, n_u = controller.n_memory, controller.n_output
    x = random_states(plant, rng, (4,))
    for j, ref in enumerate(_reference_samples(rng, 3)):
        r = np.ascontiguousarray(ref.as_vector(), dtype=np.float64)
        t = float(rng.uniform(0.0, 2.0))
        for i in range(x.shape[0]):
            y = np.ascontiguousarray(plant.output(x[i], ref), dtype=np.float64)
            where = f"at t = {t:.3g}, y = plant output of state {i}, " + (
                "the identity reference" if j == 0 else f"moving reference sample {j}"
            )
            m0 = np.asarray(controller.initial_memory(t, y, ref), dtype=np.float64).reshape(n_m)
            got = np.empty(n_m)
            kernels["init"](t, y, r, prm, got)
            _close(got, m0, atol, f"{name}: compiled init vs numpy initial_memory {where}")
            for m in (m0, np.ascontiguousarray(-m0)):
                mn = np.asarray(controller.update(t, y, m, ref), dtype=np.float64).reshape(n_m)
                kernels["update"](t, y, m, r, prm, got)
                _close(got, mn, atol, f"{name}: compiled update vs numpy update from m = {m} {where}")
                out = np.asarray(controller.output(t, y, m, ref), dtype=np.float64).reshape(n_u)
                u = np.empty(n_u)
                kernels["output"](t, y, m, r, prm, u)
                _close(u, out, atol, f"{name}: compiled output vs numpy output at m = {m} {where}")
    backend = "compiled" if plant.kernels else "hosted" if callable(getattr(plant, "hosted", None)) else None
    if backend is None:
        return skipped + [f"closed loop: the plant {type(plant).__name__} has no compiled kernels"]
    x0 = random_states(plant, rng, (3,)) if x0 is None else x0
    refs = _closed_loop_references(horizon) if references is None else references
    meas = [NoNoise(), EtaGaussian(0.2)] if measurements is None else measurements
    for ref in refs:
        for model in meas:
            run: dict[str, Any] = dict(period=period, measurement=model, reference=ref, seed=seed)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", MissingFeedforwardWarning)
                a = simulate(plant, controller, x0, horizon, backend="numpy", **run)
                b = simulate(plant, controller, x0, horizon, backend=backend, **run)
            where = f"{name} on {type(plant).__name__} under {type(ref).__name__} with {type(model).__name__}"
            for field in ("x", "error", "y", "u", "memory"):
                _close(getattr(b, field), getattr(a, field), loop_atol, f"{where}: {backend} vs numpy Solution.{field}")
            for field in SUMMARY_FIELDS if summary_fields is None else summary_fields:
                va, vb = getattr(a.summary, field), getattr(b.summary, field)
                if va is None or vb is None:
                    if not (va is None and vb is None):
                        raise AssertionError(f"{where}: summary.{field} is {va} (numpy) and {vb} (compiled)")
                    continue
                _close(vb, va, loop_atol, f"{where}: {backend} vs numpy summary.{field}")
    return skipped


# --------------------------------------------------------------------------- measurement models


def check_measurement(
    model: Any,
    *,
    rng: np.random.Generator | None = None,
    n: int = 5,
    steps: int = 3,
    dt: float = 0.01,
    atol: float = 1e-12,
) -> list[str]:
    r"""Check a measurement model: its compiled ``measure`` kernel equals its numpy ``measure`` on the same normals.

    ``steps`` samples in a row of ``n`` true outputs (random unit pose errors, then a twist error
    for a model with ``min_output > 8``; a pose model also on a 14-component output, whose last
    6 it passes through), each with fresh standard normals ``z (n, n_normals)``: the numpy
    ``measure(t, e, z, state, dt)`` on the batch against the kernel ``measure(t, e, z, s, prm, dt,
    y)`` on each element, the measurement ``y`` and the model's state (carried from sample to
    sample by both) within ``atol``.

    Returns
    -------
    list of str
        What could not be checked, and why (empty: everything ran).
    """
    rng = _rng(rng, model)
    name = _name(model)
    kernel = _compiled(model, "measurement", "measure")
    if kernel is None:
        return ["compiled kernels: none (numpy only)"]
    prm = np.ascontiguousarray(kernel_parameters(model))
    n_z, n_s = model.n_normals, model.n_state
    widths = [max(8, model.min_output)] + ([14] if model.min_output <= 8 else [])
    for width in widths:
        s_np = model.initial_state((n,))
        s_k = np.array(s_np, dtype=np.float64).reshape(n, n_s)
        for k in range(steps):
            t = k * dt
            e = random_unit_dual_quaternions(rng, (n,), translation_scale=0.5)
            if width > 8:
                e = np.concatenate([e, rng.uniform(-1.0, 1.0, (n, width - 8))], axis=-1)
            z = rng.standard_normal((n, n_z)) if n_z else None
            y, s_new = model.measure(t, e, z, s_np, dt)
            y = np.asarray(y, dtype=np.float64)
            got = np.empty((n, width))
            zk = np.zeros((n, n_z)) if z is None else np.ascontiguousarray(z)
            for i in range(n):
                kernel(t, np.ascontiguousarray(e[i]), zk[i], s_k[i], prm, dt, got[i])
            where = f"{name}: compiled measure vs numpy measure, sample {k}, output width {width}"
            _close(got, y, atol, where)
            if n_s:
                _close(s_k, np.asarray(s_new).reshape(n, n_s), atol, where + " (its state)")
            s_np = s_new
    return []


# --------------------------------------------------------------------------- references


def check_reference(
    reference: Any,
    *,
    times: RealArrayLike | None = None,
    atol: float = 1e-12,
    fd_step: float = 1e-6,
) -> list[str]:
    r"""Check a reference: its compiled ``sample`` kernel equals its numpy ``sample``, and it is self-consistent.

    At ``times`` (default: the ends of its span, its breakpoints and points between, or a few
    times from 0 for an unbounded span): ``sample(t)`` has shapes ``(8,), (6,), (6,)`` and a unit
    ``x_d``; an array of times gives the scalar samples row for row; the compiled kernel's
    ``[x_d, xi_d, dxi_d]`` equals ``sample(t).as_vector()`` within ``atol``; and, by central
    differences of step ``fd_step`` away from the ends and breakpoints,
    ``x_d' = 1/2 x_d xi_d`` (``1e-7``) and ``xi_d' = dxi_d`` (``1e-5``).

    Returns
    -------
    list of str
        What could not be checked, and why (empty: everything ran).
    """
    name = _name(reference)
    lo, hi = (float(v) for v in reference.span)
    cuts = sorted(float(b) for b in reference.breakpoints)
    if times is None:
        if np.isfinite(lo) and np.isfinite(hi):
            inner = list(np.linspace(lo, hi, 9)[1:-1])
            ts = sorted({lo, hi, *cuts, *inner, *(0.5 * (a + b) for a, b in zip([lo, *cuts], [*cuts, hi]))})
        else:
            start = lo if np.isfinite(lo) else 0.0
            ts = sorted({start, start + 0.37, start + 1.1, start + 2.9, start + 7.3, *cuts})
    else:
        ts = [float(v) for v in np.asarray(times, dtype=np.float64).reshape(-1)]
    rows = []
    for t in ts:
        s = reference.sample(t)
        if not (np.shape(s.x_d) == (8,) and np.shape(s.xi_d) == (6,) and np.shape(s.dxi_d) == (6,)):
            raise AssertionError(
                f"{name}: sample({t}) shapes {np.shape(s.x_d)}, {np.shape(s.xi_d)}, {np.shape(s.dxi_d)}"
            )
        if not bool(is_unit(s.x_d)):
            raise AssertionError(f"{name}: x_d({t}) = {s.x_d} is not a unit dual quaternion")
        rows.append(np.asarray(s.as_vector(), dtype=np.float64))
    numpy_rows = np.stack(rows)
    arr = reference.sample_times(np.asarray(ts))
    _close(np.asarray(arr.as_vector()), numpy_rows, 0.0, f"{name}: sample of an array of times vs scalar samples")
    skipped: list[str] = []
    kernel = _compiled(reference, "reference", "sample")
    if kernel is None:
        skipped.append("compiled kernels: none (numpy only)")
    else:
        prm = np.ascontiguousarray(kernel_parameters(reference))
        got = np.empty_like(numpy_rows)
        for i, t in enumerate(ts):
            kernel(t, prm, got[i])
        _close(got, numpy_rows, atol, f"{name}: compiled sample vs numpy sample at t = {ts}")
    h = fd_step
    edges = [lo, hi, *cuts]
    for t in ts:
        if min(abs(t - c) for c in edges) <= 10 * h:
            continue
        s = reference.sample(t)
        dx = (reference.x_d(t + h) - reference.x_d(t - h)) / (2 * h)
        _close(dx, 0.5 * mul(s.x_d, from_vec6(s.xi_d)), 1e-7, f"{name}: x_d' vs 1/2 x_d xi_d at t = {t:.6g}")
        dxi = (reference.xi_d(t + h) - reference.xi_d(t - h)) / (2 * h)
        _close(dxi, s.dxi_d, 1e-5, f"{name}: xi_d' vs dxi_d at t = {t:.6g}")
    return skipped
