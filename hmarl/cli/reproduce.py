"""`hmarl reproduce`: the paper's experiment, Figure 2 and its +27 % / +8 %."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from hmarl.cli.common import Commands, add_plan_flags, command, run_plan
from hmarl.errors import ConfigError


def add(commands: Commands) -> None:
    reproduce = command(
        commands,
        "reproduce",
        help="the paper's experiment: Figure 2 and its +27 %% / +8 %%",
        description="Train the paper's three learners (joint verbal and non-verbal, verbal only, learnt "
        "verbal with hand-coded gestures; Figure 2's settings) with K seeds each in parallel (tabular, or "
        "the deep variant's factored networks with --learner neural, or both), and write DIR/figure2.png, "
        "DIR/results.md and DIR/results.json: the mean reward over the last 1000 episodes with 95 % "
        "intervals, each reward component, and the joint learner's relative gains beside the paper's +27 % "
        "and +8 %. Every run keeps its TensorBoard events and checkpoints under DIR/runs.",
        examples=("hmarl reproduce", "hmarl reproduce --learner neural --seeds 2 --out runs/neural-figure2"),
    )
    add_plan_flags(
        reproduce,
        "reproduce",
        "reproduction",
        seeds=10,
        seeds_help="seeds per learner (Figure 2: 10 runs)",
    )
    reproduce.add_argument(
        "--learner",
        choices=("tabular", "neural", "both"),
        default="tabular",
        help="the tabular learners, the neural ones (per subtask a network with verbal and non-verbal "
        "heads), or both (six curves in one figure)",
    )
    reproduce.add_argument(
        "--force", action="store_true", help="replace the reproduction already in --out (its files only)"
    )
    reproduce.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from hmarl.experiments.reproduce import PLAN_FILE, ReproducePlan, reproduce, runs_of
    from hmarl.runs.plan_file import plain

    def new() -> ReproducePlan:
        if args.seeds != tuple(range(len(args.seeds))):
            raise ConfigError("command line", "--seeds", "Figure 2 is of seeds 0..K-1: give their count K")
        return ReproducePlan(args.learner, args.episodes, len(args.seeds), args.checkpoint_every)

    def execute(plan: ReproducePlan, out: Path, advance: Any, ray: Any) -> Any:
        return reproduce(
            **plain(plan), workers=args.workers, out=out, progress=advance, resume=bool(args.resume),
            force=args.force, ray=ray,
        )  # fmt: skip

    ran = run_plan(args, name="reproduce", plan_file=PLAN_FILE, new=new, runs_of=runs_of, execute=execute)
    if ran is None:
        return 130
    out, done = ran
    print((out / "results.md").read_text(encoding="utf-8"))
    print(
        f"figure2.png, results.md and results.json written to {out} in {done.results['wall_seconds']:.0f} s"
    )
    return 0
