r"""The hybrid time domain validator (HyEQ's solution check).

:func:`check_hybrid_arc` verifies that a :class:`~dqhybrid.hybrid.HybridArc`
is a solution of a :class:`~dqhybrid.hybrid.HybridSystem` as far as its
samples can tell: its domain is a hybrid time domain, flows happen in ``C``,
jumps start in ``D`` and land at ``G``, and the priority rule holds in
``C \cap D``. See ``docs/conventions.md``.
"""

from __future__ import annotations

import numbers

import numpy as np

from dqhybrid.hybrid.arc import HybridArc
from dqhybrid.hybrid.system import HybridSystem, Priority

__all__ = ["HybridArcError", "check_hybrid_arc", "RULES"]

#: The rules :func:`check_hybrid_arc` checks, in the order it checks them.
RULES = (
    "state-size",
    "finite",
    "t-nondecreasing",
    "j-nondecreasing",
    "one-advances",
    "flow-in-C",
    "jump-from-D",
    "jump-lands-at-G",
    "priority",
)


class HybridArcError(ValueError):
    """A hybrid arc breaks a rule of hybrid solutions.

    Attributes
    ----------
    rule : str
        One of :data:`RULES`.
    index : int or None
        The sample (or, for a step, its first sample) where the rule fails.
    """

    def __init__(self, rule: str, index: int | None, detail: str) -> None:
        self.rule = rule
        self.index = index
        where = "" if index is None else f" at sample {index}"
        super().__init__(f"hybrid arc breaks rule '{rule}'{where}: {detail}")


