"""`hmarl serve STUDY.yaml`: a user study in the browser (docs/user-study.md)."""

from __future__ import annotations

import argparse
import os
import secrets
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from hmarl.cli.common import Commands, at_least, command
from hmarl.errors import ConfigError

if TYPE_CHECKING:
    from hmarl.serve.conduct import Conductor

WEB = "pip install -e '.[web]'"


def add(commands: Commands) -> None:
    serve = command(
        commands,
        "serve",
        help="run a user study in the browser: participants play the robot under each condition",
        description="Serve the study of STUDY.yaml (docs/user-study.md): a consent page, then each "
        "participant's games under the study's conditions in a counterbalanced order, the questionnaire "
        "after each, and the completion code. Everything lands in a database (SQLite in runs/STUDY-serve/ "
        "by default), committed before the page gets its reply, so a restarted server continues every game. "
        f"Needs the web extra ({WEB}). The data's export needs the secret: HMARL_SECRET, or one printed at "
        "start-up.",
        examples=(
            "hmarl serve configs/studies/quiz_pilot.yaml",
            "hmarl serve my_study.yaml --host 0.0.0.0 --port 8080 --db sqlite:///study.db",
        ),
    )
    serve.add_argument("study", metavar="STUDY.yaml", help="the study file")
    serve.add_argument(
        "--host", default="127.0.0.1", help="address to listen on; 127.0.0.1 is this machine only"
    )
    serve.add_argument("--port", type=int, default=8000, help="port")
    serve.add_argument(
        "--db",
        metavar="URL",
        help="the database, a SQLAlchemy URL (default: sqlite:///STUDY.db beside the study file)",
    )
    serve.add_argument(
        "--online",
        metavar="DIR",
        help="where the online conditions' learners are kept as run directories "
        "(default: runs/STUDY-serve/online/)",
    )
    serve.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    at_least(args.port, 0, "--port")
    try:
        import sqlalchemy  # noqa: F401
        import starlette  # noqa: F401
        import uvicorn
    except ImportError as error:
        raise ConfigError(
            "command line", "serve", f"needs the web extra ({error.name} is missing): {WEB}"
        ) from None
    from hmarl.serve.conduct import Conductor
    from hmarl.serve.server import create_app
    from hmarl.serve.store import Store, default_home, default_url
    from hmarl.serve.studyfile import read_study

    study = read_study(args.study)
    if args.db is None:
        default_home(study).mkdir(parents=True, exist_ok=True)
    store = Store(args.db or default_url(study), study)
    online = Path(args.online) if args.online else default_home(study) / "online"
    conductor = Conductor(study, store, online_root=online)
    secret = os.environ.get("HMARL_SECRET") or secrets.token_urlsafe(24)
    pictograms = _pictograms(conductor)
    app = create_app(conductor, secret=secret, pictograms=pictograms)
    print(
        f"hmarl serve: {study.title!r}, {len(study.conditions)} conditions, data in {store.url}",
        file=sys.stderr,
    )
    print(f"hmarl serve: participants open http://{args.host}:{args.port}/", file=sys.stderr)
    if "HMARL_SECRET" not in os.environ:
        print(
            f"hmarl serve: the data: curl -H 'Authorization: Bearer {secret}' "
            f"http://{args.host}:{args.port}/admin/export.jsonl",
            file=sys.stderr,
        )
    server = uvicorn.Server(uvicorn.Config(app, host=args.host, port=args.port, log_level="warning"))
    server.run()  # a clean stop (SIGTERM, Ctrl-C) checkpoints the online learners first (the app's lifespan)
    store.close()
    return 0


def _pictograms(conductor: Conductor) -> Path | None:
    """The domain's own drawings of its gestures: `{domain file}.gestures/` beside its domain file."""
    robot = next(iter(conductor.robots.values()))
    found = Path(robot.config.env.domain).with_suffix(".gestures")
    return found if found.is_dir() else None
