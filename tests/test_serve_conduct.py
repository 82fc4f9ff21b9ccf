"""A study as participants go through it, every step derived from the store: arrive, play each game, answer
after it, finish with the code; a reload or a restarted server continues where they were; bad input refused
with nothing stored; an online learner that, restarted from its checkpoint, equals one never stopped; a
withdrawal."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pytest

from hmarl.errors import ConfigError
from hmarl.paths import ROOT
from hmarl.serve import store as store_module
from hmarl.serve.conduct import MAX_TEXT, Conductor, Refused
from hmarl.serve.store import Store
from hmarl.serve.studyfile import read_study

RUN = ROOT / "checkpoints" / "quiz_joint"
REPLIES = [
    "My name is Ana",
    "yes",
    "you ask me",
    "ok",
    "2",
    "I don't know",
    "blorp",
    "yes",
    "1",
    "ok",
    "I want to ask you",
    "What is the capital of Italy: Rome, Milan or Turin?",
    "correct",
    "ok",
    "stop",
    "yes",
    "bye",
]
STUDY = f"""\
title: A test study
consent: You agree.
conditions:
  learnt: {{run: {RUN}}}
  silent: {{run: {RUN}, gestures: verbal_only}}
  online: {{run: {RUN}, online: true}}
games: 2
order: fixed
questionnaire:
  points: 5
  source: own items
  items:
    - {{name: performance, text: "How well did it play?", low: badly, high: well}}
  attention:
    - {{name: check, text: "Choose 4.", low: a, high: b, expect: 4}}
