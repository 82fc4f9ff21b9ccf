"""`hmarl init`: a simulator file, a gesture file and experiment files for a domain
(`hmarl.runs.scaffold`)."""

from __future__ import annotations

import argparse

from hmarl.cli.common import Commands, command


def add(commands: Commands) -> None:
    init = command(
        commands,
        "init",
        help="write a simulator, a gesture file and experiments for a domain",
        description="Write, for a dialogue domain, everything training needs: a simulator file with neutral "
        "tables, the hand-coded gesture file of the baseline, and one experiment file per learner (joint, "
        "verbal-only, hand-coded, neural joint), every value commented. Then `hmarl train "
        "DIR/<experiment>.yaml` works as written. Replace the neutral tables with what your users do "
        "(docs/simulator-format.md).",
        examples=(
            "hmarl init my_robot.yaml --out my_robot",
            "hmarl init my_robot.yaml --out my_robot --force",
        ),
    )
    init.add_argument("domain", metavar="DOMAIN", help="the domain file")
    init.add_argument("--out", metavar="DIR", required=True, help="a new directory for the files")
    init.add_argument(
        "--force", action="store_true", help="write into DIR even if it exists (replacing init's own files)"
    )
    init.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from hmarl.runs.scaffold import scaffold

    made = scaffold(args.domain, args.out, force=args.force)
    print(f"wrote {len(made.files)} files into {args.out}:")
    for path in made.files:
        print(f"  {path.name}")
    first = made.experiments[0]
    print(f"next: hmarl train {first} --episodes 500, then hmarl play RUN (the directory train prints)")
    return 0
