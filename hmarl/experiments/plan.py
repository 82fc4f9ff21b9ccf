"""What an experiment runs: learners, each a configuration under a label, trained with the same seeds.

A `Plan` names every run directory one way, `ROOT/{label}__{seed}` (`hmarl.runs.directory.seed_run`), splits
each learner's seeds into the jobs an engine runs (`hmarl.experiments.engine`), counts the episodes its runs
have done, and reads what they wrote (`hmarl.runs.directory.read_episodes`). `compare`, `reproduce` and
`study` each build one.

A view's plan file (`reproduce_plan.json`, `study_plan.json`, `compare_plan.json`) holds what it was asked to
do, so that `--resume DIR` continues it as planned, through the one `hmarl.runs.plan_file.PlanFile`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hmarl.runs import checkpoints
from hmarl.runs.config import ExperimentConfig
from hmarl.runs.directory import read_episodes, seed_run


@dataclass(frozen=True)
class Job:
    """One task of an engine: a configuration, a group of its seeds, the episodes, the seeds' run directories
    (as text, so that a job travels to a worker process or a Ray node as it is)."""

    config: ExperimentConfig
    seeds: tuple[int, ...]
    episodes: int
    runs: tuple[str, ...]


@dataclass(frozen=True)
class Plan:
    """Every learner (a label and its configuration) with every seed for `episodes` episodes, into `root`."""

    root: Path
    learners: tuple[tuple[str, ExperimentConfig], ...]
    seeds: tuple[int, ...]
    episodes: int

    def run(self, label: str, seed: int) -> Path:
        return seed_run(self.root, label, seed)

    def jobs(self, workers: int) -> list[Job]:
        """Each learner's seeds in one group per worker, in the learners' order."""
        return [
            Job(config, group, self.episodes, tuple(str(self.run(label, seed)) for seed in group))
            for label, config in self.learners
            for group in groups(self.seeds, workers)
        ]

    def total(self) -> int:
        return len(self.learners) * len(self.seeds) * self.episodes

    def done(self) -> int:
        """Episodes the runs have done by their last checkpoints (a resumed experiment's progress)."""
        runs = (self.run(label, seed) for label, _ in self.learners for seed in self.seeds)
        return sum((checkpoints.latest_episode(run) or 0) if run.is_dir() else 0 for run in runs)

    def curves(self, label: str) -> list[dict[str, np.ndarray]]:
        """Each seed's episodes.csv of one learner, in the seeds' order, one array per column."""
        return [read_episodes(self.run(label, seed)) for seed in self.seeds]


def groups(seeds: Sequence[int], workers: int) -> list[tuple[int, ...]]:
    """Seeds split into consecutive groups, one worker's task each: one group per worker, so that the learners
    whose runs take longest (the neural ones) are spread over every worker, not queued behind one."""
    size = -(-len(seeds) // max(1, min(workers, len(seeds))))
    return [tuple(seeds[start : start + size]) for start in range(0, len(seeds), size)]
