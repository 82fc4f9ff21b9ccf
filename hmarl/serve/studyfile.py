"""A user study's file, `hmarl serve STUDY.yaml` (docs/user-study.md): what the participants play and answer.

It names the conditions (each a trained run or checkpoint, optionally with its gestures replaced by a
baseline's, or an online learner that goes on learning from every participant of it), the games each
participant plays and their order, an optional practice game, the consent text, the questionnaire after each
game (its items, the scale they come from, attention checks), the completion code and how participants arrive
(a token the server mints, or an id from the link). It is read through the one schema reader, so every mistake
names the file, the key and the value, all of them in one reading; `digest` is the hash of its bytes, which
the store keeps with the data so that a server refuses to continue a database made under another file.

The conditions' runs are only checked to exist here; loading them (their domain, their learners) is the
server's, which names this file's key when one cannot be used.
"""

from __future__ import annotations

import dataclasses
import hashlib
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from hmarl.errors import ConfigError
from hmarl.reader import Mistakes, Reader, Settings, setting, shown
from hmarl.yamlio import load_yaml

Order = Literal["counterbalanced", "fixed"]
"""`counterbalanced`: a balanced Latin square over the conditions when each participant plays each condition
once, a balanced random order otherwise (`hmarl.serve.order`); `fixed`: the conditions in the file's order."""
Arrival = Literal["token", "link"]
"""`token`: the server mints an unguessable token at the consent page; `link`: the participant's id comes in
the link's query parameter `link_parameter`, as recruiting platforms pass one."""
Platform = Literal["none", "prolific"]
"""Where participants are recruited: `prolific` reads Prolific's link (`PROLIFIC_PID`, `STUDY_ID`,
`SESSION_ID`) and sends those who finish to its completion URL with the study's code."""
Gestures = Literal["verbal_only", "handcoded"]
"""A baseline's gestures in place of the run's own: none, or the hand-coded mapping."""

PROLIFIC = (
    "PROLIFIC_PID",
    ("STUDY_ID", "SESSION_ID"),
    "https://app.prolific.com/submissions/complete?cc={code}",
)
"""Prolific's participant parameter, the parameters it adds to the link, and its completion URL."""
COLLECTABLE = ("replies", "gestures", "answers", "times", "platform_ids")
"""What a study may collect: the lines typed, the gestures picked, the questionnaire's answers (the three a
study needs), when each was shown and sent (to the second in exports), and the platform's ids of the study and
session beside the participant's."""
NEEDED = ("replies", "gestures", "answers")
MADE_UP_NAMES = ("Alex", "Robin", "Sam", "Kim", "Jo", "Charlie", "Max", "Lee")
"""The first names offered where the dialogue asks for one, unless the study file lists its own."""
INSTRUCTIONS = (
    "You will play short games with a robot: first a practice game, then the games of the study. The "
    "robot speaks and makes a gesture. Reply to every line: type what you would say and press Send. Where "
    "the robot only tells you something, press Continue. A gesture of your own is optional. If the robot "
    "asks for your name, give a made-up first name: the page offers one."
)
"""What the page says before the practice game, unless the study file says otherwise."""
NAME = re.compile(r"^[a-z][a-z0-9_]{0,39}$")
"""A condition's or an item's name: it is a column of the exports."""
TEXT_LIMIT = 4_000
"""The longest consent text, item or title the file may give (characters)."""


@dataclass(frozen=True)
class Condition:
    name: str
    run: Path
    """A run directory or checkpoint file: the robot's policy."""
    gestures: Gestures | None = None
    """None: the run's own gestures; else a baseline's, with the run's verbal policy."""
    handcoded: Path | None = None
    """With `gestures: handcoded`, the mapping file (None: the run's own, or its domain's shipped one)."""
    online: bool = False
    """The learner goes on learning from every game of this condition, one update at a time."""


