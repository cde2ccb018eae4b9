r"""References: the desired pose ``x_d(t)`` and its body twist, and the pose error.

A :class:`Reference` gives, at any time ``t``, the desired pose ``x_d(t)``
(a unit dual quaternion ``(8,)``), its body twist ``xi_d(t)`` (vec6
``[w, v]``, with ``x_d' = 1/2 x_d xi_d``) and the twist's derivative
``dxi_d(t)``, bundled as a :class:`ReferenceSample`. The constant pose
:class:`ConstantPose` is the default (the identity: regulation to ``1``).

**The pose error** (stated once, here): ``x_e = x_d^* x`` (:func:`pose_error`),
the paper's convention. For a constant ``x_d`` it obeys ``x_e' = 1/2 x_e w``
with ``w`` the body twist of ``x``, so the rigid-body laws act on it unchanged;
for a moving ``x_d``, ``x_e' = 1/2 x_e (w - x_e^* xi_d x_e)``. The other
convention ``x^* x_d = x_e^*`` is its conjugate: the same ``eta`` (so the same
hysteresis decisions and Lyapunov value), vector parts negated. See
``docs/conventions.md``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from dqhybrid.algebra import IDENTITY, conj, mul
from dqhybrid.algebra._typing import RealArrayLike
from dqhybrid.algebra._validation import as_dq, check_unit_dq
from dqhybrid.params import Component, Registry, param
from dqhybrid.systems import _kernels as _SK

__all__ = ["ReferenceSample", "Reference", "ConstantPose", "REFERENCES", "pose_error", "REFERENCE_SIZE"]

#: Components of a reference sample in the compiled backend: x_d (8), xi_d (6), dxi_d (6).
REFERENCE_SIZE = 20

#: References by their ``kind`` (the name in scenario files).
REFERENCES = Registry("reference")


@dataclass(frozen=True)
class ReferenceSample:
    """The reference at one instant, or at an array of instants ``t`` (then each field has ``t.shape`` first).

    Attributes
    ----------
    x_d : ndarray, shape (8,) or (*t.shape, 8)
        Desired pose (unit dual quaternion).
    xi_d : ndarray, shape (6,) or (*t.shape, 6)
        Its body twist ``[w, v]`` (``x_d' = 1/2 x_d xi_d``).
    dxi_d : ndarray, shape (6,) or (*t.shape, 6)
        The twist's time derivative.
    """

    x_d: NDArray[np.float64]
    xi_d: NDArray[np.float64]
    dxi_d: NDArray[np.float64]
    #: ``x_d`` is exactly ``1`` (the error then is the pose itself); computed on construction.
    is_identity: bool = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "is_identity", bool(np.all(np.asarray(self.x_d) == IDENTITY)))

    def as_vector(self) -> NDArray[np.float64]:
        """``[x_d, xi_d, dxi_d]`` ``(20,)`` (``(*t.shape, 20)`` for an array of times): the layout the
        compiled kernels read."""
        return np.concatenate([self.x_d, self.xi_d, self.dxi_d], axis=-1)


def check_times(t: object) -> NDArray[np.float64] | None:
    """``t`` as a float64 array if it is an array of times (``ndim >= 1``), ``None`` for one time;
    ``TypeError`` (one line) for anything that is not real numbers."""
    if isinstance(t, (str, bytes)):
        raise TypeError(f"Expected t to be a time in s (a real number or an array of them), got str {t!r}")
    if isinstance(t, (int, float, np.integer, np.floating)) and not isinstance(t, (bool, np.bool_)):
        return None
    try:
        ta = np.asarray(t, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError(
            f"Expected t to be a time in s (a real number or an array of them), got {type(t).__name__}"
        ) from None
    if np.asarray(t).dtype.kind == "b":
        raise TypeError("Expected t to be a time in s (a real number or an array of them), got booleans")
    return None if ta.ndim == 0 else ta


def stack_samples(samples: list[ReferenceSample], shape: tuple[int, ...]) -> ReferenceSample:
    """One :class:`ReferenceSample` of arrays ``(*shape, 8)``, ``(*shape, 6)``, ``(*shape, 6)`` from the
    samples at ``prod(shape)`` times (in C order)."""

    def field_of(name: str, k: int) -> NDArray[np.float64]:
        if not samples:
            return np.empty((*shape, k))
        return np.stack([np.asarray(getattr(r, name), dtype=np.float64) for r in samples]).reshape(*shape, k)

    return ReferenceSample(field_of("x_d", 8), field_of("xi_d", 6), field_of("dxi_d", 6))


def pose_error(x_d: RealArrayLike, x: RealArrayLike) -> NDArray[np.float64]:
    r"""The pose error ``x_e = x_d^* x`` ``(..., 8)`` (see the module docstring).

    Exactly ``x`` when ``x_d`` is exactly the identity (no rounding).

    Examples
    --------
    >>> import numpy as np
    >>> x = np.array([0.6, 0.8, 0, 0, 0, 0, 0, 0.4])
    >>> bool(np.all(pose_error(np.eye(8)[0], x) == x))
    True
    >>> pose_error(x, x).round(12) + 0.0
    array([1., 0., 0., 0., 0., 0., 0., 0.])
    """
    x_d = np.asarray(x_d, dtype=np.float64)
    x = np.asarray(x, dtype=np.float64)
    if x_d.shape == (8,) and np.all(x_d == IDENTITY):
        return x
    return mul(conj(x_d), x)


class Reference(Component, ABC):
    """A reference trajectory (the protocol every reference follows).

    Subclasses implement :meth:`sample`; :meth:`x_d`, :meth:`xi_d` and
    :meth:`dxi_d` read it. They are frozen dataclasses with declared
    parameters (:mod:`dqhybrid.params`), registered in :data:`REFERENCES`.
    A reference that can run in the compiled backend names a per-element
    kernel ``kernels = {"sample": fn}`` with ``fn(t, prm, r)`` writing the
    :data:`REFERENCE_SIZE` values of :meth:`ReferenceSample.as_vector`.
    """

    kind: ClassVar[str]
    #: Per-element kernels for the compiled backend, or None.
    kernels: ClassVar[dict[str, Callable[..., Any]] | None] = None
    #: True when the reference does not move (every sample is the same).
    constant: ClassVar[bool] = False

    @abstractmethod
    def sample(self, t: float) -> ReferenceSample:
        """The reference at time ``t`` (a float; the shipped references also take an array of times,
        :meth:`sample_times`)."""

    def sample_times(self, t: RealArrayLike) -> ReferenceSample:
        """The reference at every time of an array ``t``: fields of shape ``(*t.shape, 8)``, ``(*t.shape, 6)``,
        ``(*t.shape, 6)``, row for row equal to :meth:`sample` at each time (a scalar ``t``: :meth:`sample`).

        Works for any subclass, also one whose :meth:`sample` takes only a float.
        """
        ta = check_times(t)
        if ta is None:
            return self.sample(t)  # type: ignore[arg-type]  # one time: a real number (checked)
        return stack_samples([self.sample(float(v)) for v in ta.reshape(-1)], ta.shape)

    @property
    def span(self) -> tuple[float, float]:
        """``(t_first, t_last)``: the times the reference is defined on (default: all)."""
        return -math.inf, math.inf

    @property
    def breakpoints(self) -> tuple[float, ...]:
        """Times inside the span where ``xi_d'`` may jump (the joints of a piecewise reference; default none)."""
        return ()

    def x_d(self, t: RealArrayLike) -> NDArray[np.float64]:
        """Desired pose ``(8,)`` at ``t``; ``(*t.shape, 8)`` for an array of times."""
        return self.sample_times(t).x_d

    def xi_d(self, t: RealArrayLike) -> NDArray[np.float64]:
        """Desired body twist ``(6,)`` at ``t``; ``(*t.shape, 6)`` for an array of times."""
        return self.sample_times(t).xi_d

    def dxi_d(self, t: RealArrayLike) -> NDArray[np.float64]:
        """Derivative of the desired body twist ``(6,)`` at ``t``; ``(*t.shape, 6)`` for an array of times."""
        return self.sample_times(t).dxi_d


@REFERENCES.register
@dataclass(frozen=True)
class ConstantPose(Reference):
    """A constant desired pose ``x_d`` (zero twist): regulation. The default is the identity.

    Examples
    --------
    >>> ref = ConstantPose()
    >>> ref.x_d(3.0)
    array([1., 0., 0., 0., 0., 0., 0., 0.])
    >>> ref.xi_d(3.0)
    array([0., 0., 0., 0., 0., 0.])
    >>> ref.x_d(np.array([0.0, 0.1])).shape  # an array of times
    (2, 8)
    """

    pose: tuple[float, ...] = param(
        tuple(float(v) for v in IDENTITY),
        kind="vector",
        size=8,
        doc="desired pose x_d [w, x, y, z, w', x', y', z'] (a unit dual quaternion)",
    )

    kind: ClassVar[str] = "constant"
    kernels: ClassVar[dict] = {"sample": _SK.constant_pose_kernel}
    constant: ClassVar[bool] = True

    def check(self) -> None:
        check_unit_dq(as_dq(np.array(self.pose), "pose"), "pose")

    def sample(self, t: RealArrayLike) -> ReferenceSample:  # also arrays of times (wider than float)
        ta = check_times(t)
        if ta is not None:
            shape = ta.shape
            return ReferenceSample(
                np.array(np.broadcast_to(np.array(self.pose), (*shape, 8))),
                np.zeros((*shape, 6)),
                np.zeros((*shape, 6)),
            )
        z = np.zeros(6)
        return ReferenceSample(np.array(self.pose), z, z.copy())
