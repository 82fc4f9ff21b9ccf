"""Comparing learners over seeds: the paper's Figure 2 measure, mean reward over the last 1000 episodes.

Each (learner, seed) run goes into its own run directory. A worker process trains K seeds of one learner together
(`hmarl.training.continue_together`: in lock-step, a neural learner's updates batched), each seed exactly as it
would alone; a learner's seeds are split into one group per worker. The engine is a process pool on this machine,
or Ray (`hmarl.distributed`: the same jobs as tasks on a cluster, retried from their checkpoints when a node is
lost). Results are read back in a fixed order, so the table does not depend on how many workers ran them. Ctrl-C
stops every running worker at the end of its episode, with a checkpoint (each run can then be resumed), and
starts no other.
"""

from __future__ import annotations

import ctypes
import math
import multiprocessing
import os
import signal
import sys
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hmarl.config import ExperimentConfig
from hmarl.distributed import RayEngine
from hmarl.distributed import run as run_on_ray
from hmarl.errors import ConfigError
from hmarl.executor import EpisodeStats
from hmarl.files import write_json_atomic
from hmarl.runs import prepare, read_rewards
from hmarl.training import continue_together

# Two-sided 95 % critical values of Student's t for 1 to 30 degrees of freedom.
_T95 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145, 2.131,
        2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042)  # fmt: skip

Progress = Callable[[int], None]
"""Called in the parent process with a number of episodes just finished by some worker."""
_REPORT_EVERY = 20
_EXISTING = "choose another --out, or continue that run alone with hmarl train --resume {run}"


def ci95(values: Sequence[float]) -> float | None:
    """Half-width of the 95 % confidence interval of the mean (Student's t; normal past 30 samples); None for
    fewer than two values."""
    if len(values) < 2:
        return None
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
    def ci95(self) -> float | None:
        return ci95(self.final_means)


class Stopped(Exception):
    """A comparison stopped by Ctrl-C: the runs finished, and the stopped ones' checkpoints, are in `out`."""

    def __init__(self, out: Path) -> None:
        self.out = out
        super().__init__(f"stopped; the runs and the stopped runs' checkpoints are in {out}")


_queue: Any = None
_stop: Any = None
_here: Progress | None = None
"""With one worker, the jobs run in this process: progress is reported to it directly."""


def _worker_start(queue: Any, stop: Any, parent: int) -> None:
    """In each worker: Ctrl-C is the parent's to handle; the parent's `stop` event ends a run gracefully; and
    the worker dies with its parent (a SIGKILLed study leaves no worker training on, holding its runs)."""
    global _queue, _stop
    _queue, _stop = queue, stop
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _die_with(parent)


def _die_with(parent: int) -> None:
    """Ask Linux to SIGKILL this process when its parent ends (elsewhere, nothing is asked)."""
    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        return
    if os.getppid() != parent:  # the parent ended before the request was made
        os._exit(1)


def _report(done: int, stats: EpisodeStats) -> None:
    if done % _REPORT_EVERY:
        return
    if _queue is not None:
        _queue.put(_REPORT_EVERY)
    elif _here is not None:
        _here(_REPORT_EVERY)


Job = tuple[ExperimentConfig, tuple[int, ...], int, tuple[str, ...]]
"""One worker's task: a configuration, its seeds, episodes, and the seeds' run directories."""


def _continue(job: Job) -> list[bool]:
    """Per run, whether it was stopped before its end."""
    config, seeds, episodes, outs = job
    if _stop is not None and _stop.is_set():  # queued before the stop: never started
        return [True for _ in seeds]
    asked = None if _stop is None else _stop.is_set
    return continue_together(
        config, seeds=seeds, runs=[Path(out) for out in outs], episodes=episodes,
        on_episode=_report, should_stop=asked,
    )  # fmt: skip


