"""`QuizEnv`: the Quiz dialogue as a gymnasium environment over primitive joint actions (verbal, non-verbal).

One step is one exchange: the robot says a verbal action and makes a gesture in parallel (footnote 3: the
step ends when both have ended); the action's effect updates the dialogue state; the simulated user replies
(section 3), and the reply, as recognised, updates the state through the action's expected responses or a
user initiative. The reward is section 3's, component by component:

    +10 on entering a correct answer, +10 on reaching the terminal state,
    -10 when s[t+1] = s[t] or s[t+1] = s[t-1], +1 when the robot's gesture imitates the user's.

The environment is flat: which subtask is in control, and which joint actions its constraints allow, is the
executor's business (`hmarl.domain.hierarchy`). The observation is Table 1's 17 variables as value indices.
"""

from __future__ import annotations

from bisect import bisect_left
from itertools import pairwise
from pathlib import Path
from typing import Any, Literal, NamedTuple

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from hmarl.domain.conditions import State
from hmarl.domain.loader import load_domain
from hmarl.domain.spec import Domain, projector
from hmarl.paths import QUIZ_DOMAIN, QUIZ_USERS
from hmarl.random_state import generator_from, generator_state
from hmarl.sim.config import Question, load_sim_config
from hmarl.sim.quiz import QuizUserSimulator, UserProfile, UserTurn

UserMode = Literal["fixed", "per_episode"]


class RewardComponents(NamedTuple):
    """Section 3's reward, kept apart so that each part can be logged."""

    correct_answer: float = 0.0
    terminal: float = 0.0
    repeated_state: float = 0.0
    imitation: float = 0.0

    @property
    def total(self) -> float:
        return self.correct_answer + self.terminal + self.repeated_state + self.imitation