@dataclass(frozen=True)
class Item:
    name: str
    text: str
    low: str
    """What the scale's lowest point means, e.g. `strongly disagree` or, in a semantic differential,
    `incompetent`."""
    high: str
    expect: int | None = None
    """An attention check's expected answer (None: an item of the questionnaire)."""


@dataclass(frozen=True)
class Questionnaire:
    points: int
    """The scale's points, 1 .. points."""
    source: str
    """Where the items come from: a published scale, or `own items`."""
    items: tuple[Item, ...]
    attention: tuple[Item, ...] = ()

    def every(self) -> tuple[Item, ...]:
        return (*self.items, *self.attention)


@dataclass(frozen=True)
class StudySettings(Settings):
    """The study file's keys that are single values (`hmarl.reader.Settings`: each declared once, with its
    type, default and range)."""

    games: int | None = setting(None, low=1, high=100)
    """Games per participant, the practice game aside (None: one per condition)."""
    order: Order = "counterbalanced"
    arrival: Arrival = "token"
    link_parameter: str = "participant"
    """With `arrival: link`, the link's query parameter that names the participant."""
    idle_minutes: float = setting(60.0, low=1.0, high=7 * 24 * 60)
    """Minutes before an idle session expires (at most a week)."""
    seed: int = setting(0, low=0, high=2**31 - 1)
    speech: bool = True
    platform: Platform = "none"
    grace_minutes: float = setting(30.0, low=0.0, high=7 * 24 * 60)
    """Minutes after a session expired in which its link still resumes it; after them it offers the return
    code."""
    arrivals_per_hour: int = setting(60, low=1, high=1_000_000)
    """Arrivals accepted from one address in an hour (each uses up a row of the counterbalancing): bots are
    held off, a lab behind one address is not."""
    show_notes: bool = False
    """Show the participant what the robot understood of each reply (the confidence): off in a study, since it
    tells them the answer was wrong before the robot does."""

    def check(self) -> None:
        if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]{0,39}", self.link_parameter):
            raise ValueError(
                f"link_parameter must be a query parameter's name (letters, digits, '_'), got "
                f"{self.link_parameter!r}"
            )


@dataclass(frozen=True, kw_only=True)
class StudyFile(StudySettings):
    """A study file as read: its single values (`StudySettings`, `games` resolved to a number), its texts,
    conditions and questionnaire."""

    file: Path
    digest: str
    """The sha256 of the file's bytes."""
    title: str
    consent: str
    conditions: tuple[Condition, ...]
    games: int
    """Games per participant, the practice game aside."""
    practice: str | None
    """The condition of a practice game played first (its answers are kept, and marked practice), or None."""
    questionnaire: Questionnaire
    completion_code: str
    return_code: str | None
    """The code shown to one who withdraws or whose session expired (a platform's return code), or None."""
    completion_url: str | None
    """Where one who finished is sent, `{code}` the completion code (Prolific's with `platform: prolific`)."""
    link_keeps: tuple[str, ...]
    """The link's parameters stored beside the participant's id (with `platform_ids` collected)."""
    collect: tuple[str, ...]
    """What the study collects (`COLLECTABLE`)."""
    made_up_names: tuple[str, ...]
    instructions: str
    reading: str | None
    """The reading (`hmarl.sim.readings.READINGS`) the conditions' runs were trained under, checked against
    each run's settings (None: not said)."""
    length: dict[str, int]
    """The game's length the study asks for (`length: {rounds: 1, questions: 1}`, within the domain's
    `lengths`): every condition's domain must play it, so that a policy is played on the problem it learnt."""

    def condition(self, name: str) -> Condition:
        return next(c for c in self.conditions if c.name == name)


SCALARS = tuple(field.name for field in dataclasses.fields(StudySettings))
"""The keys `StudySettings` reads."""
_KEYS = {"title", "consent", "conditions", "practice", "questionnaire", "completion_code", "return_code",
         "completion_url", "link_keeps", "collect", "made_up_names", "instructions", "length",
         "reading", *SCALARS}  # fmt: skip
