"""Where the robot's actions go and where the person's replies come from, kept behind two small interfaces.

`Robot` says an utterance, makes a gesture and shows the system's own notes (what was understood, the
reward); `Person` gives a line of speech and a gesture. The first implementations are the terminal's; a real
robot (text-to-speech and motion) or a speech recogniser plugs in by implementing the same methods, without
touching the dialogue code.
"""

from __future__ import annotations

import unicodedata
from typing import BinaryIO, Protocol, TextIO

MAX_LINE = 300
"""Characters of a line that are read; the rest is dropped (and the person told)."""
READ_LIMIT = 1 << 16
"""Bytes read at once: a line longer than this is read in parts, and all but its first part dropped."""


class PersonLeft(Exception):
    """The person ended the session (end of input, Ctrl-D)."""


class Robot(Protocol):
    def say(self, text: str) -> None:
        """Speak `text`."""
        ...

    def gesture(self, name: str, description: str) -> None:
        """Make the gesture `name` (`description`: in a few words)."""
        ...

    def note(self, text: str) -> None:
        """Show a message of the system's, not the robot's (what was understood, the reward)."""
        ...


class Person(Protocol):
    def speech(self, prompt: str) -> str:
        """What the person says next; raises `PersonLeft` when they have gone."""
        ...

    def gesture(self, prompt: str) -> str:
        """The gesture the person makes, as typed (a number, a name, or nothing); raises `PersonLeft`."""
        ...


class TerminalRobot:
    """The robot as lines of text: `robot: ...` and `robot makes: ...`."""

    def __init__(self, out: TextIO) -> None:
        self.out = out

    def say(self, text: str) -> None:
        self.out.write(f"robot: {text}\n")
        self.out.flush()

    def gesture(self, name: str, description: str) -> None:
        self.out.write(f"       <{name}> {description}\n")
        self.out.flush()

    def note(self, text: str) -> None:
        first, *rest = text.split("\n")
        self.out.write(f"       ({first})\n" + "".join(f"         {line}\n" for line in rest))
        self.out.flush()


class TerminalPerson:
    """The person typing lines: bytes are decoded as UTF-8 (undecodable bytes replaced), control characters
    dropped and long lines cut, so that nothing typed can break the dialogue."""

    def __init__(self, stream: BinaryIO, out: TextIO) -> None:
        self.stream = stream
        self.out = out
        isatty = getattr(stream, "isatty", None)
        self.echo = not (isatty is not None and isatty())
        """Write each line read after its prompt, when the input is not a terminal (which echoes it)."""

    def speech(self, prompt: str) -> str:
        return self._line(prompt)

    def gesture(self, prompt: str) -> str:
        return self._line(prompt)

    def _line(self, prompt: str) -> str:
        self.out.write(prompt)
        self.out.flush()
        try:
            raw = self.stream.readline(READ_LIMIT)
        except KeyboardInterrupt:
            self.out.write("\n")
            raise
        if not raw:
            self.out.write("\n")
            raise PersonLeft
        rest = raw
        while len(rest) == READ_LIMIT and not rest.endswith(b"\n"):  # drop the rest of a huge line
            rest = self.stream.readline(READ_LIMIT)
        text = clean(raw.decode("utf-8", errors="replace"))
        cut = len(text) > MAX_LINE
        text = text[:MAX_LINE]
        if self.echo:
            self.out.write(text + "\n")
        if cut:
            self.out.write(f"       (only the first {MAX_LINE} characters were read)\n")
        return text


def clean(text: str) -> str:
    """`text` without control or format characters (tabs become spaces), stripped."""
    kept = (" " if ch == "\t" else ch for ch in text)
    return "".join(ch for ch in kept if not unicodedata.category(ch).startswith("C")).strip()
