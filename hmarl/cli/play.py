"""`hmarl play`: a person plays a dialogue with a trained robot in the terminal (the Quiz, or any dialogue
domain)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hmarl.cli.common import Commands, at_least, command
from hmarl.errors import ConfigError
from hmarl.paths import SHIPPED_POLICY


def add(commands: Commands) -> None:
    play = command(
        commands,
        "play",
        help="play dialogues with a trained robot in the terminal (the Quiz, or any dialogue domain)",
        description="Play dialogues with a trained robot: it speaks and gestures, you type what you say "
        "(free text: in the Quiz a name, yes or no, a choice by number or word, 'I want to ask you', 'stop', "
        "...; in another domain its own lines, or an act's name) and pick a gesture, or give it in brackets "
        "on the same line ('yes [nod yes]'). It shows what it understood. Ctrl-D or Ctrl-C ends the session. "
        "Each exchange is written to a JSONL transcript.",
        examples=("hmarl play", "hmarl play runs/first --learn --save runs/first-played"),
    )
    play.add_argument(
        "checkpoint",
        metavar="RUN",
        nargs="?",
        help="a run directory or one of its checkpoint files (default: checkpoints/quiz_joint, which ships)",
    )
    play.add_argument(
        "--learn",
        action="store_true",
        help="go on learning (HSMQ, the training reward) from this interaction; what was learnt is saved to "
        "a new run directory when the session ends",
    )
    play.add_argument(
        "--explore",
        action="store_true",
        help="with --learn: explore with the learner's epsilon, as in training (else the robot acts "
        "greedily)",
    )
    play.add_argument(
        "--save",
        metavar="DIR",
        help="with --learn: the new run directory (default: runs/RUN-online-{time} under the current "
        "directory)",
    )
    play.add_argument(
        "--transcript",
        metavar="FILE",
        help="JSONL transcript (default: runs/RUN-play-{time}.jsonl under the current directory)",
    )
    play.add_argument("--seed", type=int, metavar="S", help="seed of the questions drawn (default: random)")
    play.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from hmarl.play import TerminalPerson, TerminalRobot, play

    at_least(args.seed, 0, "--seed")
    for flag, given in (("--save", args.save), ("--explore", args.explore)):
        if given and not args.learn:
            raise ConfigError("command line", flag, "only with --learn (nothing is learnt otherwise)")
    source = Path(args.checkpoint) if args.checkpoint else SHIPPED_POLICY
    if not source.exists():
        raise ConfigError(str(source), "RUN", "does not exist")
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
