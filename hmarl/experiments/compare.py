"""`hmarl compare`: several experiments over the same seeds, their mean rewards and relative gains.

It plans every experiment (labelled `{experiment}__{kind}`, so its runs are
`DIR/{experiment}__{kind}__{seed}`) with seeds 0..N-1, runs the plan, and reports per experiment the mean
reward over the last `window` episodes with its 95 % interval over seeds (`results.json`), in the order given.
`compare_plan.json` holds what was asked, so that a killed comparison continues with `--resume DIR`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hmarl.errors import ConfigError
from hmarl.experiments import engine
from hmarl.experiments.cluster import RayEngine
from hmarl.experiments.engine import Advance
from hmarl.experiments.plan import Plan
from hmarl.experiments.summary import final_means
from hmarl.files import write_json_atomic
from hmarl.reader import Settings, setting
from hmarl.runs.config import ExperimentConfig, load_experiment
from hmarl.runs.directory import run_label
from hmarl.runs.plan_file import PlanFile
from hmarl.stats import WINDOW, ci95


@dataclass(frozen=True)
class ComparePlan(Settings):
    experiments: tuple[str, ...] = ()
    """The experiment files, as absolute paths; the first is compared with the others."""
    seeds: tuple[int, ...] = setting((0, 1, 2, 3, 4), low=0)
    """The seeds of every experiment."""
    episodes: int = setting(10_000, low=1)
    window: int = setting(WINDOW, low=1)
    """The final episodes averaged per run."""


PLAN_FILE = PlanFile("compare_plan.json", "a comparison", ComparePlan, ("results.json",))
"""What a comparison was asked to do, so that `--resume` continues it as planned."""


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
    def ci95(self) -> float | None:
        return ci95(self.final_means)


def compare(
    configs: Sequence[ExperimentConfig],
    *,
    seeds: Sequence[int],
    episodes: int,
    out: Path,
    window: int = WINDOW,
    workers: int = 2,
    progress: Advance | None = None,
    ray: RayEngine | None = None,
    resume: bool = False,
) -> list[LearnerResult]:
    """Train every configuration with every seed into `out` (over `workers` processes, or as Ray tasks), or
    with `resume` continue the comparison planned there; the result per configuration, in the order given."""
    chosen = plan(configs, seeds=seeds, episodes=episodes, window=window, workers=workers)
    PLAN_FILE.claim(out, chosen, resume=resume)
    runs = Plan(out, tuple((run_label(config), config) for config in configs), chosen.seeds, episodes)
    engine.run(runs.jobs(workers), workers, progress, out, ray)
    window = min(window, episodes)
    results = []
    for label, config in runs.learners:
        curves = runs.curves(label)
        rewards = np.array([curve["reward"] for curve in curves])
        results.append(
            LearnerResult(
                name=config.name,
                final_means=tuple(float(v) for v in final_means(curves, window)),
                curve=tuple(rewards.mean(axis=0).tolist()),
            )
        )
    write_json_atomic(
        out / "results.json",
        {
            "seeds": list(chosen.seeds),
            "episodes": episodes,
            "window": window,
            "learners": [
                {"name": r.name, "mean": r.mean, "ci95": r.ci95, "per_seed": list(r.final_means)}
                for r in results
            ],
        },
    )
    return results


def runs_of(chosen: ComparePlan, out: Path) -> Plan:
    """The comparison's runs, `out/{experiment}__{kind}__{seed}`, in the order its experiments were given."""
    configs = [load_experiment(file) for file in chosen.experiments]
    return Plan(out, tuple((run_label(config), config) for config in configs), chosen.seeds, chosen.episodes)


def plan(
    configs: Sequence[ExperimentConfig], *, seeds: Sequence[int], episodes: int, window: int, workers: int
) -> ComparePlan:
    """A comparison's plan, checked: each experiment once, counts of at least one."""
    if not seeds:
        raise ConfigError("command line", "--seeds", "expected at least one seed")
    if window < 1 or episodes < 1 or workers < 1:
        raise ConfigError("command line", "--window/--episodes/--workers", "each must be at least 1")
    names = [config.name for config in configs]
    repeated = sorted({name for name in names if names.count(name) > 1})
    if repeated:
        raise ConfigError(
            "command line",
            "configs",
            f"the same experiment given twice: {', '.join(repeated)} (compare differs)",
        )
    files = tuple(str(Path(config.file).resolve()) for config in configs)
    return ComparePlan(experiments=files, seeds=tuple(seeds), episodes=episodes, window=window)
