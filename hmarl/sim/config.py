"""The user simulator's configuration: response tables, recognition errors, user profiles, the question bank.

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
"""Table entries resolved per user and question: `answer` by the user's ability, `feedback` by the robot's."""
SAME_GESTURE = "same"

Distribution = tuple[tuple[str, float], ...]
Range = tuple[float, float]


@dataclass(frozen=True)
class Question:
    question: str
    choices: tuple[str, ...]
    answer: str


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
    p_correct_with_answers: Range
    p_correct_without_answers: Range
    initiatives: dict[str, Range]
    expressiveness: Range
    names: tuple[str, ...]
    preferred_gestures: dict[str, Distribution]
    """Per situation (speech act of the robot's utterance, or `default`), the distribution of a user's own
    preference where it departs from the intuitive one."""
    intuitive_gestures: tuple[int, ...]
    """By verbal action, the gesture most users find natural with it (the convention users share)."""
    conformity: Range
    """The share of a user's preferences that are the intuitive gesture (drawn per user from this range)."""
    robot_accuracy_with_answers: float
    robot_accuracy_without_answers: float
    questions: tuple[Question, ...]
    new_question_when: Condition
    """A question is drawn from the bank when the robot's action makes this hold (it did not before)."""
    choices_shown_when: Condition
    """Where this holds, the question's choices have been given (the user's ability with the choices applies)."""


_KEYS = (
    "domain", "questions", "new_question_when", "choices_shown_when", "recognition", "verbal_responses",
    "gesture_responses", "users", "robot_accuracy",
)  # fmt: skip
_RECOGNITION = ("speech_error", "gesture_error", "good_confidence", "bad_confidence")
_ACCURACY = ("with_answers", "without_answers")
"""The keys of `robot_accuracy`: `SimConfig.robot_accuracy_{key}`."""
_USER_SPANS = ("conformity", "p_correct_with_answers", "p_correct_without_answers", "expressiveness")
_USER_KEYS = (*_USER_SPANS, "intuitive_gestures", "initiatives", "names", "preferred_gestures")


def load_sim_config(path: str | Path, *, domain: Domain | None = None) -> SimConfig:
    """Load a simulator file; its `domain` key (relative to the file) names the domain unless one is given.
    Every mistake in the file is found before any is raised: one `DomainError` lists them all."""
    file = str(path)
    reader = Reader(file)
    raw = reader.mapping(load_yaml(path), "<document>")
    base = Path(path).parent
    mistakes = Mistakes()
    with mistakes.part():
        reader.keys(raw, _KEYS, "")
    with mistakes.part():
        reader.required(raw, [key for key in _KEYS if key != "domain"], "")
    if domain is None:
        reader.required(raw, ("domain",), "")
        domain = load_domain(base / str(raw["domain"]))
    values: dict[str, Any] = {"file": file, "domain": domain}

    def section(name: str, keys: Iterable[str]) -> Mapping[Any, Any] | None:
        """A section's mapping, its keys checked (None where it is missing, reported already, or no mapping)."""
        if name not in raw:
            return None
        with mistakes.part():
            found = reader.mapping(raw[name], name)
            with mistakes.part():
                reader.keys(found, keys, name)
            return found
        return None

    if (recognition := section("recognition", _RECOGNITION)) is not None:
        for key in _RECOGNITION:
            with mistakes.part():
                read = reader.probability if key.endswith("error") else partial(_beta, reader)
                values[key] = read(recognition.get(key), f"recognition.{key}")
    if (accuracy := section("robot_accuracy", _ACCURACY)) is not None:
        for key in _ACCURACY:
            with mistakes.part():
                values[f"robot_accuracy_{key}"] = reader.probability(
                    accuracy.get(key), f"robot_accuracy.{key}"
                )
    acts, gestures = set(domain.user_acts), {g.name for g in domain.nonverbal}
    for key, rows, outcomes in (
        ("verbal_responses", {a.name for a in domain.verbal}, acts | set(PSEUDO_ACTS)),
        ("gesture_responses", gestures, gestures | {SAME_GESTURE}),
    ):
        if key in raw:
            with mistakes.part():
                values[key] = _rows(reader, raw[key], key, rows, outcomes)
    if "questions" in raw:
        with mistakes.part():
            values["questions"] = _questions(base / str(raw["questions"]))
    for key in ("new_question_when", "choices_shown_when"):
        if key in raw:
            with mistakes.part():
                values[key] = _condition(raw[key], domain, file, key)
    if (users := section("users", _USER_KEYS)) is not None:
        for key in _USER_SPANS:
            with mistakes.part():
                values[key] = reader.span(users.get(key), f"users.{key}")
        speech_acts = {a.speech_act for a in domain.verbal}
        with mistakes.part():
            key = "users.preferred_gestures"
            values["preferred_gestures"] = _rows(
                reader, users.get("preferred_gestures"), key, speech_acts, gestures
            )
        with mistakes.part():
            values["initiatives"] = _initiatives(reader, users.get("initiatives"), domain)
        with mistakes.part():
            values["intuitive_gestures"] = _intuitive(reader, users, base, domain)
        with mistakes.part():
            values["names"] = _user_names(reader, users.get("names"))
    mistakes.check()
    return SimConfig(**values)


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


def _intuitive(reader: Reader, users: Mapping[Any, Any], base: Path, domain: Domain) -> tuple[int, ...]:
    """The gesture file users mostly agree with, its mistakes reported under `users.intuitive_gestures`."""
    if "intuitive_gestures" not in users:
        raise reader.fail("users.intuitive_gestures", "missing: the gesture file users mostly agree with")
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
    if "default" not in rows and not mistakes.found:
        raise reader.fail(f"{key}.default", "missing: the row used for everything not listed")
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
    if abs(total - 1.0) > 1e-9:
        raise reader.fail(where, f"probabilities sum to {total:g}, not 1")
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
