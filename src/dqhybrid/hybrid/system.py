r"""Hybrid systems in the Goebel–Sanfelice–Teel form (the HyEQ toolbox's vocabulary).

A hybrid system :math:`\mathcal H = (C, F, D, G)` on :math:`\mathbb R^n` is

.. math::

    \dot x = F(t, j, x), \quad x \in C, \qquad\qquad
    x^+ = G(t, j, x), \quad x \in D,

with :math:`t` the ordinary time and :math:`j` the number of jumps so far
(the paper's eq. ``hybrid-systems-notation``). Sets are given by continuous
*margins*: a real function that is ``>= 0`` inside the (closed) set and
``< 0`` outside, e.g. ``C = {x : x_1 >= 0}`` has margin ``x[0]``. Margins,
unlike HyEQ's 0/1 indicators, let the solver locate set crossings by root
finding. See ``docs/conventions.md``.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeAlias

import numpy as np
from numpy.typing import NDArray

from dqhybrid.algebra._typing import RealArrayLike

__all__ = ["HybridSystem", "Priority"]

#: A callback ``(t, j, x)`` of a hybrid system: ordinary time, jump count, state ``(n,)``.
_Callback: TypeAlias = Callable[[float, int, NDArray[np.float64]], RealArrayLike]


class Priority(enum.Enum):
    """Which solution the solver takes from a point of :math:`C \\cap D`.

    The values match HyEQ's ``rule`` argument.

    Attributes
    ----------
    JUMP : 1
        Jump whenever the state is in ``D`` (HyEQ ``rule = 1``).
    FLOW : 2
        Flow whenever flowing is possible, i.e. jump only from
        ``D`` minus (the part of ``C`` from which a flow can continue)
        (HyEQ ``rule = 2``).
    RANDOM : 3
        Choose jump or flow with probability 1/2 each at every decision point
        in ``C \\cap D``, drawn from an explicit ``numpy.random.Generator``
        (HyEQ ``rule = 3``).
    """

    JUMP = 1
    FLOW = 2
    RANDOM = 3


def _check_callable(value: object, name: str) -> None:
    if not callable(value):
        raise TypeError(f"Expected {name} to be a callable with signature (t, j, x), got {type(value).__name__}")


@dataclass(frozen=True, eq=False)
class HybridSystem:
    r"""A hybrid system :math:`(C, F, D, G)` with margins for its sets.

    Every callback has the one fixed signature ``(t, j, x)``: ``t`` a float
    (ordinary time), ``j`` an int (jump count), ``x`` a float64 array
    ``(state_size,)``. Callbacks must not modify ``x``.

    Parameters
    ----------
    flow_map : callable
        :math:`F(t, j, x)`, returns ``dx/dt`` as an array ``(state_size,)``.
    jump_map : callable
        :math:`G(t, j, x)`, returns the state after the jump, ``(state_size,)``.
    flow_set : callable
        Margin of :math:`C`: a real number, ``>= 0`` iff ``x`` is in ``C``.
        It must be continuous along flows, since crossings of zero are located
        by root finding.
    jump_set : callable
        Margin of :math:`D`: a real number, ``>= 0`` iff ``x`` is in ``D``.
    state_size : int
        ``n``, the length of the state vector.
    project : callable or None, optional
        ``project(x) -> x``, a projection onto the manifold the state lives on
        (for a unit dual quaternion state, :func:`dqhybrid.algebra.normalize`).
        :func:`~dqhybrid.hybrid.simulate` applies it to every flow sample it
        records and to the state at the end of every flow (from which the next
        flow or jump starts); see *Notes* there. ``None`` (default) means the
        state lives in :math:`\mathbb R^n`.
    name : str, optional
        A label for messages and plots.

    Raises
    ------
    TypeError
        If a callback is not callable or ``name`` is not a string.
    ValueError
        If ``state_size`` is not a positive integer.

    Examples
    --------
    The bouncing ball (HyEQ's first example), ``x = [height, velocity]``,
    gravity 9.81 and restitution 0.8:

    >>> ball = HybridSystem(
    ...     flow_map=lambda t, j, x: np.array([x[1], -9.81]),
    ...     jump_map=lambda t, j, x: np.array([x[0], -0.8 * x[1]]),
    ...     flow_set=lambda t, j, x: x[0],
    ...     jump_set=lambda t, j, x: min(-x[0], -x[1]),
    ...     state_size=2,
    ...     name="bouncing ball",
    ... )
    >>> ball.state_size
    2
    """

    flow_map: _Callback
    jump_map: _Callback
    flow_set: _Callback
    jump_set: _Callback
    state_size: int
    project: Callable[[NDArray[np.float64]], RealArrayLike] | None = None
    name: str = "hybrid system"

    def __post_init__(self) -> None:
        for name in ("flow_map", "jump_map", "flow_set", "jump_set"):
            _check_callable(getattr(self, name), name)
        if self.project is not None and not callable(self.project):
            raise TypeError(
                f"Expected project to be None or a callable project(x) -> x, got {type(self.project).__name__}"
            )
        size = self.state_size
        if isinstance(size, (bool, np.bool_)) or not isinstance(size, (int, np.integer)):
            raise ValueError(f"Expected state_size to be a positive int, got {type(size).__name__} {size!r}")
        if size < 1:
            raise ValueError(f"Expected state_size to be a positive int, got {size}")
        object.__setattr__(self, "state_size", int(size))
        if not isinstance(self.name, str):
            raise TypeError(f"Expected name to be a str, got {type(self.name).__name__}")

    # Evaluation helpers shared by the solver and the validator. They convert and
    # check what the user's callbacks return, naming the callback in errors.

    def evaluate_flow_map(self, t: float, j: int, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """``F(t, j, x)`` as float64 ``(state_size,)``; ``ValueError`` on a wrong shape."""
        return _as_state(self.flow_map(t, j, x), "flow_map", self.state_size)

    def evaluate_jump_map(self, t: float, j: int, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """``G(t, j, x)`` as float64 ``(state_size,)``; ``ValueError`` on a wrong shape."""
        return _as_state(self.jump_map(t, j, x), "jump_map", self.state_size)

    def flow_margin(self, t: float, j: int, x: NDArray[np.float64]) -> float:
        """The flow-set margin as a float (``>= 0`` inside ``C``)."""
        return _as_margin(self.flow_set(t, j, x), "flow_set")

    def jump_margin(self, t: float, j: int, x: NDArray[np.float64]) -> float:
        """The jump-set margin as a float (``>= 0`` inside ``D``)."""
        return _as_margin(self.jump_set(t, j, x), "jump_set")

    def evaluate_project(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """``project(x)`` (identity when ``project`` is ``None``) as float64 ``(state_size,)``."""
        if self.project is None:
            return x
        return _as_state(self.project(x), "project", self.state_size)


def _as_state(value: object, name: str, size: int) -> NDArray[np.float64]:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(
            f"Expected {name} to return an array of reals with shape ({size},), got {type(value).__name__}"
        ) from exc
    if arr.shape != (size,):
        if arr.size == size:
            arr = arr.reshape(size)
        else:
            raise ValueError(f"Expected {name} to return an array with shape ({size},), got shape {arr.shape}")
    return arr


def _as_margin(value: object, name: str) -> float:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(
            f"Expected {name} to return a real number (a margin, >= 0 inside the set), got {type(value).__name__}"
        ) from exc
    if arr.size != 1:
        raise ValueError(f"Expected {name} to return a single real number (a margin), got shape {arr.shape}")
    return float(arr.reshape(()))
