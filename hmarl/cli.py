"""The `hmarl` command line. Thin: it parses arguments and calls the library.

Errors in input files are printed as one line naming the file, the key and the value, with exit code 2.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from hmarl.domain.analysis import analyse
from hmarl.domain.loader import load_domain
from hmarl.errors import DomainError
from hmarl.paths import QUIZ_DOMAIN, QUIZ_USERS


def main(argv: Sequence[str] | None = None) -> int:
    # The per-subtask networks are small: one thread per process is fastest (measured several times faster
    # than two on 2 cores), and `compare` runs a process per core. torch and TorchRL read these on import.
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("RL_LOGGING_LEVEL", "WARNING")  # TorchRL logs every replay storage it allocates
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args))
    except DomainError as error:
        print(f"hmarl: error: {error}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # The reader of the output went away (`hmarl ... | head`): stop quietly, as other tools do.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="hmarl", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)

    domain = commands.add_parser("domain", help="inspect a domain file")
    domain_commands = domain.add_subparsers(dest="domain_command", required=True)
    stats = domain_commands.add_parser("stats", help="count variables, actions, and state-action spaces")
    stats.add_argument("path", help="a domain file, e.g. configs/domains/quiz.yaml")
    stats.add_argument("--json", action="store_true", help="print JSON")
    stats.set_defaults(run=_domain_stats)

    simulate = commands.add_parser("simulate", help="print one simulated Quiz dialogue, turn by turn")
    simulate.add_argument("--domain", default=str(QUIZ_DOMAIN), help="the domain file")
    simulate.add_argument("--sim", default=str(QUIZ_USERS), help="the user simulator file")
    simulate.add_argument("--seed", type=int, default=0, help="seed of the user and the dialogue")
    simulate.add_argument("--max-steps", type=int, default=120, help="cap on primitive steps")
    simulate.set_defaults(run=_simulate)
    train = commands.add_parser("train", help="train one learner from an experiment file")
    train.add_argument("config", help="an experiment file, e.g. configs/experiments/quiz_joint_tabular.yaml")
    train.add_argument("--episodes", type=int, help="episodes (default: the file's)")
    train.add_argument("--seed", type=int, help="seed (default: the file's)")
    train.add_argument("--out", help="run directory (default: runs/{experiment}__{algo}__{seed}__{time})")
    train.set_defaults(run=_train)

    evaluate = commands.add_parser(
        "evaluate", help="run a trained policy greedily and report its mean reward"
    )
    evaluate.add_argument("run_dir", help="a directory written by `hmarl train`")
    evaluate.add_argument(
        "--episodes", type=int, help="episodes (default 1000; Taxi: every start state once)"
    )
    evaluate.add_argument("--seed", type=int, default=1_000_003, help="seed of the evaluation dialogues")
    evaluate.add_argument("--json", action="store_true", help="print JSON")
    evaluate.set_defaults(run=_evaluate)

    compare = commands.add_parser("compare", help="train several learners over seeds and compare them")
    compare.add_argument("configs", nargs="+", help="experiment files; the first is compared with the others")
    compare.add_argument("--seeds", type=int, default=5, help="number of seeds, 0 .. N-1")
    compare.add_argument("--episodes", type=int, help="episodes per run (default: the first file's)")
    compare.add_argument("--window", type=int, default=1000, help="final episodes averaged per run")
    compare.add_argument("--workers", type=int, default=2, help="processes")
    compare.add_argument("--out", help="directory for the runs (default: runs/compare__{time})")
    compare.set_defaults(run=_compare)
    return parser


def _stamp() -> str:
    return time.strftime("%Y%m%d-%H%M%S")


def _train(args: argparse.Namespace) -> int:
    from hmarl.config import load_experiment
    from hmarl.training import train

    config = load_experiment(args.config)
    seed = config.train.seed if args.seed is None else args.seed
    out = (
        Path(args.out)
        if args.out
        else Path("runs") / f"{config.name}__{config.agent.kind}__{seed}__{_stamp()}"
    )
    started = time.perf_counter()
    result = train(config, out=out, episodes=args.episodes, seed=seed)
    window = min(1000, len(result.rewards))
    print(
        f"{config.name}: {len(result.rewards)} episodes in {time.perf_counter() - started:.1f} s, "
        f"mean reward over the last {window}: {result.mean_last(window):.2f}"
    )
    print(f"run written to {out}")
    return 0


def _evaluate(args: argparse.Namespace) -> int:
    from hmarl.training import evaluate

    evaluation = evaluate(Path(args.run_dir), episodes=args.episodes, seed=args.seed)
    if args.json:
        print(json.dumps(evaluation.as_json()))
    else:
        print(
            f"greedy policy: mean reward {evaluation.mean_reward:.3f} +- {evaluation.ci95:.3f} (95 % CI) "
            f"over {evaluation.episodes} episodes"
        )
    return 0


def _compare(args: argparse.Namespace) -> int:
    from hmarl.config import load_experiment
    from hmarl.experiments import compare, gain

    configs = [load_experiment(path) for path in args.configs]
    episodes = args.episodes or configs[0].train.episodes
    out = Path(args.out) if args.out else Path("runs") / f"compare__{_stamp()}"
    started = time.perf_counter()
    results = compare(
        configs, seeds=range(args.seeds), episodes=episodes, out=out, window=args.window, workers=args.workers
    )
    window = min(args.window, episodes)
    print(
        f"{len(configs)} learners x {args.seeds} seeds x {episodes} episodes in "
        f"{time.perf_counter() - started:.0f} s; mean reward over the last {window} episodes (95 % CI over seeds)"
    )
    first = results[0]
    for result in results:
        versus = "" if result is first else f"   {first.name} vs this: {gain(first, result):+.1f} %"
        print(f"  {result.name:<24} {result.mean:8.2f} +- {result.ci95:5.2f}{versus}")
    print(f"runs and results.json written to {out}")
    return 0


def _domain_stats(args: argparse.Namespace) -> int:
    domain = load_domain(args.path)  # validated by the same search that counts: analyse returns its result
    stats = analyse(domain)
    if args.json:
        print(json.dumps(stats.as_json(), indent=2))
        return 0
    print(f"domain {domain.name} ({args.path})")
    print(f"  state variables        {stats.variables}")
    print(f"  verbal actions         {stats.verbal_actions}")
    print(f"  non-verbal actions     {stats.nonverbal_actions}")
    print(f"  subtasks               {stats.subtasks}")
    print(f"  propositional states   {stats.propositional_states:.3e}")
    print(
        f"  propositional state-actions (all values x all joint actions)  {stats.propositional_state_actions:.3e}"
    )
    print(
        f"  constrained state-actions (reachable, allowed by L(i,j))      {stats.constrained_state_actions:.3e}"
    )
    for label, (states, pairs) in stats.per_subtask.items():
        print(f"    {label:<26} {states:>7} states {pairs:>8} state-actions")
    return 0


def _simulate(args: argparse.Namespace) -> int:
    from hmarl.dialogue import play_dialogue, random_choice
    from hmarl.envs.quiz import QuizEnv

    env = QuizEnv(domain=args.domain, sim=args.sim, max_steps=args.max_steps)
    total = 0.0
    print(f"A simulated dialogue (seed {args.seed}); the robot picks allowed joint actions at random.")
    for number, turn in enumerate(play_dialogue(env, random_choice, seed=args.seed), start=1):
        total += turn.reward.total
        heard = "" if turn.recognised_act == turn.user_act else f" [heard as {turn.recognised_act}]"
        if turn.recognised_gesture != turn.user_gesture:
            heard += f" [seen as <{turn.recognised_gesture}>]"
        print(f"{number:3d} {turn.subtask}")
        print(f"    robot: {turn.robot_says}  <{turn.gesture}>")
        print(
            f"    user:  {turn.user_says}  <{turn.user_gesture}>{heard} (confidence {turn.act_confidence:.2f})"
        )
        parts = turn.reward
        print(
            f"    reward {parts.total:+g} (answer {parts.correct_answer:+g}, terminal {parts.terminal:+g}, "
            f"repeat {parts.repeated_state:+g}, imitation {parts.imitation:+g})"
            + (f"  -> {', '.join(turn.transitions)}" if turn.transitions else "")
        )
    print(f"total reward {total:+g}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
