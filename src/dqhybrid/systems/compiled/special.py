r"""The paper's common case on the packed fast loop: a registered special case of the compiled backend.

:class:`FastRigidBody` applies to streaming runs (``save="summary"``) of the
kinematic rigid body at the identity reference under the hybrid or the
continuous law with eta-Gaussian noise (not renormalised) and a period short
enough for the fast loop's exp series. Step 0 runs on the generic loop (the
initial memory is chosen there); every later step on the vectorised loop of
:mod:`~dqhybrid.systems.compiled.fast`, which gives the generic loop's results
up to round-off (fused multiply-adds). The choice depends on the run's
parameters only, so every trial of a run takes the same path in any block.
See ``docs/conventions.md``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, cast

import numpy as np
from numpy.typing import NDArray

from dqhybrid.algebra import _kernels as _K
from dqhybrid.control.controllers import Continuous, HybridHysteresis
from dqhybrid.control.noise import EtaGaussian
from dqhybrid.streams import fill_counter, trial_keys, trial_rng
from dqhybrid.systems.compiled import generic as G
from dqhybrid.systems.compiled.common import LANES, finish
from dqhybrid.systems.compiled.fast import block_buffers, fast_long_entry, fast_short_entry
from dqhybrid.systems.compiled.job import SPECIAL_CASES, no_samples, summary
from dqhybrid.systems.plant import RigidBodyKinematics

if TYPE_CHECKING:
    from dqhybrid.control.controllers import Controller
    from dqhybrid.control.noise import MeasurementModel
    from dqhybrid.systems.compiled.job import Job, Kernels
    from dqhybrid.systems.plant import Plant
    from dqhybrid.systems.reference import Reference
    from dqhybrid.systems.solution import Summary

__all__ = ["FastRigidBody"]


@dataclass(frozen=True)
class _Plan:
    entry: Any  # a numba dispatcher
    prm: NDArray[np.float64]  # [k1, k2, delta] (delta = inf: the continuous law never jumps)
    std: float


@SPECIAL_CASES.register
class FastRigidBody:
    """The fast loop of the kinematic rigid body under the hybrid or continuous law and eta-Gaussian noise."""

    kind: ClassVar[str] = "fast_rigid_body"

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
            or type(plant) is not RigidBodyKinematics
            or type(controller) not in (HybridHysteresis, Continuous)
            or type(measurement) is not EtaGaussian
            or measurement.renormalize
            or not getattr(reference, "constant", False)
            or not reference.sample(0.0).is_identity
        ):
            return None
        law = cast("HybridHysteresis | Continuous", controller)  # its type is one of the two (checked above)
        # |mu| <= |r| = 1 (renormalised every step) bounds the rotation angle: the short series when
        # (T/2 k1)^2 (with margin) is within its bound
        phi2 = (0.5 * period * law.k1) ** 2 * 1.01
        if phi2 <= _K.EXP_SHORT_BOUND:
            entry = fast_short_entry
        elif phi2 <= _K.EXP_SERIES_BOUND:
            entry = fast_long_entry
        else:
            return None
        delta = controller.delta if type(controller) is HybridHysteresis else np.inf
        return _Plan(entry, np.array([law.k1, law.k2, delta]), float(measurement.std))

    @staticmethod
    def run(plan: _Plan, job: Job) -> tuple[dict[str, NDArray[np.float64]], Summary]:
        k = job.kernels
        N = job.x0.shape[0]
        n, nz = job.n, job.nz
        x_all = np.array(job.x0.T, order="C")  # (8, N): the fast loop is component-major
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
        keys = trial_keys(job.seed, job.trial_ids) if job.counter else None

        def work(s: int) -> None:
            e_ = min(s + job.block, N)
            nl = e_ - s
            x = np.array(x_all[:, s:e_], order="C")
            sl = {name: np.array(v[s:e_]) for name, v in out.items()}
            # one chunk of normals (the counter fill may start one row late: 2 rows more)
            rows = min(job.chunk_steps, n) * nz + (2 if job.counter else 0)
            kb0, kb1, z_all, S = block_buffers(nl, rows)  # S: the fast loop's packed state, kept over the chunks
            if job.counter:
                kb0[:] = cast("NDArray[np.uint64]", keys)[s:e_, 0]  # the counter source has keys
                kb1[:] = cast("NDArray[np.uint64]", keys)[s:e_, 1]
            else:
                rngs = [trial_rng(job.seed, t) for t in job.trial_ids[s:e_]]
                zbuf = np.empty((nl, rows))
            oob = 0
            for k0 in range(0, n, job.chunk_steps):
                steps = min(job.chunk_steps, n - k0)
                zoff = 0
                if job.counter:
                    z = z_all
                    zoff = fill_counter(kb0, kb1, k0 * nz, steps * nz, z)
                else:
                    zc = zbuf[:, : steps * nz]
                    for i, g in enumerate(rngs):
                        g.standard_normal(out=zc[i])
                    # one C-contiguous layout for every chunk (a sliced or single-lane buffer would make
                    # numba compile the loop again for each array layout)
                    z = z_all[: steps * nz]
                    np.copyto(z, zc.T)
                first = 0
                if k0 == 0:  # step 0 on the generic loop: the initial memory is chosen there
                    first = 1
                    step0(k, job, x, sl, z[zoff : zoff + nz], s, e_)
                if steps > first:
                    oob += plan.entry(
                        plan.prm,
                        plan.std,
                        job.period,
                        k0 + first,
                        steps - first,
                        z,
                        zoff + first * nz,
                        nz,
                        x,
                        sl["m"],
                        sl["n_sw"],
                        sl["first_sw"],
                        sl["last_sw"],
                        sl["effort"],
                        sl["rot"],
                        sl["last_bad"],
                        sl["v_inc"],
                        S,
                        job.angle_tol,
                        job.translation_tol,
                    )
                job.advance(steps * nl)
            finish(x, sl["last_bad"], n, job.angle_tol, job.translation_tol)
            if oob:  # cannot happen (|mu| <= 1); a guard, not a fallback
                raise RuntimeError(f"internal error: {oob} steps beyond the series bound of the fast loop")
            x_all[:, s:e_] = x
            for name, v in sl.items():
                out[name][s:e_] = v

        job.map(work)
        x_final = np.ascontiguousarray(x_all.T)
        result = summary(job, {**out, "m": out["m"][:, None]}, x_final, True)
        return no_samples(N, 8, 8, 1, 6), result


def step0(
    k: Kernels, job: Job, x: NDArray[np.float64], sl: dict[str, NDArray[Any]], z0: NDArray[np.float64], s: int, e_: int
) -> None:
    """Sample 0 of a block of a fast loop (``x (n_state, nl)`` component-major, updated) on the generic
    loop (lane-major): the initial memory, then the test of ``x_1`` and the Lyapunov increase of step 0
    (a fast loop checks every later state and step itself)."""
    nx, nl = x.shape
    ne, nu = job.plant.n_output, job.controller.n_output
    body_twist = job.controller.output_kind == "body_twist"
    xl = np.ascontiguousarray(x.T)
    m2 = np.zeros((nl, 1))
    minit = np.empty((nl, 1))
    v_before, sw_prev = np.zeros(nl), np.zeros(nl, np.int64)
    none_x, none_e = np.empty((0, nl, nx)), np.empty((0, nl, ne))
    G.generic_entry(
        k.ref,
        k.out,
        k.step,
        k.meas,
        k.init,
        k.update,
        k.output,
        k.lyap,
        k.rprm,
        k.pprm,
        k.mprm,
        k.cprm,
        k.has_lyap,
        body_twist,
        False,
        job.period,
        0,
        1,
        np.ascontiguousarray(z0.T),
        job.nz,
        xl,
        m2,
        np.zeros((nl, 0)),
        np.ascontiguousarray(job.m0[s:e_]),
        minit,
        sl["n_sw"],
        sl["first_sw"],
        sl["last_sw"],
        sl["effort"],
        sl["rot"],
        sl["last_bad"],
        sl["v_inc"],
        v_before,
        sw_prev,
        none_x,
        none_e,
        np.empty((0, nl, 1)),
        np.empty((0, nl, nu)),
        none_e,
        np.empty(20),
        np.empty(ne),
        np.empty(ne),
        np.empty(max(job.nz, 1)),
        np.empty(1),
        np.empty(nu),
        np.empty(nx),
        job.angle_tol,
        job.translation_tol,
    )
    G.finish_entry(
        k.ref,
        k.out,
        k.lyap,
        k.rprm,
        k.pprm,
        k.cprm,
        k.has_lyap,
        False,
        job.period,
        1,
        xl,
        m2,
        sl["last_bad"],
        sl["v_inc"],
        v_before,
        sw_prev,
        none_x,
        none_e,
        np.empty(20),
        np.empty(ne),
        job.angle_tol,
        job.translation_tol,
    )
    x[:] = xl.T
    sl["m"][:] = m2[:, 0]
