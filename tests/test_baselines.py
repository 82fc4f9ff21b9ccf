"""The paper's baselines: the same learner with the non-verbal slot fixed."""

from __future__ import annotations

import itertools
from collections.abc import Iterator, Sequence
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from hmarl.domain.analysis import analyse, full_state
from hmarl.domain.baselines import GestureRestriction, gesture_file, handcoded, verbal_only
from hmarl.domain.spec import Domain, JointAction, Subtask
from hmarl.envs.dialogue import DialogueEnv
from hmarl.envs.quiz import QuizEnv
from hmarl.errors import ConfigError, DomainError
from hmarl.executor import Executor
from hmarl.executor.turns import RandomPolicy
from hmarl.paths import CONFIGS
from hmarl.runs import restrictions
from hmarl.runs.config import load_experiment
from hmarl.runs.factory import make_env, world_restriction
from hmarl.runs.restrictions import best_copy_mapping, expected_copies, population_gestures
from hmarl.sim.config import SimConfig
from hmarl.sim.quiz import QuizUserSimulator
from hmarl.sim.readings import Reading

MAPPING = CONFIGS / "baselines" / "quiz_handcoded_gestures.yaml"


def every_allowed_set(quiz: Domain) -> Iterator[tuple[Subtask, tuple[JointAction, ...]]]:
    """Every reachable subtask state's allowed joint actions."""
    stats = analyse(quiz)
    for subtask in quiz.subtasks:
        for projected in stats.states[subtask.name]:
            yield subtask, subtask.allowed(full_state(quiz, subtask.variables, projected))


def test_verbal_only_never_gestures_in_the_quiz(quiz: Domain) -> None:
    restriction = verbal_only(quiz)
    for subtask, allowed in every_allowed_set(quiz):
        restricted = restriction.restrict(subtask, allowed)
        assert {v for v, _ in restricted} == {v for v, _ in allowed}
        assert all(subtask.nonverbal[n] == quiz.none_gesture for _, n in restricted)


def test_handcoded_gestures_are_allowed_wherever_their_verbal_action_is(quiz: Domain) -> None:
    restriction = handcoded(quiz, MAPPING)
    assert quiz.nonverbal[restriction.gestures[quiz.verbal_index("Salutation(Greeting)")]].name == "Hello"
    assert quiz.nonverbal[restriction.gestures[quiz.verbal_index("Feedback(CorrectAnswer)")]].name == "NodYes"
    for subtask, allowed in every_allowed_set(quiz):
        restricted = restriction.restrict(subtask, allowed)
        assert {v for v, _ in restricted} == {v for v, _ in allowed}
        for verbal_slot, nonverbal_slot in restricted:
            if verbal_slot < len(subtask.verbal):
                wanted = restriction.gestures[subtask.verbal[verbal_slot]]
                assert subtask.nonverbal[nonverbal_slot] == wanted, quiz.verbal[
                    subtask.verbal[verbal_slot]
                ].name


def test_a_mapping_that_misses_a_verbal_action_is_refused(tmp_path: Path, quiz: Domain) -> None:
    text = MAPPING.read_text().replace("  Classify(Answer): Thinking\n", "")
    path = tmp_path / "mapping.yaml"
    path.write_text(text)
    with pytest.raises(DomainError) as caught:
        handcoded(quiz, path)
    assert caught.value.key == "gestures.Classify(Answer)"


def test_a_mapping_to_an_unknown_gesture_is_refused(tmp_path: Path, quiz: Domain) -> None:
    path = tmp_path / "mapping.yaml"
    path.write_text(MAPPING.read_text().replace("Classify(Answer): Thinking", "Classify(Answer): Juggling"))
    with pytest.raises(DomainError, match="'Juggling'"):
        handcoded(quiz, path)


@pytest.mark.parametrize(
    ("text", "key", "naming"),
    [
        ("- a list\n", "<document>", "expected a mapping"),
        ("gestures: [Hello]\n", "gestures", "expected a mapping"),
        ("gestures: {}\ncomment: none\n", "comment", "unknown key"),
    ],
)
def test_a_mapping_file_of_the_wrong_shape_is_refused(
    tmp_path: Path, quiz: Domain, text: str, key: str, naming: str
) -> None:
    path = tmp_path / "mapping.yaml"
    path.write_text(text)
    with pytest.raises(DomainError) as caught:
        handcoded(quiz, path)
    assert (caught.value.file, caught.value.key) == (str(path), key) and naming in caught.value.message


