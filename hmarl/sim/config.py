"""The user simulator's configuration: response tables, recognition errors, user profiles, the question bank.

Validated against its domain on load; a mistake is a `DomainError` naming the file, the key and the value.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hmarl.baselines import handcoded
from hmarl.domain.conditions import Condition, parse_condition, value_text
from hmarl.domain.loader import load_domain
from hmarl.domain.spec import Domain
from hmarl.errors import DomainError
from hmarl.yamlio import expect_mapping, load_yaml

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


def load_sim_config(path: str | Path, *, domain: Domain | None = None) -> SimConfig:
    """Load a simulator file; its `domain` key (relative to the file) names the domain unless one is given."""
    file = str(path)
    raw = expect_mapping(load_yaml(path), file, "<document>")
    for key in raw:
        if key not in _KEYS:
            raise DomainError(file, str(key), f"unknown key (expected one of: {', '.join(sorted(_KEYS))})")
    for key in (
        "recognition",
        "verbal_responses",
        "gesture_responses",
        "users",
        "robot_accuracy",
        "questions",
        "new_question_when",
        "choices_shown_when",
    ):
        if key not in raw:
            raise DomainError(file, key, "missing")
    base = Path(path).parent
    if domain is None:
        if "domain" not in raw:
            raise DomainError(file, "domain", "missing")
        domain = load_domain(base / str(raw["domain"]))

    recognition = expect_mapping(raw["recognition"], file, "recognition")
    users = expect_mapping(raw["users"], file, "users")
    accuracy = expect_mapping(raw["robot_accuracy"], file, "robot_accuracy")
    acts = set(domain.user_acts)
    gestures = {g.name for g in domain.nonverbal}
    verbal_names = {a.name for a in domain.verbal}
    speech_acts = {a.speech_act for a in domain.verbal}

    verbal_rows = _rows(
        raw["verbal_responses"], file, "verbal_responses", verbal_names, acts | set(PSEUDO_ACTS)
    )
    gesture_rows = _rows(
        raw["gesture_responses"], file, "gesture_responses", gestures, gestures | {SAME_GESTURE}
    )
    preferred = _rows(
        users.get("preferred_gestures"), file, "users.preferred_gestures", speech_acts, gestures
    )
    initiatives_raw = expect_mapping(users.get("initiatives") or {}, file, "users.initiatives")
    initiative_acts = {i.act for i in domain.user_initiatives}
    initiatives = {}
    for act, span in initiatives_raw.items():
        act = value_text(act)
        if act not in initiative_acts:
            raise DomainError(
                file, f"users.initiatives.{act}", f"not a user initiative of the domain {domain.name!r}"
            )
        initiatives[act] = _range(span, file, f"users.initiatives.{act}")
    if "intuitive_gestures" not in users:
        raise DomainError(
            file, "users.intuitive_gestures", "missing: the gesture file users mostly agree with"
        )
    intuitive_file = base / str(users["intuitive_gestures"])
    try:
        intuitive = handcoded(domain, intuitive_file).gestures
    except DomainError as error:
        raise DomainError(file, "users.intuitive_gestures", str(error)) from None
    names = users.get("names") or ["user"]
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise DomainError(file, "users.names", f"expected a list of names, got {names!r}")

    return SimConfig(
        file=file,
        domain=domain,
        speech_error=_probability(recognition.get("speech_error"), file, "recognition.speech_error"),
        gesture_error=_probability(recognition.get("gesture_error"), file, "recognition.gesture_error"),
        good_confidence=_beta(recognition.get("good_confidence"), file, "recognition.good_confidence"),
        bad_confidence=_beta(recognition.get("bad_confidence"), file, "recognition.bad_confidence"),
        verbal_responses=verbal_rows,
        gesture_responses=gesture_rows,
        p_correct_with_answers=_range(
            users.get("p_correct_with_answers"), file, "users.p_correct_with_answers"
        ),
        p_correct_without_answers=_range(
            users.get("p_correct_without_answers"), file, "users.p_correct_without_answers"
        ),
        initiatives=initiatives,
        expressiveness=_range(users.get("expressiveness"), file, "users.expressiveness"),
        names=tuple(names),
        preferred_gestures=preferred,
        intuitive_gestures=intuitive,
        conformity=_range(users.get("conformity"), file, "users.conformity"),
        robot_accuracy_with_answers=_probability(
            accuracy.get("with_answers"), file, "robot_accuracy.with_answers"
        ),
        robot_accuracy_without_answers=_probability(
            accuracy.get("without_answers"), file, "robot_accuracy.without_answers"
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


def _probability(raw: Any, file: str, key: str) -> float:
    if isinstance(raw, bool) or not isinstance(raw, int | float) or not 0.0 <= raw <= 1.0:
        raise DomainError(file, key, f"expected a probability in [0, 1], got {raw!r}")
    return float(raw)


def _range(raw: Any, file: str, key: str) -> Range:
    if not isinstance(raw, list) or len(raw) != 2:
        raise DomainError(file, key, f"expected a range [low, high] of probabilities, got {raw!r}")
    low, high = (_probability(x, file, key) for x in raw)
    if low > high:
        raise DomainError(file, key, f"the range's low end exceeds its high end: {raw!r}")
    return (low, high)


def _beta(raw: Any, file: str, key: str) -> tuple[float, float]:
    if (
        not isinstance(raw, list)
        or len(raw) != 2
        or not all(isinstance(x, int | float) and not isinstance(x, bool) and x > 0 for x in raw)
    ):
        raise DomainError(file, key, f"expected Beta parameters [alpha, beta], both positive, got {raw!r}")
    return (float(raw[0]), float(raw[1]))


def _rows(raw: Any, file: str, key: str, row_names: set[str], outcomes: set[str]) -> dict[str, Distribution]:
    rows: dict[str, Distribution] = {}
    for row, distribution in expect_mapping(raw, file, key).items():
        row = value_text(row)
        where = f"{key}.{row}"
        if row != "default" and row not in row_names:
            raise DomainError(file, where, f"unknown name {row!r}")
        entries = []
        for outcome, probability in expect_mapping(distribution, file, where).items():
            outcome = value_text(outcome)
            if outcome not in outcomes:
                raise DomainError(file, f"{where}.{outcome}", f"unknown outcome {outcome!r}")
            entries.append((outcome, _probability(probability, file, f"{where}.{outcome}")))
        total = sum(p for _, p in entries)
        if abs(total - 1.0) > 1e-9:
            raise DomainError(file, where, f"probabilities sum to {total:g}, not 1")
        rows[row] = tuple(entries)
    if "default" not in rows:
        raise DomainError(file, f"{key}.default", "missing: the row used for everything not listed")
    return rows


def _questions(path: Path) -> tuple[Question, ...]:
    file = str(path)
    raw = expect_mapping(load_yaml(path), file, "<document>")
    items = raw.get("questions")
    if not isinstance(items, list) or not items:
        raise DomainError(file, "questions", "expected a non-empty list of questions")
    questions = []
    for number, item in enumerate(items):
        key = f"questions[{number}]"
        item = expect_mapping(item, file, key)
        choices = item.get("choices")
        if not isinstance(item.get("question"), str):
            raise DomainError(
                file, f"{key}.question", f"expected the question's text, got {item.get('question')!r}"
            )
        if not isinstance(choices, list) or not 3 <= len(choices) <= 4:
            raise DomainError(file, f"{key}.choices", f"expected 3 or 4 choices, got {choices!r}")
        texts = tuple(str(c) for c in choices)
        answer = str(item.get("answer"))
        if answer not in texts:
            raise DomainError(file, f"{key}.answer", f"{answer!r} is not one of the choices")
        questions.append(Question(question=item["question"], choices=texts, answer=answer))
    return tuple(questions)
