"""`hmarl compare`: several learners trained over seeds, their mean rewards and relative gains."""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path
from typing import Any

from hmarl.cli.common import Commands, add_plan_flags, at_least, command, run_plan


def add(commands: Commands) -> None:
    compare = command(
        commands,
        "compare",
        help="train several learners over seeds and compare them",
        description="Train each experiment with seeds 0 .. K-1 in parallel and print the mean reward over "
        "the last episodes with a 95 % interval over seeds, and the first experiment's relative gain over "
        "each other one (the paper's +27 % and +8 %). Each run goes to DIR/{experiment}__{kind}__{seed}, "
        "with DIR/results.json and DIR/compare_plan.json; --resume DIR continues a killed comparison.",
        examples=(
            "hmarl compare configs/experiments/quiz_joint_tabular.yaml "
            "configs/experiments/quiz_verbal_only.yaml --seeds 3 --episodes 2000 --out runs/versus",
            "hmarl compare --resume runs/versus",
        ),
    )
    compare.add_argument(
        "configs",
        metavar="CONFIG",
        nargs="*",
        help="experiment files (or shipped experiments by name: "
        "quiz_joint_tabular); the first is compared with the others",
    )
    add_plan_flags(
        compare,
        "compare",
        "comparison",
        seeds=5,
        seeds_help="number of seeds, 0 .. K-1",
        episodes=None,
        episodes_help="episodes per run (default: the first file's)",
        workers=min(2, os.cpu_count() or 1),
        checkpoints=False,
    )
    compare.add_argument(
        "--window", type=int, metavar="N", help="final episodes averaged per run (default: section 4's 1000)"
    )
    compare.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from hmarl.errors import ConfigError
    from hmarl.experiments import compare
    from hmarl.paths import experiment
    from hmarl.runs.config import load_experiment
    from hmarl.stats import WINDOW, gain

    if args.resume and args.configs:
        raise ConfigError("command line", "--resume", "continues the comparison as planned: give only DIR")

    def new() -> compare.ComparePlan:
        at_least(args.window, 1, "--window")
        if not args.configs:
            raise ConfigError("command line", "CONFIG", "missing: give experiment files, or --resume DIR")
        configs = [load_experiment(experiment(path)) for path in args.configs]
        return compare.plan(
            configs,
            seeds=list(args.seeds),
            episodes=args.episodes or configs[0].train.episodes,
            window=args.window or WINDOW,
            workers=args.workers,
        )

    def execute(plan: compare.ComparePlan, out: Path, advance: Any, ray: Any) -> list[compare.LearnerResult]:
        configs = [load_experiment(file) for file in plan.experiments]
        return compare.compare(
            configs, seeds=plan.seeds, episodes=plan.episodes, out=out, window=plan.window,
            workers=args.workers,
            progress=advance, ray=ray, resume=bool(args.resume),
        )  # fmt: skip

    started = time.perf_counter()
    ran = run_plan(
        args, name="compare", plan_file=compare.PLAN_FILE, new=new, runs_of=compare.runs_of, execute=execute
    )
    if ran is None:
        return 130
    out, results = ran
    plan = compare.PLAN_FILE.read(out)
    window, seeds, episodes = min(plan.window, plan.episodes), plan.seeds, plan.episodes
    count = "1 seed" if len(seeds) == 1 else f"{len(seeds)} seeds"
    learners = "1 learner" if len(results) == 1 else f"{len(results)} learners"
    interval = "95 % CI over seeds" if len(seeds) > 1 else "one seed: no interval"
    print(
        f"{learners} x {count} x {episodes} episodes in {time.perf_counter() - started:.0f} s; "
        f"mean reward over the last {window} episodes ({interval})"
    )
    first = results[0]
    width = max(24, *(len(result.name) for result in results))
    for result in results:
        versus = "" if result is first else f"   {first.name} vs this: {gain(first.mean, result.mean):+.1f} %"
        spread = f" +- {result.ci95:5.2f}" if result.ci95 is not None else ""
        print(f"  {result.name:<{width}} {result.mean:8.2f}{spread}{versus}")
    print(f"runs and results.json written to {out}")
    return 0
