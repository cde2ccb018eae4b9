r"""Moving references: a constant screw motion, waypoints joined by ScLERP, a sampled trajectory.

Each gives ``x_d(t)``, its body twist ``xi_d(t)`` and the twist's rate
``xi_d'(t)``, mutually consistent (``x_d' = 1/2 x_d xi_d``, the body convention of
``docs/conventions.md``), from one scalar kernel per reference
(:mod:`dqhybrid.systems._references`) that the numpy path and the compiled
backend share.

* :class:`ScrewMotion` -- ``x_d(t) = x_0 exp(t xi / 2)``: constant body twist.
* :class:`Waypoints` -- poses at increasing times, joined by ScLERP with quintic
  (minimum-jerk-like, rest-to-rest) timing: ``xi_d`` and ``xi_d'`` continuous, zero at
  each waypoint.
* :class:`SampledTrajectory` -- poses at increasing times, interpolated on the manifold
  by a cubic Hermite in the Lie algebra (body velocities at the samples from the
  non-uniform three-point difference of the logs): it passes through every sample,
  ``xi_d`` is continuous, and an exactly sampled screw motion is reproduced exactly.

The waypoints and samples keep the signs they are given (the sign-preserving
``log``): ``P`` and ``-P`` are the same pose, but the segment to ``-P`` turns the
other way round. Outside ``[t_0, t_{n-1}]`` a piecewise reference is not defined:
:func:`~dqhybrid.systems.simulate` refuses a horizon it does not cover. See
``docs/conventions.md``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from dqhybrid.algebra import IDENTITY, conj, log, mul
from dqhybrid.algebra._typing import RealArrayLike
from dqhybrid.algebra._validation import check_unit_dq
from dqhybrid.params import param
from dqhybrid.systems import _references as _R
from dqhybrid.systems.reference import REFERENCES, Reference, ReferenceSample, check_times

__all__ = ["ScrewMotion", "Waypoints", "SampledTrajectory"]


def _sample(kernel: Any, t: RealArrayLike, prm: NDArray[np.float64]) -> ReferenceSample:
    """The kernel's sample at ``t``: one time, or every time of an array (fields ``(*t.shape, k)``)."""
    ta = check_times(t)
    if ta is None:
        r = _R.reference_vector(kernel, t, prm)
        return ReferenceSample(r[:8], r[8:14], r[14:])
    rs = np.stack([_R.reference_vector(kernel, v, prm) for v in ta.reshape(-1)]) if ta.size else np.empty((0, 20))
    rs = rs.reshape(*ta.shape, 20)
    return ReferenceSample(rs[..., :8], rs[..., 8:14], rs[..., 14:])


@REFERENCES.register
@dataclass(frozen=True)
class ScrewMotion(Reference):
    """A constant screw motion ``x_d(t) = x_0 exp(t xi / 2)`` (``xi`` the constant body twist ``[w, v]``).

    Examples
    --------
    >>> ref = ScrewMotion(twist=(0.0, 0.0, 1.0, 0.5, 0.0, 0.0))
    >>> ref.xi_d(2.0)
    array([0. , 0. , 1. , 0.5, 0. , 0. ])
    >>> float(ref.x_d(np.pi)[0]).__round__(12)  # half a turn about z after pi seconds
    0.0
    >>> ref.x_d(np.array([[0.0, 0.1], [0.2, 0.3]])).shape  # an array of times: (*t.shape, 8)
    (2, 2, 8)
    """

    twist: tuple[float, ...] = param(kind="vector", size=6, unit="rad/s, m/s", doc="constant body twist xi = [w, v]")
    start: tuple[float, ...] = param(
        tuple(float(v) for v in IDENTITY), kind="vector", size=8, doc="x_d(0) (a unit dual quaternion)"
    )

    kind: ClassVar[str] = "screw"
    kernels: ClassVar[dict] = {"sample": _R.screw_kernel}

    def check(self) -> None:
        check_unit_dq(np.array(self.start), "start")

    def kernel_vector(self) -> NDArray[np.float64]:
        return np.array([*self.start, *self.twist], dtype=np.float64)

    def sample(self, t: RealArrayLike) -> ReferenceSample:  # also arrays of times (wider than float)
        return _sample(_R.screw_kernel, t, self.kernel_vector())


