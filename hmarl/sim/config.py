"""The user simulator's file: response tables, recognition errors, the users' variation, and an optional Quiz
extension.

The core is section 3's simulation for any dialogue domain: P(user act | system verbal act) and P(user gesture
| system gesture), recognition errors with Beta confidence scores, and users who differ (their preferred
gestures, their conformity to a shared convention, their expressiveness, their initiatives, their names).
Every key of the core has a documented default (docs/simulator-format.md), so a file of one line (`domain:
my_robot.yaml`) is a neutral simulator. What only the Quiz has (a question bank, answers and their
correctness, the robot's own accuracy, when the choices have been shown) is the optional `quiz:` section,
`QuizExtension`.

Validated against its domain on load (`hmarl.reader`): every mistake in the file is found in one reading, each
naming the file, the key and the value, and all are raised as one `DomainError`.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

from hmarl.domain.baselines import gesture_file
from hmarl.domain.conditions import Condition, parse_condition, value_text
from hmarl.domain.loader import load_domain
from hmarl.domain.spec import Domain
from hmarl.errors import DomainError, combine
from hmarl.reader import Mistakes, Reader, shown
from hmarl.yamlio import load_yaml

PSEUDO_ACTS = ("answer", "feedback")
"""Table entries of the Quiz extension, resolved per user and question: `answer` by the user's ability,
`feedback` by the robot's accuracy."""
SAME_GESTURE = "same"

Distribution = tuple[tuple[str, float], ...]
Range = tuple[float, float]

DEFAULTS: dict[str, Any] = {
    "recognition.speech_error": 0.2,
    "recognition.gesture_error": 0.2,
    "recognition.good_confidence": (6.0, 2.0),
    "recognition.bad_confidence": (2.0, 6.0),
    "users.conformity": (0.5, 0.9),
    "users.expressiveness": (0.6, 0.95),
    "users.names": ("user",),
}
"""The core's defaults that are values (section 3's recognition; the Quiz users' spans). The tables' defaults
depend on the domain: see `load_sim_config`."""


@dataclass(frozen=True)
class Question:
    question: str
    choices: tuple[str, ...]
    answer: str


@dataclass(frozen=True)
class QuizExtension:
    """The `quiz:` section: what a domain of questions and answers adds to the core."""

    questions: tuple[Question, ...]
    new_question_when: Condition
    """A question is drawn from the bank when the robot's action makes this hold (it did not before)."""
    choices_shown_when: Condition
    """Where this holds, the question's choices have been given (the user's ability with the choices applies).
    """
    robot_accuracy_with_answers: float
    robot_accuracy_without_answers: float
    p_correct_with_answers: Range
    """The span of a user's probability of answering right with the choices shown."""
    p_correct_without_answers: Range


@dataclass(frozen=True)
class SimConfig:
    """Section 3's simulation. Every probability table maps an outcome name to its probability."""

    file: str
    domain: Domain
    speech_error: float
    gesture_error: float
    good_confidence: tuple[float, float]
    bad_confidence: tuple[float, float]
    verbal_responses: dict[str, Distribution]
    """P(user act | system verbal act), by action name, with a `default` row."""
    gesture_responses: dict[str, Distribution]
    """P(user gesture | system gesture), by gesture name, with a `default` row; `same` mirrors the robot."""
    initiatives: dict[str, Range]
    expressiveness: Range
    names: tuple[str, ...]
    preferred_gestures: dict[str, Distribution]
    """Per situation (speech act of the robot's utterance, or `default`), the distribution of a user's own
    preference where it departs from the intuitive one."""
    intuitive_gestures: tuple[int, ...] | None
    """By verbal action, the gesture most users find natural with it (the convention users share); None where
    the file names none (then every preference is the user's own)."""
    conformity: Range
    """The share of a user's preferences that are the intuitive gesture (drawn per user from this range)."""
    quiz: QuizExtension | None = None
    """The Quiz extension, where the file has a `quiz:` section."""


_KEYS = ("domain", "recognition", "verbal_responses", "gesture_responses", "users", "quiz")
_RECOGNITION = ("speech_error", "gesture_error", "good_confidence", "bad_confidence")
_USER_SPANS = ("conformity", "expressiveness")
_USER_KEYS = (*_USER_SPANS, "intuitive_gestures", "initiatives", "names", "preferred_gestures")
_QUIZ_KEYS = (
    "questions", "new_question_when", "choices_shown_when", "robot_accuracy", "p_correct_with_answers",
    "p_correct_without_answers",
)  # fmt: skip
_ACCURACY = ("with_answers", "without_answers")
"""The keys of `quiz.robot_accuracy`: `QuizExtension.robot_accuracy_{key}`."""


