"""The `hmarl` command line. Thin: it parses arguments and calls the library.

Errors in input files are printed as one line naming the file, the key and the value, with exit code 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

from hmarl.domain.analysis import analyse
from hmarl.domain.loader import load_domain
from hmarl.errors import DomainError
from hmarl.paths import QUIZ_DOMAIN, QUIZ_USERS


def main(argv: Sequence[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args))
    except DomainError as error:
        print(f"hmarl: error: {error}", file=sys.stderr)
        return 2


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
    return parser


def _domain_stats(args: argparse.Namespace) -> int:
    domain = load_domain(args.path, analyse=False)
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
