"""A person in the simulator's place: the environment asks them, not a model, how the user replies.

`PersonUser` is a simulator for `hmarl.envs.dialogue.DialogueEnv`. At each exchange it has the robot say the
verbal action's utterance, filled from the dialogue (the person's name, the quiz question and its choices from
the question bank, the score), and make its gesture; then it reads the person's reply, understands it
(`hmarl.play.understanding`), shows what it understood with the confidence, and asks for the person's gesture.
What it understands reaches the dialogue state exactly as the simulator's recognised replies do. Input that
is not understood is asked for again; after `ATTEMPTS` tries the reply counts as a bare acknowledgement with a
low confidence, so that the dialogue always moves on.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from hmarl.domain.conditions import State
from hmarl.domain.spec import Domain
from hmarl.play.io import Person, Robot
from hmarl.play.understanding import EXPECTED, FUNCTION_WORDS, Expecting, Understood, Vocabulary, understand
from hmarl.sim.config import Question, SimConfig
from hmarl.sim.render import DialogueContext, fill
from hmarl.sim.users import UserProfile, UserTurn

ATTEMPTS = 3
"""Replies read before an unclear one is taken as an acknowledgement."""
NOT_UNDERSTOOD = 0.2
"""The confidence of that acknowledgement."""


@dataclass
class Exchange:
    """One reply of the person's, for the transcript."""

    utterance: str
    texts: list[str]
    understood: Understood
    gesture: str