def load_sim_config(
    path: str | Path,
    *,
    domain: Domain | None = None,
    settings: Mapping[str, Any] | None = None,
    given: str | None = None,
) -> SimConfig:
    """Load a simulator file; its `domain` key (relative to the file) names the domain unless one is given.
    `settings` are keys laid over the file's, nested as in the file (an experiment's `env.sim_settings`); a
    mistake in one of them is named where they were `given` (`{given}: env.sim_settings.{key}`). Every mistake
    is found before any is raised: one `DomainError` lists them all.

    Where the file is silent: section 3's recognition (20 % errors, Beta(6, 2) and Beta(2, 6) confidences); a
    verbal action without a row (and no `default` row) is answered uniformly with one of the replies it
    expects (with one of the domain's `acknowledgements` if it expects none); a gesture without a row (and no
    `default` row) gets no gesture in reaction; a user's own preferences are uniform over the domain's
    gestures; no initiatives; no intuitive gestures (so no conformity); the spans of `DEFAULTS`."""
    file = str(path)
    raw = Reader(file).mapping(load_yaml(path), "<document>")
    if not settings:
        return _read(raw, file, Path(path).parent, domain)
    try:
        return _read(_laid_over(raw, settings), file, Path(path).parent, domain)
    except DomainError as error:
        laid = set(_dotted(settings))
        raise combine([_where_laid(mistake, laid, given) for mistake in error.every()]) from None


def _laid_over(raw: Mapping[Any, Any], settings: Mapping[Any, Any]) -> dict[Any, Any]:
    """The file's mapping with `settings` laid over it: a mapping into a mapping key by key, any other value
    in place of the file's."""
    laid = dict(raw)
    for key, value in settings.items():
        inner = laid.get(key)
        both = isinstance(value, Mapping) and isinstance(inner, Mapping)
        laid[key] = _laid_over(inner, value) if both else value  # type: ignore[arg-type]
    return laid


def _dotted(settings: Mapping[Any, Any], prefix: str = "") -> Iterable[str]:
    for key, value in settings.items():
        if isinstance(value, Mapping) and value:
            yield from _dotted(value, f"{prefix}{key}.")
        else:
            yield f"{prefix}{key}"


def _where_laid(mistake: DomainError, laid: set[str], given: str | None) -> DomainError:
    """A mistake in a key that `settings` set, named where they were given."""
    if any(mistake.key == key or mistake.key.startswith(f"{key}.") for key in laid):
        return type(mistake)(given or mistake.file, f"env.sim_settings.{mistake.key}", mistake.message)
    return mistake


def _read(raw: Mapping[Any, Any], file: str, base: Path, domain: Domain | None) -> SimConfig:
    """The simulator of a file's mapping (`load_sim_config`)."""
    reader = Reader(file)
    mistakes = Mistakes()
    with mistakes.part():
        _known_keys(reader, raw, _KEYS, "", moved=_QUIZ_KEYS)
    if domain is None:
        reader.required(raw, ("domain",), "")
        domain = load_domain(base / str(raw["domain"]))
    values: dict[str, Any] = {"file": file, "domain": domain}

    def section(name: str, keys: Iterable[str], moved: Iterable[str] = ()) -> Mapping[Any, Any]:
        """A section's mapping, its keys checked (empty where it is missing or no mapping: reported)."""
        if raw.get(name) is None:
            return {}
        with mistakes.part():
            found = reader.mapping(raw[name], name)
            with mistakes.part():
                _known_keys(reader, found, keys, name, moved=moved)
            return found
        return {}

    recognition = section("recognition", _RECOGNITION)
    for key in _RECOGNITION:
        with mistakes.part():
            given = recognition.get(key)
            if given is None:
                values[key] = DEFAULTS[f"recognition.{key}"]
            else:
                read = reader.probability if key.endswith("error") else partial(_beta, reader)
                values[key] = read(given, f"recognition.{key}")
    quiz = section("quiz", _QUIZ_KEYS)
    acts, gestures = set(domain.user_acts), {g.name for g in domain.nonverbal}
    verbal_defaults = _verbal_defaults(domain)
    none = domain.nonverbal[domain.none_gesture].name
    for key, rows, outcomes, defaults in (
        ("verbal_responses", {a.name for a in domain.verbal}, acts | set(PSEUDO_ACTS if quiz else ()),
         verbal_defaults),
        ("gesture_responses", gestures, gestures | {SAME_GESTURE}, {"default": ((none, 1.0),)}),
    ):  # fmt: skip
        with mistakes.part():
            given = {} if raw.get(key) is None else _rows(reader, raw[key], key, rows, outcomes)
            values[key] = given if "default" in given else {**defaults, **given}
    users = section("users", _USER_KEYS, moved=("p_correct_with_answers", "p_correct_without_answers"))
    for key in _USER_SPANS:
        with mistakes.part():
            given = users.get(key)
            values[key] = DEFAULTS[f"users.{key}"] if given is None else reader.span(given, f"users.{key}")
    speech_acts = {a.speech_act for a in domain.verbal}
    with mistakes.part():
        given = users.get("preferred_gestures")
        uniform = {"default": tuple((g.name, 1.0 / len(domain.nonverbal)) for g in domain.nonverbal)}
        found = (
            {} if given is None else _rows(reader, given, "users.preferred_gestures", speech_acts, gestures)
        )
        values["preferred_gestures"] = found if "default" in found else {**uniform, **found}
    with mistakes.part():
        values["initiatives"] = _initiatives(reader, users.get("initiatives"), domain)
    with mistakes.part():
        values["intuitive_gestures"] = _intuitive(reader, users, base, domain)
    with mistakes.part():
        values["names"] = _user_names(reader, users.get("names"))
    if quiz:
        values["quiz"] = _quiz(reader, quiz, base, domain, mistakes)
    mistakes.check()
    return SimConfig(**values)


