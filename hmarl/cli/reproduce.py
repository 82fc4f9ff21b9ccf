"""`hmarl reproduce`: the paper's experiment, Figure 2 and its +27 % / +8 %."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from hmarl.cli.common import Commands, Progress, at_least, command, stamped


def add(commands: Commands) -> None:
    reproduce = command(
        commands,
        "reproduce",
        help="the paper's experiment: Figure 2 and its +27 %% / +8 %%",
        description="Train the paper's three learners (joint verbal and non-verbal, verbal only, learnt verbal "
        "with hand-coded gestures; Figure 2's settings) with K seeds each in parallel (tabular, or the deep "
        "variant's factored networks with --learner neural, or both), and write DIR/figure2.png, "
        "DIR/results.md and DIR/results.json: the mean reward over the last 1000 episodes with 95 % intervals, "
        "each reward component, and the joint learner's relative gains beside the paper's +27 % and +8 %. Every "
        "run keeps its TensorBoard events and checkpoints under DIR/runs.",
    )
    reproduce.add_argument("--episodes", type=int, metavar="N", default=10_000, help="episodes per run")
    reproduce.add_argument(
        "--seeds", type=int, metavar="K", default=10, help="seeds per learner (Figure 2: 10 runs)"
    )
    reproduce.add_argument(
        "--workers", type=int, metavar="W", default=os.cpu_count() or 1, help="processes, one per core"
    )
    reproduce.add_argument(
        "--learner",
        choices=("tabular", "neural", "both"),
        default="tabular",
        help="the tabular learners, the neural ones (per subtask a network with verbal and non-verbal heads), "
        "or both (six curves in one figure)",
    )
    reproduce.add_argument("--out", metavar="DIR", help="output directory (default: runs/reproduce__{time})")
    reproduce.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from hmarl.experiments import Stopped
    from hmarl.reproduce import reproduce

    at_least(args.episodes, 1, "--episodes")
    at_least(args.seeds, 1, "--seeds")
    at_least(args.workers, 1, "--workers")
    out = Path(args.out or stamped("reproduce"))
    try:
        learners = 6 if args.learner == "both" else 3
        with Progress("reproduce", total=learners * args.seeds * args.episodes) as progress:
            done = reproduce(
                episodes=args.episodes,
                seeds=args.seeds,
                workers=args.workers,
                out=out,
                learner=args.learner,
                progress=progress.advance,
            )
    except Stopped as stopped:
        print(f"hmarl reproduce: {stopped}; resume a run with: hmarl train --resume DIR", file=sys.stderr)
        return 130
    print((out / "results.md").read_text(encoding="utf-8"))
    print(
        f"figure2.png, results.md and results.json written to {out} in {done.results['wall_seconds']:.0f} s"
    )
    return 0