_REQUIRED = ("title", "consent", "conditions", "questionnaire", "completion_code")


def read_study(path: str | Path) -> StudyFile:
    """The study file at `path`, every key checked (one error naming each mistake: file, key, value)."""
    file = Path(path)
    name = str(file)
    try:
        data = file.read_bytes()
    except OSError as error:
        raise ConfigError(name, "<file>", f"cannot be read: {error.strerror}") from None
    raw = load_yaml(file)
    reader = Reader(name, error=ConfigError)
    given = reader.mapping(raw, "<file>")
    mistakes = Mistakes()
    with mistakes.part():
        reader.keys(given, _KEYS, "")
    with mistakes.part():
        reader.required(given, _REQUIRED, "")
    mistakes.check()
    base = file.resolve().parent
    found: dict[str, Any] = {}
    for key, read in (
        ("title", lambda v, k: _text(reader, v, k, limit=200)),
        ("consent", lambda v, k: _text(reader, v, k)),
        ("completion_code", lambda v, k: _code(reader, v, k)),
        ("return_code", lambda v, k: _code(reader, v, k)),
        ("completion_url", lambda v, k: _url(reader, v, k)),
        ("instructions", lambda v, k: _text(reader, v, k)),
        ("link_keeps", lambda v, k: _parameters(reader, v, k)),
        ("collect", lambda v, k: _collect(reader, v, k)),
        ("made_up_names", lambda v, k: _names(reader, v, k)),
        ("length", lambda v, k: _lengths(reader, v, k)),
        ("reading", lambda v, k: _reading(reader, v, k)),
        ("conditions", lambda v, k: _conditions(reader, v, k, base)),
        ("questionnaire", lambda v, k: _questionnaire(reader, v, k)),
    ):
        if key in given:
            with mistakes.part():
                found[key] = read(given[key], key)
    with mistakes.part():
        found["settings"] = reader.settings(
            StudySettings, {k: v for k, v in given.items() if k in SCALARS}, ""
        )
    if "practice" in given:
        with mistakes.part():
            practice = reader.text(given["practice"], "practice")
            names = [c.name for c in found.get("conditions", ())]
            if "conditions" in found and practice not in names:
                raise reader.fail("practice", f"{practice!r} is not a condition (one of: {', '.join(names)})")
            found["practice"] = practice
    mistakes.check()
    settings: StudySettings = found["settings"]
    prolific = settings.platform == "prolific"
    if prolific:
        if settings.arrival != "link":
            raise reader.fail("arrival", f"platform: prolific comes through its link: give arrival: link, "
                                         f"not {settings.arrival}")  # fmt: skip
        if "link_parameter" in given and settings.link_parameter != PROLIFIC[0]:
            raise reader.fail(
                "link_parameter", f"Prolific's is {PROLIFIC[0]}, got {settings.link_parameter!r}"
            )
        settings = dataclasses.replace(settings, link_parameter=PROLIFIC[0])
    elif settings.arrival == "link" and "link_parameter" not in given:
        raise reader.fail("link_parameter", "missing: arrival: link names the link's query parameter")
    return StudyFile(
        **{**dataclasses.asdict(settings), "games": settings.games or len(found["conditions"])},
        file=file,
        digest=hashlib.sha256(data).hexdigest(),
        title=found["title"],
        consent=found["consent"],
        conditions=found["conditions"],
        practice=found.get("practice"),
        questionnaire=found["questionnaire"],
        completion_code=found["completion_code"],
        return_code=found.get("return_code"),
        completion_url=found.get("completion_url", PROLIFIC[2] if prolific else None),
        link_keeps=found.get("link_keeps", PROLIFIC[1] if prolific else ()),
        collect=found.get("collect", COLLECTABLE),
        made_up_names=found.get("made_up_names", MADE_UP_NAMES),
        instructions=found.get("instructions", INSTRUCTIONS),
        length=found.get("length", {}),
        reading=found.get("reading"),
    )


