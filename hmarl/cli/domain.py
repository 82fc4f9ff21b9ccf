"""`hmarl domain stats`: a domain's variables, actions, subtasks and state-action spaces, counted; `hmarl
domain check`: a domain validated, with its simulator file if one is given, saying what was checked."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from hmarl.cli.common import STATUS_SECONDS, Commands, command


def add(commands: Commands) -> None:
    domain = commands.add_parser("domain", help="inspect a domain file", description="Inspect a domain file.")
    domain_commands = domain.add_subparsers(dest="domain_command", required=True, metavar="COMMAND")
    stats = command(
        domain_commands,
        "stats",
        help="count variables, actions and state-action spaces",
        description="Count a domain's variables, actions and subtasks, and its state-action spaces: all "
        "values of all variables x all joint actions (the paper's ~10^12), and what the constraints allow in "
        "the states the dialogue can reach (the paper's ~10^4). Also validates the domain.",
        examples=(
            "hmarl domain stats configs/domains/quiz.yaml",
            "hmarl domain stats configs/domains/taxi.yaml --json",
        ),
    )
    stats.add_argument("path", metavar="DOMAIN", help="a domain file, e.g. configs/domains/quiz.yaml")
    stats.add_argument("--json", action="store_true", help="print JSON")
    stats.set_defaults(run=run)
    check = command(
        domain_commands,
        "check",
        help="validate a domain file, and a simulator file against it",
        description="Validate a domain file (every name, reference, condition and effect, then the search of "
        "the states its dialogue can reach: every constraint matches one, every reachable state allows a "
        "joint action), and with --sim a simulator file against it, and say what was checked. Every mistake "
        "is one line naming the file, the key and the value; exit code 2.",
        examples=(
            "hmarl domain check configs/domains/quiz.yaml --sim configs/sim/quiz_users.yaml",
            "hmarl domain check configs/domains/taxi.yaml",
        ),
    )
    check.add_argument("path", metavar="DOMAIN", help="a domain file")
    check.add_argument("--sim", metavar="SIM", help="a simulator file to check against the domain")
    check.set_defaults(run=run_check)


class Searching:
    """How far a domain's reachability search is, on stderr, once it has run for a second, then every second
    (`HMARL_STATUS_SECONDS`, if shorter): on a terminal one line rewritten, elsewhere a line each time."""

    def __init__(self, what: str) -> None:
        self.what = what
        self.every = min(1.0, STATUS_SECONDS)
        self.last = time.perf_counter()
        self.shown = False
        self.terminal = sys.stderr.isatty()

    def __call__(self, visited: int, waiting: int) -> None:
        now = time.perf_counter()
        if now - self.last < self.every:
            return
        self.last, self.shown = now, True
        line = f"{self.what}: searching the reachable states: {visited:,} visited, {waiting:,} waiting"
        print(
            f"\r{line}" if self.terminal else line,
            end="" if self.terminal else "\n",
            file=sys.stderr,
            flush=True,
        )

    def done(self) -> None:
        if self.shown and self.terminal:
            print(file=sys.stderr)


def run(args: argparse.Namespace) -> int:
    from hmarl.domain import cache
    from hmarl.domain.analysis import analyse
    from hmarl.domain.loader import load_domain

    # Always a fresh search (it validates and counts at once), not the cached one that other commands use.
    domain = load_domain(args.path, analyse=False)
    searching = Searching("hmarl domain stats")
    try:
        stats = analyse(domain, progress=searching)
    finally:
        searching.done()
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
        f"  propositional state-actions (all values x all joint actions)  "
        f"{stats.propositional_state_actions:.3e}"
    )
    print(
        f"  constrained state-actions (reachable, allowed by L(i,j))      "
        f"{stats.constrained_state_actions:.3e}"
    )
    for label, (states, pairs) in stats.per_subtask.items():
        print(f"    {label:<26} {states:>7} states {pairs:>8} state-actions")
    return 0


def run_check(args: argparse.Namespace) -> int:
    from hmarl.domain.analysis import analyse, explorable
    from hmarl.domain.loader import load_domain

    domain = load_domain(args.path, analyse=False)
    levels = len({subtask.level for subtask in domain.subtasks})
    print(
        f"{args.path}: domain {domain.name!r} is valid: {len(domain.variables)} variables, "
        f"{len(domain.verbal)} verbal and {len(domain.nonverbal)} non-verbal actions, {len(domain.subtasks)} "
        f"subtasks on {levels} levels, {len(domain.transitions)} model transitions, {len(domain.user_acts)} "
        "user acts; every name, reference, condition and effect checked"
    )
    if explorable(domain):
        searching = Searching("hmarl domain check")
        try:  # a constraint that never matches, or a dead end, is a DomainError here
            stats = analyse(domain, progress=searching)
        finally:
            searching.done()
        print(
            f"  searched: {stats.reachable_states:,} reachable states; every constraint matches one of them, "
            "and each allows a joint action to the subtask in control"
        )
    else:
        print(
            "  not searched: no action or reply of the file changes the state, so there is no dialogue to "
            "follow"
        )
    if args.sim:
        from hmarl.sim.config import load_sim_config

        sim = load_sim_config(args.sim, domain=domain)
        listed = len(sim.verbal_responses) - 1
        intuitive = "no intuitive gestures" if sim.intuitive_gestures is None else "intuitive gestures"
        print(
            f"{args.sim}: simulator is valid for {domain.name!r}: replies to {listed} of "
            f"{len(domain.verbal)} verbal actions by their own row (the others by the default row), "
            f"reactions to gestures ({len(sim.gesture_responses) - 1} by their own row), recognition, users "
            f"with {intuitive} and {len(sim.names)} name{'s' if len(sim.names) != 1 else ''}"
            + ("" if sim.quiz is None else f"; the Quiz extension with {len(sim.quiz.questions)} questions")
        )
    return 0
