"""The paper's baselines (section 4): the same learner with its non-verbal slot fixed.

- verbal-only: the robot never gestures (the non-verbal slot is always the no-gesture action);
- hand-coded non-verbal: each verbal action comes with one gesture from a mapping in a config file, e.g.
  Salutation(Greeting) -> Hello, Feedback(CorrectAnswer) -> NodYes.

A restriction narrows the joint actions the constraints allow to one gesture per verbal action: the fixed one
if the constraints allow it with that verbal action in that state, else no gesture if allowed, else the first
allowed gesture. Children (always paired with no gesture) pass unchanged.

Beyond the paper, a reading's myopic imitation oracle (`hmarl study`; `ceiling` in its files, the name it
first had):

- oracle: with each verbal action, the allowed gesture most likely to earn the +1 for imitating at that moment,
  as an oracle that knows the simulated user, the simulator and the reading would choose
  (`DialogueEnv.imitation_chances`): the user's own preference where it is allowed and likely, under the
  `previous` reading a copy of the gesture just seen. The verbal act is learnt as by the verbal-only learner
  (whose table does not hold gestures), the gesture is the oracle's (`perform`). It is myopic (it does not plan
  which gesture the user will make next), so it bounds what gestures can earn per exchange, not what a policy
  could ever earn.

And a fair baseline that does not adapt (`agent.nonverbal: population`): with each verbal action, the one gesture
most likely to earn the +1 over the simulator's whole population of users, the same for every user
(`population_gestures`). It knows the convention users share, as the hand-coded file claims to, and nothing of
the user in front of it, so a learner's gain over it is what adapting to a user is worth.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from hmarl.domain.spec import AllowedActions, Domain, JointAction, Subtask
from hmarl.errors import ConfigError, combine
from hmarl.reader import Reader
from hmarl.yamlio import load_yaml


class Gestures(Protocol):
    """What a baseline is chosen by: an experiment's `agent` group (`agent.nonverbal`, `agent.handcoded`)."""

    @property
    def nonverbal(self) -> str: ...

    @property
    def handcoded(self) -> Path | None: ...


class Chosen(Protocol):
    """An experiment, as far as its baseline goes: its file (for errors) and its `agent` group."""

    @property
    def file(self) -> str: ...

    @property
    def agent(self) -> Gestures: ...


class Restriction(Protocol):
    """What the executor asks of a baseline: the joint actions it keeps of those the constraints allow."""

    @property
    def name(self) -> str: ...

    def restrict_actions(self, subtask: Subtask, allowed: AllowedActions) -> AllowedActions: ...


def _kept(
    subtask: Subtask, allowed: tuple[JointAction, ...], choose: Any, none_gesture: int
) -> tuple[JointAction, ...]:
    """One joint action per verbal slot of `allowed`: the gesture `choose(verbal, gestures)` names if not None
    and allowed, else no gesture if allowed, else the first allowed one; children pass unchanged."""
    by_verbal: dict[int, list[int]] = {}
    for verbal_slot, nonverbal_slot in allowed:
        by_verbal.setdefault(verbal_slot, []).append(nonverbal_slot)
    kept: list[JointAction] = []
    for verbal_slot, slots in by_verbal.items():
        if verbal_slot >= len(subtask.verbal):
            kept.append((verbal_slot, subtask.none_slot))
            continue
        gestures = [subtask.nonverbal[s] for s in slots]
        wanted = choose(subtask.verbal[verbal_slot], gestures)
        for choice in (wanted, none_gesture):
            if choice in gestures:
                kept.append((verbal_slot, slots[gestures.index(choice)]))
                break
        else:
            kept.append((verbal_slot, slots[0]))
    return tuple(kept)


@dataclass(frozen=True)
class GestureRestriction:
    """The non-verbal slot fixed per verbal action: `gestures[v]` is verbal action v's gesture (global indices)."""

    name: str
    gestures: tuple[int, ...]
    none_gesture: int
    _cache: dict[AllowedActions, AllowedActions] = field(default_factory=dict, compare=False, repr=False)

    def restrict_actions(self, subtask: Subtask, allowed: AllowedActions) -> AllowedActions:
        """`restrict` on a cached allowed set, itself cached (the constraints' sets are built once each)."""
        restricted = self._cache.get(allowed)
        if restricted is None:
            restricted = AllowedActions.build(self.restrict(subtask, allowed.pairs), subtask.joint_shape)
            self._cache[allowed] = restricted
        return restricted

    def restrict(self, subtask: Subtask, allowed: tuple[JointAction, ...]) -> tuple[JointAction, ...]:
        return _kept(subtask, allowed, lambda verbal, _: self.gestures[verbal], self.none_gesture)


class OracleGestures:
    """The myopic imitation oracle's gestures (module docstring). The learner chooses as the verbal-only one
    does (its joint action is the verbal act with no gesture, so its table is the verbal-only table); the
    executor then makes, with the chosen verbal act, the gesture `perform` names: the one the constraints
    allow there with the highest chance of the +1 for imitating now (`env.imitation_chances`), no gesture
    where none has a chance. The reward, imitation included, is the learner's, so it can learn which verbal
    acts give gestures a chance."""

    name = "oracle"

    def __init__(self, env: Any) -> None:
        self.env = env
        self.none_gesture: int = env.domain.none_gesture
        self._verbal_only = verbal_only(env.domain)

    def restrict_actions(self, subtask: Subtask, allowed: AllowedActions) -> AllowedActions:
        return self._verbal_only.restrict_actions(subtask, allowed)

    def perform(self, subtask: Subtask, verbal_slot: int, state: tuple[int, ...]) -> int:
        """The gesture made with the primitive verbal slot `verbal_slot` of `subtask` in the full `state`."""
        allowed = subtask.allowed_actions(state).pairs
        gestures = [subtask.nonverbal[nv] for v, nv in allowed if v == verbal_slot]
        chances = self.env.imitation_chances(subtask.verbal[verbal_slot])
        best = max(gestures, key=chances.__getitem__)
        if chances[best] > 0.0:
            return int(best)
        return self.none_gesture if self.none_gesture in gestures else gestures[0]


