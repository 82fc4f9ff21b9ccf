"""A user study's store on SQLite: WAL with synchronous=FULL, the study file's hash kept and held,
participants numbered in arrival order, each request's writes one transaction that a SIGKILL does not undo, a
withdrawal that leaves no row behind."""

from __future__ import annotations

import signal
import sqlite3
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Any

import pytest

from hmarl.errors import ConfigError
from hmarl.paths import CONFIGS
from hmarl.serve.store import Move, PlannedGame, Store, sqlite_file
from hmarl.serve.studyfile import StudyFile, read_study

SHIPPED = CONFIGS / "studies" / "quiz_pilot.yaml"


def _study(tmp_path: Path, extra: str = "") -> StudyFile:
    path = tmp_path / "study.yaml"
    text = SHIPPED.read_text(encoding="utf-8").replace(
        "../../checkpoints", str(CONFIGS.parent / "checkpoints")
    )
    text = text.replace("../baselines/", f"{CONFIGS / 'baselines'}/")
    path.write_text(text + extra, encoding="utf-8")
    return read_study(path)


def _plan(number: int) -> list[PlannedGame]:
    return [
        PlannedGame(i, ("learnt", "handcoded")[(number + i) % 2], i == 0, 100 * number + i) for i in range(3)
    ]


def _exchange(seq: int, text: str = "yes") -> dict[str, object]:
    outcome = {"understood": "yes", "reward": 1.0}
    return {
        "seq": seq,
        "turn": seq,
        "text": text,
        "gesture": "Nod",
        "outcome": outcome,
        "shown_at": 1.0,
        "replied_at": 2.0,
    }


def test_a_new_store_is_sqlite_in_wal_with_full_sync_and_keeps_the_studys_hash(tmp_path: Path) -> None:
    study = _study(tmp_path)
    url = f"sqlite:///{tmp_path / 'study.db'}"
    Store(url, study).close()
    file = sqlite_file(url)
    assert file is not None and file.is_file()
    with sqlite3.connect(file) as db:
        assert db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        meta = dict(db.execute("SELECT key, value FROM meta").fetchall())
    assert meta["study_digest"] == study.digest and meta["schema"] == "2"
    assert file.stat().st_mode & 0o777 == 0o600  # its owner's only; its log and index take its mode
    store = Store(url, study)  # the same study continues
    with store.engine.connect() as db:
        assert db.exec_driver_sql("PRAGMA synchronous").scalar() == 2  # FULL
        assert db.exec_driver_sql("PRAGMA secure_delete").scalar() == 1  # whatever SQLite's build says
    for path in tmp_path.glob("study.db*"):
        assert path.stat().st_mode & 0o077 == 0, path
    store.close()
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    other = _study(elsewhere, "\n# edited\n")  # the same keys, other bytes
    with pytest.raises(ConfigError) as raised:
        Store(url, other)
    assert raised.value.key == "meta.study_digest" and str(tmp_path / "study.db") in str(raised.value)
    assert "another study file" in raised.value.message


def test_a_bad_database_url_is_one_line_naming_it(tmp_path: Path) -> None:
    study = _study(tmp_path)
    (tmp_path / "a-file").write_text("not a directory")
    for url in ("nonsense://x", f"sqlite:///{tmp_path / 'a-file' / 'dir' / 'x.db'}"):
        with pytest.raises(ConfigError) as raised:
            Store(url, study)
        assert raised.value.key == "--db" and raised.value.file == url


