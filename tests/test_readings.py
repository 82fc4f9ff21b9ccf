"""Each reading's option changes what it says and nothing else (`hmarl.sim.readings`, docs/simulator.md)."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from hmarl.domain.spec import Domain
from hmarl.envs.quiz import QuizEnv
from hmarl.envs.simulated import SimulatedEnv
from hmarl.errors import ConfigError
from hmarl.executor import Executor, Step
from hmarl.experiments.study import experiment
from hmarl.learners import TabularConfig, TabularLearner
from hmarl.paths import CONFIGS, ROOT
from hmarl.runs.config import load_experiment
from hmarl.runs.factory import make_env, make_executor
from hmarl.runs.restrictions import OracleGestures, make_restriction
from hmarl.sim.config import SimConfig
from hmarl.sim.quiz import QuizUserSimulator
from hmarl.sim.readings import READINGS, Reading
from tests.sims import intuitive_of

USERS = 300


def users(sim: SimConfig, reading: Reading) -> list[Any]:
    simulator = QuizUserSimulator(sim, reading)
    return [simulator.new_user(np.random.default_rng(seed)) for seed in range(USERS)]


def test_individual_preferences_agree_with_the_intuitive_file_by_chance_alone(
    quiz: Domain, quiz_sim: SimConfig
) -> None:
    conventional = users(quiz_sim, Reading())
    individual = users(quiz_sim, Reading(preferences="individual"))
    names = [a.name for a in quiz.verbal]
    allowed = quiz.gestures_with
    agree = {"conventional": 0, "individual": 0}
    chance = 0.0
    for before, after in zip(conventional, individual, strict=True):
        # the same draws: the same user but for its preferences
        assert dataclasses.replace(after, preferred=before.preferred) == before
        for verbal, name in enumerate(names):
            intuitive = intuitive_of(quiz_sim)[verbal]
            assert after.preferred[name] in allowed[verbal]
            agree["conventional"] += before.preferred[name] == intuitive
            agree["individual"] += after.preferred[name] == intuitive
            chance += (intuitive in allowed[verbal]) / len(allowed[verbal])
    samples = USERS * len(names)
    rate, expected = agree["individual"] / samples, chance / samples
    spread = (expected * (1 - expected) / samples) ** 0.5
    assert abs(rate - expected) < 4 * spread, (rate, expected)
    assert agree["conventional"] / samples > 0.6
    # and the preferences are spread over the allowed gestures, not a few
    seen = {(name, u.preferred[name]) for u in individual for name in names}
    assert len(seen) == sum(len(g) for g in allowed)


def replies(quiz: Domain, sim: SimConfig, reading: Reading, steps: int = 4000) -> list[Any]:
    """The simulator's replies to a fixed random sequence of joint actions, one user, one stream."""
    simulator = QuizUserSimulator(sim, reading)
    user = simulator.new_user(np.random.default_rng(7))
    script = np.random.default_rng(8)
    rng = np.random.default_rng(9)
    state = quiz.initial_state()
    out = []
    for _ in range(steps):
        verbal, gesture = int(script.integers(len(quiz.verbal))), int(script.integers(len(quiz.nonverbal)))
        out.append(
            (
                verbal,
                gesture,
                user.preferred[quiz.verbal[verbal].name],
                simulator.respond(user, state, verbal, gesture, rng),
            )
        )
    return out


def test_response_draws_the_gesture_from_the_reaction_table_alone(quiz: Domain, quiz_sim: SimConfig) -> None:
    preference = replies(quiz, quiz_sim, Reading())
    response = replies(quiz, quiz_sim, Reading(user_gesture="response"))
    gestures = [g.name for g in quiz.nonverbal]
    assert [(t.act, t.recognised_act, t.act_confidence) for *_, t in preference] == [
        (t.act, t.recognised_act, t.act_confidence) for *_, t in response
    ]
    made_preferred = {"preference": 0, "response": 0}
    counts: dict[int, dict[int, int]] = {}
    for (*_, pref_turn), (_, gesture, preferred, turn) in zip(preference, response, strict=True):
        made_preferred["preference"] += pref_turn.gesture == preferred
        made_preferred["response"] += turn.gesture == preferred
        counts.setdefault(gesture, {}).setdefault(turn.gesture, 0)
        counts[gesture][turn.gesture] += 1
    for gesture, made in counts.items():
        row = dict(quiz_sim.gesture_responses.get(gestures[gesture], quiz_sim.gesture_responses["default"]))
        expected = {
            g: row.get(name, 0.0) + (row.get("same", 0.0) if g == gesture else 0.0)
            for g, name in enumerate(gestures)
        }
        total = sum(made.values())
        for g, n in made.items():
            assert expected[g] > 0, f"{gestures[g]} is no reaction to {gestures[gesture]}"
            assert abs(n / total - expected[g]) < 4 * (expected[g] * (1 - expected[g]) / total) ** 0.5 + 1e-9
    assert made_preferred["preference"] > 1.5 * made_preferred["response"]


