"""The neural learner held against exact references: the tabular learner, and a hand-written additive table.

- `NeuralLearner.table_equivalent` (a one-hot code over the indexed states, the `joint` head, no hidden layer,
  no bias, weights at the initial Q, plain SGD at the tabular alpha, one sample per update, float64) must give
  the tabular learner's Q-values at every step of the tabular learner's own experience, on the Quiz and on the
  random SMDPs of the DP tests; and, acting itself, the tabular learner's very episodes.
- With `factored` heads and the same one-sample SGD, every update must equal the additive table update: Q_v[s,
  v] and Q_nv[s, nv] each moved by lr * (y - Q_v[s, v] - Q_nv[s, nv]).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from hmarl.domain.analysis import full_state
from hmarl.domain.spec import Domain, Subtask
from hmarl.envs.quiz import QuizEnv
from hmarl.executor import Executor
from hmarl.executor.contract import SubtaskTransition, UpdateStats
from hmarl.learners import NeuralConfig, NeuralLearner, TabularConfig, TabularLearner
from tests.smdp import TableEnv, random_smdp

EXACT = 1e-9


class Mirrored(TabularLearner):
    """A tabular learner that hands every transition it learns from to `also` right after."""

    def __init__(
        self, domain: Domain, config: TabularConfig, also: Callable[[Subtask, SubtaskTransition], None]
    ):
        super().__init__(domain, config)
        self.also = also

    def learn(self, subtask: Subtask, transition: SubtaskTransition) -> UpdateStats:
        stats = super().learn(subtask, transition)
        self.also(subtask, transition)
        return stats


class Comparison:
    """Feeds the neural learner each transition and records how far its Q(s, a) is from the table's."""

    def __init__(self, neural: NeuralLearner) -> None:
        self.neural = neural
        self.tabular: TabularLearner | None = None
        self.worst = 0.0
        self.updates = 0
        self.longer = 0
        self.unwound = 0

    def __call__(self, subtask: Subtask, transition: SubtaskTransition) -> None:
        assert self.tabular is not None
        self.neural.learn(subtask, transition)
        state, action = transition.state, transition.action
        difference = abs(
            self.neural.value(subtask, state, action) - self.tabular.value(subtask, state, action)
        )
        self.worst = max(self.worst, difference)
        self.updates += 1
        self.longer += transition.tau > 1
        # A termination where the subtask's own terminal condition does not hold: a model transition left it.
        ended = subtask.terminal.holds(
            full_state(self.neural.domain, subtask.variables, transition.next_state)
        )
        self.unwound += transition.terminal and not ended


def mirror(domain: Domain, config: TabularConfig, **neural: Any) -> tuple[Mirrored, Comparison]:
    comparison = Comparison(NeuralLearner.table_equivalent(domain, config, **neural))
    tabular = Mirrored(domain, config, comparison)
    comparison.tabular = tabular
    return tabular, comparison


@pytest.mark.slow
def test_table_equivalent_equals_the_tabular_learner_on_the_quiz() -> None:
    env = QuizEnv(user_seed=0)
    config = TabularConfig()  # the paper's: alpha = 100 / (100 + tau), epsilon 0.01, initial Q 0.01
    tabular, comparison = mirror(env.domain, config)
    executor = Executor(env, tabular, max_steps=200)
    rng = np.random.default_rng(0)
    for episode in range(300):
        executor.run_episode(rng, seed=0 if episode == 0 else None)
    assert comparison.updates > 10_000
    assert comparison.longer > 1000, "child returns with tau > 1"
    assert comparison.unwound > 10, "subtasks left by a model transition"
    assert comparison.worst <= EXACT


@pytest.mark.parametrize(
    ("levels", "seed", "schedule"),
    [pytest.param(2, 0, "visits", marks=pytest.mark.slow), (3, 1, "subtask_updates")],
)
def test_table_equivalent_equals_the_tabular_learner_on_random_smdps(
    levels: int, seed: int, schedule: str
) -> None:
    smdp = random_smdp(np.random.default_rng(seed), levels=levels, states=3, noise=0.15, gamma=0.6)
    config = TabularConfig(gamma=smdp.gamma, epsilon=0.3, initial_q=0.0, alpha_schedule=schedule)  # type: ignore[arg-type]
    every_state = {s.name: [(value,) for value in range(3)] for s in smdp.domain.subtasks}
    tabular, comparison = mirror(smdp.domain, config, states=every_state)
    executor = Executor(TableEnv(smdp, seed), tabular, max_steps=20)
    rng = np.random.default_rng(seed)
    while comparison.updates < 5000:
        executor.run_episode(rng)
    assert comparison.worst <= EXACT


