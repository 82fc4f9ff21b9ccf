"""A scripted person for `hmarl play`: reads what the robot said on standard output and replies on standard
input, as a person would, so that tests can play whole games through the command line."""

from __future__ import annotations

import io
import re

ANSWERS = [
    ("what is your name", "My name is Charles"),
    ("did you say", "yes"),
    ("so you want to play", "yes"),
    ("play a quiz game", "yes"),
    ("ask me questions or shall i ask you", "you ask me"),
    ("will ask the questions", "yes"),
    ("is your answer", "yes"),
    ("your choices are", "2"),
    ("what is your choice", "the second one"),
    ("do you have another choice", "1"),
    ("what is your question", "What is the capital of France: Madrid, Paris or Rome?"),
    ("repeat the question", "What is the capital of France: Madrid, Paris or Rome?"),
    ("did you ask", "yes"),
    ("what are the choices", "Madrid, Paris or Rome"),
    ("my answer is", "That is correct"),
    ("what was the right answer", "The answer was Paris"),
    ("ask me another question", "ok"),
    ("really want to stop", "yes"),
    ("shall we stop", "yes"),
    ("keep playing", "no"),
    ("like playing", "yes"),
]


class ScriptedPerson(io.RawIOBase):
    """Standard input whose next line depends on the robot's last words in `screen` (standard output).

    After the robot's first feedback on an answer it says "Now I want to ask you" (a role switch); once it has
    asked its own question and heard the answer, it says "stop". It leaves (end of input) after `limit` lines.
    """

    def __init__(
        self, screen: io.StringIO, limit: int = 400, answers: list[tuple[str, str]] | None = None
    ) -> None:
        self.screen = screen
        self.limit = limit
        self.answers = ANSWERS if answers is None else answers
        self.lines: list[str] = []
        self.switched = self.asked = self.stopped = False
        self._pending = b""

    def readable(self) -> bool:
        return True

    def readline(self, size: int | None = -1) -> bytes:
        if not self._pending:
            self._pending = (self._next() + "\n").encode() if len(self.lines) < self.limit else b""
        if size is None or size < 0:
            size = len(self._pending)
        line, self._pending = self._pending[:size], self._pending[size:]
        return line

    def _next(self) -> str:
        text = self.screen.getvalue()
        robot = re.findall(r"^robot: (.*)$", text, re.M)
        last = robot[-1].lower() if robot else ""
        if text.endswith("your gesture> "):
            after = text[text.rfind("robot: ") :]
            made = re.search(r"^\s+<(\w+)>", after, re.M)
            reply = made.group(1) if made else ""
        elif text.endswith("another dialogue? (yes/no)> "):
            reply = "no"
        elif self.switched and self.asked and not self.stopped and "keep playing" not in last:
            self.stopped = True
            reply = "I want to stop playing"
        elif not self.switched and ("that is correct" in last or "not quite right" in last):
            self.switched = True
            reply = "Now I want to ask you"
        else:
            reply = next((answer for cue, answer in self.answers if cue in last), "ok")
            self.asked |= self.switched and cue_is_answer(last)
        self.lines.append(reply)
        return reply


def cue_is_answer(last: str) -> bool:
    return "my answer is" in last


class Stdin:
    """`sys.stdin` for the command: only its `buffer` is read."""

    def __init__(self, buffer: io.RawIOBase) -> None:
        self.buffer = buffer
