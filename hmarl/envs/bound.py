"""`BoundEnv`: a domain whose dynamics and reward are a gymnasium environment's (Taxi, for one).

The non-verbal slot is ignored: such domains are single-agent, with only the no-gesture action. The mapping
between the environment's observations and actions and the domain's is `hmarl.domain.binding.BoundModel`'s.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from hmarl.domain.binding import BoundModel
from hmarl.domain.conditions import State
from hmarl.domain.spec import Domain
from hmarl.random_state import generator_from, generator_state


class BoundEnv(gym.Env[np.ndarray, np.ndarray]):
    """The bound gymnasium environment, seen through the domain's state variables.

    Args:
        domain: a domain with an `environment` section.

    The bound environment's own truncation (Taxi's time limit) is the world's; the executor owns the cap on
    an episode's steps.
    """

    metadata = {"render_modes": []}  # noqa: RUF012 - gymnasium's Env declares it so
    reward_components: tuple[str, ...] = ()
    """The environment's reward is one number: no parts."""

    def __init__(self, domain: Domain) -> None:
        self.domain = domain
        self.model = BoundModel(domain)
        self.binding = self.model.binding
        self.inner: Any = self.model.inner
        self.observation_space = spaces.MultiDiscrete(
            [len(v.values) for v in domain.variables], dtype=np.int64
        )
        self.action_space = spaces.MultiDiscrete([len(domain.verbal), len(domain.nonverbal)], dtype=np.int64)
        self.state: State = domain.initial_state()

    def decode(self, observation: int) -> State:
        return self.model.decode(observation)

    def encode(self, state: State) -> int:
        return self.model.encode(state)

    @property
    def start_states(self) -> tuple[State, ...]:
        return self.model.start_states

    def outcomes(self, state: State, verbal: int) -> list[State]:
        return self.model.outcomes(state, verbal)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        observation, info = self.inner.reset(
            seed=seed if seed is not None else int(self.np_random.integers(2**31))
        )
        self.state = self.decode(observation)
        return np.asarray(self.state, dtype=np.int64), info

    def state_dict(self) -> dict[str, Any]:
        """The generators, which is all that outlives an episode here."""
        return {"np_random": generator_state(self.np_random), "inner": generator_state(self.inner.np_random)}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.np_random = generator_from(state["np_random"])
        self.inner.np_random = generator_from(state["inner"])

    def reset_to(self, state: State) -> np.ndarray:
        """Start an episode in a given state (to evaluate over every start state)."""
        self.reset()
        self.inner.s = self.encode(state)
        self.state = state
        return np.asarray(state, dtype=np.int64)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        verbal = int(action[0])
        observation, reward, terminated, truncated, info = self.inner.step(self.binding.actions[verbal])
        self.state = self.decode(observation)
        return (
            np.asarray(self.state, dtype=np.int64),
            float(reward),
            bool(terminated),
            bool(truncated),
            dict(info),
        )
