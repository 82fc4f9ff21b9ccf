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
        f"Needs the web extra ({WEB}). The data's export needs the secret: HMARL_SECRET (at least 32 "
        "characters), or one generated into a file readable by you only, whose path is printed. One server "
        "serves a database: a second exits with code 2, naming the first one's pid.",
        examples=(
            "hmarl serve configs/studies/quiz_pilot.yaml",
            "hmarl serve my_study.yaml --host 0.0.0.0 --port 8080 --allowed-host study.example.org",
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
        help="the database, a SQLAlchemy URL (default: runs/STUDY-serve/study.db in the current directory)",
    )
    serve.add_argument(
        "--allowed-host",
        metavar="HOST",
        action="append",
        help="a host name the server answers (repeat for more; default: the --host, and localhost for a "
        "loopback one); needed with a --host that is not this machine only",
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
    from hmarl.serve.claim import Claim
    from hmarl.serve.conduct import Conductor
    from hmarl.serve.server import MIN_SECRET, create_app
    from hmarl.serve.store import Store, default_home, default_url
    from hmarl.serve.studyfile import read_study

    study = read_study(args.study)
    given = os.environ.get("HMARL_SECRET")
    if given is not None and len(given) < MIN_SECRET:
        raise ConfigError(
            "environment", "HMARL_SECRET", f"has {len(given)} characters: give at least {MIN_SECRET} (for "
            "example from: python -c 'import secrets; print(secrets.token_urlsafe(32))'), or unset it"
        )  # fmt: skip
    hosts = _hosts(args.host, args.allowed_host)
    home = default_home(study)
    if args.db is None:
        try:
            home.mkdir(mode=0o700, parents=True, exist_ok=True)
        except OSError as error:
            raise ConfigError(
                str(home), "--db", f"cannot be created here: {error.strerror}; give --db"
            ) from None
    store = Store(args.db or default_url(study), study)
    claim = Claim(store)
    online = Path(args.online) if args.online else home / "online"
    conductor = Conductor(study, store, online_root=online)
    secret = given or _generated_secret(home)
    pictograms = _pictograms(conductor)
    app = create_app(conductor, secret=secret, pictograms=pictograms, allowed_hosts=hosts)
    print(
        f"hmarl serve: {study.title!r}, {len(study.conditions)} conditions, data in {store.url}",
        file=sys.stderr,
    )
    print(f"hmarl serve: participants open http://{args.host}:{args.port}/", file=sys.stderr)
    if given is None:
        print(
            f"hmarl serve: the export's secret was generated into {home / 'secret'} (readable by you only): "
            f'curl -H "Authorization: Bearer $(cat {home / "secret"})" '
            f"http://{args.host}:{args.port}/admin/export.jsonl",
            file=sys.stderr,
        )
    server = uvicorn.Server(uvicorn.Config(app, host=args.host, port=args.port, log_level="warning"))
    try:
        server.run()  # a clean stop (SIGTERM, Ctrl-C) checkpoints the online learners first (the lifespan)
    finally:
        claim.release()
        store.close()
    return 0


LOOPBACK = ("127.0.0.1", "localhost", "::1")


def _hosts(host: str, allowed: list[str] | None) -> list[str]:
    """The host names the server answers: the given ones, else the loopback's (a server on another address
    must be told its public name, so that a request for another host is refused)."""
    if allowed:
        return allowed
    if host in LOOPBACK:
        return list(LOOPBACK)
    raise ConfigError(
        "command line", "--allowed-host", f"--host {host} listens beyond this machine: name the host "
        "participants reach it by (--allowed-host study.example.org, repeat for more)"
    )  # fmt: skip


def _generated_secret(home: Path) -> str:
    """A new secret, written to `home/secret` readable by its owner only (a new one at each start)."""
    from hmarl.files import write_text_atomic

    secret = secrets.token_urlsafe(32)
    try:
        write_text_atomic(home / "secret", secret + "\n", private=True)
    except OSError as error:
        raise ConfigError(str(home / "secret"), "HMARL_SECRET", f"cannot be written: {error.strerror}; "
                          "give HMARL_SECRET") from None  # fmt: skip
    return secret


def _pictograms(conductor: Conductor) -> Path | None:
    """The domain's own drawings of its gestures: `{domain file}.gestures/` beside its domain file."""
    robot = next(iter(conductor.robots.values()))
    found = Path(robot.config.env.domain).with_suffix(".gestures")
    return found if found.is_dir() else None
