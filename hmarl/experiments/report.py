"""What the reports share (results.md, study.md, a user study's report.md): a markdown table, an interval and
a gain as the tables write them, and the reward's components as cells."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any


def spread_text(ci95: float | None) -> str:
    """`+- 3.78`: a 95 % interval's half-width, or `(one seed)` where there is none."""
    return "(one seed)" if ci95 is None else f"+- {ci95:.2f}"


def gain_text(gain: dict[str, Any] | None) -> str:
    """`+12.3 % (+4.5 to +20.1)`: a `paired_gain` with its interval, or without one for a single seed; with
    a study's comparison (`hmarl.stats.compare`) the difference in reward after it, `[+2.10]`."""
    if gain is None:
        return ""
    points = f" [{gain['difference']:+.2f}]" if "difference" in gain else ""
    if gain["interval"] is None:
        return f"{gain['value']:+.1f} %{points}"
    low, high = gain["interval"]
    return f"{gain['value']:+.1f} % ({low:+.1f} to {high:+.1f}){points}"


def component_names(learners: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """The reward's components, as the first learner's summary (`learner_summary`) lists them."""
    return list(next(iter(learners.values()))["components"])


def component_cells(
    components: Mapping[str, Mapping[str, float]], names: Sequence[str], *, shares: bool
) -> list[str]:
    """A learner's mean reward per episode from each component, with its share of the parts' absolute sum."""
    return [
        f"{components[name]['mean']:+.2f}" + (f" ({components[name]['share']:.0%})" if shares else "")
        for name in names
    ]