POPULATION_USERS = 2000
"""Users drawn to estimate the population's chances (`population_gestures`)."""
POPULATION_STREAM = np.random.SeedSequence(0, spawn_key=(1000,))
"""Where they come from: a stream of its own, apart from every run's (`hmarl.seeding`), so that every run and
every seed has the same fixed gestures."""


def population_gestures(env: Any, *, users: int = POPULATION_USERS) -> tuple[int, ...]:
    """For each verbal action, the gesture the domain allows with it whose chance of the +1 for imitating, averaged
    over `users` users the simulator draws (`imitation_chances`, the user's reply), is highest; no gesture where
    none has a chance. A Monte Carlo estimate on a fixed stream: every call gives the same gestures."""
    simulator, domain = env.simulator, env.domain
    rng = np.random.default_rng(POPULATION_STREAM)
    total = np.zeros((len(domain.verbal), len(domain.nonverbal)))
    for _ in range(users):
        user = simulator.new_user(rng)
        for verbal in range(len(domain.verbal)):
            total[verbal] += simulator.imitation_chances(user, verbal)
    none = domain.none_gesture
    chosen = []
    for verbal, allowed in enumerate(domain.gestures_with):
        made = [g for g in allowed if g != none]
        best = max(made, key=lambda g: total[verbal, g], default=none)
        chosen.append(best if best != none and total[verbal, best] > 0.0 else none)
    return tuple(chosen)


def verbal_only(domain: Domain) -> GestureRestriction:
    return GestureRestriction("verbal_only", (domain.none_gesture,) * len(domain.verbal), domain.none_gesture)


def gesture_file(domain: Domain, path: str | Path) -> tuple[int, ...]:
    """A gesture file `{gestures: {VerbalAction: Gesture, ...}}`, one gesture for every verbal action of the
    domain: the hand-coded baseline's, and the users' intuitive conventions of a simulator file. Every
    mistake in it is reported in one error, each naming its key."""
    reader = Reader(str(path))
    raw = reader.mapping(load_yaml(path), "<document>")
    reader.keys(raw, ("gestures",), "")
    mapping = reader.mapping(raw.get("gestures"), "gestures")
    gesture_index = {g.name: i for i, g in enumerate(domain.nonverbal)}
    verbal_names = {a.name for a in domain.verbal}
    mistakes = [
        reader.fail(f"gestures.{name}", f"unknown verbal action {name!r}")
        for name in mapping
        if name not in verbal_names
    ]
    gestures = []
    for action in domain.verbal:
        name = str(mapping.get(action.name))
        if action.name not in mapping:
            mistakes.append(
                reader.fail(f"gestures.{action.name}", "missing: the mapping must cover every verbal action")
            )
        elif name not in gesture_index:
            mistakes.append(reader.fail(f"gestures.{action.name}", f"unknown non-verbal action {name!r}"))
        else:
            gestures.append(gesture_index[name])
    if mistakes:
        raise combine(mistakes)
    return tuple(gestures)


def handcoded(domain: Domain, path: str | Path) -> GestureRestriction:
    """The hand-coded baseline of a gesture file (`gesture_file`)."""
    return GestureRestriction("handcoded", gesture_file(domain, path), domain.none_gesture)


def make_restriction(config: Chosen, env: Any) -> Restriction | None:
    """The gesture restriction of the experiment's `agent.nonverbal` over `env` (a `PrimitiveEnv`, whom the
    oracle asks what the user would do; a `Domain` does for every other baseline); None for the joint learner,
    which chooses its gestures."""
    domain: Domain = env if isinstance(env, Domain) else env.domain
    if config.agent.nonverbal == "verbal_only":
        return verbal_only(domain)
    if config.agent.nonverbal == "handcoded":
        assert config.agent.handcoded is not None
        return handcoded(domain, config.agent.handcoded)
    if config.agent.nonverbal == "oracle":
        if not hasattr(env, "imitation_chances") or not hasattr(
            getattr(env, "simulator", None), "imitation_chances"
        ):
            raise ConfigError(
                config.file,
                "agent.nonverbal",
                "'oracle' needs a simulated user that says what it would do (a person cannot be an oracle)",
            )
        return OracleGestures(env)
    if config.agent.nonverbal == "population":
        if not hasattr(getattr(env, "simulator", None), "imitation_chances"):
            raise ConfigError(config.file, "agent.nonverbal",
                              "'population' needs a simulator whose users it can draw (a person is no population)")  # fmt: skip
        if getattr(env, "imitation", "reply") != "reply":
            raise ConfigError(
                config.file, "agent.nonverbal", "'population' is computed for the +1 of the user's reply "
                f"(env.reading.imitation: reply), not {env.imitation!r}: a copy of the previous gesture depends "
                "on the dialogue, not on the verbal act alone",
            )  # fmt: skip
        return GestureRestriction("population", population_gestures(env), domain.none_gesture)
    return None
