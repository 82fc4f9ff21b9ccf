"""`hmarl domain stats`: a domain's variables, actions, subtasks and state-action spaces, counted."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from hmarl.cli.common import Commands, Help, examples_text


def add(commands: Commands) -> None:
    domain = commands.add_parser("domain", help="inspect a domain file", description="Inspect a domain file.")
    domain_commands = domain.add_subparsers(dest="domain_command", required=True, metavar="COMMAND")
    stats = domain_commands.add_parser(
        "stats",
        help="count variables, actions and state-action spaces",
        description="Count a domain's variables, actions and subtasks, and its state-action spaces: all values "
        "of all variables x all joint actions (the paper's ~10^12), and what the constraints allow in the states "
        "the dialogue can reach (the paper's ~10^4). Also validates the domain.",
        formatter_class=Help,
        epilog=examples_text(
            (
                "hmarl domain stats configs/domains/quiz.yaml",
                "hmarl domain stats configs/domains/taxi.yaml --json",
            )
        ),
    )
    stats.add_argument("path", metavar="DOMAIN", help="a domain file, e.g. configs/domains/quiz.yaml")
    stats.add_argument("--json", action="store_true", help="print JSON")
    stats.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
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