completion_code: DONE-1
idle_minutes: 10
return_code: BACK-1
"""


class Clock:
    def __init__(self) -> None:
        self.now = 1000.0

    def __call__(self) -> float:
        self.now += 1.0
        return self.now


def _conductor(tmp_path: Path, clock: Clock, text: str = STUDY, every: int = 20) -> Conductor:
    path = tmp_path / "study.yaml"
    path.write_text(text, encoding="utf-8")
    study = read_study(path)
    conductor = Conductor(
        study,
        Store(f"sqlite:///{tmp_path / 'study.db'}", study),
        online_root=tmp_path / "online",
        clock=clock,
    )
    for online in conductor.online.values():
        online.every = every
    return conductor


def _play(conductor: Conductor, token: str, start: int = 0, limit: int = 200) -> tuple[dict[str, Any], int]:
    """Reply until the game is over (or `limit` replies): the view after, and the replies sent."""
    view = conductor.view(token)
    sent = 0
    while view["phase"] == "game" and sent < limit:
        gestures = [g["name"] for g in view["gestures"]]
        k = start + sent
        view = conductor.reply(
            token, REPLIES[k % len(REPLIES)], gestures[(3 * k) % len(gestures)] if k % 4 else ""
        )
        sent += 1
    return view, sent


def _rows(conductor: Conductor) -> dict[str, int]:
    return {
        name: len(conductor.store.rows(name))
        for name in ("participants", "games", "moves", "exchanges", "answers")
    }


def test_a_participant_plays_every_game_answers_after_each_and_gets_the_code(tmp_path: Path) -> None:
    clock = Clock()
    conductor = _conductor(
        tmp_path, clock, STUDY.replace("  online: {run: " + str(RUN) + ", online: true}\n", "")
    )
    token = conductor.arrive()
    view = conductor.view(token)
    assert view["phase"] == "game" and view["game"]["number"] == 1 and view["game"]["of"] == 2
    assert view["shown"]["said"].startswith("Hi") and view["lines"] == []
    for number in (1, 2):
        view, sent = _play(conductor, token)
        assert view["phase"] == "questionnaire" and view["game"]["number"] == number and sent > 5
        assert [i["name"] for i in view["items"]] == ["performance", "check"]
        view = conductor.answer(token, {"performance": 3, "check": 4})
    check = conductor.store.participants()[0].check_code
    assert view == {"phase": "done", "completion_code": "DONE-1", "check_code": check, "completion_url": None}
    assert re.fullmatch(r"[0-9A-F]{8}", check)
    games = conductor.store.rows("games")
    assert [g["condition"] for g in games] == ["learnt", "silent"] and all(g["ended"] for g in games)
    exchanges = conductor.store.rows("exchanges")
    assert [e["seq"] for e in exchanges if e["game_id"] == games[0]["id"]][:3] == [1, 2, 3]
    assert any(e["outcome"] == "{}" for e in exchanges)  # "blorp" was not understood, and is kept
    silent = [e for e in exchanges if e["game_id"] == games[1]["id"] and e["outcome"] != "{}"]
    assert {json.loads(e["outcome"])["gesture"] for e in silent} == {"None"}


def test_a_reload_and_a_restarted_server_continue_where_the_participant_was(tmp_path: Path) -> None:
    clock = Clock()
    conductor = _conductor(tmp_path, clock)
    token = conductor.arrive()
    _play(conductor, token, limit=7)
    before = conductor.view(token)
    assert before == conductor.view(token)  # a reload changes nothing
    restarted = _conductor(tmp_path, clock)
    assert restarted.view(token) == before
    _, sent = _play(restarted, token, start=7)
    (tmp_path / "ref").mkdir()
    reference = _conductor(tmp_path / "ref", clock)
    other = reference.arrive()
    _, whole_sent = _play(reference, other)
    assert sent + 7 == whole_sent
    assert [e["text"] for e in restarted.store.rows("exchanges")] == [
        e["text"] for e in reference.store.rows("exchanges")
    ]


@pytest.mark.parametrize(
    ("call", "status"),
    [
        (lambda c, t: c.reply(t, "x" * (MAX_TEXT + 1), ""), 400),
        (lambda c, t: c.reply(t, "yes", "Moonwalk"), 400),
        (lambda c, t: c.reply(t, ["yes"], ""), 400),
        (lambda c, t: c.reply("forged-token-forged-token", "yes", ""), 403),
        (lambda c, t: c.reply(None, "yes", ""), 403),
        (lambda c, t: c.answer(t, {"performance": 3, "check": 4}), 409),
        (lambda c, t: c.answer(t, {"performance": 9, "check": 4}), 400),
        (lambda c, t: c.answer(t, {"performance": 3}), 400),
        (lambda c, t: c.answer(t, {"performance": True, "check": 4}), 400),
        (lambda c, t: c.arrive("x" * 500), 400),
    ],
)
def test_bad_input_is_refused_and_nothing_is_stored(tmp_path: Path, call: Any, status: int) -> None:
    conductor = _conductor(tmp_path, Clock())
    token = conductor.arrive()
    conductor.view(token)
    before = _rows(conductor)
    with pytest.raises(Refused) as raised:
        call(conductor, token)
    assert raised.value.status == status
    assert _rows(conductor) == before


def test_an_idle_session_expires(tmp_path: Path) -> None:
    clock = Clock()
    conductor = _conductor(tmp_path, clock)
    token = conductor.arrive()
    conductor.view(token)
    clock.now += 11 * 60  # idle past idle_minutes (10), within the grace (30): the link resumes it
    assert conductor.view(token)["phase"] == "game"
    clock.now += 41 * 60  # past both: expired, with the study's return code
    with pytest.raises(Refused) as raised:
        conductor.view(token)
    assert raised.value.status == 410 and raised.value.extra == {"return_code": "BACK-1"}


def test_a_platform_id_alone_never_opens_resets_or_withdraws_a_session(tmp_path: Path) -> None:
    """The hijack: a known PROLIFIC_PID from another browser gets a refusal and the owner's session is
    untouched; the owner's own token (their cookie) opens it again."""
    conductor = _conductor(tmp_path, Clock(), STUDY + "arrival: link\nlink_parameter: PROLIFIC_PID\n")
    first = conductor.arrive("P-17", platform={"STUDY_ID": "S1"})
    _play(conductor, first, limit=3)
    before = conductor.view(first)
    for holding in (None, "", "x" * 30, conductor.arrive("P-18")):
        with pytest.raises(Refused) as raised:
            conductor.arrive("P-17", holding=holding)
        assert raised.value.status == 409
    assert conductor.view(first) == before  # the owner is not locked out, and nothing of theirs changed
    assert conductor.arrive("P-17", holding=first) == first
    assert len(conductor.store.participants()) == 2


ONLINE = STUDY.replace("games: 2\norder: fixed", "games: 1\norder: fixed").replace(
    "  learnt: {run: " + str(RUN) + "}\n  silent: {run: " + str(RUN) + ", gestures: verbal_only}\n", ""
)


