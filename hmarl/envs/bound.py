"""`BoundEnv`: a domain whose dynamics and reward are a gymnasium environment's (Taxi, for one).

The domain file's `environment` section names the gymnasium id, the state variables that the environment's
integer observation encodes (in mixed radix, most significant first) and the environment's action for each
verbal action. The non-verbal slot is ignored: such domains are single-agent, with only the no-gesture action.
"""

from __future__ import annotations

from functools import cached_property
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from hmarl.domain.conditions import State
from hmarl.domain.spec import Domain, EnvironmentBinding
from hmarl.random_state import generator_from, generator_state


class BoundEnv(gym.Env[np.ndarray, np.ndarray]):
    """The bound gymnasium environment, seen through the domain's state variables.

    Args:
        domain: a domain with an `environment` section.
        max_steps: a cap on steps per episode; reaching it truncates the episode.
    """

    metadata = {"render_modes": []}  # noqa: RUF012 - gymnasium's Env declares it so
    reward_components: tuple[str, ...] = ()
    """The environment's reward is one number: no parts."""

    def __init__(self, domain: Domain, *, max_steps: int = 200) -> None:
        if domain.environment is None:
            raise ValueError(f"domain {domain.name!r} ({domain.file}) has no `environment` section")
        self.domain = domain
        self.binding: EnvironmentBinding = domain.environment
        # The unwrapped toy-text environment: its model `P` and its state `s` are used directly.
        self.inner: Any = gym.make(self.binding.gymnasium_id).unwrapped
        self.max_steps = max_steps
        self._radices = tuple(len(domain.variables[i].values) for i in self.binding.observation)
        self.observation_space = spaces.MultiDiscrete(
            [len(v.values) for v in domain.variables], dtype=np.int64
        )
        self.action_space = spaces.MultiDiscrete([len(domain.verbal), len(domain.nonverbal)], dtype=np.int64)
        self.state: State = domain.initial_state()
        self._steps = 0

    def decode(self, observation: int) -> State:
        state = list(self.domain.initial_state())
        for index, radix in zip(reversed(self.binding.observation), reversed(self._radices), strict=True):
            observation, state[index] = divmod(int(observation), radix)
        return tuple(state)

    def encode(self, state: State) -> int:
        code = 0
        for index, radix in zip(self.binding.observation, self._radices, strict=True):
            code = code * radix + state[index]
        return code

    @cached_property
    def start_states(self) -> tuple[State, ...]:
        """The states an episode can start in: where the environment's initial distribution is positive."""
        weights = getattr(self.inner, "initial_state_distrib", None)
        size = int(np.prod(self._radices))
        codes = range(size) if weights is None else np.flatnonzero(np.asarray(weights) > 0)
        return tuple(self.decode(int(code)) for code in codes)

    def outcomes(self, state: State, verbal: int) -> list[State]:
        """The states the environment's model `P` can move to from `state` under a verbal action."""
        table = self.inner.P[self.encode(state)][self.binding.actions[verbal]]
        return [self.decode(next_code) for probability, next_code, _, _ in table if probability > 0]

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        observation, info = self.inner.reset(
            seed=seed if seed is not None else int(self.np_random.integers(2**31))
        )
        self.state = self.decode(observation)
        self._steps = 0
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
        self._steps += 1
        truncated = bool(truncated) or (not terminated and self._steps >= self.max_steps)
        return np.asarray(self.state, dtype=np.int64), float(reward), bool(terminated), truncated, dict(info)
