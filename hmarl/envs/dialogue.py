"""`DialogueEnv`: a dialogue domain and its user simulator as a gymnasium environment over joint actions.

One step is one exchange: the robot says a verbal action and makes a gesture in parallel (footnote 3: the
step ends when both have ended); the simulated user replies (section 3); the dialogue state moves as
`hmarl.domain.dynamics` says (the action's effect, then the reply as recognised). The reward is section 3's,
component by component, as the domain file sets it:

    the domain's events (the Quiz: +10 on entering a correct answer), its terminal reward (+10), -10 when
    s[t+1] = s[t] or s[t+1] = s[t-1] (the observed state), +1 when the robot's gesture imitates the user's:
    the user's recognised gesture in reply to it (`imitation="reply"`), or the user's recognised gesture of
    the exchange before (`imitation="previous"`); no gesture imitates nothing (`hmarl.sim.readings`).

The environment is generic over the domain and the simulator, and flat: which subtask is in control, and which
joint actions its constraints allow, is the executor's business (`hmarl.domain.hierarchy`). The observation is
the domain's observed variables as value indices. A simulator needs `new_user`, `respond` and, for
checkpoints, `state_dict`/`load_state_dict`; it may watch the robot's actions (`observe_action`, where the
Quiz simulator draws a new question from its bank when one is started) and say what it is about (`question`).
"""

from __future__ import annotations

from collections import namedtuple
from typing import Any, NamedTuple, Protocol

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from hmarl.domain import dynamics
from hmarl.domain.conditions import State
from hmarl.domain.spec import Domain, projector
from hmarl.random_state import generator_from, generator_state
from hmarl.sim.readings import Imitation, UserMode
from hmarl.sim.users import UserProfile, UserTurn


class RewardComponents(NamedTuple):
    """Section 3's reward in the Quiz, kept apart so that each part can be logged (another domain's parts are
    its own events' names, then the same three: `components_type`)."""

    correct_answer: float = 0.0
    terminal: float = 0.0
    repeated_state: float = 0.0
    imitation: float = 0.0

    @property
    def total(self) -> float:
        return self.correct_answer + self.terminal + self.repeated_state + self.imitation


def components_type(names: tuple[str, ...]) -> type[Any]:
    """The named tuple of a domain's reward parts (`RewardSpec.components`), with their `total`: the Quiz's is
    `RewardComponents`."""
    if names == RewardComponents._fields:
        return RewardComponents
    base = namedtuple("RewardComponents", names)  # type: ignore[misc]
    made: type[Any] = type(
        "RewardComponents", (base,), {"__slots__": (), "total": property(lambda self: sum(self))}
    )
    return made


class Simulator(Protocol):
    """What the environment asks of a user simulator."""

    domain: Domain

    def new_user(self, rng: np.random.Generator) -> UserProfile: ...

    def respond(
        self, user: UserProfile, state: State, verbal: int, gesture: int, rng: np.random.Generator
    ) -> UserTurn: ...