@pytest.mark.parametrize("every", [3, 1000])
def test_a_restarted_online_learner_equals_one_never_stopped(tmp_path: Path, every: int) -> None:
    """Two participants interleaved in the online condition; the server is restarted (its learner resumed from
    its checkpoint, the exchanges since replayed) and they finish; the learner equals that of a server never
    stopped that was sent the same replies in the same order."""
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    clock = Clock()
    stopped = _conductor(tmp_path / "a", clock, ONLINE, every)
    whole = _conductor(tmp_path / "b", clock, ONLINE, every)
    tokens = {name: (stopped.arrive(), whole.arrive()) for name in ("p", "q")}
    for name in ("p", "q", "p", "q"):
        a, b = tokens[name]
        sent = len(stopped.store.rows("exchanges"))
        _play(stopped, a, start=sent, limit=4)
        _play(whole, b, start=sent, limit=4)
    stopped = _conductor(tmp_path / "a", clock, ONLINE, every)  # restarted: no stop(), as after a SIGKILL
    for name in ("p", "q"):
        a, b = tokens[name]
        sent = len(stopped.store.rows("exchanges"))
        va, _ = _play(stopped, a, start=sent)
        vb, _ = _play(whole, b, start=sent)
        assert va["phase"] == vb["phase"] == "questionnaire"
    assert (
        stopped.online["online"].robot.learner.state_dict()
        == whole.online["online"].robot.learner.state_dict()
    )
    assert [e["text"] for e in stopped.store.rows("exchanges")] == [
        e["text"] for e in whole.store.rows("exchanges")
    ]
    stopped.stop()
    run = tmp_path / "a" / "online" / "online"
    assert (run / "config.yaml").is_file() and (run / "run.json").is_file()
    from hmarl.runs.evaluation import load_run

    loaded = load_run(run).learner  # hmarl evaluate and play read it as a run: the learner as it ended
    assert loaded.state_dict() == stopped.online["online"].robot.learner.state_dict()


def test_a_withdrawal_removes_every_row_of_the_participant(tmp_path: Path) -> None:
    conductor = _conductor(tmp_path, Clock())
    stays, leaves = conductor.arrive(), conductor.arrive()
    _play(conductor, stays, limit=4)
    _play(conductor, leaves, limit=4)
    conductor.withdraw(leaves)
    with pytest.raises(Refused):
        conductor.view(leaves)
    assert len(conductor.store.participants()) == 1
    kept = {g["id"] for g in conductor.store.rows("games")}
    assert all(e["game_id"] in kept for e in conductor.store.rows("exchanges"))
    assert all(m["game_id"] in kept for m in conductor.store.rows("moves"))
    assert conductor.view(stays)["phase"] == "game"


def test_a_reply_whose_commit_fails_leaves_nothing_played_past_the_store(
    tmp_path: Path, monkeypatch: Any
) -> None:
    """The database refuses one commit mid-game: the reply fails, and the game (kept live in memory) is set
    aside, so that the same reply sent again plays as if the failed one had never come."""
    clock = Clock()
    conductor = _conductor(tmp_path, clock)
    token = conductor.arrive()
    _play(conductor, token, limit=5)
    commit = conductor.store.commit_exchange

    def refused(*args: Any, **kwargs: Any) -> int:
        raise OSError("disk full")

    monkeypatch.setattr(conductor.store, "commit_exchange", refused)
    gestures = [g["name"] for g in conductor.view(token)["gestures"]]
    with pytest.raises(OSError, match="disk full"):
        conductor.reply(token, REPLIES[5], gestures[15])
    monkeypatch.setattr(conductor.store, "commit_exchange", commit)
    _, sent = _play(conductor, token, start=5)
    (tmp_path / "ref").mkdir()
    reference = _conductor(tmp_path / "ref", clock)
    other = reference.arrive()
    _, whole = _play(reference, other)
    assert 5 + sent == whole

    def played(store: Store) -> list[tuple[Any, ...]]:
        moves = [(m["seq"], m["decisions"], m["shown"]) for m in store.rows("moves")]
        exchanges = [
            (e["seq"], e["turn"], e["text"], e["gesture"], e["outcome"]) for e in store.rows("exchanges")
        ]
        return moves + exchanges

    assert played(conductor.store) == played(reference.store)


