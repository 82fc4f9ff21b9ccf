"""A small rule-based understanding of what a person types, as the Quiz domain's user acts.

`understand(text, expecting)` maps one line of free text to one user act with a confidence, or to nothing. It
knows the robot's situation (`Expecting`): the acts the robot's last action expects as replies, the
initiatives the person may take now, and the quiz question being asked. Rules, in this order:

- stop ("stop", "quit", "I want to stop", "enough"); a farewell ("bye", "see you"), an acknowledgement where
  the robot's words expect one (its own goodbye) and else the wish to stop; a role change ("I want to ask
  you", "my turn", "you ask me"): `user_asks` / `robot_asks` when the robot asked who asks, else `switch_role`
  (the Quiz's one act for "now I want to ask you" and its reverse);
- "I don't know", "no idea", "pass"; feedback on the robot's answer ("correct", "right", "wrong", and yes/no
  when feedback is expected); "the answer was X";
- yes and no, and their common forms ("yeah", "sure", "nope", "not really", ...);
- a choice when a question is being asked: by number ("2", "two", "the second", "b") or by word (the choice's
  text anywhere in the line), classified against the question's answer; without choices shown, any other
  reply counts as an answer, correct if it contains the answer;
- a name when one is asked for ("My name is Ana", "I'm Ana", "Ana");
- the person's own question when the robot asks for one ("What is ...?", with choices after a colon or
  separated by "or": "Which is a fruit: apple, car or stone?") and the choices when the robot asks for them;
- acknowledgements ("ok", "fine", "let's go", "thanks").

A rule that names one of the expected acts is understood with confidence 0.9, one that names an act the
robot did not expect (the dialogue state then stays where it was, as with the simulator's unexpected replies)
with 0.7, and a guess (a bare word taken as a name, free text taken as an answer or a question) with 0.6.
Nothing else is understood: the caller asks again. Contractions typed without their apostrophe ("lets go",
"dont know") are read as with it.

A domain of one's own (`Vocabulary`) keeps the rules above for the acts it shares with the Quiz (yes, no, a
name, an acknowledgement, ...), and understands its other acts by what its domain file says a user says
(`user_acts: act: "words"`): the act's name typed as words ("paintings" for `paintings`), or at least half of
the words of its line that say something ("I have to go" for "Sorry, I have to go now."); an act the rules
give that the domain does not have is not understood.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from hmarl.sim.config import Question

QUIZ_ACTS = frozenset(
    {
        "name", "yes", "no", "robot_asks", "user_asks", "answer_correct", "answer_incorrect", "dont_know",
        "question_with_answers", "question_without_answers", "answers_given", "feedback_correct",
        "feedback_incorrect", "answer_given", "switch_role", "stop", "ack",
    }
)  # fmt: skip
"""The user acts these rules produce: a domain must have them all to be played with a person."""

EXPECTED, UNEXPECTED, GUESS = 0.9, 0.7, 0.6
_SAYING = frozenset(QUIZ_ACTS - {"ack", "stop", "switch_role", "robot_asks", "user_asks"})
"""The replies that say something (a name, yes, an answer, ...), not just that the person goes along."""


@dataclass(frozen=True)
class Expecting:
    """The robot's situation when the person replies."""

    acts: frozenset[str]
    """The replies the robot's action expects, and the initiatives the person may take now."""
    question: Question | None = None
    """The quiz question being asked (with the robot asking), if any."""
    choices_shown: bool = False
    """Whether the person has been given the question's choices."""


@dataclass(frozen=True)
class Understood:
    act: str
    confidence: float
    value: str | None = None
    """The name, the choice, the question or the answer the text gave, where it gave one."""
    choices: tuple[str, ...] = ()
    """The choices of a question the person asks."""


