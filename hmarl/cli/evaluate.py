"""`hmarl evaluate`: a trained policy run greedily, its mean reward with a 95 % interval."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from hmarl.cli.common import Commands, at_least, command
from hmarl.paths import SHIPPED_POLICY


def add(commands: Commands) -> None:
    evaluate = command(
        commands,
        "evaluate",
        help="run a trained policy greedily and report its mean reward",
        description="Run a trained policy greedily, without learning, and report its mean reward with a 95 % "
        "interval and the mean of each reward component. Taxi: every start state once.",
        examples=(
            "hmarl evaluate",
            "hmarl evaluate runs/first --episodes 200",
            "hmarl evaluate runs/first/checkpoints/episode-00001000.json --json",
        ),
    )
    evaluate.add_argument(
        "run_dir",
        metavar="RUN",
        nargs="?",
        help="a run directory, or one of its checkpoint files (default: checkpoints/quiz_joint, which ships)",
    )
    evaluate.add_argument(
        "--episodes", type=int, metavar="N", help="episodes (default 1000; Taxi: every start state once)"
    )
    evaluate.add_argument(
        "--seed", type=int, metavar="S", default=1_000_003, help="seed of the evaluation dialogues"
    )
    evaluate.add_argument("--json", action="store_true", help="print JSON")
    evaluate.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from hmarl.runs.evaluation import evaluate

    at_least(args.seed, 0, "--seed")
    path = Path(args.run_dir) if args.run_dir else SHIPPED_POLICY
    evaluation = evaluate(path, episodes=args.episodes, seed=args.seed)
    if args.json:
        print(json.dumps(evaluation.as_json()))
        return 0
    interval = (
        f" +- {evaluation.ci95:.3f} (95 % CI)"
        if evaluation.ci95 is not None
        else " (one episode: no interval)"
    )
    episodes = "episode" if evaluation.episodes == 1 else "episodes"
    of = f"the policy that ships ({path}; give RUN for another)" if not args.run_dir else str(path)
    print(
        f"greedy policy of {of}: mean reward {evaluation.mean_reward:.3f}{interval} over "
        f"{evaluation.episodes} {episodes}"
    )
    for name, value in evaluation.components.items():
        print(f"  {name:<16} {value:+.3f} per episode")
    return 0
