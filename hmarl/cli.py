"""The `hmarl` command line. Thin: it parses arguments, calls the library and reports.

A mistake in an input (a file, a setting, a flag) is one line naming where, the key and the value, with exit
code 2; Ctrl-C stops training at the end of an episode with a checkpoint, exit code 130; no traceback either way.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

from hmarl import __version__
from hmarl.errors import ConfigError, DomainError
from hmarl.paths import QUIZ_DOMAIN, QUIZ_USERS, SHIPPED_POLICY

DESCRIPTION = """\
Hierarchical multiagent reinforcement learning for robots that coordinate what they say with how they move
(Cuayahuitl and Dethlefs): train, evaluate and compare learners on dialogue domains such as the Quiz."""


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage mistake is one line and exit code 2, like every other input mistake."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


class _Help(argparse.HelpFormatter):
    """Help that shows each option's default where it has one, and keeps the descriptions' paragraphs."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        if action.default not in (None, False, [], argparse.SUPPRESS) and "%(default)" not in text:
            text += " (default: %(default)s)"
        return text

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        import textwrap

        paragraphs = text.split("\n\n")
        return "\n\n".join(
            textwrap.fill(" ".join(p.split()), width, initial_indent=indent, subsequent_indent=indent,
                          break_on_hyphens=False)
            for p in paragraphs
        )  # fmt: skip