def _text(reader: Reader, raw: Any, key: str, *, limit: int = TEXT_LIMIT) -> str:
    text = reader.text(raw, key).strip()
    if not text:
        raise reader.fail(key, "expected a non-empty text, got only spaces")
    if len(text) > limit:
        raise reader.fail(key, f"at most {limit} characters, got {len(text)}")
    return text


def _code(reader: Reader, raw: Any, key: str) -> str:
    text = reader.text(str(raw) if isinstance(raw, int) and not isinstance(raw, bool) else raw, key)
    if not re.fullmatch(r"[A-Za-z0-9_-]{1,64}", text):
        raise reader.fail(key, f"expected 1-64 letters, digits, '-' or '_', got {shown(raw)}")
    return text


def _url(reader: Reader, raw: Any, key: str) -> str:
    text = reader.text(raw, key)
    if not re.fullmatch(r"https://[^\s<>\"']{1,500}", text) or "{code}" not in text:
        raise reader.fail(key, f"expected an https:// address with {{code}} in it, got {shown(raw)}")
    return text


def _parameters(reader: Reader, raw: Any, key: str) -> tuple[str, ...]:
    found = tuple(reader.listing(raw, key))
    for i, name in enumerate(found):
        if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]{0,39}", name):
            raise reader.fail(f"{key}[{i}]", f"expected a query parameter's name, got {shown(name)}")
    return found


def _collect(reader: Reader, raw: Any, key: str) -> tuple[str, ...]:
    found = tuple(reader.listing(raw, key))
    for i, name in enumerate(found):
        if name not in COLLECTABLE:
            raise reader.fail(f"{key}[{i}]", f"expected one of {', '.join(COLLECTABLE)}, got {shown(name)}")
    missing = [n for n in NEEDED if n not in found]
    if missing:
        raise reader.fail(
            key,
            f"a study of the robot needs {', '.join(missing)}: the games are replayed "
            "from the replies and gestures, and the analysis reads the answers",
        )
    return found


def _names(reader: Reader, raw: Any, key: str) -> tuple[str, ...]:
    found = tuple(reader.listing(raw, key))
    if not found:
        raise reader.fail(key, "expected at least one name")
    for i, name in enumerate(found):
        if not isinstance(name, str) or not re.fullmatch(r"[A-Z][a-z]{1,19}", name):
            raise reader.fail(
                f"{key}[{i}]", f"expected a first name (a capital, then 1-19 letters), got {shown(name)}"
            )
    return found


def _reading(reader: Reader, raw: Any, key: str) -> str:
    from hmarl.sim.readings import READINGS

    return str(_choice(reader, raw, key, tuple(READINGS)))


def _lengths(reader: Reader, raw: Any, key: str) -> dict[str, int]:
    found: dict[str, int] = {}
    for name, steps in reader.mapping(raw, key).items():
        if not isinstance(name, str) or isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
            raise reader.fail(f"{key}.{name}", f"expected a length's name and a whole number of steps, got "
                                                f"{shown(steps)}")  # fmt: skip
        found[name] = steps
    return found


def _name(reader: Reader, raw: Any, key: str) -> str:
    if not isinstance(raw, str) or not NAME.fullmatch(raw):
        raise reader.fail(
            key, f"expected a name of lower-case letters, digits and '_' (a column), got {shown(raw)}"
        )
    return raw


def _whole(reader: Reader, raw: Any, key: str, *, low: int, high: int) -> int:
    if isinstance(raw, bool) or not isinstance(raw, int) or not low <= raw <= high:
        raise reader.fail(key, f"expected a whole number from {low} to {high}, got {shown(raw)}")
    return raw


def _flag(reader: Reader, raw: Any, key: str) -> bool:
    if not isinstance(raw, bool):
        raise reader.fail(key, f"expected true or false, got {shown(raw)}")
    return raw