def episodes(reading: Reading, count: int = 40, seed: int = 3) -> list[list[Step]]:
    env = QuizEnv(reading=reading, user_seed=seed)
    executor = Executor(env, TabularLearner(env.domain, TabularConfig(epsilon=0.5)), max_steps=200)
    rng = np.random.default_rng(seed)
    played: list[list[Step]] = []
    for n in range(count):
        steps: list[Step] = []
        executor.run_episode(rng, seed=seed if n == 0 else None, learn=False, observer=steps.append)
        played.append(steps)
    return played


def test_previous_pays_for_copying_the_gesture_seen_before() -> None:
    reply, previous = episodes(Reading()), episodes(Reading(imitation="previous"))
    domain = QuizEnv().domain
    none = domain.none_gesture
    paid = 0
    for reply_steps, previous_steps in zip(reply, previous, strict=True):
        # the same dialogues: only what earns the +1 differs
        assert [(s.state, s.verbal, s.nonverbal, s.info["recognised_act"]) for s in reply_steps] == [
            (s.state, s.verbal, s.nonverbal, s.info["recognised_act"]) for s in previous_steps
        ]
        seen = None
        for step in previous_steps:
            copied = step.nonverbal == seen and step.nonverbal != none
            assert step.info["reward_components"].imitation == (1.0 if copied else 0.0)
            paid += copied
            seen = domain.nonverbal_index(step.info["recognised_gesture"])
        for step in reply_steps:
            replied = step.info["recognised_gesture"] == domain.nonverbal[step.nonverbal].name
            assert step.info["reward_components"].imitation == (
                1.0 if replied and step.nonverbal != none else 0.0
            )
    assert paid > 20


def test_imitation_chances_are_what_the_simulator_does(quiz: Domain, quiz_sim: SimConfig) -> None:
    for reading in (Reading(), Reading(user_gesture="response")):
        simulator = QuizUserSimulator(quiz_sim, reading)
        user = simulator.new_user(np.random.default_rng(11))
        rng = np.random.default_rng(12)
        verbal = quiz.verbal_index("Salutation(Greeting)")
        chances = simulator.imitation_chances(user, verbal)
        for gesture in (user.preferred["Salutation(Greeting)"], quiz.nonverbal_index("HandShake"), 0):
            trials = 10_000
            hits = sum(
                simulator.respond(user, quiz.initial_state(), verbal, gesture, rng).recognised_gesture
                == gesture
                for _ in range(trials)
            )
            p = chances[gesture]
            assert abs(hits / trials - p) < 4 * (p * (1 - p) / trials) ** 0.5, (reading, gesture)


@pytest.mark.parametrize("imitation", ["reply", "previous"])
def test_the_oracle_takes_the_likeliest_allowed_gesture(imitation: str) -> None:
    env = QuizEnv(reading=Reading(imitation=imitation), user_seed=5)  # type: ignore[arg-type]
    oracle = OracleGestures(env)
    learner = TabularLearner(env.domain, TabularConfig(epsilon=0.3))
    executor = Executor(env, learner, max_steps=200, restriction=oracle)
    rng = np.random.default_rng(5)
    none, checked, rates = env.domain.none_gesture, 0, []
    for n in range(30):
        steps: list[Step] = []
        stats = executor.run_episode(rng, seed=5 if n == 0 else None, observer=steps.append)
        rates.append(stats.components["imitation"] / max(stats.steps, 1))
        seen = None
        for step in steps:
            allowed = step.subtask.allowed_actions(step.state)
            gestures = {step.subtask.nonverbal[nv] for v, nv in allowed.pairs if v == step.action[0]}
            if step.verbal < 0 or step.action[0] >= len(step.subtask.verbal):
                continue
            if imitation == "previous":
                expected = seen if seen in gestures and seen != none else None
                if expected is not None:
                    assert step.nonverbal == expected
                    checked += 1
            else:  # the user is fixed: its chances are what they were when the choice was made
                chances = env.imitation_chances(step.verbal)
                assert chances[step.nonverbal] == max(chances[g] for g in gestures)
                checked += 1
            seen = env.domain.nonverbal_index(step.info["recognised_gesture"])
    assert checked > 50
    # the oracle earns the +1 more often than the intuitive file does
    handcoded = load_experiment(CONFIGS / "experiments" / "quiz_handcoded.yaml")
    env2 = QuizEnv(reading=Reading(imitation=imitation), user_seed=5)  # type: ignore[arg-type]
    baseline = Executor(
        env2,
        TabularLearner(env2.domain, TabularConfig(epsilon=0.3)),
        max_steps=200,
        restriction=make_restriction(handcoded, env2.domain, env2),
    )
    rng = np.random.default_rng(5)
    others = []
    for n in range(30):
        stats = baseline.run_episode(rng, seed=5 if n == 0 else None)
        others.append(stats.components["imitation"] / max(stats.steps, 1))
    assert np.mean(rates) > np.mean(others)