def main(argv: Sequence[str] | None = None) -> int:
    # The per-subtask networks are small: one thread per process is fastest (measured several times faster
    # than two on 2 cores), and `compare` runs a process per core. torch and TorchRL read these on import.
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("RL_LOGGING_LEVEL", "WARNING")  # TorchRL logs every replay storage it allocates
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as stop:  # --help, --version, or a usage mistake (already reported on one line)
        return stop.code if isinstance(stop.code, int) else 0
    try:
        return int(args.run(args))
    except DomainError as error:
        print(f"hmarl: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("hmarl: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader of the output went away (`hmarl ... | head`): stop quietly, as other tools do.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1


def build_parser() -> argparse.ArgumentParser:
    formatter = _Help
    parser = _Parser(prog="hmarl", description=DESCRIPTION, formatter_class=formatter)
    parser.add_argument("--version", action="version", version=f"hmarl {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=_Parser)

    domain = commands.add_parser("domain", help="inspect a domain file", description="Inspect a domain file.")
    domain_commands = domain.add_subparsers(dest="domain_command", required=True, metavar="COMMAND")
    stats = domain_commands.add_parser(
        "stats",
        help="count variables, actions and state-action spaces",
        description="Count a domain's variables, actions and subtasks, and its state-action spaces: all values "
        "of all variables x all joint actions (the paper's ~10^12), and what the constraints allow in the states "
        "the dialogue can reach (the paper's ~10^4). Also validates the domain.",
        formatter_class=formatter,
    )
    stats.add_argument("path", help="a domain file, e.g. configs/domains/quiz.yaml")
    stats.add_argument("--json", action="store_true", help="print JSON")
    stats.set_defaults(run=_domain_stats)

    simulate = commands.add_parser(
        "simulate",
        help="print one simulated Quiz dialogue, turn by turn",
        description="Play one dialogue between the robot, choosing allowed joint actions at random, and the "
        "simulated user, and print it turn by turn. Needs a domain with a user simulator (the Quiz).",
        formatter_class=formatter,
    )
    simulate.add_argument("--domain", default=str(QUIZ_DOMAIN), help="the domain file")
    simulate.add_argument("--sim", default=str(QUIZ_USERS), help="the user simulator file")
    simulate.add_argument(
        "--seed", type=int, metavar="S", default=0, help="seed of the user and the dialogue"
    )
    simulate.add_argument(
        "--max-steps", type=int, metavar="N", default=120, help="cap on the dialogue's exchanges"
    )
    simulate.add_argument(
        "--policy",
        metavar="RUN",
        help="play the greedy policy of a trained run (a run directory or a checkpoint) with that run's user, "
        "instead of random joint actions",
    )
    simulate.set_defaults(run=_simulate)

    train = commands.add_parser(
        "train",
        help="train one learner from an experiment file, or resume a run",
        description="Train one learner (tabular or neural) from an experiment file into a run directory: "
        "episodes.csv grows as it goes, TensorBoard logs (tensorboard --logdir DIR) and checkpoints are written "
        "along the way. Ctrl-C stops at the end of the episode under way, with a checkpoint; --resume continues "
        "exactly where the last checkpoint left off.",
        formatter_class=formatter,
    )
    train.add_argument(
        "config", nargs="?", help="an experiment file, e.g. configs/experiments/quiz_joint_tabular.yaml"
    )
    train.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a setting by its dotted key, checked like the file (repeatable), e.g. --set agent.neural.lr=3e-4",
    )
    train.add_argument(
        "--episodes", type=int, metavar="N", help="episodes in all (default: the file's train.episodes)"
    )
    train.add_argument("--seed", type=int, metavar="S", help="seed (default: the file's train.seed)")
    train.add_argument(
        "--out", metavar="DIR", help="run directory (default: runs/{experiment}__{kind}__{seed}__{time})"
    )
    train.add_argument("--force", action="store_true", help="replace a run already in --out")
    train.add_argument("--resume", metavar="DIR", help="continue the run in DIR from its last checkpoint")
    train.set_defaults(run=_train)

    evaluate = commands.add_parser(
        "evaluate",
        help="run a trained policy greedily and report its mean reward",
        description="Run a trained policy greedily, without learning, and report its mean reward with a 95 % "
        "interval and the mean of each reward component. Taxi: every start state once.",
        formatter_class=formatter,
    )
    evaluate.add_argument(
        "run_dir",
        metavar="RUN",
        nargs="?",
        help="a run directory, or one of its checkpoint files (default: checkpoints/quiz_joint, which ships)",
    )
    evaluate.add_argument(
        "--episodes", type=int, help="episodes (default 1000; Taxi: every start state once)"
    )
    evaluate.add_argument("--seed", type=int, default=1_000_003, help="seed of the evaluation dialogues")
    evaluate.add_argument("--json", action="store_true", help="print JSON")
    evaluate.set_defaults(run=_evaluate)

    play = commands.add_parser(
        "play",
        help="play the Quiz with a trained robot in the terminal",
        description="Play Quiz dialogues with a trained robot: it speaks and gestures, you type what you say "
        "(free text: a name, yes or no, a choice by number or word, 'I want to ask you', 'stop', ...) and pick "
        "a gesture. It shows what it understood. Ctrl-D or Ctrl-C ends the session. Each exchange is written to "
        "a JSONL transcript.",
        formatter_class=formatter,
    )
    play.add_argument(
        "checkpoint",
        metavar="CHECKPOINT",
        nargs="?",
        help="a run directory or one of its checkpoint files (default: checkpoints/quiz_joint, which ships)",
    )
    play.add_argument(
        "--learn",
        action="store_true",
        help="go on learning (HSMQ, the training reward) from this interaction; what was learnt is saved to a "
        "new run directory when the session ends",
    )
    play.add_argument(
        "--explore",
        action="store_true",
        help="with --learn: explore with the learner's epsilon, as in training (else the robot acts greedily)",
    )
    play.add_argument(
        "--save",
        metavar="DIR",
        help="with --learn: the new run directory (default: RUN-online-{time} beside the run)",
    )
    play.add_argument(
        "--transcript",
        metavar="FILE",
        help="JSONL transcript (default: CHECKPOINT-play-{time}.jsonl beside it)",
    )
    play.add_argument("--seed", type=int, metavar="S", help="seed of the questions drawn (default: random)")
    play.set_defaults(run=_play)

    compare = commands.add_parser(
        "compare",
        help="train several learners over seeds and compare them",
        description="Train each experiment with seeds 0 .. N-1 in parallel and print the mean reward over the "
        "last episodes with a 95 % interval over seeds, and the first experiment's relative gain over each "
        "other one (the paper's +27 % and +8 %).",
        formatter_class=formatter,
    )
    compare.add_argument("configs", nargs="+", help="experiment files; the first is compared with the others")
    compare.add_argument("--seeds", type=int, metavar="N", default=5, help="number of seeds, 0 .. N-1")
    compare.add_argument(
        "--episodes", type=int, metavar="N", help="episodes per run (default: the first file's)"
    )
    compare.add_argument(
        "--window", type=int, metavar="N", default=1000, help="final episodes averaged per run"
    )
    compare.add_argument(
        "--workers", type=int, metavar="N", default=min(2, os.cpu_count() or 1), help="processes"
    )
    compare.add_argument(
        "--out", metavar="DIR", help="directory for the runs (default: runs/compare__{time})"
    )
    compare.set_defaults(run=_compare)

    reproduce = commands.add_parser(
        "reproduce",
        help="the paper's experiment: Figure 2 and its +27 %% / +8 %%",
        description="Train the paper's three learners (joint verbal and non-verbal, verbal only, learnt verbal "
        "with hand-coded gestures; Figure 2's settings) with K seeds each in parallel, and write DIR/figure2.png, "
        "DIR/results.md and DIR/results.json: the mean reward over the last 1000 episodes with 95 % intervals, "
        "each reward component, and the joint learner's relative gains beside the paper's +27 % and +8 %. Every "
        "run keeps its TensorBoard events and checkpoints under DIR/runs.",
        formatter_class=formatter,
    )
    reproduce.add_argument("--episodes", type=int, metavar="N", default=10_000, help="episodes per run")
    reproduce.add_argument(
        "--seeds", type=int, metavar="K", default=10, help="seeds per learner (Figure 2: 10 runs)"
    )
    reproduce.add_argument(
        "--workers",
        type=int,
        metavar="W",
        default=os.cpu_count() or 1,
        help="processes, one per core",
    )
    reproduce.add_argument("--out", metavar="DIR", help="output directory (default: runs/reproduce__{time})")
    reproduce.set_defaults(run=_reproduce)
    return parser


def _at_least(value: int | None, minimum: int, flag: str) -> None:
    if value is not None and value < minimum:
        raise ConfigError("command line", flag, f"expected a whole number of at least {minimum}, got {value}")


class _Bar:
    """A progress bar on stderr (episodes, rate, recent mean reward), shown only when stderr is a terminal."""

    def __init__(self, total: int, initial: int = 0, description: str = "") -> None:
        self._bar: Any = None
        self._rewards: list[float] = []
        if sys.stderr.isatty():
            from tqdm import tqdm

            self._bar = tqdm(
                total=total, initial=initial, desc=description, unit="ep", file=sys.stderr, dynamic_ncols=True
            )

    def episode(self, done: int, stats: Any) -> None:
        if self._bar is None:
            return
        self._rewards.append(stats.reward)
        self._bar.update(1)
        if done % 20 == 0:
            recent = self._rewards[-100:]
            self._bar.set_postfix(reward=f"{sum(recent) / len(recent):.1f}", refresh=False)

    def advance(self, episodes: int) -> None:
        if self._bar is not None:
            self._bar.update(episodes)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def _train(args: argparse.Namespace) -> int:
    from hmarl.config import load_experiment, parse_override
    from hmarl.runs import default_directory
    from hmarl.training import resume, train

    _at_least(args.episodes, 1, "--episodes")
    _at_least(args.seed, 0, "--seed")
    started = time.perf_counter()
    if args.resume:
        if args.config or args.set or args.seed is not None or args.out or args.force:
            raise ConfigError(
                "command line",
                "--resume",
                "continues the run's own configuration: give only DIR (and --episodes)",
            )
        out = Path(args.resume)
        bar = _Bar(total=args.episodes or 0, description=out.name)
        try:
            result = resume(out, episodes=args.episodes, on_episode=bar.episode)
        finally:
            bar.close()
        name = out.name
    else:
        if not args.config:
            raise ConfigError("command line", "CONFIG", "missing: give an experiment file, or --resume DIR")
        overrides = [(*parse_override(text), f"--set {text}") for text in args.set]
        if args.episodes is not None:
            overrides.append(("train.episodes", args.episodes, "--episodes"))
        if args.seed is not None:
            overrides.append(("train.seed", args.seed, "--seed"))
        config = load_experiment(args.config, overrides=overrides)
        out = (
            Path(args.out)
            if args.out
            else default_directory(config.name, config.agent.kind, config.train.seed)
        )
        bar = _Bar(total=config.train.episodes, description=config.name)
        try:
            result = train(config, out=out, replace=args.force, on_episode=bar.episode)
        finally:
            bar.close()
        name = config.name
    seconds = time.perf_counter() - started
    window = min(1000, result.episodes)
    if result.stopped:
        print(
            f"{name}: stopped after {result.episodes} episodes ({seconds:.1f} s); a checkpoint is in {out}/checkpoints"
        )
        print(f"resume with: hmarl train --resume {out}")
        return 130
    print(
        f"{name}: {result.episodes} episodes in {seconds:.1f} s, mean reward over the last {window}: "
        f"{result.mean_last(window):.2f}"
    )
    print(f"run written to {out} (tensorboard --logdir {out})")
    return 0


def _play(args: argparse.Namespace) -> int:
    from hmarl.play import TerminalPerson, TerminalRobot, play

    _at_least(args.seed, 0, "--seed")
    for flag, given in (("--save", args.save), ("--explore", args.explore)):
        if given and not args.learn:
            raise ConfigError("command line", flag, "only with --learn (nothing is learnt otherwise)")
    source = Path(args.checkpoint) if args.checkpoint else SHIPPED_POLICY
    if not source.exists():
        raise ConfigError(str(source), "CHECKPOINT", "does not exist")
    result = play(
        source,
        robot=TerminalRobot(sys.stdout),
        person=TerminalPerson(sys.stdin.buffer, sys.stdout),
        learn=args.learn,
        explore=args.explore,
        transcript=Path(args.transcript) if args.transcript else None,
        save=Path(args.save) if args.save else None,
        seed=args.seed,
    )
    return 130 if result.ended == "interrupted" else 0


def _evaluate(args: argparse.Namespace) -> int:
    from hmarl.evaluation import evaluate

    _at_least(args.seed, 0, "--seed")
    run = Path(args.run_dir) if args.run_dir else SHIPPED_POLICY
    evaluation = evaluate(run, episodes=args.episodes, seed=args.seed)
    if args.json:
        print(json.dumps(evaluation.as_json()))
        return 0
    interval = (
        f" +- {evaluation.ci95:.3f} (95 % CI)"
        if evaluation.ci95 is not None
        else " (one episode: no interval)"
    )
    episodes = "episode" if evaluation.episodes == 1 else "episodes"
    print(
        f"greedy policy: mean reward {evaluation.mean_reward:.3f}{interval} over {evaluation.episodes} {episodes}"
    )
    for name, value in evaluation.components.items():
        print(f"  {name:<16} {value:+.3f} per episode")
    return 0


def _compare(args: argparse.Namespace) -> int:
    from hmarl.config import load_experiment
    from hmarl.experiments import Stopped, compare, gain

    _at_least(args.seeds, 1, "--seeds")
    _at_least(args.episodes, 1, "--episodes")
    _at_least(args.window, 1, "--window")
    _at_least(args.workers, 1, "--workers")
    configs = [load_experiment(path) for path in args.configs]
    episodes = args.episodes or configs[0].train.episodes
    out = Path(args.out) if args.out else Path("runs") / f"compare__{time.strftime('%Y%m%d-%H%M%S')}"
    started = time.perf_counter()
    bar = _Bar(total=len(configs) * args.seeds * episodes, description="compare")
    try:
        results = compare(
            configs,
            seeds=range(args.seeds),
            episodes=episodes,
            out=out,
            window=args.window,
            workers=args.workers,
            progress=bar.advance if sys.stderr.isatty() else None,
        )
    except Stopped as stopped:
        bar.close()
        print(f"hmarl compare: {stopped}; resume a run with: hmarl train --resume DIR", file=sys.stderr)
        return 130
    bar.close()
    window = min(args.window, episodes)
    seeds = "1 seed" if args.seeds == 1 else f"{args.seeds} seeds"
    learners = "1 learner" if len(configs) == 1 else f"{len(configs)} learners"
    interval = "95 % CI over seeds" if args.seeds > 1 else "one seed: no interval"
    print(
        f"{learners} x {seeds} x {episodes} episodes in {time.perf_counter() - started:.0f} s; "
        f"mean reward over the last {window} episodes ({interval})"
    )
    first = results[0]
    for result in results:
        versus = "" if result is first else f"   {first.name} vs this: {gain(first, result):+.1f} %"
        spread = f" +- {result.ci95:5.2f}" if result.ci95 is not None else ""
        print(f"  {result.name:<24} {result.mean:8.2f}{spread}{versus}")
    print(f"runs and results.json written to {out}")
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    from hmarl.experiments import Stopped
    from hmarl.reproduce import reproduce

    _at_least(args.episodes, 1, "--episodes")
    _at_least(args.seeds, 1, "--seeds")
    _at_least(args.workers, 1, "--workers")
    out = Path(args.out) if args.out else Path("runs") / f"reproduce__{time.strftime('%Y%m%d-%H%M%S')}"
    bar = _Bar(total=3 * args.seeds * args.episodes, description="reproduce")
    try:
        done = reproduce(
            episodes=args.episodes,
            seeds=args.seeds,
            workers=args.workers,
            out=out,
            progress=bar.advance if sys.stderr.isatty() else None,
        )
    except Stopped as stopped:
        bar.close()
        print(f"hmarl reproduce: {stopped}; resume a run with: hmarl train --resume DIR", file=sys.stderr)
        return 130
    bar.close()
    results = done.results
    print((out / "results.md").read_text(encoding="utf-8"))
    print(f"figure2.png, results.md and results.json written to {out} in {results['wall_seconds']:.0f} s")
    return 0


def _domain_stats(args: argparse.Namespace) -> int:
    from hmarl.domain import cache
    from hmarl.domain.analysis import analyse
    from hmarl.domain.loader import load_domain

    # Always a fresh search (it validates and counts at once), not the cached one that other commands use.
    domain = load_domain(args.path, analyse=False)
    stats = analyse(domain)
    cache.store(Path(args.path).read_bytes(), stats)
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
    from hmarl.baselines import GestureRestriction
    from hmarl.dialogue import RandomPolicy, play_dialogue
    from hmarl.domain.loader import load_domain
    from hmarl.envs.dialogue import DialogueEnv
    from hmarl.envs.quiz import QuizEnv
    from hmarl.learners.base import Policy

    _at_least(args.seed, 0, "--seed")
    _at_least(args.max_steps, 1, "--max-steps")
    env: DialogueEnv
    policy: Policy
    restriction: GestureRestriction | None = None
    if args.policy:
        from hmarl.evaluation import load_run
        from hmarl.training import make_env, make_restriction

        config, seed, policy = load_run(Path(args.policy))
        made = make_env(config, user_seed=seed)
        if not isinstance(made, DialogueEnv):
            raise ConfigError(args.policy, "env.domain", _not_a_dialogue(made.domain))
        env = made
        restriction = make_restriction(config, env.domain)
        heading = f"the greedy policy of {args.policy}, with that run's user"
    else:
        domain = load_domain(args.domain)
        if domain.environment is not None:
            raise ConfigError(args.domain, "environment", _not_a_dialogue(domain))
        env = QuizEnv(domain=args.domain, sim=args.sim)
        policy = RandomPolicy()
        heading = "the robot picks allowed joint actions at random"
    total = 0.0
    print(f"A simulated dialogue (seed {args.seed}); {heading}.")
    turns = play_dialogue(env, policy, seed=args.seed, max_steps=args.max_steps, restriction=restriction)
    for number, turn in enumerate(turns, start=1):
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


def _not_a_dialogue(domain: Any) -> str:
    binding = getattr(domain.environment, "gymnasium_id", "?")
    return (
        f"simulate plays dialogues with a user simulator; domain {domain.name!r} is bound to the gymnasium "
        f"environment {binding!r} instead"
    )


if __name__ == "__main__":
    raise SystemExit(main())
