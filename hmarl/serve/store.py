"""A user study's database: participants, their games, every move of the robot and exchange with the person,
and the questionnaire's answers, through SQLAlchemy Core (`--db URL`; SQLite by default, the one that is
tested).

What the server shows is derived from what is stored: a game can always be rebuilt by replaying its moves and
exchanges (`hmarl.serve.game`), so nothing a participant saw as accepted lives only in memory. Each request's
writes are one transaction, committed before the reply is sent. On SQLite the file is in WAL mode with
`synchronous=FULL`: a committed transaction is on disk (the WAL fsynced at every commit) when the commit
returns, so it survives the server being killed at any moment and, on a disk that honours fsync, the machine
losing power; `NORMAL` would survive a killed process but could lose the last commits to a power cut.

Reading is most of a request's work, so the store keeps in memory what it has read and written of its `KEEP`
most recent participants (their record, games, moves, exchanges and answers), each write updating it after its
transaction commits: a request reads the database only for what it has not seen since the server started. So
one server process serves a database; `hmarl results` and the export read the tables themselves.

The study file's hash is kept in `meta`, and a store made under another file is refused. Participants are
known by the sha256 of their token (the token itself is only in their link), and appear in exports by a
pseudonym of their own. A withdrawal deletes every row of the participant.
"""

from __future__ import annotations

import hashlib
import json
import os
import secrets
import socket
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from functools import partial
from pathlib import Path
from typing import Any, TypeVar

from hmarl.errors import ConfigError
from hmarl.serve.studyfile import StudyFile

Row = TypeVar("Row", "Participant", "Game")
Found = TypeVar("Found")

SCHEMA = 2
"""The version of the tables below; a store of another version is refused (2: a participant's check code and
platform ids, an exchange's idempotency key)."""

KEEP = 1000
"""Participants whose records the store keeps in memory, the most recently seen (see the module docstring)."""


def _tables() -> Any:
    import sqlalchemy as sa

    meta = sa.MetaData()
    sa.Table(
        "meta",
        meta,
        sa.Column("key", sa.String(64), primary_key=True),
        sa.Column("value", sa.Text, nullable=False),
    )
    sa.Table(
        "participants",
        meta,
        sa.Column("id", sa.Integer, primary_key=True, autoincrement=True),
        sa.Column("number", sa.Integer, nullable=False, unique=True),
        sa.Column("pseudonym", sa.String(32), nullable=False, unique=True),
        sa.Column("token_hash", sa.String(64), nullable=False, unique=True),
        sa.Column("external_id", sa.String(128), nullable=True, unique=True),
        sa.Column("platform", sa.Text, nullable=True),
        sa.Column("check_code", sa.String(16), nullable=False),
        sa.Column("created_at", sa.Float, nullable=False),
        sa.Column("last_seen", sa.Float, nullable=False),
        sa.Column("finished_at", sa.Float, nullable=True),
    )
    sa.Table(
        "games", meta,
        sa.Column("id", sa.Integer, primary_key=True, autoincrement=True),
        sa.Column("participant_id", sa.Integer, sa.ForeignKey("participants.id", ondelete="CASCADE"),
                  nullable=False, index=True),
        sa.Column("position", sa.Integer, nullable=False),
        sa.Column("condition", sa.String(40), nullable=False),
        sa.Column("practice", sa.Boolean, nullable=False),
        sa.Column("seed", sa.BigInteger, nullable=False),
        sa.Column("started_at", sa.Float, nullable=True),
        sa.Column("ended_at", sa.Float, nullable=True),
        sa.Column("ended", sa.String(16), nullable=True),
        sa.Column("turns", sa.Integer, nullable=False, default=0),
        sa.Column("reward", sa.Float, nullable=False, default=0.0),
        sa.Column("imitations", sa.Integer, nullable=False, default=0),
        sa.UniqueConstraint("participant_id", "position"),
    )  # fmt: skip
    sa.Table(
        "moves",
        meta,
        sa.Column("game_id", sa.Integer, sa.ForeignKey("games.id", ondelete="CASCADE"), primary_key=True),
        sa.Column("seq", sa.Integer, primary_key=True),
        sa.Column("decisions", sa.Text, nullable=False),
        sa.Column("shown", sa.Text, nullable=False),
        sa.Column("chosen_at", sa.Float, nullable=False),
    )
    sa.Table(
        "exchanges",
        meta,
        sa.Column("id", sa.Integer, primary_key=True, autoincrement=True),
        sa.Column(
            "game_id", sa.Integer, sa.ForeignKey("games.id", ondelete="CASCADE"), nullable=False, index=True
        ),
        sa.Column("seq", sa.Integer, nullable=False),
        sa.Column("turn", sa.Integer, nullable=False),
        sa.Column("text", sa.Text, nullable=False),
        sa.Column("gesture", sa.String(64), nullable=False),
        sa.Column("outcome", sa.Text, nullable=False),
        sa.Column("shown_at", sa.Float, nullable=False),
        sa.Column("replied_at", sa.Float, nullable=False),
        sa.Column("request_key", sa.String(64), nullable=True),
        sa.UniqueConstraint("game_id", "seq"),
    )
    sa.Table(
        "answers",
        meta,
        sa.Column("game_id", sa.Integer, sa.ForeignKey("games.id", ondelete="CASCADE"), primary_key=True),
        sa.Column("item", sa.String(40), primary_key=True),
        sa.Column("value", sa.Integer, nullable=False),
        sa.Column("shown_at", sa.Float, nullable=False),
        sa.Column("answered_at", sa.Float, nullable=False),
    )
    return meta


