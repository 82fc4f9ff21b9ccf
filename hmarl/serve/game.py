"""A game of the study, driven one request at a time and rebuilt from what is stored.

A live dialogue is a loop blocked on the person's next reply, which a restarted server cannot continue. Here a
game is a function of what the store holds: its seed, the robot's decisions (every choice of the hierarchy's
learners, in the order made) and the person's inputs (each line typed, with the gesture picked). `play`
replays them through the executor, the dialogue environment and the person in the simulator's place that
`hmarl play` uses (`hmarl.play.person.PersonUser`), the decisions forced, so that a learner that has changed
since (the online one) replays what it did; it stops where the next input is needed. What the page shows then
is what the robot said, did and noted since the last input. Given a new input, the game goes on past where it
stopped: the new decisions are the learner's own and, with `learn` (the online condition), the learner learns
from the SMDP transitions that the new input completed, before its next choice, as in training.

Replaying costs in proportion to the game's length, so the server keeps a game being played as a `Live` one:
its rollout runs on in a thread of its own, parked where it needs the next input, and a reply plays only the
step it completes. A live game is the replay of its inputs, decision for decision and page for page (tested):
each input's new decisions are chosen with a generator as fresh as a replay's would be. It is rebuilt by one
replay when it is not in memory (after a restart, or when it was set aside).

A `Robot` is a condition's policy: a run's learner under the run's own gestures, or under a baseline's
(verbal-only, hand-coded), loaded once.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hmarl.domain.baselines import GestureRestriction, Restriction
from hmarl.domain.conditions import State
from hmarl.domain.spec import AllowedActions, Domain, JointAction, Subtask
from hmarl.envs.dialogue import DialogueEnv
from hmarl.errors import ConfigError
from hmarl.executor import Executor
from hmarl.executor.contract import Learner, learn_from
from hmarl.play.person import PersonUser
from hmarl.runs.config import ExperimentConfig
from hmarl.runs.evaluation import load_run
from hmarl.runs.restrictions import gesture_restriction
from hmarl.seeding import fixed
from hmarl.sim.config import SimConfig, load_sim_config


@dataclass(frozen=True)
class Input:
    """One line the person sent: what they typed, and the gesture they picked (a gesture's name, `""` for
    none)."""

    text: str
    gesture: str


@dataclass(frozen=True)
class Shown:
    """What the page shows while it waits for the person: the robot's words and gesture (None: it said or made
    none since the last input) and the system's notes (what it understood, the reward, a hint)."""

    said: str | None = None
    gesture: str | None = None
    notes: tuple[str, ...] = ()
    expects: tuple[str, ...] = ()
    """The user acts the robot's line expects in reply (its own, the person's initiatives aside)."""


@dataclass(frozen=True)
class Outcome:
    """A primitive step of the game: the exchange the person's input completed."""

    turn: int
    input: int
    """The index of the input that completed it (earlier inputs of the same turn were not understood)."""
    robot_act: str
    gesture: str
    understood: str
    confidence: float
    reward: float
    components: dict[str, float]


@dataclass(frozen=True)
class Played:
    decisions: tuple[JointAction, ...]
    """Every decision so far, the forced ones and the new."""
    shown: Shown
    outcomes: tuple[Outcome, ...]
    consumed: int
    """Inputs the game has read."""
    ended: str | None
    """None while it waits for an input; `finished` at the dialogue's end, `cut` at the step cap."""

    @property
    def reward(self) -> float:
        return sum(o.reward for o in self.outcomes)

    @property
    def imitations(self) -> int:
        return sum(1 for o in self.outcomes if o.components.get("imitation", 0.0) > 0.0)