@dataclass(frozen=True)
class Vocabulary:
    """What the user acts of a domain sound like: each act's name as words, and the words of its line in the
    domain file that say something (placeholders and function words left out)."""

    acts: frozenset[str]
    names: dict[str, str]
    words: dict[str, frozenset[str]]

    @classmethod
    def of(cls, user_acts: dict[str, str]) -> Vocabulary:
        names = {act: " ".join(_words(normalise(act.replace("_", " ")))) for act in user_acts}
        words = {
            act: frozenset(_words(normalise(re.sub(r"\{[^}]*\}", " ", line)))) - CONTENTLESS
            for act, line in user_acts.items()
        }
        return cls(frozenset(user_acts), names, words)

    @property
    def quiz_only(self) -> bool:
        """Whether the rules alone understand every act (the Quiz's, or some of them)."""
        return self.acts <= QUIZ_ACTS

    def match(self, said: str, expecting: Expecting) -> Understood | None:
        """The act whose name `said` contains, else the one with the largest share (at least half) of its
        line's words in `said`; an expected act first among equals."""
        words = set(_words(said))
        best: tuple[float, bool, str] | None = None
        for act in self.acts - QUIZ_ACTS:
            share = 1.0 if _has(said, (self.names[act],)) else 0.0
            if share == 0.0 and self.words[act]:
                share = len(self.words[act] & words) / len(self.words[act])
            if share >= 0.5 and (best is None or (share, act in expecting.acts) > best[:2]):
                best = (share, act in expecting.acts, act)
        if best is None:
            return None
        return Understood(best[2], _act(best[2], expecting))


FUNCTION_WORDS = frozenset(
    {"a", "an", "the", "of", "in", "on", "at", "to", "is", "are", "was", "were", "be", "and", "or"}
)
"""Words every sentence shares."""
CONTENTLESS = FUNCTION_WORDS | {"i", "you", "it", "me", "my", "we", "our", "this", "that", "these", "those",
                                "so", "but", "please", "would", "like", "want", "do", "does", "did", "can",
                                "could", "will", "shall", "some", "any"}  # fmt: skip
"""Words that say nothing about which act a line is."""

_WORD_NUMBERS = {"one": 1, "first": 1, "a": 1, "two": 2, "second": 2, "b": 2, "three": 3, "third": 3, "c": 3,
                 "four": 4, "fourth": 4, "d": 4}  # fmt: skip
_YES = {"yes", "yeah", "yep", "yup", "sure", "y", "certainly", "definitely", "absolutely", "indeed"}
_YES_PHRASES = ("of course", "i do", "i did", "sounds good", "why not", "i would like", "i'd like", "let's")
_NO = {"no", "nope", "nah", "n", "never"}
_NO_PHRASES = ("not really", "i don't", "i do not", "i didn't", "no thanks", "no thank you", "rather not")
_ACK = {"ok", "okay", "fine", "alright", "good", "great", "cool", "thanks", "nice", "hm", "hmm", "right",
        "hi", "hello", "hey"}  # fmt: skip
_GREETING = re.compile(r"^(?:hi|hello|hey|good (?:morning|afternoon|evening))\b[,!.]?\s*", re.IGNORECASE)
_ACK_PHRASES = ("let's go", "go on", "go ahead", "thank you", "all right", "got it")
_STOP = ("stop", "quit", "i want to stop", "enough", "no more", "i am done", "i'm done", "end the game")
_BYE = ("bye", "goodbye", "good bye", "bye bye", "see you", "see you later", "farewell", "cheers")
_I_ASK = ("i want to ask", "i'd like to ask", "i would like to ask", "let me ask", "my turn", "i ask",
          "i'll ask", "i will ask", "me first", "can i ask")  # fmt: skip
_YOU_ASK = ("you ask", "ask me", "your turn", "you first", "you go first", "you start", "quiz me")
_DONT_KNOW = ("don't know", "dont know", "do not know", "no idea", "not sure", "pass", "no clue", "dunno")
_CORRECT = ("correct", "that's right", "that is right", "right answer", "well done", "exactly", "true",
            "right")  # fmt: skip
_WRONG = ("wrong", "incorrect", "not right", "not correct", "false", "that's not it", "nope")
_ANSWER_WAS = re.compile(
    r"^(?:no,?\s*)?(?:the (?:right |correct )?answer (?:was|is)|it (?:was|is))\s+(.+)$", re.IGNORECASE
)
_NAME = re.compile(r"\b(?:my name is|my name's|i am|i'm|call me|this is)\s+(.+)$", re.IGNORECASE)
_QUESTION_START = re.compile(
    r"^(what|who|whom|which|where|when|why|how|is|are|was|were|do|does|did|can|could|name|in which|whose)\b"
)


