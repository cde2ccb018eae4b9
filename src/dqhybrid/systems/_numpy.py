r"""The numpy backend of :func:`dqhybrid.systems.simulate`: the sampled-data loop, vectorised over the batch.

At every sample ``t_k = k T``, for every trajectory at once:

1. the reference sample ``ref_k`` and the plant's true output ``e_k = output(x_k, ref_k)``;
2. the measurement ``y_k = measure(t_k, e_k, z_k)`` with ``z_k`` the trajectory's own normals;
3. the memory update ``m_{k+1} = update(t_k, y_k, m_k, ref_k)`` (``m_0`` the initial memory);
4. the output ``u_k = output(t_k, y_k, m_{k+1}, ref_k)``, held over ``[t_k, t_{k+1})``;
5. the plant's step ``x_{k+1} = step(x_k, u_k, T)``.

The summaries (switches, convergence of the pose error, effort, Lyapunov
increases) are streamed when no sample is kept, and computed from the samples
in one vectorised pass otherwise (the same definitions, in the same order of
summation). It calls the components' numpy methods only, so every component
runs here. See ``docs/conventions.md``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import NDArray

from dqhybrid.algebra import geodesic_angle, translation_norm
from dqhybrid.systems.solution import Summary

if TYPE_CHECKING:
    from dqhybrid.control.controllers import Controller
    from dqhybrid.control.noise import MeasurementModel
    from dqhybrid.systems.plant import Plant
    from dqhybrid.systems.reference import Reference

__all__ = ["run_numpy", "summary_of_samples"]

#: V increases smaller than this are round-off, not counted (as in the compiled loops).
V_INCREASE_TOL = 1e-12


def _bad(pe: NDArray[np.float64], angle_tol: float, translation_tol: float) -> NDArray[np.bool_]:
    return (geodesic_angle(pe) > angle_tol) | (translation_norm(pe) > translation_tol)


def _sampler(reference: Reference) -> Callable[[float], Any]:
    if getattr(reference, "constant", False):
        fixed = reference.sample(0.0)
        return lambda t: fixed
    return reference.sample


def run_numpy(
    plant: Plant,
    controller: Controller,
    measurement: MeasurementModel,
    reference: Reference,
    x0: NDArray[np.float64],
    n: int,
    period: float,
    normals: Callable[[int, int], NDArray[np.float64]] | None,
    *,
    save_all: bool,
    memory0: NDArray[np.float64] | None,
    angle_tol: float,
    translation_tol: float,
    lyapunov: Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]] | None = None,
    progress: Callable[[int, int], object] | None = None,
) -> tuple[dict[str, NDArray[np.float64]], Summary, int]:
    """Run ``n`` samples of the loop; returns ``(arrays, summary, stop)``.

    ``normals(k0, steps)`` gives the standard normals of samples ``k0 .. k0 + steps - 1``,
    ``(steps, *B, n_normals)`` (``None`` for a deterministic measurement); ``memory0`` the initial
    memory ``(*B, n_m)`` or None (the controller's); ``lyapunov(e, m)`` the controller's Lyapunov
    function or None. ``arrays`` holds ``x``, ``error``, ``memory``, ``u``, ``y`` (every sample if
    ``save_all``, else none).

    The loop stops at the first sample ``k`` whose measurement, input or next state is not
    finite (the arithmetic overflowed: a gain or noise level far too large for the period),
    for the whole batch; it then returns ``stop = k`` (else ``n``): samples ``0 .. k``, all
    finite, with ``x_k`` the final state. :func:`~dqhybrid.systems.simulate` reports it as
    ``NONFINITE``.
    """
    batch = x0.shape[:-1]
    x = x0
    t: NDArray[np.float64] = period * np.arange(n + 1, dtype=np.float64)
    sample = _sampler(reference)
    ms: NDArray[np.float64] | None = measurement.initial_state(batch)
    nz = int(getattr(measurement, "n_normals", 0))
    body_twist = getattr(controller, "output_kind", None) == "body_twist"
    stream = not save_all  # streaming summaries; with every sample kept they are computed at the end

    if stream:
        n_sw = np.zeros(batch, dtype=np.int64)
        first_sw = np.full(batch, np.nan)
        last_sw = np.full(batch, np.nan)
        effort = np.zeros(batch)
        rot = np.zeros(batch) if body_twist else np.full(batch, np.nan)
        v_inc = np.zeros(batch, dtype=np.int64) if lyapunov is not None else np.full(batch, -1, dtype=np.int64)
        last_bad = np.full(batch, -1, dtype=np.int64)  # last sample index not within tolerance
    rec: dict[str, list[Any]] = {"x": [], "error": [], "memory": [], "u": [], "y": []}
    # set on the first sample (m, and z where the measurement draws normals)
    m: Any = None
    zbuf: Any = None
    zk0 = 0
    sw: Any = None
    v_before: Any = None
    chunk = 4096
    stop = n  # the last sample reached (< n when a value stopped being finite)
    for k in range(n):
        if progress is not None and k and k % 1024 == 0:
            progress(k, n)
        if nz and (zbuf is None or k - zk0 >= zbuf.shape[0]):
            zk0 = k
            zbuf = cast("Callable[[int, int], NDArray[np.float64]]", normals)(k, min(chunk, n - k))  # nz: not None
        z = zbuf[k - zk0] if nz else None
        ref = sample(t[k])
        e = plant.output(x, ref)
        y, ms_new = measurement.measure(t[k], e, z, ms, period)
        if not np.all(np.isfinite(y)):
            stop = k
            break
        if m is None:
            if memory0 is None:
                m = np.asarray(controller.initial_memory(t[k], y, ref), dtype=np.float64)
            else:
                m = memory0
            m = np.array(np.broadcast_to(m, batch + m.shape[-1:]))
            rec["memory"].append(m)
        m_new = np.asarray(controller.update(t[k], y, m, ref), dtype=np.float64)
        u = np.asarray(controller.output(t[k], y, m_new, ref), dtype=np.float64)
        x_new = plant.step(x, u, period) if np.all(np.isfinite(u)) else None
        if x_new is None or not np.all(np.isfinite(x_new)):
            stop = k
            break
        if stream:
            pe = e[..., :8]
            last_bad = np.where(_bad(pe, angle_tol, translation_tol), k, last_bad)
            if lyapunov is not None and k:  # V(e_k) under the memory held since sample k - 1
                v_inc += (~sw) & (lyapunov(pe, m) - v_before > V_INCREASE_TOL)
            sw = np.any(m_new != m, axis=-1)
            if np.any(sw):
                n_sw += sw
                first_sw = np.where(sw & np.isnan(first_sw), t[k], first_sw)
                last_sw = np.where(sw, t[k], last_sw)
            effort += period * np.linalg.norm(u, axis=-1)
            if body_twist:
                rot += period * np.linalg.norm(u[..., :3], axis=-1)
            if lyapunov is not None:
                v_before = lyapunov(pe, m_new)
        else:
            rec["x"].append(x)
            rec["error"].append(e)
            rec["y"].append(y)
            rec["memory"].append(m_new)
            rec["u"].append(u)
        x, m, ms = x_new, m_new, ms_new
    if m is None:  # stopped at the first sample: the memory the controller would have started from
        m = (
            np.full(batch + (controller.n_memory,), np.nan)
            if memory0 is None
            else np.array(np.broadcast_to(memory0, batch + memory0.shape[-1:]))
        )
        rec["memory"].append(m)
    if progress is not None:
        progress(stop, n)
    t = t[: stop + 1]
    e = plant.output(x, sample(t[stop]))
    if not stream:
        rec["x"].append(x)
        rec["error"].append(e)
        arrays = {
            name: np.stack(v) if v else np.empty((0,) + batch + (controller.n_output if name == "u" else e.shape[-1],))
            for name, v in rec.items()
        }
        return arrays, summary_of_samples(t, arrays, period, body_twist, angle_tol, translation_tol, lyapunov), stop
    pe = e[..., :8]
    if lyapunov is not None and sw is not None:
        v_inc += (~sw) & (lyapunov(pe, m) - v_before > V_INCREASE_TOL)
    last_bad = np.where(_bad(pe, angle_tol, translation_tol), stop, last_bad)
    conv = np.where(last_bad >= stop, np.nan, t[np.minimum(last_bad + 1, stop)])
    summary = Summary(
        n_switches=n_sw,
        first_switch_time=first_sw,
        last_switch_time=last_sw,
        final_x=x,
        final_memory=m[..., 0],
        convergence_time=conv,
        effort=effort,
        rotation_travelled=rot,
        trial_ids=None,
        v_increases=v_inc,
    )
    arrays = {
        "x": np.empty((0,) + x.shape),
        "error": np.empty((0,) + e.shape),
        "memory": np.empty((0,) + m.shape),
        "u": np.empty((0,) + batch + (controller.n_output,)),
        "y": np.empty((0,) + e.shape),
    }
    return arrays, summary, stop


def summary_of_samples(
    t: NDArray[np.float64],
    a: dict[str, NDArray[np.float64]],
    period: float,
    body_twist: bool,
    angle_tol: float,
    translation_tol: float,
    lyapunov: Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]] | None,
) -> Summary:
    """The streaming summaries, from the saved samples in one pass (sums in time order, as streamed).

    The numpy loop's definitions of every :class:`~dqhybrid.systems.solution.Summary` field, from the
    samples ``a`` (``x``, ``error``, ``memory`` ``(n + 1, *B, .)``; ``u`` ``(n, *B, .)``) at the times
    ``t`` ``(n + 1,)``: the hosted backend and a cut compiled run compute their summaries here.
    """
    n = t.shape[0] - 1
    mem, u, pe = a["memory"], a["u"], a["error"][..., :8]
    batch = pe.shape[1:-1]
    sw = np.any(mem[1:] != mem[:-1], axis=-1)  # (n, *B): switch at sample k
    any_sw = np.any(sw, axis=0)
    if n == 0:  # a run stopped at its first sample (a non-finite value): nothing happened
        z = np.zeros(batch)
        return Summary(
            n_switches=z.astype(np.int64),
            first_switch_time=z + np.nan,
            last_switch_time=z + np.nan,
            final_x=a["x"][-1],
            final_memory=mem[-1][..., 0],
            convergence_time=np.where(_bad(pe[0], angle_tol, translation_tol), np.nan, 0.0),
            effort=z,
            rotation_travelled=z if body_twist else z + np.nan,
            trial_ids=None,
            v_increases=np.full(batch, 0 if lyapunov is not None else -1, dtype=np.int64),
        )
    first = np.where(any_sw, t[np.argmax(sw, axis=0)], np.nan)
    last = np.where(any_sw, t[n - 1 - np.argmax(sw[::-1], axis=0)], np.nan)
    bad = _bad(pe, angle_tol, translation_tol)  # (n + 1, *B)
    last_bad = np.max(np.where(bad, np.arange(n + 1).reshape((n + 1,) + (1,) * (bad.ndim - 1)), -1), axis=0)
    conv = np.where(last_bad >= n, np.nan, t[np.minimum(last_bad + 1, n)])
    # np.add.accumulate adds in time order, as the streaming loop does (a plain sum would pair them)
    effort = np.add.accumulate(period * np.linalg.norm(u, axis=-1), axis=0)[-1]
    rot = (
        np.add.accumulate(period * np.linalg.norm(u[..., :3], axis=-1), axis=0)[-1]
        if body_twist
        else np.full(effort.shape, np.nan)
    )
    if lyapunov is None:
        v_inc = np.full(effort.shape, -1, dtype=np.int64)
    else:  # V(e_k, m_{k+1}) -> V(e_{k+1}, m_{k+1}) over the steps without a switch
        rise = lyapunov(pe[1:], mem[1:]) - lyapunov(pe[:-1], mem[1:]) > V_INCREASE_TOL
        v_inc = np.sum(rise & ~sw, axis=0).astype(np.int64)
    return Summary(
        n_switches=np.sum(sw, axis=0).astype(np.int64),
        first_switch_time=first,
        last_switch_time=last,
        final_x=a["x"][-1],
        final_memory=mem[-1][..., 0],
        convergence_time=conv,
        effort=effort,
        rotation_travelled=rot,
        trial_ids=None,
        v_increases=v_inc,
    )
