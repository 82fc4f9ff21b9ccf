"""The factored tabular learner: Q(s, (v, nv)) = Q_v(s, v) + Q_nv(s, nv), held against a hand-computed update
and against its neural twin, the factored heads on a one-hot code of the state, update for update."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from hmarl.domain.spec import Subtask
from hmarl.envs.quiz import QuizEnv
from hmarl.executor import Executor
from hmarl.executor.contract import SubtaskTransition
from hmarl.learners import (
    FactoredTabularLearner,
    NeuralConfig,
    NeuralLearner,
    TabularConfig,
    TabularLearner,
    make_learner,
)
from tests.test_neural_parity import EXACT, Mirrored

CONFIG = TabularConfig(head="factored", alpha_schedule="visits", epsilon=0.2, initial_q=0.01)


def neural_twin(env: QuizEnv, config: TabularConfig, *, seed: int = 0) -> NeuralLearner:
    """Factored heads on the one-hot code of the indexed states, no hidden layer or bias, every weight at half
    the initial Q, plain SGD at rate 1/2 times the tabular alpha, one sample per update, float64."""
    return NeuralLearner(
        env.domain,
        NeuralConfig(
            gamma=config.gamma,
            encoding="state_index",
            hidden=(),
            head="factored",
            bias=False,
            initial_weight=config.initial_q / 2,
            dtype="float64",
            optimizer="sgd",
            lr=0.5,
            lr_schedule=config.alpha_schedule,
            lr_scale=config.alpha_scale,
            loss="l2",
            grad_clip=None,
            replay=False,
            target="none",
            epsilon=config.epsilon,
            epsilon_decay=0,
        ),
        seed=seed,
    )


def test_one_update_by_hand() -> None:
    env = QuizEnv(user_seed=0)
    learner = make_learner(env.domain, TabularConfig(head="factored", alpha_schedule="constant", alpha=0.5))
    assert isinstance(learner, FactoredTabularLearner)
    subtask = env.domain.subtasks[env.domain.root]
    state = subtask.project(env.domain.initial_state())
    allowed = subtask.allowed_actions(env.domain.initial_state())
    (v, nv), (v2, nv2) = allowed.pairs[0], allowed.pairs[-1]
    learner.verbal_tables[subtask.index][state] = {v2: 2.0}
    learner.nonverbal_tables[subtask.index][state] = {nv2: 1.0}
    # From the state to itself, tau 2, R 3: the target bootstraps on the best allowed pair, (v2, nv2) at 3.0.
    transition = SubtaskTransition(state, (v, nv), 3.0, 2, state, allowed, False)
    before = learner.value(subtask, state, (v, nv))
    assert before == pytest.approx((2.0 if v == v2 else 0.005) + (1.0 if nv == nv2 else 0.005))
    learner.learn(subtask, transition)
    target = 3.0 + 0.99**2 * 3.0
    step = 0.5 / 2 * (target - before)
    assert learner.verbal_tables[subtask.index][state][v] == pytest.approx(
        (2.0 if v == v2 else 0.005) + step, abs=1e-12
    )
    assert learner.nonverbal_tables[subtask.index][state][nv] == pytest.approx(
        (1.0 if nv == nv2 else 0.005) + step, abs=1e-12
    )
    assert learner.value(subtask, state, (v, nv)) == pytest.approx(before + 2 * step, abs=1e-12)


@pytest.mark.parametrize("schedule", ["visits", "subtask_updates", "constant"])
def test_follows_the_factored_heads_update_for_update(schedule: str) -> None:
    env = QuizEnv(user_seed=2)
    config = TabularConfig(head="factored", alpha_schedule=schedule, epsilon=0.2, alpha=0.3)  # type: ignore[arg-type]
    twin = neural_twin(env, config)
    if schedule == "constant":
        twin = NeuralLearner(env.domain, dataclasses.replace(twin.config, lr=0.3 / 2), seed=0)
    worst, updates = [0.0], [0]

    def also(subtask: Subtask, transition: SubtaskTransition) -> None:
        twin.learn(subtask, transition)
        tabular = learner.value(subtask, transition.state, transition.action)
        worst[0] = max(worst[0], abs(twin.value(subtask, transition.state, transition.action) - tabular))
        updates[0] += 1

    class FactoredMirrored(Mirrored, FactoredTabularLearner):
        pass

    learner = FactoredMirrored(env.domain, config, also)
    executor = Executor(env, learner, max_steps=200)
    rng = np.random.default_rng(2)
    for episode in range(120):
        executor.run_episode(rng, seed=2 if episode == 0 else None)
    assert updates[0] > 3000
    assert worst[0] <= EXACT


def test_plays_the_factored_heads_episodes() -> None:
    """Acting too: the same masked joint argmax from the same draws, so the same dialogues."""
    runs = []
    for make in (
        lambda env: FactoredTabularLearner(env.domain, CONFIG),
        lambda env: neural_twin(env, CONFIG),
    ):
        env = QuizEnv(user_seed=4)
        executor = Executor(env, make(env), max_steps=200)
        rng = np.random.default_rng(4)
        runs.append([executor.run_episode(rng, seed=4 if n == 0 else None) for n in range(60)])
    assert [(e.reward, e.steps, e.components) for e in runs[0]] == [
        (e.reward, e.steps, e.components) for e in runs[1]
    ]


def test_differs_from_the_joint_table() -> None:
    """The same experience gives other values: a gesture's worth is shared across verbal acts."""
    env = QuizEnv(user_seed=0)
    joint, factored = (
        TabularLearner(env.domain, dataclasses.replace(CONFIG, head="joint")),
        FactoredTabularLearner(env.domain, CONFIG),
    )
    differences = [0.0]

    def also(subtask: Subtask, transition: SubtaskTransition) -> None:
        factored.learn(subtask, transition)
        differences[0] = max(
            differences[0],
            abs(
                joint.value(subtask, transition.state, transition.action)
                - factored.value(subtask, transition.state, transition.action)
            ),
        )

    joint = Mirrored(env.domain, dataclasses.replace(CONFIG, head="joint"), also)
    executor = Executor(env, joint, max_steps=200)
    rng = np.random.default_rng(0)
    for episode in range(30):
        executor.run_episode(rng, seed=0 if episode == 0 else None)
    assert differences[0] > 0.1


def test_saves_and_loads_exactly(tmp_path: Path) -> None:
    env = QuizEnv(user_seed=5)
    learner = FactoredTabularLearner(env.domain, CONFIG)
    executor = Executor(env, learner, max_steps=200)
    rng = np.random.default_rng(5)
    for episode in range(20):
        executor.run_episode(rng, seed=5 if episode == 0 else None)
    learner.save(tmp_path)
    again = FactoredTabularLearner(env.domain, CONFIG)
    again.load(tmp_path)
    assert again.verbal_tables == learner.verbal_tables
    assert again.nonverbal_tables == learner.nonverbal_tables
    assert again.visits == learner.visits and again.updates == learner.updates
    with pytest.raises(ValueError, match="tabular_factored"):
        TabularLearner(env.domain, dataclasses.replace(CONFIG, head="joint")).load(tmp_path)
