"""Words for the robot's and the user's acts: the utterance templates of the domain, filled from the
dialogue."""

from __future__ import annotations

import string
from dataclasses import dataclass

from hmarl.sim.config import Question


@dataclass(frozen=True)
class DialogueContext:
    """What the templates may name: the user, the current question, the user's choice, the score."""

    name: str = "friend"
    question: Question | None = None
    user_correct: bool | None = None
    asker: str = "you"
    score: str = "some"
    total: str = "some"
    choice: str | None = None
    """The user's choice as they said it (else the answer, or a wrong choice, as `user_correct` says)."""

    def fields(self) -> dict[str, str]:
        question = self.question
        if question is None:
            text, choices, answer, choice = "...", "...", "...", "..."
        else:
            text = question.question
            choices = ". ".join(f"{n}, {c}" for n, c in zip(_NUMBERS, question.choices, strict=False))
            answer = question.answer
            wrong = [c for c in question.choices if c != question.answer]
            choice = answer if self.user_correct in (True, None) or not wrong else wrong[0]
        if self.choice is not None:
            choice = self.choice
        return {
            "name": self.name,
            "question": text,
            "choices": choices,
            "answer": answer,
            "choice": choice,
            "asker": self.asker,
            "score": self.score,
            "total": self.total,
        }


_NUMBERS = ("One", "Two", "Three", "Four")


def fill(template: str, context: DialogueContext) -> str:
    """Fill `{field}`s; a field the context does not know is left as written."""
    fields = context.fields()
    out = []
    for literal, field, _, _ in string.Formatter().parse(template):
        out.append(literal)
        if field is not None:
            out.append(fields.get(field, "{" + field + "}"))
    return "".join(out)
