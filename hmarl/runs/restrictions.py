"""The gesture restriction an experiment's `agent.nonverbal` names, built from what it needs: the domain for
the paper's baselines (verbal-only, hand-coded: `hmarl.domain.baselines`), the simulated users for the two
that ask a user what it would do.

- oracle, a reading's myopic imitation oracle (`hmarl study`): with each verbal action, the allowed gesture
  most likely to earn the +1 for imitating at that moment, as an oracle that knows the simulated user, the
  simulator and the reading would choose (`DialogueEnv.imitation_chances`): the user's own preference where it
  is allowed and likely, under the `previous` reading a copy of the gesture just seen. The verbal act is
  learnt as by the verbal-only learner (whose table does not hold gestures), the gesture is the oracle's
  (`perform`). It is myopic (it does not plan which gesture the user will make next), so it bounds what
  gestures can earn per exchange, not what a policy could ever earn.
- population, a fair baseline that does not adapt: with each verbal action one gesture, the same for every
  user, chosen for the simulator's whole population of users. Where the +1 is for the user's reply, the one
  most likely to earn it (`population_gestures`). Where it is for a copy of the user's previous gesture, that
  chance depends on the act before, so the mapping is searched (`copy_gestures`): greedily, act by act, for
  the most copies expected in the dialogues a hand-coded learner plays, simulated on a stream of their own. It
  knows the convention users share, as the hand-coded file claims to, and nothing of the user in front of it,
  so a learner's gain over it is what adapting to a user is worth.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from hmarl.domain.baselines import GestureRestriction, Restriction, gesture_file, handcoded, verbal_only
from hmarl.domain.conditions import State
from hmarl.domain.spec import AllowedActions, Domain, Subtask
from hmarl.envs.dialogue import DialogueEnv
from hmarl.errors import ConfigError
from hmarl.executor import Executor
from hmarl.learners.tabular import TabularLearner
from hmarl.runs.config import ExperimentConfig
from hmarl.seeding import fixed, fixed_sequence
from hmarl.sim.make import make_simulator


@runtime_checkable
class Population(Protocol):
    """A simulator whose users can be drawn and asked how likely each gesture is to be imitated."""

    domain: Domain

    def new_user(self, rng: np.random.Generator) -> Any: ...

    def imitation_table(self, user: Any) -> np.ndarray: ...


class World(Protocol):
    """A world with a user in it: its domain, what earns the +1 for imitating, and its simulator (a person, in
    `hmarl play`, is no `Population`)."""

    @property
    def domain(self) -> Domain: ...

    @property
    def imitation(self) -> str: ...

    @property
    def simulator(self) -> Any: ...

    def imitation_chances(self, verbal: int) -> tuple[float, ...]: ...


NEEDS_A_WORLD = ("oracle", "population")
"""The kinds of `agent.nonverbal` whose gestures come from the simulated users of a world."""


class OracleGestures:
    """The myopic imitation oracle's gestures (module docstring). The learner chooses as the verbal-only one
    does (its joint action is the verbal act with no gesture, so its table is the verbal-only table); the
    executor then makes, with the chosen verbal act, the gesture `perform` names: the one the constraints
    allow there with the highest chance of the +1 for imitating now (`world.imitation_chances`), no gesture
    where none has a chance. The reward, imitation included, is the learner's, so it can learn which verbal
    acts give gestures a chance."""

    name = "oracle"

    def __init__(self, world: World) -> None:
        self.world = world
        self.none_gesture: int = world.domain.none_gesture
        self._verbal_only = verbal_only(world.domain)

    def restrict_actions(self, subtask: Subtask, allowed: AllowedActions) -> AllowedActions:
        return self._verbal_only.restrict_actions(subtask, allowed)

    def perform(self, subtask: Subtask, verbal_slot: int, state: State) -> int:
        """The gesture made with the primitive verbal slot `verbal_slot` of `subtask` in the full `state`."""
        allowed = subtask.allowed_actions(state).pairs
        gestures = [subtask.nonverbal[nv] for v, nv in allowed if v == verbal_slot]
        chances = self.world.imitation_chances(subtask.verbal[verbal_slot])
        best = max(gestures, key=chances.__getitem__)
        if chances[best] > 0.0:
            return int(best)
        return self.none_gesture if self.none_gesture in gestures else gestures[0]


POPULATION_USERS = 2000
"""Users drawn to estimate the population's chances (`population_gestures`)."""


