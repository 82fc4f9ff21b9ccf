"""`hmarl simulate`: one simulated dialogue printed turn by turn, with a random robot or a trained one."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from hmarl.cli.common import Commands, at_least, command
from hmarl.errors import ConfigError
from hmarl.paths import QUIZ_DOMAIN, QUIZ_USERS


def add(commands: Commands) -> None:
    simulate = command(
        commands,
        "simulate",
        help="print one simulated dialogue, turn by turn",
        description="Play one dialogue between the robot, choosing allowed joint actions at random, and the "
        "simulated user, and print it turn by turn. Needs a dialogue domain and its simulator file (by "
        "default the Quiz's).",
        examples=(
            "hmarl simulate --seed 3",
            "hmarl simulate --policy runs/first --max-steps 40",
            "hmarl simulate --domain my_robot/my_robot.yaml --sim my_robot/sim.yaml",
        ),
    )
    simulate.add_argument("--domain", metavar="DOMAIN", help="the domain file (default: the Quiz)")
    simulate.add_argument(
        "--sim", metavar="SIM", help="the user simulator file (default: the Quiz's, with the Quiz domain)"
    )
    simulate.add_argument(
        "--seed", type=int, metavar="S", default=0, help="seed of the user and the dialogue"
    )
    simulate.add_argument(
        "--max-steps", type=int, metavar="N", default=120, help="cap on the dialogue's exchanges"
    )
    simulate.add_argument(
        "--policy",
        metavar="RUN",
        help="play the greedy policy of a trained run (a run directory or a checkpoint) with that run's "
        "user, instead of random joint actions",
    )
    simulate.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from hmarl.domain.baselines import Restriction
    from hmarl.domain.loader import load_domain
    from hmarl.envs.dialogue import DialogueEnv
    from hmarl.envs.simulated import SimulatedEnv
    from hmarl.executor.contract import Policy
    from hmarl.executor.turns import RandomPolicy, play_dialogue, render
    from hmarl.seeding import RunSeeds
    from hmarl.sim.config import load_sim_config

    at_least(args.seed, 0, "--seed")
    at_least(args.max_steps, 1, "--max-steps")
    env: DialogueEnv
    policy: Policy
    restriction: Restriction | None = None
    if args.policy:
        from hmarl.runs.evaluation import load_run

        trained = load_run(Path(args.policy))
        made = trained.env()
        if not isinstance(made, DialogueEnv):
            raise ConfigError(args.policy, "env.domain", not_a_dialogue(made.domain))
        env, policy, restriction = made, trained.learner, trained.restriction
        heading = f"the greedy policy of {args.policy}, with that run's user"
    else:
        domain_file = QUIZ_DOMAIN if args.domain is None else Path(args.domain)
        domain = load_domain(domain_file)
        if domain.environment is not None:
            raise ConfigError(str(domain_file), "environment", not_a_dialogue(domain))
        if args.domain is not None and args.sim is None:
            raise ConfigError("command line", "--sim", f"missing: name the simulator file of {args.domain}")
        sim = load_sim_config(args.sim or QUIZ_USERS, domain=domain)
        env = SimulatedEnv(domain, sim, user_seed=RunSeeds(args.seed).sequence("user"))
        policy = RandomPolicy()
        heading = "the robot picks allowed joint actions at random"
    print(f"A simulated dialogue (seed {args.seed}); {heading}.")
    turns = play_dialogue(env, policy, seed=args.seed, max_steps=args.max_steps, restriction=restriction)
    for line in render(turns):
        print(line)
    return 0


def not_a_dialogue(domain: Any) -> str:
    binding = getattr(domain.environment, "gymnasium_id", "?")
    return (
        f"simulate plays dialogues with a user simulator; domain {domain.name!r} is bound to the gymnasium "
        f"environment {binding!r} instead"
    )