_APOSTROPHES = {"lets": "let's", "dont": "don't", "im": "i'm", "ive": "i've", "thats": "that's",
                "didnt": "didn't", "doesnt": "doesn't", "isnt": "isn't", "cant": "can't", "wont": "won't",
                "youre": "you're", "whats": "what's", "youll": "you'll", "wasnt": "wasn't",
                "arent": "aren't"}  # fmt: skip
"""Contractions as people type them without the apostrophe ("lets go")."""
_CONTRACTION = re.compile(r"\b(?:" + "|".join(_APOSTROPHES) + r")\b")


def normalise(text: str) -> str:
    """Lower case, single spaces, typographic apostrophes made plain, and contractions typed without one given
    it ("lets go", "dont know")."""
    text = text.replace("\u2019", "'").replace("\u2018", "'").lower()
    text = _CONTRACTION.sub(lambda found: _APOSTROPHES[found.group(0)], text)
    return " ".join(text.split())


def _words(text: str) -> list[str]:
    return re.findall(r"[a-z0-9']+", text)


def _has(text: str, phrases: tuple[str, ...]) -> bool:
    padded = f" {' '.join(_words(text))} "
    return any(f" {phrase} " in padded for phrase in phrases)


def _act(act: str, expecting: Expecting, *, guess: bool = False) -> float:
    if guess:
        return GUESS
    return EXPECTED if act in expecting.acts else UNEXPECTED


def understand(text: str, expecting: Expecting, vocabulary: Vocabulary | None = None) -> Understood | None:
    """The user act `text` says in the situation `expecting`, or None if these rules cannot tell; with a
    domain's `vocabulary`, among its acts (the module docstring)."""
    if vocabulary is None or vocabulary.quiz_only:
        understood = _by_rules(text, expecting)
        if vocabulary is not None and understood is not None and understood.act not in vocabulary.acts:
            return None
        return understood
    ruled = _by_rules(text, expecting)
    if ruled is not None and ruled.act in vocabulary.acts and ruled.act in expecting.acts:
        return ruled
    matched = vocabulary.match(normalise(text), expecting)
    if matched is not None:
        return matched
    return ruled if ruled is not None and ruled.act in vocabulary.acts else None


def _by_rules(text: str, expecting: Expecting) -> Understood | None:
    """The rules of the module docstring, for the Quiz's acts."""
    said = normalise(text)
    words = _words(said)
    if not words:
        return None
    expects = expecting.acts
    plain = " ".join(text.replace("\u2019", "'").split()).rstrip(".!")  # as typed, for the values

    def result(act: str, value: str | None = None, *, guess: bool = False) -> Understood:
        return Understood(act, _act(act, expecting, guess=guess), value)

    # Who asks, and stopping: the person's initiatives, also understood where the robot did not expect them.
    if _has(said, _I_ASK):
        return result("user_asks" if "user_asks" in expects else "switch_role")
    if _has(said, _YOU_ASK):
        return result("robot_asks" if "robot_asks" in expects else "switch_role")
    if _has(said, _STOP) and not (len(words) > 1 and words[0] == "don't"):
        return result("stop" if "stop" in expects or "no" not in expects else "no")
    if _has(said, _BYE):  # a farewell: to the robot's own, an acknowledgement; else the wish to stop
        return result("ack" if "ack" in expects or "stop" not in expects else "stop")

    asking = "answer_correct" in expects or "answer_incorrect" in expects
    if _has(said, _DONT_KNOW):
        return result("dont_know")
    feedback = "feedback_correct" in expects or "feedback_incorrect" in expects
    if feedback:
        found = _ANSWER_WAS.match(plain)
        if found:
            return result("answer_given", found.group(1).strip())
        if _has(said, _WRONG) or words[0] in _NO:
            return result("feedback_incorrect")
        if _has(said, _CORRECT) or words[0] in _YES:
            return result("feedback_correct")
    if "answer_given" in expects:
        found = _ANSWER_WAS.match(plain)
        return result("answer_given", found.group(1).strip() if found else plain)

    if asking and expecting.question is not None:
        answered = _answer(said, words, expecting)
        if answered is not None:
            return answered

    acknowledged = words[0] in _ACK or _has(said, _ACK_PHRASES)
    if acknowledged and "ack" in expects and not expects & _SAYING:
        return result("ack")  # "let's go" where the robot expects an acknowledgement, not a yes
    if "yes" in expects or "no" in expects or not (asking or "name" in expects):
        if words[0] in _YES or _has(said, _YES_PHRASES):
            return result("yes")
        if words[0] in _NO or _has(said, _NO_PHRASES):
            return result("no")

    if "name" in expects:
        introduced = _GREETING.sub("", plain)
        found = _NAME.search(introduced)
        raw = found.group(1) if found else introduced
        name = None if found is None and _looks_like_a_question(said) else _name(raw)
        if name is not None:
            return result("name", name, guess=found is None)
    if "question_with_answers" in expects or "question_without_answers" in expects:
        asked = _question(text.strip())
        if asked is not None:
            return asked
    if "answers_given" in expects:
        choices = _choices(text)
        if len(choices) >= 2:
            return Understood("answers_given", EXPECTED, ", ".join(choices), choices)

    if acknowledged:
        return result("ack")
    if words[0] in _YES:
        return result("yes")
    if words[0] in _NO:
        return result("no")
    return None


