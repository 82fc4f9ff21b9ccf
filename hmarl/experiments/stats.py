"""The statistics every experiment reports over its seeds: the paper's measure and its intervals.

Section 4 reports the mean reward over the last 1000 episodes and the joint learner's relative gains (+27 %,
+8 %). Per learner: the mean over seeds of each seed's mean over the window, with a 95 % Student's-t interval
over seeds (`ci95`); the reward's components and how the dialogues went (`components`, `per_episode`). Per
comparison: the relative gain 100 (J - B) / |B| and its 95 % paired-bootstrap interval (`paired_gain`: the seed
fixes the user, so both learners met the same users).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from hmarl.runs.directory import count_column

WINDOW = 1000
"""Section 4: "Results from the last 1000 episodes"."""


def component_names(curves: Curves) -> tuple[str, ...]:
    """The reward's components of a learner's runs, in their episodes.csv order (the domain's: the Quiz's are
    correct_answer, terminal, repeated_state, imitation): the columns that have a count column beside them."""
    columns = curves[0]
    return tuple(name for name in columns if name != "reward" and count_column(name) in columns)


# Two-sided 95 % critical values of Student's t for 1 to 30 degrees of freedom.
_T95 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145, 2.131,
        2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042)  # fmt: skip

Curves = Sequence[dict[str, np.ndarray]]
"""Each seed's episodes.csv of one learner, one array per column (`hmarl.experiments.plan.Plan.curves`)."""


def ci95(values: Sequence[float]) -> float | None:
    """Half-width of the 95 % confidence interval of the mean (Student's t; normal past 30 samples); None for
    fewer than two values."""
    if len(values) < 2:
        return None
    critical = _T95[len(values) - 2] if len(values) - 1 <= len(_T95) else 1.96
    return critical * float(np.std(values, ddof=1)) / math.sqrt(len(values))


def final_means(curves: Curves, window: int) -> np.ndarray:
    """Per seed, the mean reward over the last `window` episodes."""
    return np.array([curve["reward"][-window:].mean() for curve in curves])


def gain(learner: float, baseline: float) -> float:
    """The relative gain of a mean reward over a baseline's in percent, as the paper's +27 % and +8 %."""
    return 100.0 * (learner - baseline) / abs(baseline)


def paired_gain(joint: np.ndarray, baseline: np.ndarray, samples: int) -> dict[str, Any]:
    """The relative gain 100 (J - B) / |B| of the mean rewards, and its 95 % paired-bootstrap interval: seeds are
    resampled with replacement, the same seeds for both learners. Every comparison draws the same resamples, so
    an interval depends only on the two learners' runs, not on what else was compared before it (`hmarl
    reproduce` and `hmarl study` give one interval for the same runs, and studies merge)."""
    rng = np.random.default_rng(0)
    value = 100.0 * (joint.mean() - baseline.mean()) / abs(baseline.mean())
    if len(joint) < 2:
        return {"value": float(value), "ci95": None, "interval": None}
    picks = rng.integers(len(joint), size=(samples, len(joint)))
    resampled = (
        100.0
        * (joint[picks].mean(axis=1) - baseline[picks].mean(axis=1))
        / np.abs(baseline[picks].mean(axis=1))
    )
    low, high = np.percentile(resampled, [2.5, 97.5])
    return {"value": float(value), "ci95": float((high - low) / 2), "interval": [float(low), float(high)]}


def paired_ratio(numerator: np.ndarray, denominator: np.ndarray, samples: int) -> dict[str, Any]:
    """The ratio of two learners' mean rewards (hand-coded / verbal-only beside the paper's implied 1.18) and its
    95 % paired-bootstrap interval, on the resamples `paired_gain` draws."""
    rng = np.random.default_rng(0)
    value = float(numerator.mean() / denominator.mean())
    if len(numerator) < 2:
        return {"value": value, "interval": None}
    picks = rng.integers(len(numerator), size=(samples, len(numerator)))
    resampled = numerator[picks].mean(axis=1) / denominator[picks].mean(axis=1)
    low, high = np.percentile(resampled, [2.5, 97.5])
    return {"value": value, "interval": [float(low), float(high)]}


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