def run_jobs(
    jobs: Sequence[Job],
    workers: int,
    progress: Progress | None,
    out: Path,
    ray: RayEngine | None = None,
) -> None:
    """Run the jobs, each run directory continued where it stands (`hmarl.training.continue_together`: a new
    one started, a killed one resumed from its checkpoint, a finished one kept), over `workers` processes or as
    Ray tasks (`ray`); Ctrl-C stops them at the end of their episodes, raising `Stopped`."""
    if ray is not None:
        stopped = run_on_ray(jobs, ray, progress, out)  # imports Ray: only when it is asked for
    else:
        stopped = _run_all(list(jobs), workers, progress, out)
    if any(flag for flags in stopped for flag in flags):
        raise Stopped(out)


def groups(seeds: Sequence[int], workers: int) -> list[tuple[int, ...]]:
    """A learner's seeds split into consecutive groups, one worker's task each: one group per worker, so that
    the learners whose runs take longest (the neural ones) are spread over every worker, not queued behind
    one."""
    size = -(-len(seeds) // max(1, min(workers, len(seeds))))
    return [tuple(seeds[start : start + size]) for start in range(0, len(seeds), size)]


def compare(
    configs: Sequence[ExperimentConfig],
    *,
    seeds: Sequence[int],
    episodes: int,
    out: Path,
    window: int = 1000,
    workers: int = 2,
    progress: Progress | None = None,
    ray: RayEngine | None = None,
) -> list[LearnerResult]:
    """Train every configuration with every seed (over `workers` processes, or as Ray tasks); the result per
    configuration, in the order given."""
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
    window = min(window, episodes)
    seeds = list(seeds)
    jobs: list[Job] = [
        (config, group, episodes, tuple(str(_run_directory(out, config, seed)) for seed in group))
        for config in configs
        for group in groups(seeds, workers)
    ]
    for job in jobs:  # every run directory checked before any training starts
        for run in job[3]:
            prepare(Path(run), replace=False, existing=_EXISTING.format(run=run)).release()
    run_jobs(jobs, workers, progress, out, ray)
    results = []
    for config in configs:
        curves = np.array(
            [read_rewards(_run_directory(out, config, seed) / "episodes.csv") for seed in seeds]
        )
        results.append(
            LearnerResult(
                name=config.name,
                final_means=tuple(float(v) for v in curves[:, -window:].mean(axis=1)),
                curve=tuple(curves.mean(axis=0).tolist()),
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


def _run_directory(out: Path, config: ExperimentConfig, seed: int) -> Path:
    return out / f"{config.name}__{config.agent.kind}__{seed}"


def _run_all(jobs: list[Job], workers: int, progress: Progress | None, out: Path) -> list[list[bool]]:
    global _here
    if workers == 1:
        outcomes = []
        _here = progress
        try:
            for job in jobs:
                outcome = _continue(job)
                outcomes.append(outcome)
                if any(outcome):
                    raise Stopped(out)
        finally:
            _here = None
        return outcomes
    context = multiprocessing.get_context()
    queue = context.Queue() if progress is not None else None
    stop = context.Event()
    reader = None
    if queue is not None and progress is not None:
        reader = threading.Thread(target=_drain, args=(queue, progress), daemon=True)
        reader.start()
    pool = ProcessPoolExecutor(
        max_workers=workers, initializer=_worker_start, initargs=(queue, stop, os.getpid())
    )
    try:
        futures = [pool.submit(_continue, job) for job in jobs]
        outcomes = [future.result() for future in futures]
    except KeyboardInterrupt:
        stop.set()  # every running worker ends its episode, writes a checkpoint and returns
        pool.shutdown(wait=True, cancel_futures=True)
        raise Stopped(out) from None
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
        if queue is not None:
            queue.put(None)
            if reader is not None:
                reader.join(timeout=1)
    return outcomes


def _drain(queue: Any, progress: Progress) -> None:
    while True:
        item = queue.get()
        if item is None:
            return
        progress(item)


def gain(learner: LearnerResult, baseline: LearnerResult) -> float:
    """The relative gain of `learner` over `baseline` in percent, as the paper's +27 % and +8 %."""
    return 100.0 * (learner.mean - baseline.mean) / abs(baseline.mean)