@pytest.mark.parametrize(
    "config",
    [TabularConfig(epsilon=0.1), TabularConfig(epsilon=0.02, epsilon_start=0.6, epsilon_decay=3000)],
    ids=["constant", "decaying"],
)
def test_table_equivalent_plays_the_tabular_learners_episodes(config: TabularConfig) -> None:
    """Acting too: the same choices from the same draws, so the same dialogues, reward for reward, with a
    constant epsilon or one that decays over the exploring choices (the two learners share the schedule)."""
    runs = []
    for make in (TabularLearner, NeuralLearner.table_equivalent):
        env = QuizEnv(user_seed=3)
        executor = Executor(env, make(env.domain, config), max_steps=200)
        rng = np.random.default_rng(3)
        runs.append([executor.run_episode(rng, seed=3 if n == 0 else None) for n in range(60)])
    assert [(e.reward, e.steps, e.components) for e in runs[0]] == [
        (e.reward, e.steps, e.components) for e in runs[1]
    ]


class AdditiveTable:
    """The factored update written out by hand: Q(s, v, nv) = Q_v[s][v] + Q_nv[s][nv]."""

    def __init__(self, gamma: float, lr: float) -> None:
        self.gamma, self.lr = gamma, lr
        self.verbal: dict[tuple[str, Any], float] = {}
        self.nonverbal: dict[tuple[str, Any], float] = {}

    def q(self, subtask: Subtask, state: Any, action: tuple[int, int]) -> float:
        verbal, nonverbal = action
        return self.verbal.get((subtask.name, (state, verbal)), 0.0) + self.nonverbal.get(
            (subtask.name, (state, nonverbal)), 0.0
        )

    def learn(self, subtask: Subtask, transition: SubtaskTransition) -> None:
        target = transition.reward
        if not transition.terminal:
            best = max(self.q(subtask, transition.next_state, a) for a in transition.next_allowed)
            target += self.gamma**transition.tau * best
        step = self.lr * (target - self.q(subtask, transition.state, transition.action))
        verbal, nonverbal = transition.action
        key_v, key_nv = (
            (subtask.name, (transition.state, verbal)),
            (subtask.name, (transition.state, nonverbal)),
        )
        self.verbal[key_v] = self.verbal.get(key_v, 0.0) + step
        self.nonverbal[key_nv] = self.nonverbal.get(key_nv, 0.0) + step


def test_factored_heads_make_the_additive_table_update() -> None:
    env = QuizEnv(user_seed=1)
    factored = NeuralLearner(
        env.domain,
        NeuralConfig(
            encoding="state_index",
            hidden=(),
            head="factored",
            bias=False,
            initial_weight=0.0,
            dtype="float64",
            optimizer="sgd",
            lr=0.1,
            grad_clip=None,
            replay=False,
            target="none",
        ),
    )
    table = AdditiveTable(gamma=0.99, lr=0.1)
    worst = [0.0, 0]

    def both(subtask: Subtask, transition: SubtaskTransition) -> None:
        factored.learn(subtask, transition)
        table.learn(subtask, transition)
        for state, action in (
            (transition.state, transition.action),
            (transition.next_state, transition.action),
        ):
            if subtask.project(full_state(env.domain, subtask.variables, state)) == state:
                try:
                    value = factored.value(subtask, state, action)
                except ValueError:  # a terminal next state the index does not hold
                    continue
                worst[0] = max(worst[0], abs(value - table.q(subtask, state, action)))
        worst[1] += 1

    tabular = Mirrored(env.domain, TabularConfig(epsilon=0.2), both)
    executor = Executor(env, tabular, max_steps=200)
    rng = np.random.default_rng(1)
    for episode in range(80):
        executor.run_episode(rng, seed=1 if episode == 0 else None)
    assert worst[1] > 3000
    assert worst[0] <= EXACT
