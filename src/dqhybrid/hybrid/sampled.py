r"""The sampled-data closed loop a digital controller really runs.

At every sample instant ``t_k = k T`` the controller

1. receives a measurement ``y_k`` of the plant's pose error (drawn from the
   measurement model with that trajectory's own noise stream),
2. updates its memory (the hybrid controller's ``h`` jumps here, when
   ``y_k`` is in its jump set),
3. computes a body twist ``w_k`` and holds it over ``[t_k, t_{k+1})``
   (zero-order hold).

Between samples the plant is propagated *exactly*: for a rigid body with a held
body twist, ``q_{k+1} = q_k exp(1/2 w_k T)`` (the exact solution of
``q' = 1/2 q w``), so the unit constraints hold to round-off over any number of
steps. The controller's sample period ``T`` is the only time step; no
integrator is involved. Plants with other dynamics (a manipulator) supply
their own ``step``.

Hybrid time: the memory's jumps are counted in ``j``; in the hybrid-systems
view the loop is a hybrid system whose timer jumps at every sample, and ``j``
here counts only the controller's memory jumps (its *switches*).

Reproducibility: trajectory ``i`` of a batch draws its noise from
``numpy.random.default_rng(SeedSequence(seed, spawn_key=(i,)))``, in time
order (``noise_source="pcg64"``, the default), or from the counter-based
stream of :mod:`dqhybrid.streams.counter` keyed by the same seed tree
(``noise_source="counter"``: normal ``k n_normals + c`` of trial ``i``,
computable in any order, which the compiled kernel vectorises). Either way its
result is the same whatever batch it is simulated in.

See ``docs/conventions.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dqhybrid.algebra import _kernels as K
from dqhybrid.algebra import geodesic_angle, translation_norm
from dqhybrid.algebra._validation import as_dq, check_unit_dq
from dqhybrid.streams import counter as _crng
from dqhybrid.streams.pcg import trial_rng  # re-exported: dqhybrid.hybrid.trial_rng is public
from dqhybrid.streams.sources import check_noise_source, counter_normals

__all__ = [
    "RigidBody",
    "SampledTrajectory",
    "SampledSummary",
    "simulate_sampled",
    "simulate_sampled_batch",
    "trial_rng",
    "rigid_body_step",
]


def rigid_body_step(q, twist6, period):
    """Exact rigid-body step ``q exp(1/2 w T)`` for a held body twist ``w`` (vec6 ``(..., 6)``).

    The product is followed by :func:`dqhybrid.algebra._kernels.dq_renormalize`
    (a Newton step of the projection, ``O(e^2)`` for a round-off deviation
    ``e``) so that the unit constraints do not drift over millions of steps.
    """
    h = 0.5 * period
    e = K.dq_exp_pure(*(h * twist6[..., i] for i in range(6)))
    out = K.dq_renormalize(*K.dqmul(*(q[..., i] for i in range(8)), *e))
    return np.stack(np.broadcast_arrays(*out), axis=-1)


@dataclass(frozen=True)
class RigidBody:
    """Kinematic rigid body ``q' = 1/2 q w`` whose state *is* the pose error ``q``.

    ``step`` is exact for a twist held over the period (Lie-group step).
    """

    def error(self, state):
        return state

    def step(self, state, twist6, period):
        return rigid_body_step(state, twist6, period)


@dataclass(frozen=True)
class SampledTrajectory:
    """A sampled-data run, time first.

    Attributes
    ----------
    t : ndarray, shape (K + 1,)
        Sample instants ``k T``; the last entry is the horizon's final state.
    state : ndarray, shape (K + 1, ..., n)
        Plant state at each instant (for a rigid body, the pose error).
    x : ndarray, shape (K + 1, ..., 8)
        True pose error at each instant.
    y : ndarray, shape (K, ..., 8)
        Measurement used at sample ``k``.
    memory : ndarray, shape (K + 1, ...)
        ``memory[0]`` is the initial memory; ``memory[k + 1]`` the memory after
        the update at sample ``k`` (held with the twist over ``[t_k, t_{k+1})``).
    twist : ndarray, shape (K, ..., 6)
        Applied body twist ``[w_r, w_d]`` (vec6).
    j : ndarray, shape (K + 1, ...)
        Number of memory jumps (switches) up to each instant.
    period : float
        The controller's sample period ``T``.
    """

    t: np.ndarray
    state: np.ndarray
    x: np.ndarray
    y: np.ndarray
    memory: np.ndarray
    twist: np.ndarray
    j: np.ndarray
    period: float
    controller: object = field(repr=False, default=None)
    measurement: object = field(repr=False, default=None)

    def __post_init__(self):
        for name in ("t", "state", "x", "y", "memory", "twist", "j"):
            arr = getattr(self, name)
            arr.setflags(write=False)

    @property
    def switch_times(self):
        """Times of the memory jumps, for a single trajectory ``(n_switches,)``."""
        if self.memory.ndim != 1:
            raise ValueError("switch_times is defined for a single trajectory; index the batch first")
        idx = np.nonzero(self.memory[1:] != self.memory[:-1])[0]
        return self.t[idx]

    @property
    def n_switches(self):
        return self.j[-1]


@dataclass(frozen=True)
class SampledSummary:
    """Streaming summaries of a batch of sampled-data runs, one entry per trial ``(N,)``.

    Memory is O(N): nothing of size N x K is kept.

    Attributes
    ----------
    n_switches : memory jumps over the horizon.
    first_switch_time, last_switch_time : NaN where no switch happened.
    final_x : ``(N, 8)`` final true error. final_memory : ``(N,)``.
    convergence_time : first instant after which the rotation angle error
        (of the nearer of ``±x``) stays below ``angle_tol`` and the
        translation below ``translation_tol``; NaN if not converged by the
        horizon.
    effort : ``int |w| dt`` (the twist's Euclidean norm of its vec6).
    rotation_travelled : ``int |w_r| dt``, the rotation angle travelled (rad);
        ``w_r`` is the body angular velocity.
    """

    n_switches: np.ndarray
    first_switch_time: np.ndarray
    last_switch_time: np.ndarray
    final_x: np.ndarray
    final_memory: np.ndarray
    convergence_time: np.ndarray
    effort: np.ndarray
    rotation_travelled: np.ndarray
    trial_ids: np.ndarray


def check_period_horizon(period, horizon):
    """Validate a sample period and a horizon; returns ``(period, horizon, n_samples)``."""
    try:
        period = float(period)
        horizon = float(horizon)
    except (TypeError, ValueError):
        raise TypeError("Expected period and horizon to be real numbers") from None
    if not np.isfinite(period) or period <= 0.0:
        raise ValueError(f"Expected period > 0 and finite, got {period!r}")
    if not np.isfinite(horizon) or horizon <= 0.0:
        raise ValueError(f"Expected horizon > 0 and finite, got {horizon!r}")
    n = int(round(horizon / period))
    if n < 1:
        raise ValueError(f"Expected horizon >= period, got horizon={horizon!r}, period={period!r}")
    return period, horizon, n


class _TrueError:
    """The default measurement: the true error itself.

    The measurement models live in the control layer (above this one); the
    loop only needs their ``measure`` protocol.
    """

    n_normals = 0
    n_state = 0

    def initial_state(self, batch_shape=()):
        return np.zeros(tuple(batch_shape) + (0,))

    def measure(self, t, x, z=None, state=None, dt=None):
        return x, state


def _initial_memory(controller, t, y, h0):
    """The memory ``(...)`` before the first sample: ``h0`` (+-1) if given, else the controller's."""
    if h0 is None:
        return np.asarray(controller.initial_memory(t, y), dtype=np.float64)[..., 0]
    h0 = np.asarray(h0, dtype=np.float64)
    if not np.all(np.abs(h0) == 1.0):
        raise ValueError(f"Expected h0 in {{-1, 1}}, got {h0!r}")
    return np.array(np.broadcast_to(h0, np.shape(y)[:-1]))


def _default_measurement():
    return _TrueError()


def simulate_sampled(
    controller,
    x0,
    horizon,
    period,
    *,
    measurement=None,
    rng=None,
    h0=None,
    plant=None,
    noise_source="pcg64",
    seed=None,
    trial_ids=None,
):
    r"""Simulate the sampled-data loop for one trajectory or a batch sharing one stream.

    Parameters
    ----------
    controller : Controller
        A :class:`dqhybrid.control.Controller` with one memory component
        (``initial_memory``, ``update`` and ``output``, a body twist).
    x0 : array_like, shape (..., n)
        Initial plant state; for the default :class:`RigidBody`, a unit dual
        quaternion (the initial pose error) ``(..., 8)``.
    horizon, period : float
        Simulated time and the controller's sample period ``T``; ``K =
        round(horizon / T)`` samples are taken.
    measurement : MeasurementModel, optional
        Default: the true error is measured.
    rng : numpy.random.Generator
        Required when the measurement model is stochastic. At sample ``k`` it
        draws ``standard_normal(batch + (n_normals,))``.
    h0 : float or array_like, optional
        Initial memory (e.g. the hybrid controller's ``h``); by default the
        controller chooses (``sgn(eta)`` for the hybrid law).
    plant : object, optional
        ``error(state)`` and ``step(state, twist6, period)``; default
        :class:`RigidBody`.
    noise_source : {"pcg64", "counter"}
        ``"pcg64"`` (default): normals from ``rng``. ``"counter"``: normals
        from the counter-based stream of :mod:`dqhybrid.streams.counter`
        under root ``seed``, trajectory ``b`` of a batch ``(N,)`` (or the
        single trajectory) being trial ``trial_ids[b]``; ``rng`` is then
        unused.
    seed : int or sequence of int, optional
        Root seed of the counter stream (required with ``noise_source="counter"``).
    trial_ids : array_like of int, optional
        Trial ids of the counter stream, shape of the batch (default
        ``arange(N)``, or trial 0 for a single trajectory).

    Returns
    -------
    SampledTrajectory
    """
    period, horizon, n = check_period_horizon(period, horizon)
    plant = RigidBody() if plant is None else plant
    measurement = _default_measurement() if measurement is None else measurement
    state = np.asarray(x0, dtype=np.float64)
    if isinstance(plant, RigidBody):
        state = as_dq(state, "x0")
        check_unit_dq(state, "x0")
    nz = int(getattr(measurement, "n_normals", 0))
    check_noise_source(noise_source)
    keys = None
    if nz and noise_source == "counter":
        if seed is None:
            raise TypeError("noise_source='counter' needs seed= (the root seed of the counter stream)")
        bshape = state.shape[:-1] if isinstance(plant, RigidBody) else np.shape(plant.error(state))[:-1]
        ids = np.arange(int(np.prod(bshape))) if trial_ids is None else np.asarray(trial_ids, dtype=np.int64)
        if ids.size != int(np.prod(bshape)):
            raise ValueError(f"Expected trial_ids with one id per trajectory ({int(np.prod(bshape))}), got {ids.size}")
        keys = _crng.trial_keys(seed, ids.reshape(-1)).reshape(bshape + (2,))
    elif nz and not isinstance(rng, np.random.Generator):
        raise TypeError(
            f"measurement {type(measurement).__name__} is stochastic: pass rng=numpy.random.Generator, "
            f"got {type(rng).__name__}"
        )
    x = plant.error(state)
    batch = x.shape[:-1]
    ms = measurement.initial_state(batch)
    states = np.empty((n + 1,) + state.shape)
    xs = np.empty((n + 1,) + x.shape)
    ys = np.empty((n,) + x.shape)
    mem = np.empty((n + 1,) + batch)
    tw = np.empty((n,) + batch + (6,))
    t = period * np.arange(n + 1)
    m = None
    for k in range(n):
        if not nz:
            z = None
        elif keys is not None:
            z = counter_normals(keys, k, 1, nz)[0]
        else:
            z = rng.standard_normal(batch + (nz,))
        y, ms = measurement.measure(t[k], x, z, ms, period)
        if m is None:
            m = _initial_memory(controller, t[k], y, h0)
            mem[0] = m
        m = np.asarray(controller.update(t[k], y, m[..., None]), dtype=np.float64)[..., 0]
        w = controller.output(t[k], y, m[..., None])
        states[k], xs[k], ys[k], mem[k + 1], tw[k] = state, x, y, m, w
        state = plant.step(state, w, period)
        x = plant.error(state)
    states[n], xs[n] = state, x
    jumps = np.concatenate([np.zeros((1,) + batch, dtype=np.int64), np.cumsum(mem[1:] != mem[:-1], axis=0)])
    return SampledTrajectory(
        t=t, state=states, x=xs, y=ys, memory=mem, twist=tw, j=jumps, period=period,
        controller=controller, measurement=measurement,
    )


def simulate_sampled_batch(
    controller,
    x0,
    horizon,
    period,
    *,
    measurement=None,
    seed=0,
    trial_ids=None,
    h0=None,
    summaries_only=False,
    chunk_steps=4096,
    angle_tol=1e-2,
    translation_tol=1e-2,
    noise_source="pcg64",
):
    r"""Simulate ``N`` rigid-body trajectories, each with its own noise stream.

    Trial ``i`` (``trial_ids[i]``) draws its normals from :func:`trial_rng`
    ``(seed, trial_ids[i])`` in time order, ``chunk_steps`` samples at a time;
    the result of a trial is therefore identical in any batch and equal to
    :func:`simulate_sampled` run with ``rng=trial_rng(seed, trial)``. With
    ``noise_source="counter"`` the normals come instead from the counter-based
    stream (:mod:`dqhybrid.streams.counter`): normal ``k n_normals + c``
    of the key of ``(seed, trial_ids[i])``, the stream the compiled kernel
    generates in-kernel.

    Parameters
    ----------
    x0 : array_like, shape (N, 8) or (8,)
        Initial errors (one is broadcast to every trial).
    trial_ids : array_like of int, shape (N,), optional
        Default ``arange(N)``.
    summaries_only : bool
        If True, keep only :class:`SampledSummary` (O(N) memory);
        otherwise return ``(SampledTrajectory, SampledSummary)``.
    angle_tol, translation_tol : float
        Thresholds of the convergence time (rad, length units).
    noise_source : {"pcg64", "counter"}
        Per-trial PCG64 generators (default) or the counter-based stream.

    Returns
    -------
    SampledSummary or (SampledTrajectory, SampledSummary)
    """
    period, horizon, n = check_period_horizon(period, horizon)
    measurement = _default_measurement() if measurement is None else measurement
    x0 = as_dq(x0, "x0")
    check_unit_dq(x0, "x0")
    if trial_ids is None:
        ntr = x0.shape[0] if x0.ndim == 2 else 1
        trial_ids = np.arange(ntr)
    trial_ids = np.asarray(trial_ids, dtype=np.int64).reshape(-1)
    ntr = trial_ids.size
    x = np.array(np.broadcast_to(x0, (ntr, 8)))
    nz = int(getattr(measurement, "n_normals", 0))
    check_noise_source(noise_source)
    counter = noise_source == "counter"
    rngs = [trial_rng(seed, i) for i in trial_ids] if nz and not counter else None
    keys = _crng.trial_keys(seed, trial_ids) if nz and counter else None
    ms = measurement.initial_state((ntr,))
    t = period * np.arange(n + 1)

    n_sw = np.zeros(ntr, dtype=np.int64)
    first_sw = np.full(ntr, np.nan)
    last_sw = np.full(ntr, np.nan)
    effort = np.zeros(ntr)
    rot = np.zeros(ntr)
    last_bad = np.full(ntr, -1, dtype=np.int64)  # last sample index not within tolerance
    if not summaries_only:
        xs = np.empty((n + 1, ntr, 8))
        ys = np.empty((n, ntr, 8))
        mem = np.empty((n + 1, ntr))
        tw = np.empty((n, ntr, 6))
    m = None
    zbuf = None
    for k in range(n):
        if nz and k % chunk_steps == 0:
            steps = min(chunk_steps, n - k)
            if counter:
                zbuf = counter_normals(keys, k, steps, nz)
            else:
                zbuf = np.stack([g.standard_normal((steps, nz)) for g in rngs], axis=1)
        z = zbuf[k % chunk_steps] if nz else None
        bad = (geodesic_angle(x) > angle_tol) | (translation_norm(x) > translation_tol)
        last_bad = np.where(bad, k, last_bad)
        y, ms = measurement.measure(t[k], x, z, ms, period)
        if m is None:
            m = _initial_memory(controller, t[k], y, h0)
            m = np.array(np.broadcast_to(m, (ntr,)))
            if not summaries_only:
                mem[0] = m
        m_new = np.asarray(controller.update(t[k], y, m[..., None]), dtype=np.float64)[..., 0]
        sw = m_new != m
        if np.any(sw):
            n_sw += sw
            first_sw = np.where(sw & np.isnan(first_sw), t[k], first_sw)
            last_sw = np.where(sw, t[k], last_sw)
        m = m_new
        w = controller.output(t[k], y, m[..., None])
        effort += period * np.linalg.norm(w, axis=-1)
        rot += period * np.linalg.norm(w[..., :3], axis=-1)
        if not summaries_only:
            xs[k], ys[k], mem[k + 1], tw[k] = x, y, m, w
        x = rigid_body_step(x, w, period)
    bad = (geodesic_angle(x) > angle_tol) | (translation_norm(x) > translation_tol)
    last_bad = np.where(bad, n, last_bad)
    conv = np.where(last_bad >= n, np.nan, t[np.minimum(last_bad + 1, n)])
    summary = SampledSummary(
        n_switches=n_sw, first_switch_time=first_sw, last_switch_time=last_sw, final_x=x,
        final_memory=m, convergence_time=conv, effort=effort, rotation_travelled=rot,
        trial_ids=trial_ids,
    )
    if summaries_only:
        return summary
    xs[n] = x
    jumps = np.concatenate([np.zeros((1, ntr), dtype=np.int64), np.cumsum(mem[1:] != mem[:-1], axis=0)])
    traj = SampledTrajectory(
        t=t, state=xs.copy(), x=xs, y=ys, memory=mem, twist=tw, j=jumps, period=period,
        controller=controller, measurement=measurement,
    )
    return traj, summary
