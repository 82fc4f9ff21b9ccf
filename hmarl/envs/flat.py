"""A domain's hierarchy flattened for agents that do not walk it: what the TorchRL and PettingZoo environments
share.

In each state, the primitive joint actions a = verbal * G + gesture that the hierarchy allows now: those the
subtask in control may take, and those that a child it may call could take first (recursively;
`hmarl.domain.hierarchy.executable`), under a baseline's gesture restriction as the executor applies it.
Taking one of the latter enters that child, as the executor would; after each step the model transitions F and
the terminations move control through the executor's own stepper (`hmarl.domain.hierarchy.settle`).
"""

from __future__ import annotations

from functools import partial

import numpy as np

from hmarl.domain.baselines import Restriction, allowed_under
from hmarl.domain.conditions import State
from hmarl.domain.hierarchy import Stack, executable, settle
from hmarl.envs.base import PrimitiveEnv


class FlatHierarchy:
    """A primitive environment and its domain's hierarchy, stepped one primitive joint action at a time.

    Args:
        env: the primitive environment (`QuizEnv`, `BoundEnv`, ...); its `domain` gives the hierarchy.
        max_steps: cap on an episode's primitive steps (a truncation), as `Executor`'s.
        restriction: a baseline's gesture restriction (`hmarl.domain.baselines`), applied to every
            subtask's allowed joint actions as the executor applies it.
    """

    def __init__(
        self, env: PrimitiveEnv, *, max_steps: int = 200, restriction: Restriction | None = None
    ) -> None:
        if max_steps < 1:
            raise ValueError(f"max_steps must be at least 1, got {max_steps}")
        if restriction is not None and hasattr(restriction, "perform"):
            raise ValueError(
                f"the {restriction.name!r} baseline makes its own gestures: run it with an Executor"
            )
        self.env = env
        self.domain = env.domain
        self.max_steps = max_steps
        self.restriction = restriction
        self.gestures = len(self.domain.nonverbal)
        self.actions = len(self.domain.verbal) * self.gestures
        self.steps = 0
        self.stack: Stack = (self.domain.root,)
        """The subtasks in control, root first; empty once the episode has ended."""
        self._entries: dict[tuple[Stack, State], tuple[dict[int, Stack], np.ndarray]] = {}

    def reset(self, seed: int | None = None) -> None:
        self.env.reset(seed=seed)
        self.steps = 0
        self.stack = (self.domain.root,)

    def executable(self, stack: Stack, state: State) -> dict[int, Stack]:
        """Each primitive joint action the hierarchy allows now, with the stack that takes it: the subtask in
        control's own first, then those of the children it may call, in slot order."""
        return self._entry(stack, state)[0]

    def mask(self) -> np.ndarray:
        """The joint actions allowed now, bool [V * G] (not to be written to)."""
        return self._entry(self.stack, self.env.state)[1]

    def _entry(self, stack: Stack, state: State) -> tuple[dict[int, Stack], np.ndarray]:
        key = (stack, state)
        entry = self._entries.get(key)
        if entry is None:
            pairs = executable(
                self.domain, stack, state, partial(allowed_under, restriction=self.restriction)
            )
            reach = {verbal * self.gestures + gesture: taker for (verbal, gesture), taker in pairs.items()}
            mask = np.zeros(self.actions, dtype=bool)
            mask[list(reach)] = True
            mask.flags.writeable = False
            entry = self._entries[key] = (reach, mask)
        return entry

    def step(self, action: int) -> tuple[float, bool, bool]:
        """Take the joint action `action` now: its reward, and whether the episode terminated or was
        truncated (the step cap, or the primitive environment's own)."""
        reach = self.executable(self.stack, self.env.state)
        if action not in reach:
            raise ValueError(
                f"joint action {action} (verbal {action // self.gestures}, gesture {action % self.gestures}) "
                f"is not allowed in {self.domain.subtasks[self.stack[-1]].label} now"
            )
        taker = reach[action]
        _, reward, terminated, truncated, _ = self.env.step((action // self.gestures, action % self.gestures))
        self.steps += 1
        self.stack = () if terminated else settle(self.domain, taker, self.env.state).stack
        terminated = bool(terminated) or not self.stack
        truncated = (bool(truncated) or self.steps >= self.max_steps) and not terminated
        return float(reward), terminated, truncated
