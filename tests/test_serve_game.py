"""A study's game driven one input at a time and rebuilt from its record at every request: the same game as
one played live by `hmarl play`'s loop, an online learner that learns each step once (equal to one that learnt
live), baselines' gestures, a record that is not the game's refused, and the server's live game (kept running
between requests) equal to the replays, rebuilt mid-game or not."""

from __future__ import annotations

import contextlib
from collections.abc import Sequence
from itertools import pairwise
from pathlib import Path

import numpy as np
import pytest

from hmarl.domain.baselines import gesture_file
from hmarl.envs.dialogue import DialogueEnv
from hmarl.executor import Executor
from hmarl.paths import CONFIGS, ROOT
from hmarl.play.io import PersonLeft
from hmarl.play.person import PersonUser
from hmarl.serve.game import Input, Live, Played, Robot

RUN = ROOT / "checkpoints" / "quiz_joint"
REPLIES = [
    "My name is Ana",
    "yes",
    "you ask me",
    "ok",
    "2",
    "I don't know",
    "blorp",
    "yes",
    "1",
    "ok",
    "I want to ask you",
    "What is the capital of Italy: Rome, Milan or Turin?",
    "correct",
    "ok",
    "stop",
    "yes",
    "bye",
]


def _robot(gestures: str | None = None) -> Robot:
    return Robot.load(RUN, gestures=gestures, mapping=None, file="study.yaml", key="conditions.x")


def _inputs(robot: Robot, count: int) -> list[Input]:
    names = robot.gestures
    return [
        Input(REPLIES[k % len(REPLIES)], names[(3 * k) % len(names)] if k % 4 else "") for k in range(count)
    ]


def _step_by_step(robot: Robot, seed: int, inputs: Sequence[Input], *, learn: bool = False) -> list[Played]:
    """Every request of a game: the record so far replayed, then the new input, as the server drives it."""
    played = [robot.play(seed, (), ())]
    for k in range(1, len(inputs) + 1):
        played.append(robot.play(seed, played[-1].decisions, inputs[:k], learn=learn))
        if played[-1].ended:
            break
    return played


class _Scripted:
    """A person who types the inputs in turn, and leaves after the last."""

    def __init__(self, inputs: Sequence[Input]) -> None:
        self.inputs, self.read = inputs, 0

    def speech(self, prompt: str) -> str:
        if self.read >= len(self.inputs):
            raise PersonLeft
        self.read += 1
        return self.inputs[self.read - 1].text

    def gesture(self, prompt: str) -> str:
        return self.inputs[self.read - 1].gesture


class _Quiet:
    def say(self, text: str) -> None: ...
    def gesture(self, name: str, description: str) -> None: ...
    def note(self, text: str) -> None: ...


def _live(robot: Robot, seed: int, inputs: Sequence[Input], *, learn: bool) -> list[tuple[str, str, float]]:
    """The game as `hmarl play` runs it: one live loop over the executor, learning from every step if
    `learn`."""
    env = DialogueEnv(
        PersonUser(robot.sim, _Quiet(), _Scripted(inputs)), imitation=robot.config.env.reading.imitation
    )
    executor = Executor(
        env, robot.learner, max_steps=robot.config.env.max_steps, restriction=robot.restriction
    )
    steps: list[tuple[str, str, float]] = []

    def seen(step: object) -> None:
        steps.append((robot.domain.verbal[step.verbal].name, robot.gestures[step.nonverbal], step.reward))  # type: ignore[attr-defined]

    with contextlib.suppress(PersonLeft):
        executor.run_episode(np.random.default_rng(0), explore=False, learn=learn, seed=seed, observer=seen)
    return steps


@pytest.mark.parametrize("seed", [3, 11])
def test_a_game_rebuilt_at_every_input_is_the_game_played_live(seed: int) -> None:
    robot = _robot()
    inputs = _inputs(robot, 60)
    played = _step_by_step(robot, seed, inputs)
    final = played[-1]
    assert final.ended == "finished" and final.consumed < 60  # the dialogue ended before the inputs did
    live = _live(robot, seed, inputs[: final.consumed], learn=False)
    assert [(o.robot_act, o.gesture, o.reward) for o in final.outcomes] == live
    for earlier, later in pairwise(played):  # each request extends the one before
        assert later.decisions[: len(earlier.decisions)] == earlier.decisions
        assert later.outcomes[: len(earlier.outcomes)] == earlier.outcomes
    again = robot.play(seed, (), inputs[: final.consumed])  # no decision forced: the same, a greedy learner's
    assert again.outcomes == final.outcomes and again.decisions == final.decisions
    first = played[0].shown
    assert first.said and first.said.startswith("Hi") and first.gesture in robot.gestures and not first.notes
    assert any(
        n.startswith("not understood") for p in played for n in p.shown.notes
    )  # "blorp" is asked again
    assert final.reward == pytest.approx(sum(r for _, _, r in live))


