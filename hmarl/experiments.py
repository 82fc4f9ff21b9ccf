"""Comparing learners over seeds: the paper's Figure 2 measure, mean reward over the last 1000 episodes.

Each (learner, seed) run is an independent `hmarl.training.train`; runs go to worker processes and come back in
a fixed order, so the table does not depend on how many workers ran them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hmarl.config import ExperimentConfig, load_experiment
from hmarl.files import write_json_atomic
from hmarl.training import train

# Two-sided 95 % critical values of Student's t for 1 to 30 degrees of freedom.
_T95 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145, 2.131,
        2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042)  # fmt: skip


def ci95(values: Sequence[float]) -> float:
    """Half-width of the 95 % confidence interval of the mean (Student's t; normal past 30 samples)."""
    if len(values) < 2:
        return float("nan")
    critical = _T95[len(values) - 2] if len(values) - 1 <= len(_T95) else 1.96
    return critical * float(np.std(values, ddof=1)) / math.sqrt(len(values))


@dataclass(frozen=True)
class LearnerResult:
    name: str
    final_means: tuple[float, ...]
    """Per seed, the mean reward over the last `window` episodes."""
    curve: tuple[float, ...]
    """Mean over seeds of the reward of each episode."""

    @property
    def mean(self) -> float:
        return float(np.mean(self.final_means))

    @property
    def ci95(self) -> float:
        return ci95(self.final_means)


def _run(job: tuple[str, int, int, str, int]) -> tuple[float, list[float]]:
    config_file, seed, episodes, out, window = job
    result = train(load_experiment(config_file), out=Path(out), episodes=episodes, seed=seed)
    return result.mean_last(window), result.rewards.tolist()


def compare(
    configs: Sequence[ExperimentConfig],
    *,
    seeds: Sequence[int],
    episodes: int,
    out: Path,
    window: int = 1000,
    workers: int = 2,
) -> list[LearnerResult]:
    """Train every configuration with every seed; the result per configuration, in the order given."""
    window = min(window, episodes)
    jobs = [
        (config.file, seed, episodes, str(out / f"{config.name}__{config.agent.kind}__{seed}"), window)
        for config in configs
        for seed in seeds
    ]
    if workers > 1:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            outcomes = list(pool.map(_run, jobs))
    else:
        outcomes = [_run(job) for job in jobs]
    results = []
    for number, config in enumerate(configs):
        mine = outcomes[number * len(seeds) : (number + 1) * len(seeds)]
        results.append(
            LearnerResult(
                name=config.name,
                final_means=tuple(final for final, _ in mine),
                curve=tuple(np.mean([curve for _, curve in mine], axis=0).tolist()),
            )
        )
    write_json_atomic(
        out / "results.json",
        {
            "seeds": list(seeds),
            "episodes": episodes,
            "window": window,
            "learners": [
                {"name": r.name, "mean": r.mean, "ci95": r.ci95, "per_seed": list(r.final_means)}
                for r in results
            ],
        },
    )
    return results


def gain(learner: LearnerResult, baseline: LearnerResult) -> float:
    """The relative gain of `learner` over `baseline` in percent, as the paper's +27 % and +8 %."""
    return 100.0 * (learner.mean - baseline.mean) / abs(baseline.mean)
