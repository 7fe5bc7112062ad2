"""One look for every report figure: fonts, colors, the source note, saving PNG and SVG.

Figures are matplotlib ``Figure`` objects on an Agg canvas, made without pyplot (no figure
manager, no backend switch; matplotlib is imported once per process, with this module). Each
figure is drawn once and written twice into ``figures/``: ``<name>.png`` (150 dpi, inlined in
report.html) and ``<name>.svg`` (text kept as text, for papers). Subjects keep one color (and
one marker) across all figures; features keep one color too.

Two settings keep a drawing at the cost of its data: titles sit at a fixed height
(``axes.titley``; matplotlib otherwise measures every tick label of the axes to place each
title, and no figure here has ticks above its axes, so the picture is the same), and margins
are fixed (no layout engine).
"""

from __future__ import annotations

import textwrap
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib as mpl
import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.text import Text

from ..records.features import FEATURE_NAMES
from .figure_file import FigureFile

PNG_DPI = 150
STYLE: dict[str, Any] = {
    "font.family": "DejaVu Sans",
    "font.size": 9,
    "axes.titlesize": 9.5,
    "axes.labelsize": 9,
    "legend.fontsize": 8,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.5,
    "lines.linewidth": 1.4,
    "legend.frameon": False,
    "svg.fonttype": "none",
    "svg.hashsalt": "prefex",  # the same SVG for the same figure (ids are hashes otherwise)
    "figure.dpi": 100,
    "axes.titley": 1.0,
}
SUBJECT_COLORS = (
    "#1f77b4",
    "#d62728",
    "#2ca02c",
    "#9467bd",
    "#ff7f0e",
    "#17becf",
    "#8c564b",
    "#e377c2",
    "#bcbd22",
    "#7f7f7f",
)
FEATURE_COLORS = dict(
    zip(
        FEATURE_NAMES,
        ("#08306b", "#2171b5", "#6baed6", "#a50f15", "#ef3b2c", "#fc9272"),
        strict=True,
    )
)
SUBJECT_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "<", ">", "*")
INITIAL_COLOR = "0.55"
#: PNG compression: zlib level 6 (PIL's default) costs a fifth of a simple figure's time for
#: files about 10 % smaller than level 3.
PNG_OPTIONS: dict[str, Any] = {"compress_level": 3}


def subject_color(index: int) -> str:
    return SUBJECT_COLORS[index % len(SUBJECT_COLORS)]


def subject_marker(index: int) -> str:
    return SUBJECT_MARKERS[index % len(SUBJECT_MARKERS)]


@contextmanager
def styled() -> Iterator[None]:
    with mpl.rc_context(STYLE):  # type: ignore[arg-type]
        yield


@dataclass(frozen=True)
class Margins:
    """Space around and between the axes grid, in inches (spaces: fractions of an axis).

    Fixed margins instead of a layout engine: constrained layout measures every tick label
    again for each saved format and costs two to three times the drawing itself.
    """

    left_in: float = 0.75
    right_in: float = 0.2
    bottom_in: float = 0.75
    top_in: float = 0.35
    wspace: float = 0.3
    hspace: float = 0.45


def new_figure(
    width_in: float,
    height_in: float,
    rows: int = 1,
    columns: int = 1,
    margins: Margins = Margins(),
    **options: Any,
) -> tuple[Figure, np.ndarray]:
    """A figure and its axes as a (rows, columns) array, laid out with ``margins``."""
    figure = Figure(figsize=(width_in, height_in))
    FigureCanvasAgg(figure)
    axes = figure.subplots(rows, columns, squeeze=False, **options)
    figure.subplots_adjust(
        left=margins.left_in / width_in,
        right=1.0 - margins.right_in / width_in,
        bottom=margins.bottom_in / height_in,
        top=1.0 - margins.top_in / height_in,
        wspace=margins.wspace,
        hspace=margins.hspace,
    )
    return figure, axes


def hide_unused(axes: np.ndarray, used: int) -> None:
    """Hide the grid's axes after the first ``used`` (row-major)."""
    for ax in axes.ravel()[used:]:
        ax.set_visible(False)


def grid_shape(count: int, max_columns: int = 4) -> tuple[int, int]:
    columns = max(1, min(max_columns, count))
    return -(-count // columns), columns


def legend_right(figure: Figure, ax: Axes, width_in: float) -> None:
    """The axes' legend in the figure's right margin of ``width_in`` inches, at the top."""
    left = 1.0 - (width_in - 0.05) / figure.get_figwidth()
    figure.legend(*ax.get_legend_handles_labels(), loc="upper left", bbox_to_anchor=(left, 0.98))


def add_source(figure: Figure, sources: Sequence[str]) -> None:
    """A small grey line at the bottom naming the files the figure was drawn from (leave
    about 0.25 in of bottom margin below the x labels for it)."""
    source_text(figure, sources)


def source_text(figure: Figure, sources: Sequence[str] = (), artist: Text | None = None) -> Text:
    """Create (or, given ``artist``, update) the figure's source note."""
    names = ", ".join(sources) if sources else "no file"
    text = textwrap.shorten(f"Source: {names}", width=420, placeholder=" ...")
    wrapped = "\n".join(textwrap.wrap(text, width=int(figure.get_figwidth() * 19)))
    if artist is not None:
        artist.set_text(wrapped)
        return artist
    return figure.text(0.006, 0.006, wrapped, fontsize=5.5, color="0.45", ha="left", va="bottom")


def write(figure: Figure, directory: Path, name: str) -> tuple[Path, Path]:
    """The figure as ``name.png`` and ``name.svg`` in ``directory``; the figure stays usable
    (a reused canvas is redrawn with the next subject's data)."""
    directory.mkdir(parents=True, exist_ok=True)
    png, svg = directory / f"{name}.png", directory / f"{name}.svg"
    figure.savefig(png, dpi=PNG_DPI, pil_kwargs=PNG_OPTIONS)
    figure.savefig(svg)
    return png, svg


def save(figure: Figure, directory: Path, name: str, title: str, caption: str) -> FigureFile:
    """Write the figure (:func:`write`). It is not cleared afterwards: no pyplot holds it, so
    it goes with its last reference, while ``Figure.clear`` rebuilds every axes empty first
    (about 7 % of the drawing time)."""
    png, svg = write(figure, directory, name)
    return FigureFile(name, title, caption, png, svg)