def _over_population(simulator: Population, table: Callable[[Any], np.ndarray], users: int) -> np.ndarray:
    """The sum of a user's `table` over `users` users the simulator draws from the fixed `population` stream
    (the same users for every table)."""
    rng = fixed("population")
    total = table(simulator.new_user(rng))
    for _ in range(users - 1):
        total = total + table(simulator.new_user(rng))
    return total


def population_gestures(simulator: Population, *, users: int = POPULATION_USERS) -> tuple[int, ...]:
    """For each verbal action, the gesture the domain allows with it whose chance of the +1 for imitating,
    averaged over `users` users the simulator draws from the fixed `population` stream (`imitation_chances`,
    the user's reply), is highest; no gesture where none has a chance. A Monte Carlo estimate: every call
    gives the same gestures."""
    domain = simulator.domain
    total = _over_population(simulator, simulator.imitation_table, users)
    none = domain.none_gesture
    chosen = []
    for verbal, allowed in enumerate(domain.gestures_with):
        made = [g for g in allowed if g != none]
        best = max(made, key=lambda g: total[verbal, g], default=none)
        chosen.append(best if best != none and total[verbal, best] > 0.0 else none)
    return tuple(chosen)


COPY_SEARCH_EPISODES = 10_000
"""Episodes the search's hand-coded learner trains for before its dialogues are counted (`dialogue_pairs`)."""
COPY_SEARCH_DIALOGUES = 2000
"""Greedy dialogues whose consecutive verbal acts the search counts (`dialogue_pairs`)."""


@runtime_checkable
class Replies(Population, Protocol):
    """A population whose users' reply gestures can be asked for every joint action of the robot."""

    config: Any
    reading: Any

    def reply_table(self, user: Any) -> np.ndarray: ...


def copy_gestures(
    simulator: Replies, start: tuple[int, ...], *, users: int = POPULATION_USERS
) -> tuple[int, ...]:
    """The fixed gesture per verbal act for the +1 of copying the user's previous recognised gesture: from the
    gestures `start` (the hand-coded file's), the mapping `best_copy_mapping` finds for the consecutive verbal
    acts of the dialogues the hand-coded learner plays (`dialogue_pairs`) and the users' replies averaged over
    `users` users of the fixed `population` stream. Every call gives the same gestures; a process searches
    once per simulator, reading and start (the seeds of a group, the runs of a study's worker share it)."""
    key = hashlib.sha256(
        repr(
            (simulator.config, simulator.reading, start, users, COPY_SEARCH_EPISODES, COPY_SEARCH_DIALOGUES)
        ).encode()
    ).hexdigest()
    if key not in _SEARCHED:
        _SEARCHED[key] = _search_copy_gestures(simulator, start, users)
    return _SEARCHED[key]


_SEARCHED: dict[str, tuple[int, ...]] = {}
"""`copy_gestures`' results in this process, by what they were searched from."""


def _search_copy_gestures(simulator: Replies, start: tuple[int, ...], users: int) -> tuple[int, ...]:
    domain = simulator.domain
    replies = _over_population(simulator, simulator.reply_table, users)
    pairs = dialogue_pairs(simulator, start)
    return best_copy_mapping(replies / users, pairs, start, domain.gestures_with, domain.none_gesture)


def dialogue_pairs(
    simulator: Replies,
    gestures: tuple[int, ...],
    *,
    episodes: int | None = None,
    dialogues: int | None = None,
) -> np.ndarray:
    """How often verbal act u is followed by verbal act v in one dialogue, [u, v]: a hand-coded learner (the
    paper's tabular learner, the gestures `gestures`) trains for `episodes` episodes under the copy reward, a
    new user of the simulator's population every episode, then plays `dialogues` greedy dialogues (None: the
    module's `COPY_SEARCH_EPISODES` and `COPY_SEARCH_DIALOGUES`, read when called). Users, dialogues and
    choices come from the fixed `copy_search` stream, apart from every run's."""
    domain = simulator.domain
    users, dialogue_seed, choices = fixed_sequence("copy_search").spawn(3)
    env = DialogueEnv(
        make_simulator(simulator.config, simulator.reading),
        users="per_episode",
        imitation="previous",
        user_seed=users,
    )
    restriction = GestureRestriction("copy_search", gestures, domain.none_gesture)
    executor = Executor(env, TabularLearner(domain), restriction=restriction)
    rng = np.random.default_rng(choices)
    first = int(dialogue_seed.generate_state(1)[0])
    for episode in range(COPY_SEARCH_EPISODES if episodes is None else episodes):
        executor.run_episode(rng, seed=first if episode == 0 else None)
    counts = np.zeros((len(domain.verbal), len(domain.verbal)))
    played: list[int] = []
    for _ in range(COPY_SEARCH_DIALOGUES if dialogues is None else dialogues):
        played.clear()
        executor.run_episode(
            rng, explore=False, learn=False, observer=lambda step: played.append(step.verbal)
        )
        np.add.at(counts, (played[:-1], played[1:]), 1.0)
    return counts