def _known_keys(
    reader: Reader, raw: Mapping[Any, Any], keys: Iterable[str], where: str, *, moved: Iterable[str]
) -> None:
    """Every key of `raw` is one of `keys`; one that belongs to the Quiz extension says so (older files had
    the Quiz's keys beside the core's)."""
    moved = set(moved)
    wrong = [
        reader.fail(
            f"{where}.{key}" if where else str(key), "a key of the Quiz extension: move it into `quiz:`"
        )
        for key in raw
        if key in moved
    ]
    with_moved = Mistakes()
    with with_moved.part():
        reader.keys({k: v for k, v in raw.items() if k not in moved}, keys, where)
    if wrong or with_moved.found:
        raise combine([*wrong, *with_moved.found])


def acknowledgements(domain: Domain) -> tuple[str, ...]:
    """The user acts that say nothing but that the user goes along: those no verbal action expects and that
    are no initiative (the Quiz's `ack`); where there are none, every act that is no initiative."""
    initiatives = {i.act for i in domain.user_initiatives}
    expected = {act for action in domain.verbal for act, _ in action.responses}
    replies = [act for act in domain.user_acts if act not in initiatives]
    return tuple(act for act in replies if act not in expected) or tuple(replies) or tuple(domain.user_acts)


def _verbal_defaults(domain: Domain) -> dict[str, Distribution]:
    """The neutral table: every action answered uniformly with one of its expected replies, with one of the
    `acknowledgements` where it expects none (the `default` row)."""
    every = acknowledgements(domain)
    rows: dict[str, Distribution] = (
        {"default": tuple((act, 1.0 / len(every)) for act in every)} if every else {}
    )
    for action in domain.verbal:
        replies = tuple(dict.fromkeys(act for act, _ in action.responses))
        if replies:
            rows[action.name] = tuple((act, 1.0 / len(replies)) for act in replies)
    return rows


def _quiz(
    reader: Reader, quiz: Mapping[Any, Any], base: Path, domain: Domain, mistakes: Mistakes
) -> QuizExtension | None:
    """The `quiz:` section, every key required (None where one is wrong: its mistake is in `mistakes`)."""
    values: dict[str, Any] = {}
    with mistakes.part():
        reader.required(quiz, _QUIZ_KEYS, "quiz")
    if "questions" in quiz:
        with mistakes.part():
            values["questions"] = _questions(base / str(quiz["questions"]))
    for key in ("new_question_when", "choices_shown_when"):
        if key in quiz:
            with mistakes.part():
                values[key] = _condition(quiz[key], domain, reader.file, f"quiz.{key}")
    if "robot_accuracy" in quiz:
        with mistakes.part():
            accuracy = reader.mapping(quiz["robot_accuracy"], "quiz.robot_accuracy")
            with mistakes.part():
                reader.keys(accuracy, _ACCURACY, "quiz.robot_accuracy")
            for key in _ACCURACY:
                with mistakes.part():
                    values[f"robot_accuracy_{key}"] = reader.probability(
                        accuracy.get(key), f"quiz.robot_accuracy.{key}"
                    )
    for key in ("p_correct_with_answers", "p_correct_without_answers"):
        if key in quiz:
            with mistakes.part():
                values[key] = reader.span(quiz[key], f"quiz.{key}")
    if len(values) < len(_QUIZ_KEYS) + 1:
        return None  # its mistakes are in `mistakes`
    return QuizExtension(**values)