def test_participants_games_exchanges_and_a_withdrawal(tmp_path: Path) -> None:
    store = Store(f"sqlite:///{tmp_path / 'study.db'}", _study(tmp_path))
    first, games = store.add_participant(token="tok-a", external_id=None, now=10.0, plan=_plan)
    second, _ = store.add_participant(token="tok-b", external_id="P-2", now=11.0, plan=_plan)
    assert (first.number, second.number) == (0, 1) and first.pseudonym != second.pseudonym
    assert store.participant("tok-a") == first and store.participant("nope") is None
    assert store.participant_by_external("P-2") == second
    assert [(g.position, g.condition, g.practice, g.seed) for g in games] == [
        (0, "learnt", True, 0),
        (1, "handcoded", False, 1),
        (2, "learnt", False, 2),
    ]
    game = games[0]
    store.start_game(game.id, Move(0, [[0, 1]], {"utterance": "Hello!"}, 5.0))
    other = store.games(second.id)[0]
    store.start_game(other.id, Move(0, [[0, 2]], {"utterance": "Hi!"}, 5.5))
    ids = [
        store.commit_exchange(
            game.id,
            _exchange(1),
            Move(1, [[3, 4]], {"utterance": "Ready?"}, 6.0),
            ended=None,
            turns=1,
            reward=1.0,
            imitations=1,
        ),
        store.commit_exchange(
            other.id, _exchange(1, "no"), None, ended="finished", turns=1, reward=-10.0, imitations=0
        ),
        store.commit_exchange(
            game.id, _exchange(2), None, ended="finished", turns=2, reward=11.0, imitations=1
        ),
    ]
    assert ids == sorted(ids)
    assert [m.seq for m in store.moves(game.id)] == [0, 1] and store.moves(game.id)[1].decisions == [[3, 4]]
    assert [e.text for e in store.exchanges(game.id)] == ["yes", "yes"]
    assert [e.id for e in store.exchanges_under("learnt")] == [ids[0], ids[2]]
    assert [e.id for e in store.exchanges_under("learnt", after=ids[0])] == [ids[2]]
    assert store.game(game.id).ended == "finished" and store.game(game.id).reward == 11.0
    store.answer(game.id, {"performance": 4, "fit": 2}, shown_at=7.0, now=8.0)
    assert store.answers(game.id) == {"performance": 4, "fit": 2}
    store.withdraw(first.id)
    assert store.participant("tok-a") is None
    for table in ("games", "moves", "exchanges", "answers"):
        assert all(row.get("game_id", row.get("id")) != game.id for row in store.rows(table)), table
    assert {row["participant_id"] for row in store.rows("games")} == {second.id}
    third, _ = store.add_participant(token="tok-c", external_id=None, now=12.0, plan=_plan)
    assert third.number == 2  # a withdrawn participant's number is not given again
    store.close()


WRITER = """
import sys, time
from hmarl.serve.store import Move, PlannedGame, Store
from hmarl.serve.studyfile import read_study
store = Store(sys.argv[1], read_study(sys.argv[2]))
_, games = store.add_participant(token="t", external_id=None, now=0.0,
                                 plan=lambda n: [PlannedGame(0, "learnt", False, 1)])
store.start_game(games[0].id, Move(0, [], {}, 0.0))
for turn in range(1, 10_000):
    store.commit_exchange(games[0].id, {"seq": turn, "turn": turn, "text": "x" * 200, "gesture": "Nod",
    "outcome": {},
                          "shown_at": 0.0, "replied_at": 0.0}, Move(turn, [], {}, 0.0),
                          ended=None, turns=turn, reward=0.0, imitations=0)
    print(turn, flush=True)
"""


def test_what_was_committed_survives_a_sigkill(tmp_path: Path) -> None:
    """A writer that says "committed" after each commit is SIGKILLed mid-stream: every exchange it announced
    is in the database afterwards, and the database is whole."""
    study = _study(tmp_path)
    url = f"sqlite:///{tmp_path / 'study.db'}"
    script = tmp_path / "writer.py"
    script.write_text(textwrap.dedent(WRITER), encoding="utf-8")
    writer = subprocess.Popen(
        [sys.executable, str(script), url, str(study.file)], stdout=subprocess.PIPE, text=True
    )
    assert writer.stdout is not None
    announced = 0
    for line in writer.stdout:
        announced = int(line)
        if announced >= 40:
            break
    writer.send_signal(signal.SIGKILL)
    writer.wait()
    store = Store(url, study)
    turns = [row["turn"] for row in store.rows("exchanges")]
    assert turns == list(range(1, len(turns) + 1)) and len(turns) >= announced
    with sqlite3.connect(tmp_path / "study.db") as db:
        assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    store.close()


def test_one_server_per_database_a_lock_beside_sqlite_a_lease_elsewhere(
    tmp_path: Path, monkeypatch: Any
) -> None:
    import os

    from hmarl.serve import claim

    study = _study(tmp_path)
    url = f"sqlite:///{tmp_path / 'study.db'}"
    first = claim.Claim(Store(url, study))
    with pytest.raises(ConfigError) as raised:
        claim.Claim(Store(url, study))
    assert raised.value.key == "lock" and f"pid {os.getpid()}" in raised.value.message
    first.release()
    claim.Claim(Store(url, study)).release()  # released, it can be taken again
    monkeypatch.setattr(claim, "sqlite_file", lambda url: None)  # as another database would be: a lease row
    now = [1000.0]
    holder = claim.Claim(Store(url, study), clock=lambda: now[0])
    with pytest.raises(ConfigError) as raised:
        claim.Claim(Store(url, study), clock=lambda: now[0])
    assert raised.value.key == "meta.lease" and f"pid {os.getpid()}" in raised.value.message
    now[0] += claim.LEASE + 1  # its holder was killed: the lease lapsed without renewal
    taker = claim.Claim(Store(url, study), clock=lambda: now[0])
    holder.release()  # a lapsed holder's release leaves the taker's lease alone
    with pytest.raises(ConfigError):
        claim.Claim(Store(url, study), clock=lambda: now[0])
    taker.release()
    claim.Claim(Store(url, study), clock=lambda: now[0]).release()