def check_hybrid_arc(
    arc: HybridArc, system: HybridSystem, *, atol: float = 1e-8, priority: Priority | None = None
) -> None:
    r"""Check that ``arc`` is a solution of ``system`` on a hybrid time domain.

    Rules, checked in this order (each failure names the rule and sample):

    ``state-size``
        ``arc.x`` has ``system.state_size`` columns.
    ``finite``
        ``t`` and ``x`` are finite.
    ``t-nondecreasing``, ``j-nondecreasing``
        :math:`t_{k+1} \ge t_k` and :math:`j_{k+1} \ge j_k`.
    ``one-advances``
        Each step is a flow step (:math:`t_{k+1} > t_k`, :math:`j_{k+1} = j_k`)
        or a jump (:math:`t_{k+1} = t_k`, :math:`j_{k+1} = j_k + 1`); never both,
        never neither.
    ``flow-in-C``
        Both ends of every flow step have ``flow_set >= -atol``.
    ``jump-from-D``
        Every jump starts at ``jump_set >= -atol``.
    ``jump-lands-at-G``
        :math:`\max_i |x_{k+1,i} - G(t_k, j_k, x_k)_i| \le` ``atol``.
    ``priority``
        ``JUMP``: no flow step starts strictly inside ``C \cap D``
        (``jump_set > atol`` and ``flow_set >= -atol``). ``FLOW``: no jump
        starts strictly inside ``C`` (``flow_set > atol``), where the flow
        could have continued. ``RANDOM``: no constraint. Points on a boundary
        (margins within ``atol`` of zero) pass either way, since which way a
        flow goes there depends on the vector field, not on the margins.

    Parameters
    ----------
    arc : HybridArc
        The arc to check.
    system : HybridSystem
        The system it should solve.
    atol : float, optional
        Tolerance on margins and on jump images (default ``1e-8``), in the
        units of the margins and of the state.
    priority : Priority, optional
        The rule to check; default ``arc.priority``.

    Returns
    -------
    None

    Raises
    ------
    HybridArcError
        (a ``ValueError``) on the first broken rule.
    TypeError, ValueError
        On invalid arguments.

    Notes
    -----
    Only the samples are checked: a flow that leaves ``C`` and comes back
    between two samples passes. This is the check HyEQ's ``HybridArc`` and
    validators perform, with margins in place of 0/1 indicators.

    Examples
    --------
    >>> import numpy as np
    >>> from dqhybrid.hybrid import HybridSystem, simulate, check_hybrid_arc
    >>> ball = HybridSystem(
    ...     flow_map=lambda t, j, x: np.array([x[1], -9.81]),
    ...     jump_map=lambda t, j, x: np.array([0.0, -0.5 * x[1]]),
    ...     flow_set=lambda t, j, x: x[0],
    ...     jump_set=lambda t, j, x: min(-x[0], -x[1]),
    ...     state_size=2,
    ... )
    >>> check_hybrid_arc(simulate(ball, [1.0, 0.0], (0.0, 2.0), (0, 5)), ball)
    """
    if not isinstance(arc, HybridArc):
        raise TypeError(f"Expected arc to be a HybridArc, got {type(arc).__name__}")
    if not isinstance(system, HybridSystem):
        raise TypeError(f"Expected system to be a HybridSystem, got {type(system).__name__}")
    if isinstance(atol, bool) or not isinstance(atol, numbers.Real) or not atol >= 0:
        raise ValueError(f"Expected atol to be a real number >= 0, got {atol!r}")
    atol = float(atol)
    if priority is None:
        priority = arc.priority
    if not isinstance(priority, Priority):
        raise TypeError(f"Expected priority to be a Priority or None, got {type(priority).__name__}")

    t, j, x = arc.t, arc.j, arc.x
    if x.shape[1] != system.state_size:
        raise HybridArcError(
            "state-size",
            None,
            f"x has {x.shape[1]} columns, system.state_size is {system.state_size}",
        )
    bad = np.nonzero(~(np.isfinite(t) & np.all(np.isfinite(x), axis=1)))[0]
    if bad.size:
        raise HybridArcError("finite", int(bad[0]), "t or x is NaN or inf")
    dt, dj = np.diff(t), np.diff(j)
    bad = np.nonzero(dt < 0)[0]
    if bad.size:
        k = int(bad[0])
        raise HybridArcError("t-nondecreasing", k, f"t goes from {t[k]!r} to {t[k + 1]!r}")
    bad = np.nonzero(dj < 0)[0]
    if bad.size:
        k = int(bad[0])
        raise HybridArcError("j-nondecreasing", k, f"j goes from {j[k]} to {j[k + 1]}")
    is_flow = (dt > 0) & (dj == 0)
    is_jump = (dt == 0) & (dj == 1)
    bad = np.nonzero(~(is_flow | is_jump))[0]
    if bad.size:
        k = int(bad[0])
        raise HybridArcError(
            "one-advances",
            k,
            f"exactly one of t and j must advance (j by 1); (t, j) goes from "
            f"({t[k]!r}, {j[k]}) to ({t[k + 1]!r}, {j[k + 1]})",
        )

    flow_steps = np.nonzero(is_flow)[0]
    jump_steps = np.nonzero(is_jump)[0]
    flow_samples = np.union1d(flow_steps, flow_steps + 1)
    fm_cache: dict[int, float] = {}

    def fm(k: int) -> float:
        if k not in fm_cache:
            fm_cache[k] = system.flow_margin(float(t[k]), int(j[k]), x[k])
        return fm_cache[k]

    def jm(k: int) -> float:
        return system.jump_margin(float(t[k]), int(j[k]), x[k])

    for k in flow_samples.tolist():
        m = fm(k)
        if not m >= -atol:
            raise HybridArcError(
                "flow-in-C",
                k,
                f"a flow passes through a point outside C (flow_set = {m:.6g} < -atol = {-atol:g})",
            )
    jm_at_jumps: dict[int, float] = {}
    for k in jump_steps.tolist():
        m = jm(k)
        jm_at_jumps[k] = m
        if not m >= -atol:
            raise HybridArcError(
                "jump-from-D",
                k,
                f"a jump starts outside D (jump_set = {m:.6g} < -atol = {-atol:g})",
            )
    for k in jump_steps.tolist():
        image = system.evaluate_jump_map(float(t[k]), int(j[k]), x[k])
        err = float(np.max(np.abs(x[k + 1] - image)))
        if not err <= atol:
            raise HybridArcError(
                "jump-lands-at-G",
                k,
                f"x[{k + 1}] differs from G(t, j, x[{k}]) by {err:.6g} > atol = {atol:g}",
            )
    if priority is Priority.JUMP:
        for k in flow_steps.tolist():
            m = jm(k)
            if m > atol and fm(k) >= -atol:
                raise HybridArcError(
                    "priority",
                    k,
                    f"with Priority.JUMP a flow starts strictly inside C and D (jump_set = {m:.6g} > atol = {atol:g})",
                )
    elif priority is Priority.FLOW:
        for k in jump_steps.tolist():
            m = fm(k)
            if m > atol:
                raise HybridArcError(
                    "priority",
                    k,
                    f"with Priority.FLOW a jump starts strictly inside C (flow_set = {m:.6g} > atol = {atol:g})",
                )
    return None