@dataclass(frozen=True)
class Participant:
    id: int
    number: int
    """Its place in the order of arrival (0, 1, ...), never reused: the row of its order of games."""
    pseudonym: str
    external_id: str | None
    check_code: str
    """A code of their own, shown beside the study's completion code and listed in the export: a code
    submitted to the platform belongs to one who finished."""
    created_at: float
    last_seen: float
    finished_at: float | None


@dataclass(frozen=True)
class Game:
    id: int
    participant_id: int
    position: int
    condition: str
    practice: bool
    seed: int
    started_at: float | None
    ended_at: float | None
    ended: str | None
    """None while it is played (or not begun); `finished` (the dialogue's end) or `cut` (the step cap)."""
    turns: int
    reward: float
    imitations: int


@dataclass(frozen=True)
class Move:
    """What the robot did after the game's `seq`-th input (0: at its start): its decisions (every choice of
    the hierarchy's learners, in order, so that a rebuilt game takes the same; none after a line it did not
    understand) and what the page showed."""

    seq: int
    decisions: list[Any]
    shown: dict[str, Any]
    chosen_at: float


@dataclass(frozen=True)
class Exchange:
    """One input of the person's: a line typed and the gesture picked."""

    id: int
    """Its place in the order of commits, over every game: an online learner learns in this order."""
    game_id: int
    seq: int
    """Its place among the game's inputs, from 1."""
    turn: int
    """The primitive step (exchange of the dialogue) it belongs to, from 1."""
    text: str
    gesture: str
    outcome: dict[str, Any]
    """What the robot understood, the reward and its components (empty for a line it did not understand)."""
    shown_at: float
    replied_at: float
    request_key: str | None = None
    """The page's idempotency key of the request that sent it: a resend with it is recognised."""


@dataclass(frozen=True)
class PlannedGame:
    position: int
    condition: str
    practice: bool
    seed: int


@dataclass
class _Kept:
    """What the store keeps of one participant: their record, and (once read) their games and each game's
    moves, exchanges and answers."""

    participant: Participant
    token_hash: str
    games: list[Game] | None = None
    moves: dict[int, list[Move]] = field(default_factory=dict)
    exchanges: dict[int, list[Exchange]] = field(default_factory=dict)
    answers: dict[int, dict[str, int]] = field(default_factory=dict)


def token_hash(token: str) -> str:
    return hashlib.sha256(token.encode("utf-8")).hexdigest()


def default_home(study: StudyFile) -> Path:
    """Where a study's data go unless told: `runs/{study file's stem}-serve/` under the current directory
    (never beside the study file, which may be the package's)."""
    return Path("runs") / f"{study.file.stem}-serve"


def default_url(study: StudyFile) -> str:
    """The SQLite file `study.db` in `default_home`."""
    return f"sqlite:///{(default_home(study) / 'study.db').resolve()}"


