"""A study as its participants go through it, one request at a time, everything derived from the store.

`Conductor` is what the web server asks: a participant arrives (and agrees to the consent text), sees where
they are (`view`), sends a line and a gesture (`reply`), answers the questionnaire after a game (`answer`), or
withdraws. Where they are is worked out from the store at every request: their games in order, the first that
is not over being played, a game over whose questionnaire is not answered being asked about, and the
completion code when every game is answered. So a participant who reloads, or comes back with their link,
continues where they were, and so does everyone after a restart. A game being played is kept running in memory
between requests (`hmarl.serve.game.Live`, at most `LIVE` of them, the most recently played), so that a reply
plays one step; one that is not is rebuilt from the store by replaying it.

Every input is checked before anything is stored (`Refused`, which the server turns into a 4xx): a line of at
most `MAX_TEXT` characters, a gesture of the domain's, answers to exactly the questionnaire's items within its
scale. A participant's requests are served one at a time (a lock per participant); an online condition's under
its learner's lock, so that it learns in the order of commits.
"""

from __future__ import annotations

import re
import secrets
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from contextlib import nullcontext
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from hmarl.errors import ConfigError
from hmarl.play.io import MAX_LINE, clean
from hmarl.serve.game import Input, Live, Played, Robot, Shown
from hmarl.serve.online import Online
from hmarl.serve.order import game_seed, games_of
from hmarl.serve.store import Game, Move, Participant, PlannedGame, Store
from hmarl.serve.studyfile import StudyFile

MAX_TEXT = MAX_LINE
"""Characters of a line a participant may send: as many as `hmarl play` reads."""


TOUCH_EVERY = 15.0
"""Seconds between two records of a participant's last request: idleness is measured to this, and a request
inside it writes nothing but what it changes."""


LIVE = 500
"""Games kept running in memory at most (each a parked thread); the least recently played is set aside first.
"""


KEY = re.compile(r"[A-Za-z0-9_-]{8,64}")
"""An idempotency key, as the page makes one per reply."""
NAME_ACT = "name"
"""The user act of telling one's name: where the robot expects it, the page offers a made-up first name."""
HIDDEN_NOTES = ("understood:", "reward")
"""The notes the participant is not shown unless the study file asks (`show_notes`)."""


class Refused(Exception):
    """A request that is not valid: `status` is the HTTP status it gets (400 malformed, 403 no such session,
    409 not now, 410 expired), `message` what it says. Nothing of it is stored."""

    def __init__(self, status: int, message: str, **extra: Any) -> None:
        super().__init__(message)
        self.status, self.message, self.extra = status, message, extra


@dataclass(frozen=True)
class Line:
    """One exchange as the page lists it: what the robot said and made, what the person sent."""

    said: str | None
    gesture: str | None
    text: str
    their_gesture: str