@dataclass
class Robot:
    """A condition's policy, loaded once: the run's learner with its gestures (or a baseline's), its domain
    and its simulator file (for the question bank and what each act expects)."""

    config: ExperimentConfig
    learner: Learner
    domain: Domain
    sim: SimConfig
    restriction: Restriction | None
    gestures: tuple[str, ...] = field(init=False)

    def __post_init__(self) -> None:
        self.gestures = tuple(g.name for g in self.domain.nonverbal)

    @classmethod
    def load(cls, run: Path, *, gestures: str | None, mapping: Path | None, file: str, key: str) -> Robot:
        """The policy of `run` (a run directory or checkpoint), with `gestures` a baseline's (None: its own);
        a run that cannot be played with a person is named by `file` and `key`, the study file's."""
        try:
            trained = load_run(run)
        except ConfigError as error:
            raise ConfigError(
                file, key, f"{run}: {error.every()[0].key}: {error.every()[0].message}"
            ) from None
        config, learner, domain = trained.config, trained.learner, trained.domain
        if domain.environment is not None or config.env.sim is None:
            raise ConfigError(
                file, key, f"{run}: {domain.name!r} is not a dialogue domain: a person cannot play it"
            )
        sim = load_sim_config(config.env.sim, domain=domain, settings=config.env.sim_settings, given=str(run))
        nonverbal = gestures or config.agent.nonverbal
        source = mapping or config.agent.handcoded or _shipped_mapping(domain)
        if nonverbal == "handcoded" and source is None:
            raise ConfigError(
                file, key, f"gestures: handcoded needs a mapping: {run} has none, give handcoded: FILE"
            )
        try:  # a person in the world: the oracle and the population-fixed gestures have none to ask
            restriction = gesture_restriction(nonverbal, domain, handcoded_file=source, world=None, file=file)
        except ConfigError as error:
            raise ConfigError(file, key, f"{run}: {error.message}") from None
        if gestures is not None:
            assert isinstance(restriction, GestureRestriction)
            restriction = _Replaced(restriction)
        return cls(config, learner, domain, sim, restriction)

    def play(
        self,
        seed: int,
        decisions: Sequence[JointAction],
        inputs: Sequence[Input],
        *,
        learn: bool = False,
        rng: np.random.Generator | None = None,
    ) -> Played:
        """The game of `seed` replayed with `decisions` forced and `inputs` read, then, with every decision
        used, going on with the learner's own (see the module docstring); with `learn`, learning from the step
        that the last input completed (give `learn` only when that input is new: its step is learnt once).
        `rng`: the exploration generator of an online learner (it plays greedily, as `hmarl play --learn`
        does, so the generator is only passed along)."""
        game = _Game(self, decisions, inputs, rng, _waiting)
        learns = len(inputs) if learn else None  # the step the new input completes
        game.run(seed, lambda read: read == learns)
        return game.played(len(inputs))


class _Game:
    """A game's rollout, as `Robot.play` and `Live` run it: `person` reads `inputs` in turn, then calls `wait`
    (which raises `_Waiting` in a replay, and parks a live game's thread until it has the next input)."""

    def __init__(
        self,
        robot: Robot,
        decisions: Sequence[JointAction],
        inputs: Sequence[Input],
        rng: np.random.Generator | None,
        wait: Callable[[], None],
    ) -> None:
        self.robot = robot
        self.person = _Replayed(list(inputs), wait)
        self.shown = _Shown(self.person)
        self.user = PersonUser(robot.sim, self.shown, self.person)
        self.policy = _Forced(robot.learner, decisions, fixed("ties") if rng is None else rng)
        self.outcomes: list[Outcome] = []
        self.ended: str | None = None

    def run(self, seed: int, learns: Callable[[int], bool]) -> None:
        """Play until the game ends or `wait` raises `_Waiting`; learn from the steps completed by the inputs
        for whose count read `learns` says so."""
        robot, person, user = self.robot, self.person, self.user
        env = DialogueEnv(user, imitation=robot.config.env.reading.imitation)
        executor = Executor(
            env, self.policy, max_steps=robot.config.env.max_steps, restriction=robot.restriction
        )
        last = None
        try:
            for step in executor.rollout(self.policy.rng, explore=False, seed=seed):
                exchange = user.last
                assert exchange is not None
                parts = step.info["reward_components"]._asdict()
                self.outcomes.append(
                    Outcome(
                        step.number, person.read - 1, robot.domain.verbal[step.verbal].name,
                        robot.gestures[step.nonverbal], exchange.understood.act,
                        exchange.understood.confidence,
                        step.reward, parts,
                    )
                )  # fmt: skip
                if learns(person.read):
                    learn_from(robot.learner, step.transitions)
                self.shown.note(_reward_note(step.reward, parts))
                last = step
            assert last is not None
            self.ended = "cut" if last.truncated and not last.terminated else "finished"
        except _Waiting:
            pass

    def played(self, inputs: int) -> Played:
        """Where the game is, having been given `inputs` inputs (all of which it must have read)."""
        person = self.person
        if person.read < inputs:
            raise ValueError(f"the game read {person.read} of {inputs} inputs: they are not this game's")
        return Played(
            tuple(self.policy.made),
            self.shown.since(person.read),
            tuple(self.outcomes),
            person.read,
            self.ended,
        )


