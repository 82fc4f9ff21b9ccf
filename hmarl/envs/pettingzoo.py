"""A domain's hierarchy as a PettingZoo AEC environment: the paper's two learners as two agents taking turns.

The paper's two learners per subtask ("one agent optimizes verbal behaviour, while another (simultaneously)
optimizes non-verbal behaviour") share one reward. Their pair constraint is a union of products, so it does
not split into one mask per agent acting at once; it does fit PettingZoo's turn-based form, within each
exchange:

1. `verbal` acts, under the verbal acts allowed now (those of some allowed joint action);
2. `nonverbal` acts, under the gestures allowed with the verbal act just chosen, which its observation holds;
3. the environment steps with the pair, and both agents get its reward.

It is flat over the hierarchy as the TorchRL environment is, through the same walker
(`hmarl.envs.flat.FlatHierarchy`: a child subtask is entered when a joint action of its is chosen, and the
terminations settle after each step), for any dialogue domain, under a baseline's gesture restriction if
given.

Each agent observes a dict: `observation`, int64 [observed variables + 2] (the domain's observed variables as
value indices, the subtask in control, the verbal act chosen in this exchange or V while none is) and
`action_mask`, int8 [V] for `verbal`, [G] for `nonverbal` (zeros while it is not that agent's turn).
Needs PettingZoo: in a clone `pip install -e '.[pettingzoo]'`.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from hmarl.domain.baselines import Restriction
from hmarl.envs.base import PrimitiveEnv

try:
    from gymnasium import spaces
    from pettingzoo import AECEnv
except ImportError as error:  # pragma: no cover - the extra is installed wherever the tests run
    raise ImportError(
        f"hmarl.envs.pettingzoo needs PettingZoo: pip install 'hmarl[pettingzoo]', in a clone pip install -e "
        f"'.[pettingzoo]' ({error})"
    ) from None

from hmarl.envs.flat import FlatHierarchy

AGENTS = ("verbal", "nonverbal")


class HierarchyAEC(AECEnv):  # type: ignore[misc]  # pettingzoo has no type hints
    """A primitive environment and its domain's hierarchy as a two-agent AEC environment (module docstring).

    Args:
        env: the primitive environment (`QuizEnv`, `BoundEnv`, `make_env(config)`, ...).
        max_steps: cap on an episode's exchanges (both agents are truncated), as `Executor`'s.
        restriction: a baseline's gesture restriction (`hmarl.domain.baselines`), as the executor applies it.
    """

    metadata: ClassVar[dict[str, Any]] = {
        "name": "hmarl_hierarchy_v0",
        "render_modes": [],
        "is_parallelizable": False,
    }

    def __init__(
        self, env: PrimitiveEnv, *, max_steps: int = 200, restriction: Restriction | None = None
    ) -> None:
        super().__init__()
        self.flat = FlatHierarchy(env, max_steps=max_steps, restriction=restriction)
        self.domain = env.domain
        self.render_mode = None
        self.verbal_acts, self.gestures = len(self.domain.verbal), len(self.domain.nonverbal)
        self.possible_agents = list(AGENTS)
        self._observed = self.domain.observed
        sizes = [len(self.domain.variables[i].values) for i in self._observed]
        observation = spaces.MultiDiscrete([*sizes, len(self.domain.subtasks), self.verbal_acts + 1])
        self.observation_spaces = {
            agent: spaces.Dict({"observation": observation, "action_mask": spaces.MultiBinary(size)})
            for agent, size in zip(AGENTS, (self.verbal_acts, self.gestures), strict=True)
        }
        self.action_spaces = {
            "verbal": spaces.Discrete(self.verbal_acts),
            "nonverbal": spaces.Discrete(self.gestures),
        }
        self._verbal: int | None = None
        self._start_episode()

    def observation_space(self, agent: str) -> spaces.Space[Any]:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space[Any]:
        return self.action_spaces[agent]

    def _start_episode(self) -> None:
        self.agents = list(AGENTS)
        self.rewards = {agent: 0.0 for agent in AGENTS}
        self._cumulative_rewards = {agent: 0.0 for agent in AGENTS}
        self.terminations = {agent: False for agent in AGENTS}
        self.truncations = {agent: False for agent in AGENTS}
        self.infos: dict[str, dict[str, Any]] = {agent: {} for agent in AGENTS}
        self.agent_selection = "verbal"
        self._verbal = None

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None) -> None:
        self.flat.reset(seed=None if seed is None else int(np.int64(seed) % 2**32))
        self._start_episode()

    def _pairs(self) -> np.ndarray:
        """The joint actions allowed now, bool [V, G] (none once the episode has ended)."""
        if not self.flat.stack:
            return np.zeros((self.verbal_acts, self.gestures), dtype=bool)
        return self.flat.mask().reshape(self.verbal_acts, self.gestures)

    def observe(self, agent: str) -> dict[str, np.ndarray]:
        state, stack = self.flat.env.state, self.flat.stack or (self.domain.root,)
        chosen = self.verbal_acts if self._verbal is None else self._verbal
        values = [*(state[i] for i in self._observed), stack[-1], chosen]
        turn = (agent == "verbal") == (self._verbal is None)  # verbal acts first, nonverbal on its verbal act
        mask = np.zeros(self.verbal_acts if agent == "verbal" else self.gestures, dtype=bool)
        if turn:
            pairs = self._pairs()
            mask[:] = pairs.any(axis=1) if agent == "verbal" else pairs[self._verbal]
        return {"observation": np.array(values, dtype=np.int64), "action_mask": mask.astype(np.int8)}

    def step(self, action: Any) -> None:
        agent = self.agent_selection
        if self.terminations[agent] or self.truncations[agent]:
            self._was_dead_step(action)
            return
        choice = int(action)
        allowed = self.observe(agent)["action_mask"]
        if not 0 <= choice < len(allowed) or not allowed[choice]:
            raise ValueError(
                f"{agent} action {choice} is not allowed now (see its observation's action_mask)"
            )
        self._cumulative_rewards[agent] = 0.0
        if agent == "verbal":
            self._verbal = choice
            self.rewards = {name: 0.0 for name in self.agents}
            self.agent_selection = "nonverbal"
        else:
            assert self._verbal is not None
            reward, terminated, truncated = self.flat.step(self._verbal * self.gestures + choice)
            self._verbal = None
            self.rewards = {name: reward for name in self.agents}
            self.terminations = {name: terminated for name in self.agents}
            self.truncations = {name: truncated for name in self.agents}
            self.agent_selection = "verbal"
        self._accumulate_rewards()

    def render(self) -> None:
        return None

    def close(self) -> None:
        return None


def make_pettingzoo_env(
    env: PrimitiveEnv, *, max_steps: int = 200, restriction: Restriction | None = None
) -> AECEnv:
    """`HierarchyAEC(env)` in PettingZoo's order-enforcing wrapper (as PettingZoo's own environments come),
    which refuses a step before `reset` and other misuse with a clear error."""
    from pettingzoo.utils.wrappers import OrderEnforcingWrapper

    return OrderEnforcingWrapper(HierarchyAEC(env, max_steps=max_steps, restriction=restriction))