@pytest.mark.parametrize("keep", [100, 2])
def test_what_the_store_keeps_in_memory_is_what_a_fresh_store_reads(
    tmp_path: Path, monkeypatch: Any, keep: int
) -> None:
    """Four participants through games, questionnaires, a return by link and a withdrawal, with room in memory
    for all or for two (so that some are forgotten and read again): every read of the serving store, types
    included, equals a new store's of the same file."""
    monkeypatch.setattr(store_module, "KEEP", keep)
    clock = Clock()
    conductor = _conductor(
        tmp_path, clock, STUDY.replace("order: fixed", "order: fixed\narrival: link\nlink_parameter: pid")
    )
    tokens = [conductor.arrive(f"person-{i}") for i in range(4)]
    for round_ in range(3):
        for i, token in enumerate(tokens):
            view, _ = _play(conductor, token, start=5 * i + round_, limit=3 + i)
            if view["phase"] == "questionnaire":
                conductor.answer(token, {"performance": 1 + i, "check": 4})
    assert conductor.arrive("person-1", holding=tokens[1]) == tokens[1]  # back with their link and cookie
    _play(conductor, tokens[1], limit=2)
    conductor.withdraw(tokens[3])
    fresh = Store(conductor.store.url, conductor.study)
    for token in tokens:
        participant = conductor.store.participant(token)
        assert repr(participant) == repr(fresh.participant(token))
        if participant is None:
            continue
        games = conductor.store.games(participant.id)
        assert repr(games) == repr(fresh.games(participant.id))
        for game in games:
            for read in ("game", "moves", "exchanges", "answers"):
                ours, theirs = getattr(conductor.store, read)(game.id), getattr(fresh, read)(game.id)
                assert repr(ours) == repr(theirs), (read, game.id)
    assert sum(
        len(conductor.store.exchanges(g.id)) for p in fresh.participants() for g in fresh.games(p.id)
    ) == len(fresh.rows("exchanges"))


def _same(a: Any, b: Any) -> bool:
    """Two learner states equal to the bit, tensors included."""
    import torch

    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple):
        return (
            isinstance(b, list | tuple)
            and len(a) == len(b)
            and all(_same(x, y) for x, y in zip(a, b, strict=True))
        )
    if isinstance(a, torch.Tensor):
        return isinstance(b, torch.Tensor) and a.dtype == b.dtype and torch.equal(a, b)
    return bool(a == b)


def test_a_restarted_neural_online_learner_equals_one_never_stopped(tmp_path: Path) -> None:
    """The same for the neural learner (a network trained for 20 episodes, then online): on one machine and
    torch build its updates are deterministic, so the restarted learner equals, tensor for tensor, the one
    never stopped (replay buffers, optimisers and their generators included)."""
    from hmarl.cli import main

    run = tmp_path / "neural"
    experiment = ROOT / "configs" / "experiments" / "quiz_joint_neural.yaml"
    assert main(["train", str(experiment), "--out", str(run), "--set", "train.episodes=20"]) == 0
    text = ONLINE.replace(str(RUN), str(run))
    for name in ("a", "b"):
        (tmp_path / name).mkdir()
    clock = Clock()
    stopped, whole = _conductor(tmp_path / "a", clock, text, 5), _conductor(tmp_path / "b", clock, text, 5)
    tokens = [(stopped.arrive(), whole.arrive()) for _ in range(2)]
    for rounds in range(2):
        if rounds:
            stopped = _conductor(tmp_path / "a", clock, text, 5)  # restarted without a clean stop
        for a, b in tokens:
            sent = len(stopped.store.rows("exchanges"))
            _play(stopped, a, start=sent, limit=6)
            _play(whole, b, start=sent, limit=6)
    texts = [[e["text"] for e in c.store.rows("exchanges")] for c in (stopped, whole)]
    assert texts[0] == texts[1] and len(texts[0]) > 15
    assert _same(
        stopped.online["online"].robot.learner.state_dict(), whole.online["online"].robot.learner.state_dict()
    )