def _choice(reader: Reader, raw: Any, key: str, choices: tuple[str, ...]) -> Any:
    if raw not in choices:
        raise reader.fail(key, f"expected one of {', '.join(choices)}, got {shown(raw)}")
    return raw


def _conditions(reader: Reader, raw: Any, key: str, base: Path) -> tuple[Condition, ...]:
    given = reader.mapping(raw, key)
    if not given:
        raise reader.fail(key, "expected at least one condition")
    mistakes = Mistakes()
    conditions = []
    for name, spec in given.items():
        at = f"{key}.{name}"
        with mistakes.part():
            _name(reader, name, at)
            fields = reader.mapping(spec, at)
            reader.keys(fields, ("run", "gestures", "handcoded", "online"), at)
            reader.required(fields, ("run",), at)
            run = _run(reader, fields["run"], f"{at}.run", base)
            gestures = None
            if "gestures" in fields:
                gestures = _choice(reader, fields["gestures"], f"{at}.gestures", ("verbal_only", "handcoded"))
            handcoded = None
            if "handcoded" in fields:
                if gestures != "handcoded":
                    raise reader.fail(f"{at}.handcoded", "a mapping file goes with gestures: handcoded")
                handcoded = reader.path(fields["handcoded"], f"{at}.handcoded", base=base)
            online = _flag(reader, fields.get("online", False), f"{at}.online")
            if online and gestures is not None:
                raise reader.fail(f"{at}.online", "an online learner learns its own gestures: drop gestures")
            conditions.append(Condition(name, run, gestures, handcoded, online))
    mistakes.check()
    return tuple(conditions)


def _run(reader: Reader, raw: Any, key: str, base: Path) -> Path:
    if not isinstance(raw, str) or not raw:
        raise reader.fail(key, f"expected a run directory or checkpoint file, got {shown(raw)}")
    path = (base / raw).resolve()
    if not path.exists():
        raise reader.fail(key, f"no such run directory or checkpoint {raw!r}")
    return path


def _questionnaire(reader: Reader, raw: Any, key: str) -> Questionnaire:
    given = reader.mapping(raw, key)
    reader.keys(given, ("points", "source", "items", "attention"), key)
    reader.required(given, ("points", "source", "items"), key)
    points = _whole(reader, given["points"], f"{key}.points", low=2, high=11)
    source = _text(reader, given["source"], f"{key}.source", limit=500)
    items = _items(reader, given["items"], f"{key}.items", points, attention=False)
    attention = _items(reader, given.get("attention", []), f"{key}.attention", points, attention=True)
    if not items:
        raise reader.fail(f"{key}.items", "expected at least one item")
    names = [item.name for item in (*items, *attention)]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise reader.fail(key, f"item names must differ: {', '.join(twice)} twice")
    return Questionnaire(points, source, items, attention)


def _items(reader: Reader, raw: Any, key: str, points: int, *, attention: bool) -> tuple[Item, ...]:
    mistakes = Mistakes()
    items = []
    for i, spec in enumerate(reader.listing(raw, key)):
        at = f"{key}[{i}]"
        with mistakes.part():
            fields = reader.mapping(spec, at)
            allowed = ("name", "text", "low", "high", *(("expect",) if attention else ()))
            reader.keys(fields, allowed, at)
            reader.required(fields, allowed, at)
            expect = None
            if attention:
                expect = _whole(reader, fields["expect"], f"{at}.expect", low=1, high=points)
            items.append(
                Item(
                    _name(reader, fields["name"], f"{at}.name"),
                    _text(reader, fields["text"], f"{at}.text", limit=500),
                    _text(reader, fields["low"], f"{at}.low", limit=60),
                    _text(reader, fields["high"], f"{at}.high", limit=60),
                    expect,
                )
            )
    mistakes.check()
    return tuple(items)
