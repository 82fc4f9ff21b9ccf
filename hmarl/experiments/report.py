"""What the experiments' reports share: a figure saved whole or not at all, and a gain as the tables write it."""

from __future__ import annotations

from pathlib import Path
from typing import Any


def pyplot() -> Any:
    """matplotlib's pyplot on the Agg backend (files only: no screen is needed), imported when a figure is made."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(figure: Any, path: Path) -> None:
    """Write a matplotlib figure to `path` through a temporary file, then close it."""
    temporary = path.with_name(f".{path.name}.tmp.png")
    figure.savefig(temporary)
    pyplot().close(figure)
    temporary.replace(path)


def gain_text(gain: dict[str, Any] | None) -> str:
    """`+12.3 % (+4.5 to +20.1)`: a `paired_gain` with its interval, or without one for a single seed."""
    if gain is None:
        return ""
    if gain["interval"] is None:
        return f"{gain['value']:+.1f} %"
    low, high = gain["interval"]
    return f"{gain['value']:+.1f} % ({low:+.1f} to {high:+.1f})"
