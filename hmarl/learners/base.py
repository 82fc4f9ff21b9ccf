"""The one small interface between the hierarchy executor and any learner (tabular or neural)."""

from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np

from hmarl.domain.conditions import State
from hmarl.domain.spec import Subtask

JointAction = tuple[int, int]
"""A subtask's joint action: (verbal slot, non-verbal slot); a verbal slot past the verbal actions is a child."""


class SubtaskTransition(NamedTuple):
    """One SMDP experience of a subtask: from `state`, `action` ran `tau` primitive steps and earned
    `reward` = sum_k gamma^k r[t+k+1]; then came `next_state`, where `next_allowed` is allowed. With `terminal`
    the subtask's episode ended there (no bootstrap); otherwise the target bootstraps from `next_state`."""

    state: State
    action: JointAction
    reward: float
    tau: int
    next_state: State
    next_allowed: tuple[JointAction, ...]
    terminal: bool


class Learner(Protocol):
    """What the executor asks of a learner. States are the subtask's own (projected) states."""

    gamma: float

    def act(
        self,
        subtask: Subtask,
        state: State,
        allowed: tuple[JointAction, ...],
        rng: np.random.Generator,
        *,
        explore: bool,
    ) -> JointAction:
        """Choose one of `allowed` (never anything else), exploring or greedily."""
        ...

    def learn(self, subtask: Subtask, transition: SubtaskTransition) -> None:
        """Update the subtask's values from one of its SMDP transitions."""
        ...
