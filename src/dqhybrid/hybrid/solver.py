r"""A HyEQ-class solver for continuous-time hybrid systems.

:func:`simulate` computes a solution of :math:`\dot x = F(t, j, x),\ x \in C`;
:math:`x^+ = G(t, j, x),\ x \in D` (a :class:`~dqhybrid.hybrid.HybridSystem`)
from ``(t0, j0, x0)``, alternating flows, integrated by
:func:`scipy.integrate.solve_ivp`, and jumps, until the end of the hybrid time
span or until the solution cannot be continued. See ``docs/conventions.md``.

Which step is used when
-----------------------
* Flows are integrated by an adaptive explicit Runge–Kutta method (default
  DOP853, order 8, dense output of order 7) with the user's ``rtol``, ``atol``
  and ``max_step``. The state is integrated in :math:`\mathbb R^n`; a system
  on a manifold (unit dual quaternions) can give a ``project`` map, applied to
  every recorded sample and to the state at which each flow ends, so the arc
  and every restart point lie on the manifold. Between two recorded samples the
  integrator's own state drifts off the manifold by about its local error
  (``~ rtol``), not more.
* For a rigid body driven by a twist held constant between samples
  (a digital controller with zero-order hold), the exact Lie-group step
  ``q <- q exp(1/2 w T)`` of the sampled-data loop
  (:mod:`dqhybrid.systems`) keeps the unit constraints to round-off
  over any number of steps and involves no integrator; prefer it there.
  :func:`simulate` is for continuous-time closed loops (a controller evaluated
  continuously, as in the paper's analysis).
"""

from __future__ import annotations

import collections
import math
import numbers
from collections.abc import Callable
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import OdeSolver, solve_ivp

from dqhybrid.algebra._typing import RealArrayLike
from dqhybrid.hybrid.arc import HybridArc, TerminationCause
from dqhybrid.hybrid.system import HybridSystem, Priority

__all__ = ["simulate"]

_METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")


def _positive_float(value: object, name: str, allow_zero: bool = False, allow_inf: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"Expected {name} to be a real number, got {type(value).__name__}")
    value = float(value)
    ok = value >= 0 if allow_zero else value > 0
    if math.isnan(value) or not ok or (math.isinf(value) and not allow_inf):
        bound = ">= 0" if allow_zero else "> 0"
        kind = "" if allow_inf else " and finite"
        raise ValueError(f"Expected {name} to be {bound}{kind}, got {value!r}")
    return value


def _int(value: object, name: str) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Integral,)):
        raise TypeError(f"Expected {name} to be an int, got {type(value).__name__} {value!r}")
    return int(value)


