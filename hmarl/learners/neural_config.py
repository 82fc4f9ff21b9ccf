"""The neural learner's settings, apart from the learner so that reading a configuration never imports torch."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

Encoding = Literal["one_hot", "state_index"]
Head = Literal["factored", "factored_lowrank", "joint"]
Target = Literal["soft", "hard", "none"]
Optimizer = Literal["adam", "sgd"]
LearningRateSchedule = Literal["constant", "subtask_updates", "visits"]
LossFunction = Literal["l2", "smooth_l1"]
DType = Literal["float32", "float64"]


@dataclass(frozen=True)
class NeuralConfig:
    """Hyperparameters of the neural HSMQ learner (`hmarl.learners.neural`), one network per subtask."""

    gamma: float = 0.99
    """Discount factor (raised to each transition's duration tau)."""
    encoding: Encoding = "one_hot"
    """`one_hot`: a one-hot code per variable of the subtask's state; `state_index`: one one-hot code over the
    subtask's reachable states (found by the domain's reachability search), which makes the network a table."""
    hidden: tuple[int, ...] = (64,)
    """Sizes of the shared hidden layers (ReLU); empty for none."""
    head: Head = "factored"
    """`factored`: Q_v(s, v) + Q_nv(s, nv); `factored_lowrank`: plus a rank-`rank` interaction; `joint`: one
    output per (verbal, non-verbal) pair."""
    rank: int = 2
    """Rank of `factored_lowrank`'s interaction term."""
    bias: bool = True
    """Whether the layers have biases."""
    initial_weight: float | None = None
    """Every weight starts at this value and every bias at 0, instead of nn.Linear's random initialisation (with
    `state_index`, no hidden layer and the `joint` head, every Q starts at this value: a table's initial Q)."""
    dtype: DType = "float32"

    optimizer: Optimizer = "adam"
    lr: float = 1e-3
    """The learning rate (multiplied by the schedule's decay)."""
    lr_schedule: LearningRateSchedule = "constant"
    """`constant`; `subtask_updates`: lr * (lr_scale / (lr_scale + the subtask's updates so far)) ** lr_power,
    the tabular learner's alpha; `visits`: the same counted per (s, a), which needs `sgd` and no replay."""
    lr_scale: float = 100.0
    lr_power: float = 1.0
    loss: LossFunction = "l2"
    """`l2`: half the squared TD error; `smooth_l1`: Huber with delta 1."""
    grad_clip: float | None = 10.0
    """Largest gradient norm per update (None: no clipping)."""

    replay: bool = True
    """With replay, transitions go to a buffer per subtask and updates sample batches from it; without, each
    transition is learnt from once, as it comes (a batch of one)."""
    buffer_size: int = 50_000
    batch_size: int = 64
    learning_starts: int = 500
    """Transitions a subtask stores before its first update."""
    update_every: int = 4
    """Transitions a subtask stores between two of its updates."""

    target: Target = "soft"
    """The bootstrap's network: `soft` (Polyak-averaged copy), `hard` (periodically copied), `none` (itself)."""
    target_rate: float = 0.01
    """`soft`: the copy moves this fraction of the way to the network after every update."""
    target_every: int = 250
    """`hard`: updates between two copies."""

    epsilon: float = 0.01
    """Exploration rate of epsilon-greedy, once decayed."""
    epsilon_start: float = 1.0
    """Exploration rate at the start, decaying linearly to `epsilon` over `epsilon_decay` exploring choices."""
    epsilon_decay: int = 0
    """Exploring choices over which epsilon decays (0: `epsilon` from the start)."""

    def __post_init__(self) -> None:
        checks = (
            (0.0 <= self.gamma <= 1.0, "gamma", "must be in [0, 1]"),
            (self.encoding in ("one_hot", "state_index"), "encoding", "must be one_hot or state_index"),
            (
                isinstance(self.hidden, tuple) and all(_whole(h) and h >= 1 for h in self.hidden),
                "hidden",
                "must be a list of positive layer sizes",
            ),
            (self.head in ("factored", "factored_lowrank", "joint"), "head", _one_of(Head)),
            (_whole(self.rank) and self.rank >= 1, "rank", "must be a whole number of at least 1"),
            (
                self.initial_weight is None or math.isfinite(self.initial_weight),
                "initial_weight",
                "must be finite",
            ),
            (self.dtype in ("float32", "float64"), "dtype", "must be float32 or float64"),
            (self.optimizer in ("adam", "sgd"), "optimizer", "must be adam or sgd"),
            (0.0 < self.lr <= 10.0, "lr", "must be in (0, 10]"),
            (
                self.lr_schedule in ("constant", "subtask_updates", "visits"),
                "lr_schedule",
                _one_of(LearningRateSchedule),
            ),
            (self.lr_scale > 0.0, "lr_scale", "must be positive"),
            (0.5 < self.lr_power <= 1.0, "lr_power", "must be in (0.5, 1]"),
            (self.loss in ("l2", "smooth_l1"), "loss", "must be l2 or smooth_l1"),
            (self.grad_clip is None or self.grad_clip > 0.0, "grad_clip", "must be positive (or null)"),
            (_whole(self.buffer_size) and self.buffer_size >= 1, "buffer_size", "must be at least 1"),
            (_whole(self.batch_size) and self.batch_size >= 1, "batch_size", "must be at least 1"),
            (
                _whole(self.learning_starts) and self.learning_starts >= 1,
                "learning_starts",
                "must be at least 1",
            ),
            (_whole(self.update_every) and self.update_every >= 1, "update_every", "must be at least 1"),
            (self.target in ("soft", "hard", "none"), "target", "must be soft, hard or none"),
            (0.0 < self.target_rate <= 1.0, "target_rate", "must be in (0, 1]"),
            (_whole(self.target_every) and self.target_every >= 1, "target_every", "must be at least 1"),
            (0.0 <= self.epsilon <= 1.0, "epsilon", "must be in [0, 1]"),
            (0.0 <= self.epsilon_start <= 1.0, "epsilon_start", "must be in [0, 1]"),
            (_whole(self.epsilon_decay) and self.epsilon_decay >= 0, "epsilon_decay", "must be at least 0"),
        )
        for holds, name, message in checks:
            if not holds:
                raise ValueError(f"{name} {message}, got {getattr(self, name)!r}")
        if self.replay and self.batch_size > self.buffer_size:
            raise ValueError(
                f"batch_size must not exceed buffer_size ({self.buffer_size}), got {self.batch_size}"
            )
        if self.lr_schedule == "visits" and (self.replay or self.optimizer != "sgd"):
            raise ValueError(
                "lr_schedule visits counts per (s, a), which needs optimizer sgd and replay false"
            )

    def epsilon_after(self, choices: int) -> float:
        """The exploration rate after `choices` exploring choices."""
        if self.epsilon_decay == 0 or choices >= self.epsilon_decay:
            return self.epsilon
        return self.epsilon_start + (self.epsilon - self.epsilon_start) * choices / self.epsilon_decay


def _whole(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _one_of(kind: object) -> str:
    return "must be one of " + ", ".join(getattr(kind, "__args__", ()))
