r"""The figure registry: each experiment's figures by its name, and the functions that render them.

:data:`FIGURES` holds a :class:`FigureSet` per experiment, registered once by the experiment's
name with :func:`register_figures` (``(stem, draw[, caption])``, ``draw(result, fig=None) ->
(fig, artists)``, and an optional ``animate``); :func:`render_all` draws every figure of a
reproduction and saves each as PNG and SVG (:func:`save_figure`); :func:`figure_captions` and
:func:`n_figures` serve the report and the progress bar. The figures themselves live in the
sections' modules (:mod:`~dqhybrid.plots.paper`, :mod:`~dqhybrid.plots.dynamics`,
:mod:`~dqhybrid.plots.tracking`, :mod:`~dqhybrid.plots.torque`), which register into this one; it
imports none of them. See ``docs/reproduction.md`` and ``docs/conventions.md``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from matplotlib.figure import Figure

from dqhybrid.params import Registry

if TYPE_CHECKING:
    from dqhybrid.experiments.paper import ExperimentResult

__all__ = [
    "FIGURES",
    "FigureSet",
    "MeasuredFigure",
    "register_figures",
    "figure_captions",
    "n_figures",
    "save_figure",
    "render_all",
]


@dataclass(frozen=True)
class MeasuredFigure:
    """A figure drawn from ``result.measured[key]`` instead of the result's series.

    :func:`render_all` draws it whenever the result holds that measurement, also when the result
    has no series (an experiment whose runs kept only their statistics); every other figure is
    drawn from the series, so only when there are some. Calling it calls ``draw``.

    Attributes
    ----------
    key : str
        The entry of ``result.measured`` it draws (``"sensitivity"``).
    draw : callable
        ``draw(result, fig=None) -> (fig, artists)``.

    Examples
    --------
    >>> f = MeasuredFigure("sensitivity", lambda res, fig=None: (fig, []))
    >>> f.key, f(None)
    ('sensitivity', (None, []))
    """

    key: str
    draw: Callable[..., tuple[Figure, Any]]

    def __post_init__(self) -> None:
        if not isinstance(self.key, str) or not self.key:
            raise TypeError(f"Expected the key of result.measured as a non-empty str, got {self.key!r}")
        if not callable(self.draw):
            raise TypeError(f"Expected a draw function draw(result, fig=None), got {self.draw!r}")

    def __call__(self, res: ExperimentResult, fig: Figure | None = None) -> tuple[Figure, Any]:
        return self.draw(res, fig)


@dataclass(frozen=True)
class FigureSet:
    """The figures of one experiment.

    Attributes
    ----------
    experiment : str
        The experiment's registered name (:data:`dqhybrid.experiments.paper.EXPERIMENTS`).
    figures : tuple of (str, callable)
        ``(file stem, draw)``; ``draw(result, fig=None) -> (fig, artists)``.
    animate : callable or None
        ``animate(result, out_dir) -> list of paths``: animations of its runs (full runs only).
    captions : dict of str -> str
        One line per figure stem saying what to see in it (shown under the figure in the report).
    animation_caption : str
        The caption of each animation; ``{law}`` is replaced by the run's name (the GIF's stem
        after ``EXPERIMENT_``).
    """

    experiment: str
    figures: tuple[tuple[str, Callable[..., tuple[Figure, Any]]], ...]
    animate: Callable[[ExperimentResult, Path], list[Path]] | None = None
    captions: Mapping[str, str] = field(default_factory=dict)
    animation_caption: str = ""

    def caption(self, path: str | Path) -> str:
        """The caption of one of its files (``stem.png``, ``stem.svg`` or an animation's ``.gif``); ``""`` if none."""
        p = Path(path)
        if p.suffix == ".gif":
            law = p.stem.removeprefix(f"{self.experiment}_")
            return self.animation_caption.format(law=law) if self.animation_caption else ""
        return self.captions.get(p.stem, "")


#: The figures of each experiment, by the experiment's registered name.
FIGURES = Registry("figure set")


def register_figures(
    experiment: str,
    *figures: tuple[str, Callable[..., tuple[Figure, Any]]] | tuple[str, Callable[..., tuple[Figure, Any]], str],
    animate: Callable[[ExperimentResult, Path], list[Path]] | None = None,
    animation_caption: str = "",
) -> FigureSet:
    """Register the figures of ``experiment`` once: ``(stem, draw[, caption])``, and an optional ``animate``.

    ``caption`` is one line saying what to see in the figure; the report shows it under the
    figure. A ``draw`` that reads ``result.measured`` rather than the series is wrapped in a
    :class:`MeasuredFigure`. ``animation_caption`` is the caption of every animation ``animate`` writes
    (``{law}``: the run's name). Returns the :class:`FigureSet`; ``FIGURES.unregister(experiment)``
    removes it.

    Examples
    --------
    >>> fs = register_figures("demo", ("demo_eta", lambda res, fig=None: (fig, []), "eta goes to 1."))
    >>> [stem for stem, _ in FIGURES["demo"].figures], FIGURES["demo"].caption("figures/demo_eta.png")
    (['demo_eta'], 'eta goes to 1.')
    >>> FIGURES.unregister("demo")
    """
    for f in figures:
        if not (
            isinstance(f, tuple)
            and len(f) in (2, 3)
            and isinstance(f[0], str)
            and callable(f[1])
            and (len(f) == 2 or isinstance(f[2], str))
        ):
            raise TypeError(f"Expected (file stem, draw function) pairs or (stem, draw, caption), got {f!r}")
    captions = {f[0]: f[2] for f in figures if len(f) == 3}
    pairs = tuple((f[0], f[1]) for f in figures)
    return FIGURES.register(FigureSet(experiment, pairs, animate, captions, animation_caption), name=experiment)


def figure_captions(figures: Mapping[str, Iterable[str]]) -> dict[str, str]:
    """``{file: caption}`` of the files :func:`render_all` returned (``{experiment: [files]}``)."""
    out = {}
    for name, files in figures.items():
        fs = FIGURES.get(name)
        for f in files:
            out[f] = fs.caption(f) if fs is not None else ""
    return out


def n_figures(names: Iterable[str]) -> int:
    """How many figures :func:`render_all` draws at most for the experiments ``names`` (progress bars)."""
    return sum(len(FIGURES[n].figures) for n in names if n in FIGURES)


def save_figure(
    fig: Figure, out_dir: str | Path, stem: str, formats: Sequence[str] = ("png", "svg"), dpi: float = 110
) -> list[Path]:
    """Save ``fig`` as ``out_dir/stem.<fmt>`` for each format; returns the paths."""
    out_dir = Path(out_dir)
    paths = []
    for fmt in formats:
        p = out_dir / f"{stem}.{fmt}"
        fig.savefig(p, dpi=dpi)
        paths.append(p)
    return paths


def render_all(
    results: Mapping[str, ExperimentResult],
    out_dir: str | Path,
    *,
    animations: bool = False,
    root: str | Path | None = None,
    on_figure: Callable[[], object] | None = None,
    formats: Sequence[str] = ("png", "svg"),
) -> dict[str, list[str]]:
    """Draw and save every figure of a reproduction.

    Returns ``{experiment: [paths relative to root]}`` (``root`` defaults to
    ``out_dir``'s parent). A figure is drawn from the result's series, a
    :class:`MeasuredFigure` from its ``measured[key]`` (with or without series);
    a result without what a figure reads gets no such figure, and a figure
    that finds a series missing is skipped unless the result's status is "ok"
    (then its ``KeyError`` is a bug and is raised).
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    root = out_dir.parent if root is None else Path(root)
    made = {}
    for name, res in results.items():
        paths = []
        figure_set = FIGURES.get(name)
        for stem, fn in figure_set.figures if figure_set is not None else ():
            needs = fn.key if isinstance(fn, MeasuredFigure) else None  # None: the series
            if not res.series and (needs is None or not res.measured.get(needs)):
                continue
            try:
                fig, _ = fn(res)
            except KeyError:
                if res.status == "ok":  # a complete experiment lacks what its figure reads: a bug, not a gap
                    raise
                continue  # a series this figure needs was not produced (partial experiment)
            paths += save_figure(fig, out_dir, stem, formats)
            if on_figure:
                on_figure()
        if animations and figure_set is not None and figure_set.animate is not None and res.series:
            paths += figure_set.animate(res, out_dir)
        made[name] = [str(p.relative_to(root)) for p in paths]
    return made
