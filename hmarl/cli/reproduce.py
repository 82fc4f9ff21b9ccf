"""`hmarl reproduce`: the paper's experiment, Figure 2 and its +27 % / +8 %."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from hmarl.cli.common import Commands, Progress, add_ray, at_least, command, ray_engine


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
        examples=("hmarl reproduce", "hmarl reproduce --learner neural --seeds 2 --out runs/neural-figure2"),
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
    reproduce.add_argument(
        "--resume", metavar="DIR", help="continue the killed reproduction in DIR as it was planned: finished "
        "runs kept, the others from their last checkpoints (other flags but --workers and --ray are ignored)",
    )  # fmt: skip
    reproduce.add_argument(
        "--checkpoint-every", type=int, metavar="N", help="episodes between checkpoints of each run (default: "
        "the experiment files', 1000)",
    )  # fmt: skip
    reproduce.add_argument(
        "--force", action="store_true", help="replace the reproduction already in --out (its files only)"
    )
    add_ray(reproduce)
    reproduce.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from hmarl.errors import Stopped
    from hmarl.experiments.reproduce import ReproducePlan, read_plan, reproduce, runs_of
    from hmarl.runs import directory
    from hmarl.runs.plan_file import plain

    at_least(args.workers, 1, "--workers")
    ray = ray_engine(args)
    if args.resume:
        out = Path(args.resume)
        plan = read_plan(out)
    else:
        at_least(args.episodes, 1, "--episodes")
        at_least(args.seeds, 1, "--seeds")
        at_least(args.checkpoint_every, 1, "--checkpoint-every")
        out = Path(args.out or directory.stamped("reproduce"))
        plan = ReproducePlan(args.learner, args.episodes, args.seeds, args.checkpoint_every)
    runs = runs_of(plan, out)
    try:
        with Progress("reproduce", total=runs.total(), initial=runs.done() if args.resume else 0) as progress:
            done = reproduce(
                **plain(plan), workers=args.workers, out=out, progress=progress.advance,
                resume=bool(args.resume), force=args.force, ray=ray,
            )  # fmt: skip
    except Stopped:
        print(f"hmarl reproduce: stopped; continue it with: hmarl reproduce --resume {out}", file=sys.stderr)
        return 130
    print((out / "results.md").read_text(encoding="utf-8"))
    print(
        f"figure2.png, results.md and results.json written to {out} in {done.results['wall_seconds']:.0f} s"
    )
    return 0