def test_a_mapping_with_an_unknown_verbal_action_is_refused(tmp_path: Path, quiz: Domain) -> None:
    path = tmp_path / "mapping.yaml"
    path.write_text(MAPPING.read_text() + "  Juggle(Balls): Hello\n")
    with pytest.raises(DomainError) as caught:
        handcoded(quiz, path)
    assert caught.value.key == "gestures.Juggle(Balls)" and "unknown verbal action" in caught.value.message


def _chances(env: Any, users: int, seed: int) -> np.ndarray:
    """Each verbal act's and gesture's chance of the +1, averaged over users of a stream of its own."""
    rng = np.random.default_rng(seed)
    total = np.zeros((len(env.domain.verbal), len(env.domain.nonverbal)))
    for _ in range(users):
        user = env.simulator.new_user(rng)
        for verbal in range(len(env.domain.verbal)):
            total[verbal] += env.simulator.imitation_chances(user, verbal)
    return total / users


@pytest.mark.parametrize("preferences", ["conventional", "individual"])
def test_population_gestures_are_the_best_fixed_gesture_over_the_users(preferences: str) -> None:
    """The fair baseline's gesture per verbal act is, on users it never saw, within sampling noise of the best
    one fixed gesture; with users who share the file's convention it is the file."""
    env = QuizEnv(reading=Reading(preferences=preferences))  # type: ignore[arg-type]
    chosen = population_gestures(env.simulator)
    assert chosen == population_gestures(env.simulator), "a fixed stream: the same gestures every time"
    fresh = _chances(env, 1000, seed=7)
    none = env.domain.none_gesture
    for verbal, (gesture, allowed) in enumerate(zip(chosen, env.domain.gestures_with, strict=True)):
        assert gesture in allowed and gesture != none
        best = max(fresh[verbal, g] for g in allowed if g != none)
        assert fresh[verbal, gesture] >= best - 0.03, env.domain.verbal[verbal].name
    file = gesture_file(env.domain, CONFIGS / "baselines" / "quiz_handcoded_gestures.yaml")
    agree = sum(a == b for a, b in zip(chosen, file, strict=True))
    if preferences == "conventional":
        assert agree == len(file)
    else:
        assert agree < len(file) // 2  # the users' own preferences are not the file's


def _copying(**overrides: Any) -> Any:
    settings = {"agent.nonverbal": "population", "env.reading.imitation": "previous", **overrides}
    return load_experiment(
        CONFIGS / "experiments" / "quiz_handcoded.yaml",
        overrides=[(key, value, "test") for key, value in settings.items()],
    )


@pytest.mark.parametrize("user_gesture", ["preference", "response"])
def test_the_reply_table_is_what_the_simulator_does(
    quiz: Domain, quiz_sim: SimConfig, user_gesture: str
) -> None:
    """Every recognised reply gesture's chance, by Monte Carlo over `respond`; its diagonal is
    `imitation_table`, the reply readings' chance of the +1."""
    simulator = QuizUserSimulator(quiz_sim, Reading(user_gesture=user_gesture))  # type: ignore[arg-type]
    user = simulator.new_user(np.random.default_rng(11))
    table = simulator.reply_table(user)
    assert np.array_equal(np.einsum("vgg->vg", table), simulator.imitation_table(user))
    assert np.allclose(table.sum(axis=2), 1.0)
    rng, trials = np.random.default_rng(12), 20_000
    verbal = quiz.verbal_index("Salutation(Greeting)")
    gesture = quiz.nonverbal_index("HandShake")
    seen = np.bincount(
        [
            simulator.respond(user, quiz.initial_state(), verbal, gesture, rng).recognised_gesture
            for _ in range(trials)
        ],
        minlength=len(quiz.nonverbal),
    )
    p = table[verbal, gesture]
    assert np.all(np.abs(seen / trials - p) <= 4 * np.sqrt(p * (1 - p) / trials) + 1e-9)