class Conductor:
    """The study `study` over the store `store` (see the module docstring). `online_root` holds the online
    conditions' run directories; `clock` gives the time (seconds)."""

    def __init__(
        self, study: StudyFile, store: Store, *, online_root: Path, clock: Callable[[], float] = time.time
    ) -> None:
        self.study, self.store, self.clock = study, store, clock
        self.robots: dict[str, Robot] = {}
        self.online: dict[str, Online] = {}
        domain = None
        for c in study.conditions:
            key = f"conditions.{c.name}.run"
            robot = Robot.load(c.run, gestures=c.gestures, mapping=c.handcoded, file=str(study.file), key=key)
            if domain is not None and robot.domain.name != domain[1]:
                raise ConfigError(str(study.file), key, f"its domain {robot.domain.name!r} is not "
                                                        f"{domain[1]!r}, "
                                  f"condition {domain[0]}'s: a study plays one domain")  # fmt: skip
            domain = domain or (c.name, robot.domain.name)
            _plays_length(robot, study, key)
            _trained_under(robot, study, key)
            self.robots[c.name] = robot
            if c.online:
                self.online[c.name] = Online(c.name, robot, online_root / c.name, source=c.run)
        first = self.robots[study.conditions[0].name]
        self.gestures = first.gestures
        self.descriptions = {g.name: g.description for g in first.domain.nonverbal}
        self.acknowledgements = first.domain.acknowledgements
        self.none_gesture = first.domain.nonverbal[first.domain.none_gesture].name
        self._locks: dict[int, threading.Lock] = {}
        self._guard = threading.Lock()
        self._live: OrderedDict[int, Live] = OrderedDict()
        """The games being played, by id (see the module docstring); changed under `_guard`."""
        for online in self.online.values():
            online.resume(store)

    # Arriving and leaving

    def arrive(
        self,
        external_id: str | None = None,
        *,
        platform: dict[str, str] | None = None,
        holding: str | None = None,
    ) -> str:
        """A participant who agreed to the consent text: their token, the only key to their session. A new
        one, unless `external_id` (from their link) is known: then only the token they already hold
        (`holding`, from their cookie) opens it again, and any other arrival with that id is refused (409),
        the session untouched. A platform id is no secret: it never opens, resets or withdraws a session."""
        now = self.clock()
        if external_id is not None:
            external_id = _external(external_id)
            known = self.store.participant_by_external(external_id)
            if known is not None:
                held = self.store.participant(holding) if isinstance(holding, str) and holding else None
                if held is not None and held.id == known.id:
                    return str(holding)
                raise Refused(409, "this study was already started with this id, in another browser")
        token = secrets.token_urlsafe(24)
        kept = platform if "platform_ids" in self.study.collect else None
        self.store.add_participant(
            token=token, external_id=external_id, now=now, plan=self._plan, platform=kept
        )
        return token

    def _plan(self, number: int) -> list[PlannedGame]:
        study = self.study
        names = [c.name for c in study.conditions]
        conditions = ([study.practice] if study.practice else []) + games_of(
            names, study.games, study.order, number, study.seed
        )
        practice = 1 if study.practice else 0
        return [
            PlannedGame(position, condition, position < practice, game_seed(study.seed, number, position))
            for position, condition in enumerate(conditions)
        ]

    def withdraw(self, token: str) -> dict[str, Any]:
        """Delete everything of the participant. An online learner keeps what it learnt from them (it cannot
        unlearn, and their words are not in it): it is checkpointed first, so that a restart does not replay
        their exchanges, which are gone, into a learner that differs from the one that ran."""
        participant = self._participant(token)
        with self._lock(participant.id):
            games = self.store.games(participant.id)
            for game in games:
                self._set_aside(game.id)
            played = {g.condition for g in games if g.started_at is not None}
            for name in sorted(played & set(self.online)):
                online = self.online[name]
                with online.lock:
                    taken = online.snapshot()
                online.write(taken)  # on disk before their exchanges are deleted
            self.store.withdraw(participant.id)
        return {"phase": "withdrawn", "return_code": self.study.return_code}

    def stop(self) -> None:
        """Checkpoint every online learner and end the live games' threads (the server is stopping)."""
        with self._guard:
            live, self._live = list(self._live.values()), OrderedDict()
        for game in live:
            game.close()
        for online in self.online.values():
            with online.lock:
                taken = online.snapshot()
            online.write(taken)
            online.close()

    # Where a participant is

    def view(self, token: str) -> dict[str, Any]:
        participant = self._participant(token)
        with self._lock(participant.id):
            return self._view(participant)

    def _view(self, participant: Participant) -> dict[str, Any]:
        games = self.store.games(participant.id)
        total = sum(1 for g in games if not g.practice)
        for game in games:
            number = sum(1 for g in games if not g.practice and g.position <= game.position)
            place = {"position": game.position, "practice": game.practice, "number": number, "of": total}
            if game.ended is None:
                if game.started_at is None:
                    self._start(game)
                view = self._game_view(self.store.game(game.id), participant)
                return {"phase": "game", "game": place, **view}
            if not self.store.answers(game.id):
                questionnaire = self.study.questionnaire
                items = [
                    {"name": i.name, "text": i.text, "low": i.low, "high": i.high}
                    for i in questionnaire.every()
                ]
                return {
                    "phase": "questionnaire",
                    "game": place,
                    "points": questionnaire.points,
                    "items": items,
                    "summary": {"turns": game.turns, "reward": game.reward, "ended": game.ended},
                }
        if participant.finished_at is None:
            self.store.touch(participant.id, self.clock(), finished=True)
        code, url = self.study.completion_code, self.study.completion_url
        return {"phase": "done", "completion_code": code, "check_code": participant.check_code,
                "completion_url": None if url is None else url.replace("{code}", code)}  # fmt: skip

    def _start(self, game: Game) -> None:
        robot = self.robots[game.condition]
        online = self.online.get(game.condition)
        with online.lock if online is not None else nullcontext():
            live = Live(robot, game.seed, (), (), rng=online.rng if online else None)
            played = live.played
            shown = _carried(played.shown, None)
            try:
                self.store.start_game(
                    game.id, Move(0, [list(d) for d in played.decisions], asdict(shown), self.clock())
                )
            except BaseException:
                live.close()
                raise
            self._keep_live(game.id, live)

    def _game_view(self, game: Game, participant: Participant) -> dict[str, Any]:
        study = self.study
        moves = self.store.moves(game.id)
        exchanges = self.store.exchanges(game.id)
        lines = [
            asdict(Line(m.shown.get("said"), m.shown.get("gesture"), e.text, e.gesture))
            for m, e in zip(moves, exchanges, strict=False)
        ]
        shown = dict(moves[-1].shown)
        expects = tuple(shown.pop("expects", ()) or ())
        if not study.show_notes:  # what it understood and the reward are the study's, not the participant's
            shown["notes"] = [n for n in shown.get("notes", ()) if not n.startswith(HIDDEN_NOTES)]
        names = study.made_up_names
        return {
            "shown": shown,
            "lines": lines,
            "turns": game.turns,
            "gestures": [{"name": name, "description": self.descriptions[name]} for name in self.gestures],
            "none_gesture": self.none_gesture,
            "acknowledge": bool(expects) and set(expects) <= set(self.acknowledgements),
            "made_up_name": names[participant.number % len(names)] if NAME_ACT in expects else None,
            "instructions": study.instructions if game.position == 0 else None,
        }

    # Playing and answering

    def reply(self, token: str, text: Any, gesture: Any, key: Any = None) -> dict[str, Any]:
        """The participant's line and gesture in their current game: checked, played, committed; their
        view. `key` is the page's idempotency key of this reply: a resend of a reply already committed (its
        answer was lost) is recognised by it, and gets the view without being stored twice."""
        line, made = self._line(text), self._gesture(gesture)
        if key is not None and (not isinstance(key, str) or not KEY.fullmatch(key)):
            raise Refused(400, "key: expected 8-64 letters, digits, '-' or '_'")
        participant = self._participant(token)
        with self._lock(participant.id):
            games = self.store.games(participant.id)
            if key is not None and any(
                e.request_key == key
                for g in games
                if g.started_at is not None
                for e in self.store.exchanges(g.id)
            ):
                return self._view(participant)
            game = next((g for g in games if g.ended is None), None)
            if game is None or any(not self.store.answers(g.id) for g in games if g.position < game.position):
                phase = self._view(participant)["phase"]
                raise Refused(409, f"there is no game to reply in now (the page is at the {phase})")
            if game.started_at is None:  # its page was never asked for: begin it as the page would have
                self._start(game)
            online = self.online.get(game.condition)
            with online.lock if online is not None else nullcontext():
                self._play(game, Input(line, made), online, key)
            return self._view(participant)

    def _play(self, game: Game, new: Input, online: Online | None, key: str | None) -> None:
        moves = self.store.moves(game.id)
        live = self._live_game(game, moves, online)
        decisions = live.played.decisions
        try:
            played = live.send(new, learn=online is not None, rng=online.rng if online else None)
            self._commit(game, new, played, decisions, moves[-1], online, key)
        except BaseException:
            self._set_aside(game.id)  # memory never runs ahead of the store: the next reply rebuilds the game
            raise
        if played.ended is not None:
            self._set_aside(game.id)

    def _live_game(self, game: Game, moves: list[Move], online: Online | None) -> Live:
        """The game being played, kept or rebuilt from what the store holds of it."""
        with self._guard:
            live = self._live.get(game.id)
            if live is not None:
                self._live.move_to_end(game.id)
                return live
        decisions = [tuple(d) for m in moves for d in m.decisions]
        inputs = [Input(e.text, e.gesture) for e in self.store.exchanges(game.id)]
        live = Live(
            self.robots[game.condition], game.seed, decisions, inputs, rng=online.rng if online else None
        )
        self._keep_live(game.id, live)
        return live

    def _keep_live(self, game_id: int, live: Live) -> None:
        with self._guard:
            self._live[game_id] = live
            while len(self._live) > LIVE:
                self._live.popitem(last=False)[1].close()

    def _set_aside(self, game_id: int) -> None:
        with self._guard:
            live = self._live.pop(game_id, None)
        if live is not None:
            live.close()

    def _commit(
        self,
        game: Game,
        new: Input,
        played: Played,
        decisions: tuple[Any, ...],
        last: Move,
        online: Online | None,
        key: str | None,
    ) -> None:
        """Store the input `new` and what the game did after it (`played`; `decisions` were made before it,
        `last` the move it answered)."""
        now = self.clock()
        seq = played.consumed
        completed = [o for o in played.outcomes if o.input == seq - 1]
        outcome = asdict(completed[0]) if completed else {}
        turn = completed[0].turn if completed else len(played.outcomes) + 1
        following = None
        if played.ended is None:
            shown = _carried(played.shown, last.shown)
            following = Move(seq, [list(d) for d in played.decisions[len(decisions) :]], asdict(shown), now)
        exchange = {"seq": seq, "turn": turn, "text": new.text, "gesture": new.gesture, "outcome": outcome,
                    "shown_at": last.chosen_at, "replied_at": now, "request_key": key}  # fmt: skip
        exchange_id = self.store.commit_exchange(
            game.id, exchange, following, ended=played.ended, turns=len(played.outcomes),
            reward=played.reward, imitations=played.imitations,
        )  # fmt: skip
        if online is not None:
            online.done(exchange_id)

    def answer(self, token: str, answers: Any) -> dict[str, Any]:
        """The questionnaire's answers after the participant's last game: every item, each a whole number on
        the scale; their view."""
        questionnaire = self.study.questionnaire
        if not isinstance(answers, dict):
            raise Refused(400, "answers: expected an object of item: value")
        names = [i.name for i in questionnaire.every()]
        if sorted(answers) != sorted(names):
            raise Refused(400, f"answers: expected exactly the items {', '.join(names)}")
        for name, value in answers.items():
            if (
                isinstance(value, bool)
                or not isinstance(value, int)
                or not 1 <= value <= questionnaire.points
            ):
                raise Refused(
                    400, f"answers.{name}: expected a whole number from 1 to {questionnaire.points}"
                )
        participant = self._participant(token)
        with self._lock(participant.id):
            view = self._view(participant)
            if view["phase"] != "questionnaire":
                raise Refused(
                    409, f"there is no questionnaire to answer now (the page is at the {view['phase']})"
                )
            game = next(g for g in self.store.games(participant.id) if g.position == view["game"]["position"])
            shown_at = game.ended_at or self.clock()
            self.store.answer(game.id, dict(answers), shown_at=shown_at, now=self.clock())
            return self._view(participant)

    # Checks

    def opens(self, token: Any) -> bool:
        """Whether `token` opens a session now (it is one's, and not expired)."""
        try:
            self._participant(token)
        except Refused:
            return False
        return True

    def _participant(self, token: Any) -> Participant:
        if not isinstance(token, str) or not 16 <= len(token) <= 64:
            raise Refused(403, "no such session")
        participant = self.store.participant(token)
        if participant is None:
            raise Refused(403, "no such session")
        now, study = self.clock(), self.study
        idle = now - participant.last_seen
        if idle > (study.idle_minutes + study.grace_minutes) * 60 and participant.finished_at is None:
            raise Refused(
                410, f"this session expired after {study.idle_minutes:g} idle minutes",
                return_code=study.return_code,
            )  # fmt: skip
        # idle longer than idle_minutes but within the grace: the link resumes the session
        if now - participant.last_seen >= TOUCH_EVERY:
            self.store.touch(participant.id, now)
        return participant

    def _line(self, text: Any) -> str:
        if not isinstance(text, str):
            raise Refused(400, "text: expected a line of text")
        if len(text) > MAX_TEXT:
            raise Refused(400, f"text: at most {MAX_TEXT} characters, got {len(text)}")
        return clean(text)

    def _gesture(self, gesture: Any) -> str:
        if gesture in ("", None):
            return ""
        if not isinstance(gesture, str) or gesture not in self.gestures:
            raise Refused(400, "gesture: not one of the domain's gestures")
        return "" if gesture == self.none_gesture else gesture

    def _lock(self, participant_id: int) -> threading.Lock:
        with self._guard:
            return self._locks.setdefault(participant_id, threading.Lock())