def _validate(
    system: HybridSystem,
    x0: RealArrayLike,
    t_span: tuple[float, float],
    j_span: tuple[int, int],
    priority: Priority,
    rng: np.random.Generator | None,
    rtol: float,
    atol: float,
    max_step: float,
    method: str | type[OdeSolver],
    set_atol: float,
    zeno_max_jumps: int | None,
    zeno_min_interval: float,
    max_points: int,
) -> tuple[NDArray[np.float64], float, float, int, int, float, float, float, float, int | None, float, int]:
    if not isinstance(system, HybridSystem):
        raise TypeError(f"Expected system to be a HybridSystem, got {type(system).__name__}")
    n = system.state_size
    try:
        x0 = np.array(x0, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"Expected x0 to be array-like of reals with shape ({n},), got {type(x0).__name__}") from exc
    if x0.shape != (n,):
        raise ValueError(f"Expected x0 to have shape ({n},) (system.state_size), got {x0.shape}")
    if not np.all(np.isfinite(x0)):
        raise ValueError("Expected x0 to contain only finite values, got NaN or inf")
    try:
        t0, t_end = (float(v) for v in t_span)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"Expected t_span to be a pair of reals (t0, t_end), got {t_span!r}") from exc
    if not (math.isfinite(t0) and math.isfinite(t_end) and t_end >= t0):
        raise ValueError(f"Expected t_span = (t0, t_end) finite with t_end >= t0, got {tuple(t_span)!r}")
    try:
        j0, j_end = j_span
    except (TypeError, ValueError) as exc:
        raise TypeError(f"Expected j_span to be a pair of ints (j0, j_end), got {j_span!r}") from exc
    j0, j_end = _int(j0, "j_span[0]"), _int(j_end, "j_span[1]")
    if j_end < j0:
        raise ValueError(f"Expected j_span = (j0, j_end) with j_end >= j0, got {(j0, j_end)!r}")
    if not isinstance(priority, Priority):
        raise TypeError(
            f"Expected priority to be a dqhybrid.hybrid.Priority, got {type(priority).__name__} {priority!r}"
        )
    if rng is not None and not isinstance(rng, np.random.Generator):
        raise TypeError(f"Expected rng to be a numpy.random.Generator or None, got {type(rng).__name__}")
    if priority is Priority.RANDOM and rng is None:
        raise ValueError("Expected rng (a numpy.random.Generator) with priority=Priority.RANDOM, got None")
    rtol = _positive_float(rtol, "rtol")
    atol = _positive_float(atol, "atol")
    max_step = _positive_float(max_step, "max_step", allow_inf=True)
    if not (
        (isinstance(method, str) and method in _METHODS) or (isinstance(method, type) and issubclass(method, OdeSolver))
    ):
        raise ValueError(f"Expected method to be one of {_METHODS} or a scipy OdeSolver subclass, got {method!r}")
    set_atol = _positive_float(set_atol, "set_atol")
    if zeno_max_jumps is not None:
        zeno_max_jumps = _int(zeno_max_jumps, "zeno_max_jumps")
        if zeno_max_jumps < 1:
            raise ValueError(f"Expected zeno_max_jumps to be >= 1 or None, got {zeno_max_jumps}")
    zeno_min_interval = _positive_float(zeno_min_interval, "zeno_min_interval", allow_zero=True)
    max_points = _int(max_points, "max_points")
    if max_points < 1:
        raise ValueError(f"Expected max_points to be >= 1, got {max_points}")
    return (x0, t0, t_end, j0, j_end, rtol, atol, max_step, set_atol, zeno_max_jumps, zeno_min_interval, max_points)


class _Recorder:
    """Accumulates samples of the arc in chunks (appending to lists is O(1))."""

    def __init__(self, max_points: int) -> None:
        self.t: list[NDArray[np.float64]] = []
        self.j: list[NDArray[np.int64]] = []
        self.x: list[NDArray[np.float64]] = []
        self.count = 0
        self.max_points = max_points

    def room(self) -> int:
        return self.max_points - self.count

    def add(self, t: RealArrayLike, j: int, x: RealArrayLike) -> None:
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        x = np.asarray(x, dtype=np.float64).reshape(t.size, -1)
        self.t.append(t)
        self.j.append(np.full(t.size, j, dtype=np.int64))
        self.x.append(x)
        self.count += t.size


