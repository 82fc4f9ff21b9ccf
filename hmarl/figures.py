"""Every figure of hmarl is drawn with matplotlib on its Agg backend (files only: no screen is needed) and
written whole or not at all (`hmarl.files.write_atomic`)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hmarl.files import write_atomic


def pyplot() -> Any:
    """matplotlib's pyplot on the Agg backend, imported when a figure is made."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(figure: Any, path: Path, *, dpi: float | None = None) -> None:
    """Write a matplotlib figure to `path` as a PNG through a temporary file (at `dpi`, or the figure's own),
    then close it."""
    write_atomic(path, lambda stream: figure.savefig(stream, format="png", dpi=dpi or "figure"))
    pyplot().close(figure)
