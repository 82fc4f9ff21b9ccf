"""The user simulator's configuration: response tables, recognition errors, user profiles, the question bank.

Validated against its domain on load (`hmarl.reader`); a mistake is a `DomainError` naming the file, the key and
the value.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hmarl.domain.baselines import gesture_file
from hmarl.domain.conditions import Condition, parse_condition, value_text
from hmarl.domain.loader import load_domain
from hmarl.domain.spec import Domain
from hmarl.errors import DomainError, combine
from hmarl.reader import Reader, shown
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


_KEYS = {
    "domain",
    "questions",
    "new_question_when",
    "choices_shown_when",
    "recognition",
    "verbal_responses",
    "gesture_responses",
    "users",
    "robot_accuracy",
}


_USER_KEYS = (
    "conformity", "intuitive_gestures", "p_correct_with_answers", "p_correct_without_answers", "initiatives",
    "expressiveness", "names", "preferred_gestures",
)  # fmt: skip


def load_sim_config(path: str | Path, *, domain: Domain | None = None) -> SimConfig:
    """Load a simulator file; its `domain` key (relative to the file) names the domain unless one is given."""
    file = str(path)
    reader = Reader(file)
    raw = reader.mapping(load_yaml(path), "<document>")
    reader.keys(raw, _KEYS, "")
    reader.required(raw, sorted(_KEYS - {"domain"}), "")
    base = Path(path).parent
    if domain is None:
        reader.required(raw, ("domain",), "")
        domain = load_domain(base / str(raw["domain"]))

    recognition = reader.mapping(raw["recognition"], "recognition")
    users = reader.mapping(raw["users"], "users")
    accuracy = reader.mapping(raw["robot_accuracy"], "robot_accuracy")
    reader.keys(
        recognition, ("speech_error", "gesture_error", "good_confidence", "bad_confidence"), "recognition"
    )
    reader.keys(users, _USER_KEYS, "users")
    reader.keys(accuracy, ("with_answers", "without_answers"), "robot_accuracy")
    acts = set(domain.user_acts)
    gestures = {g.name for g in domain.nonverbal}
    verbal_names = {a.name for a in domain.verbal}
    speech_acts = {a.speech_act for a in domain.verbal}

    verbal_rows = _rows(
        reader, raw["verbal_responses"], "verbal_responses", verbal_names, acts | set(PSEUDO_ACTS)
    )
    gesture_rows = _rows(
        reader, raw["gesture_responses"], "gesture_responses", gestures, gestures | {SAME_GESTURE}
    )
    preferred = _rows(
        reader, users.get("preferred_gestures"), "users.preferred_gestures", speech_acts, gestures
    )
    initiatives_raw = reader.mapping(users.get("initiatives") or {}, "users.initiatives")
    initiative_acts = {i.act for i in domain.user_initiatives}
    initiatives = {}
    for act, span in initiatives_raw.items():
        act = value_text(act)
        if act not in initiative_acts:
            raise reader.fail(
                f"users.initiatives.{act}", f"not a user initiative of the domain {domain.name!r}"
            )
        initiatives[act] = reader.span(span, f"users.initiatives.{act}")
    if "intuitive_gestures" not in users:
        raise reader.fail("users.intuitive_gestures", "missing: the gesture file users mostly agree with")
    intuitive_file = base / str(users["intuitive_gestures"])
    try:
        intuitive = gesture_file(domain, intuitive_file)
    except DomainError as error:
        raise combine(
            [
                reader.fail("users.intuitive_gestures", f"{e.file}: {e.key}: {e.message}")
                for e in error.every()
            ]
        ) from None
    names = users.get("names") or ["user"]
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise reader.fail("users.names", f"expected a list of names, got {shown(names)}")

    return SimConfig(
        file=file,
        domain=domain,
        speech_error=reader.probability(recognition.get("speech_error"), "recognition.speech_error"),
        gesture_error=reader.probability(recognition.get("gesture_error"), "recognition.gesture_error"),
        good_confidence=_beta(reader, recognition.get("good_confidence"), "recognition.good_confidence"),
        bad_confidence=_beta(reader, recognition.get("bad_confidence"), "recognition.bad_confidence"),
        verbal_responses=verbal_rows,
        gesture_responses=gesture_rows,
        p_correct_with_answers=reader.span(
            users.get("p_correct_with_answers"), "users.p_correct_with_answers"
        ),
        p_correct_without_answers=reader.span(
            users.get("p_correct_without_answers"), "users.p_correct_without_answers"
        ),
        initiatives=initiatives,
        expressiveness=reader.span(users.get("expressiveness"), "users.expressiveness"),
        names=tuple(names),
        preferred_gestures=preferred,
        intuitive_gestures=intuitive,
        conformity=reader.span(users.get("conformity"), "users.conformity"),
        robot_accuracy_with_answers=reader.probability(
            accuracy.get("with_answers"), "robot_accuracy.with_answers"
        ),
        robot_accuracy_without_answers=reader.probability(
            accuracy.get("without_answers"), "robot_accuracy.without_answers"
        ),
        questions=_questions(base / str(raw["questions"])),
        new_question_when=_condition(raw["new_question_when"], domain, file, "new_question_when"),
        choices_shown_when=_condition(raw["choices_shown_when"], domain, file, "choices_shown_when"),
    )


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
    for row, distribution in reader.mapping(raw, key).items():
        row = value_text(row)
        where = f"{key}.{row}"
        if row != "default" and row not in row_names:
            raise reader.fail(where, f"unknown name {row!r}")
        entries = []
        for outcome, probability in reader.mapping(distribution, where).items():
            outcome = value_text(outcome)
            if outcome not in outcomes:
                raise reader.fail(f"{where}.{outcome}", f"unknown outcome {outcome!r}")
            entries.append((outcome, reader.probability(probability, f"{where}.{outcome}")))
        total = sum(p for _, p in entries)
        if abs(total - 1.0) > 1e-9:
            raise reader.fail(where, f"probabilities sum to {total:g}, not 1")
        rows[row] = tuple(entries)
    if "default" not in rows:
        raise reader.fail(f"{key}.default", "missing: the row used for everything not listed")
    return rows


def _questions(path: Path) -> tuple[Question, ...]:
    reader = Reader(str(path))
    raw = reader.mapping(load_yaml(path), "<document>")
    items = raw.get("questions")
    if not isinstance(items, list) or not items:
        raise reader.fail("questions", "expected a non-empty list of questions")
    questions = []
    for number, item in enumerate(items):
        key = f"questions[{number}]"
        item = reader.mapping(item, key)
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
        questions.append(Question(question=item["question"], choices=texts, answer=answer))
    return tuple(questions)
