"""The `hmarl` command line. Thin: it parses arguments, calls the library and reports.

Each command is a module of this package holding its flags (`add`) beside its handler (`run`). A mistake in an
input (a file, a setting, a flag) is one line naming where, the key and the value, with exit code 2; Ctrl-C
stops training at the end of an episode with a checkpoint, exit code 130; no traceback either way.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from hmarl.cli import compare, domain, evaluate, init, play, reproduce, results, serve, simulate, study, train
from hmarl.cli.common import Help, Parser
from hmarl.errors import DomainError
from hmarl.version import __version__

DESCRIPTION = """\
Hierarchical multiagent reinforcement learning for robots that coordinate what they say with how they move
(Cuayahuitl and Dethlefs): train, evaluate and compare learners on dialogue domains such as the Quiz."""

COMMANDS = (init, domain, simulate, train, evaluate, play, compare, reproduce, study, serve, results)
"""The commands, in the order the help lists them."""


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="hmarl", description=DESCRIPTION, formatter_class=Help)
    parser.add_argument("--version", action="version", version=f"hmarl {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=Parser)
    for command in COMMANDS:
        command.add(commands)
    return parser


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
        for line in str(error).splitlines():  # one line for each mistake found in a file
            print(f"hmarl: error: {line}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("hmarl: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader of the output went away (`hmarl ... | head`): stop quietly, as other tools do.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