def simulate(
    system: HybridSystem,
    x0: RealArrayLike,
    t_span: tuple[float, float],
    j_span: tuple[int, int],
    *,
    priority: Priority = Priority.JUMP,
    rtol: float = 1e-9,
    atol: float = 1e-12,
    max_step: float = math.inf,
    method: str | type[OdeSolver] = "DOP853",
    rng: np.random.Generator | None = None,
    set_atol: float = 1e-10,
    zeno_max_jumps: int | None = 100,
    zeno_min_interval: float = 1e-9,
    max_points: int = 1_000_000,
) -> HybridArc:
    r"""Simulate a hybrid system: a solution ``(t, j, x)`` from ``(t0, j0, x0)``.

    At every *decision point* (the initial point, the end of each flow, the
    image of each jump) the solver stops if ``t >= t_end`` or ``j >= j_end``
    and otherwise tests the margins: ``x`` is in ``C`` if
    ``flow_set(t, j, x) >= -set_atol`` and in ``D`` if
    ``jump_set(t, j, x) >= -set_atol``. In ``D`` only it jumps, in ``C`` only it
    flows, in ``C \cap D`` it follows ``priority``, outside both it stops.

    Parameters
    ----------
    system : HybridSystem
        The hybrid system ``(C, F, D, G)``.
    x0 : array_like, shape (n,)
        Initial state, finite, ``n = system.state_size``. Used as given
        (``project`` is not applied to it).
    t_span : (float, float)
        ``(t0, t_end)``, finite, ``t_end >= t0``.
    j_span : (int, int)
        ``(j0, j_end)``, ``j_end >= j0``. The solution stops when ``j``
        reaches ``j_end`` (like HyEQ's ``JSPAN``), even if it could flow.
    priority : Priority, optional
        Rule in ``C \cap D``: ``JUMP`` (default), ``FLOW`` or ``RANDOM``.
    rtol, atol : float, optional
        Tolerances of the ODE solver (defaults ``1e-9`` and ``1e-12``).
    max_step : float, optional
        Largest flow step (default ``inf``). Also bounds the spacing of the
        recorded flow samples.
    method : str or scipy.integrate.OdeSolver subclass, optional
        ``solve_ivp`` method, default ``"DOP853"``.
    rng : numpy.random.Generator, optional
        Required for ``Priority.RANDOM``; one ``rng.random()`` draw per decision
        in ``C \cap D`` (jump if ``< 0.5``).
    set_atol : float, optional
        Margins within ``set_atol`` below zero still count as inside their set
        (default ``1e-10``, must be ``> 0``), which absorbs the round-off of
        located crossings; in the units of the margins.
    zeno_max_jumps : int or None, optional
        The Zeno guard trips when ``zeno_max_jumps`` consecutive jumps span at
        most ``zeno_min_interval`` of ordinary time (default 100). ``None``
        turns the guard off.
    zeno_min_interval : float, optional
        See ``zeno_max_jumps`` (default ``1e-9``).
    max_points : int, optional
        Largest number of samples in the arc (default ``10**6``).

    Returns
    -------
    HybridArc
        Samples in hybrid-time order: every accepted integrator step of each
        flow (projected), and both ends of each jump; with the
        :class:`TerminationCause` and a message.

    Raises
    ------
    TypeError, ValueError
        On invalid arguments (naming the argument), or when a callback returns
        a wrong shape or a non-real value.

    Notes
    -----
    **Event location.** Each flow is one ``solve_ivp`` call with terminal
    events on the margins: *leaving C* (the flow margin crosses zero
    downwards) and, unless ``priority`` is ``FLOW``, *entering D* (the jump
    margin crosses zero upwards). Crossings are detected between accepted
    steps and located by Brent's method on the dense output, so their time is
    accurate to a few ulps of ``t`` plus the interpolant's error.

    **Restarts at the boundary** (HyEQ's difficulty with, e.g., the bouncing
    ball on the ground). After a jump the state often lies on a set boundary
    (margin ~ 0), where an unmodified event would fire at once. Each event is
    armed only in the direction that matters. A flow that starts on the
    boundary of ``C`` (flow margin ``<= 0``) gets its *leaving C* event
    shifted to fire ``set_atol / 2`` below its starting margin, and one more
    event ends that flow when the margin reaches ``+set_atol``; the next flow
    then starts inside ``C`` with unshifted events, so the shifts never
    accumulate. If instead the flow leaves ``C`` before reaching ``+set_atol``,
    it is discarded: no flow is possible from that point, so the solver jumps
    (if in ``D``) or stops (``LEFT_DOMAIN`` / ``TRIVIAL``). A flow that stops
    by *entering D* counts as in ``D`` at its end. So a ball leaving the ground
    upwards flows on, and one moving into it jumps. (The same shift applies to
    *entering D* for a random-priority flow that starts in ``D``.)

    **Priority.** ``JUMP``: a flow stops on entering ``D``. ``FLOW``: flows
    run through ``D`` and jumps happen only where the flow cannot continue in
    ``C``. ``RANDOM``: a flow stops on entering ``D`` and a fresh draw decides.

    **Projection.** ``system.project`` is applied to each recorded flow sample
    and to the state at which each flow ends; jump images ``G(x)`` are
    recorded as returned (so :func:`check_hybrid_arc` can verify
    ``x+ = G(x)``), so ``G`` should map onto the manifold itself.

    **Non-finite values.** A NaN/inf from the flow map stops the flow at once
    (solve_ivp would shrink its step for ever); the flow is run again up to the
    middle of the last interval known good and the first time a non-finite
    value was seen (bisection, at most 60 runs), and the arc ends there, at a
    finite state, with ``NONFINITE``. A NaN/inf
    margin or jump image ends the arc at the last finite sample.

    References
    ----------
    R. Goebel, R. G. Sanfelice, A. R. Teel, *Hybrid Dynamical Systems*,
    Princeton University Press, 2012. R. G. Sanfelice, D. Copp, P. Nanez,
    "A toolbox for simulation of hybrid systems in Matlab/Simulink: Hybrid
    Equations (HyEQ) Toolbox", HSCC 2013.

    Examples
    --------
    The bouncing ball from 1 m at rest, until its third impact:

    >>> import numpy as np
    >>> from dqhybrid.hybrid import HybridSystem, simulate
    >>> ball = HybridSystem(
    ...     flow_map=lambda t, j, x: np.array([x[1], -9.81]),
    ...     jump_map=lambda t, j, x: np.array([0.0, -0.5 * x[1]]),
    ...     flow_set=lambda t, j, x: x[0],
    ...     jump_set=lambda t, j, x: min(-x[0], -x[1]),
    ...     state_size=2,
    ... )
    >>> arc = simulate(ball, [1.0, 0.0], (0.0, 10.0), (0, 3), rtol=1e-12)
    >>> arc.termination.name, arc.n_jumps
    ('J_END', 3)
    >>> round(float(arc.t[arc.jump_indices[0]]), 9)  # sqrt(2 / 9.81)
    0.451523641
    """
    (x, t, t_end, j, j_end, rtol, atol, max_step, set_atol, zeno_max_jumps, zeno_min_interval, max_points) = _validate(
        system,
        x0,
        t_span,
        j_span,
        priority,
        rng,
        rtol,
        atol,
        max_step,
        method,
        set_atol,
        zeno_max_jumps,
        zeno_min_interval,
        max_points,
    )

    rec = _Recorder(max_points)
    rec.add(t, j, x)
    jump_times: collections.deque[float] = collections.deque(maxlen=zeno_max_jumps or 1)
    blocked_flow = False  # the last flow stopped by leaving C: it cannot restart here
    forced_in_d = False  # the last flow stopped by entering D: count the end as in D
    keep_flowing = False  # the last flow stopped only to drop a boundary shift
    progressed = False
    stalls = 0  # consecutive flows that did not advance t (a guard against a stuck loop)
    cause: TerminationCause | None = None
    message = ""

    while cause is None:
        if t >= t_end:
            cause, message = TerminationCause.T_END, f"reached t_end = {t_end!r}"
            break
        if j >= j_end:
            cause, message = TerminationCause.J_END, f"reached j_end = {j_end!r}"
            break
        fm = system.flow_margin(t, j, x)
        jm = system.jump_margin(t, j, x)
        if not (math.isfinite(fm) and math.isfinite(jm)):
            cause = TerminationCause.NONFINITE
            message = f"a set margin is not finite at t = {t!r}, j = {j}"
            break
        in_c = fm >= -set_atol and not blocked_flow
        in_d = jm >= -set_atol or forced_in_d
        if keep_flowing and in_c:
            do_jump = False
        elif in_c and in_d:
            if priority is Priority.JUMP:
                do_jump = True
            elif priority is Priority.FLOW:
                do_jump = False
            else:  # Priority.RANDOM, for which _validate requires an rng
                do_jump = bool(cast(np.random.Generator, rng).random() < 0.5)
        elif in_d:
            do_jump = True
        elif in_c:
            do_jump = False
        else:
            cause = TerminationCause.LEFT_DOMAIN if progressed else TerminationCause.TRIVIAL
            message = (
                f"the state is in neither C nor D at t = {t!r}, j = {j} (flow margin "
                f"{fm:.3g}{', flow leaves C' if blocked_flow else ''}; jump margin {jm:.3g})"
            )
            break
        blocked_flow = forced_in_d = keep_flowing = False

        if do_jump:
            x_new = system.evaluate_jump_map(t, j, x)
            if not np.all(np.isfinite(x_new)):
                cause = TerminationCause.NONFINITE
                message = f"the jump map returned NaN or inf at t = {t!r}, j = {j}"
                break
            if rec.room() < 1:
                cause, message = TerminationCause.MAX_POINTS, f"reached max_points = {max_points}"
                break
            j += 1
            x = x_new
            rec.add(t, j, x)
            progressed = True
            stalls = 0
            jump_times.append(t)
            if (
                zeno_max_jumps is not None
                and len(jump_times) == zeno_max_jumps
                and t - jump_times[0] <= zeno_min_interval
            ):
                cause = TerminationCause.ZENO
                message = (
                    f"Zeno guard: {zeno_max_jumps} jumps within {t - jump_times[0]:.3g} "
                    f"<= zeno_min_interval = {zeno_min_interval!r} of ordinary time, at t = {t!r}"
                )
            continue

        # --- flow -----------------------------------------------------------------
        seg = _flow(system, t, j, x, t_end, fm, jm, priority, rtol, atol, max_step, method, set_atol)
        if seg.event == "leave_c" and seg.started_on_c_boundary:
            # The flow went from the boundary of C straight out, never reaching its
            # interior: no flow is possible from this point (not even a short one).
            seg.t = seg.t[:1]
        keep = np.nonzero(seg.t > t)[0]
        # Samples must strictly advance in t (a zero-length flow adds nothing).
        keep = keep[np.concatenate([[True], np.diff(seg.t[keep]) > 0])] if keep.size else keep
        ts, ys = seg.t[keep], seg.y[keep]
        if seg.bad_margin_t is not None:
            good = ts < seg.bad_margin_t
            ts, ys = ts[good], ys[good]
            cause = TerminationCause.NONFINITE
            message = f"a set margin is not finite during the flow at t = {seg.bad_margin_t!r}"
        if system.project is not None and ts.size:
            ys = np.stack([system.evaluate_project(y) for y in ys])
        finite = np.all(np.isfinite(ys), axis=1)
        if not np.all(finite):
            first_bad = int(np.argmin(finite))
            ts, ys = ts[:first_bad], ys[:first_bad]
            cause = TerminationCause.NONFINITE
            message = f"the flow produced NaN or inf near t = {float(seg.t[keep][first_bad])!r}"
        if ts.size > rec.room():
            ts, ys = ts[: rec.room()], ys[: rec.room()]
            cause, message = TerminationCause.MAX_POINTS, f"reached max_points = {max_points}"
        if ts.size:
            rec.add(ts, j, ys)
            t, x = float(ts[-1]), ys[-1]
            progressed = True
            stalls = 0
        else:
            stalls += 1
        if cause is not None:
            break
        if stalls > 3:
            cause = TerminationCause.SOLVER_FAILED
            message = f"the flow makes no progress at t = {t!r}, j = {j}"
            break
        if seg.status == -1:
            if seg.nonfinite:
                cause = TerminationCause.NONFINITE
                message = f"the flow map returned NaN or inf; the solver stopped at t = {t!r}, j = {j} ({seg.message})"
            else:
                cause = TerminationCause.SOLVER_FAILED
                message = f"solve_ivp failed at t = {t!r}, j = {j}: {seg.message}"
            break
        if seg.event == "leave_c":
            blocked_flow = True
        elif seg.event == "enter_d":
            forced_in_d = True
        elif seg.event == "escape" and priority is Priority.RANDOM:
            keep_flowing = True  # the same flow goes on: no new draw

    t_arr = np.concatenate(rec.t)
    j_arr = np.concatenate(rec.j)
    x_arr = np.concatenate(rec.x, axis=0)
    return HybridArc(t=t_arr, j=j_arr, x=x_arr, termination=cause, message=message, priority=priority)


