r"""The dynamic level's common case on a packed fast loop: a registered special case of the compiled backend.

:class:`FastRigidBodyDynamics` applies to streaming runs (``save="summary"``,
``block <= LANES``) of the torque-driven rigid body
(:class:`~dqhybrid.systems.RigidBodyDynamics`, any number of CF4 substeps) at
the identity reference under :class:`~dqhybrid.control.HybridPoseWrench`
(with or without saturation limits) and one of the measurement models
``NoNoise()``, ``EtaGaussian(std)`` (not renormalised), ``TwistGaussian(...)``,
or a :class:`~dqhybrid.control.noise.Sensors` chain of at most one of each of
the last two (and any ``NoNoise``), with either noise source. Step 0 runs on
the generic loop (the initial memory is chosen there); every later step on
the vectorised loop of :mod:`~dqhybrid.systems.compiled.fast_dynamics`, which
gives the generic loop's results up to round-off. The choice depends on the
run's parameters only, so every trial of a run takes the same path in any
block. Anything else (a Lyapunov kernel, a moving reference, a subclass of a
component, other noise) gets ``None`` from :meth:`FastRigidBodyDynamics.plan`
and the generic loop. See ``docs/conventions.md``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from dqhybrid.control.noise import EtaGaussian, NoNoise, Sensors, TwistGaussian
from dqhybrid.control.wrench import HybridPoseWrench
from dqhybrid.streams import fill_counter, trial_keys, trial_rng
from dqhybrid.systems import _dynamics as _SD
from dqhybrid.systems.compiled.common import LANES, SUBNORMAL_FLUSH, finish
from dqhybrid.systems.compiled.fast_dynamics import block_buffers, entry, loop_parameters
from dqhybrid.systems.compiled.job import SPECIAL_CASES, no_samples, summary
from dqhybrid.systems.compiled.special import step0
from dqhybrid.systems.dynamics import RigidBodyDynamics

if TYPE_CHECKING:
    from dqhybrid.control.controllers import Controller
    from dqhybrid.control.noise import MeasurementModel
    from dqhybrid.systems.compiled.job import Job
    from dqhybrid.systems.plant import Plant
    from dqhybrid.systems.reference import Reference
    from dqhybrid.systems.solution import Summary

__all__ = ["FastRigidBodyDynamics"]

#: Samples per chunk of normals at most (whatever ``chunk_steps``; the results do not depend on it): a
#: block's chunk of seven normals per sample then stays in the core's L2 cache (128 x 7 x 64 x 8 B = 448 KiB).
MAX_CHUNK = 64


@dataclass(frozen=True)
class _Plan:
    advance: Any  # numba dispatchers: fast_dynamics._advance_py and _drive_py
    drive: Any
    prm: NDArray[np.float64]  # fast_dynamics.loop_parameters


def _noise(measurement: MeasurementModel) -> tuple[tuple[float, int] | None, tuple[TwistGaussian, int] | None] | None:
    """``(eta, twist)``: ``(std, index of its normal)`` and ``(model, index of its first normal)`` or None
    each; None if the model is not one the fast loop takes."""
    models = measurement.models if type(measurement) is Sensors else (measurement,)
    eta: tuple[float, int] | None = None
    twist: tuple[TwistGaussian, int] | None = None
    iz = 0
    for m in models:
        if type(m) is EtaGaussian and not m.renormalize and eta is None:
            eta = (float(m.std), iz)
        elif type(m) is TwistGaussian and twist is None:
            twist = (m, iz)
        elif type(m) is not NoNoise:
            return None
        iz += m.n_normals
    return eta, twist


@SPECIAL_CASES.register
class FastRigidBodyDynamics:
    """The fast loop of the torque-driven rigid body under the hybrid pose wrench law (eta and twist noise)."""

    kind: ClassVar[str] = "fast_rigid_body_dynamics"

    @staticmethod
    def plan(
        plant: Plant,
        controller: Controller,
        measurement: MeasurementModel,
        reference: Reference,
        period: float,
        save_all: bool,
        block: int,
    ) -> _Plan | None:
        if (
            save_all
            or block > LANES
            or type(plant) is not RigidBodyDynamics
            or type(controller) is not HybridPoseWrench
            or "lyapunov" in (controller.kernels or {})
            or not getattr(reference, "constant", False)
        ):
            return None
        sample = reference.sample(0.0)
        if not sample.is_identity or np.any(np.asarray(sample.xi_d) != 0.0):
            return None
        noise = _noise(measurement)
        if noise is None:
            return None
        eta, twist = noise
        body, law = plant, controller  # a RigidBodyDynamics and a HybridPoseWrench (checked above)
        J = tuple(float(v) for row in body.inertia for v in row)
        Ji = tuple(float(v) for v in _SD.inertia_inverse(*J))  # as the step kernel computes it
        limits = (
            np.nan if law.force_limit is None else float(law.force_limit),
            np.nan if law.torque_limit is None else float(law.torque_limit),
        )
        tw = twist[0] if twist is not None else TwistGaussian(0.0)
        prm = loop_parameters(
            law.c,
            law.k_p,
            law.k_omega,
            law.k_v,
            law.delta,
            limits[0],
            limits[1],
            float(body.mass),
            J,
            Ji,
            int(body.substeps),
            eta[0] if eta is not None else 0.0,
            float(tw.std_omega),
            float(tw.std_v),
            tuple(float(b) for b in tw.bias_omega),
            tuple(float(b) for b in tw.bias_v),
            eta[1] if eta is not None else 0,
            twist[1] if twist is not None else 0,
        )
        advance, drive = entry(
            eta is not None,
            twist is not None,
            law.force_limit is not None or law.torque_limit is not None,
            int(body.substeps) == 1,
        )
        return _Plan(advance, drive, prm)

    @staticmethod
    def run(plan: _Plan, job: Job) -> tuple[dict[str, NDArray[np.float64]], Summary]:
        k = job.kernels
        N = job.x0.shape[0]
        n, nz = job.n, job.nz
        chunk = min(job.chunk_steps, MAX_CHUNK)
        x_all = np.array(job.x0.T, order="C")  # (14, N): the fast loop is component-major
        out = {
            "m": np.zeros(N),
            "n_sw": np.zeros(N, np.int64),
            "first_sw": np.full(N, np.nan),
            "last_sw": np.full(N, np.nan),
            "effort": np.zeros(N),
            "rot": np.zeros(N),
            "last_bad": np.full(N, -1, np.int64),
            "v_inc": np.zeros(N, np.int64),
        }

        def work(s: int) -> None:
            e_ = min(s + job.block, N)
            nl = e_ - s
            x = np.array(x_all[:, s:e_], order="C")
            sl = {name: np.array(v[s:e_]) for name, v in out.items()}
            # one chunk of normals (the counter fill may start one row late: 2 rows more)
            rows = max(min(chunk, n) * nz + (2 if job.counter else 0), 1)
            kb0, kb1, z, S = block_buffers(nl, rows)
            if not n:
                pass
            elif job.counter or not nz:  # one call for the whole horizon
                zoff = 0
                if nz:  # the block's keys here, not all at once: while one thread makes them (Python, ~10 us a
                    keys = trial_keys(job.seed, job.trial_ids[s:e_])  # trial) the others run their blocks
                    kb0[:] = keys[:, 0]
                    kb1[:] = keys[:, 1]
                    zoff = fill_counter(kb0, kb1, 0, min(chunk, n) * nz, z)
                step0(k, job, x, sl, z[zoff : zoff + nz], s, e_)  # on the generic loop: the initial memory
                plan.drive(
                    plan.prm,
                    job.period,
                    n,
                    chunk,
                    kb0,
                    kb1,
                    z,
                    zoff,
                    nz,
                    x,
                    sl["m"],
                    sl["n_sw"],
                    sl["first_sw"],
                    sl["last_sw"],
                    sl["effort"],
                    sl["last_bad"],
                    S,
                    job.angle_tol,
                    job.translation_tol,
                )
            else:  # pcg64: numpy draws each chunk
                rngs = [trial_rng(job.seed, t) for t in job.trial_ids[s:e_]]
                zbuf = np.empty((nl, rows))
                for k0 in range(0, n, chunk):
                    steps = min(chunk, n - k0)
                    zc = zbuf[:, : steps * nz]
                    for i, g in enumerate(rngs):
                        g.standard_normal(out=zc[i])
                    np.copyto(z[: steps * nz], zc.T)  # one C-contiguous layout for every chunk
                    first = 0
                    if k0 == 0:
                        first = 1
                        step0(k, job, x, sl, z[:nz], s, e_)
                    if steps > first:
                        plan.advance(
                            plan.prm,
                            job.period,
                            k0 + first,
                            steps - first,
                            z,
                            first * nz,
                            nz,
                            x,
                            sl["m"],
                            sl["n_sw"],
                            sl["first_sw"],
                            sl["last_sw"],
                            sl["effort"],
                            sl["last_bad"],
                            S,
                            job.angle_tol,
                            job.translation_tol,
                        )
            tw = x[8:]
            tw[np.abs(tw) < SUBNORMAL_FLUSH] = 0.0  # the flush of the end of a run (a NaN stays NaN, as _flush)
            finish(x[:8], sl["last_bad"], n, job.angle_tol, job.translation_tol)
            x_all[:, s:e_] = x
            for name, v in sl.items():
                out[name][s:e_] = v

        job.map(work)
        x_final = np.ascontiguousarray(x_all.T)
        result = summary(job, {**out, "m": out["m"][:, None]}, x_final, False)
        return no_samples(N, 14, 14, 1, 6), result