def test_a_reading_is_read_and_checked(tmp_path: Path) -> None:
    base = CONFIGS / "experiments" / "quiz_joint_tabular.yaml"
    config = load_experiment(base, overrides=[("env.reading.imitation", "previous", "--set")])
    assert config.env.reading == Reading(imitation="previous")
    assert load_experiment(base).env.reading == Reading()
    with pytest.raises(ConfigError) as error:
        load_experiment(base, overrides=[("env.reading.preferences", "shared", "--set")])
    assert error.value.key == "env.reading.preferences" and "shared" in str(error.value)
    with pytest.raises(ConfigError) as error:
        load_experiment(base, overrides=[("env.reading.imitate", "reply", "--set")])
    assert "imitate" in str(error.value)


def test_the_named_readings_set_what_they_say() -> None:
    assert READINGS["default"].reading == Reading() and READINGS["default"].users == "fixed"
    default = READINGS["default"].overrides()
    changed = {
        name: {k for k, v in r.overrides().items() if default.get(k) != v} for name, r in READINGS.items()
    }
    assert changed == {
        "default": set(),
        "individual": {"env.reading.preferences"},
        "response": {"env.reading.user_gesture"},
        "previous": {"env.reading.imitation"},
        "per_episode": {"env.users"},
        "aware": {"env.users", "env.reading.imitation", "env.domain"},
    }


def test_a_study_reports_a_reading_without_the_machine_s_paths() -> None:
    for name, named in READINGS.items():
        shown = named.described()
        assert str(ROOT) not in repr(shown), name
        assert shown.keys() == named.overrides().keys(), name
        assert (ROOT / shown.get("env.domain", "configs")).exists(), name
    assert READINGS["aware"].described()["env.domain"] == "configs/domains/quiz_gesture_aware.yaml"


@pytest.mark.parametrize("reading", ["default", "response", "previous", "aware"])
def test_the_oracles_imitation_reward_is_what_its_chances_say(reading: str) -> None:
    """The oracle's imitation reward, by Monte Carlo over its own episodes, against `imitation_chances` at
    each of its choices: exactly, where the +1 is for copying the gesture seen before (`previous`, `aware`);
    within four standard errors where it is the user's reply (`default`, `response`)."""

    config = experiment(reading, "oracle")
    env = make_env(config, seed=3)
    assert isinstance(env, SimulatedEnv)
    learner = TabularLearner(env.domain, TabularConfig(epsilon=0.3))
    executor = make_executor(config, learner, env)
    rng = np.random.default_rng(3)
    none = env.domain.none_gesture
    expected = realised = spread = 0.0
    gestures = 0
    for n in range(60 if reading in ("default", "response") else 20):
        steps: list[Step] = []
        executor.run_episode(rng, seed=3 if n == 0 else None, observer=steps.append)
        seen = None
        for step in steps:
            paid = step.info["reward_components"].imitation
            if step.verbal >= 0:
                if config.env.reading.imitation == "previous":
                    chance = float(step.nonverbal == seen and step.nonverbal != none)
                    assert paid == chance
                else:
                    chance = env.imitation_chances(step.verbal)[step.nonverbal]
                expected, realised, spread = (
                    expected + chance,
                    realised + paid,
                    spread + chance * (1 - chance),
                )
                gestures += step.nonverbal != none
            seen = env.domain.nonverbal_index(step.info["recognised_gesture"])
    assert gestures > 100 and realised > 20  # the oracle gestured, and was paid
    assert abs(realised - expected) <= 4 * spread**0.5 + 1e-9, (realised, expected, spread)