class PersonUser:
    """The user simulator's interface, answered by a person through `robot` and `person`.

    Args:
        config: the run's simulator file, for its question bank and its triggers (when a question is started,
            when its choices have been shown) and the replies each robot action expects.
        robot: where the robot's utterances and gestures go.
        person: where the person's replies come from.

    The questions of the bank are drawn with the environment's generator, as the simulator draws them.
    """

    def __init__(self, config: SimConfig, robot: Robot, person: Person) -> None:
        self.config = config
        self.domain: Domain = config.domain
        self.robot = robot
        self.person = person
        self.question: Question | None = None
        self.name = "friend"
        self.choice: str | None = None
        self.last: Exchange | None = None
        self.banked = 0
        """Correct answers of the dialogue's earlier rounds: a new round counts `Correct` from zero again, and
        the robot's total ("Altogether we answered {total} ...") is of every round."""
        domain = self.domain
        self._gestures = tuple(g.name for g in domain.nonverbal)
        self._by_name = {name.lower(): index for index, name in enumerate(self._gestures)}
        default = config.verbal_responses["default"]
        self._expected = tuple(
            _replies(config.verbal_responses.get(action.name, default)) for action in domain.verbal
        )
        self.vocabulary = Vocabulary.of(domain.user_acts)
        self._asker = _maybe_variable(domain, "Asker")
        self._correct = _maybe_variable(domain, "Correct")

    # The simulator's interface (hmarl.envs.dialogue.Simulator)

    def new_user(self, rng: np.random.Generator) -> UserProfile:
        return UserProfile("friend", tuple(0.0 for _ in self.domain.user_initiatives), 0.0, {})

    def begin_dialogue(self) -> None:
        self.question = None
        self.choice = None
        self.last = None
        self.banked = 0

    def observe_action(self, before: State, after: State, rng: np.random.Generator) -> None:
        """Start a question of the bank where the simulator would (a domain with the Quiz extension), and keep
        a round's count of correct answers when the next round starts counting again."""
        if self._correct is not None and after[self._correct] < before[self._correct]:
            self.banked += int(before[self._correct])
        quiz = self.config.quiz
        if quiz is None:
            return
        started = quiz.new_question_when
        if started.holds(after) and not started.holds(before):
            bank = quiz.questions
            self.question = bank[int(rng.integers(len(bank)))]
            self.choice = None

    def state_dict(self) -> dict[str, Any]:
        return {}

    def load_state_dict(self, state: dict[str, Any], rng: np.random.Generator) -> None:
        return None

    def respond(
        self, user: UserProfile, state: State, verbal: int, gesture: int, rng: np.random.Generator
    ) -> UserTurn:
        """Have the robot act, and the person reply."""
        domain = self.domain
        utterance = self.utterance(verbal, state)
        self.robot.say(utterance)
        expect = getattr(self.robot, "expect", None)
        if expect is not None:  # a page that shows a Continue button, or offers a made-up name
            expect(tuple(sorted(self._expected[verbal])))
        if gesture != domain.none_gesture:
            self.robot.gesture(self._gestures[gesture], domain.nonverbal[gesture].description)
        expecting = Expecting(
            acts=self._expected[verbal] | {i.act for i in domain.user_initiatives if i.when.holds(state)},
            question=self.question,
            choices_shown=self.config.quiz is not None and self.config.quiz.choices_shown_when.holds(state),
        )
        understood, texts, given = self._understood(expecting, rng)
        self._remember(understood, rng)
        shown = f"{understood.act}" + (f" {understood.value!r}" if understood.value else "")
        self.robot.note(f"understood: {shown}, confidence {understood.confidence:.2f}")
        made = self._gesture() if given is None else given
        self.last = Exchange(utterance, texts, understood, self._gestures[made])
        return UserTurn(understood.act, understood.act, understood.confidence, made, made, 1.0)

    # What the robot says

    def utterance(self, verbal: int, state: State) -> str:
        """The verbal action's template, filled from the dialogue."""
        score = "some" if self._correct is None else str(state[self._correct])
        asker = "you"
        if self._asker is not None:
            asker = {"robot": "I", "user": "you"}.get(self._value(state, self._asker), "you")
        context = DialogueContext(
            name=self.name,
            question=self.question,
            asker=asker,
            score=score,
            total=score if self._correct is None else str(self.banked + int(state[self._correct])),
            choice=self.choice,
        )
        return fill(self.domain.verbal[verbal].utterance, context)

    def _value(self, state: State, variable: int) -> str:
        return self.domain.variables[variable].values[state[variable]]

    # What the person does

    def _understood(
        self, expecting: Expecting, rng: np.random.Generator
    ) -> tuple[Understood, list[str], int | None]:
        """What the person said, the lines they typed, and the gesture they gave on the same line (`yes
        [nod]`), if they did. An empty line is an acknowledgement where one is expected, else asked again
        without counting as a try."""
        texts: list[str] = []
        attempt = 0
        while attempt < ATTEMPTS:
            text = self.person.speech("you> ")
            texts.append(text)
            speech, gesture = self._split(text)
            if not speech.strip():
                acknowledged = [a for a in self.domain.acknowledgements if a in expecting.acts]
                if acknowledged:
                    return Understood(acknowledged[0], EXPECTED), texts, gesture
                self.robot.note(f"say something, for instance: {self.hint(expecting)}")
                continue
            understood = understand(speech, expecting, self.vocabulary)
            if understood is not None:
                return understood, texts, gesture
            attempt += 1
            if attempt < ATTEMPTS:
                self.robot.note(f"not understood; for instance: {self.hint(expecting)}")
        self.robot.note("still not understood: taken as an acknowledgement")
        return Understood("ack", NOT_UNDERSTOOD), texts, None

    def hint(self, expecting: Expecting) -> str:
        """What the person might say now: the Quiz's examples for its acts, a domain's own lines for its
        others."""
        hints = [
            hint for act, hint in _HINTS.items() if act in expecting.acts and act in self.domain.user_acts
        ]
        for act in self.domain.user_acts:
            if act in expecting.acts and act not in _HINTS:
                line = re.sub(r"\s*\{[^}]*\}\s*", " ", self.domain.user_acts[act]).strip(" .")
                hints.append(line or act.replace("_", " "))
        return "; ".join(dict.fromkeys(hints)) or "okay"

    def _split(self, text: str) -> tuple[str, int | None]:
        """A line's speech and the gesture in square brackets at its end (`yes [nod]`, `ok [3]`), if any."""
        found = re.match(r"^(.*?)\s*\[([^\[\]]*)\]\s*$", text)
        if found is None:
            return text, None
        gesture = self.gesture_index(found.group(2))
        if gesture is None:
            self.robot.note(f"no gesture {found.group(2)[:40]!r}: you will be asked for it")
        return found.group(1), gesture

    def _remember(self, understood: Understood, rng: np.random.Generator) -> None:
        """What later utterances name: the person's name, their choice, their own question and the robot's
        answer to it (the bank's answer if the bank has the question, else a guess among the choices)."""
        act, value = understood.act, understood.value
        if act == "name" and value:
            self.name = value
        elif act in ("answer_correct", "answer_incorrect") and value:
            self.choice = value
        elif act in ("question_with_answers", "question_without_answers") and value:
            bank = () if self.config.quiz is None else self.config.quiz.questions
            known = _lookup(bank, value, understood.choices)
            choices = understood.choices or (known.choices if known else ())
            if known is not None:
                answer = known.answer
            elif choices:
                answer = choices[int(rng.integers(len(choices)))]
            else:
                answer = "something I do not know"
            self.question = Question(value, tuple(choices), answer)
        elif act == "answers_given" and self.question is not None:
            choices = understood.choices
            answer = self.question.answer
            if answer not in choices and choices:
                answer = choices[int(rng.integers(len(choices)))]
            self.question = Question(self.question.question, choices, answer)

    def _gesture(self) -> int:
        for attempt in range(ATTEMPTS):
            typed = self.person.gesture("your gesture> ")
            found = self.gesture_index(typed)
            if found is not None:
                return found
            if typed.strip() == "?":
                self.robot.note(self.menu())
            elif attempt < ATTEMPTS - 1:
                self.robot.note(f"no gesture {typed[:40]!r}; type ? for the list")
        return self.domain.none_gesture

    def gesture_index(self, typed: str) -> int | None:
        """A gesture by its number in the menu (1-based), by name or by the start of a name; Enter for
        none."""
        typed = typed.strip().lower()
        if not typed:
            return self.domain.none_gesture
        if typed.isdigit():
            number = int(typed)
            return number - 1 if 1 <= number <= len(self._gestures) else None
        squeezed = re.sub(r"[\s_-]", "", typed)
        if squeezed in self._by_name:
            return self._by_name[squeezed]
        starting = [i for name, i in self._by_name.items() if name.startswith(squeezed)]
        return starting[0] if len(starting) == 1 else None

    def menu(self) -> str:
        """The numbered list of gestures."""
        names = [f"{n:2d} {name:<26}" for n, name in enumerate(self._gestures, start=1)]
        rows = ["".join(names[i : i + 4]).rstrip() for i in range(0, len(names), 4)]
        return "gestures (a number or a name; Enter for none; ? shows this list):\n" + "\n".join(rows)