class _Piecewise(Reference):
    """Poses at increasing times; subclasses set the timing and the segments' fixed algebra elements."""

    times: tuple[float, ...]
    poses: tuple[tuple[float, ...], ...]
    mode: ClassVar[float]
    #: Fewest samples the interpolant needs.
    min_points: ClassVar[int] = 2

    def check(self) -> None:
        t, P = np.asarray(self.times), np.asarray(self.poses)
        if t.size < self.min_points:
            raise ValueError(f"Expected times to have at least {self.min_points} entries (one per pose), got {t.size}")
        if P.shape[0] != t.size:
            raise ValueError(f"Expected poses to be as many as the times, got {P.shape[0]} poses and {t.size} times")
        if np.any(np.diff(t) <= 0):
            k = int(np.argmax(np.diff(t) <= 0))
            raise ValueError(
                f"Expected times to be strictly increasing, got times[{k}] = {t[k]:g} >= times[{k + 1}] = {t[k + 1]:g}"
            )
        for k in range(P.shape[0]):
            try:
                check_unit_dq(P[k], f"poses[{k}]")
            except ValueError as exc:
                raise ValueError(f"Expected poses to be unit dual quaternions, got poses[{k}]: {exc}") from None

    @property
    def span(self) -> tuple[float, float]:
        return float(self.times[0]), float(self.times[-1])

    @property
    def breakpoints(self) -> tuple[float, ...]:
        return tuple(float(t) for t in self.times[1:-1])

    def _segments(self, t: NDArray[np.float64], P: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
        raise NotImplementedError

    def kernel_vector(self) -> NDArray[np.float64]:
        t, P = np.asarray(self.times, dtype=np.float64), np.asarray(self.poses, dtype=np.float64)
        W = log(mul(conj(P[:-1]), P[1:]))[:, [1, 2, 3, 5, 6, 7]]  # body increments, signs as given
        A, B = self._segments(t, W)
        return _R.piecewise_parameters(self.mode, t, P, A, W, B)

    def sample(self, t: RealArrayLike) -> ReferenceSample:  # also arrays of times (wider than float)
        return _sample(_R.piecewise_kernel, t, self._prm())

    def _prm(self) -> NDArray[np.float64]:
        cached = self.__dict__.get("_prm_cache")
        if cached is None:
            cached = self.kernel_vector()
            object.__setattr__(self, "_prm_cache", cached)
        return cached


@REFERENCES.register
@dataclass(frozen=True)
class Waypoints(_Piecewise):
    """Waypoints joined by ScLERP, rest to rest, with quintic timing ``s = 10 tau^3 - 15 tau^4 + 6 tau^5``.

    On ``[t_k, t_{k+1}]``: ``x_d = P_k exp(s(tau) log(P_k^* P_{k+1}))``; ``xi_d`` and ``xi_d'``
    are continuous and vanish at the waypoints.

    Examples
    --------
    >>> turn = (np.cos(0.5), 0.0, 0.0, np.sin(0.5), 0.0, 0.0, 0.0, 0.0)  # 1 rad about z
    >>> ref = Waypoints(times=(0.0, 2.0), poses=((1, 0, 0, 0, 0, 0, 0, 0), turn))
    >>> ref.xi_d(1.0).round(6) + 0.0   # mid-way: s' = 15/8 per unit tau, over 2 s
    array([0.    , 0.    , 0.9375, 0.    , 0.    , 0.    ])
    """

    times: tuple[float, ...] = param(kind="list", unit="s", doc="strictly increasing times t_0 < ... < t_{n-1}")
    poses: tuple[tuple[float, ...], ...] = param(kind="rows", size=8, doc="the unit dual quaternion at each time")

    kind: ClassVar[str] = "waypoints"
    kernels: ClassVar[dict] = {"sample": _R.piecewise_kernel}
    mode: ClassVar[float] = _R.PIECEWISE_QUINTIC

    def _segments(self, t: NDArray[np.float64], W: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
        return np.zeros_like(W), np.zeros_like(W)


@REFERENCES.register
@dataclass(frozen=True)
class SampledTrajectory(_Piecewise):
    """Poses at increasing times, interpolated by a cubic Hermite in the Lie algebra.

    On ``[t_k, t_{k+1}]`` (``D = t_{k+1} - t_k``, ``W_k = log(P_k^* P_{k+1})``)::

        x_d = P_k exp(h10(tau) D V_k) exp(h01(tau) W_k) exp(h11(tau) D V_{k+1})

    with ``V_k`` the body half-twist rate at sample ``k``: the non-uniform three-point
    difference ``(D_k W_{k-1}/D_{k-1} + D_{k-1} W_k/D_k) / (D_{k-1} + D_k)`` inside, one-sided
    at the ends. It passes through every sample with the body twist ``2 V_k`` there.

    Examples
    --------
    >>> ts = np.linspace(0.0, 2.0, 5)
    >>> screw = ScrewMotion(twist=(0.0, 0.3, 0.0, 0.1, 0.0, 0.2))
    >>> ref = SampledTrajectory(times=tuple(ts), poses=tuple(tuple(screw.x_d(t)) for t in ts))
    >>> bool(np.allclose(ref.x_d(0.77), screw.x_d(0.77), atol=1e-14))  # a screw is reproduced
    True
    """

    times: tuple[float, ...] = param(kind="list", unit="s", doc="strictly increasing sample times")
    poses: tuple[tuple[float, ...], ...] = param(kind="rows", size=8, doc="the unit dual quaternion at each time")

    kind: ClassVar[str] = "sampled"
    kernels: ClassVar[dict] = {"sample": _R.piecewise_kernel}
    mode: ClassVar[float] = _R.PIECEWISE_HERMITE

    def _segments(self, t: NDArray[np.float64], W: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
        D = np.diff(t)[:, None]
        rate = W / D  # per segment
        V = np.empty((t.size, 6))
        V[0], V[-1] = rate[0], rate[-1]
        if t.size > 2:
            a, b = D[:-1], D[1:]
            V[1:-1] = (b * rate[:-1] + a * rate[1:]) / (a + b)
        return D * V[:-1], D * V[1:]