def expected_copies(replies: np.ndarray, pairs: np.ndarray, gestures: Sequence[int], none: int) -> float:
    """The copies a mapping `gestures` earns: over the consecutive verbal acts (u, v) counted in `pairs`, the
    chance that the user's reply to (u, gestures[u]) is recognised as gestures[v], where that is a gesture."""
    mapping = np.asarray(gestures)
    after = replies[np.arange(len(mapping)), mapping]  # [u, h]: the reply to u with its gesture
    earned = after[:, mapping] * (mapping != none)[None, :]  # [u, v]
    return float((pairs * earned).sum())


def best_copy_mapping(
    replies: np.ndarray,
    pairs: np.ndarray,
    start: tuple[int, ...],
    allowed: Sequence[Sequence[int]],
    none: int,
) -> tuple[int, ...]:
    """Coordinate ascent on `expected_copies` from `start`: each verbal act that the dialogues hold takes, in
    turn, the allowed gesture that earns most with the others as they are (the current one where none earns
    more), until a whole pass changes nothing. No step loses, so the result earns at least what `start` does;
    it is a local best, not necessarily the best of all mappings."""
    mapping = list(start)
    played = [v for v in range(len(mapping)) if pairs[v].any() or pairs[:, v].any()]
    best = expected_copies(replies, pairs, mapping, none)
    changed = True
    while changed:
        changed = False
        for verbal in played:
            current = mapping[verbal]
            for gesture in allowed[verbal]:
                mapping[verbal] = gesture
                value = expected_copies(replies, pairs, mapping, none)
                if value > best + 1e-12:
                    best, current, changed = value, gesture, True
            mapping[verbal] = current
    return tuple(mapping)


def gesture_restriction(
    nonverbal: str, domain: Domain, *, handcoded_file: Path | None, world: World | None, file: str
) -> Restriction | None:
    """The restriction of the gestures `nonverbal` names (`AgentConfig.nonverbal`) in `domain`; None for
    `joint`, whose learner chooses its gestures. The oracle and the population-fixed gestures ask `world`'s
    simulated users (a `ConfigError` naming `file` without one, or with a person in it)."""
    if nonverbal == "verbal_only":
        return verbal_only(domain)
    if nonverbal == "handcoded":
        if handcoded_file is None:
            raise ConfigError(file, "agent.handcoded", "missing: the hand-coded gestures' mapping file")
        return handcoded(domain, handcoded_file)
    if nonverbal not in NEEDS_A_WORLD:
        return None
    simulator = None if world is None else world.simulator
    if world is None or not isinstance(simulator, Population):
        needs = (
            "a simulated user that says what it would do (a person cannot be an oracle)"
            if nonverbal == "oracle"
            else "a simulator whose users it can draw (a person is no population)"
        )
        raise ConfigError(file, "agent.nonverbal", f"{nonverbal!r} needs {needs}")
    if nonverbal == "oracle":
        return OracleGestures(world)
    if world.imitation == "reply":
        return GestureRestriction("population", population_gestures(simulator), domain.none_gesture)
    if handcoded_file is None:
        raise ConfigError(
            file,
            "agent.handcoded",
            "missing: the population-fixed gestures for a copy are searched from the hand-coded file's",
        )
    if not isinstance(simulator, Replies):
        raise ConfigError(file, "agent.nonverbal", "'population' for a copy needs a simulator of replies")
    searched = copy_gestures(simulator, gesture_file(domain, handcoded_file))
    return GestureRestriction("population", searched, domain.none_gesture)


def make_restriction(
    config: ExperimentConfig, domain: Domain, world: World | None = None
) -> Restriction | None:
    """The gesture restriction of the experiment's `agent.nonverbal` (`gesture_restriction`), over `world`
    where it asks the users."""
    agent = config.agent
    return gesture_restriction(
        agent.nonverbal, domain, handcoded_file=agent.handcoded, world=world, file=config.file
    )
