"""The one contract between the hierarchy executor and any learner (tabular or neural), and what they share.

Both learners choose with the same epsilon-greedy draws (`explore_draw`, then `greedy_position`) and learn towards
the same SMDP target (`smdp_target`), so that a neural learner built as a table makes exactly the tabular
learner's choices and updates (the parity tests hold them to it).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple, Protocol, TypeVar

import numpy as np

from hmarl.domain.conditions import State
from hmarl.domain.spec import AllowedActions, JointAction, Subtask

__all__ = [
    "AllowedActions",
    "JointAction",
    "Learner",
    "SubtaskTransition",
    "UpdateStats",
    "explore_draw",
    "greedy_position",
    "smdp_target",
]


class SubtaskTransition(NamedTuple):
    """One SMDP experience of a subtask: from `state`, `action` ran `tau` primitive steps and earned
    `reward` = sum_k gamma^k r[t+k+1]; then came `next_state`, where `next_allowed` is allowed. With `terminal`
    the subtask's episode ended there (no bootstrap); otherwise the target bootstraps from `next_state` over
    `next_allowed`, which then is never empty."""

    state: State
    action: JointAction
    reward: float
    tau: int
    next_state: State
    next_allowed: AllowedActions
    terminal: bool


class UpdateStats(NamedTuple):
    """What one learning step measured, for logging: the mean absolute TD error and mean Q(s, a) of the samples
    it learnt from, and the loss that was minimised (None for a table, which minimises none)."""

    td_error: float
    q: float
    loss: float | None = None
    samples: int = 1


Number = TypeVar("Number")


def smdp_target(reward: Number, tau: Number, terminal: Number, next_max: Number, *, gamma: float) -> Number:
    """y = R + gamma**tau * (1 - terminal) * max_{a' allowed in s'} Q(s', a'), for floats or tensors alike.

    `next_max` must be finite where `terminal` holds (pass 0 there): it is multiplied by zero, not skipped.
    """
    return reward + gamma**tau * (1 - terminal) * next_max  # type: ignore[operator, no-any-return]


def explore_draw(count: int, rng: np.random.Generator, epsilon: float) -> int | None:
    """Epsilon-greedy's exploring half: with probability epsilon a uniform position in [0, count), else None."""
    if epsilon > 0.0 and rng.random() < epsilon:
        return int(rng.integers(count))
    return None


def greedy_position(values: list[float] | np.ndarray, rng: np.random.Generator) -> int:
    """The position of the largest value, ties broken uniformly at random (one draw, only when tied)."""
    if isinstance(values, np.ndarray):
        best = values.max()
        ties = np.flatnonzero(values == best)
        return int(ties[0]) if len(ties) == 1 else int(ties[int(rng.integers(len(ties)))])
    best = max(values)
    if values.count(best) == 1:
        return values.index(best)
    tied = [position for position, value in enumerate(values) if value == best]
    return tied[int(rng.integers(len(tied)))]


class Policy(Protocol):
    """What a rollout asks of whoever chooses: a learner, or a fixed policy (random, scripted). States are the
    subtask's own (projected)."""

    def act(
        self,
        subtask: Subtask,
        state: State,
        allowed: AllowedActions,
        rng: np.random.Generator,
        *,
        explore: bool,
    ) -> JointAction:
        """Choose one of `allowed` (never anything else), exploring or greedily."""
        ...


class Learner(Policy, Protocol):
    """What training, evaluation and checkpoints ask of a learner."""

    gamma: float
    """The discount of its SMDP targets, gamma**tau; a rollout accumulates the subtasks' returns with the same."""

    def learn(self, subtask: Subtask, transition: SubtaskTransition) -> UpdateStats | None:
        """Learn from one of the subtask's SMDP transitions; what was measured, if it made an update."""
        ...

    def end_step(self) -> Sequence[tuple[Subtask, UpdateStats]]:
        """Called once after each primitive step's transitions were learnt: a learner that updates on a clock
        of primitive steps (the neural one, from replay) makes its updates here; what each measured."""
        ...

    kind: str
    """The `agent.kind` of the experiment file that builds this learner."""
    state_format: str
    """How its state is best written: `json` (plain data) or `torch` (holds tensors)."""

    @property
    def epsilon(self) -> float:
        """The current exploration rate."""
        ...

    def value(self, subtask: Subtask, state: State, action: JointAction) -> float:
        """The learnt Q(state, action) of `subtask`."""
        ...

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue learning bit for bit."""
        ...

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore what `state_dict` returned (raises `ValueError` on a mismatch with this learner)."""
        ...

    def save(self, directory: Path, *, stamp: Mapping[str, Any] | None = None) -> None:
        """Write what acting needs into a run directory, atomically; `stamp` (what the learner was trained
        under: domain, kind, gestures allowed) is kept in the file."""
        ...

    def load(self, directory: Path, *, stamp: Mapping[str, Any] | None = None) -> None:
        """Read back what `save` wrote; a file that does not fit this learner, or whose stamp differs from
        `stamp`, raises `ValueError`."""
        ...


def check_stamp(saved: Any, expected: Mapping[str, Any] | None, file: Path) -> None:
    """A `ValueError` naming what differs when a learner saved under `saved` is loaded for `expected`."""
    if expected is None or saved is None:
        return
    if not isinstance(saved, Mapping):
        raise ValueError(f"{file}: its record of what it was trained under is not readable")
    differences = [
        f"{key} {saved.get(key)!r}, not {value!r}"
        for key, value in expected.items()
        if saved.get(key) != value
    ]
    if differences:
        raise ValueError(f"{file}: trained with {'; '.join(differences)}")
