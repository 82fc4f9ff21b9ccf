"""`hmarl results STUDY.yaml`: a user study's data exported, and its report per condition
(docs/user-study.md)."""

from __future__ import annotations

import argparse
from pathlib import Path

from hmarl.cli.common import Commands, command
from hmarl.errors import ConfigError


def add(commands: Commands) -> None:
    results = command(
        commands,
        "results",
        help="a user study's data, pseudonymous, and its report: ratings per condition, paired tests, a "
        "figure",
        description="Export the data of the study of STUDY.yaml (records.jsonl, games.csv, exchanges.csv, "
        "answers.csv: pseudonymous, withdrawn participants absent) and write report.md, report.json and "
        "ratings.png: per condition each item's mean rating with its 95 % interval and the in-game measures "
        "(reward, imitations and exchanges per dialogue), per pair of conditions Wilcoxon's paired test, and "
        "Friedman's over all of them. Practice games and participants who failed an attention check or did "
        "not finish are left out of the analysis (and counted). Needs the web extra "
        "(pip install -e '.[web]').",
        examples=(
            "hmarl results configs/studies/quiz_pilot.yaml",
            "hmarl results my_study.yaml --db sqlite:///s.db --out report",
        ),
    )
    results.add_argument("study", metavar="STUDY.yaml", help="the study file the data were gathered under")
    results.add_argument(
        "--db",
        metavar="URL",
        help="the database (default: the one hmarl serve uses, runs/STUDY-serve/study.db)",
    )
    results.add_argument("--out", metavar="DIR", help="where to write (default: runs/STUDY-serve/results/)")
    results.add_argument(
        "--plan",
        metavar="PLAN.yaml",
        help="the study's pre-registration (default: STUDY.plan.yaml beside the study file, if there is "
        "one): its primary tests come first, with d_z, rank-biserial r and Holm-adjusted p",
    )
    results.add_argument(
        "--no-scrub",
        action="store_true",
        help="keep e-mail addresses and phone numbers in what participants typed (scrubbed by default)",
    )
    results.add_argument(
        "--power",
        action="store_true",
        help="print the plan's power table (participants per effect size and power) and stop",
    )
    results.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    try:
        import sqlalchemy  # noqa: F401
    except ImportError as error:
        raise ConfigError(
            "command line",
            "results",
            f"needs the web extra ({error.name} is missing): pip install -e '.[web]'",
        ) from None
    from hmarl.registration import read_registration
    from hmarl.serve import results
    from hmarl.serve.store import Store, default_home, default_url, sqlite_file
    from hmarl.serve.studyfile import read_study

    study = read_study(args.study)
    beside = study.file.with_name(f"{study.file.stem}.plan.yaml")
    given = args.plan or (beside if beside.is_file() else None)
    plan = read_registration(given) if given is not None else None
    if plan is not None:
        results.scales(plan, study)
    if args.power:
        if plan is None:
            raise ConfigError("command line", "--power", f"needs a plan: --plan PLAN.yaml, or {beside.name}")
        print(power_text(plan))
        return 0
    url = args.db or default_url(study)
    file = sqlite_file(url)
    if file is not None and not file.is_file():
        raise ConfigError(url, "--db", "no such database: has hmarl serve run this study here?")
    store = Store(url, study)
    out = Path(args.out) if args.out else default_home(study) / "results"
    found = results.write(study, store, out, plan, scrubbed=not args.no_scrub)
    store.close()
    print((out / "report.md").read_text(encoding="utf-8"))
    print(
        f"{found['participants']['in_data']} participants; report.md, report.json, ratings.png and the data "
        f"in {out}"
    )
    return 0


def power_text(plan: object) -> str:
    from hmarl.markdown import table
    from hmarl.serve import results

    rows = results.power_table(plan)  # type: ignore[arg-type]
    lines = [
        f"Participants needed (one-sided paired test at alpha {rows[0]['alpha']:.4g}: the plan's alpha over "
        "its largest family, Holm's first step; d_z the paired effect):",
        "",
        *table(
            ["d_z", "power", "paired t", "Wilcoxon (n / (3/pi))"],
            ([f"{r['d_z']:g}", f"{r['power']:.0%}", str(r["paired_t"]), str(r["wilcoxon"])] for r in rows),
        ),
    ]
    return "\n".join(lines)
