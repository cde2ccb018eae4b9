r"""The result of :func:`dqhybrid.systems.simulate`: one frozen :class:`Solution` for every backend.

Sampled runs (a period ``T``; backends ``"numpy"`` and ``"compiled"``) are
stored per sample, time first, batch axes next, components last:

=========== ======================= ==========================================
field       shape                   meaning
=========== ======================= ==========================================
``t``       ``(K + 1,)``            sample instants ``k T`` (the last: the horizon)
``j``       ``(K + 1,)``            hybrid jump count: ``k`` (every sample is a jump of the sampled system)
``x``       ``(K + 1, *B, n_x)``    plant state at ``t_k``, just before the sample
``error``   ``(K + 1, *B, n_e)``    the plant's true output at ``t_k`` (first 8: the pose error ``x_d^* x``)
``memory``  ``(K + 1, *B, n_m)``    ``memory[0]`` the initial memory, ``memory[k + 1]`` the memory after
                                    the update at sample ``k`` (held over ``[t_k, t_{k+1})``)
``u``       ``(K, *B, n_u)``        the output held over ``[t_k, t_{k+1})``
``y``       ``(K, *B, n_y)``        the measurement used at sample ``k``
=========== ======================= ==========================================

``u`` and ``y`` are one row shorter than ``t``: there is one of each per sample
*interval*. The controller measures and commands at ``t_0, ..., t_{K-1}``; the last
instant ``t_K`` is the horizon, where the state is recorded but nothing is measured
or applied any more. (``to_pandas`` and the Parquet file pad them with NaN there.)
A body twist ``u`` is ``[w, v]`` (angular first, rad/s then m/s), a wrench
``[f, tau]`` (force first, N then N·m); ``docs/conventions.md``.

:meth:`Solution.save` and :meth:`Solution.load` write and read a solution as an
``.npz`` or a ``.parquet`` file with its schema (``Solution.schema``) and every
array's units and component names (``docs/conventions.md``, "Results files").

Every sampled run also has :attr:`Solution.summary`, the streaming
per-trajectory summaries; with ``save="summary"`` they are all that is kept
(the sample arrays have no rows), in ``O(N)`` memory.

A continuous-time run (backend ``"continuous"``) is a hybrid arc of the
closed loop: ``t``, ``j`` ``(N,)`` on its hybrid time domain, and ``x``,
``error``, ``memory``, ``u``, ``y`` ``(N, n)`` at every point of it.

A sampled run is a hybrid system too: its state is ``[x, m, u, tau]`` with
a timer ``tau`` that flows at rate 1, and each sample is a jump (``tau`` from
``T`` to 0, the memory updated, a new output held).
:meth:`Solution.hybrid_arc` and :meth:`Solution.hybrid_system` give that arc
and that system, so that :func:`dqhybrid.hybrid.check_hybrid_arc` checks
every solution. See ``docs/conventions.md``.
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dqhybrid.hybrid import HybridArc, HybridSystem, TerminationCause
from dqhybrid.systems._results import SCHEMA

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["Solution", "Summary"]


@dataclass(frozen=True)
class Summary:
    """Streaming summaries of a sampled run, one entry per trajectory (shape ``B``, the batch shape).

    Memory is ``O(N)``: nothing of size ``N x K`` is kept.

    Attributes
    ----------
    n_switches : memory changes over the horizon.
    first_switch_time, last_switch_time : NaN where no switch happened.
    final_x : ``(*B, n_x)`` final state. final_memory : ``(*B,)`` its first memory component.
    convergence_time : first instant after which the rotation angle error of the pose error (of
        the nearer of ``±x_e``) stays below ``angle_tol`` and its translation below
        ``translation_tol``; NaN if not converged by the horizon.
    effort : ``int |u| dt`` (Euclidean norm of the output).
    rotation_travelled : ``int |w_r| dt`` for a body-twist output (the rotation angle travelled, rad);
        NaN for other outputs.
    v_increases : samples with no memory jump at which the controller's Lyapunov function of the
        true error increased by more than round-off (-1 where the controller has none).
    trial_ids : the trajectories' trial ids (their noise streams).
    """

    n_switches: NDArray[np.int64]
    first_switch_time: NDArray[np.float64]
    last_switch_time: NDArray[np.float64]
    final_x: NDArray[np.float64]
    final_memory: NDArray[np.float64]
    convergence_time: NDArray[np.float64]
    effort: NDArray[np.float64]
    rotation_travelled: NDArray[np.float64]
    trial_ids: NDArray[np.int64] | None
    v_increases: NDArray[np.int64] | None = None


def _readonly(a: ArrayLike | None) -> NDArray[Any] | None:
    if a is None:
        return None
    a = np.asarray(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Solution:
    """A closed-loop run (see the module docstring for the fields).

    Attributes
    ----------
    termination : TerminationCause
        ``T_END`` when the horizon was reached. A sampled run is ``NONFINITE`` when a measurement,
        input or state stopped being finite (the arithmetic overflowed): with every sample saved the
        run stops at the last sample where all was finite (``t[-1]`` says when), with
        ``save="summary"`` the compiled loop runs on and those trajectories end NaN.
    period : float or None
        The controller's sample period (None: continuous time).
    backend : str
        ``"numpy"``, ``"compiled"`` or ``"continuous"``: what actually ran.
    seed : int, sequence of int or None
        Root seed of the noise streams (recorded also when drawn fresh).
    trial_ids : ndarray
        The trial id of each trajectory (shape ``B``): its noise stream.
    noise_source : str
        ``"pcg64"`` or ``"counter"``.
    summary : Summary or None
        Streaming summaries (sampled runs).
    note : str
        Why the backend differs from the one asked for, if it does.
    extras : dict of str -> ndarray
        Additional arrays read back by :meth:`load` (e.g. the derived arrays of a
        ``dqhybrid run``: ``h``, ``twist``, ...); empty for a simulated solution.

    Notes
    -----
    ``u`` and ``y`` have one row per sample interval, one fewer than ``t`` in a sampled run:
    nothing is measured or applied at the horizon ``t[-1]``.
    """

    #: The schema of the files :meth:`save` writes and :meth:`load` reads.
    schema: ClassVar[str] = SCHEMA

    t: NDArray[np.float64]
    j: NDArray[np.int64]
    x: NDArray[np.float64]
    error: NDArray[np.float64]
    memory: NDArray[np.float64]
    u: NDArray[np.float64]
    y: NDArray[np.float64]
    termination: TerminationCause
    period: float | None
    backend: str
    seed: int | Sequence[int] | None = None
    trial_ids: NDArray[np.int64] | None = None
    noise_source: str = "pcg64"
    summary: Summary | None = None
    note: str = ""
    # The run's components (any objects following the protocols; None only in a hand-made solution).
    plant: Any = field(default=None, repr=False)
    controller: Any = field(default=None, repr=False)
    measurement: Any = field(default=None, repr=False)
    reference: Any = field(default=None, repr=False)
    arc: HybridArc | None = field(default=None, repr=False)
    system: HybridSystem | None = field(default=None, repr=False)
    extras: Mapping[str, NDArray[Any]] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        for name in ("t", "j", "x", "error", "memory", "u", "y", "trial_ids"):
            object.__setattr__(self, name, _readonly(getattr(self, name)))
        object.__setattr__(self, "extras", {k: cast(NDArray[Any], _readonly(v)) for k, v in self.extras.items()})

    # ------------------------------------------------------------ derived
    @property
    def sampled(self) -> bool:
        return self.period is not None

    @property
    def batch_shape(self) -> tuple[int, ...]:
        return self.x.shape[1:-1]

    @property
    def pose(self) -> NDArray[np.float64]:
        """The plant's pose ``(len(t), *B, 8)``."""
        return self.plant.pose(self.x)

    @property
    def switches(self) -> NDArray[np.int64]:
        """Memory changes so far ``(len(t), *B)`` (integers): the controller's switches."""
        changed = np.any(self.memory[1:] != self.memory[:-1], axis=-1)
        return np.concatenate([np.zeros((1,) + changed.shape[1:], dtype=np.int64), np.cumsum(changed, axis=0)])

    @property
    def n_switches(self) -> NDArray[np.int64]:
        """Memory changes over the run (``B``)."""
        if self.memory.shape[0] == 0:  # save="summary": a sampled run, which always has its summary
            return cast(Summary, self.summary).n_switches
        return self.switches[-1]

    @property
    def switch_times(self) -> NDArray[np.float64]:
        """Times of the memory changes of a single trajectory ``(n_switches,)``."""
        if self.batch_shape != ():
            raise ValueError("switch_times is defined for a single trajectory; index the batch first")
        idx = np.nonzero(np.any(self.memory[1:] != self.memory[:-1], axis=-1))[0]
        return self.t[idx] if self.sampled else self.t[idx + 1]

    def __getitem__(self, index: Any) -> Solution:
        """One trajectory (or a sub-batch) of a batched solution: ``sol[3]``."""
        if self.batch_shape == ():
            raise IndexError("this solution has no batch axis")
        idx = (slice(None),) + (index if isinstance(index, tuple) else (index,))
        s = self.summary
        if s is not None:
            entries: dict[str, Any] = {k: (None if v is None else np.asarray(v)[index]) for k, v in vars(s).items()}
            s = Summary(**entries)
        return Solution(
            t=self.t,
            j=self.j,
            x=self.x[idx],
            error=self.error[idx],
            memory=self.memory[idx],
            u=self.u[idx],
            y=self.y[idx],
            termination=self.termination,
            period=self.period,
            backend=self.backend,
            seed=self.seed,
            trial_ids=np.asarray(self.trial_ids)[index],
            noise_source=self.noise_source,
            summary=s,
            note=self.note,
            plant=self.plant,
            controller=self.controller,
            measurement=self.measurement,
            reference=self.reference,
        )

    # ------------------------------------------------------------ files
    def save(
        self,
        path: str | os.PathLike[str],
        *,
        format: str | None = None,
        extras: Mapping[str, ArrayLike] | None = None,
        extras_meta: Mapping[str, Mapping[str, Any]] | None = None,
    ) -> Path:
        """Write the solution to ``path`` (atomically: a temporary sibling renamed into place).

        Parameters
        ----------
        path : str or path-like
            The file; its suffix picks the format (``.npz``, ``.parquet``; none: npz) unless ``format``
            is given.
        format : {"npz", "parquet"}, optional
            ``"npz"``: one key per array plus the JSON metadata ``__dqhybrid__``; ``"parquet"``:
            a tidy table, one row per instant (and trajectory), columns ``<array>.<component>``.
        extras : mapping of str to array_like, optional
            Additional arrays stored with it (keys: identifiers other than the solution's own);
            :meth:`load` returns them in :attr:`extras`.
        extras_meta : mapping of str to mapping, optional
            For an extra key, its metadata: ``unit`` (or ``units`` per component), ``names``, ``doc``.

        Returns
        -------
        Path
            The path written.

        Raises
        ------
        ValueError
            For an unknown suffix or format, or an extra named like one of the solution's arrays.

        Notes
        -----
        The file records :attr:`schema` and, for every array, its shape, dtype, unit(s),
        component names (from the plant's ``state_names`` and ``output_names`` and the
        controller's ``output_kind``; generic ``x0, m0, ...`` where a component declares none,
        flagged ``"generic": true``) and meaning. Every field round-trips exactly, the summary
        and a continuous run's hybrid arc included; the components themselves are recorded by
        their ``repr`` only (pass them to :meth:`load` to attach them again), and a continuous
        run's :attr:`system` (callables) is not stored. See ``docs/conventions.md``.

        Examples
        --------
        >>> import tempfile, pathlib
        >>> import numpy as np
        >>> from dqhybrid.control import HybridHysteresis
        >>> from dqhybrid.systems import RigidBodyKinematics, Solution, simulate
        >>> sol = simulate(RigidBodyKinematics(), HybridHysteresis(1.0, 1.0, 0.3), np.eye(8)[0], 0.05,
        ...                period=0.01, backend="numpy")
        >>> path = sol.save(pathlib.Path(tempfile.mkdtemp()) / "run.npz")
        >>> back = Solution.load(path)
        >>> bool(np.array_equal(back.x, sol.x)), back.termination.name, back.backend
        (True, 'T_END', 'numpy')
        """
        from dqhybrid.systems._results import save_solution

        return save_solution(self, path, format=format, extras=extras, extras_meta=extras_meta)

    @classmethod
    def load(
        cls,
        path: str | os.PathLike[str],
        *,
        format: str | None = None,
        plant: Any = None,
        controller: Any = None,
        measurement: Any = None,
        reference: Any = None,
    ) -> Solution:
        """A solution written by :meth:`save` (or the ``trajectory.npz`` of ``dqhybrid run``).

        Parameters
        ----------
        path : str or path-like
            The file, or a ``dqhybrid run`` output folder (its ``trajectory.npz`` is read).
        format : {"npz", "parquet"}, optional
            Overrides the suffix.
        plant, controller, measurement, reference : optional
            Components to attach (a file records them by ``repr`` only); needed by :attr:`pose`
            and :meth:`hybrid_system` of a sampled run.

        Returns
        -------
        Solution
            With every field as saved, and :attr:`extras` holding any additional arrays.

        Raises
        ------
        ValueError
            If the file has no schema or one other than :attr:`schema` (one line naming both).
        """
        from dqhybrid.systems._results import solution_fields

        fields = solution_fields(path, format=format)
        if fields["summary"] is not None:
            fields["summary"] = Summary(**fields["summary"])
        parts = {"plant": plant, "controller": controller, "measurement": measurement, "reference": reference}
        return cls(**fields, **parts)

    # ------------------------------------------------------------ tables and plots
    def to_pandas(self) -> pd.DataFrame:
        """A tidy table: one row per instant (and trajectory), the table of :meth:`save`'s Parquet file.

        Columns ``t``, ``j``, then ``<array>.<component>`` for the state ``x``, the true output
        ``error``, the ``memory``, the output ``u`` and the measurement ``y``, named as in the
        file's metadata (``x.eta``, ``u.w_x``, ``memory.m0``; see ``docs/conventions.md``,
        "Results files"); ``u`` and ``y`` are NaN at the final instant of a sampled run, where
        nothing is applied. A batched solution has a ``trajectory`` column (the flat batch index)
        and ``trial`` (its trial id). :attr:`extras` are not included (the Parquet file of
        ``dqhybrid run`` has them).

        Examples
        --------
        >>> import numpy as np
        >>> from dqhybrid.control import HybridHysteresis
        >>> from dqhybrid.systems import RigidBodyKinematics, simulate
        >>> sol = simulate(RigidBodyKinematics(), HybridHysteresis(1.0, 1.0, 0.3), np.eye(8)[0], 0.05,
        ...                period=0.01, backend="numpy")
        >>> df = sol.to_pandas()
        >>> df.shape, list(df.columns[:4])
        ((6, 33), ['t', 'j', 'x.eta', 'x.mu_x'])
        """
        import pandas as pd

        from dqhybrid.systems._results import tidy_columns

        return pd.DataFrame(tidy_columns(self))

    def plot(self, **kwargs: Any) -> Any:
        """Plot the run (:func:`dqhybrid.plots.plot_solution`; matplotlib is imported only then)."""
        # The one sanctioned upward hook of this layer (see tests/test_layers.py): plots live above.
        return importlib.import_module("dqhybrid.plots.solution").plot_solution(self, **kwargs)

    # ------------------------------------------------------------ hybrid view
    def hybrid_arc(self, index: Any = ()) -> HybridArc:
        """The solution of one trajectory as a :class:`~dqhybrid.hybrid.HybridArc`.

        For a sampled run the arc's state is ``[x, m, u, tau]``: at each sample ``t_k`` a jump from
        ``(x_k, m_k, u_{k-1}, T)`` to ``(x_k, m_{k+1}, u_k, 0)``, then a flow to ``t_{k+1}``
        (``u_{-1} = 0``). Check it with ``check_hybrid_arc(sol.hybrid_arc(), sol.hybrid_system())``.
        """
        if not self.sampled:  # a continuous-time run carries its arc
            return cast(HybridArc, self.arc)
        if self.u.shape[0] != self.t.shape[0] - 1:
            raise ValueError("the hybrid arc needs every sample: simulate with save='all'")
        idx = index if isinstance(index, tuple) else (index,)
        x = self.x[(slice(None),) + idx]
        m = self.memory[(slice(None),) + idx]
        u = self.u[(slice(None),) + idx]
        if x.ndim != 2:
            raise ValueError(f"Expected index to select one trajectory of batch shape {self.batch_shape}")
        K = u.shape[0]
        nu = u.shape[-1]
        t: list[Any] = []
        j: list[int] = []
        s: list[NDArray[np.float64]] = []
        u_prev = np.zeros(nu)
        for k in range(K):
            tau = self.t[k] - self.t[k - 1] if k else self.period
            t += [self.t[k], self.t[k]]
            j += [k, k + 1]
            s += [np.concatenate([x[k], m[k], u_prev, [tau]]), np.concatenate([x[k], m[k + 1], u[k], [0.0]])]
            u_prev = u[k]
        t.append(self.t[K])
        j.append(K)
        s.append(np.concatenate([x[K], m[K], u_prev, [self.t[K] - self.t[K - 1]]]))
        return HybridArc(np.array(t), np.array(j), np.array(s), TerminationCause.T_END)

    def hybrid_system(self, index: Any = ()) -> HybridSystem:
        """The closed loop as a :class:`~dqhybrid.hybrid.HybridSystem` (for :meth:`hybrid_arc`).

        Sampled: state ``[x, m, u, tau]``, flow ``(plant.flow(t, x, u), 0, 0, 1)`` on ``tau <= T``,
        jump on ``tau >= T`` to ``(x, update(t, y_j, m), output(t, y_j, m+), 0)``, where ``y_j`` is the
        ``j``-th recorded measurement (the noise is an input indexed by the sample count).
        """
        if not self.sampled:  # a continuous-time run carries its system
            return cast(HybridSystem, self.system)
        idx = index if isinstance(index, tuple) else (index,)
        ys = self.y[(slice(None),) + idx]
        nx, nm, nu = self.x.shape[-1], self.memory.shape[-1], self.u.shape[-1]
        T = self.period
        plant, controller, reference = self.plant, self.controller, self.reference

        def flow_map(t: float, j: int, s: NDArray[np.float64]) -> NDArray[np.float64]:
            return np.concatenate([plant.flow(t, s[:nx], s[nx + nm : nx + nm + nu]), np.zeros(nm + nu), [1.0]])

        def jump_map(t: float, j: int, s: NDArray[np.float64]) -> NDArray[np.float64]:
            ref = reference.sample(t)
            y = ys[min(int(j), ys.shape[0] - 1)]
            m = np.asarray(controller.update(t, y, s[nx : nx + nm], ref), dtype=np.float64)
            u = np.asarray(controller.output(t, y, m, ref), dtype=np.float64)
            return np.concatenate([s[:nx], m, u, [0.0]])

        return HybridSystem(
            flow_map=flow_map,
            jump_map=jump_map,
            flow_set=lambda t, j, s: T - s[-1],
            jump_set=lambda t, j, s: s[-1] - T,
            state_size=nx + nm + nu + 1,
            name=f"sampled {type(plant).__name__} + {type(controller).__name__}",
        )