def _initiatives(reader: Reader, raw: Any, domain: Domain) -> dict[str, Range]:
    acts = {i.act for i in domain.user_initiatives}
    initiatives: dict[str, Range] = {}
    mistakes = Mistakes()
    for name, span in reader.mapping(raw or {}, "users.initiatives").items():
        act = value_text(name)
        with mistakes.part():
            if act not in acts:
                raise reader.fail(
                    f"users.initiatives.{act}", f"not a user initiative of the domain {domain.name!r}"
                )
            initiatives[act] = reader.span(span, f"users.initiatives.{act}")
    mistakes.check()
    return initiatives


def _intuitive(
    reader: Reader, users: Mapping[Any, Any], base: Path, domain: Domain
) -> tuple[int, ...] | None:
    """The gesture file users mostly agree with, its mistakes reported under `users.intuitive_gestures` (None
    where the file names none)."""
    if users.get("intuitive_gestures") is None:
        return None
    try:
        return gesture_file(domain, base / str(users["intuitive_gestures"]))
    except DomainError as error:
        raise combine(
            [
                reader.fail("users.intuitive_gestures", f"{e.file}: {e.key}: {e.message}")
                for e in error.every()
            ]
        ) from None


def _user_names(reader: Reader, raw: Any) -> tuple[str, ...]:
    names = raw or ["user"]
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise reader.fail("users.names", f"expected a list of names, got {shown(names)}")
    return tuple(names)


def _condition(raw: Any, domain: Domain, file: str, key: str) -> Condition:
    index = {v.name: i for i, v in enumerate(domain.variables)}
    return parse_condition(
        raw, file=file, key=key, variable_index=index, values=[v.values for v in domain.variables]
    )


def _beta(reader: Reader, raw: Any, key: str) -> tuple[float, float]:
    if (
        not isinstance(raw, list)
        or len(raw) != 2
        or not all(isinstance(x, int | float) and not isinstance(x, bool) and x > 0 for x in raw)
    ):
        raise reader.fail(key, f"expected Beta parameters [alpha, beta], both positive, got {shown(raw)}")
    return (float(raw[0]), float(raw[1]))


def _rows(
    reader: Reader, raw: Any, key: str, row_names: set[str], outcomes: set[str]
) -> dict[str, Distribution]:
    rows: dict[str, Distribution] = {}
    mistakes = Mistakes()
    for name, distribution in reader.mapping(raw, key).items():
        row = value_text(name)
        with mistakes.part():
            if row != "default" and row not in row_names:
                raise reader.fail(f"{key}.{row}", f"unknown name {row!r}")
            rows[row] = _row(reader, distribution, f"{key}.{row}", outcomes)
    mistakes.check()
    return rows


def _row(reader: Reader, raw: Any, where: str, outcomes: set[str]) -> Distribution:
    entries: dict[str, float] = {}
    mistakes = Mistakes()
    for name, probability in reader.mapping(raw, where).items():
        outcome = value_text(name)
        with mistakes.part():
            if outcome not in outcomes:
                raise reader.fail(f"{where}.{outcome}", f"unknown outcome {outcome!r}")
            entries[outcome] = reader.probability(probability, f"{where}.{outcome}")
    mistakes.check()
    total = sum(entries.values())
    if abs(total - 1.0) > 1e-6:
        raise reader.fail(where, f"probabilities sum to {total:.9g}, not 1")
    return tuple(entries.items())


def _questions(path: Path) -> tuple[Question, ...]:
    reader = Reader(str(path))
    raw = reader.mapping(load_yaml(path), "<document>")
    items = raw.get("questions")
    if not isinstance(items, list) or not items:
        raise reader.fail("questions", "expected a non-empty list of questions")
    questions: list[Question] = []
    mistakes = Mistakes()
    for number, item in enumerate(items):
        with mistakes.part():
            questions.append(_question(reader, item, f"questions[{number}]"))
    mistakes.check()
    return tuple(questions)


def _question(reader: Reader, raw: Any, key: str) -> Question:
    item = reader.mapping(raw, key)
    choices = item.get("choices")
    if not isinstance(item.get("question"), str):
        raise reader.fail(
            f"{key}.question", f"expected the question's text, got {shown(item.get('question'))}"
        )
    if not isinstance(choices, list) or not 3 <= len(choices) <= 4:
        raise reader.fail(f"{key}.choices", f"expected 3 or 4 choices, got {shown(choices)}")
    texts = tuple(str(c) for c in choices)
    answer = str(item.get("answer"))
    if answer not in texts:
        raise reader.fail(f"{key}.answer", f"{answer!r} is not one of the choices")
    return Question(question=item["question"], choices=texts, answer=answer)
