"""The user simulator of any dialogue domain: what a user says and does in reply to the robot, as the robot
recognises it.

Section 3 of the paper: user acts drawn from P(user verbal act | system verbal act), gestures from P(user
gesture | system gesture), an equally distributed 20 % recognition error for speech and for gestures, and
confidence scores from Beta(6, 2) for a good recognition and Beta(2, 6) for a bad one (the simulator file's
defaults). Users differ (section 4): each has its own preferred gesture per verbal act, its own
expressiveness, its own inclination to take the domain's initiatives. How preferences relate to the intuitive
combinations, and whether they drive the user's gesture at all, is the `Reading`'s (`hmarl.sim.readings`). All
randomness comes from the generator passed in. The Quiz's questions and answers are
`hmarl.sim.quiz.QuizUserSimulator`'s; `hmarl.sim.make.make_simulator` picks the one a simulator file asks for.
"""

from __future__ import annotations

from bisect import bisect_right
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from itertools import accumulate
from typing import Any, NamedTuple

import numpy as np

from hmarl.domain.conditions import State
from hmarl.sim.config import SAME_GESTURE, Distribution, SimConfig
from hmarl.sim.draws import Draws
from hmarl.sim.readings import Reading


@dataclass(frozen=True, slots=True)
class UserProfile:
    """One simulated user, drawn once: the per-user parameters of the simulation."""

    name: str
    initiatives: tuple[float, ...]
    """Per-turn probability of each of the domain's user initiatives, in the domain's order."""
    expressiveness: float
    preferred: dict[str, int]
    """Verbal action name -> the gesture index this user prefers with it."""
    p_correct_with_answers: float | None = None
    """The Quiz extension's: the probability of answering right with the choices shown (None without it)."""
    p_correct_without_answers: float | None = None

    def as_dict(self) -> dict[str, Any]:
        ability = {
            key: value
            for key, value in (
                ("p_correct_with_answers", self.p_correct_with_answers),
                ("p_correct_without_answers", self.p_correct_without_answers),
            )
            if value is not None
        }
        return {
            "name": self.name,
            **ability,
            "initiatives": list(self.initiatives),
            "expressiveness": self.expressiveness,
            "preferred": dict(self.preferred),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> UserProfile:
        ability = {
            key: float(data[key])
            for key in ("p_correct_with_answers", "p_correct_without_answers")
            if key in data
        }
        return cls(
            name=str(data["name"]),
            initiatives=tuple(float(x) for x in data["initiatives"]),
            expressiveness=float(data["expressiveness"]),
            preferred={str(k): int(v) for k, v in data["preferred"].items()},
            **ability,
        )


class UserTurn(NamedTuple):
    """The user's reply as it happened and as the robot recognised it."""

    act: str
    recognised_act: str
    act_confidence: float
    gesture: int
    recognised_gesture: int
    gesture_confidence: float


class _Sampler:
    """Draws from a finite distribution with one uniform number (faster than `Generator.choice`)."""

    __slots__ = ("cumulative", "outcomes")

    def __init__(self, distribution: Distribution) -> None:
        self.outcomes = tuple(outcome for outcome, _ in distribution)
        self.cumulative = tuple(accumulate(p for _, p in distribution))

    def draw(self, uniform: float) -> str:
        """The outcome at `uniform`, a number in [0, 1)."""
        position = bisect_right(self.cumulative, uniform * self.cumulative[-1])
        return self.outcomes[min(position, len(self.outcomes) - 1)]


_GOOD, _BAD = 0, 1
"""Which Beta parameters of `Draws`: a correct recognition's, a wrong one's."""


class UserSimulator:
    """Replies to the robot's joint actions in the dialogue domain of `config.domain`, under `reading`'s
    `preferences` and `user_gesture` (its `imitation` is the environment's reward)."""

    def __init__(self, config: SimConfig, reading: Reading | None = None) -> None:
        self.config = config
        self.reading = reading or Reading()
        domain = config.domain
        self.domain = domain
        self._acts = tuple(domain.user_acts)
        self._act_index = {act: number for number, act in enumerate(self._acts)}
        self._draws = Draws((config.good_confidence, config.bad_confidence))
        self._gesture_names = tuple(g.name for g in domain.nonverbal)
        self._gesture_index = {name: number for number, name in enumerate(self._gesture_names)}
        self._gesture_index[SAME_GESTURE] = -1
        default = config.verbal_responses["default"]
        self._verbal = tuple(_Sampler(config.verbal_responses.get(a.name, default)) for a in domain.verbal)
        self._situation = tuple(a.speech_act for a in domain.verbal)
        self._names = tuple(a.name for a in domain.verbal)
        gesture_default = config.gesture_responses["default"]
        self._gesture = tuple(
            _Sampler(config.gesture_responses.get(name, gesture_default)) for name in self._gesture_names
        )
        self._mirrors = tuple(
            sum(
                p
                for outcome, p in config.gesture_responses.get(name, gesture_default)
                if outcome in (name, SAME_GESTURE)
            )
            for name in self._gesture_names
        )
        """By gesture g of the robot, P(the user reacts with g | g)."""
        self._reactions = self._reaction_matrix(config.gesture_responses, gesture_default)
        """P(the user reacts with h | the robot's gesture g), [g, h]."""
        self._preferences = {s: _Sampler(d) for s, d in config.preferred_gestures.items()}
        self._initiatives = domain.user_initiatives
        self._intuitive = config.intuitive_gestures or tuple(-1 for _ in domain.verbal)
        """By verbal action, the shared convention's gesture (-1 everywhere where the file names none)."""

    def state_dict(self) -> dict[str, Any]:
        """The random numbers drawn ahead (all else is the generator passed in, or fixed configuration)."""
        return {"draws": self._draws.state_dict()}

    def load_state_dict(self, state: dict[str, Any], rng: np.random.Generator) -> None:
        """Continue as the saved simulator would have, drawing from `rng` (restored by its owner)."""
        self._draws.load_state_dict(state["draws"], rng)

    def new_user(self, rng: np.random.Generator) -> UserProfile:
        """Draw a user: every range's value uniformly; for each verbal action, under `conventional`
        preferences the intuitive gesture with the user's conformity, else one of its own from the situation's
        distribution; under `individual` ones, a gesture uniformly among those the domain allows with it.
        Without intuitive gestures every preference is the user's own, and the draws are the same."""
        config = self.config

        def uniform(span: tuple[float, float]) -> float:
            return float(span[0] + (span[1] - span[0]) * rng.random())

        gestures = self._gesture_names
        conformity = uniform(config.conformity)
        default = self._preferences["default"]
        preferred = {}
        individual = self.reading.preferences == "individual"
        allowed = self.domain.gestures_with
        for action, intuitive, situation, own_choice in zip(
            self.domain.verbal, self._intuitive, self._situation, allowed, strict=True
        ):
            # Both readings make the same draws, so that a seed's user differs in its preferences alone: the
            # first draw is the conformity test (conventional) or picks the gesture uniformly (individual).
            first = float(rng.random())
            if first < conformity and intuitive >= 0:
                preferred[action.name] = intuitive
            else:
                own = self._preferences.get(situation, default)
                preferred[action.name] = gestures.index(own.draw(float(rng.random())))
            if individual:
                preferred[action.name] = own_choice[int(first * len(own_choice))]
        name = config.names[int(rng.integers(len(config.names)))]
        ability = self._ability(uniform)
        return UserProfile(
            name=name,
            initiatives=tuple(uniform(config.initiatives.get(i.act, (0.0, 0.0))) for i in self._initiatives),
            expressiveness=uniform(config.expressiveness),
            preferred=preferred,
            **ability,
        )

    def _ability(self, uniform: Callable[[tuple[float, float]], float]) -> dict[str, float]:
        """What an extension draws for a user, after its name (nothing here)."""
        return {}

    def respond(
        self, user: UserProfile, state: State, verbal: int, gesture: int, rng: np.random.Generator
    ) -> UserTurn:
        """The user's reply to the robot's joint action `(verbal, gesture)`, given the state it produced."""
        config, draws = self.config, self._draws
        draws.bind(rng)
        act = self._verbal_act(user, state, verbal)
        heard, act_confidence = self._recognise(self._act_index[act], len(self._acts), config.speech_error)
        # Both readings make the same draws, so that `response` changes the gestures and nothing else: where
        # the user would have been expressive, its reaction is drawn with that draw, rescaled (uniform again).
        first = draws.uniform()
        if first >= user.expressiveness:
            user_gesture = self._react(gesture, draws.uniform())
        elif self.reading.user_gesture == "preference":
            user_gesture = user.preferred[self._names[verbal]]
        else:
            user_gesture = self._react(gesture, first / user.expressiveness)
        seen, gesture_confidence = self._recognise(
            user_gesture, len(self._gesture_names), config.gesture_error
        )
        return UserTurn(act, self._acts[heard], act_confidence, user_gesture, seen, gesture_confidence)

    def _react(self, gesture: int, uniform: float) -> int:
        """The user's reaction to the robot's `gesture`, from P(a^nv,usr | a^nv,sys) at `uniform`."""
        drawn = self._gesture_index[self._gesture[gesture].draw(uniform)]
        return gesture if drawn < 0 else drawn

    def imitation_chances(self, user: UserProfile, verbal: int) -> tuple[float, ...]:
        """For each gesture g the robot could make with `verbal`, the probability that the user's gesture in
        reply is recognised as g: P(user makes g) * (1 - error) + P(user makes another) * error / (gestures -
        1)."""
        return tuple(self.imitation_table(user, (verbal,))[0].tolist())

    def imitation_table(self, user: UserProfile, verbals: Sequence[int] | None = None) -> np.ndarray:
        """`imitation_chances` of the verbal actions `verbals` (default: every one), a row each [V, G]."""
        chosen = range(len(self._names)) if verbals is None else verbals
        return self._recognised(user, chosen, np.array(self._mirrors))

    def reply_table(self, user: UserProfile) -> np.ndarray:
        """For every joint action (v, g) of the robot, the probability that the user's gesture in reply is
        recognised as h, [V, G, H]: what the `previous` reading's next +1 depends on. Its diagonal in (g, h)
        is `imitation_table`."""
        return self._recognised(user, range(len(self._names)), self._reactions)

    def _recognised(self, user: UserProfile, verbals: Sequence[int], reactions: np.ndarray) -> np.ndarray:
        """P(the user's reply to each verbal act of `verbals` is recognised as h), [V, ..., H]: the user makes
        its preference with the act where expressive, else a reaction (`reactions`, P(h) over its last axis,
        its other axes the robot's gesture), and recognition errs to another gesture uniformly."""
        size, error = len(self._gesture_names), self.config.gesture_error
        expressiveness = user.expressiveness if self.reading.user_gesture == "preference" else 0.0
        preferred = np.array([user.preferred[self._names[verbal]] for verbal in verbals])
        made = (preferred[:, None] == np.arange(size)).reshape(
            len(preferred), *[1] * (reactions.ndim - 1), size
        )
        makes = expressiveness * made + (1.0 - expressiveness) * reactions
        table: np.ndarray = makes * (1.0 - error) + (1.0 - makes) * error / (size - 1)
        return table

    def _reaction_matrix(self, responses: dict[str, Distribution], default: Distribution) -> np.ndarray:
        """P(a^nv,usr = h | a^nv,sys = g) from the file's `gesture_responses` (`same`: h = g), [g, h]."""
        index, size = self._gesture_index, len(self._gesture_names)
        matrix = np.zeros((size, size))
        for robot, name in enumerate(self._gesture_names):
            distribution = responses.get(name, default)
            total = sum(p for _, p in distribution)
            for outcome, p in distribution:
                matrix[robot, robot if index[outcome] < 0 else index[outcome]] += p / total
        return matrix

    def _verbal_act(self, user: UserProfile, state: State, verbal: int) -> str:
        uniform = self._draws.uniform
        for initiative, probability in zip(self._initiatives, user.initiatives, strict=True):
            if probability > 0.0 and initiative.when.holds(state) and uniform() < probability:
                return initiative.act
        return self._resolve(self._verbal[verbal].draw(uniform()), user, state)

    def _resolve(self, act: str, user: UserProfile, state: State) -> str:
        """The act a table's entry stands for (itself here; an extension's pseudo-acts are its own)."""
        return act

    def _recognise(self, truth: int, size: int, error: float) -> tuple[int, float]:
        """A recognition error replaces the truth by another of the `size` items, uniformly, with a bad
        confidence score; a correct recognition has a good one."""
        draws = self._draws
        if draws.uniform() < error:
            other = draws.below(size - 1)
            return other + (other >= truth), draws.beta(_BAD)
        return truth, draws.beta(_GOOD)
