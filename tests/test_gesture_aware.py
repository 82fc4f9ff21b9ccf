"""The gesture-aware Quiz (beyond the paper): `seen_gesture` puts the user's last recognised gesture in the
state of the subtasks that see it, the environment records it, and the reachability search follows it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hmarl.domain.analysis import analyse, reachable_states
from hmarl.domain.loader import load_domain
from hmarl.envs.quiz import QuizEnv
from hmarl.errors import DomainError
from hmarl.executor import Executor, Step
from hmarl.learners import TabularConfig, TabularLearner
from hmarl.paths import QUIZ_DOMAIN, QUIZ_GESTURE_AWARE
from hmarl.sim.readings import Reading


@pytest.mark.slow
def test_every_subtask_sees_the_gesture_and_nothing_else_changes() -> None:
    plain, aware = load_domain(QUIZ_DOMAIN), load_domain(QUIZ_GESTURE_AWARE)
    index = aware.gesture_variable
    assert plain.gesture_variable is None and index is not None
    variable = aware.variables[index]
    assert variable.name == "UserGesture" and not variable.hidden
    assert variable.values == tuple(g.name for g in aware.nonverbal)
    assert variable.values[variable.initial] == "None"
    assert aware.variables[:index] == plain.variables
    for before, after in zip(plain.subtasks, aware.subtasks, strict=True):
        assert after.variables == (*before.variables, index)
        assert (after.verbal, after.nonverbal, after.children) == (
            before.verbal,
            before.nonverbal,
            before.children,
        )
    assert aware.verbal == plain.verbal and aware.transitions == plain.transitions


def test_the_search_follows_every_gesture_and_counts_them() -> None:
    plain, aware = analyse(load_domain(QUIZ_DOMAIN)), analyse(load_domain(QUIZ_GESTURE_AWARE))
    gestures = 20
    for label, (states, pairs) in plain.per_subtask.items():
        aware_states, aware_pairs = aware.per_subtask[label]
        # the initial state has seen no gesture yet; every other state comes with any of the 20
        starts = 1 if label.startswith("M(0,0)") else 0
        assert aware_states == (states - starts) * gestures + starts, label
        assert aware_pairs > (pairs * gestures) * 0.9, label
    domain = load_domain(QUIZ_GESTURE_AWARE)
    assert domain.gesture_variable is not None
    at = domain.subtask("ask_question").variables.index(domain.gesture_variable)
    indexed = reachable_states(domain)["ask_question"]
    assert {state[at] for state in indexed} == set(range(gestures))


def test_the_environment_records_the_recognised_gesture() -> None:
    env = QuizEnv(domain=QUIZ_GESTURE_AWARE, reading=Reading(imitation="previous"), users="per_episode")
    learner = TabularLearner(env.domain, TabularConfig(epsilon=0.3))
    executor = Executor(env, learner, max_steps=200)
    index = env.domain.gesture_variable
    assert index is not None
    rng = np.random.default_rng(0)
    steps: list[Step] = []
    for episode in range(5):
        executor.run_episode(rng, seed=0 if episode == 0 else None, observer=steps.append)
    names = [g.name for g in env.domain.nonverbal]
    seen_before = None
    for step in steps:
        if step.number == 1:
            assert names[step.state[index]] == "None"
        elif seen_before is not None:
            assert step.state[index] == seen_before
        seen_before = names.index(step.info["recognised_gesture"])
    assert len({step.state[index] for step in steps}) > 5


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("seen_gesture: {variable: UserGesture, seen_by: [nobody]}", "seen_gesture.seen_by"),
        ("seen_gesture: {variable: Asker, seen_by: all}", "seen_gesture.variable"),
        ("seen_gesture: {variable: UserGesture}", "seen_gesture.seen_by"),
        ("seen_gesture: {variable: UserGesture, seen_by: all, when: x}", "seen_gesture"),
    ],
)
def test_a_bad_seen_gesture_is_named(tmp_path: Path, text: str, key: str) -> None:
    file = tmp_path / "domain.yaml"
    file.write_text(f"extends: {QUIZ_DOMAIN}\ndomain: broken\n{text}\n", encoding="utf-8")
    with pytest.raises(DomainError) as error:
        load_domain(file)
    assert error.value.key.startswith(key), error.value
    assert str(file) in str(error.value)


def test_extends_refuses_a_cycle_and_a_missing_file(tmp_path: Path) -> None:
    first, second = tmp_path / "a.yaml", tmp_path / "b.yaml"
    first.write_text("extends: b.yaml\ndomain: a\n", encoding="utf-8")
    second.write_text("extends: a.yaml\ndomain: b\n", encoding="utf-8")
    with pytest.raises(DomainError, match="cycle"):
        load_domain(first)
    (tmp_path / "c.yaml").write_text("extends: missing.yaml\ndomain: c\n", encoding="utf-8")
    with pytest.raises(DomainError, match=r"no such domain file 'missing\.yaml'"):
        load_domain(tmp_path / "c.yaml")


def test_the_same_dialogues_earn_the_same_rewards_with_the_gesture_in_the_state() -> None:
    """Seeing the gesture changes the robot's state and nothing of the world: a robot that does not learn
    plays the very dialogues of the plain Quiz, reward component for component (the -10 for remaining in the
    same state is judged on the dialogue, not on the gesture seen)."""
    played = []
    for domain in (QUIZ_DOMAIN, QUIZ_GESTURE_AWARE):
        env = QuizEnv(domain=domain, reading=Reading(imitation="previous"), user_seed=4)
        executor = Executor(env, TabularLearner(env.domain, TabularConfig(epsilon=0.5)), max_steps=200)
        rng = np.random.default_rng(4)
        played.append([executor.run_episode(rng, seed=4 if n == 0 else None, learn=False) for n in range(30)])
    plain, aware = played
    assert [(e.reward, e.steps, e.components) for e in plain] == [
        (e.reward, e.steps, e.components) for e in aware
    ]
    assert sum(e.components["repeated_state"] for e in plain) < 0