def test_an_online_learner_learns_each_step_once_as_it_would_live() -> None:
    """The online condition: driven request by request (learning from the step each new input completes), the
    learner ends equal to one that played the same inputs in one live loop, learning from every step."""
    online, reference = _robot(), _robot()
    inputs = _inputs(online, 60)
    played = _step_by_step(online, 5, inputs, learn=True)
    live = _live(reference, 5, inputs[: played[-1].consumed], learn=True)
    assert [(o.robot_act, o.gesture, o.reward) for o in played[-1].outcomes] == live
    assert online.learner.state_dict() == reference.learner.state_dict()
    untouched = _robot()
    assert untouched.learner.state_dict() != online.learner.state_dict()  # it did learn


@pytest.mark.parametrize(
    ("gestures", "learn", "seed", "untrained"),
    [
        (None, False, 3, False),
        ("verbal_only", False, 8, False),
        ("handcoded", False, 2, False),
        (None, True, 5, False),
        (None, True, 6, True),
        pytest.param(None, False, 4, True, marks=pytest.mark.slow),  # an untrained robot's long game
    ],
)
def test_a_live_game_is_its_replay_at_every_input(
    gestures: str | None, learn: bool, seed: int, untrained: bool
) -> None:
    """The server's live game, given one input at a time, equals the game replayed from its record at every
    request: decisions, page, outcomes, end, and (learning online) the learner after each step. Rebuilt from
    its record mid-game, it goes on the same. `untrained`: a learner with empty tables, whose every choice is
    a tie broken by the generator, which each input's decisions draw afresh in both."""
    live_robot, replay_robot = _robot(gestures), _robot(gestures)
    if untrained:
        for robot in (live_robot, replay_robot):
            robot.learner.tables = [{} for _ in robot.domain.subtasks]  # type: ignore[attr-defined]
    inputs = _inputs(live_robot, 400)
    replayed = replay_robot.play(seed, (), ())
    live = Live(live_robot, seed, (), ())
    assert live.played == replayed
    k = 0
    while replayed.ended is None:
        if k == 9:  # as after a restart: the game rebuilt from what the store holds, the old one closed
            live.close()
            live = Live(live_robot, seed, live.played.decisions, inputs[:k])
        k += 1
        replayed = replay_robot.play(seed, replayed.decisions, inputs[:k], learn=learn)
        assert live.send(inputs[k - 1], learn=learn) == replayed, k
        assert live_robot.learner.state_dict() == replay_robot.learner.state_dict(), k
    assert replayed.ended is not None and k < len(inputs)
    with pytest.raises(ValueError, match="over"):
        live.send(inputs[0])
    if learn:
        assert live_robot.learner.state_dict() != _robot().learner.state_dict()  # it did learn


def test_baselines_keep_the_verbal_policy_and_replace_the_gestures() -> None:
    learnt, verbal, coded = _robot(), _robot("verbal_only"), _robot("handcoded")
    inputs = _inputs(learnt, 40)
    none = learnt.domain.nonverbal[learnt.domain.none_gesture].name
    assert {o.gesture for o in _step_by_step(verbal, 2, inputs)[-1].outcomes} == {none}
    mapping = gesture_file(coded.domain, CONFIGS / "baselines" / "quiz_handcoded_gestures.yaml")
    outcomes = _step_by_step(coded, 2, inputs)[-1].outcomes
    acts = {a.name: i for i, a in enumerate(coded.domain.verbal)}
    assert all(o.gesture == coded.gestures[mapping[acts[o.robot_act]]] for o in outcomes)
    assert {o.gesture for o in _step_by_step(learnt, 2, inputs)[-1].outcomes} != {none}


def test_a_record_that_is_not_the_games_is_refused() -> None:
    robot = _robot()
    inputs = _inputs(robot, 60)
    final = _step_by_step(robot, 3, inputs)[-1]
    with pytest.raises(ValueError, match="not this game's"):
        robot.play(3, final.decisions, inputs)  # more inputs than the game reads
    wrong = [(99, 99), *final.decisions[1:]]
    with pytest.raises(ValueError, match="not allowed"):
        robot.play(3, wrong, inputs[:5])


def test_a_run_a_person_cannot_play_is_named_by_the_study_files_key(tmp_path: Path) -> None:
    from hmarl.errors import ConfigError

    with pytest.raises(ConfigError) as raised:
        Robot.load(tmp_path, gestures=None, mapping=None, file="study.yaml", key="conditions.x.run")
    assert (raised.value.file, raised.value.key) == ("study.yaml", "conditions.x.run")