def _answer(said: str, words: list[str], expecting: Expecting) -> Understood | None:
    """A reply to the robot's question: a choice by number or by word, or free text as an answer."""
    question = expecting.question
    assert question is not None
    choices = question.choices
    chosen: str | None = None
    if expecting.choices_shown:
        numbers = [int(w) for w in words if w.isdigit()]
        named = [w for w in words if w in _WORD_NUMBERS]
        in_text = [c for c in choices if _contains(said, c)]
        if len(in_text) == 1:
            chosen = in_text[0]
        elif len(words) <= 3 and numbers and 1 <= numbers[0] <= len(choices) and not in_text:
            chosen = choices[numbers[0] - 1]
        elif len(words) <= 3 and named and _WORD_NUMBERS[named[0]] <= len(choices):
            chosen = choices[_WORD_NUMBERS[named[0]] - 1]
    else:
        in_text = [c for c in choices if _contains(said, c)]
        if in_text:
            chosen = in_text[0]
    if chosen is not None:
        act = "answer_correct" if chosen == question.answer else "answer_incorrect"
        return Understood(act, EXPECTED, chosen)
    if not expecting.choices_shown and words[0] not in _YES | _NO | _ACK:
        return Understood("answer_incorrect", GUESS, said.rstrip(".!?"))
    return None


def _contains(said: str, phrase: str) -> bool:
    return f" {phrase.lower()} " in f" {' '.join(_words(said))} "


def _name(raw: str) -> str | None:
    parts = re.findall(r"[^\W\d_][\w'-]*", raw)
    if not parts or len(parts) > 3 or len(raw) > 40:
        return None
    if parts[0].lower() in _YES | _NO | _ACK:
        return None
    return " ".join(p[:1].upper() + p[1:] for p in parts)


def _looks_like_a_question(said: str) -> bool:
    return said.endswith("?") or _QUESTION_START.match(said) is not None


def _question(text: str) -> Understood | None:
    """The person's own question, with the choices it gives."""
    said = normalise(text)
    if not (_looks_like_a_question(said) or ":" in said) or len(_words(said)) < 2:
        return None
    choices = _choices(text)
    stem = text.split(":", 1)[0].strip() if ":" in text else text.strip()
    if len(choices) >= 2:
        return Understood("question_with_answers", EXPECTED, stem, choices)
    return Understood("question_without_answers", EXPECTED, stem)


def _choices(text: str) -> tuple[str, ...]:
    """Choices listed after a colon, or separated by commas and "or"."""
    part = text.split(":", 1)[1] if ":" in text else text
    if ":" not in text and " or " not in part and "," not in part:
        return ()
    if ":" not in text:
        part = re.split(r"\b(?:is it|it is|are they)\b", part)[-1]
    items = re.split(r",|\bor\b|;", part.strip().rstrip("?.!"))
    cleaned = tuple(i.strip().strip("'\"") for i in items if i.strip())
    return cleaned if all(0 < len(i) <= 40 for i in cleaned) else ()
