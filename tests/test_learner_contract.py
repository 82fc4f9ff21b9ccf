"""The contract every learner keeps: the shared target, the allowed sets, make_learner, exact continuation."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

from hmarl.domain.spec import AllowedActions, Domain, Subtask
from hmarl.envs.quiz import QuizEnv
from hmarl.executor import Executor
from hmarl.executor.contract import SubtaskTransition, UpdateStats
from hmarl.learners import (
    NeuralConfig,
    NeuralLearner,
    TabularConfig,
    TabularLearner,
    make_learner,
    smdp_target,
)
from hmarl.paths import CONFIGS
from hmarl.runs.config import load_experiment


def test_smdp_target_is_one_formula_for_floats_and_tensors() -> None:
    # y = R + gamma**tau * (1 - terminal) * max Q(s', a'): 1 + 0.5**2 * 3 = 1.75; a termination keeps R alone.
    assert smdp_target(1.0, 2, 0, 3.0, gamma=0.5) == 1.75
    assert smdp_target(1.0, 2, 1, 3.0, gamma=0.5) == 1.0
    tensors = smdp_target(
        torch.tensor([1.0, 1.0]),
        torch.tensor([2.0, 2.0]),
        torch.tensor([0.0, 1.0]),
        torch.tensor([3.0, 3.0]),
        gamma=0.5,
    )
    assert tensors.tolist() == [1.75, 1.0]


def test_allowed_actions_hold_the_pairs_and_their_mask(quiz: Domain) -> None:
    root = quiz.subtasks[quiz.root]
    allowed = root.allowed_actions(quiz.initial_state())
    assert allowed is root.allowed_actions(quiz.initial_state())  # built once
    assert (
        allowed.mask.shape == root.joint_shape == (len(root.verbal) + len(root.children), len(root.nonverbal))
    )
    assert {tuple(int(i) for i in pair) for pair in np.argwhere(allowed.mask)} == set(allowed.pairs)
    assert allowed.pairs == root.allowed(quiz.initial_state())
    assert [divmod(int(a), root.joint_shape[1]) for a in allowed.flat] == list(allowed.pairs)
    with pytest.raises(ValueError):
        allowed.mask[0, 0] = True  # read-only: it is shared by every caller


def test_the_mask_of_a_union_of_rules_is_not_a_product() -> None:
    # Two rules, (v0 x g0) and (v1 x g1): a product of a verbal and a gesture mask would allow (v0, g1) too.
    allowed = AllowedActions.build(((0, 0), (1, 1)), (2, 2))
    assert allowed.mask.tolist() == [[True, False], [False, True]]


def test_make_learner_builds_the_kind_the_settings_name(quiz: Domain) -> None:
    assert isinstance(make_learner(quiz, TabularConfig()), TabularLearner)
    neural = make_learner(quiz, NeuralConfig(hidden=()), seed=3)
    assert isinstance(neural, NeuralLearner) and neural.seed == 3
    experiment = load_experiment(CONFIGS / "experiments" / "quiz_joint_neural.yaml")
    assert isinstance(make_learner(quiz, experiment), NeuralLearner)
    assert isinstance(make_learner(quiz, experiment.agent), NeuralLearner)


def test_a_saved_tabular_learner_continues_exactly_with_visit_counts_and_epsilon(tmp_path: Path) -> None:
    """The visit counts set alpha under `alpha_schedule: visits`, and epsilon may have been annealed: both
    must survive a save and a load, or the next update differs."""
    env = QuizEnv(user_seed=2)
    config = TabularConfig(alpha_schedule="visits")
    learner = TabularLearner(env.domain, config)
    executor = Executor(env, learner, max_steps=200)
    rng = np.random.default_rng(2)
    recorded: list[SubtaskTransition] = []
    original = learner.learn

    def recording(subtask: Subtask, transition: SubtaskTransition) -> UpdateStats:
        recorded.append(transition)
        return original(subtask, transition)

    learner.learn = recording  # type: ignore[method-assign]
    for episode in range(30):
        executor.run_episode(rng, seed=2 if episode == 0 else None)
    learner.epsilon = 0.003
    learner.save(tmp_path)
    loaded = TabularLearner(env.domain, config)
    loaded.load(tmp_path)
    assert loaded.epsilon == 0.003 and loaded.visits == learner.visits and loaded.tables == learner.tables
    subtask = env.domain.subtasks[env.domain.root]
    again = next(
        t for t in reversed(recorded) if learner.visits[subtask.index].get((t.state, t.action), 0) > 2
    )
    original(subtask, again)
    loaded.learn(subtask, again)
    assert loaded.value(subtask, again.state, again.action) == learner.value(
        subtask, again.state, again.action
    )


def test_a_decaying_epsilon_follows_its_schedule_and_is_saved_where_it_is(tmp_path: Path) -> None:
    """`epsilon_decay`: from `epsilon_start` linearly to `epsilon` over the exploring choices, as the neural
    learner's schedule; a greedy choice does not move it; a saved learner continues from its position, and one
    whose epsilon does not decay saves the file it always did."""
    env = QuizEnv(user_seed=1)
    config = TabularConfig(epsilon=0.05, epsilon_start=0.65, epsilon_decay=200)
    learner = TabularLearner(env.domain, config)
    seen: list[tuple[float, Subtask, Any, AllowedActions]] = []
    original = learner.act

    def watched(subtask: Subtask, state: Any, allowed: AllowedActions, rng: Any, *, explore: bool) -> Any:
        seen.append((learner.epsilon, subtask, state, allowed))
        return original(subtask, state, allowed, rng, explore=explore)

    learner.act = watched  # type: ignore[method-assign]
    executor = Executor(env, learner, max_steps=200)
    rng = np.random.default_rng(0)
    while len(seen) < 300:
        executor.run_episode(rng, seed=1 if not seen else None)
    rates = [rate for rate, *_ in seen]
    assert rates == pytest.approx([0.65 + (0.05 - 0.65) * min(k, 200) / 200 for k in range(len(seen))])
    assert learner.explored == len(seen) and learner.epsilon == 0.05
    _, subtask, state, allowed = seen[0]
    original(subtask, state, allowed, rng, explore=False)
    assert learner.explored == len(seen), "a greedy choice is not an exploring one"
    learner.save(tmp_path / "decaying")
    loaded = TabularLearner(env.domain, config)
    loaded.load(tmp_path / "decaying")
    assert loaded.explored == learner.explored and loaded.epsilon == learner.epsilon
    fresh = TabularLearner(env.domain, config)
    assert fresh.epsilon == 0.65
    steady = TabularLearner(env.domain, TabularConfig())
    steady.save(tmp_path / "steady")
    assert "explored" not in json.loads((tmp_path / "steady" / "qtables.json").read_text(encoding="utf-8"))