class Store:
    """A study's database (see the module docstring). Writes are serialised in the process (SQLite has one
    writer); every method that writes is one transaction."""

    def __init__(self, url: str, study: StudyFile) -> None:
        import sqlalchemy as sa

        self.url, self.study = url, study
        self._sa = sa
        database = sqlite_file(url)
        if database is not None:
            _private(database, url)
        try:
            self.engine = sa.create_engine(url)
        except (sa.exc.ArgumentError, ImportError) as error:
            raise ConfigError(url, "--db", f"not a database URL SQLAlchemy can open ({error})") from None
        if self.engine.dialect.name == "sqlite":
            sa.event.listen(self.engine, "connect", _sqlite_pragmas)
        self.tables = _tables()
        self._write = threading.Lock()
        self._keeping = threading.Lock()  # the order of the kept, which requests of any participant change
        self._kept: OrderedDict[int, _Kept] = OrderedDict()
        self._by_token: dict[str, int] = {}
        self._by_game: dict[int, int] = {}
        try:
            self._claim()
        except sa.exc.SQLAlchemyError as error:
            raise ConfigError(url, "--db", f"cannot be opened ({type(error).__name__}: {error})") from None

    def _claim(self) -> None:
        """Create the tables in a new database, or check that this one was made by this study file."""
        sa, meta = self._sa, self.tables.tables["meta"]
        with self._write, self.engine.begin() as db:
            self.tables.create_all(db)
            found = {key: value for key, value in db.execute(sa.select(meta.c.key, meta.c.value))}
            if not found:
                rows = {"schema": str(SCHEMA), "study_digest": self.study.digest,
                        "study_file": self.study.file.name, "participants": "0"}  # fmt: skip
                db.execute(meta.insert(), [{"key": k, "value": v} for k, v in rows.items()])
                return
        if found.get("schema") != str(SCHEMA):
            raise ConfigError(
                self.url, "meta.schema", f"is {found.get('schema')!r}; this hmarl writes {SCHEMA}"
            )
        if found.get("study_digest") != self.study.digest:
            raise ConfigError(
                self.url,
                "meta.study_digest",
                f"the data were made under another study file "
                f"({found.get('study_file')}, sha256 {str(found.get('study_digest'))[:12]}...), not "
                f"{self.study.file.name} (sha256 {self.study.digest[:12]}...): give that file, or a new --db",
            )

    @contextmanager
    def _writing(self) -> Iterator[Any]:
        with self._write, self.engine.begin() as db:
            yield db

    def close(self) -> None:
        self.engine.dispose()

    # The lease of a database other than SQLite (`hmarl.serve.claim`)

    def take_lease(self, holder: str, now: float, seconds: float) -> dict[str, Any] | None:
        """Take or renew the lease of the database for `holder` until `now + seconds`, in one transaction:
        None if taken, else the other holder's lease, which has not lapsed."""
        sa, meta = self._sa, self.tables.tables["meta"]
        value = json.dumps({"holder": holder, "pid": os.getpid(), "host": socket.gethostname(),
                            "until": now + seconds})  # fmt: skip
        with self._writing() as db:
            found = db.execute(sa.select(meta.c.value).where(meta.c.key == "lease")).scalar_one_or_none()
            if found is None:
                db.execute(meta.insert().values(key="lease", value=value))
                return None
            held: dict[str, Any] = json.loads(found)
            if held["holder"] != holder and held["until"] > now:
                return held
            db.execute(meta.update().where(meta.c.key == "lease").values(value=value))
            return None

    def drop_lease(self, holder: str) -> None:
        sa, meta = self._sa, self.tables.tables["meta"]
        with self._writing() as db:
            found = db.execute(sa.select(meta.c.value).where(meta.c.key == "lease")).scalar_one_or_none()
            if found is not None and json.loads(found)["holder"] == holder:
                db.execute(meta.delete().where(meta.c.key == "lease"))

    # What is kept in memory

    def _keep(self, participant: Participant, hashed: str) -> None:
        with self._keeping:
            if participant.id not in self._kept:
                self._kept[participant.id] = _Kept(participant, hashed)
                self._by_token[hashed] = participant.id
                while len(self._kept) > KEEP:
                    self._drop(next(iter(self._kept)))
            self._kept.move_to_end(participant.id)

    def _forget(self, participant_id: int) -> None:
        with self._keeping:
            self._drop(participant_id)

    def _drop(self, participant_id: int) -> None:
        kept = self._kept.pop(participant_id, None)
        if kept is not None:
            self._by_token.pop(kept.token_hash, None)
            for game in kept.games or ():
                self._by_game.pop(game.id, None)

    def _of_game(self, game_id: int) -> _Kept | None:
        participant_id = self._by_game.get(game_id)
        return None if participant_id is None else self._kept.get(participant_id)

    def _kept_game(self, game_id: int, **changes: Any) -> None:
        kept = self._of_game(game_id)
        if kept is not None and kept.games is not None:
            kept.games = [replace(g, **changes) if g.id == game_id else g for g in kept.games]

    # Participants

    def add_participant(
        self,
        *,
        token: str,
        external_id: str | None,
        now: float,
        plan: Any,
        platform: dict[str, str] | None = None,
    ) -> tuple[Participant, list[Game]]:
        """A new participant, numbered next in the order of arrival, and their games as `plan(number)` lays
        them out (a list of `PlannedGame`), in one transaction."""
        sa, t = self._sa, self.tables.tables
        with self._writing() as db:
            counter = t["meta"].c
            number = int(
                db.execute(sa.select(counter.value).where(counter.key == "participants")).scalar_one()
            )
            db.execute(t["meta"].update().where(counter.key == "participants").values(value=str(number + 1)))
            row = {"number": number, "pseudonym": secrets.token_hex(8), "token_hash": token_hash(token),
                   "external_id": external_id, "created_at": now, "last_seen": now,
                   "platform": json.dumps(platform) if platform else None,
                   "check_code": secrets.token_hex(4).upper()}  # fmt: skip
            participant_id = db.execute(t["participants"].insert().values(**row)).inserted_primary_key[0]
            planned: Sequence[PlannedGame] = plan(number)
            db.execute(
                t["games"].insert(),
                [{"participant_id": participant_id, "position": g.position, "condition": g.condition,
                  "practice": g.practice, "seed": g.seed, "turns": 0, "reward": 0.0, "imitations": 0}
                 for g in planned],
            )  # fmt: skip
        participant = self.participant(token)
        assert participant is not None
        return participant, self.games(participant.id)

    def participant(self, token: str) -> Participant | None:
        hashed = token_hash(token)
        with self._keeping:
            kept = self._kept.get(self._by_token.get(hashed, -1))
            if kept is not None:
                self._kept.move_to_end(kept.participant.id)
                return kept.participant
        found = self._participant(self.tables.tables["participants"].c.token_hash == hashed)
        if found is not None:
            self._keep(found, hashed)
        return found

    def participant_by_external(self, external_id: str) -> Participant | None:
        return self._participant(self.tables.tables["participants"].c.external_id == external_id)

    def _participant(self, where: Any) -> Participant | None:
        table = self.tables.tables["participants"]
        with self.engine.connect() as db:
            row = db.execute(self._sa.select(table).where(where)).mappings().first()
        if row is None:
            return None
        return _record(Participant, row)

    def participants(self) -> list[Participant]:
        table = self.tables.tables["participants"]
        with self.engine.connect() as db:
            rows = db.execute(self._sa.select(table).order_by(table.c.number)).mappings().all()
        return [_record(Participant, row) for row in rows]

    def touch(self, participant_id: int, now: float, *, finished: bool = False) -> None:
        table = self.tables.tables["participants"]
        values: dict[str, Any] = {"last_seen": now, **({"finished_at": now} if finished else {})}
        with self._writing() as db:
            db.execute(table.update().where(table.c.id == participant_id).values(**values))
        kept = self._kept.get(participant_id)
        if kept is not None:
            kept.participant = replace(kept.participant, **values)

    def withdraw(self, participant_id: int) -> None:
        """Delete every row of the participant: answers, exchanges, moves, games and the participant."""
        t, sa = self.tables.tables, self._sa
        with self._writing() as db:
            games = sa.select(t["games"].c.id).where(t["games"].c.participant_id == participant_id)
            for name in ("answers", "exchanges", "moves"):
                db.execute(t[name].delete().where(t[name].c.game_id.in_(games)))
            db.execute(t["games"].delete().where(t["games"].c.participant_id == participant_id))
            db.execute(t["participants"].delete().where(t["participants"].c.id == participant_id))
        self._forget(participant_id)
        self.purge()

    def purge(self) -> None:
        """Leave nothing deleted in any file: on SQLite, whose deleted rows are zeroed in the database file
        (`secure_delete`), the write-ahead log is copied into it and truncated, so that the log holds no
        page of a deleted row either. A reader holding an old snapshot delays it: it is tried for a while."""
        if self.engine.dialect.name != "sqlite":
            return
        for _ in range(50):
            with self._write, self.engine.connect() as db:
                busy = db.exec_driver_sql("PRAGMA wal_checkpoint(TRUNCATE)").first()
            if busy is None or not busy[0]:
                return
            time.sleep(0.1)
        raise RuntimeError(f"{self.url}: the write-ahead log could not be emptied (a reader holds it)")

    # Games

    def games(self, participant_id: int) -> list[Game]:
        kept = self._kept.get(participant_id)
        if kept is not None and kept.games is not None:
            return list(kept.games)
        table = self.tables.tables["games"]
        with self.engine.connect() as db:
            rows = db.execute(
                self._sa.select(table)
                .where(table.c.participant_id == participant_id)
                .order_by(table.c.position)
            ).mappings()
            games = [_record(Game, row) for row in rows]
        if kept is not None:
            kept.games = games
            self._by_game.update((g.id, participant_id) for g in games)
        return list(games)

    def game(self, game_id: int) -> Game:
        kept = self._of_game(game_id)
        if kept is not None and kept.games is not None:
            return next(g for g in kept.games if g.id == game_id)
        table = self.tables.tables["games"]
        with self.engine.connect() as db:
            row = db.execute(self._sa.select(table).where(table.c.id == game_id)).mappings().one()
        return _record(Game, row)

    def _of_kept(self, game_id: int, part: str, read: Callable[[], Found]) -> Found:
        """A game's `part` (moves, exchanges, answers) as kept, else as `read` reads it (and then kept)."""
        kept = self._of_game(game_id)
        known: dict[int, Found] | None = None if kept is None else getattr(kept, part)
        if known is not None and game_id in known:
            return known[game_id]
        found = read()
        if known is not None:
            known[game_id] = found
        return found

    def moves(self, game_id: int) -> list[Move]:
        def read() -> list[Move]:
            table = self.tables.tables["moves"]
            query = self._sa.select(table).where(table.c.game_id == game_id).order_by(table.c.seq)
            with self.engine.connect() as db:
                return [_move(row) for row in db.execute(query).mappings()]

        return list(self._of_kept(game_id, "moves", read))

    def exchanges(self, game_id: int) -> list[Exchange]:
        table = self.tables.tables["exchanges"]
        read = partial(self._exchanges, table.c.game_id == game_id, table.c.seq)
        return list(self._of_kept(game_id, "exchanges", read))

    def exchanges_under(self, condition: str, *, after: int = 0) -> list[Exchange]:
        """Every exchange of the condition's games with an id above `after`, in the order committed."""
        exchanges, games = self.tables.tables["exchanges"], self.tables.tables["games"]
        ids = self._sa.select(games.c.id).where(games.c.condition == condition)
        return self._exchanges((exchanges.c.game_id.in_(ids)) & (exchanges.c.id > after), exchanges.c.id)

    def _exchanges(self, where: Any, order: Any) -> list[Exchange]:
        table = self.tables.tables["exchanges"]
        with self.engine.connect() as db:
            rows = db.execute(self._sa.select(table).where(where).order_by(order)).mappings()
            return [_exchange(r) for r in rows]

    def start_game(self, game_id: int, move: Move) -> None:
        """The game's first move, and its start, in one transaction."""
        t = self.tables.tables
        with self._writing() as db:
            db.execute(
                t["games"].update().where(t["games"].c.id == game_id).values(started_at=move.chosen_at)
            )
            row = _move_row(game_id, move)
            db.execute(t["moves"].insert(), row)
        self._kept_game(game_id, started_at=move.chosen_at)
        kept = self._of_game(game_id)
        if kept is not None:
            kept.moves[game_id] = [_move(row)]

    def commit_exchange(
        self,
        game_id: int,
        exchange: dict[str, Any],
        following: Move | None,
        *,
        ended: str | None,
        turns: int,
        reward: float,
        imitations: int,
    ) -> int:
        """The person's input, what the robot did after it (None: the game ended) and the game's running
        totals, in one transaction; the exchange's id (its place in the order of commits)."""
        t = self.tables.tables
        with self._writing() as db:
            row = {**exchange, "game_id": game_id, "outcome": json.dumps(exchange["outcome"])}
            exchange_id = int(db.execute(t["exchanges"].insert(), row).inserted_primary_key[0])
            moved = None if following is None else _move_row(game_id, following)
            if moved is not None:
                db.execute(t["moves"].insert(), moved)
            values: dict[str, Any] = {"turns": turns, "reward": reward, "imitations": imitations}
            if ended is not None:
                values |= {"ended": ended, "ended_at": exchange["replied_at"]}
            db.execute(t["games"].update().where(t["games"].c.id == game_id).values(**values))
        self._kept_game(game_id, **values)
        kept = self._of_game(game_id)
        if kept is not None:
            if game_id in kept.exchanges:
                kept.exchanges[game_id].append(_exchange({**row, "id": exchange_id}))
            if game_id in kept.moves and moved is not None:
                kept.moves[game_id].append(_move(moved))
        return exchange_id

    # Answers

    def answer(self, game_id: int, answers: dict[str, int], *, shown_at: float, now: float) -> None:
        table = self.tables.tables["answers"]
        with self._writing() as db:
            db.execute(
                table.insert(),
                [{"game_id": game_id, "item": item, "value": value, "shown_at": shown_at, "answered_at": now}
                 for item, value in answers.items()],
            )  # fmt: skip
        kept = self._of_game(game_id)
        if kept is not None:
            kept.answers[game_id] = dict(sorted(answers.items()))

    def answers(self, game_id: int) -> dict[str, int]:
        def read() -> dict[str, int]:
            table = self.tables.tables["answers"]
            query = self._sa.select(table.c.item, table.c.value).where(table.c.game_id == game_id)
            with self.engine.connect() as db:
                return {item: value for item, value in db.execute(query.order_by(table.c.item))}

        return dict(self._of_kept(game_id, "answers", read))

    def rows(self, name: str) -> list[dict[str, Any]]:
        """Every row of a table, in its key's order (the exports read these)."""
        table = self.tables.tables[name]
        with self.engine.connect() as db:
            found = db.execute(self._sa.select(table).order_by(*table.primary_key.columns)).mappings().all()
        return [dict(row) for row in found]