class _Segment:
    __slots__ = ("t", "y", "status", "message", "event", "nonfinite", "bad_margin_t", "started_on_c_boundary")
    t: NDArray[np.float64]
    y: NDArray[np.float64]
    status: int
    message: str
    event: str | None
    nonfinite: bool
    bad_margin_t: float | None
    started_on_c_boundary: bool


def _flow(
    system: HybridSystem,
    t0: float,
    j: int,
    x0: NDArray[np.float64],
    t_end: float,
    fm0: float,
    jm0: float,
    priority: Priority,
    rtol: float,
    atol: float,
    max_step: float,
    method: str | type[OdeSolver],
    set_atol: float,
) -> _Segment:
    """One flow from ``(t0, j, x0)`` with terminal events; see simulate's Notes."""
    flags: dict[str, Any] = {"nonfinite": False, "bad_margin_t": None}

    def rhs(s: float, y: NDArray[np.float64]) -> NDArray[np.float64]:
        dy = system.evaluate_flow_map(s, j, y)
        if not np.all(np.isfinite(dy)):
            flags["nonfinite"] = True
            # solve_ivp given a NaN may shrink its step for ever (a NaN at the first evaluation never ends)
            raise _NonFiniteFlow(s)
        return dy

    def guarded(margin: float, s: float, y: NDArray[np.float64]) -> float:
        if not math.isfinite(margin):
            if flags["bad_margin_t"] is None or s < flags["bad_margin_t"]:
                flags["bad_margin_t"] = s
        return margin

    # Hand-written restart logic (solve_ivp counts an event function that starts at
    # exactly zero as crossing it): a flow that starts on the boundary of C (margin
    # <= 0) gets its "leave C" event shifted so that it starts at +set_atol/2, plus an
    # "escape" event that ends the flow once the margin reaches +set_atol; the next
    # flow then starts strictly inside C with an unshifted event, so shifts never
    # accumulate. The same for "enter D" when a (random-priority) flow starts in D.
    events: list[Callable[[float, NDArray[np.float64]], float]] = []
    names: list[str] = []
    offset_c = 0.0 if fm0 > 0 else -fm0 + 0.5 * set_atol

    def leave_c(s: float, y: NDArray[np.float64]) -> float:
        return guarded(system.flow_margin(s, j, y), s, y) + offset_c

    events.append(_event(leave_c, -1))
    names.append("leave_c")
    if offset_c:

        def inside_c(s: float, y: NDArray[np.float64]) -> float:
            return system.flow_margin(s, j, y) - set_atol

        events.append(_event(inside_c, 1))
        names.append("escape")
    if priority is not Priority.FLOW:
        offset_d = 0.0 if (jm0 > 0 or jm0 < -set_atol) else -jm0 + 0.5 * set_atol

        def enter_d(s: float, y: NDArray[np.float64]) -> float:
            return guarded(system.jump_margin(s, j, y), s, y) + offset_d

        events.append(_event(enter_d, 1))
        names.append("enter_d")
        if offset_d:

            def outside_d(s: float, y: NDArray[np.float64]) -> float:
                return system.jump_margin(s, j, y) + 2.0 * set_atol

            events.append(_event(outside_d, -1))
            names.append("escape")

    # A non-finite flow-map value stops solve_ivp at once. The flow is then run again to the middle of
    # [last end reached, first time a non-finite value was seen] (bisection, a bounded number of runs), so the
    # arc ends next to where the values stop being finite, at a finite state.
    sol = None
    truncated = False
    good, bad = t0, t_end
    t_stop = t_end
    for _ in range(_NONFINITE_RETREATS):
        try:
            run = solve_ivp(
                rhs, (t0, t_stop), x0, method=method, rtol=rtol, atol=atol, max_step=max_step, events=events
            )
        except _NonFiniteFlow as exc:
            truncated = True
            bad = min(bad, exc.t)
        else:
            sol = run
            if run.status != 0 or not truncated:  # an event (or the end) before any non-finite value
                break
            good = t_stop
        if bad - good <= 1e-9 * max(1.0, abs(bad)):
            break
        t_stop = 0.5 * (good + bad)
    seg = _Segment()
    if sol is None:  # not finite from the start of the flow
        seg.t, seg.y = np.empty(0), np.empty((0, x0.size))
        seg.status, seg.message, seg.nonfinite = -1, "the flow map returned NaN or inf", True
        seg.bad_margin_t, seg.event, seg.started_on_c_boundary = flags["bad_margin_t"], None, offset_c != 0.0
        return seg
    seg.t = np.asarray(sol.t, dtype=np.float64)
    seg.y = np.asarray(sol.y, dtype=np.float64).T.reshape(seg.t.size, -1)
    seg.status = sol.status
    seg.message = sol.message
    seg.nonfinite = flags["nonfinite"]
    if truncated and sol.status == 0:  # stopped short of the non-finite values, no event on the way
        seg.status, seg.message = -1, "the flow map returned NaN or inf"
    seg.bad_margin_t = flags["bad_margin_t"]
    seg.event = None
    seg.started_on_c_boundary = offset_c != 0.0
    if sol.status == 1:
        fired = [names[i] for i, te in enumerate(sol.t_events) if len(te)]
        seg.event = fired[-1] if fired else None
    return seg


#: Times a flow is run again, each time up to half-way to where the flow map was not finite.
_NONFINITE_RETREATS = 60


class _NonFiniteFlow(Exception):
    """The flow map returned NaN or inf at time ``t`` (raised inside solve_ivp's right-hand side)."""

    def __init__(self, t: float) -> None:
        super().__init__(t)
        self.t = float(t)


def _event(func: Any, direction: int) -> Any:
    func.terminal = True
    func.direction = direction
    return func