def _plays_length(robot: Robot, study: StudyFile, key: str) -> None:
    """Refuse a condition whose domain does not play the study's `length`."""
    played = {name: steps for name, (_, steps) in robot.domain.lengths.items()}
    for name, steps in study.length.items():
        if name not in played:
            raise ConfigError(str(study.file), f"length.{name}", f"{robot.domain.name!r} has no such length "
                              f"(its lengths: {', '.join(played) or 'none'})")  # fmt: skip
        if played[name] != steps:
            raise ConfigError(
                str(study.file), key, f"its domain {robot.domain.name!r} plays {name} {played[name]}, the "
                f"study's length is {steps}: train the condition's run under a domain of that length (e.g. "
                "configs/domains/quiz_short.yaml, the Quiz with length: {rounds: 1, questions: 1})"
            )  # fmt: skip


def _trained_under(robot: Robot, study: StudyFile, key: str) -> None:
    """Refuse a condition whose run was not trained under the study's `reading`."""
    from hmarl.sim.readings import READINGS

    if study.reading is None:
        return
    named, env = READINGS[study.reading], robot.config.env
    if env.reading != named.reading or env.users != named.users:
        raise ConfigError(
            str(study.file), key, f"its run was trained under {env.reading} with {env.users} users, not the "
            f"study's reading {study.reading!r} ({named.reading}, {named.users} users)"
        )  # fmt: skip


def _external(external_id: str) -> str:
    if not isinstance(external_id, str) or not 1 <= len(external_id) <= 128 or not external_id.isprintable():
        raise Refused(400, "the link's participant id: expected 1-128 printable characters")
    return external_id


def _carried(shown: Shown, before: dict[str, Any] | None) -> Shown:
    """What the page shows: a line the robot did not understand leaves its words, gesture and what it expects
    on the page."""
    if shown.said is None and before is not None:
        expects = tuple(before.get("expects", ()))
        return Shown(before.get("said"), before.get("gesture"), shown.notes, expects)
    return shown
