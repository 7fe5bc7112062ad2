"""A rendered figure as a report refers to it; no matplotlib (the figure planners import it)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class FigureFile:
    """One rendered figure: its name (file stem), title and caption, and its two files."""

    name: str
    title: str
    caption: str
    png: Path
    svg: Path