def _replies(distribution: Any) -> frozenset[str]:
    acts = set()
    for outcome, _ in distribution:
        if outcome == "answer":
            acts |= {"answer_correct", "answer_incorrect"}
        elif outcome == "feedback":
            acts |= {"feedback_correct", "feedback_incorrect"}
        else:
            acts.add(outcome)
    return frozenset(acts)


def _maybe_variable(domain: Domain, name: str) -> int | None:
    try:
        return domain.variable(name)
    except KeyError:
        return None


_FUNCTION_WORDS = FUNCTION_WORDS | {
    "what", "which", "who", "whom", "whose", "where", "when", "why", "how", "do", "does", "did", "can",
    "could", "name",
}  # fmt: skip
"""Words every question shares: two questions are alike by the words that say what they ask about."""


def _lookup(bank: tuple[Question, ...], asked: str, choices: tuple[str, ...] = ()) -> Question | None:
    """The bank's question most like `asked`: at least half of the words that say what it asks about shared
    (not "what is the ... of"), and, if the person gave choices, its answer among them."""
    words = set(re.findall(r"[a-z0-9]+", asked.lower())) - _FUNCTION_WORDS
    given = {choice.lower() for choice in choices}
    best, best_share = None, 0.5
    for question in bank:
        theirs = set(re.findall(r"[a-z0-9]+", question.question.lower())) - _FUNCTION_WORDS
        share = len(words & theirs) / max(len(words | theirs), 1)
        if share >= best_share and (not given or question.answer.lower() in given):
            best, best_share = question, share
    return best


_HINTS = {
    "name": "My name is Ana",
    "yes": "yes",
    "no": "no",
    "robot_asks": "you ask me",
    "user_asks": "I want to ask you",
    "answer_correct": "a choice, by number or by word",
    "dont_know": "I don't know",
    "question_with_answers": "What is the capital of Italy: Rome, Milan or Turin?",
    "answers_given": "Rome, Milan or Turin",
    "feedback_correct": "that is correct / that is wrong",
    "answer_given": "the answer was Rome",
    "stop": "stop",
    "ack": "okay",
}
