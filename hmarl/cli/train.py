"""`hmarl train`: one learner from an experiment file into a run directory, or a run resumed."""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from hmarl.cli.common import Commands, Progress, at_least, command, parse_seeds
from hmarl.errors import ConfigError


def add(commands: Commands) -> None:
    train = command(
        commands,
        "train",
        help="train one learner from an experiment file, or resume a run",
        description="Train one learner (tabular or neural) from an experiment file into a run directory: "
        "episodes.csv grows as it goes, TensorBoard logs (tensorboard --logdir DIR) and checkpoints are "
        "written along the way. Ctrl-C stops at the end of the episode under way, with a checkpoint; "
        "--resume continues exactly where the last checkpoint left off. A run directory is used by one "
        "process at a time.",
        examples=(
            "hmarl train configs/experiments/quiz_joint_tabular.yaml --episodes 2000 --out runs/first",
            "hmarl train configs/experiments/quiz_joint_neural.yaml --set agent.neural.lr=3e-4 --out runs/lr",
            "hmarl train configs/experiments/quiz_joint_tabular.yaml --seeds 0-4 --out runs/five",
            "hmarl train --resume runs/first",
        ),
    )
    train.add_argument(
        "config",
        metavar="CONFIG",
        nargs="?",
        help="an experiment file, e.g. configs/experiments/quiz_joint_tabular.yaml, or the name of a shipped "
        "one (quiz_joint_tabular)",
    )
    train.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a setting by its dotted key, checked like the file (repeatable), e.g. --set "
        "agent.neural.lr=3e-4",
    )
    train.add_argument(
        "--episodes", type=int, metavar="N", help="episodes in all (default: the file's train.episodes)"
    )
    train.add_argument("--seed", type=int, metavar="S", help="seed (default: the file's train.seed)")
    train.add_argument(
        "--seeds",
        metavar="SPEC",
        help="K seeds of the configuration in one process, in lock-step, e.g. 0-9 or 0,3,7: each into its "
        "own run directory under --out (default: runs/{experiment}__{kind}__seeds-SPEC__{time}); --resume on "
        "that directory continues them all",
    )
    train.add_argument(
        "--out", metavar="DIR", help="run directory (default: runs/{experiment}__{kind}__{seed}__{time})"
    )
    train.add_argument("--force", action="store_true", help="replace a run already in --out")
    train.add_argument("--resume", metavar="DIR", help="continue the run in DIR from its last checkpoint")
    train.add_argument(
        "--last-intact",
        action="store_true",
        help="with --resume: if the last checkpoint is truncated or "
        "corrupt, continue from the latest one that reads whole (the run then redoes the episodes since)",
    )
    train.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from hmarl.paths import experiment
    from hmarl.runs.config import load_experiment, parse_override
    from hmarl.runs.directory import default_directory, read_run_info, stamped
    from hmarl.runs.training import Hooks, Run, is_group, resume_seeds, train, train_runs, train_seeds

    # --resume's; a new run's is checked as the file's train.episodes
    at_least(args.episodes, 1, "--episodes")
    started = time.perf_counter()
    if args.resume:
        if args.config or args.set or args.seed is not None or args.out or args.force:
            raise ConfigError(
                "command line",
                "--resume",
                "continues the run's own configuration: give only DIR (and --episodes, --last-intact)",
            )
        out = Path(args.resume)
        if is_group(out):
            return _report_group(
                out, lambda hooks: resume_seeds(out, episodes=args.episodes, hooks=hooks), started
            )
        with Progress(f"train --resume {out.name}", total=args.episodes or 0) as progress:
            hooks = Hooks(on_start=progress.start, on_episode=progress.episode)
            (result,) = train_runs(
                None,
                [Run(out)],
                start="resume",
                episodes=args.episodes,
                last_intact=args.last_intact,
                hooks=hooks,
            )
        name = read_run_info(out)[0].name  # the experiment's, as a new run's summary says
    else:
        if args.last_intact:
            raise ConfigError("command line", "--last-intact", "goes with --resume DIR")
        if not args.config:
            raise ConfigError("command line", "CONFIG", "missing: give an experiment file, or --resume DIR")
        overrides = [(*parse_override(text), f"--set {text}") for text in args.set]
        if args.episodes is not None:
            overrides.append(("train.episodes", args.episodes, "--episodes"))
        if args.seed is not None:
            if args.seeds is not None:
                raise ConfigError("command line", "--seed", "give --seed or --seeds, not both")
            overrides.append(("train.seed", args.seed, "--seed"))
        config = load_experiment(experiment(args.config), overrides=overrides)
        if args.seeds is not None:
            seeds = parse_seeds(args.seeds)
            out = Path(args.out or stamped(f"{config.name}__{config.agent.kind}__seeds-{args.seeds}"))
            return _report_group(
                out,
                lambda hooks: train_seeds(config, seeds=seeds, out=out, replace=args.force, hooks=hooks),
                started,
            )
        out = (
            Path(args.out)
            if args.out
            else default_directory(config.name, config.agent.kind, config.train.seed)
        )
        with Progress(f"train {config.name}", total=config.train.episodes) as progress:
            result = train(config, out=out, replace=args.force, hooks=Hooks(on_episode=progress.episode))
        name = config.name
    return _report(name, out, [result], time.perf_counter() - started)


def _report_group(directory: Path, train: Callable[[Any], list[Any]], started: float) -> int:
    """Train or resume a group of seeds with one progress display, and report each seed's run."""
    from hmarl.runs.training import Hooks

    with Progress(f"train {directory.name}", total=0) as progress:
        totals: list[int] = []

        def on_start(done: int, total: int) -> None:
            totals.append(total - done)
            progress.start(0, sum(totals))

        results = train(Hooks(on_start=on_start, on_episode=lambda done, stats: progress.advance(1)))
    return _report(directory.name, directory, results, time.perf_counter() - started)


def _report(name: str, out: Path, results: list[Any], seconds: float) -> int:
    """What a run, or each seed of a group, came to: its mean reward over the paper's last episodes, or where
    it stopped and how to go on."""
    from hmarl.runs.training import is_group
    from hmarl.stats import WINDOW

    group = len(results) > 1 or is_group(out)
    if any(result.stopped for result in results):
        where = "every seed has a checkpoint" if group else f"a checkpoint is in {out}/checkpoints"
        done = "" if group else f"{results[0].episodes} episodes ("
        print(f"{name}: stopped after {done}{seconds:.1f} s{'' if group else ')'}; {where}")
        print(f"resume with: hmarl train --resume {out}")
        return 130
    for result in results:
        window = min(WINDOW, result.episodes)
        mean = f"mean reward over the last {window}: {result.mean_last(window):.2f}"
        if group:
            print(f"  {result.out.name}: {result.episodes} episodes, {mean}")
        else:
            print(f"{name}: {result.episodes} episodes in {seconds:.1f} s, {mean}")
    if group:
        print(
            f"{len(results)} seeds in {seconds:.1f} s, in one process; runs written to {out} (tensorboard "
            f"--logdir {out})"
        )
    else:
        print(f"run written to {out} (tensorboard --logdir {out})")
    return 0
