"""QuizEnv: gymnasium's checker, seeded reproducibility, users kept or renewed, the executor's cap, reset_to,
the CLI's dialogue."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from hmarl.cli import main
from hmarl.envs.quiz import QuizEnv
from hmarl.executor import Executor
from hmarl.executor.turns import RandomPolicy, play_dialogue
from hmarl.learners import TabularLearner
from hmarl.seeding import RunSeeds


def test_check_env_passes() -> None:
    check_env(QuizEnv(), skip_render_check=True)


def test_observation_is_the_seventeen_variables() -> None:
    env = QuizEnv()
    observation, _ = env.reset(seed=0)
    assert observation.shape == (17,)
    assert env.observation_space.contains(observation)
    assert list(env.action_space.nvec) == [80, 20]  # type: ignore[attr-defined]


def dialogue(seed: int) -> list[tuple[object, ...]]:
    env = QuizEnv()
    return [
        (
            t.subtask,
            t.verbal,
            t.gesture,
            t.user_act,
            t.recognised_act,
            t.act_confidence,
            t.user_gesture,
            t.reward,
        )
        for t in play_dialogue(env, RandomPolicy(), seed=seed)
    ]


def test_same_seed_same_dialogue_bit_for_bit() -> None:
    first, second = dialogue(11), dialogue(11)
    assert first == second
    assert len(first) > 5


def test_other_seed_other_dialogue() -> None:
    assert dialogue(11) != dialogue(12)


def test_fixed_user_is_kept_across_episodes_and_renewed_per_episode() -> None:
    fixed = QuizEnv(users="fixed")
    fixed.reset(seed=5)
    first = fixed.user
    fixed.reset()
    assert fixed.user is first
    renewed = QuizEnv(users="per_episode")
    renewed.reset(seed=5)
    profiles = [renewed.user]
    for _ in range(5):
        renewed.reset()
        profiles.append(renewed.user)
    assert len({id(p) for p in profiles}) == 6
    assert len({p.p_correct_with_answers for p in profiles if p is not None}) == 6


def test_per_episode_users_come_from_a_stream_of_their_own() -> None:
    """Two learners of one seed meet the same users in the same order however differently their dialogues go,
    which is what the study's pairing by seed needs (issue 26), and a saved environment goes on with them."""

    def run(
        exploration: int, saved: dict[str, Any] | None = None
    ) -> tuple[list[dict[str, Any]], list[int], dict[str, Any]]:
        env = QuizEnv(users="per_episode", user_seed=RunSeeds(3).sequence("user"))
        if saved is not None:
            env.load_state_dict(saved)
        executor = Executor(env, TabularLearner(env.domain), max_steps=40)
        rng = np.random.default_rng(exploration)
        met, lengths = [], []
        for episode in range(6):
            stats = executor.run_episode(rng, seed=0 if episode == 0 and saved is None else None)
            assert env.user is not None
            met.append(env.user.as_dict())
            lengths.append(stats.steps)
        return met, lengths, env.state_dict()

    users, lengths, saved = run(0)
    other_users, other_lengths, _ = run(1)
    assert lengths != other_lengths  # the dialogues differ, so they drew from the dialogues' stream unalike
    assert users == other_users
    assert len({json.dumps(u, sort_keys=True) for u in users}) == 6
    later, _, _ = run(0, saved)  # the next six, after a save, as twelve unsaved episodes go on
    env = QuizEnv(users="per_episode", user_seed=RunSeeds(3).sequence("user"))
    executor = Executor(env, TabularLearner(env.domain), max_steps=40)
    rng = np.random.default_rng(2)
    for episode in range(12):
        executor.run_episode(rng, seed=0 if episode == 0 else None)
        if episode >= 6:
            assert env.user is not None
            assert env.user.as_dict() == later[episode - 6]


def test_a_dialogue_is_capped_by_the_executor_not_by_the_environment() -> None:
    env = QuizEnv()
    env.reset(seed=0)
    stay = (env.domain.verbal_index("Express(Play)"), env.domain.none_gesture)
    assert not any(env.step(stay)[3] for _ in range(300))
    stats = Executor(env, TabularLearner(env.domain), max_steps=3).run_episode(
        np.random.default_rng(0), seed=0
    )
    assert (stats.steps, stats.truncated, stats.terminated) == (3, True, False)


def test_reset_to_starts_a_dialogue_in_a_given_state() -> None:
    env = QuizEnv()
    env.reset(seed=0)
    greeting = (env.domain.verbal_index("Salutation(Greeting)"), env.domain.none_gesture)
    env.step(greeting)
    middle = env.state
    env.reset(seed=0)
    observation = env.reset_to(middle)
    assert env.state == middle
    assert list(observation) == [middle[i] for i in env.domain.observed]


def test_info_carries_the_users_act_gesture_and_reward_parts() -> None:
    env = QuizEnv()
    env.reset(seed=0)
    _, reward, *_, info = env.step(
        (env.domain.verbal_index("Salutation(Greeting)"), env.domain.nonverbal_index("Hello"))
    )
    assert set(info) >= {
        "user_act",
        "recognised_act",
        "act_confidence",
        "user_gesture",
        "recognised_gesture",
        "gesture_confidence",
        "reward_components",
    }
    assert info["reward_components"].total == reward


def test_an_action_outside_the_space_is_refused() -> None:
    env = QuizEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="outside"):
        env.step((80, 0))


def test_simulate_prints_a_dialogue(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "--seed", "3"]) == 0
    out = capsys.readouterr().out
    assert "robot: Hi, my name is NAO, what is your name?" in out
    assert "total reward" in out


@pytest.mark.slow
def test_domain_stats_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["domain", "stats", "configs/domains/quiz.yaml", "--json"]) == 0
    stats = json.loads(capsys.readouterr().out)
    for key in (
        "variables",
        "verbal_actions",
        "nonverbal_actions",
        "subtasks",
        "propositional_state_actions",
        "constrained_state_actions",
    ):
        assert isinstance(stats[key], int), key
    assert (stats["variables"], stats["verbal_actions"], stats["nonverbal_actions"], stats["subtasks"]) == (
        17,
        80,
        20,
        5,
    )
    assert np.log10(stats["propositional_state_actions"]) > np.log10(stats["constrained_state_actions"]) + 7