PATIENCE = 60.0
"""Seconds a request waits for a live game's step before it gives up on it (a step takes milliseconds)."""


class Live:
    """A game kept being played between requests (see the module docstring): built as `Robot.play(seed,
    decisions, inputs, rng=rng)` would replay it, its rollout then parked in a thread of its own. `played` is
    where it is; `send` gives it the next input; `close` ends its thread (a game that ended has none)."""

    def __init__(
        self,
        robot: Robot,
        seed: int,
        decisions: Sequence[JointAction],
        inputs: Sequence[Input],
        *,
        rng: np.random.Generator | None = None,
    ) -> None:
        self._inbox: queue.SimpleQueue[Input | None] = queue.SimpleQueue()
        self._outbox: queue.SimpleQueue[tuple[str, Any]] = queue.SimpleQueue()
        self._game = _Game(robot, decisions, inputs, rng, self._park)
        self._learn = False
        self._thread = threading.Thread(target=self._run, args=(seed,), name=f"game {seed}", daemon=True)
        self._thread.start()
        self.played = self._reply()

    def send(self, new: Input, *, learn: bool = False, rng: np.random.Generator | None = None) -> Played:
        """`Robot.play` of every input so far and `new`: the game after it. With `learn`, the learner learns
        from the step `new` completes. `rng`: as `Robot.play`'s, for the decisions after `new`."""
        if self.played.ended is not None or not self._thread.is_alive():
            raise ValueError("the game is over: it takes no input")
        self._learn = learn
        self._game.policy.rng = fixed("ties") if rng is None else rng
        self._inbox.put(new)
        self.played = self._reply()
        return self.played

    def close(self) -> None:
        if self._thread.is_alive():
            self._inbox.put(None)

    def _run(self, seed: int) -> None:
        try:
            # every step before the first park is a replayed input's, done while _learn is still False
            self._game.run(seed, lambda read: self._learn)
            self._outbox.put(("played", self._game.played(self._game.person.read)))
        except _Closed:
            pass
        except BaseException as error:  # handed to the request, which raises it
            self._outbox.put(("error", error))

    def _park(self) -> None:
        """The person's next input: tell the request where the game is, then wait for the next one's."""
        self._outbox.put(("played", self._game.played(self._game.person.read)))
        new = self._inbox.get()
        if new is None:
            raise _Closed
        self._game.person.inputs.append(new)

    def _reply(self) -> Played:
        try:
            kind, value = self._outbox.get(timeout=PATIENCE)
        except queue.Empty:
            self.close()
            raise TimeoutError(f"the game's step took over {PATIENCE:g} s") from None
        if kind == "error":
            raise value
        played: Played = value
        return played


@dataclass(frozen=True)
class _Replaced:
    """A baseline's gestures made in place of a learner's own. The learner chooses its joint action among all
    that the constraints allow, so that the verbal act is the one its policy chooses; the executor then makes,
    with that act, the baseline's gesture (its mapping's where the constraints allow it, else none, else the
    first allowed: the baselines' rule). Restricting the learner to the baseline's pairs instead would ask a
    joint learner for values of pairs it never tried, which are not its verbal policy."""

    baseline: GestureRestriction

    @property
    def name(self) -> str:
        return f"{self.baseline.name} in place of the learner's"

    def restrict_actions(self, subtask: Subtask, allowed: AllowedActions) -> AllowedActions:
        return allowed

    def perform(self, subtask: Subtask, verbal_slot: int, state: State) -> int:
        allowed = tuple(pair for pair in subtask.allowed_actions(state).pairs if pair[0] == verbal_slot)
        return int(subtask.nonverbal[self.baseline.restrict(subtask, allowed)[0][1]])