def test_expected_copies_are_the_copies_the_world_pays() -> None:
    """Over dialogues a random policy plays with a mapping, the +1s for a copy that the world pays, against
    the `expected_copies` of the acts it played, with one fixed user's reply table."""
    env = QuizEnv(reading=Reading(imitation="previous"), user_seed=3)
    domain = env.domain
    mapping = gesture_file(domain, MAPPING)
    executor = Executor(
        env, RandomPolicy(), restriction=GestureRestriction("m", mapping, domain.none_gesture)
    )
    rng = np.random.default_rng(4)
    pairs, paid = np.zeros((len(domain.verbal), len(domain.verbal))), 0.0
    played: list[int] = []
    for episode in range(300):
        played.clear()
        stats = executor.run_episode(
            rng, learn=False, seed=4 if episode == 0 else None, observer=lambda s: played.append(s.verbal)
        )
        np.add.at(pairs, (played[:-1], played[1:]), 1.0)
        paid += stats.components["imitation"]
    assert env.user is not None
    replies = env.simulator.reply_table(env.user)
    expected = expected_copies(replies, pairs, mapping, domain.none_gesture)
    after = replies[np.arange(len(mapping)), np.asarray(mapping)][:, np.asarray(mapping)]
    spread = float(np.sqrt((pairs * after * (1 - after)).sum()))
    assert expected > 100 and abs(paid - expected) <= 4 * spread


def _copies_written_out(replies: np.ndarray, pairs: np.ndarray, m: Sequence[int], *, none: int) -> float:
    """`expected_copies` as a sum over the pairs of acts, one term at a time."""
    acts = range(len(m))
    return float(sum(pairs[u, v] * replies[u, m[u], m[v]] * (m[v] != none) for u in acts for v in acts))


def test_the_copy_search_climbs_to_a_mapping_no_one_change_betters() -> None:
    """On small random problems, against every mapping: coordinate ascent never loses what it starts from and
    ends where no single act's gesture earns more; `expected_copies` is its sum written out."""
    rng = np.random.default_rng(0)
    global_best = 0
    for _ in range(30):
        acts, gestures, none = 4, 3, 0
        replies = rng.dirichlet(np.ones(gestures), size=(acts, gestures))
        pairs = rng.integers(0, 5, size=(acts, acts)).astype(float)
        allowed = [sorted({0, *rng.choice(gestures, size=2, replace=False).tolist()}) for _ in range(acts)]
        start = tuple(int(a[-1]) for a in allowed)

        value = partial(_copies_written_out, replies, pairs, none=none)

        found = best_copy_mapping(replies, pairs, start, allowed, none)
        assert expected_copies(replies, pairs, found, none) == pytest.approx(value(found), abs=1e-12)
        assert value(found) >= value(start) - 1e-12
        for act in range(acts):
            for other in allowed[act]:
                changed = [*found[:act], other, *found[act + 1 :]]
                assert value(changed) <= value(found) + 1e-12
        every = [value(m) for m in itertools.product(*allowed)]
        global_best += value(found) >= max(every) - 1e-12
    assert global_best >= 20  # mostly the best of all; a local best where not


def test_population_gestures_for_a_copy_are_searched(monkeypatch: pytest.MonkeyPatch) -> None:
    """Under a copy reward the population-fixed gestures are searched from the file's: the same every time,
    each allowed with its act, earning more copies than the file in the dialogues searched."""
    monkeypatch.setattr(restrictions, "COPY_SEARCH_EPISODES", 300)
    monkeypatch.setattr(restrictions, "COPY_SEARCH_DIALOGUES", 100)
    config = _copying()
    restriction = make_env_and_restriction(config)
    assert restriction.name == "population"
    assert restriction == make_env_and_restriction(config)
    env = make_env(config, seed=0)
    assert isinstance(env, DialogueEnv)
    domain, simulator = env.domain, env.simulator
    file = gesture_file(domain, MAPPING)
    assert restriction.gestures != file
    assert all(g in allowed for g, allowed in zip(restriction.gestures, domain.gestures_with, strict=True))
    pairs = restrictions.dialogue_pairs(simulator, file, episodes=300, dialogues=100)
    assert np.array_equal(pairs, restrictions.dialogue_pairs(simulator, file, episodes=300, dialogues=100))
    users = [simulator.new_user(np.random.default_rng(n)) for n in range(50)]
    replies = np.mean([simulator.reply_table(user) for user in users], axis=0)
    none = domain.none_gesture
    searched = expected_copies(replies, pairs, restriction.gestures, none)
    assert searched > expected_copies(replies, pairs, file, none)


def test_population_gestures_for_a_copy_need_the_file_they_start_from() -> None:
    with pytest.raises(ConfigError, match=r"agent\.handcoded"):
        make_env_and_restriction(_copying(**{"agent.handcoded": None}))


def make_env_and_restriction(config: Any) -> Any:
    return world_restriction(config, make_env(config, seed=0))
