"""The exact tabular HSMQ-learning reference: one joint-action learner per subtask.

For each subtask M(i,j), a sparse table of Q(s, a) over the allowed joint actions a = (verbal, non-verbal) of
the visited states, in float64 (Python floats), initialised to `initial_q`. After a subtask's action a ran for
tau primitive steps from s with discounted reward R and led to s' (Dietterich's HSMQ; the paper's section 2):

    Q(s, a) += alpha * (R + gamma**tau * max_{a' allowed in s'} Q(s', a') - Q(s, a))

without the bootstrap term when the subtask terminated at s'. Action selection is epsilon-greedy over the
allowed joint actions, ties broken uniformly at random.

The learning rate follows the paper, alpha = scale / (scale + tau) with scale 100 (optionally raised to a power
below 1, see `alpha_power`), where the counter tau is, by `alpha_schedule`:

- `subtask_updates` (the default): the number of updates that subtask's learner has made so far, our reading of
  the paper's "tau" as the elapsed learning steps of the subtask;
- `visits`: the number of earlier updates of the same (s, a);
- `constant`: no counter, alpha = `alpha`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from itertools import repeat
from typing import Literal

import numpy as np

from hmarl.domain.conditions import State
from hmarl.domain.spec import Domain, Subtask
from hmarl.learners.base import JointAction, SubtaskTransition

AlphaSchedule = Literal["subtask_updates", "visits", "constant"]
Table = dict[State, dict[JointAction, float]]


@dataclass(frozen=True)
class TabularConfig:
    """Hyperparameters of the tabular learner; the defaults are the paper's (Figure 2's caption)."""

    gamma: float = 0.99
    """Discount factor."""
    epsilon: float = 0.01
    """Exploration rate of epsilon-greedy."""
    initial_q: float = 0.01
    """Value of a joint action never updated."""
    alpha_schedule: AlphaSchedule = "subtask_updates"
    """Which counter tau is in alpha = alpha_scale / (alpha_scale + tau); `constant` uses `alpha`."""
    alpha_scale: float = 100.0
    alpha_power: float = 1.0
    """alpha = (alpha_scale / (alpha_scale + tau)) ** alpha_power: 1 is the paper's; a power in (0.5, 1) still
    meets Robbins-Monro and forgets early, poorly bootstrapped targets much faster (Even-Dar & Mansour, 2003)."""
    alpha: float = 0.1
    """The learning rate of the `constant` schedule."""

    def __post_init__(self) -> None:
        if not 0.0 <= self.gamma <= 1.0:
            raise ValueError(f"gamma must be in [0, 1], got {self.gamma}")
        if not 0.0 <= self.epsilon <= 1.0:
            raise ValueError(f"epsilon must be in [0, 1], got {self.epsilon}")
        if self.alpha_schedule not in ("subtask_updates", "visits", "constant"):
            raise ValueError(
                f"alpha_schedule must be subtask_updates, visits or constant, got {self.alpha_schedule!r}"
            )
        if self.alpha_scale <= 0 or not 0.0 < self.alpha <= 1.0:
            raise ValueError("alpha_scale must be positive and alpha in (0, 1]")
        if not 0.5 < self.alpha_power <= 1.0:
            raise ValueError(f"alpha_power must be in (0.5, 1], got {self.alpha_power}")


class TabularLearner:
    """Per-subtask sparse Q-tables and their HSMQ updates."""

    def __init__(self, domain: Domain, config: TabularConfig | None = None) -> None:
        self.domain = domain
        self.config = config or TabularConfig()
        self.gamma = self.config.gamma
        self.epsilon = self.config.epsilon
        """The current exploration rate; a training loop may anneal it."""
        self.tables: list[Table] = [{} for _ in domain.subtasks]
        self.updates: list[int] = [0 for _ in domain.subtasks]
        self.visits: list[dict[tuple[State, JointAction], int]] = [{} for _ in domain.subtasks]

    def value(self, subtask: Subtask, state: State, action: JointAction) -> float:
        return self.tables[subtask.index].get(state, {}).get(action, self.config.initial_q)

    def act(
        self,
        subtask: Subtask,
        state: State,
        allowed: tuple[JointAction, ...],
        rng: np.random.Generator,
        *,
        explore: bool,
    ) -> JointAction:
        if explore and self.epsilon > 0.0 and rng.random() < self.epsilon:
            return allowed[int(rng.integers(len(allowed)))]
        row = self.tables[subtask.index].get(state)
        initial = self.config.initial_q
        values = [initial] * len(allowed) if row is None else list(map(row.get, allowed, repeat(initial)))
        best = max(values)
        ties = [a for a, v in zip(allowed, values, strict=True) if v == best]
        return ties[0] if len(ties) == 1 else ties[int(rng.integers(len(ties)))]

    def target(self, subtask: Subtask, transition: SubtaskTransition) -> float:
        """R + gamma**tau * max Q(s', a') over the allowed a' (only R at a termination)."""
        if transition.terminal or not transition.next_allowed:
            return transition.reward
        row = self.tables[subtask.index].get(transition.next_state)
        initial = self.config.initial_q
        future = initial if row is None else max(map(row.get, transition.next_allowed, repeat(initial)))
        return transition.reward + self.gamma**transition.tau * future

    def alpha(self, subtask: Subtask, state: State, action: JointAction) -> float:
        config = self.config
        if config.alpha_schedule == "constant":
            return config.alpha
        if config.alpha_schedule == "subtask_updates":
            count = self.updates[subtask.index]
        else:
            count = self.visits[subtask.index].get((state, action), 0)
        ratio = config.alpha_scale / (config.alpha_scale + count)
        return ratio if config.alpha_power == 1.0 else ratio**config.alpha_power

    def learn(self, subtask: Subtask, transition: SubtaskTransition) -> None:
        index = subtask.index
        state, action = transition.state, transition.action
        alpha = self.alpha(subtask, state, action)
        target = self.target(subtask, transition)
        row = self.tables[index].setdefault(state, {})
        current = row.get(action, self.config.initial_q)
        row[action] = current + alpha * (target - current)
        self.updates[index] += 1
        if self.config.alpha_schedule == "visits":
            key = (state, action)
            self.visits[index][key] = self.visits[index].get(key, 0) + 1

    def as_json(self) -> dict[str, object]:
        """The Q-tables as plain data: per subtask, rows of [state values, verbal, non-verbal, q]."""
        domain = self.domain
        out: dict[str, object] = {}
        for subtask, table in zip(domain.subtasks, self.tables, strict=True):
            rows = []
            for state, row in table.items():
                named = [domain.variables[v].values[x] for v, x in zip(subtask.variables, state, strict=True)]
                for (verbal, nonverbal), q in row.items():
                    rows.append([named, verbal, nonverbal, q])
            out[subtask.name] = {
                "variables": [domain.variables[v].name for v in subtask.variables],
                "q": rows,
            }
        return {
            "config": self.config.__dict__,
            "updates": dict(zip((s.name for s in domain.subtasks), self.updates, strict=True)),
            "subtasks": out,
        }

    @classmethod
    def from_json(cls, domain: Domain, data: Mapping[str, object]) -> TabularLearner:
        config = TabularConfig(**data["config"])  # type: ignore[arg-type]
        learner = cls(domain, config)
        subtasks = data["subtasks"]
        updates = data["updates"]
        assert isinstance(subtasks, Mapping) and isinstance(updates, Mapping)
        for subtask in domain.subtasks:
            saved = subtasks[subtask.name]
            table = learner.tables[subtask.index]
            for named, verbal, nonverbal, q in saved["q"]:
                state = tuple(
                    domain.variables[v].values.index(x) for v, x in zip(subtask.variables, named, strict=True)
                )
                if not math.isfinite(q):
                    raise ValueError(f"non-finite Q-value for {subtask.name} {named}")
                table.setdefault(state, {})[(int(verbal), int(nonverbal))] = float(q)
            learner.updates[subtask.index] = int(updates[subtask.name])
        return learner
