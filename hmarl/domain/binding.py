"""The model of a domain bound to a gymnasium environment (Taxi, for one): its states, starts and outcomes.

The domain file's `environment` section names the gymnasium id, the state variables that the environment's
integer observation encodes (in mixed radix, most significant first, as gymnasium's toy-text environments
encode theirs) and the environment's action for each verbal action. The toy-text environment's own transition
model `P` gives every state an action can lead to; the reachability search asks it here, in the domain layer,
and `hmarl.envs.bound.BoundEnv` runs the same environment.
"""

from __future__ import annotations

from functools import cached_property
from typing import Any

import numpy as np

from hmarl.domain.conditions import State
from hmarl.domain.spec import Domain, EnvironmentBinding


class BoundModel:
    """A bound domain's gymnasium environment, seen through the domain's state variables."""

    def __init__(self, domain: Domain) -> None:
        if domain.environment is None:
            raise ValueError(f"domain {domain.name!r} ({domain.file}) has no `environment` section")
        import gymnasium as gym

        self.domain = domain
        self.binding: EnvironmentBinding = domain.environment
        # The unwrapped toy-text environment: its model `P` and its state `s` are used directly.
        self.inner: Any = gym.make(self.binding.gymnasium_id).unwrapped
        self.radices = tuple(len(domain.variables[i].values) for i in self.binding.observation)

    def decode(self, observation: int) -> State:
        state = list(self.domain.initial_state())
        for index, radix in zip(reversed(self.binding.observation), reversed(self.radices), strict=True):
            observation, state[index] = divmod(int(observation), radix)
        return tuple(state)

    def encode(self, state: State) -> int:
        code = 0
        for index, radix in zip(self.binding.observation, self.radices, strict=True):
            code = code * radix + state[index]
        return code

    @cached_property
    def start_states(self) -> tuple[State, ...]:
        """The states an episode can start in: where the environment's initial distribution is positive."""
        weights = getattr(self.inner, "initial_state_distrib", None)
        size = int(np.prod(self.radices))
        codes = range(size) if weights is None else np.flatnonzero(np.asarray(weights) > 0)
        return tuple(self.decode(int(code)) for code in codes)

    def outcomes(self, state: State, verbal: int) -> list[State]:
        """The states the environment's model `P` can move to from `state` under a verbal action."""
        table = self.inner.P[self.encode(state)][self.binding.actions[verbal]]
        return [self.decode(next_code) for probability, next_code, _, _ in table if probability > 0]