def _record(kind: type[Row], row: Any) -> Row:
    """A table's row as its dataclass (the columns it names; a table may have more)."""
    return kind(**{name: row[name] for name in kind.__dataclass_fields__})


def _move(row: Any) -> Move:
    return Move(row["seq"], json.loads(row["decisions"]), json.loads(row["shown"]), row["chosen_at"])


def _exchange(row: Any) -> Exchange:
    """An exchange as read back: from its row as the table holds it (the outcome as JSON text)."""
    return Exchange(
        **{name: row[name] for name in Exchange.__dataclass_fields__}
        | {"outcome": json.loads(row["outcome"])}
    )


def _move_row(game_id: int, move: Move) -> dict[str, Any]:
    return {"game_id": game_id, "seq": move.seq, "decisions": json.dumps(move.decisions),
            "shown": json.dumps(move.shown, ensure_ascii=False), "chosen_at": move.chosen_at}  # fmt: skip


def _private(database: Path, url: str) -> None:
    """The SQLite file, created readable by its owner only (its write-ahead log and index take its mode)."""
    if database.name == ":memory:":
        return
    try:
        database.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
        if database.exists():
            if database.stat().st_mode & 0o077:
                os.chmod(database, 0o600)
        else:
            os.close(os.open(database, os.O_CREAT | os.O_WRONLY, 0o600))
    except OSError as error:
        raise ConfigError(url, "--db", f"cannot be created: {error.strerror} ({database})") from None


def _sqlite_pragmas(connection: Any, _: Any) -> None:
    cursor = connection.cursor()
    cursor.execute("PRAGMA journal_mode=WAL")
    cursor.execute("PRAGMA synchronous=FULL")
    cursor.execute("PRAGMA secure_delete=ON")  # deleted rows are zeroed, whatever SQLite's build says
    cursor.execute("PRAGMA foreign_keys=ON")
    cursor.execute("PRAGMA busy_timeout=10000")
    cursor.close()


def sqlite_file(url: str) -> Path | None:
    """The file of a SQLite URL (None for another database)."""
    prefix = "sqlite:///"
    return Path(url[len(prefix) :]) if url.startswith(prefix) and len(url) > len(prefix) else None
