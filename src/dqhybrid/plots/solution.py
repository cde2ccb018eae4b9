r"""The plot of a :class:`dqhybrid.systems.Solution` (what ``Solution.plot()`` draws).

Two panels over time: the scalar part ``eta`` of the pose error (true, and
measured at the samples) and the controller's memory (its switches), the
python-control pattern of a result that plots itself. See
``docs/conventions.md``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from dqhybrid.systems import Solution

__all__ = ["plot_solution"]


def plot_solution(
    solution: Solution, ax: Any = None, *, trajectory: Any = None, label: str | None = None
) -> dict[str, Any]:
    """Plot ``eta`` of the pose error and the memory of a solution over time.

    Parameters
    ----------
    solution : dqhybrid.systems.Solution
    ax : sequence of two matplotlib Axes, optional
        Drawn into (``eta``, memory); by default a new figure with two rows.
    trajectory : int or tuple, optional
        Which trajectory of a batched solution (required when it has a batch axis).
    label : str, optional
        Legend label of the true ``eta``.

    Returns
    -------
    dict
        The artists by role: ``"eta"``, ``"eta_measured"`` (None without
        measurements), ``"memory"``, and ``"axes"``.
    """
    from matplotlib.axes import Axes

    if not hasattr(solution, "error") or not hasattr(solution, "memory"):
        raise TypeError(f"Expected solution to be a dqhybrid.systems.Solution, got {type(solution).__name__}")
    if solution.batch_shape:
        if trajectory is None:
            raise ValueError(f"Expected trajectory= to pick one of the batch {solution.batch_shape}")
        solution = solution[trajectory]
    if ax is None:
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(2, 1, sharex=True, figsize=(8.0, 4.5), layout="constrained")
    if len(ax) != 2 or not all(isinstance(a, Axes) for a in ax):
        raise TypeError("Expected ax to be two matplotlib Axes (eta, memory) or None")
    t = np.asarray(solution.t)
    eta = np.asarray(solution.error)[:, 0]
    (line,) = ax[0].plot(t, eta, color="tab:blue", lw=1.2, label=label or "eta (true)")
    measured = None
    y = np.asarray(solution.y)
    if y.shape[0]:
        measured = ax[0].plot(t[: y.shape[0]], y[:, 0], ".", color="tab:gray", ms=2, alpha=0.5, label="eta (measured)")[
            0
        ]
    ax[0].axhline(0.0, color="k", lw=0.5)
    ax[0].set_ylabel("eta of x_d* x")
    # off the data: to the right of the axes (a tight or constrained layout makes room for it)
    ax[0].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize="small", frameon=False)
    mem = np.asarray(solution.memory)
    if solution.sampled:  # memory[k + 1] is held over [t_k, t_{k+1}); memory[0] before the first sample
        (mline,) = ax[1].step(t[:-1], mem[1:, 0], where="post", color="tab:red", lw=1.2)
    else:
        (mline,) = ax[1].plot(t, mem[:, 0], color="tab:red", lw=1.2)
    ax[1].set_ylabel("memory")
    ax[1].set_xlabel("t (s)")
    return {"eta": line, "eta_measured": measured, "memory": mline, "axes": ax}