def _shipped_mapping(domain: Domain) -> Path | None:
    from hmarl.paths import CONFIGS

    path = CONFIGS / "baselines" / f"{domain.name}_handcoded_gestures.yaml"
    return path if path.is_file() else None


def _reward_note(reward: float, parts: dict[str, float]) -> str:
    paid = ", ".join(f"{name} {value:+g}" for name, value in parts.items() if value)
    return f"reward {reward:+g}" + (f" ({paid})" if paid else "")


class _Waiting(Exception):
    """The game needs the person's next input."""


class _Closed(Exception):
    """A live game is closed while it waits: its thread ends."""


def _waiting() -> None:
    raise _Waiting


class _Replayed:
    """The person, as the inputs given: each line in turn, then `wait()` (which raises `_Waiting`, or appends
    the next input)."""

    def __init__(self, inputs: list[Input], wait: Callable[[], None]) -> None:
        self.inputs, self.wait = inputs, wait
        self.read = 0

    def speech(self, prompt: str) -> str:
        if self.read >= len(self.inputs):
            self.wait()
        self.read += 1
        return self.inputs[self.read - 1].text

    def gesture(self, prompt: str) -> str:
        return self.inputs[self.read - 1].gesture


class _Shown:
    """The robot as the page shows it: what it said, made and noted, each after how many inputs."""

    def __init__(self, person: _Replayed) -> None:
        self.person = person
        self.events: list[tuple[str, str]] = []
        self.at: list[int] = []

    def say(self, text: str) -> None:
        self._add("say", text)

    def gesture(self, name: str, description: str) -> None:
        self._add("gesture", name)

    def note(self, text: str) -> None:
        self._add("note", text)

    def expect(self, acts: tuple[str, ...]) -> None:
        self._add("expect", "|".join(acts))

    def _add(self, kind: str, text: str) -> None:
        self.events.append((kind, text))
        self.at.append(self.person.read)

    def since(self, read: int) -> Shown:
        """What happened after the `read`-th input (the page's view while it waits for the next)."""
        said = gesture = None
        notes = []
        expects: tuple[str, ...] = ()
        for (kind, text), at in zip(self.events, self.at, strict=True):
            if at < read:
                continue
            if kind == "say":
                said = text
            elif kind == "gesture":
                gesture = text
            elif kind == "expect":
                expects = tuple(text.split("|")) if text else ()
            else:
                notes.append(text)
        return Shown(said, gesture, tuple(notes), expects)


class _Forced:
    """A learner whose first decisions are given (checked against what is allowed), and whose later ones are
    its own, chosen with `rng` (not the executor's); `made` is every decision in order. Anything else is the
    learner's."""

    def __init__(self, learner: Learner, decisions: Sequence[JointAction], rng: np.random.Generator) -> None:
        self.learner = learner
        self.forced = list(decisions)
        self.made: list[JointAction] = []
        self.rng = rng
        """The generator of its own decisions (a live game gives each input's a fresh one, as a replay has).
        """

    def __getattr__(self, name: str) -> Any:
        return getattr(self.learner, name)

    def act(
        self,
        subtask: Subtask,
        state: State,
        allowed: AllowedActions,
        rng: np.random.Generator,
        *,
        explore: bool,
    ) -> JointAction:
        index = len(self.made)
        if index < len(self.forced):
            action = tuple(self.forced[index])
            if action not in allowed.pairs:
                raise ValueError(
                    f"decision {index} {action} is not allowed in {subtask.label}: not this game's"
                )
        else:
            action = self.learner.act(subtask, state, allowed, self.rng, explore=explore)
        self.made.append(action)
        return action
