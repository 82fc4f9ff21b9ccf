"""One SMDP transition of a subtask as the loss reads it, for the learner without replay (a batch of one).

The layout is TorchRL's (the keys of `hmarl.learners.loss`): `observation`, `action` (the flat joint action),
`steps_to_next_obs` (tau), `("next", "reward")`, `("next", "observation")`, `("next", "action_mask")`,
`("next", "terminated")`. With replay, transitions are kept in `hmarl.learners.stacked.StackedReplay`, in the
same layout.
"""

from __future__ import annotations

from typing import NamedTuple

import torch
from tensordict import TensorDict

from hmarl.learners.loss import ACTION, NEXT_MASK, NEXT_OBSERVATION, OBSERVATION, REWARD, STEPS, TERMINATED


class Record(NamedTuple):
    """One SMDP transition of a subtask, encoded for its network."""

    observation: tuple[int, ...]
    action: int
    reward: float
    tau: int
    next_observation: tuple[int, ...]
    next_mask: torch.Tensor
    terminal: bool


def as_batch(records: list[Record], dtype: torch.dtype) -> TensorDict:
    """Records as one tensordict in the buffer's layout, rewards in `dtype`."""
    return TensorDict(
        {
            OBSERVATION: torch.tensor([r.observation for r in records], dtype=torch.long),
            ACTION: torch.tensor([r.action for r in records], dtype=torch.long),
            STEPS: torch.tensor([r.tau for r in records], dtype=torch.long),
            REWARD: torch.tensor([r.reward for r in records], dtype=dtype),
            NEXT_OBSERVATION: torch.tensor([r.next_observation for r in records], dtype=torch.long),
            NEXT_MASK: torch.stack([r.next_mask for r in records]),
            TERMINATED: torch.tensor([r.terminal for r in records], dtype=torch.bool),
        },
        batch_size=[len(records)],
    )
