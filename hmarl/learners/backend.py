"""What a subtask stack asks of its update (`hmarl.learners.stacked.SubtaskStack`): the rows it changes
(`Rows`) and the backend that changes them (`UpdateBackend`: the autograd reference or the fused update),
chosen once when the stack is built."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Generic, Protocol, TypeVar

import numpy as np
import torch

Array = TypeVar("Array", torch.Tensor, np.ndarray)


@dataclass(frozen=True)
class Rows(Generic[Array]):
    """The rows of a stack that one update changes, in place (torch's tensors, or numpy views of them): the
    networks' parameters [K', P], the targets', Adam's moments, and per row its seed's number in the stack,
    its learning rate, and Adam's step size lr / (1 - beta1**t) and correction sqrt(1 - beta2**t) (none for
    plain SGD). `whole`: they are the stack's own tensors, not a gathered copy of the due seeds' rows."""

    flat: Array
    target: Array | None
    exp_avg: Array
    exp_avg_sq: Array
    seeds: tuple[int, ...]
    rates: tuple[float, ...]
    step_sizes: tuple[float, ...]
    corrections: tuple[float, ...]
    whole: bool


class UpdateBackend(Protocol):
    """How a stack's rows are updated: its replay drawn as the backend reads it, the due seeds' part of a
    draw, and one update of some rows from their batch, returning per row its mean loss, mean absolute TD
    error and mean Q(s, a) ([3][K'])."""

    name: str

    def draw(self, due: Sequence[bool]) -> Any: ...

    def gather(self, batch: Any, seeds: Sequence[int]) -> Any: ...

    def learn(self, rows: Rows[torch.Tensor], batch: Any) -> list[list[float]]: ...