def test_the_page_offers_a_made_up_name_hides_the_notes_and_continues_acknowledgements(
    tmp_path: Path,
) -> None:
    """Where the robot asks for a name, a made-up one of the study's is offered; what it understood (the
    confidence, the reward) is not shown; a line that expects only an acknowledgement gets Continue, which
    sends the empty reply the person's acknowledgement is."""
    conductor = _conductor(tmp_path, Clock(), STUDY + "made_up_names: [Robin, Kim]\n")
    token = conductor.arrive()
    view = conductor.view(token)
    assert "name" in view["shown"]["said"] and view["made_up_name"] in ("Robin", "Kim")
    assert view["instructions"] and not view["acknowledge"]
    assert {g["name"]: g["description"] for g in view["gestures"]}["NodYes"] == "nods yes"
    seen_acknowledge = False
    for _ in range(60):
        if view["phase"] != "game":
            break
        assert not any(n.startswith(("understood:", "reward")) for n in view["shown"]["notes"])
        if view["acknowledge"]:
            seen_acknowledge = True
            before = len(conductor.store.rows("exchanges"))
            view = conductor.reply(token, "", "")
            outcome = json.loads(conductor.store.rows("exchanges")[-1]["outcome"])
            assert len(conductor.store.rows("exchanges")) == before + 1 and outcome["understood"] == "ack"
        else:
            view = conductor.reply(token, "My name is Robin" if view["made_up_name"] else "yes", "")
    assert seen_acknowledge
    (tmp_path / "notes").mkdir()
    shown = _conductor(tmp_path / "notes", Clock(), STUDY + "show_notes: true\n")
    noted = shown.reply(shown.arrive(), "My name is Kim", "")
    assert any(n.startswith("understood:") for n in noted["shown"]["notes"])


def test_a_checkpoint_is_never_written_while_the_conditions_lock_is_held(
    tmp_path: Path, monkeypatch: Any
) -> None:
    """Every `every` inputs the online learner's checkpoint is written by its writer thread, not by the
    request that holds the condition's lock; the checkpoints come in the order of learning."""
    import threading

    from hmarl.runs import checkpoints

    conductor = _conductor(tmp_path, Clock(), ONLINE, every=2)
    online = conductor.online["online"]

    class Owned:
        """The condition's lock, knowing which thread holds it."""

        def __init__(self) -> None:
            self.lock = threading.Lock()
            self.owner: int | None = None

        def __enter__(self) -> None:
            self.lock.acquire()
            self.owner = threading.get_ident()

        def __exit__(self, *_: Any) -> None:
            self.owner = None
            self.lock.release()

    owned = Owned()
    online.lock = owned  # type: ignore[assignment]
    written: list[int] = []
    write = checkpoints.write

    def recording(run: Path, payload: dict[str, Any], **kwargs: Any) -> Path:
        assert owned.owner != threading.get_ident(), "a checkpoint was written under the condition's lock"
        written.append(payload["last_exchange"])
        return write(run, payload, **kwargs)

    monkeypatch.setattr(checkpoints, "write", recording)
    token = conductor.arrive()
    _play(conductor, token, limit=9)
    online.flush()
    assert len(written) == 4 and written == sorted(written)
    conductor.stop()
    assert len(written) == 5


@pytest.mark.parametrize(
    ("extra", "key", "said"),
    [
        ("length: {rounds: 1, questions: 1}\n", "conditions.learnt.run", "plays rounds 2"),
        ("length: {laps: 1}\n", "length.laps", "no such length"),
        ("reading: response\n", "conditions.learnt.run", "not the study's reading 'response'"),
    ],
)
def test_a_condition_not_of_the_studys_length_or_reading_is_refused(
    tmp_path: Path, extra: str, key: str, said: str
) -> None:
    """The shipped full-length Quiz table cannot serve a study of the short Quiz, nor one that says it was
    trained under another reading: the policy is played on the problem it learnt."""
    with pytest.raises(ConfigError) as raised:
        _conductor(tmp_path, Clock(), STUDY + extra)
    assert raised.value.key == key and said in raised.value.message


def test_the_pilot_plays_the_short_quiz_under_its_reading(tmp_path: Path) -> None:
    from hmarl.paths import CONFIGS

    study = read_study(CONFIGS / "studies" / "quiz_pilot.yaml")
    conductor = Conductor(study, Store(f"sqlite:///{tmp_path / 's.db'}", study), online_root=tmp_path / "o")
    assert study.length == {"rounds": 1, "questions": 1} and study.reading == "default"
    assert all(r.domain.name == "quiz_short" for r in conductor.robots.values())
    conductor.stop()