class QuizEnv(gym.Env[np.ndarray, np.ndarray]):
    """The Quiz domain with its user simulator.

    Args:
        domain: path of the domain file (default: the shipped Quiz domain).
        sim: path of the simulator file (default: the shipped Quiz users).
        simulator: a simulator object to use instead of `sim` (for scripted users in tests).
        users: `fixed` keeps one user so that a learner can adapt to it, as in the paper; `per_episode` meets
            a new user every episode.
        user_seed: with `fixed`, the seed that draws the user, apart from the dialogues' randomness (so that a
            policy trained with one user can be evaluated on other dialogues with the same user). Without it,
            the user is drawn on the first reset and again on every seeded reset.
        max_steps: a cap on steps per episode; reaching it truncates the episode.
    """

    metadata = {"render_modes": ["ansi"]}  # noqa: RUF012 - gymnasium's Env declares it so
    reward_components = RewardComponents._fields
    """The parts of the reward that `info["reward_components"]` reports, in order."""

    def __init__(
        self,
        *,
        domain: str | Path = QUIZ_DOMAIN,
        sim: str | Path = QUIZ_USERS,
        simulator: QuizUserSimulator | None = None,
        users: UserMode = "fixed",
        user_seed: int | None = None,
        max_steps: int = 200,
        render_mode: str | None = None,
    ) -> None:
        if users not in ("fixed", "per_episode"):
            raise ValueError(f"users must be 'fixed' or 'per_episode', got {users!r}")
        if max_steps < 1:
            raise ValueError(f"max_steps must be at least 1, got {max_steps}")
        if simulator is None:
            loaded = load_domain(domain)
            simulator = QuizUserSimulator(load_sim_config(sim, domain=loaded))
        self.simulator = simulator
        self.domain: Domain = simulator.domain
        self.users = users
        self.user_seed = user_seed
        self.max_steps = max_steps
        self.render_mode = render_mode
        domain_ = self.domain
        self._observed = domain_.observed
        self._seen = projector(self._observed)
        self._gesture_names = tuple(g.name for g in domain_.nonverbal)
        self.observation_space = spaces.MultiDiscrete(
            [len(domain_.variables[i].values) for i in self._observed], dtype=np.int64
        )
        self.action_space = spaces.MultiDiscrete(
            [len(domain_.verbal), len(domain_.nonverbal)], dtype=np.int64
        )
        self._confidence = domain_.confidence_variable
        levels = (
            [float(v) for v in domain_.variables[self._confidence].values[1:]]
            if self._confidence is not None
            else []
        )
        self._midpoints = tuple((a + b) / 2 for a, b in pairwise(levels))
        self._root_terminal = domain_.subtasks[domain_.root].terminal
        self._question_variable = domain_.variable("QuestionState")
        self._unasked = domain_.variables[self._question_variable].values.index("unasked")
        self.user: UserProfile | None = None
        self.state: State = domain_.initial_state()
        self.question: Question | None = None
        self.last_turn: UserTurn | None = None
        self._history: list[tuple[int, ...]] = []
        self._steps = 0

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        if self.users == "per_episode":
            self.user = self.simulator.new_user(self.np_random)
        elif self.user_seed is not None:
            if self.user is None:
                self.user = self.simulator.new_user(np.random.default_rng(self.user_seed))
        elif self.user is None or seed is not None:
            self.user = self.simulator.new_user(self.np_random)
        self.state = self.domain.initial_state()
        self.question = None
        self.last_turn = None
        self._steps = 0
        seen = self._seen(self.state)
        self._history = [seen]
        return np.array(seen, dtype=np.int64), {"user": self.user.name}

    def state_dict(self) -> dict[str, Any]:
        """What the environment needs to go on between episodes exactly as it would have: its generator, the
        simulator's numbers drawn ahead, and the user (a dialogue in progress is not saved)."""
        return {
            "np_random": generator_state(self.np_random),
            "simulator": self.simulator.state_dict(),
            "user": None if self.user is None else self.user.as_dict(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.np_random = generator_from(state["np_random"])
        self.simulator.load_state_dict(state["simulator"], self.np_random)
        self.user = None if state["user"] is None else UserProfile.from_dict(state["user"])

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self.user is None:
            raise RuntimeError("call reset() before step()")
        verbal, gesture = int(action[0]), int(action[1])
        if not (0 <= verbal < len(self.domain.verbal) and 0 <= gesture < len(self.domain.nonverbal)):
            raise ValueError(f"joint action {action!r} is outside {self.action_space}")
        before = self.state
        spoken = self.domain.verbal[verbal]
        after_system = spoken.effect.apply(before)
        if after_system[self._question_variable] == self._unasked != before[self._question_variable]:
            self.question = self.simulator.next_question(self.np_random)
        turn = self.simulator.respond(self.user, after_system, verbal, gesture, self.np_random)
        after = self._understand(after_system, verbal, turn)
        self.state = after
        self.last_turn = turn
        self._steps += 1

        seen = self._seen(after)
        observation = np.array(seen, dtype=np.int64)
        reward = self._reward(before, after, seen, gesture, turn)
        self._history = [*self._history[-1:], seen]
        terminated = self._root_terminal.holds(after)
        truncated = not terminated and self._steps >= self.max_steps
        info = {
            "user_act": turn.act,
            "recognised_act": turn.recognised_act,
            "act_confidence": turn.act_confidence,
            "user_gesture": self._gesture_names[turn.gesture],
            "recognised_gesture": self._gesture_names[turn.recognised_gesture],
            "gesture_confidence": turn.gesture_confidence,
            "reward_components": reward,
        }
        return observation, reward.total, terminated, truncated, info

    def _understand(self, state: State, verbal: int, turn: UserTurn) -> State:
        """Apply the recognised reply: a user initiative that may come here, or a response the action expects.

        A recognised reply first records its confidence, so an effect that sets the confidence wins; an act the
        robot did not expect leaves the state as it is.
        """
        act = turn.recognised_act
        for initiative in self.domain.user_initiatives:
            if initiative.act == act and initiative.when.holds(state):
                return initiative.effect.apply(self._record(state, turn.act_confidence))
        effect = self.domain.verbal[verbal].response(act)
        if effect is None:
            return state
        return effect.apply(self._record(state, turn.act_confidence))

    def _record(self, state: State, confidence: float) -> State:
        index = self._confidence
        if index is None:
            return state
        level = self.discretise(confidence)
        return (*state[:index], level, *state[index + 1 :])

    def discretise(self, confidence: float) -> int:
        """The ConfScore value index nearest to a confidence score (0.1 for anything below 0.15)."""
        return bisect_left(self._midpoints, confidence) + 1

    def _reward(
        self, before: State, after: State, seen: tuple[int, ...], gesture: int, turn: UserTurn
    ) -> RewardComponents:
        spec = self.domain.reward
        correct = sum(
            e.value for e in spec.events if e.entering.holds(after) and not e.entering.holds(before)
        )
        terminal = spec.terminal if self._root_terminal.holds(after) else 0.0
        repeated = spec.repeated_state if seen in self._history else 0.0
        imitated = gesture == turn.recognised_gesture and gesture != self.domain.none_gesture
        return RewardComponents(
            correct_answer=correct,
            terminal=terminal,
            repeated_state=repeated,
            imitation=spec.imitation if imitated else 0.0,
        )

    def render(self) -> str | None:
        if self.render_mode != "ansi":
            return None
        described = self.domain.describe(self.state)
        return ", ".join(f"{name}={described[name]}" for name in (v.name for v in self.domain.variables))
