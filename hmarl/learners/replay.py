"""One subtask's replay buffer of SMDP transitions: TorchRL's `TensorDictReplayBuffer` over `LazyTensorStorage`.

A transition is stored in TorchRL's layout (the keys of `hmarl.learners.loss`): `observation`, `action` (the
flat joint action), `steps_to_next_obs` (tau), `("next", "reward")`, `("next", "observation")`,
`("next", "action_mask")`, `("next", "terminated")`. Transitions wait in a list and reach the buffer in one
`extend` before each batch is drawn (one `extend` per update instead of one per transition: an `extend` costs
as much for four rows as for one). Batches are drawn uniformly, with replacement, by the buffer's own generator.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import torch
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from hmarl.learners.loss import ACTION, NEXT_MASK, NEXT_OBSERVATION, OBSERVATION, REWARD, STEPS, TERMINATED

KEYS = (OBSERVATION, ACTION, STEPS, REWARD, NEXT_OBSERVATION, NEXT_MASK, TERMINATED)
"""The keys of a stored transition."""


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


class SubtaskReplay:
    """The replay buffer of one subtask (see the module docstring).

    Args:
        size: transitions kept (the oldest are overwritten).
        batch_size: transitions per drawn batch.
        seed: seeds the buffer's own sampling generator.
        dtype: the rewards' number type.
    """

    def __init__(self, *, size: int, batch_size: int, seed: int, dtype: torch.dtype) -> None:
        self.size, self.batch_size, self.dtype = size, batch_size, dtype
        self.generator = torch.Generator().manual_seed(seed)
        self.buffer = self._empty()
        self.pending: list[Record] = []
        self._batch: TensorDict | None = None
        self._leaves: list[tuple[torch.Tensor, torch.Tensor]] = []

    def _empty(self) -> TensorDictReplayBuffer:
        return TensorDictReplayBuffer(
            storage=LazyTensorStorage(self.size), batch_size=self.batch_size, generator=self.generator
        )

    def __len__(self) -> int:
        """Transitions held, those still waiting included."""
        return min(len(self.buffer) + len(self.pending), self.size)

    def add(self, record: Record) -> None:
        self.pending.append(record)

    def flush(self) -> None:
        """Write the waiting transitions into the buffer, in order."""
        if self.pending:
            self.buffer.extend(as_batch(self.pending, self.dtype))
            self.pending = []

    def sample(self) -> TensorDict:
        """A batch drawn uniformly with replacement; the same tensordict object each time, overwritten.

        The same rows as `buffer.storage.get(index)`, read from the storage's tensors directly: TorchRL's
        sampling path (`buffer.sample()`, or indexing the buffer or its storage) cost 5x plain indexing here,
        more than the rest of an update's bookkeeping. A `LazyTensorStorage` allocates its tensors once, at the
        first write, and never again, so they are taken then.
        """
        self.flush()
        if len(self.buffer) == 0:
            raise ValueError("the replay buffer is empty")
        if self._batch is None:
            stored = self.buffer.storage._storage
            self._batch = TensorDict(
                {key: stored.get(key)[: self.batch_size].clone() for key in KEYS},
                batch_size=[self.batch_size],
            )
            self._leaves = [(stored.get(key), self._batch.get(key)) for key in KEYS]
        index = torch.randint(len(self.buffer), (self.batch_size,), generator=self.generator)
        for stored_tensor, batch_tensor in self._leaves:
            torch.index_select(stored_tensor, 0, index, out=batch_tensor)
        return self._batch

    def state_dict(self) -> dict[str, Any]:
        """The written rows (the storage's others hold whatever memory held), the writer's position and the
        sampling generator, as plain tensors and numbers."""
        self.flush()
        stored = len(self.buffer)
        state: dict[str, Any] = {"stored": stored, "generator": self.generator.get_state()}
        if stored:
            rows = self.buffer.storage.get(slice(None))
            state["data"] = {_name(key): rows.get(key).clone() for key in KEYS}
            state["writer"] = self.buffer.writer.state_dict()
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.buffer = self._empty()
        self.pending, self._batch, self._leaves = [], None, []
        if state["stored"]:
            data = {key: state["data"][_name(key)] for key in KEYS}
            self.buffer.extend(TensorDict(data, batch_size=[state["stored"]]))
            self.buffer.writer.load_state_dict(state["writer"])
        self.generator.set_state(state["generator"])


def _name(key: str | tuple[str, ...]) -> str:
    return key if isinstance(key, str) else ".".join(key)
