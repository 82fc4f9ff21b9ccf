"""A domain's hierarchy as a flat TorchRL environment, with the joint action mask, for flat TorchRL agents.

The agent chooses one primitive joint action a = verbal * G + gesture (80 x 20 = 1600 for the Quiz) per step,
as one `Categorical`: the joint mask does not factor into a verbal and a gesture mask, and TorchRL's
`MultiCategorical` would mask each part on its own. What is allowed, and how a step moves control through the
hierarchy, is `hmarl.envs.flat.FlatHierarchy`'s (the PettingZoo environment's too).

Observation keys: `observation` (the domain's observed variables as value indices), `subtask` (the index of
the subtask in control) and `action_mask` (bool [V * G]). `make_torchrl_env` wraps it in TorchRL's
`ActionMask`, so that `rand_action` and rollouts respect the mask; `check_env_specs` passes on it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Binary, Categorical, Composite, MultiCategorical, Unbounded
from torchrl.envs import EnvBase, TransformedEnv
from torchrl.envs.transforms import ActionMask

from hmarl.domain.baselines import Restriction
from hmarl.domain.conditions import State
from hmarl.domain.hierarchy import Stack
from hmarl.envs.base import PrimitiveEnv
from hmarl.envs.flat import FlatHierarchy


class HierarchyEnv(EnvBase):  # type: ignore[misc]  # torchrl has no type hints
    """A primitive environment and its domain's hierarchy as one flat TorchRL environment (module docstring).

    Args:
        env: the primitive environment (`QuizEnv`, `BoundEnv`, ...); its `domain` gives the hierarchy.
        max_steps: cap on an episode's primitive steps (a truncation), as `Executor`'s: a TorchRL collector
            walks the hierarchy through this environment instead of through an executor.
        restriction: a baseline's gesture restriction (`hmarl.domain.baselines`), applied to every
            subtask's allowed joint actions as the executor applies it.
    """

    def __init__(
        self, env: PrimitiveEnv, *, max_steps: int = 200, restriction: Restriction | None = None
    ) -> None:
        self.flat = FlatHierarchy(env, max_steps=max_steps, restriction=restriction)
        super().__init__(batch_size=torch.Size([]))
        self.env = env
        self.max_steps = max_steps
        self.restriction = restriction
        domain = self.domain = env.domain
        self.gestures = self.flat.gestures
        self.actions = self.flat.actions
        self._observed = domain.observed
        self.observation_spec = Composite(
            observation=MultiCategorical(
                [len(domain.variables[i].values) for i in self._observed], dtype=torch.int64
            ),
            subtask=Categorical(len(domain.subtasks), shape=(), dtype=torch.int64),
            action_mask=Binary(self.actions, dtype=torch.bool),
        )
        self.action_spec = Categorical(self.actions, shape=(), dtype=torch.int64)
        self.reward_spec = Unbounded(shape=(1,), dtype=torch.float32)
        self.full_done_spec = Composite(
            {
                flag: Categorical(2, shape=(1,), dtype=torch.bool)
                for flag in ("done", "terminated", "truncated")
            }
        )
        self._seed: int | None = None

    def executable(self, stack: Stack, state: State) -> dict[int, Stack]:
        """Each primitive joint action the hierarchy allows now, with the stack that takes it: the subtask in
        control's own first, then those of the children it may call, in slot order."""
        return self.flat.executable(stack, state)

    def _observe(self, done: bool) -> TensorDict:
        state = self.env.state
        stack = self.flat.stack if not done else (self.domain.root,)
        mask = (
            torch.from_numpy(self.flat.mask().copy())
            if not done
            else torch.ones(self.actions, dtype=torch.bool)
        )
        return TensorDict(
            observation=torch.tensor([state[i] for i in self._observed], dtype=torch.int64),
            subtask=torch.tensor(stack[-1], dtype=torch.int64),
            action_mask=mask,
            batch_size=[],
        )

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs: Any) -> TensorDict:
        self.flat.reset(seed=self._seed)
        self._seed = None
        out = self._observe(done=False)
        out.update(self._flags(False, False))
        return out

    def _step(self, tensordict: TensorDictBase) -> TensorDict:
        reward, terminated, truncated = self.flat.step(int(tensordict.get("action")))
        out = self._observe(done=terminated or truncated)
        out.set("reward", torch.tensor([reward], dtype=torch.float32))
        out.update(self._flags(terminated, truncated))
        return out

    @staticmethod
    def _flags(terminated: bool, truncated: bool) -> dict[str, torch.Tensor]:
        return {
            "done": torch.tensor([terminated or truncated]),
            "terminated": torch.tensor([terminated]),
            "truncated": torch.tensor([truncated]),
        }

    def _set_seed(self, seed: int | None) -> None:
        """The seed of the next reset (the primitive environment's own generator)."""
        self._seed = None if seed is None else int(np.int64(seed) % 2**32)


def make_torchrl_env(
    env: PrimitiveEnv, *, max_steps: int = 200, restriction: Restriction | None = None
) -> TransformedEnv:
    """`HierarchyEnv(env)` with TorchRL's `ActionMask`, so that sampled actions respect the joint mask."""
    return TransformedEnv(HierarchyEnv(env, max_steps=max_steps, restriction=restriction), ActionMask())