class DialogueEnv(gym.Env[np.ndarray, np.ndarray]):
    """A dialogue domain with its user simulator.

    Args:
        simulator: the user simulator; its `domain` is the environment's.
        users: `fixed` keeps one user so that a learner can adapt to it, as in the paper; `per_episode` meets
            a new user every episode.
        imitation: what earns the +1 for imitating, `reply` or `previous` (`hmarl.sim.readings`).
        user_seed: with `fixed`, the seed (or seed sequence: a run's `user` stream, `hmarl.seeding`) that
            draws the user, apart from the dialogues' randomness (so that a policy trained with one user can
            be evaluated on other dialogues with the same user). Without it, the user is drawn on the first
            reset and again on every seeded reset.

    A dialogue ends when the root's terminal condition holds; the cap on its length is the executor's.
    """

    metadata = {"render_modes": ["ansi"]}  # noqa: RUF012 - gymnasium's Env declares it so
    reward_components: tuple[str, ...] = RewardComponents._fields
    """The parts of the reward that `info["reward_components"]` reports, in order (the domain's:
    `RewardSpec.components`)."""

    def __init__(
        self,
        simulator: Simulator,
        *,
        users: UserMode = "fixed",
        imitation: Imitation = "reply",
        user_seed: int | np.random.SeedSequence | None = None,
        render_mode: str | None = None,
    ) -> None:
        if users not in ("fixed", "per_episode"):
            raise ValueError(f"users must be 'fixed' or 'per_episode', got {users!r}")
        if imitation not in ("reply", "previous"):
            raise ValueError(f"imitation must be 'reply' or 'previous', got {imitation!r}")
        self.simulator: Any = simulator
        self.imitation = imitation
        self.domain: Domain = simulator.domain
        self.users = users
        self.user_seed = user_seed
        self.render_mode = render_mode
        domain_ = self.domain
        self._observed = domain_.observed
        self._seen = projector(self._observed)
        # The -10 for remaining in the same state is judged on the dialogue state: a gesture the robot saw
        # (`seen_gesture`) is not a move of the dialogue.
        self._dialogue = projector(tuple(i for i in self._observed if i != domain_.gesture_variable))
        self._gesture_names = tuple(g.name for g in domain_.nonverbal)
        self.observation_space = spaces.MultiDiscrete(
            [len(domain_.variables[i].values) for i in self._observed], dtype=np.int64
        )
        self.action_space = spaces.MultiDiscrete(
            [len(domain_.verbal), len(domain_.nonverbal)], dtype=np.int64
        )
        self._root_terminal = domain_.subtasks[domain_.root].terminal
        self.reward_components = domain_.reward.components
        self._parts = components_type(self.reward_components)
        events = domain_.reward.events
        self._events = tuple(
            tuple(e for e in events if e.name == name) for name in dict.fromkeys(e.name for e in events)
        )
        """The reward's events, by component."""
        self._observe_action = getattr(simulator, "observe_action", None)
        self.user: UserProfile | None = None
        self._users_rng: np.random.Generator | None = None
        """`per_episode` with a `user_seed`: the stream each episode's user is drawn from, apart from the
        dialogues' (so every learner of a seed meets the same users in the same order)."""
        self.state: State = domain_.initial_state()
        self.last_turn: UserTurn | None = None
        self._history: list[tuple[int, ...]] = []

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        if self.users == "per_episode":
            self.user = self.simulator.new_user(self._user_stream())
        elif self.user_seed is not None:
            if self.user is None:
                self.user = self.simulator.new_user(np.random.default_rng(self.user_seed))
        elif self.user is None or seed is not None:
            self.user = self.simulator.new_user(self.np_random)
        self.state = self.domain.initial_state()
        begin = getattr(self.simulator, "begin_dialogue", None)
        if begin is not None:
            begin()
        self.last_turn = None
        seen = self._seen(self.state)
        self._history = [self._dialogue(self.state)]
        return np.array(seen, dtype=np.int64), {"user": self.user.name}

    def _user_stream(self) -> np.random.Generator:
        """Where a `per_episode` user comes from: the user seed's own stream, or without one the
        dialogues'."""
        if self.user_seed is None:
            return self.np_random
        if self._users_rng is None:
            self._users_rng = np.random.default_rng(self.user_seed)
        return self._users_rng

    def reset_to(self, state: State) -> np.ndarray:
        """Start a dialogue in the full state `state` (the user and the simulator as after `reset()`)."""
        self.reset()
        self.state = tuple(state)
        seen = self._seen(self.state)
        self._history = [self._dialogue(self.state)]
        return np.array(seen, dtype=np.int64)

    @property
    def question(self) -> Any:
        """What the dialogue is about now, as the simulator tells (the Quiz: the question being asked)."""
        return getattr(self.simulator, "question", None)

    def state_dict(self) -> dict[str, Any]:
        """What the environment needs to go on between episodes exactly as it would have: its generator, the
        simulator's numbers drawn ahead, the user and where the next `per_episode` user comes from (a dialogue
        in progress is not saved)."""
        return {
            "np_random": generator_state(self.np_random),
            "simulator": self.simulator.state_dict(),
            "user": None if self.user is None else self.user.as_dict(),
            "users_rng": None if self._users_rng is None else generator_state(self._users_rng),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.np_random = generator_from(state["np_random"])
        self.simulator.load_state_dict(state["simulator"], self.np_random)
        self.user = None if state["user"] is None else UserProfile.from_dict(state["user"])
        users = state.get("users_rng")
        self._users_rng = None if users is None else generator_from(users)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self.user is None:
            raise RuntimeError("call reset() before step()")
        verbal, gesture = int(action[0]), int(action[1])
        if not (0 <= verbal < len(self.domain.verbal) and 0 <= gesture < len(self.domain.nonverbal)):
            raise ValueError(f"joint action {action!r} is outside {self.action_space}")
        domain, before, previous = self.domain, self.state, self.last_turn
        after_action = dynamics.after_action(domain, before, verbal)
        if self._observe_action is not None:
            self._observe_action(before, after_action, self.np_random)
        turn = self.simulator.respond(self.user, after_action, verbal, gesture, self.np_random)
        level = dynamics.confidence_level(domain, turn.act_confidence)
        after = dynamics.understood(domain, after_action, verbal, turn.recognised_act, level)
        after = dynamics.seen(domain, after, turn.recognised_gesture)
        self.state = after
        self.last_turn = turn

        seen = self._seen(after)
        observation = np.array(seen, dtype=np.int64)
        dialogue = self._dialogue(after)
        reward = self._reward(
            before, after, dialogue, gesture, turn if self.imitation == "reply" else previous
        )
        self._history = [*self._history[-1:], dialogue]
        terminated = self._root_terminal.holds(after)
        info = {
            "user_act": turn.act,
            "recognised_act": turn.recognised_act,
            "act_confidence": turn.act_confidence,
            "user_gesture": self._gesture_names[turn.gesture],
            "recognised_gesture": self._gesture_names[turn.recognised_gesture],
            "gesture_confidence": turn.gesture_confidence,
            "reward_components": reward,
        }
        return observation, reward.total, terminated, False, info

    def discretise(self, confidence: float) -> int:
        """The confidence variable's value index nearest to a recognition score."""
        return dynamics.confidence_level(self.domain, confidence)

    def imitation_chances(self, verbal: int) -> tuple[float, ...]:
        """For each gesture the robot could make with `verbal` now, the probability that it earns the +1 for
        imitating: what an oracle that knows the user and the simulator would choose by (a reading's myopic
        imitation oracle)."""
        none = self.domain.none_gesture
        if self.imitation == "previous":
            seen = None if self.last_turn is None else self.last_turn.recognised_gesture
            return tuple(float(g == seen and g != none) for g in range(len(self._gesture_names)))
        if self.user is None:
            raise RuntimeError("call reset() before asking what the user would reply")
        chances = self.simulator.imitation_chances(self.user, verbal)
        return tuple(0.0 if g == none else p for g, p in enumerate(chances))

    def _reward(
        self, before: State, after: State, dialogue: tuple[int, ...], gesture: int, turn: UserTurn | None
    ) -> Any:
        spec = self.domain.reward
        entered = [
            sum(e.value for e in events if e.entering.holds(after) and not e.entering.holds(before))
            for events in self._events
        ]
        reached = spec.terminal_when or self._root_terminal
        terminal = spec.terminal if reached.holds(after) and not reached.holds(before) else 0.0
        repeated = spec.repeated_state if dialogue in self._history else 0.0
        imitated = (
            turn is not None and gesture == turn.recognised_gesture and gesture != self.domain.none_gesture
        )
        return self._parts(*entered, terminal, repeated, spec.imitation if imitated else 0.0)

    def render(self) -> str | None:
        if self.render_mode != "ansi":
            return None
        described = self.domain.describe(self.state)
        return ", ".join(f"{name}={described[name]}" for name in (v.name for v in self.domain.variables))
