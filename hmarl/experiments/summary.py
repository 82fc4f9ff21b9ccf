"""What a learner's runs say over their seeds, from their episodes.csv files: the paper's measure with its
interval (`hmarl.stats`), the reward's components and how the dialogues went (`learner_summary`)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from hmarl.runs.directory import count_column
from hmarl.stats import ci95

Curves = Sequence[dict[str, np.ndarray]]
"""Each seed's episodes.csv of one learner, one array per column (`hmarl.experiments.plan.Plan.curves`)."""


def component_names(curves: Curves) -> tuple[str, ...]:
    """The reward's components of a learner's runs, in their episodes.csv order (the domain's: the Quiz's are
    correct_answer, terminal, repeated_state, imitation): the columns that have a count column beside them."""
    columns = curves[0]
    return tuple(name for name in columns if name != "reward" and count_column(name) in columns)


def final_means(curves: Curves, window: int) -> np.ndarray:
    """Per seed, the mean reward over the last `window` episodes."""
    return np.array([curve["reward"][-window:].mean() for curve in curves])


def components(curves: Curves, window: int) -> dict[str, dict[str, float]]:
    """Each reward component's mean per episode over the last episodes (mean over seeds), and its share of the
    reward's parts in absolute value."""
    names = component_names(curves)
    means = {name: float(np.mean([c[name][-window:].mean() for c in curves])) for name in names}
    scale = sum(abs(v) for v in means.values()) or 1.0
    return {name: {"mean": value, "share": abs(value) / scale} for name, value in means.items()}


def per_episode(curves: Curves, window: int) -> dict[str, float]:
    """How the dialogues went over the last episodes: exchanges, rounds finished, truncations, then how often
    each event, imitation and repeated state was paid (the Quiz's: correct answers), means per episode over
    seeds."""
    columns = {"length": "length", "rounds_completed": count_column("terminal"), "truncated": "truncated"}
    names = component_names(curves)
    paid = [name for name in names if name not in ("terminal", "imitation", "repeated_state")]
    paid += [name for name in ("imitation", "repeated_state") if name in names]
    columns.update({count_column(name): count_column(name) for name in paid})
    return {
        label: float(np.mean([c[key][-window:].mean() for c in curves])) for label, key in columns.items()
    }


def imitation_rate(curves: Curves, window: int) -> float:
    """Imitations per exchange over the last episodes (mean over seeds)."""
    rates = [c["imitations"][-window:].sum() / max(c["length"][-window:].sum(), 1.0) for c in curves]
    return float(np.mean(rates))


def learner_summary(curves: Curves, window: int) -> dict[str, Any]:
    """One learner's row of a report: the mean over seeds and its interval, each seed's mean, the reward's
    components and how the dialogues went."""
    finals = final_means(curves, window)
    return {
        "mean": float(finals.mean()),
        "ci95": ci95(list(finals)),
        "seeds": [float(v) for v in finals],
        "components": components(curves, window),
        "per_episode": per_episode(curves, window),
    }
